"""Compiled hill climbing planners ``hc``, ``hch``, ``hchp`` (SPEC.md section 6).

Twin of :func:`ctograph.controllers.hill_climb.plan_hill_climb_np`. One
planning call draws the candidates (:func:`perturb_nb`), gets the target
points to score against (the current positions, or for ``hchp`` the exact
graph prediction ``horizon`` steps ahead), and lets
:func:`ctograph._kernels.score.select_nb` pick one.

The parameter vector (built by ``HillClimb.kernel_params``) is::

    params[0]  variant: 0 = hc, 1 = hch, 2 = hchp
    params[1]  n_candidates, >= 1
    params[2]  delta, field units, > 0
    params[3]  perturb: 0 = joint (all observers), 1 = single (observer i mod N)
    params[4]  origin: 0 = current positions, 1 = current destinations
    params[5]  horizon h, steps, >= 0 (already resolved if it was "the update period")
    params[6]  max_paths, >= 1

Random draws: coordinate d of observer k in candidate i is perturbed by
``delta * (2 u - 1)`` with ``u = uniform(key, call, 2 N i + 2 k + d)``; with
``perturb = single`` only observer ``i mod N`` is perturbed, by the same draw.
"""

import numpy as np

from ctograph._kernels import jit
from ctograph._kernels.prediction import predict_packed_nb
from ctograph._kernels.random import uniform_nb
from ctograph._kernels.score import select_nb, select_workspace

HC = 0
HCH = 1
HCHP = 2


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


@jit
def plan_hill_climb_nb(params, call, key, observers, destinations, targets, tprev, tnext, toffset,
                       tlength, xy, indptr, indices, lengths, width, height, sensor_range,
                       target_speed, u_turns, work_f, work_i, out):  # fmt: skip
    """One planning call of ``hc``/``hch``/``hchp``; writes the (N, 2) destinations into ``out``.

    Arguments as in ``_kernels.dispatch.plan_nb``; ``params`` as in the module
    docstring; ``work_f``/``work_i`` at least :func:`workspace` long.
    """
    variant = np.int64(params[0])
    n_cand = np.int64(params[1])
    delta = params[2]
    single = params[3] != 0.0
    from_destinations = params[4] != 0.0
    horizon = params[5]
    max_paths = np.int64(params[6])
    n_obs = observers.shape[0]
    n_tgt = targets.shape[0]
    base = destinations if from_destinations else observers

    end = n_cand * n_obs * 2
    cand = work_f[0:end].reshape((n_cand, n_obs, 2))
    perturb_nb(base, n_cand, delta, single, key, call, width, height, cand)

    counts = work_i[0:n_tgt]
    first = work_i[n_tgt : 2 * n_tgt]
    distance = target_speed * horizon
    if variant == HCHP and horizon > 0.0:
        reserved = n_tgt * max_paths
        pts = work_f[end : end + 2 * reserved].reshape((reserved, 2))
        weights = work_f[end + 2 * reserved : end + 3 * reserved]
        if distance > 0.0:
            rows = predict_packed_nb(
                xy, indptr, indices, lengths, tprev, tnext, toffset, tlength, distance, u_turns,
                max_paths, pts, weights, first, counts,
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
