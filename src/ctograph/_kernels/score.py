"""Compiled scoring of candidate observer configurations (SPEC.md section 6).

The score of a configuration C (N observer points) against weighted target
points is ``sum_j sum_{p in group j} w_p * covered_p``, where ``covered_p``
says whether point p lies within the sensor range SR of at least one point of
C (squared distance ``<= SR*SR``), and group j holds the points of target j.
With one point of weight 1 per target this is SPEC.md's ``score(C, X)``, the
number of targets observed; with the predicted points of ``hchp`` and their
probabilities it is the expected number observed.

Sums are taken in a fixed order, so that this kernel and its NumPy reference
(:func:`select_np`) give the same floating-point numbers bit for bit: within a
target over its points in order, then over targets in order; a point not
covered adds 0.0 (an exact no-op, so skipping it changes nothing).

:func:`select_nb` scores many candidates in one pass and applies the hill
climbing rule (``hc``/``hch``). It is fast because of two exact bounds:

- **Reach.** Every candidate is close to a base configuration B (the points it
  was perturbed from): ``|c_ik - b_k| <= reach_k``. So a point x with
  ``|b_k - x| + reach_k <= SR`` is covered by observer k in every candidate,
  and one with ``|b_k - x| - reach_k > SR`` for all k is covered in none.
  Each point is classified once per call as *sure*, *never* or *unsure*; only
  unsure points are tested per candidate, and only against the observers that
  can reach them, nearest first. The reaches are measured from the candidates
  themselves, and the tests carry a safety margin far above rounding error, so
  the classification never contradicts the direct test.
- **Early exit.** A candidate's unsure points are tested likeliest-lost first
  (far from the base, heavy), adding up the weight it loses; once the most it
  can still score cannot beat (or, where ties matter, reach) the best so far,
  it stops being scored: it cannot be chosen. With general weights the bound
  keeps a tolerance far above rounding error, and a candidate that survives is
  scored exactly, in the fixed order above.

Neither bound changes a result; :func:`select_np` computes every score in full
and must agree exactly (``tests/test_score.py``).
"""

import math

import numpy as np

from ctograph._kernels import jit

SURE = 0
NEVER = 1
UNSURE = 2

#: Relative safety margin of the reach classification (far above float64 rounding).
MARGIN = 1e-8
#: Relative tolerance of the early exit for non-integer scores.
TOLERANCE = 1e-9


def select_workspace(n_observers, n_groups, n_points):
    """Scratch sizes ``(n_float, n_int)`` that :func:`select_nb` needs.

    Parameters
    ----------
    n_observers : int
        N, points per configuration.
    n_groups : int
        M, number of targets (groups of points).
    n_points : int
        Rows of the point array (``n_groups * stride``).
    """
    n_float = 4 * n_observers + n_points  # reach, radii, sorting scratch; sort keys
    n_int = n_points * (n_observers + 4)  # status, reach counts, reach lists, order, hits
    return n_float, n_int


@jit
def score_nb(config, points, weights, stride, counts, sensor_range):
    """Score of one configuration: sum of the weights of covered points.

    Parameters
    ----------
    config : ndarray of shape (N, 2), float64
        Observer points, field units.
    points : ndarray of shape (P, 2), float64
        Target points; group j is rows ``j * stride`` to ``j * stride + counts[j]``.
    weights : ndarray of shape (P,), float64
        Weight of each point (1 for a plain count, a probability for ``hchp``).
    stride : int
        Row distance between the first points of consecutive groups, >= max(counts).
    counts : ndarray of shape (M,), int64
        Number of points of each group.
    sensor_range : float
        SR, field units.

    Returns
    -------
    float
        ``sum_j sum_p w_p * covered_p``, summed in order.
    """
    r2 = sensor_range * sensor_range
    total = 0.0
    for j in range(counts.shape[0]):
        e = 0.0
        start = j * stride
        for p in range(start, start + counts[j]):
            px = points[p, 0]
            py = points[p, 1]
            for k in range(config.shape[0]):
                dx = config[k, 0] - px
                dy = config[k, 1] - py
                if dx * dx + dy * dy <= r2:
                    e += weights[p]
                    break
        total += e
    return total


@jit
def spread_nb(config):
    """Sum of the N(N-1)/2 pairwise distances of a configuration, pairs (k, l), k < l, in order.

    The mean pairwise distance is this over N(N-1)/2; comparing sums between
    configurations of the same N is comparing means.

    Parameters
    ----------
    config : ndarray of shape (N, 2), float64
        Points, field units.

    Returns
    -------
    float
        Field units; 0.0 for N = 1.
    """
    n = config.shape[0]
    total = 0.0
    for k in range(n):
        xk = config[k, 0]
        yk = config[k, 1]
        for m in range(k + 1, n):
            dx = xk - config[m, 0]
            dy = yk - config[m, 1]
            total += math.sqrt(dx * dx + dy * dy)
    return total


@jit
def _classify(candidates, base, points, stride, counts, sensor_range, work_f, work_i):
    """Reach bounds and the sure/never/unsure class of every point, into the work buffers.

    ``work_f[0:4N]`` receives reach, the squared inner and outer radii per
    observer and sorting scratch; ``work_i`` receives each point's status, its
    number of reaching observers, and their indices nearest first (N slots per point).
    """
    n_cand = candidates.shape[0]
    n_obs = base.shape[0]
    n_groups = counts.shape[0]
    n_rows = points.shape[0]
    reach = work_f[0:n_obs]
    lo = work_f[n_obs : 2 * n_obs]
    hi = work_f[2 * n_obs : 3 * n_obs]
    d2 = work_f[3 * n_obs : 4 * n_obs]
    status = work_i[0:n_rows]
    n_reach = work_i[n_rows : 2 * n_rows]
    near = work_i[2 * n_rows : 2 * n_rows + n_rows * n_obs]
    # how far each observer is from its base point in any candidate
    scale = sensor_range
    for k in range(n_obs):
        mx = 0.0
        my = 0.0
        for i in range(n_cand):
            ax = abs(candidates[i, k, 0] - base[k, 0])
            ay = abs(candidates[i, k, 1] - base[k, 1])
            if ax > mx:
                mx = ax
            if ay > my:
                my = ay
        reach[k] = math.sqrt(mx * mx + my * my)
        size = max(abs(base[k, 0]), abs(base[k, 1])) + reach[k] + sensor_range
        if size > scale:
            scale = size
    eps = MARGIN * (1.0 + scale)
    for k in range(n_obs):
        inner = sensor_range - reach[k] - eps
        lo[k] = inner * inner if inner > 0.0 else -1.0
        outer = sensor_range + reach[k] + eps
        hi[k] = outer * outer
    for j in range(n_groups):
        start = j * stride
        for p in range(start, start + counts[j]):
            px = points[p, 0]
            py = points[p, 1]
            sure = False
            m = 0
            row = p * n_obs
            for k in range(n_obs):
                dx = base[k, 0] - px
                dy = base[k, 1] - py
                dd = dx * dx + dy * dy
                if dd <= lo[k]:
                    sure = True
                    break
                if dd <= hi[k]:
                    # insert k into the nearest-first list of p
                    q = m
                    while q > 0 and d2[q - 1] > dd:
                        d2[q] = d2[q - 1]
                        near[row + q] = near[row + q - 1]
                        q -= 1
                    d2[q] = dd
                    near[row + q] = k
                    m += 1
            if sure:
                status[p] = SURE
            elif m == 0:
                status[p] = NEVER
            else:
                status[p] = UNSURE
            n_reach[p] = m


@jit
def _total_mass(points, weights, stride, counts, work_i):
    """The most any candidate can score: the summed weight of the points not *never* covered."""
    n_rows = points.shape[0]
    status = work_i[0:n_rows]
    total = 0.0
    for j in range(counts.shape[0]):
        start = j * stride
        for p in range(start, start + counts[j]):
            if status[p] != NEVER:
                total += weights[p]
    return total


@jit
def _covered_by(candidate, points, p, near, row, n_near, r2):
    """Whether point p is within SR of one of its reaching observers in ``candidate``."""
    px = points[p, 0]
    py = points[p, 1]
    for q in range(row, row + n_near):
        k = near[q]
        dx = candidate[k, 0] - px
        dy = candidate[k, 1] - py
        if dx * dx + dy * dy <= r2:
            return True
    return False


@jit
def _order_unsure(base, points, weights, stride, counts, work_f, work_i):
    """List the unsure points, likeliest to be lost first; returns how many there are.

    The key is ``w_p * d_p``, with ``d_p`` the squared distance from point p to
    its nearest reaching observer in the base: far and heavy points first.
    The list is written into the ``order`` part of ``work_i``.
    """
    n_obs = base.shape[0]
    n_groups = counts.shape[0]
    n_rows = points.shape[0]
    status = work_i[0:n_rows]
    near = work_i[2 * n_rows : 2 * n_rows + n_rows * n_obs]
    order = work_i[2 * n_rows + n_rows * n_obs : 3 * n_rows + n_rows * n_obs]
    key = work_f[4 * n_obs : 4 * n_obs + n_rows]
    n_unsure = 0
    for j in range(n_groups):
        start = j * stride
        for p in range(start, start + counts[j]):
            if status[p] != UNSURE:
                continue
            k = near[p * n_obs]
            dx = base[k, 0] - points[p, 0]
            dy = base[k, 1] - points[p, 1]
            d = weights[p] * (dx * dx + dy * dy)
            q = n_unsure  # insertion sort, largest key first
            while q > 0 and key[q - 1] < d:
                key[q] = key[q - 1]
                order[q] = order[q - 1]
                q -= 1
            key[q] = d
            order[q] = p
            n_unsure += 1
    return n_unsure


@jit
def _scan_unit(candidates, base, points, weights, stride, counts, r2, ties, s0, spread0, total,
               work_f, work_i):  # fmt: skip
    """Candidate loop when every weight is 1: scores are counts, exact in any order.

    The unsure points are visited likeliest-lost first, and a candidate stops
    as soon as the points it has lost leave it unable to beat (or, where ties
    matter, equal) the best so far. Returns (choice, best, tie_choice).
    """
    n_cand = candidates.shape[0]
    n_obs = base.shape[0]
    n_rows = points.shape[0]
    n_reach = work_i[n_rows : 2 * n_rows]
    near = work_i[2 * n_rows : 2 * n_rows + n_rows * n_obs]
    order = work_i[2 * n_rows + n_rows * n_obs : 3 * n_rows + n_rows * n_obs]
    n_unsure = _order_unsure(base, points, weights, stride, counts, work_f, work_i)
    best = s0
    choice = -1
    improved = False
    spread_best = spread0
    tie_choice = -1
    for i in range(n_cand):
        need_tie = ties and not improved
        floor = best - 0.5 if need_tie else best + 0.5
        if total < floor:
            continue
        cand = candidates[i]
        lost = 0.0
        pruned = False
        for a in range(n_unsure):
            p = order[a]
            if not _covered_by(cand, points, p, near, p * n_obs, n_reach[p], r2):
                lost += 1.0
                if total - lost < floor:
                    pruned = True
                    break
        if pruned:
            continue
        acc = total - lost
        if acc > best:
            best = acc
            choice = i
            improved = True
        elif need_tie and acc == s0:
            sp = spread_nb(cand)
            if sp > spread_best:
                spread_best = sp
                tie_choice = i
    return choice, best, tie_choice


@jit
def _scan_weighted(candidates, base, points, weights, stride, counts, r2, ties, s0, spread0, total,
                   work_f, work_i):  # fmt: skip
    """Candidate loop for general weights.

    A first pass over the unsure points, likeliest-lost first, adds up the
    weight a candidate loses and stops it once ``mass - lost`` falls short of
    the best by more than the rounding tolerance. A candidate that survives is
    then scored exactly, in the fixed (target, point) order, from the coverage
    the first pass recorded. Returns (choice, best, tie_choice).
    """
    n_cand = candidates.shape[0]
    n_obs = base.shape[0]
    n_groups = counts.shape[0]
    n_rows = points.shape[0]
    status = work_i[0:n_rows]
    n_reach = work_i[n_rows : 2 * n_rows]
    near = work_i[2 * n_rows : 2 * n_rows + n_rows * n_obs]
    order = work_i[2 * n_rows + n_rows * n_obs : 3 * n_rows + n_rows * n_obs]
    hit = work_i[3 * n_rows + n_rows * n_obs : 4 * n_rows + n_rows * n_obs]
    n_unsure = _order_unsure(base, points, weights, stride, counts, work_f, work_i)
    tol = TOLERANCE * (1.0 + total)
    best = s0
    choice = -1
    improved = False
    spread_best = spread0
    tie_choice = -1
    for i in range(n_cand):
        need_tie = ties and not improved
        floor = best - tol
        if total < floor:
            continue
        cand = candidates[i]
        lost = 0.0
        pruned = False
        for a in range(n_unsure):
            p = order[a]
            if _covered_by(cand, points, p, near, p * n_obs, n_reach[p], r2):
                hit[p] = 1
            else:
                hit[p] = 0
                lost += weights[p]
                if total - lost < floor:
                    pruned = True
                    break
        if pruned:
            continue
        acc = 0.0
        for j in range(n_groups):
            e = 0.0
            start = j * stride
            for p in range(start, start + counts[j]):
                st = status[p]
                if st == SURE or (st == UNSURE and hit[p] == 1):
                    e += weights[p]
            acc += e
        if acc > best:
            best = acc
            choice = i
            improved = True
        elif need_tie and acc == s0:
            sp = spread_nb(cand)
            if sp > spread_best:
                spread_best = sp
                tie_choice = i
    return choice, best, tie_choice


@jit
def select_nb(candidates, base, points, weights, stride, counts, sensor_range, ties, unit,
              work_f, work_i):  # fmt: skip
    """Score all candidates in one pass and pick one by the hill climbing rule.

    The rule (SPEC.md section 6): let ``s0`` be the base's score. If some
    candidate scores more than ``s0``, choose the best (the first in order
    among equals). Otherwise, if ``ties``, among the candidates scoring exactly
    ``s0`` take the one with the largest spread (first among equals), and
    choose it if its spread exceeds the base's. Otherwise choose none.

    Parameters
    ----------
    candidates : ndarray of shape (C, N, 2), float64
        Candidate configurations, field units.
    base : ndarray of shape (N, 2), float64
        The configuration they were perturbed from (O, or the destinations), field units.
    points, weights, stride, counts, sensor_range
        Target points and weights, as in :func:`score_nb`.
    ties : bool
        Whether ties are broken by spread (``hch``, ``hchp``) or never adopted (``hc``).
    unit : bool
        The caller's promise that every weight is 1.0: scores are then counts,
        exact in any order, which allows a sharper early exit.
    work_f : ndarray of float64, at least ``select_workspace(...)[0]`` long
        Scratch.
    work_i : ndarray of int64, at least ``select_workspace(...)[1]`` long
        Scratch.

    Returns
    -------
    choice : int
        Index of the chosen candidate, or -1 for none (destinations unchanged).
    base_score : float
        The base's score ``s0``.
    choice_score : float
        The chosen candidate's score (``s0`` when none is chosen).

    Notes
    -----
    O(P N) to classify the points, then per candidate at most one distance
    test per (unsure point, reaching observer) pair, usually far fewer.
    Assumes valid input and allocates nothing.
    """
    r2 = sensor_range * sensor_range
    _classify(candidates, base, points, stride, counts, sensor_range, work_f, work_i)
    total = _total_mass(points, weights, stride, counts, work_i)
    s0 = score_nb(base, points, weights, stride, counts, sensor_range)
    spread0 = spread_nb(base) if ties else 0.0
    if candidates.shape[0] == 0:
        return -1, s0, s0
    if unit:
        choice, best, tie_choice = _scan_unit(
            candidates, base, points, weights, stride, counts, r2, ties, s0, spread0, total,
            work_f, work_i,
        )  # fmt: skip
    else:
        choice, best, tie_choice = _scan_weighted(
            candidates, base, points, weights, stride, counts, r2, ties, s0, spread0, total,
            work_f, work_i,
        )  # fmt: skip
    if choice >= 0:
        return choice, s0, best
    if tie_choice >= 0:
        return tie_choice, s0, s0
    return -1, s0, s0


# --------------------------------------------------------------------------------------
# NumPy reference: every score in full, vectorised; the specification in code.


def scores_np(configs, points, weights, stride, counts, sensor_range):
    """Scores of many configurations, NumPy reference of :func:`score_nb`.

    Parameters
    ----------
    configs : ndarray of shape (C, N, 2), float64
        Configurations, field units.
    points, weights, stride, counts, sensor_range
        As in :func:`score_nb`; rows of ``points`` outside every group are ignored.

    Returns
    -------
    ndarray of shape (C,), float64
        Summed in the kernel's order (``cumsum`` is a sequential sum).
    """
    configs = np.asarray(configs, dtype=np.float64)
    n_groups = counts.shape[0]
    slot = np.arange(stride)
    rows = np.arange(n_groups)[:, None] * stride + slot[None, :]  # (M, stride)
    valid = slot[None, :] < counts[:, None]
    rows = np.where(valid, rows, 0)
    px = points[rows, 0]  # (M, stride)
    py = points[rows, 1]
    dx = configs[:, :, 0][:, :, None, None] - px[None, None]  # (C, N, M, stride)
    dy = configs[:, :, 1][:, :, None, None] - py[None, None]
    covered = (dx * dx + dy * dy <= sensor_range * sensor_range).any(axis=1) & valid
    w = np.where(covered, weights[rows][None], 0.0)  # (C, M, stride)
    per_target = np.cumsum(w, axis=2)[:, :, -1]
    return np.cumsum(per_target, axis=1)[:, -1]


def spreads_np(configs):
    """Sums of pairwise distances of many configurations, NumPy reference of :func:`spread_nb`.

    Parameters
    ----------
    configs : ndarray of shape (C, N, 2), float64

    Returns
    -------
    ndarray of shape (C,), float64
        Field units; pairs (k, l), k < l, summed in row-major order.
    """
    configs = np.asarray(configs, dtype=np.float64)
    n = configs.shape[1]
    k, m = np.triu_indices(n, 1)
    if k.size == 0:
        return np.zeros(configs.shape[0])
    dx = configs[:, k, 0] - configs[:, m, 0]
    dy = configs[:, k, 1] - configs[:, m, 1]
    return np.cumsum(np.sqrt(dx * dx + dy * dy), axis=1)[:, -1]


def select_np(candidates, base, points, weights, stride, counts, sensor_range, ties, unit=False):
    """NumPy reference of :func:`select_nb`: same arguments (no scratch), same result.

    ``unit`` is accepted for symmetry and ignored: it only speeds up the kernel.

    Returns
    -------
    choice : int
        Chosen candidate, or -1.
    base_score, choice_score : float
    """
    s0 = scores_np(base[None], points, weights, stride, counts, sensor_range)[0]
    if candidates.shape[0] == 0:
        return -1, s0, s0
    s = scores_np(candidates, points, weights, stride, counts, sensor_range)
    best = int(np.argmax(s))  # the first among equals
    if s[best] > s0:
        return best, s0, float(s[best])
    if ties:
        tied = np.flatnonzero(s == s0)
        if tied.size:
            spread = spreads_np(candidates[tied])
            top = int(np.argmax(spread))
            if spread[top] > spreads_np(base[None])[0]:
                return int(tied[top]), s0, s0
    return -1, s0, s0
