//! Instructions per period on the emulated Cortex-M4, counted by SysTick under QEMU's
//! `-icount shift=0` (40 instructions a tick, calibrated here with a block of `nop`s): the CTLC
//! step, the slip-aware step, the fused period (odometry, gyro, EKF prediction, slip-aware
//! control), and the period that brings a 50 ms old pose (the EKF's update at the pose's own
//! time and the re-run of the predictions since); each in `f32` and `f64`. Then the planner in
//! `f32` (the shipped point-to-point move from rest and from a moving start, a warm replan of
//! it, a 100-point time-scaling of the circle), one plan each. Prints one line per figure on
//! the UART, then exits.
#![no_std]
#![no_main]

#[path = "../board.rs"]
#[allow(dead_code)]
mod board;

use core::fmt::Write as _;

use cortex_m_rt::entry;
use omnitrack_core::nalgebra::{SVector, Vector3};
use omnitrack_core::onboard::{Input, Wheels};
use omnitrack_core::{Contact, Ctlc, CtlcGains, DynamicModel, Estimate, ModelVariant, Real, Trajectory, VoltageLimit, WheelLayout};
use omnitrack_firmware::config::{AnyLaw, AnyPath, Config, WHEELS};
use omnitrack_firmware::scenarios;

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    board::exit(false)
}

/// Periods measured per figure.
const PERIODS: usize = 2000;

/// Mean and most ticks of `f` over the periods `k` it is called for.
struct Cost {
    total: u64,
    most: u32,
    count: u32,
}

impl Cost {
    fn new() -> Self {
        Self { total: 0, most: 0, count: 0 }
    }
    fn add(&mut self, ticks: u32) {
        self.total += u64::from(ticks);
        self.most = self.most.max(ticks);
        self.count += 1;
    }
    fn mean(&self) -> u64 {
        self.total * u64::from(board::INSTRUCTIONS_PER_TICK) / u64::from(self.count.max(1))
    }
    fn max(&self) -> u32 {
        self.most * board::INSTRUCTIONS_PER_TICK
    }
}

/// A robot that follows the circle: the true state at `t` (the reference, a little off), its
/// wheel spins and gyro, and the pose a camera took 50 ms before.
fn sample<T: Real>(
    c: &Config,
    path: &AnyPath<T>,
    layout: &WheelLayout<T, WHEELS>,
    k: usize,
) -> (T, Estimate<T>, SVector<T, WHEELS>, Vector3<T>) {
    let t = T::lit(k as f64 * c.period_s);
    let r = path.sample(t);
    let wobble = T::lit(((k * 7919) % 101) as f64 * 1e-5);
    let pose = r.pose_world + Vector3::new(wobble, -wobble, wobble * T::lit(0.1));
    let twist = omnitrack_core::world_to_body(pose.z, &r.velocity_world) + Vector3::new(wobble, wobble, T::zero());
    let w = layout.hub_speeds(&twist) / T::lit(c.robot.wheel_radius_m);
    let old = path.sample(t - T::lit(0.05)).pose_world;
    (t, Estimate { pose_world: pose, twist_body: twist }, w, old)
}

fn ctlc<T: Real>(c: &Config) -> Ctlc<T, WHEELS> {
    let params = c.params::<T>();
    let layout = c.build::<T>().ok().and_then(|_| layout::<T>(c)).unwrap_or_else(|| board::exit(false));
    let model = DynamicModel::new(&params, &layout, ModelVariant::Consistent).unwrap_or_else(|_| board::exit(false));
    let limit = VoltageLimit::new(T::lit(c.voltage_limit_v), c.saturation).unwrap_or_else(|_| board::exit(false));
    let gains =
        CtlcGains { kp: Vector3::new(T::lit(42.5), T::lit(36.3), T::lit(28.7)), kv: Vector3::new(T::lit(7.5), T::lit(6.8), T::lit(2.7)) };
    Ctlc::new(model, gains, limit).unwrap_or_else(|_| board::exit(false))
}

fn layout<T: Real>(c: &Config) -> Option<WheelLayout<T, WHEELS>> {
    let p = c.robot.wheel_positions_m.map(|q| [T::lit(q[0]), T::lit(q[1])]);
    let d = c.robot.drive_directions.map(|q| [T::lit(q[0]), T::lit(q[1])]);
    WheelLayout::new(p, d).ok()
}

/// The four figures for `T`: CTLC step, slip-aware step, fused period, delayed-pose period.
fn measure<T: Real>(ticks: &board::Ticks, c: &Config) -> [Cost; 4] {
    let layout = layout::<T>(c).unwrap_or_else(|| board::exit(false));
    let mut costs = [Cost::new(), Cost::new(), Cost::new(), Cost::new()];
    // the CTLC alone
    let ctlc = ctlc::<T>(c);
    let path = *c.build::<T>().unwrap_or_else(|_| board::exit(false)).trajectory();
    for k in 0..PERIODS {
        let (t, est, _, _) = sample::<T>(c, &path, &layout, k);
        let r = path.sample(t);
        let t0 = ticks.now();
        let u = core::hint::black_box(ctlc.update(core::hint::black_box(&est), &r));
        costs[0].add(board::Ticks::between(t0, ticks.now()));
        core::hint::black_box(u);
    }
    // the slip-aware controller alone
    let mut lp = c.build::<T>().unwrap_or_else(|_| board::exit(false));
    if let AnyLaw::SlipAware(sa) = lp.controller_mut() {
        for k in 0..PERIODS {
            let (t, est, w, _) = sample::<T>(c, &path, &layout, k);
            let r = path.sample(t);
            let dt = if k == 0 { T::zero() } else { T::lit(c.period_s) };
            let t0 = ticks.now();
            let u = core::hint::black_box(sa.update(dt, core::hint::black_box(&est), &r, Some(&w)));
            costs[1].add(board::Ticks::between(t0, ticks.now()));
            core::hint::black_box(u);
        }
    }
    // the whole period: a pose every 33 periods (30 Hz), taken 50 ms before it arrives
    let mut lp = c.build::<T>().unwrap_or_else(|_| board::exit(false));
    for k in 0..PERIODS {
        let (t, est, w, old) = sample::<T>(c, &path, &layout, k);
        let pose = [(t - T::lit(0.05), old)];
        let with_pose = k >= 100 && k % 33 == 0;
        let input = Input {
            t_s: t,
            wheels: Wheels::Speeds(w),
            gyro_rad_s: Some(est.twist_body.z),
            poses: if with_pose { &pose } else { &[] },
            state: None,
        };
        let t0 = ticks.now();
        let out = core::hint::black_box(lp.period(core::hint::black_box(&input)));
        let dt = board::Ticks::between(t0, ticks.now());
        costs[if with_pose { 3 } else { 2 }].add(dt);
        core::hint::black_box(out);
    }
    costs
}

/// The planner in `f32` on the robot of `c` (24 V, μ = 1.5, CoG 0.12 m, 15 % margin, as the
/// host's planning benchmarks): instructions and the plan's duration for each figure.
fn plans(ticks: &board::Ticks, c: &Config) -> [(&'static str, u64, f32); 4] {
    use omnitrack_core::Drive;
    use omnitrack_core::plan::path::{CirclePath, Headed, Heading};
    use omnitrack_core::plan::point_to_point::State;
    use omnitrack_core::plan::{Ends, FeasibleSet, MotionLimits, PointToPoint, Timed};
    let params = c.params::<f32>();
    let layout = layout::<f32>(c).unwrap_or_else(|| board::exit(false));
    let model = DynamicModel::new(&params, &layout, ModelVariant::Consistent).unwrap_or_else(|_| board::exit(false));
    let limits = MotionLimits { voltage_limit_v: 24.0, contact: Contact::paper_floor(), margin: 0.15 };
    let set = FeasibleSet::new(model, Drive::new(&params), layout, limits).unwrap_or_else(|_| board::exit(false));
    let goal = State::at_rest(Vector3::new(1.2, 0.9, core::f32::consts::FRAC_PI_2));
    let moving = State { pose: Vector3::zeros(), twist: Vector3::new(0.3, -0.4, 0.0) };
    let timed = |f: &mut dyn FnMut() -> f32| {
        let t0 = ticks.now();
        let d = core::hint::black_box(f());
        (u64::from(board::Ticks::between(t0, ticks.now())) * u64::from(board::INSTRUCTIONS_PER_TICK), d)
    };
    let plan = |s: &State<f32>| PointToPoint::plan(&set, core::hint::black_box(s), &goal).unwrap_or_else(|_| board::exit(false));
    let rest = timed(&mut || plan(&State::at_rest(Vector3::zeros())).duration_s());
    let first = plan(&moving);
    let from_moving = timed(&mut || plan(&moving).duration_s());
    let on = first.sample(0.3);
    let off = State { pose: on.pose_world + Vector3::new(0.05, 0.0, 0.0), twist: on.velocity_world };
    let replan = timed(&mut || {
        PointToPoint::replan(&set, core::hint::black_box(&off), &goal, &first, 0.3).unwrap_or_else(|_| board::exit(false)).duration_s()
    });
    let circle = Headed::new(CirclePath::new([0.0, 0.5], 0.5, 1.0).unwrap_or_else(|_| board::exit(false)), Heading::AlongPath(0.0));
    let scaling = timed(&mut || {
        Timed::<_, f32, 100>::fastest(&set, core::hint::black_box(circle), Ends::rest_to_rest())
            .unwrap_or_else(|_| board::exit(false))
            .duration_s()
    });
    [
        ("point_to_point_from_rest", rest.0, rest.1),
        ("point_to_point_from_a_moving_start", from_moving.0, from_moving.1),
        ("point_to_point_replan", replan.0, replan.1),
        ("time_scaling_a_100_point_circle", scaling.0, scaling.1),
    ]
}

#[entry]
fn main() -> ! {
    let (mut uart, ticks) = board::start();
    // calibration: 100,000 turns of a 4-instruction loop (nop, nop, subs, bne)
    let t0 = ticks.now();
    // SAFETY: a counted loop of nops; r0 is declared clobbered.
    unsafe {
        core::arch::asm!("1:", "nop", "nop", "subs {0}, {0}, #1", "bne 1b", inout(reg) 100_000u32 => _, options(nomem, nostack));
    }
    let ticks_for_400k = board::Ticks::between(t0, ticks.now());
    let _ = writeln!(uart, "calibration instructions=400000 ticks={ticks_for_400k}");
    let c = scenarios::ALL[0];
    let f32s = measure::<f32>(&ticks, c);
    let f64s = measure::<f64>(&ticks, c);
    for (i, name) in ["ctlc_step", "slip_aware_step", "fused_period", "delayed_pose_period"].iter().enumerate() {
        let _ = writeln!(
            uart,
            "cost {name} f32_mean={} f32_max={} f64_mean={} f64_max={}",
            f32s[i].mean(),
            f32s[i].max(),
            f64s[i].mean(),
            f64s[i].max()
        );
    }
    for (name, instructions, duration) in plans(&ticks, c) {
        let _ = writeln!(uart, "plan {name} f32_instructions={instructions} duration_s={duration}");
    }
    let _ = writeln!(uart, "stack_bytes={}", board::stack_used());
    let _ = writeln!(uart, "done");
    board::exit(true)
}
