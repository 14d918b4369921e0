//! A straightforward scalar C implementation of the paper's Fig. 5 closed loop (CTLC on the
//! model plant, 4 wheels, RK4, one step per control period).
//!
//! Two uses: `cargo bench -p omnitrack-bench` times it beside the Rust loop in the same run, so the ratio means
//! something on a noisy machine; and a test checks that both give the same figures, which an
//! error in either would break.

use omnitrack_core::{CtlcGains, DynamicModel};

#[repr(C)]
struct Fig5Params {
    g: [f64; 9],
    e: [f64; 9],
    p: [f64; 12],
    gi_hp: [f64; 12],
    gi_e: [f64; 9],
    gi: [f64; 9],
    mass: f64,
    kp: [f64; 3],
    kv: [f64; 3],
    u_limit: f64,
    radius: f64,
    rate: f64,
    period: f64,
    steps: i32,
}

unsafe extern "C" {
    fn omnitrack_fig5_c(p: *const Fig5Params, peak_u: *mut f64) -> f64;
}

/// The loop's inputs, prepared once.
pub struct Fig5C(Fig5Params);

fn row_major<const R: usize, const C: usize, const L: usize>(m: &omnitrack_core::nalgebra::SMatrix<f64, R, C>) -> [f64; L] {
    let mut out = [0.0; L];
    for r in 0..R {
        for c in 0..C {
            out[r * C + c] = m[(r, c)];
        }
    }
    out
}

impl Fig5C {
    /// The loop for a 4-wheel `model` (controller and plant alike), `gains`, limit
    /// `u_limit_v`, the circle `radius_m`, `rate_rad_s`, control `period_s`, `duration_s`.
    pub fn new(
        model: &DynamicModel<f64, 4>,
        gains: &CtlcGains<f64>,
        u_limit_v: f64,
        radius_m: f64,
        rate_rad_s: f64,
        period_s: f64,
        duration_s: f64,
    ) -> Self {
        let gi_hp = model.g_inv() * model.h_prime();
        Self(Fig5Params {
            g: row_major(model.g()),
            e: row_major(model.e()),
            p: row_major(model.allocation_matrix()),
            gi_hp: row_major(&gi_hp),
            gi_e: row_major(&(model.g_inv() * model.e())),
            gi: row_major(model.g_inv()),
            mass: model.mass(),
            kp: gains.kp.into(),
            kv: gains.kv.into(),
            u_limit: u_limit_v,
            radius: radius_m,
            rate: rate_rad_s,
            period: period_s,
            steps: (duration_s / period_s).round() as i32,
        })
    }

    /// Runs the loop; returns (largest position error m, largest |u_i| V).
    pub fn run(&self) -> (f64, f64) {
        let mut peak = 0.0;
        // SAFETY: the C function reads the #[repr(C)] struct it is declared with and writes
        // one f64 through a valid pointer; it keeps neither pointer.
        let max_err = unsafe { omnitrack_fig5_c(&self.0, &mut peak) };
        (max_err, peak)
    }
}
