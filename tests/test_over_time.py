"""A sweep's per-step counts (keep_counts = true) and ``ctograph results DIR --over-time``."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

import ctograph
from ctograph.cli import main
from ctograph.constraints import ConfigError
from ctograph.experiments.counts import over_time, pack_counts, unpack_counts
from ctograph.experiments.runner import run_sweep
from ctograph.experiments.sweep import parse_sweep

SWEEP = {
    "name": "over-time",
    "seeds": {"start": 0, "count": 3},
    "base": {"n_steps": 60, "n_observers": 3, "n_targets": 7},
    "vary": {"sensor_range": [8.0, 16.0]},
    "controllers": [{"name": "kmeans"}, {"name": "hold"}],
}


@given(st.lists(st.integers(0, 2**32 - 1), max_size=50))
def test_packed_counts_read_back(values):
    counts = np.array(values, dtype=np.int64)
    data = pack_counts(counts)
    assert len(data) == counts.size * (2 if counts.size == 0 or counts.max() <= 0xFFFF else 4)
    assert np.array_equal(unpack_counts(data, counts.size), counts)


def test_keep_counts_is_a_boolean_and_survives_the_round_trips():
    sweep = parse_sweep({**SWEEP, "keep_counts": True})
    assert sweep.keep_counts and all(t.keep_counts for t in sweep.tasks)
    assert parse_sweep(sweep.to_dict()).keep_counts
    import tomllib

    assert parse_sweep(tomllib.loads(sweep.to_toml())).keep_counts
    assert "keep_counts" not in parse_sweep(SWEEP).to_dict()  # unchanged for other sweeps
    with pytest.raises(ConfigError, match="keep_counts='yes': must be true or false"):
        parse_sweep({**SWEEP, "keep_counts": "yes"})


def test_a_sweep_keeps_the_counts_of_its_runs(tmp_path):
    sweep = parse_sweep({**SWEEP, "keep_counts": True})
    run_sweep(sweep, tmp_path / "store", jobs=1)
    rows = pd.read_parquet(tmp_path / "store" / "runs")
    assert len(rows) == sweep.n_runs
    for task in sweep.tasks:
        row = rows[rows.run_key == task.key].iloc[0]
        expected = ctograph.simulate(task.scenario, task.spec, task.seed).counts
        assert np.array_equal(unpack_counts(row["counts"], 60), expected)
        assert len(row["counts"]) == 2 * 60
    curves, without = over_time(tmp_path / "store")
    assert without == 0 and list(curves) == ["sensor_range=8", "sensor_range=16"]
    assert list(curves["sensor_range=8"]) == ["kmeans", "hold"]
    assert curves["sensor_range=8"]["kmeans"].shape == (3, 60)
    task = sweep.tasks[0]
    first = ctograph.simulate(task.scenario, task.spec, task.seed).counts / 7
    assert np.array_equal(curves["sensor_range=8"]["kmeans"][0], first)


def test_over_time_without_counts_is_one_clear_error(tmp_path, capsys):
    run_sweep(parse_sweep(SWEEP), tmp_path / "store", jobs=1)
    assert pd.read_parquet(tmp_path / "store" / "runs")["counts"].isna().all()
    code = main(["results", str(tmp_path / "store"), "--over-time"])
    err = capsys.readouterr().err
    assert code == 2 and "no stored run kept its per-step counts" in err
    assert not (tmp_path / "store" / "figures" / "over-time").exists()


def test_results_over_time_draws_one_figure_per_cell(tmp_path, capsys):
    store = tmp_path / "store"
    # half the seeds first without counts, then the rest with them
    run_sweep(parse_sweep({**SWEEP, "seeds": [0]}), store, jobs=1)
    run_sweep(parse_sweep({**SWEEP, "keep_counts": True}), store, jobs=1)
    code = main(["results", str(store), "--over-time"])
    err = capsys.readouterr().err
    assert code == 0 and "2 figures" in err and "4 stored runs without counts left out" in err
    figures = sorted((store / "figures" / "over-time").iterdir())
    assert [p.name for p in figures] == ["00-sensor_range=8.png", "01-sensor_range=16.png"]
    assert all(p.read_bytes()[:4] == b"\x89PNG" for p in figures)


@given(st.lists(st.one_of(st.none(), st.binary(max_size=20)), max_size=30))
def test_the_counts_column_is_built_as_pyarrow_builds_it(values):
    import pyarrow as pa

    from ctograph.experiments.parts import arrow_array

    built = arrow_array(values, pa.binary())
    assert built.equals(pa.array(values, type=pa.binary()))
    assert built.null_count == sum(v is None for v in values)


def test_the_sweep_file_of_docs_viewing_keeps_its_counts():
    from pathlib import Path

    from ctograph.config import read_toml

    path = Path(__file__).resolve().parents[1] / "docs" / "viewing-over-time.toml"
    sweep = parse_sweep(read_toml(path, "sweep"))
    assert sweep.keep_counts and sweep.n_runs == 4 * 10
    assert [c.label for c in sweep.cells] == ["base"]
