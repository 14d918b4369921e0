//! The bridge to a plant outside the program (a real robot's driver, another simulator):
//! one line of measurements in, one line of voltages out, every control period.
//!
//! # Protocol
//!
//! Input, one line per control period, numbers separated by spaces or commas. An optional
//! first line names the columns: `# t w1 w2 w3 w4 gyro pose_t x y theta` (any order):
//!
//! | column | unit | meaning |
//! | --- | --- | --- |
//! | `t` | s | measurement time (required, increasing) |
//! | `w1..wN` | rad/s | wheel spins, or |
//! | `c1..cN` | counts | encoder counts on the motor shafts since start (cumulative) |
//! | `gyro` | rad/s | yaw rate (optional) |
//! | `x y theta` | m, m, rad | a pose measurement (optional; `nan` or `-` when none this period) |
//! | `pose_t` | s | when that pose was taken (optional; default `t`) |
//!
//! Without a header the columns are `t w1..wN`.
//!
//! Output: exactly one answer per measurement line, in order: the measurement's time, then
//! N voltages, e.g. `0.012 -3.21 4.005 3.21 -4.005` (each the shortest decimal that reads back
//! to the same number), so a client can tell which measurement an answer belongs to. A line that cannot be read (too few or too many columns, text, NaN or
//! infinity where a number belongs, a wheel beyond any robot's speed) is answered with 0 V
//! (and its time, or `nan` when that cannot be read). Everything else the bridge says (why a
//! line was refused, the watchdog, a resynchronisation) is a line starting with `#`, which a
//! client skips. The program never panics on input.
//!
//! Time is the measurements' own: a gap between two measurement times longer than the
//! watchdog (`[bridge] watchdog_periods` control periods) is answered with 0 V and the
//! estimate coasts over it; a time that goes back (a driver restarted) restarts the bridge's
//! estimator and controller from that line. A plant slower than real time is never out of
//! step.

pub mod external;

use nalgebra::SVector;
use omnitrack_core::onboard::{Event, Limits, Onboard};
use omnitrack_core::{Estimator, Trajectory};

use crate::run::closed_loop::Seam;
use crate::run::controller::Controller;
use crate::sensing::feedback::{FeedbackInfo, HISTORY};

/// The column layout of the input lines: the core's one schema of a measurement row
/// (`t w1..wN` without a header, `Columns::speeds(N)`), read from a header by [`header`].
pub use omnitrack_core::onboard::columns::Columns;
use omnitrack_core::onboard::columns::{Expect, HeaderError};

/// Why a line was not used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LineError {
    /// The header is not understood.
    #[error("header: {0}")]
    Header(String),
    /// Wrong number of columns.
    #[error("{got} columns, expected {want}")]
    Count {
        /// Columns found.
        got: usize,
        /// Columns expected.
        want: usize,
    },
    /// A field that is not a number.
    #[error("column {column} (`{name}`): `{text}` is not a number")]
    NotANumber {
        /// 1-based column.
        column: usize,
        /// Its name.
        name: String,
        /// What was there.
        text: String,
    },
    /// NaN or infinity where a finite number is required.
    #[error("column {column} (`{name}`): {value} is not a finite number")]
    NotFinite {
        /// 1-based column.
        column: usize,
        /// Its name.
        name: String,
        /// The value.
        value: f64,
    },
    /// A measurement no robot can make (a wheel at hundreds of m/s): a corrupted line.
    #[error("column `{name}`: {value} {unit} is beyond the plausible ±{limit} {unit}")]
    Implausible {
        /// The measurement's name.
        name: String,
        /// Its value.
        value: f64,
        /// The bound.
        limit: f64,
        /// Its unit.
        unit: &'static str,
    },
    /// The controller's answer was not finite (its estimate had gone astray): 0 V is sent,
    /// and the estimator and controller restart.
    #[error("the controller's voltages were not finite; answering 0 V; the estimator and controller restart")]
    NonFiniteCommand,
    /// A gap in the measurements longer than the watchdog: answered with 0 V, the estimate
    /// coasted over it.
    #[error(
        "watchdog: {gap_s:.3} s since the previous measurement (at most {max_s:.3} s); answering 0 V, the estimate coasts over the gap"
    )]
    Gap {
        /// The gap, s.
        gap_s: f64,
        /// The watchdog's limit, s.
        max_s: f64,
    },
    /// Time did not increase.
    #[error("t = {t} s does not come after the previous t = {previous} s")]
    TimeNotIncreasing {
        /// This line's time.
        t: f64,
        /// The previous line's.
        previous: f64,
    },
}

/// The fields of a line: separated by spaces or commas.
fn fields(line: &str) -> impl Iterator<Item = &str> {
    line.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty())
}

/// A layout from a header line (`# t w1 … wN …`, any order) for a robot with `n` wheels.
pub fn header(line: &str, n: usize) -> Result<Columns, LineError> {
    let names: Vec<&str> = fields(line.trim_start_matches('#')).collect();
    Columns::from_names(names.iter().copied(), Expect { wheels: Some(n), voltages: false }).map_err(|e| {
        LineError::Header(match e {
            HeaderError::Unknown(i) => format!("unknown column `{}`", names[i]),
            HeaderError::Twice(i) => format!("column `{}` given twice (the second at column {})", names[i], i + 1),
            HeaderError::Wheels => format!("need `w1`..`w{n}` (rad/s) or `c1`..`c{n}` (counts), not both"),
            other => other.why().to_string(),
        })
    })
}

/// Every column's name, in order (a recording's header).
pub fn names(c: &Columns) -> Vec<String> {
    (0..c.count).map(|i| name(c, i)).collect()
}

fn name(c: &Columns, i: usize) -> String {
    c.column(i).map_or_else(|| format!("#{}", i + 1), |col| col.to_string())
}

/// Wheel speeds beyond this are refused as corrupted by default, rad/s (80 m/s at an 8 cm wheel).
pub const MAX_WHEEL_SPEED_RAD_S: f64 = 1e3;

/// A scenario's `[bridge]` table: the watchdog and the measurement ranges beyond which a line
/// is refused as corrupted.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BridgeSettings {
    /// Control periods of measurement time between two lines that trip the watchdog, [1, 1e6].
    pub watchdog_periods: u32,
    /// Wheel speeds beyond this are refused, rad/s, (0, 1e5].
    pub max_wheel_speed_rad_s: f64,
    /// Yaw rates beyond this are refused, rad/s, (0, 1e4].
    pub max_gyro_rad_s: f64,
}

impl Default for BridgeSettings {
    fn default() -> Self {
        Self { watchdog_periods: 50, max_wheel_speed_rad_s: MAX_WHEEL_SPEED_RAD_S, max_gyro_rad_s: MAX_GYRO_RAD_S }
    }
}

impl BridgeSettings {
    /// Every field in its range.
    pub fn validate(&self) -> Result<(), omnitrack_core::ParamError> {
        use omnitrack_core::error::{Domain, check};
        check("watchdog_periods", f64::from(self.watchdog_periods), "", Domain::Closed { min: 1.0, max: 1e6 })?;
        check("max_wheel_speed_rad_s", self.max_wheel_speed_rad_s, "rad/s", Domain::Closed { min: 1e-6, max: 1e5 })?;
        check("max_gyro_rad_s", self.max_gyro_rad_s, "rad/s", Domain::Closed { min: 1e-6, max: 1e4 })?;
        Ok(())
    }
}

/// Yaw rates beyond this are refused as corrupted, rad/s.
pub const MAX_GYRO_RAD_S: f64 = 100.0;

/// The controller and estimator behind the bridge, for a robot with N wheels: the line
/// protocol around the onboard loop ([`omnitrack_core::Onboard`]), which does the checks, the
/// watchdog, the restarts, the estimate and the control.
pub struct Bridge<const N: usize, Tr = crate::spec::trajectory::TrajectorySpec> {
    columns: Columns,
    onboard: Onboard<f64, Seam<Box<dyn Controller<N> + Send>>, Tr, N, HISTORY>,
    /// The last period the loop controlled.
    last: Option<omnitrack_core::onboard::Output<f64, N>>,
}

/// A line's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answer<const N: usize> {
    /// The voltages, V.
    pub u_v: SVector<f64, N>,
    /// The estimator's slip signal and counts.
    pub info: FeedbackInfo,
    /// When the time went back: the previous time, s (the estimator and controller restarted
    /// at this line).
    pub restarted_from_s: Option<f64>,
}

impl<const N: usize, Tr: Trajectory<f64>> Bridge<N, Tr> {
    /// A bridge with `estimator` (odometry or fused) and `controller` following `trajectory`;
    /// `limits`: the watchdog, the plausible ranges and the encoder's radians per count.
    pub fn new(
        columns: Columns,
        estimator: Estimator<f64, N, HISTORY>,
        controller: Box<dyn Controller<N> + Send>,
        trajectory: Tr,
        limits: Limits<f64>,
    ) -> Self {
        Self { columns, onboard: Onboard::new(Some(estimator), Seam::new(controller), trajectory, limits), last: None }
    }

    /// The trajectory (a commanded twist takes its commands here: `omnitrack control --ros2`).
    pub fn trajectory_mut(&mut self) -> &mut Tr {
        self.onboard.trajectory_mut()
    }

    /// The last period the loop controlled: its estimate, reference, voltages, the wheel spins
    /// it was given and its status.
    pub fn last(&self) -> Option<&omnitrack_core::onboard::Output<f64, N>> {
        self.last.as_ref()
    }

    /// The estimate's position uncertainty, m (one standard deviation along its worse axis);
    /// `None` for odometry, which has no covariance.
    pub fn position_sigma_m(&self) -> Option<f64> {
        self.onboard.estimator().and_then(|e| e.position_sigma_m())
    }

    /// The column layout.
    pub fn columns(&self) -> &Columns {
        &self.columns
    }

    /// Replaces the layout (a header line) and restarts.
    pub fn set_columns(&mut self, c: Columns) {
        self.columns = c;
        self.onboard.restart();
    }

    /// A line's values by column, without the time check (the recording's row).
    pub fn parse_values(&self, line: &str) -> Result<(f64, Vec<f64>), LineError> {
        let fields: Vec<&str> = fields(line).collect();
        if fields.len() != self.columns.count {
            return Err(LineError::Count { got: fields.len(), want: self.columns.count });
        }
        let v: Vec<f64> = fields.iter().map(|f| f.parse::<f64>().unwrap_or(f64::NAN)).collect();
        Ok((v[self.columns.t], v))
    }

    /// Reads one line; the measurements or why not. Does not change the bridge.
    pub fn parse(&self, line: &str) -> Result<(f64, Vec<f64>), LineError> {
        let fields: Vec<&str> = fields(line).collect();
        if fields.len() != self.columns.count {
            return Err(LineError::Count { got: fields.len(), want: self.columns.count });
        }
        let mut v = Vec::with_capacity(fields.len());
        for (i, f) in fields.iter().enumerate() {
            let pose = self.columns.is_pose(i);
            let x = if pose && (*f == "-" || f.eq_ignore_ascii_case("nan")) {
                f64::NAN
            } else {
                f.parse::<f64>().map_err(|_| LineError::NotANumber {
                    column: i + 1,
                    name: name(&self.columns, i),
                    text: (*f).to_string(),
                })?
            };
            if !(x.is_finite() || pose && x.is_nan()) {
                return Err(LineError::NotFinite { column: i + 1, name: name(&self.columns, i), value: x });
            }
            v.push(x);
        }
        Ok((v[self.columns.t], v))
    }

    /// One control period from an input line: the voltages, or why not (then 0 V is sent).
    pub fn line(&mut self, line: &str) -> Result<Answer<N>, LineError> {
        let (t, v) = self.parse(line)?;
        // the row's measurements by the core's schema, as the firmware takes them
        let reading = self.columns.reading::<f64, N>(|i| v[i], |i| Some(v[i] as i64)).map_err(|i| LineError::NotANumber {
            column: i + 1,
            name: name(&self.columns, i),
            text: v.get(i).map_or(String::new(), |x| x.to_string()),
        })?;
        let out = self.onboard.period(&reading.input());
        if out.command.is_some() {
            self.last = Some(out);
        }
        let info = (&out.status.estimator).into();
        match out.status.event {
            Event::None => Ok(Answer { u_v: out.u_v, info, restarted_from_s: None }),
            Event::Restarted { previous_s } => Ok(Answer { u_v: out.u_v, info, restarted_from_s: Some(previous_s) }),
            Event::TimeNotIncreasing { previous_s } => Err(LineError::TimeNotIncreasing { t, previous: previous_s }),
            Event::Implausible { which: 0, value, limit } => {
                Err(LineError::Implausible { name: "gyro".into(), value, limit, unit: "rad/s" })
            }
            Event::Implausible { which, value, limit } => {
                Err(LineError::Implausible { name: format!("wheel {which} speed"), value, limit, unit: "rad/s" })
            }
            Event::Gap { gap_s, max_s } => Err(LineError::Gap { gap_s, max_s }),
            Event::NonFiniteCommand | Event::NoState => Err(LineError::NonFiniteCommand),
        }
    }
}

/// An answer line: the measurement time `t` (as the client wrote it, `nan` if unreadable)
/// and N voltages, each in the shortest form that reads back to the same `f64` (so a
/// simulator on the other side reproduces an in-process run exactly): `0.012 -3.21 4.005 …`.
pub fn format_answer<const N: usize>(t: &str, u: &SVector<f64, N>) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(8 * N + t.len() + 1);
    s.push_str(t);
    for x in u.iter() {
        // + 0.0: no "-0"
        let _ = write!(s, " {}", x + 0.0);
    }
    s
}

/// The time field of a measurement line as written (the first field, or the `t` column of
/// `columns`), if it is a finite number; else `nan`.
pub fn time_field<'a>(columns: &Columns, line: &'a str) -> &'a str {
    let t = fields(line).nth(columns.t);
    match t {
        Some(f) if f.parse::<f64>().is_ok_and(f64::is_finite) => f,
        _ => "nan",
    }
}
