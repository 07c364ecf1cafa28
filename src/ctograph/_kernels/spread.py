"""The spread tie-break of ``hch``/``hchp`` (docs/model.md §6.6): exact, mostly O(N) a candidate.

The spread of a configuration is the sum of its N(N-1)/2 pairwise distances,
summed in a fixed order (:func:`spread_nb`). A candidate that ties with the
base is adopted when its spread is strictly larger than the best so far, so
every comparison is between two such fixed-order float64 sums, and a result
may hinge on the last bit of one. Computing each sum costs O(N^2); this module
decides most comparisons without it, and every one exactly:

1. **O(N) bounds.** Every candidate C is a small move of the base B,
   ``c_k = b_k + D_k``. The distance is convex, so to first order
   ``spread(C) >= spread(B) + sum_k g_k . D_k`` with
   ``g_k = sum_{l != k} (b_k - b_l) / |b_k - b_l|``, and the excess is at most
   ``|D_kl|^2 / (2 (d_kl - |D_kl|))`` for a pair (k, l) with
   ``D_kl = D_k - D_l`` shorter than its distance ``d_kl`` in B, else at most
   ``2 |D_kl|``. With the reaches ``rho_k >= |D_k|`` of every candidate
   known, these pair bounds fold into per-observer coefficients
   (:func:`tie_setup_nb`, O(N^2) once per call), so a candidate's interval
   costs O(N). When a single observer k moved (``perturb = "single"``), the
   spread is ``spread(B) - sum_l d(b_k, b_l) + sum_l d(c_k, b_l)`` exactly, up
   to rounding, also O(N).
2. **Fast O(N^2) bounds.** The same sum in float32, in an order the
   compiler vectorises (:func:`spread_f32_nb`), with a bound on its error
   (:func:`fast_bounds_nb`, about ``4 N 2^-24`` of the spread): about a
   third of the cost of the fixed order.
3. **Float64 bounds.** The float64 sum in any order
   (:func:`spread_any_order_nb`), within the rounding bound of any order of
   summation (about ``16 n 2^-53``): about half the cost of the fixed order.
4. **Exact.** :func:`spread_nb`, the fixed order.

When each level is used (speed only, never the result):

- below :data:`DIRECT` observers every tie takes level 4 at once, cheaper
  there than the bookkeeping that would avoid it;
- the set-up of level 1 is made at a call's third tie (the first
  :data:`SETUP_AFTER` go to level 2), and only where the bounds can decide:
  one observer moving at a time, or moves small against the mean distance
  (:data:`SPARSE`). Where observers are dense (many within a move of each
  other) the second-order remainder is wider than the differences between
  candidates, so there every tie takes level 2: still O(C N^2), at about a
  third of the cost.

Each interval is widened by a bound on float64 rounding (a multiple
:data:`SAFETY` of the textbook bound ``gamma_n = n u``, ``u = 2^-53``, on the
sum of n non-negative terms, plus the rounding of the estimates themselves),
so it holds the fixed-order sum for certain. A comparison is decided when the
two intervals do not overlap; otherwise the wider of the two is refined one
level, until it is decided (at the latest when both are exact). The best so
far is refined only when a comparison needs it, so a candidate that becomes the
best and is then beaten is never summed at all.

So the chosen candidate is the one :func:`ctograph._kernels.score.select_np`
chooses, bit for bit, whatever the estimates; they only decide how often the
exact sum is needed. ``tests/test_spread.py`` checks both.
"""

import math

import numpy as np
from numba import njit

from ctograph._kernels import JIT_OPTIONS, jit

#: Unit roundoff of float64.
UNIT_ROUNDOFF = 2.0**-53
#: Unit roundoff of float32 (the fast sums).
UNIT_ROUNDOFF_F32 = 2.0**-24
#: Multiple of the float32 sum's error bound kept as margin (its constants are rounded up
#: already; the measured error stays below 1/1000 of the margin).
SAFETY_F32 = 4.0
#: Absolute margin per distance of the float32 sums: a square that underflows (|dx| < 1e-19).
TINY_F32 = 1e-18
#: Multiple of the rounding bounds kept as margin (they are first-order bounds; this
#: covers their second-order terms and the constants of each operation many times over).
SAFETY = 16.0
#: Relative inflation of the reaches and remainder bounds (far above their rounding).
INFLATE = 1e-9
#: Absolute margin per distance: covers a squared difference that underflows (|dx| < 1e-154).
TINY = 1e-150

#: Floats of scratch per observer: gradient (2), remainder coefficients (2), row sums,
#: the candidate's coordinates as two columns (2; in float32 for the fast sums).
FLOATS_PER_OBSERVER = 7
#: Floats of scratch besides: the best-so-far's interval, the base's spread.
FLOATS_FIXED = 3
#: Ints of scratch: the counters (:data:`STAT_NAMES`), then the state of the loop.
N_INTS = 8
#: Names of the counters left at the start of the int scratch by a call of the candidate
#: loop: tied candidates compared; comparisons decided by the O(N) bounds alone;
#: float32 O(N^2) sums, float64 any-order sums and exact fixed-order sums taken.
STAT_NAMES = ("tied", "decided_by_bounds", "fast_sums", "double_sums", "exact_sums")
_TIED, _BOUNDS, _FAST, _DOUBLE, _EXACT, _CHOICE, _LEVEL, _READY = 0, 1, 2, 3, 4, 5, 6, 7
#: Below this many observers every tie takes the fixed-order sum (a few hundred pairs).
DIRECT = 32
#: The first this many ties of a call go straight to the fast sums: the O(N^2) set-up of
#: the O(N) bounds pays only when more follow.
SETUP_AFTER = 2
#: The O(N) bounds are set up when the mean reach times sqrt(N) is below this times the mean
#: pairwise distance (:func:`_bounds_can_decide`); else the call uses the fast sums alone.
SPARSE = 1.0
#: Levels of knowledge of a spread: O(N) bounds, float32 sum, float64 sum in any order,
#: the fixed-order sum.
LEVEL_BOUNDS, LEVEL_FAST, LEVEL_DOUBLE, LEVEL_EXACT = 1, 2, 3, 4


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


#: For the sums whose results are only ever used with the rounding bound of an arbitrary
#: order of summation: reassociation lets the compiler vectorise them (sqrt and division
#: stay correctly rounded; fused multiply-adds are more accurate, not less).
any_order = njit(**{**JIT_OPTIONS, "fastmath": {"reassoc", "nsz", "contract"}})


@any_order
def spread_any_order_nb(xs, ys):
    """:func:`spread_nb` of the points ``(xs[k], ys[k])`` summed in any order.

    Parameters
    ----------
    xs, ys : ndarray of shape (N,), float64
        Coordinates, field units.

    Returns
    -------
    float
        Within ``(n + 5) u`` (relative) of the exact sum, n = N(N-1)/2.
    """
    n = xs.shape[0]
    total = 0.0
    for k in range(n):
        xk = xs[k]
        yk = ys[k]
        row = 0.0
        for m in range(k + 1, n):
            dx = xk - xs[m]
            dy = yk - ys[m]
            row += math.sqrt(dx * dx + dy * dy)
        total += row
    return total


@any_order
def spread_f32_nb(xs, ys):
    """:func:`spread_nb` of the points ``(xs[k], ys[k])`` in float32, summed in any order.

    Each row of distances is summed in float32 (the compiler vectorises it),
    the rows in float64. :func:`fast_bounds_nb` gives the bound on its error.

    Parameters
    ----------
    xs, ys : ndarray of shape (N,), float32
        Coordinates, field units.

    Returns
    -------
    float
        Field units.
    """
    n = xs.shape[0]
    total = 0.0
    for k in range(n):
        xk = xs[k]
        yk = ys[k]
        row = np.float32(0.0)
        for m in range(k + 1, n):
            dx = xk - xs[m]
            dy = yk - ys[m]
            row += np.sqrt(dx * dx + dy * dy)
        total += row
    return total


@jit
def tie_workspace(n_observers):
    """Scratch sizes ``(n_float, n_int)`` of the tie-break for N observers."""
    return FLOATS_PER_OBSERVER * n_observers + FLOATS_FIXED, N_INTS


@jit
def tie_reset_nb(tie_i):
    """Start a candidate loop: no tie considered yet, the best so far is the base."""
    for q in range(N_INTS):
        tie_i[q] = 0
    tie_i[_CHOICE] = -1
    tie_i[_LEVEL] = LEVEL_EXACT


@any_order
def tie_setup_nb(base, reach, tie_f):
    """The per-call coefficients of the O(N) bounds, O(N^2).

    Writes into ``tie_f``, per observer k: the gradient ``g_k`` (two columns),
    ``h_k = sum of 1 / (d_kl - rho_k - rho_l)`` over the pairs whose remainder
    is bounded by the quadratic term, ``t_k`` the number of the others (the
    triangle bound), and the row sum ``sum_{l != k} d_kl``.

    Parameters
    ----------
    base : ndarray of shape (N, 2), float64
        B, field units.
    reach : ndarray of shape (N,), float64
        ``rho_k``, at least ``|c_k - b_k|`` in every candidate, field units.
    tie_f : ndarray of float64, at least ``tie_workspace(N)[0]`` long
    """
    n = base.shape[0]
    gx = tie_f[0:n]
    gy = tie_f[n : 2 * n]
    h = tie_f[2 * n : 3 * n]
    t = tie_f[3 * n : 4 * n]
    row = tie_f[4 * n : 5 * n]
    xs = tie_f[5 * n : 6 * n]
    ys = tie_f[6 * n : 7 * n]
    for k in range(n):
        xs[k] = base[k, 0]
        ys[k] = base[k, 1]
    grow = 1.0 + INFLATE
    shrink = 1.0 - INFLATE
    # Every pair twice, once per row, into per-row scalars: twice the work of one pass over
    # the pairs, but without scattered writes the loop vectorises (about 1.5 times faster).
    for k in range(n):
        xk = xs[k]
        yk = ys[k]
        rk = reach[k] * grow
        sum_x = 0.0
        sum_y = 0.0
        sum_h = 0.0
        sum_t = 0.0
        sum_d = 0.0
        for m in range(n):
            dx = xk - xs[m]
            dy = yk - ys[m]
            d = math.sqrt(dx * dx + dy * dy)
            # a coincident pair (and k itself) has no gradient; 0 is a subgradient there
            inv = 1.0 / d if d > 0.0 else 0.0
            sum_x += dx * inv
            sum_y += dy * inv
            sum_d += d
            rm = reach[m] * grow
            span = rk + rm
            gap = d * shrink - span
            quad = gap > 0.0 and (rk * rk + rm * rm) < 2.0 * span * gap
            sum_h += 1.0 / gap if quad else 0.0
            sum_t += 0.0 if quad else 1.0
        gx[k] = sum_x
        gy[k] = sum_y
        h[k] = sum_h
        t[k] = sum_t - 1.0  # k with itself: gap = -2 rho_k <= 0, counted as a triangle pair
        row[k] = sum_d


@jit
def spread_bounds_nb(cand, base, spread0, tie_f):
    """An interval ``(lo, hi)`` that holds ``spread_nb(cand)``, in O(N).

    ``spread0`` is ``spread_nb(base)``; ``tie_f`` holds the coefficients of
    :func:`tie_setup_nb` for reaches that bound this candidate's moves. A
    candidate equal to the base gets ``(spread0, spread0)``.
    """
    n = base.shape[0]
    gx = tie_f[0:n]
    gy = tie_f[n : 2 * n]
    h = tie_f[2 * n : 3 * n]
    t = tie_f[3 * n : 4 * n]
    row = tie_f[4 * n : 5 * n]
    n_pairs = 0.5 * n * (n - 1.0)
    moved = 0
    mover = -1
    linear = 0.0  # sum_k g_k . D_k
    excess = 0.0  # bound on the second-order remainder
    sum_abs = 0.0  # sum_k |D_k|_1, bounds the rounding of the linear term and the spread
    for k in range(n):
        dx = cand[k, 0] - base[k, 0]
        dy = cand[k, 1] - base[k, 1]
        if dx == 0.0 and dy == 0.0:
            continue
        moved += 1
        mover = k
        linear += gx[k] * dx + gy[k] * dy
        a2 = dx * dx + dy * dy
        excess += a2 * h[k]
        if t[k] > 0.0:
            excess += 2.0 * math.sqrt(a2) * t[k]
        sum_abs += abs(dx) + abs(dy)
    if moved == 0:
        return spread0, spread0
    u = SAFETY * UNIT_ROUNDOFF
    if moved == 1:  # exact up to rounding: replace the mover's row of distances
        k = mover
        new_row = 0.0
        for m in range(n):
            if m != k:
                dx = cand[k, 0] - base[m, 0]
                dy = cand[k, 1] - base[m, 1]
                new_row += math.sqrt(dx * dx + dy * dy)
        est = spread0 - row[k] + new_row
        margin = u * ((n_pairs + 8.0) * (2.0 * spread0 + new_row) + (n + 8.0) * (row[k] + new_row))
        margin += n_pairs * TINY
        return est - margin, est + margin
    # spread(C) <= spread(B) + (N - 1) sum_k |D_k|, and |D_k| <= |D_k|_1
    upper = spread0 * (1.0 + INFLATE) + (n - 1.0) * sum_abs * (1.0 + INFLATE)
    est = spread0 + linear
    margin = u * ((n_pairs + 8.0) * (spread0 + upper) + 2.0 * (n + 8.0) * n * sum_abs)
    margin += INFLATE * excess + n_pairs * TINY
    return est - margin, est + excess + margin


@jit
def fast_bounds_nb(cand, tie_f):
    """An interval ``(lo, hi)`` that holds ``spread_nb(cand)``, from the float32 sum.

    With ``u = 2^-24`` and A the largest coordinate: rounding the points to
    float32 moves a difference by at most ``2 u A``, each distance's own
    operations add ``3 u d``, a row's sum in any order ``N u`` of it, so the
    float32 sum is within ``u (2.9 A n + (N + 3.1) S)`` of the exact one, S
    the spread and n the number of pairs; the margin is :data:`SAFETY_F32`
    times that (``(N + 8) v + 8 A n`` with v the sum), plus the fixed-order
    sum's own rounding and an absolute term for squares that underflow.
    """
    n = cand.shape[0]
    xs = tie_f[5 * n : 6 * n].view(np.float32)
    ys = tie_f[6 * n : 7 * n].view(np.float32)
    largest = 0.0
    for k in range(n):
        x = cand[k, 0]
        y = cand[k, 1]
        xs[k] = x
        ys[k] = y
        largest = max(largest, abs(x), abs(y))
    v = spread_f32_nb(xs[:n], ys[:n])
    n_pairs = 0.5 * n * (n - 1.0)
    margin = SAFETY_F32 * UNIT_ROUNDOFF_F32 * ((n + 8.0) * v + 8.0 * largest * n_pairs)
    margin += SAFETY * UNIT_ROUNDOFF * (n_pairs + 8.0) * v + n_pairs * TINY_F32
    return v - margin, v + margin


@jit
def double_bounds_nb(cand, tie_f):
    """An interval ``(lo, hi)`` that holds ``spread_nb(cand)``: the float64 any-order sum."""
    n = cand.shape[0]
    xs = tie_f[5 * n : 6 * n]
    ys = tie_f[6 * n : 7 * n]
    for k in range(n):
        xs[k] = cand[k, 0]
        ys[k] = cand[k, 1]
    v = spread_any_order_nb(xs, ys)
    n_pairs = 0.5 * n * (n - 1.0)
    margin = SAFETY * UNIT_ROUNDOFF * (n_pairs + 8.0) * v + n_pairs * TINY
    return v - margin, v + margin


@jit
def _refine(cand, level, tie_f, tie_i):
    """The next level of knowledge of ``spread_nb(cand)``: ``(lo, hi, level)``."""
    if level == LEVEL_BOUNDS:
        tie_i[_FAST] += 1
        lo, hi = fast_bounds_nb(cand, tie_f)
        return lo, hi, LEVEL_FAST
    if level == LEVEL_FAST:
        tie_i[_DOUBLE] += 1
        lo, hi = double_bounds_nb(cand, tie_f)
        return lo, hi, LEVEL_DOUBLE
    tie_i[_EXACT] += 1
    v = spread_nb(cand)
    return v, v, LEVEL_EXACT


@jit
def _bounds_can_decide(cand, base, reach, spread0):
    """Whether the O(N) bounds are worth their O(N^2) set-up in this call (speed only).

    The second-order remainder of a pair is about ``rho^2 / d``, and N^2 of them
    add up, against a spread that varies between candidates by about
    ``N^1.5 rho``: the bounds decide when ``rho sqrt(N)`` is small against the
    mean distance ``d``, and always when one observer moves at a time.
    """
    n = base.shape[0]
    moved = 0
    mean_reach = 0.0
    for k in range(n):
        if cand[k, 0] != base[k, 0] or cand[k, 1] != base[k, 1]:
            moved += 1
        mean_reach += reach[k]
    if moved <= 1:
        return True
    mean_reach /= n
    mean_distance = spread0 / (0.5 * n * (n - 1.0))
    return mean_reach * math.sqrt(n) < SPARSE * mean_distance


@jit
def tie_consider_nb(candidates, i, base, reach, tie_f, tie_i):
    """Candidate i ties with the base: make it the best so far if its spread is strictly larger.

    Exactly ``spread_nb(candidates[i]) > spread_nb(best so far)``, the best
    so far starting as the base (:func:`tie_reset_nb`) and being the first
    candidate of largest spread among those considered. Its index is left in
    the int scratch (:func:`tie_choice`). The first call of a loop computes
    the base's spread and the coefficients of :func:`tie_setup_nb` (O(N^2));
    a loop without ties never does.

    Parameters
    ----------
    candidates : ndarray of shape (C, N, 2), float64
    i : int
        The candidate considered.
    base : ndarray of shape (N, 2), float64
    reach : ndarray of shape (N,), float64
        ``rho_k >= |c_ik - b_k|`` for every candidate i.
    tie_f, tie_i : ndarrays of float64 and int64, ``tie_workspace(N)`` long
        Scratch, kept between the calls of one candidate loop.
    """
    n = base.shape[0]
    at = FLOATS_PER_OBSERVER * n
    if tie_i[_READY] == 0:
        spread0 = spread_nb(base)
        tie_f[at] = spread0
        tie_f[at + 1] = spread0
        tie_f[at + 2] = spread0
        tie_i[_READY] = 1
    if n < DIRECT:  # the fixed-order sum costs less than the bookkeeping that would avoid it
        tie_i[_TIED] += 1
        tie_i[_EXACT] += 1
        sp = spread_nb(candidates[i])
        if sp > tie_f[at]:  # the best so far is exact: every spread here is
            tie_i[_CHOICE] = i
            tie_f[at] = sp
            tie_f[at + 1] = sp
        return
    if tie_i[_READY] == 1 and tie_i[_TIED] >= SETUP_AFTER:
        if _bounds_can_decide(candidates[i], base, reach, tie_f[at + 2]):
            tie_setup_nb(base, reach, tie_f)
            tie_i[_READY] = 2
        else:
            tie_i[_READY] = 3
    spread0 = tie_f[at + 2]
    tie_i[_TIED] += 1
    cand = candidates[i]
    cheap = tie_i[_READY] == 2
    if cheap:
        lo, hi = spread_bounds_nb(cand, base, spread0, tie_f)
        level = LEVEL_EXACT if lo == hi else LEVEL_BOUNDS
    else:
        lo, hi, level = _refine(cand, LEVEL_BOUNDS, tie_f, tie_i)
    best = tie_i[_CHOICE]
    best_lo = tie_f[at]
    best_hi = tie_f[at + 1]
    best_level = tie_i[_LEVEL]
    refined = not cheap
    while True:
        if lo > best_hi:
            tie_i[_CHOICE] = i
            tie_f[at] = lo
            tie_f[at + 1] = hi
            tie_i[_LEVEL] = level
            break
        if hi <= best_lo:
            break
        refined = True
        # refine the less known of the two (the best first on a draw: it may serve again)
        if best_level <= level and best_level < LEVEL_EXACT:
            best_lo, best_hi, best_level = _refine(candidates[best], best_level, tie_f, tie_i)
            tie_f[at] = best_lo
            tie_f[at + 1] = best_hi
            tie_i[_LEVEL] = best_level
        elif level < LEVEL_EXACT:
            lo, hi, level = _refine(cand, level, tie_f, tie_i)
        else:  # both exact and equal: not strictly larger
            break
    if not refined:
        tie_i[_BOUNDS] += 1


@jit
def tie_choice(tie_i):
    """The candidate chosen by the tie-break so far, or -1 (none beat the base)."""
    return tie_i[_CHOICE]


def tie_stats(tie_i):
    """The counters of the last candidate loop, as a dict keyed by :data:`STAT_NAMES`."""
    return {name: int(tie_i[q]) for q, name in enumerate(STAT_NAMES)}
