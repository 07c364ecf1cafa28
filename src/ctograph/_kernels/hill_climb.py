"""Compiled hill climbing planners ``hc``, ``hch``, ``hchp`` (docs/model.md §6.5-§6.7).

Twin of :func:`ctograph.controllers.hill_climb.plan_hill_climb_np`. One
planning call draws the candidates (:func:`perturb_nb`), gets the target
points to score against (the current positions, or for ``hchp`` the exact
graph prediction ``horizon`` steps ahead), and lets
:func:`ctograph._kernels.score.select_nb` pick one.

The parameters are a :class:`HillClimbParams` record (built by
``HillClimb.params_record``).

Random draws: coordinate d of observer k in candidate i is perturbed by
``delta * (2 u - 1)`` with ``u = uniform(key, call, 2 N i + 2 k + d)``; with
``perturb = single`` only observer ``i mod N`` is perturbed, by the same draw.
"""

from typing import NamedTuple

from ctograph._kernels import inline, jit
from ctograph._kernels.prediction import effective_kind, predict_packed_turns_nb
from ctograph._kernels.random import uniform_nb
from ctograph._kernels.score import select_nb, select_workspace

HC = 0
HCH = 1
HCHP = 2


class HillClimbParams(NamedTuple):
    """Parameters of ``hc``, ``hch`` and ``hchp``."""

    variant: int  #: HC, HCH or HCHP
    n_candidates: int  #: C, candidates per update, >= 1
    delta: float  #: perturbation half-width per coordinate, field units, > 0
    single: bool  #: perturb one observer (i mod N) per candidate, not all
    from_destinations: bool  #: perturb the current destinations, not the positions
    horizon: int  #: h, steps, >= 0 (already resolved if it was "the update period")
    max_paths: int  #: cap on predicted points per target, >= 1
    predictor: int = 0  #: hchp's turns: UNIFORM, LEARNED or ORACLE (_kernels.prediction)


def n_points(variant, n_targets, horizon, max_paths):
    """Rows reserved for the target points the planner scores against (M, or M * max_paths).

    ``hchp`` stores its predicted points without padding, so only the rows of
    the points that exist are written (the rest of the reservation is never
    touched, so never made resident).
    """
    if variant == HCHP and horizon > 0:
        return n_targets * max_paths
    return n_targets


def workspace(variant, n_observers, n_targets, n_candidates, horizon, max_paths):
    """Scratch sizes ``(n_float, n_int)`` of :func:`plan_hill_climb_nb`."""
    rows = n_points(variant, n_targets, horizon, max_paths)
    sel_f, sel_i = select_workspace(n_observers, n_targets, rows)
    n_float = 2 * n_candidates * n_observers + 3 * rows + sel_f
    n_int = 2 * n_targets + sel_i  # counts, first rows, scoring scratch
    return n_float, n_int


@jit
def perturb_nb(base, n_candidates, delta, single, key, call, width, height, out):
    """Draw the candidate configurations, clipped to the field.

    Parameters
    ----------
    base : ndarray of shape (N, 2), float64
        Points to perturb (observer positions or destinations), field units.
    n_candidates : int
        C, number of candidates.
    delta : float
        Half-width of the uniform perturbation per coordinate, field units.
    single : bool
        Perturb only observer ``i mod N`` in candidate i (else all).
    key : uint64
        Controller stream key.
    call : int
        Planning call number (the first counter of the draws).
    width, height : float
        Field size, field units.
    out : ndarray of shape (C, N, 2), float64
        The candidates; written.
    """
    n = base.shape[0]
    for i in range(n_candidates):
        for k in range(n):
            x = base[k, 0]
            y = base[k, 1]
            if not single or k == i % n:
                b = 2 * n * i + 2 * k
                x = x + delta * (2.0 * uniform_nb(key, call, b) - 1.0)
                y = y + delta * (2.0 * uniform_nb(key, call, b + 1) - 1.0)
            out[i, k, 0] = min(max(x, 0.0), width)
            out[i, k, 1] = min(max(y, 0.0), height)


@inline
def plan_hill_climb_nb(params, work, call, key, state, graph, rules, out):
    """One planning call of ``hc``/``hch``/``hchp``; writes the (N, 2) destinations into ``out``.

    Arguments as every planner's (``_kernels.planner``); ``params`` a
    :class:`HillClimbParams`, ``work`` at least :func:`workspace` long.
    """
    variant = params.variant
    n_cand = params.n_candidates
    delta = params.delta
    single = params.single
    from_destinations = params.from_destinations
    horizon = params.horizon
    max_paths = params.max_paths
    observers = state.observers
    destinations = state.destinations
    targets = state.target_xy
    tg = state.targets
    width = rules.width
    height = rules.height
    sensor_range = rules.sensor_range
    work_f = work.f
    work_i = work.i
    n_obs = observers.shape[0]
    n_tgt = targets.shape[0]
    base = destinations if from_destinations else observers

    end = n_cand * n_obs * 2
    cand = work_f[0:end].reshape((n_cand, n_obs, 2))
    perturb_nb(base, n_cand, delta, single, key, call, width, height, cand)

    counts = work_i[0:n_tgt]
    first = work_i[n_tgt : 2 * n_tgt]
    distance = rules.target_speed * horizon
    if variant == HCHP and horizon > 0:
        reserved = n_tgt * max_paths
        pts = work_f[end : end + 2 * reserved].reshape((reserved, 2))
        weights = work_f[end + 2 * reserved : end + 3 * reserved]
        if distance > 0.0:
            kind = effective_kind(params.predictor, state.traffic)
            rows = predict_packed_turns_nb(
                graph, tg, distance, rules.u_turns, max_paths, pts, weights, first, counts, kind,
                state.traffic,
            )  # fmt: skip
            unit = False
        else:  # targets do not move: the prediction is where they are
            for j in range(n_tgt):
                pts[j, 0] = targets[j, 0]
                pts[j, 1] = targets[j, 1]
                weights[j] = 1.0
                counts[j] = 1
                first[j] = j
            rows = n_tgt
            unit = True
    else:
        reserved = n_tgt
        rows = n_tgt
        pts = targets
        weights = work_f[end + 2 * reserved : end + 3 * reserved]
        for j in range(n_tgt):
            weights[j] = 1.0
            counts[j] = 1
            first[j] = j
        unit = True
    choice, _, _ = select_nb(
        cand, base, pts[:rows], weights[:rows], first, counts, sensor_range, variant != HC, unit,
        work_f[end + 3 * reserved :], work_i[2 * n_tgt :],
    )  # fmt: skip
    if choice >= 0:
        for k in range(n_obs):
            out[k, 0] = cand[choice, k, 0]
            out[k, 1] = cand[choice, k, 1]
    else:
        for k in range(n_obs):
            out[k, 0] = destinations[k, 0]
            out[k, 1] = destinations[k, 1]
