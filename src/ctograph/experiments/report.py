"""The report of a sweep: Table 1 layout, paired differences, Markdown / LaTeX / CSV.

Everything here is computed from the stored rows (:class:`Results`, built from
a store): for each section value and controller the mean and standard
deviation (ddof = 1) of rho over the seeds, beside the published values when
the sweep names a comparison (``compare = "table1"``: the paper's Table 1,
shipped as ``ctograph/data/paper_table1.csv``) and the difference ours - paper.

Paired statistics use that every controller runs on the same seeds, hence on
identical worlds (SPEC.md 7): for each adjacent pair in the sweep's controller
order (the paper's ranking kmeans -> hc -> hch -> hchp for Table 1), the mean
over seeds of rho(upper) - rho(lower) with a 95 % Student-t interval. A cell
whose interval lies below 0 is one where the paper's ordering is reversed in ours,
one whose interval contains 0 one where ours does not resolve it.

When the store also holds the bounds of its worlds (``DIR/bounds``, written by
``ctograph bound DIR``; :mod:`ctograph.experiments.bounds`), every section
gains the rows rho* (the exact ceiling with teleporting observers) and
rho*-start (the start-aware one), mean ± sd over seeds, and every controller a
row ``share``: the mean over seeds of rho / rho*-start, taken per world (the
same cell and seed, hence the same targets), with its sd. rho*-start is the
tighter of the two provable ceilings, so a share is at most 1. Without stored
bounds the report is exactly what it was.
"""

from __future__ import annotations

import csv
import functools
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ctograph.config import ALIASES
from ctograph.constraints import ConfigError
from ctograph.experiments.sweep import BUILTIN_COMPARE, Section, Sweep, shipped_text

__all__ = [
    "Results",
    "paired_rows",
    "read_published",
    "section_title",
    "table_rows",
    "to_latex",
    "to_markdown",
    "write_report",
]

#: Titles of the paper's three sections.
TITLES = {
    "sensor_range": "Sensor range (SR)",
    "target_speed": "Relative velocity (RV)",
    "update_rate": "Update rate (UR)",
}
_LETTERS = {v: k.upper() for k, v in ALIASES.items()}
MARK_ORDER = "†"  # ours not above the previous controller
MARK_REVERSED = "✗"
MARK_UNRESOLVED = "~"
DASH = "–"
#: Labels of the bound rows (``controller`` column of report.csv).
BOUND_LABEL = "rho*"
BOUND_START_LABEL = "rho*-start"


def section_title(parameter: str) -> str:
    return TITLES.get(parameter, parameter)


# ------------------------------------------------------------------ results
@dataclass(frozen=True, eq=False)
class Results:
    """Stored results of a sweep as arrays indexed (cell, controller, seed).

    Attributes
    ----------
    sweep : Sweep
    rho, anot, wall_seconds : ndarray of shape (n_cells, n_controllers, n_seeds)
        NaN where a run is not stored (an interrupted sweep).
    versions : tuple of str
        ctograph versions that produced the rows.
    rho_star, rho_star_start : ndarray of shape (n_cells, n_seeds), or None
        The bounds of each world (:mod:`ctograph.experiments.bounds`); NaN where
        not stored, None when no bound is stored at all.
    bound_versions : tuple of str
        ctograph versions that produced the bounds.
    """

    sweep: Sweep
    rho: np.ndarray
    anot: np.ndarray
    wall_seconds: np.ndarray
    versions: tuple[str, ...]
    rho_star: np.ndarray | None = None
    rho_star_start: np.ndarray | None = None
    bound_versions: tuple[str, ...] = ()

    @classmethod
    def from_table(cls, sweep: Sweep, table, bounds=None) -> Results:
        """From a store's rows (a pyarrow Table or a pandas DataFrame).

        ``bounds``, optional: the bound rows of the sweep's worlds (columns
        ``cell_key``, ``seed``, ``rho_star``, ``rho_star_start``, ``version``),
        as from :func:`ctograph.experiments.bounds.read_bounds`.
        """
        shape = (len(sweep.cells), len(sweep.controllers), len(sweep.seeds))
        arrays = {name: np.full(shape, np.nan) for name in ("rho", "anot", "wall_seconds")}
        seed_index = {s: i for i, s in enumerate(sweep.seeds)}
        cols = _columns(table, ("run_key", "rho", "anot", "wall_seconds", "version"))
        index = sweep.keys
        for i, key in enumerate(cols["run_key"]):
            task = index.get(key)
            if task is None:
                continue
            at = (task.cell, task.controller, seed_index[task.seed])
            for name, arr in arrays.items():
                arr[at] = cols[name][i]
        versions = tuple(sorted(set(cols["version"])))
        extra = _bound_arrays(sweep, bounds) if bounds is not None else {}
        return cls(sweep, versions=versions, **arrays, **extra)

    @classmethod
    def from_store(cls, root) -> Results:
        """Read the sweep, its rows and its stored bounds (if any) from a store directory."""
        from ctograph.experiments.store import RUNS, _read_sorted, read_sweep

        sweep = read_sweep(root)
        bounds = None
        if (Path(root) / "bounds").is_dir():
            from ctograph.experiments.bounds import read_bounds

            bounds = read_bounds(root, sweep)
        return cls.from_table(sweep, _read_sorted(Path(root) / RUNS, sweep), bounds=bounds)

    @property
    def has_bounds(self) -> bool:
        """Whether the bound of at least one world is stored."""
        return self.rho_star is not None and bool(np.isfinite(self.rho_star).any())

    @property
    def n_bounds(self) -> int:
        """Worlds (cell, seed) whose bound is stored."""
        return int(np.isfinite(self.rho_star).sum()) if self.rho_star is not None else 0

    def bound_stats(self, start: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, mean, sd) of rho* (``start=True``: rho*-start) per cell; sd with ddof = 1."""
        x = self.rho_star_start if start else self.rho_star
        if x is None:
            x = np.full((len(self.sweep.cells), len(self.sweep.seeds)), np.nan)
        return _stats(x)

    def share(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, mean, sd) over seeds of rho / rho*-start per (cell, controller), per world."""
        if self.rho_star_start is None:
            return _stats(np.full(self.rho.shape, np.nan))
        ceiling = self.rho_star_start[:, None, :]
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(ceiling > 0, self.rho / ceiling, np.nan)
        return _stats(ratio)

    @property
    def n_stored(self) -> int:
        return int(np.isfinite(self.rho).sum())

    def stats(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, mean, sd) of rho per (cell, controller); sd with ddof = 1 (NaN if n < 2)."""
        return _stats(self.rho)

    def paired(self, lower: int, upper: int) -> dict[str, np.ndarray]:
        """rho(upper) - rho(lower) on common seeds, per cell: n, mean, sd, ci_low, ci_high."""
        d = self.rho[:, upper, :] - self.rho[:, lower, :]
        n, mean, sd = _stats(d)
        half = np.full(n.shape, np.nan)
        ok = n >= 2
        half[ok] = t_quantile(n[ok] - 1) * sd[ok] / np.sqrt(n[ok])
        return {"n": n, "mean": mean, "sd": sd, "ci_low": mean - half, "ci_high": mean + half}

    def sections(self) -> tuple[Section, ...]:
        """The sweep's sections, or one pseudo-section of all cells if it has none."""
        if self.sweep.sections:
            return self.sweep.sections
        cells = self.sweep.cells
        return (Section("cell", tuple(c.label for c in cells), tuple(c.index for c in cells)),)


def _bound_arrays(sweep: Sweep, bounds) -> dict[str, Any]:
    shape = (len(sweep.cells), len(sweep.seeds))
    out = {name: np.full(shape, np.nan) for name in ("rho_star", "rho_star_start")}
    cols = _columns(bounds, ("cell_key", "seed", "rho_star", "rho_star_start", "version"))
    cell_index = {c.key: c.index for c in sweep.cells}
    seed_index = {s: i for i, s in enumerate(sweep.seeds)}
    versions = set()
    for i, key in enumerate(cols["cell_key"]):
        c, s = cell_index.get(key), seed_index.get(int(cols["seed"][i]))
        if c is None or s is None or np.isfinite(out["rho_star"][c, s]):
            continue
        out["rho_star"][c, s] = cols["rho_star"][i]
        out["rho_star_start"][c, s] = cols["rho_star_start"][i]
        versions.add(cols["version"][i])
    if not np.isfinite(out["rho_star"]).any():
        return {}
    return {**out, "bound_versions": tuple(sorted(versions))}


def _columns(table, names) -> dict[str, list]:
    if hasattr(table, "column_names"):  # pyarrow
        return {n: table.column(n).to_pylist() for n in names}
    return {n: list(table[n]) for n in names}


def _stats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ok = np.isfinite(x)
    n = ok.sum(axis=-1)
    filled = np.where(ok, x, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = filled.sum(axis=-1) / n
        dev = np.where(ok, x - mean[..., None], 0.0)
        sd = np.sqrt((dev**2).sum(axis=-1) / (n - 1))
    mean = np.where(n > 0, mean, np.nan)
    sd = np.where(n > 1, sd, np.nan)
    return n, mean, sd


def t_quantile(df, q: float = 0.975):
    """Quantile ``q`` (> 0.5) of Student's t with integer ``df`` >= 1 degrees of freedom.

    Exact to about 1e-12: bisection on the closed form of the t distribution
    for integer degrees of freedom (Abramowitz & Stegun 26.7.3-4), so that a
    report needs no scipy import.
    """
    df = np.asarray(df)
    out = np.empty(df.shape)
    for i, nu in np.ndenumerate(df):
        out[i] = _t_quantile_one(int(nu), q)
    return out if out.ndim else float(out)


@functools.lru_cache(maxsize=512)
def _t_quantile_one(nu: int, q: float) -> float:
    if nu < 1:
        return math.nan
    target = 2.0 * q - 1.0  # P(|T| <= t)
    lo, hi = 0.0, 1.0
    while _t_central(hi, nu) < target:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _t_central(mid, nu) < target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-13 * hi:
            break
    return 0.5 * (lo + hi)


def _t_central(t: float, nu: int) -> float:
    """P(|T| <= t) for Student's t with integer ``nu`` degrees of freedom."""
    theta = math.atan(t / math.sqrt(nu))
    c2 = math.cos(theta) ** 2
    if nu == 1:
        return 2.0 / math.pi * theta
    if nu % 2:  # odd: (2/pi)(theta + sin cos (1 + 2/3 c^2 + 2.4/3.5 c^4 + ...))
        term, total = 1.0, 1.0
        for k in range(1, (nu - 1) // 2):
            term *= c2 * (2 * k) / (2 * k + 1)
            total += term
        return 2.0 / math.pi * (theta + math.sin(theta) * math.cos(theta) * total)
    term, total = 1.0, 1.0  # even: sin (1 + 1/2 c^2 + 1.3/2.4 c^4 + ...)
    for k in range(1, nu // 2):
        term *= c2 * (2 * k - 1) / (2 * k)
        total += term
    return math.sin(theta) * total


# ---------------------------------------------------------------- published
def read_published(source) -> dict[tuple[str, float, str], tuple[float, float]]:
    """Published values: ``(field, value, algorithm) -> (mean, sd)``.

    ``source`` is ``"table1"`` (the paper's Table 1, shipped with the package)
    or the path of a CSV with columns ``sweep`` (a field name, or SR / RV /
    UR), ``value``, ``algorithm``, ``mean``, ``sd``.
    """
    if source in BUILTIN_COMPARE:
        text, where = shipped_text(BUILTIN_COMPARE[source]), f"compare={source!r}"
    else:
        where = f"compare={str(source)!r}"
        try:
            text = Path(source).read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{where}: cannot be read ({exc})") from None
    reader = csv.DictReader(io.StringIO(text))
    need = ("sweep", "value", "algorithm", "mean", "sd")
    if reader.fieldnames is None or any(c not in reader.fieldnames for c in need):
        raise ConfigError(f"{where}: needs the CSV columns {', '.join(need)}")
    out = {}
    for line, row in enumerate(reader, start=2):
        name = row["sweep"].strip()
        name = ALIASES.get(name.lower(), name)
        try:
            value = float(row["value"])
            mean = float(row["mean"])
            sd = float(row["sd"]) if row["sd"].strip() else math.nan
        except ValueError:
            raise ConfigError(f"{where}: line {line}: value, mean and sd must be numbers") from None
        out[(name, value, row["algorithm"].strip())] = (mean, sd)
    return out


def _published_lookup(sweep: Sweep):
    if sweep.compare is None:
        return None
    table = read_published(sweep.compare)

    def lookup(parameter: str, value, algorithm: str) -> tuple[float, float] | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None
        for (p, v, a), ms in table.items():
            if p == parameter and a == algorithm and math.isclose(v, value, abs_tol=1e-9):
                return ms
        return None

    return lookup


# -------------------------------------------------------------------- rows
def table_rows(results: Results) -> list[dict[str, Any]]:
    """Long rows of the Table 1 report: one per (section, value, controller)."""
    sweep = results.sweep
    n, mean, sd = results.stats()
    lookup = _published_lookup(sweep)
    pairs = [results.paired(k - 1, k) for k in range(1, len(sweep.controllers))]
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
                above = None
                if k > 0 and pairs[k - 1]["n"][c] > 0:
                    above = bool(pairs[k - 1]["mean"][c] > 0)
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
    """Long rows of the paired differences: one per (section, value, adjacent pair)."""
    sweep = results.sweep
    lookup = _published_lookup(sweep)
    rows = []
    ctrls = sweep.controllers
    pairs = [(k - 1, k, results.paired(k - 1, k)) for k in range(1, len(ctrls))]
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
                        "holds": bool(m > 0) if math.isfinite(m) else None,
                        "resolved": bool(low > 0 or high < 0) if math.isfinite(low) else None,
                    }
                )
    return rows


# --------------------------------------------------------------- formatting
def _num(x: float, digits: int = 3, signed: bool = False) -> str:
    if x is None or not math.isfinite(x):
        return DASH
    return f"{x:+.{digits}f}" if signed else f"{x:.{digits}f}"


def _mean_sd(mean: float, sd: float, digits: int = 3) -> str:
    """``mean ± sd``; ``mean`` alone if there is no sd, a dash if there is no mean."""
    if not math.isfinite(mean):
        return DASH
    if not math.isfinite(sd):
        return _num(mean, digits)
    return f"{_num(mean, digits)} ± {_num(sd)}"


def _value(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _by_cell(rows, key_fields):
    out = {}
    for r in rows:
        out[tuple(r[f] for f in key_fields)] = r
    return out


def _base_line(sweep: Sweep) -> str:
    from ctograph.experiments.sweep import _world_dict

    return ", ".join(f"{k}={_value(v)}" for k, v in _world_dict(sweep.base).items())


def _seeds_line(seeds: tuple[int, ...]) -> str:
    if len(seeds) > 1 and seeds == tuple(range(seeds[0], seeds[0] + len(seeds))):
        return f"{len(seeds)} seeds ({seeds[0]}..{seeds[-1]})"
    return f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''} ({', '.join(map(str, seeds))})"


def _controllers_line(sweep: Sweep) -> str:
    parts = []
    for c in sweep.controllers:
        params = ", ".join(f"{k}={_value(v)}" for k, v in c.params.items())
        name = c.label if c.label == c.algorithm else f"{c.label} = {c.algorithm}"
        parts.append(f"{name} ({params})" if params else name)
    return "; ".join(parts)


def _ranking(sweep: Sweep) -> str:
    return " → ".join(c.label for c in sweep.controllers)


def to_markdown(results: Results) -> str:
    """The report as Markdown: Table 1 layout, then the paired differences."""
    sweep = results.sweep
    rows = table_rows(results)
    cells = _by_cell(rows, ("section", "value", "controller"))
    has_paper = sweep.compare is not None
    out = [f"# Sweep `{sweep.name}`", ""]
    if sweep.description:
        out += [sweep.description, ""]
    out += [
        f"rho = ANOT / M, mean ± sd (ddof = 1) over {_seeds_line(sweep.seeds)} per cell; "
        f"{results.n_stored} of {sweep.n_runs} runs stored"
        f" (ctograph {', '.join(results.versions) or '?'}).",
        "",
        f"- Base: `{_base_line(sweep)}`",
        f"- Controllers: {_controllers_line(sweep)}",
    ]
    if has_paper:
        out.append(f"- paper: the published values ({sweep.compare}); diff = ours − paper.")
    if len(sweep.controllers) > 1:
        out.append(
            f"- {MARK_ORDER}: ours is not above the controller before it in the ranking "
            f"{_ranking(sweep)} (that ordering does not hold in ours)."
        )
    if results.has_bounds:
        out.append(f"- {_bound_line(results)}")
    for sec in results.sections():
        out += ["", f"## {section_title(sec.parameter)}", ""]
        head = ["controller", ""] + [_value(v) for v in sec.values]
        out.append("| " + " | ".join(head) + " |")
        out.append("|:--|:--|" + "--:|" * len(sec.values))
        for ctrl in sweep.controllers:
            ours, paper, diff = [], [], []
            for v in sec.values:
                r = cells[(sec.parameter, v, ctrl.label)]
                mark = MARK_ORDER if r["above_previous"] is False else ""
                ours.append(_mean_sd(r["mean"], r["sd"]) + mark)
                paper.append(_mean_sd(r["paper_mean"], r["paper_sd"], 2))
                diff.append(_num(r["diff"], signed=True))
            out.append("| " + " | ".join([ctrl.label, "ours", *ours]) + " |")
            if has_paper:
                out.append("| " + " | ".join(["", "paper", *paper]) + " |")
                out.append("| " + " | ".join(["", "diff", *diff]) + " |")
            if results.has_bounds:
                share = _row_values(cells, sec, ctrl.label, _mean_sd, "share_")
                out.append("| " + " | ".join(["", "share", *share]) + " |")
        for label, name, what in _bound_row_labels(results):
            vals = _row_values(cells, sec, label, _mean_sd)
            out.append("| " + " | ".join([name, what, *vals]) + " |")
    if sweep.mode == "grid" and sweep.sections:
        out += ["", "## All cells", ""]
        out += _markdown_cells(results)
    if len(sweep.controllers) > 1:
        out += ["", _markdown_paired(results)]
    return "\n".join(out).rstrip() + "\n"


def _markdown_cells(results: Results) -> list[str]:
    sweep = results.sweep
    names = [name for name, _ in sweep.vary]
    n, mean, sd = results.stats()
    head = names + [c.label for c in sweep.controllers]
    ceilings = []
    if results.has_bounds:
        head += [BOUND_LABEL, BOUND_START_LABEL]
        ceilings = [results.bound_stats(), results.bound_stats(start=True)]
    lines = ["| " + " | ".join(head) + " |", "|" + "--:|" * len(head)]
    for cell in sweep.cells:
        vals = [_value(getattr(cell.scenario, f)) for f in names]
        vals += [_mean_sd(mean[cell.index, k], sd[cell.index, k]) for k in
                 range(len(sweep.controllers))]  # fmt: skip
        vals += [_mean_sd(bmean[cell.index], bsd[cell.index]) for _, bmean, bsd in ceilings]
        lines.append("| " + " | ".join(vals) + " |")
    return lines


def _bound_line(results: Results) -> str:
    """The legend of the bound rows (Markdown)."""
    n_worlds = len(results.sweep.cells) * len(results.sweep.seeds)
    return (
        f"{BOUND_LABEL}: exact ceiling on rho, the mean over steps of the largest number of "
        "targets N disks of radius SR can cover (teleporting observers), / M; "
        f"{BOUND_START_LABEL} (start-aware): the same with only the targets an observer can "
        "reach from its start at its speed; mean ± sd over seeds, bounds of "
        f"{results.n_bounds} of {n_worlds} worlds stored "
        f"(ctograph {', '.join(results.bound_versions) or '?'}). share: mean over seeds of "
        f"rho / {BOUND_START_LABEL} on the same world (cell and seed), ± sd."
    )


def _row_values(cells, sec: Section, label: str, fmt, prefix: str = "") -> list[str]:
    """``fmt(mean, sd)`` of row ``label`` of ``sec`` at each value (``prefix``: share_)."""
    out = []
    for v in sec.values:
        r = cells[(sec.parameter, v, label)]
        out.append(fmt(r[f"{prefix}mean"], r[f"{prefix}sd"]))
    return out


def _bound_row_labels(results: Results) -> list[tuple[str, str, str]]:
    """(row label in table_rows, first column, second column) of the bound rows."""
    if not results.has_bounds:
        return []
    return [(BOUND_LABEL, BOUND_LABEL, "bound"), (BOUND_START_LABEL, "", "start-aware")]


def _markdown_paired(results: Results) -> str:
    sweep = results.sweep
    rows = paired_rows(results)
    cells = _by_cell(rows, ("section", "value", "lower"))
    has_paper = sweep.compare is not None
    out = [
        "## Paired differences",
        "",
        "rho(upper) − rho(lower) on the same seeds, hence identical worlds: mean over seeds "
        "[95 % Student-t interval]. "
        f"No mark: the ordering {_ranking(sweep)} holds in ours (the interval is above 0); "
        f"{MARK_REVERSED}: it is reversed (the interval is below 0); "
        f"{MARK_UNRESOLVED}: not resolved (the interval contains 0)."
        + (" paper: the difference of the published means." if has_paper else ""),
    ]
    ctrls = sweep.controllers
    for sec in results.sections():
        out += ["", f"### {section_title(sec.parameter)}", ""]
        head = ["pair", ""] + [_value(v) for v in sec.values]
        out.append("| " + " | ".join(head) + " |")
        out.append("|:--|:--|" + "--:|" * len(sec.values))
        for k in range(1, len(ctrls)):
            ours, paper = [], []
            for v in sec.values:
                r = cells[(sec.parameter, v, ctrls[k - 1].label)]
                ours.append(_paired_cell(r))
                paper.append(_num(r["paper_diff"], 2, signed=True))
            out.append("| " + " | ".join([f"{ctrls[k - 1].label} → {ctrls[k].label}", "ours",
                                          *ours]) + " |")  # fmt: skip
            if has_paper:
                out.append("| " + " | ".join(["", "paper", *paper]) + " |")
    return "\n".join(out)


def _paired_cell(r: dict[str, Any]) -> str:
    if r["n"] == 0:
        return DASH
    mark = ""
    if r["resolved"] is False:
        mark = " " + MARK_UNRESOLVED
    elif r["holds"] is False:
        mark = " " + MARK_REVERSED
    ci = (
        f" [{_num(r['ci_low'], signed=True)}, {_num(r['ci_high'], signed=True)}]"
        if math.isfinite(r["ci_low"])
        else ""
    )
    return f"{_num(r['mean'], signed=True)}{ci}{mark}"


# -------------------------------------------------------------------- LaTeX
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


def _tex(s: str) -> str:
    return "".join(_TEX.get(ch, ch) for ch in s)


def _tex_num(x: float, digits: int = 3, signed: bool = False) -> str:
    if x is None or not math.isfinite(x):
        return "--"
    s = f"{x:+.{digits}f}" if signed else f"{x:.{digits}f}"
    return f"${s}$" if signed else s


def _tex_mean_sd(mean: float, sd: float, digits: int = 3) -> str:
    if not math.isfinite(mean):
        return "--"
    if not math.isfinite(sd):
        return _tex_num(mean, digits)
    return f"{_tex_num(mean, digits)} ({_tex_num(sd)})"


def to_latex(results: Results) -> str:
    """The report as LaTeX (booktabs): the Table 1 tabular, then the paired one."""
    sweep = results.sweep
    rows = table_rows(results)
    cells = _by_cell(rows, ("section", "value", "controller"))
    has_paper = sweep.compare is not None
    sections = results.sections()
    width = max(len(s.values) for s in sections)
    out = [
        f"% ctograph sweep {sweep.name!r}: rho, mean (sd, ddof = 1) over "
        f"{_seeds_line(sweep.seeds)}; {results.n_stored} of {sweep.n_runs} runs.",
        "% Needs \\usepackage{booktabs}. \\dag: not above the previous controller.",
    ]
    if results.has_bounds:
        out.append(
            f"% rho*: exact ceiling (teleporting observers), rho*-start: start-aware; "
            f"mean (sd) over seeds, {results.n_bounds} worlds. share: mean over seeds of "
            "rho / rho*-start on the same world."
        )
    out += [
        r"\begin{tabular}{ll" + "r" * width + "}",
        r"\toprule",
    ]
    for i, sec in enumerate(sections):
        if i:
            out.append(r"\midrule")
        head = [rf"\multicolumn{{2}}{{l}}{{{_tex(section_title(sec.parameter))}}}"]
        head += [_tex(_value(v)) for v in sec.values] + [""] * (width - len(sec.values))
        out += [" & ".join(head) + r" \\", r"\midrule"]
        for k, ctrl in enumerate(sweep.controllers):
            ours, paper, diff = [], [], []
            for v in sec.values:
                r = cells[(sec.parameter, v, ctrl.label)]
                mark = r"\textsuperscript{\dag}" if r["above_previous"] is False else ""
                ours.append(_tex_mean_sd(r["mean"], r["sd"]) + mark)
                paper.append(_tex_mean_sd(r["paper_mean"], r["paper_sd"], 2))
                diff.append(_tex_num(r["diff"], signed=True))
            pad = [""] * (width - len(sec.values))
            if k:
                out.append(r"\addlinespace")
            out.append(" & ".join([_tex(ctrl.label), "ours", *ours, *pad]) + r" \\")
            if has_paper:
                out.append(" & ".join(["", "paper", *paper, *pad]) + r" \\")
                out.append(" & ".join(["", "diff", *diff, *pad]) + r" \\")
            if results.has_bounds:
                share = _row_values(cells, sec, ctrl.label, _tex_mean_sd, "share_")
                out.append(" & ".join(["", "share", *share, *pad]) + r" \\")
        labels = _bound_row_labels(results)
        if labels:
            out.append(r"\addlinespace")
        for label, name, what in labels:
            vals = _row_values(cells, sec, label, _tex_mean_sd)
            pad = [""] * (width - len(sec.values))
            first = r"$\rho^*$" if name else ""
            out.append(" & ".join([first, what, *vals, *pad]) + r" \\")
    out += [r"\bottomrule", r"\end{tabular}"]
    if len(sweep.controllers) > 1:
        out += ["", _latex_paired(results, width)]
    return "\n".join(out) + "\n"


def _latex_paired(results: Results, width: int) -> str:
    sweep = results.sweep
    ctrls = sweep.controllers
    cells = _by_cell(paired_rows(results), ("section", "value", "lower"))
    has_paper = sweep.compare is not None
    out = [
        "% Paired differences rho(upper) - rho(lower) on the same seeds: mean "
        "[95% t interval]; $\\times$: interval below 0 (reversed); $\\sim$: it contains 0.",
        r"\begin{tabular}{ll" + "r" * width + "}",
        r"\toprule",
    ]
    for i, sec in enumerate(results.sections()):
        if i:
            out.append(r"\midrule")
        head = [rf"\multicolumn{{2}}{{l}}{{{_tex(section_title(sec.parameter))}}}"]
        head += [_tex(_value(v)) for v in sec.values] + [""] * (width - len(sec.values))
        out += [" & ".join(head) + r" \\", r"\midrule"]
        for k in range(1, len(ctrls)):
            ours, paper = [], []
            for v in sec.values:
                r = cells[(sec.parameter, v, ctrls[k - 1].label)]
                if r["n"] == 0:
                    ours.append("--")
                else:
                    mark = ""
                    if r["resolved"] is False:
                        mark = r"\,$\sim$"
                    elif r["holds"] is False:
                        mark = r"\,$\times$"
                    ci = ""
                    if math.isfinite(r["ci_low"]):
                        lo, hi = _num(r["ci_low"], signed=True), _num(r["ci_high"], signed=True)
                        ci = f" [${lo}$, ${hi}$]"
                    ours.append(f"{_tex_num(r['mean'], signed=True)}{ci}{mark}")
                paper.append(_tex_num(r["paper_diff"], 2, signed=True))
            pad = [""] * (width - len(sec.values))
            pair = _tex(f"{ctrls[k - 1].label} → {ctrls[k].label}")
            if k > 1:
                out.append(r"\addlinespace")
            out.append(" & ".join([pair, "ours", *ours, *pad]) + r" \\")
            if has_paper:
                out.append(" & ".join(["", "paper", *paper, *pad]) + r" \\")
    out += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(out)


# ---------------------------------------------------------------------- CSV
def _csv_text(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    if not rows:
        return ""
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: _csv_value(v) for k, v in r.items()})
    return buf.getvalue()


def _csv_value(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return v


def cells_rows(results: Results) -> list[dict[str, Any]]:
    """One row per (cell, controller): every varied field, n, mean, sd, mean ANOT and wall."""
    sweep = results.sweep
    n, mean, sd = results.stats()
    names = [name for name, _ in sweep.vary]
    anot = _stats(results.anot)[1]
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


# ------------------------------------------------------------------ writing
def write_report(results: Results, root, figures: bool = True) -> list[Path]:
    """Write report.md, report.tex, report.csv, paired.csv, cells.csv (and figures) in ``root``."""
    import warnings

    from ctograph.experiments.store import _atomic_write

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    texts = {
        "report.md": to_markdown(results),
        "report.tex": to_latex(results),
        "report.csv": _csv_text(table_rows(results)),
        "paired.csv": _csv_text(paired_rows(results)),
        "cells.csv": _csv_text(cells_rows(results)),
    }
    written = []
    for name, text in texts.items():
        _atomic_write(root / name, text)
        written.append(root / name)
    if figures:
        from ctograph.experiments.figures import plot_all

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            written += plot_all(results, root / "figures")
    return written
