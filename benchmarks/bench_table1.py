"""Wall time and memory of the whole Table 1 (1,040 runs), from a cold start of the command.

Each variant is a fresh process started from here, timed from launch to exit
(imports, loading the cached kernels, worker start-up, the runs, the report),
with the numba cache warm (compilation is ``bench_compile.py``'s business).
While it runs, the resident memory of the process and all its descendants is
sampled (RSS summed every 50 ms; PSS, which shares pages fairly between
forked processes, every 250 ms) and the peak kept.

Variants:

- ``ctograph table1``: the command, when it exists (store and report included),
  with its default local backend (on Linux: the main process and forked
  workers that inherit its loaded kernels);
- ``table1-loky``: the same command with ``--backend loky`` (fresh worker
  processes, each loading the kernels; the main process only stores), when
  the command offers it;
- ``runner``: ``ctograph.experiments.runner.run_sweep`` on the Table 1 sweep,
  when the command does not exist yet;
- ``joblib-fork`` / ``joblib-loky``: ``benchmarks/table1_joblib.py``, the runs
  alone, no store.

Also, unless ``--no-composition``: the 1,040 runs once more in one process,
timed by CPU time run by run, to say where the time goes (by controller and
by cell, and building the worlds).

Measurements accumulate in ``benchmarks/results/table1.json`` (``--fresh``
forgets them): on a shared machine the spread is part of the result. A run
whose CPU/wall is at least 1.5 had both cores to itself; the median over those
is reported apart.

The CPU time of the command and all its descendants (``RUSAGE_CHILDREN``)
is reported too: other load on the machine stretches the wall time but
hardly the CPU time, so CPU time / cores bounds what an idle machine gives.

Usage::

    python benchmarks/bench_table1.py [--repeats 3] [--variants table1,joblib-fork]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time

import _common

RUNNER = (
    "from ctograph.experiments.sweep import table1_sweep\n"
    "from ctograph.experiments.runner import run_sweep\n"
    "import sys\n"
    "print(run_sweep(table1_sweep(), sys.argv[1], jobs=-1, fresh=True).describe())\n"
)


def table1_command(out_dir: str) -> list[str] | None:
    """``python -m ctograph table1 ...`` with the options its help offers, or None."""
    env = _common.subprocess_env()
    p = subprocess.run([sys.executable, "-m", "ctograph", "table1", "--help"], env=env,
                       capture_output=True, text=True, cwd=_common.ROOT)  # fmt: skip
    if p.returncode != 0:
        return None
    text = p.stdout
    cmd = [sys.executable, "-m", "ctograph", "table1"]
    for flag in ("--out", "--store", "--output"):
        if flag in text:
            cmd += [flag, out_dir]
            break
    for flag in ("--fresh", "--quiet"):
        if flag in text:
            cmd.append(flag)
    return cmd


def _help_text() -> str:
    p = subprocess.run([sys.executable, "-m", "ctograph", "table1", "--help"],
                       env=_common.subprocess_env(), capture_output=True, text=True,
                       cwd=_common.ROOT)  # fmt: skip
    return p.stdout if p.returncode == 0 else ""


def variants(tmp: str) -> dict[str, list[str]]:
    out = {}
    cmd = table1_command(tmp + "/store")
    if cmd is not None:
        out["table1"] = cmd
        if "loky" in _help_text():
            out["table1-loky"] = [*cmd, "--backend", "loky"]
    else:
        try:
            import ctograph.experiments.runner  # noqa: F401

            out["runner"] = [sys.executable, "-c", RUNNER, tmp + "/store"]
        except ImportError:
            pass
    script = str(_common.BENCH / "table1_joblib.py")
    out["joblib-fork"] = [sys.executable, script, "--backend", "fork", "--quiet"]
    out["joblib-loky"] = [sys.executable, script, "--backend", "loky", "--quiet"]
    return out


WARM = (
    "from ctograph import Scenario\n"
    "from ctograph.simulation import simulate\n"
    "for name in ('kmeans', 'hc', 'hch', 'hchp'):\n"
    "    simulate(Scenario(n_steps=4), name, seed=0)\n"
)


def ensure_warm(env) -> None:
    """Compile into the cache if needed, so that no measured run includes compilation."""
    subprocess.run([sys.executable, "-c", WARM], env=env, check=True, cwd=_common.ROOT)


def run_measured(cmd: list[str], env) -> dict:
    import resource

    import psutil

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=_common.ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    ps = psutil.Process(proc.pid)
    peak_rss = peak_pss = 0
    peak_single = 0
    peak_procs = 0
    last_pss = 0.0
    cpu = {}
    while proc.poll() is None:
        try:
            tree = [ps, *ps.children(recursive=True)]
        except psutil.NoSuchProcess:
            break
        rss = 0
        for q in tree:
            try:
                r = q.memory_info().rss
                t = q.cpu_times()
                cpu[q.pid] = t.user + t.system
            except psutil.Error:
                continue
            rss += r
            peak_single = max(peak_single, r)
        peak_rss = max(peak_rss, rss)
        peak_procs = max(peak_procs, len(tree))
        now = time.perf_counter()
        if now - last_pss > 0.25:
            last_pss = now
            pss = 0
            for q in tree:
                try:
                    pss += q.memory_full_info().pss
                except (psutil.Error, AttributeError):
                    continue
            peak_pss = max(peak_pss, pss)
        time.sleep(0.05)
    stdout, stderr = proc.communicate()
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_total = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd} failed ({proc.returncode}):\n{stderr[-2000:]}")
    return {
        "wall_seconds": wall,
        "peak_rss_mb_total": peak_rss / 2**20,
        "peak_pss_mb_total": peak_pss / 2**20,
        "peak_rss_mb_largest_process": peak_single / 2**20,
        "max_processes": peak_procs,
        "cpu_seconds_sampled": sum(cpu.values()),
        # user + system time of the command and every descendant it waited for
        "cpu_seconds_total": cpu_total,
        "stdout_tail": _common.scrub(stdout).strip().splitlines()[-3:],
        "stderr_tail": _common.scrub(stderr).strip().splitlines()[-2:],
    }


COMPOSITION = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
import table1_joblib as t1
from ctograph import Scenario
from ctograph.simulation import simulate
from ctograph.world import World
for name in t1.CONTROLLERS:
    simulate(Scenario(n_steps=4), name, seed=0)
World.build(Scenario(), 0)
cpu = {}
world = 0.0
overhead = 0.0
for i, changes in enumerate(t1.cells()):
    s = Scenario(**changes)
    for seed in range(20):
        c0 = time.process_time()
        w = World.build(s, seed)
        world += time.process_time() - c0
        for name in t1.CONTROLLERS:
            c0 = time.process_time()
            r = simulate(s, name, seed=seed, world=w)
            c = time.process_time() - c0
            key = "|".join([name] + [f"{changes[k]:g}" for k in sorted(changes)])
            cpu[key] = cpu.get(key, 0.0) + c
print(json.dumps({"world_cpu_s": world, "run_cpu_s": cpu}))
"""


def composition(env) -> dict:
    """CPU seconds of the 1,040 runs in one process, by controller and cell, and of the worlds."""
    p = subprocess.run([sys.executable, "-c", COMPOSITION, str(_common.BENCH)], env=env,
                       capture_output=True, text=True, cwd=_common.ROOT, check=True)  # fmt: skip
    d = json.loads(p.stdout.strip().splitlines()[-1])
    by_ctrl: dict[str, float] = {}
    for key, v in d["run_cpu_s"].items():
        name = key.split("|")[0]
        by_ctrl[name] = by_ctrl.get(name, 0.0) + v
    d["by_controller_cpu_s"] = by_ctrl
    d["total_cpu_s"] = sum(by_ctrl.values()) + d["world_cpu_s"]
    return d


#: CPU/wall of a run that had both cores to itself (its workers ran in parallel).
FREE = 1.5


def _median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else float("nan")


def summarise(d: dict) -> None:
    """Medians over all runs of a variant, and over those that had both cores free."""
    runs = d["runs"]
    free = [r for r in runs if r["cpu_seconds_total"] / r["wall_seconds"] >= FREE]
    d["wall_seconds_median"] = _median([r["wall_seconds"] for r in runs])
    d["wall_seconds_min"] = min(r["wall_seconds"] for r in runs)
    d["wall_seconds_median_free"] = _median([r["wall_seconds"] for r in free])
    d["n_runs_free"] = len(free)
    d["cpu_seconds_median"] = _median([r["cpu_seconds_total"] for r in runs])
    d["peak_rss_mb_total_max"] = max(r["peak_rss_mb_total"] for r in runs)
    d["peak_pss_mb_total_max"] = max(r["peak_pss_mb_total"] for r in runs)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3, help="0: only the composition")
    p.add_argument("--fresh", action="store_true", help="forget the earlier measurements")
    p.add_argument(
        "--variants",
        default="",
        help="comma-separated subset (the others are kept from the last results)",
    )
    p.add_argument(
        "--no-composition",
        action="store_true",
        help="skip the single-process CPU breakdown by controller and cell",
    )
    args = p.parse_args(argv)
    started, load_before = time.time(), _common.load()
    env = _common.subprocess_env()
    tmp = tempfile.mkdtemp(prefix="ctograph-table1-")
    try:
        all_variants = variants(tmp)
        chosen = [v for v in args.variants.split(",") if v] or list(all_variants)
        results = {v: {"command": _common.display(a.replace(tmp, "$TMP") for a in all_variants[v]),
                       "runs": []}
                   for v in chosen if v in all_variants and args.repeats > 0}  # fmt: skip
        stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(started))
        for d in results.values():
            d["measured"] = f"`{_common.command()}`, {stamp}"
        for rep in range(args.repeats):
            for v in results:
                shutil.rmtree(tmp + "/store", ignore_errors=True)
                ensure_warm(env)
                la = _common.load()
                r = run_measured(all_variants[v], env)
                r["load_before"] = la
                r["load_after"] = _common.load()
                r["measured"] = time.strftime("%Y-%m-%d %H:%M:%S")
                results[v]["runs"].append(r)
                print(f"{v:12s} repeat {rep}: {r['wall_seconds']:6.2f} s wall, "
                      f"{r['cpu_seconds_total']:6.2f} s CPU, "
                      f"peak RSS {r['peak_rss_mb_total']:6.0f} MB total "
                      f"(PSS {r['peak_pss_mb_total']:5.0f} MB, largest process "
                      f"{r['peak_rss_mb_largest_process']:4.0f} MB), "
                      f"load {r['load_before']}", flush=True)  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    previous = {} if args.fresh else (_common.read("table1") or {})
    # earlier measurements are kept (the machine is shared: the history shows the spread)
    merged = dict(previous.get("variants", {}))
    for v, d in results.items():
        old = merged.get(v, {}).get("runs", [])
        merged[v] = {**d, "runs": old + d["runs"]}
    results = merged
    for d in results.values():
        summarise(d)
    comp = previous.get("composition")
    if not args.no_composition:
        comp = composition(env)
        comp["measured"] = f"`{_common.command()}`, {time.strftime('%Y-%m-%d %H:%M:%S')}"
        parts = ", ".join(f"{k} {v:.2f} s" for k, v in comp["by_controller_cpu_s"].items())
        print(f"composition (one process, CPU): {comp['total_cpu_s']:.2f} s = {parts}, "
              f"worlds {comp['world_cpu_s']:.2f} s", flush=True)  # fmt: skip
    data = {
        "n_runs": 1040,
        "composition": comp,
        "paper_seconds": _common.PAPER_TABLE1_SECONDS,
        "mesa_seconds": _common.MESA_TABLE1_SECONDS,
        "variants": results,
    }
    _common.write("table1", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
