"""Built road graphs cached on disk, keyed by the content of their source.

The first load of a map reads, projects and builds it; the result is kept in
``<cache>/roads/<key>.npz``, where ``key`` hashes the source file's bytes,
the build options and :data:`~ctograph.roads.build.BUILDER_VERSION`. The
next load, in this process or another, reads the arrays back (milliseconds).
A changed file has another key, so a stale graph is never served. The cache
folder is ``$CTOGRAPH_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/ctograph``,
else ``~/.cache/ctograph``; a cache that cannot be written is skipped.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.graph import RoadGraph

__all__ = ["cache_dir", "file_digest", "read_cached", "write_cached"]

_ARRAYS = ("xy", "indptr", "indices", "lengths", "edges")
_CHUNK = 1 << 20


def cache_dir() -> Path:
    """The folder of cached road graphs (module docstring)."""
    root = os.environ.get("CTOGRAPH_CACHE_DIR")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(xdg, "ctograph")
    return Path(root) / "roads"


@functools.lru_cache(maxsize=256)
def _digest(path: str, size: int, mtime_ns: int, inode: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def file_digest(path) -> str:
    """sha256 (hex) of a file's bytes; computed once per version of the file in a process."""
    st = os.stat(path)
    return _digest(os.path.realpath(path), st.st_size, st.st_mtime_ns, st.st_ino)


def _file(key: str) -> Path:
    return cache_dir() / f"{key}.npz"


def read_cached(key: str) -> RoadGraph | None:
    """The cached graph of ``key``, or None (absent or unreadable)."""
    path = _file(key)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {name: z[name] for name in _ARRAYS}
            arrays["speeds"] = z["speeds"] if "speeds" in z.files else None
            meta = json.loads(str(z["meta"]))
        return RoadGraph(
            **arrays,
            notes=tuple(meta["notes"]),
            extent=None if meta["extent"] is None else tuple(meta["extent"]),
            crs=meta["crs"],
            origin=tuple(meta["origin"]),
            attribution=meta["attribution"],
        )
    except (OSError, KeyError, ValueError, TypeError):
        return None


def write_cached(key: str, graph: RoadGraph) -> None:
    """Keep ``graph`` under ``key``; silently skipped where the cache cannot be written."""
    meta = {
        "notes": list(graph.notes),
        "extent": None if graph.extent is None else list(graph.extent),
        "crs": graph.crs,
        "origin": list(graph.origin),
        "attribution": graph.attribution,
    }
    arrays = {n: getattr(graph, n) for n in _ARRAYS}
    if graph.speeds is not None:
        arrays["speeds"] = graph.speeds
    try:
        with atomic_path(_file(key)) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
    except OSError:
        pass
