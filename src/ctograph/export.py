"""Export of one run to a NumPy ``.npz`` file (loadable with ``allow_pickle=False``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.result import RunResult


def run_meta(result: RunResult) -> dict:
    """The JSON metadata stored beside the arrays."""
    s = result.scenario
    return {
        "sensor_range": s.sensor_range,
        "target_speed": s.target_speed,
        "width": s.width,
        "height": s.height,
        "steps": s.n_steps,
        "seed": result.seed,
        "algorithm": result.controller.name,
        "params": dict(result.controller.params),
        "rho": result.rho,
        "anot": result.anot,
        "version": result.version,
        "scenario": s.to_dict(),
    }


def save_npz(result: RunResult, path) -> Path:
    """Write ``vertices``, ``edges``, ``observers``, ``targets``, ``counts`` and ``meta``.

    ``observers`` is (T+1, N, 2) and ``targets`` (T+1, M, 2): index 0 the
    start, index t+1 the positions after step t. ``meta`` is a 0-d string
    array of JSON. The result must have been recorded (``record=True``).
    The file is written to a temporary name and renamed, so a failed write
    leaves nothing behind.
    """
    if result.observers is None or result.targets is None:
        raise ValueError("the run was not recorded: simulate(..., record=True)")
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(
            fh,
            vertices=result.graph.xy,
            edges=result.graph.edges,
            observers=result.observers,
            targets=result.targets,
            counts=result.counts,
            meta=np.array(json.dumps(run_meta(result))),
        )
    return Path(path)
