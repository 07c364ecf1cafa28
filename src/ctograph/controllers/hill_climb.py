"""The hill climbing controllers ``hc``, ``hch`` and ``hchp`` (docs/model.md §6.5-§6.7).

All three draw ``n_candidates`` configurations ``C_i = O + U[-delta, delta]^(N x 2)``
around the observers' current positions O, clip each to the field, and score
them against the targets: ``score(C, X)`` is the number of targets within SR
of at least one point of C.

- ``hc`` (Luke et al. 2005): if the best candidate scores more than O, the
  destinations become that candidate (the first in draw order among equals);
  otherwise nothing changes.
- ``hch`` (the paper's HC+h): as ``hc``; if no candidate scores more, the
  candidates that score exactly as O compete on the mean pairwise distance
  between their N points (first among equals), and the winner is adopted if
  its spread is larger than O's. Otherwise nothing changes. Spreads are
  compared as sums of the N(N-1)/2 distances, which is comparing means.
- ``hchp`` (the paper's HC+hp): as ``hch``, with every score (O's too) the
  expected number of targets observed at their exact graph prediction
  ``horizon`` steps ahead (:mod:`ctograph.prediction`), at most ``max_paths``
  points per target: ``sum over targets and points of probability x covered``.
  ``horizon = 0`` gives exactly ``hch``; ``horizon = -1`` means the update
  period P = round(1 / UR) (the steps until the next periodic update).

Two choices the paper leaves open are options, the model's reading the default
(see ``docs/ablation-horizon.md`` for their effect):

- ``perturb``: ``"joint"`` perturbs all N observers in each candidate;
  ``"single"`` perturbs one, observer ``i mod N`` in candidate i (round robin,
  by the same draw it would get in the joint candidate).
- ``origin``: ``"positions"`` perturbs, and compares against, the current
  positions O; ``"destinations"`` uses the current destinations D instead (a
  local search over the plan): candidates are ``D + U``, the baseline score
  and spread are D's.

:func:`plan_hill_climb_np` is the readable NumPy twin of
``_kernels.hill_climb.plan_hill_climb_nb`` and ``plan_predictive_hill_climb_nb``
(bit-identical destinations).
"""

from __future__ import annotations

import numpy as np

from ctograph._kernels import hill_climb as kernels
from ctograph._kernels.random import uniform_np
from ctograph._kernels.score import select_np, strided_first
from ctograph.constraints import Interval, Options
from ctograph.controllers.base import Param, register
from ctograph.controllers.compiled import CompiledController
from ctograph.prediction import PREDICTORS

__all__ = ["HillClimb", "HillClimbHeuristic", "HillClimbPrediction", "plan_hill_climb_np"]

#: Default look-ahead of ``hchp``, steps (chosen by ``benchmarks/ablation_horizon.py``).
DEFAULT_HORIZON = 10

_COMMON = {
    "n_candidates": Param(
        100,
        Interval(int, 1, 1_000_000, why="each costs a score of every target per update"),
        "random candidates per update, >= 1",
    ),
    "delta": Param(
        10.0,
        Interval(float, 0.0, 1e9, low_open=True, why="at most 1e9 field units"),
        "half-width of the uniform perturbation per coordinate, field units, > 0",
    ),
    "perturb": Param(
        "joint",
        Options(("joint", "single")),
        "'joint': every candidate moves all observers (model §6.5); "
        "'single': candidate i moves observer i mod N only",
    ),
    "origin": Param(
        "positions",
        Options(("positions", "destinations")),
        "perturb from the current 'positions' (model §6.5) or the current 'destinations'",
    ),
}


@register
class HillClimb(CompiledController):
    """Hill climbing on the number of targets observed (Luke et al. 2005).

    Parameters
    ----------
    n_candidates : int, default 100
        Candidates drawn per update.
    delta : float, default 10.0
        Perturbation half-width per coordinate, field units.
    perturb : {"joint", "single"}, default "joint"
        Perturb all observers per candidate, or one (observer ``i mod N``).
    origin : {"positions", "destinations"}, default "positions"
        Perturb the current positions or the current destinations.
    """

    name = "hc"
    summary = "hill climbing: best of 100 random perturbations if it observes more"
    variant = kernels.HC
    PARAMS = dict(_COMMON)
    Params = kernels.HillClimbParams
    kernel = kernels.plan_hill_climb_nb

    def horizon(self, scenario) -> int:
        """Look-ahead in steps (0: score against the current positions)."""
        return 0

    @staticmethod
    def twin(params, work, call, key, state, graph, rules, out):
        plan_hill_climb_np(params, call, key, state, graph, rules, out)

    def params_record(self, scenario) -> kernels.HillClimbParams:
        p = self.params
        return self.Params(
            int(self.variant),
            int(p["n_candidates"]),
            float(p["delta"]),
            p["perturb"] == "single",
            p["origin"] == "destinations",
            int(self.horizon(scenario)),
            int(p.get("max_paths", 1)),
            PREDICTORS[p.get("predictor", "uniform")],
        )

    def workspace(self, scenario) -> tuple[int, int]:
        return kernels.workspace(
            self.variant,
            scenario.n_observers,
            scenario.n_targets,
            self.params["n_candidates"],
            self.horizon(scenario),
            self.params.get("max_paths", 1),
        )


@register
class HillClimbHeuristic(HillClimb):
    """Hill climbing that, on a tie, prefers the candidate spreading the observers most (HC+h)."""

    name = "hch"
    summary = "hill climbing + spread heuristic on ties (the paper's HC+h)"
    variant = kernels.HCH


@register
class HillClimbPrediction(HillClimb):
    """HC+h scoring against the targets' exact graph prediction ``horizon`` steps ahead (HC+hp).

    Parameters
    ----------
    horizon : int, default ``DEFAULT_HORIZON``
        h, steps ahead, >= 0; -1 means the update period round(1 / UR).
    max_paths : int, default 64
        Cap on predicted points per target (the most likely kept, renormalised).
    predictor : {"uniform", "learned", "oracle"}, default "uniform"
        How predicted targets turn (docs/traffic.md): uniformly (the paper's
        prediction), by the turns the observers have seen (Dirichlet prior),
        or by the true motion model. With ``road_speeds = "map"``, ``learned``
        also learns each road's speed and ``oracle`` knows it (a time-budget
        prediction, docs/model.md §6.8).
    """

    name = "hchp"
    summary = "HC+h scored on the targets' predicted positions h steps ahead (the paper's HC+hp)"
    variant = kernels.HCHP
    Params = kernels.PredictiveHillClimbParams
    kernel = kernels.plan_predictive_hill_climb_nb
    PARAMS = {
        **_COMMON,
        "horizon": Param(
            DEFAULT_HORIZON,
            Interval(int, -1, 100_000, why="at most 100,000 steps ahead"),
            "look-ahead h, steps, >= 0; -1 = the update period round(1/UR)",
        ),
        "max_paths": Param(
            64,
            Interval(int, 1, 4096, why="scratch grows as M x max_paths"),
            "cap on predicted points per target, >= 1",
        ),
        "predictor": Param(
            "uniform",
            Options(tuple(PREDICTORS)),
            "how predicted targets turn: 'uniform', 'learned' from the turns seen, 'oracle'",
        ),
    }

    def horizon(self, scenario) -> int:
        h = self.params["horizon"]
        return scenario.period if h == -1 else h


def perturb_np(base, n_candidates, delta, single, key, call, width, height) -> np.ndarray:
    """NumPy twin of ``_kernels.hill_climb.perturb_nb``: the (C, N, 2) clipped candidates."""
    n = base.shape[0]
    u = uniform_np(key, call, np.arange(2 * n * n_candidates)).reshape(n_candidates, n, 2)
    moved = base[None] + delta * (2.0 * u - 1.0)
    if single:
        mine = (np.arange(n_candidates) % n)[:, None] == np.arange(n)[None, :]
        moved = np.where(mine[:, :, None], moved, base[None])
    x = np.minimum(np.maximum(moved[..., 0], 0.0), width)
    y = np.minimum(np.maximum(moved[..., 1], 0.0), height)
    return np.stack([x, y], axis=-1)


def plan_hill_climb_np(params, call, key, state, graph, rules, out) -> None:
    """NumPy twin of ``_kernels.hill_climb.plan_hill_climb_nb``; writes (N, 2) into ``out``."""
    from ctograph.prediction import effective_kind_np, predict_points_np

    observers, destinations, targets = state.observers, state.destinations, state.target_xy
    tg = state.targets
    base = destinations if params.from_destinations else observers
    max_paths = params.max_paths
    m = targets.shape[0]

    candidates = perturb_np(
        base, params.n_candidates, params.delta, params.single, key, call, rules.width,
        rules.height,
    )  # fmt: skip
    distance = rules.target_speed * params.horizon
    if params.variant == kernels.HCHP and params.horizon > 0 and distance > 0.0:
        points = np.empty((m * max_paths, 2))
        weights = np.empty(m * max_paths)
        counts = np.empty(m, dtype=np.int64)
        kind = effective_kind_np(params.predictor, state.traffic)
        predict_points_np(
            graph, tg, distance, rules.u_turns, max_paths, points, weights, counts, kind,
            state.traffic,
        )  # fmt: skip
        first = strided_first(m, max_paths)
    else:
        points, weights, counts = targets, np.ones(m), np.ones(m, dtype=np.int64)
        first = strided_first(m, 1)
    choice, _, _ = select_np(
        candidates, base, points, weights, first, counts, rules.sensor_range,
        params.variant != kernels.HC,
    )  # fmt: skip
    out[:] = candidates[choice] if choice >= 0 else destinations
