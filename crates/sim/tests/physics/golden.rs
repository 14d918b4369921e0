//! A seeded run is the same run, bit for bit, whatever code beneath it is swapped: the random
//! numbers (encoder, gyro and camera noise, dropouts, outliers), the estimator and the loop.
//! If this fails after a change that was meant to keep results, the change altered them.

use omnitrack_sim::sensing::spec::{example_ekf, example_sensors};
use omnitrack_sim::spec::presets::fig5;
use omnitrack_sim::{FeedbackSpec, RunOptions};

/// FNV-1a over the bits of every logged number, row by row.
fn fingerprint(rows: impl Iterator<Item = f64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in rows {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

#[test]
fn a_seeded_fused_run_is_pinned_to_the_bit() {
    let mut s = fig5();
    s.duration_s = 2.0;
    // the shipped sensors, outliers and dropouts included, so every draw is exercised
    s.feedback = FeedbackSpec::Fused {
        sensors: example_sensors(11),
        slip_threshold_m_s: 0.05,
        ekf: example_ekf(),
        compensate_slip: false,
        estimate_odometry_scale: false,
    };
    let r = s.run(RunOptions { record_log: true, progress: None, ..Default::default() }).unwrap();
    let rows = (0..r.log.len()).flat_map(|i| r.log.row(i).to_vec());
    let print = fingerprint(rows);
    let rms = r.summary.rms_estimate_error_m;
    assert_eq!(
        (print, rms.to_bits()),
        (GOLDEN_FINGERPRINT, GOLDEN_RMS_ESTIMATE_ERROR_BITS),
        "the seeded run changed: fingerprint {print:#x}, rms estimate error {rms:e} m ({:#x})",
        rms.to_bits()
    );
}

/// Recorded with the hand-written xoshiro256** (before rand_xoshiro replaced it: the same numbers).
const GOLDEN_FINGERPRINT: u64 = 0x5e52_a6d7_57a4_d6c4;
/// 1.6173871456124078e-3 m.
const GOLDEN_RMS_ESTIMATE_ERROR_BITS: u64 = 0x3f5a_7fd0_394d_d77b;
