"""The measured tables of docs/traffic.md, rendered from benchmarks/results/traffic.json.

``benchmarks/docs_traffic.py`` renders rho per world, motion and controller
(with paired differences) and the prediction quality per h. These tests check
the rendered cells against the stored values computed here independently
(two cells per table, picked by hand), the rules for ``=`` and **bold**, and
that a traffic.json lacking worlds or motions (a machine without SUMO) renders
the rows it has and names the command that makes the others.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
STORED = json.loads((BENCH / "results" / "traffic.json").read_text())
SUMO_CELLS = {("helsinki", "sumo"), ("helsinki", "sumo, road speeds")}
OSM_CELLS = {("helsinki-osm", "sumo"), ("helsinki-osm", "sumo, road speeds")}


@pytest.fixture
def traffic(monkeypatch):
    """benchmarks/docs_traffic.py, loaded as tests/test_benchmarks_docs.py loads docs.py."""
    monkeypatch.delenv("CTOGRAPH_BENCH_RESULTS", raising=False)
    monkeypatch.syspath_prepend(str(BENCH))  # the scripts import _common by name
    spec = importlib.util.spec_from_file_location(
        "benchmarks_docs_traffic", BENCH / "docs_traffic.py"
    )
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop("_common", None)
    sys.modules.pop("_docs_format", None)


def _serve(monkeypatch, module, data):
    """Make the renderers read ``data`` as traffic.json."""
    monkeypatch.setattr(module._common, "read", lambda name: data if name == "traffic" else None)


def _without(cells) -> dict:
    """A copy of the stored traffic.json without the (world, motion) ``cells``."""
    data = copy.deepcopy(STORED)
    for world, motion in cells:
        data["results"].get(world, {}).pop(motion, None)
    data["results"] = {w: by for w, by in data["results"].items() if by}
    return data


def _table(text: str) -> dict[tuple[str, ...], dict[str, str]]:
    """The rows of the Markdown table in ``text``: row key -> {column header: cell}.

    The key is the first cell, and the second too when its header is ``h``;
    repeated headers (``learned`` after ``log-loss uniform``) get the previous
    full header's prefix (``log-loss learned``).
    """
    lines = [line for line in text.splitlines() if line.startswith("|")]
    if not lines:
        return {}
    split = [[c.strip() for c in line.strip("|").split("|")] for line in lines]
    header, rows = [], split[2:]
    prefix = ""
    for name in split[0]:
        if " " in name and name.split(" ")[-1] in ("uniform", "learned", "oracle"):
            prefix = name.rsplit(" ", 1)[0].rstrip(":")
            header.append(f"{prefix} {name.split(' ')[-1]}")
        elif name in ("learned", "oracle") and prefix:
            header.append(f"{prefix} {name}")
        else:
            header.append(name)
    width = 2 if header[1] == "h" else 1
    return {tuple(r[:width]): dict(zip(header, r, strict=True)) for r in rows}


def _interval(x) -> str:
    x = np.asarray(x, dtype=float)
    half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size)
    return f"{x.mean():.3f} ± {half:.3f}"


def _paired(rho, label, base) -> str:
    d = np.subtract(rho[label], rho[base])
    half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size)
    return f"{d.mean():+.3f} ± {half:.3f}"


def _cell(world, motion) -> dict:
    return STORED["results"][world][motion]


def test_rho_cells_are_the_stored_values(traffic, monkeypatch):
    _serve(monkeypatch, traffic, STORED)
    rows = _table(traffic.SECTIONS["traffic_rho"]())
    rho = _cell("helsinki", "trips")["rho"]
    assert rows["Helsinki, trips",]["kmeans"] == _interval(rho["kmeans"])
    assert rows["Helsinki, trips",]["greedy oracle"] == "**{}**".format(
        _paired(rho, "greedy-predictive/oracle", "greedy-predictive/uniform")
    )
    rows = _table(traffic.SECTIONS["traffic_rho_sumo"]())
    rho = _cell("helsinki-osm", "sumo")["rho"]
    key = ("Helsinki from OSM (`--osm`), sumo, 10 seeds",)
    assert rows[key]["hchp uniform"] == _interval(rho["hchp/uniform"])
    assert rows[key]["hchp learned"] == _paired(rho, "hchp/learned", "hchp/uniform")
    rows = _table(traffic.SECTIONS["traffic_rho_speeds"]())
    rho = _cell("helsinki", "trips, road speeds")["rho"]
    assert rows["Helsinki, trips, road speeds",]["greedy uniform"] == _interval(
        rho["greedy-predictive/uniform"]
    )
    # not bold: the interval holds 0
    assert rows["Helsinki, trips, road speeds",]["hchp learned"] == _paired(
        rho, "hchp/learned", "hchp/uniform"
    )


def test_rho_bold_and_equal_signs_follow_the_data(traffic, monkeypatch):
    _serve(monkeypatch, traffic, STORED)
    rows = _table(traffic.SECTIONS["traffic_rho"]())
    # random walk: the oracle is the uniform prediction (not run, or the same rho every seed)
    rho = _cell("delaunay", "random-walk")["rho"]
    assert rho.get("hchp/oracle", rho["hchp/uniform"]) == rho["hchp/uniform"]
    assert rows["Delaunay, random walk",]["hchp oracle"] == "="
    # trips: run, and its interval holds 0 on Delaunay
    assert rows["Delaunay, trips",]["hchp oracle"] == _paired(
        _cell("delaunay", "trips")["rho"], "hchp/oracle", "hchp/uniform"
    )
    rows = _table(traffic.SECTIONS["traffic_rho_speeds"]())
    row = rows["Helsinki from OSM, sumo, road speeds, 10 seeds",]
    assert row["hchp oracle"] == "="  # not run under sumo
    rho = _cell("helsinki-osm", "sumo, road speeds")["rho"]
    d = np.subtract(rho["hchp/learned"], rho["hchp/uniform"])
    half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size)
    assert abs(d.mean()) > half
    assert row["hchp learned"] == f"**{_paired(rho, 'hchp/learned', 'hchp/uniform')}**"


def test_quality_cells_are_the_stored_values(traffic, monkeypatch):
    _serve(monkeypatch, traffic, STORED)
    rows = _table(traffic.SECTIONS["traffic_quality"]())
    q = _cell("helsinki", "trips")["prediction"]
    assert rows["Helsinki, trips", "10"]["hit learned"] == f"{q['10']['learned']['hit']:.3f}"
    assert (
        rows["Helsinki, trips", "30"]["log-loss oracle"] == f"{q['30']['oracle']['log_loss']:.3f}"
    )
    assert ("Delaunay, random walk", "30") not in rows  # the rows chosen: h = 10 only

    rows = _table(traffic.SECTIONS["traffic_quality_sumo"]())
    q = _cell("helsinki", "sumo")["prediction"]
    assert (
        rows["Helsinki, sumo", "10"]["top within SR learned"] == f"{q['10']['learned']['near']:.3f}"
    )
    q = _cell("helsinki-osm", "sumo")["prediction"]
    row = rows["Helsinki from OSM, sumo (3 seeds)", "30"]
    assert row["mass within SR uniform"] == f"{q['30']['uniform']['mass_near']:.3f}"

    rows = _table(traffic.SECTIONS["traffic_quality_speeds"]())
    q = _cell("helsinki", "trips, road speeds")["prediction"]
    row = rows["Helsinki, trips, road speeds", "30"]
    assert row["hit oracle"] == f"{q['30']['oracle']['hit']:.3f}"
    assert row["top within SR learned"] == f"{q['30']['learned']['near']:.3f}"  # not bold
    q = _cell("helsinki", "sumo, road speeds")["prediction"]
    row = rows["Helsinki, sumo, road speeds", "10"]
    assert row["mass within SR learned"] == f"**{q['10']['learned']['mass_near']:.3f}**"
    assert row["hit uniform"] == "0" and row["top within SR oracle"] == "="


def test_a_machine_without_sumo_renders_the_rest_and_names_the_commands(traffic, monkeypatch):
    _serve(monkeypatch, traffic, _without(SUMO_CELLS | OSM_CELLS))
    text = traffic.SECTIONS["traffic_rho"]()
    assert "no results yet" not in text and len(_table(text)) == 4
    text = traffic.SECTIONS["traffic_rho_speeds"]()
    assert list(_table(text)) == [("Helsinki, trips, road speeds",)]
    assert "run `python benchmarks/traffic_compare.py --motions sumo --speeds`" in text
    assert "--only-world helsinki-osm --seeds 10 --quality-seeds 3 --speeds`" in text
    for name in ("traffic_rho_sumo", "traffic_quality_sumo"):
        text = traffic.SECTIONS[name]()
        assert "|" not in text, name  # no rows: no table either
        assert "_(no results yet: run `python benchmarks/traffic_compare.py --motions sumo`)_" in (
            text
        )
    text = traffic.SECTIONS["traffic_quality_speeds"]()
    assert {k[0] for k in _table(text)} == {"Helsinki, trips, road speeds"}


def test_one_missing_cell_leaves_the_others_rows(traffic, monkeypatch):
    _serve(monkeypatch, traffic, _without({("helsinki-osm", "sumo")}))
    text = traffic.SECTIONS["traffic_rho_sumo"]()
    assert list(_table(text)) == [("Helsinki, sumo",)]
    assert text.count("no results yet") == 1 and "--osm <Helsinki.osm.pbf>" in text
    text = traffic.SECTIONS["traffic_quality_sumo"]()
    assert {k[0] for k in _table(text)} == {"Helsinki, sumo"}


def test_no_traffic_json_renders_only_the_commands(traffic, monkeypatch):
    _serve(monkeypatch, traffic, None)
    for name, render in traffic.SECTIONS.items():
        text = render()
        assert "|" not in text and "no results yet" in text, name


def _options(command: str) -> set[str]:
    """A command's options, each flag with its value (their order does not matter)."""
    return set(re.findall(r"--[\w-]+(?: (?!--)\S+)?", command))


def test_each_stored_cell_names_the_command_that_made_it(traffic):
    for world, by in STORED["results"].items():
        for motion, cell in by.items():
            ours, stored = traffic.command(world, motion), cell["run"]["command"]
            assert ours.split(" --")[0] == stored.split(" --")[0], (world, motion)
            assert _options(ours) == _options(stored), (world, motion)


def test_provenance_names_each_run_once(traffic, monkeypatch):
    _serve(monkeypatch, traffic, STORED)
    text = traffic.SECTIONS["traffic_rho"]()
    # four cells of one run: one line, with its load average
    assert text.count("_`python benchmarks/traffic_compare.py`, 20 seeds") == 1
    load = _cell("delaunay", "random-walk")["run"]["load_before"]
    assert f"load average before {load}" in text
    text = traffic.SECTIONS["traffic_rho_speeds"]()
    assert f"{STORED['started']}, load average {STORED['load_before']}" in text  # the last run
    assert text.count("\n_`python benchmarks/traffic_compare.py") == 3
