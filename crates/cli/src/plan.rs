//! `omnitrack plan`: a scenario's planned trajectory against the robot's limits, as a table
//! (`plan.csv`), a summary (`plan.json`, or `--json` on stdout) and plots.

use std::io::Write;
use std::path::Path;

use anyhow::{Result, bail};
use omnitrack_sim::motion::planned::{self, PlanRow, Planned};
use omnitrack_sim::{Scenario, TrajectorySpec};
use serde_json::json;

use crate::output::Staging;
use crate::plots::{self, Plot, Series};

/// Samples of the plan: one per millisecond, at most this many.
const MAX_ROWS: usize = 200_000;

/// What `omnitrack plan` says of a plan.
pub fn summary(s: &Scenario, p: &Planned, rows: &[PlanRow]) -> serde_json::Value {
    let peak = |f: &dyn Fn(&PlanRow) -> f64| rows.iter().map(f).fold(0.0, f64::max);
    json!({
        "scenario": s.name,
        "duration_s": p.duration_s(),
        "peak_speed_m_s": peak(&|r| r.reference.velocity_world.xy().norm()),
        "peak_rate_rad_s": peak(&|r| r.reference.velocity_world.z.abs()),
        "peak_accel_m_s2": peak(&|r| r.reference.accel_world.xy().norm()),
        "max_voltage_use": peak(&|r| r.voltage_use),
        "max_traction_use": peak(&|r| r.traction_use.iter().copied().fold(0.0, f64::max)),
        "voltage_limit_v": p.limits.voltage_limit_v,
        "margin": p.limits.margin,
        "samples": rows.len(),
        "sample_period_s": if rows.len() > 1 { rows[1].t_s - rows[0].t_s } else { 0.0 },
    })
}

/// Plans `s`'s trajectory and reports it: `plan.csv`, `plan.json` and plots into `out` when
/// given, the summary on stdout (JSON with `as_json`).
pub fn run(s: &Scenario, out: Option<&Path>, force: bool, as_json: bool) -> Result<()> {
    let TrajectorySpec::Planned(p) = &s.trajectory else {
        bail!(
            "scenario `{}`: its trajectory is not planned; give [trajectory] kind = \"point-to-point\" or \"path\" (configs/scenarios/p2p.toml, fig7_feasible.toml)",
            s.name
        );
    };
    let robot = s.controller.own_robot().unwrap_or(&s.robot);
    let duration = p.duration_s();
    let dt = (duration / MAX_ROWS as f64).max(1e-3);
    let rows = planned::audit(robot, p, duration, dt, p.limits)?;
    let summary = summary(s, p, &rows);
    if let Some(out) = out {
        let staging = Staging::begin(out, force)?;
        write_csv(&staging.path().join("plan.csv"), &rows)?;
        let mut figures = Vec::new();
        for plot in plan_plots(&s.name, p, &rows) {
            plots::write(&plot, staging.path())?;
            figures.push((plot.stem.clone(), plot.title.clone()));
        }
        std::fs::write(staging.path().join("report.html"), report_html(s, &summary, &figures))?;
        std::fs::write(staging.path().join("plan.json"), serde_json::to_string_pretty(&summary)? + "\n")?;
        staging.commit()?;
    }
    if as_json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {:.3} s, up to {:.3} m/s; voltage use up to {:.3}, traction use up to {:.3} of the limits less the {:.0} % margin{}",
            s.name,
            duration,
            summary["peak_speed_m_s"].as_f64().unwrap_or(0.0),
            summary["max_voltage_use"].as_f64().unwrap_or(0.0),
            summary["max_traction_use"].as_f64().unwrap_or(0.0),
            100.0 * p.limits.margin,
            out.map(|o| format!("; wrote {}", o.display())).unwrap_or_default()
        );
    }
    Ok(())
}

/// `report.html`: what was planned, the summary with units, the plots.
fn report_html(s: &Scenario, summary: &serde_json::Value, figures: &[(String, String)]) -> String {
    use crate::report::{esc, figures_html, page, summary_rows, table_html};
    let body = format!(
        "<p>{}</p>\n<p>The trajectory of <b>{}</b> planned by time-optimal scaling within the supply and the floor's grip \
         less a margin, on the controller's model; every sample audited (<a href=\"plan.csv\">plan.csv</a>, \
         <a href=\"plan.json\">plan.json</a>). A use of 1 is the limit less the margin.</p>\n{}{}",
        esc(&s.description),
        esc(&s.name),
        table_html(&summary_rows(summary)),
        figures_html(figures)
    );
    page(&format!("plan: {}", s.name), &body)
}

fn write_csv(path: &Path, rows: &[PlanRow]) -> Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    let n = rows.first().map_or(0, |r| r.voltages_v.len());
    let mut head = vec!["t", "x", "y", "theta", "xdot", "ydot", "thetadot", "xddot", "yddot", "thetaddot"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    head.extend((1..=n).map(|i| format!("u{i}")));
    head.extend((1..=n).map(|i| format!("traction_use{i}")));
    head.push("voltage_use".into());
    writeln!(w, "{}", head.join(","))?;
    for r in rows {
        let f = &r.reference;
        let mut cells: Vec<f64> = vec![r.t_s];
        cells.extend(f.pose_world.iter().chain(f.velocity_world.iter()).chain(f.accel_world.iter()));
        cells.extend(&r.voltages_v);
        cells.extend(&r.traction_use);
        cells.push(r.voltage_use);
        writeln!(w, "{}", cells.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","))?;
    }
    w.flush()?;
    Ok(())
}

fn plan_plots(name: &str, p: &Planned, rows: &[PlanRow]) -> Vec<Plot> {
    let t: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
    let line = |f: &dyn Fn(&PlanRow) -> f64| t.iter().copied().zip(rows.iter().map(f)).collect::<Vec<_>>();
    let (t0, t1) = (0.0, p.duration_s());
    let flat = |v: f64| vec![(t0, v), (t1, v)];
    let full = 1.0 / (1.0 - p.limits.margin);
    let n = rows.first().map_or(0, |r| r.voltages_v.len());
    let usable_v = (1.0 - p.limits.margin) * p.limits.voltage_limit_v;
    let mut voltages: Vec<Series> = (0..n).map(|i| Series::solid(format!("u{}", i + 1), line(&|r| r.voltages_v[i]), i % 7)).collect();
    voltages.push(Series::dashed(format!("+/-{} V supply", p.limits.voltage_limit_v), flat(p.limits.voltage_limit_v), 7));
    voltages.push(Series::dashed(String::new(), flat(-p.limits.voltage_limit_v), 7));
    voltages.push(Series::dashed(format!("+/-{usable_v:.1} V planned within"), flat(usable_v), 6));
    voltages.push(Series::dashed(String::new(), flat(-usable_v), 6));
    vec![
        Plot {
            stem: "plan_speed".into(),
            title: format!("{name}: planned speed"),
            x_label: "time t (s)".into(),
            y_label: "speed (m/s; rad/s for rotation)".into(),
            series: vec![
                Series::solid("|v| translation (m/s)", line(&|r| r.reference.velocity_world.xy().norm()), 0),
                Series::solid("omega (rad/s)", line(&|r| r.reference.velocity_world.z), 2),
            ],
            ..Default::default()
        },
        Plot {
            stem: "plan_limits".into(),
            title: format!("{name}: use of the limits (1 = the limit less the {:.0} % margin)", 100.0 * p.limits.margin),
            x_label: "time t (s)".into(),
            y_label: "use of the limit".into(),
            series: vec![
                Series::solid("voltage, worst wheel", line(&|r| r.voltage_use), 0),
                Series::solid("traction, worst wheel", line(&|r| r.traction_use.iter().copied().fold(0.0, f64::max)), 1),
                Series::dashed("planned within", flat(1.0), 6),
                Series::dashed("supply / grip", flat(full), 7),
            ],
            ..Default::default()
        },
        Plot {
            stem: "plan_voltages".into(),
            title: format!("{name}: wheel voltages of the plan (controller's model)"),
            x_label: "time t (s)".into(),
            y_label: "voltage (V)".into(),
            series: voltages,
            ..Default::default()
        },
        Plot {
            stem: "plan_path".into(),
            title: format!("{name}: planned path"),
            x_label: "x (m)".into(),
            y_label: "y (m)".into(),
            series: vec![Series::solid("plan", rows.iter().map(|r| (r.reference.pose_world.x, r.reference.pose_world.y)).collect(), 0)],
            equal_aspect: true,
            ..Default::default()
        },
    ]
}
