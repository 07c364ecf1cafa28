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
from ctograph import Scenario, simulate
from ctograph._kernels import leaf


def _leaf_kernels():
    found = {}
    for info in pkgutil.iter_modules(kernels_package.__path__):
        module = importlib.import_module(f"{kernels_package.__name__}.{info.name}")
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher) and obj.targetoptions.get("_nrt") is False:
                found[f"{module.__name__}.{name}"] = obj
    return found


def _holds_array(t) -> bool:
    if isinstance(t, types.Array):
        return True
    if isinstance(t, types.BaseTuple):
        return any(_holds_array(x) for x in t.types)
    return False


def test_leaf_kernels_hand_back_no_array():
    scenario = Scenario(n_steps=40)
    for controller in ("greedy-predictive", "hchp", "kmeans"):
        simulate(scenario, controller, seed=0)
    found = _leaf_kernels()
    assert "ctograph._kernels.loop.physics_nb" in found
    assert "ctograph._kernels.greedy.move_index_nb" in found
    compiled = 0
    for name, dispatcher in found.items():
        for signature in dispatcher.nopython_signatures:
            compiled += 1
            assert not _holds_array(signature.return_type), (name, signature)
    assert compiled >= len(found) - 1  # every leaf kernel ran (one may be unused here)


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
