"""How far should ``hchp`` look ahead? The horizon ablation of docs/ablation-horizon.md.

Measures rho (docs/model.md §5) on the paper's base configuration and along
its update-rate sweep (UR in 1, 0.5, 0.25, 0.1, 0.05), 20 seeds each, for

- ``hchp`` with horizon h in {1, 2, 5, 10, 20, 40} and h = the update period
  P = round(1/UR) (``horizon = -1``), paired against ``hch`` on the same seeds;
- the path cap ``max_paths`` in {1, 4, 16, 64, 256} at h in {10, 40} (base configuration);
- the two choices the paper leaves open, ``perturb`` (joint / single) and
  ``origin`` (positions / destinations), for ``hc``, ``hch`` and ``hchp``
  (base configuration), paired against each controller's default;
- a check of the chosen horizon on fresh seeds 20..39 (base configuration),
  since choosing the best of seven horizons on seeds 0..19 flatters it.

Every comparison is paired: the same seed gives every controller the same
graph, start and target trajectories (docs/model.md §7). The 95% confidence interval
of a mean paired difference is ``mean +- t(0.975, n-1) * sd / sqrt(n)``.

Run from the repository root::

    PYTHONPATH=src python benchmarks/ablation_horizon.py --write-doc

It writes ``docs/ablation-horizon.csv`` (one row per run), the plot
``docs/ablation-horizon.png`` and, with ``--write-doc``, the tables between
the markers of ``docs/ablation-horizon.md``; it prints the tables too.
``--from-csv`` redraws tables and plot from the CSV without simulating.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from scipy import stats

from ctograph import ControllerSpec, Scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
CSV = DOCS / "ablation-horizon.csv"
PNG = DOCS / "ablation-horizon.png"
DOC = DOCS / "ablation-horizon.md"
BEGIN = "<!-- BEGIN GENERATED TABLES (benchmarks/ablation_horizon.py) -->"
END = "<!-- END GENERATED TABLES -->"

SEEDS = tuple(range(20))
HOLDOUT = tuple(range(20, 40))
HOLDOUT_HORIZONS = (5, 10, 20, -1)
URS = (1.0, 0.5, 0.25, 0.1, 0.05)
BASE_UR = 0.25
HORIZONS = (1, 2, 5, 10, 20, 40, -1)
CAPS = (1, 4, 16, 64, 256)
CAP_HORIZONS = (10, 40)
OPTIONS = (
    ("joint", "positions"),
    ("single", "positions"),
    ("joint", "destinations"),
    ("single", "destinations"),
)


def label(params: dict) -> str:
    """Short, stable text for a parameter dict (the CSV's ``params`` column)."""
    return ";".join(f"{k}={params[k]}" for k in sorted(params)) or "-"


def jobs(option_horizon: int) -> list[tuple[str, float, str, dict]]:
    """Every (seed set, UR, algorithm, params) cell of the ablation."""
    cells = []
    for ur in URS:
        cells.append(("horizon", ur, "hch", {}))
        for h in HORIZONS:
            cells.append(("horizon", ur, "hchp", {"horizon": h}))
    cells.append(("horizon", BASE_UR, "kmeans", {}))
    cells.append(("horizon", BASE_UR, "kmeans-mason", {}))
    cells.append(("horizon", BASE_UR, "hc", {}))
    for h in CAP_HORIZONS:
        for cap in CAPS:
            cells.append(("cap", BASE_UR, "hchp", {"horizon": h, "max_paths": cap}))
    for alg in ("hc", "hch", "hchp"):
        for perturb, origin in OPTIONS:
            params = {"perturb": perturb, "origin": origin}
            if alg == "hchp":
                params["horizon"] = option_horizon
            cells.append(("options", BASE_UR, alg, params))
    cells = [("main", ur, alg, params) for _, ur, alg, params in cells]
    cells.append(("holdout", BASE_UR, "hch", {}))
    for h in HOLDOUT_HORIZONS:
        cells.append(("holdout", BASE_UR, "hchp", {"horizon": h}))
    # the same cell may be asked for twice; run it once
    unique = {}
    for seed_set, ur, alg, params in cells:
        unique.setdefault((seed_set, ur, alg, label(params)), (seed_set, ur, alg, params))
    return list(unique.values())


def run_one(seed_set: str, ur: float, alg: str, params: dict, seed: int) -> dict:
    r = simulate(Scenario(update_rate=ur), ControllerSpec(alg, params), seed=seed)
    return {
        "seed_set": seed_set,
        "update_rate": ur,
        "algorithm": alg,
        "params": label(params),
        "seed": seed,
        "rho": r.rho,
        "n_plans": r.n_plans,
        "wall_seconds": r.wall_seconds,
    }


def simulate_all(option_horizon: int, n_jobs: int) -> list[dict]:
    # compile once in this process (and warm the cache the workers load from)
    run_one("main", BASE_UR, "hchp", {"horizon": 1}, 0)
    run_one("main", BASE_UR, "kmeans", {}, 0)
    tasks = [
        (seed_set, ur, alg, params, seed)
        for seed_set, ur, alg, params in jobs(option_horizon)
        for seed in (SEEDS if seed_set == "main" else HOLDOUT)
    ]
    rows = Parallel(n_jobs=n_jobs, batch_size=8)(delayed(run_one)(*t) for t in tasks)
    rows.sort(
        key=lambda r: (r["seed_set"], r["update_rate"], r["algorithm"], r["params"], r["seed"])
    )
    return rows


def write_csv(rows: list[dict], path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def read_csv(path: Path) -> list[dict]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["update_rate"] = float(r["update_rate"])
        r["seed"] = int(r["seed"])
        r["rho"] = float(r["rho"])
        r["n_plans"] = int(r["n_plans"])
        r["wall_seconds"] = float(r["wall_seconds"])
    return rows


class Results:
    """rho per (UR, algorithm, params) as arrays over the seeds."""

    def __init__(self, rows: list[dict]):
        self.rho: dict[tuple, np.ndarray] = {}
        by: dict[tuple, list] = {}
        for r in rows:
            key = (r["seed_set"], r["update_rate"], r["algorithm"], r["params"])
            by.setdefault(key, []).append(r)
        for key, rs in by.items():
            rs.sort(key=lambda r: r["seed"])
            self.rho[key] = np.array([r["rho"] for r in rs])

    def get(self, ur: float, alg: str, params: dict, seed_set: str = "main") -> np.ndarray:
        return self.rho[(seed_set, ur, alg, label(params))]


def paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """Mean of a - b and its 95% confidence half-width (paired t)."""
    d = a - b
    n = d.size
    half = stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n)
    return float(d.mean()), float(half), float(d.std(ddof=1))


def fmt_diff(a: np.ndarray, b: np.ndarray) -> str:
    m, half, _ = paired(a, b)
    mark = " *" if abs(m) > half else ""
    return f"{m:+.4f} ± {half:.4f}{mark}"


def h_name(h: int) -> str:
    return "P" if h == -1 else str(h)


def tables(res: Results, option_horizon: int, chosen: int) -> str:
    out = []
    out.append("### Horizon: rho of hchp, and paired difference hchp − hch\n")
    out.append(
        "Mean ± sd of rho over seeds 0..19; below it the paired difference to hch "
        "with its 95% confidence interval (* where the interval excludes 0). "
        "h = P is the update period round(1/UR) (horizon = -1).\n"
    )
    head = "| UR (P) | hch | " + " | ".join(f"h = {h_name(h)}" for h in HORIZONS) + " |"
    out.append(head)
    out.append("|" + "---|" * (len(HORIZONS) + 2))
    for ur in URS:
        hch = res.get(ur, "hch", {})
        period = Scenario(update_rate=ur).period
        cells = [f"{hch.mean():.4f} ± {hch.std(ddof=1):.4f}"]
        for h in HORIZONS:
            x = res.get(ur, "hchp", {"horizon": h})
            cells.append(f"{x.mean():.4f} ± {x.std(ddof=1):.4f}<br>{fmt_diff(x, hch)}")
        out.append(f"| {ur:g} ({period}) | " + " | ".join(cells) + " |")
    out.append("")
    out.append(
        f"### Chosen horizon h = {h_name(chosen)} against the other horizons\n\n"
        "Paired difference rho(hchp, h) − rho(hchp, chosen h), 95% confidence interval.\n"
    )
    others = [h for h in HORIZONS if h != chosen]
    out.append("| UR (P) | " + " | ".join(f"h = {h_name(h)}" for h in others) + " |")
    out.append("|" + "---|" * (len(others) + 1))
    for ur in URS:
        ref = res.get(ur, "hchp", {"horizon": chosen})
        cells = [fmt_diff(res.get(ur, "hchp", {"horizon": h}), ref) for h in others]
        out.append(f"| {ur:g} ({Scenario(update_rate=ur).period}) | " + " | ".join(cells) + " |")
    out.append("")
    out.append(
        "### Check on fresh seeds 20..39 (base configuration)\n\n"
        "The horizon was chosen on seeds 0..19; these runs did not take part in the choice.\n"
    )
    out.append("| h | rho mean ± sd | − hch | − (h = chosen) |")
    out.append("|---|---|---|---|")
    hch_new = res.get(BASE_UR, "hch", {}, "holdout")
    ref_new = res.get(BASE_UR, "hchp", {"horizon": chosen}, "holdout")
    out.append(f"| hch | {hch_new.mean():.4f} ± {hch_new.std(ddof=1):.4f} | — | — |")
    for h in HOLDOUT_HORIZONS:
        x = res.get(BASE_UR, "hchp", {"horizon": h}, "holdout")
        vs = "—" if h == chosen else fmt_diff(x, ref_new)
        out.append(
            f"| {h_name(h)} | {x.mean():.4f} ± {x.std(ddof=1):.4f} | {fmt_diff(x, hch_new)} "
            f"| {vs} |"
        )
    out.append("")

    kmeans = res.get(BASE_UR, "kmeans", {})
    mason = res.get(BASE_UR, "kmeans-mason", {})
    hc = res.get(BASE_UR, "hc", {})
    hch = res.get(BASE_UR, "hch", {})
    hchp = res.get(BASE_UR, "hchp", {"horizon": chosen})
    out.append(
        f"### The four algorithms at the base configuration (hchp at h = {h_name(chosen)})\n"
    )
    out.append("| algorithm | rho mean ± sd |")
    out.append("|---|---|")
    for name, x in (("kmeans", kmeans), ("kmeans-mason", mason), ("hc", hc), ("hch", hch),
                    ("hchp", hchp)):  # fmt: skip
        out.append(f"| {name} | {x.mean():.4f} ± {x.std(ddof=1):.4f} |")
    out.append("")
    out.append("| paired difference | mean ± 95% CI |")
    out.append("|---|---|")
    for a, b, x, y in (("hch", "hc", hch, hc), ("hchp", "hch", hchp, hch),
                       ("hchp", "kmeans", hchp, kmeans), ("hc", "kmeans", hc, kmeans),
                       ("kmeans", "kmeans-mason", kmeans, mason)):  # fmt: skip
        out.append(f"| {a} − {b} | {fmt_diff(x, y)} |")
    out.append("")

    out.append("### Path cap at the base configuration: rho of hchp by max_paths\n")
    out.append(
        "Paired difference to max_paths = 64 (the default) with its 95% confidence interval.\n"
    )
    out.append("| h | max_paths | rho mean ± sd | − (max_paths = 64) |")
    out.append("|---|---|---|---|")
    for h in CAP_HORIZONS:
        ref = res.get(BASE_UR, "hchp", {"horizon": h, "max_paths": 64})
        for cap in CAPS:
            p = {"horizon": h, "max_paths": cap}
            x = res.get(BASE_UR, "hchp", p)
            diff = "—" if cap == 64 else fmt_diff(x, ref)
            out.append(f"| {h} | {cap} | {x.mean():.4f} ± {x.std(ddof=1):.4f} | {diff} |")
    out.append("")

    out.append("### Perturbation choices at the base configuration\n")
    out.append(
        "rho mean ± sd; paired difference to the model's default (joint, positions; "
        f"docs/model.md §6.5) with its 95% confidence interval. hchp at h = "
        f"{h_name(option_horizon)}.\n"
    )
    out.append("| algorithm | perturb | origin | rho mean ± sd | − default |")
    out.append("|---|---|---|---|---|")
    for alg in ("hc", "hch", "hchp"):
        extra = {"horizon": option_horizon} if alg == "hchp" else {}
        ref = res.get(BASE_UR, alg, {"perturb": "joint", "origin": "positions", **extra})
        for perturb, origin in OPTIONS:
            x = res.get(BASE_UR, alg, {"perturb": perturb, "origin": origin, **extra})
            is_default = (perturb, origin) == ("joint", "positions")
            diff = "—" if is_default else fmt_diff(x, ref)
            out.append(
                f"| {alg} | {perturb} | {origin} | {x.mean():.4f} ± {x.std(ddof=1):.4f} | {diff} |"
            )
    out.append("")
    out.append("Ranking at the base configuration under each choice (mean rho):\n")
    out.append("| perturb | origin | ranking |")
    out.append("|---|---|---|")
    for perturb, origin in OPTIONS:
        means = {"kmeans": kmeans.mean()}
        for alg in ("hc", "hch", "hchp"):
            extra = {"horizon": option_horizon} if alg == "hchp" else {}
            p = {"perturb": perturb, "origin": origin, **extra}
            means[alg] = res.get(BASE_UR, alg, p).mean()
        order = sorted(means, key=means.get)
        out.append(
            f"| {perturb} | {origin} | " + " < ".join(f"{a} ({means[a]:.3f})" for a in order) + " |"
        )
    out.append("")
    return "\n".join(out)


def plot(res: Results, path: Path, chosen: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fixed = [h for h in HORIZONS if h != -1]
    xs = np.arange(len(fixed))
    x_period = len(fixed) + 0.5  # h = P sits apart: it is not a point of the h axis
    ticks = list(xs) + [x_period]
    names = [str(h) for h in fixed] + ["P"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, ur in enumerate(URS):
        colour = f"C{i}"
        shift = 0.05 * (i - 2)
        hch = res.get(ur, "hch", {})
        diffs = [paired(res.get(ur, "hchp", {"horizon": h}), hch) for h in HORIZONS]
        means = np.array([d[0] for d in diffs])
        halves = np.array([d[1] for d in diffs])
        period = Scenario(update_rate=ur).period
        axes[0].errorbar(
            xs + shift, means[:-1], yerr=halves[:-1], marker="o", capsize=3, color=colour,
            label=f"UR = {ur:g} (P = {period})",
        )  # fmt: skip
        axes[0].errorbar(
            x_period + shift, means[-1], yerr=halves[-1], marker="s", capsize=3, color=colour
        )
        rho = [res.get(ur, "hchp", {"horizon": h}).mean() for h in HORIZONS]
        axes[1].plot(xs, rho[:-1], marker="o", color=colour, label=f"UR = {ur:g}")
        axes[1].plot([x_period], rho[-1:], marker="s", color=colour)
        axes[1].axhline(hch.mean(), ls=":", lw=1, color=colour)
    for ax in axes:
        ax.axvline(len(fixed) - 0.25, color="0.7", lw=0.8)
        ax.axvline(fixed.index(chosen), color="0.5", ls="--", lw=0.8)
        ax.set_xticks(ticks, names)
        ax.set_xlabel("horizon h, steps (P: the update period; dashed: the default)")
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[0].set_ylabel("rho(hchp) − rho(hch), paired, 95% CI")
    axes[0].set_title("hchp against hch on the same seeds (20 per point)")
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel("mean rho (dotted: hch)")
    axes[1].set_title("rho of hchp by horizon")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def write_doc(text: str, path: Path) -> None:
    doc = path.read_text()
    a = doc.index(BEGIN) + len(BEGIN)
    b = doc.index(END)
    path.write_text(doc[:a] + "\n\n" + text + "\n" + doc[b:])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--from-csv", action="store_true", help="reuse docs/ablation-horizon.csv")
    ap.add_argument("--write-doc", action="store_true", help="update docs/ablation-horizon.md")
    ap.add_argument(
        "--option-horizon", type=int, default=None,
        help="hchp horizon for the perturbation-choice runs (default: hchp's default)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    from ctograph.controllers.hill_climb import DEFAULT_HORIZON

    args.chosen = DEFAULT_HORIZON
    if args.option_horizon is None:
        args.option_horizon = DEFAULT_HORIZON
    DOCS.mkdir(exist_ok=True)
    if args.from_csv:
        rows = read_csv(CSV)
    else:
        start = time.perf_counter()
        rows = simulate_all(args.option_horizon, args.jobs)
        print(f"{len(rows)} runs in {time.perf_counter() - start:.0f} s")
        write_csv(rows, CSV)
    res = Results(rows)
    text = tables(res, args.option_horizon, args.chosen)
    print(text)
    plot(res, PNG, args.chosen)
    if args.write_doc:
        write_doc(text, DOC)


if __name__ == "__main__":
    main()
