"""The stored ceilings rho* of a sweep's worlds: one Parquet row per (cell, seed).

Layout inside a sweep's store directory ``DIR``::

    DIR/bounds/part-<uuid>.parquet   one row per (cell_key, seed) of one chunk

Each row holds ``cell_key``, the world's scenario fields, ``seed``,
``rho_star``, ``rho_star_start``, ``wall_seconds`` and ``version``
(:func:`~ctograph.experiments.schema.bound_columns`). The rows are a
:class:`~ctograph.experiments.parts.PartStore` keyed by ``(cell_key, seed)``,
written under the store's lock, so a world is stored once and an interrupted
computation resumes where it stopped. Read them with :func:`read_bounds` or
directly::

    pd.read_parquet("results/table1/bounds")
"""

from __future__ import annotations

from pathlib import Path

from ctograph.experiments.lock import StoreLock
from ctograph.experiments.parts import StoreError, arrow_array
from ctograph.experiments.schema import BOUND_COLUMNS, bound_columns, world_columns
from ctograph.experiments.store import BOUNDS, bound_parts, read_manifest, read_sweep
from ctograph.experiments.sweep import Sweep

__all__ = ["BOUNDS", "BoundStore", "bound_parts", "has_bounds", "read_bounds"]


class BoundStore:
    """The bounds of the sweep stored in ``root``.

    Build it with :meth:`open`, which reads the sweep and writes nothing;
    :meth:`prepare` takes the store's lock, applies ``fresh`` and cleans up.

    Attributes
    ----------
    root : Path
    sweep : Sweep
    bounds : PartStore
        ``bounds.stored`` holds the ``(cell_key, seed)`` of the stored worlds.
    """

    def __init__(self, root, sweep: Sweep, fresh: bool = False):
        self.root = Path(root)
        self.sweep = sweep
        self.bounds = bound_parts(self.root)
        self.lock = StoreLock(self.root, "results")
        self._fresh = fresh

    @classmethod
    def open(cls, root, fresh: bool = False) -> BoundStore:
        """The bound store of the sweep in ``root``; ConfigError if ``root`` is not a store."""
        return cls(root, read_sweep(root), fresh)

    @property
    def n_worlds(self) -> int:
        return len(self.sweep.cells) * len(self.sweep.seeds)

    def prepare(self) -> None:
        """Take the lock (ConfigError if a sweep holds it), apply ``fresh``, delete leftovers."""
        self.lock.acquire()
        try:
            read_manifest(self.root)  # still a store, now that no one else can change it
            if self._fresh:
                self.bounds.remove_own()
            found = self.bounds.scan()
            if found.foreign:
                path, why = found.foreign[0]
                raise StoreError(
                    f"results={str(self.root)!r}: {path.name} in {BOUNDS}/ is not a part of "
                    f"this store ({why}); nothing is touched (move it away)"
                )
            self.bounds.set_aside(found)
            self.bounds.clean()
        except BaseException:
            self.lock.release()
            raise

    def close(self) -> None:
        """Release the lock."""
        self.lock.release()

    def __enter__(self) -> BoundStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def missing(self) -> list[tuple[str, object, int]]:
        """(cell_key, scenario, seed) of the worlds not stored, seed by seed.

        Seed by seed, so that cells sharing their trajectories (one seed,
        another update rate) tend to fall in one chunk.
        """
        stored = self.bounds.stored
        return [
            (cell.key, cell.scenario, seed)
            for seed in self.sweep.seeds
            for cell in self.sweep.cells
            if (cell.key, seed) not in stored
        ]

    def write_part(self, results: dict[str, list]) -> int:
        """Store the bounds of one chunk atomically; returns the number of worlds.

        ``results`` maps ``cell_key``, ``seed`` and the bound columns
        (:data:`~ctograph.experiments.schema.BOUND_COLUMNS`) to lists.
        """
        by_key = {c.key: c for c in self.sweep.cells}
        cols: dict[str, list] = {name: [] for name in bound_columns()}
        for i, key in enumerate(results["cell_key"]):
            scenario = by_key[key].scenario
            cols["cell_key"].append(key)
            for name in world_columns():
                cols[name].append(getattr(scenario, name))
            cols["seed"].append(results["seed"][i])
            for name in BOUND_COLUMNS:
                cols[name].append(results[name][i])
        self.bounds.write(cols)
        return len(results["cell_key"])


def read_bounds(root, sweep: Sweep | None = None):
    """Stored bound rows of a store directory, as a pyarrow Table.

    With ``sweep``, only the worlds of ``sweep`` (one row per (cell_key, seed),
    the first stored), sorted by (cell, seed) in table order. Without a
    ``bounds`` folder, an empty table.
    """
    import numpy as np
    import pyarrow as pa

    table = bound_parts(root).read()
    if sweep is None:
        return table
    seeds = {s: j for j, s in enumerate(sweep.seeds)}
    rank = {c.key: c.index for c in sweep.cells}
    keys = table.column("cell_key").to_pylist()
    seed_col = table.column("seed").to_pylist()
    order, seen = [], set()
    for i, (k, s) in enumerate(zip(keys, seed_col, strict=True)):
        if k in rank and s in seeds and (k, s) not in seen:
            seen.add((k, s))
            order.append((rank[k] * len(seeds) + seeds[s], i))
    order.sort()
    return table.take(arrow_array(np.array([i for _, i in order], dtype=np.int64), pa.int64()))


def has_bounds(root) -> bool:
    """Whether the store directory ``root`` has a bounds folder."""
    return (Path(root) / BOUNDS).is_dir()
