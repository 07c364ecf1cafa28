"""Experiments: sweep files, the resumable results store, parallel runs, reports, figures.

``Scenario (frozen) + seed -> simulate -> store rows -> report / figures``: this
layer only reads the core (``ctograph.simulate``, ``Scenario``); the core never
imports it. Imports are lazy, so ``import ctograph.experiments`` is cheap.

- :func:`load_sweep`, :func:`parse_sweep`, :func:`table1_sweep` -> :class:`Sweep`
- :func:`run_sweep` runs what a store lacks (local processes or Dask)
- :func:`load` reads a store's rows as a pandas DataFrame
- :class:`Results`, :func:`write_report`: the Table 1 report, paired statistics
- :func:`world_bound`, :func:`compute_bounds`: the exact ceiling rho* of each world
"""

_EXPORTS = {
    "Sweep": "sweep",
    "load_sweep": "sweep",
    "parse_sweep": "sweep",
    "table1_sweep": "sweep",
    "run_key": "sweep",
    "cell_key": "sweep",
    "Store": "store",
    "load": "store",
    "read_sweep": "store",
    "run_sweep": "runner",
    "Results": "report",
    "write_report": "report",
    "world_bound": "bounds",
    "compute_bounds": "bounds",
    "read_bounds": "bounds",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        from importlib import import_module

        return getattr(import_module(f"ctograph.experiments.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'ctograph.experiments' has no attribute {name!r}")
