"""Side by side with a pinned baseline: one benchmark, ours and the baseline's, alternately.

A refactor that claims "within 5 %" runs this::

    python benchmarks/against.py ce39367 steps              # bench_steps.py, 3 pairs
    python benchmarks/against.py ce39367 plan --pairs 5
    python benchmarks/against.py ../old-checkout table1 --quick
    python benchmarks/against.py ce39367 memory -- --steps 40

The baseline (a git revision of this repository, exported with ``git
archive``, or a directory holding another checkout, copied and never written
to) runs *its own copy* of the benchmark script against *its own* package, so
an older kernel API is measured by the script written for it. Ours is this
working tree, copied the same way. Both copies live in one temporary
directory, each with a numba cache of its own.

Then, after one untimed warm-up run per side (``--warmup``; it fills the
numba caches and the bytecode, so no measured run compiles), the two run
alternately in the same session, ``A B A B ...`` (``--order abba`` for
``A B B A ...``, which also cancels a linear drift of the load), ``--pairs``
times, each run in a fresh process and writing its JSON to a directory of its
own. From each JSON the headline figures are read (per-run times and
per-step rates of ``bench_steps.py``; latency median and p99 of
``bench_plan.py``; wall, CPU and peak memory of ``bench_table1.py``; peak
memory of ``bench_memory.py``), and for each figure it reports the medians of
both sides and the ratio ours / baseline of each adjacent pair, as the median
over the pairs with its range. A figure is *within* the tolerance
(``--tolerance``, 5 %) when the median paired ratio is, or when the
difference is below the figure's resolution (0.5 MB for memory).

Honesty: both sides get the same arguments (``--base-args`` only if the old
script's options differ), the same number of runs, interleaved, under the
same load; the load average before every run is recorded and summarised per
side. Figures go to ``benchmarks/results/against-<benchmark>.json``.
``--quick`` uses each benchmark's small options (a smoke test, not a verdict).
"""

from __future__ import annotations

import argparse
import json
import resource
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common

#: What to run and which figures to compare: the script, its result file, quick options.
BENCHES = {
    "steps": {
        "script": "bench_steps.py",
        "result": "steps",
        "quick": ["--seeds", "2", "--repeats", "1", "--controllers", "hold,kmeans,hchp"],
    },
    "plan": {
        "script": "bench_plan.py",
        "result": "plan_latency",
        "quick": ["--seeds", "1", "--repeats", "2", "--controllers", "hold,kmeans,hch,hchp"],
    },
    "table1": {
        "script": "bench_table1.py",
        "result": "table1",
        "default": ["--repeats", "1", "--no-composition"],
        "quick": ["--repeats", "1", "--no-composition", "--variants", "table1"],
    },
    "memory": {
        "script": "bench_memory.py",
        "result": "memory",
        "quick": ["--quick"],
    },
}
ALIASES = {v["script"]: k for k, v in BENCHES.items()} | {
    v["script"][:-3]: k for k, v in BENCHES.items()
}


# --------------------------------------------------------------------------- figures
# Each returns {name: (value, better, resolution)}: better is "lower" or "higher", resolution
# the absolute difference below which two values are the same (None: none).


def _steps(d: dict) -> dict:
    out = {}
    for c in d["controllers"]:
        n = c["controller"]
        out[f"{n}: loop per run, ms"] = (c["loop_ms"]["median"], "lower", None)
        out[f"{n}: run per run (world + loop), ms"] = (c["run_ms"]["median"], "lower", None)
        out[f"{n}: run per run, CPU ms"] = (c["run_cpu_ms"]["median"], "lower", None)
        out[f"{n}: steps/s (loop)"] = (c["steps_per_second"], "higher", None)
    return out


def _plan(d: dict) -> dict:
    out = {}
    for c in d["controllers"]:
        if "error" in c:
            continue
        n = c["controller"]
        b, a = c["compiled_best_of_repeats_us"], c["compiled_us"]
        out[f"{n}: compiled, best of repeats, median us"] = (b["median"], "lower", None)
        out[f"{n}: compiled, best of repeats, p99 us"] = (b["p99"], "lower", None)
        out[f"{n}: compiled, all, median us"] = (a["median"], "lower", None)
        out[f"{n}: compiled, all, p99 us"] = (a["p99"], "lower", None)
        out[f"{n}: from Python, median us"] = (c["python_raw_us"]["median"], "lower", None)
    return out


def _median(xs):
    xs = sorted(xs)
    n = len(xs)
    return (xs[n // 2] + xs[(n - 1) // 2]) / 2 if n else float("nan")


def _table1(d: dict) -> dict:
    out = {}
    for name, v in d["variants"].items():
        runs = v["runs"]
        out[f"{name}: wall s"] = (_median([r["wall_seconds"] for r in runs]), "lower", None)
        out[f"{name}: CPU s, all processes"] = (
            _median([r["cpu_seconds_total"] for r in runs]), "lower", None)  # fmt: skip
        out[f"{name}: peak RSS, sum, MB"] = (
            max(r["peak_rss_mb_total"] for r in runs), "lower", 0.5)  # fmt: skip
        out[f"{name}: peak PSS, sum, MB"] = (
            max(r["peak_pss_mb_total"] for r in runs), "lower", 0.5)  # fmt: skip
    return out


def _memory(d: dict) -> dict:
    out = {}
    for field, rows in d["axes"].items():
        for r in rows:
            if "error" in r:
                continue
            key = f"{field}={r['value']} {r['controller']}"
            out[f"{key}: peak growth MB"] = (r["peak_growth_mb"], "lower", 0.5)
            out[f"{key}: process peak MB"] = (r["peak_rss_mb"], "lower", 0.5)
    return out


FIGURES = {"steps": _steps, "plan": _plan, "table1": _table1, "memory": _memory}


# ------------------------------------------------------------------------------ runs


def run_side(tree: Path, cache: Path, script: str, args: list[str], results: Path) -> dict:
    """One run of ``tree``'s own ``benchmarks/<script>`` in a fresh process; its figures file."""
    results.mkdir(parents=True, exist_ok=True)
    env = _common.child_env(tree, cache, CTOGRAPH_BENCH_RESULTS=results, MPLBACKEND="Agg")
    cmd = [sys.executable, str(tree / "benchmarks" / script), *args]
    load = _common.load()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True, timeout=7200)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    (results / "stdout.txt").write_text(p.stdout)
    (results / "stderr.txt").write_text(p.stderr)
    if p.returncode != 0:
        tail = _common.scrub(p.stderr.replace(str(tree), "<tree>"))[-3000:]
        raise RuntimeError(f"{script} failed ({p.returncode}):\n{tail}")
    return {
        "load_before": load,
        "load_after": _common.load(),
        "wall_s": round(wall, 3),
        "cpu_s": round((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), 3),
    }


def summarise(figs: dict[str, list[dict]], tolerance: float) -> dict:
    """Per figure: both sides' medians and the paired ratios ours / base."""
    names = [n for n in figs["base"][0] if all(n in f for f in figs["base"] + figs["ours"])]
    out = {}
    for n in names:
        base = [f[n][0] for f in figs["base"]]
        ours = [f[n][0] for f in figs["ours"]]
        _, better, resolution = figs["base"][0][n]
        ratios = [o / b if b else float("nan") for o, b in zip(ours, base, strict=True)]
        r = _median(ratios)
        mb, mo = _median(base), _median(ours)
        if resolution is not None and abs(mo - mb) <= resolution:
            verdict = "same"
        elif abs(r - 1.0) <= tolerance:
            verdict = "within"
        else:
            worse = r > 1.0 if better == "lower" else r < 1.0
            verdict = "worse" if worse else "better"
        out[n] = {
            "better": better,
            "base": base,
            "ours": ours,
            "base_median": mb,
            "ours_median": mo,
            "paired_ratios": ratios,
            "ratio_median": r,
            "ratio_min": min(ratios),
            "ratio_max": max(ratios),
            "verdict": verdict,
        }
    return out


def _fmt(x: float) -> str:
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:.3g}"


def report(summary: dict, tolerance: float) -> str:
    width = max([len(n) for n in summary] + [6])
    lines = [
        f"{'figure':{width}s}  {'baseline':>10s}  {'ours':>10s}  ours/baseline: paired median "
        "(range)  verdict",
    ]
    for n, s in summary.items():
        lines.append(
            f"{n:{width}s}  {_fmt(s['base_median']):>10s}  {_fmt(s['ours_median']):>10s}  "
            f"{s['ratio_median']:6.3f} ({s['ratio_min']:.3f} to {s['ratio_max']:.3f})"
            f"{'':13s}{s['verdict']}"
        )
    counts = {v: sum(s["verdict"] == v for s in summary.values())
              for v in ("within", "same", "better", "worse")}  # fmt: skip
    lines.append(
        f"{len(summary)} figures: {counts['within']} within {tolerance:.0%}, {counts['same']} "
        f"the same to the resolution, {counts['better']} better, {counts['worse']} worse "
        "(verdict on the median paired ratio; the range shows the noise)"
    )
    return "\n".join(lines)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("baseline", help="git revision of this repository, or a checkout's directory")
    ap.add_argument("bench", help="one of: " + ", ".join(BENCHES) + " (or the script's name)")
    ap.add_argument("--pairs", type=int, default=3, help="measured runs per side (default 3)")
    ap.add_argument("--order", choices=("ab", "abba"), default="ab",
                    help="ab: A B A B ...; abba: A B B A A B ...")  # fmt: skip
    ap.add_argument("--warmup", type=int, default=1, help="untimed runs per side first")
    ap.add_argument("--quick", action="store_true", help="the benchmark's small options")
    ap.add_argument("--tolerance", type=float, default=0.05)
    ap.add_argument("--base-args", default=None,
                    help="the baseline script's options, if they differ (one string)")  # fmt: skip
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory")
    ap.epilog = "Options after -- go to both benchmark scripts (default: none, or --quick's)."
    argv = sys.argv[1:] if argv is None else list(argv)
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    a = ap.parse_args(argv[: argv.index("--")] if "--" in argv else argv)
    bench = ALIASES.get(a.bench, a.bench)
    if bench not in BENCHES:
        ap.error(f"unknown benchmark {a.bench!r}: one of {', '.join(BENCHES)}")
    spec = BENCHES[bench]
    if extra:
        ours_args = extra
    else:
        ours_args = list(spec["quick"] if a.quick else spec.get("default", []))
    base_args = shlex.split(a.base_args) if a.base_args is not None else ours_args
    started, load_before = time.time(), _common.load()
    tmp = Path(tempfile.mkdtemp(prefix="ctograph-against-"))
    sides = {"base": a.baseline, "ours": ""}
    trees, described = {}, {}
    for side, source in sides.items():
        trees[side] = _common.copy_source(source, tmp / side)
        _common.compile_bytecode(trees[side])
        described[side] = _common.describe_source(source, ("src", "benchmarks"))
    argv_of = {"base": base_args, "ours": ours_args}
    print(f"{spec['script']} {' '.join(ours_args)}: baseline {described['base']} against ours "
          f"{described['ours']}; {a.pairs} pairs, order {a.order}, load {load_before}",
          flush=True)  # fmt: skip
    runs: list[dict] = []
    figs: dict[str, list[dict]] = {"base": [], "ours": []}

    def one(side: str, label: str, measured: bool):
        # inside the tree: older scripts print their result's path relative to their root
        res = trees[side] / "benchmarks" / f"results-{label}"
        info = run_side(trees[side], tmp / f"cache-{side}", spec["script"], argv_of[side], res)
        info.update(side=side, run=label, measured=measured)
        runs.append(info)
        if measured:
            figs[side].append(
                FIGURES[bench](json.loads((res / f"{spec['result']}.json").read_text()))
            )
        print(f"  {side:4s} {label:9s} {info['wall_s']:8.1f} s wall, {info['cpu_s']:8.1f} s CPU, "
              f"load {info['load_before']}", flush=True)  # fmt: skip

    try:
        for w in range(a.warmup):
            for side in ("base", "ours"):
                one(side, f"warmup{w}", False)
        for i in range(a.pairs):
            order = ("base", "ours") if a.order == "ab" or i % 2 == 0 else ("ours", "base")
            for side in order:
                one(side, f"pair{i}", True)
    finally:
        if not a.keep:
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)
    summary = summarise(figs, a.tolerance)
    loads = {s: [r["load_before"][0] for r in runs if r["side"] == s and r["measured"]]
             for s in ("base", "ours")}  # fmt: skip
    print(report(summary, a.tolerance))
    spans = {s: f"{_median(v):.2f} (range {min(v):.2f}-{max(v):.2f})" for s, v in loads.items()}
    print(f"1-minute load average before the measured runs: baseline median {spans['base']}, "
          f"ours {spans['ours']}, on {_common.machine()['cores']} cores", flush=True)  # fmt: skip
    data = {
        "bench": bench,
        "script": spec["script"],
        "baseline": described["base"],
        "ours": described["ours"],
        "args": ours_args,
        "base_args": base_args,
        "pairs": a.pairs,
        "order": a.order,
        "warmup": a.warmup,
        "tolerance": a.tolerance,
        "runs": runs,
        "load_1min_median": {s: _median(v) for s, v in loads.items()},
        "figures": summary,
    }
    _common.write(f"against-{bench}", data, started, load_before)
    return data


if __name__ == "__main__":
    main()
