//! The step-stability check: a fixed explicit step refused when it is unstable on the plant's
//! fastest mode, with the closed-form spectral radius it needs.

use crate::run::closed_loop::ControlTiming;
use crate::spec::error::ScenarioError;

/// Refuses fixed explicit steps that are unstable on the plant's fastest mode. RK4 is stable
/// for h|λ| ≤ 2.785 on the negative real axis, explicit Euler for h|λ| ≤ 2. `rk4_tau_s`: the
/// fastest time constant (the slipping plant's wheel slip, the model plant's G⁻¹E);
/// `euler_tau_s`: the fastest one semi-implicit Euler takes explicitly (the slipping plant's
/// body against the traction, the model plant's G⁻¹E). Rosenbrock and the adaptive
/// integrators need no check.
pub(crate) fn check_step(timing: &ControlTiming, rk4_tau_s: f64, euler_tau_s: f64) -> Result<(), ScenarioError> {
    let ControlTiming::Sampled { period_s, substeps, integrator } = *timing else { return Ok(()) };
    let (name, limit, tau_s) = match integrator {
        crate::Integrator::Rk4 => ("rk4", 2.785, rk4_tau_s),
        crate::Integrator::SemiImplicitEuler => ("semi-implicit-euler", 2.0, euler_tau_s),
        _ => return Ok(()),
    };
    let h = period_s / substeps as f64;
    // past the limit the state grows by orders of magnitude per step instead of settling
    if h > limit * tau_s {
        return Err(ScenarioError::StepTooLong {
            integrator: name,
            step_s: h,
            tau_s,
            substeps: (period_s / (limit * tau_s)).ceil() as usize,
        });
    }
    Ok(())
}

/// The model plant's fastest time constant, s: 1 / the spectral radius of G⁻¹E.
pub(crate) fn model_time_constant_s<const N: usize>(m: &omnitrack_core::DynamicModel<f64, N>) -> f64 {
    let Some(g_inv) = m.g().try_inverse() else { return f64::INFINITY };
    let rho = spectral_radius(&(g_inv * m.e()));
    if rho > 0.0 { 1.0 / rho } else { f64::INFINITY }
}

/// The largest |λ| of a 3×3 matrix, in closed form: the roots of its characteristic cubic
/// λ³ + aλ² + bλ + c, a real one found by bisection (a fixed 200 halvings of the Cauchy
/// bracket), the other two from the deflated quadratic. No iteration that can fail to end
/// (nalgebra's `complex_eigenvalues` has no cap and loops forever on some matrices, e.g. the
/// paper robot's G⁻¹E at mass 19.381445835858763 kg). NaN if an entry is not finite.
pub(crate) fn spectral_radius(m: &nalgebra::Matrix3<f64>) -> f64 {
    let scale = m.amax();
    if !scale.is_finite() {
        return f64::NAN;
    }
    if scale == 0.0 {
        return 0.0;
    }
    let a = m / scale;
    let minor = |i: usize, j: usize| a[(i, i)] * a[(j, j)] - a[(i, j)] * a[(j, i)];
    let (c2, c1, c0) = (-a.trace(), minor(0, 1) + minor(0, 2) + minor(1, 2), -a.determinant());
    let p = |x: f64| ((x + c2) * x + c1) * x + c0;
    let bound = 1.0 + c2.abs().max(c1.abs()).max(c0.abs());
    let (mut lo, mut hi) = (-bound, bound);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if p(mid) < 0.0 { lo = mid } else { hi = mid }
    }
    let r = 0.5 * (lo + hi);
    // λ² + qλ + s = (λ³ + c2λ² + c1λ + c0) / (λ − r)
    let q = c2 + r;
    let s = c1 + q * r;
    let disc = q * q - 4.0 * s;
    let quad = if disc < 0.0 {
        s.max(0.0).sqrt()
    } else {
        let big = 0.5 * (q.abs() + disc.sqrt());
        big.max(if big > 0.0 { s.abs() / big } else { 0.0 })
    };
    scale * r.abs().max(quad)
}

#[cfg(test)]
mod tests {
    use super::spectral_radius;
    use nalgebra::Matrix3;

    /// The closed form against nalgebra's capped Schur decomposition on many matrices (real,
    /// complex and repeated eigenvalues, nine orders of magnitude).
    #[test]
    fn the_closed_form_spectral_radius_matches_a_schur_decomposition() {
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut checked = 0;
        for k in 0..2000 {
            let scale = 10f64.powi(k % 19 - 9);
            let m = Matrix3::from_fn(|_, _| next() * scale);
            let Some(schur) = nalgebra::Schur::try_new(m, f64::EPSILON, 10_000) else { continue };
            let want = schur.complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max);
            let got = spectral_radius(&m);
            assert!((got - want).abs() <= 1e-6 * want, "{m}: {got} vs {want}");
            checked += 1;
        }
        assert!(checked > 1900);
        // a rotation-like block (complex pair) with a real eigenvalue, a repeated root, zero
        let rot = Matrix3::new(0.0, -3.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        assert!((spectral_radius(&rot) - 3.0).abs() < 1e-9);
        assert!((spectral_radius(&(Matrix3::identity() * 7.0)) - 7.0).abs() < 1e-4);
        assert_eq!(spectral_radius(&Matrix3::zeros()), 0.0);
        assert!(spectral_radius(&Matrix3::from_element(f64::NAN)).is_nan());
    }
}
