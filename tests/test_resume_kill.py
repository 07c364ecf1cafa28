"""A real sweep process killed with SIGKILL mid-run, then started again with the same command,
ends with exactly one row per run: no run lost, none duplicated, the same table as a sweep
that was never interrupted."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from ctograph.experiments.runner import run_sweep
from ctograph.experiments.store import load
from ctograph.experiments.sweep import load_sweep

SRC = Path(__file__).resolve().parents[1] / "src"
SEEDS = 30
SPEC = f"""
name = "killme"
seeds = {{ start = 0, count = {SEEDS} }}

[base]
n_steps = 5000

[[controllers]]
name = "hold"

[[controllers]]
name = "random"
"""

pytestmark = pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX signals")


def _parts(root: Path) -> list[Path]:
    return sorted((root / "runs").glob("part-*.parquet"))


def _command(spec: Path, out: Path, jobs: int) -> list[str]:
    return [
        sys.executable, "-m", "ctograph", "sweep", str(spec), "--out", str(out),
        "--jobs", str(jobs), "--chunk-size", "2", "--quiet", "--no-figures",
    ]  # fmt: skip


def _start(spec: Path, out: Path, jobs: int) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.Popen(
        _command(spec, out, jobs), env=env, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip


def _kill_when(proc: subprocess.Popen, out: Path, n_parts: int, timeout: float = 120.0) -> int:
    """SIGKILL the sweep (and its workers) once ``n_parts`` parts exist; return the count."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended before it could be killed: {proc.stderr.read()!r}")
        if len(_parts(out)) >= n_parts:
            break
        time.sleep(0.005)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("no parts appeared in time")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    return len(_parts(out))


def _rows(root: Path) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(p) for p in _parts(root)], ignore_index=True)


def test_sigkill_then_same_command_gives_the_uninterrupted_table(tmp_path):
    spec = tmp_path / "killme.toml"
    spec.write_text(textwrap.dedent(SPEC))
    sweep = load_sweep(spec)
    n_runs = sweep.n_runs
    out = tmp_path / "killed"

    # First attempt: killed after a few parts.
    k1 = _kill_when(_start(spec, out, jobs=1), out, n_parts=4)
    rows = _rows(out)
    assert rows.run_key.is_unique and 0 < len(rows) < n_runs

    # Second attempt (two worker processes this time): resumes, killed again.
    k2 = _kill_when(_start(spec, out, jobs=2), out, n_parts=k1 + 4)
    rows = _rows(out)
    assert rows.run_key.is_unique and len(rows) < n_runs and k2 > k1

    # Third attempt, the same command: finishes.
    p = subprocess.run(_command(spec, out, 1), env={**os.environ, "PYTHONPATH": str(SRC)},
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert p.returncode == 0, p.stderr
    rows = _rows(out)
    assert len(rows) == n_runs and rows.run_key.is_unique
    assert set(rows.run_key) == {t.key for t in sweep.tasks}
    assert not list((out / "runs").glob(".*.tmp"))

    # The same table as a sweep that was never interrupted.
    clean = tmp_path / "clean"
    run_sweep(sweep, clean, jobs=1)
    a = load(out).drop(columns="wall_seconds").reset_index(drop=True)
    b = load(clean).drop(columns="wall_seconds").reset_index(drop=True)
    pd.testing.assert_frame_equal(a, b)


def test_ctrl_c_stops_the_sweep_with_status_130_and_the_same_command_resumes(tmp_path):
    spec = tmp_path / "killme.toml"
    spec.write_text(textwrap.dedent(SPEC))
    sweep = load_sweep(spec)
    out = tmp_path / "interrupted"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    # as a terminal's Ctrl-C: SIGINT to the whole process group (the forked worker too),
    # with Python's default handler even if this process was started with SIGINT ignored
    proc = subprocess.Popen(
        _command(spec, out, 2), env=env, start_new_session=True, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while len(_parts(out)) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    assert proc.poll() is None, f"the sweep ended before it could be interrupted: {proc.stderr}"
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "ctograph: interrupted"
    assert not (out / "report.md").exists()
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):  # no worker left behind
        os.killpg(proc.pid, 0)
    rows = _rows(out)
    assert rows.run_key.is_unique and 0 < len(rows) < sweep.n_runs

    p = subprocess.run(_command(spec, out, 2), env=env, capture_output=True, text=True,
                       timeout=300)  # fmt: skip
    assert p.returncode == 0, p.stderr
    rows = _rows(out)
    assert len(rows) == sweep.n_runs and set(rows.run_key) == {t.key for t in sweep.tasks}
