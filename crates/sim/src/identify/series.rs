//! A log made ready for the fit: its per-sample signals (the wheels' rim speeds and their
//! rates, the held voltages, the loads, the wheels' twist) and the windows it is cut into,
//! with the integrals of a window as differences of local means at its ends.

use nalgebra::{SMatrix, SVector, Vector3};
use omnitrack_core::LoadSplit;

use super::{IdentifyError, IdentifyOptions};
use crate::record::measurements::MeasurementLog;

/// Differences of local means (half width `h` samples) between sample `a` and `b` of a
/// per-sample signal `x` (`d` values per sample) and of its running integral, whose
/// increments from sample i to i + 1 are `inc`.
pub(super) fn end_diffs(x: &[f64], inc: &[f64], d: usize, spans: &[(usize, usize)], h: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let n = x.len() / d;
    // cumulative sums of x and of its prefix integral, so a local mean is two reads
    let mut cx = vec![0.0; (n + 1) * d];
    let mut cp = vec![0.0; (n + 1) * d];
    let mut p = vec![0.0; d];
    for i in 0..n {
        for c in 0..d {
            if i > 0 {
                p[c] += inc[(i - 1) * d + c];
            }
            cx[(i + 1) * d + c] = cx[i * d + c] + x[i * d + c];
            cp[(i + 1) * d + c] = cp[i * d + c] + p[c];
        }
    }
    let w = (2 * h + 1) as f64;
    let mean = |cum: &[f64], i: usize, c: usize| (cum[(i + h + 1) * d + c] - cum[(i - h) * d + c]) / w;
    spans
        .iter()
        .map(|&(a, b)| {
            let dx = (0..d).map(|c| mean(&cx, b, c) - mean(&cx, a, c)).collect();
            let dp = (0..d).map(|c| mean(&cp, b, c) - mean(&cp, a, c)).collect();
            (dx, dp)
        })
        .collect()
}

/// Trapezoid increments of a per-sample signal.
pub(super) fn trapezoid(t: &[f64], x: &[f64], d: usize) -> Vec<f64> {
    let n = t.len();
    let mut inc = vec![0.0; (n.max(1) - 1) * d];
    for i in 0..n.saturating_sub(1) {
        let dt = t[i + 1] - t[i];
        for c in 0..d {
            inc[i * d + c] = 0.5 * (x[i * d + c] + x[(i + 1) * d + c]) * dt;
        }
    }
    inc
}

pub(super) fn v3(v: &[f64]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// What turning a log into [`Series`] needs of the robot.
pub(super) struct Geometry<const N: usize> {
    /// `J` and its pseudo-inverse: rim speeds to twist.
    pub j: SMatrix<f64, N, 3>,
    pub pinv: SMatrix<f64, 3, N>,
    /// Wheel radius, m.
    pub radius: f64,
    /// The loads' split and what it needs: mass, kg; gravity, m/s²; centre-of-gravity height, m.
    pub split: LoadSplit<f64, N>,
    pub mass: f64,
    pub gravity: f64,
    pub cog_height: f64,
}

/// The per-sample data of one log.
pub(super) struct Series<const N: usize> {
    pub t: Vec<f64>,
    /// R ω per sample (N), the voltage over each speed's averaging period (N), R ω̇ (N).
    pub rw: Vec<f64>,
    pub u_held: Vec<f64>,
    pub rw_dot: Vec<f64>,
    /// Each wheel's normal load (N): the weight and its transfer by the body's acceleration.
    pub load: Vec<f64>,
    /// Twist from the wheels (3).
    pub vw: Vec<f64>,
    /// Shifted-clock voltage increments (N).
    pub u_inc: Vec<f64>,
    /// Windows `(a, b)` kept, and how many were left out for slip.
    pub spans: Vec<(usize, usize)>,
    pub slipped: usize,
}

impl<const N: usize> Series<N> {
    /// `log` as series, its end-mean half width in samples and the largest |twist| it shows
    /// per axis; `None` for a log too short to have a period.
    pub fn from_log(
        log: &MeasurementLog,
        opts: &IdentifyOptions,
        g: &Geometry<N>,
    ) -> Result<Option<(Self, usize, Vector3<f64>)>, IdentifyError> {
        let mut peak_v = Vector3::<f64>::zeros();
        let Some(dt_mean) = super::mean_period::<N>(log)? else { return Ok(None) };
        let n = log.len();
        let m = ((opts.window_s / dt_mean).round() as usize).max(1);
        let h = (opts.end_average_s / dt_mean).round() as usize;
        let mut rw = Vec::with_capacity(n * N);
        let mut vw = Vec::with_capacity(n * 3);
        let mut slip = Vec::with_capacity(n);
        for w in &log.wheel_speeds_rad_s {
            let r = SVector::<f64, N>::from_iterator(w.iter().map(|x| x * g.radius));
            let v = g.pinv * r;
            peak_v = peak_v.zip_map(&v, |a, b| a.max(b.abs()));
            slip.push((r - g.j * v).norm());
            rw.extend(r.iter());
            vw.extend(v.iter());
        }
        // the measured speeds are period averages (at t − dt/2); the voltage held from row
        // i − 1 covers the half period before row i's measurement time
        let mut u_held = Vec::with_capacity(n * N);
        let mut u_inc = vec![0.0; (n - 1) * N];
        for i in 0..n {
            u_held.extend(&log.voltages_v[i.saturating_sub(1)]);
            if i + 1 < n {
                let dt = log.t_s[i + 1] - log.t_s[i];
                let dt_prev = if i > 0 { log.t_s[i] - log.t_s[i - 1] } else { 0.0 };
                for w in 0..N {
                    u_inc[i * N + w] = 0.5 * dt_prev * log.voltages_v[i.saturating_sub(1)][w] + 0.5 * dt * log.voltages_v[i][w];
                }
            }
        }
        // R ω̇ by a central difference over the end-mean width (only for the creep's small
        // rotor-inertia part)
        let hd = h.max(1);
        let mut rw_dot = vec![0.0; n * N];
        for i in 0..n {
            let (a, b) = (i.saturating_sub(hd), (i + hd).min(n - 1));
            if b > a {
                let dt = log.t_s[b] - log.t_s[a];
                for w in 0..N {
                    rw_dot[i * N + w] = (rw[b * N + w] - rw[a * N + w]) / dt;
                }
            }
        }
        // the loads shift with the body's acceleration (the centre of gravity's, in the body
        // frame: V̇ + ω × V), as the guess's centre-of-gravity height has it
        let mut load = Vec::with_capacity(n * N);
        for i in 0..n {
            let acc = g.pinv * SVector::<f64, N>::from_column_slice(&rw_dot[i * N..(i + 1) * N]);
            let (vx, vy, om) = (vw[i * 3], vw[i * 3 + 1], vw[i * 3 + 2]);
            let a = nalgebra::Vector2::new(acc.x - om * vy, acc.y + om * vx);
            let l = g.split.loads(g.mass, g.gravity, g.cog_height, &a);
            load.extend(l.iter().map(|v| v.max(0.05 * g.mass * g.gravity / N as f64)));
        }
        let mut spans = Vec::new();
        let mut slipped = 0;
        let mut a = h + 1;
        while a + m + h < n {
            if slip[a - h..=a + m + h].iter().any(|&s| s > opts.slip_threshold_m_s) {
                slipped += 1;
            } else {
                spans.push((a, a + m));
            }
            a += m;
        }
        Ok(Some((Series { t: log.t_s.clone(), rw, u_held, rw_dot, load, vw, u_inc, spans, slipped }, h, peak_v)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn end_differences_are_exact_for_a_ramp_and_its_integral() {
        // x = 3 t on a 1 ms grid: Δ of the local means is 3 Δt; of the running integral
        // (1.5 t²), 1.5 (t_b² − t_a²) — the means' spread is the same at both ends
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 1e-3).collect();
        let x: Vec<f64> = t.iter().map(|t| 3.0 * t).collect();
        let inc = trapezoid(&t, &x, 1);
        let d = end_diffs(&x, &inc, 1, &[(20, 70), (100, 150)], 10);
        for ((dx, dp), (a, b)) in d.iter().zip([(20, 70), (100, 150)]) {
            assert!((dx[0] - 3.0 * (t[b] - t[a])).abs() < 1e-12, "{dx:?}");
            assert!((dp[0] - 1.5 * (t[b] * t[b] - t[a] * t[a])).abs() < 1e-12, "{dp:?}");
        }
    }
}
