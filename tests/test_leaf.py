"""The ``leaf`` kernels (compiled without reference counting) are safe where they are used.

A kernel compiled without numba's reference counts may read and write the arrays it
is given, but must not hand an array back: the caller would count a reference the
kernel never took, and free the array under its owner. numba refuses an allocation in
such a kernel at compile time; the return types are checked here, on every signature
the runs below compiled.
"""

import importlib
import pkgutil

import numpy as np
from numba import types
from numba.core.registry import CPUDispatcher

import ctograph._kernels as kernels_package
from ctograph import Scenario, Simulation
from ctograph._kernels import greedy as G
from ctograph._kernels import leaf, loop
from ctograph._kernels import nearest as N
from ctograph._kernels import prediction as P
from ctograph._kernels.coverage import counter_nb


def _leaf_kernels():
    """Every leaf kernel of the package, once (a kernel imported elsewhere is the same)."""
    found = {}
    for info in pkgutil.iter_modules(kernels_package.__path__):
        module = importlib.import_module(f"{kernels_package.__name__}.{info.name}")
        for obj in vars(module).values():
            if isinstance(obj, CPUDispatcher) and obj.targetoptions.get("_nrt") is False:
                found[f"{obj.py_func.__module__}.{obj.__name__}"] = obj
    return found


def _holds_array(t) -> bool:
    if isinstance(t, types.Array):
        return True
    if isinstance(t, types.BaseTuple):
        return any(_holds_array(x) for x in t.types)
    return False


def _call_every_leaf_kernel():
    """Call each leaf kernel from Python with the records a run gives it, so that its
    signature is compiled (or loaded) here whatever numba's cache holds."""
    sim = Simulation(Scenario(n_steps=8), "hold", seed=0)
    state, graph, rules = sim._state, sim._graph, sim._rules
    n_targets = state.targets.prev.shape[0]
    counter = counter_nb(state.observers.shape[0], n_targets, rules.width, rules.height,
                         rules.sensor_range)  # fmt: skip
    loop.physics_nb(state, graph, rules, sim._keys.branches, counter)
    limits = P.default_limits(16)
    out = P.empty_predicted(n_targets, 16)
    work = P.frontier_nb(limits, P.UNIFORM, graph.indptr)
    P.predict_turns_into_nb(graph, state.targets, 5.0, True, limits, out, P.UNIFORM,
                            state.traffic, 0, work, True)  # fmt: skip
    ostart = np.array([0, 3, 6])
    considered = np.array([0, 2, 5, 7, 8, 9])
    assert G.move_index_nb(ostart, considered, 5, 1, 3) == 4
    anchors = np.arange(6.0)
    goals = G.Goals(anchors, anchors, 3, np.array([0, 1]), np.array([-1, 2]), np.array([1.0]),
                    np.array([2.0]))  # fmt: skip
    gx = np.empty(2)
    gy = np.empty(2)
    observers = np.zeros((2, 2))
    G.move_goals_nb(1, 1, observers, observers, goals, np.array([0, 1]), gx, gy)
    assert gx.tolist() == [0.5 * (1 + 2), 0.5 * (4 + 5)]
    dist2 = np.arange(40.0)[::-1].copy()
    picked = np.empty(4, dtype=np.int64)
    scratch = (np.empty(40, dtype=np.int64), np.empty(40), np.empty(40, dtype=np.int64))
    if N._select_few_nb(dist2, 40, 4, picked, *scratch):
        assert picked.tolist() == [36, 37, 38, 39]


def test_leaf_kernels_hand_back_no_array():
    _call_every_leaf_kernel()
    found = _leaf_kernels()
    assert "ctograph._kernels.loop.physics_nb" in found
    for name, dispatcher in found.items():
        signatures = dispatcher.nopython_signatures
        assert signatures, f"{name}: not called by _call_every_leaf_kernel"
        for signature in signatures:
            assert not _holds_array(signature.return_type), (name, signature)


def test_a_leaf_kernel_is_called_like_any_other():
    """From Python too: arrays in, a scalar out, the caller's arrays intact."""

    @leaf
    def first_above(values, threshold):
        for i in range(values.shape[0]):
            if values[i] > threshold:
                return i
        return -1

    values = np.array([0.5, 1.5, 2.5])
    assert first_above(values, 1.0) == 1
    assert first_above(values, 9.0) == -1
    assert values.tolist() == [0.5, 1.5, 2.5]
