"""Coverage over time: one run's per-step observed fraction and running rho, or a band over seeds.

:func:`save_coverage` plots one run (``ctograph run --plot``);
:func:`save_over_time` plots, for each controller of a sweep, the mean
observed fraction count_t / M over its seeds with a band from the 10th to the
90th percentile (``ctograph results DIR --over-time``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.result import RunResult
from ctograph.viz.scene import CoverageScene, pyplot

__all__ = ["BAND", "band_over_seeds", "save_coverage", "save_over_time"]

#: Percentiles of the band over seeds.
BAND = (10.0, 90.0)


def _save(fig, path) -> Path:
    plt = pyplot()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", bbox_inches="tight")
    finally:
        plt.close(fig)
    return Path(path)


def save_coverage(result: RunResult, path) -> Path:
    """Write a PNG of count_t / M per step and the running rho of one run (recorded or not)."""
    plt = pyplot()
    s = result.scenario
    fig, ax = plt.subplots(figsize=(7.5, 3.6), dpi=120)
    scene = CoverageScene(ax, result.counts, s.n_targets)
    scene.show(result.counts.size)
    scene.cursor.set_visible(False)
    ax.axhline(result.rho, color="tab:blue", linestyle=":", linewidth=1.0,
               label=f"rho = {result.rho:.3f}")  # fmt: skip
    ax.set_title(f"{result.algorithm}, seed {result.seed}: SR={s.sensor_range:g} "
                 f"RV={s.target_speed:g} UR={s.update_rate:g} N={s.n_observers} "
                 f"M={s.n_targets}", fontsize=10)  # fmt: skip
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8)
    return _save(fig, path)


def band_over_seeds(fractions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and the :data:`BAND` percentiles over seeds of (seeds, T) fractions; each (T,)."""
    f = np.asarray(fractions, dtype=np.float64)
    low, high = np.percentile(f, BAND, axis=0)
    return f.mean(axis=0), low, high


def save_over_time(curves: Mapping[str, np.ndarray], path, title: str = "") -> Path:
    """Write a PNG of the observed fraction over time, a line and a band per controller.

    Parameters
    ----------
    curves : mapping of str to ndarray of shape (seeds, T)
        Per controller (the legend's label), count_t / M of each seed's run.
    path : path of the PNG
    title : str, optional
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.0), dpi=120)
    lo, hi = BAND
    for label, fractions in curves.items():
        mean, low, high = band_over_seeds(fractions)
        steps = np.arange(1, mean.size + 1)
        (line,) = ax.plot(steps, mean, linewidth=1.2,
                          label=f"{label} (mean of {len(fractions)} seeds)")  # fmt: skip
        ax.fill_between(steps, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel("step t")
    ax.set_ylabel("fraction of the M targets observed")
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"observed fraction over time; bands: {lo:g}th to {hi:g}th percentile "
                 "over seeds", fontsize=10)  # fmt: skip
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8)
    return _save(fig, path)
