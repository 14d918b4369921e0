//! `omnitrack study integrators`: the accuracy-against-cost table and plot.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use anyhow::{Context, Result};
use omnitrack_sim::Scenario;

use crate::plots::{self, Plot, Series};

/// Runs the study, writes `integrators.csv`, `integrators.md` and the plot, prints the table.
pub fn integrators(s: &Scenario, out: &Path, reference_substeps: usize, repeat: usize) -> Result<()> {
    fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let (rows, gap) =
        omnitrack_sim::study::integrators(s, reference_substeps, repeat.max(1)).with_context(|| format!("scenario `{}`", s.name))?;
    let mut csv = String::from("method,setting,max_position_error_m,final_position_error_m,median_run_s\n");
    let mut md = format!(
        "Scenario `{}`, {} s simulated, control period {} s. Reference: Dormand-Prince at rtol 1e-10 \
         (RK4 with {} steps per period differs from it by at most {:.2e} m). Errors are distances from the \
         reference path over the whole run; time is the median of {} runs without a log.\n\n\
         | method | setting | max position error (m) | final position error (m) | median run (ms) |\n| --- | ---: | ---: | ---: | ---: |\n",
        s.name,
        s.duration_s,
        s.timing.sample_period_s(),
        reference_substeps,
        gap,
        repeat.max(1)
    );
    for r in &rows {
        let setting = if r.method == "dormand-prince" || r.method == "rosenbrock-w2-adaptive" {
            format!("rtol {:.0e}", r.setting)
        } else {
            format!("{} steps/period", r.setting)
        };
        let _ = writeln!(csv, "{},{},{},{},{}", r.method, r.setting, r.max_position_error_m, r.final_position_error_m, r.median_run_s);
        if r.median_run_s.is_nan() {
            let _ = writeln!(md, "| {} | {} | refused: unstable on the wheels' slip time constant | | |", r.method, setting);
        } else {
            let _ = writeln!(
                md,
                "| {} | {} | {:.3e} | {:.3e} | {:.2} |",
                r.method,
                setting,
                r.max_position_error_m,
                r.final_position_error_m,
                r.median_run_s * 1e3
            );
        }
    }
    fs::write(out.join("integrators.csv"), csv)?;
    fs::write(out.join("integrators.md"), &md)?;
    let mut series = Vec::new();
    for (k, m) in ["rk4", "semi-implicit-euler", "rosenbrock-w2", "rosenbrock-w2-adaptive", "dormand-prince"].iter().enumerate() {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.method == *m && r.max_position_error_m > 0.0 && r.median_run_s.is_finite())
            .map(|r| ((r.median_run_s * 1e3).log10(), r.max_position_error_m.max(1e-15).log10()))
            .collect();
        series.push(Series { name: (*m).to_string(), points: pts, dashed: false, color: k });
    }
    let t0 = rows.iter().filter(|r| r.median_run_s.is_finite()).map(|r| (r.median_run_s * 1e3).log10()).fold(f64::INFINITY, f64::min);
    let t1 = rows.iter().filter(|r| r.median_run_s.is_finite()).map(|r| (r.median_run_s * 1e3).log10()).fold(f64::NEG_INFINITY, f64::max);
    series.push(Series { name: "0.1 mm".into(), points: vec![(t0, -4.0), (t1, -4.0)], dashed: true, color: 7 });
    let plot = Plot {
        stem: "integrators".into(),
        title: format!("{}: integrator accuracy against cost", s.name),
        x_label: "log10(median wall time per run / ms)".into(),
        y_label: "log10(max position error / m)".into(),
        series,
        equal_aspect: false,
    };
    plots::write(&plot, out)?;
    print!("{md}");
    println!("\nwrote integrators.csv, integrators.md, integrators.png, integrators.svg to {}", out.display());
    Ok(())
}
