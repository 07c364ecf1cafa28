"""Data files: those shipped with the package (``ctograph/data``), and reading a user's.

``table1.toml`` is the paper's Table 1 sweep (docs/model.md §8),
``table1-plus.toml`` the same with this package's planner and the ceiling
rho* (§9); ``paper_table1.csv`` holds the paper's published means and
standard deviations. :func:`read_user_text` reads a file a user names (a
sweep file, a comparison table, a store's manifest) as text, refusing with
one line what is not a regular file of a sane size (a directory, a FIFO,
``/dev/zero``) instead of hanging or filling the memory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ctograph.constraints import ConfigError

__all__ = ["MAX_TEXT_BYTES", "SHIPPED_SWEEPS", "read_user_text", "shipped_text"]

#: Sweeps shipped in ``ctograph/data``, runnable by name (``ctograph sweep table1-plus``).
SHIPPED_SWEEPS = {"table1": "table1.toml", "table1-plus": "table1-plus.toml"}
#: The largest text file read (a sweep file, a CSV of published values, a manifest).
MAX_TEXT_BYTES = 64_000_000


def shipped_text(name: str) -> str:
    """Text of the data file ``name`` shipped in ``ctograph/data``."""
    from importlib.resources import files

    return files("ctograph").joinpath("data", name).read_text()


def read_user_text(path, source: str, missing: str = "no such file") -> str:
    """The UTF-8 text of the regular file ``path``; ConfigError (one line) otherwise.

    Parameters
    ----------
    path : path
    source : str
        Names the file at the start of the message (``sweep file 'x.toml'``).
    missing : str
        What to say when there is no such file.
    """
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        kind = "a broken symbolic link" if path.is_symlink() else None
        raise ConfigError(f"{source}: {kind or missing}") from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{source}: cannot be read ({exc.__class__.__name__})") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{source}: is a directory, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{source}: not a regular file (a device, a pipe or a socket)")
    if info.st_size > MAX_TEXT_BYTES:
        raise ConfigError(
            f"{source}: {info.st_size:,} bytes, more than the {MAX_TEXT_BYTES:,} a text file "
            "of ctograph may have"
        )
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_TEXT_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{source}: cannot be read ({exc.strerror or exc})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{source}: not UTF-8 text (byte {exc.start})") from None
