"""rho* of a sweep's worlds: never below any controller; its store, command and report."""

from __future__ import annotations

import fcntl
import json
import math
import os

import numpy as np
import pandas as pd
import pytest

import ctograph
from ctograph.bound import coverage_bound
from ctograph.cli import main
from ctograph.config import Scenario
from ctograph.constraints import ConfigError
from ctograph.controllers import available
from ctograph.experiments.bound_store import BOUNDS, read_bounds
from ctograph.experiments.bounds import compute_bounds, scenario_bounds, world_bound
from ctograph.experiments.latex import to_latex
from ctograph.experiments.lock import LOCK
from ctograph.experiments.markdown import to_markdown
from ctograph.experiments.parts import SET_ASIDE, StoreWarning
from ctograph.experiments.results import Results
from ctograph.experiments.runner import run_sweep
from ctograph.experiments.summary import table_rows
from ctograph.experiments.sweep import parse_sweep

CONTROLLERS = [
    c for c in ("hold", "random", "kmeans", "hc", "hch", "hchp", "greedy-predictive")
    if c in available()
]  # fmt: skip

SCENARIOS = [
    Scenario(sensor_range=5.0, n_steps=120),
    Scenario(sensor_range=15.0, n_steps=120, update_rate=1.0),
    Scenario(sensor_range=25.0, n_observers=4, n_targets=12, n_vertices=12, n_steps=120),
]


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda s: f"SR{s.sensor_range:g}")
@pytest.mark.parametrize("seed", [0, 3])
def test_bound_is_never_below_any_controller(scenario, seed):
    b = world_bound(scenario, seed)
    assert 0.0 <= b["rho_star_start"] <= b["rho_star"] <= 1.0
    rec = ctograph.simulate(scenario, "hold", seed, record=True)
    per_step = coverage_bound(
        rec.targets[1:], scenario.n_observers, scenario.sensor_range,
        observer_start=rec.observers[0], observer_speed=scenario.observer_speed,
    )  # fmt: skip
    assert math.isclose(per_step.mean() / scenario.n_targets, b["rho_star_start"], rel_tol=1e-12)
    for name in CONTROLLERS:
        r = ctograph.simulate(scenario, name, seed)
        assert r.rho <= b["rho_star_start"] + 1e-12, name
        assert np.all(r.counts <= per_step), name  # step by step, not only on average


def test_the_bounded_positions_are_the_counted_ones():
    """count_t is taken on targets[t + 1] (model §5), the same for every controller."""
    scenario = SCENARIOS[1]
    hold = ctograph.simulate(scenario, "hold", 1, record=True)
    r = ctograph.simulate(scenario, CONTROLLERS[-1], 1, record=True)
    assert np.array_equal(r.targets, hold.targets)
    assert np.array_equal(r.observers[0], hold.observers[0])
    d2 = ((r.targets[1:, :, None, :] - r.observers[1:, None, :, :]) ** 2).sum(axis=-1)
    seen = (d2 <= scenario.sensor_range**2).any(axis=2).sum(axis=1)
    assert np.array_equal(seen, r.counts)


def _sweep(steps=40, seeds=3, **extra):
    data = {
        "name": "bnd",
        "seeds": {"count": seeds},
        "base": {"n_steps": steps, "n_targets": 10, "n_observers": 4},
        "vary": {"sr": [5, 15], "ur": [0.5, 1.0]},
        "controllers": ["hold", "random"],
    }
    data.update(extra)
    return parse_sweep(data)


class _Stop(Exception):
    pass


def test_store_resumes_one_row_per_world(tmp_path):
    sweep = _sweep()
    run_sweep(sweep, tmp_path, jobs=1)
    n_worlds = len(sweep.cells) * len(sweep.seeds)  # 4 cells x 3 seeds

    def stop(n):
        raise _Stop

    with pytest.raises(_Stop):  # interrupted after its first part
        compute_bounds(tmp_path, jobs=1, chunk_size=2, on_part=stop)
    assert len(read_bounds(tmp_path, sweep)) == 2
    folder = tmp_path / BOUNDS
    torn = folder / f"part-{'a' * 32}.parquet"
    torn.write_bytes(b"PAR1 not really")
    (folder / f".part-{'b' * 32}.parquet.tmp").write_bytes(b"")
    with pytest.warns(StoreWarning, match="set aside"):
        again = compute_bounds(tmp_path, jobs=1, chunk_size=2)
    assert (again.n_worlds, again.n_skipped, again.n_done) == (n_worlds, 2, n_worlds - 2)
    assert not torn.exists() and (folder / SET_ASIDE / torn.name).exists()
    assert not list(folder.glob(".*.tmp"))
    rows = pd.read_parquet(folder)
    assert len(rows) == n_worlds
    assert not rows.duplicated(["cell_key", "seed"]).any()
    for cell in sweep.cells:
        for seed in sweep.seeds:
            row = rows[(rows.cell_key == cell.key) & (rows.seed == seed)].iloc[0]
            want = world_bound(cell.scenario, seed)
            assert row.rho_star == want["rho_star"]
            assert row.rho_star_start == want["rho_star_start"]
            assert row.sensor_range == cell.scenario.sensor_range
            assert row.version == ctograph.__version__
    # Nothing left to do; the update rate does not move the targets, so it does not move rho*.
    assert compute_bounds(tmp_path, jobs=1).n_done == 0
    by_ur = {ur: g.sort_values("seed").rho_star.to_numpy() for ur, g in
             rows[rows.sensor_range == 15.0].groupby("update_rate")}  # fmt: skip
    assert len(by_ur) == 3 and all(np.array_equal(v, by_ur[0.25]) for v in by_ur.values())


def test_store_refuses_a_locked_directory_and_a_non_store(tmp_path):
    sweep = _sweep(steps=5, seeds=1)
    run_sweep(sweep, tmp_path, jobs=1)
    fd = os.open(tmp_path / LOCK, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ConfigError, match="in use"):
            compute_bounds(tmp_path, jobs=1)
    finally:
        os.close(fd)
    assert not (tmp_path / BOUNDS).exists()
    with pytest.raises(ConfigError, match="not a sweep store"):
        compute_bounds(tmp_path / "nope", jobs=1)
    with pytest.raises(ConfigError, match="jobs"):
        compute_bounds(tmp_path, jobs=0)
    assert not (tmp_path / BOUNDS).exists() and not (tmp_path / "nope").exists()


def test_bound_command_one_configuration(capsys):
    args = ["bound", "--sr", "5", "--steps", "60", "--targets", "10", "--observers", "4"]
    assert main([*args, "--seeds", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    scenario = Scenario(sensor_range=5.0, n_steps=60, n_targets=10, n_observers=4)
    want = scenario_bounds(scenario, [0, 1, 2])
    assert out["seeds"] == [0, 1, 2]
    assert out["rho_star"] == [w["rho_star"] for w in want]
    assert out["rho_star_start"] == [w["rho_star_start"] for w in want]
    assert math.isclose(out["mean"]["rho_star"], np.mean(out["rho_star"]))
    assert math.isclose(out["sd"]["rho_star_start"], np.std(out["rho_star_start"], ddof=1))
    assert out["scenario"]["sensor_range"] == 5.0
    assert main([*args, "--seed", "2"]) == 0
    text = capsys.readouterr().out
    assert f"{want[2]['rho_star']:.4f}" in text and "rho*-start" in text
    assert main([*args, "--seeds", "2"]) == 0
    assert "mean" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, word",
    [
        (["--sr", "-1"], "sensor_range"),
        (["--seeds", "0"], "seeds"),
        (["--seed", "-1"], "seed"),
        (["--seed", "1", "--seeds", "2"], "--seed"),
        (["--jobs", "0"], "jobs"),
        (["--fresh"], "--fresh"),
        (["DIR"], "not a sweep store"),
        (["STORE", "--sr", "5"], "not with DIR"),
        (["STORE", "--seeds", "2"], "not with DIR"),
        (["--config", "missing.toml"], "missing.toml"),
    ],
)
def test_bound_command_bad_input(tmp_path, monkeypatch, capsys, args, word):
    store = tmp_path / "store"
    run_sweep(_sweep(steps=5, seeds=1), store, jobs=1)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    args = [str(tmp_path / "nope") if a == "DIR" else str(store) if a == "STORE" else a
            for a in args]  # fmt: skip
    assert main(["bound", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ctograph: error:") and err.count("\n") == 1 and word in err
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before


def test_report_gains_the_bound_rows(tmp_path, capsys):
    sweep = _sweep(seeds=3)
    run_sweep(sweep, tmp_path, jobs=1)
    plain = Results.from_store(tmp_path)
    assert not plain.has_bounds and "rho*" not in to_markdown(plain)
    assert main(["bound", str(tmp_path), "-q", "-j", "1", "--no-figures"]) == 0
    md = (tmp_path / "report.md").read_text()
    assert "| rho* | bound |" in md and "|  | start-aware |" in md and "|  | share |" in md
    assert "bounds of 12 of 12 worlds stored" in md
    assert r"$\rho^*$ & bound" in (tmp_path / "report.tex").read_text()
    res = Results.from_store(tmp_path)
    assert res.has_bounds and res.n_bounds == 12
    assert "share" in to_latex(res)
    report = pd.read_csv(tmp_path / "report.csv")
    bound_rows = report[report.controller == "rho*"]
    assert len(bound_rows) == 4 and (bound_rows.n == 3).all()  # every column of both sections
    runs = pd.read_parquet(tmp_path / "runs")
    bounds = read_bounds(tmp_path, sweep).to_pandas()
    for r in report[report.controller.isin(["hold", "random"])].itertuples():
        other = "update_rate" if r.section == "sensor_range" else "sensor_range"
        sel = runs[(runs[r.section] == r.value) & (runs[other] == getattr(sweep.base, other))]
        sel = sel[sel.controller == r.controller].merge(bounds[["cell_key", "seed",
                                                               "rho_star_start"]])  # fmt: skip
        ratio = sel.rho / sel.rho_star_start
        assert len(sel) == 3 and math.isclose(r.share_mean, ratio.mean(), rel_tol=1e-12)
        assert r.share_mean <= 1.0
    for r in bound_rows.itertuples():
        sel = bounds[(bounds[r.section] == r.value)]
        other = "update_rate" if r.section == "sensor_range" else "sensor_range"
        sel = sel[sel[other] == getattr(sweep.base, other)]
        assert math.isclose(r.mean, sel.rho_star.mean(), rel_tol=1e-12)
        assert math.isclose(r.sd, sel.rho_star.std(ddof=1), rel_tol=1e-9)
    cells = pd.read_csv(tmp_path / "cells.csv")
    assert {"rho_star_mean", "rho_star_start_mean", "share_mean"} <= set(cells.columns)
    assert main(["results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "rho*" in out and "share" in out and "start-aware" in out
    rows = table_rows(res)
    assert {r["controller"] for r in rows} == {"hold", "random", "rho*", "rho*-start"}


def test_sweep_bound_flag_and_figures(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(
        'name = "flag"\nseeds = [0, 1]\n[base]\nn_steps = 30\nn_targets = 8\nn_observers = 3\n'
        '[vary]\nsr = [5, 20]\n[[controllers]]\nname = "hold"\n'
    )
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--bound", "-j", "1", "-q"]) == 0
    assert len(read_bounds(out)) == 2 * 2
    assert "| rho* | bound |" in (out / "report.md").read_text()
    assert (out / "figures" / "sensor_range.png").stat().st_size > 0
    # --fresh starts over, the bounds too; without --bound none are stored then.
    assert main(["sweep", str(spec), "--out", str(out), "--fresh", "-j", "1", "-q",
                 "--no-figures"]) == 0  # fmt: skip
    assert not (out / BOUNDS).exists()
    assert "rho*" not in (out / "report.md").read_text()
