//! The onboard loop's checks, watchdog, restarts and counts, on the paper's robot with the CTLC.

use nalgebra::{SVector, Vector3};

use super::*;
use crate::{Circle, CtlcGains, DynamicModel, HeadingMode, ModelVariant, RobotParams, SaturationPolicy, VoltageLimit, WheelLayout};

type Loop = Onboard<f64, Ctlc<f64, 4>, Circle<f64>, 4, 8>;

fn layout() -> WheelLayout<f64, 4> {
    WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap()
}

fn onboard(max_gap_s: f64, rad_per_count: f64) -> Loop {
    let model = DynamicModel::new(&RobotParams::paper(), &layout(), ModelVariant::Consistent).unwrap();
    let ctlc = Ctlc::new(model, CtlcGains::paper(), VoltageLimit::new(24.0, SaturationPolicy::Clip).unwrap()).unwrap();
    let est = Estimator::new(layout(), 0.08, 0.05, Vector3::new(0.0, -0.5, 0.0), None).unwrap();
    let limits = Limits { max_gap_s, max_wheel_speed_rad_s: 1e3, max_gyro_rad_s: 100.0, rad_per_count, period_s: 0.0 };
    Onboard::new(Some(est), ctlc, Circle::paper(HeadingMode::Fixed(0.0)), limits)
}

fn speeds(t: f64, w: [f64; 4]) -> Input<'static, f64, 4> {
    Input { t_s: t, wheels: Wheels::Speeds(SVector::from(w)), gyro_rad_s: None, poses: &[], state: None }
}

#[test]
fn a_period_controls_and_the_checks_refuse_without_remembering() {
    let mut o = onboard(0.02, 1e-3);
    let first = o.period(&speeds(0.0, [0.0; 4]));
    assert_eq!(first.status.event, Event::<f64>::None);
    assert!(first.u_v.iter().any(|u| u.abs() > 0.1), "the circle asks for motion at t = 0");
    assert_eq!(first.command.unwrap().u, first.u_v);
    // the same time again, NaN time, a wheel past its range, a yaw rate past its range
    assert_eq!(o.period(&speeds(0.0, [0.0; 4])).status.event, Event::<f64>::TimeNotIncreasing { previous_s: 0.0 });
    assert!(matches!(o.period(&speeds(f64::NAN, [0.0; 4])).status.event, Event::TimeNotIncreasing { .. }));
    let bad = o.period(&speeds(0.001, [0.0, 2e3, 0.0, 0.0]));
    assert_eq!(bad.status.event, Event::<f64>::Implausible { which: 2, value: 2e3, limit: 1e3 });
    assert_eq!(bad.u_v, SVector::<f64, 4>::zeros());
    // the first wheel that fails is named; NaN and infinity fail whatever the range, even none
    let mut unchecked = onboard(0.02, 1e-3);
    unchecked.limits = Limits::unchecked();
    for (w, which) in [([f64::NAN, 2e3, 0.0, 0.0], 1), ([0.0, 0.0, f64::INFINITY, f64::NAN], 3), ([0.0, 0.0, 0.0, -1e3 - 1.0], 4)] {
        let event = o.period(&speeds(0.001, w)).status.event;
        assert!(matches!(event, Event::Implausible { which: k, .. } if k == which), "{w:?}: {event:?}");
        let event = unchecked.period(&speeds(0.001, w)).status.event;
        assert_eq!(matches!(event, Event::Implausible { .. }), which < 4, "no range: {w:?}: {event:?}");
    }
    let gyro = Input { gyro_rad_s: Some(f64::INFINITY), ..speeds(0.001, [0.0; 4]) };
    assert!(matches!(o.period(&gyro).status.event, Event::Implausible { which: 0, .. }));
    // nothing of the refused lines was remembered: the next good one is 1 ms after the first
    let next = o.period(&speeds(0.001, [0.0; 4]));
    assert_eq!(next.status.event, Event::<f64>::None);
}

#[test]
fn the_watchdog_zeroes_a_gap_and_time_going_back_restarts() {
    let mut o = onboard(0.02, 1e-3);
    o.period(&speeds(0.0, [0.0; 4]));
    let gap = o.period(&speeds(0.5, [0.0; 4]));
    assert_eq!(gap.status.event, Event::<f64>::Gap { gap_s: 0.5, max_s: 0.02 });
    assert_eq!(gap.u_v, SVector::<f64, 4>::zeros());
    assert_eq!(o.period(&speeds(0.501, [0.0; 4])).status.event, Event::<f64>::None);
    // a driver restarted: the estimator back at its start, and the period controlled
    let back = o.period(&speeds(0.0, [0.0; 4]));
    assert_eq!(back.status.event, Event::<f64>::Restarted { previous_s: 0.501 });
    assert_eq!(back.estimate.pose_world, Vector3::new(0.0, -0.5, 0.0));
    assert!(back.command.is_some());
}

#[test]
fn counts_become_spins_over_the_period_and_a_wrapping_counter_is_taken() {
    let mut o = onboard(0.02, 1e-4);
    let pure_x = layout().hub_speeds(&Vector3::new(0.2, 0.0, 0.0)) / 0.08; // rad/s for 0.2 m/s along x
    let counts = |t: f64, base: i64| -> Input<'static, f64, 4> {
        let k: [i64; 4] = core::array::from_fn(|i| base.wrapping_add((pure_x[i] * t / 1e-4).round() as i64));
        Input { t_s: t, wheels: Wheels::Counts(k), gyro_rad_s: None, poses: &[], state: None }
    };
    let base = i64::MAX - 100; // wraps within the periods below
    o.period(&counts(0.0, base));
    for k in 1..=10 {
        let out = o.period(&counts(k as f64 * 0.01, base));
        assert_eq!(out.status.event, Event::<f64>::None);
        let v = out.estimate.twist_body;
        // within the quantisation: a count of 0.1 mrad over 10 ms at an 8 cm wheel, 0.8 mm/s
        assert!((v.x - 0.2).abs() < 1e-3 && v.y.abs() < 1e-3 && v.z.abs() < 1e-2, "period {k}: {v}");
    }
}

#[test]
fn a_state_given_from_outside_bypasses_the_estimator() {
    let mut o = onboard(0.02, 1e-3);
    let truth = crate::Estimate { pose_world: Vector3::new(0.1, -0.4, 0.05), twist_body: Vector3::new(0.3, 0.0, 0.1) };
    let out = o.period(&Input { state: Some(truth), ..speeds(0.0, [0.0; 4]) });
    assert_eq!(out.estimate, truth);
    // and with no estimator and no state: refused
    let mut bare: Loop = Onboard::new(None, o.controller().clone(), Circle::paper(HeadingMode::Fixed(0.0)), Limits::unchecked());
    assert_eq!(bare.period(&speeds(0.0, [0.0; 4])).status.event, Event::<f64>::NoState);
}

#[test]
fn the_board_period_snaps_the_stamps_time_steps() {
    // 0.2 m/s along x for one step stamped 1.0002 ms: the odometry moves 0.2 m/s × the step
    let w = layout().hub_speeds(&Vector3::new(0.2, 0.0, 0.0)) / 0.08;
    let moved = |period_s: f64| {
        let mut o = onboard(0.02, 1e-3);
        o.limits.period_s = period_s;
        o.period(&speeds(10.0, w.into()));
        o.period(&speeds(10.001_000_2, w.into())).estimate.pose_world.x
    };
    assert!((moved(1e-3) - 0.2 * 1e-3).abs() < 1e-12, "snapped to the board's 1 ms");
    assert!((moved(0.0) - 0.2 * 1.000_2e-3).abs() < 1e-12, "the stamps' own step");
}
