"""Compiled receding-horizon greedy planner ``greedy-predictive`` (twin: ``controllers.greedy``).

The planner of docs/model.md §6.9. One planning call, at an update step,
gives each observer one *move*: a rule for where it flies over the next H
steps (H the horizon).

- **Track** an anchor, a target or the midpoint of two close targets: at the
  start of each update window (every P steps, P the update period) fly
  straight, at ``observer_speed``, toward the anchor's predicted position at
  the end of that window and wait there if early. Only the first window's
  destination is sent now; the later windows are what the next plans will
  send if they keep the anchor, so that a horizon longer than P values
  following a target rather than parking where it was.
- **Go to** a fixed point, a target's likely point or the midpoint of a close
  pair, or the observer's own position (*stay*) or its current destination
  (*keep*), and wait there.

With the exact graph prediction of every target at a few sample times
(:mod:`ctograph._kernels.prediction`), the plan maximises

    F = sum over sample blocks b, targets j and their predicted points p of
        weight_b * prob_p * [p is within SR of some chosen trajectory at b],

the expected number of target-steps observed over the horizon, the observers'
travel included (they observe on the way). F is monotone submodular in the set
of moves and "one move per observer" is a partition matroid, so the greedy
choice is within a factor 1/2 of the best plan over these moves; local search
then changes one observer at a time (and swaps two observers' goals) while
that strictly helps.

Steps of one call:

1. **Prediction.** For each sample block b (representative step and integer
   weight in ``params``, see ``controllers.greedy.schedule``), each target's
   points after travelling ``RV * step_b`` along the graph, at most
   ``max_paths``, most likely first, probabilities quantised to integers
   (``QUANT`` per unit) and multiplied by the block weight: a :class:`Points`
   set. Every score is an integer sum from here on, so it does not depend on
   the order of summation and the NumPy twin agrees exactly. A target's
   anchor position at block b is the centroid of its points weighted by
   probability (its most likely point if none has weight).
2. **Goals** (a :class:`Goals` record). Anchors: every target and, with
   ``pairs``, two targets whose anchor positions in the first window are
   within 2 SR. Fixed points: every target's most likely point at the middle
   block and, with ``pairs``, the midpoints of the most likely middle-block
   points of two targets within 2 SR. Close pairs are found on a grid
   (:func:`close_pairs_nb`): work and memory O(M + pairs), never O(M^2).
3. **Moves.** Per observer, the tracking and fixed-point moves whose first
   destination is among the ``max_moves`` nearest (0 = all), then stay and
   keep. A move that keeps (its first destination within ``KEEP_RADIUS * SR``
   of the current destination) gets a bonus of ``commit`` target-steps when it
   gains anything, against churn.
4. **Cover lists.** For each move, the predicted points within SR of the
   observer at each block (``travel``: where the flight has got to; else as
   if it were at the first destination at once), found on a uniform
   :class:`Grid` of three-row strips (one range of entries a lookup), for the
   considered moves only.
5. **Greedy.** Repeatedly give a not yet served observer the move of largest
   marginal gain (first in (observer, move) order among equals), until all
   have one or none gains. Gains are kept exact through an inverse index.
6. **Local search.** Up to ``local_sweeps`` sweeps: each observer in turn
   takes the move that adds most to the others' coverage if that is strictly
   more than its move adds; then (``swap_sweeps``) two observers exchange
   their goals if that strictly helps.
7. **Idle observers** (no move, or one that adds nothing): ``KEEP`` keeps the
   current destination, ``STAY`` stays, ``SEEK`` heads, one observer after
   another, for the fixed point c maximising ``uncovered(c) * H / (H + |c -
   o_k|)``, uncovered(c) the weight of not yet covered points within SR of c
   at any block; those points then count as covered.

The parameters are a :class:`GreedyParams` record (built by
``GreedyPredictive.params_record``). No random numbers are drawn.
"""

import math
from typing import NamedTuple

import numpy as np

from ctograph._kernels import inline, jit, leaf
from ctograph._kernels.nearest import MAX_CELLS, bucket_nb, nearest_goals_nb
from ctograph._kernels.prediction import (
    Limits,
    default_limits,
    effective_kind,
    empty_predicted,
    frontier_nb,
    predict_turns_into_nb,
)

#: Integer weight of probability 1 (probabilities are quantised to multiples of 1 / QUANT).
QUANT = 65536.0
#: Integer weight of one step of weight 1 in a sample block.
WEIGHT_QUANT = 64
#: Grid cell size in units of SR (points within SR of a place are looked up on it).
CELL_PER_RANGE = 1.0
#: Columns of a cover-list strip per grid cell: a lookup scans a width of 2 SR and a bit
#: over columns of SR / 4 (2.25 SR) instead of 3 SR over cells of SR.
STRIP_COLUMNS = 4
#: Relative margin of the grid lookup's reach over SR (far above rounding error).
SPAN_MARGIN = 1e-9

#: What an idle observer does (``GreedyParams.idle``): keep its destination, stay, seek.
KEEP = 0
STAY = 1
SEEK = 2

# Settings that were parameters and are fixed now, because the ablations found no gain in
# changing them. Each figure is the alternative's mean rho minus the default's, pooled over
# the 13 distinct Table 1 scenarios x seeds 0..19 with its 95% CI, then the number of the
# 15 columns significantly worse / better (docs/planner.md, "Fixed settings"). Where the
# code implements only the fixed value, the constant records the choice.
#: Factor of the steps after the next update in the block weights: none
#: (``tail_weight=0.5``: -0.001 ± 0.001, 2 / 0).
TAIL_WEIGHT = 1.0
#: Sample blocks of equal length (``geometric`` growth: -0.004 ± 0.001, 11 / 0).
SPACING = "uniform"
#: A tracked target is the centroid of its predicted points, its most likely point if no
#: point has weight (``likely``: -0.002 ± 0.001, 4 / 0).
ANCHOR = "centroid"
#: Pair anchors with every partner within 2 SR (at most 2 nearest: -0.001 ± 0.001, 7 / 0).
MAX_PARTNERS = 0
#: Fixed points per target: its most likely point (3: -0.001 ± 0.001, 0 / 0).
N_TOP = 1
#: Sample blocks whose points are fixed points: the middle one (all: -0.006 ± 0.001, 11 / 0).
CANDIDATE_TIMES = 1
#: Moves to any distance (only within 0.5 (v H + SR): -0.005 ± 0.001, 10 / 0).
REACH = 0.0
#: A move keeps to the current destination if it heads within this fraction of SR of it
#: (0.25: -0.000 ± 0.001, 1 / 0; 1.0: -0.001 ± 0.001, 3 / 0).
KEEP_RADIUS = 0.5
#: The seek's grid of uncovered points is this many times finer a side than the cover
#: lists' (cells of SR / 4): its candidates' bounds are closer to their values, and a
#: lookup scans less beside the disk. Large world (N 100, M 1,000, V 5,000): 45,000 -> 29,000
#: exact evaluations a plan (8: 26,000).
SEEK_SUBCELLS = 4
#: Steps the automatic horizon reaches beyond the next update (8: +0.000 ± 0.000, 0 / 0).
LOOKAHEAD = 0
#: How far into each update window a tracking move aims, fraction of P
#: (0.5: -0.001 ± 0.001, 1 / 0).
AIM = 1.0
#: Staying where it is is a move of every observer (without: -0.000 ± 0.001, 0 / 0).
STAY_MOVE = True
#: Fixed points are moves, not only seek targets (without: -0.000 ± 0.001, 1 / 1).
STATIC = True


class GreedyParams(NamedTuple):
    """Parameters of ``greedy-predictive`` (built by ``GreedyPredictive.params_record``)."""

    horizon: float  #: H, steps (the distance scale of SEEK)
    period: int  #: P, update period, steps, >= 1
    speed: float  #: observer speed v, field units per step
    steps: np.ndarray  #: (S,) int64, the step each sample block stands for, increasing
    weights: np.ndarray  #: (S,) int64, each block's integer weight
    window_blocks: np.ndarray  #: (W,) int64, the block each update window aims at
    max_paths: int  #: predicted points kept per target and block, >= 1
    track: bool  #: tracking moves
    pairs: bool  #: pair anchors and midpoints
    max_moves: int  #: tracking and fixed-point moves per observer, nearest first (0: all)
    travel: bool  #: score along the flight (else as if at the first destination at once)
    commit: float  #: bonus of a move that keeps to the current destination, target-steps
    local_sweeps: int  #: one-observer local search sweeps, >= 0
    swap_sweeps: int  #: two-observer swap sweeps, >= 0
    idle: int  #: KEEP, STAY or SEEK
    predictor: int = 0  #: how predicted targets turn: UNIFORM, LEARNED or ORACLE
    #: prediction expansions per target and block before each path is followed to one leaf
    #: (``Limits.max_expansions``); -1: the default budget, ``default_limits(max_paths)``
    max_expansions: int = -1


class Points(NamedTuple):
    """Weighted predicted target points, in (block, target, rank) order; P points."""

    px: np.ndarray  #: (P,) float64, x, field units
    py: np.ndarray  #: (P,) float64, y, field units
    pw: np.ndarray  #: (P,) int64, weight: quantised probability x block weight, >= 0
    pb: np.ndarray  #: (P,) int64, sample block
    pj: np.ndarray  #: (P,) int64, target
    pr: np.ndarray  #: (P,) int64, rank among the target's points at the block, 0 = most likely


class Grid(NamedTuple):
    """The points bucketed by (block, row, column) of a uniform grid over the field, in
    *strips*.

    The grid has square cells of side ``cell``; strip s of a block holds the points of cell
    rows s - 1, s and s + 1, bucketed by columns ``STRIP_COLUMNS`` times narrower than a
    cell and, within a column, in point order. A point is in up to three strips. A lookup
    of the columns ``x0 .. x1`` of three rows is then one range of the strip of the
    middle row.
    """

    cell: float  #: cell side, field units
    nx: int  #: cells along x
    ny: int  #: cells along y (and strips)
    start: np.ndarray  #: (n_blocks * ny * nx * STRIP_COLUMNS + 1,) int64, bucket offsets
    order: np.ndarray  #: (E,) int64, the entries' point indices, E <= 3 P
    x: np.ndarray  #: (E,) float64, their x, field units (read in order: no scattered loads)
    y: np.ndarray  #: (E,) float64, their y


class Goals(NamedTuple):
    """The goals that moves share: anchors to track and fixed points to go to."""

    ax: np.ndarray  #: (n_blocks * M,) float64, anchor x of target j at block b, index b M + j
    ay: np.ndarray  #: (n_blocks * M,) float64, anchor y
    n_targets: int  #: M
    first: np.ndarray  #: (A,) int64, each tracking move's target
    second: np.ndarray  #: (A,) int64, its second target (-1: a single target)
    cx: np.ndarray  #: (C,) float64, fixed points' x, field units
    cy: np.ndarray  #: (C,) float64, fixed points' y, field units


@jit
def grown_nb(items, n, size):
    """A new int64 array of ``size`` (>= n) whose first n entries are ``items[:n]``.

    Copied by a loop: a slice assignment would compile numba's broadcasting
    checks, seconds of every cold start.
    """
    out = np.empty(size, dtype=np.int64)
    for i in range(n):
        out[i] = items[i]
    return out


@jit
def head_nb(pts, n):
    """The first ``n`` points of the :class:`Points` ``pts``, as a :class:`Points` of views."""
    return Points(pts.px[:n], pts.py[:n], pts.pw[:n], pts.pb[:n], pts.pj[:n], pts.pr[:n])


@jit
def prediction_limits_nb(params):
    """The :class:`~ctograph._kernels.prediction.Limits` of the prediction of a plan."""
    limits = default_limits(params.max_paths)
    if params.max_expansions < 0:
        return limits
    return Limits(limits.max_paths, limits.max_frontier, params.max_expansions)


@jit
def collect_points_nb(params, targets, graph, rules, pts, ax, ay, traffic):
    """Predicted points of every target at every sample block, with integer weights.

    Parameters
    ----------
    params : GreedyParams
        Its ``steps``, ``weights``, ``max_paths``, ``max_expansions`` and
        ``predictor`` are read.
    targets : TargetState
        The M targets' edge states.
    graph : Graph
        The road graph.
    rules : Rules
        Its ``target_speed`` and ``u_turns`` are read.
    pts : Points
        Room for ``n_blocks * M * max_paths`` points; the first n are written,
        in (block, target, rank) order, ranks most likely first; points whose
        quantised probability is 0 are left out.
    ax, ay : ndarray of shape (n_blocks * M,), float64
        Written: each target's anchor position per block, at index ``b * M +
        j``: the centroid of its points weighted by the quantised
        probabilities (summed in rank order), or its most likely point if
        none has weight. Field units.
    traffic : Traffic
        The run's traffic record, for ``params.predictor`` (``_kernels.prediction``).

    Returns
    -------
    int
        n, the number of points written.
    """
    steps = params.steps
    weights = params.weights
    max_paths = params.max_paths
    m = targets.prev.shape[0]
    px = pts.px
    py = pts.py
    pw = pts.pw
    pb = pts.pb
    pj = pts.pj
    pr = pts.pr
    limits = prediction_limits_nb(params)
    pred = empty_predicted(m, max_paths)
    oxy = pred.xy
    oprob = pred.prob
    ocount = pred.count
    n = 0
    kind = effective_kind(params.predictor, traffic)
    work = frontier_nb(limits, kind, graph.indptr)  # one workspace for every block
    for b in range(steps.shape[0]):
        distance = rules.target_speed * steps[b]
        # only each target's count rows are read below: no padding
        predict_turns_into_nb(graph, targets, distance, rules.u_turns, limits, pred, kind,
                              traffic, 0, work, False)  # fmt: skip
        for j in range(m):
            sq = 0.0
            sx = 0.0
            sy = 0.0
            for r in range(ocount[j]):
                row = j * max_paths + r
                q = np.int64(math.floor(oprob[row] * QUANT + 0.5))
                if q <= 0:
                    continue
                px[n] = oxy[row, 0]
                py[n] = oxy[row, 1]
                pw[n] = q * weights[b]
                pb[n] = b
                pj[n] = j
                pr[n] = r
                n += 1
                sq += q
                sx += q * oxy[row, 0]
                sy += q * oxy[row, 1]
            if sq == 0.0:
                ax[b * m + j] = oxy[j * max_paths, 0]
                ay[b * m + j] = oxy[j * max_paths, 1]
            else:
                ax[b * m + j] = sx / sq
                ay[b * m + j] = sy / sq
    return n


@jit
def grid_shape_nb(width, height, sensor_range):
    """Cell size (SR * CELL_PER_RANGE, at most 64 cells a side) and the cells along x and y."""
    cell = max(CELL_PER_RANGE * sensor_range, max(width, height) / 64.0)
    nx = max(1, np.int64(math.ceil(width / cell)))
    ny = max(1, np.int64(math.ceil(height / cell)))
    return cell, nx, ny


@jit
def span_nb(x, reach, cell, n):
    """Cells ``lo .. hi`` along one axis that hold every point within ``reach`` of x."""
    lo = min(max(np.int64(math.floor((x - reach) / cell)), 0), n - 1)
    hi = min(max(np.int64(math.floor((x + reach) / cell)), 0), n - 1)
    return lo, hi


@inline
def _span_scaled_nb(x, reach, inv_cell, n):
    """:func:`span_nb` with the cells' reciprocal side, as :func:`grid_nb` places the points:
    a product has a fifth of a quotient's latency, and it is on every lookup's path to its
    first load. Rounding is monotone, so a point within ``reach`` of x is still in
    ``lo .. hi``; only which cell a point on a cell boundary is in may differ."""
    lo = min(max(np.int64(math.floor((x - reach) * inv_cell)), 0), n - 1)
    hi = min(max(np.int64(math.floor((x + reach) * inv_cell)), 0), n - 1)
    return lo, hi


@jit
def grid_nb(pts, n_blocks, width, height, sensor_range):
    """Bucket the points by (block, strip, grid column): a counting sort, stable.

    Parameters
    ----------
    pts : Points
        The points, with blocks ``pb`` in [0, n_blocks).
    n_blocks : int
        Number of sample blocks.
    width, height, sensor_range : float
        Field size and SR, field units (the cells: :func:`grid_shape_nb`; points outside
        the field go to the border cells).

    Returns
    -------
    Grid
    """
    px = pts.px
    py = pts.py
    pb = pts.pb
    n_points = px.shape[0]
    cell, nx, ny = grid_shape_nb(width, height, sensor_range)
    n_columns = nx * STRIP_COLUMNS
    n_buckets = ny * n_columns
    # as the lookups' (a product is cheaper than a quotient)
    inv_cell = 1.0 / cell
    inv_column = STRIP_COLUMNS / cell
    # a counting sort of the entries (point p in the strips of rows cy - 1, cy, cy + 1 that
    # exist), written in point order: within a bucket, ascending p
    own = np.empty(n_points, dtype=np.int64)  # p's bucket in its own row's strip
    own_row = np.empty(n_points, dtype=np.int64)
    start = np.zeros(n_blocks * n_buckets + 1, dtype=np.int64)
    for p in range(n_points):
        cx = min(max(np.int64(math.floor(px[p] * inv_column)), 0), n_columns - 1)
        cy = min(max(np.int64(math.floor(py[p] * inv_cell)), 0), ny - 1)
        key = pb[p] * n_buckets + cy * n_columns + cx
        own[p] = key
        own_row[p] = cy
        if cy > 0:
            start[key - n_columns + 1] += 1
        start[key + 1] += 1
        if cy < ny - 1:
            start[key + n_columns + 1] += 1
    for k in range(n_blocks * n_buckets):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    n_entries = start[n_blocks * n_buckets]
    order = np.empty(n_entries, dtype=np.int64)
    sorted_x = np.empty(n_entries)
    sorted_y = np.empty(n_entries)
    for p in range(n_points):
        key = own[p]
        cy = own_row[p]
        for t in range(3):
            if (t == 0 and cy == 0) or (t == 2 and cy == ny - 1):
                continue  # no strip above the first row or below the last
            k = key + (t - 1) * n_columns
            i = fill[k]
            fill[k] += 1
            order[i] = p
            sorted_x[i] = px[p]
            sorted_y[i] = py[p]
    return Grid(cell, nx, ny, start, order, sorted_x, sorted_y)


#: Up to this many items, :func:`close_pairs_nb` compares every pair instead.
PAIR_BRUTE = 64


@jit
def close_pairs_nb(x, y, present, reach2):
    """Every two present items a < b within ``sqrt(reach2)``, in (a, b) order, on a grid.

    Item b is close to a when ``(x[b] - x[a])**2 + (y[b] - y[a])**2 <= reach2``.
    Up to ``PAIR_BRUTE`` items every pair is compared; beyond, the items are
    bucketed on a uniform grid of cells at least the reach wide
    (at most ``MAX_CELLS`` a side, and about 4 items per cell at most), so
    each item is compared with those of its neighbouring cells only: O(n + pairs)
    for items spread over the field, and memory O(n + pairs), never O(n^2).

    Parameters
    ----------
    x, y : ndarray of shape (n,), float64
        Positions, field units.
    present : ndarray of shape (n,), bool
        Which items take part.
    reach2 : float
        Squared reach, field units squared.

    Returns
    -------
    first, second : ndarray of shape (n_pairs,), int64
        The pairs (first[i], second[i]), first < second, sorted by (first, second).
    """
    n = x.shape[0]
    span = math.sqrt(reach2) * (1.0 + SPAN_MARGIN) + SPAN_MARGIN
    n_present = 0
    x_lo = math.inf
    y_lo = math.inf
    x_hi = -math.inf
    y_hi = -math.inf
    for i in range(n):
        if present[i]:
            n_present += 1
            x_lo = min(x_lo, x[i])
            y_lo = min(y_lo, y[i])
            x_hi = max(x_hi, x[i])
            y_hi = max(y_hi, y[i])
    first = np.empty(max(64, 4 * n), dtype=np.int64)
    second = np.empty(max(64, 4 * n), dtype=np.int64)
    if n_present < 2:
        return first[:0], second[:0]
    n_pairs = 0
    if n_present <= PAIR_BRUTE:  # few items: every pair, in (a, b) order, costs less than a grid
        # room for every pair: no array is replaced inside the loops (numba's code then
        # counts references at every access: 40x the loop's time at M = 24)
        first = np.empty(n_present * (n_present - 1) // 2, dtype=np.int64)
        second = np.empty(n_present * (n_present - 1) // 2, dtype=np.int64)
        for a in range(n):
            if not present[a]:
                continue
            for b in range(a + 1, n):
                if not present[b]:
                    continue
                dx = x[b] - x[a]
                dy = y[b] - y[a]
                if dx * dx + dy * dy <= reach2:
                    first[n_pairs] = a
                    second[n_pairs] = b
                    n_pairs += 1
        return first[:n_pairs], second[:n_pairs]
    side = min(MAX_CELLS, 1 + np.int64(math.sqrt(n_present / 4.0)))
    cell = max(span, max(x_hi - x_lo, y_hi - y_lo) / side)
    nx = np.int64(math.floor((x_hi - x_lo) / cell)) + 1
    ny = np.int64(math.floor((y_hi - y_lo) / cell)) + 1
    key = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        if present[i]:
            cx = min(np.int64(math.floor((x[i] - x_lo) / cell)), nx - 1)
            cy = min(np.int64(math.floor((y[i] - y_lo) / cell)), ny - 1)
            key[i] = cy * nx + cx
    start, order = bucket_nb(key, nx * ny)  # each cell's items ascending
    close = np.empty(n_present, dtype=np.int64)
    for a in range(n):
        if not present[a]:
            continue
        x0, x1 = span_nb(x[a] - x_lo, span, cell, nx)
        y0, y1 = span_nb(y[a] - y_lo, span, cell, ny)
        n_close = 0
        for yy in range(y0, y1 + 1):
            for xx in range(x0, x1 + 1):
                c = yy * nx + xx
                for i in range(start[c], start[c + 1]):
                    b = order[i]
                    if b <= a:
                        continue
                    dx = x[b] - x[a]
                    dy = y[b] - y[a]
                    if dx * dx + dy * dy <= reach2:
                        close[n_close] = b
                        n_close += 1
        if n_close == 0:
            continue
        close[:n_close].sort()
        if n_pairs + n_close > first.shape[0]:
            size = max(2 * first.shape[0], n_pairs + n_close)
            first = grown_nb(first, n_pairs, size)
            second = grown_nb(second, n_pairs, size)
        for i in range(n_close):
            first[n_pairs] = a
            second[n_pairs] = close[i]
            n_pairs += 1
    return first[:n_pairs], second[:n_pairs]


@jit
def fixed_points_nb(pts, n_blocks, n_targets, pairs, r2):
    """Fixed points: each target's top point at the middle block, then pair midpoints.

    The middle block is ``n_blocks // 2`` (``CANDIDATE_TIMES``); a target's
    top points are its ranks below ``N_TOP``. With ``pairs``, the midpoints
    join the first (most likely) points, in the middle block, of two targets
    within 2 SR, pairs (a, b), a < b, in (a, b) order (:func:`close_pairs_nb`).

    Parameters
    ----------
    pts : Points
        The P points, in (block, target, rank) order.
    n_blocks : int
        Number of sample blocks.
    n_targets : int
        M.
    pairs : bool
        Whether to add the pair midpoints.
    r2 : float
        SR squared, field units squared.

    Returns
    -------
    cx, cy : ndarray of shape (C,), float64
        The fixed points, field units.
    """
    px = pts.px
    py = pts.py
    pb = pts.pb
    pj = pts.pj
    pr = pts.pr
    n_points = px.shape[0]
    mid = n_blocks // 2
    n_top = 0
    for p in range(n_points):
        if pr[p] < N_TOP and pb[p] == mid:
            n_top += 1
    pa = np.empty(0, dtype=np.int64)
    pbb = np.empty(0, dtype=np.int64)
    if pairs:
        first = np.full(n_targets, -1, dtype=np.int64)
        for p in range(n_points):
            if pb[p] == mid and first[pj[p]] < 0:
                first[pj[p]] = p
        fx = np.zeros(n_targets)
        fy = np.zeros(n_targets)
        present = first >= 0
        for j in range(n_targets):
            if present[j]:
                fx[j] = px[first[j]]
                fy[j] = py[first[j]]
        a, b = close_pairs_nb(fx, fy, present, 4.0 * r2)
        pa = first[a]
        pbb = first[b]
    cx = np.empty(n_top + pa.shape[0])
    cy = np.empty(n_top + pa.shape[0])
    n = 0
    for p in range(n_points):
        if pr[p] < N_TOP and pb[p] == mid:
            cx[n] = px[p]
            cy[n] = py[p]
            n += 1
    for i in range(pa.shape[0]):
        cx[n] = 0.5 * (px[pa[i]] + px[pbb[i]])
        cy[n] = 0.5 * (py[pa[i]] + py[pbb[i]])
        n += 1
    return cx, cy


@jit
def anchors_nb(ax, ay, n_targets, block, pairs, r2):
    """Anchors: every target, then (``pairs``) every two targets within 2 SR at ``block``.

    Parameters
    ----------
    ax, ay : ndarray of shape (n_blocks * M,), float64
        Anchor position of target j at block b, at index ``b * M + j``, field units.
    n_targets : int
        M.
    block : int
        The block whose positions decide the pairs (the first window's).
    pairs : bool
        Whether to add the pairs.
    r2 : float
        SR squared: a pair's positions are within squared distance ``4 r2``.

    Returns
    -------
    first, second : ndarray of shape (A,), int64
        The targets of each anchor: the single targets in index order
        (``second = -1``), then the pairs (a, b), a < b, in (a, b) order
        (:func:`close_pairs_nb`).
    """
    pa = np.empty(0, dtype=np.int64)
    pbb = np.empty(0, dtype=np.int64)
    if pairs:
        base = block * n_targets
        present = np.ones(n_targets, dtype=np.bool_)
        pa, pbb = close_pairs_nb(
            ax[base : base + n_targets], ay[base : base + n_targets], present, 4.0 * r2
        )
    first = np.empty(n_targets + pa.shape[0], dtype=np.int64)
    second = np.empty(n_targets + pa.shape[0], dtype=np.int64)
    for j in range(n_targets):
        first[j] = j
        second[j] = -1
    for i in range(pa.shape[0]):  # by a loop: a slice assignment compiles seconds
        first[n_targets + i] = pa[i]
        second[n_targets + i] = pbb[i]
    return first, second


@inline
def _legs_nb(sx, sy, tx, ty, travelled, qx, qy):
    """Where flying ``travelled`` from (sx[i], sy[i]) straight toward (tx[i], ty[i]) gets to
    (no overshoot), for every move i, into ``qx`` and ``qy`` (which may be ``sx`` and
    ``sy``). Without branches, so that it compiles to vector instructions (the division
    by a zero distance is never the point taken); twin: ``controllers.greedy.toward_np``."""
    for i in range(sx.shape[0]):
        dx = tx[i] - sx[i]
        dy = ty[i] - sy[i]
        d = math.sqrt(dx * dx + dy * dy)
        f = travelled / d
        arrived = travelled >= d
        qx[i] = tx[i] if arrived else sx[i] + dx * f
        qy[i] = ty[i] if arrived else sy[i] + dy * f


@leaf
def move_goals_nb(k, c, observers, destinations, goals, window_blocks, gx, gy):
    """Per-window destinations of move c of observer k.

    Moves, in order: the A tracking moves of ``goals``, its C fixed points,
    stay, keep the current destination. (:func:`covers_nb` has the same rules
    written out, for speed.)

    Parameters
    ----------
    k, c : int
        Observer and move column, c in [0, A + C + 2).
    observers, destinations : ndarray of shape (N, 2), float64
        Observer positions and current destinations, field units.
    goals : Goals
        The anchors and fixed points.
    window_blocks : ndarray of shape (W,), int64
        The block each update window aims at.
    gx, gy : ndarray of shape (W,), float64
        Written: the move's destination in each window, field units.
    """
    n_windows = gx.shape[0]
    n_anchor = goals.first.shape[0]
    n_fixed = goals.cx.shape[0]
    m = goals.n_targets
    ax = goals.ax
    ay = goals.ay
    if c < n_anchor:
        a = goals.first[c]
        a2 = goals.second[c]
        for w in range(n_windows):
            i = window_blocks[w] * m
            if a2 < 0:
                gx[w] = ax[i + a]
                gy[w] = ay[i + a]
            else:
                gx[w] = 0.5 * (ax[i + a] + ax[i + a2])
                gy[w] = 0.5 * (ay[i + a] + ay[i + a2])
        return
    if c < n_anchor + n_fixed:
        x = goals.cx[c - n_anchor]
        y = goals.cy[c - n_anchor]
    elif c == n_anchor + n_fixed:
        x = observers[k, 0]
        y = observers[k, 1]
    else:
        x = destinations[k, 0]
        y = destinations[k, 1]
    for w in range(n_windows):
        gx[w] = x
        gy[w] = y


@jit
def covers_nb(observers, destinations, goals, params, pts, grid, sensor_range):
    """The considered moves, their cover lists in CSR form, and their bonus.

    Move ``k * width + c`` (``width = A + C + 2``: the anchors and fixed points
    of ``goals``, stay, keep) is observer k's move c, in the order of
    :func:`move_goals_nb`. Only the considered moves are listed, observer
    after observer, each observer's by column: the per-move arrays are indexed
    by that position i, so that nothing is O(N width). A move covers the
    points within SR of where the observer is at each block (``params.travel``: along its flight at
    ``params.speed``, window after window of ``params.period`` steps; else at
    its first destination from the start).

    Parameters
    ----------
    observers, destinations : ndarray of shape (N, 2), float64
        Observer positions and current destinations, field units.
    goals : Goals
        The anchors and fixed points.
    params : GreedyParams
        Its ``travel``, ``speed``, ``period``, ``steps``, ``window_blocks``,
        ``max_moves`` and ``commit`` are read.
    pts : Points
        The P points.
    grid : Grid
        The points bucketed by :func:`grid_nb`.
    sensor_range : float
        SR, field units.

    Returns
    -------
    mstart : ndarray of shape (n_considered + 1,), int64
        Offsets of each considered move's points in ``mpts``.
    mpts : ndarray, int64
        Indices of the points each move covers (each point at most once per move).
    bonus : ndarray of shape (n_considered,), int64
        The quantised ``params.commit`` for the moves whose first destination is
        within ``KEEP_RADIUS * SR`` of the observer's current destination (it
        keeps to its plan), else 0.
    ostart : ndarray of shape (N + 1,), int64
        Offsets of each observer's considered moves in ``considered``.
    considered : ndarray of shape (n_considered,), int64
        The considered moves ``k * width + c``, observer after observer, each
        observer's in column order: stay and keep always; tracking and
        fixed-point moves, if ``0 < params.max_moves < A + C``, only if their
        first destination is among the observer's ``max_moves`` nearest
        (:func:`nearest_goals_nb`), else all.
    """
    ax = goals.ax
    ay = goals.ay
    first = goals.first
    second = goals.second
    cx = goals.cx
    cy = goals.cy
    n_targets = goals.n_targets
    n_points = pts.px.shape[0]
    travel = params.travel
    speed = params.speed
    period = params.period
    window_blocks = params.window_blocks
    steps = params.steps
    max_moves = params.max_moves
    n_blocks = steps.shape[0]
    keep = KEEP_RADIUS * sensor_range
    keep2 = keep * keep
    commit = np.int64(math.floor(params.commit * QUANT * WEIGHT_QUANT + 0.5))
    n_anchor = first.shape[0]
    n_fixed = cx.shape[0]
    n_obs = observers.shape[0]
    width = n_anchor + n_fixed + 2
    n_windows = window_blocks.shape[0]
    n_goal = n_anchor + n_fixed
    # every goal's destination in the first window, by which the nearest are ranked (the
    # later windows' are worked out for the considered moves only: move_goals_nb)
    first_x = np.empty(n_goal)
    first_y = np.empty(n_goal)
    i0 = window_blocks[0] * n_targets
    for c in range(n_anchor):
        a = first[c]
        a2 = second[c]
        if a2 < 0:
            first_x[c] = ax[i0 + a]
            first_y[c] = ay[i0 + a]
        else:
            first_x[c] = 0.5 * (ax[i0 + a] + ax[i0 + a2])
            first_y[c] = 0.5 * (ay[i0 + a] + ay[i0 + a2])
    for c in range(n_fixed):
        first_x[n_anchor + c] = cx[c]
        first_y[n_anchor + c] = cy[c]
    # which moves are considered: the max_moves nearest goals (a stable ranking by the
    # squared distance of the first destination), stay, keep
    limited = 0 < max_moves < n_goal
    per_observer = (max_moves if limited else n_goal) + 2
    ostart = np.zeros(n_obs + 1, dtype=np.int64)
    considered = np.empty(n_obs * per_observer, dtype=np.int64)
    nearest = np.empty((0, 0), dtype=np.int64)
    if limited:
        nearest = nearest_goals_nb(first_x, first_y, observers, max_moves)
    n_considered = 0
    for k in range(n_obs):
        row = k * width
        if limited:
            for i in range(max_moves):
                considered[n_considered] = row + nearest[k, i]
                n_considered += 1
        else:
            for c in range(n_goal):
                considered[n_considered] = row + c
                n_considered += 1
        considered[n_considered] = row + n_goal
        considered[n_considered + 1] = row + n_goal + 1
        n_considered += 2
        ostart[k + 1] = n_considered
    mstart = np.zeros(n_considered + 1, dtype=np.int64)
    bonus = np.zeros(n_considered, dtype=np.int64)
    buf = np.empty(max(1024, 2 * n_points), dtype=np.int64)
    # each considered move's destination in every window (as move_goals_nb, written out:
    # calling it, even inlined into this loop, made the cover lists x1.5 slower, by the
    # reference counts on the goals record's arrays), its keep bonus, and where it flies from
    gx = np.empty((n_windows, n_considered))
    gy = np.empty((n_windows, n_considered))
    sx = np.empty(n_considered)
    sy = np.empty(n_considered)
    k = 0
    for i_move in range(n_considered):
        while i_move >= ostart[k + 1]:  # observer after observer (no division a move)
            k += 1
        c = considered[i_move] - k * width
        if c < n_anchor:
            a = first[c]
            a2 = second[c]
            for w in range(n_windows):
                i = window_blocks[w] * n_targets
                if a2 < 0:
                    gx[w, i_move] = ax[i + a]
                    gy[w, i_move] = ay[i + a]
                else:
                    gx[w, i_move] = 0.5 * (ax[i + a] + ax[i + a2])
                    gy[w, i_move] = 0.5 * (ay[i + a] + ay[i + a2])
        else:
            if c < n_goal:
                x = cx[c - n_anchor]
                y = cy[c - n_anchor]
            elif c == n_goal:
                x = observers[k, 0]
                y = observers[k, 1]
            else:
                x = destinations[k, 0]
                y = destinations[k, 1]
            for w in range(n_windows):
                gx[w, i_move] = x
                gy[w, i_move] = y
        dx = gx[0, i_move] - destinations[k, 0]
        dy = gy[0, i_move] - destinations[k, 1]
        if dx * dx + dy * dy <= keep2:
            bonus[i_move] = commit
        sx[i_move] = observers[k, 0]
        sy[i_move] = observers[k, 1]
    # where each move's observer is at each block: window w (steps w P + 1 .. (w + 1) P)
    # flies straight from where it began toward that window's destination. The windows and
    # blocks are the same for every move, so each leg is one loop over the moves, which
    # compiles to vector square roots and divisions (a move at a time, the legs' chain of
    # them was a fifth of the cover lists' time).
    qx = np.empty((n_blocks, n_considered))
    qy = np.empty((n_blocks, n_considered))
    if not travel:
        for b in range(n_blocks):
            qx[b] = gx[0]
            qy[b] = gy[0]
    else:
        w = 0
        for b in range(n_blocks):
            while steps[b] > (w + 1) * period:
                g = min(w, n_windows - 1)
                _legs_nb(sx, sy, gx[g], gy[g], speed * period, sx, sy)
                w += 1
            g = min(w, n_windows - 1)
            _legs_nb(sx, sy, gx[g], gy[g], speed * (steps[b] - w * period), qx[b], qy[b])
    # (each (move, block) is looked up anew: the points of a goal's own place, kept for the
    # observers that arrive there after the first, cost more to keep and copy than to find
    # again: cover lists x1.3 on the base world, x1.7 on N 100, M 1,000, V 5,000)
    n = 0
    i_move = 0
    while True:
        # (the lookups are a function of their own, called again after each growth: with
        # ``buf`` reassigned inside their loop, numba counted a reference to it at every move)
        i_move, n = _cover_lists_nb(qx, qy, grid, sensor_range, n_points, mstart, buf, n, i_move)
        if i_move == n_considered:
            break
        # room for every point: no check in the lookups. Grown to what the moves so far
        # project for all of them, so that a large world copies its lists about once
        # (capped by every move covering every point)
        projected = min((n // (i_move + 1) + 1) * n_considered * 9 // 8,
                        n_considered * n_points)  # fmt: skip
        buf = grown_nb(buf, n, max(2 * buf.shape[0], n + n_points, projected))
    return mstart, buf[:n], bonus, ostart, considered[:n_considered]


@jit
def _cover_lists_nb(qx, qy, grid, sensor_range, n_points, mstart, buf, n, first_move):
    """The lookups of :func:`covers_nb`: from move ``first_move`` on, while ``buf`` has room
    for every point after ``n``, each move's cover list into ``buf`` and its end into
    ``mstart``; returns the next move and n. ``qx``, ``qy``: (n_blocks, n_considered),
    where each move's observer is at each block."""
    n_blocks = qx.shape[0]
    n_considered = qx.shape[1]
    cell = grid.cell
    ny = grid.ny
    start = grid.start
    order = grid.order
    sorted_x = grid.x
    sorted_y = grid.y
    r2 = sensor_range * sensor_range
    span = math.sqrt(r2) * (1.0 + SPAN_MARGIN) + SPAN_MARGIN
    inv_cell = 1.0 / cell  # as grid_nb's
    inv_column = STRIP_COLUMNS / cell
    n_columns = grid.nx * STRIP_COLUMNS
    for i_move in range(first_move, n_considered):
        if n + n_points > buf.shape[0]:
            return i_move, n
        for b in range(n_blocks):
            x = qx[b, i_move]
            y = qy[b, i_move]
            x0, x1 = _span_scaled_nb(x, span, inv_column, n_columns)
            y0, y1 = _span_scaled_nb(y, span, inv_cell, ny)
            # the cells x0 .. x1 of up to three rows are one range of the middle row's strip;
            # each entry is written always and kept if within SR: no branch to mispredict
            # (``buf`` has room for every point after n). The indices are made unsigned
            # (they are >= 0), so that numba emits no wraparound of negative ones.
            if y1 - y0 <= 2:
                # (nearly every lookup with cells of SR; at the field's border the strip
                # holds the rows there are)
                row = (b * ny + min(y0 + 1, ny - 1)) * n_columns
                for i in range(start[row + x0], start[row + x1 + 1]):
                    u = np.uint64(i)
                    dx = sorted_x[u] - x
                    dy = sorted_y[u] - y
                    buf[np.uint64(n)] = order[u]
                    n += np.int64(dx * dx + dy * dy <= r2)
            else:
                # more rows (a place on a cell boundary): each row's own points, from its
                # strip (the row of each entry as grid_nb places it)
                for yy in range(y0, y1 + 1):
                    row = (b * ny + yy) * n_columns
                    for i in range(start[row + x0], start[row + x1 + 1]):
                        own_row = min(max(np.int64(math.floor(sorted_y[i] * inv_cell)), 0), ny - 1)
                        if own_row == yy:
                            dx = sorted_x[i] - x
                            dy = sorted_y[i] - y
                            buf[n] = order[i]
                            n += np.int64(dx * dx + dy * dy <= r2)
        mstart[i_move + 1] = n
    return n_considered, n


@inline
def _cover_point(mpts, i):
    """Entry i of the cover lists, as an unsigned index (both are >= 0).

    Numba wraps a negative signed index around unless it can prove it is not one, a
    comparison and a select at every access; with unsigned ones the local search is
    x1.35 faster on the base world and the greedy pass x1.1 (N 100, M 1,000, V 5,000:
    x1.3 and x1.2). The cover lists' lookups do the same.
    """
    return np.uint64(mpts[np.uint64(i)])


#: :func:`greedy_nb` goes lazy from this many points per observer. Profiled
#: (``profile_greedy.py --set``), the greedy pass lazy / eager: N 12-100, M 24 (about 30
#: points an observer) 74 / 25 us to 1.07 / 0.20 ms; N 100, M 300 (54) 3.3 / 2.6 ms;
#: N 12, M 300 (450) 0.14 / 0.23 ms; N 100, M 1,000, V 5,000 (960) 36 / 88 ms; N 20 there
#: (4,800) 3.4 / 18 ms. Both choose the same moves: only the time depends on it.
LAZY_POINTS_PER_OBSERVER = 256


@jit
def greedy_nb(mstart, mpts, bonus, pw, width, ostart, considered, chosen):
    """Greedy assignment of moves to observers on the expected coverage.

    A move's value is its marginal gain, plus its ``bonus`` if that gain is
    positive. Observer k's moves are ``considered[ostart[k]:ostart[k + 1]]``
    (``k * width + c``, c ascending), move i's points ``mpts[mstart[i]:mstart[i
    + 1]]`` (:func:`covers_nb`); ``chosen[k]`` receives its move column c (or
    -1: no move gains). Each round takes the best move of a not yet served
    observer, first in (observer, move) order among equals.

    :func:`greedy_eager_nb` and :func:`greedy_lazy_nb` make the same choice;
    the lazy one is used from ``LAZY_POINTS_PER_OBSERVER`` points per observer,
    where each choice changes the gains of few moves. Both return each move's
    total weight (the sum over its points, its gain before any choice), an upper
    bound of its gain for :func:`local_search_nb`.
    """
    n_obs = ostart.shape[0] - 1
    if pw.shape[0] >= LAZY_POINTS_PER_OBSERVER * n_obs:
        return greedy_lazy_nb(mstart, mpts, bonus, pw, width, considered, chosen)
    return greedy_eager_nb(mstart, mpts, bonus, pw, width, ostart, considered, chosen)


@jit
def greedy_eager_nb(mstart, mpts, bonus, pw, width, ostart, considered, chosen):
    """:func:`greedy_nb` (same arguments) keeping every move's gain up to date: each
    covered point lowers the gain of every move that covers it (an index from points to
    moves), so the work is O(cover list entries), and a round compares all moves left."""
    n_obs = ostart.shape[0] - 1
    n_points = pw.shape[0]
    n_considered = considered.shape[0]
    gain = np.zeros(n_considered, dtype=np.int64)
    # inverse index: point -> moves covering it
    istart = np.zeros(n_points + 1, dtype=np.int64)
    for i in range(mpts.shape[0]):
        istart[mpts[i] + 1] += 1
    for p in range(n_points):
        istart[p + 1] += istart[p]
    fill = istart[:-1].copy()
    imoves = np.empty(mpts.shape[0], dtype=np.int64)
    for i_move in range(n_considered):
        g = 0
        for i in range(mstart[i_move], mstart[i_move + 1]):
            p = _cover_point(mpts, i)
            g += pw[p]
            imoves[fill[p]] = i_move
            fill[p] += 1
        gain[i_move] = g
    total = gain.copy()
    covered = np.zeros(n_points, dtype=np.bool_)
    chosen[:] = -1
    for _ in range(n_obs):
        best = -1
        best_gain = 0
        for k in range(n_obs):
            if chosen[k] >= 0:
                continue
            for i_move in range(ostart[k], ostart[k + 1]):
                if gain[i_move] <= 0:
                    continue
                value = gain[i_move] + bonus[i_move]
                if value > best_gain:
                    best_gain = value
                    best = i_move
        if best < 0:
            break
        mv = considered[best]
        chosen[mv // width] = mv % width
        for i in range(mstart[best], mstart[best + 1]):
            p = _cover_point(mpts, i)
            if covered[p]:
                continue
            covered[p] = True
            for q in range(istart[p], istart[p + 1]):
                gain[imoves[q]] -= pw[p]
    return total


@jit
def greedy_lazy_nb(mstart, mpts, bonus, pw, width, considered, chosen):
    """:func:`greedy_nb` by lazy evaluation of the moves' values.

    A move's value only falls as points get covered (a positive gain shrinks,
    and the bonus goes when the gain reaches 0), so a value worked out in an
    earlier round bounds the present one. The moves wait in a heap by that
    bound, then by position in ``considered`` ((observer, move) order). The
    top is worked out again unless its value is of this round; if it is, no
    other move's bound, and so no other move's value, ranks above it, which
    makes it the round's move. Moves of served observers and moves without
    gain leave the heap as they reach the top.
    """
    n_points = pw.shape[0]
    n_considered = considered.shape[0]
    value = np.empty(n_considered, dtype=np.int64)
    stamp = np.zeros(n_considered, dtype=np.int64)  # moves chosen when its value was worked out
    heap = np.empty(n_considered, dtype=np.int64)
    total = np.empty(n_considered, dtype=np.int64)
    size = 0
    for i_move in range(n_considered):
        g = 0
        for i in range(mstart[i_move], mstart[i_move + 1]):
            g += pw[_cover_point(mpts, i)]
        total[i_move] = g
        if g > 0:
            value[i_move] = g + bonus[i_move]
            heap[size] = i_move
            size += 1
    for i in range(size // 2 - 1, -1, -1):
        _sift_down_nb(heap, size, i, value)
    covered = np.zeros(n_points, dtype=np.bool_)
    chosen[:] = -1
    n_chosen = 0
    while size > 0:
        top = heap[0]
        k = considered[top] // width
        if chosen[k] < 0 and stamp[top] != n_chosen:  # a bound: work the value out again
            g = 0
            for i in range(mstart[top], mstart[top + 1]):
                p = _cover_point(mpts, i)
                g += pw[p] * np.int64(not covered[p])  # branch-free: unpredictable
            stamp[top] = n_chosen
            if g > 0:
                value[top] = g + bonus[top]
                _sift_down_nb(heap, size, 0, value)
                continue
        elif chosen[k] < 0:  # its value of this round, above every other bound
            chosen[k] = considered[top] - k * width
            n_chosen += 1
            for i in range(mstart[top], mstart[top + 1]):
                covered[_cover_point(mpts, i)] = True
        size -= 1  # chosen, of a served observer, or without gain: out of the heap
        heap[0] = heap[size]
        _sift_down_nb(heap, size, 0, value)
    return total


@leaf
def move_index_nb(ostart, considered, width, k, c):
    """Position of observer k's move column c in ``considered`` (-1: not considered)."""
    if c < 0:
        return -1
    hi = ostart[k + 1]
    mv = k * width + c
    # the first position not below mv, as np.searchsorted(considered[lo:hi], mv) finds it
    # (a slice is a new view, whose reference count costs more than the search)
    lo = ostart[k]
    top = hi
    while lo < top:
        mid = (lo + top) >> 1
        if considered[mid] < mv:
            lo = mid + 1
        else:
            top = mid
    if lo < hi and considered[lo] == mv:
        return lo
    return -1


@jit
def add_nb(mstart, mpts, pw, count, mv, step):
    """Add ``step`` (+1 or -1) to the cover count of move mv's points (mv a position in the
    lists of :func:`covers_nb`); returns the weight of the points whose count went from 0
    to 1 (adding) or from 1 to 0 (removing)."""
    g = 0
    for i in range(mstart[mv], mstart[mv + 1]):
        p = _cover_point(mpts, i)
        if step > 0:
            if count[p] == 0:
                g += pw[p]
            count[p] += 1
        else:
            count[p] -= 1
            if count[p] == 0:
                g += pw[p]
    return g


@jit
def local_search_nb(
    mstart, mpts, bonus, pw, width, n_goal, ostart, considered, sweeps, swaps, chosen, total,
):  # fmt: skip
    """Improve ``chosen`` in place; returns the (n_points,) int64 count of chosen moves per point.

    Values as in :func:`greedy_nb`: what a move adds, plus its bonus if that is
    positive. Up to ``sweeps`` sweeps of: each observer in turn takes the move
    that adds most (first among equals) if strictly more than its own move
    adds. Then up to ``swaps`` sweeps of: for each two observers k1 < k2 whose
    moves both go to shared goals (columns below ``n_goal``), exchange them
    if both exchanged moves are considered and the two add strictly more so
    (each valued as added after the other observers, k1's first). Observer
    k's considered moves are ``considered[ostart[k]:ostart[k + 1]]``, as
    returned by :func:`covers_nb`, which the per-move arrays follow; ``total`` is
    each move's total weight (from :func:`greedy_nb`): a move whose total and bonus
    do not exceed the best value so far cannot add more, and is not counted
    (local search x1.2 on the base world).
    """
    n_obs = ostart.shape[0] - 1
    count = np.zeros(pw.shape[0], dtype=np.int64)
    at = np.empty(n_obs, dtype=np.int64)  # position of each observer's chosen move, or -1
    for k in range(n_obs):
        at[k] = move_index_nb(ostart, considered, width, k, chosen[k])
        if at[k] >= 0:
            add_nb(mstart, mpts, pw, count, at[k], 1)
    for _ in range(sweeps):
        changed = False
        for k in range(n_obs):
            current = 0
            if at[k] >= 0:
                current = add_nb(mstart, mpts, pw, count, at[k], -1)
                if current > 0:
                    current += bonus[at[k]]
            best = at[k]
            best_gain = current
            for i_move in range(ostart[k], ostart[k + 1]):
                if total[i_move] + bonus[i_move] <= best_gain:
                    continue
                g = 0
                for i in range(mstart[i_move], mstart[i_move + 1]):
                    p = _cover_point(mpts, i)
                    g += pw[p] * np.int64(count[p] == 0)  # branch-free: unpredictable
                if g > 0:
                    g += bonus[i_move]
                if g > best_gain:
                    best_gain = g
                    best = i_move
            if best != at[k]:
                changed = True
                at[k] = best
                chosen[k] = considered[best] - k * width
            if at[k] >= 0:
                add_nb(mstart, mpts, pw, count, at[k], 1)
        if not changed:
            break
    for _ in range(swaps):
        changed = False
        for k1 in range(n_obs):
            for k2 in range(k1 + 1, n_obs):
                c1 = chosen[k1]
                c2 = chosen[k2]
                if c1 < 0 or c2 < 0 or c1 >= n_goal or c2 >= n_goal or c1 == c2:
                    continue
                a = at[k1]
                b = at[k2]
                a2 = move_index_nb(ostart, considered, width, k1, c2)
                b2 = move_index_nb(ostart, considered, width, k2, c1)
                if a2 < 0 or b2 < 0:
                    continue
                add_nb(mstart, mpts, pw, count, a, -1)
                add_nb(mstart, mpts, pw, count, b, -1)
                now = _with_bonus(add_nb(mstart, mpts, pw, count, a, 1), bonus[a])
                now += _with_bonus(add_nb(mstart, mpts, pw, count, b, 1), bonus[b])
                add_nb(mstart, mpts, pw, count, a, -1)
                add_nb(mstart, mpts, pw, count, b, -1)
                new = _with_bonus(add_nb(mstart, mpts, pw, count, a2, 1), bonus[a2])
                new += _with_bonus(add_nb(mstart, mpts, pw, count, b2, 1), bonus[b2])
                if new > now:
                    chosen[k1] = c2
                    chosen[k2] = c1
                    at[k1] = a2
                    at[k2] = b2
                    changed = True
                else:
                    add_nb(mstart, mpts, pw, count, a2, -1)
                    add_nb(mstart, mpts, pw, count, b2, -1)
                    add_nb(mstart, mpts, pw, count, a, 1)
                    add_nb(mstart, mpts, pw, count, b, 1)
        if not changed:
            break
    return count


@inline
def _with_bonus(gain, bonus):
    return gain + bonus if gain > 0 else gain


@inline
def contributes_nb(mstart, mpts, pw, count, mv):
    """Whether move mv (a position in the lists of :func:`covers_nb`) covers a point of
    positive weight that no other chosen move covers."""
    for i in range(mstart[mv], mstart[mv + 1]):
        p = _cover_point(mpts, i)
        if count[p] == 1 and pw[p] > 0:
            return True
    return False


@inline
def _ranks_before(score, a, b):
    """Whether item a comes before b in a heap by ``score``: higher score, then lower index
    (the seek's candidates, the lazy greedy's moves)."""
    return score[a] > score[b] or (score[a] == score[b] and a < b)


@jit
def _sift_down_nb(heap, size, i, score):
    while True:
        top = i
        left = 2 * i + 1
        right = left + 1
        if left < size and _ranks_before(score, heap[left], heap[top]):
            top = left
        if right < size and _ranks_before(score, heap[right], heap[top]):
            top = right
        if top == i:
            return
        heap[i], heap[top] = heap[top], heap[i]
        i = top


class Uncovered(NamedTuple):
    """The points not yet covered, every block together, bucketed by the cells of a grid
    ``SEEK_SUBCELLS`` times finer than the cover lists' (:func:`uncovered_nb`)."""

    cell: float  #: cell side, field units
    nx: int  #: cells along x
    ny: int  #: cells along y
    start: np.ndarray  #: (nx * ny + 1,) int64, bucket offsets
    point: np.ndarray  #: (U,) int64, point indices, bucket after bucket
    x: np.ndarray  #: (U,) float64, their x, field units
    y: np.ndarray  #: (U,) float64, their y, field units
    w: np.ndarray  #: (U,) int64, their weights (0 once a seeker covers them: cover_near_nb)


@jit
def uncovered_nb(grid, pts, count):
    """The points with ``count == 0`` and positive weight (blocks merged: a seeker's value
    counts a point at any block), on cells ``SEEK_SUBCELLS`` times finer than ``grid``'s."""
    cell = grid.cell / SEEK_SUBCELLS
    nx = grid.nx * SEEK_SUBCELLS
    ny = grid.ny * SEEK_SUBCELLS
    n_points = pts.px.shape[0]
    keys = np.full(n_points, -1, dtype=np.int64)
    for p in range(n_points):
        if count[p] == 0 and pts.pw[p] > 0:
            cx = min(max(np.int64(math.floor(pts.px[p] / cell)), 0), nx - 1)
            cy = min(max(np.int64(math.floor(pts.py[p] / cell)), 0), ny - 1)
            keys[p] = cy * nx + cx
    point_start, point = bucket_nb(keys, nx * ny)  # each cell's points in point order
    n = point.shape[0]
    x = np.empty(n)
    y = np.empty(n)
    w = np.empty(n, dtype=np.int64)
    for j in range(n):
        x[j] = pts.px[point[j]]
        y[j] = pts.py[point[j]]
        w[j] = pts.pw[point[j]]
    return Uncovered(cell, nx, ny, point_start, point, x, y, w)


@inline
def _row_cells(x, y, row, span, cell, nx, n_rows):
    """The cells ``x0 .. x1`` of cell row ``row`` that a disk of radius ``span`` at (x, y)
    meets (the border rows and columns reach out of the field, as their points are
    clipped into them), and whether it meets the row at all. The seek's bounds and its
    lookups take the same cells, so that a bound covers its lookup."""
    dy = 0.0
    if row > 0 and y < row * cell:
        dy = row * cell - y
    elif row < n_rows - 1 and y > (row + 1) * cell:
        dy = y - (row + 1) * cell
    half = span * span - dy * dy
    if half < 0.0:
        return 0, -1, False
    x0, x1 = span_nb(x, math.sqrt(half), cell, nx)
    return x0, x1, True


@jit
def uncovered_near_nb(x, y, free, r2):
    """Weight of the points of ``free`` within SR of (x, y); the points a seeker has covered
    weigh 0 there (:func:`cover_near_nb`). Each row of cells is scanned only where the disk
    meets it, branch-free (whether a point is within SR is unpredictable)."""
    span = math.sqrt(r2) * (1.0 + SPAN_MARGIN) + SPAN_MARGIN
    nx = free.nx
    y0, y1 = span_nb(y, span, free.cell, free.ny)
    v = 0
    for yy in range(y0, y1 + 1):
        x0, x1, meets = _row_cells(x, y, yy, span, free.cell, nx, free.ny)
        if not meets:
            continue
        for i in range(free.start[yy * nx + x0], free.start[yy * nx + x1 + 1]):
            dx = free.x[i] - x
            dy = free.y[i] - y
            v += free.w[i] * np.int64(dx * dx + dy * dy <= r2)
    return v


@jit
def cover_near_nb(x, y, free, count, r2, cell_weight):
    """Cover the points of ``free`` within SR of (x, y) that weigh anything there (those
    :func:`uncovered_near_nb` counts): ``count = 1``, weight 0 in ``free`` and taken off
    ``cell_weight`` (the uncovered weight of each cell). Returns the rows ``row_lo ..
    row_hi`` and columns ``col_lo .. col_hi`` of the cells that changed (``row_hi`` = -1:
    none)."""
    span = math.sqrt(r2) * (1.0 + SPAN_MARGIN) + SPAN_MARGIN
    nx = free.nx
    y0, y1 = span_nb(y, span, free.cell, free.ny)
    row_lo, row_hi, col_lo, col_hi = free.ny, -1, nx, -1
    for yy in range(y0, y1 + 1):
        x0, x1, meets = _row_cells(x, y, yy, span, free.cell, nx, free.ny)
        if not meets:
            continue
        for xx in range(x0, x1 + 1):
            q = yy * nx + xx
            for i in range(free.start[q], free.start[q + 1]):
                if free.w[i] == 0:
                    continue
                dx = free.x[i] - x
                dy = free.y[i] - y
                if dx * dx + dy * dy <= r2:
                    count[free.point[i]] = 1
                    cell_weight[q] -= free.w[i]
                    free.w[i] = 0
                    row_lo = min(row_lo, yy)
                    row_hi = max(row_hi, yy)
                    col_lo = min(col_lo, xx)
                    col_hi = max(col_hi, xx)
    return row_lo, row_hi, col_lo, col_hi


@inline
def _cells_bound(x, y, span, free, row_sum):
    """The uncovered weight of the cells a lookup at (x, y) scans (the rows and ranges of
    :func:`uncovered_near_nb`), by ``row_sum``: the sums along each row of cells."""
    nx = free.nx
    y0, y1 = span_nb(y, span, free.cell, free.ny)
    v = 0
    for yy in range(y0, y1 + 1):
        x0, x1, meets = _row_cells(x, y, yy, span, free.cell, nx, free.ny)
        if meets:
            v += row_sum[yy * (nx + 1) + x1 + 1] - row_sum[yy * (nx + 1) + x0]
    return v


@inline
def _row_sums(cell_weight, nx, row_lo, row_hi, row_sum):
    """``row_sum[y * (nx + 1) + x]``: the weight of cells 0 .. x - 1 of row y, for rows
    ``row_lo .. row_hi``."""
    for yy in range(row_lo, row_hi + 1):
        at = yy * (nx + 1)
        for xx in range(nx):
            row_sum[at + xx + 1] = row_sum[at + xx] + cell_weight[yy * nx + xx]


@jit
def seek_nb(observers, idle, goals, n_blocks, horizon, pts, count, r2, grid, dest):
    """Send idle observers, one after another, toward the most uncovered predicted mass.

    For each idle observer in index order: the fixed point c of ``goals``
    maximising ``uncovered(c) * H / (H + |c - o_k|)`` (first among equals),
    uncovered(c) being the weight of the points with ``count == 0`` within SR
    of c at any block. Its points then count as covered. An observer with no
    point of positive value keeps ``dest[k]``.

    uncovered(c) only falls as seekers cover points, so the search is lazy and
    still exact: each candidate holds an upper bound of it, the uncovered weight
    of the grid cells its lookup scans or its value when last computed, whichever
    is lower; candidates are taken out of a heap by bound score, highest
    first (lower index among equals), and computed exactly, on the uncovered
    points only (:func:`uncovered_near_nb`), until no bound left reaches the best
    score found. When a seeker covers points, the candidates whose cells lost
    weight take the cells' new weight as bound: without it, every candidate near
    the seeker's goal kept a bound of the points just covered and was computed
    again by the next seeker (about 900 lookups a seeker on N 100, M 1,000,
    V 5,000, where seek took 38 of a plan's 186 ms). The work is that of the
    candidates whose bound could win, not of every candidate for every seeker.

    Parameters
    ----------
    observers : ndarray of shape (N, 2), float64
        Observer positions o_k, field units.
    idle : ndarray of shape (N,), bool
        Which observers seek.
    goals : Goals
        Its fixed points are the candidates.
    n_blocks : int
        Number of sample blocks.
    horizon : float
        H, steps (the distance scale, field units at speed 1).
    pts : Points
        The P points.
    count : ndarray of shape (P,), int64
        Chosen moves covering each point; updated (set to 1 where a seeker covers a point
        of positive weight).
    r2 : float
        SR squared, field units squared.
    grid : Grid
        The points bucketed by :func:`grid_nb` (``n_blocks`` blocks).
    dest : ndarray of shape (N, 2), float64
        The plan; the seekers' rows are updated.
    """
    cx = goals.cx
    cy = goals.cy
    n_cand = cx.shape[0]
    if n_cand == 0 or not idle.any():
        return
    free = uncovered_nb(grid, pts, count)
    nx = free.nx
    ny = free.ny
    span = math.sqrt(r2) * (1.0 + SPAN_MARGIN) + SPAN_MARGIN
    cell_weight = np.zeros(nx * ny, dtype=np.int64)
    for q in range(nx * ny):
        for i in range(free.start[q], free.start[q + 1]):
            cell_weight[q] += free.w[i]
    row_sum = np.zeros(ny * (nx + 1), dtype=np.int64)
    _row_sums(cell_weight, nx, 0, ny - 1, row_sum)
    bound = np.zeros(n_cand, dtype=np.int64)
    for c in range(n_cand):
        bound[c] = _cells_bound(cx[c], cy[c], span, free, row_sum)
    live = np.empty(n_cand, dtype=np.int64)  # the candidates with a positive bound
    n_live = 0
    for c in range(n_cand):
        if bound[c] > 0:
            live[n_live] = c
            n_live += 1
    distance = np.empty(n_cand)
    bound_score = np.empty(n_cand)
    heap = np.empty(n_cand, dtype=np.int64)
    row_lo, row_hi, col_lo, col_hi = 0, -1, 0, -1  # the cells the last seeker changed
    for k in range(observers.shape[0]):
        if not idle[k]:
            continue
        kept = 0
        top = -1  # the best bound score, first among equals
        for j in range(n_live):
            c = live[j]
            if bound[c] <= 0:
                continue
            if row_hi >= 0:
                # its lookup's rows and columns lie within these spans
                y0, y1 = span_nb(cy[c], span, free.cell, ny)
                x0, x1 = span_nb(cx[c], span, free.cell, nx)
                if y0 <= row_hi and y1 >= row_lo and x0 <= col_hi and x1 >= col_lo:
                    bound[c] = min(bound[c], _cells_bound(cx[c], cy[c], span, free, row_sum))
                    if bound[c] <= 0:
                        continue
            dx = cx[c] - observers[k, 0]
            dy = cy[c] - observers[k, 1]
            d = math.sqrt(dx * dx + dy * dy)
            distance[c] = d
            bound_score[c] = bound[c] * horizon / (horizon + d)
            live[kept] = c
            kept += 1
            if top < 0 or bound_score[c] > bound_score[top]:
                top = c
        n_live = kept
        row_hi = -1
        if top < 0:
            continue
        # the best bound's exact score is a floor of the best: only the candidates whose
        # bound could beat it go into the heap (a heap of every candidate for every seeker
        # was most of the seek's time on N 100, M 1,000, V 5,000)
        best = -1
        best_score = 0.0
        v = uncovered_near_nb(cx[top], cy[top], free, r2)
        bound[top] = v
        if v > 0:
            best = top
            best_score = v * horizon / (horizon + distance[top])
        size = 0
        for j in range(n_live):
            c = live[j]
            if c != top and (
                bound_score[c] > best_score or (bound_score[c] == best_score and c < best)
            ):
                heap[size] = c
                size += 1
        for i in range(size // 2 - 1, -1, -1):
            _sift_down_nb(heap, size, i, bound_score)
        while size > 0:
            c = heap[0]
            # a bound below the best score cannot win; one equal to it can only with a
            # lower index (the heap gives equal bounds in index order)
            if bound_score[c] < best_score or (bound_score[c] == best_score and c > best):
                break
            size -= 1
            heap[0] = heap[size]
            _sift_down_nb(heap, size, 0, bound_score)
            v = uncovered_near_nb(cx[c], cy[c], free, r2)
            bound[c] = v
            if v <= 0:
                continue
            score = v * horizon / (horizon + distance[c])  # the bound's expression, exact value
            if score > best_score or (score == best_score and c < best):
                best_score = score
                best = c
        if best < 0:
            continue
        dest[k, 0] = cx[best]
        dest[k, 1] = cy[best]
        row_lo, row_hi, col_lo, col_hi = cover_near_nb(
            cx[best], cy[best], free, count, r2, cell_weight
        )
        _row_sums(cell_weight, nx, row_lo, row_hi, row_sum)
        bound[best] = 0  # its points are covered now


@jit
def plan_points_nb(params, observers, destinations, pts, ax, ay, n_targets, rules, out):
    """Plan on given weighted target points; writes the (N, 2) destinations into ``out``.

    The second half of :func:`plan_greedy_nb`, which gets the points from the
    graph prediction; any other source of points (the true future, to measure
    what perfect foresight would give) can be planned on in the same way.

    Parameters
    ----------
    params : GreedyParams
    observers, destinations : ndarray of shape (N, 2), float64
        Observer positions and current destinations, field units.
    pts : Points
        The points, sorted by (block, target, rank), blocks those of
        ``params.steps``.
    ax, ay : ndarray of shape (n_blocks * M,), float64
        Anchor position of target j at block b, at index ``b * M + j``, field units.
    n_targets : int
        M.
    rules : Rules
        Its ``width``, ``height`` and ``sensor_range`` are read.
    out : ndarray of shape (N, 2), float64
        Written.
    """
    pairs = params.pairs
    idle_rule = params.idle
    window_blocks = params.window_blocks
    n_blocks = params.steps.shape[0]
    n_windows = window_blocks.shape[0]
    sensor_range = rules.sensor_range
    n_obs = observers.shape[0]
    pw = pts.pw
    m = n_targets
    r2 = sensor_range * sensor_range

    grid = grid_nb(pts, n_blocks, rules.width, rules.height, sensor_range)
    cx, cy = fixed_points_nb(pts, n_blocks, m, pairs, r2)
    n_fixed = cx.shape[0]
    first = np.empty(0, dtype=np.int64)
    second = np.empty(0, dtype=np.int64)
    if params.track:
        first, second = anchors_nb(ax, ay, m, window_blocks[0], pairs, r2)
    n_anchor = first.shape[0]
    goals = Goals(ax, ay, m, first, second, cx, cy)

    mstart, mpts, bonus, ostart, considered = covers_nb(
        observers, destinations, goals, params, pts, grid, sensor_range
    )
    width_moves = n_anchor + n_fixed + 2
    chosen = np.empty(n_obs, dtype=np.int64)
    total = greedy_nb(mstart, mpts, bonus, pw, width_moves, ostart, considered, chosen)
    count = local_search_nb(
        mstart, mpts, bonus, pw, width_moves, n_anchor + n_fixed, ostart, considered,
        params.local_sweeps, params.swap_sweeps, chosen, total,
    )  # fmt: skip

    idle = np.zeros(n_obs, dtype=np.bool_)
    gx = np.empty(n_windows)
    gy = np.empty(n_windows)
    for k in range(n_obs):
        c = chosen[k]
        at = move_index_nb(ostart, considered, width_moves, k, c)
        if c < 0 or not contributes_nb(mstart, mpts, pw, count, at):
            idle[k] = True
            if c >= 0:  # it adds nothing: release its points
                add_nb(mstart, mpts, pw, count, at, -1)
            src = observers if idle_rule == STAY else destinations
            out[k, 0] = src[k, 0]
            out[k, 1] = src[k, 1]
        else:
            move_goals_nb(k, c, observers, destinations, goals, window_blocks, gx, gy)
            out[k, 0] = gx[0]
            out[k, 1] = gy[0]
    if idle_rule == SEEK:
        seek_nb(observers, idle, goals, n_blocks, params.horizon, pts, count, r2, grid, out)


@inline
def plan_greedy_nb(params, work, call, key, state, graph, rules, out):
    """One planning call of ``greedy-predictive``; writes the (N, 2) destinations into ``out``.

    Arguments as every planner's (``_kernels.planner``); ``params`` a
    :class:`GreedyParams`. Scratch is allocated per call (``work`` is unused).
    """
    n_blocks = params.steps.shape[0]
    tg = state.targets
    m = tg.prev.shape[0]
    cap = n_blocks * m * params.max_paths
    pts = Points(
        np.empty(cap),
        np.empty(cap),
        np.empty(cap, dtype=np.int64),
        np.empty(cap, dtype=np.int64),
        np.empty(cap, dtype=np.int64),
        np.empty(cap, dtype=np.int64),
    )
    ax = np.empty(n_blocks * m)
    ay = np.empty(n_blocks * m)
    n = collect_points_nb(params, tg, graph, rules, pts, ax, ay, state.traffic)
    plan_points_nb(
        params, state.observers, state.destinations, head_nb(pts, n), ax, ay, m, rules, out
    )
