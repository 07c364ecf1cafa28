"""Exact upper bound on the observation quality rho (docs/model.md §3, §5 and §9).

At one step, whatever the controller does, the N observers are N points and
count_t is the number of targets within SR of at least one of them. So count_t
is at most the *maximum coverage* of the M target points by N disks of radius
SR placed anywhere ("observers able to teleport"), and

    rho <= rho* = (1 / (T M)) * sum_t max_coverage(X_t, N, SR).

:func:`max_coverage` computes that maximum exactly; :func:`coverage_bound`
gives it per step, and :func:`rho_bound` gives rho*.

Algorithm, and why each step is exact
-------------------------------------
1. **Candidate centres.** Take any disk (centre c) of an optimal placement and
   let S be the targets it covers. The centres that cover all of S form
   F = intersection of the disks B(x_i, SR), i in S: a non-empty compact convex
   set. If |S| = 1, x_i is in F. Otherwise either F is bounded by arcs of at
   least two distinct circles, and then F has a corner, which lies on two
   circles |z - x_a| = SR = |z - x_b| with a, b in S and |x_a - x_b| <= 2 SR; or
   F is a single whole disk B(x_i, SR), which contains x_i. Either way some
   candidate centre (a target, or an intersection point of the SR-circles of
   two targets at distance <= 2 SR) covers a superset of S, so replacing c by
   it does not lose coverage. Hence the optimum is a choice of N covered sets
   among the candidates' covered sets.
2. **Tolerance.** Candidates are computed in floating point, so a target is
   taken as covered when its distance to the centre is <= SR + tol, with
   tol = 1e-9 * max(1, SR, max |coordinate|) (about 1e-7 field units in a
   150 x 150 field), pairs are kept up to distance 2 (SR + tol), and the
   intersection offset is clamped at 0 (tangent circles). Rounding errors are
   far below tol, so every covered set of step 1 is still found: the result
   is >= the exact maximum for radius SR (the bound stays valid), and <= the
   exact maximum for radius SR + 2 tol. It differs from the exact value only if
   a target lies within ~1e-7 of a candidate circle without being on it.
3. **Duplicates and dominated sets.** Replacing a chosen set by a superset
   never lowers the coverage, so only distinct, inclusion-maximal sets are kept.
4. **Clusters.** Two targets in one covered set are within 2 (SR + tol) of
   each other; the classes of "lie together in some candidate set" (union-find)
   split the targets into clusters such that every candidate set lies in one
   cluster. Coverage is then the sum over clusters of what the disks given to
   each cluster cover, so with f_c(k) = best coverage of cluster c by k disks,
   the answer is max over k_1 + ... + k_C <= N of sum f_c(k_c): a knapsack DP
   over the number of disks, exact.
5. **One cluster, every k.** f_c(0) = 0; f_c(k) >= max(greedy_k, f_c(k-1) + 1)
   (a disk on an uncovered point) and f_c(k) <= min(n_c, f_c(k-1) + largest
   set) (drop one disk of an optimal k-placement). When the two meet, f_c(k) is
   known; otherwise a branch and bound on 64-bit masks finds it
   (:func:`ctograph._kernels.bound.best_coverage_nb`): it branches on an
   uncovered point p contained in the fewest allowed sets ("the first chosen
   set containing p is S_i, the earlier ones are not chosen", plus "no chosen
   set contains p"), which partitions the solutions; it drops a branch set whose
   new points are a subset of another branch set's (swap argument); it prunes
   with covered + min(coverable, sum of the r largest marginal gains), valid
   because coverage is subadditive. Once f_c(k) = n_c, larger k give n_c.
6. **Quick exits.** N = 0 or M = 0 gives 0; N >= M gives M (one disk per
   target); if the greedy set covers of all clusters need <= N disks in total,
   the answer is M.

Clusters of more than 64 targets are solved with ``scipy.optimize.milp``;
``method="milp"`` solves the whole instance as one MILP (the independent,
readable twin of the compiled path, used by the tests).

Exact reuse across steps: none is used. Targets move every step, so the set
systems of consecutive steps differ in general; the compiled solve takes tens
of microseconds at M = 24, N = 12, which leaves nothing worth caching.

A tighter, speed-aware bound
----------------------------
Observers start at known positions s_k and move at most v (``observer_speed``,
1 by default) per step. Model §5 moves observers before the count of
step t, so at the count of step t (t = 0, 1, ...) observer k is within
(t + 1) v of s_k, and a target it observes is within SR + (t + 1) v of s_k.
Hence, with R_t = the targets within SR + (t + 1) v of some start,

    count_t <= max_coverage(X_t restricted to R_t, N, SR),

which is never above the plain bound (a subset of the points) and is exact
by the same argument. It is given by ``observer_start=``; it only bites in the
first steps, until (t + 1) v exceeds the distance from every target to its
nearest start minus SR (a few tens of steps in the base setting, out of 1500).

What was considered and not shipped: (a) a window bound. For steps
t0 .. t0 + w - 1 and a reference step tm in the window, every observer at step
t is within |t - tm| v of its position at tm, so the window's total count is
at most W(tm) = max over N centres placed once of the coverage of the points
(j, t) with radius SR + |t - tm| v. That is provable, but it cannot gain much:
the best centres of step tm keep covering their f_tm targets at every step of
the window (a target moves at most RV <= v per step in the plane), so
W(tm) >= w f_tm >= w min_t f_t, and the gain over the per-step sum is at most
sum_t f_t - w min_t f_t. On 5 seeds of the base world (1500 steps, RV = 0.5)
that ceiling, divided by T M, is 0.0008 / 0.004 / 0.012 for w = 3 / 11 / 41 at
SR = 15 and exactly 0 at SR >= 20 (f_t = M throughout), while W(tm) itself is a
weighted coverage problem over w M points (past 64-bit masks for w > 2) whose
radii grow with the window. (b) A Lagrangian or LP bound of the time-expanded
problem (trajectories with |o(t+1) - o(t)| <= v) needs a discretisation of the
plane, and a bound on a grid is only valid after inflating SR by the grid's
half-diagonal, which loosens it again. Neither is shipped: nothing here is
unproven.

Cost: at M = 24, N = 12 in a 150 x 150 field, SR in 5 .. 25, one step takes
about 6-15 microseconds (median) and under 0.1 ms at the 99th percentile in
the compiled kernel; the search is exponential in the worst case, so much
larger instances (M = 64, N = 12, SR = 15) can take seconds.
"""

from __future__ import annotations

import numbers

import numpy as np

from ctograph._kernels.bound import (
    MAX_POINTS,
    coverage_bound_nb,
    max_coverage_nb,
)

__all__ = ["coverage_bound", "coverage_curve", "max_coverage", "rho_bound", "tolerance"]

_METHODS = ("bnb", "milp")
_EMPTY_CURVE = np.zeros(0, np.int64)


def tolerance(points: np.ndarray, radius: float) -> float:
    """Covering tolerance used for ``points`` and ``radius``, field units.

    ``1e-9 * max(1, radius, max |coordinate|)``: a target at distance
    <= radius + tolerance from a centre counts as covered.
    """
    scale = float(np.max(np.abs(points))) if points.size else 0.0
    return 1e-9 * max(1.0, float(radius), scale)


def _check_points(points, name: str, ndim: int = 2) -> np.ndarray:
    arr = np.ascontiguousarray(points, dtype=np.float64)
    if arr.ndim != ndim or arr.shape[-1] != 2:
        shape = "(M, 2)" if ndim == 2 else "(T, M, 2)"
        raise ValueError(f"{name}: must have shape {shape}, got {np.shape(points)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite")
    return arr


def _check_n_disks(n_disks) -> int:
    if isinstance(n_disks, bool) or not isinstance(n_disks, numbers.Integral) or n_disks < 0:
        raise ValueError(f"n_disks={n_disks!r}: must be an integer >= 0 (N, model §3)")
    return int(n_disks)


def _check_radius(radius, name: str = "radius") -> float:
    value = float(radius)
    if not np.isfinite(value) or value < 0:
        raise ValueError(f"{name}={radius!r}: must be finite and >= 0 (SR, model §3)")
    return value


def max_coverage(
    points: np.ndarray,
    n_disks: int,
    radius: float,
    *,
    method: str = "bnb",
    decompose: bool = True,
) -> int:
    """Largest number of ``points`` that ``n_disks`` disks of radius ``radius`` cover.

    Parameters
    ----------
    points : array_like of shape (M, 2), float64
        Target positions, field units.
    n_disks : int
        N, the number of disks (observers), >= 0.
    radius : float
        SR, the disk radius, field units, >= 0. A point on a disk's boundary is
        covered (model §3: ``|o - x| <= SR``).
    method : {"bnb", "milp"}, default "bnb"
        "bnb": compiled cluster decomposition, branch and bound and knapsack
        (clusters of more than 64 points go to a MILP). "milp": one
        ``scipy.optimize.milp`` over all candidate sets (slow; a check).
    decompose : bool, default True
        For "bnb": solve clusters apart (True) or all points as one cluster
        (False, M <= 64 only; for checking the decomposition).

    Returns
    -------
    int
        The maximum coverage, exact up to the tolerance of :func:`tolerance`
        (never below the exact value).

    Examples
    --------
    >>> max_coverage([[0.0, 0.0], [2.0, 0.0], [10.0, 0.0]], 1, 1.0)
    2
    """
    pts = _check_points(points, "points")
    n = _check_n_disks(n_disks)
    r = _check_radius(radius)
    if method not in _METHODS:
        raise ValueError(f"method={method!r}: must be one of {_METHODS}")
    tol = tolerance(pts, r)
    if method == "milp":
        return _max_coverage_milp(pts, n, r, tol)
    if pts.shape[0] <= MAX_POINTS:
        return int(max_coverage_nb(pts, n, r, tol, bool(decompose), _EMPTY_CURVE))
    if not decompose:
        raise ValueError(f"decompose=False needs M <= {MAX_POINTS} points, got {pts.shape[0]}")
    return int(_curve_large(pts, n, r, tol)[n])


def coverage_curve(points: np.ndarray, n_disks: int, radius: float) -> np.ndarray:
    """Maximum coverage for every number of disks k = 0 .. ``n_disks``.

    Parameters
    ----------
    points : array_like of shape (M, 2), float64
        Target positions, field units.
    n_disks : int
        Largest number of disks, >= 0.
    radius : float
        Disk radius SR, field units, >= 0.

    Returns
    -------
    ndarray of shape (n_disks + 1,), int64
        ``curve[k] = max_coverage(points, k, radius)``; non-decreasing.
    """
    pts = _check_points(points, "points")
    n = _check_n_disks(n_disks)
    r = _check_radius(radius)
    tol = tolerance(pts, r)
    if pts.shape[0] <= MAX_POINTS:
        curve = np.zeros(n + 1, np.int64)
        max_coverage_nb(pts, n, r, tol, True, curve)
        return curve
    return _curve_large(pts, n, r, tol)


def coverage_bound(
    target_positions: np.ndarray,
    n_disks: int,
    radius: float,
    *,
    observer_start: np.ndarray | None = None,
    observer_speed: float = 1.0,
) -> np.ndarray:
    """Per-step upper bound on count_t (model §5).

    Parameters
    ----------
    target_positions : array_like of shape (T, M, 2), float64
        Target positions at the count of each step t (model §5, sub-step 4),
        field units. With ``observer_start``, row t must not be later than the
        count of step t (observers have moved t + 1 times by then); an earlier
        row only loosens the bound.
    n_disks : int
        N, the number of observers, >= 0.
    radius : float
        SR, field units, >= 0.
    observer_start : array_like of shape (N, 2), float64, optional
        Observer start positions, field units. If given, step t only counts the
        targets within SR + (t + 1) * ``observer_speed`` of some start (see the
        module docstring); the result is then never above the plain bound.
    observer_speed : float, default 1.0
        Maximum observer speed, field units per step (model §3).

    Returns
    -------
    ndarray of shape (T,), int64
        ``max_coverage(target_positions[t], n_disks, radius)`` (restricted to the
        reachable targets if ``observer_start`` is given), for each step t.
    """
    pos = _check_points(target_positions, "target_positions", ndim=3)
    n = _check_n_disks(n_disks)
    r = _check_radius(radius)
    if observer_start is None:
        starts = np.zeros((0, 2), np.float64)
    else:
        starts = _check_points(observer_start, "observer_start")
        if starts.shape[0] != n:
            raise ValueError(f"observer_start: has {starts.shape[0]} rows, must have n_disks={n}")
    speed = _check_radius(observer_speed, "observer_speed")
    tol = tolerance(pos, r)
    out = np.zeros(pos.shape[0], np.int64)
    if pos.shape[1] <= MAX_POINTS:
        coverage_bound_nb(pos, n, r, tol, starts, speed, out)
        return out
    for t in range(pos.shape[0]):
        pts = pos[t]
        if starts.shape[0]:
            reach = r + (t + 1) * speed + tol
            d2 = ((pts[:, None, :] - starts[None, :, :]) ** 2).sum(axis=2)
            pts = pts[(d2 <= reach * reach).any(axis=1)]
        if pts.shape[0] > MAX_POINTS:
            out[t] = _curve_large(pts, n, r, tol)[n]
        else:
            out[t] = max_coverage_nb(np.ascontiguousarray(pts), n, r, tol, True, _EMPTY_CURVE)
    return out


def rho_bound(
    target_positions: np.ndarray,
    n_disks: int,
    radius: float,
    *,
    observer_start: np.ndarray | None = None,
    observer_speed: float = 1.0,
) -> float:
    """rho* = mean of :func:`coverage_bound` over steps, divided by M.

    Parameters are those of :func:`coverage_bound`; M is
    ``target_positions.shape[1]`` (must be >= 1).

    Returns
    -------
    float
        An upper bound, in [0, 1], on the rho of any controller on these target
        trajectories (model §5).
    """
    bound = coverage_bound(
        target_positions,
        n_disks,
        radius,
        observer_start=observer_start,
        observer_speed=observer_speed,
    )
    m = np.shape(target_positions)[1]
    if m == 0 or bound.shape[0] == 0:
        raise ValueError("target_positions: needs T >= 1 steps and M >= 1 targets")
    return float(bound.mean() / m)


# --- clusters beyond 64 points, and the MILP twin -------------------------------------------


def _candidate_sets_np(points: np.ndarray, radius: float, tol: float) -> np.ndarray:
    """Undominated candidate covered sets, as a boolean matrix of shape (S, M).

    Readable NumPy twin of ``candidate_sets_nb`` (same candidates, same tolerance).
    """
    m = points.shape[0]
    reach2 = (radius + tol) ** 2
    i, j = np.triu_indices(m, k=1)
    delta = points[j] - points[i]
    d2 = (delta**2).sum(axis=1)
    keep = (d2 <= 4.0 * reach2) & (d2 > 0.0)
    i, delta, d2 = i[keep], delta[keep], d2[keep]
    d = np.sqrt(d2)
    h = np.sqrt(np.maximum(radius * radius - 0.25 * d2, 0.0))
    mid = points[i] + 0.5 * delta
    offset = np.stack([-delta[:, 1], delta[:, 0]], axis=1) / d[:, None] * h[:, None]
    centres = np.concatenate([points, mid + offset, mid - offset])
    diff = centres[:, None, :] - points[None, :, :]
    cover = (diff[..., 0] ** 2 + diff[..., 1] ** 2) <= reach2
    cover = np.unique(cover, axis=0)
    # row a is dominated when some other row b contains it
    contains = (cover[:, None, :] <= cover[None, :, :]).all(axis=2)
    np.fill_diagonal(contains, False)
    return cover[~contains.any(axis=1)]


def _milp_value(cover: np.ndarray, n_disks: int) -> int:
    """Maximum coverage by ``n_disks`` rows of the boolean matrix ``cover`` (S, M), by MILP."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import bmat, csr_array, identity

    n_sets, m = cover.shape
    if n_disks >= n_sets:
        return int(cover.any(axis=0).sum())
    # variables: x (n_sets, binary: set chosen), y (m, in [0, 1]: point covered)
    objective = np.concatenate([np.zeros(n_sets), -np.ones(m)])
    link = bmat([[-csr_array(cover.T.astype(np.float64)), identity(m, format="csr")]])
    budget = csr_array(np.concatenate([np.ones(n_sets), np.zeros(m)])[None, :])
    constraints = [
        LinearConstraint(link, -np.inf, 0.0),
        LinearConstraint(budget, -np.inf, float(n_disks)),
    ]
    integrality = np.concatenate([np.ones(n_sets), np.zeros(m)])
    result = milp(
        objective,
        constraints=constraints,
        integrality=integrality,
        bounds=Bounds(0.0, 1.0),
        options={"mip_rel_gap": 0.0},
    )
    if not result.success:
        raise RuntimeError(f"milp failed: {result.message}")
    return int(round(-result.fun))


def _max_coverage_milp(points: np.ndarray, n_disks: int, radius: float, tol: float) -> int:
    m = points.shape[0]
    if m == 0 or n_disks == 0:
        return 0
    if n_disks >= m:
        return m
    return _milp_value(_candidate_sets_np(points, radius, tol), n_disks)


def _clusters_np(points: np.ndarray, radius: float, tol: float) -> list[np.ndarray]:
    """Index arrays of the clusters of "within 2 (radius + tol) + tol of each other".

    Coarser than or equal to the clusters of the compiled path, hence also
    independent: every candidate set lies within one of them.
    """
    from scipy.sparse import coo_array
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    m = points.shape[0]
    pairs = cKDTree(points).query_pairs(2.0 * (radius + tol) + tol, output_type="ndarray")
    graph = coo_array((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    _, labels = connected_components(graph, directed=False)
    order = np.argsort(labels, kind="stable")
    splits = np.flatnonzero(np.diff(labels[order])) + 1
    return np.split(order, splits)


def _curve_large(points: np.ndarray, n_disks: int, radius: float, tol: float) -> np.ndarray:
    """Coverage curve for k = 0 .. n_disks of any number of points (clusters + knapsack)."""
    best = np.zeros(n_disks + 1, np.int64)
    if points.shape[0] == 0:
        return best
    for members in _clusters_np(points, radius, tol):
        sub = np.ascontiguousarray(points[members])
        k_max = min(n_disks, sub.shape[0])
        if sub.shape[0] <= MAX_POINTS:
            f = np.zeros(k_max + 1, np.int64)
            max_coverage_nb(sub, k_max, radius, tol, True, f)
        else:
            cover = _candidate_sets_np(sub, radius, tol)
            f = np.array([_milp_value(cover, k) for k in range(k_max + 1)], np.int64)
        merged = best.copy()
        for k in range(1, k_max + 1):
            merged[k:] = np.maximum(merged[k:], best[: n_disks + 1 - k] + f[k])
        best = merged
    return best
