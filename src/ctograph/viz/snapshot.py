"""A picture of one step of a run, like the paper's Figure 1."""

from __future__ import annotations

from pathlib import Path

from ctograph.atomic import atomic_path
from ctograph.result import RunResult
from ctograph.viz.scene import MapScene, pyplot, require_recorded, running_rho

__all__ = ["draw_snapshot", "save_snapshot"]


def draw_snapshot(result: RunResult, step: int | None = None, ax=None):
    """Draw the road graph, targets, observers, sensor disks and headings after ``step``.

    The legend stands beside the field (right of it), so that it hides no agent.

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
    plt = pyplot()
    require_recorded(result)
    s = result.scenario
    T = result.counts.size
    step = T - 1 if step is None else int(step)
    if not 0 <= step < T:
        raise ValueError(f"step={step}: must be in [0, {T - 1}]")
    if ax is None:
        fig, ax = plt.subplots(figsize=(8.6, 6.0 * s.height / s.width + 0.6), dpi=120)
    else:
        fig = ax.figure
    scene = MapScene(ax, result)
    n_seen = scene.show(step + 1)
    scene.seen.set_label(f"observed targets ({n_seen})")
    scene.unseen.set_label(f"unobserved targets ({s.n_targets - n_seen})")
    running = float(running_rho(result.counts, s.n_targets)[step])
    ax.set_title(
        f"{result.algorithm}  step {step + 1}/{T}  running rho = {running:.3f}\n"
        f"SR={s.sensor_range:g}  RV={s.target_speed:g}  UR={s.update_rate:g}  seed={result.seed}",
        fontsize=10,
    )
    ax.legend(handles=scene.legend_handles(), loc="upper left", bbox_to_anchor=(1.02, 1.0),
              borderaxespad=0.0, fontsize=8, frameon=False)  # fmt: skip
    return fig


def save_snapshot(result: RunResult, path, step: int | None = None) -> Path:
    """Write the snapshot as a PNG (temporary name, then rename)."""
    plt = pyplot()
    fig = draw_snapshot(result, step)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", bbox_inches="tight")
    finally:
        plt.close(fig)
    return Path(path)
