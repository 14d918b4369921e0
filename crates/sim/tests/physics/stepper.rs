//! The plant stepped from outside: driven by the scenario's own controller it is the closed
//! loop, figure for figure; bad voltages and a finished run are refused.

use omnitrack_core::ModelVariant;
use omnitrack_core::nalgebra::Vector3;
use omnitrack_sim::run::stepper::{ScenarioController, StepError, Stepper};
use omnitrack_sim::spec::presets::{fig5, fig7};
use omnitrack_sim::{RunOptions, Scenario};

/// The loop run from outside: the controller shown what the feedback shows, the plant stepped.
fn stepped(s: &Scenario) -> (omnitrack_sim::Summary, usize) {
    let mut sim = Stepper::new(s).unwrap();
    let mut ctl = ScenarioController::new(s).unwrap();
    let mut calls = 0;
    while !sim.done() {
        let (shown, w) = sim.estimate().unwrap();
        let (u, saturated) = ctl.command(sim.t_s(), shown.pose_world, shown.twist_body, Some(&w)).unwrap();
        sim.step(&u, saturated).unwrap();
        calls += 1;
    }
    (sim.summary(), calls)
}

#[test]
fn stepped_by_its_own_controller_the_plant_is_the_closed_loop() {
    // Fig. 5 (RK4, the model plant) and Fig. 7 (Dormand-Prince, the slipping plant, the obstacle)
    // and Fig. 5 fed the fused estimate of encoders, gyro and a 30 Hz pose sensor
    let mut fused = fig5();
    fused.feedback = omnitrack_sim::sensing::spec::example_fused(1);
    for s in [fig5(), fig7(ModelVariant::Consistent), fused] {
        let run = s.run(RunOptions::default()).unwrap();
        let (summary, calls) = stepped(&s);
        assert_eq!(summary, run.summary, "{}", s.name);
        assert_eq!(summary.rms_estimate_error_m > 0.0, s.feedback != omnitrack_sim::FeedbackSpec::Truth);
        assert_eq!(calls, run.summary.samples);
    }
}

#[test]
fn reset_starts_again_and_a_finished_run_is_refused() {
    let s = fig5();
    let mut sim = Stepper::new(&s).unwrap();
    let n = sim.wheel_count();
    for _ in 0..100 {
        sim.step(&vec![6.0; n], false).unwrap();
    }
    assert!((sim.t_s() - 0.1).abs() < 1e-12);
    let moved = sim.pose_world();
    assert!(moved != s.initial_pose_world);
    sim.reset(None, None);
    assert_eq!((sim.t_s(), sim.pose_world(), sim.summary().samples), (0.0, s.initial_pose_world, 0));
    for _ in 0..100 {
        sim.step(&vec![6.0; n], false).unwrap();
    }
    assert_eq!(sim.pose_world(), moved, "the same voltages from the same start, the same state");
    sim.reset(Some(Vector3::new(1.0, 2.0, 0.5)), Some(Vector3::zeros()));
    assert_eq!(sim.pose_world(), Vector3::new(1.0, 2.0, 0.5));
    // to the end: 10,001 samples, then no more
    sim.reset(None, None);
    while !sim.done() {
        sim.step(&vec![0.0; n], false).unwrap();
    }
    assert_eq!(sim.summary().samples, 10_001);
    assert!(matches!(sim.step(&vec![0.0; n], false), Err(StepError::Done(_))));
}

#[test]
fn voltages_beyond_the_supply_are_clipped_and_counted_and_bad_ones_refused() {
    let s = fig5();
    let mut sim = Stepper::new(&s).unwrap();
    let mut same = Stepper::new(&s).unwrap();
    for _ in 0..10 {
        sim.step(&[100.0, -100.0, 100.0, -100.0], false).unwrap();
        same.step(&[24.0, -24.0, 24.0, -24.0], false).unwrap();
    }
    assert_eq!(sim.pose_world(), same.pose_world(), "clipped to the 24 V supply");
    assert_eq!(sim.summary().saturated_fraction, 1.0);
    assert_eq!(same.summary().saturated_fraction, 0.0);
    assert_eq!(sim.summary().peak_voltage_v, 24.0);
    assert!(matches!(sim.step(&[1.0, 2.0], false), Err(StepError::Length { given: 2, wheels: 4 })));
    let e = sim.step(&[1.0, f64::NAN, 0.0, 0.0], false).unwrap_err();
    assert!(e.to_string().contains("u[1] = NaN"), "{e}");
}
