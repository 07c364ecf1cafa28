"""The columns of stored rows: a run's (``DIR/runs``) and a world bound's (``DIR/bounds``).

Every row carries the world it belongs to in full: one column per
:class:`~ctograph.Scenario` field, typed after the field's default.
"""

from __future__ import annotations

import functools

__all__ = [
    "BOUND_COLUMNS",
    "PLACE_COLUMNS",
    "RESULT_COLUMNS",
    "bound_columns",
    "run_columns",
    "world_columns",
]

#: Columns of a run's row that come from the run itself (after the world's).
RESULT_COLUMNS = {
    "rho": "float64",
    "anot": "float64",
    "wall_seconds": "float64",
    "n_plans": "int64",
    "version": "string",
    # per-step counts (experiments.counts.pack_counts) if the sweep keeps them, else null
    "counts": "binary",
}
#: Columns of a bound's row that come from the bound itself (after the world's and the seed).
BOUND_COLUMNS = {
    "rho_star": "float64",
    "rho_star_start": "float64",
    "wall_seconds": "float64",
    "version": "string",
}


@functools.lru_cache(maxsize=1)
def _world_columns() -> tuple[tuple[str, str], ...]:
    from ctograph.config import Scenario

    base = Scenario()
    out = []
    for name in Scenario.field_names():
        v = getattr(base, name)
        kind = (
            "bool" if isinstance(v, bool)
            else "int64" if isinstance(v, int)
            else "float64" if isinstance(v, float)
            else "string"
        )  # fmt: skip
        out.append((name, kind))
    return tuple(out)


def world_columns() -> dict[str, str]:
    """Scenario field -> Arrow type name, in the Scenario's field order."""
    return dict(_world_columns())


#: Columns of a run's row that say where in its sweep it belongs.
PLACE_COLUMNS = {
    "cell": "int64",  # index of the cell in the sweep's table order
    "cell_label": "string",  # "base", "sensor_range=5", ...
    "sections": "list<string>",  # the one-parameter sections the cell is in
}


def run_columns() -> dict[str, str]:
    """Column name -> Arrow type name of a run's row, in order.

    ``run_key``, ``cell_key``, then where the run belongs in its sweep
    (:data:`PLACE_COLUMNS`), ``controller`` (the sweep's label),
    ``algorithm`` and ``params`` (JSON) of the controller, ``seed``, the world's
    fields, then :data:`RESULT_COLUMNS`.
    """
    head = {"run_key": "string", "cell_key": "string", **PLACE_COLUMNS,
            "controller": "string", "algorithm": "string", "params": "string",
            "seed": "int64"}  # fmt: skip
    return {**head, **world_columns(), **RESULT_COLUMNS}


def bound_columns() -> dict[str, str]:
    """Column name -> Arrow type name of a bound's row.

    ``cell_key``, the world's fields, ``seed``, then :data:`BOUND_COLUMNS`.
    """
    return {"cell_key": "string", **world_columns(), "seed": "int64", **BOUND_COLUMNS}
