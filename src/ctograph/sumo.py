"""Targets that are the vehicles of an Eclipse SUMO simulation (``target_motion = "sumo"``).

docs/traffic.md ("SUMO") describes the model; in short:

- the road graph is built from the same ``.net.xml`` SUMO loads
  (:func:`ctograph.roads.sumo.read_sumo`), and :class:`LaneMap` maps a SUMO
  vehicle's (edge, lane position) onto the graph's (edge u -> v, offset): each
  SUMO edge is the chain of graph edges between its two junctions (its shape
  points became vertices), and a lane position is taken at the same fraction of
  the chain's length. A vehicle inside a junction (on an internal lane, id
  ``":..."``) is put at the start of the next edge of its route; a vehicle not
  on the road (not yet inserted, or teleporting) keeps its last position. This
  part needs sumolib only.
- :class:`SumoFleet` runs SUMO in this process through libsumo: M vehicles
  of SUMO's default passenger car, capped at the scenario's target speed, each
  on a route to a destination edge drawn from the run's own random stream and,
  when it reaches that edge, re-routed to the next one (``changeTarget``): the
  fleet stays M strong. SUMO's car following and its traffic lights
  (``--tls.guess`` when the net is built, or the lights the net has) set the
  speeds. SUMO is seeded with the run's seed, so a run is fixed by
  (configuration, seed).

libsumo is one SUMO per process: starting a fleet closes the one running
before (which then refuses to step). A sweep parallelises across processes.
"""

from __future__ import annotations

import contextlib
import io
import time
from pathlib import Path

import numpy as np

from ctograph._kernels.state import TargetState
from ctograph.constraints import ConfigError
from ctograph.graph import RoadGraph
from ctograph.targets import positions

__all__ = ["LaneMap", "SumoFleet", "import_libsumo", "osm_net", "sumo_version", "write_net"]

#: Distance (metres) within which a SUMO junction is the graph vertex at its place.
MATCH_TOLERANCE = 1e-6
#: Destinations drawn for one vehicle before giving up on finding one it can reach.
MAX_DRAWS = 1000
#: The vehicle type every target is (SUMO's default passenger car).
VEHICLE_TYPE = "DEFAULT_VEHTYPE"


#: The one line when libsumo is not installed.
NEEDS_LIBSUMO = "target_motion='sumo' needs libsumo (pip install 'ctograph[traffic]')"


def import_libsumo():
    """The libsumo module, or ConfigError naming the extra that provides it."""
    try:
        # libsumo prints a warning about pyarrow versions on import: not ours to show
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            import libsumo
    except ImportError:
        raise ConfigError(NEEDS_LIBSUMO) from None
    return libsumo


def sumo_version() -> str:
    """The installed libsumo's version (part of a ``sumo`` run's key), without importing it."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("libsumo")
    except PackageNotFoundError:
        raise ConfigError(NEEDS_LIBSUMO) from None


def _polyline_length(points: np.ndarray) -> float:
    d = np.diff(points, axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


class LaneMap:
    """Where on a RoadGraph a SUMO vehicle is, from its edge and lane position.

    Parameters
    ----------
    net_path : str or Path
        The SUMO network (``.net.xml``, ``.net.xml.gz``) the graph was built from.
    graph : RoadGraph
        ``roads.load(net_path)``: its vertices are the SUMO junctions (minus the
        map's ``origin``) and the shape points of the edges.

    Attributes
    ----------
    edge_ids : tuple of str
        The SUMO edges that lie on the graph, in the network's order.
    index : dict of str to int
        Position of each of them in :attr:`edge_ids`.
    lane_length : ndarray of shape (K,), float64
        Their lengths in SUMO (lane 0), metres.
    chain_length : ndarray of shape (K,), float64
        The lengths of their chains of graph edges, field units (metres).
    routable : ndarray of shape (R,), int64
        Indices into :attr:`edge_ids` of the edges of the largest strongly
        connected part of the network for passenger cars (every edge of it can
        be reached from every other, one-way streets respected), in order:
        where vehicles depart and are sent. All K for a two-way network like
        :func:`write_net`'s; a map from OpenStreetMap has one-way traps and
        dead ends outside it.
    """

    def __init__(self, net_path, graph: RoadGraph):
        import sumolib

        net = sumolib.net.readNet(str(net_path), withInternal=False)
        csr = graph.csr
        self._csr = csr
        nodes = net.getNodes()
        node_xy = np.array([n.getCoord()[:2] for n in nodes], dtype=np.float64)
        node_xy = node_xy - np.asarray(graph.origin, dtype=np.float64)
        vertex = self._match(node_xy, graph.xy)
        index = {n.getID(): i for i, n in enumerate(nodes)}
        is_junction = np.zeros(graph.n_vertices, dtype=bool)
        is_junction[vertex[vertex >= 0]] = True
        ids, lane_len, chain_len, ptr, slots, starts = [], [], [], [0], [], []
        for edge in net.getEdges(withInternal=False):
            if edge.getFunction() == "internal" or not edge.allows("passenger"):
                continue
            a = vertex[index[edge.getFromNode().getID()]]
            b = vertex[index[edge.getToNode().getID()]]
            if a < 0 or b < 0:
                continue  # not on the graph's component
            shape = np.array([p[:2] for p in edge.getShape()], dtype=np.float64)
            shape[0] = node_xy[index[edge.getFromNode().getID()]]
            shape[-1] = node_xy[index[edge.getToNode().getID()]]
            chain = self._chain(int(a), int(b), _polyline_length(shape), is_junction)
            if chain is None:
                continue
            lengths = csr.lengths[chain]
            ids.append(edge.getID())
            lane_len.append(float(edge.getLength()))
            chain_len.append(float(lengths.sum()))
            slots.extend(chain)
            starts.extend(np.concatenate([[0.0], np.cumsum(lengths)[:-1]]))
            ptr.append(len(slots))
        self.edge_ids = tuple(ids)
        self.index = {e: k for k, e in enumerate(ids)}
        self.routable = self._strongly_connected(net)
        self.lane_length = np.array(lane_len, dtype=np.float64)
        self.chain_length = np.array(chain_len, dtype=np.float64)
        self._ptr = np.array(ptr, dtype=np.int64)
        self._slot = np.array(slots, dtype=np.int64)
        self._from = np.repeat(np.arange(csr.indptr.size - 1), np.diff(csr.indptr))[self._slot]
        # the chains laid end to end (one unit apart) on one axis, for one searchsorted
        self._base = np.concatenate([[0.0], np.cumsum(self.chain_length + 1.0)[:-1]])
        piece_chain = np.repeat(np.arange(len(ids)), np.diff(self._ptr))
        self._start = np.array(starts, dtype=np.float64)
        self._axis = self._base[piece_chain] + self._start

    def _strongly_connected(self, net) -> np.ndarray:
        """The largest strongly connected set of :attr:`edge_ids` (see ``routable``)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        k = len(self.edge_ids)
        if k == 0:
            return np.zeros(0, dtype=np.int64)
        rows, cols = [], []
        for a, name in enumerate(self.edge_ids):
            for nxt in net.getEdge(name).getOutgoing():
                b = self.index.get(nxt.getID())
                if b is not None:
                    rows.append(a)
                    cols.append(b)
        links = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(k, k))
        _, label = connected_components(links, directed=True, connection="strong")
        largest = np.bincount(label).argmax()
        return np.flatnonzero(label == largest).astype(np.int64)

    @staticmethod
    def _match(node_xy: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Graph vertex of each junction (-1: none); the first vertex at its place wins."""
        from scipy.spatial import cKDTree

        k = min(4, xy.shape[0])
        dist, found = cKDTree(xy).query(node_xy, k=k)
        dist, found = dist.reshape(len(node_xy), k), found.reshape(len(node_xy), k)
        # builders put the junctions first: of coincident vertices the lowest is the junction
        near = np.where(dist <= MATCH_TOLERANCE, found, xy.shape[0])
        best = near.min(axis=1)
        return np.where(best < xy.shape[0], best, -1).astype(np.int64)

    def _chain(self, a: int, b: int, length: float, is_junction: np.ndarray) -> list | None:
        """CSR slots from junction a to junction b through shape-point vertices only.

        Of several such chains (parallel roads, or the road of the other
        direction drawn elsewhere) the one whose length is closest to ``length``.
        """
        csr = self._csr
        best, best_gap = None, np.inf
        for first in range(csr.indptr[a], csr.indptr[a + 1]):
            chain, cur, nxt = [first], a, int(csr.indices[first])
            while not is_junction[nxt] and len(chain) <= csr.indices.size:
                row = range(csr.indptr[nxt], csr.indptr[nxt + 1])
                onward = [s for s in row if int(csr.indices[s]) != cur]
                if len(onward) != 1:
                    break  # a dead end or a branching shape point: not a chain
                cur, nxt = nxt, int(csr.indices[onward[0]])
                chain.append(onward[0])
            if nxt != b or not is_junction[nxt]:
                continue
            gap = abs(float(csr.lengths[chain].sum()) - length)
            if gap < best_gap:
                best, best_gap = chain, gap
        return best

    def locate(self, edges: np.ndarray, lane_pos: np.ndarray):
        """Graph positions of vehicles on mapped SUMO edges.

        Parameters
        ----------
        edges : ndarray of shape (K,), int64
            Index of each vehicle's SUMO edge in :attr:`edge_ids`.
        lane_pos : ndarray of shape (K,), float64
            Its lane position, metres from the start of the lane (clipped to the lane).

        Returns
        -------
        prev, next : ndarray of shape (K,), int64
            The graph edge u -> v it is on.
        offset : ndarray of shape (K,), float64
            Distance from u along u -> v, in [0, length).
        length : ndarray of shape (K,), float64
            That edge's length, field units.
        """
        edges = np.asarray(edges, dtype=np.int64)
        frac = np.clip(np.asarray(lane_pos, dtype=np.float64) / self.lane_length[edges], 0.0, 1.0)
        along = frac * self.chain_length[edges]
        piece = np.searchsorted(self._axis, self._base[edges] + along, side="right") - 1
        piece = np.clip(piece, self._ptr[edges], self._ptr[edges + 1] - 1)
        slot = self._slot[piece]
        length = self._csr.lengths[slot]
        offset = np.clip(along - self._start[piece], 0.0, np.nextafter(length, 0.0))
        return self._from[piece], self._csr.indices[slot].astype(np.int64), offset, length


class SumoFleet:
    """M vehicles of a SUMO simulation run in this process, written into a run's targets.

    Parameters
    ----------
    net_path : str or Path
        The SUMO network; the run's graph is built from it.
    lanes : LaneMap
        The map of that network onto the run's graph.
    n_vehicles : int
        M.
    seed : int
        The run's seed: SUMO's ``--seed`` and this fleet's draws.
    seconds_per_step : float
        SUMO's step length, seconds.
    max_speed : float
        Speed cap of every vehicle, metres per second (``target_speed / seconds_per_step``).

    Attributes
    ----------
    sumo_seconds : float
        Wall time spent in SUMO (its steps and the calls that read and steer
        the vehicles) since the start, seconds.
    reroutes : int
        New destinations given so far (vehicles that reached theirs).
    on_road : int
        Vehicles on the road after the last step (the others wait to enter or teleport).
    """

    _running: SumoFleet | None = None

    def __init__(self, net_path, lanes: LaneMap, n_vehicles: int, seed: int,
                 seconds_per_step: float, max_speed: float):  # fmt: skip
        self._sumo = import_libsumo()
        if not lanes.edge_ids:
            raise ConfigError(
                f"graph={str(net_path)!r}: no SUMO edge of the network is on the graph"
            )
        self.lanes = lanes
        self.n_vehicles = int(n_vehicles)
        self._rng = np.random.default_rng([int(seed), 0x53554D4F])  # "SUMO"
        self._ids = [f"t{j}" for j in range(self.n_vehicles)]
        self._routes: list[tuple[str, ...]] = [()] * self.n_vehicles
        self.sumo_seconds = 0.0
        self.reroutes = 0
        self.on_road = 0
        self.closed = False
        if SumoFleet._running is not None:
            SumoFleet._running.close()
        start = time.perf_counter()
        sumo = self._sumo
        sumo.start([
            "sumo", "-n", str(Path(net_path)), "--seed", str(int(seed) % 2**31),
            "--step-length", repr(float(seconds_per_step)), "--begin", "0",
            "--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true",
        ])  # fmt: skip
        SumoFleet._running = self
        sumo.vehicletype.setMaxSpeed(VEHICLE_TYPE, float(max_speed))
        sumo.vehicletype.setSpeedFactor(VEHICLE_TYPE, 1.0)
        sumo.vehicletype.setSpeedDeviation(VEHICLE_TYPE, 0.0)
        origins = lanes.routable[self._rng.integers(lanes.routable.size, size=self.n_vehicles)]
        fractions = self._rng.random(self.n_vehicles)
        self._start_edge = origins.astype(np.int64)
        self._start_pos = fractions * lanes.lane_length[origins]
        for j, vid in enumerate(self._ids):
            edges = self._route_from(lanes.edge_ids[origins[j]])
            sumo.route.add(f"route-{vid}", edges)
            sumo.vehicle.add(
                vid, f"route-{vid}", typeID=VEHICLE_TYPE, depart="0",
                departPos=repr(float(self._start_pos[j])), departLane="best", departSpeed="0",
            )  # fmt: skip
            self._routes[j] = tuple(edges)
        from traci import constants as tc

        self._vars = (tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION, tc.VAR_ROUTE_INDEX)
        self._subscribed: set[str] = set()
        self.sumo_seconds += time.perf_counter() - start

    def _route_from(self, origin: str) -> list[str]:
        """A route from ``origin`` to a destination edge drawn from the fleet's stream."""
        lanes, sumo = self.lanes, self._sumo
        for _ in range(MAX_DRAWS):
            goal = lanes.edge_ids[lanes.routable[int(self._rng.integers(lanes.routable.size))]]
            if goal == origin:
                continue
            edges = list(sumo.simulation.findRoute(origin, goal, vType=VEHICLE_TYPE).edges)
            if len(edges) >= 2:
                return edges
        raise ConfigError(
            f"target_motion='sumo': from SUMO edge {origin!r} no other edge could be reached in "
            f"{MAX_DRAWS} draws (is the network strongly connected?)"
        )

    def initial(self, graph: RoadGraph, targets: TargetState) -> np.ndarray:
        """Write the vehicles' departure points into ``targets``; their positions (M, 2)."""
        prev, nxt, offset, length = self.lanes.locate(self._start_edge, self._start_pos)
        targets.prev[:], targets.next[:], targets.offset[:], targets.length[:] = (
            prev, nxt, offset, length,
        )  # fmt: skip
        targets.decisions[:] = 0
        return positions(graph, targets)

    def advance(self, graph: RoadGraph, targets: TargetState, target_xy: np.ndarray,
                backend: str = "numba") -> None:  # fmt: skip
        """One SUMO step; the vehicles' new places written into ``targets`` and ``target_xy``."""
        if self.closed:
            raise RuntimeError(
                "this run's SUMO was closed: another SUMO run started in this process "
                "(libsumo runs one SUMO per process)"
            )
        sumo = self._sumo
        start = time.perf_counter()
        sumo.simulationStep()
        for vid in sumo.simulation.getDepartedIDList():
            if vid not in self._subscribed:
                sumo.vehicle.subscribe(vid, self._vars)
                self._subscribed.add(vid)
        arrived = sumo.simulation.getArrivedIDList()
        seen = sumo.vehicle.getAllSubscriptionResults()
        self.on_road = len(seen)
        elapsed = time.perf_counter() - start
        lanes = self.lanes
        road_var, pos_var, index_var = self._vars
        edge = np.full(self.n_vehicles, -1, dtype=np.int64)
        pos = np.zeros(self.n_vehicles)
        to_reroute = []
        for j, vid in enumerate(self._ids):
            got = seen.get(vid)
            if got is None:
                continue  # not on the road (waiting to enter, or teleporting): stays put
            road, k = got[road_var], int(got[index_var])
            route = self._routes[j]
            if road.startswith(":"):  # inside a junction: the start of the next edge
                road = route[min(k + 1, len(route) - 1)]
            else:
                pos[j] = got[pos_var]
                if k >= len(route) - 1:
                    to_reroute.append(j)
            e = lanes.index.get(road, -1)
            edge[j] = e
        start = time.perf_counter()
        for j in to_reroute:
            self._reroute(j)
        for vid in arrived:  # reached the end before it could be re-routed: enters again
            self._reenter(self._ids.index(vid))
        elapsed += time.perf_counter() - start
        self.sumo_seconds += elapsed
        on = edge >= 0
        if on.any():
            prev, nxt, offset, length = lanes.locate(edge[on], pos[on])
            targets.prev[on], targets.next[on] = prev, nxt
            targets.offset[on], targets.length[on] = offset, length
            target_xy[:] = positions(graph, targets, backend)

    def _reroute(self, j: int) -> None:
        vid, sumo = self._ids[j], self._sumo
        route = self._route_from(self._routes[j][-1])
        sumo.vehicle.changeTarget(vid, route[-1])
        self._routes[j] = tuple(sumo.vehicle.getRoute(vid))
        self.reroutes += 1

    def _reenter(self, j: int) -> None:
        vid, sumo = self._ids[j], self._sumo
        last = self._routes[j][-1]
        edges = self._route_from(last)
        name = f"route-{vid}-{self.reroutes}"
        sumo.route.add(name, edges)
        sumo.vehicle.add(vid, name, typeID=VEHICLE_TYPE, depart="now", departPos="base",
                         departLane="best", departSpeed="0")  # fmt: skip
        self._subscribed.discard(vid)
        self._routes[j] = tuple(edges)
        self.reroutes += 1

    def close(self) -> None:
        """Close SUMO (idempotent)."""
        if self.closed:
            return
        self.closed = True
        if SumoFleet._running is self:
            SumoFleet._running = None
            with contextlib.suppress(Exception):
                self._sumo.close()


def _chains_of(graph: RoadGraph):
    """The roads of ``graph`` between vertices of degree != 2, as lists of vertices."""
    csr = graph.csr
    degree = np.diff(csr.indptr)
    used = np.zeros(csr.indices.size, dtype=bool)
    twin = {}
    for u in range(degree.size):
        for s in range(csr.indptr[u], csr.indptr[u + 1]):
            twin[(u, int(csr.indices[s]))] = s
    chains = []
    for a in np.flatnonzero(degree != 2):
        for first in range(csr.indptr[a], csr.indptr[a + 1]):
            if used[first]:
                continue
            chain, s = [int(a)], first
            while True:
                used[s] = True
                cur, nxt = chain[-1], int(csr.indices[s])
                used[twin[(nxt, cur)]] = True
                chain.append(nxt)
                if degree[nxt] != 2:
                    break
                row = range(csr.indptr[nxt], csr.indptr[nxt + 1])
                s = next(t for t in row if int(csr.indices[t]) != cur)
            chains.append(chain)
    return chains


def write_net(graph: RoadGraph, path, speed: float = 13.89) -> Path:
    """A SUMO network of ``graph``'s roads, made by SUMO's ``netconvert`` (extra ``[traffic]``).

    Vertices of degree 2 become shape points of the road through them, the
    others junctions; every road has one lane each way at ``speed`` (m/s), and
    netconvert guesses the traffic lights (``--tls.guess``). Coordinates are
    the graph's plus its ``origin`` (metres).

    Returns
    -------
    Path
        ``path``, a ``.net.xml`` file.
    """
    import tempfile

    netconvert = _netconvert()
    xy = graph.xy + np.asarray(graph.origin, dtype=np.float64)
    chains = _chains_of(graph)
    junctions = sorted({c[0] for c in chains} | {c[-1] for c in chains})
    path = Path(path)
    with tempfile.TemporaryDirectory() as tmp:
        nodes = Path(tmp) / "roads.nod.xml"
        edges = Path(tmp) / "roads.edg.xml"
        nodes.write_text(
            "<nodes>\n"
            + "".join(
                f'  <node id="n{v}" x="{float(xy[v, 0])!r}" y="{float(xy[v, 1])!r}"/>\n'
                for v in junctions
            )
            + "</nodes>\n"
        )
        lines = []
        for k, chain in enumerate(chains):
            for name, c in ((f"r{k}a", chain), (f"r{k}b", chain[::-1])):
                shape = " ".join(f"{float(xy[v, 0])!r},{float(xy[v, 1])!r}" for v in c)
                lines.append(
                    f'  <edge id="{name}" from="n{c[0]}" to="n{c[-1]}" numLanes="1" '
                    f'speed="{float(speed)!r}" shape="{shape}"/>\n'
                )
        edges.write_text("<edges>\n" + "".join(lines) + "</edges>\n")
        _run_netconvert(
            [netconvert, "--node-files", str(nodes), "--edge-files", str(edges),
             "--output-file", str(path), "--tls.guess", "true", "--tls.guess.threshold", "40",
             "--offset.disable-normalization", "true", "--no-warnings", "true"],
            path,
        )  # fmt: skip
    return path


#: netconvert's options for a map from OpenStreetMap (SUMO's own advice for OSM imports):
#: car roads only, the OSM signals as traffic lights, junction clusters joined.
OSM_OPTIONS = (
    "--keep-edges.by-vclass", "passenger", "--remove-edges.isolated", "true",
    "--geometry.remove", "true", "--roundabouts.guess", "true", "--ramps.guess", "true",
    "--junctions.join", "true", "--tls.guess-signals", "true", "--tls.discard-simple", "true",
    "--tls.join", "true", "--output.street-names", "true", "--no-warnings", "true",
)  # fmt: skip


def osm_net(source, path) -> Path:
    """A SUMO network of an OpenStreetMap file, made by netconvert (extra ``[traffic]``).

    Unlike :func:`write_net`, which turns a RoadGraph into one lane each way,
    this keeps what the map says: one-way streets, lanes, speed limits
    (``maxspeed``, else netconvert's defaults per road type) and the traffic
    signals tagged in OSM (:data:`OSM_OPTIONS`). Load the result as the graph of
    a ``sumo`` run (``graph = "city.net.xml"``): vehicles depart and are sent
    only within its largest strongly connected part (``LaneMap.routable``).

    Parameters
    ----------
    source : str or Path
        An OSM XML file (``.osm``, ``.osm.gz``) or a PBF (``.osm.pbf``, read with
        pyosmium and written as XML for netconvert).
    path : str or Path
        The ``.net.xml`` to write.

    Returns
    -------
    Path
        ``path``.
    """
    import tempfile

    source, path = Path(source), Path(path)
    if not source.is_file():
        raise ConfigError(f"osm_net: {str(source)!r} is not a file")
    netconvert = _netconvert()
    with tempfile.TemporaryDirectory() as tmp:
        osm = source
        if source.name.endswith(".pbf"):
            try:
                import osmium
            except ImportError:
                raise ConfigError(
                    "reading an .osm.pbf needs pyosmium (pip install 'ctograph[roads]')"
                ) from None
            osm = Path(tmp) / "map.osm"
            with osmium.SimpleWriter(str(osm)) as writer:
                for obj in osmium.FileProcessor(str(source)):
                    writer.add(obj)
        _run_netconvert([netconvert, "--osm-files", str(osm), "--output-file", str(path),
                         *OSM_OPTIONS], path)  # fmt: skip
    return path


def _netconvert() -> str:
    """The path of SUMO's netconvert, or ConfigError naming the extra that provides it."""
    import shutil

    try:
        import sumo

        return str(Path(sumo.SUMO_HOME) / "bin" / "netconvert")
    except ImportError:
        found = shutil.which("netconvert")
    if found is None:
        raise ConfigError(
            "writing a SUMO network needs netconvert (pip install 'ctograph[traffic]')"
        )
    return found


def _run_netconvert(command: list[str], path: Path) -> None:
    import subprocess

    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        said = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise ConfigError(f"netconvert could not write {str(path)!r}: {said}")
