"""The report as LaTeX (report.tex, booktabs): the Table 1 tabular, then the paired one."""

from __future__ import annotations

import math

from ctograph.experiments.markdown import number_text, what_text
from ctograph.experiments.results import Results
from ctograph.experiments.tables import (
    Cell,
    MeanSd,
    Paired,
    Signed,
    Table,
    build_tables,
    seeds_text,
)

__all__ = ["cell_tex", "tex", "to_latex"]

_TEX = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "#": r"\#",
    "_": r"\_",
    "$": r"\$",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "→": r"$\to$",
}
_VERDICT = {"unresolved": r"\,$\sim$", "reversed": r"\,$\times$"}


def tex(s: str) -> str:
    """``s`` with LaTeX's special characters escaped."""
    return "".join(_TEX.get(ch, ch) for ch in s)


def _number(x: float, digits: int = 3, signed: bool = False) -> str:
    if x is None or not math.isfinite(x):
        return "--"
    s = f"{x:+.{digits}f}" if signed else f"{x:.{digits}f}"
    return f"${s}$" if signed else s


def cell_tex(cell: Cell) -> str:
    """A table cell as LaTeX: ``mean (sd)``, signed numbers in math mode."""
    if isinstance(cell, MeanSd):
        if not math.isfinite(cell.mean):
            text = "--"
        elif not math.isfinite(cell.sd):
            text = _number(cell.mean, cell.digits)
        else:
            text = f"{_number(cell.mean, cell.digits)} ({_number(cell.sd)})"
        return text + (r"\textsuperscript{\dag}" if cell.flagged else "")
    if isinstance(cell, Signed):
        return _number(cell.value, cell.digits, signed=True)
    if isinstance(cell, Paired):
        if cell.n == 0:
            return "--"
        ci = ""
        if math.isfinite(cell.low):
            lo, hi = number_text(cell.low, signed=True), number_text(cell.high, signed=True)
            ci = f" [${lo}$, ${hi}$]"
        return f"{_number(cell.mean, signed=True)}{ci}{_VERDICT.get(cell.verdict, '')}"
    return tex(str(cell))


def _tabular(tables: tuple[Table, ...], width: int, paper: bool = True) -> list[str]:
    """One tabular of ``width`` value columns holding every table, a section after another."""
    out = [r"\begin{tabular}{ll" + "r" * width + "}", r"\toprule"]
    for i, table in enumerate(tables):
        if i:
            out.append(r"\midrule")
        pad = [""] * (width - len(table.columns))
        head = [rf"\multicolumn{{2}}{{l}}{{{tex(table.title)}}}", *map(tex, table.columns)]
        out += [" & ".join([*head, *pad]) + r" \\", r"\midrule"]
        for j, row in enumerate(table.rows):
            if j and row.opens_group:
                out.append(r"\addlinespace")
            first = r"$\rho^*$" if row.what == "bound" else tex(row.label)
            what = what_text(row, paper)
            out.append(" & ".join([first, what, *map(cell_tex, row.cells), *pad]) + r" \\")
    return out + [r"\bottomrule", r"\end{tabular}"]


def to_latex(results: Results) -> str:
    """The report as LaTeX (booktabs): the Table 1 tabular, then the paired one."""
    sweep = results.sweep
    tables = build_tables(results)
    width = max(len(t.columns) for t in tables.sections)
    out = [
        f"% ctograph sweep {sweep.name!r}: rho, mean (sd, ddof = 1) over "
        f"{seeds_text(sweep.seeds)}; {results.n_stored} of {sweep.n_runs} runs.",
        "% Needs \\usepackage{booktabs}."
        + (" \\dag: not above the previous controller." if sweep.ranking else ""),
    ]
    if results.has_bounds:
        out.append(
            f"% rho*: exact ceiling (teleporting observers), rho*-start: start-aware; "
            f"mean (sd) over seeds, {results.n_bounds} worlds. share: mean over seeds of "
            "rho / rho*-start on the same world."
        )
    out += _tabular(tables.sections, width, tables.paper)
    if len(sweep.controllers) > 1:
        out += [
            "",
            "% Paired differences rho(upper) - rho(lower) on the same seeds: mean "
            "[95% t interval]; "
            + ("$\\times$: interval below 0 (reversed); " if sweep.ranking else "")
            + "$\\sim$: it contains 0.",
            *_tabular(tables.paired, width, tables.paper),
        ]
    return "\n".join(out) + "\n"
