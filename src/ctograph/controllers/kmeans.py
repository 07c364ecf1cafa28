"""The k-means controllers ``kmeans`` and ``kmeans-mason`` (docs/model.md §6.3, §6.4).

``kmeans`` (Luke et al. 2005): Lloyd's k-means on the current target
positions with K = N clusters, centre k starting at observer k's position,
iterated until the assignment no longer changes (at most ``max_iter``
iterations). Observer k then heads to ``(1 - alpha) * old destination +
alpha * centre k``; an observer whose cluster is empty keeps its destination.
Assignment ties go to the lowest centre index.

``kmeans-mason``: the same with one assignment pass (``max_iter = 1``: the
centres become the means of that one assignment) and ``alpha = 0.25``, as in
MASON's ``sim.app.cto`` demo.

:func:`lloyd_np` and :func:`plan_kmeans_np` are the readable NumPy twins of
``_kernels.kmeans.lloyd_nb`` and ``plan_kmeans_nb`` (bit-identical results).
"""

from __future__ import annotations

import numpy as np

from ctograph._kernels import kmeans as kernels
from ctograph.constraints import Interval
from ctograph.controllers.base import Param, register
from ctograph.controllers.compiled import CompiledController

__all__ = ["KMeans", "KMeansMason", "lloyd_np", "plan_kmeans_np"]

_ALPHA = Interval(float, 0.0, 1.0, low_open=True)
_MAX_ITER = Interval(int, 1, 1_000_000, why="at most 10^6 iterations")


@register
class KMeans(CompiledController):
    """Lloyd's k-means on the targets, centres initialised at the observers (Luke et al. 2005).

    Parameters
    ----------
    alpha : float, default 1.0
        Step toward the cluster centre, in (0, 1]: the new destination is
        ``(1 - alpha) * old + alpha * centre``.
    max_iter : int, default 100
        Maximum number of Lloyd iterations, >= 1.
    """

    name = "kmeans"
    summary = "Lloyd's k-means on the targets, one cluster per observer (Luke et al. 2005)"
    PARAMS = {
        "alpha": Param(1.0, _ALPHA, "step toward the cluster centre, in (0, 1], dimensionless"),
        "max_iter": Param(100, _MAX_ITER, "maximum Lloyd iterations per update, >= 1"),
    }

    Params = kernels.KMeansParams
    kernel = kernels.plan_kmeans_nb

    @staticmethod
    def twin(params, work, call, key, state, graph, rules, out):
        plan_kmeans_np(params, state.observers, state.destinations, state.target_xy, out)

    def params_record(self, scenario) -> kernels.KMeansParams:
        return kernels.KMeansParams(float(self.params["alpha"]), int(self.params["max_iter"]))

    def workspace(self, scenario) -> tuple[int, int]:
        return kernels.workspace(scenario.n_observers, scenario.n_targets)


@register
class KMeansMason(KMeans):
    """One k-means assignment pass and a quarter step toward the means (MASON ``sim.app.cto``)."""

    name = "kmeans-mason"
    summary = "one k-means pass, alpha 0.25 (MASON's sim.app.cto demo)"
    PARAMS = {
        "alpha": Param(0.25, _ALPHA, "step toward the cluster centre, in (0, 1], dimensionless"),
        "max_iter": Param(1, _MAX_ITER, "Lloyd iterations per update, >= 1 (MASON: one pass)"),
    }


def assign_np(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Nearest centre of each point, ties to the lowest index.

    Parameters
    ----------
    points : ndarray of shape (M, 2), float64
    centres : ndarray of shape (K, 2), float64

    Returns
    -------
    ndarray of shape (M,), int64
    """
    dx = points[:, None, 0] - centres[None, :, 0]
    dy = points[:, None, 1] - centres[None, :, 1]
    return np.argmin(dx * dx + dy * dy, axis=1).astype(np.int64)


def lloyd_np(points: np.ndarray, centres: np.ndarray, max_iter: int):
    """Lloyd's k-means, NumPy twin of ``_kernels.kmeans.lloyd_nb``.

    Parameters
    ----------
    points : ndarray of shape (M, 2), float64
        Points to cluster, field units.
    centres : ndarray of shape (K, 2), float64
        Initial centres (not modified).
    max_iter : int
        Maximum number of iterations, >= 1.

    Returns
    -------
    centres : ndarray of shape (K, 2), float64
        Final centres; a cluster that is empty keeps its previous centre.
    labels : ndarray of shape (M,), int64
        Final assignment.
    counts : ndarray of shape (K,), int64
        Points per cluster.
    updates : int
        Number of centre updates made.
    """
    centres = np.array(centres, dtype=np.float64)
    k = centres.shape[0]
    labels = None
    counts = np.zeros(k, dtype=np.int64)
    updates = 0
    for _ in range(max_iter):
        new = assign_np(points, centres)
        if labels is not None and np.array_equal(new, labels):
            break
        labels = new
        # bincount adds in point order: the same sums as the kernel's loop
        counts = np.bincount(labels, minlength=k)
        sx = np.bincount(labels, weights=points[:, 0], minlength=k)
        sy = np.bincount(labels, weights=points[:, 1], minlength=k)
        full = counts > 0
        centres[full, 0] = sx[full] / counts[full]
        centres[full, 1] = sy[full] / counts[full]
        updates += 1
    return centres, labels, counts, updates


def plan_kmeans_np(params, observers, destinations, targets, out) -> None:
    """NumPy twin of ``_kernels.kmeans.plan_kmeans_nb``: writes (N, 2) destinations into ``out``.

    ``params`` is a ``KMeansParams``; ``observers``, ``destinations`` (N, 2) and
    ``targets`` (M, 2) are positions, field units.
    """
    alpha = params.alpha
    centres, _, counts, _ = lloyd_np(targets, observers, params.max_iter)
    moved = (1.0 - alpha) * destinations + alpha * centres
    out[:] = np.where((counts > 0)[:, None], moved, destinations)
