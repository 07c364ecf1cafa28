"""rho*, the ceiling no controller can exceed, for every world of a sweep (SPEC.md 5 and 7).

A world is fixed by ``(cell, seed)``: the graph, the start and the target
trajectories do not depend on the controller (SPEC.md 7), so every controller
of a cell and seed is scored against the same targets. For each step of that
world, :func:`ctograph.bound.coverage_bound` gives the largest number of
targets that N disks of radius SR can cover (observers able to teleport),
exactly; its mean over the T steps, divided by M, is

- ``rho_star``: rho* = (1 / (T M)) sum_t max_coverage(X_t, N, SR), and
- ``rho_star_start``: the start-aware bound, where the targets counted at
  step t must lie within SR + (t + 1) v of an observer's start (v the observer
  speed): observers have moved t + 1 times at the count of step t. It is never
  above rho* and is just as provable (see :mod:`ctograph.bound`).

The target positions at the count of step t are ``targets[t + 1]`` of a
recorded run (SPEC.md 5 moves the targets before counting), taken from a run of
the ``hold`` controller, which any other controller's run shares.

Layout inside a sweep's store directory ``DIR``::

    DIR/bounds/part-<uuid>.parquet   one row per (cell_key, seed) of one chunk

Each row holds ``cell_key``, the world's scenario fields (everything but the
controller), ``seed``, ``rho_star``, ``rho_star_start``, ``wall_seconds`` and
``version``. Parts are written to ``bounds/.part-<uuid>.parquet.tmp`` and
renamed into place, so a part is complete or absent; :func:`compute_bounds`
skips the worlds already stored, deletes leftover temporary files and
unreadable parts (their worlds are redone), and holds the store's lock
(``DIR/.lock``) while it writes, so it never runs beside a sweep writing the
same directory. Read the rows with :func:`read_bounds` or directly::

    pd.read_parquet("results/table1/bounds")
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import shutil
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctograph.constraints import ConfigError

__all__ = [
    "BOUNDS",
    "BoundRun",
    "bound_chunk",
    "compute_bounds",
    "missing_worlds",
    "read_bounds",
    "remove_bounds",
    "scenario_bounds",
    "world_bound",
]

BOUNDS = "bounds"
#: Columns that come from the bound itself (after the world's).
BOUND_COLUMNS = {
    "rho_star": "float64",
    "rho_star_start": "float64",
    "wall_seconds": "float64",
    "version": "string",
}
CHUNKS_PER_WORKER = 8
MAX_CHUNK = 64


# -------------------------------------------------------------------- one world
def _trajectories(scenario, seed: int):
    """(target positions at each count (T, M, 2), observer starts (N, 2)) of a world."""
    from ctograph.simulation import simulate

    r = simulate(scenario, "hold", seed, record=True)
    return r.targets[1:], r.observers[0]


def _bounds_of(scenario, positions, starts) -> tuple[float, float]:
    from ctograph.bound import rho_bound

    n, radius = scenario.n_observers, scenario.sensor_range
    plain = rho_bound(positions, n, radius)
    start = rho_bound(
        positions, n, radius, observer_start=starts, observer_speed=scenario.observer_speed
    )
    return plain, start


def world_bound(scenario, seed: int) -> dict[str, Any]:
    """rho* of the world ``(scenario, seed)``; the controller of ``scenario`` is ignored.

    Parameters
    ----------
    scenario : Scenario
        The configuration (its controller plays no part).
    seed : int
        The world's seed, >= 0.

    Returns
    -------
    dict
        ``rho_star`` (float, in [0, 1]): the mean over steps of the maximum
        coverage by N disks of radius SR, divided by M; ``rho_star_start``
        (float, <= ``rho_star``): the start-aware bound; ``wall_seconds``
        (float); ``version`` (str).

    Examples
    --------
    >>> from ctograph import Scenario
    >>> b = world_bound(Scenario(n_steps=50), seed=0)
    >>> 0.0 <= b["rho_star_start"] <= b["rho_star"] <= 1.0
    True
    """
    from ctograph import __version__
    from ctograph.config import Scenario

    if not isinstance(scenario, Scenario):
        raise ConfigError(f"scenario={scenario!r}: must be a Scenario")
    start = time.perf_counter()
    positions, starts = _trajectories(scenario, seed)
    plain, aware = _bounds_of(scenario, positions, starts)
    return {
        "rho_star": plain,
        "rho_star_start": aware,
        "wall_seconds": time.perf_counter() - start,
        "version": __version__,
    }


def _input_digest(scenario, positions, starts) -> str:
    """Digest of everything the bound is a function of (for exact reuse within a chunk)."""
    h = hashlib.sha256()
    h.update(repr((scenario.n_observers, scenario.sensor_range, scenario.observer_speed)).encode())
    h.update(repr(positions.shape).encode())
    h.update(positions.tobytes())
    h.update(starts.tobytes())
    return h.hexdigest()


_WARM = False


def warm_bounds(items: list[tuple[str, object, int]]) -> None:
    """Load the compiled kernels once per process (before forking workers, or a first world)."""
    global _WARM
    if not _WARM and items:
        # Outside every world's wall time; forked workers inherit them.
        _, scenario, seed = items[0]
        world_bound(scenario.replace(n_steps=1), seed)
        _WARM = True


def bound_chunk(items: Sequence[tuple[str, object, int]]) -> dict[str, list]:
    """rho* of a chunk of worlds; the joblib task.

    Parameters
    ----------
    items : sequence of (cell_key, Scenario, seed)

    Returns
    -------
    dict of lists
        ``cell_key``, ``seed`` and the :data:`BOUND_COLUMNS`, in item order.

    Notes
    -----
    Worlds that differ only in fields the bound does not read (the update rate,
    say) have the same target trajectories and starts; the bound is a function
    of those arrays and of (N, SR, v), so it is computed once per distinct input
    in a chunk (compared by a digest of the arrays) and reused, exactly.
    """
    from ctograph import __version__
    from ctograph.experiments.runner import _limit_threads

    _limit_threads()
    warm_bounds(items)
    out: dict[str, list] = {"cell_key": [], "seed": [], **{c: [] for c in BOUND_COLUMNS}}
    done: dict[str, tuple[float, float]] = {}
    for key, scenario, seed in items:
        start = time.perf_counter()
        positions, starts = _trajectories(scenario, seed)
        digest = _input_digest(scenario, positions, starts)
        if digest not in done:
            done[digest] = _bounds_of(scenario, positions, starts)
        plain, aware = done[digest]
        out["cell_key"].append(key)
        out["seed"].append(int(seed))
        out["rho_star"].append(float(plain))
        out["rho_star_start"].append(float(aware))
        out["wall_seconds"].append(time.perf_counter() - start)
        out["version"].append(__version__)
    return out


# ------------------------------------------------------------------- the store
def _schema():
    import pyarrow as pa

    from ctograph.experiments.store import _scenario_fields, columns

    types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(),
             "bool": pa.bool_()}  # fmt: skip
    cols = columns()
    names = [("cell_key", "string"), *((f, cols[f]) for f in _scenario_fields())]
    names += [("seed", "int64"), *BOUND_COLUMNS.items()]
    return pa.schema([(n, types[t]) for n, t in names])


def _parts(folder: Path) -> list[Path]:
    from ctograph.experiments.store import PART_PREFIX, PART_SUFFIX

    return sorted(folder.glob(f"{PART_PREFIX}*{PART_SUFFIX}"))


def _scan(folder: Path) -> tuple[set[tuple[str, int]], list[Path]]:
    """(cell_key, seed) pairs in the complete parts of ``folder``, and unreadable parts."""
    keys: set[tuple[str, int]] = set()
    bad: list[Path] = []
    if not folder.is_dir():
        return keys, bad
    import pyarrow.parquet as pq

    for path in _parts(folder):
        try:
            t = pq.ParquetFile(path).read(columns=["cell_key", "seed"], use_threads=False)
        except Exception:  # a torn or foreign file: its worlds are redone
            bad.append(path)
            continue
        keys.update(zip(t.column(0).to_pylist(), t.column(1).to_pylist(), strict=True))
    return keys, bad


def read_bounds(root, sweep=None):
    """Stored bound rows of a store directory, as a pyarrow Table.

    With ``sweep``, only the worlds of ``sweep`` (one row per (cell_key, seed),
    the first stored), sorted by (cell, seed) in table order. Without a
    ``bounds`` folder, an empty table.
    """
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ctograph.experiments.store import arrow_array

    folder = Path(root) / BOUNDS
    tables = []
    for path in _parts(folder) if folder.is_dir() else []:
        try:
            tables.append(pq.ParquetFile(path).read())
        except Exception:
            continue
    table = pa.concat_tables(tables, promote_options="default") if tables else None
    if table is None:
        return _schema().empty_table()
    if sweep is None:
        return table
    seeds = {s: j for j, s in enumerate(sweep.seeds)}
    n_seeds = len(sweep.seeds)
    rank = {c.key: c.index for c in sweep.cells}
    keys = table.column("cell_key").to_pylist()
    seed_col = table.column("seed").to_pylist()
    order, seen = [], set()
    for i, (k, s) in enumerate(zip(keys, seed_col, strict=True)):
        if k in rank and s in seeds and (k, s) not in seen:
            seen.add((k, s))
            order.append((rank[k] * n_seeds + seeds[s], i))
    order.sort()
    return table.take(arrow_array(np.array([i for _, i in order], dtype=np.int64), pa.int64()))


def missing_worlds(root, sweep) -> list[tuple[int, int]]:
    """(cell index, seed) of the worlds of ``sweep`` whose bound ``root`` does not hold."""
    stored, _ = _scan(Path(root) / BOUNDS)
    return [(c.index, s) for c in sweep.cells for s in sweep.seeds if (c.key, s) not in stored]


def _write_part(folder: Path, sweep, results: dict[str, list]) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ctograph.experiments.store import (
        PART_PREFIX,
        PART_SUFFIX,
        TMP_SUFFIX,
        _scenario_fields,
        arrow_array,
    )

    by_key = {c.key: c for c in sweep.cells}
    schema = _schema()
    cols: dict[str, list] = {name: [] for name in schema.names}
    for i, key in enumerate(results["cell_key"]):
        scenario = by_key[key].scenario
        cols["cell_key"].append(key)
        for name in _scenario_fields():
            cols[name].append(getattr(scenario, name))
        cols["seed"].append(results["seed"][i])
        for name in BOUND_COLUMNS:
            cols[name].append(results[name][i])
    table = pa.Table.from_arrays([arrow_array(cols[f.name], f.type) for f in schema], schema=schema)
    name = f"{PART_PREFIX}{uuid.uuid4().hex}"
    tmp = folder / f".{name}{TMP_SUFFIX}"
    final = folder / f"{name}{PART_SUFFIX}"
    pq.write_table(table, tmp, compression="zstd")
    os.replace(tmp, final)
    return final


@contextlib.contextmanager
def _locked(root: Path):
    """Hold the store's lock (``DIR/.lock``), or raise ConfigError if a sweep holds it."""
    import fcntl

    from ctograph.experiments.store import LOCK, PARENT_ONLY_FDS

    fd = os.open(root / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    PARENT_ONLY_FDS.add(fd)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(f"results={str(root)!r}: in use by another running sweep") from None
        yield
    finally:
        PARENT_ONLY_FDS.discard(fd)
        os.close(fd)


def remove_bounds(root) -> None:
    """Delete the stored bounds of a store directory (nothing else)."""
    shutil.rmtree(Path(root) / BOUNDS, ignore_errors=True)


# --------------------------------------------------------------------- running
@dataclass(frozen=True)
class BoundRun:
    """What :func:`compute_bounds` did.

    Attributes
    ----------
    root : Path
    n_worlds : int
        Worlds (cell, seed) of the sweep.
    n_skipped : int
        Worlds whose bound was stored already.
    n_done : int
        Worlds computed and stored now.
    wall_seconds : float
        Wall time of the call, seconds.
    workers : int
    """

    root: Path
    n_worlds: int
    n_skipped: int
    n_done: int
    wall_seconds: float
    workers: int

    def describe(self) -> str:
        where = f"{self.workers} worker{'s' if self.workers != 1 else ''}"
        return (
            f"rho*: {self.n_worlds} worlds ({self.n_skipped} already stored, {self.n_done} "
            f"computed now) in {self.wall_seconds:.1f} s on {where} -> {self.root / BOUNDS}"
        )


def _chunks(items: list[tuple[str, object, int]], workers: int, chunk_size: int | None):
    if chunk_size is None:
        n_chunks = max(16, CHUNKS_PER_WORKER * workers)
        chunk_size = min(MAX_CHUNK, max(1, math.ceil(len(items) / n_chunks)))
    return [items[i : i + chunk_size] for i in range(0, len(items), chunk_size)]


def _execute(chunks, workers: int) -> Iterator[dict[str, list]]:
    from ctograph.experiments.runner import _execute_local

    return _execute_local(chunks, workers, task=bound_chunk, warm=warm_bounds)


def _check_chunk_size(chunk_size) -> None:
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ConfigError(f"chunk_size={chunk_size!r}: must be an integer >= 1")


def compute_bounds(
    root,
    *,
    jobs: int = -1,
    quiet: bool = True,
    fresh: bool = False,
    chunk_size: int | None = None,
    on_part: Callable[[int], None] | None = None,
) -> BoundRun:
    """Compute and store rho* of every world (cell, seed) of the sweep stored in ``root``.

    Parameters
    ----------
    root : path
        A sweep's store directory (it needs its ``sweep.json``; the runs need
        not be there). Worlds already in ``root/bounds`` are skipped.
    jobs : int, default -1
        Local worker processes; -1 for all cores, 1 to compute in this process.
    quiet : bool, default True
        No progress bar.
    fresh : bool, default False
        Delete the stored bounds first.
    chunk_size : int, optional
        Worlds per task and per stored part; by default about
        ``worlds / max(16, 8 x workers)``, at most 64.
    on_part : callable, optional
        Called with the number of worlds of each part once it is stored.

    Returns
    -------
    BoundRun

    Raises
    ------
    ConfigError
        ``root`` is not a sweep store, bad options, or a sweep is writing
        ``root``; nothing is written then.
    """
    from ctograph.experiments.runner import resolve_jobs
    from ctograph.experiments.store import TMP_SUFFIX, read_sweep

    start = time.perf_counter()
    root = Path(root)
    sweep = read_sweep(root)
    workers = resolve_jobs(jobs)
    _check_chunk_size(chunk_size)
    folder = root / BOUNDS
    n_worlds = len(sweep.cells) * len(sweep.seeds)
    with _locked(root):
        if fresh:
            remove_bounds(root)
        stored, bad = _scan(folder)
        for path in bad:
            path.unlink(missing_ok=True)
        if folder.is_dir():
            for path in folder.glob(f".*{TMP_SUFFIX}"):
                path.unlink(missing_ok=True)
        # Seed by seed, so that the cells sharing trajectories (one seed, another update
        # rate) tend to fall in one chunk and the bound is computed once for them.
        todo = [
            (cell.key, cell.scenario, seed)
            for seed in sweep.seeds
            for cell in sweep.cells
            if (cell.key, seed) not in stored
        ]
        chunks = _chunks(todo, workers, chunk_size)
        workers = min(workers, max(1, len(chunks)))
        if todo:
            folder.mkdir(parents=True, exist_ok=True)
        results = _execute(chunks, workers)
        with contextlib.closing(results), _progress(n_worlds, n_worlds - len(todo), quiet) as go:
            for res in results:
                _write_part(folder, sweep, res)
                go(len(res["cell_key"]))
                if on_part is not None:
                    on_part(len(res["cell_key"]))
    return BoundRun(
        root=root,
        n_worlds=n_worlds,
        n_skipped=n_worlds - len(todo),
        n_done=len(todo),
        wall_seconds=time.perf_counter() - start,
        workers=workers,
    )


def scenario_bounds(scenario, seeds: Sequence[int], *, jobs: int = 1) -> list[dict[str, Any]]:
    """rho* of ``scenario`` on each of ``seeds`` (nothing stored).

    Returns
    -------
    list of dict
        One per seed, in order: ``seed``, ``rho_star``, ``rho_star_start``,
        ``wall_seconds``, ``version``.
    """
    from ctograph.experiments.runner import resolve_jobs

    workers = resolve_jobs(jobs)
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ConfigError(f"seed={s!r}: must be an integer >= 0")
    items = [("", scenario, int(s)) for s in seeds]
    chunks = _chunks(items, workers, None if workers > 1 else max(1, len(items)))
    rows: dict[int, dict[str, Any]] = {}
    for res in _execute(chunks, min(workers, max(1, len(chunks)))):
        for i, seed in enumerate(res["seed"]):
            rows[seed] = {"seed": seed, **{c: res[c][i] for c in BOUND_COLUMNS}}
    return [rows[int(s)] for s in seeds]


# -------------------------------------------------------------------- progress
class _progress:
    """A rich progress bar on stderr: worlds done, and time left."""

    def __init__(self, total: int, skipped: int, quiet: bool):
        self.total, self.skipped, self.quiet = total, skipped, quiet

    def __enter__(self) -> Callable[[int], None]:
        if self.quiet or self.skipped == self.total:
            return lambda n: None
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        from ctograph.experiments.runner import _duration

        self._duration = _duration
        self.t0, self.done = time.perf_counter(), 0
        self.bar = Progress(
            TextColumn("[bold]rho*"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("worlds  {task.fields[left]}"),
            console=Console(stderr=True),
        )
        self.bar.start()
        self.task = self.bar.add_task("rho*", total=self.total, completed=self.skipped, left="")
        return self.advance

    def advance(self, n: int) -> None:
        self.done += n
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.skipped - self.done) / rate if rate > 0 else math.inf
        self.bar.update(self.task, advance=n, left=f"{self._duration(left)} left")

    def __exit__(self, *exc) -> None:
        if hasattr(self, "bar"):
            self.bar.stop()
