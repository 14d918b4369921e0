//! `omnitrack experiment sysid` (a scenario that excites a robot for identification) and
//! `omnitrack identify` (its model from what the sensors measured).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use omnitrack_core::ModelVariant;
use omnitrack_sim::record::measurements::MeasurementLog;
use omnitrack_sim::spec::controller::{ControllerKind, ControllerTable, SegmentTable};
use omnitrack_sim::spec::experiment;
use omnitrack_sim::spec::plant::{PlantKind, PlantTable};
use omnitrack_sim::spec::trajectory::TrajectoryTable;
use omnitrack_sim::{FeedbackSpec, RobotSpec, SensorConfig};
use serde_json::json;

use crate::config;
use crate::output::Staging;

/// The sysid scenario for `robot_path` within `limit_v` and `room_m`, as TOML text (its robot
/// referenced as `robot.toml` beside it).
pub fn sysid_scenario(robot: &RobotSpec, limit_v: f64, room_m: f64, grip_mu: Option<f64>, seed: u64) -> Result<String> {
    if !(limit_v.is_finite() && limit_v > 0.0 && limit_v <= 1e4) {
        bail!("--voltage-limit-v {limit_v}: must be a finite number in (0, 1e4] V");
    }
    if !(room_m.is_finite() && (0.2..=1e3).contains(&room_m)) {
        bail!("--room-m {room_m}: must be a finite number in [0.2, 1000] m");
    }
    if let Some(mu) = grip_mu
        && !(mu.is_finite() && (0.01..=10.0).contains(&mu))
    {
        bail!("--grip-mu {mu}: must be a finite number in [0.01, 10]");
    }
    let segs = experiment::sysid(robot, limit_v, room_m, grip_mu)?;
    // voltages to 0.1 mV and the duration to 1 ms, as the file has always given them; times as
    // they are (rounding could put a segment before the previous one's ramp end)
    // (an integer over 10^k: the float the file's digits have always read as)
    let round = |v: f64, per_unit: f64| (v * per_unit).round() / per_unit;
    let segment =
        segs.iter().map(|s| SegmentTable { at_s: s.at_s, u_v: s.u_v.iter().map(|&v| round(v, 1e4)).collect(), ramp_s: s.ramp_s }).collect();
    let controller =
        ControllerTable { kind: ControllerKind::OpenLoop, period_s: 0.001, voltage_limit_v: limit_v, segment, ..Default::default() };
    // the floor and contact from the robot's [contact] table, where it has one
    let plant = match robot.contact {
        Some(_) => PlantTable { kind: PlantKind::Slipping, ..Default::default() },
        None => PlantTable { kind: PlantKind::Model, model: Some(ModelVariant::Consistent), ..Default::default() },
    };
    // the sensors whose measurements are identified from
    let sensors = omnitrack_sim::sensing::spec::example_sensors(seed);
    let feedback =
        FeedbackSpec::Odometry { sensors: SensorConfig { pose: None, ..sensors }, slip_threshold_m_s: 0.05, compensate_slip: false };
    /// The scenario file, as `omnitrack run` reads it.
    #[derive(serde::Serialize)]
    struct SysidFile {
        name: &'static str,
        description: &'static str,
        robot: &'static str,
        duration_s: f64,
        trajectory: TrajectoryTable,
        controller: ControllerTable,
        plant: PlantTable,
        feedback: FeedbackSpec,
    }
    let file = SysidFile {
        name: "sysid",
        description: "identification experiment: steps, coast-downs and ramps along x, y and rotation",
        robot: "robot.toml",
        duration_s: round(experiment::duration_s(&segs), 1e3),
        // an open loop follows no reference; this one only anchors the error figures
        trajectory: TrajectoryTable::line(0.0, 0.0, 0.0),
        controller,
        plant,
        feedback,
    };
    let mut t = String::new();
    writeln!(t, "# System identification for `{}`: open-loop steps, coast-downs and slow ramps along x, y and", robot.name)?;
    writeln!(t, "# rotation, both signs, then translation and rotation together (omnitrack_sim::spec::experiment).")?;
    writeln!(t, "# Sized to {limit_v} V and {room_m} m of free floor. `omnitrack run` writes what the sensors")?;
    writeln!(t, "# produced to measurements.csv; `omnitrack identify measurements.csv --robot robot.toml --out DIR`")?;
    writeln!(t, "# fits the model. On a real robot: run it through the bridge with --record (docs/IDENTIFICATION.md).")?;
    writeln!(t, "# The trajectory only anchors the error figures (an open loop follows none); the plant is the")?;
    writeln!(t, "# slipping one where the robot has a [contact] table; the sensors are what is identified from.\n")?;
    t.push_str(&toml::to_string(&file).context("writing the sysid scenario")?);
    Ok(t)
}

/// `omnitrack experiment sysid ROBOT --out DIR`.
pub fn experiment_sysid(robot_path: &Path, out: &Path, force: bool, limit_v: f64, room_m: f64, grip_mu: Option<f64>) -> Result<()> {
    let robot = config::load_robot(robot_path)?;
    let text = sysid_scenario(&robot, limit_v, room_m, grip_mu, 1)?;
    let staging = Staging::begin(out, force)?;
    std::fs::write(staging.path().join("sysid.toml"), &text)?;
    std::fs::copy(robot_path, staging.path().join("robot.toml")).with_context(|| format!("copying {}", robot_path.display()))?;
    staging.commit()?;
    println!("wrote {}/sysid.toml (and robot.toml); run it: omnitrack run {}/sysid.toml --out DIR", out.display(), out.display());
    Ok(())
}

/// A matrix as rows.
fn rows(m: &omnitrack_core::nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect()).collect()
}

/// `text` (a robot file) with `section.key` (or another key of the same field in that
/// section, as the file spells it) set to `value_si`, in the file's unit; comments kept.
fn set_key(text: &str, field: &str, value_si: f64) -> Result<String> {
    let keys: Vec<&config::robot::RobotKey> = config::robot::ROBOT_KEYS.iter().filter(|k| k.field == field).collect();
    let mut section = String::new();
    let mut out = String::with_capacity(text.len());
    let mut done = false;
    for line in text.lines() {
        let trimmed = line.trim_start();
        if trimmed.starts_with('[') {
            section = trimmed.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
        let hit = keys.iter().find(|k| {
            let (sec, name) = k.key.split_once('.').unwrap_or(("", k.key));
            sec == section && trimmed.starts_with(name) && trimmed[name.len()..].trim_start().starts_with('=')
        });
        match hit {
            Some(k) if !done => {
                let (lhs, rest) = line.split_once('=').expect("a key line");
                let comment = rest.find('#').map(|i| &rest[i..]).unwrap_or("");
                let value = value_si / k.si_per_unit;
                out.push_str(&format!("{lhs}= {value:.6}{}{comment}\n", if comment.is_empty() { "" } else { "   " }));
                done = true;
            }
            _ => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    if !done {
        bail!("the guess robot file has no key for `{field}` to set");
    }
    Ok(out)
}

/// The largest measurements file read, bytes: an hour at 1 kHz is about 200 MB.
pub const MAX_LOG_BYTES: u64 = 512 << 20;

/// A measurements file's text, refused past [`MAX_LOG_BYTES`] without reading it all
/// (`/dev/zero` or `/dev/urandom` once read until memory ran out) and when it is not UTF-8.
fn read_log(path: &Path) -> Result<String> {
    use std::io::Read as _;
    let f = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let kind = f.metadata().with_context(|| format!("reading {}", path.display()))?.file_type();
    if kind.is_dir() || (!kind.is_file() && !kind.is_fifo_like()) {
        bail!("{}: not a file of measurements (a device or a folder)", path.display());
    }
    let mut bytes = Vec::new();
    f.take(MAX_LOG_BYTES + 1).read_to_end(&mut bytes).with_context(|| format!("reading {}", path.display()))?;
    if bytes.len() as u64 > MAX_LOG_BYTES {
        bail!("{}: larger than {} MiB: not a measurements file (split a longer log into several)", path.display(), MAX_LOG_BYTES >> 20);
    }
    // a byte-order mark is not part of the header
    let text = String::from_utf8(bytes)
        .map_err(|e| anyhow::anyhow!("{}: not UTF-8 text (byte {})", path.display(), e.utf8_error().valid_up_to()))?;
    Ok(text.strip_prefix('\u{feff}').map(str::to_string).unwrap_or(text))
}

/// Pipes and sockets are read like files (a log streamed from a process); devices are not.
trait FifoLike {
    fn is_fifo_like(&self) -> bool;
}

impl FifoLike for std::fs::FileType {
    #[cfg(unix)]
    fn is_fifo_like(&self) -> bool {
        use std::os::unix::fs::FileTypeExt as _;
        self.is_fifo() || self.is_socket()
    }
    #[cfg(not(unix))]
    fn is_fifo_like(&self) -> bool {
        false
    }
}

/// What `identify` is told about the fit.
#[derive(Debug, Clone, Copy, Default)]
pub struct Fit<'a> {
    /// `body.mass_kg=VALUE`, if a quantity is fixed.
    pub fix: Option<&'a str>,
    /// Counts per wheel revolution, for logs of encoder counts.
    pub counts_per_wheel_rev: Option<f64>,
    /// Write the fit even when its held-out R² is below [`MIN_R2`].
    pub accept_poor_fit: bool,
    /// The robot's sample period, s, if known: every log's median stamp step must agree.
    pub sample_period_s: Option<f64>,
}

/// How far a log's median stamp step may be from the robot's sample period.
const PERIOD_TOLERANCE: f64 = 0.02;

/// Refuses a log whose median stamp step is not the robot's sample period.
fn check_period(log: &MeasurementLog, file: &Path, period_s: f64) -> Result<()> {
    if !(period_s.is_finite() && period_s > 0.0 && period_s <= 10.0) {
        bail!("--sample-period-s {period_s}: must be a finite number in (0, 10] s");
    }
    let mut dt: Vec<f64> = log.t_s.windows(2).map(|w| w[1] - w[0]).collect();
    if dt.is_empty() {
        return Ok(());
    }
    dt.sort_by(f64::total_cmp);
    let median = dt[dt.len() / 2];
    if (median / period_s - 1.0).abs() > PERIOD_TOLERANCE {
        bail!(
            "{}: its stamps step by {median:.6} s (median) where the robot samples every {period_s} s (--sample-period-s); a log written at one rate and stamped at another would be fitted {:.2} times too fast or slow. Fix the stamps, or give the period the log was written at",
            file.display(),
            period_s / median
        );
    }
    Ok(())
}

/// A fit that is the robot file's model sped up or slowed down throughout (every entry of
/// `G⁻¹E` and `G⁻¹H'` that matters at least 1.43 times the guess's, or every one at most 0.7
/// times) is what wrong stamps give: a log written at 500 Hz but stamped for 1 kHz fits twice
/// the rates. The geometric mean of the ratios, when it is so.
pub fn uniform_time_scale(fit: (&[Vec<f64>], &[Vec<f64>]), guess: (&[Vec<f64>], &[Vec<f64>])) -> Option<f64> {
    let pairs: Vec<(f64, f64)> = fit
        .0
        .iter()
        .flatten()
        .zip(guess.0.iter().flatten())
        .chain(fit.1.iter().flatten().zip(guess.1.iter().flatten()))
        .map(|(a, b)| (*a, *b))
        .collect();
    let scale = pairs.iter().fold(0.0_f64, |m, (_, g)| m.max(g.abs()));
    // the entries that matter (the small ones are noise on both sides), as ratios
    let ratios: Vec<f64> = pairs.into_iter().filter(|(_, g)| g.abs() > 0.01 * scale).map(|(f, g)| f / g).collect();
    if ratios.is_empty() || ratios.iter().any(|r| !r.is_finite() || *r <= 0.0) {
        return None;
    }
    let k = (ratios.iter().map(|r| r.ln()).sum::<f64>() / ratios.len() as f64).exp();
    let fast = ratios.iter().all(|&r| r >= 1.0 / 0.7);
    let slow = ratios.iter().all(|&r| r <= 0.7);
    (fast || slow).then_some(k)
}

/// The held-out R² below which a fit is refused: the model did not explain the log (a time
/// axis stretched or paused, the wrong log for the robot); the shipped experiment gives 0.99.
pub const MIN_R2: f64 = 0.9;

/// `omnitrack identify FILES --robot GUESS --out DIR`; `fit.fix`: `body.mass_kg=VALUE`, for the
/// physical parameters and `DIR/robot.toml`; `fit.counts_per_wheel_rev` for files of counts. A
/// fit whose held-out R² is below [`MIN_R2`] is refused unless `fit.accept_poor_fit`.
pub fn run(files: &[std::path::PathBuf], robot_path: &Path, out: Option<&Path>, force: bool, as_json: bool, fit: &Fit<'_>) -> Result<()> {
    if files.is_empty() {
        bail!("give at least one measurements file");
    }
    let robot = config::load_robot(robot_path)?;
    let logs = read_logs(files, fit)?;
    let mass = fixed_mass(fit.fix)?;
    let found = omnitrack_sim::identify::identify_robot(&robot, &logs, mass)?;
    let id = &found.identified;
    let worst = id.r2_holdout.iter().copied().fold(f64::INFINITY, f64::min);
    if (worst.is_nan() || worst < MIN_R2) && !fit.accept_poor_fit {
        bail!(
            "the fit does not hold up: held-out R^2 x {:.3}, y {:.3}, theta {:.3} (at least {MIN_R2} is needed); a time axis stretched or paused, a sample rate that disagrees with the stamps, or a log of another robot would do this. Nothing was written; give --accept-poor-fit to write it anyway",
            id.r2_holdout[0],
            id.r2_holdout[1],
            id.r2_holdout[2]
        );
    }
    let summary = summary_json(&robot, files, &found)?;
    if let Some(out) = out {
        write_identification(out, force, &summary, &robot, robot_path, files, &found)?;
    }
    if as_json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_identification(&found);
    }
    Ok(())
}

/// The measurements files, read and checked against `fit`'s counts and period.
fn read_logs(files: &[std::path::PathBuf], fit: &Fit<'_>) -> Result<Vec<MeasurementLog>> {
    let mut logs = Vec::new();
    for f in files {
        let text = read_log(f)?;
        let log = MeasurementLog::parse_counts(&text, &f.display().to_string(), fit.counts_per_wheel_rev)?;
        if let Some(p) = fit.sample_period_s {
            check_period(&log, f, p)?;
        }
        logs.push(log);
    }
    Ok(logs)
}

/// The mass `--fix body.mass_kg=VALUE` gives, kg.
fn fixed_mass(fix: Option<&str>) -> Result<Option<f64>> {
    Ok(match fix {
        None => None,
        Some(f) => {
            let Some(v) = f.strip_prefix("body.mass_kg=") else {
                bail!("--fix {f}: only body.mass_kg=VALUE can be fixed so far (the one quantity voltages and motion cannot show)");
            };
            let m: f64 = v.trim().parse().map_err(|_| anyhow::anyhow!("--fix body.mass_kg={v}: not a number"))?;
            if !(m.is_finite() && m > 0.0 && m <= 1e4) {
                bail!("--fix body.mass_kg={v}: must be a finite number in (0, 1e4] kg");
            }
            Some(m)
        }
    })
}

/// identification.json: the fit, its uncertainty, the creep, the traction test and the
/// physical parameters; with the guess's matrices and, when the fit is the guess run faster or
/// slower throughout, the warning (also said on stderr).
fn summary_json(
    robot: &RobotSpec,
    files: &[std::path::PathBuf],
    found: &omnitrack_sim::identify::Identification,
) -> Result<serde_json::Value> {
    let (id, phys, traction, assumed_mu) = (&found.identified, &found.physical, &found.traction, found.assumed_mu);
    let broke_away = traction.as_ref().is_some_and(|t| t.broke_away);
    let guess = omnitrack_sim::with_wheel_count!(robot.wheel_count(), guess_matrices(robot), n => bail!("{n} wheels"))?;
    let dm = |m: &omnitrack_core::nalgebra::Matrix3<f64>| omnitrack_core::nalgebra::DMatrix::from_fn(3, 3, |r, c| m[(r, c)]);
    let time_scale = uniform_time_scale((&rows(&dm(&id.g_inv_e)), &rows(&id.g_inv_h)), (&guess.0, &guess.1));
    let time_scale_warning = time_scale.map(|k| {
        format!(
            "warning: the fit is the robot file's model run {k:.2} times as fast throughout (every entry of G^-1 E and G^-1 H' at least 1.43 times the guess's, or every one at most 0.7 times; the geometric mean): that is what stamps at the wrong rate give (a log written at 500 Hz stamped for 1 kHz fits 2.00). Check the log's sample period (--sample-period-s refuses a mismatch); if the stamps are right, the robot file is far off"
        )
    });
    if let Some(w) = &time_scale_warning {
        eprintln!("{w}");
    }
    Ok(json!({
        "robot_guess": robot.name,
        "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
        "G_inv_E": rows(&dm(&id.g_inv_e)),
        "G_inv_E_std": rows(&dm(&id.g_inv_e_std)),
        "G_inv_H_prime": rows(&id.g_inv_h),
        "G_inv_H_prime_std": rows(&id.g_inv_h_std),
        "coriolis_m_G_inv_xy": id.coriolis.map(|k| (0..3).map(|r| vec![k[(r, 0)], k[(r, 1)]]).collect::<Vec<_>>()),
        "r2_holdout": {"x": id.r2_holdout[0], "y": id.r2_holdout[1], "theta": id.r2_holdout[2]},
        "windows": {"fitted": id.windows.0, "held_out": id.windows.1, "left_out_for_slip": id.windows.2},
        "creep": {
            "k_m_s": id.creep_m_s,
            "slip_speed_m_s": id.slip_speed_m_s.filter(|_| broke_away),
            "floor_mu_assumed": assumed_mu.filter(|_| !broke_away),
            "law": match (broke_away, id.slip_speed_m_s.is_some()) {
                (true, _) => "the guess's slip law at the traction test's floor mu",
                (false, true) => "the guess's slip law at floor_mu_assumed: the guess's [contact] floor_mu, or the traction test's lower bound if higher (no wheel broke away)",
                (false, false) => "linear: s = k f / N",
            },
            "at_bound": id.creep_at_bound,
            "note": "the rims run ahead of the floor by k f / N at hub force f and wheel load N; the fit takes it out of the wheels' twist",
        },
        "per_wheel": id.per_wheel.iter().map(|(ku, ch)| json!({"force_per_volt_n_per_v": ku, "damping_n_s_per_m": ch})).collect::<Vec<_>>(),
        "guess": {"G_inv_E": guess.0, "G_inv_H_prime": guess.1},
        "time_scale_warning": time_scale_warning,
        "traction": traction.as_ref().map(|t| json!({
            "floor_mu": t.mu,
            "per_wheel": t.per_wheel,
            "broke_away": t.broke_away,
            "rows": t.rows,
            "note": if t.broke_away { "the wheels broke away: floor_mu is the floor's" } else { "no wheel broke away: the floor's mu is at least floor_mu" },
        })),
        "physical": phys.map(|p| json!({
            "mass_kg": p.mass_kg,
            "inertia_kg_m2": p.inertia_kg_m2,
            "rotor_inertia_kg_m2": p.rotor_inertia_kg_m2,
            "torque_constant_nm_per_a": p.torque_constant_nm_per_a,
            "armature_resistance_ohm": robot.params.armature_resistance,
            "back_emf_constant_v_s_per_rad": robot.params.back_emf_constant,
            "mu_t": p.hub_friction,
            "mu_f": p.roller_friction,
            "misfit": p.misfit,
            "kept_from_the_guess": ["armature_resistance_ohm", "back_emf_constant", "rotor_inertia", "geometry", "contact, but floor_mu and slip_speed_m_s when the wheels broke away"],
        })),
    }))
}

/// `out`: identification.json, its plot and report; with the physical parameters, the robot
/// file with them written in (and read back, as every command will).
fn write_identification(
    out: &Path,
    force: bool,
    summary: &serde_json::Value,
    robot: &RobotSpec,
    robot_path: &Path,
    files: &[std::path::PathBuf],
    found: &omnitrack_sim::identify::Identification,
) -> Result<()> {
    let (id, phys, traction) = (&found.identified, &found.physical, &found.traction);
    let staging = Staging::begin(out, force)?;
    std::fs::write(staging.path().join("identification.json"), serde_json::to_string_pretty(summary)? + "\n")?;
    let plot = ratio_plot(summary);
    crate::plots::write(&plot, staging.path())?;
    std::fs::write(staging.path().join("report.html"), report_html(summary, &plot.stem, &plot.title))?;
    if let Some(p) = &phys {
        let mut text = std::fs::read_to_string(robot_path).with_context(|| format!("reading {}", robot_path.display()))?;
        for (field, v) in [
            ("mass", p.mass_kg),
            ("inertia_z", p.inertia_kg_m2),
            ("torque_constant", p.torque_constant_nm_per_a),
            ("hub_friction", p.hub_friction),
            ("roller_friction", p.roller_friction),
        ] {
            text = set_key(&text, field, v)?;
        }
        if let Some(t) = traction.as_ref().filter(|t| t.broke_away && robot.contact.is_some()) {
            text = set_key(&text, "floor_mu", t.mu)?;
            if let Some(vs) = id.slip_speed_m_s.filter(|v| (1e-6..=10.0).contains(v)) {
                text = set_key(&text, "slip_speed_m_s", vs)?;
            }
        }
        let header = format!(
            "# Identified by `omnitrack identify` from {} (mass fixed at {} kg; armature resistance, back-EMF\n# constant, rotor inertia, geometry and the rest of [contact] kept from {}).\n",
            files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", "),
            p.mass_kg,
            robot_path.display()
        );
        let written = staging.path().join("robot.toml");
        std::fs::write(&written, header + &text)?;
        // every command must accept it
        config::load_robot(&written).with_context(|| "the identified robot file does not read back")?;
    }
    staging.commit()?;
    Ok(())
}

/// The fit on stdout, for a reader.
fn print_identification(found: &omnitrack_sim::identify::Identification) {
    let (id, traction) = (&found.identified, &found.traction);
    println!(
        "identified from {} windows ({} held out, {} left out for slip); held-out R^2 x {:.4}, y {:.4}, theta {:.4}",
        id.windows.0, id.windows.1, id.windows.2, id.r2_holdout[0], id.r2_holdout[1], id.r2_holdout[2]
    );
    println!("G^-1 E (1/s):");
    for r in 0..3 {
        println!("  {}", (0..3).map(|c| format!("{:>10.4} +- {:<8.4}", id.g_inv_e[(r, c)], id.g_inv_e_std[(r, c)])).collect::<String>());
    }
    if let Some(t) = &traction {
        println!(
            "floor mu from the traction test ({} rows): {:.3}{}",
            t.rows,
            t.mu,
            if t.broke_away { "" } else { " at least (no wheel broke away)" }
        );
    }
    println!("G^-1 H' (per V):");
    for r in 0..3 {
        println!(
            "  {}",
            (0..id.g_inv_h.ncols()).map(|c| format!("{:>10.5} +- {:<8.5}", id.g_inv_h[(r, c)], id.g_inv_h_std[(r, c)])).collect::<String>()
        );
    }
}

type Rows = Vec<Vec<f64>>;

/// A summary's matrix by name, as rows.
fn matrix(v: &serde_json::Value) -> Rows {
    v.as_array().map_or_else(Vec::new, |r| {
        r.iter().map(|row| row.as_array().map_or_else(Vec::new, |c| c.iter().filter_map(|x| x.as_f64()).collect())).collect()
    })
}

/// The fitted matrices' entries over the robot file's (each nonzero entry of the guess): how far
/// the file was from the robot, entry by entry.
fn ratio_plot(summary: &serde_json::Value) -> crate::plots::Plot {
    use crate::plots::{Plot, Series, Stroke};
    let mut names = Vec::new();
    let mut pts = Vec::new();
    for (key, short) in [("G_inv_E", "G^-1 E"), ("G_inv_H_prime", "G^-1 H'")] {
        let (fit, guess) = (matrix(&summary[key]), matrix(&summary["guess"][key]));
        let big = guess.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for (r, (f, g)) in fit.iter().zip(&guess).enumerate() {
            for (c, (a, b)) in f.iter().zip(g).enumerate() {
                if b.abs() > 1e-6 * big {
                    names.push(format!("{short} [{},{}]", r + 1, c + 1));
                    pts.push(a / b);
                }
            }
        }
    }
    let n = names.len();
    let points: Vec<(f64, f64)> = pts.iter().enumerate().map(|(i, &x)| (x, (n - 1 - i) as f64)).collect();
    let ones = vec![(1.0, -0.5), (1.0, n as f64 - 0.5)];
    Plot {
        stem: "fit_over_guess".into(),
        title: "identified over the robot file's model, entry by entry".into(),
        x_label: "identified / robot file (1 = as the file says)".into(),
        y_label: "entry (row, column)".into(),
        series: vec![
            Series { name: "identified / file".into(), points, stroke: Stroke::Markers, color: 0 },
            Series::dashed("the file's value", ones, 7),
        ],
        y_categories: names.into_iter().rev().collect(),
        ..Default::default()
    }
}

/// `report.html` of an identification: the fit's quality, the matrices against the robot
/// file's, what it found of the robot, every warning.
fn report_html(summary: &serde_json::Value, stem: &str, title: &str) -> String {
    use crate::report::{esc, figures_html, page, sig4, summary_rows, table_html};
    let mut h = format!(
        "<p>Fitted from {} against the guess <b>{}</b>; all figures in <a href=\"identification.json\">identification.json</a>.</p>\n",
        summary["files"].as_array().map_or(String::new(), |f| f
            .iter()
            .filter_map(|x| x.as_str())
            .map(|x| format!("<code>{}</code>", esc(x)))
            .collect::<Vec<_>>()
            .join(", ")),
        esc(summary["robot_guess"].as_str().unwrap_or(""))
    );
    if let Some(w) = summary["time_scale_warning"].as_str() {
        let _ = writeln!(h, "<p class=\"warn\">{}</p>", esc(w));
    }
    let r2 = &summary["r2_holdout"];
    let w = &summary["windows"];
    h.push_str("<h2>How well the fit predicts windows it did not see</h2>\n");
    h.push_str(&table_html(&[
        ("held-out R² of x".into(), sig4(r2["x"].as_f64().unwrap_or(f64::NAN))),
        ("held-out R² of y".into(), sig4(r2["y"].as_f64().unwrap_or(f64::NAN))),
        ("held-out R² of theta".into(), sig4(r2["theta"].as_f64().unwrap_or(f64::NAN))),
        ("windows fitted".into(), w["fitted"].to_string()),
        ("windows held out".into(), w["held_out"].to_string()),
        ("windows left out for slip".into(), w["left_out_for_slip"].to_string()),
    ]));
    for (key, name, unit) in [("G_inv_E", "G<sup>-1</sup> E", "1/s"), ("G_inv_H_prime", "G<sup>-1</sup> H'", "per V")] {
        let (fit, sd, guess) = (matrix(&summary[key]), matrix(&summary[format!("{key}_std")]), matrix(&summary["guess"][key]));
        let _ = writeln!(h, "<h2>{name} ({unit}): identified ± one standard deviation (the robot file's)</h2>\n<table>");
        // the file's round-off residue (1e-16 of the diagonal) is a zero
        let big = guess.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        let guess: Rows = guess.iter().map(|r| r.iter().map(|&x| if x.abs() < 1e-12 * big { 0.0 } else { x }).collect()).collect();
        for (r, row) in fit.iter().enumerate() {
            h.push_str("<tr>");
            for (c, a) in row.iter().enumerate() {
                let at = |m: &Rows| m.get(r).and_then(|x| x.get(c)).copied().unwrap_or(f64::NAN);
                let _ = write!(h, "<td class=\"num\">{} ± {} ({})</td>", sig4(*a), sig4(at(&sd)), sig4(at(&guess)));
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
    }
    for (key, heading) in [
        ("physical", "The robot's parameters, from the matrices"),
        ("creep", "Creep (the rims ahead of the floor)"),
        ("traction", "The traction test"),
    ] {
        if summary[key].is_object() {
            let rows: Vec<(String, String)> =
                summary_rows(&summary[key]).into_iter().filter(|(k, _)| !k.starts_with("per wheel") && k != "note").collect();
            let _ = writeln!(h, "<h2>{heading}</h2>\n{}", table_html(&rows));
            if let Some(note) = summary[key]["note"].as_str() {
                let _ = writeln!(h, "<p>{}</p>", esc(note));
            }
        }
    }
    h.push_str(&figures_html(&[(stem.to_string(), title.to_string())]));
    page("identification", &h)
}

fn guess_matrices<const N: usize>(robot: &RobotSpec) -> Result<(Rows, Rows)> {
    let m = robot.model::<N>(ModelVariant::Consistent)?;
    let a = m.g_inv() * m.e();
    let b = m.g_inv() * m.h_prime();
    Ok(((0..3).map(|r| (0..3).map(|c| a[(r, c)]).collect()).collect(), (0..3).map(|r| (0..N).map(|c| b[(r, c)]).collect()).collect()))
}
