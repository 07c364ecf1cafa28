"""JIT compilation per controller: the cold first run and the cached one, each in a fresh process.

For each compiled controller, two fresh Python processes share a new, empty
``NUMBA_CACHE_DIR`` of that controller's own. Each imports ctograph and runs
one short simulation of the base configuration (T = 20) with the
controller. In the first (*cold*) the first run compiles what that
controller needs and nothing else (with the kernels chosen by the type of the
parameter record, the whole-run loop and one planner; before, the loop and a
dispatcher to every planner); in the second (*cached*) it loads that machine
code from the cache. Reported per process: the import of ctograph, the first
run (compilation or loading included), and the whole process from launch to
exit (wall and CPU). A further pair of processes runs every compiled
controller in one process (the figure measured before this script was per
controller).

The package runs from a private copy of its ``src/`` (bytecode compiled
beforehand, so imports are those of an installed package); ``--source``
takes another tree or a git revision instead, so the figures before a change
are taken with this same script::

    python benchmarks/bench_compile.py                       # this tree ("after")
    python benchmarks/bench_compile.py --source ce39367      # a revision ("before")
    python benchmarks/bench_compile.py --source ../other-checkout --label before

Results accumulate in ``benchmarks/results/compile.json`` under their label
(``--fresh`` forgets the others); ``docs.py`` shows them side by side.
Compilation is single-threaded: the load average is recorded with each
process.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common

LIST = r"""
import json
from ctograph.controllers import available, make
from ctograph.controllers.compiled import CompiledController
print(json.dumps([n for n in available() if isinstance(make(n), CompiledController)]))
"""

# Runs against the current API and the one before it (both have ctograph.simulate(s, name, seed)).
CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import ctograph
from ctograph import Scenario
simulate = ctograph.simulate
import ctograph.world
t_import = time.perf_counter() - t0
names = sys.argv[1].split(",")
s = Scenario(n_steps=20)
first = {}
for name in names:
    t = time.perf_counter()
    simulate(s, name, seed=0)
    first[name] = time.perf_counter() - t
t = time.perf_counter()
simulate(s, names[0], seed=1)
again = time.perf_counter() - t
print(json.dumps({"import_s": t_import, "first_run_s": first, "again_s": again,
                  "in_process_s": time.perf_counter() - t0}))
"""


def _cache_stats(cache: Path) -> dict:
    files = list(cache.rglob("*.nbc"))
    return {
        "cache_index_files": len(list(cache.rglob("*.nbi"))),
        "cache_mb": round(sum(f.stat().st_size for f in files) / 2**20, 2),
    }


def child(tree: Path, cache: Path, names: list[str]) -> dict:
    """One fresh process running ``names`` against ``tree`` with the numba cache ``cache``."""
    env = _common.child_env(tree, cache)
    load = _common.load()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", CHILD, ",".join(names)], env=env,
                       capture_output=True, text=True, cwd=tree, timeout=1800)  # fmt: skip
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise RuntimeError(f"{names}: child failed:\n{_common.scrub(p.stderr)[-3000:]}")
    d = json.loads(p.stdout.strip().splitlines()[-1])
    d["first_run_total_s"] = sum(d["first_run_s"].values())
    d["process_s"] = wall
    d["process_cpu_s"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    d["load_before"] = load
    d.update(_cache_stats(cache))
    return d


def prepare(spec: str, where: Path) -> Path:
    """A private copy of the source's ``src/`` with its bytecode compiled (untimed)."""
    tree = _common.copy_source(spec, where, parts=("src",))
    _common.compile_bytecode(tree)
    return tree


def controllers(tree: Path, tmp: Path) -> list[str]:
    env = _common.child_env(tree, tmp / "list-cache")
    p = subprocess.run([sys.executable, "-c", LIST], env=env, capture_output=True, text=True,
                       cwd=tree, check=True, timeout=600)  # fmt: skip
    return json.loads(p.stdout.strip().splitlines()[-1])


def _line(label: str, d: dict) -> str:
    return (f"{label:28s} process {d['process_s']:6.2f} s (CPU {d['process_cpu_s']:6.2f})  "
            f"import {d['import_s']:5.2f} s  first run {d['first_run_total_s']:6.2f} s  "
            f"cache {d['cache_index_files']:3d} entries {d['cache_mb']:6.2f} MB  "
            f"load {d['load_before']}")  # fmt: skip


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", default="", help="a source tree or a git revision "
                    "(default: this repository's working tree)")  # fmt: skip
    ap.add_argument("--label", default="", help="name of these figures in compile.json "
                    "(default: 'after' for this tree, 'before' for another source)")  # fmt: skip
    ap.add_argument("--controllers", default="", help="comma-separated; default all compiled")
    ap.add_argument("--no-all", action="store_true", help="skip the all-in-one-process pair")
    ap.add_argument("--fresh", action="store_true", help="forget the other labels' figures")
    args = ap.parse_args(argv)
    started, load_before = time.time(), _common.load()
    own = _common.is_repository(args.source)
    label = args.label or ("after" if own else "before")
    out: dict = {
        "label": label,
        "source": _common.describe_source(args.source),
        "command": _common.command(),
        "started": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(started)),
        "load_before": load_before,
        "scenario": {"n_steps": 20},
        "controllers": {},
    }
    with tempfile.TemporaryDirectory(prefix="ctograph-compile-") as tmp:
        tmp = Path(tmp)
        tree = prepare(args.source, tmp / "tree")
        names = [c for c in args.controllers.split(",") if c] or controllers(tree, tmp)
        print(f"{label}: {out['source']}, controllers {', '.join(names)}; load {load_before}",
              flush=True)  # fmt: skip
        for name in names:
            cache = tmp / f"cache-{name}"
            cold = child(tree, cache, [name])
            cached = child(tree, cache, [name])
            out["controllers"][name] = {"cold": cold, "cached": cached}
            print(_line(f"{name} cold", cold), flush=True)
            print(_line(f"{name} cached", cached), flush=True)
        if not args.no_all:
            cache = tmp / "cache-all"
            cold = child(tree, cache, names)
            cached = child(tree, cache, names)
            out["all"] = {"controllers": names, "cold": cold, "cached": cached}
            print(_line("all, one process, cold", cold), flush=True)
            print(_line("all, one process, cached", cached), flush=True)
    out["load_after"] = _common.load()
    out["seconds"] = round(time.time() - started, 1)
    previous = {} if args.fresh else (_common.read("compile") or {})
    sources = dict(previous.get("sources", {}))
    sources[label] = out
    data = {"sources": sources}
    _common.write("compile", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
