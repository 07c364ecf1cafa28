"""Run every benchmark, write benchmarks/results/*.json and the figures in docs/.

One command::

    python benchmarks/run_all.py            # the full set, ~12 minutes on 2 cores
    python benchmarks/run_all.py --quick    # a smoke run, ~5 minutes, to results-quick/

It first empties the benchmarks' own numba cache (``benchmarks/.numba_cache/``,
one directory per version of the source: numba keys a cached function on its
own source file only, so a kernel whose callee changed in another file could
otherwise load stale), compiles every controller once into it, then runs the
benchmarks, each in its own process (``bench_compile.py`` uses fresh caches
of its own, so its cold figures do not depend on this one):

- ``bench_steps.py``: steps per second per controller, base configuration;
- ``bench_plan.py``: planning-cycle latency per controller (median, p99, max);
- ``bench_scaling.py``: cost against N, M, graph size and the hchp horizon;
- ``bench_memory.py``: peak memory of a run against N, M, graph size;
- ``bench_table1.py``: the whole Table 1 from a cold start of the command;
- ``compare_kernels.py``: simulation throughput against the revision before
  the core kernels were optimised;

and draws the figures (``plots.py``) and refills the tables of
docs/performance.md (``docs.py``). ``bench_compile.py`` measures this tree
only (``after``); the figures ``before`` come from ``bench_compile.py --source
REV``. A comparison with a pinned baseline is ``against.py``, not run here.
``--quick`` writes to
``benchmarks/results-quick/`` and leaves the figures and the report alone. The
machine's load average is recorded with every result: other work on the
machine inflates the timings.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time

import _common

STEPS = [
    ("compile", ["bench_compile.py"], ["--controllers", "hold,kmeans", "--no-all"]),
    ("steps", ["bench_steps.py"], ["--seeds", "5", "--repeats", "1"]),
    ("plan", ["bench_plan.py"], ["--seeds", "2", "--repeats", "2"]),
    ("scaling", ["bench_scaling.py"], ["--quick", "--repeats", "1", "--seeds", "1"]),
    ("memory", ["bench_memory.py"], ["--quick"]),
    ("table1", ["bench_table1.py"], ["--repeats", "1"]),
    ("kernels", ["compare_kernels.py"], ["--quick"]),
]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer seeds, repeats and points")
    p.add_argument("--only", default="", help="comma-separated subset of: "
                   + ", ".join(name for name, _, _ in STEPS))  # fmt: skip
    p.add_argument("--keep-cache", action="store_true", help="do not empty the numba cache")
    args = p.parse_args(argv)
    only = {s for s in args.only.split(",") if s}
    extra = {}
    if args.quick:  # a smoke run: keep the real results, figures and report as they are
        extra["CTOGRAPH_BENCH_RESULTS"] = str(_common.BENCH / "results-quick")
    env = _common.subprocess_env(**extra)
    if not args.keep_cache:  # older versions of the source, or this one: compile afresh
        shutil.rmtree(_common.NUMBA_CACHE_ROOT, ignore_errors=True)
    t0 = time.perf_counter()
    print(f"load average {_common.load()}; compiling into "
          f"{_common.portable(str(_common.NUMBA_CACHE))}", flush=True)  # fmt: skip
    subprocess.run([sys.executable, "-c", "from ctograph.controllers import available\n"
                    "from ctograph import Scenario, simulate\n"
                    "[simulate(Scenario(n_steps=4), n, seed=0) for n in available()]"],
                   env=env, check=True, cwd=_common.ROOT)  # fmt: skip
    print(f"compiled in {time.perf_counter() - t0:.1f} s", flush=True)
    failed = []
    for name, script, quick in STEPS:
        if only and name not in only:
            continue
        cmd = [sys.executable, str(_common.BENCH / script[0])] + (quick if args.quick else [])
        print(f"\n== {name}: {_common.display(cmd)}  (load {_common.load()})", flush=True)
        t = time.perf_counter()
        r = subprocess.run(cmd, env=env, cwd=_common.ROOT)
        print(f"== {name}: {time.perf_counter() - t:.1f} s, exit {r.returncode}", flush=True)
        if r.returncode:
            failed.append(name)
    if not args.quick:
        for script in ("plots.py", "docs.py"):
            subprocess.run([sys.executable, str(_common.BENCH / script)], env=env,
                           cwd=_common.ROOT)  # fmt: skip
    tail = f"; failed: {failed}" if failed else ""
    print(f"\nall done in {time.perf_counter() - t0:.0f} s{tail}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
