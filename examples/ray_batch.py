"""A batch beyond one machine: chunks of runs as Ray tasks, gathered into one table.

    python examples/ray_batch.py configs/scenarios/fig5.toml --runs 1000 --chunk 100

Each task is one `omnitrack.batch` call over a chunk of runs (a task per run would be the
anti-pattern Ray's docs warn of: tasks much shorter than their scheduling). The scenario
travels to the workers pickled whole, its files' texts inside it, so the workers need no copy
of the configs. The draws are made here, from one seeded generator, so the table is the same
for a seed whatever the chunk size or the number of workers: the same table
`omnitrack.batch` gives on one machine.

On one machine `ray.init()` starts a local instance. On a cluster, start it as Ray's docs
say (`ray start --head` on one node, `ray start --address=HEAD:6379` on the others, each with
`pip install ./crates/python`) and run this with `--address auto` (or `RAY_ADDRESS=...`).
"""

import argparse

import numpy as np
import ray

import omnitrack


@ray.remote
def run_chunk(scenario, overrides, threads=None):
    """One chunk of runs on one worker: the Python batch (every core of that worker)."""
    return omnitrack.batch(scenario, overrides, threads=threads)


def draws(runs, seed):
    """The design: mass and hub friction drawn uniformly (the same numbers for a seed)."""
    rng = np.random.default_rng(seed)
    return {"body.mass_kg": rng.uniform(18.0, 24.0, runs), "friction.mu_t": rng.uniform(0.2, 0.6, runs)}


def gather(tables):
    """Chunks' tables into one, in chunk order; `run` renumbered across the whole batch."""
    out = {}
    for k in tables[0]:
        parts = [t[k] for t in tables]
        out[k] = np.concatenate(parts) if isinstance(parts[0], np.ndarray) else [x for p in parts for x in p]
    out["run"] = np.arange(len(out["run"]))
    return out


def ray_batch(scenario, overrides, chunk, threads_per_task=None):
    """`omnitrack.batch(scenario, overrides)` split into chunks of `chunk` runs, one Ray task each."""
    n = len(next(iter(overrides.values())))
    ref = ray.put(scenario)
    futures = [
        run_chunk.remote(ref, {k: v[i : i + chunk] for k, v in overrides.items()}, threads_per_task)
        for i in range(0, n, chunk)
    ]
    return gather(ray.get(futures))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario")
    p.add_argument("--runs", type=int, default=1000)
    p.add_argument("--chunk", type=int, default=100)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--address", default=None, help="a Ray cluster's address (default: start a local instance)")
    a = p.parse_args()
    ray.init(address=a.address)
    s = omnitrack.Scenario.from_file(a.scenario)
    table = ray_batch(s, draws(a.runs, a.seed), a.chunk)
    rms = table["rms_position_error_m"]
    ok = [e == "" for e in table["error"]]
    print(
        f"{s.name}: {len(rms)} runs ({len(rms) - sum(ok)} failed) in {-(-a.runs // a.chunk)} tasks; "
        f"rms position error median {np.nanmedian(rms) * 1e3:.3f} mm, 95th percentile {np.nanpercentile(rms, 95) * 1e3:.3f} mm"
    )


if __name__ == "__main__":
    main()
