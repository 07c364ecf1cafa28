"""Simulation throughput of this tree against an earlier revision, on ``hold`` runs.

Runs the same ``hold`` simulations with the package of the git revision
``--base`` (exported whole with ``git archive``; or a directory holding
another checkout) and with this working tree, each from a private copy in its
own process and numba cache, and reports CPU time per target-step. ``hold``
plans nothing, so this is the cost of the simulation itself: moving
observers, moving and placing targets, counting coverage, and the run's
set-up. Both must give the same rho in every case.

The default base, ``c5f1717``, is the parent of the commit that optimised the
core kernels (``6aa50a2``); its core kernels (``_kernels/{coverage,targets,
observers,loop,random}.py``) are those of ``fefdd21``, which this script used
to graft into a copy of the current package. The current loop no longer takes
the old kernels' arguments, so the whole package of the revision is run
instead (``fefdd21``'s own package does not import on its own), by the call
both APIs share: ``ctograph.simulate(scenario, "hold", seed, world=world)``.

Usage::

    python benchmarks/compare_kernels.py [--base c5f1717] [--quick]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common

CASES = [
    # (M, N, SR)
    (24, 12, 15.0),
    (1000, 12, 15.0),
    (100_000, 12, 15.0),
    (100_000, 12, 5.0),
    (10_000, 100, 15.0),
    (10_000, 100, 5.0),
    (10_000, 1000, 15.0),
    (10_000, 1000, 2.0),
]

CHILD = r"""
import json, sys, time
import ctograph
from ctograph import Scenario
from ctograph.world import World
simulate = ctograph.simulate
out = []
for m, n, sr in json.loads(sys.argv[1]):
    steps = 1500 if m * n <= 100_000 else 60
    s = Scenario(n_targets=m, n_observers=n, sensor_range=sr, n_steps=steps)
    w = World.build(s, 0)
    simulate(s, "hold", seed=0, world=w)
    cpu = []
    for _ in range(5):
        c0 = time.process_time()
        r = simulate(s, "hold", seed=0, world=w)
        cpu.append(time.process_time() - c0)
    out.append({"M": m, "N": n, "SR": sr, "steps": steps, "cpu_s": min(cpu),
                "ns_per_target_step": min(cpu) / (m * steps) * 1e9,
                "rho": r.rho})
print(json.dumps({"cases": out}))
"""


def run(tree: Path, cache: Path, cases) -> dict:
    _common.compile_bytecode(tree)
    env = _common.child_env(tree, cache)
    p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cases)], env=env,
                       capture_output=True, text=True, cwd=tree)  # fmt: skip
    if p.returncode != 0:
        raise RuntimeError(f"the package failed:\n{_common.scrub(p.stderr)[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="c5f1717",
                    help="git revision (or a checkout's directory) to compare with")  # fmt: skip
    ap.add_argument("--quick", action="store_true", help="the first three cases only")
    args = ap.parse_args(argv)
    started, load_before = time.time(), _common.load()
    cases = CASES[:3] if args.quick else CASES
    with tempfile.TemporaryDirectory(prefix="ctograph-compare-") as tmp:
        tmp = Path(tmp)
        old = run(_common.copy_source(args.base, tmp / "old", ("src",)), tmp / "cache-old", cases)
        new = run(_common.copy_source("", tmp / "new", ("src",)), tmp / "cache-new", cases)
    rows = []
    for a, b in zip(old["cases"], new["cases"], strict=True):
        assert a["rho"] == b["rho"], "the two versions disagree"
        rows.append({**{k: a[k] for k in ("M", "N", "SR", "steps")},
                     "old_ns": a["ns_per_target_step"], "new_ns": b["ns_per_target_step"],
                     "speedup": a["ns_per_target_step"] / b["ns_per_target_step"]})  # fmt: skip
        r = rows[-1]
        print(f"M={r['M']:<7d} N={r['N']:<5d} SR={r['SR']:<5g} old {r['old_ns']:7.2f} "
              f"new {r['new_ns']:7.2f} ns/target-step  x{r['speedup']:.2f}",
              flush=True)  # fmt: skip
    data = {"base": _common.describe_source(args.base), "compared": "package", "cases": rows}
    _common.write("compare_kernels", data, started, load_before)
    return {"cases": rows}


if __name__ == "__main__":
    main()
