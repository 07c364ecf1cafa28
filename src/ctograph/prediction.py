"""Where targets will be h steps ahead, exactly on the graph (docs/model.md §6.8; ``hchp``, §6.7).

A target in edge state (u, v, s) moving ``target_speed`` (RV) per step travels
exactly ``distance = RV * h`` along the graph in h steps (docs/model.md §2).
It then sits at one of finitely many points, one per sequence of branch
choices, each with the probability of its sequence: the product of 1/c over
the vertices passed, c being the number of neighbours it may pick there (all
of them with ``u_turns``, all but the one it came from otherwise, unless the
vertex has degree 1). :func:`predict` returns those points, at most
``max_paths`` per target, the most likely ones.

How the points are found (best-first search under a frontier capacity and an
expansion budget, so that the work stays bounded although the number of paths
grows exponentially) and exactly what is exact when a cap binds is described
in :mod:`ctograph._kernels.prediction`; in short:

- if nothing had to be discarded, the result is exact: every point with its
  exact probability, or, when there are more than ``max_paths``, the
  ``max_paths`` most likely (ties going to the path generated first,
  neighbours taken in CSR order), renormalised to sum to 1;
- otherwise the points are still true end points with their true path
  probabilities, renormalised; ``Prediction.exact`` says whether they are
  provably still a most-likely set, and ``Prediction.mass`` how much
  probability they held before renormalisation.

With the defaults (``max_paths=64``, frontier 512, budget 1024), on the model's
40-vertex Delaunay graph (docs/model.md §1) at RV * h = 40, the frontier and budget changed no
result in 14,400 measured predictions (300 graphs x 24 targets x both u_turns):
there the result is the exact distribution, or its exact 64 most likely points
(about 1 target in 9 has more than 64).

Points reached by different sequences at the same place (possible on graphs
with equal edge lengths) are not merged: each sequence is one point.

:func:`predict_np` and :func:`predict_states_np` are readable pure-Python twins
of the compiled kernels, with the same arguments (the records
:class:`~ctograph._kernels.state.Graph`, :class:`~ctograph._kernels.state.TargetState`,
:class:`~ctograph._kernels.prediction.Limits` and
:class:`~ctograph._kernels.prediction.Predicted`) and bit-identical results.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from ctograph._kernels.prediction import (
    EXPANSIONS_PER_SLOT,
    FRONTIER_PER_PATH,
    LEARNED,
    MIN_FRONTIER,
    ORACLE,
    UNIFORM,
    UNKNOWN_GOAL,
    Limits,
    Predicted,
    predict_states_nb,
)
from ctograph._kernels.state import TRIPS, TargetState
from ctograph.constraints import Interval, Options, check
from ctograph.graph import RoadGraph
from ctograph.traffic import slots_np

__all__ = [
    "Limits",
    "PREDICTORS",
    "Predicted",
    "Prediction",
    "default_expansions",
    "default_frontier",
    "default_limits",
    "effective_kind_np",
    "predict",
    "predict_np",
    "predict_points_np",
    "predict_states_np",
    "predict_turns_np",
    "turn_weights_np",
]

BACKENDS = ("numba", "numpy")


def default_frontier(max_paths: int) -> int:
    """Default frontier capacity: ``max(256, 8 * max_paths)`` partial paths per target."""
    return max(MIN_FRONTIER, FRONTIER_PER_PATH * max_paths)


def default_expansions(max_frontier: int) -> int:
    """Default expansion budget per target: ``2 * max_frontier``."""
    return EXPANSIONS_PER_SLOT * max_frontier


def default_limits(max_paths: int) -> Limits:
    """:class:`Limits` of ``max_paths`` points with the default frontier and budget
    (twin of ``_kernels.prediction.default_limits``)."""
    frontier = default_frontier(max_paths)
    return Limits(max_paths, frontier, default_expansions(frontier))


def empty_predicted(n_targets: int, max_paths: int) -> Predicted:
    """An uninitialised :class:`Predicted` (twin of ``_kernels.prediction.empty_predicted``)."""
    rows = n_targets * max_paths
    return Predicted(
        xy=np.empty((rows, 2)),
        prob=np.empty(rows),
        count=np.empty(n_targets, dtype=np.int64),
        prev=np.empty(rows, dtype=np.int64),
        next=np.empty(rows, dtype=np.int64),
        offset=np.empty(rows),
        mass=np.empty(n_targets),
        exact=np.empty(n_targets, dtype=np.bool_),
    )


@dataclass(frozen=True, eq=False)
class Prediction:
    """Predicted positions of M targets, at most ``max_paths`` points each.

    Target j's points are rows ``j * max_paths`` to ``j * max_paths + count[j]``
    of the per-point arrays, most likely first (:meth:`points` slices them out).
    The remaining rows of its block are padding: ``prob = 0``, ``xy = offset =
    nan``, ``prev = next = -1``, so that a vectorised expected score
    ``sum(prob * covered(xy))`` may run over all rows.

    Attributes
    ----------
    xy : ndarray of shape (M * max_paths, 2), float64
        Predicted points, field units.
    prob : ndarray of shape (M * max_paths,), float64
        Their probabilities; each target's sum to 1.
    count : ndarray of shape (M,), int64
        Number of points of each target, in [1, max_paths].
    max_paths : int
        The cap on points per target, and the row stride between targets.
    prev, next : ndarray of shape (M * max_paths,), int64
        Edge u -> v each point lies on (vertex indices).
    offset : ndarray of shape (M * max_paths,), float64
        Distance of each point from u along u -> v, in [0, length), field units.
    mass : ndarray of shape (M,), float64
        Probability the kept points held before renormalisation (1 up to
        rounding when none was left out).
    exact : ndarray of shape (M,), bool
        Whether each target's points are certainly all its end points, or a
        most-likely ``max_paths`` of them.
    distance : float
        Distance travelled along the graph, RV * h, field units.
    """

    xy: np.ndarray
    prob: np.ndarray
    count: np.ndarray
    max_paths: int
    prev: np.ndarray
    next: np.ndarray
    offset: np.ndarray
    mass: np.ndarray
    exact: np.ndarray
    distance: float

    @property
    def n_targets(self) -> int:
        return int(self.count.shape[0])

    def rows(self, j: int) -> slice:
        """Rows of target j's points in the per-point arrays."""
        if not 0 <= j < self.n_targets:
            raise IndexError(f"target {j} out of range for {self.n_targets} targets")
        base = j * self.max_paths
        return slice(base, base + int(self.count[j]))

    def points(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Target j's points, shape (count[j], 2), and their probabilities, shape (count[j],)."""
        rows = self.rows(j)
        return self.xy[rows], self.prob[rows]

    def __repr__(self) -> str:
        return (
            f"Prediction(n_targets={self.n_targets}, max_paths={self.max_paths}, "
            f"distance={self.distance:g}, points={int(self.count.sum())})"
        )


def predict(
    graph: RoadGraph,
    state,
    speed: float,
    horizon: int,
    u_turns: bool = True,
    max_paths: int = 64,
    backend: str = "numba",
    max_frontier: int | None = None,
    max_expansions: int | None = None,
) -> Prediction:
    """Predict every target's position ``horizon`` steps ahead, exactly on the graph.

    Parameters
    ----------
    graph : RoadGraph
        The road graph.
    state : TargetState
        The targets now (any object with ``prev``, ``next``, ``offset``,
        ``length`` arrays of shape (M,) will do; it is not modified).
    speed : float
        RV, distance a target travels along the graph per step, >= 0, field units.
    horizon : int
        h, number of steps ahead, >= 0.
    u_turns : bool, default True
        Whether a target may turn back at a vertex of degree > 1 (docs/model.md §2).
    max_paths : int, default 64
        Cap on points kept per target, >= 1.
    backend : {"numba", "numpy"}, default "numba"
        Compiled kernel or its pure-Python twin (same results, bit for bit).
    max_frontier : int, optional
        Cap on partial paths held at once per target, >= 1; default
        ``max(256, 8 * max_paths)``.
    max_expansions : int, optional
        Expansions per target after which each remaining partial path is followed
        along its first choices to one point, >= 0; default ``2 * max_frontier``.

    Returns
    -------
    Prediction
        Points, probabilities and edge states, ``max_paths`` rows per target.

    Raises
    ------
    ValueError
        A parameter is out of range (the message names it and what is allowed),
        or the state's arrays do not all have shape (M,).

    Notes
    -----
    Work per target is at most ``max_expansions`` expansions of
    O(degree * log(max_frontier)) each, plus ``max_paths`` walks of at most D
    edges, D being the number of vertices a path passes
    (``RV * h / shortest edge + 1`` at most). See
    :mod:`ctograph._kernels.prediction` for what is exact when a cap binds.

    Examples
    --------
    >>> import numpy as np
    >>> from ctograph.graph import from_edges
    >>> from ctograph.targets import TargetState
    >>> star = from_edges([[0, 0], [1, 0], [1, 1], [2, 0]], [[0, 1], [1, 2], [1, 3]])
    >>> one = TargetState(np.array([0]), np.array([1]), np.array([0.0]), np.array([1.0]),
    ...                   np.array([0]))
    >>> p = predict(star, one, speed=0.5, horizon=3)  # 1.5 along: 0.5 past vertex 1
    >>> xy, prob = p.points(0)
    >>> xy
    array([[0.5, 0. ],
           [1. , 0.5],
           [1.5, 0. ]])
    >>> prob
    array([0.33333333, 0.33333333, 0.33333333])
    """
    speed = check("speed", speed, Interval(float, 0.0), "RV, field units per step")
    horizon = check("horizon", horizon, Interval(int, 0), "h, steps ahead")
    u_turns = bool(check("u_turns", u_turns, _BOOLEAN))
    max_paths = check("max_paths", max_paths, Interval(int, 1), "points kept per target")
    backend = check("backend", backend, Options(BACKENDS))
    if max_frontier is None:
        max_frontier = default_frontier(max_paths)
    max_frontier = check("max_frontier", max_frontier, Interval(int, 1), "partial paths")
    if max_expansions is None:
        max_expansions = default_expansions(max_frontier)
    max_expansions = check("max_expansions", max_expansions, Interval(int, 0), "per target")
    prev, nxt, offset, length = _check_state(state)

    n = prev.shape[0]
    out = empty_predicted(n, max_paths)
    targets = TargetState(prev, nxt, offset, length, np.zeros(n, dtype=np.int64))
    limits = Limits(max_paths, max_frontier, max_expansions)
    kernel = predict_states_nb if backend == "numba" else predict_states_np
    distance = speed * horizon
    kernel(graph.csr, targets, distance, u_turns, limits, out)
    return Prediction(max_paths=max_paths, distance=distance, **out._asdict())


class _Bool:
    """A Python or NumPy bool, nothing else (``constraints.Boolean`` also takes strings)."""

    def coerce(self, value):
        if isinstance(value, bool | np.bool_):
            return bool(value)
        raise TypeError

    def contains(self, x) -> bool:
        return True

    def describe(self) -> str:
        return "True or False"


_BOOLEAN = _Bool()


def _check_state(state):
    names = ("prev", "next", "offset", "length")
    try:
        arrays = [np.asarray(getattr(state, name)) for name in names]
    except AttributeError:
        raise ValueError(
            f"state={type(state).__name__}: must have prev, next, offset, length arrays "
            "(a ctograph.targets.TargetState)"
        ) from None
    shape = arrays[0].shape
    if len(shape) != 1 or any(a.shape != shape for a in arrays):
        got = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays, strict=True))
        raise ValueError(f"state: prev, next, offset, length must all have shape (M,); got {got}")
    prev, nxt = (np.ascontiguousarray(a, dtype=np.int64) for a in arrays[:2])
    offset, length = (np.ascontiguousarray(a, dtype=np.float64) for a in arrays[2:])
    return prev, nxt, offset, length


# --------------------------------------------------------------------------------------
# Pure-Python twins of the kernels (the specification in code; slow, obvious).


@dataclass(frozen=True)
class _Path:
    """A partial path: on edge ``prev -> next`` at ``offset``, ``remaining`` still to go."""

    prev: int
    next: int
    length: float
    offset: float
    remaining: float
    prob: float
    seq: int  # creation number: ties in probability go to the earlier path
    goal: int = 0  # the trip's destination (ORACLE)
    pace: float = 1.0  # share of RV on this edge (timed predictions)

    def rank(self):
        return (-self.prob, self.seq)


def _choices(indptr, indices, prev, vertex, u_turns):
    """CSR slots a target arriving at ``vertex`` from ``prev`` may take (docs/model.md §2)."""
    slots = list(range(indptr[vertex], indptr[vertex + 1]))
    if u_turns or len(slots) == 1:
        return slots
    return [slot for slot in slots if indices[slot] != prev]


def turn_weights_np(kind, traffic, indptr, indices, u, v, goal, u_turns):
    """Twin of ``_kernels.prediction.turn_weights_nb``: (q of row v's slots, children's goal)."""
    row = np.arange(indptr[v], indptr[v + 1])
    degree = row.size
    back = indices[row] == u
    if kind == LEARNED:
        free = u_turns or degree == 1
        allowed = np.ones(degree, dtype=bool) if free else ~back
        a = int(np.flatnonzero(back)[0])
        c = traffic.counts[traffic.pair_ptr[v] + a * degree + np.arange(degree)] + traffic.prior
        total = 0.0
        for k in np.flatnonzero(allowed):  # in slot order, as the kernel adds
            total += c[k]
        return [c[k] / total if allowed[k] else 0.0 for k in range(degree)], goal
    if goal >= 0 and goal != v:
        slot = traffic.hop[goal, v]
        return [1.0 if s == slot else 0.0 for s in row], goal
    if goal == UNKNOWN_GOAL:
        choices = degree if degree == 1 else degree - 1
        return [0.0 if degree > 1 and back[k] else 1.0 / choices for k in range(degree)], goal
    return [float(traffic.fresh[s]) for s in row], UNKNOWN_GOAL


def is_timed_np(kind, traffic) -> bool:
    """Twin of ``_kernels.prediction.is_timed``."""
    if kind == ORACLE:
        return traffic.pace.shape[0] > 0
    if kind == LEARNED:
        return traffic.pace_n.shape[0] > 0
    return False


def pace_of_np(kind, traffic, slot) -> float:
    """Twin of ``_kernels.prediction.pace_of``."""
    if kind == ORACLE:
        return float(traffic.pace[slot])
    w = traffic.pace_weight
    return (w + traffic.pace_seen[slot]) / (w + traffic.pace_n[slot])


def _moved(path: _Path, timed: bool) -> float:
    """Time (as distance at RV) left after reaching the end of the path's edge."""
    remaining = path.remaining - (path.length - path.offset) / path.pace
    return max(remaining, 0.0) if timed else remaining


def _enumerate(indptr, indices, lengths, root, u_turns, limits, kind, traffic):
    """Best-first search from ``root``; returns (leaves, anything left out, exact)."""
    timed = kind != UNIFORM and is_timed_np(kind, traffic)
    max_paths, max_frontier, max_expansions = limits
    frontier = [(root.rank(), root)]  # a heap: best first
    seq = 1
    leaves = []
    expansions = 0
    discarded = False
    worst_discarded = 0.0
    while frontier and len(leaves) < max_paths:
        _, path = heapq.heappop(frontier)
        if expansions >= max_expansions:  # over budget: follow first choices to a leaf
            while path.offset + path.remaining * path.pace >= path.length:
                goal = path.goal
                if kind == UNIFORM:
                    slots = _choices(indptr, indices, path.prev, path.next, u_turns)
                    prob = path.prob / len(slots)
                    slot, choices = slots[0], len(slots)
                else:  # the most likely turn, the first among equals
                    q, goal = turn_weights_np(
                        kind, traffic, indptr, indices, path.prev, path.next, goal, u_turns
                    )
                    top = int(np.argmax(q))
                    slot, prob = indptr[path.next] + top, path.prob * q[top]
                    choices = sum(1 for x in q if x > 0.0)
                if choices > 1:
                    discarded = True
                    worst_discarded = max(worst_discarded, prob)
                remaining = _moved(path, timed)
                pace = pace_of_np(kind, traffic, slot) if timed else 1.0
                path = _Path(
                    path.next, int(indices[slot]), lengths[slot], 0.0, remaining, prob, -1, goal,
                    pace,
                )  # fmt: skip
        if not path.offset + path.remaining * path.pace >= path.length:
            leaves.append(path)  # it ends on this edge
            continue
        expansions += 1
        remaining = _moved(path, timed)
        if kind == UNIFORM:
            slots = _choices(indptr, indices, path.prev, path.next, u_turns)
            prob = path.prob / len(slots)
            weighted = [(slot, prob) for slot in slots]
            goal = path.goal
        else:
            q, goal = turn_weights_np(
                kind, traffic, indptr, indices, path.prev, path.next, path.goal, u_turns
            )
            start = indptr[path.next]
            weighted = [(start + k, path.prob * x) for k, x in enumerate(q) if x != 0.0]
        for slot, prob in weighted:
            pace = pace_of_np(kind, traffic, slot) if timed else 1.0
            child = _Path(
                path.next, int(indices[slot]), lengths[slot], 0.0, remaining, prob, seq, goal,
                pace,
            )  # fmt: skip
            heapq.heappush(frontier, (child.rank(), child))
            seq += 1
            if len(frontier) > max_frontier:  # discard the last-ranked path
                _, worst = frontier.pop(frontier.index(max(frontier)))
                heapq.heapify(frontier)
                discarded = True
                worst_discarded = max(worst_discarded, worst.prob)
    leaves.sort(key=lambda leaf: -leaf.prob)  # stable; only walked leaves can be out of order
    # the most likely partial path not followed to its end, discarded or still waiting
    bound = max([worst_discarded] + [path.prob for _, path in frontier])
    left_out = discarded or bool(frontier)
    exact = not left_out or (len(leaves) == max_paths and bound <= leaves[-1].prob)
    return leaves, left_out, exact


#: Predictors of ``hchp`` and ``greedy-predictive`` (their ``predictor`` parameter), by name.
PREDICTORS = {"uniform": UNIFORM, "learned": LEARNED, "oracle": ORACLE}


def effective_kind_np(predictor: int, traffic) -> int:
    """Twin of ``_kernels.prediction.effective_kind``."""
    if traffic is None:
        return UNIFORM
    if predictor == ORACLE and traffic.motion != TRIPS:
        return UNIFORM
    if predictor == LEARNED and traffic.counts.shape[0] == 0:
        return UNIFORM
    return predictor


def predict_states_np(graph, targets, distance, u_turns, limits, out):
    """Pure-Python twin of ``_kernels.prediction.predict_states_nb``: same arguments and output."""
    predict_turns_np(graph, targets, distance, u_turns, limits, out, UNIFORM, None, 0)


def predict_turns_np(graph, targets, distance, u_turns, limits, out, kind, traffic, j0):
    """Pure-Python twin of ``_kernels.prediction.predict_turns_nb``: same arguments and output."""
    xy, indptr, indices, lengths = graph.xy, graph.indptr, graph.indices, graph.lengths
    max_paths = limits.max_paths
    for j in range(targets.prev.shape[0]):
        goal = int(traffic.goal[j0 + j]) if kind == ORACLE else 0
        pace = 1.0
        if kind != UNIFORM and is_timed_np(kind, traffic):
            slot = slots_np(graph, targets.prev[j : j + 1], targets.next[j : j + 1])[0]
            pace = pace_of_np(kind, traffic, slot)
        root = _Path(
            int(targets.prev[j]), int(targets.next[j]), targets.length[j], targets.offset[j],
            distance, 1.0, 0, goal, pace,
        )  # fmt: skip
        leaves, left_out, exact = _enumerate(
            indptr, indices, lengths, root, u_turns, limits, kind, traffic
        )
        probs = [leaf.prob for leaf in leaves]
        mass = 0.0
        for p in probs:  # in order, as the kernel does
            mass += p
        if left_out:
            probs = [p / mass for p in probs] if mass > 0.0 else [1.0 / len(leaves)] * len(leaves)
        base = j * max_paths
        for k, (leaf, p) in enumerate(zip(leaves, probs, strict=True)):
            s = leaf.offset + leaf.remaining * leaf.pace
            f = s / leaf.length
            a, b = xy[leaf.prev], xy[leaf.next]
            out.xy[base + k] = (a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f)
            out.prob[base + k] = p
            out.prev[base + k] = leaf.prev
            out.next[base + k] = leaf.next
            out.offset[base + k] = s
        pad = slice(base + len(leaves), base + max_paths)
        out.xy[pad] = np.nan
        out.prob[pad] = 0.0
        out.prev[pad] = -1
        out.next[pad] = -1
        out.offset[pad] = np.nan
        out.count[j] = len(leaves)
        out.mass[j] = mass
        out.exact[j] = exact


def predict_np(graph, targets, distance, u_turns, max_paths, out_xy, out_prob, out_count):
    """Pure-Python twin of ``_kernels.prediction.predict_nb``: same arguments, same output.

    Uses the default frontier capacity and expansion budget (:func:`default_limits`).
    """
    predict_points_np(
        graph, targets, distance, u_turns, max_paths, out_xy, out_prob, out_count, UNIFORM, None
    )


def predict_points_np(
    graph, targets, distance, u_turns, max_paths, out_xy, out_prob, out_count, kind, traffic
):  # fmt: skip
    """:func:`predict_np` with a predictor: ``kind`` and ``traffic`` as in
    ``_kernels.prediction.predict_turns_nb`` (the padded rows of which
    ``predict_packed_turns_nb``'s blocks are the packed copy)."""
    n = targets.prev.shape[0]
    scratch = empty_predicted(n, max_paths)
    out = scratch._replace(xy=out_xy, prob=out_prob, count=out_count)
    limits = default_limits(max_paths)
    predict_turns_np(graph, targets, distance, u_turns, limits, out, kind, traffic, 0)
