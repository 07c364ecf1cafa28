"""The results store: one row per run, atomic parts, resume, --fresh, foreign stores."""

import json

import numpy as np
import pandas as pd
import pytest

import ctograph
from ctograph.constraints import ConfigError
from ctograph.experiments.parts import StoreWarning
from ctograph.experiments.runner import run_sweep
from ctograph.experiments.schema import run_columns
from ctograph.experiments.store import Store, load, read_sweep
from ctograph.experiments.sweep import parse_sweep


def small(seeds=4, n_steps=40, **extra):
    return parse_sweep(
        {
            "name": "small",
            "seeds": {"start": 0, "count": seeds},
            "base": {"n_steps": n_steps, "n_targets": 10, "n_observers": 4},
            "vary": {"sensor_range": [10, 20]},
            "controllers": ["hold", {"name": "random", "label": "rnd"}],
            **extra,
        }
    )


def parts(root):
    return sorted((root / "runs").glob("part-*.parquet"))


def test_one_row_per_run_with_every_column(tmp_path):
    s = small()
    done = run_sweep(s, tmp_path, jobs=1, chunk_size=4)
    assert (done.n_runs, done.n_skipped, done.n_done) == (16, 0, 16)
    df = load(tmp_path)
    assert list(df.columns) == list(run_columns())
    assert len(df) == 16 and df.run_key.is_unique
    assert set(df.run_key) == {t.key for t in s.tasks}
    # Sorted by (cell, controller, seed), whatever order the chunks finished in.
    assert list(df.run_key) == [t.key for t in s.tasks]
    assert len(parts(tmp_path)) == 4
    row = df.iloc[-1]
    assert (row.controller, row.algorithm, row.seed, row.sensor_range) == ("rnd", "random", 3, 20.0)
    assert json.loads(row.params) == {} and row.version == ctograph.__version__
    assert row.n_steps == 40 and row.n_targets == 10 and bool(row.u_turns)
    # The stored numbers are those of a plain simulate() of the same (scenario, seed).
    task = s.tasks[-1]
    r = ctograph.simulate(task.scenario, task.spec, task.seed)
    assert row.rho == r.rho and row.anot == r.anot
    # Direct reading with pandas gives the same rows.
    direct = pd.read_parquet(tmp_path / "runs")
    assert sorted(direct.run_key) == sorted(df.run_key)
    assert read_sweep(tmp_path).to_json() == s.to_json()


def test_resume_redoes_only_the_missing(tmp_path):
    s = small()
    run_sweep(s, tmp_path, jobs=1, chunk_size=4)
    full = load(tmp_path).drop(columns="wall_seconds")
    lost = parts(tmp_path)[1]
    n_lost = len(pd.read_parquet(lost))
    lost.unlink()
    (tmp_path / "runs" / f".part-{'d' * 32}.parquet.tmp").write_bytes(b"torn")  # a killed write
    seen = []
    done = run_sweep(s, tmp_path, jobs=1, chunk_size=4, on_part=seen.append)
    assert done.n_done == n_lost == sum(seen) and done.n_skipped == 16 - n_lost
    assert not list((tmp_path / "runs").glob(".*.tmp"))
    again = load(tmp_path).drop(columns="wall_seconds")
    pd.testing.assert_frame_equal(again, full)
    # Nothing left to do: no new part.
    before = parts(tmp_path)
    assert run_sweep(s, tmp_path, jobs=1).n_done == 0 and parts(tmp_path) == before


def test_unreadable_part_is_redone(tmp_path):
    s = small()
    run_sweep(s, tmp_path, jobs=1, chunk_size=8)
    full = load(tmp_path).drop(columns="wall_seconds")
    victim = parts(tmp_path)[0]
    victim.write_bytes(victim.read_bytes()[:50])  # a torn part
    victim_bytes = victim.read_bytes()
    with pytest.warns(StoreWarning, match=rf"{victim.name}: cannot be read \(torn\?\); set aside"):
        done = run_sweep(s, tmp_path, jobs=1, chunk_size=8)
    assert done.n_done == 8 and not victim.exists()
    kept = tmp_path / "runs" / "_set_aside" / victim.name
    assert kept.read_bytes() == victim_bytes  # kept byte for byte, not counted
    pd.testing.assert_frame_equal(load(tmp_path).drop(columns="wall_seconds"), full)


def test_more_seeds_extend_a_store_and_another_sweep_is_refused(tmp_path):
    run_sweep(small(seeds=2), tmp_path, jobs=1)
    done = run_sweep(small(seeds=4), tmp_path, jobs=1)
    assert (done.n_skipped, done.n_done) == (8, 8) and len(load(tmp_path)) == 16
    before = sorted(p.name for p in (tmp_path / "runs").iterdir())
    manifest = (tmp_path / "sweep.json").read_text()
    other = small(seeds=4, n_steps=41)
    with pytest.raises(ConfigError, match="holds 16 runs of another sweep"):
        run_sweep(other, tmp_path, jobs=1)
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == before
    assert (tmp_path / "sweep.json").read_text() == manifest
    # --fresh starts over, and leaves other files alone.
    (tmp_path / "notes.txt").write_text("mine")
    done = run_sweep(other, tmp_path, jobs=1, fresh=True)
    assert done.n_done == 16 and len(load(tmp_path)) == 16
    assert set(load(tmp_path).n_steps) == {41} and (tmp_path / "notes.txt").exists()


def test_a_store_in_use_is_refused(tmp_path):
    s = small()
    first = Store.open(tmp_path, s)
    first.prepare()
    try:
        with pytest.raises(ConfigError, match="in use by another running sweep"):
            run_sweep(s, tmp_path, jobs=1)
    finally:
        first.close()
    assert run_sweep(s, tmp_path, jobs=1).n_done == 16


def test_out_must_be_a_directory(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="not a directory"):
        run_sweep(small(), f, jobs=1)


def test_results_of_an_interrupted_store(tmp_path):
    from ctograph.experiments.results import Results

    s = small()
    run_sweep(s, tmp_path, jobs=1, chunk_size=4)
    for p in parts(tmp_path)[:2]:
        p.unlink()
    res = Results.from_store(tmp_path)
    assert res.n_stored == 8 and np.isnan(res.rho).sum() == 8


def test_a_store_stays_readable_when_keys_are_computed_differently(tmp_path):
    s = small()
    run_sweep(s, tmp_path, jobs=1)
    full = load(tmp_path)
    # As if an older version had written it: other run keys, in the same table order.
    manifest = json.loads((tmp_path / "sweep.json").read_text())
    old_keys = [f"old{i:013d}" for i in range(len(manifest["run_keys"]))]
    rename = dict(zip(manifest["run_keys"], old_keys, strict=True))
    for p in parts(tmp_path):
        df = pd.read_parquet(p)
        df["run_key"] = df.run_key.map(rename)
        df.to_parquet(p, index=False)
    manifest["run_keys"] = old_keys
    (tmp_path / "sweep.json").write_text(json.dumps(manifest))
    again = load(tmp_path)
    assert list(again.run_key) == old_keys
    cols = [c for c in full.columns if c != "run_key"]
    pd.testing.assert_frame_equal(again[cols], full[cols])


def test_arrow_array_is_pa_array_without_pandas():
    """Parts are built from buffers (``pa.array`` would import pandas): the same arrays."""
    import pyarrow as pa

    from ctograph.experiments.parts import arrow_array

    cases = [
        (["a", "é", "", "delaunay"], pa.string()),
        ([True, False, True] * 7, pa.bool_()),
        ([], pa.bool_()),
        ([0, -2, 2**62], pa.int64()),
        ([1.5, float("nan"), -0.0, 1e300], pa.float64()),
        (np.array([3, 1, 2], dtype=np.int64), pa.int64()),
        (np.array([True, False]), pa.bool_()),
        # not exactly of the type: left to pa.array (nulls, ints in a float column, ...)
        (["a", None], pa.string()),
        ([1, 2.5], pa.float64()),
        (np.array([1, 2], dtype=np.int32), pa.int64()),
    ]
    for values, type_ in cases:
        got = arrow_array(values, type_)
        got.validate(full=True)
        want = pa.array(values, type=type_)
        assert got.type == type_ and len(got) == len(want) and got.null_count == want.null_count
        if type_ == pa.float64():
            a, b = got.to_numpy(zero_copy_only=False), want.to_numpy(zero_copy_only=False)
            assert np.array_equal(a.view(np.int64), b.view(np.int64))  # bit for bit
        else:
            assert got.equals(want)


def test_a_part_reads_back_the_values_written(tmp_path):
    s = small(seeds=2)
    run_sweep(s, tmp_path, jobs=1)
    df = load(tmp_path)
    assert df.dtypes["seed"] == np.int64 and df.dtypes["u_turns"] == np.bool_
    assert df.run_key.tolist() == [t.key for t in s.tasks]
    assert df.params.tolist() == ["{}"] * len(df) and df.rho.between(0, 1).all()
