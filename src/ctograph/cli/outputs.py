"""Output files of the commands that show a run: options as data, checks, and the progress bar.

Every output path is checked by :func:`check_output` before anything is
computed: its ending, then :func:`ctograph.atomic.check_writable` (no
directory, a folder that can be written). The views write their files
atomically (:mod:`ctograph.atomic`).
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from ctograph.atomic import check_writable
from ctograph.cli.options import Opt
from ctograph.constraints import ConfigError

__all__ = ["ANIMATION_OPTIONS", "check_animation_options", "check_output", "render_progress"]

#: ``--every``, ``--fps`` and ``--dpi``: shared by ``run --animate`` and ``animate``.
ANIMATION_OPTIONS = (
    Opt("every", int, 1, ("--every",), "Animation: show every K-th step (and the last)."),
    Opt("fps", float, 30.0, ("--fps",), "Animation: frames per second (a GIF holds at most 50)."),
    Opt("dpi", float, 100.0, ("--dpi",),
        "Animation: pixels per inch of the 10.24 x 5.12 inch frame (100: 1024 x 512)."),
)  # fmt: skip


def check_output(path: Path, option: str, suffixes: tuple[str, ...]) -> Path:
    """``path`` if a file of one of ``suffixes`` can be written there; ConfigError if not.

    Parameters
    ----------
    path : Path
        The file to write.
    option : str
        The option that names it, for the message (``"--trace"``).
    suffixes : tuple of str
        Allowed endings, lower case (``(".parquet", ".csv")``).
    """
    if path.suffix.lower() not in suffixes:
        raise ConfigError(
            f"{option} {str(path)!r}: the file name must end in {' or '.join(suffixes)}"
        )
    return check_writable(path, option)


def check_animation_options(path: Path | None, every: int, fps: float, dpi: float) -> None:
    """Refuse bad ``--every``/``--fps``/``--dpi`` and an animation that cannot be written."""
    from ctograph.viz.animate import ANIMATION_SUFFIXES, check_animation

    if path is not None:
        check_output(path, "--animate", ANIMATION_SUFFIXES)
        check_animation(path, every, fps, dpi)


@contextlib.contextmanager
def render_progress(what: str, quiet: bool = False):
    """A progress bar on standard error while frames are rendered; yields ``update(done, total)``.

    Off a terminal (or with ``quiet``) it prints nothing.
    """
    if quiet or not sys.stderr.isatty():
        yield lambda done, total: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress(
        f"[progress.description]{what}", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
        console=Console(stderr=True), transient=True,
    ) as bar:  # fmt: skip
        task = bar.add_task(what, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update
