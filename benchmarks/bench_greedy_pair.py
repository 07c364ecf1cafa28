"""``greedy-predictive`` (or ``--controller``) side by side with a pinned revision, in one process.

The baseline is a git revision of this repository (``--base``, by default
the last revision before the planner's third round of optimisation),
exported with ``git archive`` into a temporary directory and renamed
``ctograph_base`` (every ``ctograph`` module name in its source rewritten),
so that both packages are imported into the same interpreter, each with its
own compiled kernels. Then, after one untimed warm-up run per side (it
compiles both), ``--rounds`` rounds of ``--seeds`` seeds each: every seed is
run by both sides, one after the other (the order alternates by seed), on
worlds built once per side. Per run the wall time and this process's CPU
time are taken (CPU time does not count time the process waited for the
processor on a busy machine), and every run's per-step counts of observed
targets must be equal on both sides: a speed-up is only reported for
bit-identical runs.

The figure is the ratio base / ours of each round's median per-run time (a
paired comparison: both medians are taken under the same load), summarised
as the median over the rounds with the 2.5 and 97.5 percentiles of the
rounds. Per-plan latency is ``bench_plan.py``'s.

Usage::

    python benchmarks/bench_greedy_pair.py [--base ababe40] [--rounds 20] [--seeds 10]
    python benchmarks/bench_greedy_pair.py --set n_observers=100 --set n_targets=1000 \
        --set n_vertices=5000 --set n_steps=100 --rounds 3 --seeds 2 --name greedy_pair_large
    python benchmarks/bench_greedy_pair.py --controller hchp --base REV --name hchp_pair

``--set KEY=VALUE`` changes the base configuration (values read as JSON, else as text).
"""

from __future__ import annotations

import argparse
import importlib
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common

_common.setup_env()

import numpy as np  # noqa: E402

#: The last revision before the planner's third round of optimisation (the second's: db9c173).
BASE = "ababe40"
CONTROLLER = "greedy-predictive"
#: ``ctograph`` as a module name (``import ctograph``, ``from ctograph.x``, ``"ctograph.x"``).
MODULE_NAME = re.compile(r"\bctograph(?=[.\s\"'])")


def base_package(rev: str, where: Path, name: str = "ctograph_base") -> str:
    """Export ``src/ctograph`` of ``rev`` into ``where`` as the package ``name``; returns it."""
    tar = subprocess.run(["git", "archive", "--format=tar", rev, "src/ctograph"],
                         cwd=_common.ROOT, capture_output=True, check=True,
                         timeout=120).stdout  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(where)], input=tar, check=True, timeout=120)
    package = where / name
    (where / "src" / "ctograph").rename(package)
    for path in package.rglob("*.py"):
        path.write_text(MODULE_NAME.sub(name, path.read_text()))
    return name


def _modules(package: str):
    root = importlib.import_module(package)
    return {
        "package": root,
        "world": importlib.import_module(f"{package}.world"),
        "simulation": importlib.import_module(f"{package}.simulation"),
    }


def _run(mods, scenario, world, seed, controller=CONTROLLER):
    """(per-step counts, wall seconds, CPU seconds) of one run."""
    sim = mods["simulation"]
    w0, c0 = time.perf_counter(), time.process_time()
    result = sim.simulate(scenario, controller, seed=seed, world=world)
    c1, w1 = time.process_time(), time.perf_counter()
    return np.asarray(result.counts), w1 - w0, c1 - c0


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", default=BASE, help="git revision to compare with")
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--seeds", type=int, default=10, help="seeds per round")
    p.add_argument("--controller", default=CONTROLLER, help="controller name (both sides)")
    _common.add_set_option(p)
    p.add_argument("--name", default="greedy_pair", help="name of the result file")
    args = p.parse_args(argv)
    changes = _common.settings(args.set)
    started, load_before = time.time(), _common.load()
    with tempfile.TemporaryDirectory(prefix="greedy-base-") as tmp:
        sys.path.insert(0, tmp)
        base_name = base_package(args.base, Path(tmp))
        sides = {"base": _modules(base_name), "ours": _modules("ctograph")}
        scenario = {k: m["package"].Scenario(**changes) for k, m in sides.items()}
        seeds = list(range(args.seeds))
        worlds = {k: [m["world"].World.build(scenario[k], s) for s in seeds]
                  for k, m in sides.items()}  # fmt: skip
        for k, m in sides.items():  # warm-up: compiles
            _run(m, scenario[k], m["world"].World.build(scenario[k], 99), 99, args.controller)
        wall = {k: np.empty((args.rounds, args.seeds)) for k in sides}
        cpu = {k: np.empty((args.rounds, args.seeds)) for k in sides}
        loads = []
        for r in range(args.rounds):
            loads.append(_common.load())
            for i, seed in enumerate(seeds):
                order = ("base", "ours") if (r + i) % 2 == 0 else ("ours", "base")
                counts = {}
                for k in order:
                    counts[k], wall[k][r, i], cpu[k][r, i] = _run(
                        sides[k], scenario[k], worlds[k][i], seed, args.controller
                    )
                if not np.array_equal(counts["base"], counts["ours"]):
                    raise AssertionError(f"seed {seed}: the runs differ (not bit-identical)")
            ratio = np.median(wall["base"][r]) / np.median(wall["ours"][r])
            print(f"round {r + 1}/{args.rounds}: base {np.median(wall['base'][r]) * 1e3:7.1f} ms"
                  f"  ours {np.median(wall['ours'][r]) * 1e3:7.1f} ms  ratio {ratio:5.2f}"
                  f"  load {loads[-1]}", flush=True)  # fmt: skip
        sys.path.remove(tmp)

    def paired(times):
        ratios = np.median(times["base"], axis=1) / np.median(times["ours"], axis=1)
        lo, mid, hi = np.percentile(ratios, [2.5, 50, 97.5])
        return {"median": float(mid), "p2_5": float(lo), "p97_5": float(hi),
                "rounds": ratios.tolist()}  # fmt: skip

    data = {
        "controller": args.controller,
        "base_revision": _common.describe_source(args.base),
        "ours_revision": _common.describe_source("."),
        "scenario": scenario["ours"].to_dict(),
        "changes": changes,
        "rounds": args.rounds,
        "seeds_per_round": args.seeds,
        "bit_identical_runs": int(args.rounds * args.seeds),
        "per_run_ms": {
            k: {
                "wall": _common.summary(wall[k].ravel(), 1e3),
                "cpu": _common.summary(cpu[k].ravel(), 1e3),
            }
            for k in sides
        },  # fmt: skip
        "speedup_wall": paired(wall),
        "speedup_cpu": paired(cpu),
        "load_per_round": loads,
    }
    s, c = data["speedup_wall"], data["speedup_cpu"]
    print(f"speed-up per run (base / ours): wall {s['median']:.2f}x "
          f"[{s['p2_5']:.2f}, {s['p97_5']:.2f}], CPU {c['median']:.2f}x "
          f"[{c['p2_5']:.2f}, {c['p97_5']:.2f}]")  # fmt: skip
    _common.write(args.name, data, started, load_before)
    return data


if __name__ == "__main__":
    main()
