"""The map of a recorded run drawn once and moved from step to step (matplotlib).

:class:`MapScene` draws the roads and the field once, and holds the artists
that change with the step: sensor disks, observers, heading lines to their
destinations, and the targets coloured observed / unobserved. ``show(row)``
moves them to row ``row`` of the run's tracks (0 the start, t+1 after step t).
:class:`CoverageScene` is the coverage-over-time panel: the observed fraction
count_t / M of each step and the running rho, with a cursor at the step shown.
Used by the snapshot (one step) and by the animation (every K-th step).
"""

from __future__ import annotations

import numpy as np

from ctograph.metric import covered_np
from ctograph.result import RunResult

__all__ = ["CoverageScene", "MapScene", "observed_rows", "pyplot", "running_rho"]

OBSERVER_COLOUR = "tab:blue"
OBSERVED_COLOUR = "tab:green"
UNOBSERVED_COLOUR = "tab:red"
ROAD_COLOUR = "0.6"


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend unless one was chosen (no display needed)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def require_recorded(result: RunResult) -> None:
    if not result.recorded:
        raise ValueError("the run was not recorded: simulate(..., record=True)")


def observed_rows(result: RunResult, row: int) -> np.ndarray:
    """Boolean (M,): which targets are observed at row ``row`` of the tracks."""
    if result.observed is not None:
        return result.observed[row] > 0
    return covered_np(result.observers[row], result.targets[row], result.scenario.sensor_range)


def running_rho(counts: np.ndarray, n_targets: int) -> np.ndarray:
    """(T,) float: rho of the steps so far, mean(count_0..count_t) / M after step t."""
    return np.cumsum(counts, dtype=np.float64) / (np.arange(1, counts.size + 1) * n_targets)


class MapScene:
    """The field, its roads, and the agents of one step of a recorded run.

    Parameters
    ----------
    ax : matplotlib Axes
    result : RunResult
        A recorded run.
    animated : bool, default False
        Mark the moving artists animated (drawn by the caller, for blitting).
    """

    def __init__(self, ax, result: RunResult, animated: bool = False):
        from matplotlib.collections import EllipseCollection, LineCollection

        require_recorded(result)
        self.ax, self.result = ax, result
        s = result.scenario
        g = result.graph
        ax.add_collection(
            LineCollection(g.xy[g.edges], colors=ROAD_COLOUR, linewidths=1.0, zorder=1,
                           label="roads")
        )  # fmt: skip
        real_map = bool(g.attribution or g.crs)
        # on a real map the shape points of curved roads are vertices too: dot the junctions only
        dots = g.degree != 2 if real_map else slice(None)
        ax.scatter(g.xy[dots, 0], g.xy[dots, 1], s=8, c="0.45", zorder=2)
        ax.set_xlim(0, s.width)
        ax.set_ylim(0, s.height)
        ax.set_aspect("equal")
        unit = "m" if real_map else "field units"
        ax.set_xlabel(f"x ({unit})")
        ax.set_ylabel(f"y ({unit})")
        if g.attribution:  # owed to the map's data (e.g. OpenStreetMap's ODbL)
            ax.text(0.01, 0.01, g.attribution, transform=ax.transAxes, fontsize=7, zorder=7,
                    bbox={"facecolor": "white", "alpha": 0.7, "linewidth": 0})  # fmt: skip
        n = s.n_observers
        start = result.observers[0]
        diameter = np.full(n, 2.0 * s.sensor_range)
        self.disks = EllipseCollection(
            diameter, diameter, np.zeros(n), units="xy", offsets=start,
            offset_transform=ax.transData, facecolors=OBSERVER_COLOUR, alpha=0.12,
            edgecolors=OBSERVER_COLOUR, linewidths=0.8, zorder=3,
            label=f"sensor range (SR={s.sensor_range:g})",
        )  # fmt: skip
        ax.add_collection(self.disks)
        self.headings = LineCollection(
            np.zeros((n, 2, 2)), colors=OBSERVER_COLOUR, linewidths=0.8, linestyles="--",
            alpha=0.8, zorder=4, label="heading to destination",
        )  # fmt: skip
        ax.add_collection(self.headings)
        self.observers = ax.scatter(
            start[:, 0],
            start[:, 1],
            marker="^",
            s=46,
            c=OBSERVER_COLOUR,
            zorder=5,
            label=f"observers (N={n})",
        )
        empty = np.empty((0, 2))
        self.seen = ax.scatter(empty[:, 0], empty[:, 1], s=18, c=OBSERVED_COLOUR, zorder=6,
                               label="observed targets")  # fmt: skip
        self.unseen = ax.scatter(empty[:, 0], empty[:, 1], s=18, c=UNOBSERVED_COLOUR,
                                 marker="x", zorder=6, label="unobserved targets")  # fmt: skip
        self.moving = (self.disks, self.headings, self.observers, self.seen, self.unseen)
        for artist in self.moving:
            artist.set_animated(animated)

    def show(self, row: int) -> int:
        """Move the agents to row ``row`` of the tracks; returns the number observed."""
        r = self.result
        obs, tgt = r.observers[row], r.targets[row]
        self.disks.set_offsets(obs)
        self.observers.set_offsets(obs)
        if r.destinations is not None:
            self.headings.set_segments(np.stack([obs, r.destinations[row]], axis=1))
        seen = observed_rows(r, row)
        self.seen.set_offsets(tgt[seen])
        self.unseen.set_offsets(tgt[~seen])
        return int(seen.sum())

    def legend_handles(self):
        """The artists to name in a legend (roads first)."""
        from matplotlib.patches import Patch

        roads = self.ax.collections[0]
        disk = Patch(
            facecolor=OBSERVER_COLOUR,
            alpha=0.25,
            edgecolor=OBSERVER_COLOUR,
            label=self.disks.get_label(),
        )  # legends draw no EllipseCollection
        shown = [roads, disk, self.observers, self.seen, self.unseen]
        if self.result.destinations is not None:
            shown.insert(3, self.headings)
        return shown


class CoverageScene:
    """count_t / M of each step and the running rho, drawn up to a cursor at the step shown.

    Parameters
    ----------
    ax : matplotlib Axes
    counts : ndarray of shape (T,)
    n_targets : int
        M.
    animated : bool, default False
        Mark the moving artists animated (for blitting).
    """

    def __init__(self, ax, counts: np.ndarray, n_targets: int, animated: bool = False):
        self.ax = ax
        self.fraction = np.asarray(counts, dtype=np.float64) / n_targets
        self.rho = running_rho(np.asarray(counts), n_targets)
        T = self.fraction.size
        self.steps = np.arange(1, T + 1)
        (self.fraction_line,) = ax.plot([], [], color="0.55", linewidth=0.7,
                                        label="observed fraction count$_t$ / M")  # fmt: skip
        (self.rho_line,) = ax.plot([], [], color="tab:blue", linewidth=1.8,
                                   label="running rho")  # fmt: skip
        self.cursor = ax.axvline(0, color="tab:red", linewidth=0.8)
        ax.set_xlim(0, T)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("step t")
        ax.set_ylabel("fraction of the M targets observed")
        ax.grid(True, alpha=0.3)
        self.moving = (self.fraction_line, self.rho_line, self.cursor)
        for artist in self.moving:
            artist.set_animated(animated)

    def show(self, row: int) -> float | None:
        """Draw the curves through row ``row`` (``row`` steps done); the running rho there."""
        self.fraction_line.set_data(self.steps[:row], self.fraction[:row])
        self.rho_line.set_data(self.steps[:row], self.rho[:row])
        self.cursor.set_xdata([row, row])
        return float(self.rho[row - 1]) if row > 0 else None
