//! # omnitrack-firmware
//!
//! The onboard loop of `omnitrack-core` ([`omnitrack_core::Onboard`]) as firmware for a
//! Cortex-M4F robot controller, in `f32`, speaking the bridge's line protocol over a UART: one
//! measurement line in, one answer line out. No heap, no panics on bad lines (a `#` line says
//! why and the answer is 0 V).
//!
//! This library is what the firmware runs, apart from the board: the configurations
//! ([`config`], [`scenarios`]), the line codec ([`protocol`]) and [`Firmware`], which joins
//! them. The host's tests build the same library for `f32` and `f64`.
//!
//! The board is `board/` (its own workspace, for `thumbv7em-none-eabihf`): `src/main.rs` the
//! firmware, `src/bin/bench.rs` the instruction counts.
#![no_std]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod config;
pub mod protocol;
#[rustfmt::skip] // written by `omnitrack firmware-config`, kept as it writes it
pub mod scenarios;

use core::fmt::Write;

use omnitrack_core::Real;
use omnitrack_core::onboard::{Event, Input};

pub use config::{Config, Invalid, Loop};
pub use protocol::{Approx, Columns, Refusal};

/// The float types the firmware is built for. Each one's set-up (the models, built once at
/// start) is compiled here, not where the firmware is instantiated, so the board can make it
/// small (`opt-level = "z"` for this crate) and the period fast.
pub trait Float: Real {
    /// `config`'s onboard loop.
    fn build(config: &Config) -> Result<Loop<Self>, Invalid>;
}

impl Float for f32 {
    #[inline(never)]
    fn build(config: &Config) -> Result<Loop<Self>, Invalid> {
        config.build::<f32>()
    }
}

impl Float for f64 {
    #[inline(never)]
    fn build(config: &Config) -> Result<Loop<Self>, Invalid> {
        config.build::<f64>()
    }
}

/// The scenarios this firmware carries, by name.
pub fn find(name: &str) -> Option<&'static Config> {
    scenarios::ALL.iter().copied().find(|c| c.name == name)
}

/// The firmware: the onboard loop and the column layout of the lines it reads.
#[derive(Debug, Clone)]
pub struct Firmware<T: Real> {
    onboard: Loop<T>,
    columns: Columns,
    data_seen: bool,
    /// Lines answered, and of them refused.
    pub lines: u32,
    /// Lines refused.
    pub refused: u32,
}

impl<T: Float> Firmware<T> {
    /// The firmware for `config`.
    #[inline(always)]
    pub fn new(config: &Config) -> Result<Self, Invalid> {
        let onboard = T::build(config)?;
        Ok(Self { onboard, columns: Columns::speeds(config::WHEELS), data_seen: false, lines: 0, refused: 0 })
    }

    /// The onboard loop.
    pub fn onboard(&self) -> &Loop<T> {
        &self.onboard
    }

    /// Handles one line (without its newline): writes the answer (and any `#` notices) to
    /// `out`. Returns whether it was a measurement line (answered).
    pub fn line<W: Write>(&mut self, line: &str, out: &mut W) -> Result<bool, core::fmt::Error> {
        let line = line.trim();
        if line.is_empty() {
            return Ok(false);
        }
        if line.starts_with('#') {
            if !self.data_seen {
                match protocol::header(line) {
                    Ok(c) => {
                        self.columns = c;
                        self.onboard.restart();
                    }
                    Err(Refusal::Header(why)) => writeln!(out, "# header: {why}; the columns stay as they were")?,
                    Err(_) => {}
                }
            }
            return Ok(false);
        }
        self.data_seen = true;
        self.lines += 1;
        let parsed = match protocol::parse::<T>(&self.columns, line) {
            Ok(p) => p,
            Err(r) => {
                self.refused += 1;
                match r {
                    Refusal::Count(got, want) => writeln!(out, "# line {}: {got} columns, expected {want}; answering 0 V", self.lines)?,
                    Refusal::Number(col) => writeln!(out, "# line {}: column {col} is not a finite number; answering 0 V", self.lines)?,
                    Refusal::Header(_) => {}
                }
                let t = line.split(|c: char| c == ',' || c.is_whitespace()).find(|s| !s.is_empty()).unwrap_or("nan");
                let t = if protocol::number::<T>(t).is_some() { t } else { "nan" };
                protocol::answer(out, t, &omnitrack_core::nalgebra::SVector::<T, 4>::zeros())?;
                return Ok(true);
            }
        };
        let poses = parsed.pose.as_slice();
        let o = self.onboard.period(&Input { t_s: parsed.t_s, wheels: parsed.wheels, gyro_rad_s: parsed.gyro_rad_s, poses, state: None });
        match o.status.event {
            Event::None => {}
            Event::Restarted { previous_s } => writeln!(
                out,
                "# line {}: resync: t went back from {} s; the estimator and controller restart here",
                self.lines,
                Approx(previous_s)
            )?,
            e => {
                self.refused += 1;
                match e {
                    Event::TimeNotIncreasing { previous_s } => {
                        writeln!(out, "# line {}: t does not come after {} s; answering 0 V", self.lines, Approx(previous_s))?
                    }
                    Event::Implausible { which: 0, value, .. } => {
                        writeln!(out, "# line {}: gyro {} rad/s is beyond its range; answering 0 V", self.lines, Approx(value))?
                    }
                    Event::Implausible { which, value, .. } => {
                        writeln!(out, "# line {}: wheel {which} at {} rad/s is beyond its range; answering 0 V", self.lines, Approx(value))?
                    }
                    Event::Gap { gap_s, .. } => {
                        writeln!(out, "# line {}: watchdog: {} s since the previous measurement; answering 0 V", self.lines, Approx(gap_s))?
                    }
                    _ => writeln!(out, "# line {}: the controller's voltages were not finite; answering 0 V; restarted", self.lines)?,
                }
            }
        }
        protocol::answer(out, parsed.t_text, &o.u_v)?;
        Ok(true)
    }
}
