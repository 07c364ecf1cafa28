"""The k-means controllers (model §6.3, §6.4): Lloyd's iterations and the destination rule."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.cluster.vq import kmeans2

from ctograph import Scenario
from ctograph._kernels.kmeans import lloyd_nb
from ctograph._kernels.nearest import ONE_BRUTE
from ctograph.constraints import ConfigError
from ctograph.controllers import ControllerSpec, StateView, make
from ctograph.controllers.kmeans import lloyd_np
from ctograph.world import World


def _lloyd_nb(points, centres, max_iter):
    centres = np.array(centres, dtype=np.float64)
    labels = np.full(points.shape[0], -1, dtype=np.int64)
    sums = np.empty_like(centres)
    counts = np.full(centres.shape[0], -1, dtype=np.int64)
    nearest = np.empty(points.shape[0], dtype=np.int64)
    updates = lloyd_nb(points, centres, max_iter, labels, sums, counts, nearest)
    return centres, labels, counts, updates


def _lloyd_by_hand(points, centres, max_iter):
    """Plain-Python Lloyd: the definition, loop by loop."""
    centres = [list(c) for c in centres]
    labels = None
    for _ in range(max_iter):
        new = []
        for x, y in points:
            d = [(x - cx) ** 2 + (y - cy) ** 2 for cx, cy in centres]
            new.append(d.index(min(d)))
        if new == labels:
            break
        labels = new
        for k in range(len(centres)):
            mine = [points[j] for j in range(len(points)) if labels[j] == k]
            if mine:
                centres[k] = [
                    sum(p[0] for p in mine) / len(mine),
                    sum(p[1] for p in mine) / len(mine),
                ]
    return np.array(centres), np.array(labels)


def _plan(alg, obs, dest, tx, backend="numba", **params):
    """One planning call of ``alg`` on the given arrays (graph and edge states unused)."""
    n, m = obs.shape[0], tx.shape[0]
    scenario = Scenario(n_observers=n, n_targets=m, n_vertices=4)
    world = World.build(scenario, 0)
    ts = world.targets
    ctrl = make(alg, **params)
    ctrl.backend = backend
    view = StateView(
        0, 0, obs, dest, tx, ts.prev, ts.next, ts.offset, ts.length, np.zeros(0, np.int64),
        world.graph, scenario,
        np.random.default_rng(0), 1,
    )  # fmt: skip
    ctrl.reset(view)
    return ctrl.plan(view)


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 8), m=st.integers(1, 30))
def test_lloyd_matches_scipy_kmeans2_from_the_same_centres(seed, n, m):
    rng = np.random.default_rng(seed)
    points = rng.uniform(0, 150, (m, 2))
    init = rng.uniform(0, 150, (n, 2))
    centres, labels, counts, updates = _lloyd_nb(points, init, 100)
    assert updates < 100  # converged (a further assignment changed nothing)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # kmeans2 warns about empty clusters
        # kmeans2 has no convergence test: it runs exactly `iter` rounds, and a
        # converged assignment is a fixed point, so the same number of rounds
        # (and any more) lands on our answer; empty clusters keep their centre in both
        ref, ref_labels = kmeans2(points, init.copy(), iter=updates, minit="matrix")
        more, _ = kmeans2(points, init.copy(), iter=updates + 3, minit="matrix")
    assert np.array_equal(labels, ref_labels)
    assert np.allclose(centres, ref, rtol=0, atol=1e-9)
    assert np.allclose(more, ref, rtol=0, atol=1e-9)
    assert np.array_equal(counts, np.bincount(labels, minlength=n))


def test_lloyd_matches_a_plain_python_reference_and_its_numpy_twin():
    rng = np.random.default_rng(5)
    for _ in range(100):
        n, m = rng.integers(1, 9), rng.integers(1, 25)
        points = rng.uniform(0, 150, (m, 2))
        if rng.random() < 0.3:
            points = np.round(points / 30) * 30  # duplicates and exact ties
        init = rng.uniform(0, 150, (n, 2))
        if rng.random() < 0.3:
            init = np.round(init / 50) * 50
        for max_iter in (1, 2, 100):
            c_nb, l_nb, k_nb, u_nb = _lloyd_nb(points, init, max_iter)
            c_np, l_np, k_np, u_np = lloyd_np(points, init, max_iter)
            c_ref, l_ref = _lloyd_by_hand(points.tolist(), init.tolist(), max_iter)
            assert np.array_equal(c_nb, c_np) and np.array_equal(l_nb, l_np)
            assert np.array_equal(k_nb, k_np) and u_nb == u_np
            assert np.array_equal(l_nb, l_ref) and np.allclose(c_nb, c_ref, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(ONE_BRUTE + 1, 700),
    m=st.integers(1, 1500),
    grain=st.sampled_from([0.0, 1.0, 15.0]),
    seed=st.integers(0, 2**32 - 1),
)
def test_lloyd_on_the_centre_grid_matches_its_numpy_twin(n, m, grain, seed):
    """Beyond ``ONE_BRUTE`` centres the assignment is a ring search on a grid: the same
    labels, centres and updates as the twin's full comparison, ties and duplicates included."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(0, 150, (m, 2))
    init = rng.uniform(-10, 160, (n, 2))
    if grain > 0:  # equal distances, coincident centres and points
        points = np.round(points / grain) * grain
        init = np.round(init / grain) * grain
    init[1::9] = init[0]
    for max_iter in (1, 3, 100):
        c_nb, l_nb, k_nb, u_nb = _lloyd_nb(points, init, max_iter)
        c_np, l_np, k_np, u_np = lloyd_np(points, init, max_iter)
        assert np.array_equal(c_nb, c_np) and np.array_equal(l_nb, l_np)
        assert np.array_equal(k_nb, k_np) and u_nb == u_np


def test_assignment_ties_go_to_the_lowest_centre():
    points = np.array([[1.0, 0.0], [5.0, 5.0]])
    init = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]])  # point 0 equidistant to all
    _, labels, counts, _ = _lloyd_nb(points, init, 1)
    assert labels.tolist() == [0, 1] and counts.tolist() == [1, 1, 0]


def test_kmeans_by_hand():
    obs = np.array([[0.0, 0.0], [100.0, 100.0], [149.0, 0.0]])
    dest = np.array([[10.0, 10.0], [90.0, 90.0], [140.0, 10.0]])
    tx = np.array([[10.0, 0.0], [20.0, 0.0], [90.0, 100.0], [100.0, 120.0]])
    out = _plan("kmeans", obs, dest, tx)
    # clusters {0, 1} and {2, 3}; observer 2's cluster is empty: it keeps its destination
    assert np.allclose(out, [[15.0, 0.0], [95.0, 110.0], [140.0, 10.0]])
    half = _plan("kmeans", obs, dest, tx, alpha=0.5)
    assert np.allclose(half, [[12.5, 5.0], [92.5, 100.0], [140.0, 10.0]])


def test_kmeans_mason_does_exactly_one_pass():
    # one pass from these centres gives means that a second pass would re-assign
    obs = np.array([[0.0, 0.0], [30.0, 0.0]])
    dest = obs.copy()
    tx = np.array([[0.0, 0.0], [14.0, 0.0], [16.0, 0.0], [40.0, 0.0]])
    one, _, _, _ = lloyd_np(tx, obs, 1)
    full, _, _, updates = lloyd_np(tx, obs, 100)
    assert updates > 1 and not np.allclose(one, full)
    mason = _plan("kmeans-mason", obs, dest, tx)
    assert np.allclose(mason, 0.75 * dest + 0.25 * one)
    assert np.allclose(_plan("kmeans", obs, dest, tx), full)
    assert np.allclose(_plan("kmeans", obs, dest, tx, max_iter=1, alpha=0.25), mason)


@pytest.mark.parametrize("alg", ["kmeans", "kmeans-mason"])
def test_compiled_and_numpy_twins_agree(alg):
    rng = np.random.default_rng(6)
    for _ in range(30):
        n, m = rng.integers(1, 13, 2)
        obs = rng.uniform(0, 150, (n, 2))
        dest = rng.uniform(0, 150, (n, 2))
        tx = rng.uniform(0, 150, (m, 2))
        a = _plan(alg, obs, dest, tx, "numba")
        b = _plan(alg, obs, dest, tx, "numpy")
        assert np.array_equal(a, b)


@pytest.mark.parametrize(
    "params", [{"alpha": 0.0}, {"alpha": 1.5}, {"max_iter": 0}, {"max_iter": 2.5}, {"k": 3}]
)
def test_bad_parameters_are_refused(params):
    with pytest.raises(ConfigError):
        ControllerSpec("kmeans", params)


def test_parameters_are_set_through_the_scenario():
    s = ControllerSpec("kmeans-mason", {"alpha": "0.5"})
    assert s.params == {"alpha": 0.5, "max_iter": 1}
    assert ControllerSpec("kmeans").params == {"alpha": 1.0, "max_iter": 100}
