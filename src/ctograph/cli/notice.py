"""Say so on standard error while numba compiles (with a spinner), and how far a long run is.

A controller's kernels are compiled on its first run on a machine, and loaded
from the on-disk cache afterwards. Compiling takes seconds; loading a fraction
of one. :func:`compile_notice` listens to numba's compile events and shows
"compiling kernels for NAME, once ..." from the moment a compilation starts
(loading from the cache raises no such event, so then nothing is shown).

Ctrl-C while numba compiles ends the command at once (status 130): numba turns
a KeyboardInterrupt inside its compiler into an unrelated error (or loses it),
and a compilation leaves nothing of ours half-written (numba writes each cache
file whole, through a temporary file).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

__all__ = ["compile_notice", "run_progress"]


class _Notice:
    def __init__(self, label: str, quiet: bool):
        self.label = label
        self.quiet = quiet
        self.status = None
        self.started = None
        self.depth = 0  # numba's compile events nest
        self.previous_handler = signal.default_int_handler

    def on_start(self, event) -> None:
        self.depth += 1
        if self.started is not None:
            return
        self.started = time.perf_counter()
        text = f"compiling kernels for {self.label}, once (later runs load them from the cache) ..."
        if self.quiet:
            return
        if sys.stderr.isatty():
            from rich.console import Console

            self.status = Console(stderr=True).status(text, spinner="dots")
            self.status.start()
        else:
            print(text, file=sys.stderr, flush=True)

    def on_end(self, event) -> None:
        self.depth = max(self.depth - 1, 0)

    def interrupt(self, signum, frame) -> None:
        """SIGINT: while compiling, exit now with 130; otherwise KeyboardInterrupt as usual."""
        if self.depth == 0:
            handler = self.previous_handler
            if callable(handler):
                handler(signum, frame)
            elif handler != signal.SIG_IGN:
                signal.default_int_handler(signum, frame)
            return
        if self.status is not None:
            self.status.stop()
        print("ctograph: interrupted (while compiling kernels; nothing was written)",
              file=sys.stderr, flush=True)  # fmt: skip
        os._exit(130)

    def close(self) -> None:
        if self.status is not None:
            self.status.stop()
        if self.started is not None and not self.quiet:
            took = time.perf_counter() - self.started
            print(f"compiled in {took:.0f} s", file=sys.stderr, flush=True)


@contextlib.contextmanager
def compile_notice(label: str, quiet: bool = False):
    """Within the block, announce the first numba compilation (of kernels for ``label``)."""
    from numba.core import event

    notice = _Notice(label, quiet)

    class Listener(event.Listener):
        def on_start(self, ev):
            notice.on_start(ev)

        def on_end(self, ev):
            notice.on_end(ev)

    listener = Listener()
    event.register("numba:compile", listener)
    main_thread = threading.current_thread() is threading.main_thread()
    if main_thread:
        notice.previous_handler = signal.signal(signal.SIGINT, notice.interrupt)
    try:
        yield notice
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, notice.previous_handler)
        event.unregister("numba:compile", listener)
        notice.close()


@contextlib.contextmanager
def run_progress(quiet: bool = False):
    """A ``progress(done, total)`` callback that shows a progress bar on a terminal's stderr.

    Nothing is shown for a run that ends within a second of its first report,
    nor when stderr is not a terminal (a log file gets no bar) or ``quiet``.
    """
    if quiet or not sys.stderr.isatty():
        yield None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(
        TextColumn("steps"), BarColumn(), TextColumn("{task.completed:,}/{task.total:,}"),
        TimeRemainingColumn(), transient=True, console=None,
    )  # fmt: skip
    state = {"task": None, "since": time.perf_counter()}

    def report(done: int, total: int) -> None:
        if state["task"] is None:
            if time.perf_counter() - state["since"] < 1.0:
                return
            bar.start()
            state["task"] = bar.add_task("run", total=total)
        bar.update(state["task"], completed=done)

    try:
        yield report
    finally:
        if state["task"] is not None:
            bar.stop()
