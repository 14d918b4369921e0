//! `measurements.csv`: what a robot's sensors produced and the voltages it was given, one row
//! per control period, the same whether a simulated run or a real robot (through the bridge)
//! wrote it:
//!
//! `t, w1..wN, gyro, pose_t, x, y, theta, u1..uN`
//!
//! `t` s; `w1..wN` the wheel spins from the encoders, rad/s; `gyro` the yaw rate, rad/s;
//! `pose_t, x, y, theta` a pose measurement (taken at `pose_t`, arriving in this period) in
//! m and rad; `u1..uN` the voltages applied from `t` on, V. A value a sensor did not give is
//! `nan` (no gyro, no pose this period). This is what the sensors produced, not the truth.
//! Read back, the header is the one schema of a measurement row
//! ([`omnitrack_core::onboard::columns`]): any order, `c1..cN` counts for `w1..wN`, `gyro`
//! and the pose optional, `pose_t` defaulting to `t`.

use std::io::{self, Write};

use omnitrack_core::onboard::columns::{Columns, Expect};

use crate::record::log::CsvRows;
use crate::run::closed_loop::{Observer, Sample};

/// Writes `measurements.csv` rows as a run goes.
pub struct MeasurementRecorder<'w, const N: usize> {
    sink: CsvRows<&'w mut dyn Write>,
    /// The rows' layout (the schema's, with the gyro and the voltages).
    layout: Columns,
    row: Vec<f64>,
    error: Option<io::Error>,
}

impl<'w, const N: usize> MeasurementRecorder<'w, N> {
    /// A recorder writing to `w` (the header now).
    pub fn new(w: &'w mut dyn Write) -> io::Result<Self> {
        let layout = Columns::written(N, true, true);
        Ok(Self { sink: CsvRows::new(w, &crate::bridge::names(&layout))?, layout, row: vec![0.0; layout.count], error: None })
    }

    /// Flushes the rows; the first write error, if any.
    pub fn finish(self) -> io::Result<()> {
        if let Some(e) = self.error {
            return Err(e);
        }
        self.sink.finish()
    }
}

impl<const N: usize> Observer<N> for MeasurementRecorder<'_, N> {
    fn observe(&mut self, s: &Sample<'_, N>) {
        let Some(m) = s.measurements else { return };
        if self.error.is_some() {
            return;
        }
        let reading = omnitrack_core::onboard::columns::Reading { t_s: s.t_s, ..m.reading() };
        self.layout.write(&reading, Some(&s.command.u), &mut self.row);
        if let Err(e) = self.sink.write_row(&self.row) {
            self.error = Some(e);
        }
    }
}

/// A measurements file read back.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementLog {
    /// Number of wheels.
    pub wheels: usize,
    /// Times, s.
    pub t_s: Vec<f64>,
    /// Wheel spins per row, rad/s.
    pub wheel_speeds_rad_s: Vec<Vec<f64>>,
    /// Gyro per row (NaN: none), rad/s.
    pub gyro_rad_s: Vec<f64>,
    /// Pose measurement per row, if one arrived: (taken at, x, y, θ).
    pub poses: Vec<Option<[f64; 4]>>,
    /// Voltages per row, V.
    pub voltages_v: Vec<Vec<f64>>,
}

/// What is wrong with a measurements file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasurementError {
    /// A column the format needs is missing.
    #[error("{file}: no `{column}` column (the header must be t, w1..wN or c1..cN, [gyro], [pose_t], [x, y, theta], u1..uN)")]
    Missing {
        /// The file.
        file: String,
        /// The column.
        column: String,
    },
    /// A header that is not a measurement row's.
    #[error("{file}: header: {why} (the header must be t, w1..wN or c1..cN, [gyro], [pose_t], [x, y, theta], u1..uN)")]
    Header {
        /// The file.
        file: String,
        /// What is wrong.
        why: String,
    },
    /// Counts without the encoder's resolution.
    #[error(
        "{file}: encoder counts (c1..cN) need the counts per wheel revolution (--counts-per-wheel-rev: lines x 4 for quadrature x the gear ratio), or give the wheel spins w1..wN in rad/s"
    )]
    Counts {
        /// The file.
        file: String,
    },
    /// Counts that jump as a counter wraps.
    #[error("{file}: row {row}: c{wheel} jumps by {jump} counts in one period (a counter that wraps?): unwrap the counts, or give w1..wN")]
    Wrap {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// 1-based wheel.
        wheel: usize,
        /// The jump.
        jump: f64,
    },
    /// A row that is not numbers, or has the wrong length (a truncated file).
    #[error("{file}: row {row}: {why}")]
    Row {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// What is wrong.
        why: String,
    },
    /// Time not increasing.
    #[error("{file}: row {row}: t = {t} s is not after the previous row's {previous} s (time must increase)")]
    Time {
        /// The file.
        file: String,
        /// 1-based data row.
        row: usize,
        /// Its time.
        t: f64,
        /// The previous row's.
        previous: f64,
    },
}

impl MeasurementLog {
    /// Parses `text` (named `file` in messages): wheel spins `w1..wN`, or encoder counts
    /// `c1..cN` given `counts_per_wheel_rev` (turned into the spins over each period, as the
    /// simulated sensors do; a jump of more than a quarter turn of the wheel in one period is
    /// taken for a counter that wrapped, and refused). The header is read by the one schema of
    /// a measurement row ([`omnitrack_core::onboard::columns`], as the bridge's and the
    /// firmware's input lines are): any order, `gyro` and the pose optional, `pose_t`
    /// defaulting to the row's `t`, and a column of no known name refused.
    pub fn parse_counts(text: &str, file: &str, counts_per_wheel_rev: Option<f64>) -> Result<Self, MeasurementError> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
        let c = header_columns(&header, file)?;
        let per_count = match (c.counts, counts_per_wheel_rev.filter(|c| c.is_finite() && *c > 0.0)) {
            (false, _) => None,
            (true, Some(cpr)) => Some(cpr),
            (true, None) => return Err(MeasurementError::Counts { file: file.into() }),
        };
        let wheels = c.wheel_count();
        let mut log =
            MeasurementLog { wheels, t_s: vec![], wheel_speeds_rad_s: vec![], gyro_rad_s: vec![], poses: vec![], voltages_v: vec![] };
        let mut previous_counts: Option<Vec<f64>> = None;
        for (k, line) in lines.enumerate() {
            let row = Row { file, row: k + 1, header: &header, cells: line.split(',').collect() };
            if row.cells.len() != header.len() {
                return Err(row.err(format!("{} values where the header has {} (a truncated file?)", row.cells.len(), header.len())));
            }
            let t = row.finite(c.t)?;
            if let Some(&previous) = log.t_s.last()
                && t <= previous
            {
                return Err(MeasurementError::Time { file: file.into(), row: row.row, t, previous });
            }
            let w: Vec<f64> = c.wheels().iter().map(|&i| row.finite(i)).collect::<Result<_, _>>()?;
            let spins = match per_count {
                None => w,
                Some(cpr) => {
                    let spins = spins_from_counts(&w, previous_counts.as_deref(), t - log.t_s.last().copied().unwrap_or(t), cpr)
                        .map_err(|(wheel, jump)| MeasurementError::Wrap { file: file.into(), row: row.row, wheel, jump })?;
                    previous_counts = Some(w);
                    spins
                }
            };
            log.t_s.push(t);
            log.wheel_speeds_rad_s.push(spins);
            let volts = c.voltages().expect("a recording's header has its voltages");
            log.voltages_v.push(volts.iter().map(|&i| row.finite(i)).collect::<Result<_, _>>()?);
            log.gyro_rad_s.push(match c.gyro {
                Some(i) => row.maybe(i)?,
                None => f64::NAN,
            });
            log.poses.push(match c.pose {
                Some([x, y, th]) => {
                    let taken = match c.pose_t {
                        Some(i) => row.maybe(i)?,
                        None => t,
                    };
                    let v = [taken, row.maybe(x)?, row.maybe(y)?, row.maybe(th)?];
                    v.iter().all(|x| x.is_finite()).then_some(v)
                }
                None => None,
            });
        }
        Ok(log)
    }

    /// Parses `text` (named `file` in messages): [`MeasurementLog::parse_counts`] for wheel
    /// spins.
    pub fn parse(text: &str, file: &str) -> Result<Self, MeasurementError> {
        Self::parse_counts(text, file, None)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether it has no rows.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
}

/// The layout of a measurements file's `header`, or why it is not one.
fn header_columns(header: &[&str], file: &str) -> Result<Columns, MeasurementError> {
    use omnitrack_core::onboard::columns::HeaderError;
    Columns::from_names(header.iter().copied(), Expect { wheels: None, voltages: true }).map_err(|e| {
        let missing = |column: String| MeasurementError::Missing { file: file.into(), column };
        match e {
            HeaderError::NoTime => missing("t".into()),
            HeaderError::NoVoltage(k) => missing(format!("u{k}")),
            HeaderError::Wheels if header.contains(&"w1") && header.contains(&"c1") => {
                MeasurementError::Header { file: file.into(), why: e.why().into() }
            }
            HeaderError::Wheels => missing("w1".into()),
            HeaderError::Unknown(i) => MeasurementError::Header { file: file.into(), why: format!("unknown column `{}`", header[i]) },
            HeaderError::Twice(i) => MeasurementError::Header { file: file.into(), why: format!("column `{}` given twice", header[i]) },
            other => MeasurementError::Header { file: file.into(), why: other.why().into() },
        }
    })
}

/// The wheel spins over a period of `dt_s` from encoder counts `now` and the previous row's
/// (none at the first row: 0), `cpr` counts per wheel revolution; a jump of more than a
/// quarter turn is a counter that wrapped: (1-based wheel, jump).
fn spins_from_counts(now: &[f64], before: Option<&[f64]>, dt_s: f64, cpr: f64) -> Result<Vec<f64>, (usize, f64)> {
    let Some(before) = before else { return Ok(vec![0.0; now.len()]) };
    let per_count = core::f64::consts::TAU / cpr;
    now.iter()
        .zip(before)
        .enumerate()
        .map(|(w, (n, b))| {
            let jump = n - b;
            if jump.abs() > 0.25 * cpr { Err((w + 1, jump)) } else { Ok(jump * per_count / dt_s) }
        })
        .collect()
}

/// One data row of a measurements file, for reading its cells with messages that name it.
struct Row<'a> {
    file: &'a str,
    row: usize,
    header: &'a [&'a str],
    cells: Vec<&'a str>,
}

impl Row<'_> {
    fn err(&self, why: String) -> MeasurementError {
        MeasurementError::Row { file: self.file.into(), row: self.row, why }
    }

    fn num(&self, c: usize) -> Result<f64, MeasurementError> {
        let v = self.cells[c].trim();
        v.parse::<f64>().map_err(|_| self.err(format!("`{v}` in column {} is not a number", self.header[c])))
    }

    fn finite(&self, c: usize) -> Result<f64, MeasurementError> {
        let v = self.num(c)?;
        if v.is_finite() { Ok(v) } else { Err(self.err(format!("{} = {v}: must be finite", self.header[c]))) }
    }

    /// `nan` says "none this period"; an infinity is a broken sensor or writer, refused.
    fn maybe(&self, c: usize) -> Result<f64, MeasurementError> {
        let v = self.num(c)?;
        if v.is_infinite() { Err(self.err(format!("{} = {v}: must be finite, or nan for none", self.header[c]))) } else { Ok(v) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_infinite_gyro_or_pose_is_refused_and_nan_means_none() {
        let head = "t,w1,w2,w3,w4,gyro,pose_t,x,y,theta,u1,u2,u3,u4\n";
        let row = |gyro: &str, x: &str| format!("0.001,1,2,3,4,{gyro},0.001,{x},0,0,1,1,1,1\n");
        let text = format!("{head}{}{}", row("nan", "nan"), row("0.5", "0.2").replacen("0.001", "0.002", 1));
        let log = MeasurementLog::parse(&text, "m.csv").unwrap();
        assert!(log.gyro_rad_s[0].is_nan() && log.poses[0].is_none());
        assert_eq!((log.gyro_rad_s[1], log.poses[1]), (0.5, Some([0.001, 0.2, 0.0, 0.0])));
        for (gyro, x, column) in [("inf", "0", "gyro"), ("-inf", "0", "gyro"), ("0", "inf", "x")] {
            let text = format!("{head}{}", row(gyro, x));
            let e = MeasurementLog::parse(&text, "m.csv").unwrap_err().to_string();
            assert!(e.contains(&format!("{column} = ")) && e.contains("must be finite, or nan for none") && e.contains("m.csv"), "{e}");
        }
    }

    #[test]
    fn the_files_read_a_header_as_the_bridge_does() {
        // one schema: the same header read by the bridge (input lines) and as a file (with the
        // voltages) puts every measurement in the same column
        for h in ["t,w1,w2,w3,w4", "theta,x,y,pose_t,gyro,w4,w3,w2,w1,t", "t,c1,c2,c3,c4,gyro", "x,y,theta,t,w1,w2,w3,w4"] {
            let bridge = crate::bridge::header(h, 4).unwrap();
            let file_header: Vec<&str> = h.split(',').chain(["u1", "u2", "u3", "u4"]).collect();
            let file = header_columns(&file_header, "m.csv").unwrap();
            assert_eq!(
                (bridge.t, bridge.wheels(), bridge.counts, bridge.gyro, bridge.pose, bridge.pose_t),
                (file.t, file.wheels(), file.counts, file.gyro, file.pose, file.pose_t),
                "{h}"
            );
            assert_eq!(crate::bridge::names(&bridge), h.split(',').collect::<Vec<_>>());
        }
    }

    #[test]
    fn a_pose_without_its_time_is_taken_at_the_rows_time_and_a_bad_header_is_refused() {
        // the files once needed pose_t to read a pose at all, where the bridge defaults it to t
        let text = "t,w1,w2,w3,w4,x,y,theta,u1,u2,u3,u4\n0.5,1,2,3,4,0.1,0.2,0.3,1,1,1,1\n";
        let log = MeasurementLog::parse(text, "m.csv").unwrap();
        assert_eq!((log.poses[0], log.gyro_rad_s[0].is_nan()), (Some([0.5, 0.1, 0.2, 0.3]), true));
        for (header, says) in [
            ("t,w1,w2,w3,w4,x,y,u1,u2,u3,u4", "a pose needs all of x, y, theta"),
            ("t,w1,w2,w3,w4,speed,u1,u2,u3,u4", "unknown column `speed`"),
            ("t,w1,w2,w3,u1,u2,u3,u4", "unknown column `u4`"),
            ("t,w1,w2,w3,w4,u1,u1,u2,u3,u4", "column `u1` given twice"),
            ("t,w1,w2,c1,c2,u1,u2", "need w1..wN (rad/s) or c1..cN (counts), not both"),
            ("t,w1,w2,w3,w4,u1,u2,u4", "no `u3` column"),
        ] {
            let e = MeasurementLog::parse(&format!("{header}\n"), "m.csv").unwrap_err().to_string();
            assert!(e.starts_with("m.csv: ") && e.contains(says), "{header}: {e}");
        }
    }
}
