"""The pandas and DuckDB examples of docs/results.md give the report's numbers.

They run, as written, on a small store of Table 1's layout (three one-at-a-time
sections around one base cell), and their means and standard deviations are
compared with report.csv's for the same section, value and controller.
"""

import re
from pathlib import Path

import pandas as pd
import pytest

from ctograph.experiments.report import write_report
from ctograph.experiments.results import Results
from ctograph.experiments.runner import run_sweep
from ctograph.experiments.sweep import parse_sweep

DOC = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
STORE = "results/table1"


def _block(language: str) -> str:
    (block,) = [b for b in re.findall(rf"```{language}\n(.*?)```", DOC, flags=re.S)
                if "results/table1/runs" in b]  # fmt: skip
    return "\n".join(line.strip() for line in block.splitlines())


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    root = tmp_path_factory.mktemp("docs") / "results" / "table1"
    sweep = parse_sweep(
        {
            "name": "table1",
            "seeds": {"count": 4},
            "base": {"n_steps": 60, "n_targets": 10, "n_observers": 4},
            "vary": {"sr": [10, 15, 20], "rv": [0.9, 0.5], "ur": [1.0, 0.25]},
            "controllers": ["hold", "random"],
        }
    )
    run_sweep(sweep, root, jobs=1)
    write_report(Results.from_store(root), root, figures=False)
    return root


def _report(root: Path) -> pd.DataFrame:
    report = pd.read_csv(root / "report.csv")
    return report[report.section == "update_rate"].set_index(["value", "controller"])


def test_the_pandas_example_gives_the_reports_numbers(store):
    code = _block("python").replace(STORE, str(store))
    lines = code.splitlines()
    namespace = {}
    exec("\n".join(lines[:-2]), namespace)  # noqa: S102 - the imports and the frame
    section = eval(lines[-2], namespace)  # noqa: S307 - the section's groupby
    cells = eval(lines[-1].split("#")[0], namespace)  # noqa: S307 - every cell once
    want = _report(store)
    assert len(section) == len(want) == 4  # 2 values x 2 controllers, not pooled
    for (value, controller), row in want.iterrows():
        got = section.loc[(value, controller)]
        assert got["mean"] == pytest.approx(row["mean"], rel=1e-12)
        assert got["std"] == pytest.approx(row["sd"], rel=1e-9)
    assert len(cells) == 5 * 2  # 5 cells (the base once) x 2 controllers


def test_the_duckdb_example_gives_the_reports_numbers(store):
    duckdb = pytest.importorskip("duckdb", reason="the DuckDB example needs duckdb (test extra)")
    sql = _block("sql").replace(STORE, str(store)).replace("-- DuckDB", "")
    got = duckdb.sql(sql).df()
    want = _report(store)
    assert len(got) == len(want)
    for _, r in got.iterrows():
        row = want.loc[(r.update_rate, r.controller)]
        assert r["avg(rho)"] == pytest.approx(row["mean"], rel=1e-12)
        assert r["stddev_samp(rho)"] == pytest.approx(row["sd"], rel=1e-9)
