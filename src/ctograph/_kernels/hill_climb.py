"""Compiled hill climbing planners ``hc``, ``hch``, ``hchp`` (docs/model.md §6.5-§6.7).

Twin of :func:`ctograph.controllers.hill_climb.plan_hill_climb_np`. One
planning call draws the candidates (:func:`perturb_nb`), gets the target
points to score against (the current positions, or for ``hchp`` the exact
graph prediction ``horizon`` steps ahead), and lets
:func:`ctograph._kernels.score.select_nb` pick one.

The parameters are a :class:`HillClimbParams` record (``hc``, ``hch``) or
a :class:`PredictiveHillClimbParams` (``hchp``), built by
``HillClimb.params_record``; each type has its kernel
(:func:`plan_hill_climb_nb`, :func:`plan_predictive_hill_climb_nb`).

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
    """Parameters of ``hc`` and ``hch`` (and, as :class:`PredictiveHillClimbParams`, ``hchp``)."""

    variant: int  #: HC, HCH or HCHP
    n_candidates: int  #: C, candidates per update, >= 1
    delta: float  #: perturbation half-width per coordinate, field units, > 0
    single: bool  #: perturb one observer (i mod N) per candidate, not all
    from_destinations: bool  #: perturb the current destinations, not the positions
    horizon: int  #: h, steps, >= 0 (already resolved if it was "the update period")
    max_paths: int  #: cap on predicted points per target, >= 1
    predictor: int = 0  #: hchp's turns: UNIFORM, LEARNED or ORACLE (_kernels.prediction)


class PredictiveHillClimbParams(HillClimbParams):
    """``hchp``'s record: the fields of :class:`HillClimbParams` in a type of its own.

    Planners are chosen by record type while compiling (``_kernels.planner``),
    so ``hc`` and ``hch`` compile without the prediction (about 8 s of a cold
    start) and ``hchp`` without the current-position path it does not take.
    """

    __slots__ = ()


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
def _candidates_nb(params, work, call, key, state, rules):
    """Draw the C candidates into the head of ``work.f``; returns them, their base and the
    end of their rows."""
    n_cand = params.n_candidates
    n_obs = state.observers.shape[0]
    base = state.destinations if params.from_destinations else state.observers
    end = n_cand * n_obs * 2
    cand = work.f[0:end].reshape((n_cand, n_obs, 2))
    perturb_nb(base, n_cand, params.delta, params.single, key, call, rules.width, rules.height,
               cand)  # fmt: skip
    return cand, base, end


@inline
def _single_groups_nb(weights, counts, first):
    """Target j a group of one point, row j, of weight 1."""
    for j in range(counts.shape[0]):
        weights[j] = 1.0
        counts[j] = 1
        first[j] = j


@inline
def _choose_nb(params, cand, base, pts, weights, first, counts, unit, rules, work, start):
    """:func:`select_nb`'s choice of a candidate (-1: none), scratch from ``work.f[start:]``."""
    n_tgt = counts.shape[0]
    choice, _, _ = select_nb(
        cand, base, pts, weights, first, counts, rules.sensor_range, params.variant != HC, unit,
        work.f[start:], work.i[2 * n_tgt :],
    )  # fmt: skip
    return choice


@inline
def _write_nb(choice, cand, destinations, out):
    """The chosen candidate, or the current destinations if none, into ``out``."""
    if choice >= 0:
        for k in range(out.shape[0]):
            out[k, 0] = cand[choice, k, 0]
            out[k, 1] = cand[choice, k, 1]
    else:
        for k in range(out.shape[0]):
            out[k, 0] = destinations[k, 0]
            out[k, 1] = destinations[k, 1]


@inline
def plan_hill_climb_nb(params, work, call, key, state, graph, rules, out):
    """One planning call of ``hc``/``hch``; writes the (N, 2) destinations into ``out``.

    Arguments as every planner's (``_kernels.planner``); ``params`` a
    :class:`HillClimbParams`, ``work`` at least :func:`workspace` long. The
    candidates are scored against the targets' current positions.
    """
    cand, base, end = _candidates_nb(params, work, call, key, state, rules)
    targets = state.target_xy
    n_tgt = targets.shape[0]
    counts = work.i[0:n_tgt]
    first = work.i[n_tgt : 2 * n_tgt]
    weights = work.f[end + 2 * n_tgt : end + 3 * n_tgt]
    _single_groups_nb(weights, counts, first)
    choice = _choose_nb(params, cand, base, targets, weights, first, counts, True, rules, work,
                        end + 3 * n_tgt)  # fmt: skip
    _write_nb(choice, cand, state.destinations, out)


@inline
def plan_predictive_hill_climb_nb(params, work, call, key, state, graph, rules, out):
    """One planning call of ``hchp``; writes the (N, 2) destinations into ``out``.

    As :func:`plan_hill_climb_nb`, with a :class:`PredictiveHillClimbParams`:
    the candidates are scored against the targets' packed graph prediction
    ``horizon`` steps ahead (their current positions if the horizon is 0, the
    prediction itself if the targets do not move).
    """
    cand, base, end = _candidates_nb(params, work, call, key, state, rules)
    targets = state.target_xy
    n_tgt = targets.shape[0]
    counts = work.i[0:n_tgt]
    first = work.i[n_tgt : 2 * n_tgt]
    # One call of the scorer, whatever the branch: the points' array types unify, so that
    # select_nb is compiled once (two call sites with two array layouts compiled it twice).
    if params.horizon == 0:
        reserved = n_tgt
        pts = targets
        weights = work.f[end + 2 * reserved : end + 3 * reserved]
        _single_groups_nb(weights, counts, first)
        rows = n_tgt
        unit = True
    else:
        reserved = n_tgt * params.max_paths
        pts = work.f[end : end + 2 * reserved].reshape((reserved, 2))
        weights = work.f[end + 2 * reserved : end + 3 * reserved]
        distance = rules.target_speed * params.horizon
        if distance > 0.0:
            kind = effective_kind(params.predictor, state.traffic)
            rows = predict_packed_turns_nb(
                graph, state.targets, distance, rules.u_turns, params.max_paths, pts, weights,
                first, counts, kind, state.traffic,
            )  # fmt: skip
            unit = False
        else:  # targets do not move: the prediction is where they are
            for j in range(n_tgt):
                pts[j, 0] = targets[j, 0]
                pts[j, 1] = targets[j, 1]
            _single_groups_nb(weights, counts, first)
            rows = n_tgt
            unit = True
    choice = _choose_nb(params, cand, base, pts[:rows], weights[:rows], first, counts, unit,
                        rules, work, end + 3 * reserved)  # fmt: skip
    _write_nb(choice, cand, state.destinations, out)
