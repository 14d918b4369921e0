//! The C loop and the Rust loop are two independent implementations of the same arithmetic:
//! they must give the same Fig. 5 figures.

use omnitrack_baseline::Fig5C;
use omnitrack_sim::RunOptions;
use omnitrack_sim::spec::presets::fig5;

#[test]
fn c_baseline_and_rust_loop_agree_on_fig5() {
    let s = fig5();
    let r = s.run(RunOptions::default()).unwrap().summary;
    let model = s.robot.model::<4>(omnitrack_core::ModelVariant::Consistent).unwrap();
    let (max_err, peak) = Fig5C::new(&model, &omnitrack_core::CtlcGains::paper(), 24.0, 0.5, 0.8, 1e-3, 10.0).run();
    assert!((max_err - r.max_position_error_m).abs() < 1e-12, "C {max_err} vs Rust {}", r.max_position_error_m);
    assert!((peak - r.peak_voltage_v).abs() < 1e-10, "C {peak} vs Rust {}", r.peak_voltage_v);
}
