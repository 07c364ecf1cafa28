"""The result of one run: counts per step, rho and ANOT, and provenance."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True, eq=False)
class RunResult:
    """One simulation's outcome.

    Attributes
    ----------
    scenario : Scenario
        The world that was run.
    controller : ControllerSpec
        The controller and its parameters.
    seed : int
    counts : ndarray of shape (T,), int64
        count_t, targets observed after step t (model §5).
    anot : float
        Mean of ``counts``, targets.
    rho : float
        ANOT / M, in [0, 1].
    wall_seconds : float
        Wall time of the simulation loop (world building excluded), seconds.
    n_plans : int
        Number of controller calls.
    backend : str
        What ran the steps: ``"compiled"`` (the compiled loop), ``"numba"`` or
        ``"numpy"`` (a Python loop over the compiled kernels or their NumPy twins).
    version : str
        ctograph version that produced it.
    graph : RoadGraph
        The road graph of the run.
    observers : ndarray of shape (T+1, N, 2) or None
        Observer positions, index 0 the start and t+1 after step t (when recorded).
    targets : ndarray of shape (T+1, M, 2) or None
        Target positions, same indexing (when recorded).
    destinations : ndarray of shape (T+1, N, 2) or None
        The destinations the observers hold, same indexing: row t+1 is where each
        was heading during step t (row 0: their start, model §3), field units.
    observed : ndarray of shape (T+1, M), int32, or None
        Number of observers within SR of each target, same indexing; a target is
        observed when it is > 0, and ``counts[t] == (observed[t + 1] > 0).sum()``.
    target_edges : ndarray of shape (T+1, M, 2), int32, or None
        Each target's edge as (from-vertex u, to-vertex v), same indexing (model §2).
    """

    scenario: Any
    controller: Any
    seed: int
    counts: np.ndarray
    anot: float
    rho: float
    wall_seconds: float
    n_plans: int
    backend: str
    version: str
    graph: Any
    observers: np.ndarray | None = None
    targets: np.ndarray | None = None
    destinations: np.ndarray | None = None
    observed: np.ndarray | None = None
    target_edges: np.ndarray | None = None

    @property
    def recorded(self) -> bool:
        """Whether the run kept its trajectories (``record=True``)."""
        return self.observers is not None and self.targets is not None

    @property
    def algorithm(self) -> str:
        """The controller's name."""
        return self.controller.name

    def summary(self) -> dict[str, Any]:
        """Scalars and provenance as a JSON-able dict (no per-step arrays)."""
        return {
            "rho": self.rho,
            "anot": self.anot,
            "algorithm": self.controller.name,
            "params": dict(self.controller.params),
            "seed": self.seed,
            "n_steps": int(self.counts.size),
            "n_plans": self.n_plans,
            "wall_seconds": self.wall_seconds,
            "backend": self.backend,
            "version": self.version,
            "scenario": self.scenario.to_dict(),
        }

    def to_dict(self) -> dict[str, Any]:
        """Everything JSON-able, per-step counts included."""
        d = self.summary()
        d["counts"] = self.counts.tolist()
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    def __repr__(self) -> str:
        return (
            f"RunResult(algorithm={self.controller.name!r}, seed={self.seed}, "
            f"rho={self.rho:.4f}, anot={self.anot:.3f}, steps={self.counts.size})"
        )
