"""The bindings against the program: the same loader, the same runs, the same messages."""

import json
import math
import pickle
import shutil
import threading

import numpy as np
import pytest

import omnitrack
from conftest import CONFIGS


def numbers(summary):
    """The numeric figures of a summary, nested ones flattened with dots."""
    out = {}
    for k, v in summary.items():
        if isinstance(v, dict):
            out.update({f"{k}.{kk}": vv for kk, vv in numbers(v).items()})
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[k] = float(v)
    return out


def assert_close(a, b, keys=None, tol=1e-12):
    keys = keys if keys is not None else a.keys()
    for k in keys:
        x, y = a[k], b[k]
        assert abs(x - y) <= tol * max(1.0, abs(y)), f"{k}: {x} against {y}"


def test_a_run_from_python_is_the_programs_run(fig5, run_program, tmp_path):
    r = omnitrack.Scenario.from_file(fig5).run()
    o = run_program("run", fig5, "--out", tmp_path / "out")
    assert o.returncode == 0, o.stderr
    cli = json.loads((tmp_path / "out/summary.json").read_text())
    for k, v in r.summary.items():
        assert k in cli, k
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            assert v == cli[k], k
    assert_close(numbers(r.summary), numbers(cli), keys=numbers(r.summary).keys())
    # the log: log.csv's columns, every sample
    header = (tmp_path / "out/log.csv").read_text().splitlines()[0].split(",")
    assert list(r.log) == header
    assert all(len(c) == r.summary["samples"] == 10_001 for c in r.log.values())
    csv = np.loadtxt(tmp_path / "out/log.csv", delimiter=",", skiprows=1)
    assert np.array_equal(csv[:, header.index("x")], r.log["x"])
    assert r.summary["rms_position_error_m"] == pytest.approx(5.032e-3, abs=1e-6)


def test_a_step_loop_in_python_driving_the_ctlc_is_the_run():
    s = omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5.toml")
    sim, ctl = omnitrack.Sim(s), omnitrack.Controller(s)
    steps = 0
    while not sim.done:
        u = ctl.command(sim.t, sim.pose, sim.twist, sim.wheel_speeds)
        sim.step(u, saturated=ctl.saturated)
        steps += 1
    run = s.run(log=False).summary
    stepped = sim.summary()
    assert steps == run["samples"]
    figures = [k for k in numbers(run) if not k.startswith("preflight")]
    assert_close(numbers(stepped), numbers(run), keys=figures)
    # reset: back to the start; a finished run refuses more steps
    with pytest.raises(omnitrack.SimulationError, match="reset"):
        sim.step(np.zeros(4))
    sim.reset()
    assert sim.t == 0.0 and np.array_equal(sim.state, [0.0, -0.5, 0.0, 0.0, 0.0, 0.0])
    states = sim.rollout(np.full((100, 4), 6.0))
    assert states.shape == (100, 6) and sim.t == pytest.approx(0.1)
    sim.reset(pose=[1.0, 2.0, 0.5])
    assert np.array_equal(sim.pose, [1.0, 2.0, 0.5])
    with pytest.raises(omnitrack.SimulationError, match="2 voltages given for a robot with 4 wheels"):
        sim.step([1.0, 2.0])
    with pytest.raises(omnitrack.SimulationError, match=r"u\[1\] = NaN"):
        sim.step([1.0, math.nan, 0.0, 0.0])


def test_a_controller_fed_the_sims_estimate_steps_to_the_fused_run():
    s = omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5_fused.toml")
    sim, ctl = omnitrack.Sim(s), omnitrack.Controller(s)
    while not sim.done:
        shown = sim.estimate
        u = ctl.command(sim.t, shown[:3], shown[3:], sim.measured_wheel_speeds)
        sim.step(u, saturated=ctl.saturated)
    run = s.run(log=False).summary
    assert run["rms_estimate_error_m"] > 0.0
    figures = [k for k in numbers(run) if not k.startswith("preflight")]
    assert_close(numbers(sim.summary()), numbers(run), keys=figures)
    with pytest.raises(omnitrack.SimulationError, match="reset"):
        sim.estimate


def test_overrides_are_checked_as_the_files_are(fig5, run_program, tmp_path):
    s = omnitrack.Scenario.from_file(fig5)
    heavy = s.with_overrides({"body.mass_kg": 22.0, "initial.pose": np.array([0.0, -0.5, 0.0])})
    assert heavy.overrides == {"body.mass_kg": 22.0, "initial.pose": [0.0, -0.5, 0.0]}
    # the same as the program run on the file edited by hand, the controller keeping 20 kg
    robot = (CONFIGS / "robots/paper.toml").read_text()
    (tmp_path / "heavy.toml").write_text(robot.replace("mass_kg = 20.0", "mass_kg = 22.0"))
    (tmp_path / "paper.toml").write_text(robot)
    scen = fig5.read_text().replace('robot = "../robots/paper.toml"', 'robot = "heavy.toml"')
    scen = scen.replace('kind = "ctlc"', 'kind = "ctlc"\nrobot = "paper.toml"')
    (tmp_path / "s.toml").write_text(scen)
    o = run_program("run", tmp_path / "s.toml", "--out", tmp_path / "out")
    assert o.returncode == 0, o.stderr
    cli = json.loads((tmp_path / "out/summary.json").read_text())
    assert_close(numbers(heavy.run(log=False).summary), numbers(cli), keys=["rms_position_error_m", "max_position_error_m", "peak_voltage_v"])
    assert heavy.run(log=False).summary["rms_position_error_m"] > 1.05 * s.run(log=False).summary["rms_position_error_m"]
    # numpy scalars, ints for floats
    assert s.with_overrides({"body.mass_kg": np.float64(21.0)}).overrides["body.mass_kg"] == 21.0
    s.with_overrides({"body.mass_kg": 21})
    # the program's messages
    bad = tmp_path / "bad.toml"
    bad.write_text(robot.replace("mass_kg = 20.0", "mass_kg = -1.0"))
    o = run_program("model", bad)
    assert "body.mass_kg = -1: must be" in o.stderr
    with pytest.raises(omnitrack.ConfigError, match="body.mass_kg = -1: must be") as e:
        s.with_overrides({"body.mass_kg": -1.0})
    assert isinstance(e.value, ValueError)
    with pytest.raises(omnitrack.ConfigError, match="unknown field `mas_kg`"):
        s.with_overrides({"body.mas_kg": 20.0})
    with pytest.raises(omnitrack.ConfigError, match="not a key of a scenario file"):
        s.with_overrides({"chassis.mass_kg": 20.0})
    with pytest.raises(omnitrack.ConfigError, match="not a value a file can hold"):
        s.with_overrides({"body.mass_kg": object()})
    with pytest.raises(omnitrack.ConfigError, match="cannot read"):
        omnitrack.Scenario.from_file(tmp_path / "missing.toml")


def test_the_models_matrices_are_the_programs(run_program):
    m = omnitrack.model(CONFIGS / "robots/paper.toml", "consistent")
    o = run_program("model", CONFIGS / "robots/paper.toml", "--variant", "consistent", "--json")
    cli = json.loads(o.stdout)
    for k in ["G", "E", "H_prime"]:
        assert np.array_equal(m[k], np.array(cli[k])), k
    assert m["G"].shape == (3, 3) and m["H_prime"].shape == (3, 4)
    assert m["G"][0, 0] == pytest.approx(20.4330, abs=1e-4)
    with pytest.raises(omnitrack.ConfigError, match="variant `fast`"):
        omnitrack.model(CONFIGS / "robots/paper.toml", "fast")


def test_a_batch_is_the_same_table_whatever_its_threads_and_its_form():
    s = omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5.toml")
    masses = np.linspace(18.0, 24.0, 8)
    mu = np.linspace(0.1, 0.6, 8)
    a = omnitrack.batch(s, {"body.mass_kg": masses, "friction.mu_t": mu}, threads=1)
    b = omnitrack.batch(s, [{"body.mass_kg": m, "friction.mu_t": f} for m, f in zip(masses, mu)], threads=2)
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray):
            assert np.array_equal(a[k], b[k], equal_nan=True), k
        else:
            assert a[k] == b[k], k
    assert np.array_equal(a["body.mass_kg"], masses)
    assert a["error"] == [""] * 8
    # one row is one run of the scenario with those overrides
    one = s.with_overrides({"body.mass_kg": masses[3], "friction.mu_t": mu[3]}).run(log=False).summary
    assert a["rms_position_error_m"][3] == one["rms_position_error_m"]
    # a draw the file refuses is a row with its error
    c = omnitrack.batch(s, {"friction.mu_t": [0.3, -0.1, 0.2]})
    assert c["error"][0] == "" and "friction.mu_t = -0.1" in c["error"][1] and math.isnan(c["rms_position_error_m"][1])
    with pytest.raises(ValueError, match="values"):
        omnitrack.batch(s, {"body.mass_kg": [20.0, 21.0], "friction.mu_t": [0.3]})


def test_the_gil_is_released_while_rust_runs():
    s = omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5.toml")
    worker = threading.Thread(target=lambda: omnitrack.batch(s, {"body.mass_kg": np.linspace(18, 24, 60)}, threads=1))
    ticks = 0
    worker.start()
    while worker.is_alive():
        ticks += 1
    worker.join()
    # with the GIL held for the whole batch this thread would not run until it ended
    assert ticks > 1000, ticks


def test_a_scenario_pickles_whole_and_runs_where_its_files_are_not(tmp_path):
    shutil.copytree(CONFIGS, tmp_path / "configs")
    s = omnitrack.Scenario.from_file(tmp_path / "configs/scenarios/fig5.toml").with_overrides({"body.mass_kg": 21.0})
    blob = pickle.dumps(s)
    shutil.rmtree(tmp_path / "configs")
    t = pickle.loads(blob)
    assert t.overrides == {"body.mass_kg": 21.0} and t.name == "fig5"
    assert t.run(log=False).summary == s.run(log=False).summary
    with pytest.raises(omnitrack.ConfigError, match="not a pickled omnitrack scenario"):
        omnitrack._omnitrack._scenario_from_state("{}")


def test_python_controller_command_refuses_nan_inf_and_wrong_wheel_speeds():
    """Findings 9: t = nan/inf and a pose of 1e308 gave non-finite voltages; two wheel
    speeds for four wheels, and NaN ones, were accepted."""
    ctl = omnitrack.Controller(omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5_slip_aware.toml"))
    pose, twist = [0.0, -0.5, 0.0], [0.0, 0.0, 0.0]
    for t in (math.nan, math.inf, -1.0):
        with pytest.raises(ValueError, match=r"t = .*must be a time in \[0, 1e9\] s"):
            ctl.command(t, pose, twist)
    with pytest.raises(ValueError, match=r"pose\[0\] \(m\) = 1e308: must be a finite number within"):
        ctl.command(0.0, [1e308, 0.0, 0.0], twist)
    with pytest.raises(ValueError, match="wheel_speeds: 2 given for a robot with 4 wheels"):
        ctl.command(0.0, pose, twist, [1.0, 2.0])
    with pytest.raises(ValueError, match=r"wheel_speeds\[1\] = NaN"):
        ctl.command(0.0, pose, twist, [1.0, math.nan, 0.0, 0.0])
    u = ctl.command(0.0, pose, twist, [0.0, 0.0, 0.0, 0.0])
    assert u.shape == (4,) and np.all(np.isfinite(u))


def test_a_sim_that_failed_stays_where_it_failed_until_reset():
    """Finding 9: after a SimulationError, Sim.step went on with t advanced and the state not."""
    s = omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5.toml").with_overrides({"controller.voltage_limit_v": 1e6})
    sim = omnitrack.Sim(s)
    with pytest.raises(omnitrack.SimulationError) as first:
        for _ in range(100_000):
            sim.step(np.full(4, 1e6))  # a spin past 1e4 rad/s: no longer physical
    t, state = sim.t, np.array(sim.state)
    assert "no longer physical" in str(first.value)
    with pytest.raises(omnitrack.SimulationError, match="failed at t = .* s: .*no longer physical.*reset"):
        sim.step(np.zeros(4))
    assert sim.t == t and np.array_equal(sim.state, state), str(first.value)
    sim.reset()
    assert sim.t == 0.0
    sim.step(np.zeros(4))


def test_deep_or_huge_or_endless_overrides_are_errors_not_aborts():
    """Finding 11: a self-containing list, a 100,000-deep list and a 60,000-deep dotted key
    aborted the process; itertools.count() filled the memory."""
    import itertools

    s = omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5.toml")
    selfish = [1.0]
    selfish.append(selfish)
    deep = [0.0]
    for _ in range(100_000):
        deep = [deep]
    for value, message in [
        (selfish, "nested more than 8 deep"),
        (deep, "nested more than 8 deep"),
        ([0.0] * 10_000_000, "more than 100000 values"),
        (itertools.count(), "is not a value a file can hold"),
    ]:
        with pytest.raises(omnitrack.ConfigError, match=message):
            s.with_overrides({"initial.pose": value})
    with pytest.raises(omnitrack.ConfigError, match="at most 200 and 16"):
        s.with_overrides({"initial." + "a." * 30_000 + "b": 1.0})
