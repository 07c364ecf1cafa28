"""The stored results of a sweep as arrays, and their statistics (docs/model.md §8).

:class:`Results` holds rho (and ANOT, wall time) indexed (cell, controller,
seed), NaN where a run is not stored, and the ceilings rho* of the worlds
when they are stored. Its statistics: the mean and standard deviation
(ddof = 1) over seeds; paired differences of two controllers on the seeds
both have, hence on identical worlds (docs/model.md §7), with the 95 %
Student-t interval; the share rho / rho*-start, taken per world.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ctograph.experiments.bound_store import has_bounds, read_bounds
from ctograph.experiments.store import matched_runs, read_manifest
from ctograph.experiments.sweep import Section, Sweep

__all__ = ["Results", "stats"]


@dataclass(frozen=True, eq=False)
class Results:
    """Stored results of a sweep as arrays indexed (cell, controller, seed).

    Attributes
    ----------
    sweep : Sweep
    rho, anot, wall_seconds : ndarray of shape (n_cells, n_controllers, n_seeds)
        NaN where a run is not stored (an interrupted sweep).
    versions : tuple of str
        ctograph versions that produced the rows.
    rho_star, rho_star_start : ndarray of shape (n_cells, n_seeds), or None
        The bounds of each world (:mod:`ctograph.experiments.bounds`); NaN where
        not stored, None when no bound is stored at all.
    bound_versions : tuple of str
        ctograph versions that produced the bounds.
    """

    sweep: Sweep
    rho: np.ndarray
    anot: np.ndarray
    wall_seconds: np.ndarray
    versions: tuple[str, ...]
    rho_star: np.ndarray | None = None
    rho_star_start: np.ndarray | None = None
    bound_versions: tuple[str, ...] = ()

    @classmethod
    def from_table(cls, sweep: Sweep, table, bounds=None, tasks=None) -> Results:
        """From a store's rows (a pyarrow Table or a pandas DataFrame).

        ``bounds``, optional: the bound rows of the sweep's worlds (columns
        ``cell_key``, ``seed``, ``rho_star``, ``rho_star_start``, ``version``),
        as from :func:`ctograph.experiments.bound_store.read_bounds`.
        ``tasks``, optional: the index in ``sweep.tasks`` of each row (as from
        :func:`ctograph.experiments.store.matched_runs`); by default rows are
        matched by their ``run_key``.
        """
        shape = (len(sweep.cells), len(sweep.controllers), len(sweep.seeds))
        arrays = {name: np.full(shape, np.nan) for name in ("rho", "anot", "wall_seconds")}
        seed_index = {s: i for i, s in enumerate(sweep.seeds)}
        cols = _columns(table, ("run_key", "rho", "anot", "wall_seconds", "version"))
        index = sweep.keys
        for i, key in enumerate(cols["run_key"]):
            task = index.get(key) if tasks is None else sweep.tasks[int(tasks[i])]
            if task is None:
                continue
            at = (task.cell, task.controller, seed_index[task.seed])
            for name, arr in arrays.items():
                arr[at] = cols[name][i]
        versions = tuple(sorted(set(cols["version"])))
        extra = _bound_arrays(sweep, bounds) if bounds is not None else {}
        return cls(sweep, versions=versions, **arrays, **extra)

    @classmethod
    def from_store(cls, root, sweep: Sweep | None = None) -> Results:
        """Read the rows and the stored bounds (if any) of a store directory.

        ``sweep``: the sweep they belong to; by default the one the store was
        written for (its ``sweep.json``).
        """
        manifest = read_manifest(root)
        sweep = manifest.sweep if sweep is None else sweep
        bounds = read_bounds(root, sweep) if has_bounds(root) else None
        table, tasks = matched_runs(root, sweep, manifest.run_keys)
        return cls.from_table(sweep, table, bounds=bounds, tasks=tasks)

    @property
    def has_bounds(self) -> bool:
        """Whether the bound of at least one world is stored."""
        return self.rho_star is not None and bool(np.isfinite(self.rho_star).any())

    @property
    def n_bounds(self) -> int:
        """Worlds (cell, seed) whose bound is stored."""
        return int(np.isfinite(self.rho_star).sum()) if self.rho_star is not None else 0

    @property
    def n_worlds(self) -> int:
        """Worlds (cell, seed) of the sweep."""
        return len(self.sweep.cells) * len(self.sweep.seeds)

    @property
    def n_stored(self) -> int:
        """Runs stored."""
        return int(np.isfinite(self.rho).sum())

    def stats(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, mean, sd) of rho per (cell, controller); sd with ddof = 1 (NaN if n < 2)."""
        return stats(self.rho)

    def bound_stats(self, start: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, mean, sd) of rho* (``start=True``: rho*-start) per cell; sd with ddof = 1."""
        x = self.rho_star_start if start else self.rho_star
        if x is None:
            x = np.full((len(self.sweep.cells), len(self.sweep.seeds)), np.nan)
        return stats(x)

    def share(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, mean, sd) over seeds of rho / rho*-start per (cell, controller), per world."""
        if self.rho_star_start is None:
            return stats(np.full(self.rho.shape, np.nan))
        ceiling = self.rho_star_start[:, None, :]
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(ceiling > 0, self.rho / ceiling, np.nan)
        return stats(ratio)

    def paired(self, lower: int, upper: int) -> dict[str, np.ndarray]:
        """rho(upper) - rho(lower) on common seeds, per cell: n, mean, sd, ci_low, ci_high.

        The interval is mean ± t(0.975, n - 1) sd / sqrt(n), Student's t
        quantile from ``scipy.special.stdtrit``.
        """
        from scipy.special import stdtrit

        d = self.rho[:, upper, :] - self.rho[:, lower, :]
        n, mean, sd = stats(d)
        half = np.full(n.shape, np.nan)
        ok = n >= 2
        half[ok] = stdtrit(n[ok] - 1, 0.975) * sd[ok] / np.sqrt(n[ok])
        return {"n": n, "mean": mean, "sd": sd, "ci_low": mean - half, "ci_high": mean + half}

    def sections(self) -> tuple[Section, ...]:
        """The sweep's sections, or one pseudo-section of all cells if it has none."""
        if self.sweep.sections:
            return self.sweep.sections
        cells = self.sweep.cells
        return (Section("cell", tuple(c.label for c in cells), tuple(c.index for c in cells)),)


def stats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, mean, sd) over the last axis of the finite values of ``x``; sd with ddof = 1."""
    ok = np.isfinite(x)
    n = ok.sum(axis=-1)
    filled = np.where(ok, x, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = filled.sum(axis=-1) / n
        dev = np.where(ok, x - mean[..., None], 0.0)
        sd = np.sqrt((dev**2).sum(axis=-1) / (n - 1))
    mean = np.where(n > 0, mean, np.nan)
    sd = np.where(n > 1, sd, np.nan)
    return n, mean, sd


def _bound_arrays(sweep: Sweep, bounds) -> dict[str, Any]:
    shape = (len(sweep.cells), len(sweep.seeds))
    out = {name: np.full(shape, np.nan) for name in ("rho_star", "rho_star_start")}
    cols = _columns(bounds, ("cell_key", "seed", "rho_star", "rho_star_start", "version"))
    cell_index = {c.key: c.index for c in sweep.cells}
    seed_index = {s: i for i, s in enumerate(sweep.seeds)}
    versions = set()
    for i, key in enumerate(cols["cell_key"]):
        c, s = cell_index.get(key), seed_index.get(int(cols["seed"][i]))
        if c is None or s is None or np.isfinite(out["rho_star"][c, s]):
            continue
        out["rho_star"][c, s] = cols["rho_star"][i]
        out["rho_star_start"][c, s] = cols["rho_star_start"][i]
        versions.add(cols["version"][i])
    if not np.isfinite(out["rho_star"]).any():
        return {}
    return {**out, "bound_versions": tuple(sorted(versions))}


def _columns(table, names) -> dict[str, list]:
    if hasattr(table, "column_names"):  # pyarrow
        return {n: table.column(n).to_pylist() for n in names}
    return {n: list(table[n]) for n in names}
