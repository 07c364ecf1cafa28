"""Renderers of docs/traffic.md: the traffic comparison (rho and prediction quality).

Each renderer reads ``benchmarks/results/*.json`` through ``_common.read`` and
returns the Markdown between its ``<!-- begin:NAME -->`` and ``<!-- end:NAME
-->`` markers; :data:`SECTIONS` is merged into ``docs.DOCUMENTS``.

All figures come from ``benchmarks/results/traffic.json``, which
``benchmarks/traffic_compare.py`` writes: ``results[world][motion]`` holds the
per-seed ``rho`` of each controller, the ``prediction`` quality per horizon h
and predictor, and the ``run`` (and ``quality_run``) that made them. A table
renders the cells it finds and names, for each cell it lacks, the command that
makes it (a machine without SUMO has no ``sumo`` cells).
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import stats

import _common
from _docs_format import _missing, _prov, _row

COMMAND = "python benchmarks/traffic_compare.py"
OSM = (
    "--motions sumo --osm <Helsinki.osm.pbf> --only-world helsinki-osm --seeds 10 --quality-seeds 3"
)
#: Seeds of traffic_compare.py's rho and quality runs by default: other counts are named.
DEFAULT_SEEDS, DEFAULT_QUALITY_SEEDS = 20, 5
WORLDS = {"delaunay": "Delaunay", "helsinki": "Helsinki", "helsinki-osm": "Helsinki from OSM"}
#: The planners whose predictors are compared (columns "hchp ..." and "greedy ...").
PLANNERS = ("hchp", "greedy-predictive")
#: Suffix of the cells of runs on the map's road speeds (traffic_compare.SPEEDS).
SPEEDS = ", road speeds"


def command(world: str, motion: str) -> str:
    """The ``traffic_compare.py`` command that makes the cell ``results[world][motion]``."""
    base, speeds = motion.removesuffix(SPEEDS), motion.endswith(SPEEDS)
    if world == "helsinki-osm":
        args = OSM
    elif base == "sumo":
        args = "--motions sumo"
    else:
        args = "--motions trips" if speeds else ""
    return " ".join(filter(None, [COMMAND, args, "--speeds" if speeds else ""]))


def interval(x) -> tuple[float, float]:
    """Mean and half-width of the 95 % Student-t interval of the mean (traffic_compare's)."""
    x = np.asarray(x, dtype=float)
    half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size)
    return float(x.mean()), float(half)


def _cells(cells) -> tuple[list[tuple[str, str, dict]], list[str], dict | None]:
    """The stored cells among ``cells`` ((world, motion) pairs), the commands of the others."""
    d = _common.read("traffic")
    results = d["results"] if d else {}
    found, lacking = [], []
    for world, motion in cells:
        cell = results.get(world, {}).get(motion)
        if cell is None:
            lacking.append(command(world, motion))
        else:
            found.append((world, motion, cell))
    return found, list(dict.fromkeys(lacking)), d


def _run_prov(run: dict, last: dict | None, what: str = "") -> str:
    """A run's provenance line: its command (scrubbed), seeds, load average before it.

    The start, the load after and the git revision are stored only for the last
    run of traffic_compare.py (the file's top level); they are given for it.
    """
    cmd = _common.scrub(run["command"])
    text = f"_{what}`{cmd}`, {run['seeds']} seeds"
    if last and last["command"] == run["command"] and last["load_before"] == run["load_before"]:
        return (
            f"{text}, {last['started']}, load average {last['load_before']} -> "
            f"{last['load_after']}, git {last['machine']['git']}._"
        )
    return f"{text}, load average before {run['load_before']}._"


def _label(world: str, motion: str, worlds: dict) -> str:
    return f"{worlds.get(world, WORLDS[world])}, {motion.replace('random-walk', 'random walk')}"


def _diff(x, base) -> str:
    """A paired difference, **bold** where its 95 % interval excludes 0 (|mean| > half-width)."""
    mean, half = interval(np.subtract(x, base))
    text = f"{mean:+.3f} ± {half:.3f}"
    return f"**{text}**" if abs(mean) > half else text


def _finish(rows: list[str], lacking: list[str], provs: list[str]) -> str:
    body = "\n".join(rows) if len(rows) > 2 else ""
    return "\n\n".join(filter(None, [body, *dict.fromkeys(provs), *map(_missing, lacking)]))


def rho(cells, worlds=None) -> str:
    """rho per world and motion: kmeans, and hchp and greedy-predictive per predictor.

    Means with their 95 % half-widths; for ``learned`` and ``oracle`` the paired
    difference to the same planner with ``uniform`` (seed by seed), **bold**
    where its interval excludes 0 (|mean| > half-width, unrounded). ``=`` where
    the oracle's runs are the uniform ones: not run (``sumo``, where it predicts
    as uniform) or stored with the very same rho on every seed (random walk).
    Runs of other than 20 seeds name their count in the row's label.

    Parameters
    ----------
    cells : list of (str, str)
        The rows: (world, motion) keys of ``traffic.json``'s ``results``.
    worlds : dict, optional
        World key -> row label, where it differs from :data:`WORLDS`.

    Returns
    -------
    str
        The table, one provenance line per run, one line per missing cell.
    """
    found, lacking, d = _cells(cells)
    rows = [
        "| world, motion | kmeans | hchp uniform | hchp learned | hchp oracle "
        "| greedy uniform | greedy learned | greedy oracle |",
        "|---|---|---|---|---|---|---|---|",
    ]
    provs = []
    for world, motion, cell in found:
        r, run = cell["rho"], cell["run"]
        label = _label(world, motion, worlds or {})
        if run["seeds"] != DEFAULT_SEEDS:
            label += f", {run['seeds']} seeds"
        out = [label, "{:.3f} ± {:.3f}".format(*interval(r["kmeans"]))]
        for family in PLANNERS:
            uniform = r[f"{family}/uniform"]
            out.append("{:.3f} ± {:.3f}".format(*interval(uniform)))
            out.append(_diff(r[f"{family}/learned"], uniform))
            oracle = r.get(f"{family}/oracle")
            out.append("=" if oracle is None or oracle == uniform else _diff(oracle, uniform))
        rows.append(_row(out))
        provs.append(_run_prov(run, d))
    return _finish(rows, lacking, provs)


def _quality_prov(cell: dict, d: dict | None) -> str:
    """The provenance of a cell's prediction quality: its ``quality_run``, else its rho run's.

    A cell without ``quality_run`` was measured by the rho run, which stored no
    quality seed count: traffic_compare.py's default, :data:`DEFAULT_QUALITY_SEEDS`.
    """
    if "quality_run" in cell:
        return _run_prov(cell["quality_run"], d, "prediction quality: ")
    run = {**cell["run"], "seeds": DEFAULT_QUALITY_SEEDS}
    return _run_prov(run, d, "prediction quality, in the rho run (its default seeds): ")


def quality(cells_h) -> str:
    """Hit rate and log-loss per predictor, h steps ahead, along greedy-predictive/learned runs.

    ``cells_h``: ((world, motion), horizons) pairs, the rows shown. The
    oracle's figures are given even where they are the uniform ones (random walk).
    Returns the table, one provenance line per run, one line per missing cell.
    """
    found, lacking, d = _cells([c for c, _ in cells_h])
    horizons = dict(cells_h)
    rows = [
        "| world, motion | h | hit uniform | hit learned | hit oracle "
        "| log-loss uniform | learned | oracle |",
        "|---|---|---|---|---|---|---|---|",
    ]
    provs = []
    for world, motion, cell in found:
        for h in horizons[world, motion]:
            by = cell["prediction"].get(str(h))
            if by is None:
                continue
            hits = [f"{by[p]['hit']:.3f}" for p in ("uniform", "learned", "oracle")]
            losses = [f"{by[p]['log_loss']:.3f}" for p in ("uniform", "learned", "oracle")]
            rows.append(_row([_label(world, motion, {}), h, *hits, *losses]))
        provs.append(_quality_prov(cell, d))
    return _finish(rows, lacking, provs)


def _near(q: dict, key: str) -> str:
    return f"{q[key]:.3f}" if key in q else "-"


def quality_sumo(cells_h) -> str:
    """The spatial prediction measures under sumo: uniform and learned turns.

    Exact hits are impossible under sumo (cars do not drive at the predicted
    speed), so only: the most likely point within SR of the true position
    ("top within SR") and the probability put within SR of it ("mass within
    SR"). The oracle predicts as uniform there and is left out. Quality runs of
    other than 5 seeds name their count in the row's label.
    ``cells_h``: ((world, motion), horizons) pairs, the rows shown. Returns the
    table, one provenance line per run, one line per missing cell.
    """
    found, lacking, d = _cells([c for c, _ in cells_h])
    horizons = dict(cells_h)
    rows = [
        "| world, motion | h | top within SR: uniform | learned "
        "| mass within SR: uniform | learned |",
        "|---|---|---|---|---|---|",
    ]
    provs = []
    for world, motion, cell in found:
        label = _label(world, motion, {})
        seeds = cell.get("quality_run", {}).get("seeds", DEFAULT_QUALITY_SEEDS)
        if seeds != DEFAULT_QUALITY_SEEDS:
            label += f" ({seeds} seeds)"
        for h in horizons[world, motion]:
            by = cell["prediction"].get(str(h))
            if by is None:
                continue
            cols = [_near(by[p], k) for k in ("near", "mass_near") for p in ("uniform", "learned")]
            rows.append(_row([label, h, *cols]))
        provs.append(_quality_prov(cell, d))
    return _finish(rows, lacking, provs)


def quality_speeds(cells_h) -> str:
    """Prediction on the map's road speeds: hit rate, top and mass within SR, per predictor.

    A hit rate of exactly 0 is written ``0``. ``=``: the oracle's figures are the
    uniform ones (under sumo, where it predicts as uniform). **Bold**: learned's
    spatial measures where the uniform ones equal those of the same world and
    motion without road speeds, i.e. the same traffic, in which only what
    ``learned`` learns (the speeds too) changed (the sumo cells).
    ``cells_h``: ((world, motion), horizons) pairs, the rows shown. Returns the
    table, one provenance line per run, one line per missing cell.
    """
    found, lacking, d = _cells([c for c, _ in cells_h])
    horizons = dict(cells_h)
    results = d["results"] if d else {}
    rows = [
        "| world, motion | h | hit: uniform | learned | oracle "
        "| top within SR: uniform | learned | oracle "
        "| mass within SR: uniform | learned | oracle |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    provs = []
    for world, motion, cell in found:
        without = results.get(world, {}).get(motion.removesuffix(SPEEDS), {})
        for h in horizons[world, motion]:
            by = cell["prediction"].get(str(h))
            if by is None:
                continue
            same = by["oracle"] == by["uniform"]
            base = without.get("prediction", {}).get(str(h), {}).get("uniform", {})
            bold = all(k in base and base[k] == by["uniform"][k] for k in ("near", "mass_near"))
            cols = []
            for key in ("hit", "near", "mass_near"):
                for p in ("uniform", "learned", "oracle"):
                    if p == "oracle" and same:
                        cols.append("=")
                    elif key == "hit" and by[p][key] == 0:
                        cols.append("0")
                    else:
                        text = _near(by[p], key)
                        cols.append(
                            f"**{text}**" if bold and p == "learned" and key != "hit" else text
                        )
            rows.append(_row([_label(world, motion, {}), h, *cols]))
        provs.append(_quality_prov(cell, d))
    return _finish(rows, lacking, provs)


def hchp_oracle_reach() -> str:
    """``hchp`` with the oracle against ``uniform`` as its reach and horizon change
    (``benchmarks/hchp_oracle_reach.py``: paired seeds, 95 % Student-t half-widths)."""
    d = _common.read("hchp_oracle_reach")
    if d is None:
        return _missing("python benchmarks/hchp_oracle_reach.py")
    rows = [_row(["hchp on Helsinki trips", "rho, uniform", "rho, oracle", "oracle - uniform"]),
            "|---|---:|---:|---:|"]  # fmt: skip
    for name, v in d["variants"].items():
        diff = f"{v['diff']:+.3f} ± {v['half']:.3f}"
        if abs(v["diff"]) > v["half"]:  # the paired interval excludes 0
            diff = f"**{diff}**"
        rows.append(_row([name, f"{v['uniform']:.3f}", f"{v['oracle']:.3f}", diff]))
    return (f"{d['seeds']} paired seeds; bold where the interval excludes 0.\n\n"
            + "\n".join(rows) + "\n\n" + _prov(d))  # fmt: skip


#: marker name -> renderer, for docs/traffic.md
SECTIONS: dict = {
    "hchp_oracle_reach": hchp_oracle_reach,
    "traffic_rho": functools.partial(
        rho,
        [(w, m) for w in ("delaunay", "helsinki") for m in ("random-walk", "trips")],
    ),
    "traffic_rho_sumo": functools.partial(
        rho,
        [("helsinki", "sumo"), ("helsinki-osm", "sumo")],
        {"helsinki-osm": "Helsinki from OSM (`--osm`)"},
    ),
    "traffic_quality_sumo": functools.partial(
        quality_sumo, [(("helsinki", "sumo"), (4, 10, 30)), (("helsinki-osm", "sumo"), (10, 30))]
    ),
    "traffic_quality": functools.partial(
        quality,
        [
            (("delaunay", "random-walk"), (10,)),
            (("delaunay", "trips"), (10, 30)),
            (("helsinki", "random-walk"), (10,)),
            (("helsinki", "trips"), (10, 30)),
        ],
    ),
    "traffic_rho_speeds": functools.partial(
        rho,
        [
            ("helsinki", "trips" + SPEEDS),
            ("helsinki", "sumo" + SPEEDS),
            ("helsinki-osm", "sumo" + SPEEDS),
        ],  # fmt: skip
    ),
    "traffic_quality_speeds": functools.partial(
        quality_speeds,
        [
            (c, (10, 30))
            for c in [
                ("helsinki", "trips" + SPEEDS),
                ("helsinki", "sumo" + SPEEDS),
                ("helsinki-osm", "sumo" + SPEEDS),
            ]
        ],  # fmt: skip
    ),
}
