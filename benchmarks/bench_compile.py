"""JIT compilation, reported apart: cold (empty numba cache) and cached (second process).

Two fresh Python processes share a new, empty ``NUMBA_CACHE_DIR``. Each imports
ctograph, then runs a short base-configuration simulation with every compiled
controller, timing the import and each first call. In the first process the
first call compiles the whole-run loop and every planner it dispatches to (one
compiled unit); in the second, the same calls load the cached machine code.

Usage::

    python benchmarks/bench_compile.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time

import _common

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import ctograph
from ctograph import Scenario
from ctograph.controllers import available, make
from ctograph.controllers.compiled import CompiledController
from ctograph.simulation import simulate
t_import = time.perf_counter() - t0
s = Scenario(n_steps=20)
first = {}
for name in [n for n in available() if isinstance(make(n), CompiledController)]:
    t = time.perf_counter()
    simulate(s, name, seed=0)
    first[name] = time.perf_counter() - t
t = time.perf_counter()
simulate(s, "hold", seed=1)
again = time.perf_counter() - t
print(json.dumps({"import_s": t_import, "first_call_s": first, "warm_call_s": again,
                  "total_s": time.perf_counter() - t0}))
"""


def child(cache_dir: str) -> dict:
    env = _common.subprocess_env(NUMBA_CACHE_DIR=cache_dir)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True,
                       cwd=_common.ROOT, check=True)  # fmt: skip
    d = json.loads(p.stdout.strip().splitlines()[-1])
    d["process_s"] = time.perf_counter() - t0
    return d


def main() -> dict:
    started, load_before = time.time(), _common.load()
    with tempfile.TemporaryDirectory(prefix="ctograph-numba-") as cache:
        cold = child(cache)
        cached = child(cache)
    for label, d in (("cold", cold), ("cached", cached)):
        total = sum(d["first_call_s"].values())
        print(f"{label:7s} process {d['process_s']:6.2f} s  import {d['import_s']:5.2f} s  "
              f"first calls {total:6.2f} s  " + "  ".join(
                  f"{k} {v:.2f}" for k, v in d["first_call_s"].items()), flush=True)  # fmt: skip
    data = {"cold": cold, "cached": cached}
    _common.write("compile", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
