"""Compiled scoring of candidate observer configurations (docs/model.md §6.5-§6.7).

The score of a configuration C (N observer points) against weighted target
points is ``sum_j sum_{p in group j} w_p * covered_p``, where ``covered_p``
says whether point p lies within the sensor range SR of at least one point of
C (squared distance ``<= SR*SR``), and group j holds the points of target j.
With one point of weight 1 per target this is the model's ``score(C, X)`` (§6.5), the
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

Ties (``hch``, ``hchp``) are compared by spread through
:mod:`ctograph._kernels.spread`, which decides most comparisons from O(N)
bounds and sums the O(N^2) pairwise distances only where they cannot decide.

Neither bound changes a result; :func:`select_np` computes every score in full
and must agree exactly (``tests/test_score.py``).

Memory and time: the unsure points are packed once per call, likeliest-lost
first, into contiguous coordinates with int32 lists of their reaching
observers, so a candidate costs O(unsure points) and the scratch is a few words
per point plus one int32 per (unsure point, reaching observer) pair, not
O(points x N). Groups are given by their first rows, so a caller can store
them padded to a stride or packed (``hchp``'s predictions are packed).
"""

import math
from typing import NamedTuple

import numpy as np

from ctograph._kernels import jit
from ctograph._kernels.spread import (
    tie_choice,
    tie_consider_nb,
    tie_reset_nb,
    tie_stats,
    tie_workspace,
)

#: Relative safety margin of the reach classification (far above float64 rounding).
MARGIN = 1e-8
#: Relative tolerance of the early exit for non-integer scores.
TOLERANCE = 1e-9
#: Up to this many unsure points are ordered by insertion sort, more by a merge sort.
SMALL_SORT = 32


class Baseline(NamedTuple):
    """What the candidate loop measures candidates against (scalars, passed by value)."""

    s0: float  #: the base configuration's score
    total: float  #: summed weight of the points not *never* covered: the most any candidate scores
    r2: float  #: SR * SR, squared field units
    ties: bool  #: whether ties are broken by spread


def select_workspace(n_observers, n_groups, n_points):
    """Scratch sizes ``(n_float, n_int)`` that :func:`select_nb` needs.

    O(N + M + P): the per-point scratch is a few words, whatever N is. The
    lists of reaching observers, one int32 per (unsure point, reaching
    observer) pair, are sized per call and allocated by the kernel.

    Parameters
    ----------
    n_observers : int
        N, points per configuration.
    n_groups : int
        M, number of targets (groups of points).
    n_points : int
        Rows of the point array (at least the last group's end).
    """
    tie_f, tie_i = tie_workspace(n_observers)
    # reach, radii, sorting scratch; per target fixed sums; per unsure point key, x, y;
    # the spread tie-break's coefficients
    n_float = 4 * n_observers + n_groups + 3 * n_points + tie_f
    # the tie-break's counters; per row coverage; per unsure point row and list offset (+1)
    n_int = tie_i + 3 * n_points + 1
    return n_float, n_int


@jit
def _tie_scratch(n_obs, n_groups, n_rows, work_f, work_i):
    """Split the scratch: the tie-break's floats (after the scorer's), its ints (first).

    Returns ``(tie_f, tie_i, scorer_i)``, the last being the scorer's ints.
    """
    at_f = 4 * n_obs + n_groups + 3 * n_rows
    size_f, size_i = tie_workspace(n_obs)
    return work_f[at_f : at_f + size_f], work_i[:size_i], work_i[size_i:]


def tie_counters(work_i):
    """What the last :func:`select_nb` call on ``work_i`` did for its ties (``spread.STAT_NAMES``).

    Counts, for the benchmarks: tied candidates compared, comparisons the O(N)
    bounds decided, fast O(N^2) sums and exact fixed-order sums taken.
    """
    return tie_stats(work_i[: tie_workspace(1)[1]])


def strided_first(n_groups, stride):
    """First rows ``j * stride`` of ``n_groups`` groups padded to a fixed stride, int64."""
    return np.arange(n_groups, dtype=np.int64) * np.int64(stride)


def packed_first(counts):
    """First rows of groups of ``counts`` points stored one after another, int64."""
    counts = np.asarray(counts, dtype=np.int64)
    return np.cumsum(counts) - counts


@jit
def score_nb(config, points, weights, first, counts, sensor_range):
    """Score of one configuration: sum of the weights of covered points.

    Parameters
    ----------
    config : ndarray of shape (N, 2), float64
        Observer points, field units.
    points : ndarray of shape (P, 2), float64
        Target points; group j is rows ``first[j]`` to ``first[j] + counts[j]``.
    weights : ndarray of shape (P,), float64
        Weight of each point (1 for a plain count, a probability for ``hchp``).
    first : ndarray of shape (M,), int64
        First row of each group. Groups do not overlap; rows outside every
        group are ignored (``strided_first`` gives the padded layout of a
        fixed stride, ``packed_first`` the layout without gaps).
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
        start = first[j]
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
def _classify(candidates, base, points, weights, first, counts, sensor_range, work_f, work_i):
    """Reach bounds, the class of every point, and the base's score, in one pass.

    Writes ``work_f``: reach, the squared inner and outer radii per observer,
    each target's fixed sum (the weight of its sure points, or -1.0 if it has
    an unsure point) and each unsure point's sort key; ``work_i``: each row's
    coverage (1 sure, 0 never or unsure) and the rows of the unsure points, in
    row order. Returns ``(n_unsure, n_pairs, total, s0)``: how many points are
    unsure, how many (unsure point, reaching observer) pairs there are, the
    summed weight of the points not *never* covered (the most any candidate
    can score), and the base's score, summed as :func:`score_nb` sums it.
    """
    n_cand = candidates.shape[0]
    n_obs = base.shape[0]
    n_groups = counts.shape[0]
    n_rows = points.shape[0]
    reach = work_f[0:n_obs]
    lo = work_f[n_obs : 2 * n_obs]
    hi = work_f[2 * n_obs : 3 * n_obs]
    fixed = work_f[4 * n_obs : 4 * n_obs + n_groups]
    key = work_f[4 * n_obs + n_groups : 4 * n_obs + n_groups + n_rows]
    cover = work_i[0:n_rows]
    unsure_row = work_i[n_rows : 2 * n_rows]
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
    r2 = sensor_range * sensor_range
    n_unsure = 0
    n_pairs = 0
    total = 0.0
    s0 = 0.0
    for j in range(n_groups):
        start = first[j]
        e_base = 0.0
        e_sure = 0.0
        open_group = False
        for p in range(start, start + counts[j]):
            px = points[p, 0]
            py = points[p, 1]
            sure = False
            seen = False  # covered by the base
            m = 0
            nearest = math.inf
            for k in range(n_obs):
                dx = base[k, 0] - px
                dy = base[k, 1] - py
                dd = dx * dx + dy * dy
                if dd <= lo[k]:
                    sure = True
                    break
                if dd <= hi[k]:
                    m += 1
                    if dd < nearest:
                        nearest = dd
                    if dd <= r2:
                        seen = True
            w = weights[p]
            if sure:
                cover[p] = 1
                e_sure += w
                total += w
                seen = True
            else:
                cover[p] = 0
                if m > 0:
                    unsure_row[n_unsure] = p
                    key[n_unsure] = w * nearest
                    n_unsure += 1
                    n_pairs += m
                    total += w
                    open_group = True
            if seen:
                e_base += w
        s0 += e_base
        fixed[j] = -1.0 if open_group else e_sure
    return n_unsure, n_pairs, total, s0


@jit
def _pack(base, points, n_groups, n_unsure, n_pairs, work_f, work_i):
    """Order the unsure points likeliest-lost first and pack them for the candidate loop.

    The key is ``w_p * d_p``, with ``d_p`` the squared distance from point p to
    its nearest reaching observer in the base: far and heavy points first,
    equal keys in row order (a stable sort). Writes their coordinates
    contiguously into ``work_f`` and the offsets of their observer lists into
    ``work_i``; returns the lists (int32, nearest observer first), the one
    array this kernel allocates, sized to the pairs that exist.
    """
    n_obs = base.shape[0]
    n_rows = points.shape[0]
    hi = work_f[2 * n_obs : 3 * n_obs]
    d2 = work_f[3 * n_obs : 4 * n_obs]
    at = 4 * n_obs + n_groups
    key = work_f[at : at + n_rows]
    ux = work_f[at + n_rows : at + 2 * n_rows]
    uy = work_f[at + 2 * n_rows : at + 3 * n_rows]
    unsure_row = work_i[n_rows : 2 * n_rows]
    offset = work_i[2 * n_rows : 3 * n_rows + 1]
    if n_unsure <= SMALL_SORT:
        for a in range(1, n_unsure):  # insertion sort, largest key first, stable
            d = key[a]
            p = unsure_row[a]
            q = a
            while q > 0 and key[q - 1] < d:
                key[q] = key[q - 1]
                unsure_row[q] = unsure_row[q - 1]
                q -= 1
            key[q] = d
            unsure_row[q] = p
    else:
        perm = np.argsort(-key[:n_unsure], kind="mergesort")
        rows = np.empty(n_unsure, dtype=unsure_row.dtype)
        for a in range(n_unsure):  # gathered by loops: a slice assignment compiles seconds
            rows[a] = unsure_row[perm[a]]
        for a in range(n_unsure):
            unsure_row[a] = rows[a]
    near = np.empty(n_pairs, dtype=np.int32)
    q0 = 0
    for a in range(n_unsure):
        p = unsure_row[a]
        px = points[p, 0]
        py = points[p, 1]
        ux[a] = px
        uy[a] = py
        offset[a] = q0
        m = 0
        for k in range(n_obs):  # the test of _classify, for a point known not to be sure
            dx = base[k, 0] - px
            dy = base[k, 1] - py
            dd = dx * dx + dy * dy
            if dd <= hi[k]:
                q = m  # insert k into the nearest-first list of this point
                while q > 0 and d2[q - 1] > dd:
                    d2[q] = d2[q - 1]
                    near[q0 + q] = near[q0 + q - 1]
                    q -= 1
                d2[q] = dd
                near[q0 + q] = k
                m += 1
        q0 += m
    offset[n_unsure] = q0
    return near


@jit
def _covered(candidate, x, y, near, begin, end, r2):
    """Whether (x, y) is within SR of one of the observers ``near[begin:end]`` of ``candidate``."""
    for q in range(begin, end):
        k = near[q]
        dx = candidate[k, 0] - x
        dy = candidate[k, 1] - y
        if dx * dx + dy * dy <= r2:
            return True
    return False


@jit
def _scan_unit(candidates, base, n_groups, n_rows, n_unsure, near, baseline, work_f, work_i):
    """Candidate loop when every weight is 1: scores are counts, exact in any order.

    The unsure points are visited likeliest-lost first, and a candidate stops
    as soon as the points it has lost leave it unable to beat (or, where ties
    matter, equal) the best so far. ``baseline`` is a :class:`Baseline`.
    Returns (choice, best, tie_choice).
    """
    s0 = baseline.s0
    total = baseline.total
    r2 = baseline.r2
    ties = baseline.ties
    n_cand = candidates.shape[0]
    n_obs = candidates.shape[1]
    tie_f, tie_i, work_i = _tie_scratch(n_obs, n_groups, n_rows, work_f, work_i)
    at = 4 * n_obs + n_groups
    ux = work_f[at + n_rows : at + 2 * n_rows]
    uy = work_f[at + 2 * n_rows : at + 3 * n_rows]
    offset = work_i[2 * n_rows : 3 * n_rows + 1]
    best = s0
    choice = -1
    improved = False
    reach = work_f[0:n_obs]
    for i in range(n_cand):
        need_tie = ties and not improved
        floor = best - 0.5 if need_tie else best + 0.5
        if total < floor:
            continue
        cand = candidates[i]
        lost = 0.0
        pruned = False
        for a in range(n_unsure):
            if not _covered(cand, ux[a], uy[a], near, offset[a], offset[a + 1], r2):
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
            tie_consider_nb(candidates, i, base, reach, tie_f, tie_i)
    return choice, best, tie_choice(tie_i)


@jit
def _scan_weighted(
    candidates, base, weights, first, counts, n_rows, n_unsure, near, baseline, work_f, work_i
):
    """Candidate loop for general weights.

    A first pass over the unsure points, likeliest-lost first, adds up the
    weight a candidate loses and stops it once ``mass - lost`` falls short of
    the best by more than the rounding tolerance. A candidate that survives is
    then scored exactly, in the fixed (target, point) order, from the coverage
    the first pass recorded; a target without unsure points adds its fixed
    sum, so that costs O(M + points of the targets with unsure points).
    ``baseline`` is a :class:`Baseline`. Returns (choice, best, tie_choice).
    """
    s0 = baseline.s0
    total = baseline.total
    r2 = baseline.r2
    ties = baseline.ties
    n_cand = candidates.shape[0]
    n_obs = candidates.shape[1]
    n_groups = counts.shape[0]
    tie_f, tie_i, work_i = _tie_scratch(n_obs, n_groups, n_rows, work_f, work_i)
    fixed = work_f[4 * n_obs : 4 * n_obs + n_groups]
    at = 4 * n_obs + n_groups
    ux = work_f[at + n_rows : at + 2 * n_rows]
    uy = work_f[at + 2 * n_rows : at + 3 * n_rows]
    cover = work_i[0:n_rows]
    unsure_row = work_i[n_rows : 2 * n_rows]
    offset = work_i[2 * n_rows : 3 * n_rows + 1]
    tol = TOLERANCE * (1.0 + total)
    best = s0
    choice = -1
    improved = False
    reach = work_f[0:n_obs]
    for i in range(n_cand):
        need_tie = ties and not improved
        floor = best - tol
        if total < floor:
            continue
        cand = candidates[i]
        lost = 0.0
        pruned = False
        for a in range(n_unsure):
            if _covered(cand, ux[a], uy[a], near, offset[a], offset[a + 1], r2):
                cover[unsure_row[a]] = 1
            else:
                cover[unsure_row[a]] = 0
                lost += weights[unsure_row[a]]
                if total - lost < floor:
                    pruned = True
                    break
        if pruned:
            continue
        acc = 0.0
        for j in range(n_groups):
            e = fixed[j]
            if e < 0.0:
                e = 0.0
                start = first[j]
                for p in range(start, start + counts[j]):
                    if cover[p] == 1:
                        e += weights[p]
            acc += e
        if acc > best:
            best = acc
            choice = i
            improved = True
        elif need_tie and acc == s0:
            tie_consider_nb(candidates, i, base, reach, tie_f, tie_i)
    return choice, best, tie_choice(tie_i)


@jit
def select_nb(candidates, base, points, weights, first, counts, sensor_range, ties, unit,
              work_f, work_i):  # fmt: skip
    """Score all candidates in one pass and pick one by the hill climbing rule.

    The rule (docs/model.md §6.5, §6.6): let ``s0`` be the base's score. If some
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
    points, weights, first, counts, sensor_range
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
    O(P N) to classify the points, O(U log U) to order the U unsure ones,
    then per candidate at most one distance test per (unsure point, reaching
    observer) pair, usually far fewer. With ties, O(N^2) once if a candidate
    ties, then O(N) per tied candidate, plus O(N^2) for each comparison the
    bounds of ``_kernels.spread`` leave open. The last call's tie counts are
    read with :func:`tie_counters`. Memory: the O(N + M + P) scratch, and
    one int32 per (unsure point, reaching observer) pair, allocated per call.
    Assumes valid input.
    """
    r2 = sensor_range * sensor_range
    n_groups = counts.shape[0]
    n_rows = points.shape[0]
    _, tie_i, scorer_i = _tie_scratch(base.shape[0], n_groups, n_rows, work_f, work_i)
    n_unsure, n_pairs, total, s0 = _classify(
        candidates, base, points, weights, first, counts, sensor_range, work_f, scorer_i
    )
    tie_reset_nb(tie_i)
    if candidates.shape[0] == 0:
        return -1, s0, s0
    near = _pack(base, points, n_groups, n_unsure, n_pairs, work_f, scorer_i)
    baseline = Baseline(s0, total, r2, ties)
    if unit:
        choice, best, tied = _scan_unit(
            candidates, base, n_groups, n_rows, n_unsure, near, baseline, work_f, work_i
        )
    else:
        choice, best, tied = _scan_weighted(
            candidates, base, weights, first, counts, n_rows, n_unsure, near, baseline,
            work_f, work_i,
        )  # fmt: skip
    if choice >= 0:
        return choice, s0, best
    if tied >= 0:
        return tied, s0, s0
    return -1, s0, s0


# --------------------------------------------------------------------------------------
# NumPy reference: every score in full, vectorised; the specification in code.


def scores_np(configs, points, weights, first, counts, sensor_range):
    """Scores of many configurations, NumPy reference of :func:`score_nb`.

    Parameters
    ----------
    configs : ndarray of shape (C, N, 2), float64
        Configurations, field units.
    points, weights, first, counts, sensor_range
        As in :func:`score_nb`; rows of ``points`` outside every group are ignored.

    Returns
    -------
    ndarray of shape (C,), float64
        Summed in the kernel's order (``cumsum`` is a sequential sum).
    """
    configs = np.asarray(configs, dtype=np.float64)
    first = np.asarray(first, dtype=np.int64)
    counts = np.asarray(counts, dtype=np.int64)
    width = max(int(counts.max(initial=0)), 1)
    slot = np.arange(width)
    rows = first[:, None] + slot[None, :]  # (M, width)
    valid = slot[None, :] < counts[:, None]
    rows = np.where(valid, rows, 0)
    px = points[rows, 0]  # (M, width)
    py = points[rows, 1]
    dx = configs[:, :, 0][:, :, None, None] - px[None, None]  # (C, N, M, width)
    dy = configs[:, :, 1][:, :, None, None] - py[None, None]
    covered = (dx * dx + dy * dy <= sensor_range * sensor_range).any(axis=1) & valid
    w = np.where(covered, weights[rows][None], 0.0)  # (C, M, width)
    per_target = np.cumsum(w, axis=2)[:, :, -1]
    return np.cumsum(per_target, axis=1)[:, -1]


def spreads_np(configs):
    """Sums of pairwise distances of many configurations, reference of ``spread.spread_nb``.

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


def select_np(candidates, base, points, weights, first, counts, sensor_range, ties, unit=False):
    """NumPy reference of :func:`select_nb`: same arguments (no scratch), same result.

    ``unit`` is accepted for symmetry and ignored: it only speeds up the kernel.

    Returns
    -------
    choice : int
        Chosen candidate, or -1.
    base_score, choice_score : float
    """
    s0 = scores_np(base[None], points, weights, first, counts, sensor_range)[0]
    if candidates.shape[0] == 0:
        return -1, s0, s0
    s = scores_np(candidates, points, weights, first, counts, sensor_range)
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
