"""The results store of a sweep: one Parquet row per run, written in atomic parts.

Layout of a store directory ``DIR``::

    DIR/sweep.json                 the manifest: the sweep the rows belong to, its run keys
    DIR/runs/part-<uuid>.parquet   rows of the runs of one finished chunk
    DIR/bounds/...                 rho* of its worlds (:mod:`ctograph.experiments.bound_store`)
    DIR/.lock                      held while a sweep writes (:mod:`ctograph.experiments.lock`)
    DIR/report.md, report.tex, report.csv, paired.csv, cells.csv, figures/*.png   (the report)

A store is recognised by its own manifest (``"kind": "ctograph sweep store"``).
A directory becomes a store only if it holds none of these names yet; nothing
that is not the store's own is ever deleted or overwritten: a folder with
someone else's ``report.md``, ``runs/`` or ``sweep.json``, or a file named like
a part that is not one, is refused with one line. Every change is made under
the store's lock, taken before anything else (:meth:`Store.prepare`).

The runs are a :class:`~ctograph.experiments.parts.PartStore` keyed by
``run_key``: each part is complete or absent and each run is in one part
only, so a sweep killed at any moment (SIGKILL included) and started again
skips exactly the runs stored and never stores one twice. Leftover temporary
files of the store are deleted; a part that cannot be read, or that repeats
the runs of another (a copy), is set aside with a warning and never counted
twice.

Every row says where it belongs: ``cell`` (the index of its cell in the
sweep's table order), ``cell_label`` (``base``, ``sensor_range=5``, ...) and
``sections`` (the one-parameter sections the cell is in: the base of a
one-at-a-time sweep is in all of them). Read it directly::

    import pandas as pd
    df = pd.read_parquet("results/table1/runs")          # one row per run
    df.groupby(["cell_label", "controller"]).rho.mean()   # per cell
    ur = df.explode("sections").query("sections == 'update_rate'")   # one section

    import duckdb
    duckdb.sql("SELECT cell_label, controller, avg(rho) FROM 'results/table1/runs/*.parquet' "
               "GROUP BY ALL")

or with :func:`load`, which returns the rows sorted by (cell, controller, seed).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctograph.atomic import write_text as _atomic_write
from ctograph.constraints import ConfigError
from ctograph.experiments.lock import LOCK, StoreLock
from ctograph.experiments.parts import PartStore, StoreError, arrow_array, warn
from ctograph.experiments.schema import (
    RESULT_COLUMNS,
    bound_columns,
    run_columns,
    world_columns,
)
from ctograph.experiments.shipped import read_user_text
from ctograph.experiments.sweep import Sweep, Task, parse_sweep

__all__ = [
    "BOUNDS",
    "KIND",
    "Manifest",
    "Store",
    "bound_parts",
    "check_store_root",
    "load",
    "matched_runs",
    "read_manifest",
    "read_runs",
    "read_sweep",
    "remove",
    "run_parts",
    "task_row",
    "write_text",
]

MANIFEST = "sweep.json"
RUNS = "runs"
BOUNDS = "bounds"
FIGURES = "figures"
#: Files of a store's report (in DIR) and the store's folders.
REPORT_FILES = ("report.md", "report.tex", "report.csv", "paired.csv", "cells.csv")
STORE_FOLDERS = (RUNS, BOUNDS, FIGURES)
#: The names a store writes in its directory: a directory holding one of them without
#: a manifest of ours is someone else's, and is refused.
STORE_NAMES = (MANIFEST, *REPORT_FILES, *STORE_FOLDERS)
FORMAT = 2
KIND = "ctograph sweep store"
#: The temporary names of :func:`ctograph.atomic.write_text` for the store's own files.
_TMP = re.compile(
    r"\.(" + "|".join(re.escape(n) for n in (MANIFEST, *REPORT_FILES)) + r")\..+\.tmp"
)
#: The figures a report writes (figures/<name>.png).
_FIGURE = re.compile(r"([a-z_]+|grid(-\d+)?)\.png")
_FIGURE_TMP = re.compile(r"\.([a-z_]+|grid(-\d+)?)\.png\..+\.tmp")


def run_parts(root) -> PartStore:
    """The run rows of the store directory ``root``, keyed by ``run_key``."""
    return PartStore(Path(root) / RUNS, run_columns(), ("run_key",))


def bound_parts(root) -> PartStore:
    """The bound rows of the store directory ``root``, keyed by ``(cell_key, seed)``."""
    return PartStore(Path(root) / BOUNDS, bound_columns(), ("cell_key", "seed"))


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically; StoreError (one line) if it cannot be written."""
    try:
        _atomic_write(path, text)
    except OSError as exc:
        raise StoreError(f"{path}: cannot be written ({exc.strerror or exc})") from None


# ------------------------------------------------------------------ manifest
@dataclass(frozen=True)
class Manifest:
    """What a store's ``sweep.json`` says.

    Attributes
    ----------
    sweep : Sweep
        The sweep, parsed again by this version.
    run_keys : frozenset of str
        The run keys the version that wrote it gave the sweep's runs (they differ
        from ``sweep``'s when the way keys are made has changed since).
    """

    sweep: Sweep
    run_keys: frozenset[str]


def _manifest_text(sweep: Sweep) -> str:
    keys = [t.key for t in sweep.tasks]
    data = {"kind": KIND, "format": FORMAT, "sweep": sweep.to_dict(), "run_keys": keys}
    return json.dumps(data, indent=1)


def _manifest_data(root: Path, option: str) -> dict[str, Any] | None:
    """The manifest of ``root`` as data; None without one; ConfigError if it is not ours."""
    path = root / MANIFEST
    if not path.exists() and not path.is_symlink():
        return None
    where = f"{option}={str(root)!r}"
    text = read_user_text(path, f"{where}: {MANIFEST}")
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        data = None
    ours = isinstance(data, dict) and isinstance(data.get("sweep"), dict)
    if ours and data.get("kind") != KIND:  # format 1 had no kind: its run_keys say it
        ours = data.get("format") == 1 and isinstance(data.get("run_keys"), list)
    if not ours:
        raise ConfigError(
            f"{where}: its {MANIFEST} is not the manifest of a ctograph store; "
            "nothing there is touched (choose another directory)"
        )
    return data


def read_manifest(root, option: str = "results") -> Manifest:
    """The manifest of the store directory ``root``; ConfigError if ``root`` is not a store."""
    root = Path(root)
    if not root.is_dir():
        raise ConfigError(f"{option}={str(root)!r}: not a sweep store (no such directory)")
    data = _manifest_data(root, option)
    if data is None:
        raise ConfigError(f"{option}={str(root)!r}: not a sweep store (no {MANIFEST})")
    sweep = parse_sweep(data["sweep"], source=f"{option}={str(root)!r}: {MANIFEST}")
    keys = data.get("run_keys")
    keys = frozenset(k for k in keys if isinstance(k, str)) if isinstance(keys, list) else None
    return Manifest(sweep, keys if keys is not None else frozenset(t.key for t in sweep.tasks))


def read_sweep(root) -> Sweep:
    """The sweep a store directory was written for (from its ``sweep.json``)."""
    return read_manifest(root).sweep


def check_store_root(root: Path, option: str = "out") -> dict[str, Any] | None:
    """Check that ``root`` is a store or can become one; its manifest data (None if new).

    Raises ConfigError when ``root`` is a file, lies under a file, has a
    manifest that is not a ctograph store's, or holds without a manifest one
    of the names a store writes (someone else's ``report.md``, ``runs/``...).
    """
    where = f"{option}={str(root)!r}"
    if not str(root).strip():
        raise ConfigError(f"{option}='': must name a directory")
    for parent in (root, *root.parents):
        if parent.exists() and not parent.is_dir():
            what = "exists and is not a directory" if parent == root else f"{parent} is a file"
            raise ConfigError(f"{where}: {what}")
        if parent.exists():
            break
    if not root.exists():
        return None
    data = _manifest_data(root, option)
    if data is None:
        taken = [n for n in STORE_NAMES if (root / n).exists() or (root / n).is_symlink()]
        if taken:
            raise ConfigError(
                f"{where}: not a ctograph store, but holds {taken[0]!r}, which a store "
                "would write; nothing there is touched (choose another directory)"
            )
    return data


# --------------------------------------------------------------------- store
class Store:
    """A store directory for one sweep.

    Build it with :meth:`open`, which validates and writes nothing;
    :meth:`prepare` then takes the lock, checks again, cleans up and writes
    the manifest.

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
        self._created = False

    @property
    def stored(self) -> set[str]:
        """Run keys already stored (usable parts only)."""
        return self.runs.stored

    # -------------------------------------------------------------- opening
    @classmethod
    def open(cls, root, sweep: Sweep, fresh: bool = False) -> Store:
        """Check that ``root`` can hold ``sweep``, writing nothing.

        Raises ConfigError when ``root`` is a file, is not a store but holds
        what a store would write, or is in use by another sweep process. The
        runs of another sweep in it are found by :meth:`prepare`.
        """
        store = cls(root, sweep, fresh)
        check_store_root(store.root)
        if store.root.is_dir():
            store.lock.check_free()
        return store

    def prepare(self) -> None:
        """Take the lock first; check again under it; apply ``fresh``; clean; write the manifest.

        On a refusal nothing is left of this call (a directory it created is
        removed again).
        """
        if not self.root.exists():
            try:
                self.root.mkdir(parents=True)
            except OSError as exc:
                raise StoreError(
                    f"out={str(self.root)!r}: cannot be created ({exc.strerror or exc})"
                ) from None
            self._created = True
        try:
            self.lock.acquire()
            self._prepare_locked()
        except BaseException:
            self.close()
            if self._created:
                (self.root / LOCK).unlink(missing_ok=True)
                for sub in (self.root / RUNS, self.root):
                    try:
                        sub.rmdir()
                    except OSError:
                        pass
            raise

    def _prepare_locked(self) -> None:
        check_store_root(self.root)  # as it is now that no one else can change it
        found = self.runs.scan()
        bounds = bound_parts(self.root).scan().foreign if self._fresh else []
        for folder, (path, why) in [(RUNS, f) for f in found.foreign] + [
            (BOUNDS, f) for f in bounds
        ]:
            raise StoreError(
                f"out={str(self.root)!r}: {path.name} in {folder}/ is not a part of this store "
                f"({why}); nothing is touched (move it away)"
            )
        if self._fresh:
            remove(self.root)
            found = self.runs.scan()
        foreign = self.stored - set(self.sweep.keys)
        if foreign:
            other = _manifest_name(self.root)
            raise ConfigError(
                f"out={str(self.root)!r}: holds {len(foreign)} runs of another sweep"
                f"{f' ({other!r})' if other else ''} that are not part of {self.sweep.name!r}; "
                "use --fresh to start over or another --out"
            )
        self.runs.set_aside(found)
        self.runs.clean()
        clean_temporary(self.root)
        write_text(self.root / MANIFEST, _manifest_text(self.sweep))
        self.runs.folder.mkdir(exist_ok=True)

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
    cell = sweep.cells[task.cell]
    row = {
        "run_key": task.key,
        "cell_key": cell.key,
        "cell": cell.index,
        "cell_label": cell.label,
        "sections": list(sweep.sections_of(cell.index)),
        "controller": sweep.controllers[task.controller].label,
        "algorithm": task.spec.name,
        "params": task.spec.params_json(),
        "seed": task.seed,
    }
    for name in world_columns():
        row[name] = getattr(task.scenario, name)
    return row


def clean_temporary(root) -> None:
    """Delete the temporary files the store's own atomic writes left (report, figures)."""
    root = Path(root)
    for folder, own in ((root, _TMP), (root / FIGURES, _FIGURE_TMP)):
        if folder.is_dir():
            for path in folder.glob(".*.tmp"):
                if own.fullmatch(path.name) and path.is_file():
                    path.unlink(missing_ok=True)


def remove(root) -> None:
    """Delete a store's own files (runs, bounds, report, figures); nothing else.

    Only the parts the store wrote (by their names), the report's files and
    figures go; a folder goes only if it is empty then. Call it under the
    store's lock, on a directory :func:`check_store_root` accepted.
    """
    root = Path(root)
    run_parts(root).remove_own()
    bound_parts(root).remove_own()
    figures = root / FIGURES
    if figures.is_dir():
        for path in figures.iterdir():
            if _FIGURE.fullmatch(path.name) and path.is_file():
                path.unlink()
        try:
            figures.rmdir()
        except OSError:
            pass
    for name in REPORT_FILES:
        path = root / name
        if path.is_file():
            path.unlink()


# ------------------------------------------------------------------- reading
def matched_runs(root, sweep: Sweep, run_keys=None):
    """The stored rows of ``sweep`` and, for each, the index of its task in ``sweep.tasks``.

    A row belongs to a task when its ``run_key`` is the task's key. A row whose
    key is one the store's manifest lists (``run_keys``) but this version
    makes otherwise (the way keys are made changed since) is matched by what
    it says it is: its world's fields, controller label, algorithm, parameters
    and seed. Two rows of one task: the first is kept, with a warning. Rows of
    runs not in the sweep are left out.

    Returns
    -------
    table : pyarrow.Table
        Sorted by (cell, controller, seed).
    tasks : numpy.ndarray of int64
        The task index of each row of ``table``.
    """
    import numpy as np
    import pyarrow as pa

    table = run_parts(root).read()
    keys = table.column("run_key").to_pylist()
    rank = {t.key: i for i, t in enumerate(sweep.tasks)}
    index = np.array([rank.get(k, -1) for k in keys], dtype=np.int64)
    if run_keys and (index < 0).any():
        by_content = _content_index(sweep, table.schema.names)
        if by_content is not None:
            content = _content_of(table, by_content[0])
            for i in np.flatnonzero(index < 0):
                if keys[i] in run_keys:
                    index[i] = by_content[1].get(content(i), -1)
    seen, keep = set(), []
    for i, t in enumerate(index.tolist()):
        keep.append(t >= 0 and t not in seen)
        if t >= 0 and t in seen:
            warn(f"{root}: the run {keys[i]!r} is stored twice; counted once")
        seen.add(t)
    rows = np.flatnonzero(keep)
    order = rows[np.argsort(index[rows], kind="stable")]
    return table.take(arrow_array(order, pa.int64())), index[order]


_IDENTITY = ("controller", "algorithm", "params", "seed")


def _content_index(sweep: Sweep, columns: list[str]):
    """(the columns a row is matched on, their values -> task index), or None."""
    if any(c not in columns for c in _IDENTITY):
        return None
    fields = tuple(f for f in world_columns() if f in columns)
    out = {}
    labels = [c.label for c in sweep.controllers]
    for i, t in enumerate(sweep.tasks):
        world = tuple(getattr(t.scenario, f) for f in fields)
        out[(world, labels[t.controller], t.spec.name, t.spec.params_json(), t.seed)] = i
    return fields, out


def _content_of(table, fields):
    cols = {c: table.column(c).to_pylist() for c in (*fields, *_IDENTITY)}

    def content(i: int):
        world = tuple(cols[f][i] for f in fields)
        return (world, *(cols[c][i] for c in _IDENTITY))

    return content


def read_runs(root, sweep: Sweep | None = None):
    """The stored rows of a sweep in ``root``, as a pyarrow Table in table order.

    ``sweep``: by default the store's own (its manifest). Sorted by (cell,
    controller, seed); rows of runs that are not part of the sweep are left out.
    """
    manifest = read_manifest(root)
    sweep = manifest.sweep if sweep is None else sweep
    return matched_runs(root, sweep, manifest.run_keys)[0]


def _manifest_name(root: Path) -> str | None:
    try:
        return json.loads((root / MANIFEST).read_text())["sweep"]["name"]
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return None


def load(root):
    """The stored rows of a sweep as a pandas DataFrame, sorted by (cell, controller, seed)."""
    return read_runs(root).to_pandas()
