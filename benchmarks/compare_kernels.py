"""Simulation throughput of the current core kernels against those of an earlier revision.

Builds a copy of the package in a temporary directory whose core kernels
(``_kernels/{coverage,targets,observers,loop,random}.py``) are taken from the
git revision ``--base`` (the rest of the package as it is now), then runs the
same ``hold`` simulations with both, each in its own process and numba cache,
and reports CPU time per target-step. ``hold`` plans nothing, so this is the
cost of the simulation itself: moving observers, moving and placing targets,
counting coverage.

Usage::

    python benchmarks/compare_kernels.py [--base fefdd21]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common

KERNELS = ("coverage", "targets", "observers", "loop", "random")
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
from ctograph import Scenario
from ctograph.simulation import simulate
from ctograph.world import World
import ctograph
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
print(json.dumps({"package": ctograph.__file__, "cases": out}))
"""


def old_package(base: str, where: Path) -> Path:
    pkg = where / "ctograph"
    shutil.copytree(_common.SRC / "ctograph", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    for name in KERNELS:
        rel = f"src/ctograph/_kernels/{name}.py"
        text = subprocess.run(["git", "show", f"{base}:{rel}"], cwd=_common.ROOT,
                              capture_output=True, text=True, check=True).stdout  # fmt: skip
        (pkg / "_kernels" / f"{name}.py").write_text(text)
    return where


def run(path: Path, cache: Path) -> dict:
    env = _common.subprocess_env(NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(path))
    p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(CASES)], env=env,
                       capture_output=True, text=True, check=True, cwd="/")  # fmt: skip
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="fefdd21", help="git revision of the old kernels")
    args = ap.parse_args(argv)
    started, load_before = time.time(), _common.load()
    with tempfile.TemporaryDirectory(prefix="ctograph-compare-") as tmp:
        tmp = Path(tmp)
        old_pkg = old_package(args.base, tmp / "old")
        old = run(old_pkg, tmp / "cache-old")
        new = run(_common.SRC, tmp / "cache-new")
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
    _common.write("compare_kernels", {"base": args.base, "cases": rows}, started, load_before)
    return {"cases": rows}


if __name__ == "__main__":
    main()
