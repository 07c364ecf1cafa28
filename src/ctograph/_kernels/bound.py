"""Compiled kernels of the exact per-step coverage bound (see :mod:`ctograph.bound`).

Sets of targets are 64-bit masks (``uint64``, bit j = target j), so every
kernel here needs M <= 64 points; :mod:`ctograph.bound` splits larger problems
into clusters first. All constants that meet a ``uint64`` are ``uint64`` too,
because numba turns ``uint64 op int64`` into float64. Kernels assume valid
input (finite float64 points of shape (M, 2), ``radius >= 0``, ``tol > 0``)
and draw no random numbers. The readable, independent twin of the whole solve
is ``ctograph.bound.max_coverage(..., method="milp")``.
"""

import numpy as np

from ctograph._kernels import jit

_ZERO = np.uint64(0)
_ONE = np.uint64(1)
_SHIFT16 = np.uint64(16)
_SHIFT32 = np.uint64(32)
_SHIFT48 = np.uint64(48)
_LOW16 = np.uint64(0xFFFF)
_POPCOUNT16 = np.array([bin(i).count("1") for i in range(1 << 16)], dtype=np.uint8)

MAX_POINTS = 64


@jit
def popcount_nb(x):
    """Number of set bits of the uint64 ``x``, as int64."""
    return (
        np.int64(_POPCOUNT16[x & _LOW16])
        + np.int64(_POPCOUNT16[(x >> _SHIFT16) & _LOW16])
        + np.int64(_POPCOUNT16[(x >> _SHIFT32) & _LOW16])
        + np.int64(_POPCOUNT16[x >> _SHIFT48])
    )


@jit
def lowest_bit_nb(x):
    """Index of the lowest set bit of the non-zero uint64 ``x``."""
    return popcount_nb(x ^ (x - _ONE)) - 1


@jit
def cover_mask_nb(points, cx, cy, reach2):
    """Mask of the points within ``sqrt(reach2)`` of ``(cx, cy)`` (boundary included).

    Parameters
    ----------
    points : ndarray of shape (M, 2), float64, M <= 64
        Target positions, field units.
    cx, cy : float
        Disk centre, field units.
    reach2 : float
        Squared covering distance (``(radius + tol) ** 2``), field units squared.
    """
    mask = _ZERO
    for j in range(points.shape[0]):
        dx = points[j, 0] - cx
        dy = points[j, 1] - cy
        if dx * dx + dy * dy <= reach2:
            mask |= _ONE << np.uint64(j)
    return mask


@jit
def undominated_nb(masks):
    """Distinct masks that are no subset of another mask, largest first.

    Parameters
    ----------
    masks : ndarray of shape (S,), uint64

    Returns
    -------
    ndarray of shape (S',), uint64
        Sorted by popcount descending, then by value ascending (deterministic).
    """
    distinct = np.unique(masks)
    n = distinct.shape[0]
    sizes = np.empty(n, np.int64)
    for i in range(n):
        sizes[i] = -popcount_nb(distinct[i])
    order = np.argsort(sizes, kind="mergesort")
    kept = np.empty(n, np.uint64)
    n_kept = 0
    for i in order:
        mask = distinct[i]
        dominated = False
        for q in range(n_kept):
            # any superset is at least as large, hence already kept (or dominated by a kept one)
            if mask & ~kept[q] == _ZERO:
                dominated = True
                break
        if not dominated:
            kept[n_kept] = mask
            n_kept += 1
    return kept[:n_kept].copy()


@jit
def candidate_sets_nb(points, radius, tol):
    """Covered sets of all candidate disk centres, deduplicated and undominated.

    Candidates are every point itself and the (one or two) intersection points
    of the radius-``radius`` circles around every pair of distinct points at
    distance <= 2 * (radius + tol). A point counts as covered when its
    distance to the centre is <= radius + tol.

    Parameters
    ----------
    points : ndarray of shape (M, 2), float64, M <= 64
        Target positions, field units.
    radius : float
        Disk radius SR, field units, >= 0.
    tol : float
        Covering tolerance, field units, > 0.

    Returns
    -------
    ndarray of shape (S,), uint64
        Undominated covered sets; their union is every point.
    """
    m = points.shape[0]
    reach = radius + tol
    reach2 = reach * reach
    pair2 = 4.0 * reach2
    masks = np.empty(m + m * (m - 1), np.uint64)
    n = 0
    for i in range(m):
        masks[n] = cover_mask_nb(points, points[i, 0], points[i, 1], reach2)
        n += 1
    for i in range(m):
        for j in range(i + 1, m):
            dx = points[j, 0] - points[i, 0]
            dy = points[j, 1] - points[i, 1]
            d2 = dx * dx + dy * dy
            if d2 > pair2 or d2 == 0.0:
                continue
            d = np.sqrt(d2)
            h = np.sqrt(max(radius * radius - 0.25 * d2, 0.0))
            mx = points[i, 0] + 0.5 * dx
            my = points[i, 1] + 0.5 * dy
            ox = -dy / d * h
            oy = dx / d * h
            masks[n] = cover_mask_nb(points, mx + ox, my + oy, reach2)
            masks[n + 1] = cover_mask_nb(points, mx - ox, my - oy, reach2)
            n += 2
    return undominated_nb(masks[:n])


@jit
def _find_nb(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@jit
def components_nb(sets, n_points):
    """Clusters: the classes of "two points lie in one candidate set", as masks.

    Parameters
    ----------
    sets : ndarray of shape (S,), uint64
        Candidate sets whose union is all ``n_points`` points.
    n_points : int
        M.

    Returns
    -------
    ndarray of shape (C,), uint64
        One mask per cluster, ordered by lowest point index; every set lies in one.
    """
    parent = np.arange(n_points)
    for s in sets:
        root = _find_nb(parent, lowest_bit_nb(s))
        rest = s & (s - _ONE)
        while rest != _ZERO:
            other = _find_nb(parent, lowest_bit_nb(rest))
            if other != root:
                parent[other] = root
            rest &= rest - _ONE
    masks = np.zeros(n_points, np.uint64)
    for j in range(n_points):
        masks[_find_nb(parent, j)] |= _ONE << np.uint64(j)
    n = 0
    out = np.empty(n_points, np.uint64)
    for j in range(n_points):
        if masks[j] != _ZERO:
            out[n] = masks[j]
            n += 1
    return out[:n].copy()


@jit
def greedy_nb(sets, k_max, values):
    """Greedy max coverage: ``values[k]`` = coverage of the first k greedy picks.

    Parameters
    ----------
    sets : ndarray of shape (S,), uint64
    k_max : int
    values : ndarray of shape (k_max + 1,), int64
        Output, filled for k = 0 .. k_max (non-decreasing).

    Returns
    -------
    int
        The number of greedy picks that cover the union of ``sets`` (a greedy
        set cover size; may exceed ``k_max``).
    """
    union = _ZERO
    for s in sets:
        union |= s
    covered = _ZERO
    k = 0
    values[0] = 0
    while covered != union:
        best_gain = 0
        best = _ZERO
        for s in sets:
            g = popcount_nb(s & ~covered)
            if g > best_gain:
                best_gain = g
                best = s
        covered |= best
        k += 1
        if k <= k_max:
            values[k] = popcount_nb(covered)
    for q in range(k + 1, k_max + 1):
        values[q] = values[k] if k <= k_max else values[k_max]
    return k


@jit
def _expand_nb(d, sets, allowed, cov, rem, branch, n_branch, next_branch, gain, hist, count, best):
    """Bound node ``d`` of the search and prepare its branches.

    Returns ``(best, go)``: the updated incumbent and whether the node must be
    branched. See :func:`best_coverage_nb` for the branching rule.
    """
    n_sets = sets.shape[0]
    covered = cov[d]
    value = popcount_nb(covered)
    if value > best:
        best = value
    left = rem[d]
    if left == 0:
        return best, False
    uncovered = ~covered
    live = _ZERO
    n_pos = 0
    hist[:] = 0
    for s in range(n_sets):
        if allowed[d, s]:
            g = popcount_nb(sets[s] & uncovered)
            if g == 0:
                allowed[d, s] = False
                continue
            gain[s] = g
            live |= sets[s]
            n_pos += 1
            hist[g] += 1
    live &= uncovered
    n_live = popcount_nb(live)
    # sum of the `left` largest gains: coverage is subadditive
    top = 0
    take = left
    for g in range(hist.shape[0] - 1, 0, -1):
        h = hist[g]
        if h >= take:
            top += take * g
            take = 0
            break
        top += h * g
        take -= h
    ub = value + min(n_live, top)
    if ub <= best:
        return best, False
    if left == 1 or n_pos <= left:
        # one set left: the best single gain is reached; or every useful set fits
        return ub, False
    # branch on the live point contained in the fewest allowed sets
    rest = live
    while rest != _ZERO:
        count[lowest_bit_nb(rest)] = 0
        rest &= rest - _ONE
    for s in range(n_sets):
        if allowed[d, s]:
            rest = sets[s] & uncovered
            while rest != _ZERO:
                count[lowest_bit_nb(rest)] += 1
                rest &= rest - _ONE
    p = -1
    p_count = n_sets + 1
    rest = live
    while rest != _ZERO:
        b = lowest_bit_nb(rest)
        if count[b] < p_count:
            p_count = count[b]
            p = b
        rest &= rest - _ONE
    bit = _ONE << np.uint64(p)
    n = 0
    for s in range(n_sets):
        if allowed[d, s] and sets[s] & bit != _ZERO:
            # insertion by gain, descending (ties keep index order)
            q = n
            while q > 0 and gain[branch[d, q - 1]] < gain[s]:
                branch[d, q] = branch[d, q - 1]
                q -= 1
            branch[d, q] = s
            n += 1
    # drop branch sets whose new points are a subset of another's (ties: keep the first)
    kept = 0
    for i in range(n):
        si = branch[d, i]
        ri = sets[si] & uncovered
        dominated = False
        for j in range(n):
            if j != i:
                rj = sets[branch[d, j]] & uncovered
                if ri & ~rj == _ZERO and (ri != rj or j < i):
                    dominated = True
                    break
        if dominated:
            allowed[d, si] = False
        else:
            branch[d, kept] = si
            kept += 1
    n_branch[d] = kept
    next_branch[d] = 0
    return best, True


@jit
def best_coverage_nb(sets, n_points, k, best, ceiling):
    """Exact maximum coverage by at most ``k`` of ``sets``, by branch and bound.

    The search space at a node is "at most ``rem`` more sets, all from the
    allowed ones". It branches on one uncovered point p that some allowed set
    contains: branch i takes the i-th allowed set containing p and excludes
    the earlier ones; the last branch excludes every set containing p (p stays
    uncovered). These branches partition the node's solutions. A set whose new
    points are a subset of another branch set's is excluded at the node (swap
    it for the other: coverage does not drop). Nodes are pruned when the
    covered count plus min(coverable, sum of the ``rem`` largest gains) cannot
    beat ``best``.

    Parameters
    ----------
    sets : ndarray of shape (S,), uint64
        Candidate sets (one cluster).
    n_points : int
        Number of points in the union of ``sets``.
    k : int
        Number of sets (disks), >= 0.
    best : int
        A coverage known to be reachable with ``k`` sets (a lower bound).
    ceiling : int
        A known upper bound on the answer; the search stops when reached.

    Returns
    -------
    int
        max(best, the maximum coverage by ``k`` sets), i.e. the maximum when
        ``best`` is reachable.
    """
    n_sets = sets.shape[0]
    depth = k + n_points + 2
    allowed = np.ones((depth, n_sets), np.bool_)
    cov = np.zeros(depth, np.uint64)
    rem = np.zeros(depth, np.int64)
    branch = np.zeros((depth, n_sets), np.int64)
    n_branch = np.zeros(depth, np.int64)
    next_branch = np.zeros(depth, np.int64)
    gain = np.zeros(n_sets, np.int64)
    hist = np.zeros(65, np.int64)
    count = np.zeros(64, np.int64)
    rem[0] = k
    best, go = _expand_nb(
        0, sets, allowed, cov, rem, branch, n_branch, next_branch, gain, hist, count, best
    )
    if not go:
        return best
    d = 0
    while d >= 0:
        i = next_branch[d]
        if i > n_branch[d] or best >= ceiling:
            d -= 1
            continue
        next_branch[d] = i + 1
        c = d + 1
        if i < n_branch[d]:
            s = branch[d, i]
            allowed[d, s] = False
            cov[c] = cov[d] | sets[s]
            rem[c] = rem[d] - 1
        else:
            # every allowed set containing p is excluded by now
            cov[c] = cov[d]
            rem[c] = rem[d]
        allowed[c, :] = allowed[d, :]
        best, go = _expand_nb(
            c, sets, allowed, cov, rem, branch, n_branch, next_branch, gain, hist, count, best
        )
        if go:
            d = c
    return best


@jit
def cluster_curve_nb(sets, n_points, k_max, curve):
    """Exact best coverage of one cluster for every k = 0 .. k_max.

    Parameters
    ----------
    sets : ndarray of shape (S,), uint64
        Undominated candidate sets of the cluster; their union has ``n_points`` points.
    n_points : int
    k_max : int
    curve : ndarray of shape (k_max + 1,), int64
        Output: ``curve[k]`` = maximum number of the cluster's points that k disks cover.
    """
    greedy = np.zeros(k_max + 1, np.int64)
    greedy_nb(sets, k_max, greedy)
    largest = popcount_nb(sets[0])  # sets come largest first
    curve[0] = 0
    for k in range(1, k_max + 1):
        prev = curve[k - 1]
        if prev == n_points:
            curve[k] = n_points
            continue
        # k disks: at least the greedy value, and one more point than k - 1 disks;
        # at most all points, and the best k - 1 plus one disk
        lower = max(greedy[k], prev + 1)
        upper = min(n_points, prev + largest)
        if lower >= upper:
            curve[k] = upper
        else:
            curve[k] = best_coverage_nb(sets, n_points, k, lower, upper)


@jit
def max_coverage_nb(points, n_disks, radius, tol, decompose, curve):
    """Exact maximum coverage of ``points`` by ``n_disks`` disks (see ``ctograph.bound``).

    Parameters
    ----------
    points : ndarray of shape (M, 2), float64, M <= 64
        Target positions, field units.
    n_disks : int
        N, >= 0.
    radius : float
        SR, field units, >= 0.
    tol : float
        Covering tolerance, field units, > 0.
    decompose : bool
        Solve clusters apart and combine them (True), or solve all points as one cluster.
    curve : ndarray of shape (n_disks + 1,), int64 or of shape (0,)
        If of length n_disks + 1, filled with the best coverage for every k <= n_disks
        and the quick exits are skipped; if empty, only the answer is computed.

    Returns
    -------
    int
        The maximum number of points covered by ``n_disks`` disks.
    """
    m = points.shape[0]
    want_curve = curve.shape[0] > 0
    if m == 0 or n_disks == 0:
        if want_curve:
            curve[:] = 0
        return 0
    if n_disks >= m and not want_curve:
        return m
    sets = candidate_sets_nb(points, radius, tol)
    if decompose:
        clusters = components_nb(sets, m)
    else:
        clusters = np.empty(1, np.uint64)
        clusters[0] = (_ONE << np.uint64(m - 1)) | ((_ONE << np.uint64(m - 1)) - _ONE)
    n_clusters = clusters.shape[0]
    # the sets of each cluster, contiguous, kept in largest-first order
    label = np.empty(sets.shape[0], np.int64)
    for s in range(sets.shape[0]):
        for c in range(n_clusters):
            if sets[s] & clusters[c] != _ZERO:
                label[s] = c
                break
    order = np.argsort(label, kind="mergesort")
    sorted_sets = sets[order]
    start = np.zeros(n_clusters + 1, np.int64)
    for s in range(sets.shape[0]):
        start[label[s] + 1] += 1
    for c in range(n_clusters):
        start[c + 1] += start[c]
    # quick exit: greedy covers every cluster within n_disks in total
    sizes = np.empty(n_clusters, np.int64)
    cover_count = 0
    scratch = np.zeros(1, np.int64)
    for c in range(n_clusters):
        sizes[c] = popcount_nb(clusters[c])
        cover_count += greedy_nb(sorted_sets[start[c] : start[c + 1]], 0, scratch)
    if cover_count <= n_disks and not want_curve:
        return m
    # knapsack over the number of disks given to each cluster
    best = np.zeros(n_disks + 1, np.int64)
    merged = np.zeros(n_disks + 1, np.int64)
    for c in range(n_clusters):
        k_max = min(n_disks, sizes[c])
        f = np.zeros(k_max + 1, np.int64)
        cluster_curve_nb(sorted_sets[start[c] : start[c + 1]], sizes[c], k_max, f)
        for j in range(n_disks + 1):
            top = best[j]
            for k in range(1, min(j, k_max) + 1):
                v = best[j - k] + f[k]
                if v > top:
                    top = v
            merged[j] = top
        best[:] = merged
    if want_curve:
        curve[:] = best
    return best[n_disks]


@jit
def reachable_nb(points, starts, reach):
    """Mask array: which points lie within ``reach`` of at least one start.

    Parameters
    ----------
    points : ndarray of shape (M, 2), float64
    starts : ndarray of shape (N, 2), float64
    reach : float
        Field units.

    Returns
    -------
    ndarray of shape (M,), bool
    """
    m = points.shape[0]
    out = np.zeros(m, np.bool_)
    reach2 = reach * reach
    for j in range(m):
        for k in range(starts.shape[0]):
            dx = points[j, 0] - starts[k, 0]
            dy = points[j, 1] - starts[k, 1]
            if dx * dx + dy * dy <= reach2:
                out[j] = True
                break
    return out


@jit
def coverage_bound_nb(positions, n_disks, radius, tol, starts, speed, out):
    """Per-step maxima of a trajectory of target positions.

    Parameters
    ----------
    positions : ndarray of shape (T, M, 2), float64, M <= 64
        Target positions at each count, field units.
    n_disks : int
    radius, tol : float
        SR and the covering tolerance, field units.
    starts : ndarray of shape (N, 2) or (0, 2), float64
        Observer start positions; if given, step t only counts the targets within
        radius + (t + 1) * speed + tol of some start.
    speed : float
        Observer speed, field units per step.
    out : ndarray of shape (T,), int64
        Output.
    """
    empty = np.zeros(0, np.int64)
    for t in range(positions.shape[0]):
        pts = positions[t]
        if starts.shape[0] > 0:
            keep = reachable_nb(pts, starts, radius + (t + 1) * speed + tol)
            pts = pts[keep]
        out[t] = max_coverage_nb(pts, n_disks, radius, tol, True, empty)
