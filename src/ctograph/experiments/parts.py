"""A folder of Parquet parts: rows stored in pieces, each complete or absent.

Layout of a part folder ``F``::

    F/part-<uuid>.parquet          the rows of one piece of work
    F/.part-<uuid>.parquet.tmp     a piece being written

A part is written to its temporary name and renamed into place with
``os.replace``, so it is either complete or absent. Each row has a key (the
values of the key columns); a key is written in one part only, so work killed
at any moment (SIGKILL included) and started again redoes exactly the keys not
stored. :meth:`PartStore.scan` finds the stored keys and the parts that cannot
be read (a torn write after a power cut), :meth:`PartStore.clean` deletes those
and the leftover temporary files.
"""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Sequence
from pathlib import Path

__all__ = ["PART_PREFIX", "PART_SUFFIX", "TMP_SUFFIX", "PartStore", "arrow_array"]

PART_PREFIX = "part-"
PART_SUFFIX = ".parquet"
TMP_SUFFIX = ".parquet.tmp"


class PartStore:
    """The parts of one folder, with their column types and their key columns.

    Parameters
    ----------
    folder : path
    columns : dict of str to str
        Column name -> Arrow type name (``"string"``, ``"int64"``, ``"float64"``,
        ``"bool"``), in the order of the stored columns.
    keys : sequence of str
        The columns whose values identify a row. With one key column a key is
        its value, with several the tuple of their values.

    Attributes
    ----------
    stored : set
        Keys in the complete parts, as of :meth:`scan` and the parts written since.
    """

    def __init__(self, folder, columns: dict[str, str], keys: Sequence[str]):
        self.folder = Path(folder)
        self.columns = dict(columns)
        self.keys = tuple(keys)
        self.stored: set = set()

    def parts(self) -> list[Path]:
        """The complete parts, in name order."""
        if not self.folder.is_dir():
            return []
        return sorted(self.folder.glob(f"{PART_PREFIX}*{PART_SUFFIX}"))

    def scan(self) -> list[Path]:
        """Read the keys of the complete parts into :attr:`stored`; return the unreadable parts.

        Without the folder, pyarrow is not even imported (a new store forks its
        workers before it).
        """
        self.stored = set()
        bad: list[Path] = []
        if not self.folder.is_dir():
            return bad
        import pyarrow.parquet as pq

        for path in self.parts():
            try:
                table = pq.ParquetFile(path).read(columns=list(self.keys), use_threads=False)
            except Exception:  # a torn or foreign file: its keys are redone
                bad.append(path)
                continue
            values = [table.column(k).to_pylist() for k in self.keys]
            self.stored.update(values[0] if len(values) == 1 else zip(*values, strict=True))
        return bad

    def clean(self, bad: Sequence[Path] = ()) -> None:
        """Delete the parts ``bad`` and every leftover temporary file."""
        for path in bad:
            path.unlink(missing_ok=True)
        if self.folder.is_dir():
            for path in self.folder.glob(f".{PART_PREFIX}*{TMP_SUFFIX}"):
                path.unlink(missing_ok=True)

    def write(self, columns: dict[str, Sequence]) -> Path:
        """Store rows as one new part, atomically; returns its path.

        ``columns`` maps every column to its values (one per row). Raises
        RuntimeError, writing nothing, if a key is stored already or repeats.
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
        self.folder.mkdir(parents=True, exist_ok=True)
        name = f"{PART_PREFIX}{uuid.uuid4().hex}"
        tmp = self.folder / f".{name}{TMP_SUFFIX}"
        final = self.folder / f"{name}{PART_SUFFIX}"
        pq.write_table(table, tmp, compression="zstd")
        os.replace(tmp, final)
        self.stored.update(keys)
        return final

    def _keys_of(self, columns: dict[str, Sequence]) -> list:
        values = [list(columns[k]) for k in self.keys]
        return values[0] if len(values) == 1 else list(zip(*values, strict=True))

    def read(self):
        """Every readable part's rows, as one pyarrow Table (empty if there are none)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        tables = []
        for path in self.parts():
            try:
                tables.append(pq.ParquetFile(path).read())
            except Exception:
                continue
        if not tables:
            return self.schema().empty_table()
        return pa.concat_tables(tables, promote_options="default")

    def remove(self) -> None:
        """Delete the folder and everything in it."""
        shutil.rmtree(self.folder, ignore_errors=True)

    def schema(self):
        """The pyarrow schema of the parts."""
        import pyarrow as pa

        types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(),
                 "bool": pa.bool_(), "binary": pa.binary()}  # fmt: skip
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
