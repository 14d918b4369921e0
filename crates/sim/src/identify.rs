//! Identification of a robot's model from what its sensors measured and the voltages it was
//! given ([`crate::run::measurements`]).
//!
//! The model is `V̇ = −A V − K (−ω V_y, ω V_x) + B U` in the body frame, with `A = G⁻¹E`,
//! `B = G⁻¹H'` and `K = m G⁻¹[:, 0..2]` (eq. (17) solved for `V̇`). From voltages and motion
//! alone only these are identifiable: scaling G, E and H' together changes nothing a
//! controller does.
//!
//! The fit works on the integral of the model over short windows, so it never differentiates
//! a quantised encoder speed: over a window, `ΔV = −A ∫V − K ∫c + B ∫U`. The twist comes from
//! the wheel spins by least squares through the layout (`V = J⁺ R w`); a window in which the
//! wheels disagree with any rigid motion (the odometry's slip signal `‖(I − J J⁺) R w‖` above
//! a threshold) is left out. Ordinary least squares of the other windows gives
//! the parameters and their standard deviations; every fourth window, held out, gives R².

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

use crate::run::measurements::MeasurementLog;
use crate::run::scenario::{RobotSpec, ScenarioError};

/// How the fit is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyOptions {
    /// Window length, s.
    pub window_s: f64,
    /// Share of the windows held out for R² (every 1/holdout-th), [0.05, 0.5].
    pub holdout: f64,
    /// Slip signal above which a window is left out, m/s.
    pub slip_threshold_m_s: f64,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self { window_s: 0.05, holdout: 0.25, slip_threshold_m_s: 0.05 }
    }
}

/// An identified model.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// `G⁻¹E`, 1/s (rows x, y, θ).
    pub g_inv_e: Matrix3<f64>,
    /// Its standard deviations.
    pub g_inv_e_std: Matrix3<f64>,
    /// `G⁻¹H'`, rows x, y (m/s² per V) and θ (rad/s² per V), one column per wheel.
    pub g_inv_h: DMatrix<f64>,
    /// Its standard deviations.
    pub g_inv_h_std: DMatrix<f64>,
    /// `m G⁻¹[:, 0..2]`, the velocity-product coefficients (`None`: not excited, left out).
    pub coriolis: Option<SMatrix<f64, 3, 2>>,
    /// R² of the held-out windows' velocity changes, per axis (x, y, θ).
    pub r2_holdout: [f64; 3],
    /// Windows fitted, held out, and left out for slip.
    pub windows: (usize, usize, usize),
}

/// Why a log cannot be identified.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// The log's wheel count is not the robot's.
    #[error("the measurements have {log} wheels, the robot file {robot}")]
    Wheels {
        /// In the log.
        log: usize,
        /// In the robot file.
        robot: usize,
    },
    /// Too little data.
    #[error(
        "too short: {windows} usable windows of {window_s} s; identification needs at least {need} (give a longer log, e.g. `omnitrack experiment sysid`)"
    )]
    Short {
        /// Usable windows.
        windows: usize,
        /// Window length.
        window_s: f64,
        /// Needed.
        need: usize,
    },
    /// An axis never moved.
    #[error("no excitation in {axis}: its speed never exceeded {threshold} (the experiment must drive x, y and rotation, both signs)")]
    Excitation {
        /// x, y or rotation.
        axis: &'static str,
        /// The threshold.
        threshold: &'static str,
    },
    /// The robot's layout.
    #[error(transparent)]
    Robot(#[from] ScenarioError),
}

/// Identifies `A`, `B` (and `K`) for `robot`'s layout from `logs`.
pub fn identify(robot: &RobotSpec, logs: &[MeasurementLog], opts: IdentifyOptions) -> Result<Identified, IdentifyError> {
    crate::with_wheel_count!(robot.wheel_count(), identify_n(robot, logs, opts), n => Err(IdentifyError::Robot(ScenarioError::WheelCount(n))))
}

fn identify_n<const N: usize>(robot: &RobotSpec, logs: &[MeasurementLog], opts: IdentifyOptions) -> Result<Identified, IdentifyError> {
    let layout = robot.layout::<N>()?;
    let j = layout.j();
    let jtj_inv = (j.transpose() * j).try_inverse().ok_or(IdentifyError::Robot(ScenarioError::WheelCount(N)))?;
    let pinv = jtj_inv * j.transpose();
    let radius = robot.params.wheel_radius;
    // regressor rows (−∫V, ∫U, −∫c) and targets ΔV, window by window, in time order
    let mut rows: Vec<(Vec<f64>, Vector3<f64>)> = Vec::new();
    let mut slipped = 0;
    let mut peak_v = Vector3::<f64>::zeros();
    for log in logs {
        if log.wheels != N {
            return Err(IdentifyError::Wheels { log: log.wheels, robot: N });
        }
        let n = log.len();
        if n < 3 {
            continue;
        }
        let twist: Vec<Vector3<f64>> =
            log.wheel_speeds_rad_s.iter().map(|w| pinv * SVector::<f64, N>::from_iterator(w.iter().map(|x| x * radius))).collect();
        let slip: Vec<f64> = log
            .wheel_speeds_rad_s
            .iter()
            .zip(&twist)
            .map(|(w, v)| (SVector::<f64, N>::from_iterator(w.iter().map(|x| x * radius)) - j * v).norm())
            .collect();
        for v in &twist {
            peak_v = peak_v.zip_map(v, |a, b| a.max(b.abs()));
        }
        let dt_mean = (log.t_s[n - 1] - log.t_s[0]) / (n - 1) as f64;
        let m = ((opts.window_s / dt_mean).round() as usize).max(1);
        let mut k = 1;
        while k + m < n {
            // the measured speeds are period averages (at t − dt/2): the window runs between
            // rows k and k + m on that shifted clock; the voltage held from row j − 1 covers
            // the half period before row j's measurement time
            if slip[k..=k + m].iter().any(|&s| s > opts.slip_threshold_m_s) {
                slipped += 1;
                k += m;
                continue;
            }
            let mut int_v = Vector3::zeros();
            let mut int_c = nalgebra::Vector2::zeros();
            let mut int_u = vec![0.0; N];
            for i in k..k + m {
                let dt = log.t_s[i + 1] - log.t_s[i];
                let (a, b) = (twist[i], twist[i + 1]);
                int_v += (a + b) * (0.5 * dt);
                let c = |v: &Vector3<f64>| nalgebra::Vector2::new(-v.z * v.y, v.z * v.x);
                int_c += (c(&a) + c(&b)) * (0.5 * dt);
                // from t_i − dt/2 to t_{i+1} − dt/2: half of u_{i−1}, half of u_i
                let dt_prev = log.t_s[i] - log.t_s[i - 1];
                for (w, slot) in int_u.iter_mut().enumerate() {
                    *slot += 0.5 * dt_prev * log.voltages_v[i - 1][w] + 0.5 * dt * log.voltages_v[i][w];
                }
            }
            let mut x = vec![-int_v.x, -int_v.y, -int_v.z];
            x.extend(int_u);
            x.extend([-int_c.x, -int_c.y]);
            rows.push((x, twist[k + m] - twist[k]));
            k += m;
        }
    }
    for (axis, v, threshold, name) in [(0, 0.05, "0.05 m/s", "x"), (1, 0.05, "0.05 m/s", "y"), (2, 0.2, "0.2 rad/s", "rotation")] {
        if peak_v[axis] < v {
            return Err(IdentifyError::Excitation { axis: name, threshold });
        }
    }
    let p_full = 3 + N + 2;
    let need = 4 * p_full;
    // held out: every k-th window (k = 1 / holdout), so they see the same excitation as the fit
    let every = (1.0 / opts.holdout.clamp(0.05, 0.5)).round() as usize;
    let (fit_rows, held_rows): (Vec<_>, Vec<_>) = rows.iter().cloned().enumerate().partition(|(i, _)| i % every != every - 1);
    let fit_rows: Vec<_> = fit_rows.into_iter().map(|(_, r)| r).collect();
    let held_rows: Vec<_> = held_rows.into_iter().map(|(_, r)| r).collect();
    let (held, fit_n) = (held_rows.len(), fit_rows.len());
    if fit_n < need {
        return Err(IdentifyError::Short { windows: rows.len(), window_s: opts.window_s, need: need + need / 3 });
    }
    // the velocity-product columns: kept only if excited (they are zero when the robot never
    // turns while it translates)
    let cor_scale: f64 = rows.iter().map(|(x, _)| x[3 + N].abs() + x[4 + N].abs()).sum::<f64>();
    let lin_scale: f64 = rows.iter().map(|(x, _)| x[0].abs() + x[1].abs()).sum::<f64>();
    let with_cor = cor_scale > 0.05 * lin_scale;
    let p = if with_cor { p_full } else { 3 + N };
    let design = |r: &[(Vec<f64>, Vector3<f64>)]| {
        let x = DMatrix::from_fn(r.len(), p, |i, c| r[i].0[c]);
        let y = DMatrix::from_fn(r.len(), 3, |i, c| r[i].1[c]);
        (x, y)
    };
    let (x, y) = design(&fit_rows);
    // least squares by SVD (columns of different units: scaled to unit norm first)
    let scale = DVector::from_fn(p, |c, _| x.column(c).norm().max(1e-300));
    let xs = DMatrix::from_fn(x.nrows(), p, |i, c| x[(i, c)] / scale[c]);
    let svd = xs.clone().svd(true, true);
    let theta_s = svd.solve(&y, 1e-12).expect("SVD with U and V");
    let theta = DMatrix::from_fn(p, 3, |c, d| theta_s[(c, d)] / scale[c]);
    let resid = &y - &x * &theta;
    let dof = (x.nrows() - p) as f64;
    let xtx_inv = (xs.transpose() * &xs).try_inverse().unwrap_or_else(|| DMatrix::zeros(p, p));
    let std = DMatrix::from_fn(p, 3, |c, d| {
        let s2 = resid.column(d).norm_squared() / dof;
        (s2 * xtx_inv[(c, c)]).max(0.0).sqrt() / scale[c]
    });
    // R² on the held-out windows
    let (xh, yh) = design(&held_rows);
    let pred = &xh * &theta;
    let r2 = core::array::from_fn(|d| {
        let col = yh.column(d);
        let mean = col.mean();
        let tot: f64 = col.iter().map(|v| (v - mean).powi(2)).sum();
        let res: f64 = col.iter().zip(pred.column(d).iter()).map(|(a, b)| (a - b).powi(2)).sum();
        if tot > 0.0 { 1.0 - res / tot } else { f64::NAN }
    });
    let g_inv_e = Matrix3::from_fn(|d, c| theta[(c, d)]);
    let g_inv_e_std = Matrix3::from_fn(|d, c| std[(c, d)]);
    let g_inv_h = DMatrix::from_fn(3, N, |d, w| theta[(3 + w, d)]);
    let g_inv_h_std = DMatrix::from_fn(3, N, |d, w| std[(3 + w, d)]);
    let coriolis = with_cor.then(|| SMatrix::<f64, 3, 2>::from_fn(|d, c| theta[(3 + N + c, d)]));
    Ok(Identified { g_inv_e, g_inv_e_std, g_inv_h, g_inv_h_std, coriolis, r2_holdout: r2, windows: (fit_n, held, slipped) })
}

/// The physical parameters that reproduce an identified model, given the robot's mass (the
/// one quantity voltages and motion cannot show), its geometry and its motor's armature
/// resistance, back-EMF constant and rotor inertia (only `k2 / R_a` and the sum of back-EMF
/// and hub damping are identifiable, and with the mass fixed the rotor inertia only through
/// the weakly excited velocity products; these three are kept from the guess).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Physical {
    /// Mass, kg (as fixed).
    pub mass_kg: f64,
    /// Yaw inertia, kg m².
    pub inertia_kg_m2: f64,
    /// Motor + gear + wheel inertia at the motor shaft, kg m².
    pub rotor_inertia_kg_m2: f64,
    /// Torque constant, N m/A (with the guess's armature resistance).
    pub torque_constant_nm_per_a: f64,
    /// Hub friction at the motor shaft, N m per m/s of contact speed.
    pub hub_friction: f64,
    /// Roller friction, likewise.
    pub roller_friction: f64,
    /// How far the structured model misses the identified matrices: the largest entry error of
    /// `G⁻¹E` and `G⁻¹H'` rebuilt from these, relative to each row's largest entry.
    pub misfit: f64,
}

/// Why physical parameters cannot be had.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicalError {
    /// A parameter came out outside its physical range.
    #[error("the fit gives {what} = {value:.4}, outside its physical range: the log or the guess's geometry is off")]
    Range {
        /// Which.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The layout.
    #[error(transparent)]
    Robot(#[from] ScenarioError),
}

/// [`Physical`] for `id` on `guess`'s geometry and motor, with `mass_kg`.
pub fn physical(id: &Identified, guess: &RobotSpec, mass_kg: f64) -> Result<Physical, PhysicalError> {
    crate::with_wheel_count!(guess.wheel_count(), physical_n(id, guess, mass_kg), n => Err(PhysicalError::Robot(ScenarioError::WheelCount(n))))
}

fn physical_n<const N: usize>(id: &Identified, guess: &RobotSpec, mass_kg: f64) -> Result<Physical, PhysicalError> {
    let layout = guess.layout::<N>()?;
    let (j, h, hf) = (layout.j(), layout.h(), layout.h_f());
    let hj: Matrix3<f64> = h * j;
    let hfhf: Matrix3<f64> = hf.transpose() * hf;
    let b = SMatrix::<f64, 3, N>::from_fn(|r, c| id.g_inv_h[(r, c)]);
    let hjb = hj * b;
    // (diag(m, m, I) + m_r HJ) B = k_u H with the rotor's reflected inertia m_r from the
    // guess: linear in (I, k_u). (With the mass fixed, the mass and the rotor inertia are told
    // apart only by the velocity-product terms, m/(m + 2 m_r) here 0.98, which the experiment
    // shows to about 10 %: the rotor inertia is kept, as the datasheet gives it.)
    let m_r = omnitrack_core::Drive::new(&guess.params).reflected_inertia;
    let mut x = DMatrix::zeros(3 * N, 2);
    let mut y = DVector::zeros(3 * N);
    for r in 0..3 {
        for c in 0..N {
            let k = r * N + c;
            x[(k, 0)] = if r == 2 { b[(2, c)] } else { 0.0 };
            x[(k, 1)] = -h[(r, c)];
            y[k] = -m_r * hjb[(r, c)] - if r < 2 { mass_kg * b[(r, c)] } else { 0.0 };
        }
    }
    let sol = x.svd(true, true).solve(&y, 1e-14).expect("SVD with U and V");
    let (inertia, k_u) = (sol[0], sol[1]);
    for (what, value) in [("the yaw inertia (kg m^2)", inertia), ("the force per volt (N/V)", k_u)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(PhysicalError::Range { what, value });
        }
    }
    let g = Matrix3::from_diagonal(&Vector3::new(mass_kg, mass_kg, inertia)) + hj * m_r;
    let e = g * id.g_inv_e;
    // E = c_h HJ + c_r H_Fᵀ H_F, least squares over its nine entries
    let xe = DMatrix::from_fn(9, 2, |k, c| if c == 0 { hj[(k / 3, k % 3)] } else { hfhf[(k / 3, k % 3)] });
    let ye = DVector::from_fn(9, |k, _| e[(k / 3, k % 3)]);
    let se = xe.svd(true, true).solve(&ye, 1e-14).expect("SVD with U and V");
    let (c_h, c_r) = (se[0], se[1]);
    let p = &guess.params;
    let (r, n) = (p.wheel_radius, p.gear_ratio);
    let k2 = k_u * r * p.armature_resistance / n;
    let back_emf = n * n * k2 * p.back_emf_constant / (r * r * p.armature_resistance);
    let hub = (c_h - back_emf) * r / n;
    let roller = c_r * r / n;
    for (what, value) in [("the hub friction mu_t", hub), ("the roller friction mu_f", roller)] {
        if !(value.is_finite() && value >= -1e-9) {
            return Err(PhysicalError::Range { what, value });
        }
    }
    // how well the structure reproduces the fit
    let e_back = hj * c_h + hfhf * c_r;
    let g_inv = g.try_inverse().unwrap_or_else(Matrix3::zeros);
    let (a2, b2) = (g_inv * e_back, g_inv * (h * k_u));
    let rel = |got: f64, want: f64, scale: f64| (got - want).abs() / scale.max(1e-300);
    let mut misfit: f64 = 0.0;
    for row in 0..3 {
        let sa = (0..3).fold(0.0_f64, |m, c| m.max(id.g_inv_e[(row, c)].abs()));
        let sb = (0..N).fold(0.0_f64, |m, c| m.max(id.g_inv_h[(row, c)].abs()));
        for c in 0..3 {
            misfit = misfit.max(rel(a2[(row, c)], id.g_inv_e[(row, c)], sa));
        }
        for c in 0..N {
            misfit = misfit.max(rel(b2[(row, c)], id.g_inv_h[(row, c)], sb));
        }
    }
    Ok(Physical {
        mass_kg,
        inertia_kg_m2: inertia,
        rotor_inertia_kg_m2: m_r * r * r / (n * n),
        torque_constant_nm_per_a: k2,
        hub_friction: hub.max(0.0),
        roller_friction: roller.max(0.0),
        misfit,
    })
}

/// What the traction test (the null-space ramp of the sysid experiment) shows of the floor.
#[derive(Debug, Clone, PartialEq)]
pub struct Traction {
    /// The floor's friction coefficient: the median over the wheels of the largest hub force
    /// over the static load; a lower bound when no wheel broke away.
    pub mu: f64,
    /// Per wheel.
    pub per_wheel: Vec<f64>,
    /// Whether the wheels broke away (rim speed above 0.1 m/s while the body stood).
    pub broke_away: bool,
    /// Rows of the test.
    pub rows: usize,
}

/// The floor's μ from the rows of `logs` whose voltages lie in the null space of the wheels'
/// force map (the wheels push against each other, the body stands), with the drive of `phys`
/// on `guess`'s geometry: `f_i = k_u u_i − (c_emf + c_hub) R w_i` over the static load
/// `N_i`. `None` when the logs have no such rows.
pub fn traction(logs: &[MeasurementLog], guess: &RobotSpec, phys: &Physical) -> Result<Option<Traction>, IdentifyError> {
    crate::with_wheel_count!(guess.wheel_count(), traction_n(logs, guess, phys), n => Err(IdentifyError::Robot(ScenarioError::WheelCount(n))))
}

fn traction_n<const N: usize>(logs: &[MeasurementLog], guess: &RobotSpec, phys: &Physical) -> Result<Option<Traction>, IdentifyError> {
    let layout = guess.layout::<N>()?;
    let h = layout.h();
    let mut p = guess.params;
    p.mass = phys.mass_kg;
    p.inertia_z = phys.inertia_kg_m2;
    p.torque_constant = phys.torque_constant_nm_per_a;
    p.hub_friction = phys.hub_friction;
    p.roller_friction = phys.roller_friction;
    let drive = omnitrack_core::Drive::new(&p);
    let gravity = guess.contact.map_or(9.81, |c| c.gravity_m_s2);
    let loads = omnitrack_core::LoadSplit::new(&layout)
        .map(|l| l.loads_standing(phys.mass_kg, gravity, 0.0, &nalgebra::Vector2::zeros()))
        .ok_or(IdentifyError::Robot(ScenarioError::WheelCount(N)))?;
    let radius = p.wheel_radius;
    let mut best = [0.0_f64; N];
    let (mut rows, mut broke) = (0, false);
    for log in logs {
        for (u, w) in log.voltages_v.iter().zip(&log.wheel_speeds_rad_s) {
            let u = SVector::<f64, N>::from_iterator(u.iter().copied());
            let norm = u.norm();
            if norm < 1.0 || (h * u).norm() > 0.02 * h.norm() * norm {
                continue;
            }
            rows += 1;
            for i in 0..N {
                let v = radius * w[i];
                broke |= v.abs() > 0.1;
                let f = drive.hub_force(u[i], v, 0.0);
                best[i] = best[i].max(f.abs() / loads[i]);
            }
        }
    }
    if rows == 0 {
        return Ok(None);
    }
    let mut sorted = best.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mu = if N % 2 == 1 { sorted[N / 2] } else { 0.5 * (sorted[N / 2 - 1] + sorted[N / 2]) };
    Ok(Some(Traction { mu, per_wheel: best.to_vec(), broke_away: broke, rows }))
}
