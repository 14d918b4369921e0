//! `omnitrack run` and `omnitrack reproduce`: runs written into an output folder whole.
//!
//! Each run streams every sample to `log.csv` as it goes and keeps at most
//! [`MAX_ROWS_IN_MEMORY`] of them for the plots, so memory stays bounded however long the run;
//! the folder is staged ([`crate::output::Staging`]) and `summary.json` is written last.

use std::fs;
use std::io::{BufWriter, Write as _};
use std::path::Path;

use anyhow::{Context, Result, bail};
use omnitrack_core::ModelVariant;
use omnitrack_sim::{ControlLaw, RunOptions, RunResult, Scenario};

use crate::output::{self, Staging};
use crate::progress::Progress;
use crate::report::{self, Inputs};

/// Samples kept in memory for the plots and the obstacle figures: every one up to this many
/// (Fig. 5: 10,001), every k-th beyond. `log.csv` always has every sample.
pub const MAX_ROWS_IN_MEMORY: usize = 50_000;

/// Runs `s`, streaming its log to `dir/log.csv` (and, for a scenario with sensors, what they
/// produced to `dir/measurements.csv`).
pub fn run_into(s: &Scenario, dir: &Path, progress: &Progress) -> Result<RunResult> {
    run_into_with(s, dir, progress, None)
}

/// [`run_into`], every sample also given to `frames` (a ROS 2 bag).
pub fn run_into_with(
    s: &Scenario,
    dir: &Path,
    progress: &Progress,
    frames: Option<&mut dyn omnitrack_sim::record::sink::FrameSink>,
) -> Result<RunResult> {
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("log.csv");
    let file = fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
    let mut csv = BufWriter::with_capacity(1 << 20, file);
    let measured_path = dir.join("measurements.csv");
    let mut measured = match s.feedback {
        omnitrack_sim::FeedbackSpec::Truth => None,
        _ => Some(BufWriter::new(fs::File::create(&measured_path).with_context(|| format!("creating {}", measured_path.display()))?)),
    };
    let samples = (s.duration_s / s.timing.sample_period_s()).round() as usize + 1;
    let mut report = |f: f64| progress.fraction(f);
    let result = s
        .run(RunOptions {
            record_log: true,
            log_stride: samples.div_ceil(MAX_ROWS_IN_MEMORY),
            stream_csv: Some(&mut csv),
            measurements_csv: measured.as_mut().map(|w| w as &mut dyn std::io::Write),
            frames: frames.map(|f| &mut *f as &mut dyn omnitrack_sim::record::sink::FrameSink),
            progress: Some(&mut report),
            cancel: Some(&output::CANCEL),
            supply_cache: None,
        })
        .with_context(|| format!("scenario `{}`", s.name))?;
    csv.flush().with_context(|| format!("writing {}", path.display()))?;
    if let Some(mut m) = measured {
        m.flush().with_context(|| format!("writing {}", measured_path.display()))?;
    }
    Ok(result)
}

/// Refuses an `--mcap` path that cannot be written, before the run (it was found out only
/// after it): a folder, or a file in a folder that does not exist.
pub fn check_mcap_path(path: Option<&Path>) -> Result<()> {
    let Some(p) = path else { return Ok(()) };
    if p.is_dir() {
        bail!("--mcap {}: is a folder; give a file name (e.g. out/run.mcap)", p.display());
    }
    let parent = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!("--mcap {}: the folder {} does not exist", p.display(), parent.display());
    }
    Ok(())
}

/// Writes the run as an MCAP file for Foxglove at `path` ([`crate::view`]), saying so.
pub fn write_mcap(path: &Path, s: &Scenario, result: &RunResult) -> Result<()> {
    let w = crate::view::write(path, s, result).with_context(|| format!("--mcap {}", path.display()))?;
    let messages: usize = w.channels.iter().map(|c| c.2).sum();
    println!("wrote {} ({messages} messages on {} channels; open it in Foxglove)", path.display(), w.channels.len());
    Ok(())
}

/// `omnitrack run`: one scenario into `out` (and, with `mcap`, an MCAP file of it; with
/// `bag`, a ROS 2 bag at that many messages per topic per second).
pub fn run_and_write(s: &Scenario, inputs: &Inputs, out: &Path, force: bool, mcap: Option<&Path>, bag: Option<(&Path, f64)>) -> Result<()> {
    check_mcap_path(mcap)?;
    if let Some((p, _)) = bag {
        check_mcap_path(Some(p)).map_err(|e| anyhow::anyhow!("{}", e.to_string().replace("--mcap", "--ros2-bag")))?;
    }
    let staging = Staging::begin(out, force)?;
    let progress = Progress::new();
    progress.stage(&format!("running `{}`", s.name));
    // the bag is written beside its final name and renamed when the run is done
    let mut writer = match bag {
        Some((p, rate)) => {
            let partial = p.with_extension("mcap.partial");
            Some((omnitrack_ros2::bag::BagWriter::create(&partial, omnitrack_ros2::topics::Robot::of(s), rate)?, partial, p))
        }
        None => None,
    };
    let ran =
        run_into_with(s, staging.path(), &progress, writer.as_mut().map(|w| &mut w.0 as &mut dyn omnitrack_sim::record::sink::FrameSink));
    let result = match ran {
        Ok(r) => r,
        Err(e) => {
            if let Some((_, partial, _)) = &writer {
                let _ = fs::remove_file(partial);
            }
            return Err(e);
        }
    };
    let bag_written = match writer {
        Some((w, partial, p)) => {
            let counts = w.finish().with_context(|| format!("--ros2-bag {}", p.display()))?;
            fs::rename(&partial, p).with_context(|| format!("--ros2-bag {}", p.display()))?;
            Some((p, counts))
        }
        None => None,
    };
    progress.stage("writing results");
    let files = report::write_all(staging.path(), s, &result, inputs, &mut |w| progress.stage(w))?;
    progress.finish();
    staging.commit()?;
    print_run(s, &result, files.len(), out);
    if let Some(p) = mcap {
        write_mcap(p, s, &result)?;
    }
    if let Some((p, counts)) = bag_written {
        let total: usize = counts.values().sum();
        println!("wrote {} (a ROS 2 bag: {total} messages on {} topics; `ros2 bag info` or rosbags reads it)", p.display(), counts.len());
    }
    Ok(())
}

/// Fig. 5 with truth feedback into `out`, and with fused feedback into `out/fused`, the
/// report comparing them; `mcap`: the run on the true state as an MCAP file.
pub fn reproduce_fig5(s: &Scenario, fused: &Scenario, inputs: &Inputs, out: &Path, force: bool, mcap: Option<&Path>) -> Result<()> {
    check_mcap_path(mcap)?;
    let staging = Staging::begin(out, force)?;
    let progress = Progress::new();
    progress.stage("running Fig. 5 on the true state");
    let result = run_into(s, staging.path(), &progress)?;
    progress.stage("running Fig. 5 on the fused estimate");
    let fused_result = run_into(fused, &staging.path().join("fused"), &progress)?;
    progress.stage("writing results");
    let mut files = report::write_all(&staging.path().join("fused"), fused, &fused_result, inputs, &mut |w| progress.stage(w))?;
    let section = report::feedback_section(&[
        ("true state", &result, None),
        ("fused estimate (encoders, gyro, 30 Hz vision)", &fused_result, Some("fused/report.html")),
    ]);
    files.extend(report::write_all_with(staging.path(), s, &result, &section, inputs, &mut |w| progress.stage(w))?);
    progress.finish();
    staging.commit()?;
    print_run(s, &result, files.len(), out);
    println!(
        "{}: rms tracking error {:.3} mm, estimate off by {:.3} mm rms",
        fused.name,
        fused_result.summary.rms_position_error_m * 1e3,
        fused_result.summary.rms_estimate_error_m * 1e3
    );
    if let Some(p) = mcap {
        write_mcap(p, s, &result)?;
    }
    Ok(())
}

/// Fig. 7: the same scenario with the controller on `no-slip` and on `consistent`, then the
/// CTLC fed the fused estimate and the `extra` runs (the slip-aware controller), each in a
/// sub-folder, with a comparison page; `mcap`: the run on `consistent` (the paper's
/// controller) as an MCAP file.
pub fn reproduce_fig7(
    base: &Scenario,
    fused: &Scenario,
    extra: &[(&str, Scenario)],
    inputs: &Inputs,
    out: &Path,
    force: bool,
    mcap: Option<&Path>,
) -> Result<()> {
    check_mcap_path(mcap)?;
    let staging = Staging::begin(out, force)?;
    let progress = Progress::new();
    let mut runs = Vec::new();
    for variant in [ModelVariant::NoSlip, ModelVariant::Consistent] {
        let mut s = base.clone();
        if let ControlLaw::Ctlc { variant: v, .. } = &mut s.controller.law {
            *v = variant;
        }
        s.name = format!("{} ({})", base.name, variant);
        progress.stage(&format!("running the controller on `{variant}`"));
        let result = run_into(&s, &staging.path().join(variant.name()), &progress)?;
        for w in &result.warnings {
            eprintln!("warning ({variant}): {w}");
        }
        runs.push((variant.name().to_string(), s, result));
    }
    progress.stage("running the controller on `consistent` with fused feedback");
    let fused_result = run_into(fused, &staging.path().join("consistent-fused"), &progress)?;
    runs.push(("consistent-fused".to_string(), fused.clone(), fused_result));
    for (label, s) in extra {
        progress.stage(&format!("running `{label}`: {}", s.description));
        let result = run_into(s, &staging.path().join(label), &progress)?;
        runs.push((label.to_string(), s.clone(), result));
    }
    let files =
        report::write_comparison(staging.path(), "Fig. 7: straight run over a 10 mm obstacle", &runs, inputs, &mut |w| progress.stage(w))?;
    progress.finish();
    staging.commit()?;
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
    if let Some(p) = mcap
        && let Some((_, s, r)) = runs.iter().find(|(l, _, _)| l == ModelVariant::Consistent.name())
    {
        write_mcap(p, s, r)?;
    }
    Ok(())
}

fn print_run(s: &Scenario, result: &RunResult, files: usize, out: &Path) {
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
