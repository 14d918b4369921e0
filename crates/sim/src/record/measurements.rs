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

use std::io::{self, Write};

use crate::record::log::CsvRows;
use crate::run::closed_loop::{Observer, Sample};

/// The column names for `n` wheels.
pub fn columns(n: usize) -> Vec<String> {
    let mut c = vec!["t".to_string()];
    c.extend((1..=n).map(|i| format!("w{i}")));
    c.extend(["gyro", "pose_t", "x", "y", "theta"].map(String::from));
    c.extend((1..=n).map(|i| format!("u{i}")));
    c
}

/// Writes `measurements.csv` rows as a run goes.
pub struct MeasurementRecorder<'w, const N: usize> {
    sink: CsvRows<&'w mut dyn Write>,
    row: Vec<f64>,
    error: Option<io::Error>,
}

impl<'w, const N: usize> MeasurementRecorder<'w, N> {
    /// A recorder writing to `w` (the header now).
    pub fn new(w: &'w mut dyn Write) -> io::Result<Self> {
        Ok(Self { sink: CsvRows::new(w, &columns(N))?, row: Vec::with_capacity(2 * N + 6), error: None })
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
        let r = &mut self.row;
        r.clear();
        r.push(s.t_s);
        r.extend(m.wheel_speeds_rad_s.iter());
        r.push(m.gyro_rad_s.unwrap_or(f64::NAN));
        match m.poses.last() {
            Some((t, p)) => r.extend([*t, p.x, p.y, p.z]),
            None => r.extend([f64::NAN; 4]),
        }
        r.extend(s.command.u.iter());
        if let Err(e) = self.sink.write_row(r) {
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
    #[error("{file}: no `{column}` column (the header must be t, w1..wN, [gyro], [pose_t, x, y, theta], u1..uN)")]
    Missing {
        /// The file.
        file: String,
        /// The column.
        column: String,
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
    /// taken for a counter that wrapped, and refused).
    pub fn parse_counts(text: &str, file: &str, counts_per_wheel_rev: Option<f64>) -> Result<Self, MeasurementError> {
        let first = text.lines().find(|l| !l.trim().is_empty() && !l.starts_with('#')).unwrap_or("");
        let header: Vec<&str> = first.split(',').map(str::trim).collect();
        if !header.contains(&"c1") || header.contains(&"w1") {
            return Self::parse(text, file);
        }
        let Some(cpr) = counts_per_wheel_rev.filter(|c| c.is_finite() && *c > 0.0) else {
            return Err(MeasurementError::Counts { file: file.into() });
        };
        // the same text with c columns renamed w, then the counts turned into spins
        let renamed: String = text.replacen(
            first,
            &header
                .iter()
                .map(|h| h.replacen('c', "w", usize::from(h.starts_with('c') && h[1..].parse::<u32>().is_ok())))
                .collect::<Vec<_>>()
                .join(","),
            1,
        );
        let mut log = Self::parse(&renamed, file)?;
        let per_count = core::f64::consts::TAU / cpr;
        let counts = std::mem::take(&mut log.wheel_speeds_rad_s);
        let mut previous: Option<(&Vec<f64>, f64)> = None;
        for (k, (c, &t)) in counts.iter().zip(&log.t_s).enumerate() {
            let mut spins = vec![0.0; c.len()];
            if let Some((c0, t0)) = previous {
                for (w, (spin, (now, before))) in spins.iter_mut().zip(c.iter().zip(c0)).enumerate() {
                    let jump = now - before;
                    if jump.abs() > 0.25 * cpr {
                        return Err(MeasurementError::Wrap { file: file.into(), row: k + 1, wheel: w + 1, jump });
                    }
                    *spin = jump * per_count / (t - t0);
                }
            }
            log.wheel_speeds_rad_s.push(spins);
            previous = Some((c, t));
        }
        Ok(log)
    }

    /// Parses `text` (named `file` in messages).
    pub fn parse(text: &str, file: &str) -> Result<Self, MeasurementError> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
        let header: Vec<String> = lines.next().unwrap_or("").split(',').map(|h| h.trim().to_string()).collect();
        let find = |name: &str| header.iter().position(|h| h == name);
        let missing = |c: &str| MeasurementError::Missing { file: file.into(), column: c.into() };
        let t_col = find("t").ok_or_else(|| missing("t"))?;
        if find("c1").is_some() && find("w1").is_none() {
            return Err(MeasurementError::Counts { file: file.into() });
        }
        let wheels = (1..).take_while(|i| find(&format!("w{i}")).is_some()).count();
        if wheels == 0 {
            return Err(missing("w1"));
        }
        let w_cols: Vec<usize> = (1..=wheels).map(|i| find(&format!("w{i}")).expect("counted")).collect();
        let u_cols: Vec<usize> =
            (1..=wheels).map(|i| find(&format!("u{i}")).ok_or_else(|| missing(&format!("u{i}")))).collect::<Result<_, _>>()?;
        let gyro = find("gyro");
        let pose: Option<[usize; 4]> = match (find("pose_t"), find("x"), find("y"), find("theta")) {
            (Some(a), Some(b), Some(c), Some(d)) => Some([a, b, c, d]),
            _ => None,
        };
        let mut log =
            MeasurementLog { wheels, t_s: vec![], wheel_speeds_rad_s: vec![], gyro_rad_s: vec![], poses: vec![], voltages_v: vec![] };
        for (k, line) in lines.enumerate() {
            let row = k + 1;
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != header.len() {
                return Err(MeasurementError::Row {
                    file: file.into(),
                    row,
                    why: format!("{} values where the header has {} (a truncated file?)", cells.len(), header.len()),
                });
            }
            let num = |c: usize| -> Result<f64, MeasurementError> {
                let v = cells[c].trim();
                v.parse::<f64>().map_err(|_| MeasurementError::Row {
                    file: file.into(),
                    row,
                    why: format!("`{v}` in column {} is not a number", header[c]),
                })
            };
            let finite = |c: usize| -> Result<f64, MeasurementError> {
                let v = num(c)?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(MeasurementError::Row { file: file.into(), row, why: format!("{} = {v}: must be finite", header[c]) })
                }
            };
            let t = finite(t_col)?;
            if let Some(&previous) = log.t_s.last()
                && t <= previous
            {
                return Err(MeasurementError::Time { file: file.into(), row, t, previous });
            }
            log.t_s.push(t);
            log.wheel_speeds_rad_s.push(w_cols.iter().map(|&c| finite(c)).collect::<Result<_, _>>()?);
            log.voltages_v.push(u_cols.iter().map(|&c| finite(c)).collect::<Result<_, _>>()?);
            // `nan` says "none this period"; an infinity is a broken sensor or writer, refused
            let maybe = |c: usize| -> Result<f64, MeasurementError> {
                let v = num(c)?;
                if v.is_infinite() {
                    Err(MeasurementError::Row {
                        file: file.into(),
                        row,
                        why: format!("{} = {v}: must be finite, or nan for none", header[c]),
                    })
                } else {
                    Ok(v)
                }
            };
            log.gyro_rad_s.push(match gyro {
                Some(c) => maybe(c)?,
                None => f64::NAN,
            });
            log.poses.push(match pose {
                Some(cols) => {
                    let v = [maybe(cols[0])?, maybe(cols[1])?, maybe(cols[2])?, maybe(cols[3])?];
                    v.iter().all(|x| x.is_finite()).then_some(v)
                }
                None => None,
            });
        }
        Ok(log)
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
}
