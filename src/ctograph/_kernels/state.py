"""The records that cross the boundary between Python and the compiled kernels.

Each is a ``typing.NamedTuple`` of arrays and scalars: numba compiles them as
structs (attribute access costs nothing), Python code reads them by name, and
what travels together travels as one argument. Arrays inside a record are
mutable and are updated in place by the kernels; the records themselves are
never rebuilt during a run.

Shapes use the model's letters (docs/model.md): V vertices, E undirected
edges, N observers, M targets, T steps.
"""

from typing import NamedTuple

import numpy as np


class Graph(NamedTuple):
    """The road graph in CSR form (docs/model.md §1).

    The neighbours of vertex ``u`` are ``indices[indptr[u]:indptr[u + 1]]``,
    sorted by vertex index; ``lengths`` holds the length of the edge to each.
    """

    xy: np.ndarray  #: (V, 2) float64, vertex coordinates, field units
    indptr: np.ndarray  #: (V + 1,) int64, CSR row pointers
    indices: np.ndarray  #: (2E,) int64, neighbour of each CSR slot
    lengths: np.ndarray  #: (2E,) float64, edge length of each CSR slot, field units

    @property
    def csr(self) -> "Graph":
        """Itself (as ``RoadGraph.csr``), so both can be handed to the same functions."""
        return self


class TargetState(NamedTuple):
    """Edge states of the M targets (docs/model.md §2), updated in place by the motion kernel."""

    prev: np.ndarray  #: (M,) int64, from-vertex u of each target's edge
    next: np.ndarray  #: (M,) int64, to-vertex v
    offset: np.ndarray  #: (M,) float64, distance from u along u -> v, in [0, length)
    length: np.ndarray  #: (M,) float64, length of the current edge, field units
    decisions: np.ndarray  #: (M,) int64, branch choices made so far (the draw counter)

    @property
    def n_targets(self) -> int:
        return int(self.prev.shape[0])

    def copy(self) -> "TargetState":
        """A deep copy (every array copied)."""
        return TargetState(*(a.copy() for a in self))


class Rules(NamedTuple):
    """The fixed numbers of one run: field, sensor, speeds and update schedule (§1-§4)."""

    width: float  #: W, field units
    height: float  #: H, field units
    sensor_range: float  #: SR, field units
    target_speed: float  #: RV, field units per step
    observer_speed: float  #: observers' maximum speed, field units per step
    u_turns: bool  #: whether a target may turn back at a vertex of degree > 1
    period: int  #: P, steps between periodic updates
    lossy: bool  #: lossy updates (plan every step, each observer receives with probability UR)
    update_rate: float  #: UR, in (0, 1]


class Keys(NamedTuple):
    """uint64 keys of the run's counter-based random streams (docs/model.md §7)."""

    branches: np.uint64  #: targets' branch choices
    losses: np.uint64  #: lossy update receptions
    controller: np.uint64  #: the controller's own draws


#: Target motion models (:attr:`Traffic.motion`; docs/traffic.md).
RANDOM_WALK = 0
TRIPS = 1
#: Vehicles of a SUMO simulation, written into the targets' state from outside the compiled
#: step (:mod:`ctograph.sumo`); the step kernels leave the targets as they find them.
SUMO = 2
#: :attr:`Traffic.goal` of a target that draws a destination at the next vertex it reaches.
NO_GOAL = -1


class Traffic(NamedTuple):
    """How targets move beyond the random walk, and what the command learns of it.

    Arrays a model does not use have length 0 (``hop``: shape (0, 0)). ``hop``
    and ``pair_ptr`` are fixed by the graph and shared; the others change
    during a run. Docs: docs/traffic.md.
    """

    motion: int  #: RANDOM_WALK, TRIPS or SUMO
    #: (V, V) int32 for trips: ``hop[d, v]`` is the CSR slot of the edge leaving v on the
    #: shortest path to d (the shortest of parallel edges), -1 for v == d
    hop: np.ndarray
    goal: np.ndarray  #: (M,) int64 for trips: each target's destination vertex, or NO_GOAL
    #: (2E,) float64 for trips: share of the destinations d != v whose route from v starts
    #: with each slot of row v (a fresh trip's first turn)
    fresh: np.ndarray
    #: (V + 1,) int64 when learning: turn counts of vertex v start at ``pair_ptr[v]``,
    #: deg(v) x deg(v) of them, row = rank of the arriving neighbour, column = leaving slot
    pair_ptr: np.ndarray
    counts: np.ndarray  #: (sum deg^2,) float64 when learning: turns seen
    seen_prev: np.ndarray  #: (M,) int64 when learning: edge u -> v each target was last seen on
    seen_next: np.ndarray  #: (M,) int64
    seen_step: np.ndarray  #: (M,) int64: the step after which it was seen there (-2: never)
    prior: float  #: Dirichlet concentration per allowed turn (pseudo-count), > 0
    #: (2E,) float64 for trips on roads with speeds (``road_speeds = "map"``): per CSR slot,
    #: the share of RV a target drives at there, min(1, speed * seconds_per_step / RV), in
    #: (0, 1]; length 0: every road at RV
    pace: np.ndarray
    #: (2E,) float64 when learning road speeds: sum of the paces seen on each slot (a target
    #: seen on the same edge after two consecutive steps: its displacement / RV)
    pace_seen: np.ndarray
    pace_n: np.ndarray  #: (2E,) float64 when learning road speeds: how many were seen
    seen_offset: np.ndarray  #: (M,) float64 when learning road speeds: offset when last seen
    #: pseudo-count of the prior pace 1 (RV) of every slot in the learned estimate
    #: ``(pace_weight + pace_seen) / (pace_weight + pace_n)``, > 0
    pace_weight: float

    @property
    def learning(self) -> bool:
        return self.counts.shape[0] > 0

    @property
    def learning_speeds(self) -> bool:
        return self.pace_n.shape[0] > 0

    def copy(self) -> "Traffic":
        """A copy whose changing arrays are copied (``hop``, ``fresh``, ``pair_ptr`` and
        ``pace`` shared)."""
        return self._replace(
            goal=self.goal.copy(),
            counts=self.counts.copy(),
            seen_prev=self.seen_prev.copy(),
            seen_next=self.seen_next.copy(),
            seen_step=self.seen_step.copy(),
            pace_seen=self.pace_seen.copy(),
            pace_n=self.pace_n.copy(),
            seen_offset=self.seen_offset.copy(),
        )


def no_traffic() -> Traffic:
    """The Traffic of a random walk observed by nobody: every array empty."""
    i64 = np.zeros(0, dtype=np.int64)
    f64 = np.zeros(0)
    return Traffic(
        RANDOM_WALK, np.zeros((0, 0), dtype=np.int32), i64, f64, i64, f64, i64,
        i64, i64, 1.0, f64, f64, f64, f64, 1.0,
    )  # fmt: skip


class State(NamedTuple):
    """Everything that changes during a run; a copy of it is a snapshot of the run."""

    observers: np.ndarray  #: (N, 2) float64, observer positions, field units
    destinations: np.ndarray  #: (N, 2) float64, the destinations they hold
    targets: TargetState  #: the targets' edge states
    target_xy: np.ndarray  #: (M, 2) float64, target positions (kept in step with ``targets``)
    clock: np.ndarray  #: (2,) int64: steps done t, and commands issued so far
    traffic: Traffic = no_traffic()  #: the motion model's state and the command's turn counts

    def copy(self) -> "State":
        """A deep copy (every array copied)."""
        return State(
            self.observers.copy(),
            self.destinations.copy(),
            self.targets.copy(),
            self.target_xy.copy(),
            self.clock.copy(),
            self.traffic.copy(),
        )


class Work(NamedTuple):
    """A planner's scratch buffers, sized once per run by its ``workspace``."""

    f: np.ndarray  #: float64 scratch
    i: np.ndarray  #: int64 scratch


class Tracks(NamedTuple):
    """Where a recording run writes what it saw (row 0 the start, row t+1 after step t).

    Written only when ``record`` is true (:mod:`ctograph._kernels.record`); an
    unrecorded run holds one-row placeholders and never touches them.
    """

    record: bool  #: whether to write at all
    observers: np.ndarray  #: (T+1, N, 2) float64, observer positions, field units
    targets: np.ndarray  #: (T+1, M, 2) float64, target positions, field units
    destinations: np.ndarray  #: (T+1, N, 2) float64, the destinations the observers hold
    observed: np.ndarray  #: (T+1, M) int32, observers within SR of each target (0: unobserved)
    edges: np.ndarray  #: (T+1, M, 2) int32, each target's edge (from-vertex u, to-vertex v)

    def copy(self) -> "Tracks":
        """A deep copy (every array copied)."""
        return Tracks(self.record, *(a.copy() for a in self[1:]))


def new_tracks(record: bool, n_steps: int, n_observers: int, n_targets: int) -> Tracks:
    """Zeroed tracks for a run of T = ``n_steps`` steps, or one-row placeholders if not recorded."""
    rows = n_steps + 1 if record else 1
    n, m = n_observers, n_targets
    return Tracks(
        bool(record),
        np.zeros((rows, n, 2)),
        np.zeros((rows, m, 2)),
        np.zeros((rows, n, 2)),
        np.zeros((rows, m), dtype=np.int32),
        np.zeros((rows, m, 2), dtype=np.int32),
    )


#: Clock slots of :attr:`State.clock`.
STEP = 0
COMMANDS = 1


def new_work(n_float: int, n_int: int) -> Work:
    """Zeroed scratch of the given sizes (at least one element each)."""
    return Work(np.zeros(max(1, n_float)), np.zeros(max(1, n_int), dtype=np.int64))
