"""Controllers (the central command's planners) and their registry (docs/model.md §6).

``available()`` lists the names; ``make(name, **params)`` builds one;
``ControllerSpec(name, params)`` is a controller as a value.
"""

from ctograph.controllers import baselines, greedy, hill_climb, kmeans  # noqa: F401  (registers)
from ctograph.controllers.base import (
    Controller,
    Param,
    StateView,
    available,
    get,
    make,
    register,
)
from ctograph.controllers.spec import DEFAULT_CONTROLLER, ControllerSpec

__all__ = [
    "DEFAULT_CONTROLLER",
    "Controller",
    "ControllerSpec",
    "Param",
    "StateView",
    "available",
    "get",
    "make",
    "register",
]
