"""The report of a sweep, written into its store directory, or shown in one format.

``write_report`` writes ``report.md`` (:mod:`~ctograph.experiments.markdown`),
``report.tex`` (:mod:`~ctograph.experiments.latex`), ``report.csv``,
``paired.csv`` and ``cells.csv`` (:mod:`~ctograph.experiments.summary` rows as
CSV) and the figures (:mod:`~ctograph.experiments.figures`); every number is
computed from the stored rows (:class:`~ctograph.experiments.results.Results`).
The published values of the sweep's comparison table sit beside ours
(docs/model.md §8), and when the store holds the bounds of its worlds
(``ctograph bound DIR``, docs/model.md §9) every section gains the rows rho*
and rho*-start and every controller its share of rho*-start.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ctograph.constraints import ConfigError
from ctograph.experiments.csvtext import csv_text
from ctograph.experiments.latex import to_latex
from ctograph.experiments.markdown import to_markdown
from ctograph.experiments.results import Results
from ctograph.experiments.store import write_text
from ctograph.experiments.summary import cells_rows, paired_rows, table_rows

__all__ = ["FORMATS", "show", "write_report"]

#: Formats :func:`show` prints.
FORMATS = ("text", "markdown", "latex", "csv")


def write_report(results: Results, root, figures: bool = True) -> list[Path]:
    """Write report.md, report.tex, report.csv, paired.csv, cells.csv (and figures) in ``root``."""
    import warnings

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    texts = {
        "report.md": to_markdown(results),
        "report.tex": to_latex(results),
        "report.csv": csv_text(table_rows(results)),
        "paired.csv": csv_text(paired_rows(results)),
        "cells.csv": csv_text(cells_rows(results)),
    }
    written = []
    for name, text in texts.items():
        write_text(root / name, text)
        written.append(root / name)
    if figures:
        from ctograph.experiments.figures import plot_all

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            written += plot_all(results, root / "figures")
    return written


def show(results: Results, fmt: str = "text", brief: bool = False) -> None:
    """Print the report on standard output: rich tables (``text``), Markdown, LaTeX or CSV."""
    if fmt not in FORMATS:
        raise ConfigError(f"format={fmt!r}: must be one of {', '.join(FORMATS)}")
    if fmt == "text":
        from ctograph.experiments.terminal import print_report

        print_report(results, brief=brief)
    elif fmt == "markdown":
        sys.stdout.write(to_markdown(results))
    elif fmt == "latex":
        sys.stdout.write(to_latex(results))
    else:
        sys.stdout.write(csv_text(table_rows(results)))
