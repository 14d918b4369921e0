//! The standard plots of a run, drawn from its log, and several runs side by side.

use anyhow::{Result, anyhow};
use omnitrack_sim::Log;

use super::{Plot, Series};

fn col(log: &Log, name: &str) -> Result<Vec<f64>> {
    log.column(name).ok_or_else(|| anyhow!("the log has no column `{name}`"))
}

/// Values in thousandths (m to mm, rad to mrad): errors read as people write them.
fn milli(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x * 1e3).collect()
}

fn against(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    t.iter().copied().zip(v.iter().copied()).collect()
}

/// The standard plots of a run: velocity errors (cf. the paper's Fig. 5(a)), the X–Y path
/// (Fig. 5(b)), tracking errors and voltages; for a run that `follows_reference` not (an
/// open-loop schedule), velocities, path and displacement from the start instead of errors.
pub fn standard(log: &Log, scenario: &str, wheels: usize, limit_v: f64, follows_reference: bool) -> Result<Vec<Plot>> {
    let t = col(log, "t")?;
    let mut plots = if follows_reference { tracking(log, &t, scenario)? } else { open_loop(log, &t, scenario)? };
    plots.push(voltages(log, &t, scenario, wheels, limit_v)?);
    if log.column("x_hat").is_some() {
        plots.extend(estimate(log, &t, scenario)?);
    }
    if log.column("slip1").is_some() {
        plots.extend(per_wheel(log, &t, scenario, wheels)?);
    }
    // where a wheel first meets an obstacle, on every plot against time
    if let Some(t_hit) = omnitrack_sim::first_obstacle_contact(log, wheels) {
        for p in plots.iter_mut().filter(|p| p.x_label.starts_with("time")) {
            p.marks.push((t_hit, format!("a wheel meets the obstacle ({t_hit:.3} s)")));
        }
    }
    Ok(plots)
}

/// `a − b`, column by column.
fn diff(log: &Log, a: &str, b: &str) -> Result<Vec<f64>> {
    Ok(col(log, a)?.iter().zip(col(log, b)?).map(|(x, y)| x - y).collect())
}

/// A run that follows no reference (an open-loop schedule): what the body did, and how far
/// it went.
fn open_loop(log: &Log, t: &[f64], scenario: &str) -> Result<Vec<Plot>> {
    let mut plots = Vec::new();
    // an open-loop schedule follows no reference: what the body did, and how far it went
    let from_start = |c: &str| -> Result<Vec<f64>> {
        let v = col(log, c)?;
        let v0 = v.first().copied().unwrap_or(0.0);
        Ok(v.iter().map(|x| x - v0).collect())
    };
    plots.push(Plot {
        stem: "velocities".into(),
        title: format!("{scenario}: body velocities"),
        x_label: "time t (s)".into(),
        y_label: "V (m/s; rad/s for omega)".into(),
        series: vec![
            Series::solid("V_x (m/s)", against(t, &col(log, "vx")?), 0),
            Series::solid("V_y (m/s)", against(t, &col(log, "vy")?), 1),
            Series::solid("omega (rad/s)", against(t, &col(log, "omega")?), 2),
        ],
        ..Default::default()
    });
    plots.push(Plot {
        stem: "path".into(),
        title: format!("{scenario}: path in the X-Y plane"),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        series: vec![Series::solid("robot", against(&col(log, "x")?, &col(log, "y")?), 0)],
        equal_aspect: true,
        ..Default::default()
    });
    plots.push(Plot {
        stem: "displacement".into(),
        title: format!("{scenario}: displacement from the start, world frame"),
        x_label: "time t (s)".into(),
        y_label: "displacement (m; rad for theta)".into(),
        series: vec![
            Series::solid("x - x(0) (m)", against(t, &from_start("x")?), 0),
            Series::solid("y - y(0) (m)", against(t, &from_start("y")?), 1),
            Series::solid("theta - theta(0) (rad)", against(t, &from_start("theta")?), 2),
        ],
        ..Default::default()
    });
    Ok(plots)
}

/// A run that follows a reference: velocity errors (cf. the paper's Fig. 5(a)), the X–Y path
/// (Fig. 5(b)) and the tracking errors.
fn tracking(log: &Log, t: &[f64], scenario: &str) -> Result<Vec<Plot>> {
    let diff = |a: &str, b: &str| diff(log, a, b);
    let mut plots = Vec::new();
    plots.push(Plot {
        stem: "velocity_errors".into(),
        title: format!("{scenario}: velocity errors, body frame{}", if scenario.starts_with("fig5") { " (cf. Fig. 5a)" } else { "" }),
        x_label: "time t (s)".into(),
        y_label: "V - V_d  (m/s; rad/s for omega)".into(),
        series: vec![
            Series::solid("V_x - V_x,d (m/s)", against(t, &diff("vx", "vx_d")?), 0),
            Series::solid("V_y - V_y,d (m/s)", against(t, &diff("vy", "vy_d")?), 1),
            Series::solid("omega - omega_d (rad/s)", against(t, &diff("omega", "omega_d")?), 2),
        ],
        ..Default::default()
    });
    plots.push(Plot {
        stem: "path".into(),
        title: format!("{scenario}: path in the X-Y plane{}", if scenario.starts_with("fig5") { " (cf. Fig. 5b)" } else { "" }),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        series: vec![
            Series::solid("robot", against(&col(log, "x")?, &col(log, "y")?), 0),
            Series::dashed("desired", against(&col(log, "x_d")?, &col(log, "y_d")?), 1),
        ],
        equal_aspect: true,
        ..Default::default()
    });
    plots.push(Plot {
        stem: "tracking_errors".into(),
        title: format!("{scenario}: tracking error e = X - X_d, world frame"),
        x_label: "time t (s)".into(),
        y_label: "error (mm; mrad for theta)".into(),
        series: vec![
            Series::solid("e_x (mm)", against(t, &milli(&col(log, "ex")?)), 0),
            Series::solid("e_y (mm)", against(t, &milli(&col(log, "ey")?)), 1),
            Series::solid("e_theta (mrad)", against(t, &milli(&col(log, "etheta")?)), 2),
        ],
        ..Default::default()
    });
    Ok(plots)
}

/// The motor voltages, with the limit dashed.
fn voltages(log: &Log, t: &[f64], scenario: &str, wheels: usize, limit_v: f64) -> Result<Plot> {
    let mut series: Vec<Series> =
        (1..=wheels).map(|i| Ok(Series::solid(format!("u{i}"), against(t, &col(log, &format!("u{i}"))?), i - 1))).collect::<Result<_>>()?;
    // a limit far past any supply (1e307 V) is drawn as none: it would flatten the voltages
    if limit_v.is_finite() && limit_v <= 1e6 {
        let (a, b) = (t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(1.0));
        series.push(Series::dashed(format!("+/-{limit_v} V limit"), vec![(a, limit_v), (b, limit_v)], 7));
        series.push(Series::dashed(String::new(), vec![(a, -limit_v), (b, -limit_v)], 7));
    }
    Ok(Plot {
        stem: "voltages".into(),
        title: format!("{scenario}: motor voltages"),
        x_label: "time t (s)".into(),
        y_label: "armature voltage u (V)".into(),
        series,
        ..Default::default()
    })
}

/// The estimate against the truth, and odometry's slip signal.
fn estimate(log: &Log, t: &[f64], scenario: &str) -> Result<Vec<Plot>> {
    let diff = |a: &str, b: &str| diff(log, a, b);
    let mut plots = Vec::new();
    plots.push(Plot {
        stem: "estimate_error".into(),
        title: format!("{scenario}: estimate minus truth, world frame"),
        x_label: "time t (s)".into(),
        y_label: "estimate error (mm; mrad for theta)".into(),
        series: vec![
            Series::solid("x_hat - x (mm)", against(t, &milli(&diff("x_hat", "x")?)), 0),
            Series::solid("y_hat - y (mm)", against(t, &milli(&diff("y_hat", "y")?)), 1),
            Series::solid("theta_hat - theta (mrad)", against(t, &milli(&diff("theta_hat", "theta")?)), 2),
        ],
        ..Default::default()
    });
    plots.push(Plot {
        stem: "slip_signal".into(),
        title: format!("{scenario}: odometry slip signal (least-squares residual)"),
        x_label: "time t (s)".into(),
        y_label: "residual |V_w - J J+ V_w| (m/s)".into(),
        series: vec![Series::solid("slip signal", against(t, &col(log, "slip_signal")?), 0)],
        ..Default::default()
    });
    Ok(plots)
}

/// Each wheel's slip, traction use and load.
fn per_wheel(log: &Log, t: &[f64], scenario: &str, wheels: usize) -> Result<Vec<Plot>> {
    let mut plots = Vec::new();
    let per_wheel = |prefix: &str| -> Result<Vec<Series>> {
        (1..=wheels).map(|i| Ok(Series::solid(format!("wheel {i}"), against(t, &col(log, &format!("{prefix}{i}"))?), i - 1))).collect()
    };
    for (stem, title, label, prefix) in [
        ("wheel_slip", "longitudinal slip s = v_d - R w", "slip s (m/s)", "slip"),
        ("traction_use", "traction use |f| / (mu N)", "traction use (1 = at the friction limit)", "traction_use"),
        ("wheel_loads", "normal loads", "normal load N (N)", "load"),
    ] {
        plots.push(Plot {
            stem: stem.into(),
            title: format!("{scenario}: {title}"),
            x_label: "time t (s)".into(),
            y_label: label.into(),
            series: per_wheel(prefix)?,
            ..Default::default()
        });
    }
    Ok(plots)
}

/// Several runs of one experiment side by side: x(t), y(t) and heading (cf. the paper's
/// Fig. 7), the desired values dashed.
pub fn comparison(runs: &[(String, &Log)], scenario: &str) -> Result<Vec<Plot>> {
    let mut plots = Vec::new();
    for (stem, what, col_name, desired, unit) in [
        ("x_t", "x position", "x", "x_d", "m"),
        ("y_t", "y position (lateral)", "y", "y_d", "m"),
        ("heading_t", "heading", "theta", "theta_d", "rad"),
    ] {
        let mut series = Vec::new();
        for (k, (label, log)) in runs.iter().enumerate() {
            let t = col(log, "t")?;
            series.push(Series::solid(label.clone(), against(&t, &col(log, col_name)?), k));
        }
        if let Some((_, log)) = runs.first() {
            let t = col(log, "t")?;
            series.push(Series::dashed("desired", against(&t, &col(log, desired)?), 7));
        }
        plots.push(Plot {
            stem: stem.into(),
            title: format!("{scenario}: {what}"),
            x_label: "time t (s)".into(),
            y_label: format!("{col_name} ({unit})"),
            series,
            ..Default::default()
        });
    }
    Ok(plots)
}
