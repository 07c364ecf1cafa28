"""The numbers of a report as long rows: the content of report.csv, paired.csv and cells.csv.

- :func:`table_rows`: one row per (section, value, controller) of the Table 1
  layout, with the published values and, when bounds are stored, the share
  rho / rho*-start and one row per section value for rho* and rho*-start;
- :func:`paired_rows`: one row per (section, value, pair of controllers), the
  paired difference and its 95 % interval (docs/model.md §8); the pairs are
  the sweep's (:attr:`~ctograph.experiments.sweep.Sweep.pairs`: every
  controller against the baseline, or the neighbours of the declared ranking);
- :func:`cells_rows`: one row per (cell, controller).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ctograph.experiments.published import published_lookup
from ctograph.experiments.results import Results, stats

__all__ = ["BOUND_LABEL", "BOUND_START_LABEL", "cells_rows", "paired_rows", "table_rows"]

#: Labels of the bound rows (``controller`` column of report.csv).
BOUND_LABEL = "rho*"
BOUND_START_LABEL = "rho*-start"


def table_rows(results: Results) -> list[dict[str, Any]]:
    """Long rows of the Table 1 report: one per (section, value, controller)."""
    sweep = results.sweep
    n, mean, sd = results.stats()
    lookup = published_lookup(sweep.compare)
    expected = {k: sweep.expected_above(k) for k in range(len(sweep.controllers))}
    pairs = {k: results.paired(lo, k) for k, lo in expected.items() if lo is not None}
    bounds = results.has_bounds
    if bounds:
        _, share_mean, share_sd = results.share()
        ceilings = (
            (BOUND_LABEL, "bound", results.bound_stats()),
            (BOUND_START_LABEL, "bound-start", results.bound_stats(start=True)),
        )
    rows = []
    for sec in results.sections():
        for value, c in zip(sec.values, sec.cells, strict=True):
            for k, ctrl in enumerate(sweep.controllers):
                pub = lookup(sec.parameter, value, ctrl.algorithm) if lookup else None
                above = None  # above the controller before it in the declared ranking
                if k in pairs and pairs[k]["n"][c] > 0:
                    above = bool(pairs[k]["mean"][c] > 0)
                rows.append(
                    {
                        "section": sec.parameter,
                        "value": value,
                        "controller": ctrl.label,
                        "algorithm": ctrl.algorithm,
                        "n": int(n[c, k]),
                        "mean": float(mean[c, k]),
                        "sd": float(sd[c, k]),
                        "paper_mean": pub[0] if pub else math.nan,
                        "paper_sd": pub[1] if pub else math.nan,
                        "diff": float(mean[c, k]) - pub[0] if pub else math.nan,
                        "above_previous": above,
                    }
                )
                if bounds:
                    rows[-1]["share_mean"] = float(share_mean[c, k])
                    rows[-1]["share_sd"] = float(share_sd[c, k])
            if bounds:
                for label, algorithm, (bn, bmean, bsd) in ceilings:
                    rows.append(
                        {
                            "section": sec.parameter,
                            "value": value,
                            "controller": label,
                            "algorithm": algorithm,
                            "n": int(bn[c]),
                            "mean": float(bmean[c]),
                            "sd": float(bsd[c]),
                            "paper_mean": math.nan,
                            "paper_sd": math.nan,
                            "diff": math.nan,
                            "above_previous": None,
                            "share_mean": math.nan,
                            "share_sd": math.nan,
                        }
                    )
    return rows


def paired_rows(results: Results) -> list[dict[str, Any]]:
    """Long rows of the paired differences: one per (section, value, pair of the sweep).

    ``holds`` (upper above lower) only where the sweep's ranking expects that
    order, else None; ``resolved``: the interval excludes 0.
    """
    sweep = results.sweep
    lookup = published_lookup(sweep.compare)
    rows = []
    ctrls = sweep.controllers
    pairs = [(lo, hi, results.paired(lo, hi)) for lo, hi in sweep.pairs]
    for sec in results.sections():
        for value, c in zip(sec.values, sec.cells, strict=True):
            for lo, hi, p in pairs:
                paper = math.nan
                if lookup:
                    a = lookup(sec.parameter, value, ctrls[lo].algorithm)
                    b = lookup(sec.parameter, value, ctrls[hi].algorithm)
                    if a and b:
                        paper = b[0] - a[0]
                m = float(p["mean"][c])
                low, high = float(p["ci_low"][c]), float(p["ci_high"][c])
                rows.append(
                    {
                        "section": sec.parameter,
                        "value": value,
                        "lower": ctrls[lo].label,
                        "upper": ctrls[hi].label,
                        "n": int(p["n"][c]),
                        "mean": m,
                        "sd": float(p["sd"][c]),
                        "ci_low": low,
                        "ci_high": high,
                        "paper_diff": paper,
                        "holds": bool(m > 0)
                        if math.isfinite(m) and sweep.expects(lo, hi)
                        else None,
                        "resolved": bool(low > 0 or high < 0) if math.isfinite(low) else None,
                    }
                )
    return rows


def cells_rows(results: Results) -> list[dict[str, Any]]:
    """One row per (cell, controller): every varied field, n, mean, sd, mean ANOT and wall."""
    sweep = results.sweep
    n, mean, sd = results.stats()
    names = [name for name, _ in sweep.vary]
    anot = stats(results.anot)[1]
    wall = np.nansum(results.wall_seconds, axis=-1)
    bounds = results.has_bounds
    if bounds:
        _, star, star_sd = results.bound_stats()
        _, start, start_sd = results.bound_stats(start=True)
        _, share, share_sd = results.share()
    rows = []
    for cell in sweep.cells:
        for k, ctrl in enumerate(sweep.controllers):
            row = {"cell": cell.label, "cell_key": cell.key}
            row.update({f: getattr(cell.scenario, f) for f in names})
            row.update(
                controller=ctrl.label,
                algorithm=ctrl.algorithm,
                n=int(n[cell.index, k]),
                mean=float(mean[cell.index, k]),
                sd=float(sd[cell.index, k]),
                anot=float(anot[cell.index, k]),
                wall_seconds=float(wall[cell.index, k]),
            )
            if bounds:
                c = cell.index
                row.update(
                    rho_star_mean=float(star[c]),
                    rho_star_sd=float(star_sd[c]),
                    rho_star_start_mean=float(start[c]),
                    rho_star_start_sd=float(start_sd[c]),
                    share_mean=float(share[c, k]),
                    share_sd=float(share_sd[c, k]),
                )
            rows.append(row)
    return rows
