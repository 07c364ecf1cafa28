"""Compiled k-means planners ``kmeans`` and ``kmeans-mason`` (docs/model.md §6.3, §6.4).

Twin of :func:`ctograph.controllers.kmeans.plan_kmeans_np`; parameters in
:class:`KMeansParams` (built by ``KMeans.params_record``).
"""

from typing import NamedTuple

from ctograph._kernels import inline, jit
from ctograph._kernels.nearest import nearest_one_nb


class KMeansParams(NamedTuple):
    """Parameters of ``kmeans`` and ``kmeans-mason``."""

    alpha: float  #: step toward the cluster centre, in (0, 1]
    max_iter: int  #: maximum Lloyd iterations, >= 1


def workspace(n_observers, n_targets):
    """Scratch sizes ``(n_float, n_int)`` of :func:`plan_kmeans_nb`."""
    return 4 * n_observers, 2 * n_targets + n_observers


@jit
def lloyd_nb(points, centres, max_iter, labels, sums, counts, nearest):
    """Lloyd's k-means from the given centres, in place.

    One iteration assigns every point to its nearest centre (squared
    distance; ties to the lowest centre index: ``_kernels.nearest.nearest_one_nb``,
    on a grid of the centres beyond a few hundred) and, unless the assignment is
    the same as the previous one, moves every centre to the mean of its
    points (a centre with no points stays where it is). At most ``max_iter``
    iterations; ``max_iter = 1`` is a single assignment pass and update.

    Parameters
    ----------
    points : ndarray of shape (M, 2), float64
        Points to cluster, field units.
    centres : ndarray of shape (K, 2), float64
        Initial centres; updated to the final ones.
    max_iter : int
        Maximum number of iterations, >= 1.
    labels : ndarray of shape (M,), int64
        The final assignment; written.
    sums : ndarray of shape (K, 2), float64
        Scratch.
    counts : ndarray of shape (K,), int64
        Number of points of each cluster in the final assignment; written.
    nearest : ndarray of shape (M,), int64
        Scratch.

    Returns
    -------
    int
        Number of centre updates made (<= max_iter); convergence was reached
        if it is < max_iter, or if a further assignment would change nothing.
    """
    n_points = points.shape[0]
    n_centres = centres.shape[0]
    updates = 0
    for it in range(max_iter):
        changed = it == 0
        nearest_one_nb(centres, points, nearest)
        for j in range(n_points):
            best = nearest[j]
            if labels[j] != best:
                changed = True
            labels[j] = best
        if not changed:
            break
        for k in range(n_centres):
            sums[k, 0] = 0.0
            sums[k, 1] = 0.0
            counts[k] = 0
        for j in range(n_points):
            k = labels[j]
            sums[k, 0] += points[j, 0]
            sums[k, 1] += points[j, 1]
            counts[k] += 1
        for k in range(n_centres):
            if counts[k] > 0:
                centres[k, 0] = sums[k, 0] / counts[k]
                centres[k, 1] = sums[k, 1] / counts[k]
        updates += 1
    return updates


@inline
def plan_kmeans_nb(params, work, call, key, state, graph, rules, out):
    """One planning call of ``kmeans``/``kmeans-mason``; writes (N, 2) destinations into ``out``.

    Centres start at the observers' positions; observer k's new destination
    is ``(1 - alpha) * destination_k + alpha * centre_k``, or its current
    destination if cluster k is empty.

    Arguments as every planner's (``_kernels.planner``); ``params`` a
    :class:`KMeansParams`, ``work`` at least :func:`workspace` long. Uses the
    observers' positions and destinations and the targets' positions.
    """
    alpha = params.alpha
    observers = state.observers
    destinations = state.destinations
    targets = state.target_xy
    work_f = work.f
    work_i = work.i
    n = observers.shape[0]
    m = targets.shape[0]
    centres = work_f[0 : 2 * n].reshape((n, 2))
    sums = work_f[2 * n : 4 * n].reshape((n, 2))
    labels = work_i[0:m]
    counts = work_i[m : m + n]
    nearest = work_i[m + n : 2 * m + n]
    for k in range(n):
        centres[k, 0] = observers[k, 0]
        centres[k, 1] = observers[k, 1]
    lloyd_nb(targets, centres, params.max_iter, labels, sums, counts, nearest)
    for k in range(n):
        if counts[k] > 0:
            out[k, 0] = (1.0 - alpha) * destinations[k, 0] + alpha * centres[k, 0]
            out[k, 1] = (1.0 - alpha) * destinations[k, 1] + alpha * centres[k, 1]
        else:
            out[k, 0] = destinations[k, 0]
            out[k, 1] = destinations[k, 1]
