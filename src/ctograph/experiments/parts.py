"""A folder of Parquet parts: rows stored in pieces, each complete or absent.

Layout of a part folder ``F``::

    F/part-<uuid>.parquet          the rows of one piece of work
    F/.part-<uuid>.parquet.tmp     a piece being written
    F/_set_aside/...               parts found unreadable or duplicated, kept as they were

A part is written to its temporary name and renamed into place with
``os.replace``, so it is either complete or absent. Each row has a key (the
values of the key columns); a key is written in one part only, so work killed
at any moment (SIGKILL included) and started again redoes exactly the keys not
stored.

:meth:`PartStore.scan` finds the stored keys and every part that is not
plainly one of this folder's: a part that cannot be read (torn by a power
cut), one whose keys another part holds already (a copy under another name),
and a file that is not a part of this kind at all (no key column: someone
else's). The first two are set aside by :meth:`PartStore.set_aside` (moved,
byte for byte, into ``F/_set_aside``, where neither pandas, pyarrow nor
DuckDB's ``F/*.parquet`` read them) with a warning naming the file; the
third is never touched: the caller refuses to go on. :meth:`PartStore.clean`
deletes the temporary files of earlier crashes, and only those. A write that
fails (a full disk) leaves no temporary file and raises :class:`StoreError`.
"""

from __future__ import annotations

import os
import re
import uuid
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ctograph.constraints import ConfigError

__all__ = [
    "PART_PREFIX",
    "PART_SUFFIX",
    "SET_ASIDE",
    "TMP_SUFFIX",
    "PartStore",
    "Scan",
    "StoreError",
    "StoreWarning",
    "arrow_array",
]

PART_PREFIX = "part-"
PART_SUFFIX = ".parquet"
TMP_SUFFIX = ".parquet.tmp"
#: Folder (inside a part folder) of the parts set aside; ``_`` hides it from readers.
SET_ASIDE = "_set_aside"
#: The names this module gives parts and their temporary files.
PART_NAME = re.compile(r"part-[0-9a-f]{32}\.parquet")
TMP_NAME = re.compile(r"\.part-[0-9a-f]{32}\.parquet\.tmp")


class StoreError(ConfigError):
    """A store cannot be written or read as it is (a full disk, someone else's file in it)."""


class StoreWarning(UserWarning):
    """Something in a store was not as written (a torn or duplicated part), and was set aside."""


def warn(message: str) -> None:
    """Warn (:class:`StoreWarning`) with ``message``."""
    warnings.warn(message, StoreWarning, stacklevel=3)


@dataclass
class Scan:
    """What :meth:`PartStore.scan` found besides the stored keys.

    Attributes
    ----------
    unreadable : list of Path
        Parts that cannot be read (torn); their keys are not stored.
    duplicate : list of Path
        Parts holding a key that an earlier part (in name order) holds.
    foreign : list of (Path, str)
        Files named like parts that are not parts of this folder, and why.
    """

    unreadable: list[Path] = field(default_factory=list)
    duplicate: list[Path] = field(default_factory=list)
    foreign: list[tuple[Path, str]] = field(default_factory=list)


class PartStore:
    """The parts of one folder, with their column types and their key columns.

    Parameters
    ----------
    folder : path
    columns : dict of str to str
        Column name -> Arrow type name (``"string"``, ``"int64"``, ``"float64"``,
        ``"bool"``, ``"list<string>"``), in the order of the stored columns.
    keys : sequence of str
        The columns whose values identify a row. With one key column a key is
        its value, with several the tuple of their values.

    Attributes
    ----------
    stored : set
        Keys in the usable parts, as of :meth:`scan` and the parts written since.
    """

    def __init__(self, folder, columns: dict[str, str], keys: Sequence[str]):
        self.folder = Path(folder)
        self.columns = dict(columns)
        self.keys = tuple(keys)
        self.stored: set = set()

    def parts(self) -> list[Path]:
        """The files named like parts, in name order."""
        if not self.folder.is_dir():
            return []
        return sorted(p for p in self.folder.glob(f"{PART_PREFIX}*{PART_SUFFIX}") if p.is_file())

    def _check_keys(self, schema) -> str | None:
        """Why a readable Parquet file is not a part of this folder (None if it is)."""
        import pyarrow as pa

        want = self.schema()
        for k in self.keys:
            if k not in schema.names:
                return f"it has no {k!r} column"
            if schema.field(k).type != want.field(k).type and not (
                pa.types.is_large_string(schema.field(k).type)
            ):
                return f"its {k!r} column is {schema.field(k).type}, not {want.field(k).type}"
        return None

    def scan(self) -> Scan:
        """Read the keys of the usable parts into :attr:`stored`; report the others.

        Without the folder, pyarrow is not even imported (a new store forks its
        workers before it).
        """
        self.stored = set()
        found = Scan()
        if not self.folder.is_dir():
            return found
        import pyarrow.parquet as pq

        for path in self.parts():
            try:
                pf = pq.ParquetFile(path)
                why = self._check_keys(pf.schema_arrow)
                if why is None:
                    table = pf.read(columns=list(self.keys), use_threads=False)
            except Exception:  # torn, or not Parquet at all
                if PART_NAME.fullmatch(path.name):
                    found.unreadable.append(path)
                else:
                    found.foreign.append((path, "it is not a Parquet file"))
                continue
            if why is not None:
                found.foreign.append((path, why))
                continue
            values = [table.column(k).to_pylist() for k in self.keys]
            keys = values[0] if len(values) == 1 else list(zip(*values, strict=True))
            if len(set(keys)) != len(keys) or not self.stored.isdisjoint(keys):
                found.duplicate.append(path)
                continue
            self.stored.update(keys)
        return found

    def set_aside(self, found: Scan) -> None:
        """Move the unreadable and duplicated parts of ``found`` into ``_set_aside``, warning."""
        for path, why in [(p, "cannot be read (torn?)") for p in found.unreadable] + [
            (p, "holds runs another part holds (a copy?)") for p in found.duplicate
        ]:
            target = self.folder / SET_ASIDE / path.name
            target.parent.mkdir(exist_ok=True)
            n = 1
            while target.exists():
                target = target.with_name(f"{path.stem}.{n}{PART_SUFFIX}")
                n += 1
            os.replace(path, target)
            warn(f"{path}: {why}; set aside as {target} (its rows are not counted)")

    def clean(self) -> None:
        """Delete the temporary files that earlier, interrupted writes left (only those)."""
        if self.folder.is_dir():
            for path in self.folder.glob(f".{PART_PREFIX}*{TMP_SUFFIX}"):
                if TMP_NAME.fullmatch(path.name) and path.is_file():
                    path.unlink(missing_ok=True)

    def write(self, columns: dict[str, Sequence]) -> Path:
        """Store rows as one new part, atomically; returns its path.

        ``columns`` maps every column to its values (one per row). Raises
        RuntimeError, writing nothing, if a key is stored already or repeats;
        StoreError, leaving no file behind, if the part cannot be written.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        keys = self._keys_of(columns)
        if not keys:
            raise ValueError("empty part")
        again = self.stored.intersection(keys)
        if again or len(set(keys)) != len(keys):
            raise RuntimeError(f"key {sorted(again or keys)[0]!r} is already stored")
        schema = self.schema()
        table = pa.Table.from_arrays(
            [arrow_array(columns[f.name], f.type) for f in schema], schema=schema
        )
        name = f"{PART_PREFIX}{uuid.uuid4().hex}"
        tmp = self.folder / f".{name}{TMP_SUFFIX}"
        final = self.folder / f"{name}{PART_SUFFIX}"
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            pq.write_table(table, tmp, compression="zstd")
            os.replace(tmp, final)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise StoreError(
                f"{self.folder}: cannot write a part ({exc.strerror or exc}); "
                f"the {len(self.stored):,} rows stored before are kept"
            ) from None
        finally:
            if tmp.exists():  # interrupted (Ctrl-C) between the write and the rename
                tmp.unlink(missing_ok=True)
        self.stored.update(keys)
        return final

    def _keys_of(self, columns: dict[str, Sequence]) -> list:
        values = [list(columns[k]) for k in self.keys]
        return values[0] if len(values) == 1 else list(zip(*values, strict=True))

    def read(self):
        """The rows of the usable parts, as one pyarrow Table (empty if there are none).

        Parts that cannot be read, that are not parts of this folder, or whose
        keys an earlier part holds are left out, each with a warning naming
        the file (nothing is moved: reading changes nothing).
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        tables, seen = [], set()
        for path in self.parts():
            try:
                pf = pq.ParquetFile(path)
                why = self._check_keys(pf.schema_arrow)
                table = pf.read() if why is None else None
            except Exception:
                warn(f"{path}: cannot be read (torn?); its rows are not counted")
                continue
            if why is not None:
                warn(f"{path}: not a part of this store ({why}); left out")
                continue
            values = [table.column(k).to_pylist() for k in self.keys]
            keys = values[0] if len(values) == 1 else list(zip(*values, strict=True))
            if len(set(keys)) != len(keys) or not seen.isdisjoint(keys):
                warn(f"{path}: holds rows another part holds (a copy?); counted once")
                fresh = [k not in seen for k in keys]
                first = {}
                for i, k in enumerate(keys):
                    first.setdefault(k, i)
                keep = [
                    ok and first[k] == i for i, (k, ok) in enumerate(zip(keys, fresh, strict=True))
                ]
                table = table.filter(pa.array(keep, pa.bool_()))
                keys = [k for k, ok in zip(keys, keep, strict=True) if ok]
            seen.update(keys)
            tables.append(table)
        if not tables:
            return self.schema().empty_table()
        return pa.concat_tables(tables, promote_options="permissive")

    def remove_own(self) -> int:
        """Delete the parts this module wrote (by their names) and temporary files; the count.

        Nothing else in the folder is touched: the folder itself goes only if
        it is empty then.
        """
        n = 0
        for path in self.parts():
            if PART_NAME.fullmatch(path.name):
                path.unlink(missing_ok=True)
                n += 1
        self.clean()
        self.stored = set()
        try:
            self.folder.rmdir()
        except OSError:  # not empty (set-aside parts, a user's files), or absent
            pass
        return n

    def schema(self):
        """The pyarrow schema of the parts."""
        import pyarrow as pa

        types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(),
                 "bool": pa.bool_(), "list<string>": pa.list_(pa.string()),
                 "binary": pa.binary()}  # fmt: skip
        return pa.schema([(name, types[t]) for name, t in self.columns.items()])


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
    if pa.types.is_list(type_) and pa.types.is_string(type_.value_type):
        if all(type(v) in (list, tuple) and all(type(x) is str for x in v) for v in values):
            offsets = np.zeros(n + 1, dtype=np.int32)
            np.cumsum([len(v) for v in values], out=offsets[1:])
            flat = arrow_array([x for v in values for x in v], pa.string())
            return pa.ListArray.from_arrays(_int32(offsets), flat)
        return pa.array(values, type=type_)
    if str(type_) == "binary":
        return _binary_array(values)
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


def _int32(offsets):
    import pyarrow as pa

    return pa.Array.from_buffers(pa.int32(), len(offsets), [None, pa.py_buffer(offsets)])


def _binary_array(values):
    """:func:`arrow_array` of bytes and None (null), from buffers too."""
    import numpy as np
    import pyarrow as pa

    if not all(v is None or type(v) is bytes for v in values):
        return pa.array(values, type=pa.binary())
    n = len(values)
    valid = np.array([v is not None for v in values], dtype=bool)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum([len(v) if v is not None else 0 for v in values], out=offsets[1:])
    if offsets[-1] >= 2**31 - 1:
        return pa.array(values, type=pa.binary())
    bitmap = None if valid.all() else pa.py_buffer(np.packbits(valid, bitorder="little"))
    data = pa.py_buffer(b"".join(v for v in values if v is not None))
    buffers = [bitmap, pa.py_buffer(offsets.astype(np.int32)), data]
    return pa.Array.from_buffers(pa.binary(), n, buffers, null_count=int(n - valid.sum()))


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
