"""Long rows as CSV text (report.csv, paired.csv, cells.csv): one line per row, a header first.

Floats are written in full (``repr``), NaN and None as empty fields, booleans
as ``true`` / ``false``.
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any

__all__ = ["csv_text"]


def csv_text(rows: list[dict[str, Any]]) -> str:
    """The rows as CSV, columns in the order of the first row's keys; empty without rows."""
    if not rows:
        return ""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: _value(v) for k, v in r.items()})
    return buf.getvalue()


def _value(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return v
