"""Controllers (the central command's planners) and their registry.

``available()`` lists the names; ``make(name, **params)`` builds one.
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
    resolve_params,
)

__all__ = [
    "Controller",
    "Param",
    "StateView",
    "available",
    "get",
    "make",
    "register",
    "resolve_params",
]
