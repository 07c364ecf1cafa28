"""Export of one run to a NumPy ``.npz`` file (loadable with ``allow_pickle=False``).

:func:`ctograph.trace.load_run` reads it back; :mod:`ctograph.trace` writes
the same run as a table of one row per (step, agent).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.result import RunResult
from ctograph.trace import run_meta

__all__ = ["run_meta", "save_npz"]


def save_npz(result: RunResult, path) -> Path:
    """Write a recorded run's arrays and its metadata to ``path``.

    Arrays: ``vertices`` (V, 2) and ``edges`` (E, 2) of the road graph;
    ``observers`` (T+1, N, 2) and ``targets`` (T+1, M, 2), index 0 the start and
    t+1 the positions after step t; ``destinations`` (T+1, N, 2), the
    destinations held during step t at index t+1; ``observed`` (T+1, M) int32,
    how many observers have each target within SR (> 0: observed);
    ``target_edges`` (T+1, M, 2) int32, each target's edge (u, v) as it drives
    u -> v; ``counts`` (T,) and ``meta``, a 0-d string array of JSON. The
    result must have been recorded (``record=True``). The file is written to a
    temporary name and renamed, so a failed write leaves nothing behind.
    """
    if not result.recorded:
        raise ValueError("the run was not recorded: simulate(..., record=True)")
    extra = {
        key: value
        for key in ("destinations", "observed", "target_edges")
        if (value := getattr(result, key)) is not None
    }
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(
            fh,
            vertices=result.graph.xy,
            edges=result.graph.edges,
            observers=result.observers,
            targets=result.targets,
            **extra,
            counts=result.counts,
            meta=np.array(json.dumps(run_meta(result))),
        )
    return Path(path)
