//! The states and controllers the benchmarks and the instruction counter (`examples/count.rs`)
//! both measure, written once.

use nalgebra::{SVector, Vector3};
use omnitrack_core::{ModelVariant, RobotParams, VoltageLimit, WheelLayout};

/// The paper's robot under the slip-aware controller on a floor of μ 1.5, in `T`; with or
/// without its online μ estimate.
pub fn slip_aware<T: omnitrack_core::Real>(estimate_mu: bool) -> omnitrack_core::SlipAware<T, 4> {
    let lay = WheelLayout::symmetric(T::lit(0.2125), T::lit(core::f64::consts::FRAC_PI_4)).unwrap();
    let traction =
        omnitrack_core::TractionModel { contact: omnitrack_core::Contact::paper_floor(), slip_threshold_m_s: T::lit(0.05), estimate_mu };
    omnitrack_core::SlipAware::new(
        &RobotParams::paper(),
        &lay,
        ModelVariant::Consistent,
        omnitrack_core::SlipAwareGains::default_gains(),
        VoltageLimit::new(T::lit(24.0), omnitrack_core::SaturationPolicy::Scale).unwrap(),
        Some(traction),
    )
    .unwrap()
}

/// The Fig. 7 slipping plant at cruise, with voltages near the cruise's.
pub fn fig7_plant() -> (omnitrack_sim::SlipPlant<4>, omnitrack_sim::SlipState<4>, SVector<f64, 4>) {
    let s = omnitrack_sim::spec::presets::fig7(ModelVariant::Consistent);
    let omnitrack_sim::PlantSpec::Slipping { slip, terrain } = &s.plant else { unreachable!() };
    let p = omnitrack_sim::SlipPlant::<4>::new(s.robot.params, s.robot.layout::<4>().unwrap(), *slip, terrain.clone()).unwrap();
    let x = p.state(Vector3::new(1.0, 0.01, 0.02), Vector3::new(1.4, 0.02, 0.05));
    (p, x, SVector::<f64, 4>::new(-26.0, -25.0, 26.0, 25.5))
}

/// The planning benchmarks' robot: the paper's at 24 V on the paper's floor, 15 % of the
/// limits kept for feedback (`benches/planning.rs` and `examples/count.rs`).
pub fn planning_set() -> omnitrack_core::plan::FeasibleSet<f64, 4> {
    use omnitrack_core::plan::{FeasibleSet, MotionLimits};
    let p = RobotParams::paper();
    let layout = WheelLayout::<f64, 4>::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
    let model = omnitrack_core::DynamicModel::new(&p, &layout, ModelVariant::Consistent).unwrap();
    let limits = MotionLimits { voltage_limit_v: 24.0, contact: omnitrack_core::Contact::paper_floor(), margin: 0.15 };
    FeasibleSet::new(model, omnitrack_core::Drive::new(&p), layout, limits).unwrap()
}
