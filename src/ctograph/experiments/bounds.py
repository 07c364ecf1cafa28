"""rho*, the ceiling no controller can exceed, for every world of a sweep (docs/model.md §9).

A world is fixed by ``(cell, seed)``: the graph, the start and the target
trajectories do not depend on the controller (docs/model.md §7), so every
controller of a cell and seed is scored against the same targets. For each
step of that world, :func:`ctograph.bound.rho_bound` takes the largest number
of targets that N disks of radius SR can cover (observers able to teleport),
exactly; its mean over the T steps, divided by M, is

- ``rho_star``: rho* = (1 / (T M)) sum_t max_coverage(X_t, N, SR), and
- ``rho_star_start``: the start-aware bound, where the targets counted at
  step t must lie within SR + (t + 1) v of an observer's start (v the
  observer speed): observers have moved t + 1 times at the count of step t.
  It is never above rho* and is just as provable.

The target positions at the count of step t are ``targets[t + 1]`` of a
recorded run (docs/model.md §5 moves the targets before counting), taken from
a run of the ``hold`` controller, which any other controller's run shares.

:func:`compute_bounds` stores them in the sweep's store directory
(:mod:`ctograph.experiments.bound_store`), resumably, the same way runs are
stored (:mod:`ctograph.experiments.batch`); :func:`scenario_bounds` computes
them for one scenario without storing anything.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctograph.constraints import ConfigError
from ctograph.experiments.batch import Progress, check_chunk_size, pack, store_results
from ctograph.experiments.bound_store import BOUNDS, BoundStore
from ctograph.experiments.execute import (
    execute,
    limit_threads,
    load_here,
    local_pool,
    resolve_jobs,
    worker_count,
)
from ctograph.experiments.schema import BOUND_COLUMNS

__all__ = ["BoundRun", "bound_chunk", "compute_bounds", "scenario_bounds", "world_bound"]

#: Most worlds per chunk (and per stored part).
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
    """rho* of the world ``(scenario, seed)``.

    Parameters
    ----------
    scenario : Scenario
        The world.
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


_LOADED = False


def warm_bounds(items: Sequence[tuple[str, object, int]]) -> None:
    """Load the compiled kernels of the bound once per process (outside every world's time)."""
    global _LOADED
    if not _LOADED and items:
        _, scenario, seed = items[0]
        world_bound(scenario.replace(n_steps=1), seed)
        _LOADED = True


def bound_chunk(items: Sequence[tuple[str, object, int]]) -> dict[str, list]:
    """rho* of a chunk of worlds; the task.

    Parameters
    ----------
    items : sequence of (cell_key, Scenario, seed)

    Returns
    -------
    dict of lists
        ``cell_key``, ``seed`` and the bound columns, in item order.

    Notes
    -----
    Worlds that differ only in fields the bound does not read (the update rate,
    say) have the same target trajectories and starts; the bound is a function
    of those arrays and of (N, SR, v), so it is computed once per distinct input
    in a chunk (compared by a digest of the arrays) and reused, exactly.
    """
    from ctograph import __version__

    limit_threads()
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


def _execute(
    items, workers: int, chunk_size: int | None, compiling: Callable | None, oversubscribe=False
):
    """Chunks of ``items`` (one per world) and the iterator of their results."""
    chunks = pack([[item] for item in items], workers, chunk_size, MAX_CHUNK)
    workers = worker_count(workers, len(chunks), oversubscribe)
    if items and (workers == 1 or local_pool() == "fork"):  # loky workers load their own
        load_here(lambda: warm_bounds(items), compiling)
    return execute(chunks, bound_chunk, workers), workers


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


def compute_bounds(
    root,
    *,
    jobs: int = -1,
    quiet: bool = True,
    fresh: bool = False,
    chunk_size: int | None = None,
    on_part: Callable[[int], None] | None = None,
    compiling: Callable | None = None,
    oversubscribe: bool = False,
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
    compiling : callable, optional
        Returns a context manager entered while this process loads the
        kernels (see :func:`ctograph.experiments.runner.run_sweep`).
    oversubscribe : bool, default False
        Allow more local workers than cores.

    Returns
    -------
    BoundRun

    Raises
    ------
    ConfigError
        ``root`` is not a sweep store, bad options, or a sweep is writing
        ``root``; nothing is written then.
    """
    start = time.perf_counter()
    store = BoundStore.open(root, fresh=fresh)
    workers = resolve_jobs(jobs)
    check_chunk_size(chunk_size)
    with store:
        store.prepare()
        todo = store.missing()
        results, workers = _execute(todo, workers, chunk_size, compiling, oversubscribe)
        progress = Progress("rho*", "worlds", store.n_worlds, store.n_worlds - len(todo), quiet)
        store_results(results, store.write_part, progress, on_part)
    return BoundRun(
        root=Path(root),
        n_worlds=store.n_worlds,
        n_skipped=store.n_worlds - len(todo),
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
    workers = resolve_jobs(jobs)
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ConfigError(f"seed={s!r}: must be an integer >= 0")
    items = [("", scenario, int(s)) for s in seeds]
    results, _ = _execute(items, workers, None if workers > 1 else max(1, len(items)), None)
    rows: dict[int, dict[str, Any]] = {}
    for res in results:
        for i, seed in enumerate(res["seed"]):
            rows[seed] = {"seed": seed, **{c: res[c][i] for c in BOUND_COLUMNS}}
    return [rows[int(s)] for s in seeds]
