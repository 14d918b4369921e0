"""What Python adds to a run: the same Fig. 5 runs timed from Python and inside Rust, same build, same run.

    python crates/python/benches/overhead.py [--runs 200] [--repeat 5]

Prints medians over the repeats: Rust alone (the batch's runs timed inside the extension),
`omnitrack.batch(..., threads=1)` called from Python, and a Python loop of
`Scenario.with_overrides(o).run(log=False)`; each as time per run and as overhead over Rust alone.
Then the parallel efficiency of `omnitrack.batch` on every core against one thread.
"""

import argparse
import os
import pathlib
import statistics
import time

import numpy as np

import omnitrack

REPO = pathlib.Path(__file__).resolve().parents[3]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args()
    s = omnitrack.Scenario.from_file(REPO / "configs/scenarios/fig5.toml")
    rng = np.random.default_rng(1)
    rows = [
        {"body.mass_kg": float(m), "friction.mu_t": float(f)}
        for m, f in zip(rng.uniform(18, 24, a.runs), rng.uniform(0.2, 0.6, a.runs))
    ]
    cols = {k: [r[k] for r in rows] for k in rows[0]}
    rust, batch1, loop, batch_all = [], [], [], []
    for _ in range(a.repeat):
        rust.append(omnitrack._omnitrack._rust_batch_seconds(s, rows, threads=1))
        t0 = time.perf_counter()
        omnitrack.batch(s, cols, threads=1)
        batch1.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for r in rows:
            s.with_overrides(r).run(log=False)
        loop.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        omnitrack.batch(s, cols)
        batch_all.append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in [("rust", rust), ("batch", batch1), ("loop", loop), ("batch_all", batch_all)]}
    per = lambda k: med[k] / a.runs * 1e3  # noqa: E731
    print(f"{a.runs} Fig. 5 runs, median of {a.repeat}, {os.cpu_count()} cores")
    print(f"  Rust alone, 1 thread:                 {per('rust'):.3f} ms per run")
    print(f"  omnitrack.batch, 1 thread:             {per('batch'):.3f} ms per run  (+{100 * (med['batch'] / med['rust'] - 1):.2f} %)")
    print(f"  Python loop of Scenario.run:           {per('loop'):.3f} ms per run  (+{100 * (med['loop'] / med['rust'] - 1):.2f} %)")
    cores = os.cpu_count()
    print(f"  omnitrack.batch, every core:           {per('batch_all'):.3f} ms per run  (parallel efficiency {100 * med['batch'] / (cores * med['batch_all']):.1f} % on {cores} cores)")


if __name__ == "__main__":
    main()
