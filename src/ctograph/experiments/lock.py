"""The lock of a store directory: one process writes a store at a time.

``DIR/.lock`` is held (``flock``, exclusive, never waited for) while a sweep
or a bound computation writes ``DIR``; another one finds it taken and stops
with a :class:`~ctograph.constraints.ConfigError` before writing anything.
The lock's descriptor stays this process's: every process it forks (the
workers of a local pool) closes it at once (``os.register_at_fork``), so the
lock goes with this process, whatever its workers do.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from ctograph.constraints import ConfigError

__all__ = ["LOCK", "StoreLock"]

LOCK = ".lock"
#: Descriptors of the locks this process holds; a forked child closes them.
_HELD: set[int] = set()


def _close_in_child() -> None:
    for fd in _HELD:
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_in_child)


class StoreLock:
    """The lock of the store directory ``root``.

    Parameters
    ----------
    root : path
        The store directory (``root/.lock`` is the lock file).
    option : str, default "out"
        The option that named ``root``, for the error message.

    Examples
    --------
    >>> import tempfile
    >>> root = tempfile.mkdtemp()
    >>> with StoreLock(root) as lock:
    ...     held = lock.fd is not None
    >>> held, lock.fd
    (True, None)
    """

    def __init__(self, root, option: str = "out"):
        self.path = Path(root) / LOCK
        self.option = option
        self.fd: int | None = None

    def _busy(self) -> ConfigError:
        return ConfigError(
            f"{self.option}={str(self.path.parent)!r}: in use by another running sweep"
        )

    def check_free(self) -> None:
        """Raise ConfigError if another process holds the lock (creates nothing)."""
        if not self.path.exists():
            return
        import fcntl

        fd = os.open(self.path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
        except BlockingIOError:
            raise self._busy() from None
        finally:
            os.close(fd)

    def acquire(self) -> StoreLock:
        """Take the lock (creating the lock file), or raise ConfigError if it is taken."""
        import fcntl

        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise self._busy() from None
        self.fd = fd
        _HELD.add(fd)
        return self

    def release(self) -> None:
        """Let the lock go (nothing happens if it is not held)."""
        if self.fd is not None:
            _HELD.discard(self.fd)
            os.close(self.fd)
            self.fd = None

    def __enter__(self) -> StoreLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
