"""omnitrack: model, simulate and control omnidirectional mobile robots.

The Rust toolkit's scenarios, runs, plant and controller from Python::

    import omnitrack
    s = omnitrack.Scenario.from_file("configs/scenarios/fig5.toml")
    r = s.with_overrides({"body.mass_kg": 22.0}).run()
    r.summary["rms_position_error_m"], r.log["x"]

    sim = omnitrack.Sim(s)                  # a plant stepped from Python
    ctl = omnitrack.Controller(s)           # the scenario's controller on its own
    while not sim.done:
        p, v = sim.pose, sim.twist
        sim.step(ctl.command(sim.t, p, v), saturated=ctl.saturated)

    table = omnitrack.batch(s, {"body.mass_kg": numpy.linspace(18, 24, 100)})

Every file and override is read and checked as the ``omnitrack`` program reads it; errors
are :class:`ConfigError` (a ``ValueError``) and :class:`SimulationError` (a
``RuntimeError``) with the program's messages. The GIL is released while Rust runs.
"""

from ._omnitrack import (
    ConfigError,
    Controller,
    RunResult,
    Scenario,
    Sim,
    SimulationError,
    __version__,
    batch,
    model,
)

__all__ = [
    "ConfigError",
    "Controller",
    "RunResult",
    "Scenario",
    "Sim",
    "SimulationError",
    "__version__",
    "batch",
    "model",
]
