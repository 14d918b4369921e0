"""examples/ray_batch.py on a local Ray instance: the same table as one Python batch."""

import importlib.util
import pickle

import numpy as np
import pytest

import omnitrack
from conftest import CONFIGS, REPO

ray = pytest.importorskip("ray", reason="pip install ray (CI installs it)")


def example():
    spec = importlib.util.spec_from_file_location("ray_batch", REPO / "examples/ray_batch.py")
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_the_ray_batch_is_the_local_batch(local_ray):
    m = example()
    s = omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5.toml")
    overrides = m.draws(24, seed=5)
    spread = m.ray_batch(s, overrides, chunk=5, threads_per_task=1)
    local = omnitrack.batch(s, overrides)
    assert spread.keys() == local.keys()
    for k in local:
        if isinstance(local[k], np.ndarray):
            assert np.array_equal(spread[k], local[k], equal_nan=True), k
        else:
            assert spread[k] == local[k], k
    assert len(spread["run"]) == 24 and spread["error"] == [""] * 24


def test_every_object_a_task_gets_or_gives_pickles():
    s = omnitrack.Scenario.from_file(CONFIGS / "scenarios/fig5.toml").with_overrides({"body.mass_kg": 21.0})
    t = pickle.loads(pickle.dumps(s))
    assert t.overrides == s.overrides and t.inputs() == s.inputs()
    table = omnitrack.batch(s, {"friction.mu_t": [0.3, 0.4]})
    back = pickle.loads(pickle.dumps(table))
    assert np.array_equal(back["rms_position_error_m"], table["rms_position_error_m"])
