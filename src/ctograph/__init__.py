"""ctograph: cooperative target observation on a planar road graph.

A team of observers (free 2-D motion, sensor radius ``sensor_range``) keeps as
many targets in view as possible while the targets drive along a road graph.
``ctograph.simulate(scenario, controller="hchp", seed=0)`` runs one simulation;
``ctograph.Simulation`` runs one step by step; ``ctograph.load_run(path)`` reads a
saved run back. The model is docs/model.md.
"""

__version__ = "0.2.0"

__all__ = [
    "ConfigError",
    "ControllerSpec",
    "Scenario",
    "Simulation",
    "load_run",
    "simulate",
    "__version__",
]

_LAZY = {
    "ConfigError": "ctograph.constraints",
    "Scenario": "ctograph.config",
    "ControllerSpec": "ctograph.controllers",
    "Simulation": "ctograph.simulation",
    "simulate": "ctograph.simulation",
    "load_run": "ctograph.trace",
}


def __getattr__(name):
    # Lazy, so that ``import ctograph.graph`` does not pull in the whole package.
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ctograph' has no attribute {name!r}")
