//! The `omnitrack` program: run scenarios, reproduce the paper's figures, print the model's
//! matrices, time the closed loop.

use omnitrack_cli::progress::Progress;
use omnitrack_cli::{bridge, config, report, study};

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use omnitrack_core::ModelVariant;
use omnitrack_sim::{ControlLaw, RunOptions, Scenario};
use serde_json::json;

/// Model, simulate and control omnidirectional mobile robots.
#[derive(Parser)]
#[command(name = "omnitrack", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario file; write log.csv, summary.json, plots and report.html into DIR.
    Run {
        /// The scenario (TOML), e.g. configs/scenarios/fig5.toml.
        scenario: PathBuf,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// Run one of the paper's experiments as shipped with omnitrack.
    Reproduce {
        /// Which figure.
        figure: Figure,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// Print a robot's model matrices G, E and H' (SI units).
    Model {
        /// The robot (TOML), e.g. configs/robots/paper.toml.
        robot: PathBuf,
        /// The model variant.
        #[arg(long, value_enum, default_value_t = Variant::Consistent)]
        variant: Variant,
        /// Print JSON: {"G": [[..]..], "E": .., "H_prime": ..}, row-major.
        #[arg(long)]
        json: bool,
    },
    /// Measure something to choose on evidence; write a table and a plot into DIR.
    Study {
        /// What to study.
        what: Study,
        /// The scenario (TOML) to study it on.
        scenario: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// RK4 steps per control period of the reference run.
        #[arg(long, default_value_t = 128)]
        reference_substeps: usize,
        /// Timed runs per candidate (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
    /// Run a scenario's controller and estimator against a plant outside the program: one
    /// line of measurements in on stdin, one line of voltages out on stdout, per period.
    Control {
        /// Use stdin/stdout (the only transport so far).
        #[arg(long)]
        stdio: bool,
        /// The scenario (TOML) with `[feedback]` (odometry or fused) and optionally `[bridge]`.
        scenario: PathBuf,
    },
    /// Time the closed loop of a scenario, in process, without file output.
    Bench {
        /// The scenario (TOML).
        scenario: PathBuf,
        /// How many runs.
        #[arg(long, default_value_t = 20)]
        repeat: usize,
        /// Print JSON with `median_run_s`.
        #[arg(long)]
        json: bool,
    },
    /// Print every number a robot file takes: key, unit, allowed range, meaning (Markdown).
    Keys,
}

#[derive(Clone, Copy, ValueEnum)]
enum Figure {
    /// Fig. 5: the CTLC follows a circle (MODEL.md section 6).
    Fig5,
    /// Fig. 7: 1.5 m/s over a 10 mm obstacle on the slipping plant, controller on `no-slip`
    /// and on `consistent`.
    Fig7,
}

#[derive(Clone, Copy, ValueEnum)]
enum Study {
    /// Integrators on the slipping plant: error against a tight reference versus cost.
    Integrators,
    /// Controllers (CTLC with the paper's gains and retuned, slip-aware) against plants unlike
    /// their model: friction, mass, inertia, floor grip, CoG height, sensor noise.
    Robustness,
}

#[derive(Clone, Copy, ValueEnum)]
enum Variant {
    /// E_slip = 0.
    NoSlip,
    /// The paper as printed (negative damping; for comparison only).
    Paper,
    /// Errata E1, E2 applied (the default).
    Consistent,
}

impl From<Variant> for ModelVariant {
    fn from(v: Variant) -> Self {
        match v {
            Variant::NoSlip => ModelVariant::NoSlip,
            Variant::Paper => ModelVariant::Paper,
            Variant::Consistent => ModelVariant::Consistent,
        }
    }
}

/// The shipped configs, compiled in, so `reproduce` works from any folder.
struct Shipped;

const SHIPPED: &[(&str, &str)] = &[
    ("scenarios/fig5.toml", include_str!("../../../configs/scenarios/fig5.toml")),
    ("scenarios/fig7.toml", include_str!("../../../configs/scenarios/fig7.toml")),
    ("scenarios/fig5_fused.toml", include_str!("../../../configs/scenarios/fig5_fused.toml")),
    ("scenarios/fig7_fused.toml", include_str!("../../../configs/scenarios/fig7_fused.toml")),
    ("scenarios/fig5_slip_aware.toml", include_str!("../../../configs/scenarios/fig5_slip_aware.toml")),
    ("scenarios/fig7_slip_aware.toml", include_str!("../../../configs/scenarios/fig7_slip_aware.toml")),
    ("scenarios/fig7_slip_aware_fused.toml", include_str!("../../../configs/scenarios/fig7_slip_aware_fused.toml")),
    ("robots/paper.toml", include_str!("../../../configs/robots/paper.toml")),
];

impl config::Source for Shipped {
    fn read(&self, path: &str) -> Result<(String, String), config::ConfigError> {
        // paths in the shipped scenarios are relative to configs/scenarios/
        let key = path.strip_prefix("../").unwrap_or(path);
        SHIPPED
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(k, text)| (text.to_string(), format!("(shipped) configs/{k}")))
            .ok_or_else(|| config::ConfigError::Invalid { file: "(shipped)".into(), message: format!("no shipped file {path}") })
    }
}

fn shipped(file: &str) -> Result<Scenario> {
    let (text, name) = config::Source::read(&Shipped, &format!("../scenarios/{file}"))?;
    Ok(config::scenario_from_str(&text, &name, &Shipped)?)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cmd: Command) -> Result<()> {
    match cmd {
        Command::Run { scenario, out } => {
            let s = config::load_scenario(&scenario)?;
            run_and_write(&s, &out)
        }
        Command::Reproduce { figure: Figure::Fig5, out } => {
            let s = shipped("fig5.toml")?;
            let fused = shipped("fig5_fused.toml")?;
            reproduce_fig5(&s, &fused, &out)
        }
        Command::Reproduce { figure: Figure::Fig7, out } => reproduce_fig7(
            &shipped("fig7.toml")?,
            &shipped("fig7_fused.toml")?,
            &[("slip-aware", shipped("fig7_slip_aware.toml")?), ("slip-aware-fused", shipped("fig7_slip_aware_fused.toml")?)],
            &out,
        ),
        Command::Study { what: Study::Integrators, scenario, out, reference_substeps, repeat } => {
            let s = config::load_scenario(&scenario)?;
            study::integrators(&s, &out, reference_substeps, repeat)
        }
        Command::Study { what: Study::Robustness, scenario, out, .. } => study::robustness(&config::load_scenario(&scenario)?, &out),
        Command::Model { robot, variant, json } => print_model(&robot, variant.into(), json),
        Command::Control { stdio, scenario } => {
            if !stdio {
                bail!("give --stdio: the bridge speaks over stdin and stdout");
            }
            let (s, settings) = config::load_bridge(&scenario)?;
            bridge::run(&s, settings)
        }
        Command::Bench { scenario, repeat, json } => bench(&scenario, repeat, json),
        Command::Keys => {
            print!("{}", config::robot::key_table());
            Ok(())
        }
    }
}

fn run_one(s: &Scenario, progress: &Progress) -> Result<omnitrack_sim::RunResult> {
    let mut report = |f: f64| progress.fraction(f);
    s.run(RunOptions { record_log: true, progress: Some(&mut report) }).with_context(|| format!("scenario `{}`", s.name))
}

/// Fig. 5 with truth feedback into `out`, and with fused feedback into `out/fused`, the
/// report comparing them.
fn reproduce_fig5(s: &Scenario, fused: &Scenario, out: &Path) -> Result<()> {
    let progress = Progress::new();
    let result = run_one(s, &progress)?;
    let fused_result = run_one(fused, &progress)?;
    progress.stage("writing results");
    let mut files = report::write_all(&out.join("fused"), fused, &fused_result, &mut |w| progress.stage(w))?;
    let section = report::feedback_section(&[
        ("true state", &result, None),
        ("fused estimate (encoders, gyro, 30 Hz vision)", &fused_result, Some("fused/report.html")),
    ]);
    files.extend(report::write_all_with(out, s, &result, &section, &mut |w| progress.stage(w))?);
    progress.finish();
    print_run(s, &result, files.len(), out);
    println!(
        "{}: rms tracking error {:.3} mm, estimate off by {:.3} mm rms",
        fused.name,
        fused_result.summary.rms_position_error_m * 1e3,
        fused_result.summary.rms_estimate_error_m * 1e3
    );
    Ok(())
}

fn run_and_write(s: &Scenario, out: &Path) -> Result<()> {
    let progress = Progress::new();
    let result = run_one(s, &progress)?;
    progress.stage("writing results");
    let files = report::write_all(out, s, &result, &mut |w| progress.stage(w))?;
    progress.finish();
    print_run(s, &result, files.len(), out);
    Ok(())
}

fn print_run(s: &Scenario, result: &omnitrack_sim::RunResult, files: usize, out: &Path) {
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    let sm = &result.summary;
    println!(
        "{}: max position error {:.3} mm, rms {:.3} mm, final {:.4} mm; peak voltage {:.2} V; saturated {:.1}% of periods",
        s.name,
        sm.max_position_error_m * 1e3,
        sm.rms_position_error_m * 1e3,
        sm.final_position_error_m * 1e3,
        sm.peak_voltage_v,
        100.0 * sm.saturated_fraction
    );
    println!("wrote {files} files to {} (open report.html)", out.display());
}

/// A matrix as rows, with round-off residue (below 1e-12 of the largest entry) shown as 0.
/// Fig. 7: the same scenario with the controller on `no-slip` and on `consistent`, then the
/// CTLC fed the fused estimate and the `extra` runs (the slip-aware controller).
fn reproduce_fig7(base: &Scenario, fused: &Scenario, extra: &[(&str, Scenario)], out: &Path) -> Result<()> {
    let progress = Progress::new();
    let mut runs = Vec::new();
    for variant in [ModelVariant::NoSlip, ModelVariant::Consistent] {
        let mut s = base.clone();
        if let ControlLaw::Ctlc { variant: v, .. } = &mut s.controller.law {
            *v = variant;
        }
        s.name = format!("{} ({})", base.name, variant);
        progress.stage(&format!("running the controller on `{variant}`"));
        let result = {
            let mut report = |f: f64| progress.fraction(f);
            s.run(RunOptions { record_log: true, progress: Some(&mut report) }).with_context(|| format!("scenario `{}`", s.name))?
        };
        for w in &result.warnings {
            eprintln!("warning ({variant}): {w}");
        }
        runs.push((variant.name().to_string(), s, result));
    }
    progress.stage("running the controller on `consistent` with fused feedback");
    let fused_result = run_one(fused, &progress)?;
    runs.push(("consistent-fused".to_string(), fused.clone(), fused_result));
    for (label, s) in extra {
        progress.stage(&format!("running `{label}`: {}", s.description));
        let result = run_one(s, &progress)?;
        runs.push((label.to_string(), s.clone(), result));
    }
    let files = report::write_comparison(out, "Fig. 7: straight run over a 10 mm obstacle", &runs, &mut |w| progress.stage(w))?;
    progress.finish();
    let table: Vec<_> = runs
        .iter()
        .filter(|(_, s, _)| s.feedback == omnitrack_sim::FeedbackSpec::Truth)
        .map(|(l, s, r)| {
            let resp =
                omnitrack_sim::first_obstacle_contact(&r.log, r.wheel_count).and_then(|t| omnitrack_sim::disturbance_response(&r.log, t));
            (l.clone(), s.controller.label(), r.summary, resp)
        })
        .collect();
    println!("{}", report::verdict(&table));
    println!("wrote {} files to {} (open report.html)", files.len(), out.display());
    Ok(())
}

fn rows<const R: usize, const C: usize>(m: &omnitrack_core::nalgebra::SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    let tiny = 1e-12 * m.amax();
    (0..R).map(|r| (0..C).map(|c| if m[(r, c)].abs() < tiny { 0.0 } else { m[(r, c)] }).collect()).collect()
}

fn print_model(path: &Path, variant: ModelVariant, as_json: bool) -> Result<()> {
    let robot = config::load_robot(path)?;
    let (g, e, h) = omnitrack_sim::with_wheel_count!(robot.wheel_count(), model_rows(&robot, variant), n => bail!("{n} wheels: omnitrack runs robots with 3 to 8 wheels"))?;
    if as_json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"robot": robot.name, "variant": variant.name(), "G": g, "E": e, "H_prime": h}))?
        );
        return Ok(());
    }
    println!("robot `{}`, {} wheels, model variant `{}` (SI units)", robot.name, robot.wheel_count(), variant);
    let show = |name: &str, unit: &str, m: &Vec<Vec<f64>>| {
        println!("\n{name}  [{unit}]");
        for r in m {
            println!("  {}", r.iter().map(|v| format!("{v:>12.6}")).collect::<Vec<_>>().join(" "));
        }
    };
    show("G", "kg; kg*m^2 in row 3", &g);
    show("E", "N/(m/s); N*m/(rad/s) in row 3", &e);
    show("H'", "N/V; N*m/V in row 3", &h);
    Ok(())
}

type Rows = Vec<Vec<f64>>;

fn model_rows<const N: usize>(robot: &omnitrack_sim::RobotSpec, variant: ModelVariant) -> Result<(Rows, Rows, Rows)> {
    let m = robot.model::<N>(variant)?;
    Ok((rows(m.g()), rows(m.e()), rows(m.h_prime())))
}

fn bench(path: &Path, repeat: usize, as_json: bool) -> Result<()> {
    if repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    let s = config::load_scenario(path)?;
    let mut times = s.time_runs(repeat).with_context(|| format!("scenario `{}`", s.name))?;
    times.sort_by(f64::total_cmp);
    let median = if times.len() % 2 == 1 { times[times.len() / 2] } else { 0.5 * (times[times.len() / 2 - 1] + times[times.len() / 2]) };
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
    }
    Ok(())
}
