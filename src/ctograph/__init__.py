"""ctograph: cooperative target observation on a planar road graph.

A team of observers (free 2-D motion, sensor radius ``sensor_range``) keeps as
many targets in view as possible while the targets drive along a road graph.
``ctograph.simulate(scenario, controller="hchp", seed=0)`` runs one simulation.
"""

__version__ = "0.1.0"

__all__ = ["ConfigError", "Scenario", "simulate", "__version__"]


def __getattr__(name):
    # Lazy, so that ``import ctograph.graph`` does not pull in the whole package.
    if name in ("ConfigError", "Scenario"):
        from ctograph import config

        return getattr(config, name)
    if name == "simulate":
        from ctograph.loop import simulate

        return simulate
    raise AttributeError(f"module 'ctograph' has no attribute {name!r}")
