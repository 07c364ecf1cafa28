"""Real road maps: readers, the one builder, projection, the cache, and their errors."""

import gzip
import math
import os
import re
import textwrap

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ctograph import Scenario, roads
from ctograph.constraints import ConfigError
from ctograph.graph import GraphError, RoadGraph, delaunay, from_edges
from ctograph.roads import cache
from ctograph.roads.build import MARGIN, build
from ctograph.roads.network import Network, parse_linestring

NEEDS_ROADS = "needs the roads extra: pip install 'ctograph[roads]'"


def _pyproj():
    return pytest.importorskip("pyproj", reason=NEEDS_ROADS)


def _graphml(tmp_path, g, name="g.graphml"):
    path = tmp_path / name
    nx.write_graphml(g, path)
    return path


def _polyline_length(pts) -> float:
    d = np.diff(np.asarray(pts, dtype=float), axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


# ----------------------------------------------------------------- read-only graphs
def test_every_array_of_a_road_graph_is_read_only(triangle, tmp_path):
    g = nx.path_graph(3)
    for i in g:
        g.nodes[i].update(x=float(i), y=0.0)
    graphs = [
        triangle,
        delaunay(10, 150, 150, np.random.default_rng(0)),
        roads.load(_graphml(tmp_path, g)),
        roads.load("helsinki"),
    ]
    for graph in graphs:
        for name in ("xy", "indptr", "indices", "lengths", "edges"):
            a = getattr(graph, name)
            assert not a.flags.writeable, name
            with pytest.raises(ValueError, match="read-only"):
                a[...] = 0
        assert all(not a.flags.writeable for a in graph.csr)


def test_a_graph_made_from_a_view_does_not_share_a_writable_buffer():
    base = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    g = RoadGraph(base[:], np.array([0, 1, 3, 4]), np.array([1, 0, 2, 1]),
                  np.ones(4), np.array([[0, 1], [1, 2]]))  # fmt: skip
    base[0, 0] = 99.0
    assert g.xy[0, 0] == 0.0


def test_a_controller_cannot_change_the_graph():
    from ctograph import Simulation

    sim = Simulation(Scenario(n_steps=5), "kmeans", 0)
    with pytest.raises(ValueError, match="read-only"):
        sim.state.graph.lengths[:] = 0.0
    assert sim.run().rho == Simulation(Scenario(n_steps=5), "kmeans", 0).run().rho


# -------------------------------------------------------------------- the builder
def _net(xy, edges, shapes=None, lengths=None, **kw):
    edges = np.asarray(edges, dtype=np.int64)
    shapes = tuple(shapes) if shapes is not None else (None,) * len(edges)
    lengths = np.full(len(edges), np.nan) if lengths is None else np.asarray(lengths, float)
    return Network(np.asarray(xy, dtype=float), edges, shapes, lengths, **kw)


def test_curved_roads_become_chains_of_their_exact_length():
    arc = np.array([[0.0, 0.0], [30.0, 40.0], [60.0, 0.0], [100.0, 0.0]])
    net = _net([[0, 0], [100, 0], [100, 50]], [[0, 1], [1, 2]], shapes=[arc, None])
    g = build(net)
    assert g.n_vertices == 5 and g.n_edges == 4
    assert g.total_length == pytest.approx(_polyline_length(arc) + 50.0, rel=1e-12)
    assert g.degree.tolist() == [1, 2, 1, 2, 2]  # nodes first, then the shape points


def test_two_directions_of_a_street_merge_and_parallel_roads_are_kept():
    arc = np.array([[0.0, 0.0], [5.0, 5.0], [10.0, 0.0]])
    net = _net(
        [[0, 0], [10, 0]],
        [[0, 1], [1, 0], [0, 1], [0, 1], [1, 0]],
        shapes=[None, None, arc, None, arc[::-1]],
        lengths=[10.0, 10.0, np.nan, 12.0, np.nan],
    )
    g = build(net)
    # straight 0-1 (twice, same length: merged), curved 0-1 (twice, reversed: merged),
    # straight 0-1 stated 12 m long: another road, split at its midpoint
    assert g.n_vertices == 4 and g.n_edges == 5
    assert g.total_length == pytest.approx(10.0 + _polyline_length(arc) + 10.0)
    assert any("merged 2 repeated roads" in n for n in g.notes)
    assert any("1 parallel straight roads" in n for n in g.notes)


def test_largest_component_real_extent_and_margin():
    net = _net([[1000, 2000], [1100, 2000], [1100, 2050], [0, 0], [1, 0]],
               [[0, 1], [1, 2], [3, 4]])  # fmt: skip
    g = build(net)
    assert g.n_vertices == 3
    margin = MARGIN * 100.0
    assert g.extent == pytest.approx((100.0 + 2 * margin, 50.0 + 2 * margin))
    assert g.origin == pytest.approx((1000.0 - margin, 2000.0 - margin))
    assert g.xy.min(axis=0) == pytest.approx([margin, margin])
    assert g.lengths.max() == 100.0


def test_fit_rescales_into_the_field_keeping_the_aspect():
    net = _net([[0, 0], [10, 0], [10, 5]], [[0, 1], [1, 2]])
    g = build(net, fit=(150.0, 150.0))
    assert g.extent == (150.0, 150.0)
    assert np.allclose(sorted(set(g.xy[:, 0])), [0, 150])
    assert np.allclose(sorted(set(g.xy[:, 1])), [37.5, 112.5])


@pytest.mark.parametrize("scale", [1e308, -1.7e308, 1e-320, 5e-324 * 7])
def test_extreme_coordinates_fit_or_fail_with_one_line(scale):
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [-1.0, 1.0]]) * scale
    net = _net(xy, [[0, 1], [1, 2], [2, 3]])
    g = build(net, fit=(150.0, 150.0))
    assert np.isfinite(g.xy).all() and (g.lengths > 0).all()
    assert ((g.xy >= 0) & (g.xy <= 150)).all()
    with pytest.raises(GraphError, match="spans") as info:
        build(net)
    assert "\n" not in str(info.value) and "fit_field" in str(info.value)


def test_opposite_extremes_do_not_overflow():
    net = _net([[-1.7e308, -1.7e308], [1.7e308, 1.7e308], [1.7e308, -1.7e308]],
               [[0, 1], [1, 2]])  # fmt: skip
    g = build(net, fit=(150.0, 150.0))
    assert np.isfinite(g.xy).all() and (g.lengths > 0).all()


def test_no_road_of_positive_length_is_an_error():
    with pytest.raises(GraphError, match="no edge of positive length"):
        build(_net([[0, 0], [0, 0]], [[0, 1], [1, 1]]))


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.lists(st.tuples(st.integers(-50, 50), st.integers(-50, 50)), min_size=2, max_size=6),
        min_size=1,
        max_size=8,
    )
)
def test_built_graphs_are_valid_and_keep_the_length_of_a_single_road(polylines):
    """Any roads give a simple CSR graph inside its field; a single road keeps its length."""
    pts = [np.array(p, dtype=float) for p in polylines]
    ends = np.array([[p[0], p[-1]] for p in pts]).reshape(-1, 2)
    edges = np.arange(2 * len(pts)).reshape(-1, 2)
    net = _net(ends, edges, shapes=pts)
    try:
        g = build(net)
    except GraphError as exc:
        assert "positive length" in str(exc) or "spans" in str(exc)
        return
    assert (g.lengths > 0).all()
    assert np.array_equal(np.diff(g.indptr), np.bincount(g.edges.ravel(), minlength=g.n_vertices))
    assert ((g.xy >= 0) & (g.xy <= np.array(g.extent))).all()
    assert nx.is_connected(g.to_networkx())
    if len(pts) == 1:
        dedup = pts[0][np.r_[True, (np.diff(pts[0], axis=0) != 0).any(axis=1)]]
        assert g.total_length == pytest.approx(_polyline_length(dedup), rel=1e-9)


# -------------------------------------------------------------------------- GraphML
def _osmnx_style(tmp_path):
    """An osmnx-like GraphML: lon/lat in x/y, crs, curved geometry, geodesic lengths."""
    pyproj = _pyproj()
    geod = pyproj.Geod(ellps="WGS84")
    lon0, lat0 = 24.94, 60.17
    nodes = {1: (lon0, lat0), 2: (lon0 + 0.01, lat0), 3: (lon0 + 0.01, lat0 + 0.005)}
    g = nx.MultiDiGraph(crs="epsg:4326")
    for n, (x, y) in nodes.items():
        g.add_node(n, x=x, y=y)
    curve = [
        (lon0 + 0.01 * t, lat0 + 0.002 * math.sin(math.pi * t))
        for t in np.linspace(0, 1, 9).tolist()
    ]
    wkt = "LINESTRING (" + ", ".join(f"{x!r} {y!r}" for x, y in curve) + ")"
    lon, lat = np.array(curve).T
    curved = float(np.sum(geod.inv(lon[:-1], lat[:-1], lon[1:], lat[1:])[2]))
    straight = float(geod.inv(lon0 + 0.01, lat0, lon0 + 0.01, lat0 + 0.005)[2])
    g.add_edge(1, 2, geometry=wkt, length=curved)
    g.add_edge(
        2,
        1,
        geometry="LINESTRING (" + ", ".join(f"{x!r} {y!r}" for x, y in curve[::-1]) + ")",
        length=curved,
    )  # noqa: E501
    g.add_edge(2, 3, length=straight)
    g.add_edge(3, 2, length=straight)
    return _graphml(tmp_path, g, "osmnx.graphml"), curved + straight


def test_geographic_graphml_is_projected_to_utm_and_keeps_its_length(tmp_path):
    path, stated = _osmnx_style(tmp_path)
    g = roads.load(path)
    assert g.crs == "EPSG:32635"
    assert abs(g.total_length - stated) / stated < 0.005
    assert any("projected from epsg:4326 to EPSG:32635" in n for n in g.notes)
    assert any("stated by the source" in n for n in g.notes)
    # 0.01 degree of longitude at 60 N and 0.005 degree of latitude are both ~555 m (the
    # UTM grid is turned ~1.7 degrees from true north there, which widens the box a little)
    for side in g.extent:
        assert 550 * (1 + 2 * MARGIN) < side < 590 * (1 + 2 * MARGIN)


def test_lon_lat_node_attributes_are_degrees(tmp_path):
    _pyproj()
    g = nx.Graph()
    g.add_node("a", lon=24.94, lat=60.17)
    g.add_node("b", lon=24.95, lat=60.17)
    g.add_edge("a", "b")
    road = roads.load(_graphml(tmp_path, g))
    assert road.crs == "EPSG:32635" and road.lengths[0] == pytest.approx(553.6, rel=0.01)


def test_linestring_parsing():
    assert parse_linestring("LINESTRING (0 0, 1.5 2)", "w").tolist() == [[0, 0], [1.5, 2]]
    for bad in ("POINT (0 0)", "LINESTRING (0 0)", "LINESTRING (0 a, 1 1)", "LINESTRING (0, 1 1)"):
        with pytest.raises(GraphError):
            parse_linestring(bad, "w")


HOSTILE = {
    "bomb": '<?xml version="1.0"?><!DOCTYPE g [<!ENTITY a "aaaaaaaaaa">'
    + "".join(
        f'<!ENTITY {c}{i} "{("&" + (c + str(i - 1) if i else "a") + ";") * 10}">'
        for c in "b"
        for i in range(8)
    )  # fmt: skip
    + ']><graphml><graph><node id="&b7;"/></graph></graphml>',
    "external": '<?xml version="1.0"?><!DOCTYPE g [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
    '<graphml><graph><node id="&x;"/></graph></graphml>',
    "doctype": '<?xml version="1.0"?><!DOCTYPE graphml SYSTEM "http://example.invalid/g.dtd">'
    "<graphml><graph/></graphml>",
}


@pytest.mark.parametrize("kind", sorted(HOSTILE))
def test_hostile_xml_is_refused(tmp_path, kind):
    path = tmp_path / f"{kind}.graphml"
    path.write_text(HOSTILE[kind])
    with pytest.raises(GraphError, match="declares a document type or entities"):
        roads.load(path)


MALFORMED = {
    "truncated.graphml": ('<graphml><graph><node id="a">', "not valid GraphML"),
    "root.graphml": ("<svg></svg>", "is not GraphML"),
    "nested.graphml": ('<graphml><graph><node id="a"><graph/></node></graph></graphml>', "nested"),
    "hyper.graphml": ("<graphml><graph><hyperedge/></graph></graphml>", "hyperedge"),
    "noid.graphml": ("<graphml><graph><node/></graph></graphml>", "without an id"),
    "dup.graphml": (
        '<graphml><key id="x" for="node" attr.name="x"/><key id="y" for="node" attr.name="y"/>'
        '<graph><node id="a"><data key="x">0</data><data key="y">0</data></node>'
        '<node id="a"><data key="x">1</data><data key="y">0</data></node></graph></graphml>',
        "node id 'a' appears twice",
    ),
    "dangling.graphml": (
        '<graphml><key id="x" for="node" attr.name="x"/><key id="y" for="node" attr.name="y"/>'
        '<graph><node id="a"><data key="x">0</data><data key="y">0</data></node>'
        '<edge source="a" target="zz"/></graph></graphml>',
        "names node 'zz'",
    ),
    "nonode.graphml": ("<graphml><graph/></graphml>", "has no nodes"),
    "inf.graphml": (
        '<graphml><key id="x" for="node" attr.name="x"/><key id="y" for="node" attr.name="y"/>'
        '<graph><node id="a"><data key="x">1e999</data><data key="y">0</data></node>'
        "</graph></graphml>",
        "not finite",
    ),
    "badgzip.graphml.gz": ("not gzip at all", "not a valid gzip file"),
}


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_graphml_is_one_line(tmp_path, name):
    text, words = MALFORMED[name]
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(GraphError, match=words) as info:
        roads.load(path)
    assert "\n" not in str(info.value)


def test_graphml_defaults_gzip_and_round_trip(tmp_path):
    net = _net([[0, 0], [10, 0], [10, 10]], [[0, 1], [1, 2]],
               shapes=[np.array([[0, 0], [5, 3], [10, 0]]), None], lengths=[12.0, np.nan],
               crs="EPSG:3067", attribution="test data")  # fmt: skip
    path = roads.write_graphml(net, tmp_path / "net.graphml.gz")
    with gzip.open(path) as f:
        assert f.read(5) == b"<?xml"
    back = roads.read_network(path)
    assert np.array_equal(back.xy, net.xy) and np.array_equal(back.edges, net.edges)
    assert np.array_equal(back.shapes[0], net.shapes[0]) and back.shapes[1] is None
    assert back.crs == "EPSG:3067" and back.attribution == "test data"
    a, b = build(net), roads.load(path)
    assert np.array_equal(a.xy, b.xy) and np.array_equal(a.edges, b.edges)
    assert b.attribution == "test data"


# ---------------------------------------------------------------- files and the scenario
def test_non_regular_files_say_what_they_are(tmp_path):
    link = tmp_path / "zero.graphml"
    link.symlink_to("/dev/zero")
    fifo = tmp_path / "pipe.graphml"
    os.mkfifo(fifo)
    broken = tmp_path / "broken.graphml"
    broken.symlink_to(tmp_path / "nowhere")
    cases = {link: "character device (a link to /dev/zero)", fifo: "named pipe",
             tmp_path: "directory", broken: "broken symbolic link"}  # fmt: skip
    for path, words in cases.items():
        with pytest.raises(ConfigError, match=re.escape(words)) as info:
            Scenario(graph=str(path))
        assert str(info.value).startswith(f"graph={str(path)!r}: ")
        with pytest.raises(GraphError, match=re.escape(words)):
            roads.load(path)


def test_a_map_scenario_takes_its_field_from_the_map():
    s = Scenario(graph="helsinki")
    g = roads.load("helsinki")
    assert (s.width, s.height) == g.extent and s.graph_digest == roads.source_digest("helsinki")
    assert g.attribution == "(c) OpenStreetMap contributors"
    with pytest.raises(ConfigError, match="keeps its real extent"):
        Scenario(graph="helsinki", width=500.0)
    fitted = Scenario(graph="helsinki", fit_field=True)
    assert (fitted.width, fitted.height) == (150.0, 150.0)
    # a changed graph or fit_field recomputes the field
    assert s.replace(graph="delaunay").width == 150.0
    assert s.replace(fit_field=True).width == 150.0
    assert fitted.replace(fit_field=False).width == g.extent[0]


def test_networkx_and_road_graphs_in_python(tmp_path):
    g = nx.MultiDiGraph()

    class Line:  # what shapely's LineString offers: .coords
        coords = [(0.0, 0.0), (50.0, 20.0), (100.0, 0.0)]

    g.add_node("a", x=0.0, y=0.0)
    g.add_node("b", x=100.0, y=0.0)
    g.add_node("c", x=100.0, y=80.0)
    g.add_edge("a", "b", geometry=Line())
    g.add_edge("b", "c")
    s = Scenario(graph=g, n_steps=20, n_targets=3)
    assert isinstance(s.graph, RoadGraph) and s.graph.n_vertices == 4
    assert s.to_dict()["graph"].startswith("roadgraph:")
    from ctograph import simulate

    assert 0.0 <= simulate(s, "kmeans", 0).rho <= 1.0
    road = from_edges([[0, 0], [10, 0], [10, 10]], [[0, 1], [1, 2]])
    with pytest.raises(ConfigError, match="leave the field"):
        Scenario(graph=road, width=5.0)
    assert Scenario(graph=road).graph is road


def test_a_changed_file_is_refused_by_the_world_and_gets_new_keys(tmp_path):
    from ctograph import ControllerSpec
    from ctograph.experiments.sweep import run_key
    from ctograph.world import World

    g = nx.path_graph(4)
    for i in g:
        g.nodes[i].update(x=10.0 * i, y=0.0)
    path = _graphml(tmp_path, g)
    s = Scenario(graph=str(path), n_steps=10)
    spec = ControllerSpec("kmeans")
    key = run_key(s, spec, 0)
    moved = tmp_path / "elsewhere.graphml"
    path.rename(moved)
    assert run_key(Scenario(graph=str(moved), n_steps=10), spec, 0) == key
    g.nodes[3]["x"] = 35.0
    nx.write_graphml(g, moved)
    assert run_key(Scenario(graph=str(moved), n_steps=10), spec, 0) != key
    stale = Scenario(graph=str(moved), n_steps=10, graph_digest=s.graph_digest,
                     width=s.width, height=s.height)  # fmt: skip
    with pytest.raises(GraphError, match="changed since"):
        World.build(stale, 0)


def test_delaunay_keys_are_those_of_0_2():
    """Fields added for maps and units leave the keys of earlier runs as they were."""
    from ctograph import ControllerSpec
    from ctograph.experiments.sweep import cell_key, run_key

    assert run_key(Scenario(), ControllerSpec("hchp"), 0) == "f3fe70c5b1b89b72"
    assert cell_key(Scenario(sensor_range=5.0)) == "d3c58517d39f"
    assert run_key(Scenario(seconds_per_step=1.0), ControllerSpec("hchp"), 0) != (
        run_key(Scenario(), ControllerSpec("hchp"), 0)
    )


# ------------------------------------------------------------------------- the cache
def test_second_load_comes_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CTOGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    g = nx.path_graph(5)
    for i in g:
        g.nodes[i].update(x=float(i), y=float(i % 2))
    path = _graphml(tmp_path, g)
    first = roads.load(path)
    assert len(list((tmp_path / "cache" / "roads").glob("*.npz"))) == 1
    roads._MEMO.clear()

    def no_build(*_a, **_k):
        raise AssertionError("built again")

    monkeypatch.setattr(roads, "build", no_build)
    again = roads.load(path)
    assert np.array_equal(first.xy, again.xy) and first.notes == again.notes
    assert not again.xy.flags.writeable
    # a corrupt cache file is rebuilt, not trusted
    monkeypatch.undo()
    monkeypatch.setenv("CTOGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    roads._MEMO.clear()
    for f in (tmp_path / "cache" / "roads").glob("*.npz"):
        f.write_bytes(b"junk")
    assert np.array_equal(roads.load(path).xy, first.xy)


def test_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("CTOGRAPH_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache.cache_dir() == tmp_path / "ctograph" / "roads"


# ------------------------------------------------------------- OpenStreetMap and SUMO
OSM = """<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6">
  <node id="1" lat="60.1700" lon="24.9400"/>
  <node id="2" lat="60.1700" lon="24.9410"/>
  <node id="3" lat="60.1705" lon="24.9420"/>
  <node id="4" lat="60.1710" lon="24.9420"/>
  <node id="5" lat="60.1710" lon="24.9400"/>
  <node id="6" lat="60.1690" lon="24.9400"/>
  <way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><nd ref="4"/>
    <tag k="highway" v="residential"/></way>
  <way id="11"><nd ref="4"/><nd ref="5"/><nd ref="1"/><tag k="highway" v="primary"/></way>
  <way id="12"><nd ref="1"/><nd ref="6"/><tag k="highway" v="footway"/></way>
  <way id="13"><nd ref="2"/><nd ref="6"/><tag k="highway" v="service"/>
    <tag k="service" v="parking_aisle"/></way>
</osm>
"""


@pytest.mark.parametrize("name", ["city.osm", "city.osm.gz", "city.osm.bz2"])
def test_openstreetmap_drivable_roads_with_their_shapes(tmp_path, name):
    pytest.importorskip("osmium", reason=NEEDS_ROADS)
    _pyproj()
    import bz2

    path = tmp_path / name
    data = OSM.encode()
    path.write_bytes(gzip.compress(data) if name.endswith(".gz")
                     else bz2.compress(data) if name.endswith(".bz2") else data)  # fmt: skip
    net = roads.read_network(path)
    assert net.geographic and net.attribution == "(c) OpenStreetMap contributors"
    assert net.n_nodes == 2 and net.n_edges == 2  # junctions 1 and 4; footway and aisle out
    g = roads.load(path)
    assert g.n_vertices == 5 and g.n_edges == 5 and g.crs == "EPSG:32635"


def test_openstreetmap_errors(tmp_path):
    pytest.importorskip("osmium", reason=NEEDS_ROADS)
    bad = tmp_path / "bad.osm.pbf"
    bad.write_bytes(b"\x00\x01 not a pbf")
    with pytest.raises(GraphError, match="not a valid OpenStreetMap file"):
        roads.load(bad)
    empty = tmp_path / "paths.osm"
    empty.write_text(OSM.replace("residential", "footway").replace("primary", "path"))
    with pytest.raises(GraphError, match="no drivable road"):
        roads.load(empty)


SUMO = """<?xml version="1.0" encoding="UTF-8"?>
<net version="1.20">
  <location netOffset="0.00,0.00" convBoundary="0,0,100,80" origBoundary="0,0,100,80"
            projParameter="!"/>
  <edge id="ab" from="a" to="b" priority="1">
    <lane id="ab_0" index="0" speed="13.9" length="120.0" shape="0,0 50,30 100,0"/>
  </edge>
  <edge id="ba" from="b" to="a" priority="1">
    <lane id="ba_0" index="0" speed="13.9" length="120.0" shape="100,0 50,27 0,0"/>
  </edge>
  <edge id="bc" from="b" to="c" priority="1">
    <lane id="bc_0" index="0" speed="13.9" length="80.0" shape="100,0 100,80"/>
  </edge>
  <edge id="walk" from="a" to="c" priority="1">
    <lane id="walk_0" index="0" allow="pedestrian" speed="2" length="128" shape="0,0 100,80"/>
  </edge>
  <junction id="a" type="priority" x="0" y="0" incLanes="ba_0" intLanes="" shape=""/>
  <junction id="b" type="priority" x="100" y="0" incLanes="ab_0" intLanes="" shape=""/>
  <junction id="c" type="dead_end" x="100" y="80" incLanes="bc_0" intLanes="" shape=""/>
</net>
"""


@pytest.mark.parametrize("name", ["bomb.osm", "bomb.net.xml"])
def test_hostile_xml_in_osm_and_sumo_files_is_refused(tmp_path, name):
    pytest.importorskip("osmium" if name.endswith(".osm") else "sumolib", reason=NEEDS_ROADS)
    path = tmp_path / name
    path.write_text(HOSTILE["bomb"].replace("graphml", "osm" if name.endswith(".osm") else "net"))
    with pytest.raises(GraphError, match="entit") as info:
        roads.load(path)
    assert "\n" not in str(info.value)


def test_sumo_network_one_road_per_street(tmp_path):
    pytest.importorskip("sumolib", reason=NEEDS_ROADS)
    path = tmp_path / "town.net.xml"
    path.write_text(SUMO)
    g = roads.load(path)
    # a-b once (the two directions of one street) with its shape, b-c straight, no footpath
    assert g.n_vertices == 4 and g.n_edges == 3
    assert g.total_length == pytest.approx(2 * math.hypot(50, 30) + 80)
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge")
    with pytest.raises(GraphError, match="not a valid SUMO network"):
        roads.load(bad)


# ---------------------------------------------------------------------- the CLI
def _cli(args, capsys):
    from ctograph.cli import main

    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_bad_road_files_are_one_line_exit_2(tmp_path, capsys):
    link = tmp_path / "zero.graphml"
    link.symlink_to("/dev/zero")
    dup = tmp_path / "dup.graphml"
    dup.write_text(MALFORMED["dup.graphml"][0])
    bomb = tmp_path / "bomb.graphml"
    bomb.write_text(HOSTILE["bomb"])
    for path, words in ((link, "character device"), (dup, "appears twice"),
                        (bomb, "document type")):  # fmt: skip
        before = set(tmp_path.iterdir())
        code, out, err = _cli(["run", "--graph", str(path), "--steps", "5"], capsys)
        assert code == 2 and out == "" and words in err
        assert err.startswith("ctograph: error: ") and err.count("\n") == 1
        assert set(tmp_path.iterdir()) == before


def test_run_file_paths_are_relative_to_the_file(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "cfg"
    folder.mkdir()
    g = nx.cycle_graph(4)
    for i, (x, y) in enumerate([(0, 0), (100, 0), (100, 100), (0, 100)]):
        g.nodes[i].update(x=float(x), y=float(y))
    _graphml(folder, g, "square.graphml")
    (folder / "run.toml").write_text('graph = "square.graphml"\nn_steps = 10\n')
    monkeypatch.chdir(tmp_path)
    import json

    code, out, _ = _cli(["run", "--config", "cfg/run.toml", "--json"], capsys)
    assert code == 0
    assert json.loads(out)["scenario"]["graph"] == str(folder / "square.graphml")
    assert Scenario.from_toml(folder / "run.toml").graph == str(folder / "square.graphml")


def test_sweep_paths_relative_and_store_readable_after_the_file_moves(tmp_path, monkeypatch):
    from ctograph.experiments.results import Results
    from ctograph.experiments.runner import run_sweep
    from ctograph.experiments.store import load
    from ctograph.experiments.sweep import load_sweep

    folder = tmp_path / "exp"
    folder.mkdir()
    g = nx.cycle_graph(5)
    for i in g:
        g.nodes[i].update(x=40.0 * math.cos(i), y=40.0 * math.sin(i))
    _graphml(folder, g, "ring.graphml")
    (folder / "s.toml").write_text(
        textwrap.dedent(
            """
            seeds = [0, 1]
            [base]
            graph = "ring.graphml"
            n_steps = 20
            [vary]
            sensor_range = [5.0, 10.0]
            [[controllers]]
            name = "kmeans"
            """
        )
    )
    monkeypatch.chdir(tmp_path)
    sweep = load_sweep("exp/s.toml")
    assert sweep.base.graph == str(folder / "ring.graphml")
    out = tmp_path / "store"
    run_sweep(sweep, out, jobs=1, quiet=True)
    (folder / "ring.graphml").rename(tmp_path / "moved.graphml")
    res = Results.from_store(out)
    assert np.isfinite(res.rho).all() and res.rho.shape == (2, 1, 2)
    rows = load(out)
    assert len(rows) == 4 and set(rows["graph_digest"]) == {sweep.base.graph_digest}


def test_reports_of_a_sweep_on_a_shipped_map_credit_its_data(tmp_path):
    from ctograph.experiments.markdown import to_markdown
    from ctograph.experiments.results import Results
    from ctograph.experiments.runner import run_sweep
    from ctograph.experiments.sweep import parse_sweep
    from ctograph.experiments.tables import map_credit

    assert roads.shipped_attribution("helsinki") == "(c) OpenStreetMap contributors"
    assert roads.shipped_attribution("delaunay") == roads.shipped_attribution(None) == ""
    base = {"n_steps": 10, "n_targets": 5, "n_observers": 2}
    spec = {"name": "s", "seeds": [0], "controllers": [{"name": "kmeans"}]}
    on_map = parse_sweep({**spec, "base": {**base, "graph": "helsinki", "u_turns": False}})
    mixed = parse_sweep({**spec, "base": base, "vary": {"graph": ["delaunay", "helsinki"]}})
    plain = parse_sweep({**spec, "base": base})
    credit = "Map data (c) OpenStreetMap contributors (ODbL)"
    assert map_credit(on_map) == map_credit(mixed) == credit and map_credit(plain) == ""
    for sweep, credited in ((on_map, True), (plain, False)):
        out = tmp_path / sweep.base.graph
        run_sweep(sweep, out, jobs=1, quiet=True)
        assert (credit in to_markdown(Results.from_store(out))) is credited
