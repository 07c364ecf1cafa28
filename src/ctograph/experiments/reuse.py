"""Runs already made by other stores: identical run keys are not computed again.

A run is fixed by its key (:func:`~ctograph.experiments.sweep.run_key`: the
world, the controller and its parameters, the seed), so a run that another
store holds under the same key has the same numbers. :func:`reuse_runs`
copies such rows into a store that lacks them (the Table 1 runs inside
``table1-plus``, say), as new parts of that store, with the configuration
columns of its own sweep (its labels, cells and sections) and the result
columns of the rows found. The other stores are only read.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from ctograph.constraints import ConfigError
from ctograph.experiments.parts import warn
from ctograph.experiments.schema import RESULT_COLUMNS
from ctograph.experiments.store import MANIFEST, Store, check_store_root, run_parts
from ctograph.experiments.sweep import Task

__all__ = ["find_stores", "reuse_runs"]

#: Most rows copied per part.
PART_ROWS = 4096

#: The per-step counts column: optional in a source (stores made without it have none).
_COUNTS = "counts"
_REQUIRED = tuple(c for c in RESULT_COLUMNS if c != _COUNTS)


def find_stores(paths: Iterable, exclude=None) -> list[Path]:
    """The store directories among ``paths`` and their sub-directories (one level down).

    Raises ConfigError for a path that does not exist or holds no store at all.
    """
    out: list[Path] = []
    skip = Path(exclude).resolve() if exclude is not None else None
    for raw in paths:
        path = Path(raw)
        if not path.is_dir():
            raise ConfigError(f"reuse={str(path)!r}: no such directory")
        found = [path] if (path / MANIFEST).is_file() else []
        if not found:
            found = sorted(p for p in path.iterdir() if p.is_dir() and (p / MANIFEST).is_file())
        if not found:
            raise ConfigError(f"reuse={str(path)!r}: holds no sweep store (no {MANIFEST} in it "
                              "or in its folders)")  # fmt: skip
        for store in found:
            check_store_root(store, "reuse")  # a manifest of ours, or refused
            if store.resolve() != skip and store.resolve() not in [p.resolve() for p in out]:
                out.append(store)
    return out


def reuse_runs(store: Store, todo: Sequence[Task], sources: Sequence[Path]) -> list[Task]:
    """Copy into ``store`` the rows of ``todo`` that ``sources`` hold; the tasks still to run.

    Call it with ``store`` prepared (its lock held). A source row is taken
    when its ``run_key`` is a task's key and it has every result column; the
    per-step ``counts`` are optional (a store made without them has none),
    except for a task that keeps counts, which takes only a row that has them
    (and a task that does not keep them stores none, as if it ran now).
    """
    import pyarrow.parquet as pq

    wanted = {t.key: t for t in todo}
    found: dict[str, dict] = {}
    for source in sources:
        parts = run_parts(source)
        for path in parts.parts():
            if not wanted.keys() - found.keys():
                break
            try:
                pf = pq.ParquetFile(path)
                names = pf.schema_arrow.names
                if "run_key" not in names or any(c not in names for c in _REQUIRED):
                    continue
                present = [c for c in RESULT_COLUMNS if c in names]
                keys = pf.read(columns=["run_key"], use_threads=False).column(0).to_pylist()
                hits = [i for i, k in enumerate(keys) if k in wanted and k not in found]
                if not hits:
                    continue
                table = pf.read(columns=["run_key", *present], use_threads=False)
            except Exception:
                warn(f"{path}: cannot be read (torn?); no run reused from it")
                continue
            cols = {c: table.column(c).to_pylist() for c in present}
            cols.setdefault(_COUNTS, [None] * len(keys))
            hits = [
                i for i in hits if cols[_COUNTS][i] is not None or not wanted[keys[i]].keep_counts
            ]
            for i in hits:
                found[keys[i]] = {c: cols[c][i] for c in RESULT_COLUMNS}
    keys = [t.key for t in todo if t.key in found]
    for start in range(0, len(keys), PART_ROWS):
        block = keys[start : start + PART_ROWS]
        results = {"run_key": block, **{c: [found[k][c] for k in block] for c in RESULT_COLUMNS}}
        # as a run made now: counts only where the task keeps them
        results[_COUNTS] = [found[k][_COUNTS] if wanted[k].keep_counts else None for k in block]
        store.write_part(results)
    return [t for t in todo if t.key not in found]
