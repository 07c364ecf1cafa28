"""Published values a sweep is compared with (``compare = "table1"`` or a CSV file).

A comparison table holds, for some (swept field, value, controller), the mean
and standard deviation of rho that a paper published. ``"table1"`` is the
paper's Table 1, shipped as ``ctograph/data/paper_table1.csv`` (docs/model.md
§8); any other source is the path of a CSV with the columns ``sweep`` (a
field name, or SR / RV / UR), ``value``, ``algorithm``, ``mean`` and ``sd``.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from pathlib import Path

from ctograph.config import ALIASES
from ctograph.constraints import ConfigError
from ctograph.experiments.shipped import read_user_text, shipped_text

__all__ = ["BUILTIN_COMPARE", "Lookup", "published_lookup", "read_published"]

#: Built-in comparison tables (``compare = "table1"``), files in ``ctograph/data``.
BUILTIN_COMPARE = {"table1": "paper_table1.csv"}
#: The CSV columns a comparison table needs.
NEEDED = ("sweep", "value", "algorithm", "mean", "sd")

#: ``lookup(field, value, algorithm) -> (mean, sd)``, or None where nothing was published.
Lookup = Callable[[str, object, str], "tuple[float, float] | None"]


def read_published(source) -> dict[tuple[str, float, str], tuple[float, float]]:
    """Published values: ``(field, value, algorithm) -> (mean, sd)``.

    Parameters
    ----------
    source : str or path
        ``"table1"`` (shipped with the package) or the path of a CSV file.

    Raises
    ------
    ConfigError
        The file cannot be read, lacks a column, or holds a value that is not a number.
    """
    if source in BUILTIN_COMPARE:
        text, where = shipped_text(BUILTIN_COMPARE[source]), f"compare={source!r}"
    else:
        where = f"compare={str(source)!r}"
        text = read_user_text(Path(source), where)
    try:
        reader = csv.DictReader(io.StringIO(text))
        if reader.fieldnames is None or any(c not in reader.fieldnames for c in NEEDED):
            raise ConfigError(f"{where}: needs the CSV columns {', '.join(NEEDED)}")
        out = {}
        for line, row in enumerate(reader, start=2):
            if any(row.get(c) is None for c in NEEDED):
                raise ConfigError(f"{where}: line {line}: has fewer fields than the header")
            name = row["sweep"].strip()
            name = ALIASES.get(name.lower(), name)
            try:
                value = float(row["value"])
                mean = float(row["mean"])
                sd = float(row["sd"]) if row["sd"].strip() else math.nan
            except ValueError:
                raise ConfigError(
                    f"{where}: line {line}: value, mean and sd must be numbers"
                ) from None
            out[(name, value, row["algorithm"].strip())] = (mean, sd)
    except csv.Error as exc:
        raise ConfigError(f"{where}: not a CSV file ({exc})") from None
    return out


def published_lookup(compare: str | None) -> Lookup | None:
    """The lookup of a sweep's ``compare`` source; None when it compares with nothing.

    Values are matched to within 1e-9; a non-numeric value (a graph file, say)
    matches nothing.
    """
    if compare is None:
        return None
    table = read_published(compare)

    def lookup(parameter: str, value, algorithm: str) -> tuple[float, float] | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None
        for (p, v, a), ms in table.items():
            if p == parameter and a == algorithm and math.isclose(v, value, abs_tol=1e-9):
                return ms
        return None

    return lookup
