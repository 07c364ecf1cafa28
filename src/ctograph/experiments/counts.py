"""Per-step counts kept in a sweep's store, and coverage over time read back from them.

A sweep file with ``keep_counts = true`` stores each run's counts count_0 ..
count_{T-1} in the run's row (column ``counts``, :func:`pack_counts`: little-
endian uint16, or uint32 when M > 65535; 3 kB for T = 1,500). Rows of sweeps
without it hold null there. :func:`over_time` reads them back as, per cell and
controller, the (seeds, T) fractions count_t / M; :func:`write_over_time`
draws one figure per cell (``ctograph results DIR --over-time``).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ctograph.constraints import ConfigError

__all__ = ["over_time", "pack_counts", "unpack_counts", "write_over_time"]

#: Folder of the figures, inside a store.
FOLDER = Path("figures") / "over-time"


def pack_counts(counts: np.ndarray) -> bytes:
    """The (T,) counts as bytes: little-endian uint16 if they fit, else uint32."""
    counts = np.asarray(counts)
    dtype = "<u2" if counts.size == 0 or counts.max() <= 0xFFFF else "<u4"
    return counts.astype(dtype).tobytes()


def unpack_counts(data: bytes, n_steps: int) -> np.ndarray:
    """The (T,) int64 counts of :func:`pack_counts` bytes of a run of T = ``n_steps`` steps."""
    if len(data) == 2 * n_steps:
        return np.frombuffer(data, dtype="<u2").astype(np.int64)
    if len(data) == 4 * n_steps:
        return np.frombuffer(data, dtype="<u4").astype(np.int64)
    raise ValueError(f"{len(data)} bytes are not the counts of {n_steps} steps")


def over_time(root) -> tuple[dict[str, dict[str, np.ndarray]], int]:
    """The stored per-step fractions of a sweep, by cell and controller, in table order.

    Returns
    -------
    curves : dict of str to dict of str to ndarray of shape (seeds, T)
        Cell label -> controller label -> count_t / M of each stored run that
        kept its counts.
    without : int
        Stored runs of the sweep without counts (run before ``keep_counts``).

    Raises
    ------
    ConfigError
        ``root`` is no sweep store, or none of its runs kept its counts.
    """
    from ctograph.experiments.store import read_runs, read_sweep

    sweep = read_sweep(root)
    table = read_runs(root, sweep)
    if "counts" in table.column_names:
        packed = table.column("counts").to_pylist()
    else:  # parts written before the column existed
        packed = [None] * table.num_rows
    cells = {c.key: c for c in sweep.cells}
    curves: dict[str, dict[str, list]] = {}
    without = 0
    rows = zip(table.column("cell_key").to_pylist(), table.column("controller").to_pylist(),
               table.column("n_steps").to_pylist(), table.column("n_targets").to_pylist(),
               packed, strict=True)  # fmt: skip
    for cell_key, controller, n_steps, n_targets, data in rows:
        if data is None:
            without += 1
            continue
        cell = cells[cell_key].label
        fractions = unpack_counts(data, n_steps) / n_targets
        curves.setdefault(cell, {}).setdefault(controller, []).append(fractions)
    if not curves:
        raise ConfigError(
            f"results={str(root)!r}: no stored run kept its per-step counts; add "
            "keep_counts = true to the sweep file and run it (runs already stored are not "
            "run again: --fresh starts over)"
        )
    return {c: {k: np.stack(v) for k, v in by.items()} for c, by in curves.items()}, without


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.=-]+", "_", text).strip("_") or "base"


def write_over_time(root) -> tuple[list[Path], int]:
    """Write ``DIR/figures/over-time/<i>-<cell>.png`` for each cell with counts.

    Returns the figures written and the number of stored runs without counts.
    """
    from ctograph.viz.coverage import save_over_time

    curves, without = over_time(root)
    folder = Path(root) / FOLDER
    written = []
    for i, (cell, by_controller) in enumerate(curves.items()):
        path = folder / f"{i:02d}-{_slug(cell)}.png"
        save_over_time(by_controller, path, title=f"{cell}: observed fraction over time "
                       "(mean over seeds, band 10th-90th percentile)")  # fmt: skip
        written.append(path)
    return written, without
