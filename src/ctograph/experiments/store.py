"""The results store of a sweep: one Parquet row per run, written in atomic parts.

Layout of a store directory ``DIR``::

    DIR/sweep.json                 the sweep that the rows belong to (canonical JSON)
    DIR/runs/part-<uuid>.parquet   rows of the runs of one finished chunk
    DIR/bounds/...                 rho* of its worlds (:mod:`ctograph.experiments.bound_store`)
    DIR/.lock                      held while a sweep writes (:mod:`ctograph.experiments.lock`)
    DIR/report.md, report.tex, report.csv, paired.csv, cells.csv, figures/*.png   (the report)

The runs are a :class:`~ctograph.experiments.parts.PartStore` keyed by
``run_key``: each part is complete or absent and each run is in one part
only, so a sweep killed at any moment (SIGKILL included) and started again
skips exactly the runs stored and never stores one twice. Leftover temporary
files are deleted, and a part that cannot be read is deleted and its runs
redone.

Read it directly::

    import pandas as pd
    df = pd.read_parquet("results/table1/runs")          # one row per run

    import duckdb
    duckdb.sql("SELECT controller, avg(rho) FROM 'results/table1/runs/*.parquet' GROUP BY 1")

or with :func:`load`, which returns the rows sorted by (cell, controller, seed).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any

from ctograph.constraints import ConfigError
from ctograph.experiments.lock import StoreLock
from ctograph.experiments.parts import PartStore, arrow_array
from ctograph.experiments.schema import RESULT_COLUMNS, run_columns, world_columns
from ctograph.experiments.sweep import Sweep, Task, parse_sweep

__all__ = ["Store", "load", "read_runs", "read_sweep", "remove", "run_parts", "write_text"]

MANIFEST = "sweep.json"
RUNS = "runs"
#: Files and folders of a store that ``--fresh`` removes (nothing else in DIR is touched).
REPORT_FILES = ("report.md", "report.tex", "report.csv", "paired.csv", "cells.csv")
STORE_FOLDERS = (RUNS, "bounds", "figures")
FORMAT = 1


def run_parts(root) -> PartStore:
    """The run rows of the store directory ``root``, keyed by ``run_key``."""
    return PartStore(Path(root) / RUNS, run_columns(), ("run_key",))


class Store:
    """A store directory for one sweep.

    Build it with :meth:`open`, which validates and reads but writes nothing;
    :meth:`prepare` then takes the lock, cleans up and writes the manifest.

    Attributes
    ----------
    root : Path
    sweep : Sweep
    runs : PartStore
        The stored runs; ``runs.stored`` holds their keys.
    """

    def __init__(self, root, sweep: Sweep, fresh: bool = False):
        self.root = Path(root)
        self.sweep = sweep
        self.runs = run_parts(self.root)
        self.lock = StoreLock(self.root, "out")
        self._fresh = fresh
        self._bad: list[Path] = []

    @property
    def stored(self) -> set[str]:
        """Run keys already stored (complete parts only)."""
        return self.runs.stored

    # -------------------------------------------------------------- opening
    @classmethod
    def open(cls, root, sweep: Sweep, fresh: bool = False) -> Store:
        """Check that ``root`` can hold ``sweep`` and read which runs it holds.

        Raises ConfigError (and writes nothing) when ``root`` is a file, holds
        a store of another sweep whose runs are not all part of this one, or is
        in use by another sweep process.
        """
        store = cls(root, sweep, fresh)
        root = store.root
        if root.exists() and not root.is_dir():
            raise ConfigError(f"out={str(root)!r}: exists and is not a directory")
        if not root.is_dir():
            return store
        store.lock.check_free()
        if fresh:
            return store
        store._bad = store.runs.scan()
        foreign = store.stored - set(sweep.keys)
        if foreign:
            other = _manifest_name(root)
            raise ConfigError(
                f"out={str(root)!r}: holds {len(foreign)} runs of another sweep"
                f"{f' ({other!r})' if other else ''} that are not part of {sweep.name!r}; "
                "use --fresh to start over or another --out"
            )
        return store

    def prepare(self) -> None:
        """Take the lock, apply ``fresh``, delete leftovers, write the manifest."""
        self.root.mkdir(parents=True, exist_ok=True)
        self.lock.acquire()
        if self._fresh:
            remove(self.root)
            self.runs.stored = set()
        self.runs.folder.mkdir(parents=True, exist_ok=True)
        self.runs.clean(self._bad)
        write_text(self.root / MANIFEST, _manifest(self.sweep))

    def close(self) -> None:
        """Release the lock."""
        self.lock.release()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -------------------------------------------------------------- writing
    def missing(self) -> list[Task]:
        """Tasks of the sweep not stored yet, in table order."""
        return [t for t in self.sweep.tasks if t.key not in self.stored]

    def write_part(self, results: dict[str, list]) -> int:
        """Store the runs of one chunk atomically; returns the number of runs.

        ``results`` maps ``run_key`` and the result columns
        (:data:`~ctograph.experiments.schema.RESULT_COLUMNS`) to lists.
        """
        cols: dict[str, list] = {name: [] for name in run_columns()}
        for i, key in enumerate(results["run_key"]):
            for name, value in task_row(self.sweep, self.sweep.keys[key]).items():
                cols[name].append(value)
            for name in RESULT_COLUMNS:
                cols[name].append(results[name][i])
        self.runs.write(cols)
        return len(results["run_key"])


def task_row(sweep: Sweep, task: Task) -> dict[str, Any]:
    """The configuration columns of a task's row (everything but the results)."""
    row = {
        "run_key": task.key,
        "cell_key": sweep.cells[task.cell].key,
        "controller": sweep.controllers[task.controller].label,
        "algorithm": task.spec.name,
        "params": task.spec.params_json(),
        "seed": task.seed,
    }
    for name in world_columns():
        row[name] = getattr(task.scenario, name)
    return row


def remove(root) -> None:
    """Delete a store's own files (manifest, runs, bounds, report, figures); nothing else."""
    root = Path(root)
    for folder in STORE_FOLDERS:
        shutil.rmtree(root / folder, ignore_errors=True)
    for name in (MANIFEST, *REPORT_FILES):
        (root / name).unlink(missing_ok=True)


def read_runs(root, sweep: Sweep):
    """The stored rows of ``sweep`` in ``root``, as a pyarrow Table in table order.

    Sorted by (cell, controller, seed); rows of runs that are not part of
    ``sweep`` are left out.
    """
    import numpy as np
    import pyarrow as pa

    table = run_parts(root).read()
    keys = table.column("run_key").to_pylist()
    rank = {t.key: i for i, t in enumerate(sweep.tasks)}
    n = len(rank)
    order = np.argsort([rank.get(k, n) for k in keys], kind="stable")
    table = table.take(arrow_array(order, pa.int64()))
    known = [k in rank for k in table.column("run_key").to_pylist()]
    return table.filter(arrow_array(known, pa.bool_()))


def _manifest(sweep: Sweep) -> str:
    keys = [t.key for t in sweep.tasks]
    return json.dumps({"format": FORMAT, "sweep": sweep.to_dict(), "run_keys": keys}, indent=1)


def _manifest_name(root: Path) -> str | None:
    try:
        return json.loads((root / MANIFEST).read_text())["sweep"]["name"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (a temporary file renamed into place)."""
    path = Path(path)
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
    return read_runs(root, read_sweep(root)).to_pandas()
