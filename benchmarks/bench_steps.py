"""Steps per second per controller at the base configuration (docs/model.md §8), per run.

For every compiled controller and seeds 0..19 of the base configuration
(N = 12, M = 24, 40 vertices, T = 1500, UR = 0.25, so 375 plans a run):

- ``world``: ``World.build(scenario, seed)`` (graph, start, streams);
- ``loop``: the compiled whole-run loop alone (``RunResult.wall_seconds``);
- ``run``: ``simulate(scenario, controller, seed)`` from scratch, world included:
  what one run of a sweep costs;

each as wall time and as this process's CPU time (``time.process_time``),
which other load on the machine inflates less. Steps per second is T over
the loop's time. The speed-up over a straightforward Mesa implementation of
the same model (0.2 s a run for kmeans, 1.1 s for hchp on this machine) is
taken on ``run``. JIT compilation is excluded (one warm-up run first; see
``bench_compile.py``).

Usage::

    python benchmarks/bench_steps.py [--seeds 20] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

from ctograph import Scenario  # noqa: E402
from ctograph.controllers import available, make  # noqa: E402
from ctograph.controllers.compiled import CompiledController  # noqa: E402
from ctograph.simulation import simulate  # noqa: E402
from ctograph.world import World  # noqa: E402


def measure(name: str, scenario: Scenario, seeds, repeats: int) -> dict:
    simulate(scenario, name, seed=0)  # warm-up
    world_w, world_c, loop_w, run_w, run_c, plans = [], [], [], [], [], []
    for _ in range(repeats):
        for seed in seeds:
            w, ww, wc = _common.cpu_seconds(World.build, scenario, seed)
            world_w.append(ww)
            world_c.append(wc)
            r, rw, rc = _common.cpu_seconds(simulate, scenario, name, seed=seed)
            loop_w.append(r.wall_seconds)
            run_w.append(rw)
            run_c.append(rc)
            plans.append(r.n_plans)
    # the loop's CPU time: a run's CPU time minus that of building its world
    loop_c = np.maximum(np.array(run_c) - np.median(world_c), 1e-9)
    T = scenario.n_steps
    med = float(np.median(loop_w))
    out = {
        "controller": name,
        "params": dict(make(name).params),
        "runs": len(loop_w),
        "plans_per_run": int(np.median(plans)),
        "steps_per_second": T / med,
        "steps_per_second_cpu": T / float(np.median(loop_c)),
        "us_per_step": med / T * 1e6,
        "world_ms": _common.summary(world_w, 1e3),
        "world_cpu_ms": _common.summary(world_c, 1e3),
        "loop_ms": _common.summary(loop_w, 1e3),
        "run_ms": _common.summary(run_w, 1e3),
        "run_cpu_ms": _common.summary(run_c, 1e3),
    }
    mesa = _common.MESA_RUN_SECONDS.get(name)
    if mesa is not None:
        out["mesa_run_seconds"] = mesa
        out["speedup_vs_mesa"] = mesa / (float(np.median(run_w)))
        out["speedup_vs_mesa_cpu"] = mesa / (float(np.median(run_c)))
    return out


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--controllers", default="")
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    names = [c for c in args.controllers.split(",") if c] or [
        n for n in available() if isinstance(make(n), CompiledController)
    ]
    scenario = Scenario()
    results = []
    for name in names:
        r = measure(name, scenario, range(args.seeds), args.repeats)
        results.append(r)
        extra = f"  x{r['speedup_vs_mesa']:.0f} vs Mesa" if "speedup_vs_mesa" in r else ""
        loop, run, cpu = r["loop_ms"]["median"], r["run_ms"]["median"], r["run_cpu_ms"]["median"]
        print(f"{name:18s} {r['steps_per_second']:12,.0f} steps/s  loop {loop:7.2f} ms  "
              f"run {run:7.2f} ms (cpu {cpu:7.2f})  world {r['world_ms']['median']:.2f} ms{extra}",
              flush=True)  # fmt: skip
    data = {"scenario": scenario.to_dict(), "controllers": results}
    _common.write("steps", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
