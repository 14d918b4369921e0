//! The integrator study: accuracy against cost on a scenario, to choose the default on
//! evidence (docs/INTEGRATORS.md).

use crate::integrate::Integrator;
use crate::run::closed_loop::ControlTiming;
use crate::run::runner::RunOptions;
use crate::spec::error::ScenarioError;
use crate::spec::scenario::Scenario;

/// One candidate's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    /// "rk4", "semi-implicit-euler", "rosenbrock-w2" or "dormand-prince".
    pub method: &'static str,
    /// Steps per control period (fixed-step methods) or the relative tolerance (adaptive).
    pub setting: f64,
    /// Largest distance from the reference path over the run, m.
    pub max_position_error_m: f64,
    /// Distance from the reference at the end, m.
    pub final_position_error_m: f64,
    /// Median wall time of one run (no log), s.
    pub median_run_s: f64,
}

fn with(s: &Scenario, integrator: Integrator, substeps: usize) -> Scenario {
    let mut s = s.clone();
    let period_s = s.timing.sample_period_s();
    s.timing = ControlTiming::Sampled { period_s, substeps, integrator };
    s
}

fn path(s: &Scenario) -> Result<(Vec<f64>, Vec<f64>), ScenarioError> {
    let r = s.run(RunOptions { record_log: true, progress: None, ..Default::default() })?;
    Ok((r.log.column("x").unwrap_or_default(), r.log.column("y").unwrap_or_default()))
}

/// Runs every candidate on `scenario` (sampled control) and compares each path with a
/// reference: Dormand–Prince at rtol 1e-10. Returns the rows and the reference's distance
/// from a second, independent one (RK4 with `reference_substeps` steps per period).
/// `repeat` runs for the timing. `progress(k, n, what)` hears of each of the n runs.
pub fn integrators(
    scenario: &Scenario,
    reference_substeps: usize,
    repeat: usize,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<(Vec<StudyRow>, f64), ScenarioError> {
    progress(0, 1, "the reference: Dormand-Prince at rtol 1e-10");
    let (rx, ry) = path(&with(scenario, Integrator::DormandPrince45 { rtol: 1e-10 }, 1))?;
    progress(0, 1, &format!("the second reference: RK4 at {reference_substeps} steps per period"));
    let (ax, ay) = path(&with(scenario, Integrator::Rk4, reference_substeps))?;
    let reference_gap = rx.iter().zip(&ry).zip(ax.iter().zip(&ay)).map(|((x, y), (a, b))| (x - a).hypot(y - b)).fold(0.0, f64::max);
    let mut rows = Vec::new();
    let mut candidates: Vec<(&'static str, f64, Integrator, usize)> = Vec::new();
    for k in [1, 2, 4, 8, 16] {
        candidates.push(("rk4", k as f64, Integrator::Rk4, k));
    }
    for k in [1, 4, 16, 64] {
        candidates.push(("semi-implicit-euler", k as f64, Integrator::SemiImplicitEuler, k));
    }
    for k in [1, 2, 4, 8, 16] {
        candidates.push(("rosenbrock-w2", k as f64, Integrator::RosenbrockW2, k));
    }
    for rtol in [3e-2, 1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6] {
        candidates.push(("rosenbrock-w2-adaptive", rtol, Integrator::RosenbrockW2Adaptive { rtol }, 1));
    }
    for rtol in [1e-1, 3e-2, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
        candidates.push(("dormand-prince", rtol, Integrator::DormandPrince45 { rtol }, 1));
    }
    let n = candidates.len();
    for (i, (method, setting, integ, k)) in candidates.into_iter().enumerate() {
        progress(i + 1, n, &format!("{method} at {setting}"));
        let s = with(scenario, integ, k);
        let (x, y) = match path(&s) {
            Ok(p) => p,
            // a step the plant refuses (unstable): a row that says so
            Err(ScenarioError::StepTooLong { .. }) => {
                rows.push(StudyRow {
                    method,
                    setting,
                    max_position_error_m: f64::NAN,
                    final_position_error_m: f64::NAN,
                    median_run_s: f64::NAN,
                });
                continue;
            }
            Err(e) => return Err(e),
        };
        let errs: Vec<f64> = x.iter().zip(&y).zip(rx.iter().zip(&ry)).map(|((a, b), (c, d))| (a - c).hypot(b - d)).collect();
        let mut times = s.time_runs(repeat)?;
        times.sort_by(f64::total_cmp);
        rows.push(StudyRow {
            method,
            setting,
            max_position_error_m: errs.iter().copied().fold(0.0, f64::max),
            final_position_error_m: errs.last().copied().unwrap_or(f64::NAN),
            median_run_s: times[times.len() / 2],
        });
    }
    Ok((rows, reference_gap))
}
