"""A picture of one step of a run, like the paper's Figure 1."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.metric import covered_np
from ctograph.result import RunResult


def draw_snapshot(result: RunResult, step: int | None = None, ax=None):
    """Draw the road graph, targets, observers and sensor circles after ``step``.

    Parameters
    ----------
    result : RunResult
        A recorded run (``simulate(..., record=True)``).
    step : int, optional
        Step t in [0, T-1] (the picture shows positions after step t);
        default the last step.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    if result.observers is None:
        raise ValueError("the run was not recorded: simulate(..., record=True)")
    s = result.scenario
    T = result.counts.size
    step = T - 1 if step is None else int(step)
    if not 0 <= step < T:
        raise ValueError(f"step={step}: must be in [0, {T - 1}]")
    obs = result.observers[step + 1]
    tgt = result.targets[step + 1]
    seen = covered_np(obs, tgt, s.sensor_range)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 6.4 * s.height / s.width + 0.4), dpi=120)
    else:
        fig = ax.figure
    g = result.graph
    ax.add_collection(
        LineCollection(g.xy[g.edges], colors="0.6", linewidths=1.0, zorder=1, label="roads")
    )
    # on a real map the shape points of curved roads are vertices too: dot the junctions only
    dots = g.degree != 2 if g.attribution or g.crs else slice(None)
    ax.scatter(g.xy[dots, 0], g.xy[dots, 1], s=8, c="0.45", zorder=2)
    for x, y in obs:
        ax.add_patch(
            Circle((x, y), s.sensor_range, facecolor="tab:blue", alpha=0.12,
                   edgecolor="tab:blue", linewidth=0.8, zorder=3)
        )  # fmt: skip
    ax.scatter(obs[:, 0], obs[:, 1], marker="^", s=46, c="tab:blue", zorder=5,
               label=f"observers (N={s.n_observers})")  # fmt: skip
    ax.scatter(tgt[seen, 0], tgt[seen, 1], s=18, c="tab:green", zorder=6,
               label=f"observed targets ({int(seen.sum())})")  # fmt: skip
    ax.scatter(tgt[~seen, 0], tgt[~seen, 1], s=18, c="tab:red", marker="x", zorder=6,
               label=f"unobserved targets ({int((~seen).sum())})")  # fmt: skip
    running = float(np.mean(result.counts[: step + 1])) / s.n_targets
    ax.set_title(
        f"{result.algorithm}  step {step + 1}/{T}  running rho = {running:.3f}\n"
        f"SR={s.sensor_range:g}  RV={s.target_speed:g}  UR={s.update_rate:g}  seed={result.seed}",
        fontsize=10,
    )
    ax.set_xlim(0, s.width)
    ax.set_ylim(0, s.height)
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    if g.attribution:  # owed to the map's data (e.g. OpenStreetMap's ODbL)
        ax.text(0.01, 0.01, g.attribution, transform=ax.transAxes, fontsize=7, zorder=7,
                bbox={"facecolor": "white", "alpha": 0.7, "linewidth": 0})  # fmt: skip
    return fig


def save_snapshot(result: RunResult, path, step: int | None = None) -> Path:
    """Write the snapshot as a PNG (temporary name, then rename)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig = draw_snapshot(result, step)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", bbox_inches="tight")
    finally:
        plt.close(fig)
    return Path(path)
