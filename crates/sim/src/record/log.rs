//! A run's data: named columns, one row per sample, SI units.

use std::io::{self, Write};

use crate::run::closed_loop::{Observer, Sample};

/// A table of `f64` with named columns, stored row-major.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Log {
    columns: Vec<String>,
    data: Vec<f64>,
}

impl Log {
    /// An empty log with these columns.
    pub fn new(columns: Vec<String>) -> Self {
        Self { columns, data: Vec::new() }
    }

    /// Column names, in order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        if self.columns.is_empty() { 0 } else { self.data.len() / self.columns.len() }
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Appends a row; it must have one value per column.
    pub fn push_row(&mut self, row: &[f64]) {
        assert_eq!(row.len(), self.columns.len(), "a log row needs one value per column");
        self.data.extend_from_slice(row);
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.columns.len();
        &self.data[i * w..(i + 1) * w]
    }

    /// The values of column `name`, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.columns.iter().position(|n| n == name)?;
        let w = self.columns.len();
        Some(self.data.iter().skip(c).step_by(w).copied().collect())
    }

    /// Writes the log as CSV: a header line, then one line per row. Values are written in
    /// their shortest round-trip form ([`push_number`]), so reading them back gives the same
    /// `f64`.
    pub fn write_csv<W: Write>(&self, w: W) -> io::Result<()> {
        let mut out = CsvRows::new(w, &self.columns)?;
        for i in 0..self.len() {
            out.write_row(self.row(i))?;
        }
        out.finish()
    }
}

/// Rows of numbers written as CSV as they come (`csv`), each number by [`push_number`].
pub struct CsvRows<W: Write> {
    out: csv::Writer<W>,
    field: String,
}

impl<W: Write> CsvRows<W> {
    /// A writer that has written the header line `columns`.
    pub fn new(w: W, columns: &[String]) -> io::Result<Self> {
        let mut out = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(w);
        out.write_record(columns).map_err(io::Error::other)?;
        Ok(Self { out, field: String::new() })
    }

    /// Writes one row.
    pub fn write_row(&mut self, row: &[f64]) -> io::Result<()> {
        for v in row {
            self.field.clear();
            push_number(&mut self.field, *v);
            self.out.write_field(&self.field).map_err(io::Error::other)?;
        }
        self.out.write_record(None::<&[u8]>).map_err(io::Error::other)
    }

    /// Flushes what is buffered.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// Appends `v` in its shortest form that reads back to the same `f64`: integers without a
/// decimal point (`0`, `1`, `-3`), else `ryu`'s shortest round-trip digits, in scientific
/// notation for tiny and huge magnitudes (`8.610394105295563e-22` rather than 22 zeros first).
pub fn push_number(out: &mut String, v: f64) {
    if v.fract() == 0.0 && v.abs() < 1e15 && !(v == 0.0 && v.is_sign_negative()) {
        out.push_str(itoa::Buffer::new().format(v as i64));
    } else {
        out.push_str(ryu::Buffer::new().format(v));
    }
}

/// Records every sample of a run into a [`Log`] with the standard columns:
///
/// `t, x, y, theta, vx, vy, omega, x_d, y_d, theta_d, vx_d, vy_d, omega_d, ex, ey, etheta,
/// u1..uN, saturated`
///
/// Pose and desired pose in the world frame (m, m, rad); `vx, vy, omega` the body twist
/// V_R; `vx_d, vy_d, omega_d` the desired body twist `T(θ_d)⁻¹ Ẋ_d`; `ex, ey, etheta` the
/// world-frame tracking error (heading wrapped); `u1..uN` the voltages held over the period
/// starting at `t` (V); `saturated` 1 when the voltage limit changed them.
///
/// Memory stays bounded however long the run: [`LogRecorder::keep_every`] keeps only every
/// k-th row in memory (for plots), and [`LogRecorder::streaming`] writes every row to a CSV
/// sink as it comes.
pub struct LogRecorder<'w, const N: usize> {
    log: Log,
    row: Vec<f64>,
    wheels: bool,
    estimates: bool,
    keep_every: usize,
    keep: bool,
    seen: usize,
    sink: Option<CsvRows<&'w mut dyn Write>>,
    error: Option<io::Error>,
}

impl<'w, const N: usize> LogRecorder<'w, N> {
    /// An empty recorder; `wheels`: also the per-wheel columns (`w`, `slip`, `load`,
    /// `traction_use`, `i`, `z`, `f`: the hub force, N, each `1..N`); `estimates`: also the
    /// estimate and slip-signal columns.
    pub fn new(wheels: bool, estimates: bool) -> Self {
        let mut cols: Vec<String> =
            ["t", "x", "y", "theta", "vx", "vy", "omega", "x_d", "y_d", "theta_d", "vx_d", "vy_d", "omega_d", "ex", "ey", "etheta"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        cols.extend((1..=N).map(|i| format!("u{i}")));
        cols.push("saturated".into());
        if wheels {
            for name in ["w", "slip", "load", "traction_use", "i", "z", "f"] {
                cols.extend((1..=N).map(|i| format!("{name}{i}")));
            }
        }
        if estimates {
            cols.extend(
                ["x_hat", "y_hat", "theta_hat", "vx_hat", "vy_hat", "omega_hat", "slip_signal", "slip_flag"].iter().map(|s| s.to_string()),
            );
        }
        let w = cols.len();
        Self {
            log: Log::new(cols),
            row: Vec::with_capacity(w),
            wheels,
            estimates,
            keep_every: 1,
            keep: true,
            seen: 0,
            sink: None,
            error: None,
        }
    }

    /// Keeps only rows 0, k, 2k, … (and the last) in memory; `None`: none at all.
    pub fn keep_every(mut self, k: Option<usize>) -> Self {
        self.keep = k.is_some();
        self.keep_every = k.unwrap_or(1).max(1);
        self
    }

    /// Also writes every row, as CSV with the header first, to `w`.
    pub fn streaming(mut self, w: &'w mut dyn Write) -> Self {
        match CsvRows::new(w, self.log.columns()) {
            Ok(c) => self.sink = Some(c),
            Err(e) => self.error = Some(e),
        }
        self
    }

    /// The rows kept, and whether every streamed row was written (the first error, if not).
    pub fn finish(self) -> (Log, io::Result<()>) {
        let written = match (self.error, self.sink) {
            (Some(e), _) => Err(e),
            (None, Some(sink)) => sink.finish(),
            (None, None) => Ok(()),
        };
        (self.log, written)
    }

    /// The rows kept.
    pub fn into_log(self) -> Log {
        self.log
    }
}

impl<const N: usize> Observer<N> for LogRecorder<'_, N> {
    fn observe(&mut self, s: &Sample<'_, N>) {
        let r = s.reference;
        let vd = omnitrack_core::world_to_body(r.pose_world.z, &r.velocity_world);
        let (e, _) = s.true_error();
        self.row.clear();
        self.row.push(s.t_s);
        self.row.extend(s.pose_world.iter());
        self.row.extend(s.twist_body.iter());
        self.row.extend(r.pose_world.iter());
        self.row.extend(vd.iter());
        self.row.extend(e.iter());
        self.row.extend(s.command.u.iter());
        self.row.push(if s.command.saturated { 1.0 } else { 0.0 });
        if self.wheels {
            match s.wheels {
                Some(w) => {
                    for a in [&w.speed_rad_s, &w.slip_m_s, &w.load_n, &w.traction_use, &w.current_a, &w.ride_height_m, &w.hub_force_n] {
                        self.row.extend_from_slice(a);
                    }
                }
                None => self.row.extend(std::iter::repeat_n(f64::NAN, 7 * N)),
            }
        }
        if self.estimates {
            self.row.extend(s.estimate.pose_world.iter());
            self.row.extend(s.estimate.twist_body.iter());
            self.row.push(s.feedback.slip_signal_m_s);
            self.row.push(if s.feedback.slip { 1.0 } else { 0.0 });
        }
        if self.keep && (self.seen.is_multiple_of(self.keep_every) || s.last) {
            self.log.push_row(&self.row);
        }
        self.seen += 1;
        if let Some(sink) = self.sink.as_mut()
            && self.error.is_none()
            && let Err(e) = sink.write_row(&self.row)
        {
            self.error = Some(e);
        }
    }

    fn wants_wheels(&self) -> bool {
        self.wheels
    }

    fn stop(&self) -> bool {
        // a log that cannot be written (a full disk) ends the run rather than losing its tail
        self.error.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_values_exactly() {
        let mut log = Log::new(vec!["t".into(), "x".into()]);
        log.push_row(&[0.1, 1.0 / 3.0]);
        log.push_row(&[0.2, -2.5e-17]);
        let mut buf = Vec::new();
        log.write_csv(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,x"));
        let vals: Vec<f64> = lines.next().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(vals, vec![0.1, 1.0 / 3.0]);
        assert_eq!(log.column("x").unwrap(), vec![1.0 / 3.0, -2.5e-17]);
        assert!(log.column("nope").is_none());
    }

    #[test]
    fn tiny_and_huge_numbers_are_written_with_an_exponent_and_read_back_exactly() {
        for v in [8.610394105295563e-22, -2.5e-17, 3.0e20, 1e-4, 0.0, -0.0, 42.5, 1.0 / 3.0, 9.999e15, 1e16, f64::MIN_POSITIVE] {
            let mut s = String::new();
            push_number(&mut s, v);
            assert!(s.len() <= 24, "{v}: {s}");
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{v}: {s}");
        }
        let mut s = String::new();
        push_number(&mut s, 8.610394105295563e-22);
        assert_eq!(s, "8.610394105295563e-22");
    }
}
