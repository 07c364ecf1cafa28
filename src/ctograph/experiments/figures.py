"""Figures of a sweep report (matplotlib, Agg backend, PNG).

- ``figures/<parameter>.png``, one per section: rho against the swept
  parameter, one line per controller with sd error bars; ours solid, the
  published values (when the sweep compares) dashed in the same colour; when
  the store holds the bounds of its worlds, rho* as a grey line (mean over
  seeds) and the start-aware rho*-start as a dotted grey one.
- ``figures/paired.png``: the paired differences of the sweep's pairs with
  their 95 % intervals, one panel per section.
- ``figures/grid.png`` (``grid-1.png``, ``grid-2.png``, ... past
  :data:`MAX_PANELS` panels), for a grid sweep of two or more parameters:
  every cell, as small multiples: rho against one varied parameter, one panel
  per combination of the others' values.

They carry the credit that a shipped map's data requires (``--graph helsinki``:
"(c) OpenStreetMap contributors") when one of the sweep's worlds is on it.
Each figure is written whole or not at all (:func:`ctograph.atomic.atomic_path`).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.experiments.published import published_lookup
from ctograph.experiments.results import Results
from ctograph.experiments.summary import paired_rows
from ctograph.experiments.tables import map_credit, section_title, value_text

__all__ = ["MAX_PANELS", "plot_all", "plot_grid", "plot_paired", "plot_section"]

DPI = 120
#: Panels of one grid figure (more go to further pages).
MAX_PANELS = 36


def _save(fig, path) -> Path:
    """Save ``fig`` as PNG to ``path`` atomically and close it."""
    plt = _pyplot()
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=DPI, format="png")
    finally:
        plt.close(fig)
    return path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _positions(values) -> tuple[np.ndarray, list[str] | None]:
    """x positions of section values: the numbers, or 0..n-1 with labels if not numeric."""
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float), None
    return np.arange(len(values), dtype=float), [value_text(v) for v in values]


def _x_axis(ax, x: np.ndarray, values, labels) -> None:
    """Ticks at the swept values; a log axis when they span a factor 10 or more (UR)."""
    if labels is not None:
        ax.set_xticks(x, labels, rotation=20, ha="right")
        return
    if x.min() > 0 and x.max() / x.min() >= 10:
        ax.set_xscale("log")
        ax.minorticks_off()
    order = np.argsort(x, kind="stable")
    ax.set_xticks(x[order], [value_text(values[i]) for i in order])


def _credit(fig, sweep) -> None:
    """The map data's attribution in the figure's corner, if a world is on a shipped map."""
    credit = map_credit(sweep)
    if credit:
        fig.text(0.005, 0.005, credit, fontsize=6, color="0.35")


def plot_section(results: Results, section, path) -> Path:
    """rho against ``section.parameter``, one line per controller; saved to ``path``."""
    plt = _pyplot()
    sweep = results.sweep
    n, mean, sd = results.stats()
    lookup = published_lookup(sweep.compare)
    x, labels = _positions(section.values)
    order = np.argsort(x, kind="stable")
    cells = np.array(section.cells)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    fig.subplots_adjust(left=0.11, right=0.98, top=0.92, bottom=0.13 if labels is None else 0.2)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    log = labels is None and x.min() > 0 and x.max() / x.min() >= 10
    span = (x.max() - x.min()) if len(x) > 1 else 1.0

    def nudge(xs, k, sign):  # side by side, so that the error bars stay readable
        f = sign * (k - (len(sweep.controllers) - 1) / 2) * 0.006
        return xs * (1.0 + 2 * f) if log else xs + f * span

    for k, ctrl in enumerate(sweep.controllers):
        color = colors[k % len(colors)]
        ax.errorbar(
            nudge(x[order], k, 1), mean[cells[order], k], yerr=sd[cells[order], k], color=color,
            marker="o", ms=4, lw=1.6, capsize=3,
            label=f"{ctrl.label} (ours)" if lookup else ctrl.label,
        )  # fmt: skip
        if lookup:
            pub = [lookup(section.parameter, v, ctrl.algorithm) for v in section.values]
            if any(p is not None for p in pub):
                pm = np.array([p[0] if p else np.nan for p in pub])[order]
                ps = np.array([p[1] if p else np.nan for p in pub])[order]
                ax.errorbar(
                    nudge(x[order], k, -1), pm, yerr=ps, color=color, ls="--", marker="s", ms=3,
                    lw=1.0, capsize=2, alpha=0.75, label=f"{ctrl.label} (paper)",
                )  # fmt: skip
    if results.has_bounds:
        for start, ls, label in ((False, "-", "rho* (bound)"), (True, ":", "rho*-start")):
            bound = results.bound_stats(start=start)[1][cells[order]]
            ax.plot(x[order], bound, color="0.45", ls=ls, lw=1.8, marker="^" if not start
                    else None, ms=4, label=label, zorder=1)  # fmt: skip
    ax.set_xlabel(section_title(section.parameter))
    ax.set_ylabel("rho = ANOT / M")
    _x_axis(ax, x, section.values, labels)
    ax.set_title(f"{sweep.name}: rho vs {section.parameter} (mean ± sd, {len(sweep.seeds)} seeds)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if lookup else 1)
    _credit(fig, sweep)
    return _save(fig, path)


def plot_paired(results: Results, path) -> Path | None:
    """Paired differences of adjacent controllers per section; None if < 2 controllers."""
    sweep = results.sweep
    if len(sweep.controllers) < 2:
        return None
    plt = _pyplot()
    sections = results.sections()
    rows = paired_rows(results)
    fig, axes = plt.subplots(1, len(sections), figsize=(4.2 * len(sections), 3.8), squeeze=False)
    fig.subplots_adjust(
        left=0.6 / (4.2 * len(sections)) + 0.02, right=0.985, top=0.88, bottom=0.14, wspace=0.25
    )
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ctrls = sweep.controllers
    for ax, sec in zip(axes[0], sections, strict=True):
        x, labels = _positions(sec.values)
        order = np.argsort(x, kind="stable")
        for k, (lower, upper) in enumerate(sweep.pairs, start=1):
            pair = (ctrls[lower].label, ctrls[upper].label)
            pick = {r["value"]: r for r in rows if r["section"] == sec.parameter
                    and (r["lower"], r["upper"]) == pair}  # fmt: skip
            m = np.array([pick[v]["mean"] for v in sec.values])[order]
            lo = np.array([pick[v]["ci_low"] for v in sec.values])[order]
            hi = np.array([pick[v]["ci_high"] for v in sec.values])[order]
            err = np.vstack([m - lo, hi - m])
            err = np.where(np.isfinite(err), err, 0.0)
            color = colors[k % len(colors)]
            ax.errorbar(
                x[order], m, yerr=err, color=color, marker="o", ms=4, capsize=3,
                label=f"{pair[0]} → {pair[1]}",
            )  # fmt: skip
            paper = np.array([pick[v]["paper_diff"] for v in sec.values])[order]
            if np.isfinite(paper).any():
                ax.plot(x[order], paper, color=color, ls="--", marker="s", ms=3, alpha=0.7)
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_xlabel(section_title(sec.parameter))
        _x_axis(ax, x, sec.values, labels)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("paired Δrho (mean, 95 % CI)")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(
        f"{sweep.name}: paired differences on identical worlds"
        + (" (dashed: paper)" if sweep.compare else "")
    )
    _credit(fig, sweep)
    return _save(fig, path)


def _numeric(values) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def plot_grid(results: Results, folder) -> list[Path]:
    """Every cell of a grid sweep as small multiples; [] unless it varies two or more fields.

    The x axis is the numeric field with the most values; each panel fixes
    the other fields at one combination of their values. Lines: each
    controller's mean ± sd over seeds; rho* in grey when the bounds are stored.
    """
    sweep = results.sweep
    if sweep.mode != "grid" or len(sweep.vary) < 2:
        return []
    plt = _pyplot()
    names = [n for n, _ in sweep.vary]
    xi = max(range(len(names)), key=lambda j: (_numeric(sweep.vary[j][1]), len(sweep.vary[j][1])))
    xname, xvalues = sweep.vary[xi]
    others = [(n, v) for j, (n, v) in enumerate(sweep.vary) if j != xi]
    cell_of = {tuple(getattr(c.scenario, n) for n in names): c.index for c in sweep.cells}
    _, mean, sd = results.stats()
    bound = results.bound_stats()[1] if results.has_bounds else None
    x, labels = _positions(xvalues)
    order = np.argsort(x, kind="stable")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    combos = list(itertools.product(*(v for _, v in others)))
    pages = [combos[i : i + MAX_PANELS] for i in range(0, len(combos), MAX_PANELS)]
    out = []
    for p, page in enumerate(pages):
        ncols = min(len(page), 6)
        nrows = math.ceil(len(page) / ncols)
        fig, axes = plt.subplots(
            nrows, ncols, figsize=(3.2 * ncols, 2.6 * nrows + 0.8), squeeze=False,
            sharex=True, sharey=True,
        )  # fmt: skip
        for ax, combo in zip(axes.flat, page, strict=False):
            cells = []
            for v in xvalues:
                full = list(combo)
                full.insert(xi, v)
                cells.append(cell_of[tuple(full)])
            cells = np.array(cells)[order]
            for k, ctrl in enumerate(sweep.controllers):
                color = colors[k % len(colors)]
                ax.errorbar(x[order], mean[cells, k], yerr=sd[cells, k], color=color, marker="o",
                            ms=3, lw=1.2, capsize=2, label=ctrl.label)  # fmt: skip
            if bound is not None:
                ax.plot(x[order], bound[cells], color="0.45", lw=1.4, marker="^", ms=3,
                        label="rho* (bound)", zorder=1)  # fmt: skip
            title = ", ".join(
                f"{n}={value_text(v)}" for (n, _), v in zip(others, combo, strict=True)
            )
            ax.set_title(title, fontsize=8)
            ax.grid(alpha=0.3)
            _x_axis(ax, x, xvalues, labels)
            ax.tick_params(labelsize=7)
        for ax in list(axes.flat)[len(page) :]:
            ax.set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel(section_title(xname), fontsize=8)
        for row in axes:
            row[0].set_ylabel("rho", fontsize=8)
        axes[0][0].legend(fontsize=6)
        part = f" ({p + 1} of {len(pages)})" if len(pages) > 1 else ""
        fig.suptitle(
            f"{sweep.name}: rho vs {xname} in every cell (mean ± sd, {len(sweep.seeds)} seeds)"
            + part,
            fontsize=10,
        )
        _credit(fig, sweep)
        fig.tight_layout()
        name = "grid.png" if len(pages) == 1 else f"grid-{p + 1}.png"
        out.append(_save(fig, Path(folder) / name))
    return out


def plot_all(results: Results, folder) -> list[Path]:
    """Every figure of the report into ``folder``; returns the paths."""
    folder = Path(folder)
    out = [plot_section(results, sec, folder / f"{sec.parameter}.png") for sec in
           results.sections()]  # fmt: skip
    paired = plot_paired(results, folder / "paired.png")
    if paired is not None:
        out.append(paired)
    return out + plot_grid(results, folder)
