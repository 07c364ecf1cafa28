"""The format-neutral tables, and the writers that show them (terminal, CSV)."""

import io
import math

import pandas as pd
import pytest
from rich.console import Console

from ctograph.experiments.csvtext import csv_text
from ctograph.experiments.markdown import cell_text
from ctograph.experiments.results import Results
from ctograph.experiments.sweep import parse_sweep
from ctograph.experiments.tables import MeanSd, Paired, Signed, build_tables
from ctograph.experiments.terminal import print_report

PUBLISHED = "sweep,value,algorithm,mean,sd\nSR,10,hold,0.25,0.05\n"


@pytest.fixture
def results(tmp_path):
    """hold and rnd at SR 10 and 20 on seeds 0-2 (rnd above hold at 10, below at 20)."""
    (tmp_path / "pub.csv").write_text(PUBLISHED)
    sweep = parse_sweep(
        {
            "name": "tab",
            "seeds": [0, 1, 2],
            "compare": str(tmp_path / "pub.csv"),
            "base": {"n_steps": 10},
            "vary": {"sr": [10, 20]},
            "controllers": ["hold", {"name": "random", "label": "rnd"}],
            "ranking": ["hold", "rnd"],
        }
    )
    rho = {(0, 0): [0.1, 0.2, 0.3], (1, 0): [0.4, 0.5, 0.6], (0, 1): [0.3, 0.4, 0.5],
           (1, 1): [0.3, 0.4, 0.5]}  # fmt: skip
    rows = [
        {"run_key": t.key, "rho": rho[(t.cell, t.controller)][t.seed], "anot": 1.0,
         "wall_seconds": 0.5, "version": "0.0.test"}
        for t in sweep.tasks
    ]  # fmt: skip
    bounds = [
        {"cell_key": c.key, "seed": s, "rho_star": 0.9, "rho_star_start": 0.8, "version": "b"}
        for c in sweep.cells
        for s in sweep.seeds
    ]
    return Results.from_table(sweep, pd.DataFrame(rows), bounds=pd.DataFrame(bounds))


def test_section_tables_hold_every_row_kind_in_order(results):
    tables = build_tables(results)
    assert tables.paper and len(tables.sections) == 1 and tables.grid is None
    (table,) = tables.sections
    assert table.title == "Sensor range (SR)" and table.columns == ("10", "20")
    kinds = [(r.series, r.what) for r in table.rows]
    assert kinds == [
        ("hold", "ours"), ("hold", "paper"), ("hold", "diff"), ("hold", "share"),
        ("rnd", "ours"), ("rnd", "paper"), ("rnd", "diff"), ("rnd", "share"),
        ("rho*", "bound"), ("rho*-start", "start-aware"),
    ]  # fmt: skip
    assert [r.label for r in table.rows if r.label] == ["hold", "rnd", "rho*"]
    hold, paper = table.rows[0].cells, table.rows[1].cells
    assert isinstance(hold[0], MeanSd) and math.isclose(hold[0].mean, 0.2)
    assert paper[0] == MeanSd(0.25, 0.05, 2) and math.isnan(paper[1].mean)
    diff = table.rows[2].cells[0]
    assert isinstance(diff, Signed) and math.isclose(diff.value, -0.05)
    rnd = table.rows[4].cells
    assert not rnd[0].flagged and rnd[1].flagged  # below hold at SR 20
    assert math.isclose(table.rows[3].cells[0].mean, 0.25)  # share: 0.2 / 0.8
    # without the published values
    (brief,) = build_tables(results, paper=False).sections
    assert {r.what for r in brief.rows} == {"ours", "share", "bound", "start-aware"}


def test_paired_tables_and_their_verdicts(results):
    (table,) = build_tables(results).paired
    assert [(r.series, r.what) for r in table.rows] == [("hold → rnd", "ours"),
                                                         ("hold → rnd", "paper")]  # fmt: skip
    at10, at20 = table.rows[0].cells
    assert isinstance(at10, Paired) and at10.n == 3 and at10.verdict is None
    assert math.isclose(at10.mean, 0.2) and math.isclose(at10.low, at10.high)  # +0.2 each seed
    assert at20.verdict == "reversed"
    assert cell_text(at20) == "-0.100 [-0.100, -0.100] ✗"
    assert cell_text(Paired(3, 0.01, -0.1, 0.12, "unresolved")) == "+0.010 [-0.100, +0.120] ~"
    assert cell_text(Paired(0, math.nan, math.nan, math.nan, None)) == "–"
    assert table.rows[1].cells[0] == Signed(math.nan, 2)  # rnd has no published value


def test_a_grid_sweep_has_a_table_of_every_cell(tmp_path):
    sweep = parse_sweep({"name": "g", "mode": "grid", "seeds": [0, 1], "base": {"n_steps": 5},
                         "vary": {"sr": [10, 15], "rv": [0.5, 0.9]},
                         "controllers": ["hold"]})  # fmt: skip
    rows = [{"run_key": t.key, "rho": 0.5, "anot": 0.0, "wall_seconds": 0.0, "version": "v"}
            for t in sweep.tasks]  # fmt: skip
    grid = build_tables(Results.from_table(sweep, pd.DataFrame(rows))).grid
    assert grid.head == ("sensor_range", "target_speed", "hold") and len(grid.rows) == 4
    assert grid.rows[0][:2] == ("10", "0.5") and cell_text(grid.rows[0][2]) == "0.500 ± 0.000"


def terminal(results, brief):
    out = io.StringIO()
    print_report(results, brief=brief, console=Console(file=out, width=120))
    return out.getvalue()


def test_terminal_report(results):
    full = terminal(results, brief=False)
    assert "tab: rho mean ± sd over 3 seeds (0..2); 12 of 12 runs stored" in full
    assert "paper" in full and "0.25 ± 0.050" in full and "diff" in full
    assert "Paired differences, Sensor range (SR)" in full and "-0.100 [-0.100, -0.100] ✗" in full
    assert "start-aware" in full and "0.400 ± 0.100†" in full
    brief = terminal(results, brief=True)
    assert "paper" not in brief and "Paired differences" not in brief
    assert "  share" in brief and "rho*-start" in brief and "0.800 ± 0.000" in brief


def test_csv_text():
    rows = [{"a": 1.5, "b": math.nan, "c": None, "d": True, "e": "x,y"}, {"a": 0.1, "b": 2.0,
            "c": 3, "d": False, "e": ""}]  # fmt: skip
    assert csv_text(rows) == 'a,b,c,d,e\n1.5,,,true,"x,y"\n0.1,2.0,3,false,\n'
    assert csv_text([]) == ""
