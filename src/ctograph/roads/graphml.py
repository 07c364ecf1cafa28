"""GraphML files (osmnx's or plain) read as a :class:`~ctograph.roads.network.Network`.

The file is streamed through expat, with every declaration of a document
type or an entity refused before it is used, so neither an entity bomb nor
an external entity is ever expanded (GraphML needs neither). Node ids must be
unique: GraphML says so, and a repeated id would silently merge two places.
``.graphml.gz`` is read through gzip. Attribute meanings are those of
:func:`~ctograph.roads.network.from_records`; :func:`write_graphml` writes a
Network back in the same form (osmnx's attribute names).
"""

from __future__ import annotations

import gzip
import html
from pathlib import Path
from xml.parsers import expat

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.graph import GraphError
from ctograph.roads.network import Network, from_records

__all__ = ["read_graphml", "write_graphml"]


class _Refused(Exception):
    pass


def _local(name: str) -> str:
    return name.rsplit(":", 1)[-1]


class _Reader:
    """expat callbacks collecting keys, graph data, node and edge records."""

    def __init__(self):
        self.keys: dict[str, str] = {}  # key id -> attribute name
        self.defaults: dict[str, dict[str, str]] = {"node": {}, "edge": {}, "graph": {}}
        self.key_for: dict[str, str] = {}
        self.graph: dict[str, str] = {}
        self.nodes: list[tuple[str, dict]] = []
        self.edges: list[tuple[str, str, dict]] = []
        self.stack: list[str] = []
        self.current: dict | None = None
        self.data_key: str | None = None
        self.text: list[str] = []
        self.key_id: str | None = None
        self.depth_graph = 0

    def start(self, name, attrs):
        tag = _local(name)
        if not self.stack and tag != "graphml":
            raise _Refused(f"is not GraphML (its root element is <{tag}>)")
        parent = self.stack[-1] if self.stack else ""
        self.stack.append(tag)
        if tag == "key":
            kid = attrs.get("id", "")
            self.keys[kid] = attrs.get("attr.name", kid)
            self.key_for[kid] = attrs.get("for", "all")
            self.key_id = kid
        elif tag == "default" and parent == "key":
            self.text = []
        elif tag == "graph":
            self.depth_graph += 1
            if self.depth_graph > 1:
                raise _Refused("holds a nested graph (not supported: give one flat graph)")
            self.current = self.graph
        elif tag == "node":
            if "id" not in attrs:
                raise _Refused("has a node without an id")
            self.current = {}
            self.nodes.append((attrs["id"], self.current))
        elif tag == "edge":
            if "source" not in attrs or "target" not in attrs:
                raise _Refused("has an edge without source or target")
            self.current = {}
            self.edges.append((attrs["source"], attrs["target"], self.current))
        elif tag == "hyperedge":
            raise _Refused("holds a hyperedge (not supported)")
        elif tag == "data":
            self.data_key = attrs.get("key", "")
            self.text = []

    def end(self, name):
        tag = self.stack.pop()
        if tag == "data" and self.current is not None:
            self.current[self.keys.get(self.data_key, self.data_key)] = "".join(self.text)
            self.data_key = None
        elif tag == "default" and self.key_id is not None:
            kind = self.key_for.get(self.key_id, "all")
            for k in ("node", "edge", "graph") if kind == "all" else (kind,):
                if k in self.defaults:
                    self.defaults[k][self.keys[self.key_id]] = "".join(self.text)
        elif tag in ("node", "edge"):
            self.current = self.graph if self.depth_graph else None
        elif tag == "graph":
            self.current = None

    def chars(self, text):
        if self.data_key is not None or (self.stack and self.stack[-1] == "default"):
            self.text.append(text)


def _refuse_dtd(*_args):
    raise _Refused("declares a document type or entities (GraphML needs none; refused)")


def read_graphml(path) -> Network:
    """Read a GraphML file (``.graphml`` or ``.graphml.gz``) as a Network.

    Raises
    ------
    GraphError
        One line naming the file: not XML, not GraphML, a DTD or entity
        declaration, a nested graph, a repeated node id, a node without
        coordinates, an edge naming a missing node.
    """
    path = Path(path)
    source = f"graph file {str(path)!r}"
    reader = _Reader()
    parser = expat.ParserCreate()
    parser.StartElementHandler = reader.start
    parser.EndElementHandler = reader.end
    parser.CharacterDataHandler = reader.chars
    parser.StartDoctypeDeclHandler = _refuse_dtd
    parser.EntityDeclHandler = _refuse_dtd
    parser.ExternalEntityRefHandler = _refuse_dtd
    parser.buffer_text = True
    opener = gzip.open if path.name.lower().endswith(".gz") else open
    try:
        with opener(path, "rb") as f:
            parser.ParseFile(f)
    except _Refused as exc:
        raise GraphError(f"{source} {exc}") from None
    except expat.ExpatError as exc:
        raise GraphError(f"{source} is not valid GraphML: {exc}") from None
    except (gzip.BadGzipFile, EOFError) as exc:
        raise GraphError(f"{source} is not a valid gzip file ({exc})") from None
    except OSError as exc:
        raise GraphError(f"{source} cannot be read ({exc.strerror or exc})") from None
    if reader.stack:
        raise GraphError(f"{source} is not valid GraphML: the file ends inside an element")
    nodes = ((nid, {**reader.defaults["node"], **d}) for nid, d in reader.nodes)
    edges = ((a, b, {**reader.defaults["edge"], **d}) for a, b, d in reader.edges)
    return from_records(nodes, edges, {**reader.defaults["graph"], **reader.graph}, source)


def _fmt(x: float) -> str:
    return repr(float(x))


def write_graphml(net: Network, path) -> Path:
    """Write ``net`` as GraphML (gzip-compressed if ``path`` ends in ``.gz``), atomically.

    Nodes carry ``x``/``y``, roads ``geometry`` (WKT, curved roads only) and
    ``length``, ``highway`` and ``speed_kph`` (the speed the source states, km/h)
    where stated; the graph carries ``crs`` and ``attribution``.
    Reading the file back gives the same Network.
    """
    path = Path(path)
    lines = [
        '<?xml version="1.0" encoding="utf-8"?>',
        '<graphml xmlns="http://graphml.graphdrawing.org/xmlns">',
        '<key id="crs" for="graph" attr.name="crs" attr.type="string"/>',
        '<key id="attribution" for="graph" attr.name="attribution" attr.type="string"/>',
        '<key id="x" for="node" attr.name="x" attr.type="double"/>',
        '<key id="y" for="node" attr.name="y" attr.type="double"/>',
        '<key id="geometry" for="edge" attr.name="geometry" attr.type="string"/>',
        '<key id="length" for="edge" attr.name="length" attr.type="double"/>',
        '<key id="highway" for="edge" attr.name="highway" attr.type="string"/>',
        '<key id="speed_kph" for="edge" attr.name="speed_kph" attr.type="double"/>',
        '<graph edgedefault="undirected">',
        f'<data key="crs">{html.escape(net.crs)}</data>',
        f'<data key="attribution">{html.escape(net.attribution)}</data>',
    ]
    for i, (x, y) in enumerate(net.xy):
        lines.append(
            f'<node id="{i}"><data key="x">{_fmt(x)}</data><data key="y">{_fmt(y)}</data></node>'
        )
    highway = net.highway or ("",) * net.n_edges
    kph = net.kph if net.kph is not None else np.full(net.n_edges, np.nan)
    rows = zip(net.edges, net.shapes, net.lengths, highway, kph, strict=True)
    for (u, v), shape, length, cls, speed in rows:
        data = ""
        if shape is not None and shape.shape[0] > 2:
            wkt = ", ".join(f"{_fmt(a)} {_fmt(b)}" for a, b in shape)
            data += f'<data key="geometry">LINESTRING ({wkt})</data>'
        if np.isfinite(length):
            data += f'<data key="length">{_fmt(length)}</data>'
        if cls:
            data += f'<data key="highway">{html.escape(cls)}</data>'
        if np.isfinite(speed):
            data += f'<data key="speed_kph">{_fmt(speed)}</data>'
        lines.append(f'<edge source="{u}" target="{v}">{data}</edge>')
    lines += ["</graph>", "</graphml>", ""]
    text = "\n".join(lines).encode("utf-8")
    with atomic_path(path) as tmp:
        if path.name.lower().endswith(".gz"):
            with gzip.GzipFile(tmp, "wb", mtime=0) as f:
                f.write(text)
        else:
            tmp.write_bytes(text)
    return path
