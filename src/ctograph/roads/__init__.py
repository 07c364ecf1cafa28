"""Real road networks: every source of a road graph, built by one builder.

``Scenario.graph`` (``--graph``) names where the road graph comes from:

- ``"delaunay"``: the paper's random graph (:func:`ctograph.graph.delaunay`);
- ``"helsinki"``: the drivable roads of a real OpenStreetMap extract of
  Helsinki, shipped with ctograph ((c) OpenStreetMap contributors, ODbL);
- the path of a road file, by its name: GraphML (``.graphml``,
  ``.graphml.gz``; osmnx's or plain), OpenStreetMap (``.osm``, ``.osm.bz2``,
  ``.osm.gz``, ``.osm.pbf``), a SUMO network (``.net.xml``, ``.net.xml.gz``);
  any other name is read as GraphML;
- in Python, a networkx graph (osmnx's MultiDiGraph included) or a
  :class:`~ctograph.graph.RoadGraph`.

Each reader makes a :class:`~ctograph.roads.network.Network` and
:func:`~ctograph.roads.build.build` makes the RoadGraph of any of them
(projection to metres, curved roads as chains, parallel roads kept, the
largest component, the field). A file's graph is cached by content
(:mod:`ctograph.roads.cache`). :func:`load` is the entry point.
"""

from __future__ import annotations

import hashlib
import os
import stat
from importlib import resources
from pathlib import Path

from ctograph.graph import GraphError, RoadGraph
from ctograph.roads import cache
from ctograph.roads.build import BUILDER_VERSION, build, projected
from ctograph.roads.graphml import read_graphml, write_graphml
from ctograph.roads.network import Network
from ctograph.roads.nxgraph import is_networkx, read_networkx

__all__ = [
    "KINDS",
    "SHIPPED",
    "Network",
    "allowed",
    "build",
    "check_source",
    "convert",
    "kind_of",
    "load",
    "read_network",
    "shipped_attribution",
    "shipped_path",
    "source_digest",
    "write_graphml",
]

#: Road maps shipped in ``ctograph/data/roads`` (see its README.md for sources and licence).
SHIPPED = {"helsinki": "helsinki.graphml.gz"}

#: What the data of each shipped map requires every figure and result made from it to credit.
SHIPPED_ATTRIBUTION = {"helsinki": "(c) OpenStreetMap contributors"}

#: File name endings -> kind of road file, longest first.
KINDS = (
    (".net.xml.gz", "sumo"),
    (".net.xml", "sumo"),
    (".osm.pbf", "osm"),
    (".osm.bz2", "osm"),
    (".osm.gz", "osm"),
    (".osm", "osm"),
    (".graphml.gz", "graphml"),
    (".graphml", "graphml"),
)
_MEMO: dict[str, RoadGraph] = {}
_MEMO_SIZE = 16


def allowed() -> str:
    """What ``graph`` may be, in words for error messages."""
    return (
        "'delaunay', " + ", ".join(repr(n) for n in SHIPPED) + " or the path of a road file "
        "(GraphML .graphml; OpenStreetMap .osm, .osm.bz2, .osm.gz, .osm.pbf; SUMO .net.xml)"
    )


def kind_of(path) -> str:
    """``"graphml"``, ``"osm"`` or ``"sumo"``, by the file's name (GraphML if unknown)."""
    name = Path(path).name.lower()
    return next((kind for end, kind in KINDS if name.endswith(end)), "graphml")


def shipped_attribution(graph) -> str:
    """The credit owed to a shipped map's data; ``""`` for any other graph spec."""
    return SHIPPED_ATTRIBUTION.get(graph, "") if isinstance(graph, str) else ""


def shipped_path(name: str) -> Path:
    """The file of a shipped map (:data:`SHIPPED`)."""
    return Path(str(resources.files("ctograph") / "data" / "roads" / SHIPPED[name]))


def _what(mode: int) -> str:
    for test, what in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a named pipe"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return what
    return "not a regular file"


def check_source(spec: str) -> str | None:
    """Why the road file ``spec`` cannot be read, or None if it is a readable regular file."""
    try:
        st = os.stat(spec)
    except FileNotFoundError:
        if os.path.islink(spec):
            return "is a broken symbolic link"
        return "no such file"
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    if not stat.S_ISREG(st.st_mode):
        what = _what(st.st_mode)
        target = os.path.realpath(spec)
        via = f" (a link to {target})" if os.path.islink(spec) else ""
        return f"is {what}{via}, not a regular file"
    if st.st_size == 0:
        return "is empty"
    if not os.access(spec, os.R_OK):
        return "cannot be read (permission denied)"
    return None


def read_network(path) -> Network:
    """The Network of a road file or a shipped map, read by the reader of its kind."""
    path = _resolve(path)
    why = check_source(str(path))
    if why is not None:
        raise GraphError(f"graph file {str(path)!r} {why}")
    kind = kind_of(path)
    if kind == "osm":
        from ctograph.roads.osm import read_osm

        return read_osm(path)
    if kind == "sumo":
        from ctograph.roads.sumo import read_sumo

        return read_sumo(path)
    return read_graphml(path)


def _resolve(source) -> Path:
    if isinstance(source, str) and source in SHIPPED:
        return shipped_path(source)
    return Path(source)


def source_digest(source) -> str:
    """sha256 (hex) of what fixes the graph: a file's bytes, or a RoadGraph's arrays."""
    if isinstance(source, RoadGraph):
        return source.digest
    path = _resolve(source)
    why = check_source(str(path))
    if why is not None:
        raise GraphError(f"graph file {str(path)!r} {why}")
    return cache.file_digest(path)


def load(source, fit: tuple[float, float] | None = None) -> RoadGraph:
    """The RoadGraph of ``source`` (module docstring), real metres unless ``fit``.

    Parameters
    ----------
    source : str, Path, networkx graph, RoadGraph or Network
        A shipped map's name, a road file, or a graph in memory.
    fit : (width, height), optional
        Rescale into ``[0, width] x [0, height]`` (field units) instead of
        keeping real coordinates.

    Raises
    ------
    GraphError
        The source cannot be read or gives no graph; one line naming it.
    """
    fit = None if fit is None else (float(fit[0]), float(fit[1]))
    if isinstance(source, RoadGraph):
        if fit is None:
            return source
        kph = None
        if source.speeds is not None:  # per undirected edge, back in km/h of its field unit
            slots = [source.slot(int(u), int(v)) for u, v in source.edges]
            kph = source.speeds[slots] * 3.6
        source = Network(source.xy, source.edges, (None,) * source.n_edges,
                         source.edge_lengths * float("nan"), source="RoadGraph", kph=kph,
                         highway=("",) * source.n_edges)  # fmt: skip
    if isinstance(source, Network):
        return build(source, fit)
    if is_networkx(source):
        return build(read_networkx(source), fit)
    if not isinstance(source, str | os.PathLike):
        raise GraphError(f"graph={source!r}: must be {allowed()}, a networkx graph or a RoadGraph")
    path = _resolve(source)
    digest = source_digest(path)
    # "speeds": graphs cached before road speeds were kept lack them; a new key skips them
    tag = f"{BUILDER_VERSION}|{kind_of(path)}|{digest}|{fit}|speeds"
    key = hashlib.sha256(tag.encode()).hexdigest()[:32]
    graph = _MEMO.get(key) or cache.read_cached(key)
    if graph is None:
        graph = build(read_network(path), fit)
        cache.write_cached(key, graph)
    if len(_MEMO) >= _MEMO_SIZE:
        _MEMO.pop(next(iter(_MEMO)))
    _MEMO[key] = graph
    return graph


def convert(source, out) -> Path:
    """Write the roads of ``source`` (a road file or a networkx graph) as projected GraphML.

    The file keeps every road with its shape, in metres (geographic sources
    are projected to their UTM zone), with its ``crs`` and attribution: a map
    read once from OpenStreetMap can be kept and shared as one small file
    (``.graphml.gz`` to compress it) that loads without the ``roads`` extra.
    """
    net = read_networkx(source) if is_networkx(source) else read_network(source)
    return write_graphml(projected(net), out)
