"""The report: numbers recomputed from the stored rows; Markdown and LaTeX of a fixed result."""

import math

import pandas as pd
import pytest
from scipy import stats

from ctograph.experiments.latex import to_latex
from ctograph.experiments.markdown import to_markdown
from ctograph.experiments.published import read_published
from ctograph.experiments.report import write_report
from ctograph.experiments.results import Results
from ctograph.experiments.runner import run_sweep
from ctograph.experiments.store import load
from ctograph.experiments.summary import paired_rows, table_rows
from ctograph.experiments.sweep import parse_sweep

EXPECTED_MARKDOWN = """\
## Sensor range (SR)

| controller |  | 10 | 20 |
|:--|:--|--:|--:|
| hold | ours | 0.200 ± 0.100 | 0.500 ± 0.100 |
|  | paper | 0.25 ± 0.050 | 0.45 ± 0.040 |
|  | diff | -0.050 | +0.050 |
| rnd | ours | 0.217 ± 0.115 | 0.400 ± 0.100† |
|  | paper | 0.30 ± 0.060 | – |
|  | diff | -0.083 | – |

## Paired differences

rho(upper) − rho(lower) on the same seeds, hence identical worlds: mean over seeds [95 % Student-t interval]. No mark: the ordering hold → rnd holds in ours (the interval is above 0); ✗: it is reversed (the interval is below 0); ~: not resolved (the interval contains 0). paper: the difference of the published means.

### Sensor range (SR)

| pair |  | 10 | 20 |
|:--|:--|--:|--:|
| hold → rnd | ours | +0.017 [-0.127, +0.160] ~ | -0.100 [-0.100, -0.100] ✗ |
|  | paper | +0.05 | – |
"""  # noqa: E501

EXPECTED_LATEX = r"""% ctograph sweep 'fixed': rho, mean (sd, ddof = 1) over 3 seeds (0..2); 12 of 12 runs.
% Needs \usepackage{booktabs}. \dag: not above the previous controller.
\begin{tabular}{llrr}
\toprule
\multicolumn{2}{l}{Sensor range (SR)} & 10 & 20 \\
\midrule
hold & ours & 0.200 (0.100) & 0.500 (0.100) \\
 & paper & 0.25 (0.050) & 0.45 (0.040) \\
 & diff & $-0.050$ & $+0.050$ \\
\addlinespace
rnd & ours & 0.217 (0.115) & 0.400 (0.100)\textsuperscript{\dag} \\
 & paper & 0.30 (0.060) & -- \\
 & diff & $-0.083$ & -- \\
\bottomrule
\end{tabular}

% Paired differences rho(upper) - rho(lower) on the same seeds: mean [95% t interval]; $\times$: interval below 0 (reversed); $\sim$: it contains 0.
\begin{tabular}{llrr}
\toprule
\multicolumn{2}{l}{Sensor range (SR)} & 10 & 20 \\
\midrule
hold $\to$ rnd & ours & $+0.017$ [$-0.127$, $+0.160$]\,$\sim$ & $-0.100$ [$-0.100$, $-0.100$]\,$\times$ \\
 & paper & $+0.05$ & -- \\
\bottomrule
\end{tabular}
"""  # noqa: E501

PUBLISHED = """sweep,value,algorithm,mean,sd
SR,10,hold,0.25,0.05
SR,20,hold,0.45,0.04
sensor_range,10,random,0.30,0.06
"""


@pytest.fixture
def fixed(tmp_path):
    """Hand-made rows: hold and rnd at SR 10 and 20 on seeds 0-2, and published values."""
    (tmp_path / "pub.csv").write_text(PUBLISHED)
    sweep = parse_sweep(
        {
            "name": "fixed",
            "seeds": [0, 1, 2],
            "compare": str(tmp_path / "pub.csv"),
            "base": {"n_steps": 10},
            "vary": {"sr": [10, 20]},
            "controllers": ["hold", {"name": "random", "label": "rnd"}],
            "ranking": ["hold", "rnd"],
        }
    )
    rho = {
        (0, 0): [0.1, 0.2, 0.3],  # hold, SR 10: mean 0.2, sd 0.1
        (1, 0): [0.4, 0.5, 0.6],  # hold, SR 20
        (0, 1): [0.15, 0.15, 0.35],  # rnd, SR 10: paired +0.05, -0.05, +0.05
        (1, 1): [0.3, 0.4, 0.5],  # rnd, SR 20: paired -0.1 each (ordering reversed)
    }
    rows = [
        {"run_key": t.key, "rho": rho[(t.cell, t.controller)][t.seed], "anot": 0.0,
         "wall_seconds": 0.0, "version": "0.0.test"}
        for t in sweep.tasks
    ]  # fmt: skip
    return Results.from_table(sweep, pd.DataFrame(rows))


def test_markdown_of_a_fixed_result(fixed):
    text = to_markdown(fixed)
    assert text.startswith("# Sweep `fixed`")
    assert "12 of 12 runs stored (ctograph 0.0.test)" in text
    assert text[text.index("## Sensor range") :] == EXPECTED_MARKDOWN


def test_latex_of_a_fixed_result(fixed):
    assert to_latex(fixed) == EXPECTED_LATEX


def test_rows_of_a_fixed_result(fixed):
    rows = {(r["value"], r["controller"]): r for r in table_rows(fixed)}
    r = rows[(10.0, "hold")]
    assert (r["n"], r["paper_mean"], r["paper_sd"]) == (3, 0.25, 0.05)
    assert math.isclose(r["mean"], 0.2) and math.isclose(r["sd"], 0.1)
    assert math.isclose(r["diff"], -0.05) and r["above_previous"] is None
    assert rows[(20.0, "rnd")]["above_previous"] is False
    assert math.isnan(rows[(20.0, "rnd")]["paper_mean"])
    p = {r["value"]: r for r in paired_rows(fixed)}
    assert p[10.0]["holds"] is True and p[10.0]["resolved"] is False
    assert p[20.0]["holds"] is False and math.isclose(p[20.0]["mean"], -0.1)
    assert math.isclose(p[10.0]["paper_diff"], 0.05)


def test_published_table1_ships_with_the_package():
    pub = read_published("table1")
    assert len(pub) == 60
    assert pub[("sensor_range", 5.0, "kmeans")] == (0.62, 0.043)
    assert pub[("target_speed", 0.9, "hchp")] == (0.969, 0.029)
    # The paper's one base configuration, three different numbers for HC+h.
    base = [pub[(f, v, "hch")][0] for f, v in
            (("sensor_range", 15.0), ("target_speed", 0.5), ("update_rate", 0.25))]  # fmt: skip
    assert base == [0.88, 0.81, 0.74]


def test_paired_interval_is_the_student_t_one(fixed):
    p = fixed.paired(0, 1)
    d = fixed.rho[0, 1, :] - fixed.rho[0, 0, :]  # SR 10: +0.05, -0.05, +0.05
    half = stats.t.ppf(0.975, 2) * d.std(ddof=1) / math.sqrt(3)
    assert math.isclose(p["ci_high"][0] - p["mean"][0], half, rel_tol=1e-12)
    assert math.isclose(p["mean"][0] - p["ci_low"][0], half, rel_tol=1e-12)
    assert p["n"][0] == 3 and half > 0.1


def test_report_numbers_recomputed_from_the_stored_rows(tmp_path):
    sweep = parse_sweep(
        {
            "name": "rec",
            "seeds": {"count": 6},
            "base": {"n_steps": 80, "n_targets": 10, "n_observers": 4},
            "vary": {"sr": [10, 20], "ur": [0.5, 1.0]},
            "controllers": ["hold", "random"],
            "ranking": ["hold", "random"],
        }
    )
    run_sweep(sweep, tmp_path, jobs=1)
    written = write_report(Results.from_store(tmp_path), tmp_path, figures=True)
    assert {p.name for p in written} >= {
        "report.md",
        "report.tex",
        "report.csv",
        "paired.csv",
        "sensor_range.png",
        "update_rate.png",
        "paired.png",
    }
    for p in written:
        assert p.stat().st_size > 0
    rows = pd.read_parquet(tmp_path / "runs")
    report = pd.read_csv(tmp_path / "report.csv")
    assert len(report) == (2 + 2) * 2
    for _, r in report.iterrows():
        sel = rows[(rows[r.section] == r.value) & (rows.controller == r.controller)]
        other = "update_rate" if r.section == "sensor_range" else "sensor_range"
        sel = sel[sel[other] == getattr(sweep.base, other)]
        assert len(sel) == r.n == 6
        assert math.isclose(sel.rho.mean(), r["mean"], rel_tol=1e-12)
        assert math.isclose(sel.rho.std(ddof=1), r.sd, rel_tol=1e-9)
    paired = pd.read_csv(tmp_path / "paired.csv")
    for _, r in paired.iterrows():
        sel = rows[rows[r.section] == r.value]
        other = "update_rate" if r.section == "sensor_range" else "sensor_range"
        sel = sel[sel[other] == getattr(sweep.base, other)]
        a = sel[sel.controller == r.lower].set_index("seed").rho
        b = sel[sel.controller == r.upper].set_index("seed").rho
        d = (b - a).to_numpy()
        assert math.isclose(d.mean(), r["mean"], rel_tol=1e-9, abs_tol=1e-15)
        half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d))
        assert math.isclose(r.ci_low, d.mean() - half, abs_tol=1e-12)
        assert math.isclose(r.ci_high, d.mean() + half, abs_tol=1e-12)
        assert r.holds == bool(d.mean() > 0)
    # The store's table and the report agree with `ctograph results`.
    assert len(load(tmp_path)) == sweep.n_runs


def test_results_command(tmp_path, capsys):
    sweep = parse_sweep(
        {
            "name": "cmd",
            "seeds": [0, 1],
            "base": {"n_steps": 20},
            "vary": {"rv": [0.5, 0.9]},
            "controllers": ["hold", "random"],
        }
    )
    run_sweep(sweep, tmp_path, jobs=1)
    from ctograph.cli import main

    for fmt, needle in (
        ("text", "Relative velocity"),
        ("markdown", "## Paired differences"),
        ("latex", "\\toprule"),
        ("csv", "section,value,controller"),
    ):
        assert main(["results", str(tmp_path), "--format", fmt]) == 0
        assert needle in capsys.readouterr().out, fmt
    assert main(["results", str(tmp_path / "nope")]) == 2
    assert "not a sweep store" in capsys.readouterr().err
    assert main(["results", str(tmp_path), "--format", "xml"]) == 2
