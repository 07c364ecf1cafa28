"""docs/model.md §2, rule by rule, on hand-made graphs."""

import numpy as np
import pytest

from ctograph import targets
from ctograph._kernels.random import uniform_np
from ctograph.targets import TargetState


def _state(prev, nxt, offset, length):
    return TargetState(
        np.array(prev, dtype=np.int64),
        np.array(nxt, dtype=np.int64),
        np.array(offset, dtype=float),
        np.array(length, dtype=float),
        np.zeros(len(prev), dtype=np.int64),
    )


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_moves_along_edge_without_vertex(path3, backend):
    s = _state([0], [1], [0.5], [3.0])
    targets.advance(path3, s, 1.0, True, key=1, backend=backend)
    assert (s.prev[0], s.next[0], s.offset[0], s.decisions[0]) == (0, 1, 1.5, 0)
    assert np.allclose(targets.positions(path3, s, backend), [[1.5, 0.0]])


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_carry_over_across_two_vertices_in_one_step(path3, backend):
    # on 1->0 at 2.5 of 3 (0.5 from leaf 0), speed 5: reach 0 (0.5), forced back
    # to 1 (3.0 more, total 3.5), at vertex 1 pick 0 or 2, 1.5 left on the new edge
    s = _state([1], [0], [2.5], [3.0])
    targets.advance(path3, s, 5.0, True, key=7, backend=backend)
    assert s.decisions[0] == 2
    assert s.prev[0] == 1 and s.next[0] in (0, 2)
    assert s.offset[0] == pytest.approx(1.5)
    # which branch was taken follows the documented draw
    u = uniform_np(7, 0, 1)
    assert s.next[0] == [0, 2][int(u * 2)]


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_reaching_vertex_exactly_moves_onto_next_edge(path3, backend):
    s = _state([0], [1], [2.0], [3.0])
    targets.advance(path3, s, 1.0, False, key=3, backend=backend)
    # exactly at vertex 1: no U-turn, so on to 2 with offset 0
    assert (s.prev[0], s.next[0], s.offset[0], s.length[0]) == (1, 2, 0.0, 4.0)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_degree_one_vertex_turns_back_even_without_u_turns(star, backend):
    s = _state([0], [1], [1.5], [2.0])
    targets.advance(star, s, 1.0, False, key=0, backend=backend)
    assert (s.prev[0], s.next[0]) == (1, 0) and s.offset[0] == pytest.approx(0.5)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_u_turn_rule_at_the_star_centre(star, backend):
    n = 4000
    s = _state([1] * n, [0] * n, [1.5] * n, [2.0] * n)
    targets.advance(star, s, 1.0, False, key=11, backend=backend)
    assert set(s.next.tolist()) == {2, 3}  # never back to leaf 1
    frac = np.mean(s.next == 2)
    assert abs(frac - 0.5) < 0.03
    s = _state([1] * n, [0] * n, [1.5] * n, [2.0] * n)
    targets.advance(star, s, 1.0, True, key=11, backend=backend)
    counts = np.bincount(s.next, minlength=4)[1:] / n
    assert np.all(np.abs(counts - 1 / 3) < 0.03)  # U-turns included, uniform


def test_branch_choice_is_uniform_over_neighbours_in_csr_order(star):
    # the k-th neighbour (sorted by index) for draw u is int(u * degree)
    s = _state(list(range(1, 4)) * 50, [0] * 150, [0.0] * 150, [2.0, 3.0, 4.0] * 50)
    s.offset[:] = s.length - 0.25
    targets.advance(star, s, 0.5, True, key=5, backend="numba")
    u = uniform_np(5, np.arange(150), 0)
    assert np.array_equal(s.next, np.array([1, 2, 3])[(u * 3).astype(int)])


def test_place_is_uniform_on_the_graph(triangle):
    rng = np.random.default_rng(0)
    s = targets.place(triangle, 60000, rng)
    assert ((s.offset >= 0) & (s.offset < s.length)).all()
    edge_of = {(0, 1): 3.0, (0, 2): 4.0, (1, 2): 5.0}
    keys = [tuple(sorted(e)) for e in zip(s.prev.tolist(), s.next.tolist(), strict=True)]
    for e, length in edge_of.items():
        assert abs(keys.count(e) / len(keys) - length / 12.0) < 0.01
    assert abs(np.mean(s.prev < s.next) - 0.5) < 0.01  # direction uniform
    assert abs(np.mean(s.offset / s.length) - 0.5) < 0.01  # offset uniform


def test_numba_and_numpy_twins_are_identical_on_a_delaunay_graph():
    from ctograph.graph import delaunay

    g = delaunay(60, 150, 150, np.random.default_rng(4))
    for u_turns in (True, False):
        a = targets.place(g, 200, np.random.default_rng(9))
        b = a.copy()
        for _ in range(300):
            targets.advance(g, a, 2.7, u_turns, key=123, backend="numba")
            targets.advance(g, b, 2.7, u_turns, key=123, backend="numpy")
        for f in ("prev", "next", "offset", "length", "decisions"):
            assert np.array_equal(getattr(a, f), getattr(b, f)), f
        assert np.array_equal(targets.positions(g, a), targets.positions_np(g, b))
