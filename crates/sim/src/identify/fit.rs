//! The structured fit: the body, each wheel's drive, and the floor's creep between them.
//!
//! A rolling wheel is not rigidly tied to the floor: to pass a hub force `f` its rim runs
//! ahead of the contact by the creep `s = −v_s σ⁻¹(f / (μ N))` (linear for small forces:
//! `s ≈ −k f / N`, `k = v_s / μ`). So the twist the encoders show, `V_w = J⁺ R ω`, is not the
//! body's: the body runs behind by `J⁺ s`. At μ 0.5 that is 5 % of the speed in steady driving
//! and far more while accelerating, and a model fitted to `V_w` as if it were rigid comes out
//! 12 % off (with the body's true twist, just as far the other way: the creep acts as added mass
//! and damping, so no rigid model fits both).
//!
//! The fit therefore keeps the model's physical structure and splits it where the creep sits:
//!
//! - each wheel: `f_i = k_u,i u_i − c_h,i R ω_i − m_r R ω̇_i` (drive force per volt, back-EMF
//!   and hub damping, reflected rotor inertia `m_r`, the guess's);
//! - the body: `M V̇ + m (−ω V_y, ω V_x, 0) = H f − c_r H_Fᵀ H_F V`, `M = diag(m, m, I)`;
//! - the creep: `V = V_w + J⁺ s(f)`.
//!
//! Integrated over short windows whose ends are local means (so no quantised encoder speed is
//! differentiated or taken at a single sample), the x and y rows are linear in
//! `(k_u, c_h, c_r)` for a given `k`; the yaw row carries `I` times the creep-corrected twist,
//! solved by a short fixed-point iteration. The creep `k` is the one that leaves the least
//! residual (a scan, then golden section). `G⁻¹E` and `G⁻¹H'` are rebuilt from the structure:
//! `G = M + m_r H J`, `E = H diag(c_h) J + c_r H_Fᵀ H_F`, `H' = H diag(k_u)`. Without creep
//! (`k = 0`) this is the rigid model's fit, per wheel.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};
use omnitrack_core::SlipLaw;

use super::series::{Geometry, Series, end_diffs, trapezoid, v3};
use super::{IdentifyError, IdentifyOptions};
use crate::record::measurements::MeasurementLog;
use crate::spec::error::ScenarioError;
use crate::spec::robot::RobotSpec;

/// What the structured fit gives.
pub(super) struct Fit {
    /// `[I, c_r, k_u (N), c_h (N)]`.
    pub theta: Vec<f64>,
    /// Its covariance.
    pub cov: DMatrix<f64>,
    /// The creep coefficient `k = v_s / μ`, m/s.
    pub creep_m_s: f64,
    /// Whether the creep search ended at its upper bound.
    pub creep_at_bound: bool,
    /// Held-out R² per axis.
    pub r2: [f64; 3],
    /// Windows fitted, held out, left out for slip.
    pub windows: (usize, usize, usize),
}

/// The most unknowns: `2 + 2N` for the most wheels a layout has.
const MAX_P: usize = 2 + 2 * 8;

/// One window's integrals, each a difference of local means at its two ends.
#[derive(Clone)]
struct Window {
    /// Twist from the wheels: ΔV_w, ∫V_w.
    dvw: Vector3<f64>,
    ivw: Vector3<f64>,
    /// `∫(−ω V_y, ω V_x, 0)` of the wheels' twist.
    ic: Vector3<f64>,
    /// Per wheel: Δ(R ω), ∫R ω, ∫u.
    drw: Vec<f64>,
    irw: Vec<f64>,
    iu: Vec<f64>,
    /// The creep's parts (`V = V_w + k (q_0 + Σ k_u,i q_u,i + Σ c_h,i q_w,i)`): Δq and ∫q of
    /// each, in that order (1 + 2N).
    dq: Vec<Vector3<f64>>,
    iq: Vec<Vector3<f64>>,
    held: bool,
}

/// The structure, for the regression and for rebuilding the matrices.
pub(super) struct Structure<const N: usize> {
    pub j: SMatrix<f64, N, 3>,
    pub h: SMatrix<f64, 3, N>,
    pub hfhf: Matrix3<f64>,
    pub mass: f64,
    pub m_r: f64,
}

impl<const N: usize> Structure<N> {
    /// `G⁻¹E`, `G⁻¹H'` and `m G⁻¹[:, 0..2]` of `[I, c_r, k_u, c_h]`.
    pub fn matrices(&self, th: &[f64]) -> Option<(Matrix3<f64>, SMatrix<f64, 3, N>, SMatrix<f64, 3, 2>)> {
        let g = Matrix3::from_diagonal(&Vector3::new(self.mass, self.mass, th[0])) + self.h * self.j * self.m_r;
        let ch = SVector::<f64, N>::from_fn(|i, _| th[2 + N + i]);
        let ku = SVector::<f64, N>::from_fn(|i, _| th[2 + i]);
        let e = self.h * SMatrix::<f64, N, N>::from_diagonal(&ch) * self.j + self.hfhf * th[1];
        let hp = self.h * SMatrix::<f64, N, N>::from_diagonal(&ku);
        let gi = g.try_inverse()?;
        Some((gi * e, gi * hp, SMatrix::<f64, 3, 2>::from_fn(|r, c| self.mass * gi[(r, c)])))
    }
}

/// The regression, once the logs are series: what every step of the fit reads.
struct Problem<'a, const N: usize> {
    st: Structure<N>,
    pinv: SMatrix<f64, 3, N>,
    /// The reflected rotor inertia for this mass, kg; the mass, kg.
    m_r: f64,
    mass: f64,
    law: SlipLaw,
    floor_mu: Option<f64>,
    opts: &'a IdentifyOptions,
    /// Each axis' weight (the yaw rows in force units).
    weights: [f64; 3],
    /// Unknowns; every `every`-th window held out; windows in all.
    pdim: usize,
    every: usize,
    total: usize,
    series: Vec<(Series<N>, usize)>,
}

/// A least-squares solution: θ, the residual sum of squares, the (unscaled) covariance and the
/// rows fitted.
type Solution = (Vec<f64>, f64, DMatrix<f64>, usize);

/// The corrected twist's window integrals at creep `k` and `th`.
fn corrected<const N: usize>(w: &Window, k: f64, th: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
    let (mut dv, mut iv) = (w.dvw + w.dq[0] * k, w.ivw + w.iq[0] * k);
    for i in 0..2 * N {
        dv += w.dq[1 + i] * (k * th[2 + i]);
        iv += w.iq[1 + i] * (k * th[2 + i]);
    }
    (dv, iv)
}

impl<const N: usize> Problem<'_, N> {
    /// The windows' integrals of everything but the creep's parts (which depend on the law's
    /// weights, and with a saturating law on θ), and how many were left out: with the floor's
    /// μ known, a window whose wheels pass more than `traction_use_limit` of their grip (by the
    /// fitted drive's forces over the static loads) is left out too, since a symmetric slip,
    /// all wheels at once along a rigid motion, is one the slip signal cannot see.
    fn windows(&self, theta: Option<&[f64]>) -> (Vec<Window>, usize) {
        let floor_mu = self.floor_mu;
        let law = self.law;
        let m_r = self.m_r;
        let pinv = self.pinv;
        let opts = self.opts;
        let every = self.every;
        let total = self.total;
        let mut out = Vec::with_capacity(total);
        let mut over = 0;
        let mut index = 0;
        for (s, h) in &self.series {
            let n = s.t.len();
            let vw_inc = trapezoid(&s.t, &s.vw, 3);
            let c: Vec<f64> = (0..n).flat_map(|i| [-s.vw[i * 3 + 2] * s.vw[i * 3 + 1], s.vw[i * 3 + 2] * s.vw[i * 3], 0.0]).collect();
            let c_inc = trapezoid(&s.t, &c, 3);
            let vwd = end_diffs(&s.vw, &vw_inc, 3, &s.spans, *h);
            let cd = end_diffs(&c, &c_inc, 3, &s.spans, *h);
            let rwd = end_diffs(&s.rw, &trapezoid(&s.t, &s.rw, N), N, &s.spans, *h);
            let ud = end_diffs(&s.u_held, &s.u_inc, N, &s.spans, *h);
            // the creep's parts per sample: s_i = −k g_i (k_u,i u_i − c_h,i R ω_i − m_r R ω̇_i) / N_i
            // with g the law's σ⁻¹(y)/y at the current forces (1 for the linear creep)
            let g: Vec<f64> = (0..n * N)
                .map(|k| match (theta, floor_mu) {
                    (Some(th), Some(mu)) => {
                        let w = k % N;
                        let f = th[2 + w] * s.u_held[k] - th[2 + N + w] * s.rw[k] - m_r * s.rw_dot[k];
                        let y = f / (mu * s.load[k]);
                        if y.abs() < 1e-9 { 1.0 } else { law.inverse(y) / y }
                    }
                    _ => 1.0,
                })
                .collect();
            let mut parts = Vec::with_capacity(1 + 2 * N);
            for part in 0..1 + 2 * N {
                let q: Vec<f64> = (0..n)
                    .flat_map(|i| {
                        let mut sv = SVector::<f64, N>::zeros();
                        for w in 0..N {
                            let k = i * N + w;
                            let scale = g[k] / s.load[k];
                            sv[w] = if part == 0 {
                                scale * m_r * s.rw_dot[k]
                            } else if part == 1 + w {
                                -scale * s.u_held[k]
                            } else if part == 1 + N + w {
                                scale * s.rw[k]
                            } else {
                                0.0
                            };
                        }
                        let v = pinv * sv;
                        [v.x, v.y, v.z]
                    })
                    .collect();
                parts.push(end_diffs(&q, &trapezoid(&s.t, &q, 3), 3, &s.spans, *h));
            }
            let use_of = |i: usize| -> f64 {
                match (theta, floor_mu) {
                    (Some(th), Some(mu)) => (0..N).fold(0.0_f64, |m, w| {
                        let k = i * N + w;
                        let f = th[2 + w] * s.u_held[k] - th[2 + N + w] * s.rw[k] - m_r * s.rw_dot[k];
                        m.max((f / (mu * s.load[k])).abs())
                    }),
                    _ => 0.0,
                }
            };
            for (k, &(a, b)) in s.spans.iter().enumerate() {
                if (a - h..=b + h).any(|i| use_of(i) > opts.traction_use_limit) {
                    over += 1;
                    continue;
                }
                out.push(Window {
                    dvw: v3(&vwd[k].0),
                    ivw: v3(&vwd[k].1),
                    ic: v3(&cd[k].1),
                    drw: rwd[k].0.clone(),
                    irw: rwd[k].1.clone(),
                    iu: ud[k].1.clone(),
                    dq: parts.iter().map(|p| v3(&p[k].0)).collect(),
                    iq: parts.iter().map(|p| v3(&p[k].1)).collect(),
                    held: index % every == every - 1,
                });
                index += 1;
            }
        }
        (out, over)
    }

    /// One window's three rows at creep `k`, with `th_p` for the yaw row's I and the roller
    /// term (fixed-size rows: the search solves thousands of times).
    fn rows(&self, w: &Window, k: f64, th_p: &[f64]) -> [([f64; MAX_P], f64); 3] {
        let mass = self.mass;
        let m_r = self.m_r;
        let weights = self.weights;
        let st = &self.st;
        let (dv_p, iv_p) = corrected::<N>(w, k, th_p);
        let roller = st.hfhf * iv_p;
        let hdrw: Vector3<f64> = st.h * SVector::<f64, N>::from_column_slice(&w.drw);
        core::array::from_fn(|a| {
            let mut x = [0.0; MAX_P];
            x[1] = roller[a];
            for i in 0..N {
                let hai = st.h[(a, i)];
                x[2 + i] = -hai * w.iu[i];
                x[2 + N + i] = hai * w.irw[i];
            }
            let y = if a < 2 {
                for i in 0..N {
                    x[2 + i] += mass * k * w.dq[1 + i][a];
                    x[2 + N + i] += mass * k * w.dq[1 + N + i][a];
                }
                -(mass * (w.dvw[a] + k * w.dq[0][a]) + m_r * hdrw[a] + mass * w.ic[a])
            } else {
                x[0] = dv_p[2];
                -m_r * hdrw[2]
            };
            for v in x.iter_mut() {
                *v *= weights[a];
            }
            (x, y * weights[a])
        })
    }

    /// Least squares of the fitted windows' rows (normal equations, columns scaled).
    fn solve(&self, ws: &[Window], k: f64, th_p: &[f64]) -> Option<Solution> {
        let pdim = self.pdim;
        let mut xtx = [[0.0; MAX_P]; MAX_P];
        let mut xty = [0.0; MAX_P];
        let mut yty = 0.0;
        let mut count = 0;
        for w in ws.iter().filter(|w| !w.held) {
            for (x, y) in self.rows(w, k, th_p) {
                for r in 0..pdim {
                    xty[r] += x[r] * y;
                    let xr = x[r];
                    for c in r..pdim {
                        xtx[r][c] += xr * x[c];
                    }
                }
                yty += y * y;
                count += 1;
            }
        }
        let xtx = DMatrix::<f64>::from_fn(pdim, pdim, |r, c| if c >= r { xtx[r][c] } else { xtx[c][r] });
        let xty = DVector::<f64>::from_fn(pdim, |r, _| xty[r]);
        let scale = DVector::from_fn(pdim, |r, _| xtx[(r, r)].sqrt().max(1e-300));
        let xs = DMatrix::from_fn(pdim, pdim, |r, c| xtx[(r, c)] / (scale[r] * scale[c]));
        let inv = xs.cholesky()?.inverse();
        let ts = &inv * DVector::from_fn(pdim, |r, _| xty[r] / scale[r]);
        let th: Vec<f64> = (0..pdim).map(|r| ts[r] / scale[r]).collect();
        let thv = DVector::from_column_slice(&th);
        let rss = (yty - 2.0 * thv.dot(&xty) + (thv.transpose() * &xtx * &thv)[(0, 0)]).max(0.0);
        let cov = DMatrix::from_fn(pdim, pdim, |r, c| inv[(r, c)] / (scale[r] * scale[c]));
        th.iter().all(|v| v.is_finite()).then_some((th, rss, cov, count))
    }

    /// At creep `k`: the yaw row's I and the roller term iterated to a fixed point
    /// (`iterations` caps it: the search, warm-started, compares residuals after a few).
    fn at_most(&self, ws: &[Window], k: f64, start: &[f64], iterations: usize) -> Option<Solution> {
        let mut th = start.to_vec();
        let mut last = None;
        for _ in 0..iterations {
            let (next, rss, cov, count) = self.solve(ws, k, &th)?;
            let change = next.iter().zip(&th).map(|(a, b)| (a - b).abs() / a.abs().max(1e-12)).fold(0.0, f64::max);
            th = next;
            last = Some((th.clone(), rss, cov, count));
            if change < 1e-8 {
                break;
            }
        }
        last
    }

    /// [`Problem::at_most`] to convergence (40 iterations at most).
    fn at(&self, ws: &[Window], k: f64, start: &[f64]) -> Option<Solution> {
        self.at_most(ws, k, start, 40)
    }

    /// The creep that leaves the least residual in `[lo, hi]`: a scan of `grid` cells, then
    /// golden section in the best one; with its θ.
    fn search(&self, ws: &[Window], start: &[f64], lo: f64, hi: f64, grid: usize) -> (f64, Vec<f64>) {
        // each evaluation starts from the one before (k moves little between them)
        let warm = core::cell::RefCell::new(start.to_vec());
        let eval = |k: f64| {
            let from = warm.borrow().clone();
            // a drive that pulls backwards, or damping that drives, is no answer
            let physical = |th: &[f64]| th[0] > 0.0 && th[2..].iter().all(|v| *v > 0.0);
            self.at_most(ws, k, &from, 3).filter(|r| physical(&r.0)).map_or((f64::INFINITY, start.to_vec()), |(th, rss, _, _)| {
                *warm.borrow_mut() = th.clone();
                (rss, th)
            })
        };
        let node = |jj: usize| lo + (hi - lo) * jj as f64 / grid as f64;
        let (mut best_j, mut best) = (0, eval(node(0)));
        for jj in 1..=grid {
            let e = eval(node(jj));
            if e.0 < best.0 {
                best = e;
                best_j = jj;
            }
        }
        let (mut a, mut b) = (node(best_j.max(1) - 1), node((best_j + 1).min(grid)));
        let phi = 0.5 * (5.0_f64.sqrt() - 1.0);
        let (mut x1, mut x2) = (b - phi * (b - a), a + phi * (b - a));
        let (mut f1, mut f2) = (eval(x1).0, eval(x2).0);
        while b - a > 1e-3 * hi.max(1e-9) {
            if f1 < f2 {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - phi * (b - a);
                f1 = eval(x1).0;
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + phi * (b - a);
                f2 = eval(x2).0;
            }
        }
        let k = 0.5 * (a + b);
        let e = eval(k);
        if e.0 <= best.0 { (k, e.1) } else { (node(best_j), best.1) }
    }

    /// R² of the held-out windows' velocity changes (the creep-corrected twist), per axis.
    fn held_out_r2(&self, windows: &[Window], k: f64, th: &[f64]) -> [f64; 3] {
        let mass = self.mass;
        let weights = self.weights;
        // R² of the held-out windows' velocity changes (the creep-corrected twist)
        let mut sums = [(0.0, 0.0, 0.0, 0usize); 3];
        for w in windows.iter().filter(|w| w.held) {
            let (dv, _) = corrected::<N>(w, k, th);
            for (a, (x, y)) in self.rows(w, k, th).iter().enumerate() {
                let pred: f64 = x.iter().zip(th).map(|(a, b)| a * b).sum();
                let inertia = if a < 2 { mass } else { th[0] };
                let err = (y - pred) / (weights[a] * inertia);
                sums[a].0 += err * err;
                sums[a].1 += dv[a];
                sums[a].2 += dv[a] * dv[a];
                sums[a].3 += 1;
            }
        }
        sums.map(|(res, s, s2, n)| {
            let tot = s2 - s * s / n.max(1) as f64;
            if n > 0 && tot > 0.0 { 1.0 - res / tot } else { f64::NAN }
        })
    }
}

/// Fits the structure to `logs`. `floor_mu`: the floor's μ when known (the creep then follows
/// the guess's slip law, `s = −k μ σ⁻¹(f / (μ N))`), else the linear creep `s = −k f / N`.
pub(super) fn fit<const N: usize>(
    robot: &RobotSpec,
    logs: &[MeasurementLog],
    opts: &IdentifyOptions,
    mass: f64,
    floor_mu: Option<f64>,
) -> Result<(Fit, Structure<N>), IdentifyError> {
    let layout = robot.layout::<N>()?;
    let j = *layout.j();
    let jtj_inv = (j.transpose() * j).try_inverse().ok_or(IdentifyError::Robot(ScenarioError::WheelCount(N)))?;
    let pinv = jtj_inv * j.transpose();
    let p = &robot.params;
    let m_r = omnitrack_core::Drive::new(p).reflected_inertia * mass / p.mass;
    let st = Structure { j, h: layout.h(), hfhf: layout.h_f().transpose() * layout.h_f(), mass, m_r };
    let gravity = robot.contact.map_or(9.81, |c| c.contact.gravity_m_s2);
    let law = robot.contact.map_or(SlipLaw::Tanh, |c| c.contact.slip_law);
    let split = omnitrack_core::LoadSplit::new(&layout).ok_or(IdentifyError::Robot(ScenarioError::WheelCount(N)))?;
    let loads = split.loads_standing(mass, gravity, 0.0, &nalgebra::Vector2::zeros());
    let cog_height = robot.contact.map_or(0.0, |c| c.contact.cog_height_m);
    let geometry = Geometry { j, pinv, radius: p.wheel_radius, split, mass, gravity, cog_height };
    let mut peak_v = Vector3::<f64>::zeros();
    let mut series = Vec::new();
    for log in logs {
        if let Some((s, h, peak)) = Series::<N>::from_log(log, opts, &geometry)? {
            peak_v = peak_v.zip_map(&peak, f64::max);
            series.push((s, h));
        }
    }
    for (axis, v, threshold, name) in [(0, 0.05, "0.05 m/s", "x"), (1, 0.05, "0.05 m/s", "y"), (2, 0.2, "0.2 rad/s", "rotation")] {
        if peak_v[axis] < v {
            return Err(IdentifyError::Excitation { axis: name, threshold });
        }
    }
    let pdim = 2 + 2 * N;
    let total: usize = series.iter().map(|(s, _)| s.spans.len()).sum();
    let slipped: usize = series.iter().map(|(s, _)| s.slipped).sum();
    let every = (1.0 / opts.holdout.clamp(0.05, 0.5)).round() as usize;
    let need = 4 * pdim;
    let fit_n = total - total / every;
    if fit_n < need {
        return Err(IdentifyError::Short { windows: total, window_s: opts.window_s, need: need + need / 3 });
    }
    let mean_load = loads.iter().sum::<f64>() / N as f64;
    // the yaw rows in force units: divided by the wheels' mean distance
    let l_mean = layout.positions().iter().map(|q| q.norm()).sum::<f64>() / N as f64;
    let weights = [1.0, 1.0, 1.0 / l_mean.max(1e-9)];
    let pb = Problem { st, pinv, m_r, mass, law, floor_mu, opts, weights, pdim, every, total, series };
    let (mut windows, mut over) = pb.windows(None);
    // the rigid fit first (k = 0: the yaw row needs no iteration)
    let zero = vec![0.0; pb.pdim];
    let (rigid, _, _, _) = pb.at(&windows, 0.0, &zero).ok_or(IdentifyError::Short { windows: total, window_s: opts.window_s, need })?;
    // the guess's drive, as forces for this mass: where the fit with a known μ starts (which
    // windows pass the grip is judged by it first; a rigid fit to a log that slips much can be
    // far off)
    let drive = omnitrack_core::Drive::new(p);
    let s_m = mass / p.mass;
    let mut guess_th = vec![p.inertia_z * s_m, drive.roller_damping * s_m];
    guess_th.extend(core::iter::repeat_n(drive.force_per_volt * s_m, N));
    guess_th.extend(core::iter::repeat_n((drive.back_emf_damping + drive.hub_damping) * s_m, N));
    // creep up to twice the guess's drive damping (s / v = 2 in steady driving): far past any
    // floor
    let c_h_guess = guess_th[2 + N];
    let k_max = if c_h_guess > 0.0 { 2.0 * mean_load / c_h_guess } else { 0.0 };
    let (mut k, mut th) = (0.0, if floor_mu.is_some() { guess_th.clone() } else { rigid.clone() });
    if !opts.creep && floor_mu.is_some() {
        // rigid, but with the windows past the grip left out as below
        for _ in 0..3 {
            (windows, over) = pb.windows(Some(&th));
            th = pb.at(&windows, 0.0, &th).map(|r| r.0).ok_or(IdentifyError::Short { windows: total, window_s: opts.window_s, need })?;
        }
    } else if floor_mu.is_some() {
        // the law's weights and the grip each window uses depend on the forces: taken from the
        // fit before (first the guess's drive), three times
        for pass in 0..3 {
            (windows, over) = pb.windows(Some(&th));
            let (lo, hi, grid): (f64, f64, usize) = if pass == 0 { (0.0, k_max, 8) } else { (0.7 * k, (1.3 * k).min(k_max), 4) };
            let (k2, th2) = pb.search(&windows, &th, lo, hi, grid);
            // past the narrow bracket's edge: the whole range again
            (k, th) = if pass > 0 && (k2 <= lo * 1.001 || k2 >= hi * 0.999) && hi < k_max {
                pb.search(&windows, &th, 0.0, k_max, 8)
            } else {
                (k2, th2)
            };
        }
    } else if opts.creep {
        (k, th) = pb.search(&windows, &rigid, 0.0, k_max, 12);
    }
    let (th, rss_final, cov, count) =
        pb.at(&windows, k, &th).ok_or(IdentifyError::Short { windows: total, window_s: opts.window_s, need })?;
    // σ² from the residual: the covariance of the scaled normal equations times it
    let s2 = rss_final / (count.saturating_sub(pb.pdim)).max(1) as f64;
    let cov = cov * s2;
    let r2 = pb.held_out_r2(&windows, k, &th);
    let held = windows.iter().filter(|w| w.held).count();
    let at_bound = k_max > 0.0 && k > 0.999 * k_max;
    Ok((Fit { theta: th, cov, creep_m_s: k, creep_at_bound: at_bound, r2, windows: (windows.len() - held, held, slipped + over) }, pb.st))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_structure_rebuilds_the_models_matrices_entry_by_entry() {
        let robot = RobotSpec::paper();
        let layout = robot.layout::<4>().unwrap();
        let p = &robot.params;
        let drive = omnitrack_core::Drive::new(p);
        let st = Structure::<4> {
            j: *layout.j(),
            h: layout.h(),
            hfhf: layout.h_f().transpose() * layout.h_f(),
            mass: p.mass,
            m_r: drive.reflected_inertia,
        };
        let mut th = vec![p.inertia_z, drive.roller_damping];
        th.extend([drive.force_per_volt; 4]);
        th.extend([drive.back_emf_damping + drive.hub_damping; 4]);
        let (a, b, k) = st.matrices(&th).unwrap();
        let m = robot.model::<4>(omnitrack_core::ModelVariant::Consistent).unwrap();
        let (a0, b0) = (m.g_inv() * m.e(), m.g_inv() * m.h_prime());
        for r in 0..3 {
            for c in 0..3 {
                assert!((a[(r, c)] - a0[(r, c)]).abs() < 1e-9 * a0.amax(), "G^-1 E ({r}, {c}): {} against {}", a[(r, c)], a0[(r, c)]);
            }
            for c in 0..4 {
                assert!((b[(r, c)] - b0[(r, c)]).abs() < 1e-9 * b0.amax(), "G^-1 H' ({r}, {c})");
            }
            for c in 0..2 {
                assert!((k[(r, c)] - p.mass * m.g_inv()[(r, c)]).abs() < 1e-12, "m G^-1 ({r}, {c})");
            }
        }
    }
}
