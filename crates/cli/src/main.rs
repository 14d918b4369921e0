//! The `omnitrack` program: run scenarios, reproduce the paper's figures, print the model's
//! matrices, time the closed loop.

use omnitrack_cli::report::Inputs;
use omnitrack_cli::{bridge, config, runs, study};

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use omnitrack_core::ModelVariant;
use omnitrack_sim::Scenario;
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
        /// Output folder: created, or replaced whole once the run is done (an old run's folder;
        /// any other folder needs --force).
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it holds files that are not an omnitrack run's.
        #[arg(long)]
        force: bool,
        /// Also write the run as an MCAP file for Foxglove (3-D scene, paths, time series).
        #[arg(long)]
        mcap: Option<PathBuf>,
        /// Also write the run as a ROS 2 bag (rosbag2 MCAP: /odom, /joint_states, /imu, /tf,
        /// /diagnostics, /clock, /omnitrack/reference, /omnitrack/truth).
        #[arg(long)]
        ros2_bag: Option<PathBuf>,
        /// Messages per topic per second in the bag (the last sample always).
        #[arg(long, default_value_t = 100.0)]
        ros2_bag_rate_hz: f64,
    },
    /// The simulated robot as a ROS 2 mobile base: follows /cmd_vel, publishes /odom,
    /// /joint_states, /imu, /tf, /diagnostics and /clock (no ROS installation needed).
    Ros2 {
        /// A scenario whose `[trajectory]` is kind = "twist", e.g. configs/scenarios/ros2.toml.
        scenario: PathBuf,
        /// Stop after this many seconds of wall time (default: until Ctrl-C).
        #[arg(long)]
        duration: Option<f64>,
        /// /odom (and the other topics) per second.
        #[arg(long, default_value_t = 50.0)]
        odom_rate_hz: f64,
        /// /cmd_vel carries geometry_msgs/TwistStamped (ros2_controllers' default since Jazzy)
        /// instead of geometry_msgs/Twist.
        #[arg(long)]
        stamped: bool,
        /// Simulated seconds per wall second (1: real time).
        #[arg(long, default_value_t = 1.0)]
        realtime_factor: f64,
        /// Write the run's report (JSON) here instead of stdout.
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// ros2_controllers' omni_wheel_drive_controller or mecanum_drive_controller parameters
    /// into a robot file's wheels, or a robot file's wheels out as them.
    Ros2Params {
        #[command(subcommand)]
        action: omnitrack_cli::ros2::ParamsAction,
    },
    /// Run one of the paper's experiments as shipped with omnitrack.
    Reproduce {
        /// Which figure.
        figure: Figure,
        /// Output folder: created, or replaced whole once the run is done (an old run's folder;
        /// any other folder needs --force).
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it holds files that are not an omnitrack run's.
        #[arg(long)]
        force: bool,
        /// Also write the main run (Fig. 5 on the true state; Fig. 7 on `consistent`) as an
        /// MCAP file for Foxglove.
        #[arg(long)]
        mcap: Option<PathBuf>,
    },
    /// Plan a scenario's trajectory (kind = "point-to-point" or "path") and check it against the
    /// robot's voltage and grip limits; write plan.csv, plan.json and plots into DIR.
    Plan {
        /// The scenario (TOML), e.g. configs/scenarios/p2p.toml.
        scenario: PathBuf,
        /// Output folder (optional): created, or replaced whole.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace --out even if it holds files that are not an omnitrack run's.
        #[arg(long)]
        force: bool,
        /// Print JSON: {"duration_s": .., "peak_speed_m_s": .., "max_voltage_use": .., ..}.
        #[arg(long)]
        json: bool,
    },
    /// Write a scenario that excites a robot for identification (DIR/sysid.toml, DIR/robot.toml).
    Experiment {
        /// Which experiment.
        what: Experiment,
        /// The robot (TOML) as far as it is known.
        robot: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it holds files that are not omnitrack's.
        #[arg(long)]
        force: bool,
        /// The supply's voltage limit, V.
        #[arg(long, default_value_t = 24.0)]
        voltage_limit_v: f64,
        /// The free floor's side, m: no step drives the robot further than half of it.
        #[arg(long, default_value_t = 2.0)]
        room_m: f64,
        /// Size the steps for a floor of this friction coefficient (slower rises, lower
        /// switching) so that most of the excitation rolls; default: full steps.
        #[arg(long)]
        grip_mu: Option<f64>,
    },
    /// Fit a robot's model (G^-1 E, G^-1 H') from measurements files (t, w1..wN, gyro, pose_t, x, y, theta, u1..uN).
    Identify {
        /// The measurements (CSV), e.g. a run's measurements.csv or the bridge's --record.
        files: Vec<PathBuf>,
        /// The robot (TOML) as far as it is known: its wheel layout and radius are used.
        #[arg(long)]
        robot: PathBuf,
        /// Output folder for identification.json (optional).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace --out even if it holds files that are not omnitrack's.
        #[arg(long)]
        force: bool,
        /// Print the identification as JSON.
        #[arg(long)]
        json: bool,
        /// One known quantity, `body.mass_kg=VALUE`: then also the physical parameters and DIR/robot.toml.
        #[arg(long)]
        fix: Option<String>,
        /// For files with encoder counts c1..cN: counts per wheel revolution (lines x 4 for
        /// quadrature x the gear ratio).
        #[arg(long)]
        counts_per_wheel_rev: Option<f64>,
        /// Write the fit even when it does not hold up on the held-out windows (R² below 0.9).
        #[arg(long)]
        accept_poor_fit: bool,
        /// The robot's sample period, s: a log whose stamps step by another (median) period is
        /// refused (a log written at 500 Hz but stamped for 1 kHz).
        #[arg(long)]
        sample_period_s: Option<f64>,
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
    /// Run a scenario many times with keys drawn or swept (--vary body.mass_kg=uniform:18:24),
    /// in parallel; write runs.csv, statistics.json, histograms, CDFs and report.html into DIR.
    Batch {
        /// The scenario (TOML), e.g. configs/scenarios/fig5.toml.
        scenario: PathBuf,
        /// KEY=uniform:LO:HI, KEY=normal:MEAN:SD (drawn each run), KEY=list:A,B,C or
        /// KEY=grid:FIRST:LAST:COUNT (swept: every combination); KEY a dotted key of the
        /// scenario file or of its robot file (the plant's robot; the controller keeps the file's).
        #[arg(long = "vary", required = true)]
        vary: Vec<omnitrack_cli::batch::Vary>,
        /// Runs (per combination of the sweeps).
        #[arg(long, default_value_t = 1)]
        runs: usize,
        /// Seed of the draws: the same seed gives the same table, whatever the thread count.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Output folder: created, or replaced whole.
        #[arg(long)]
        out: PathBuf,
        /// Replace --out even if it holds files that are not an omnitrack run's.
        #[arg(long)]
        force: bool,
        /// Runs (their index in runs.csv, comma-separated) to write as MCAP files DIR/mcap/run-K.mcap.
        #[arg(long, value_delimiter = ',')]
        mcap_runs: Vec<usize>,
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
        /// Also write every measurement line and its answer to this CSV file (the columns as
        /// read, then u1..uN).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Also a ROS 2 mobile base in front of the robot: /cmd_vel drives a `kind = "twist"`
        /// scenario; /odom, /joint_states, /imu, /tf, /diagnostics, /clock from its estimate.
        #[arg(long)]
        ros2: bool,
        /// With --ros2: /odom and the other topics per second of measurement time.
        #[arg(long, default_value_t = 50.0)]
        odom_rate_hz: f64,
        /// With --ros2: /cmd_vel carries geometry_msgs/TwistStamped.
        #[arg(long)]
        stamped: bool,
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
    /// Write scenarios' robot side (robot, controller, estimator, trajectory, watchdog) as the
    /// firmware's `scenarios.rs` (crates/firmware): the numbers a robot's firmware is built with.
    FirmwareConfig {
        /// The scenarios (TOML), e.g. configs/scenarios/fig5_slip_aware.toml; the first is the
        /// one a board runs.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Write here (e.g. crates/firmware/src/scenarios.rs) instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run the firmware's logic (crates/firmware) on the host, in f32 as on the chip, speaking
    /// the bridge's protocol on stdin and stdout: the firmware without the board.
    FirmwareHost {
        /// The shipped scenario it runs (`fig5-slip-aware`, `fig7-slip-aware-fused`).
        scenario: String,
        /// The same code in f64 (what f32 costs in accuracy, with the protocol's rounding).
        #[arg(long)]
        f64: bool,
    },
    /// Print every number a robot file takes: key, unit, allowed range, meaning (Markdown).
    Keys,
    /// Print a shell completion script, e.g. `omnitrack completions bash > ~/.local/share/bash-completion/completions/omnitrack`.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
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
enum Experiment {
    /// Steps, coast-downs and ramps along x, y and rotation, both signs, then both together.
    Sysid,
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

/// A shipped scenario; the files it was read from are added to `inputs`.
fn shipped(file: &str, inputs: &mut Inputs) -> Result<Scenario> {
    let source = config::Recording::new(Shipped);
    let (text, name) = config::Source::read(&source, &format!("../scenarios/{file}"))?;
    let s = config::scenario_from_str(&text, &name, &source)?;
    inputs.extend(source.into_files());
    Ok(s)
}

/// Output piped into a reader that stops early (`omnitrack batch … | head -1`) ends the
/// program quietly, as it does any Unix tool, instead of a panic in `println!`: Rust starts
/// programs with SIGPIPE ignored, so a closed pipe would otherwise be an error on every write.
/// SIGPIPE: the printing commands end quietly when their reader stops early (`keys | head`);
/// every other command ignores it, so a pipe that closes under it (the bridge's driver, an
/// external controller that exits) is an error with a message rather than a silent death.
fn set_sigpipe(printing: bool) {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, if printing { libc::SIG_DFL } else { libc::SIG_IGN });
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    set_sigpipe(matches!(cli.command, Command::Keys | Command::Completions { .. } | Command::Model { .. }));
    // every command stops on Ctrl-C, SIGTERM or SIGHUP within the handler's grace, leaving
    // an output folder as it was; the bridge keeps the default (a signal ends it at once)
    if !matches!(cli.command, Command::Control { .. }) {
        omnitrack_cli::output::install_interrupt_handler();
    }
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if omnitrack_cli::output::cancelled() => {
            match e.to_string() {
                m if m.starts_with("interrupted") => eprintln!("{m}"),
                _ => eprintln!("interrupted: nothing was written (an existing output folder is as it was)"),
            }
            ExitCode::from(130)
        }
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
        Command::Run { scenario, out, force, mcap, ros2_bag, ros2_bag_rate_hz } => {
            let (s, inputs) = config::load_scenario_with_inputs(&scenario)?;
            let bag = ros2_bag.as_deref().map(|p| (p, ros2_bag_rate_hz));
            runs::run_and_write(&s, &inputs, &out, force, mcap.as_deref(), bag)
        }
        Command::Ros2 { scenario, duration, odom_rate_hz, stamped, realtime_factor, report } => {
            let opts = omnitrack_ros2::node::Options {
                duration_s: duration,
                odom_rate_hz,
                stamped,
                realtime_factor,
                ..omnitrack_ros2::node::Options::from_env()?
            };
            omnitrack_cli::ros2::node(&scenario, opts, report.as_deref())
        }
        Command::Ros2Params { action: omnitrack_cli::ros2::ParamsAction::Import { file, robot, out, force } } => {
            omnitrack_cli::ros2::import(&file, &robot, &out, force)
        }
        Command::Ros2Params { action: omnitrack_cli::ros2::ParamsAction::Export { robot, controller, name } } => {
            omnitrack_cli::ros2::export(&robot, &controller, &name)
        }
        Command::Reproduce { figure: Figure::Fig5, out, force, mcap } => {
            let mut inputs = Inputs::default();
            let s = shipped("fig5.toml", &mut inputs)?;
            let fused = shipped("fig5_fused.toml", &mut inputs)?;
            runs::reproduce_fig5(&s, &fused, &inputs, &out, force, mcap.as_deref())
        }
        Command::Reproduce { figure: Figure::Fig7, out, force, mcap } => {
            let mut inputs = Inputs::default();
            let base = shipped("fig7.toml", &mut inputs)?;
            let fused = shipped("fig7_fused.toml", &mut inputs)?;
            let extra = [
                ("slip-aware", shipped("fig7_slip_aware.toml", &mut inputs)?),
                ("slip-aware-fused", shipped("fig7_slip_aware_fused.toml", &mut inputs)?),
            ];
            runs::reproduce_fig7(&base, &fused, &extra, &inputs, &out, force, mcap.as_deref())
        }
        Command::Batch { scenario, vary, runs, seed, threads, out, force, mcap_runs } => {
            if threads == Some(0) {
                bail!("--threads 0: at least one thread");
            }
            let files = config::overrides::ScenarioFiles::read(&scenario)?;
            omnitrack_cli::batch::batch_and_write(&files, &vary, runs, seed, threads, &out, force, &mcap_runs)
        }
        Command::Study { what: Study::Integrators, scenario, out, reference_substeps, repeat } => {
            let s = config::load_scenario(&scenario)?;
            study::integrators(&s, &out, reference_substeps, repeat)
        }
        Command::Study { what: Study::Robustness, scenario, out, .. } => study::robustness(&config::load_scenario(&scenario)?, &out),
        Command::Plan { scenario, out, force, json } => {
            omnitrack_cli::plan::run(&config::load_scenario(&scenario)?, out.as_deref(), force, json)
        }
        Command::Experiment { what: Experiment::Sysid, robot, out, force, voltage_limit_v, room_m, grip_mu } => {
            omnitrack_cli::identify::experiment_sysid(&robot, &out, force, voltage_limit_v, room_m, grip_mu)
        }
        Command::Identify { files, robot, out, force, json, fix, counts_per_wheel_rev, accept_poor_fit, sample_period_s } => {
            let fit = omnitrack_cli::identify::Fit { fix: fix.as_deref(), counts_per_wheel_rev, accept_poor_fit, sample_period_s };
            omnitrack_cli::identify::run(&files, &robot, out.as_deref(), force, json, &fit)
        }
        Command::Model { robot, variant, json } => print_model(&robot, variant.into(), json),
        Command::Control { stdio, scenario, record, ros2, odom_rate_hz, stamped } => {
            if !stdio {
                bail!("give --stdio: the bridge speaks over stdin and stdout");
            }
            let (s, settings) = config::load_bridge(&scenario)?;
            let ros2 = if ros2 {
                Some(omnitrack_ros2::node::Options { odom_rate_hz, stamped, ..omnitrack_ros2::node::Options::from_env()? })
            } else {
                None
            };
            bridge::run_with(&s, settings, record.as_deref(), ros2)
        }
        Command::Bench { scenario, repeat, json } => omnitrack_cli::bench::bench(&scenario, repeat, json),
        Command::FirmwareHost { scenario, f64 } => {
            if f64 {
                omnitrack_cli::firmware::host::<f64>(&scenario)
            } else {
                omnitrack_cli::firmware::host::<f32>(&scenario)
            }
        }
        Command::FirmwareConfig { scenarios, out } => {
            let mut loaded = Vec::new();
            for p in &scenarios {
                loaded.push(config::load_bridge(p)?);
            }
            let names: Vec<String> = scenarios.iter().map(|p| p.display().to_string()).collect();
            let text = omnitrack_cli::firmware::scenarios_source(&loaded, &format!("omnitrack firmware-config {}", names.join(" ")))?;
            match out {
                Some(path) => std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?,
                None => print!("{text}"),
            }
            Ok(())
        }
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut <Cli as clap::CommandFactory>::command(), "omnitrack", &mut std::io::stdout());
            Ok(())
        }
        Command::Keys => {
            print!("{}", config::robot::key_table());
            Ok(())
        }
    }
}

fn print_model(path: &Path, variant: ModelVariant, as_json: bool) -> Result<()> {
    let robot = config::load_robot(path)?;
    let (g, e, h) = omnitrack_cli::report::model_rows(&robot, variant)?;
    // numbers each in range can still overflow together (friction.mu_t = 1e308 times the gear)
    for (name, m) in [("G", &g), ("E", &e), ("H'", &h)] {
        if let Some(v) = m.iter().flatten().find(|v| !v.is_finite()) {
            bail!(
                "robot `{}`: its {name} matrix has an entry of {v}: the robot file's numbers overflow together (a mass, friction or motor constant many decades from any robot's)",
                robot.name
            );
        }
    }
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
