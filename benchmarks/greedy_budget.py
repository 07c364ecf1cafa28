"""``greedy-predictive`` at city scale: what the prediction's expansion budget buys and costs.

On the large world (``bench_scaling.LARGE``: N 100, M 1,000 on a graph of
5,000 vertices in the base 150 x 150 field) a target passes several
vertices within the horizon, the paths it may take multiply at each, and
every prediction search runs into its expansion budget (docs/model.md §6.8;
512 at ``max_paths`` 16). Most of a plan is that search. This runs the
planner with smaller budgets (the ``max_expansions`` parameter), and with
fewer points per target (``max_paths``), on the same worlds and seeds and
gives, per setting, the CPU time per plan (the run's
``time.process_time`` over its plans: the simulation between plans is a
small part) and the paired rho difference against the default budget with
its 95 % Student-t interval over the seeds; ``max_expansions=0`` follows each
target's first allowed turns only: one point per target and sample time. A
second world has 20 observers instead of 100, so that coverage is not near 1
and a worse plan shows.

On the Table 1 worlds (40 vertices) the budget changes nothing: with 16 or
64, all 260 ``greedy-predictive`` runs of table1-plus give the same rho bit for
bit (docs/planner.md); ``tests/test_greedy.py`` checks that it binds on a
dense graph.

Usage::

    python benchmarks/greedy_budget.py [--seeds 5] [--steps 120] [--only NAME,...]

Writes ``benchmarks/results/greedy_budget.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import _common

_common.setup_env()

import numpy as np  # noqa: E402

from bench_scaling import LARGE  # noqa: E402
from ctograph import Scenario, simulate  # noqa: E402
from ctograph.controllers import make  # noqa: E402
from ctograph.world import World  # noqa: E402
from planner_ablation import paired  # noqa: E402

NAME = "greedy-predictive"
#: Settings compared with the defaults (``max_expansions`` -1: the default budget,
#: 2 max(256, 8 max_paths) = 512 at ``max_paths`` 16).
VARIANTS = {
    "defaults": {},
    "max_expansions=64": {"max_expansions": 64},
    "max_expansions=16": {"max_expansions": 16},
    "max_expansions=16, max_paths=4": {"max_expansions": 16, "max_paths": 4},
    "max_expansions=4, max_paths=4": {"max_expansions": 4, "max_paths": 4},
    "max_expansions=0": {"max_expansions": 0},
}
WORLDS = {
    "N 100, M 1,000, V 5,000": LARGE,
    "N 20, M 1,000, V 5,000": {**LARGE, "n_observers": 20},
}


def run_world(fields: dict, variants: dict, seeds, steps: int) -> dict:
    scenario = Scenario().replace(**fields, n_steps=steps)
    rho = {v: [] for v in variants}
    cpu_per_plan = {v: [] for v in variants}
    for seed in seeds:
        world = World.build(scenario, seed)
        one = scenario.replace(n_steps=1)
        for v, params in variants.items():
            warm = dataclasses.replace(world, scenario=one)
            simulate(one, make(NAME, **params), seed, world=warm)
            t = time.process_time()
            r = simulate(scenario, make(NAME, **params), seed, world=world)
            cpu_per_plan[v].append((time.process_time() - t) / r.n_plans)
            rho[v].append(r.rho)
            print(f"  seed {seed} {v}: rho {r.rho:.5f}, "
                  f"{cpu_per_plan[v][-1] * 1e3:7.1f} ms CPU a plan", flush=True)  # fmt: skip
    out = {"fields": fields, "variants": {}}
    base = np.mean(cpu_per_plan["defaults"])
    for v, params in variants.items():
        diff, half, n = paired(rho[v], rho["defaults"])
        out["variants"][v] = {
            "params": params,
            "rho": rho[v],
            "mean_rho": float(np.mean(rho[v])),
            "cpu_per_plan_ms": float(np.mean(cpu_per_plan[v]) * 1e3),
            "speedup": float(base / np.mean(cpu_per_plan[v])),
            "diff": diff,
            "half": half,
            "n": n,
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=120, help="steps per run (T)")
    ap.add_argument("--only", default="", help="comma-separated variant names (the defaults "
                    "are always run): a quick check")  # fmt: skip
    args = ap.parse_args()
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    variants = {v: p for v, p in VARIANTS.items() if v == "defaults" or not names or v in names}
    started, load_before = time.time(), _common.load()
    worlds = {}
    for label, fields in WORLDS.items():
        print(label, flush=True)
        worlds[label] = run_world(fields, variants, range(args.seeds), args.steps)
        for v, d in worlds[label]["variants"].items():
            print(f"  {v}: {d['cpu_per_plan_ms']:7.1f} ms a plan (x{d['speedup']:.2f}), "
                  f"rho {d['diff']:+.4f} ± {d['half']:.4f}", flush=True)  # fmt: skip
    _common.write("greedy_budget", {"seeds": args.seeds, "steps": args.steps, "worlds": worlds},
                  started, load_before)  # fmt: skip


if __name__ == "__main__":
    main()
