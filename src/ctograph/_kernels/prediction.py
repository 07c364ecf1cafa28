"""Compiled h-step prediction of target positions on the graph (docs/model.md §6.8).

Twins: ``prediction.predict_states_np`` and ``prediction.predict_np``.

A target in edge state (u, v, s) that travels exactly ``distance`` along the
graph ends at one of finitely many points, one per sequence of branch choices
("leaf"), with the probability of that sequence: the product of 1/c over the
vertices it passes, c being the number of choices there (docs/model.md §2
and §6.8). The kernels enumerate the leaves best-first. The frontier holds partial
paths ranked by (probability descending, creation number ascending); the first
one is taken out; if it ends on its current edge it is a leaf and is written
out, otherwise it passes its vertex and creates one child per choice, in CSR
neighbour order. A child is never more likely than its parent, so leaves come
out in non-increasing probability, and the search stops after ``max_paths``.

Two common cases skip the frontier and write what the search would: a target
that ends on its own edge (one point of probability 1), and, under uniform
turns, one whose every turn at its next vertex ends on the next edge (the
root's children in CSR order, as likely as each other, so taken out in the
order they were created). On the base world these are 74 % and 21 % of the
searches of a ``greedy-predictive`` plan.

Two caps keep the work bounded however many leaves there are (the count grows
exponentially with the number of vertices passed):

- ``max_frontier``: the frontier holds at most this many partial paths; a new
  child arriving at a full frontier discards the last-ranked of the frontier
  and the child (the least likely, the later created among equals);
- ``max_expansions``: after this many expansions, each partial path taken out
  is no longer branched but followed along its first allowed choice (CSR
  order) at every vertex to a single leaf, and the other choices are discarded.

The frontier is kept in one of two ways, which take out and discard the same
paths (the rank is a strict total order), so give the same points bit for bit:
up to ``SORTED_FRONTIER`` paths, a run sorted by rank, the best at one end and
the last-ranked at the other, into which a child is inserted; beyond, a
min-max heap. A search takes out the best path and adds its children, which
rank low, so the run mostly moves a few entries at its low end; under uniform
turns a vertex's children rank one right after another and go in as one block
(the run moved once for them all, the same discards as one at a time). An
insertion is O(max_frontier) at worst, against O(log max_frontier) for the
heap, which is faster beyond.

So the work per target is at most ``max_expansions`` expansions of O(degree *
log(max_frontier)) each (in the sorted run O(degree * max_frontier), or O(degree +
max_frontier) under uniform turns), plus
``max_paths`` walks of at most D edges, D being
the number of vertices a path passes (``distance / shortest edge`` + 1 at most).

What is exact:

- if nothing was discarded, the result is exact: every leaf with its exact
  path probability when there are at most ``max_paths``; otherwise the
  ``max_paths`` most likely leaves (ties to the path created first), their
  probabilities renormalised to sum to 1;
- if something was discarded, every point returned is still a true leaf with
  its true path probability before renormalisation, but leaves under the
  discarded paths are missing, so the set kept may not be the most likely one.
  ``exact`` is set when it provably still is: ``max_paths`` leaves were
  kept and no partial path left out (discarded or waiting) was more likely
  than the least likely leaf kept;
- ``mass`` is the probability of the kept leaves before renormalisation.
  Probabilities are renormalised (divided by it) whenever anything was left
  out, and are the exact products otherwise.

Points reached by different sequences at the same place are not merged.

The arithmetic along an edge mirrors ``_kernels.targets.advance_nb``
(``offset + remaining >= length`` reaches the vertex, ``remaining -= length -
offset``), so a one-step prediction reproduces the motion kernel's end states
bit for bit. Points are computed as in ``positions_nb``.

What travels together is one record: the road graph is a
:class:`~ctograph._kernels.state.Graph`, the targets a
:class:`~ctograph._kernels.state.TargetState`, the three caps a
:class:`Limits` and the per-point and per-target results a
:class:`Predicted`.
"""

from typing import NamedTuple

import numpy as np

from ctograph._kernels import jit, leaf
from ctograph._kernels.state import TRIPS, TargetState
from ctograph._kernels.traffic import no_traffic_nb, slot_of_nb

#: Default frontier capacity: ``max(MIN_FRONTIER, FRONTIER_PER_PATH * max_paths)``.
FRONTIER_PER_PATH = 8
MIN_FRONTIER = 256
#: Default expansion budget: ``EXPANSIONS_PER_SLOT * max_frontier``.
EXPANSIONS_PER_SLOT = 2
#: Largest frontier kept as a sorted run (beyond it, a min-max heap). Measured on the
#: recorded plans of the base world and of N 100, M 1,000, V 5,000 (the prediction of a
#: greedy-predictive plan, sorted run against heap, bit-identical): x1.2-1.4 and x4.0-4.3
#: at 256 paths (max_paths <= 32), x1.17 and x3.0 at 512, x1.05 and x2.6 at 1,024,
#: x0.7 and x1.75 at 2,048, x0.5 and x0.7 at 4,096.
SORTED_FRONTIER = 1024


class Limits(NamedTuple):
    """The caps of the search, per target (all passed by value: no arrays)."""

    max_paths: int  #: points kept per target, >= 1 (and the row stride of :class:`Predicted`)
    max_frontier: int  #: partial paths held at once, >= 1
    max_expansions: int  #: expansions before paths are followed to a single leaf, >= 0


class Predicted(NamedTuple):
    """Where :func:`predict_states_nb` writes the prediction of M targets.

    Target j's points are rows ``j * max_paths`` to ``j * max_paths +
    count[j]`` of the per-point arrays, most likely first; the unused rows of
    its block are padding (``prob = 0``, ``xy = offset = nan``, ``prev = next
    = -1``).
    """

    xy: np.ndarray  #: (M * max_paths, 2) float64, predicted points, field units
    prob: np.ndarray  #: (M * max_paths,) float64, their probabilities, summing to 1 per target
    count: np.ndarray  #: (M,) int64, points of each target, in [1, max_paths]
    prev: np.ndarray  #: (M * max_paths,) int64, from-vertex u of each point's edge
    next: np.ndarray  #: (M * max_paths,) int64, to-vertex v
    offset: np.ndarray  #: (M * max_paths,) float64, distance from u along u -> v, field units
    mass: np.ndarray  #: (M,) float64, kept probability before renormalisation
    exact: np.ndarray  #: (M,) bool, whether the kept points are certainly a most-likely set


class Frontier(NamedTuple):
    """Workspace of the search (:func:`frontier_nb`): node slots of partial paths (the
    ``n_*`` arrays, ``max_frontier`` each), the run or heap ``order``, the ``free`` list,
    and ``q``, room for one vertex's turn weights. Allocated once and reused for every
    target, and by a caller that predicts several distances, for every call."""

    order: np.ndarray  #: int64, the sorted run (3 max_frontier + 3) or the heap (max_frontier)
    free: np.ndarray  #: int64, released slots
    n_prev: np.ndarray  #: int64, a partial path's edge u -> v: u
    n_next: np.ndarray  #: int64, v
    n_len: np.ndarray  #: float64, the edge's length, field units
    n_off: np.ndarray  #: float64, offset from u, field units
    n_rem: np.ndarray  #: float64, distance still to travel, field units
    n_prob: np.ndarray  #: float64, probability
    n_seq: np.ndarray  #: int64, creation sequence (ties)
    n_goal: np.ndarray  #: int64, ORACLE: the trip's goal
    n_pace: np.ndarray  #: float64, pace on the edge
    q: np.ndarray  #: float64, turn weights at one vertex (empty under UNIFORM)


#: Predictors (docs/traffic.md): how a predicted path turns at a vertex.
#: UNIFORM: every allowed turn alike (the random walk's true model: the paper's prediction);
#: LEARNED: Dirichlet posterior of the turns seen per (vertex, arriving edge)
#: (``Traffic.counts``, prior ``Traffic.prior`` per turn the ``u_turns`` rule allows);
#: ORACLE: the true model: UNIFORM for a random walk; for trips, each target's route to its
#: destination, then a fresh trip's first turn (``Traffic.fresh``), then uniform turns
#: without turning back (the destination drawn there is not known).
UNIFORM = 0
LEARNED = 1
ORACLE = 2
#: Goal of a predicted path past a destination: a trip whose destination is not known.
UNKNOWN_GOAL = -2


@jit
def effective_kind(predictor, traffic):
    """The prediction kind a predictor makes of this traffic: ORACLE of a random walk (and
    LEARNED with no counts, outside a simulation) is UNIFORM."""
    if predictor == ORACLE and traffic.motion != TRIPS:
        return UNIFORM
    if predictor == LEARNED and traffic.counts.shape[0] == 0:
        return UNIFORM
    return predictor


@jit
def turn_weights_nb(kind, traffic, indptr, indices, u, v, goal, u_turns, q):
    """Probabilities ``q[k]`` of leaving ``v`` (reached from ``u``) by its k-th CSR slot.

    For ``kind`` LEARNED or ORACLE (UNIFORM is computed by the caller as
    before, by division). ``goal`` is the path's trip destination (ORACLE).
    Returns the goal of the children. Disallowed turns get 0.
    """
    start = indptr[v]
    degree = indptr[v + 1] - start
    if kind == LEARNED:
        free = u_turns or degree == 1  # the road rule is known; only the weights are learned
        a = 0
        while indices[start + a] != u:
            a += 1
        row = traffic.pair_ptr[v] + a * degree
        prior = traffic.prior
        total = 0.0
        for k in range(degree):
            if free or indices[start + k] != u:
                total += traffic.counts[row + k] + prior
        for k in range(degree):
            if free or indices[start + k] != u:
                q[k] = (traffic.counts[row + k] + prior) / total
            else:
                q[k] = 0.0
        return goal
    # ORACLE on trips
    if goal >= 0 and goal != v:
        slot = traffic.hop[goal, v]
        for k in range(degree):
            q[k] = 1.0 if start + k == slot else 0.0
        return goal
    if goal == UNKNOWN_GOAL:
        choices = degree if degree == 1 else degree - 1
        for k in range(degree):
            q[k] = 0.0 if degree > 1 and indices[start + k] == u else 1.0 / choices
        return goal
    for k in range(degree):  # a fresh trip starts here
        q[k] = traffic.fresh[start + k]
    return UNKNOWN_GOAL


@jit
def is_timed(kind, traffic):
    """Whether ``kind`` predicts with road speeds: ORACLE knowing ``Traffic.pace``, LEARNED
    estimating them (``Traffic.pace_n``). Otherwise every road is driven at RV."""
    if kind == ORACLE:
        return traffic.pace.shape[0] > 0
    if kind == LEARNED:
        return traffic.pace_n.shape[0] > 0
    return False


@jit
def pace_of(kind, traffic, slot):
    """The pace (share of RV) a timed prediction of ``kind`` gives CSR ``slot``: the true
    one (ORACLE), or the posterior mean ``(w + seen) / (w + n)`` of the prior pace 1 with
    pseudo-count w = ``Traffic.pace_weight`` (LEARNED)."""
    if kind == ORACLE:
        return traffic.pace[slot]
    w = traffic.pace_weight
    return (w + traffic.pace_seen[slot]) / (w + traffic.pace_n[slot])


@jit
def default_frontier(max_paths):
    """Default frontier capacity for ``max_paths`` kept points: ``max(256, 8 * max_paths)``."""
    return max(MIN_FRONTIER, FRONTIER_PER_PATH * max_paths)


@jit
def default_expansions(max_frontier):
    """Default expansion budget for a frontier of ``max_frontier``: ``2 * max_frontier``."""
    return EXPANSIONS_PER_SLOT * max_frontier


@jit
def default_limits(max_paths):
    """:class:`Limits` of ``max_paths`` points with the default frontier and budget."""
    frontier = default_frontier(max_paths)
    return Limits(max_paths, frontier, default_expansions(frontier))


@jit
def empty_predicted(n_targets, max_paths):
    """An uninitialised :class:`Predicted` for ``n_targets`` targets of ``max_paths`` rows each."""
    rows = n_targets * max_paths
    return Predicted(
        np.empty((rows, 2), dtype=np.float64),
        np.empty(rows, dtype=np.float64),
        np.empty(n_targets, dtype=np.int64),
        np.empty(rows, dtype=np.int64),
        np.empty(rows, dtype=np.int64),
        np.empty(rows, dtype=np.float64),
        np.empty(n_targets, dtype=np.float64),
        np.empty(n_targets, dtype=np.bool_),
    )


@jit
def _before(prob_a, seq_a, prob_b, seq_b):
    """Whether partial path a ranks before b: more likely, or as likely and created earlier."""
    return prob_a > prob_b or (prob_a == prob_b and seq_a < seq_b)


# The frontier is a min-max heap of node slots (Atkinson et al., 1986) under the rank
# order of _before: on even levels (the root's) each node ranks after every node below it,
# on odd levels before. The last-ranked path is the root, the best one of the root's
# children; both are taken out in O(log F), and a path is added in O(log F). The rank is
# a strict total order (creation numbers are unique), so which path is taken out first or
# discarded is the same whatever the heap's layout.


@jit
def _outranks(a, b, prob, seq, best_level):
    """Whether node a belongs above node b on a level: ranks before it on a best (odd)
    level, after it on a worst (even) level."""
    if best_level:
        return _before(prob[a], seq[a], prob[b], seq[b])
    return _before(prob[b], seq[b], prob[a], seq[a])


@jit
def _best_level(i):
    """Whether heap index i is on an odd (best-first) level."""
    level = 0
    i += 1
    while i > 1:
        i >>= 1
        level += 1
    return level % 2 == 1


@jit
def _push(heap, size, node, prob, seq):
    """Add ``node`` to a min-max heap of ``size`` entries (the caller then increments size)."""
    i = size
    if i > 0:
        best = _best_level(i)
        parent = (i - 1) >> 1
        if _outranks(node, heap[parent], prob, seq, not best):
            heap[i] = heap[parent]
            i = parent
            best = not best
        while i > 2:  # up the levels of its own kind
            grand = (((i - 1) >> 1) - 1) >> 1
            if not _outranks(node, heap[grand], prob, seq, best):
                break
            heap[i] = heap[grand]
            i = grand
    heap[i] = node


@jit
def _trickle_down(heap, size, i, prob, seq):
    """Restore the heap below index i after ``heap[i]`` was replaced."""
    best = _best_level(i)
    node = heap[i]
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        m = child  # the entry that belongs highest among the children and grandchildren
        if child + 1 < size and _outranks(heap[child + 1], heap[m], prob, seq, best):
            m = child + 1
        grand = 2 * child + 1
        for k in range(grand, min(grand + 4, size)):
            if _outranks(heap[k], heap[m], prob, seq, best):
                m = k
        if not _outranks(heap[m], node, prob, seq, best):
            break
        heap[i] = heap[m]
        i = m
        if m < grand:  # a child: one level down, nothing below it can belong above node
            break
        parent = (m - 1) >> 1  # a grandchild: node may belong above m's parent (other kind)
        if _outranks(node, heap[parent], prob, seq, not best):
            other = heap[parent]
            heap[parent] = node
            node = other
    heap[i] = node


@jit
def _best_at(heap, size, prob, seq):
    """Index of the best-ranked node of a non-empty min-max heap."""
    if size == 1:
        return 0
    if size > 2 and _outranks(heap[2], heap[1], prob, seq, True):
        return 2
    return 1


@jit
def _take(heap, size, i, prob, seq):
    """Take out the node at index i (the root or the best), returning it; the caller then
    decrements size."""
    node = heap[i]
    last = size - 1
    if i < last:
        heap[i] = heap[last]
        _trickle_down(heap, last, i, prob, seq)
    return node


# The sorted run: ``order[lo:hi]`` holds the frontier's node slots worst-first (ascending
# rank), in an array of 3 * max_frontier + 3 entries, so that there is room to insert at
# either end; the best path is order[hi - 1], the last-ranked order[lo].


@jit
def _rank_position(order, lo, hi, prob, p):
    """Where a path of probability ``p`` created after every path of ``order[lo:hi]``
    goes: the first index whose path is at least as likely (it ranks after those).

    The search starts from the least likely end, in steps 1, 2, 4, ..., then halves
    the last step: a new child is rarely more likely than many paths of the frontier
    (on N 100, M 1,000, V 5,000 over half go below every path, about two thirds within
    two places of it), so this takes 1-3 probes where halving the whole run of about
    220 paths took 8, each a chain of two dependent loads."""
    if lo == hi or prob[order[lo]] >= p:
        return lo
    below = lo  # the path here is less likely than p
    step = 1
    top = hi
    while below + step < hi:
        if prob[order[below + step]] >= p:
            top = below + step
            break
        below += step
        step *= 2
    lo = below + 1
    hi = top
    while lo < hi:
        mid = (lo + hi) >> 1
        if prob[order[mid]] < p:
            lo = mid + 1
        else:
            hi = mid
    return lo


@jit
def _make_room(order, lo, hi, pos, n):
    """Room for ``n`` entries before ``order[pos]`` in the run ``order[lo:hi]``, moving its
    shorter side; returns the new (lo, hi) and the index of the last of the ``n`` free
    places (the first node of a block goes there, each next one place lower)."""
    cap = order.shape[0]
    down = pos - lo <= hi - pos
    if (down and lo < n) or (not down and hi + n > cap):
        # no room on that side: centre the run (its array is over 3 times its length)
        shift = (cap - (hi - lo)) // 2 - lo
        if shift > 0:
            for i in range(hi - 1, lo - 1, -1):
                order[i + shift] = order[i]
        else:
            for i in range(lo, hi):
                order[i + shift] = order[i]
        lo += shift
        hi += shift
        pos += shift
    if down:
        for i in range(lo, pos):
            order[i - n] = order[i]
        return lo - n, hi, pos - 1
    for i in range(hi - 1, pos - 1, -1):
        order[i + n] = order[i]
    return lo, hi + n, pos + n - 1


@jit
def _place(order, lo, hi, pos, node):
    """Insert ``node`` before ``order[pos]`` in the run ``order[lo:hi]``, moving its
    shorter side; returns the new (lo, hi) and the index the node landed at."""
    lo, hi, at = _make_room(order, lo, hi, pos, 1)
    order[at] = node
    return lo, hi, at


@jit
def _first_choice(indptr, indices, prev, vertex, u_turns):
    """CSR slot of the first allowed neighbour of ``vertex`` (coming from ``prev``), and
    the number of allowed neighbours."""
    start = indptr[vertex]
    degree = indptr[vertex + 1] - start
    if u_turns or degree == 1:
        return start, degree
    if indices[start] == prev:
        return start + 1, degree - 1
    return start, degree - 1


@jit
def _write_point(xy, u, v, edge_length, s, p, k, out_xy, out_prob, out_prev, out_next, out_offset):
    """Write the point at ``s`` along edge u -> v, with probability ``p``, into row ``k``."""
    f = s / edge_length
    out_xy[k, 0] = xy[u, 0] + (xy[v, 0] - xy[u, 0]) * f
    out_xy[k, 1] = xy[u, 1] + (xy[v, 1] - xy[u, 1]) * f
    out_prev[k] = u
    out_next[k] = v
    out_offset[k] = s
    out_prob[k] = p


@jit
def _sort_points(base, count, out):
    """Stable insertion sort of rows ``base .. base + count`` of ``out`` by probability,
    descending."""
    out_xy = out.xy
    out_prob = out.prob
    out_prev = out.prev
    out_next = out.next
    out_offset = out.offset
    for i in range(base + 1, base + count):
        k = i
        while k > base and out_prob[k - 1] < out_prob[k]:
            for col in range(2):
                out_xy[k - 1, col], out_xy[k, col] = out_xy[k, col], out_xy[k - 1, col]
            out_prob[k - 1], out_prob[k] = out_prob[k], out_prob[k - 1]
            out_prev[k - 1], out_prev[k] = out_prev[k], out_prev[k - 1]
            out_next[k - 1], out_next[k] = out_next[k], out_next[k - 1]
            out_offset[k - 1], out_offset[k] = out_offset[k], out_offset[k - 1]
            k -= 1


@jit
def _one_turn_nb(graph, targets, j, distance, u_turns, limits, out):
    """Under uniform turns, target j's points if it passes one vertex and every turn there
    ends on its next edge, and there are at most ``max_paths`` turns and room for them all
    in the frontier; then returns their number, else 0 and writes nothing.

    They are what the search gives: the root's children, in CSR order (equally likely, so
    taken out in the order they were created), none discarded, none renormalised.
    """
    indptr = graph.indptr
    indices = graph.indices
    lengths = graph.lengths
    u = targets.prev[j]
    v = targets.next[j]
    remaining = distance - (targets.length[j] - targets.offset[j])  # the search's, at pace 1
    start = indptr[v]
    degree = indptr[v + 1] - start
    any_turn = u_turns or degree == 1
    choices = degree if any_turn else degree - 1
    if choices > limits.max_paths or choices > limits.max_frontier:
        return 0
    for slot in range(start, start + degree):
        if (any_turn or indices[slot] != u) and remaining >= lengths[slot]:
            return 0
    p = 1.0 / choices
    base = j * limits.max_paths
    count = 0
    mass = 0.0
    for slot in range(start, start + degree):
        w = indices[slot]
        if not any_turn and w == u:
            continue
        _write_point(
            graph.xy, v, w, lengths[slot], remaining, p, base + count, out.xy,
            out.prob, out.prev, out.next, out.offset,
        )  # fmt: skip
        count += 1
        mass += p  # the rows written, summed in order (a loop over out.prob after this one
        # kept the reference counts of the records' arrays, atomic operations, at each call)
    out.count[j] = count
    out.mass[j] = mass
    out.exact[j] = True
    return count


@jit
def _pad(out, lo, hi):
    """Fill rows ``lo .. hi`` of ``out`` as unused: ``prob = 0``, ``xy = offset = nan``,
    ``prev = next = -1``."""
    for k in range(lo, hi):
        out.xy[k, 0] = np.nan
        out.xy[k, 1] = np.nan
        out.prob[k] = 0.0
        out.prev[k] = -1
        out.next[k] = -1
        out.offset[k] = np.nan


@jit
def predict_states_nb(graph, targets, distance, u_turns, limits, out):
    """Predicted points under uniform turns: :func:`predict_turns_nb` with ``UNIFORM``."""
    predict_turns_nb(graph, targets, distance, u_turns, limits, out, UNIFORM, no_traffic_nb(), 0)


@jit
def frontier_nb(limits, kind, indptr):
    """A :class:`Frontier` for ``limits`` (and, unless ``kind`` is UNIFORM, room for the
    turn weights of the widest vertex of the graph whose CSR offsets are ``indptr``)."""
    max_frontier = limits.max_frontier
    sorted_run = max_frontier <= SORTED_FRONTIER
    widest = 0
    if kind != UNIFORM:
        widest = 1
        for vertex in range(indptr.shape[0] - 1):
            widest = max(widest, indptr[vertex + 1] - indptr[vertex])
    return Frontier(
        np.empty(3 * max_frontier + 3 if sorted_run else max_frontier, dtype=np.int64),
        np.empty(max_frontier, dtype=np.int64),
        np.empty(max_frontier, dtype=np.int64),
        np.empty(max_frontier, dtype=np.int64),
        np.empty(max_frontier, dtype=np.float64),
        np.empty(max_frontier, dtype=np.float64),
        np.empty(max_frontier, dtype=np.float64),
        np.empty(max_frontier, dtype=np.float64),
        np.empty(max_frontier, dtype=np.int64),
        np.empty(max_frontier, dtype=np.int64),
        np.empty(max_frontier, dtype=np.float64),
        np.empty(widest, dtype=np.float64),
    )


@jit
def predict_turns_nb(graph, targets, distance, u_turns, limits, out, kind, traffic, j0):
    """Predicted points, their edge states and diagnostics, for M targets.

    Target j's results occupy rows ``j * max_paths`` to ``j * max_paths +
    out.count[j]`` of the per-point outputs, most likely first; the unused rows
    of its block are filled with ``prob = 0``, ``xy = offset = nan`` and
    ``prev = next = -1``. Input is assumed valid (see ``prediction.predict``).
    The arguments are those of :func:`predict_turns_into_nb`, which makes the
    search in a workspace of its own here.
    """
    work = frontier_nb(limits, kind, graph.indptr)
    predict_turns_into_nb(
        graph, targets, distance, u_turns, limits, out, kind, traffic, j0, work, True
    )


@leaf
def predict_turns_into_nb(
    graph, targets, distance, u_turns, limits, out, kind, traffic, j0, work, pad,
):  # fmt: skip
    """:func:`predict_turns_nb` in a given workspace; ``pad`` whether to fill the unused rows.

    A caller that predicts several distances (``_kernels.greedy.collect_points_nb``, one
    per sample block) allocates ``work`` (:func:`frontier_nb`) once, and one that reads
    only each target's ``count`` rows leaves the padding out: at the base configuration
    those were a third of a plan's prediction.

    Parameters
    ----------
    graph : Graph
        The road graph in CSR form (:class:`ctograph._kernels.state.Graph`).
    targets : TargetState
        The M targets' edge states u -> v at offset s (``prev``, ``next``,
        ``offset``, ``length``; ``decisions`` is not read).
    distance : float
        Distance every target travels, >= 0, field units (RV * h); on roads with
        speeds (ORACLE with ``Traffic.pace``, LEARNED with ``Traffic.pace_n``) the
        time budget of h steps, as distance at RV: on the edge of slot e a path
        covers ``pace_e`` of it (:func:`pace_of`), the arithmetic of
        ``_kernels.traffic.cross_trip_timed_nb``.
    u_turns : bool
        Whether a target may turn back at a vertex of degree > 1.
    limits : Limits
        ``max_paths`` (>= 1) points kept per target, ``max_frontier`` (>= 1)
        partial paths held at once, ``max_expansions`` (>= 0) expansions per
        target after which each partial path taken out is followed along its
        first allowed choices to a single leaf.
    out : Predicted
        Written: arrays of ``M * max_paths`` rows per point and M per target
        (see :class:`Predicted` for shapes and units).
    kind : int
        UNIFORM, LEARNED or ORACLE (see :func:`effective_kind`): how paths turn.
        UNIFORM is the paper's prediction, bit for bit; the others weigh each
        turn by :func:`turn_weights_nb`, skip turns of probability 0, and
        follow the most likely turn (the first among equals) once over budget.
    traffic : Traffic
        The run's traffic record (read for LEARNED and ORACLE).
    j0 : int
        Index of ``targets``' first target in ``traffic.goal`` (a block of targets).
    work : Frontier
        The workspace, for ``limits`` and ``kind`` (:func:`frontier_nb`).
    pad : bool
        Whether each target's unused rows are filled as padding.
    """
    xy = graph.xy
    indptr = graph.indptr
    indices = graph.indices
    lengths = graph.lengths
    prev = targets.prev
    nxt = targets.next
    offset = targets.offset
    length = targets.length
    max_paths = limits.max_paths
    max_frontier = limits.max_frontier
    max_expansions = limits.max_expansions
    out_xy = out.xy
    out_prob = out.prob
    out_count = out.count
    out_prev = out.prev
    out_next = out.next
    out_offset = out.offset
    out_mass = out.mass
    out_exact = out.exact
    # The frontier: node slots holding partial paths (the n_* fields), in the sorted run
    # ``order[lo:hi]`` or the min-max heap ``order[:size]`` (module docstring), so that
    # both the path to expand and the one to discard are found at once. ``free`` lists
    # released slots. The workspace is reused per target.
    n_targets = prev.shape[0]
    sorted_run = max_frontier <= SORTED_FRONTIER
    order = work.order
    free = work.free
    n_prev = work.n_prev
    n_next = work.n_next
    n_len = work.n_len
    n_off = work.n_off
    n_rem = work.n_rem
    n_prob = work.n_prob
    n_seq = work.n_seq
    n_goal = work.n_goal
    n_pace = work.n_pace
    timed = is_timed(kind, traffic)
    q = work.q
    for j in range(n_targets):
        base = j * max_paths
        pace = 1.0
        if timed:
            pace = pace_of(kind, traffic, slot_of_nb(graph, prev[j], nxt[j], length[j]))
        if not offset[j] + distance * pace >= length[j]:
            # it ends on its own edge: one leaf of probability 1, nothing left out (what the
            # search below gives, without its frontier; most targets at short distances)
            _write_point(
                xy, prev[j], nxt[j], length[j], offset[j] + distance * pace, 1.0, base,
                out_xy, out_prob, out_prev, out_next, out_offset,
            )  # fmt: skip
            out_count[j] = 1
            out_mass[j] = 1.0
            out_exact[j] = True
            continue
        if kind == UNIFORM and not timed and max_expansions >= 1:
            count = _one_turn_nb(graph, targets, j, distance, u_turns, limits, out)
            if count > 0:
                continue
        # the root: the target itself, with everything still to travel
        n_prev[0] = prev[j]
        n_next[0] = nxt[j]
        n_len[0] = length[j]
        n_off[0] = offset[j]
        n_rem[0] = distance
        n_prob[0] = 1.0
        n_seq[0] = 0
        n_goal[0] = traffic.goal[j0 + j] if kind == ORACLE else 0
        n_pace[0] = pace
        lo = max_frontier + 1
        hi = lo + 1
        order[lo if sorted_run else 0] = 0
        size = 1
        fresh = 1  # node slots 0 .. fresh - 1 have been used; free[:n_free] were released
        n_free = 0
        seq = 1
        count = 0
        expansions = 0
        discarded = False
        worst_discarded = 0.0
        while size > 0 and count < max_paths:
            if sorted_run:
                hi -= 1
                node = order[hi]
            else:
                node = _take(order, size, _best_at(order, size, n_prob, n_seq), n_prob, n_seq)
            size -= 1
            free[n_free] = node
            n_free += 1
            u = n_prev[node]
            v = n_next[node]
            edge_length = n_len[node]
            off = n_off[node]
            remaining = n_rem[node]
            p = n_prob[node]
            goal = n_goal[node]
            r = n_pace[node]  # 1.0 unless timed: then x * r and x / r are the distance code
            if expansions >= max_expansions:  # over budget: follow first choices to a leaf
                while off + remaining * r >= edge_length:
                    remaining -= (edge_length - off) / r
                    if timed and remaining < 0.0:
                        remaining = 0.0
                    if kind == UNIFORM:
                        slot, choices = _first_choice(indptr, indices, u, v, u_turns)
                        p = p / choices
                    else:  # the most likely turn, the first among equals
                        goal = turn_weights_nb(kind, traffic, indptr, indices, u, v, goal,
                                               u_turns, q)  # fmt: skip
                        start = indptr[v]
                        top = 0
                        choices = 0
                        for k in range(indptr[v + 1] - start):
                            if q[k] > 0.0:
                                choices += 1
                            if q[k] > q[top]:
                                top = k
                        slot = start + top
                        p = p * q[top]
                    if choices > 1:
                        discarded = True
                        worst_discarded = max(worst_discarded, p)
                    u = v
                    v = indices[slot]
                    edge_length = lengths[slot]
                    off = 0.0
                    if timed:
                        r = pace_of(kind, traffic, slot)
            if not off + remaining * r >= edge_length:  # it ends on this edge: a leaf
                _write_point(
                    xy, u, v, edge_length, off + remaining * r, p, base + count, out_xy,
                    out_prob, out_prev, out_next, out_offset,
                )  # fmt: skip
                count += 1
                continue
            expansions += 1
            remaining -= (edge_length - off) / r
            if timed and remaining < 0.0:  # rounding, as in the motion kernel
                remaining = 0.0
            start = indptr[v]
            degree = indptr[v + 1] - start
            any_turn = u_turns or degree == 1
            pc = p / (degree if any_turn else degree - 1)
            child_goal = goal
            if kind != UNIFORM:
                child_goal = turn_weights_nb(kind, traffic, indptr, indices, u, v, goal,
                                             u_turns, q)  # fmt: skip
            if kind == UNIFORM and sorted_run:
                # the turns, as likely as each other and created one after another, rank
                # together right after the paths at least as likely: placed as one block,
                # the frontier's paths moved once for all of them instead of once a child
                # (a plan's prediction on N 100, M 1,000, V 5,000 moved 30 M entries,
                # about 6 turns a vertex). Taken one by one, a child arriving at a full
                # frontier pushes out its least likely path if that is less likely than
                # the child, else the child and every later sibling go: the same here.
                n_kids = 0
                for slot in range(start, start + degree):
                    if any_turn or indices[slot] != u:
                        n_kids += 1
                pos = _rank_position(order, lo, hi, n_prob, pc)
                room = max_frontier - size
                n_in = min(n_kids, room + pos - lo)
                if n_in < n_kids:
                    discarded = True
                    worst_discarded = max(worst_discarded, pc)
                for _ in range(n_in - room):  # the least likely paths, pushed out
                    gone = order[lo]
                    discarded = True
                    worst_discarded = max(worst_discarded, n_prob[gone])
                    free[n_free] = gone
                    n_free += 1
                    lo += 1
                    size -= 1
                lo, hi, top = _make_room(order, lo, hi, pos, n_in)
                made = 0
                for slot in range(start, start + degree):
                    if made == n_in:
                        break
                    w = indices[slot]
                    if not any_turn and w == u:
                        continue
                    # (the fields written out, as below: an inlined helper taking the
                    # workspace record made the large world's prediction x0.8)
                    if n_free > 0:
                        n_free -= 1
                        child = free[n_free]
                    else:
                        child = fresh
                        fresh += 1
                    n_prev[child] = v
                    n_next[child] = w
                    n_len[child] = lengths[slot]
                    n_off[child] = 0.0
                    n_rem[child] = remaining
                    n_prob[child] = pc
                    n_seq[child] = seq
                    n_goal[child] = child_goal
                    n_pace[child] = 1.0
                    order[top - made] = child  # later siblings rank lower
                    made += 1
                    seq += 1
                seq += n_kids - n_in  # the siblings left out are numbered all the same
                size += n_in
                continue
            for slot in range(start, start + degree):
                w = indices[slot]
                if kind == UNIFORM:
                    if not any_turn and w == u:
                        continue
                else:
                    if q[slot - start] == 0.0:
                        continue
                    pc = p * q[slot - start]
                if size == max_frontier:  # full: discard the newcomer or the last-ranked path
                    last = order[lo] if sorted_run else order[0]
                    discarded = True
                    if not _before(pc, seq, n_prob[last], n_seq[last]):
                        worst_discarded = max(worst_discarded, pc)
                        seq += 1
                        continue
                    worst_discarded = max(worst_discarded, n_prob[last])
                    child = last  # the child takes the discarded path's slot (and heap place)
                    if sorted_run:
                        lo += 1
                        size -= 1
                    else:
                        replace = True
                elif n_free > 0:
                    n_free -= 1
                    child = free[n_free]
                    replace = False
                else:
                    child = fresh
                    fresh += 1
                    replace = False
                n_prev[child] = v
                n_next[child] = w
                n_len[child] = lengths[slot]
                n_off[child] = 0.0
                n_rem[child] = remaining
                n_prob[child] = pc
                n_seq[child] = seq
                n_goal[child] = child_goal
                n_pace[child] = pace_of(kind, traffic, slot) if timed else 1.0
                seq += 1
                if sorted_run:  # (learned or oracle turns: uniform ones went as a block)
                    at = _rank_position(order, lo, hi, n_prob, pc)
                    lo, hi, at = _place(order, lo, hi, at, child)
                    size += 1
                elif replace:  # one pass down from the root instead of a removal and an addition
                    _trickle_down(order, size, 0, n_prob, n_seq)
                else:
                    _push(order, size, child, n_prob, n_seq)
                    size += 1
        if expansions >= max_expansions:  # walked leaves may be out of order
            _sort_points(base, count, out)
        mass = 0.0
        for i in range(count):
            mass += out_prob[base + i]
        # the most likely partial path not followed to its end, discarded or still waiting
        bound = worst_discarded
        if size > 0:
            best = order[hi - 1] if sorted_run else order[_best_at(order, size, n_prob, n_seq)]
            bound = max(bound, n_prob[best])
        left_out = discarded or size > 0
        exact = not left_out or (count == max_paths and bound <= out_prob[base + count - 1])
        if left_out:  # renormalise the kept probabilities
            if mass > 0.0:
                for i in range(count):
                    out_prob[base + i] = out_prob[base + i] / mass
            else:  # every kept probability underflowed to 0: spread evenly
                for i in range(count):
                    out_prob[base + i] = 1.0 / count
        out_count[j] = count
        out_mass[j] = mass
        out_exact[j] = exact
    if pad:
        for j in range(n_targets):
            _pad(out, j * max_paths + out_count[j], (j + 1) * max_paths)


@jit
def predict_nb(graph, targets, distance, u_turns, max_paths, out_xy, out_prob, out_count):
    """Predicted points of M targets after travelling ``distance`` (docs/model.md §6.7, §6.8).

    :func:`predict_states_nb` with the default frontier capacity and expansion
    budget (:func:`default_limits`), keeping only points, probabilities and
    counts. Input is assumed valid (see ``prediction.predict``).

    Parameters
    ----------
    graph, targets, distance, u_turns
        As in :func:`predict_states_nb`.
    max_paths : int
        Cap on the points kept per target, >= 1.
    out_xy : ndarray of shape (M * max_paths, 2), float64
        Target j's points in rows ``j * max_paths`` to ``j * max_paths +
        out_count[j]``, most likely first, field units; unused rows nan. Written.
    out_prob : ndarray of shape (M * max_paths,), float64
        Their probabilities, summing to 1 per target; unused entries 0. Written.
    out_count : ndarray of shape (M,), int64
        Number of points of each target, in [1, max_paths]. Written.
    """
    n = targets.prev.shape[0]
    rows = n * max_paths
    out = Predicted(
        out_xy,
        out_prob,
        out_count,
        np.empty(rows, dtype=np.int64),
        np.empty(rows, dtype=np.int64),
        np.empty(rows, dtype=np.float64),
        np.empty(n, dtype=np.float64),
        np.empty(n, dtype=np.bool_),
    )
    predict_states_nb(graph, targets, distance, u_turns, default_limits(max_paths), out)


#: Targets predicted at a time by :func:`predict_packed_nb` (bounds its scratch).
PACK_BLOCK = 256


@jit
def predict_packed_nb(
    graph, targets, distance, u_turns, max_paths, out_xy, out_prob, out_first, out_count
):
    """:func:`predict_packed_turns_nb` under uniform turns (the paper's prediction)."""
    return predict_packed_turns_nb(
        graph, targets, distance, u_turns, max_paths, out_xy, out_prob, out_first, out_count,
        UNIFORM, no_traffic_nb(),
    )  # fmt: skip


@jit
def predict_packed_turns_nb(
    graph, targets, distance, u_turns, max_paths, out_xy, out_prob, out_first, out_count, kind,
    traffic,
):  # fmt: skip
    """:func:`predict_nb` with the targets' points stored one after another, no padding.

    The targets are predicted ``PACK_BLOCK`` at a time into padded scratch of
    ``PACK_BLOCK * max_paths`` rows, and each one's points are copied to the
    next free rows of the output. Target j's points are therefore the rows
    ``out_first[j]`` to ``out_first[j] + out_count[j]``, identical to
    :func:`predict_nb`'s rows ``j * max_paths`` onwards; the output is written
    (so made resident) only as far as the points that exist, and the scratch
    does not grow with M.

    Parameters
    ----------
    graph, targets, distance, u_turns
        As in :func:`predict_states_nb`.
    max_paths : int
        Cap on the points kept per target, >= 1.
    out_xy : ndarray of shape (R, 2), float64, R >= sum of the counts (M * max_paths always is)
        Predicted points, field units; the first ``sum(out_count)`` rows written.
    out_prob : ndarray of shape (R,), float64
        Their probabilities, summing to 1 per target.
    out_first : ndarray of shape (M,), int64
        First row of each target's points; written.
    out_count : ndarray of shape (M,), int64
        Number of points of each target, in [1, max_paths]; written.
    kind, traffic
        The predictor, as in :func:`predict_turns_nb`.

    Returns
    -------
    int
        Rows written, ``sum(out_count)``.
    """
    n = targets.prev.shape[0]
    block = min(PACK_BLOCK, n)
    limits = default_limits(max_paths)
    b = empty_predicted(block, max_paths)
    work = frontier_nb(limits, kind, graph.indptr)
    cursor = 0
    for lo in range(0, n, block):
        hi = min(lo + block, n)
        part = TargetState(
            targets.prev[lo:hi],
            targets.next[lo:hi],
            targets.offset[lo:hi],
            targets.length[lo:hi],
            targets.decisions[lo:hi],
        )
        # only each target's count rows are read: no padding
        predict_turns_into_nb(graph, part, distance, u_turns, limits, b, kind, traffic, lo, work,
                              False)  # fmt: skip
        b_xy = b.xy
        b_prob = b.prob
        b_count = b.count
        for j in range(hi - lo):
            c = b_count[j]
            out_first[lo + j] = cursor
            out_count[lo + j] = c
            src = j * max_paths
            for q in range(c):
                out_xy[cursor + q, 0] = b_xy[src + q, 0]
                out_xy[cursor + q, 1] = b_xy[src + q, 1]
                out_prob[cursor + q] = b_prob[src + q]
            cursor += c
    return cursor
