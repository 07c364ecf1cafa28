"""B worlds stepped in one compiled call (docs/model.md §5): the vector environment's kernel.

The B worlds of one scenario are stacked along a leading axis (:class:`Worlds`,
:class:`Graphs`: one world is row b of every array). :func:`step_worlds_nb`
gives each world a command and runs its steps up to the next update, with
the very step kernels of a single run (``loop.command_nb``, ``loop.physics_nb``)
applied to records of row views, so a world in the batch and a
:class:`~ctograph.Simulation` given the same commands step alike, bit for bit.

The worlds are split into ``n_chunks`` contiguous chunks run in parallel
(``numba.prange``); each chunk allocates its coverage counter once. Worlds
are independent, so the numbers do not depend on the number of chunks or
threads. The NumPy twin is ``ctograph.envs.worlds.step_worlds_np``.
"""

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ctograph._kernels import JIT_OPTIONS
from ctograph._kernels.coverage import counter_nb
from ctograph._kernels.loop import command_nb, physics_nb
from ctograph._kernels.state import COMMANDS, STEP, Graph, State, TargetState
from ctograph._kernels.traffic import no_traffic_nb

#: Columns of :attr:`Worlds.keys`.
BRANCHES = 0
LOSSES = 1
CONTROLLER = 2


class Worlds(NamedTuple):
    """The changing state of B worlds, row b the state of world b (:class:`~.state.State`)."""

    observers: np.ndarray  #: (B, N, 2) float64, observer positions, field units
    destinations: np.ndarray  #: (B, N, 2) float64, the destinations they hold
    prev: np.ndarray  #: (B, M) int64, from-vertex of each target's edge
    next: np.ndarray  #: (B, M) int64, to-vertex
    offset: np.ndarray  #: (B, M) float64, distance from ``prev`` along the edge
    length: np.ndarray  #: (B, M) float64, length of the current edge
    decisions: np.ndarray  #: (B, M) int64, branch choices made so far
    target_xy: np.ndarray  #: (B, M, 2) float64, target positions
    clock: np.ndarray  #: (B, 2) int64: steps done t, and commands issued
    keys: np.ndarray  #: (B, 3) uint64 stream keys: branches, losses, controller (§7)
    counts: np.ndarray  #: (B, T) int64, count_t of each step done
    totals: np.ndarray  #: (B,) int64, sum of count_t over the steps done


class Graphs(NamedTuple):
    """B road graphs in CSR form, padded to common sizes (:class:`~.state.Graph`).

    Row b holds graph b in its first V_b vertices and 2 E_b slots; the padding
    is never read, since the targets of world b only visit vertices of graph b.
    """

    xy: np.ndarray  #: (B, V, 2) float64, vertex coordinates, field units
    indptr: np.ndarray  #: (B, V + 1) int64, CSR row pointers
    indices: np.ndarray  #: (B, S) int64, neighbour of each CSR slot
    lengths: np.ndarray  #: (B, S) float64, edge length of each CSR slot


@njit(inline="always", **JIT_OPTIONS)
def state_of_nb(worlds, b, traffic):
    """The :class:`~.state.State` record of world ``b``: views of row b, no copy
    (``traffic``: the worlds' targets random-walk, shared empty record)."""
    w = worlds
    targets = TargetState(w.prev[b], w.next[b], w.offset[b], w.length[b], w.decisions[b])
    return State(w.observers[b], w.destinations[b], targets, w.target_xy[b], w.clock[b], traffic)


@njit(inline="always", **JIT_OPTIONS)
def graph_of_nb(graphs, b):
    """The :class:`~.state.Graph` record of world ``b``: views of row b, no copy."""
    return Graph(graphs.xy[b], graphs.indptr[b], graphs.indices[b], graphs.lengths[b])


def _step_worlds(worlds, graphs, rules, commands, active, steps, n_steps, rewards, n_chunks):
    """Give each active world its command and run up to ``steps`` of its steps.

    Parameters
    ----------
    worlds : Worlds
        The B worlds, updated in place. For each active world b the current
        step ``t = worlds.clock[b, 0]`` must be an update step (model §4).
    graphs : Graphs
        Their road graphs.
    rules : Rules
        The scenario's fixed numbers (one scenario for all B worlds).
    commands : ndarray of shape (B, N, 2), float64
        Each world's command, field units; clipped to the field in place (as
        ``Simulation.step(destinations=...)`` does) for the active worlds.
    active : ndarray of shape (B,), bool
        Which worlds to step; the others are left as they are.
    steps : int
        Steps to run per world (P for periodic updates, 1 for lossy), fewer
        when fewer than that are left before ``n_steps``.
    n_steps : int
        T, the run length.
    rewards : ndarray of shape (B,), float64
        Written for each active world: the mean over the steps run of
        count_t / M, as ``total / (steps_run * M)``.
    n_chunks : int
        Number of chunks the worlds are split into, run in parallel.
    """
    n_worlds = commands.shape[0]
    n_obs = commands.shape[1]
    n_targets = worlds.prev.shape[1]
    # bound here, not read from the record inside the parallel loop: numba's parfor
    # lowering loses writes made there through a record's attribute (numba 0.68)
    counts = worlds.counts
    totals = worlds.totals
    keys = worlds.keys
    for chunk in prange(n_chunks):
        lo = chunk * n_worlds // n_chunks
        hi = (chunk + 1) * n_worlds // n_chunks
        counter = counter_nb(n_obs, n_targets, rules.width, rules.height, rules.sensor_range)
        traffic = no_traffic_nb()
        for b in range(lo, hi):
            if not active[b]:
                continue
            state = state_of_nb(worlds, b, traffic)
            graph = graph_of_nb(graphs, b)
            clock = state.clock
            new = commands[b]
            clock[COMMANDS] += 1
            command_nb(new, state.destinations, clock[STEP], rules, keys[b, LOSSES])
            run = min(steps, n_steps - clock[STEP])
            total = 0
            for _ in range(run):
                t = clock[STEP]
                count = physics_nb(state, graph, rules, keys[b, BRANCHES], counter)
                counts[b, t] = count
                total += count
            totals[b] += total
            rewards[b] = total / (run * n_targets)


#: The batched step, compiled with ``parallel=True`` and cached on disk.
step_worlds_nb = njit(parallel=True, **JIT_OPTIONS)(_step_worlds)
#: The same step in the calling thread alone (``prange`` is ``range``): no thread pool to
#: wake, which costs more than it saves for a few worlds or on a loaded machine.
step_worlds_serial_nb = njit(**JIT_OPTIONS)(_step_worlds)
