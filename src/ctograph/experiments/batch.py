"""Work in chunks: packing it, storing each chunk's results as they come, showing progress.

Runs (:mod:`ctograph.experiments.runner`) and bounds
(:mod:`ctograph.experiments.bounds`) both go this way: the items not stored
yet are packed into chunks (:func:`pack`), each chunk is one task
(:func:`ctograph.experiments.execute.execute`), and every result is stored
as one part by this process as soon as it arrives (:func:`store_results`),
with a progress bar (:class:`Progress`).
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterable, Sequence
from typing import TypeVar

from ctograph.constraints import ConfigError

__all__ = [
    "CHUNKS_PER_WORKER",
    "PLAN_NOTICE",
    "Progress",
    "check_chunk_size",
    "pack",
    "planning",
    "store_results",
]

#: Chunks per worker the work is split into (load balance vs per-task overhead).
CHUNKS_PER_WORKER = 8
#: At least this many chunks (so that a progress bar moves and a resume loses little).
MIN_CHUNKS = 16

#: Plans of at least this many items are announced while they are made (a second or more).
PLAN_NOTICE = 50_000

T = TypeVar("T")


@contextlib.contextmanager
def planning(label: str, n_items: int, unit: str, quiet: bool):
    """Say on standard error that a large plan is being made, and how long it took.

    Expanding, keying and packing a million runs, and reading which of them a
    store holds, takes seconds: plans of :data:`PLAN_NOTICE` items or more
    are announced, so that a long silence is never a hang.
    """
    import sys

    show = not quiet and n_items >= PLAN_NOTICE
    if show:
        print(f"{label}: planning {n_items:,} {unit} (their keys, what the store holds, the "
              "chunks) ...", file=sys.stderr, flush=True)  # fmt: skip
    t0 = time.perf_counter()
    yield
    if show:
        print(f"{label}: planned in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)


def check_chunk_size(chunk_size) -> None:
    """Raise ConfigError unless ``chunk_size`` is None or an integer >= 1."""
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ConfigError(f"chunk_size={chunk_size!r}: must be an integer >= 1")


def pack(
    groups: Sequence[Sequence[T]], workers: int, chunk_size: int | None, max_chunk: int
) -> list[list[T]]:
    """Pack groups of items into chunks of about ``chunk_size`` items; a group is never split.

    Parameters
    ----------
    groups : sequence of sequences
        Items that must share a chunk (the controllers of one world, say), in order.
    workers : int
        Workers the chunks are for.
    chunk_size : int, optional
        Items per chunk; by default ``ceil(items / max(16, 8 x workers))``,
        at most ``max_chunk``. A chunk ends once it holds ``chunk_size`` items
        or more.
    max_chunk : int

    Returns
    -------
    list of lists
        Every item once, in order.
    """
    n_items = sum(len(g) for g in groups)
    if chunk_size is None:
        n_chunks = max(MIN_CHUNKS, CHUNKS_PER_WORKER * workers)
        chunk_size = min(max_chunk, max(1, math.ceil(n_items / n_chunks)))
    chunks: list[list[T]] = []
    current: list[T] = []
    for group in groups:
        current.extend(group)
        if len(current) >= chunk_size:
            chunks.append(current)
            current = []
    if current:
        chunks.append(current)
    return chunks


def store_results(
    results: Iterable,
    write: Callable[[object], int],
    progress: Progress,
    on_part: Callable[[int], None] | None = None,
) -> None:
    """Store each result with ``write`` (which returns its item count) as it comes.

    ``results`` is closed at the end, or at the first error (stopping its
    workers); ``on_part`` is called with each part's item count once stored.
    """
    with contextlib.closing(results), progress as advance:
        for result in results:
            n = write(result)
            advance(n)
            if on_part is not None:
                on_part(n)


class Progress:
    """A rich progress bar on stderr: items done of the total, items per second, time left.

    Parameters
    ----------
    label : str
        Shown first (the sweep's name, ``rho*``).
    unit : str
        What is counted (``runs``, ``worlds``).
    total, done : int
        Items in all, and stored before this started.
    quiet : bool
        Show nothing.

    Entering gives ``advance(n)``, to call with each stored part's item count.
    Nothing is shown when quiet or when nothing is left to do.
    """

    def __init__(self, label: str, unit: str, total: int, done: int, quiet: bool):
        self.label, self.unit = label, unit
        self.total, self.skipped, self.quiet = total, done, quiet
        self.bar = None

    def __enter__(self) -> Callable[[int], None]:
        if self.quiet or self.skipped >= self.total:
            return lambda n: None
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        self.t0, self.done = time.perf_counter(), 0
        self.bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn(f"{self.unit}  {{task.fields[rate]}}  {{task.fields[left]}}"),
            console=Console(stderr=True),
        )
        self.bar.start()
        self.task = self.bar.add_task(
            self.label, total=self.total, completed=self.skipped, rate="", left="starting"
        )
        return self.advance

    def advance(self, n: int) -> None:
        self.done += n
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.skipped - self.done) / rate if rate > 0 else math.inf
        self.bar.update(
            self.task,
            advance=n,
            rate=f"{rate:,.0f} {self.unit}/s",
            left=f"{duration(left)} left",
        )

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.stop()


def duration(seconds: float) -> str:
    """``42 s``, ``3:07``, ``1:02:03``; ``?`` if not finite."""
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    m, s = divmod(seconds, 60)
    if m < 60:
        return f"{m}:{s:02d}"
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"
