import networkx as nx
import numpy as np
import pytest

from ctograph.graph import GraphError, delaunay, from_edges
from ctograph.roads import load


def from_graphml(path, width, height):
    return load(path, fit=(width, height))


def test_csr_is_symmetric_and_sorted(triangle):
    g = triangle
    assert g.n_vertices == 3 and g.n_edges == 3
    assert g.indptr.tolist() == [0, 2, 4, 6]
    assert g.indices.tolist() == [1, 2, 0, 2, 0, 1]
    assert g.lengths.tolist() == [3.0, 4.0, 3.0, 5.0, 4.0, 5.0]
    assert g.edges.tolist() == [[0, 1], [0, 2], [1, 2]]
    assert g.slot(2, 1) == 5
    with pytest.raises(KeyError):
        from_edges([[0, 0], [1, 0], [2, 0]], [[0, 1], [1, 2]]).slot(0, 2)


def test_duplicates_and_self_loops_removed():
    g = from_edges([[0, 0], [1, 0]], [[0, 1], [1, 0], [0, 0]])
    assert g.n_edges == 1 and g.indices.tolist() == [1, 0]


def test_delaunay_is_planar_connected_and_reproducible():
    a = delaunay(40, 150, 150, np.random.default_rng(1))
    b = delaunay(40, 150, 150, np.random.default_rng(1))
    assert np.array_equal(a.xy, b.xy) and np.array_equal(a.edges, b.edges)
    g = a.to_networkx()
    assert nx.is_connected(g) and nx.check_planarity(g)[0]
    assert ((a.xy >= 0) & (a.xy <= 150)).all()
    # a triangulation of V points with h on the hull has 3V - 3 - h edges
    from scipy.spatial import ConvexHull

    h = len(ConvexHull(a.xy).vertices)
    assert a.n_edges == 3 * 40 - 3 - h


def test_delaunay_degenerate_draws_are_redrawn_or_rejected():
    class Collinear:
        def uniform(self, low, high, size):
            n = size[0]
            return np.column_stack([np.arange(n, dtype=float), np.arange(n, dtype=float)])

    with pytest.raises(GraphError, match="non-degenerate"):
        delaunay(5, 10, 10, Collinear(), max_tries=3)
    with pytest.raises(GraphError, match=">= 3"):
        delaunay(2, 10, 10, np.random.default_rng(0))


def _write(tmp_path, g, name="g.graphml"):
    p = tmp_path / name
    nx.write_graphml(g, p)
    return p


def test_graphml_scaled_with_aspect_and_largest_component(tmp_path):
    g = nx.Graph()
    for i, (x, y) in enumerate([(0, 0), (10, 0), (10, 5), (0, 5), (100, 100), (101, 100)]):
        g.add_node(f"n{i}", x=x, y=y)
    g.add_edges_from([("n0", "n1"), ("n1", "n2"), ("n2", "n3"), ("n3", "n0"), ("n4", "n5")])
    road = from_graphml(_write(tmp_path, g), 150, 150)
    assert road.n_vertices == 4 and road.n_edges == 4
    assert any("largest connected component" in n and "2 vertices dropped" in n for n in road.notes)
    # 10 x 5 box scaled by 15 to 150 x 75, centred vertically
    assert np.allclose(sorted(set(road.xy[:, 0])), [0, 150])
    assert np.allclose(sorted(set(road.xy[:, 1])), [37.5, 112.5])


def test_graphml_errors(tmp_path):
    with pytest.raises(GraphError, match="no such file"):
        from_graphml(tmp_path / "missing.graphml", 1, 1)
    empty = tmp_path / "empty.graphml"
    empty.write_text("")
    with pytest.raises(GraphError, match="empty"):
        from_graphml(empty, 1, 1)
    junk = tmp_path / "junk.graphml"
    junk.write_text("this is not xml <<<")
    with pytest.raises(GraphError, match="not valid GraphML"):
        from_graphml(junk, 1, 1)
    g = nx.Graph()
    g.add_edge("a", "b")
    with pytest.raises(GraphError, match="no 'x'/'y'"):
        from_graphml(_write(tmp_path, g, "nocoord.graphml"), 1, 1)
    g = nx.Graph()
    g.add_node("a", x=0.0, y=0.0)
    g.add_node("b", x=1.0, y=1.0)
    with pytest.raises(GraphError, match="no edge"):
        from_graphml(_write(tmp_path, g, "noedge.graphml"), 1, 1)
    g.nodes["a"]["x"] = "abc"
    g.add_edge("a", "b")
    with pytest.raises(GraphError, match="not a number"):
        from_graphml(_write(tmp_path, g, "badnum.graphml"), 1, 1)
