"""The paper's Table 1 (docs/model.md §8) run directly with joblib: the lower bound of a sweep.

1,040 runs: 13 distinct configurations (the base and 4 more values of each of
SR, RV and UR) x 4 controllers (kmeans, hc, hch, hchp) x 20 seeds. The runs
of one (configuration, seed) share one world and go to one task; tasks are
interleaved by seed so that every worker gets a mix of cheap and costly cells.
It prints rho's mean and standard deviation (ddof = 1) per cell and controller,
and nothing is stored: this is what a sweep costs without a store or report,
for comparison with ``ctograph table1``.

Backends:

- ``loky`` (joblib's default): fresh worker processes, each importing ctograph
  and loading the cached compiled kernels;
- ``fork`` (joblib's ``multiprocessing`` backend, fork start method): the
  parent imports ctograph and loads the kernels once, and the workers inherit
  them.

Usage::

    PYTHONPATH=src python benchmarks/table1_joblib.py [--jobs -1] [--backend fork|loky]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

T0 = time.perf_counter()

CONTROLLERS = ("kmeans", "hc", "hch", "hchp")
BASE = {"sensor_range": 15.0, "target_speed": 0.5, "update_rate": 0.25}
VARY = {
    "sensor_range": (5.0, 10.0, 15.0, 20.0, 25.0),
    "target_speed": (0.9, 0.75, 0.5, 0.25, 0.1),
    "update_rate": (1.0, 0.5, 0.25, 0.1, 0.05),
}


def cells() -> list[dict]:
    """The 13 distinct configurations, as changes to the defaults (the base first)."""
    out = [dict(BASE)]
    for name, values in VARY.items():
        for v in values:
            c = {**BASE, name: v}
            if c not in out:
                out.append(c)
    return out


def run_group(cell_index: int, changes: dict, seed: int) -> list[tuple]:
    """Every controller on one (configuration, seed): ``[(cell, controller, seed, rho)]``."""
    from ctograph import Scenario
    from ctograph.simulation import simulate
    from ctograph.world import World

    scenario = Scenario(**changes)
    world = World.build(scenario, seed)
    out = []
    for name in CONTROLLERS:
        r = simulate(scenario, name, seed=seed, world=world)
        out.append((cell_index, name, seed, r.rho))
    return out


def run_chunk(groups) -> list[tuple]:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    out = []
    for g in groups:
        out.extend(run_group(*g))
    return out


def main(argv=None) -> float:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=-1)
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--backend", choices=("fork", "loky"), default="fork")
    p.add_argument("--chunks-per-worker", type=int, default=8)
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    from joblib import Parallel, cpu_count, delayed

    jobs = cpu_count() if args.jobs == -1 else args.jobs
    cs = cells()
    groups = [(i, c, seed) for seed in range(args.seeds) for i, c in enumerate(cs)]
    n_chunks = max(1, min(len(groups), args.chunks_per_worker * jobs))
    chunks = [groups[k::n_chunks] for k in range(n_chunks)]
    if args.backend == "fork":
        # load the compiled kernels once, before the workers are forked
        from ctograph import Scenario
        from ctograph.simulation import simulate

        for name in CONTROLLERS:
            simulate(Scenario(n_steps=4), name, seed=0)
        backend = "multiprocessing"
    else:
        backend = "loky"
    t_ready = time.perf_counter()
    if jobs == 1:
        rows = [row for ch in chunks for row in run_chunk(ch)]
    else:
        rows = [
            row
            for part in Parallel(n_jobs=jobs, backend=backend, batch_size=1)(
                delayed(run_chunk)(ch) for ch in chunks
            )
            for row in part
        ]
    t_runs = time.perf_counter()
    import numpy as np

    table: dict[tuple[int, str], list[float]] = {}
    for cell, name, _seed, rho in rows:
        table.setdefault((cell, name), []).append(rho)
    n_runs = len(rows)
    if not args.quiet:
        head = "cell".ljust(54) + "".join(f"{n:>16s}" for n in CONTROLLERS)
        print(head)
        for i, c in enumerate(cs):
            label = ", ".join(f"{k}={v:g}" for k, v in c.items())
            vals = []
            for n in CONTROLLERS:
                v = np.array(table[(i, n)])
                vals.append(f"{v.mean():8.3f}+-{v.std(ddof=1):.3f}")
            print(label.ljust(54) + "".join(f"{x:>16s}" for x in vals))
    end = time.perf_counter()
    print(f"{n_runs} runs on {jobs} workers ({args.backend}): {end - T0:.2f} s from start "
          f"(setup {t_ready - T0:.2f} s, runs {t_runs - t_ready:.2f} s, "
          f"table {end - t_runs:.2f} s)", file=sys.stderr)  # fmt: skip
    return end - T0


if __name__ == "__main__":
    main()
