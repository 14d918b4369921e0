//! `omnitrack study integrators`: the accuracy-against-cost table and plot.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use anyhow::{Context, Result};
use omnitrack_sim::Scenario;

use crate::plots::{self, Plot, Series, Stroke};

/// Runs the study, writes `integrators.csv`, `integrators.md` and the plot, prints the table.
pub fn integrators(s: &Scenario, out: &Path, reference_substeps: usize, repeat: usize) -> Result<()> {
    fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let progress = crate::progress::Progress::new();
    let (rows, gap) = omnitrack_sim::study::integrators::integrators(s, reference_substeps, repeat.max(1), &mut |k, n, what| {
        progress.stage(&format!("[{k}/{n}] {what}"));
    })
    .with_context(|| format!("scenario `{}`", s.name))?;
    progress.finish();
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
            let _ = writeln!(md, "| {} | {} | refused: the step is unstable on the plant's fastest mode | | |", r.method, setting);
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
    // accuracy against cost on log axes, each measured setting a dot
    let mut series = Vec::new();
    for (k, m) in ["rk4", "semi-implicit-euler", "rosenbrock-w2", "rosenbrock-w2-adaptive", "dormand-prince"].iter().enumerate() {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.method == *m && r.max_position_error_m > 0.0 && r.median_run_s.is_finite())
            .map(|r| (r.median_run_s * 1e3, r.max_position_error_m * 1e3))
            .collect();
        series.push(Series { name: (*m).to_string(), points: pts, stroke: Stroke::SolidMarkers, color: k });
    }
    let times = rows.iter().filter(|r| r.median_run_s.is_finite()).map(|r| r.median_run_s * 1e3);
    let (t0, t1) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)));
    series.push(Series::dashed("0.1 mm", vec![(t0, 0.1), (t1, 0.1)], 7));
    let plot = Plot {
        stem: "integrators".into(),
        title: format!("{}: integrator accuracy against cost", s.name),
        x_label: "median wall time per run (ms)".into(),
        y_label: "max position error against the reference (mm)".into(),
        series,
        log_x: true,
        log_y: true,
        ..Default::default()
    };
    plots::write(&plot, out)?;
    print!("{md}");
    println!("\nwrote integrators.csv, integrators.md, integrators.png, integrators.svg to {}", out.display());
    Ok(())
}

/// `omnitrack study robustness`: runs [`omnitrack_sim::study::robustness::robustness`] and writes
/// `robustness.csv`, `robustness.md`, the plot (PNG + SVG) and `report.html`; prints the table.
pub fn robustness(s: &Scenario, out: &Path) -> Result<()> {
    use omnitrack_sim::study::robustness::{Candidate, robustness};
    fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let progress = crate::progress::Progress::new();
    let rows =
        robustness(s, &mut |k, n, what| progress.stage(&format!("[{k}/{n}] {what}"))).with_context(|| format!("scenario `{}`", s.name))?;
    progress.finish();
    let mm = |e: f64| if e.is_finite() { format!("{:.2}", e * 1e3) } else { "diverged".into() };
    let mut csv =
        String::from("variation,controller,max_error_after_settling_m,max_heading_error_rad,saturated_fraction,plant_needs_v,supply_v\n");
    let mut md = format!(
        "Scenario `{}`: {} on {}; every controller keeps the scenario's robot as its model, the plant's robot \
         varies. Error: the largest distance from the reference after the first {:.1} s. Needs: the voltage \
         the varied robot needs to follow the reference exactly (its own `consistent` model); above the supply no \
         controller can track.\n\n| variation | needs (V) |",
        s.name,
        s.controller.label(),
        s.plant.label(),
        (0.2 * s.duration_s).min(2.0)
    );
    for c in Candidate::ALL {
        let _ = write!(md, " {} error (mm) | {} heading (rad) |", c.name(), c.name());
    }
    md.push_str("\n| --- | ---: |");
    for _ in Candidate::ALL {
        md.push_str(" ---: | ---: |");
    }
    md.push('\n');
    for chunk in rows.chunks(Candidate::ALL.len()) {
        let v = &chunk[0];
        let flag = if v.plant_needs_v > v.supply_v { " (over the supply)" } else { "" };
        let _ = write!(md, "| {} | {:.1}{flag} |", v.variation.label(), v.plant_needs_v);
        for r in chunk {
            let _ = write!(md, " {} | {:.4} |", mm(r.max_error_after_settling_m), r.max_heading_error_rad);
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{}",
                r.variation.label(),
                r.candidate.name(),
                r.max_error_after_settling_m,
                r.max_heading_error_rad,
                r.saturated_fraction,
                r.plant_needs_v,
                r.supply_v
            );
        }
        md.push('\n');
    }
    fs::write(out.join("robustness.csv"), &csv)?;
    fs::write(out.join("robustness.md"), &md)?;
    // one row per variation (the first at the top), one dot per controller, the error in mm
    // on a log axis; a diverged run is drawn at 10 m
    let variations: Vec<String> = rows.chunks(Candidate::ALL.len()).map(|c| c[0].variation.label()).collect();
    let n = variations.len();
    let series: Vec<Series> = Candidate::ALL
        .iter()
        .enumerate()
        .map(|(k, c)| Series {
            name: c.name().to_string(),
            points: rows
                .iter()
                .filter(|r| r.candidate == *c)
                .enumerate()
                .map(|(i, r)| ((r.max_error_after_settling_m.min(10.0) * 1e3).max(1e-3), (n - 1 - i) as f64))
                .collect(),
            stroke: Stroke::Markers,
            color: k,
        })
        .collect();
    let plot = Plot {
        stem: "robustness".into(),
        title: format!("{}: error after settling, per plant variation", s.name),
        x_label: "max position error after settling (mm; 10 m = diverged)".into(),
        y_label: "plant variation".into(),
        series,
        log_x: true,
        y_categories: variations.into_iter().rev().collect(),
        ..Default::default()
    };
    let (_, svg) = plots::write(&plot, out)?;
    let html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>omnitrack: robustness of {name}</title>\
         <style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}}\
         table{{border-collapse:collapse}}td,th{{padding:3px 8px;text-align:right;border-bottom:1px solid #ddd}}\
         td:first-child,th:first-child{{text-align:left}}figure svg{{max-width:100%;height:auto}}</style></head><body>\
         <h1>Robustness: {name}</h1>\n{md}\n<figure>{svg}</figure>\n</body></html>\n",
        name = s.name,
        md = crate::report::markdown_html(&md),
        svg = fs::read_to_string(&svg)?
    );
    fs::write(out.join("report.html"), html)?;
    print!("{md}");
    println!("\nwrote robustness.csv, robustness.md, robustness.png, robustness.svg, report.html to {}", out.display());
    Ok(())
}
