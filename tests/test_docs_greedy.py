"""The renderers of `greedy-predictive`'s tables in docs/performance.md (docs_greedy.py).

Each renderer turns one result file into a table: with the file missing it
gives one line naming the command that writes it; with a result whose figure
was set to a known value, the cell that shows that figure shows that value.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"

#: marker name -> (result files it reads, the script its missing line names)
RESULTS = {
    "greedy_pair": (["greedy_pair"], "bench_greedy_pair.py"),
    "greedy_profile": (["greedy_profile"], "profile_greedy.py"),
    "greedy_profile_large": (["greedy_profile_large"], "profile_greedy.py"),
    "plan_latency_greedy": (["plan_latency_greedy"], "bench_plan.py"),
    "greedy_fast_settings": (["greedy_fast_settings"], "greedy_fast_settings.py"),
    "greedy_budget": (["greedy_budget"], "greedy_budget.py"),
    "prediction_pair": (["prediction_pair", "prediction_pair_large"], "bench_prediction_pair.py"),
    "refcounts": (["refcounts"], "count_refs.py"),
}


@pytest.fixture
def mods(monkeypatch):
    """``(docs_greedy, _common)`` imported from benchmarks/, the stored results' folder."""
    monkeypatch.delenv("CTOGRAPH_BENCH_RESULTS", raising=False)
    monkeypatch.syspath_prepend(str(BENCH))
    for name in ("_common", "_docs_format", "docs_greedy"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    import _common
    import docs_greedy

    yield docs_greedy, _common
    for name in ("_common", "_docs_format", "docs_greedy"):
        sys.modules.pop(name, None)


def _cells(text: str) -> list[list[str]]:
    """The rows of the Markdown table(s) in ``text``, each as its stripped cells."""
    return [
        [c.strip() for c in line.strip().strip("|").split("|")]
        for line in text.splitlines()
        if line.startswith("|") and not line.startswith("|---")
    ]


def _row(text: str, first: str) -> list[str]:
    rows = [r for r in _cells(text) if r[0].startswith(first)]
    assert len(rows) == 1, (first, text)
    return rows[0]


def _serve(monkeypatch, common, name: str, data: dict) -> list[str]:
    """Make ``_common.read(name)`` give ``data`` (any other name: nothing); the names asked."""
    asked = []

    def read(wanted):
        asked.append(wanted)
        return data if wanted == name else None

    monkeypatch.setattr(common, "read", read)
    return asked


def test_the_sections_are_the_markers_listed(mods):
    docs_greedy, _ = mods
    assert set(docs_greedy.SECTIONS) == set(RESULTS)


@pytest.mark.parametrize("marker", sorted(RESULTS))
def test_a_missing_result_gives_one_line_naming_its_command(mods, monkeypatch, marker):
    docs_greedy, common = mods
    asked = _serve(monkeypatch, common, "nothing", {})
    text = docs_greedy.SECTIONS[marker]()
    assert asked == RESULTS[marker][0]
    assert len(text.strip().splitlines()) == 1, text
    assert "no results yet" in text
    assert f"python benchmarks/{RESULTS[marker][1]}" in text
    if marker == "plan_latency_greedy":
        assert "--controllers greedy-predictive" in text


def _stored(common, name: str) -> dict:
    data = common.read(name)
    assert data is not None, f"benchmarks/results/{name}.json is missing"
    return copy.deepcopy(data)


def test_refcounts_sums_both_calls_by_kernel_and_in_all(mods, monkeypatch):
    docs_greedy, common = mods
    data = _stored(common, "refcounts")
    data["incref"] = {"per_run": 700.0, "by_kernel": {"ctograph._kernels.greedy.covers_nb": 30.0}}
    data["decref"] = {"per_run": 1234.0, "by_kernel": {"ctograph._kernels.greedy.covers_nb": 12.0}}
    _serve(monkeypatch, common, "refcounts", data)
    text = docs_greedy.refcounts()
    assert _row(text, "`greedy.covers_nb`")[1:] == ["42"]
    assert _row(text, "**every kernel**")[1:] == ["**1,934**"]


def test_greedy_pair_shows_the_paired_ratio_and_the_identity(mods, monkeypatch):
    docs_greedy, common = mods
    d = _stored(common, "greedy_pair")
    d["speedup_cpu"].update(median=3.21, rounds=[2.5, 3.21, 4.75])
    d["per_run_ms"]["base"]["cpu"]["median"] = 123.45
    _serve(monkeypatch, common, "greedy_pair", d)
    text = docs_greedy.SECTIONS["greedy_pair"]()
    assert _row(text, "speed-up per run, CPU")[2] == "x3.21 (rounds 2.50-4.75)"
    assert _row(text, "per run, CPU")[1].startswith("123.5 ms (")
    runs = d["rounds"] * d["seeds_per_round"]
    assert _row(text, "runs compared")[1:] == [str(runs), f"all {runs} bit-identical"]
    d["bit_identical_runs"] = runs - 1
    assert "bit-identical**" in _row(docs_greedy.SECTIONS["greedy_pair"](), "runs compared")[2]


@pytest.mark.parametrize("marker", ["greedy_profile", "greedy_profile_large"])
def test_greedy_profile_shows_each_stage_of_the_fastest_repeat(mods, monkeypatch, marker):
    docs_greedy, common = mods
    d = _stored(common, marker)
    d["fastest_repeat_us"]["covers"] = 1234.0
    d["fastest_repeat_share"]["covers"] = 0.4
    d["fastest_repeat_total_us"] = 2_500_000.0
    _serve(monkeypatch, common, marker, d)
    text = docs_greedy.SECTIONS[marker]()
    assert _row(text, "cover lists")[1:3] == ["1.2 ms", "40 %"]
    assert _row(text, "**total per plan**")[1] == "**2.50 s**"
    assert len(_cells(text)) == 1 + len(d["stages"]) + 1  # head, stages, total


def test_plan_latency_greedy_shows_the_best_of_repeats(mods, monkeypatch):
    docs_greedy, common = mods
    d = _stored(common, "plan_latency_greedy")
    c = d["controllers"][0]
    c["compiled_best_of_repeats_us"].update(median=250.6, p99=1234.4, max=5000.0)
    _serve(monkeypatch, common, "plan_latency_greedy", d)
    text = docs_greedy.SECTIONS["plan_latency_greedy"]()
    row = _row(text, f"`{c['controller']}`")
    assert row[3] == "251 / 1,234 / 5,000"
    assert row[-1] == f"x{2e6 / 250.6:,.0f}"


def test_greedy_fast_settings_shows_speed_up_and_the_bar(mods, monkeypatch):
    docs_greedy, common = mods
    d = _stored(common, "greedy_fast_settings")
    v = d["variants"]["n_samples=3"]
    v["speedup"] = 4.567
    for col in v["columns"].values():
        col.update(diff=0.0, half=0.001)
    v["columns"]["sensor_range=5"].update(diff=-0.01, half=0.002)
    v["worst_interval_end"], v["inside_bar"] = 0.012, False
    _serve(monkeypatch, common, "greedy_fast_settings", d)
    text = docs_greedy.SECTIONS["greedy_fast_settings"]()
    (row,) = [r for r in _cells(text) if r[0] == "`n_samples=3`"]
    assert row[1] == "x4.57"
    assert row[3] == "0.0120 (`sensor_range=5`)"
    assert row[4] == f"1 of {len(v['columns'])}"
    assert row[5] == "**no**"
    assert _row(text, "the defaults")[5] == "yes"


def test_greedy_budget_shows_time_speed_up_and_paired_difference_per_world(mods, monkeypatch):
    docs_greedy, common = mods
    d = _stored(common, "greedy_budget")
    worlds = list(d["worlds"])
    v = d["worlds"][worlds[-1]]["variants"]["max_expansions=16"]
    v.update(cpu_per_plan_ms=1234.5, speedup=7.891, mean_rho=0.55555, diff=-0.01234, half=0.0042)
    _serve(monkeypatch, common, "greedy_budget", d)
    text = docs_greedy.SECTIONS["greedy_budget"]()
    (row,) = [r for r in _cells(text) if r[0] == "`max_expansions=16`"]
    assert row[-4:] == ["1.23 s", "x7.89", "0.5555", "-0.0123 ± 0.0042"]
    assert _row(text, "the defaults")[4] == "(the reference)"
    assert len(row) == 1 + 4 * len(worlds)


def test_prediction_pair_shows_both_worlds_and_the_identity(mods, monkeypatch):
    docs_greedy, common = mods
    base, large = _stored(common, "prediction_pair"), _stored(common, "prediction_pair_large")
    base.update(speedup_fastest=1.234, speedup_per_repeat=[1.1, 1.234, 1.5])
    base["fastest_us_per_plan"].update(base=28.84, ours=20.61)
    large["fastest_us_per_plan"].update(base=298_501.5, ours=73_205.9)
    large["bit_identical"] = False

    def read(wanted):
        return {"prediction_pair": base, "prediction_pair_large": large}.get(wanted)

    monkeypatch.setattr(common, "read", read)
    rows = _cells(docs_greedy.SECTIONS["prediction_pair"]())[1:]
    assert len(rows) == 2
    assert rows[0][2].startswith("28.8 us (") and rows[0][3].startswith("20.6 us (")
    assert rows[0][4] == "x1.23 (1.10-1.50)" and rows[0][5] == "bit-identical"
    assert rows[1][2].startswith("299 ms (") and rows[1][3].startswith("73 ms (")
    assert rows[1][5] == "**differs**"


def test_us_formats_microseconds(mods):
    from _docs_format import _us

    assert [_us(x) for x in (2.95, 73.4, 1252.0, 94071.9, 1224043.0)] == [
        "3.0 us", "73 us", "1.3 ms", "94 ms", "1.22 s",
    ]  # fmt: skip
