"""Does ``greedy-predictive`` beat the paper's controllers, and which of its parts matter?

The measurements of docs/planner.md. On each of the 15 columns of Table 1
(docs/model.md §8: the base configuration and its one-at-a-time sweeps of SR,
RV and UR), seeds 0..19, it runs

- the paper's controllers ``kmeans``, ``hc``, ``hch``, ``hchp`` (their defaults),
- ``greedy-predictive`` with its defaults (``full``) and with one part
  switched off or changed at a time (``VARIANTS``),

and computes each world's upper bound rho* (the start-aware bound of
:mod:`ctograph.bound`: observers able to teleport, but not before they could
have got there). The base configuration appears in all three sweeps; it is
simulated once and reported in each. Since the defaults were chosen on those
seeds, the comparison with the paper's controllers is run again on fresh
seeds 20..39.

Every comparison is paired: the same seed gives every controller the same
graph, start and target trajectories (docs/model.md §7). The 95% confidence interval
of a mean paired difference over n seeds is ``mean +- t(0.975, n-1) sd / sqrt(n)``.

It also measures the planning latency at the base configuration: the time of
each ``controller.plan(view)`` call (``time.perf_counter_ns``) at every update
step of runs stepped through :class:`ctograph.Simulation`, numba kernel, after a
warm-up run that compiles everything.

Twelve settings that were parameters are constants of
:mod:`ctograph._kernels.greedy` now; their variants (``RETIRED``) can no
longer be run, but their stored rows stay in the CSV (a full run keeps them)
and their tables are still made from it.

Run from the repository root::

    PYTHONPATH=src python benchmarks/planner_ablation.py --write-doc

It writes ``docs/planner-ablation.csv`` (one row per run or bound) and
``docs/planner-latency.json``, prints the tables and, with ``--write-doc``,
puts them between the markers of ``docs/planner.md``. ``--from-csv`` makes
the tables from the stored CSV and JSON without simulating;
``--holdout-only`` runs only the check on seeds 20..39 and merges it into the
CSV; ``--quick`` runs 4 seeds and no bounds (a smoke test, not for the doc).
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import time
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from scipy import stats

from ctograph import ControllerSpec, Scenario, Simulation, simulate

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
CSV = DOCS / "planner-ablation.csv"
LATENCY = DOCS / "planner-latency.json"
DOC = DOCS / "planner.md"
BEGIN = "<!-- BEGIN GENERATED TABLES (benchmarks/planner_ablation.py) -->"
END = "<!-- END GENERATED TABLES -->"

OURS = "greedy-predictive"
OTHERS = ("kmeans", "hc", "hch", "hchp")
SEEDS = tuple(range(20))
#: Fresh seeds for a check of the main comparison (the defaults were chosen on SEEDS).
HOLDOUT = tuple(range(20, 40))
BASE = {"sensor_range": 15.0, "target_speed": 0.5, "update_rate": 0.25}
SWEEPS = (
    ("SR", "sensor_range", (5.0, 10.0, 15.0, 20.0, 25.0)),
    ("RV", "target_speed", (0.9, 0.75, 0.5, 0.25, 0.1)),
    ("UR", "update_rate", (1.0, 0.5, 0.25, 0.1, 0.05)),
)
#: One part of the planner switched off (or changed) at a time; ``full`` is the default.
VARIANTS = {
    "full": {},
    # one part switched off
    "no-track": {"track": False},
    "no-pairs": {"pairs": False},
    "no-travel": {"travel": False},
    "no-local-search": {"local_sweeps": 0, "swap_sweeps": 0},
    "no-swaps": {"swap_sweeps": 0},
    "no-seek": {"idle": "keep"},
    "no-commit": {"commit": 0.0},
    "no-branches": {"max_paths": 1},
    "no-move-cap": {"max_moves": 0},
    "horizon=P": {"horizon_scale": 0.0},
    # one setting changed
    "idle=stay": {"idle": "stay"},
    "samples=10": {"n_samples": 10},
    "max_paths=64": {"max_paths": 64},
    "no-discount": {"discount": 1.0},
    "horizon_scale=1.6": {"horizon_scale": 1.6},
    "horizon_scale=2.4": {"horizon_scale": 2.4},
    "commit=3": {"commit": 3.0},
    "sweeps=4": {"local_sweeps": 4},
}
#: Variants of former parameters, now constants of ``ctograph._kernels.greedy`` (at the
#: default of ``full``): measured before they were removed, their rows are kept in the CSV.
RETIRED = (
    "tail_weight=0.5",
    "spacing=geometric",
    "anchor=likely",
    "max_partners=2",
    "n_top=3",
    "candidate_times=0",
    "reach=0.5",
    "keep_radius=0.25",
    "keep_radius=1.0",
    "aim=0.5",
    "lookahead=8",
    "no-stay",
    "no-static",
)
#: What each variant changes, for the table.
WHAT = {
    "full": "the defaults",
    "no-track": "no tracking moves (fixed points, stay, keep only)",
    "no-pairs": "no pair anchors or midpoints",
    "no-travel": "score a move as if the observer were there at once",
    "no-local-search": "greedy only: no local search, no swaps",
    "no-swaps": "no two-observer goal swaps",
    "no-seek": "an observer no move helps keeps its destination",
    "no-commit": "no bonus for keeping to the current destination",
    "no-branches": "prediction keeps only the most likely path (max_paths = 1)",
    "no-move-cap": "every move of every observer considered (max_moves = 0)",
    "horizon=P": "look ahead only until the next update",
    "idle=stay": "an observer no move helps stays (default seek)",
    "samples=10": "10 sample times instead of 6",
    "max_paths=64": "up to 64 predicted points per target and time",
    "no-discount": "every step of the horizon weighs the same (discount = 1)",
    "horizon_scale=1.6": "automatic horizon 1.6 SR / v (24 steps at SR = 15)",
    "horizon_scale=2.4": "automatic horizon 2.4 SR / v (36 steps at SR = 15)",
    "commit=3": "keeping bonus 3 target-steps",
    "sweeps=4": "4 local search sweeps",
    # retired
    "tail_weight=0.5": "steps after the next update weigh half (TAIL_WEIGHT 1.0)",
    "spacing=geometric": "sample blocks grow geometrically (SPACING uniform)",
    "anchor=likely": "tracked target = its most likely point (ANCHOR centroid)",
    "max_partners=2": "pair anchors only with a target's 2 nearest partners (MAX_PARTNERS all)",
    "n_top=3": "3 fixed points per target instead of 1 (N_TOP)",
    "candidate_times=0": "fixed points from all sample times, not the middle one (CANDIDATE_TIMES)",
    "reach=0.5": "only destinations within 0.5 (v H + SR) (REACH: any distance)",
    "keep_radius=0.25": "keeping bonus within 0.25 SR of the destination (KEEP_RADIUS 0.5)",
    "keep_radius=1.0": "keeping bonus within 1.0 SR of the destination (KEEP_RADIUS 0.5)",
    "aim=0.5": "tracking aims at the middle of each update window (AIM: its end)",
    "lookahead=8": "horizon at least P + 8 (LOOKAHEAD 0)",
    "no-stay": "an observer may not stay where it is (STAY_MOVE)",
    "no-static": "no fixed-point moves: tracking, stay, keep only (STATIC)",
}
LATENCY_SEEDS = (0, 1, 2, 3, 4)


# ------------------------------------------------------------------------------ columns
def columns():
    """The 15 columns of Table 1: (sweep, field, value, scenario key)."""
    out = []
    for sweep, field, values in SWEEPS:
        for value in values:
            cell = dict(BASE, **{field: value})
            out.append((sweep, field, value, _key(cell)))
    return out


def _key(cell) -> str:
    return "SR={sensor_range:g} RV={target_speed:g} UR={update_rate:g}".format(**cell)


def _cell(key: str) -> dict:
    parts = dict(item.split("=") for item in key.split())
    return {
        "sensor_range": float(parts["SR"]),
        "target_speed": float(parts["RV"]),
        "update_rate": float(parts["UR"]),
    }


def _world_key(key: str) -> str:
    """The key of the world whose targets and bound a scenario shares (UR plays no part)."""
    return _key(dict(_cell(key), update_rate=BASE["update_rate"]))


# ----------------------------------------------------------------------------- running
def run_one(key: str, controller: str, variant: str, seed: int, kind: str = "run") -> dict:
    """rho of one run (``kind`` "holdout" for the runs on fresh seeds)."""
    params = VARIANTS[variant] if controller == OURS else {}
    r = simulate(Scenario(**_cell(key)), ControllerSpec(controller, params), seed)
    return {"kind": kind, "key": key, "controller": controller, "variant": variant,
            "seed": seed, "rho": r.rho, "wall": r.wall_seconds}  # fmt: skip


def bound_one(key: str, seed: int) -> dict:
    """rho* (start-aware) of one world."""
    from ctograph.experiments.bounds import world_bound

    b = world_bound(Scenario(**_cell(key)), seed)
    return {"kind": "bound", "key": key, "controller": "bound", "variant": "",
            "seed": seed, "rho": b["rho_star_start"], "wall": b["wall_seconds"]}  # fmt: skip


def measure_latency(seeds=LATENCY_SEEDS) -> dict:
    """Per-call planning time of the default planner at the base configuration, microseconds."""
    from ctograph.controllers import make

    scenario = Scenario(**BASE)

    def timed_run(seed: int, times: list[int]) -> None:
        # the controller plans every update step through its public interface; the
        # simulation then takes that plan as the step's command (the same run: the
        # planner draws no random numbers)
        sim = Simulation(scenario, OURS, seed, backend="numba")
        ctrl = make(OURS)
        ctrl.reset(sim.state)
        while (t := sim.next_update) is not None:
            if t > sim.t:
                sim.step(t - sim.t)
            view = sim.state
            start = time.perf_counter_ns()
            out = ctrl.plan(view)
            times.append(time.perf_counter_ns() - start)
            sim.step(1, destinations=out)
        if not sim.done:
            sim.run()

    timed_run(99, [])  # warm-up: compiles everything
    times: list[int] = []
    gc.collect()
    for seed in seeds:
        timed_run(seed, times)
    t = np.array(times) / 1e3
    q = np.percentile(t, [50, 90, 99, 99.9])
    return {
        "calls": int(t.size),
        "p50_us": float(q[0]),
        "p90_us": float(q[1]),
        "p99_us": float(q[2]),
        "p999_us": float(q[3]),
        "max_us": float(t.max()),
        "mean_us": float(t.mean()),
        "seeds": list(seeds),
        "note": "controller.plan(view) via the Python loop, numba backend, after a warm-up run",
    }


def simulate_all(jobs: int, seeds, bounds: bool, variants, holdout=()) -> list[dict]:
    keys = sorted({c[3] for c in columns()})
    tasks = [(run_one, (k, name, "", s)) for k in keys for name in OTHERS for s in seeds]
    tasks += [(run_one, (k, OURS, v, s)) for k in keys for v in variants for s in seeds]
    for name, variant in [(OURS, "full")] + [(name, "") for name in OTHERS]:
        tasks += [(run_one, (k, name, variant, s, "holdout")) for k in keys for s in holdout]
    if bounds:
        worlds = sorted({_world_key(k) for k in keys})
        tasks += [(bound_one, (w, s)) for w in worlds for s in seeds]
    # the slow bounds first, so that the workers finish together
    tasks.sort(key=lambda t: t[0] is run_one)
    start = time.perf_counter()
    rows = Parallel(n_jobs=jobs, verbose=0)(delayed(f)(*a) for f, a in tasks)
    print(f"{len(rows)} runs and bounds in {time.perf_counter() - start:.0f} s")
    return sorted(rows, key=_order)


def _order(r):
    return (r["kind"], r["key"], r["controller"], r["variant"], r["seed"])


def write_csv(rows, path=CSV) -> None:
    fields = ["kind", "key", "controller", "variant", "seed", "rho", "wall"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in fields})


def read_csv(path=CSV) -> list[dict]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["seed"] = int(r["seed"])
        r["rho"] = float(r["rho"])
        r["wall"] = float(r["wall"])
    return rows


# ---------------------------------------------------------------------------- analysis
class Results:
    """rho by (scenario key, controller, variant), as an array over the seeds."""

    def __init__(self, rows, kinds=("run", "bound")):
        self.data: dict[tuple[str, str, str], dict[int, float]] = {}
        for r in rows:
            if r["kind"] not in kinds:
                continue
            key = r["key"] if r["kind"] != "bound" else _world_key(r["key"])
            self.data.setdefault((key, r["controller"], r["variant"]), {})[r["seed"]] = r["rho"]

    def get(self, key, controller, variant=""):
        if controller == "bound":
            key = _world_key(key)
        d = self.data.get((key, controller, variant))
        if not d:
            return None
        return np.array([d[s] for s in sorted(d)])

    def seeds(self, key, controller, variant=""):
        return sorted(self.data.get((key, controller, variant), {}))


def paired(a, b):
    """Mean of a - b, the half-width of its 95% t interval, and n."""
    d = np.asarray(a) - np.asarray(b)
    n = d.size
    half = stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n) if n > 1 else np.nan
    return float(d.mean()), float(half), n


def _fmt_ci(mean, half, digits=3):
    return f"{mean:+.{digits}f} ± {half:.{digits}f}"


def table_main(res: Results) -> str:
    lines = [
        "| column | greedy-predictive | best other | its rho | difference, 95% CI | wins |"
        " rho* | left to rho* | gap closed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for sweep, _field, value, key in columns():
        ours = res.get(key, OURS, "full")
        others = {name: res.get(key, name) for name in OTHERS}
        others = {k: v for k, v in others.items() if v is not None}
        if ours is None or not others:
            continue
        best = max(others, key=lambda k: others[k].mean())
        mean, half, _ = paired(ours, others[best])
        win = "yes" if mean - half > 0 else "**no**"
        bound = res.get(key, "bound")
        if bound is not None and bound.size == ours.size:
            left = bound.mean() - ours.mean()
            closed = (ours.mean() - others[best].mean()) / (bound.mean() - others[best].mean())
            b_txt, l_txt, c_txt = f"{bound.mean():.3f}", f"{left:.3f}", f"{100 * closed:.0f}%"
        else:
            b_txt = l_txt = c_txt = "n/a"
        lines.append(
            f"| {sweep} = {value:g} | {ours.mean():.3f} ({ours.std(ddof=1):.3f}) | {best} | "
            f"{others[best].mean():.3f} ({others[best].std(ddof=1):.3f}) | {_fmt_ci(mean, half)} |"
            f" {win} | {b_txt} | {l_txt} | {c_txt} |"
        )
    return "\n".join(lines)


def table_holdout(res: Results) -> str:
    lines = [
        "| column | greedy-predictive | best other | its rho | difference, 95% CI | wins |",
        "|---|---|---|---|---|---|",
    ]
    for sweep, _field, value, key in columns():
        ours = res.get(key, OURS, "full")
        others = {name: res.get(key, name) for name in OTHERS}
        others = {k: v for k, v in others.items() if v is not None}
        if ours is None or not others:
            continue
        best = max(others, key=lambda k: others[k].mean())
        mean, half, _ = paired(ours, others[best])
        win = "yes" if mean - half > 0 else "**no**"
        lines.append(
            f"| {sweep} = {value:g} | {ours.mean():.3f} ({ours.std(ddof=1):.3f}) | {best} | "
            f"{others[best].mean():.3f} ({others[best].std(ddof=1):.3f}) | {_fmt_ci(mean, half)} |"
            f" {win} |"
        )
    return "\n".join(lines)


def table_others(res: Results) -> str:
    names = [OURS, *OTHERS, "bound"]
    lines = ["| column | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for sweep, _field, value, key in columns():
        cells = []
        for name in names:
            x = res.get(key, name, "full" if name == OURS else "")
            cells.append("" if x is None else f"{x.mean():.3f} ({x.std(ddof=1):.3f})")
        lines.append(f"| {sweep} = {value:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_ablation(res: Results, variants) -> str:
    """Each variant minus ``full``: over the 13 distinct scenarios x seeds, and per column."""
    keys = sorted({c[3] for c in columns()})
    head = ["| variant | what changes | all 13 scenarios, 95% CI | worst column | best column |"
            " columns worse / better |",
            "|---|---|---|---|---|---|"]  # fmt: skip
    lines = list(head)
    for v in variants:
        if v == "full":
            continue
        diffs, per = [], []
        for sweep, _field, value, key in columns():
            a, b = res.get(key, OURS, v), res.get(key, OURS, "full")
            if a is None or b is None:
                continue
            per.append((f"{sweep} = {value:g}", *paired(a, b)))
        for key in keys:
            a, b = res.get(key, OURS, v), res.get(key, OURS, "full")
            if a is not None and b is not None:
                diffs.append(a - b)
        if not diffs:
            continue
        d = np.concatenate(diffs)
        mean, half, _ = paired(d, np.zeros_like(d))
        worst = min(per, key=lambda p: p[1])
        best = max(per, key=lambda p: p[1])
        worse = sum(1 for p in per if p[1] + p[2] < 0)
        better = sum(1 for p in per if p[1] - p[2] > 0)
        lines.append(
            f"| {v} | {WHAT.get(v, '')} | {_fmt_ci(mean, half)} | {worst[0]}: "
            f"{_fmt_ci(worst[1], worst[2])} | {best[0]}: {_fmt_ci(best[1], best[2])} |"
            f" {worse} / {better} |"
        )
    return "\n".join(lines)


def table_ablation_columns(res: Results, variants) -> str:
    """Mean difference to ``full`` per column (x 1000), * where the 95% CI excludes 0."""
    vs = [v for v in variants if v != "full"]
    lines = ["| column | " + " | ".join(vs) + " |", "|---" * (len(vs) + 1) + "|"]
    for sweep, _field, value, key in columns():
        cells = []
        for v in vs:
            a, b = res.get(key, OURS, v), res.get(key, OURS, "full")
            if a is None or b is None:
                cells.append("")
                continue
            mean, half, _ = paired(a, b)
            star = "*" if abs(mean) > half else ""
            cells.append(f"{1000 * mean:+.0f}{star}")
        lines.append(f"| {sweep} = {value:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_latency(lat: dict) -> str:
    return (
        "| calls | p50 | p90 | p99 | p99.9 | max | mean |\n|---|---|---|---|---|---|---|\n"
        f"| {lat['calls']} | {lat['p50_us']:.0f} µs | {lat['p90_us']:.0f} µs |"
        f" {lat['p99_us']:.0f} µs | {lat['p999_us']:.0f} µs | {lat['max_us']:.0f} µs |"
        f" {lat['mean_us']:.0f} µs |"
    )


def report(rows, lat, variants) -> str:
    res = Results(rows)
    wall = [r["wall"] for r in rows if r["kind"] == "run" and r["controller"] == OURS
            and r["variant"] == "full"]  # fmt: skip
    parts = [
        "### Against the paper's controllers (20 seeds per column, paired)\n",
        "Mean rho (sd) of `greedy-predictive` and of the best of kmeans, hc, hch, hchp in the"
        " column; the paired difference with its 95% CI; whether the CI lies above 0; the"
        " mean start-aware bound rho*; what is left to it; and the share of the best other's"
        " distance to rho* that `greedy-predictive` closes.\n",
        table_main(res),
        "\n### Every controller, mean (sd)\n",
        table_others(res),
        "\n### Check on fresh seeds 20..39\n",
        "The defaults were chosen on seeds 0..19; the main comparison again on seeds 20..39.\n",
        table_holdout(Results(rows, kinds=("holdout",))),
        "\n### Ablation: each variant minus `full` (rho)\n",
        "Pooled over the 13 distinct scenarios x 20 seeds (the base configuration once),"
        " then the worst and best column with their 95% CI, and how many of the 15 columns"
        " are significantly worse / better.\n",
        table_ablation(res, variants),
        "\n### Ablation per column: mean difference to `full`, x 1000 (* : 95% CI excludes 0)\n",
        table_ablation_columns(res, variants),
    ]
    retired = [v for v in RETIRED if any(k[1] == OURS and k[2] == v for k in res.data)]
    if retired:
        parts += [
            "\n### Fixed settings: the alternatives to the constants (rho)\n",
            "Variants of settings that were parameters and are constants of"
            " `ctograph._kernels.greedy` now (named in each row), measured before they became"
            " constants; each minus `full`, as above.\n",
            table_ablation(res, ["full", *retired]),
            "\n### Fixed settings per column: mean difference to `full`, x 1000"
            " (* : 95% CI excludes 0)\n",
            table_ablation_columns(res, ["full", *retired]),
        ]
    if lat:
        parts += [
            "\n### Planning latency, base configuration\n",
            table_latency(lat),
            f"\n{lat['note']}; seeds {lat['seeds']}.",
        ]
    if wall:
        parts.append(
            f"\nA whole run (T = 1500, compiled loop) of `full` takes {np.mean(wall):.2f} s on"
            f" average, {np.sum(wall):.0f} s for the {len(wall)} runs of the table."
        )
    return "\n".join(parts)


def write_doc(text: str, path=DOC) -> None:
    doc = path.read_text()
    if BEGIN not in doc or END not in doc:
        raise SystemExit(f"{path}: markers {BEGIN!r} / {END!r} not found")
    head, rest = doc.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(f"{head}{BEGIN}\n\n{text}\n\n{END}{tail}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2, help="joblib workers (default 2)")
    ap.add_argument("--from-csv", action="store_true", help="tables from the stored results")
    ap.add_argument("--write-doc", action="store_true", help="update docs/planner.md")
    ap.add_argument("--quick", action="store_true", help="4 seeds, no bounds, no files")
    ap.add_argument("--no-bounds", action="store_true", help="skip the bounds rho*")
    ap.add_argument(
        "--holdout-only",
        action="store_true",
        help="run only the check on seeds 20..39 and merge it into the stored CSV",
    )
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), help="variants to run")
    ap.add_argument("--csv", type=Path, default=CSV, help=f"results file (default {CSV})")
    args = ap.parse_args(argv)
    unknown = sorted(set(args.variants) - set(VARIANTS))
    if unknown:
        raise SystemExit(f"unknown variant {unknown[0]!r} (known: {', '.join(VARIANTS)})")
    variants = ["full", *[v for v in args.variants if v != "full"]]
    if args.from_csv:
        rows = read_csv(args.csv)
        lat = json.loads(LATENCY.read_text()) if LATENCY.exists() else None
    elif args.holdout_only:
        rows = [r for r in read_csv(args.csv) if r["kind"] != "holdout"]
        rows += simulate_all(args.jobs, (), bounds=False, variants=[], holdout=HOLDOUT)
        rows.sort(key=_order)
        write_csv(rows, args.csv)
        lat = json.loads(LATENCY.read_text()) if LATENCY.exists() else None
    else:
        seeds = SEEDS[:4] if args.quick else SEEDS
        bounds = not (args.quick or args.no_bounds)
        holdout = () if args.quick else HOLDOUT
        rows = simulate_all(args.jobs, seeds, bounds=bounds, variants=variants, holdout=holdout)
        lat = measure_latency(LATENCY_SEEDS[:1] if args.quick else LATENCY_SEEDS)
        if not args.quick:
            if args.csv.exists():  # the retired variants cannot be run again: keep their rows
                rows += [r for r in read_csv(args.csv) if r["variant"] in RETIRED]
                rows.sort(key=_order)
            write_csv(rows, args.csv)
            LATENCY.write_text(json.dumps(lat, indent=2) + "\n")
    text = report(rows, lat, variants)
    print(text)
    if args.write_doc:
        write_doc(text)


if __name__ == "__main__":
    main()
