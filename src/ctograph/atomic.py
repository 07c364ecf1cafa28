"""Writing a file so that it is either there whole or not at all.

:func:`atomic_path` hands out a temporary name beside the target; when the
block ends without an error the temporary file replaces the target in one
rename, otherwise it is removed. A reader never sees half a file, and an
interrupted write leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "write_text"]


def _usual_permissions(path) -> None:
    # mkstemp creates 0600; give the file what the umask gives an ordinary new file
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


@contextlib.contextmanager
def atomic_path(path) -> Iterator[Path]:
    """A temporary path in ``path``'s folder, renamed onto ``path`` if the block succeeds.

    The folder is created if needed; the file gets the permissions an
    ordinary new file would get.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    _usual_permissions(tmp)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
