"""Experiments: sweep files, the resumable results store, parallel runs, reports, figures.

``Sweep -> run_sweep -> store (one Parquet row per run) -> Results -> report / figures``:
this layer only reads the core (``ctograph.simulate``, ``Scenario``); the core never
imports it. Imports are lazy, so ``import ctograph.experiments`` is cheap.

Its modules, from the bottom up (each imports only those before it):

- the sweep: :mod:`.shipped` (data files), :mod:`.published` (values to compare
  with), :mod:`.sweep` (sweep files, cells, run keys);
- the store: :mod:`.lock`, :mod:`.parts` (atomic Parquet parts), :mod:`.schema`
  (the stored columns), :mod:`.store` (runs), :mod:`.bound_store` (rho* of worlds);
- running: :mod:`.execute` (this process, forked workers, loky, Dask),
  :mod:`.batch` (chunks, progress, storing as results come), :mod:`.runner`
  (a sweep's runs), :mod:`.bounds` (rho* of a sweep's worlds);
- the report: :mod:`.results` (arrays and statistics), :mod:`.summary` (long
  rows), :mod:`.tables` (the tables in no format), the writers
  :mod:`.markdown`, :mod:`.latex`, :mod:`.csvtext`, :mod:`.terminal`,
  :mod:`.figures`, and :mod:`.report` (writes them all).

- :func:`load_sweep`, :func:`parse_sweep`, :func:`table1_sweep` -> :class:`Sweep`
- :func:`run_sweep` runs what a store lacks (local processes or Dask)
- :func:`load` reads a store's rows as a pandas DataFrame
- :class:`Results`, :func:`write_report`: the Table 1 report, paired statistics
- :func:`world_bound`, :func:`compute_bounds`, :func:`read_bounds`: the exact ceiling rho*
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
    "Results": "results",
    "write_report": "report",
    "world_bound": "bounds",
    "compute_bounds": "bounds",
    "read_bounds": "bound_store",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        from importlib import import_module

        return getattr(import_module(f"ctograph.experiments.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'ctograph.experiments' has no attribute {name!r}")
