"""The results store of a sweep: one Parquet row per run, written in atomic parts.

Layout of a store directory ``DIR``::

    DIR/sweep.json                 the sweep that the rows belong to (canonical JSON)
    DIR/runs/part-<uuid>.parquet   rows of the runs of one finished chunk
    DIR/.lock                      held (flock) while a sweep writes
    DIR/report.md, report.tex, report.csv, paired.csv, figures/*.png   (the report)

A part is written to ``runs/.part-<uuid>.parquet.tmp`` and renamed into place
with ``os.replace``, so a part is either complete or absent. Each run key is
written in one part only, so a sweep killed at any moment (SIGKILL included)
and started again skips exactly the runs stored and never stores one twice.
Leftover temporary files are deleted, and a part that cannot be read (a torn
write after a power cut) is deleted and its runs redone.

Read it directly::

    import pandas as pd
    df = pd.read_parquet("results/table1/runs")          # one row per run

    import duckdb
    duckdb.sql("SELECT controller, avg(rho) FROM 'results/table1/runs/*.parquet' GROUP BY 1")

or with :func:`load`, which returns the rows sorted by (cell, controller, seed).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ctograph.constraints import ConfigError
from ctograph.experiments.sweep import Sweep, Task, parse_sweep

__all__ = ["Store", "columns", "load", "read_sweep"]

MANIFEST = "sweep.json"
RUNS = "runs"
LOCK = ".lock"
PART_PREFIX = "part-"
PART_SUFFIX = ".parquet"
TMP_SUFFIX = ".parquet.tmp"
#: Files and folders of a store that ``--fresh`` removes (nothing else in DIR is touched).
REPORT_FILES = ("report.md", "report.tex", "report.csv", "paired.csv", "cells.csv")
FORMAT = 1
#: Descriptors this process holds for a store (its lock) that forked workers close.
PARENT_ONLY_FDS: set[int] = set()

#: Columns that come from the run itself (after the scenario's).
RESULT_COLUMNS = {
    "rho": "float64",
    "anot": "float64",
    "wall_seconds": "float64",
    "n_plans": "int64",
    "version": "string",
}


@functools.lru_cache(maxsize=1)
def _columns() -> tuple[tuple[str, str], ...]:
    return tuple(_build_columns().items())


def columns() -> dict[str, str]:
    """Column name -> Arrow type name of a store's rows, in order."""
    return dict(_columns())


def _build_columns() -> dict[str, str]:
    from ctograph.config import Scenario

    base = Scenario()
    out = {
        "run_key": "string",
        "cell_key": "string",
        "controller": "string",
        "algorithm": "string",
        "params": "string",
        "seed": "int64",
    }
    for name in Scenario.field_names():
        if name in ("algorithm", "params"):
            continue
        v = getattr(base, name)
        out[name] = (
            "bool"
            if isinstance(v, bool)
            else "int64"
            if isinstance(v, int)
            else "float64"
            if isinstance(v, float)
            else "string"
        )
    out.update(RESULT_COLUMNS)
    return out


@functools.lru_cache(maxsize=1)
def _schema():
    import pyarrow as pa

    types = {
        "string": pa.string(),
        "int64": pa.int64(),
        "float64": pa.float64(),
        "bool": pa.bool_(),
    }
    return pa.schema([(name, types[t]) for name, t in columns().items()])


def arrow_array(values, type_):
    """A pyarrow Array of ``values`` (Python scalars or a numpy array) of type ``type_``.

    Built from raw buffers rather than with ``pa.array``, because the first
    ``pa.array`` call of a process imports pandas (to check whether the values
    are pandas objects): about 50 MB resident and 0.3 s in the process that
    writes every part while the workers run. The same array as
    ``pa.array(values, type=type_)``; anything but plain strings, booleans,
    integers and floats (a None, say) goes through ``pa.array``.
    """
    import numpy as np
    import pyarrow as pa

    n = len(values)
    kind = _KINDS.get(str(type_))
    if kind is None or not _all_of(values, kind):
        return pa.array(values, type=type_)
    if kind == "string":
        data = [v.encode() for v in values]
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum([len(b) for b in data], out=offsets[1:])
        if offsets[-1] >= 2**31 - 1:
            return pa.array(values, type=type_)
        buffers = [None, pa.py_buffer(offsets.astype(np.int32)), pa.py_buffer(b"".join(data))]
    elif kind == "bool":
        bits = np.packbits(np.asarray(values, dtype=bool), bitorder="little")
        buffers = [None, pa.py_buffer(bits)]
    else:
        buffers = [None, pa.py_buffer(np.ascontiguousarray(values, dtype=kind))]
    return pa.Array.from_buffers(type_, n, buffers)


#: Arrow type (``str(type)``) -> what :func:`arrow_array` builds from buffers.
_KINDS = {"string": "string", "bool": "bool", "int64": "int64", "double": "float64"}


def _all_of(values, kind: str) -> bool:
    """Whether every value is exactly of ``kind`` (else ``pa.array`` decides what to do)."""
    import numpy as np

    if isinstance(values, np.ndarray):
        return kind != "string" and values.ndim == 1 and values.dtype == np.dtype(kind)
    if kind == "string":
        return all(type(v) is str for v in values)
    if kind == "bool":
        return all(type(v) is bool or type(v) is np.bool_ for v in values)
    if kind == "int64":
        return all(type(v) is int or type(v) is np.int64 for v in values)
    return all(type(v) is float or type(v) is np.float64 for v in values)


def task_row(sweep: Sweep, task: Task) -> dict[str, Any]:
    """The configuration columns of a task's row (everything but the results)."""
    s = task.scenario
    row = {
        "run_key": task.key,
        "cell_key": sweep.cells[task.cell].key,
        "controller": sweep.controllers[task.controller].label,
        "algorithm": task.spec.name,
        "params": task.spec.params_json(),
        "seed": task.seed,
    }
    for name in _scenario_fields():
        row[name] = getattr(s, name)
    return row


@functools.lru_cache(maxsize=1)
def _scenario_fields() -> tuple[str, ...]:
    from ctograph.config import Scenario

    return Scenario.field_names()


@dataclass
class Store:
    """A store directory for one sweep.

    Build it with :meth:`open`, which validates and reads but writes nothing;
    :meth:`prepare` then takes the lock, cleans up and writes the manifest.

    Attributes
    ----------
    root : Path
    sweep : Sweep
    stored : set of str
        Run keys already stored (complete parts only).
    """

    root: Path
    sweep: Sweep
    stored: set[str] = field(default_factory=set)
    _stale: list[Path] = field(default_factory=list)
    _fresh: bool = False
    _lock_fd: int | None = None

    @property
    def runs_dir(self) -> Path:
        return self.root / RUNS

    # -------------------------------------------------------------- opening
    @classmethod
    def open(cls, root, sweep: Sweep, fresh: bool = False) -> Store:
        """Check that ``root`` can hold ``sweep`` and read which runs it holds.

        Raises ConfigError (and writes nothing) when ``root`` is a file, holds
        a store of another sweep whose runs are not all part of this one, or is
        in use by another sweep process.
        """
        root = Path(root)
        if root.exists() and not root.is_dir():
            raise ConfigError(f"out={str(root)!r}: exists and is not a directory")
        store = cls(root, sweep, _fresh=fresh)
        if not root.is_dir():
            return store
        store._check_unlocked()
        if fresh:
            return store
        keys, stale = _scan(store.runs_dir)
        foreign = keys - set(sweep.keys)
        if foreign:
            other = _manifest_name(root)
            raise ConfigError(
                f"out={str(root)!r}: holds {len(foreign)} runs of another sweep"
                f"{f' ({other!r})' if other else ''} that are not part of {sweep.name!r}; "
                "use --fresh to start over or another --out"
            )
        store.stored = keys
        store._stale = stale
        return store

    def _check_unlocked(self) -> None:
        path = self.root / LOCK
        if not path.exists():
            return
        import fcntl

        fd = os.open(path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
        except BlockingIOError:
            raise ConfigError(f"out={str(self.root)!r}: in use by another running sweep") from None
        finally:
            os.close(fd)

    def prepare(self) -> None:
        """Take the lock, apply ``fresh``, delete leftovers, write the manifest."""
        import fcntl

        if self._fresh:
            remove(self.root)
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.root / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ConfigError(f"out={str(self.root)!r}: in use by another running sweep") from None
        self._lock_fd = fd
        PARENT_ONLY_FDS.add(fd)
        for path in self._stale:
            path.unlink(missing_ok=True)
        for path in self.runs_dir.glob(f".{PART_PREFIX}*{TMP_SUFFIX}"):
            path.unlink(missing_ok=True)
        _atomic_write(self.root / MANIFEST, _manifest(self.sweep))

    def close(self) -> None:
        if self._lock_fd is not None:
            PARENT_ONLY_FDS.discard(self._lock_fd)
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -------------------------------------------------------------- writing
    def missing(self) -> list[Task]:
        """Tasks of the sweep not stored yet, in table order."""
        return [t for t in self.sweep.tasks if t.key not in self.stored]

    def write_part(self, results: dict[str, list]) -> Path:
        """Store the runs of one chunk atomically; returns the part's path.

        ``results`` maps ``run_key`` and the :data:`RESULT_COLUMNS` to lists.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        keys = results["run_key"]
        if not keys:
            raise ValueError("empty part")
        cols: dict[str, list] = {name: [] for name in columns()}
        for i, key in enumerate(keys):
            if key in self.stored:
                raise RuntimeError(f"run {key} is already stored")
            row = task_row(self.sweep, self.sweep.keys[key])
            for name, value in row.items():
                cols[name].append(value)
            for name in RESULT_COLUMNS:
                cols[name].append(results[name][i])
        schema = _schema()
        table = pa.Table.from_arrays(
            [arrow_array(cols[f.name], f.type) for f in schema], schema=schema
        )
        name = f"{PART_PREFIX}{uuid.uuid4().hex}"
        tmp = self.runs_dir / f".{name}{TMP_SUFFIX}"
        final = self.runs_dir / f"{name}{PART_SUFFIX}"
        pq.write_table(table, tmp, compression="zstd")
        os.replace(tmp, final)
        self.stored.update(keys)
        return final

    # -------------------------------------------------------------- reading
    def read(self):
        """Stored rows of this sweep as a pyarrow Table, sorted by (cell, controller, seed)."""
        return _read_sorted(self.runs_dir, self.sweep)


def remove(root) -> None:
    """Delete a store's own files (manifest, runs, bounds, report, figures); nothing else."""
    root = Path(root)
    shutil.rmtree(root / RUNS, ignore_errors=True)
    shutil.rmtree(root / "bounds", ignore_errors=True)
    shutil.rmtree(root / "figures", ignore_errors=True)
    for name in (MANIFEST, *REPORT_FILES):
        (root / name).unlink(missing_ok=True)


# ----------------------------------------------------------------- helpers
def _scan(runs_dir: Path) -> tuple[set[str], list[Path]]:
    """Keys in the complete parts of ``runs_dir``, and the parts that cannot be read."""
    keys: set[str] = set()
    bad: list[Path] = []
    if not runs_dir.is_dir():
        return keys, bad  # pyarrow not even imported: a new store forks workers before it
    import pyarrow.parquet as pq

    for path in sorted(runs_dir.glob(f"{PART_PREFIX}*{PART_SUFFIX}")):
        try:
            table = pq.ParquetFile(path).read(columns=["run_key"], use_threads=False)
            part = table.column(0).to_pylist()
        except Exception:  # a torn or foreign file: its runs are redone
            bad.append(path)
            continue
        keys.update(part)
    return keys, bad


def _read_parts(runs_dir: Path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = []
    for path in sorted(runs_dir.glob(f"{PART_PREFIX}*{PART_SUFFIX}")):
        try:
            tables.append(pq.ParquetFile(path).read())
        except Exception:
            continue
    if not tables:
        return _schema().empty_table()
    return pa.concat_tables(tables, promote_options="default")


def _read_sorted(runs_dir: Path, sweep: Sweep):
    import numpy as np
    import pyarrow as pa

    table = _read_parts(runs_dir)
    keys = table.column("run_key").to_pylist()
    index = sweep.keys
    n = len(sweep.tasks)
    rank = {t.key: i for i, t in enumerate(sweep.tasks)}
    order = np.argsort([rank.get(k, n) for k in keys], kind="stable")
    table = table.take(arrow_array(order, pa.int64()))
    known = [k in index for k in table.column("run_key").to_pylist()]
    return table.filter(arrow_array(known, pa.bool_()))


def _manifest(sweep: Sweep) -> str:
    keys = [t.key for t in sweep.tasks]
    return json.dumps({"format": FORMAT, "sweep": sweep.to_dict(), "run_keys": keys}, indent=1)


def _manifest_name(root: Path) -> str | None:
    try:
        return json.loads((root / MANIFEST).read_text())["sweep"]["name"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def read_sweep(root) -> Sweep:
    """The sweep a store directory was written for (from its ``sweep.json``)."""
    root = Path(root)
    path = root / MANIFEST
    if not path.is_file():
        raise ConfigError(f"results={str(root)!r}: not a sweep store (no {MANIFEST})")
    try:
        data = json.loads(path.read_text())
        sweep_data = data["sweep"]
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(f"results={str(root)!r}: {MANIFEST} cannot be read") from None
    sweep = parse_sweep(sweep_data, source=f"results={str(root)!r}")
    stored = data.get("run_keys")
    if isinstance(stored, list) and len(stored) == len(sweep.tasks):
        if stored != [t.key for t in sweep.tasks]:
            # Written by a version whose configurations expand differently (a controller
            # gained a parameter, say): the stored keys still name the same tasks, in
            # table order, so the rows stay readable.
            tasks = tuple(
                dataclasses.replace(t, key=k) for t, k in zip(sweep.tasks, stored, strict=True)
            )
            sweep.__dict__["tasks"] = tasks
            sweep.__dict__.pop("keys", None)
    return sweep


def load(root):
    """The stored rows of a sweep as a pandas DataFrame, sorted by (cell, controller, seed)."""
    root = Path(root)
    return _read_sorted(root / RUNS, read_sweep(root)).to_pandas()
