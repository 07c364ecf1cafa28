"""Writing files so that each is either there whole or not at all.

:func:`atomic_path` hands out a temporary name beside the target; when the
block ends without an error the temporary file replaces the target in one
rename, otherwise it is removed. A reader never sees half a file, and an
interrupted write leaves nothing behind. :func:`atomic_group` does the same
for several files at once: either all of them are written or none.
:func:`check_writable` checks an output path before any work is done, so that
a run never computes for minutes and then fails to write.

Temporary names carry the writer's process id: a temporary file left by a
process that died (a crash, SIGKILL) is removed by the next write beside it.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator, Sequence
from pathlib import Path

from ctograph.constraints import ConfigError

__all__ = ["atomic_group", "atomic_path", "check_writable", "write_text"]

_TMP_SUFFIX = ".tmp"


def _usual_permissions(path) -> None:
    # a new file gets what the umask gives an ordinary new file
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale(path: Path) -> None:
    """Remove temporary files of ``path`` whose writer process is gone."""
    prefix = f".{path.name}."
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return
    for entry in entries:
        name = entry.name
        if not (name.startswith(prefix) and name.endswith(_TMP_SUFFIX)):
            continue
        pid = name[len(prefix) : -len(_TMP_SUFFIX)].split(".")[0]
        if pid.isdigit() and not _alive(int(pid)):
            with contextlib.suppress(OSError):
                entry.unlink()


def _temporary(path: Path) -> Path:
    return path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}{_TMP_SUFFIX}"


def check_writable(path, option: str, suffix: str | None = None) -> Path:
    """``path`` as a Path if a file can be written there; ConfigError (one line) if not.

    Parameters
    ----------
    path : str or Path
        The output file.
    option : str
        The option or field it came from, for the message (``"--save"``).
    suffix : str, optional
        The suffix the file name must have (``".npz"``), case-insensitive.
    """
    p = Path(path)
    where = f"{option} {str(p)!r}"
    if suffix is not None and p.suffix.lower() != suffix:
        raise ConfigError(f"{where}: the file name must end in {suffix}")
    if p.name in ("", ".", ".."):
        raise ConfigError(f"{where}: not a file name")
    if p.is_dir():
        raise ConfigError(f"{where}: is a directory")
    if p.exists() and not p.is_file():
        raise ConfigError(f"{where}: exists and is not a regular file")
    parent = p.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(f"{where}: {str(parent)!r} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{where}: the directory {str(parent)!r} is not writable")
    if p.exists() and not os.access(p, os.W_OK) and not os.access(p.parent, os.W_OK):
        raise ConfigError(f"{where}: not writable")
    return p


@contextlib.contextmanager
def atomic_path(path) -> Iterator[Path]:
    """A temporary path in ``path``'s folder, renamed onto ``path`` if the block succeeds.

    The folder is created if needed; the file gets the permissions an
    ordinary new file would get.
    """
    with atomic_group([path]) as tmp:
        yield tmp[0]


@contextlib.contextmanager
def atomic_group(paths: Sequence) -> Iterator[list[Path]]:
    """Temporary paths for several files, all renamed onto theirs if the block succeeds.

    If the block fails, no target is touched and every temporary file is removed.
    """
    targets = [Path(p) for p in paths]
    temps = []
    try:
        for target in targets:
            target.parent.mkdir(parents=True, exist_ok=True)
            _remove_stale(target)
            tmp = _temporary(target)
            tmp.touch()
            _usual_permissions(tmp)
            temps.append(tmp)
        yield list(temps)
        for tmp, target in zip(temps, targets, strict=True):
            os.replace(tmp, target)
    finally:
        for tmp in temps:
            with contextlib.suppress(OSError):
                tmp.unlink()


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
