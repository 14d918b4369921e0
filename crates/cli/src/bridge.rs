//! `omnitrack control --stdio SCENARIO`: the controller and estimator of a scenario against a
//! plant outside the program. The protocol is in `omnitrack_sim::run::bridge` and the README.

use std::io::{BufRead, Write};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use omnitrack_sim::run::bridge::{Bridge, Columns, format_voltages};
use omnitrack_sim::{ControlLaw, FeedbackSpec, Scenario};

use crate::config::BridgeFile;

/// Runs the bridge until stdin closes.
pub fn run(s: &Scenario, settings: BridgeFile) -> Result<()> {
    omnitrack_sim::with_wheel_count!(s.robot.wheel_count(), run_n(s, settings), n => bail!("{n} wheels: omnitrack runs robots with 3 to 8 wheels"))
}

fn run_n<const N: usize>(s: &Scenario, settings: BridgeFile) -> Result<()> {
    if matches!(s.controller.law, ControlLaw::OpenLoop { .. }) {
        bail!("controller: the bridge runs a control law (ctlc or slip-aware); an open-loop schedule needs no measurements");
    }
    let sensors = match &s.feedback {
        FeedbackSpec::Truth => {
            bail!("feedback: the bridge estimates the state from measurements; set feedback.kind = \"odometry\" or \"fused\"")
        }
        FeedbackSpec::Odometry { sensors, .. } | FeedbackSpec::Fused { sensors, .. } => *sensors,
    };
    let controller = s.controller.build::<N>(&s.robot)?;
    let sensed = s.sensed::<N>()?;
    let rad_per_count = sensors.encoder.wheel_rad_per_count(s.robot.params.gear_ratio);
    let mut bridge = Bridge::new(Columns::default_for(N), sensed, controller, rad_per_count);

    // stdin on its own thread, so that silence can be noticed
    let (tx, rx) = mpsc::channel::<String>();
    std::thread::spawn(move || {
        let stdin = std::io::stdin();
        let mut lock = stdin.lock();
        let mut buf = Vec::new();
        loop {
            buf.clear();
            match lock.read_until(b'\n', &mut buf) {
                Ok(0) | Err(_) => break,
                Ok(_) => {
                    if tx.send(String::from_utf8_lossy(&buf).into_owned()).is_err() {
                        break;
                    }
                }
            }
        }
    });
    let period = Duration::from_secs_f64(s.timing.sample_period_s());
    let zeros = format_voltages(&omnitrack_core::nalgebra::SVector::<f64, N>::zeros());
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let (mut lineno, mut silent, mut data_seen) = (0usize, 0u32, false);
    loop {
        match rx.recv_timeout(period) {
            Ok(line) => {
                lineno += 1;
                silent = 0;
                let line = line.trim();
                if line.is_empty() {
                    continue;
                }
                if line.starts_with('#') {
                    if data_seen {
                        eprintln!("line {lineno}: a header after data is ignored");
                        continue;
                    }
                    match Columns::from_header(line, N) {
                        Ok(c) => bridge.set_columns(c),
                        Err(e) => bail!("line {lineno}: {e}"),
                    }
                    continue;
                }
                data_seen = true;
                let reply = match bridge.line(&s.trajectory, line) {
                    Ok((u, _)) => format_voltages(&u),
                    Err(e) => {
                        eprintln!("line {lineno}: {e}; answering 0 V");
                        zeros.clone()
                    }
                };
                writeln!(out, "{reply}").context("writing to stdout")?;
                out.flush().context("writing to stdout")?;
            }
            Err(RecvTimeoutError::Timeout) => {
                silent = silent.saturating_add(1);
                if silent >= settings.watchdog_periods {
                    if silent == settings.watchdog_periods {
                        eprintln!(
                            "watchdog: no measurements for {} control periods; answering 0 V until they resume",
                            settings.watchdog_periods
                        );
                    }
                    writeln!(out, "{zeros}").context("writing to stdout")?;
                    out.flush().context("writing to stdout")?;
                }
            }
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        }
    }
}
