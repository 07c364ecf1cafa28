"""Draw the performance figures of docs/performance.md from benchmarks/results/*.json.

- ``docs/performance-scaling.png``: cost per step and per planning call
  against N, M and the number of vertices, log-log, with fitted power laws;
- ``docs/performance-horizon.png``: ``hchp`` planning latency against h;
- ``docs/performance-latency.png``: distribution of the planning latency per
  controller at the base configuration;
- ``docs/performance-memory.png``: peak memory of a run against M and V.

Usage::

    python benchmarks/plots.py
"""

from __future__ import annotations

import os

import _common

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLOURS = {
    "hold": "0.3",
    "kmeans": "tab:blue",
    "hc": "tab:orange",
    "hch": "tab:green",
    "hchp": "tab:red",
    "kmeans-mason": "tab:cyan",
    "random": "tab:gray",
    "greedy-predictive": "tab:purple",
}
LABELS = {"N": "observers N", "M": "targets M", "V": "graph vertices V"}


def _fit_label(fit) -> str:
    b = fit.get("exponent", float("nan"))
    return "" if not np.isfinite(b) else f" (~x^{b:.2f})"


def _fit_line(ax, xs, fit, colour):
    if not np.isfinite(fit.get("exponent", np.nan)):
        return
    x = np.array([xs[-fit["points"]], xs[-1]], dtype=float)
    ax.plot(x, fit["coefficient"] * x ** fit["exponent"], ls=":", color=colour, lw=1)


def scaling(data: dict) -> str | None:
    axes = [k for k in ("N", "M", "V") if k in data["axes"]]
    if not axes:
        return None
    fig, grid = plt.subplots(2, len(axes), figsize=(5.2 * len(axes), 8.5), squeeze=False)
    for col, key in enumerate(axes):
        a = data["axes"][key]
        xs = [p["value"] for p in a["points"]]
        names = list(a["points"][0]["controllers"])
        top, bottom = grid[0, col], grid[1, col]
        for n in names:
            c = COLOURS.get(n, None)
            ys = [p["controllers"][n]["cpu_per_step_us"] for p in a["points"]]
            fit = a["fits"][n]["per_step"]
            top.plot(xs, ys, "o-", color=c, label=n + _fit_label(fit), ms=4)
            _fit_line(top, xs, fit, c)
            if n == "hold":
                continue
            ys = [p["controllers"][n].get("net_plan_us", np.nan) for p in a["points"]]
            ys = [y if y > 0 else np.nan for y in ys]  # below the noise of the subtraction
            fit = a["fits"][n]["net_plan"]
            bottom.plot(xs, ys, "o-", color=c, label=n + _fit_label(fit), ms=4)
            _fit_line(bottom, xs, fit, c)
        if key == "V":
            ys = [p["world_build_s"] * 1e6 / 1500 for p in a["points"]]
            fit = a["fits"]["world_build"]
            top.plot(xs, ys, "s--", color="tab:brown", ms=4,
                     label="world build / 1500" + _fit_label(fit))  # fmt: skip
        for ax in (top, bottom):
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.25)
            ax.legend(fontsize=7)
            ax.set_xlabel(LABELS[key])
        top.set_ylabel("CPU time per step, us")
        bottom.set_ylabel("CPU time per planning call (net of the simulation), us")
        top.set_title(f"cost against {LABELS[key]} (others at the base)", fontsize=10)
    fig.suptitle("ctograph scaling (fitted power law over the upper 4 points, dotted)")
    fig.tight_layout()
    path = _common.DOCS / "performance-scaling.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def horizon(data: dict) -> str | None:
    a = data["axes"].get("h")
    if not a:
        return None
    xs = [p["value"] for p in a["points"]]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for stat, style in (("median", "o-"), ("p99", "s--"), ("max", "^:")):
        ys = [p["plan_best_of_repeats_us"][stat] for p in a["points"]]
        ax.plot(xs, ys, style, color="tab:red", label=f"hchp {stat}", ms=4,
                alpha=1.0 if stat == "median" else 0.6)  # fmt: skip
    ax.axhline(200, color="0.5", lw=0.8, ls="--")
    ax.text(xs[0], 210, "p99 target 200 us", fontsize=7, color="0.4")
    fit = a["fits"]["hchp"]["plan_median"]
    _fit_line(ax, xs, fit, "k")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("horizon h, steps")
    ax.set_ylabel("planning call, us (best of repeats per call)")
    ax.set_title(f"hchp latency against h, base configuration{_fit_label(fit)}", fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = _common.DOCS / "performance-horizon.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def latency(data: dict) -> str | None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for ax, key, title in (
        (axes[0], "compiled_best_of_repeats", "inside compiled code (best of repeats)"),
        (axes[1], "python_raw", "from Python, dispatch included (all repeats)"),
    ):
        for c in data["controllers"]:
            if "error" in c:
                continue
            q = np.array(c["quantiles_us"][key])
            pct = np.concatenate([np.arange(0, 99), [99, 99.5, 99.9, 100]])
            slower = np.maximum(1.0 - pct / 100.0, 1.0 / c["n_calls"] / 2)
            ax.step(q, slower, where="post", color=COLOURS.get(c["controller"]),
                    label=c["controller"])  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("planning call, us")
        ax.set_title(title, fontsize=10)
        ax.axvline(20, color="0.6", lw=0.8, ls="--")
        ax.axvline(100, color="0.6", lw=0.8, ls=":")
        ax.grid(True, which="both", alpha=0.25)
    axes[0].set_ylabel("fraction of calls slower than x")
    axes[1].legend(fontsize=7, loc="upper right")
    fig.suptitle("planning-cycle latency per call, base configuration "
                 "(dashed 20 us, dotted 100 us)")  # fmt: skip
    fig.tight_layout()
    path = _common.DOCS / "performance-latency.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def memory(data: dict) -> str | None:
    axes = [k for k in ("n_targets", "n_observers", "n_vertices") if k in data["axes"]]
    if not axes:
        return None
    fig, grid = plt.subplots(1, len(axes), figsize=(4.6 * len(axes), 4), squeeze=False)
    for ax, key in zip(grid[0], axes, strict=True):
        rows = [r for r in data["axes"][key] if "error" not in r]
        for name in dict.fromkeys(r["controller"] for r in rows):
            rs = [r for r in rows if r["controller"] == name]
            ax.plot([r["value"] for r in rs], [max(r["peak_growth_mb"], 0.05) for r in rs], "o-",
                    color=COLOURS.get(name), label=f"{name}: peak growth", ms=4)  # fmt: skip
            ax.plot([r["value"] for r in rs], [max(r["workspace_mb"], 0.05) for r in rs], "x:",
                    color=COLOURS.get(name), label=f"{name}: planner workspace", ms=4)  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel("MB")
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=7)
    fig.suptitle("memory held by one run without trajectories (growth of peak RSS)")
    fig.tight_layout()
    path = _common.DOCS / "performance-memory.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def main() -> list[str]:
    made = []
    for name, fn in (("scaling", scaling), ("scaling", horizon), ("plan_latency", latency),
                     ("memory", memory)):  # fmt: skip
        d = _common.read(name)
        if d is None:
            continue
        p = fn(d)
        if p:
            made.append(p)
            print(f"wrote {os.path.relpath(p, _common.ROOT)}")
    return made


if __name__ == "__main__":
    main()
