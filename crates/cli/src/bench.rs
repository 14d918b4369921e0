//! `omnitrack bench`: a scenario's closed loop timed alone and as one run of `omnitrack batch`,
//! alternating, so that both see the same machine.

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde_json::json;

use crate::config;

/// Times `path`'s scenario `repeat` times each way and prints the medians (`as_json`: as JSON).
pub fn bench(path: &Path, repeat: usize, as_json: bool) -> Result<()> {
    if repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    let s = config::load_scenario(path)?;
    // the loop alone, and the same scenario as one run of `omnitrack batch` does it (read from
    // memory through the loader, built, supply-checked, run, its summary made; no figures
    // written), alternating, so that both see the same machine
    let files = config::overrides::ScenarioFiles::read(path)?;
    let checked = omnitrack_sim::SupplyCache::new();
    let mut times = Vec::with_capacity(repeat);
    let mut batch_times = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        times.extend(s.time_runs(1).with_context(|| format!("scenario `{}`", s.name))?);
        let t0 = std::time::Instant::now();
        let out = crate::batch::run_one_checked(&files, &[], &checked);
        batch_times.push(t0.elapsed().as_secs_f64());
        if let crate::batch::Outcome::Failed(e) = out {
            bail!("scenario `{}` as a batch run: {e}", s.name);
        }
    }
    times.sort_by(f64::total_cmp);
    batch_times.sort_by(f64::total_cmp);
    let median_of = |t: &[f64]| if t.len() % 2 == 1 { t[t.len() / 2] } else { 0.5 * (t[t.len() / 2 - 1] + t[t.len() / 2]) };
    let median = median_of(&times);
    let batch_median = median_of(&batch_times);
    let samples = (s.duration_s / s.timing.sample_period_s()).round();
    if as_json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "scenario": s.name,
                "repeat": repeat,
                "median_run_s": median,
                "min_run_s": times[0],
                "max_run_s": times[times.len() - 1],
                "simulated_s": s.duration_s,
                "control_periods": samples,
                "median_per_period_s": median / samples,
                "median_batch_run_s": batch_median,
                "batch_overhead": batch_median / median - 1.0,
                "batch_robot_steps_per_s": samples / batch_median,
            }))?
        );
    } else {
        println!(
            "{}: {} runs of {} s simulated; median {:.3} ms per run (min {:.3}, max {:.3}); {:.1} ns per control period",
            s.name,
            repeat,
            s.duration_s,
            median * 1e3,
            times[0] * 1e3,
            times[times.len() - 1] * 1e3,
            median / samples * 1e9
        );
        println!(
            "as one run of `omnitrack batch` (loaded, built, supply-checked, summarised): median {:.3} ms, {:+.1} % over the loop; {:.2} M control periods per second on one core",
            batch_median * 1e3,
            100.0 * (batch_median / median - 1.0),
            samples / batch_median * 1e-6
        );
    }
    Ok(())
}
