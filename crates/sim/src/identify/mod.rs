//! Identification of a robot's model from what its sensors measured and the voltages it was
//! given ([`crate::record::measurements`]).
//!
//! The model is `V̇ = −A V − K (−ω V_y, ω V_x) + B U` in the body frame, with `A = G⁻¹E`,
//! `B = G⁻¹H'` and `K = m G⁻¹[:, 0..2]` (eq. (17) solved for `V̇`). From voltages and motion
//! alone only these are identifiable: scaling G, E and H' together changes nothing a
//! controller does.
//!
//! The fit (`identify/fit.rs`) keeps the model's structure — each wheel's drive force per volt and
//! damping, the body's inertia and roller friction — and the floor's creep between wheel and
//! body, which at low grip biases a rigid fit by over 10 %. It works on the integral of the
//! model over short windows with locally averaged ends, so it never differentiates a quantised
//! encoder speed. The twist comes from the wheel spins by least squares through the layout
//! (`V_w = J⁺ R w`); a window in which the wheels disagree with any rigid motion (the odometry's
//! slip signal `‖(I − J J⁺) R w‖` above a threshold) is gross slip and left out. Every fourth
//! window, held out, gives R².

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

use crate::record::measurements::MeasurementLog;
use crate::spec::error::ScenarioError;
use crate::spec::robot::RobotSpec;

mod fit;
mod series;
mod workflow;

pub use workflow::{Identification, IdentifyRobotError, identify_robot};

/// How the fit is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyOptions {
    /// Window length, s.
    pub window_s: f64,
    /// Half width of the local means taken at each window's ends, s.
    pub end_average_s: f64,
    /// Share of the windows held out for R² (every 1/holdout-th), [0.05, 0.5].
    pub holdout: f64,
    /// Slip signal above which a window is left out, m/s.
    pub slip_threshold_m_s: f64,
    /// The robot's mass, kg, if known (`None`: the guess's). The matrices do not depend on it
    /// but through the guess's rotor inertia, which is kept in kg m².
    pub mass_kg: Option<f64>,
    /// The floor's μ, if known (from the traction test): the creep then follows the guess's
    /// slip law and its `v_s` is reported; otherwise the creep is taken linear.
    pub floor_mu: Option<f64>,
    /// With the floor's μ known: windows whose wheels use more of their grip than this are left
    /// out (gross slip the slip signal cannot see), (0, 1].
    pub traction_use_limit: f64,
    /// Whether to fit the floor's creep at all (`false`: the rigid model, `k = 0`).
    pub creep: bool,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            window_s: 0.05,
            end_average_s: 0.01,
            holdout: 0.25,
            slip_threshold_m_s: 0.05,
            mass_kg: None,
            floor_mu: None,
            traction_use_limit: 0.8,
            creep: true,
        }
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
    /// `m G⁻¹[:, 0..2]`, the velocity-product coefficients.
    pub coriolis: Option<SMatrix<f64, 3, 2>>,
    /// R² of the held-out windows' velocity changes, per axis (x, y, θ).
    pub r2_holdout: [f64; 3],
    /// Windows fitted, held out, and left out for slip.
    pub windows: (usize, usize, usize),
    /// The floor's creep `k = v_s / μ`, m/s: the rim runs ahead of the floor by `k f / N` at
    /// hub force `f` and load `N` (small forces).
    pub creep_m_s: f64,
    /// With the floor's μ known: the slip law's characteristic speed `v_s = k μ`, m/s.
    pub slip_speed_m_s: Option<f64>,
    /// The creep search ended at its bound (the log or the structure is off).
    pub creep_at_bound: bool,
    /// Per wheel: drive force per volt (N/V) and damping (N per m/s), with the mass used.
    pub per_wheel: Vec<(f64, f64)>,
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

/// A log's mean sample period, s, once its wheel count is checked against `N`; `None` for a
/// log too short to use (fewer than 3 rows).
fn mean_period<const N: usize>(log: &MeasurementLog) -> Result<Option<f64>, IdentifyError> {
    if log.wheels != N {
        return Err(IdentifyError::Wheels { log: log.wheels, robot: N });
    }
    let n = log.len();
    Ok((n >= 3).then(|| (log.t_s[n - 1] - log.t_s[0]) / (n - 1) as f64))
}

/// Identifies `A`, `B` (and `K`) for `robot`'s layout from `logs`.
pub fn identify(robot: &RobotSpec, logs: &[MeasurementLog], opts: IdentifyOptions) -> Result<Identified, IdentifyError> {
    crate::with_wheel_count!(robot.wheel_count(), identify_n(robot, logs, opts), n => Err(IdentifyError::Robot(ScenarioError::WheelCount(n))))
}

fn identify_n<const N: usize>(robot: &RobotSpec, logs: &[MeasurementLog], opts: IdentifyOptions) -> Result<Identified, IdentifyError> {
    let mass = opts.mass_kg.unwrap_or(robot.params.mass);
    let (f, st) = fit::fit::<N>(robot, logs, &opts, mass, opts.floor_mu)?;
    let th = &f.theta;
    let (a, b, k) = st.matrices(th).ok_or(IdentifyError::Robot(ScenarioError::WheelCount(N)))?;
    // standard deviations through the structure: the matrices' Jacobian in θ times its
    // covariance
    let p = th.len();
    let mut jac_a = vec![Matrix3::<f64>::zeros(); p];
    let mut jac_b = vec![SMatrix::<f64, 3, N>::zeros(); p];
    for c in 0..p {
        let step = 1e-6 * th[c].abs().max(1e-9);
        let mut up = th.clone();
        up[c] += step;
        if let Some((a2, b2, _)) = st.matrices(&up) {
            jac_a[c] = (a2 - a) / step;
            jac_b[c] = (b2 - b) / step;
        }
    }
    let var = |d: &dyn Fn(usize) -> f64| -> f64 {
        let mut v = 0.0;
        for r in 0..p {
            for c in 0..p {
                v += d(r) * f.cov[(r, c)] * d(c);
            }
        }
        v.max(0.0).sqrt()
    };
    let g_inv_e_std = Matrix3::from_fn(|r, c| var(&|q| jac_a[q][(r, c)]));
    let g_inv_h_std = DMatrix::from_fn(3, N, |r, c| var(&|q| jac_b[q][(r, c)]));
    Ok(Identified {
        g_inv_e: a,
        g_inv_e_std,
        g_inv_h: DMatrix::from_fn(3, N, |r, c| b[(r, c)]),
        g_inv_h_std,
        coriolis: Some(k),
        r2_holdout: f.r2,
        windows: f.windows,
        creep_m_s: f.creep_m_s,
        slip_speed_m_s: opts.floor_mu.map(|mu| f.creep_m_s * mu),
        creep_at_bound: f.creep_at_bound,
        per_wheel: (0..N).map(|i| (th[2 + i], th[2 + N + i])).collect(),
    })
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

impl Physical {
    /// What the robot file `guess` says, with `mass_kg`: the traction test's drive before
    /// anything is fitted.
    pub fn of_guess(guess: &RobotSpec, mass_kg: f64) -> Self {
        let p = &guess.params;
        Self {
            mass_kg,
            inertia_kg_m2: p.inertia_z * mass_kg / p.mass,
            rotor_inertia_kg_m2: p.rotor_inertia,
            torque_constant_nm_per_a: p.torque_constant,
            hub_friction: p.hub_friction,
            roller_friction: p.roller_friction,
            misfit: 0.0,
        }
    }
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
    /// A least-squares solve's SVD did not converge in its iteration cap (non-finite data).
    #[error("the least-squares fit of {what} did not converge (SVD past {cap} iterations): the log holds values too large or not finite")]
    NotConverged {
        /// Which fit.
        what: &'static str,
        /// The iteration cap.
        cap: usize,
    },
}

/// The SVD's iteration cap: a 2-column least squares converges in a few tens.
const SVD_CAP: usize = 1000;

/// Least squares `x b ≈ y` through an SVD with an iteration cap.
fn least_squares(x: DMatrix<f64>, y: &DVector<f64>, what: &'static str) -> Result<DVector<f64>, PhysicalError> {
    nalgebra::SVD::try_new(x, true, true, f64::EPSILON, SVD_CAP)
        .and_then(|svd| svd.solve(y, 1e-14).ok())
        .ok_or(PhysicalError::NotConverged { what, cap: SVD_CAP })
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
    let sol = least_squares(x, &y, "the yaw inertia and the force per volt")?;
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
    let se = least_squares(xe, &ye, "the hub and roller friction")?;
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
    /// The floor's friction coefficient: the median over the wheels of each wheel's hub force
    /// over its static load while it slides (its rim faster than 0.1 m/s, the body standing,
    /// the voltage steady); when no wheel broke away, the largest such ratio, a lower bound.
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
/// on `guess`'s geometry: `f_i = k_u u_i − (c_emf + c_hub) R w_i − m_r R ẇ_i` over the static
/// load `N_i`. The rotor's inertia term matters: just after a step the motor's force goes into
/// spinning the wheel up, not into the floor, and without it the floor's μ came out 0.73 for
/// 0.5. `None` when the logs have no such rows.
pub fn traction(logs: &[MeasurementLog], guess: &RobotSpec, phys: &Physical) -> Result<Option<Traction>, IdentifyError> {
    crate::with_wheel_count!(guess.wheel_count(), traction_n(logs, guess, phys), n => Err(IdentifyError::Robot(ScenarioError::WheelCount(n))))
}

fn traction_n<const N: usize>(logs: &[MeasurementLog], guess: &RobotSpec, phys: &Physical) -> Result<Option<Traction>, IdentifyError> {
    let layout = guess.layout::<N>()?;
    let h_mat = layout.h();
    let mut p = guess.params;
    p.mass = phys.mass_kg;
    p.inertia_z = phys.inertia_kg_m2;
    p.torque_constant = phys.torque_constant_nm_per_a;
    p.hub_friction = phys.hub_friction;
    p.roller_friction = phys.roller_friction;
    let drive = omnitrack_core::Drive::new(&p);
    let gravity = guess.contact.map_or(9.81, |c| c.contact.gravity_m_s2);
    let loads = omnitrack_core::LoadSplit::new(&layout)
        .map(|l| l.loads_standing(phys.mass_kg, gravity, 0.0, &nalgebra::Vector2::zeros()))
        .ok_or(IdentifyError::Robot(ScenarioError::WheelCount(N)))?;
    let radius = p.wheel_radius;
    let mut sliding: Vec<Vec<f64>> = vec![Vec::new(); N];
    let mut best = [0.0_f64; N];
    let (mut rows, mut broke) = (0, false);
    for log in logs {
        let Some(dt_mean) = mean_period::<N>(log)? else { continue };
        let n = log.len();
        // the rim's acceleration by a central difference over ±5 ms; the voltage must be the
        // same over that span for the row to count as sliding
        let h = ((0.005 / dt_mean).round() as usize).max(1);
        for k in 1..n {
            let u = SVector::<f64, N>::from_iterator(log.voltages_v[k - 1].iter().copied());
            let norm = u.norm();
            if norm < 1.0 || (h_mat * u).norm() > 0.02 * h_mat.norm() * norm {
                continue;
            }
            rows += 1;
            let (a, b) = (k.saturating_sub(h), (k + h).min(n - 1));
            let steady = (a.max(1)..=b).all(|q| log.voltages_v[q - 1] == log.voltages_v[k - 1]);
            for i in 0..N {
                let v = radius * log.wheel_speeds_rad_s[k][i];
                let acc = radius * (log.wheel_speeds_rad_s[b][i] - log.wheel_speeds_rad_s[a][i]) / (log.t_s[b] - log.t_s[a]);
                let slides = v.abs() > 0.1;
                broke |= slides;
                let f = drive.hub_force(u[i], v, acc);
                best[i] = best[i].max(f.abs() / loads[i]);
                if slides && steady {
                    sliding[i].push(f.abs() / loads[i]);
                }
            }
        }
    }
    if rows == 0 {
        return Ok(None);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
    };
    let per_wheel: Vec<f64> = (0..N).map(|i| if sliding[i].is_empty() { best[i] } else { median(&mut sliding[i]) }).collect();
    let broke = broke && sliding.iter().any(|s| !s.is_empty());
    let mu = median(&mut per_wheel.clone());
    Ok(Some(Traction { mu, per_wheel, broke_away: broke, rows }))
}
