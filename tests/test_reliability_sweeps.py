"""Sweeps, stores, workers and reports against hostile and careless input.

One family per promise:

- a bad input (a sweep file, an option, a directory) ends in one line on
  standard error, exit status 2, no traceback, and nothing written;
- nothing that is not a store's own is ever deleted or overwritten: the
  user's files survive byte for byte (``--fresh`` included, and a second
  sweep refused while one runs);
- torn parts, copied parts and stale temporary files of a crash are found,
  said, and never counted twice;
- nothing hangs: a silent Dask scheduler, a FIFO, ``/dev/zero``, a plan of
  a billion runs are refused within a bound;
- a worker that dies is one line (which chunk, which signal);
- a controller named by import path runs on every backend, and an installed
  plug-in shows in ``ctograph controllers``;
- the sweep-file loader gives a clean error or a valid sweep for any input
  (hypothesis).

:data:`BAD_SWEEPS` and :data:`BAD_OPTIONS` are the hostile inputs as data.
"""

from __future__ import annotations

import gc
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ctograph.cli import main
from ctograph.constraints import ConfigError
from ctograph.experiments import execute as ex
from ctograph.experiments.lock import StoreLock
from ctograph.experiments.parts import SET_ASIDE, StoreWarning
from ctograph.experiments.results import Results
from ctograph.experiments.runner import run_sweep
from ctograph.experiments.store import load
from ctograph.experiments.sweep import MAX_RUNS, load_sweep, parse_sweep

SRC = Path(__file__).resolve().parents[1] / "src"

GOOD = """
name = "ok"
seeds = [0, 1]
[base]
n_steps = 20
n_targets = 8
n_observers = 3
[vary]
sr = [10, 20]
[[controllers]]
name = "hold"
[[controllers]]
name = "random"
"""

#: Sweep files that must be refused: (what it is, TOML text, a fragment of the message).
BAD_SWEEPS = [
    ("name ..", 'name = ".."' + GOOD.replace('name = "ok"', ""), "name='..'"),
    ("name with /", 'name = "../escape"' + GOOD.replace('name = "ok"', ""), "name="),
    ("name a/b", 'name = "a/b"' + GOOD.replace('name = "ok"', ""), "one folder name"),
    ("empty name", 'name = ""' + GOOD.replace('name = "ok"', ""), "name=''"),
    ("name with a bell", 'name = "a\\u0007b"' + GOOD.replace('name = "ok"', ""), "name="),
    ("name of 200", f'name = "{"x" * 200}"' + GOOD.replace('name = "ok"', ""), "at most 100"),
    ("hidden name", 'name = ".hidden"' + GOOD.replace('name = "ok"', ""), "starting with '.'"),
    ("name with spaces", 'name = "a b"' + GOOD.replace('name = "ok"', ""), "one folder name"),
    ("label rho*", GOOD + '[[controllers]]\nname = "kmeans"\nlabel = "rho*"\n', "reserved"),
    (
        "label rho*-start",
        GOOD + '[[controllers]]\nname = "kmeans"\nlabel = "rho*-start"\n',
        "reserved",
    ),
    (
        "label with newline",
        GOOD + '[[controllers]]\nname = "kmeans"\nlabel = "a\\nb"\n',
        "printable",
    ),
    (
        "label of 100",
        GOOD + f'[[controllers]]\nname = "kmeans"\nlabel = "{"l" * 100}"\n',
        "at most 64",
    ),
    ("empty label", GOOD + '[[controllers]]\nname = "kmeans"\nlabel = ""\n', "label=''"),
    ("seed 2^63", GOOD.replace("seeds = [0, 1]", "seeds = [9223372036854775808]"), "64-bit"),
    (
        "seeds past 2^63",
        GOOD.replace("seeds = [0, 1]", "seeds = { start = 9223372036854775807, count = 2 }"),
        "above 2^63 - 1",
    ),
    (
        "a billion seeds",
        GOOD.replace("seeds = [0, 1]", "seeds = { count = 1000000000 }"),
        "1,000,000,000 seeds",
    ),
    (
        "10^12 seeds by stop",
        GOOD.replace("seeds = [0, 1]", "seeds = { stop = 1000000000000 }"),
        "more than the 1,000,000 runs",
    ),
    ("float seed", GOOD.replace("seeds = [0, 1]", "seeds = [1.5]"), "seeds[0]=1.5"),
    ("bool seed", GOOD.replace("seeds = [0, 1]", "seeds = [true]"), "seeds[0]=True"),
    ("negative seed", GOOD.replace("seeds = [0, 1]", "seeds = [-1]"), "seeds[0]=-1"),
    (
        "a 10^8-cell grid",
        'mode = "grid"\n'
        + GOOD.replace(
            "sr = [10, 20]",
            "\n".join(
                f"{f} = [{', '.join(str(v) for v in vals)}]"
                for f, vals in (
                    ("sr", range(1, 11)),
                    ("rv", [0.1 * i for i in range(1, 11)]),
                    ("width", range(100, 110)),
                    ("height", range(100, 110)),
                    ("n_targets", range(5, 15)),
                    ("n_observers", range(2, 12)),
                    ("observer_speed", range(1, 11)),
                    ("n_steps", range(10, 20)),
                )
            ),
        ),
        "100,000,000 cells",
    ),  # fmt: skip
    (
        "200,000 values",
        GOOD.replace("sr = [10, 20]", "sr = [" + ", ".join(map(str, range(1, 200_001))) + "]"),
        "more than the 100,000 cells",
    ),
    (
        "a million runs and more",
        GOOD.replace("seeds = [0, 1]", "seeds = { count = 600000 }"),
        "2,400,000 runs",
    ),
    ("baseline unknown", 'baseline = "nope"\n' + GOOD, "baseline='nope'"),
    ("baseline a number", "baseline = 3\n" + GOOD, "baseline=3"),
    ("ranking of one", 'ranking = ["hold"]\n' + GOOD, "ranking=['hold']"),
    ("ranking unknown", 'ranking = ["hold", "nope"]\n' + GOOD, "ranking[1]='nope'"),
    ("ranking twice", 'ranking = ["hold", "hold"]\n' + GOOD, "appears twice"),
    ("nested arrays", "x = " + "[" * 3000 + "]" * 3000 + "\n" + GOOD, "nested too deeply"),
    (
        "nested tables",
        GOOD
        + '[[controllers]]\nname = "kmeans"\nparams = '
        + "{a = " * 400
        + "1"
        + "}" * 400
        + "\n",
        "nested too deeply",
    ),
    ("no controllers", 'name = "x"\nseeds = [0]\n', "controllers: missing"),
    (
        "controllers a string",
        "controllers = 'hold'\n" + GOOD.split("[[controllers]]")[0],
        "controllers: 'hold'",
    ),
    ("controller name a number", GOOD + "[[controllers]]\nname = 5\n", "controllers[2]"),
    (
        "no such module",
        GOOD + '[[controllers]]\nname = "no_such_mod_xyz:Thing"\n',
        "cannot import 'no_such_mod_xyz'",
    ),
    ("not a controller", GOOD + '[[controllers]]\nname = "os:path"\n', "not a ctograph"),
    ("nan value", GOOD.replace("sr = [10, 20]", "sr = [nan]"), "vary.sr[0]"),
    ("inf value", GOOD.replace("sr = [10, 20]", "sr = [inf]"), "vary.sr[0]"),
    ("huge n_steps", GOOD.replace("n_steps = 20", "n_steps = 1000000000000"), "n_steps"),
    ("description a number", "description = 5\n" + GOOD, "description=5"),
    ("unknown key", "colour = 1\n" + GOOD, "unknown key 'colour'"),
    ("compare /dev/zero", 'compare = "/dev/zero"\n' + GOOD, "not a regular file"),
    ("compare a directory", 'compare = "."\n' + GOOD, "is a directory"),
    ("compare missing", 'compare = "nowhere.csv"\n' + GOOD, "no such file"),
]

#: Command lines that must be refused: (what, extra arguments, a fragment of the message).
BAD_OPTIONS = [
    ("jobs 0", ["--jobs", "0"], "jobs=0"),
    ("jobs -100000", ["--jobs", "-100000"], "leaves no core"),
    ("chunk size 0", ["--chunk-size", "0"], "chunk_size=0"),
    ("chunk size -5", ["--chunk-size", "-5"], "chunk_size=-5"),
    ("backend mpi", ["--backend", "mpi"], "backend='mpi'"),
    ("dask without scheduler", ["--backend", "dask"], "needs --scheduler"),
    ("scheduler without dask", ["--scheduler", "tcp://127.0.0.1:1"], "only with --backend dask"),
    (
        "scheduler no address",
        ["--backend", "dask", "--scheduler", "not an address"],
        "scheduler='not an address'",
    ),
    (
        "scheduler closed port",
        ["--backend", "dask", "--scheduler", "tcp://127.0.0.1:1"],
        "cannot connect",
    ),
    ("empty out", ["--out", ""], "out='': must name a directory"),
    ("out under a file", ["--out", "{tmp}/file.txt/store"], "is a file"),
    ("out a file", ["--out", "{tmp}/file.txt"], "not a directory"),
    ("reuse missing", ["--reuse", "{tmp}/nowhere"], "reuse="),
    ("reuse no store", ["--reuse", "{tmp}/plain"], "holds no sweep store"),
]


# ----------------------------------------------------------------- helpers
def tree(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` and its bytes (None for a folder)."""
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = None if p.is_dir() else p.read_bytes()
    return out


def refused(capsys, args, fragment) -> str:
    """Run the CLI in this process: exit 2, one line naming ``fragment``; the line."""
    status = main(args)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2, err
    assert len(lines) == 1 and lines[0].startswith("ctograph: error: "), err
    assert fragment in lines[0], lines[0]
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file.txt").write_text("a file\n")
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "notes.txt").write_text("mine\n")
    return tmp_path


# ------------------------------------------------ one line, exit 2, nothing written
@pytest.mark.parametrize(("what", "text", "fragment"), BAD_SWEEPS, ids=[c[0] for c in BAD_SWEEPS])
def test_a_bad_sweep_file_is_one_line_and_writes_nothing(workdir, capsys, what, text, fragment):
    (workdir / "s.toml").write_text(text)
    before = tree(workdir)
    refused(capsys, ["sweep", "s.toml", "-j", "1", "--no-figures"], fragment)
    assert tree(workdir) == before
    assert not (workdir / "results").exists() and not (workdir.parent / "escape").exists()


@pytest.mark.parametrize(("what", "args", "fragment"), BAD_OPTIONS, ids=[c[0] for c in BAD_OPTIONS])
def test_a_bad_option_is_one_line_and_writes_nothing(workdir, capsys, monkeypatch, what, args,
                                                     fragment):  # fmt: skip
    monkeypatch.setattr(ex, "CONNECT_SECONDS", 2.0)
    (workdir / "s.toml").write_text(GOOD)
    before = tree(workdir)
    args = [a.replace("{tmp}", str(workdir)) for a in args]
    refused(capsys, ["sweep", "s.toml", "--no-figures", *args], fragment)
    assert tree(workdir) == before


def _special_files(workdir: Path) -> list[tuple[str, str]]:
    os.symlink("/dev/zero", workdir / "zero.toml")
    os.mkfifo(workdir / "fifo.toml")
    os.symlink(workdir / "gone.toml", workdir / "broken.toml")
    (workdir / "latin1.toml").write_bytes(b'name = "caf\xe9"\n')
    with open(workdir / "huge.toml", "wb") as fh:  # sparse: no disk used
        fh.truncate(65_000_000)
    (workdir / "folder.toml").mkdir()
    return [
        ("zero.toml", "not a regular file"),
        ("fifo.toml", "not a regular file"),
        ("broken.toml", "broken symbolic link"),
        ("latin1.toml", "not UTF-8"),
        ("huge.toml", "65,000,000 bytes, over the"),
        ("folder.toml", "is a directory"),
        ("missing.toml", "nor a shipped sweep"),
    ]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_special_sweep_files_are_refused_at_once(workdir, capsys):
    cases = _special_files(workdir)
    before = tree_names(workdir)
    for name, fragment in cases:
        t0 = time.monotonic()
        refused(capsys, ["sweep", name], fragment)
        assert time.monotonic() - t0 < 5
    assert tree_names(workdir) == before


def tree_names(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def test_bad_store_directories_are_refused(workdir, capsys):
    (workdir / "s.toml").write_text(GOOD)
    deep = workdir / "deep"
    deep.mkdir()
    (deep / "sweep.json").write_text("[" * 100_000 + "]" * 100_000)
    garbage = workdir / "garbage"
    garbage.mkdir()
    (garbage / "sweep.json").write_bytes(b"\xff\xfe not json")
    theirs = workdir / "theirs"
    theirs.mkdir()
    (theirs / "sweep.json").write_text(json.dumps({"sweep": "my own file"}))
    before = tree(workdir)
    for d in (deep, garbage, theirs):
        refused(capsys, ["sweep", "s.toml", "--out", str(d)], "sweep.json")
        refused(capsys, ["results", str(d)], "sweep.json")
        refused(capsys, ["bound", str(d)], "sweep.json")
    refused(capsys, ["results", str(workdir / "plain")], "not a sweep store")
    refused(capsys, ["results", str(workdir / "nowhere")], "not a sweep store")
    refused(capsys, ["bound", str(workdir / "plain")], "not a sweep store")
    refused(capsys, ["results", str(workdir), "--format", "xml"], "format='xml'")
    refused(capsys, ["sweep", "s.toml", "--reuse", str(theirs)], "sweep.json")
    assert tree(workdir) == before


# ---------------------------------------------------------------- data loss
@pytest.mark.parametrize("fresh", [False, True])
@pytest.mark.parametrize("theirs", ["report.md", "runs", "bounds", "figures", "paired.csv"])
def test_a_folder_that_is_not_a_store_keeps_its_files(workdir, capsys, theirs, fresh):
    (workdir / "s.toml").write_text(GOOD)
    mine = workdir / "mine"
    mine.mkdir()
    if theirs in ("runs", "bounds", "figures"):
        (mine / theirs).mkdir()
        (mine / theirs / "part-0.parquet").write_bytes(b"my own data")
    else:
        (mine / theirs).write_text("my own report\n")
    before = tree(workdir)
    args = ["sweep", "s.toml", "--out", str(mine), *(["--fresh"] if fresh else [])]
    refused(capsys, args, f"holds {theirs!r}")
    assert tree(workdir) == before


def test_fresh_deletes_only_the_stores_own_files(workdir, capsys):
    (workdir / "s.toml").write_text(GOOD)
    s = load_sweep(workdir / "s.toml")
    out = workdir / "store"
    run_sweep(s, out, jobs=1)
    assert main(["results", str(out)]) == 0
    capsys.readouterr()
    mine = {
        "notes.txt": b"mine",
        "runs/README": b"what these are",
        "runs/.notes.tmp": b"a temporary file of mine",
        "figures/photo.jpg": b"\xff\xd8",
        ".report.md.keep": b"not a temporary file of the store",
    }
    for name, data in mine.items():
        (out / name).parent.mkdir(exist_ok=True)
        (out / name).write_bytes(data)
    (out / "runs" / f".part-{'c' * 32}.parquet.tmp").write_bytes(b"left by a crash")
    (out / ".report.md.abc123.tmp").write_bytes(b"left by a crash")
    assert (
        main(["sweep", str(workdir / "s.toml"), "--out", str(out), "--fresh", "-q", "-j", "1"]) == 0
    )
    for name, data in mine.items():
        assert (out / name).read_bytes() == data, name
    assert not list(out.rglob(f".part-{'c' * 32}.parquet.tmp"))
    assert not (out / ".report.md.abc123.tmp").exists()
    assert len(load(out)) == parse_sweep(_data()).n_runs


def _data(**changes):
    import tomllib

    d = tomllib.loads(GOOD)
    d.update(changes)
    return d


def test_a_foreign_part_in_a_store_is_refused_and_kept(workdir, capsys):
    (workdir / "s.toml").write_text(GOOD)
    out = workdir / "store"
    run_sweep(load_sweep(workdir / "s.toml"), out, jobs=1)
    user = out / "runs" / "part-mine.parquet"
    pd.DataFrame({"x": [1, 2]}).to_parquet(user)
    before = tree(workdir)
    for fresh in ([], ["--fresh"]):
        refused(capsys, ["sweep", "s.toml", "--out", str(out), *fresh], "part-mine.parquet")
    assert tree(workdir) == before


def test_a_second_sweep_is_refused_before_deleting_anything(workdir, capsys):
    (workdir / "s.toml").write_text(GOOD)
    out = workdir / "store"
    run_sweep(load_sweep(workdir / "s.toml"), out, jobs=1)
    before = tree(workdir)
    with StoreLock(out):  # a sweep is running
        refused(capsys, ["sweep", "s.toml", "--out", str(out), "--fresh"], "in use")
        refused(capsys, ["bound", str(out), "--fresh"], "in use")
    after = tree(workdir)
    after.pop("store/.lock", None)
    before.pop("store/.lock", None)
    assert after == before


def test_a_copied_part_is_never_counted_twice(workdir):
    s = parse_sweep(_data())
    out = workdir / "store"
    run_sweep(s, out, jobs=1, chunk_size=2)
    first = sorted((out / "runs").glob("part-*.parquet"))[0]
    copy = out / "runs" / f"part-{'f' * 32}.parquet"
    copy.write_bytes(first.read_bytes())
    with pytest.warns(StoreWarning, match="counted once"):
        df = load(out)
    assert len(df) == s.n_runs and df.run_key.is_unique
    with pytest.warns(StoreWarning, match="counted once"):
        assert Results.from_store(out).stats()[0].max() == len(s.seeds)
    # the next sweep sets the copy aside: pandas reads one row per run again
    with pytest.warns(StoreWarning, match="set aside"):
        assert run_sweep(s, out, jobs=1).n_done == 0
    assert len(pd.read_parquet(out / "runs")) == s.n_runs
    assert (out / "runs" / SET_ASIDE / copy.name).read_bytes() == first.read_bytes()


def test_a_torn_part_is_said_kept_and_redone(workdir):
    s = parse_sweep(_data())
    out = workdir / "store"
    run_sweep(s, out, jobs=1, chunk_size=2)
    victim = sorted((out / "runs").glob("part-*.parquet"))[0]
    victim.write_bytes(victim.read_bytes()[:60])
    torn = victim.read_bytes()
    with pytest.warns(StoreWarning, match=victim.name):
        assert len(load(out)) < s.n_runs  # said, not silently skipped
    with pytest.warns(StoreWarning, match="set aside"):
        assert run_sweep(s, out, jobs=1).n_done > 0
    assert (out / "runs" / SET_ASIDE / victim.name).read_bytes() == torn
    assert len(load(out)) == s.n_runs


def test_manifest_keys_are_matched_by_key_not_by_position(workdir):
    s = parse_sweep(_data())
    out = workdir / "store"
    run_sweep(s, out, jobs=1)
    want = load(out).drop(columns="run_key")
    # As if another version had made other keys, and listed them in another order.
    manifest = json.loads((out / "sweep.json").read_text())
    rename = {k: f"v0{i:014d}" for i, k in enumerate(manifest["run_keys"])}
    for p in (out / "runs").glob("part-*.parquet"):
        df = pd.read_parquet(p)
        df["run_key"] = df.run_key.map(rename)
        df.to_parquet(p, index=False)
    manifest["run_keys"] = sorted(rename.values(), reverse=True)
    (out / "sweep.json").write_text(json.dumps(manifest))
    got = load(out).drop(columns="run_key")
    pd.testing.assert_frame_equal(got, want)
    r = Results.from_store(out)
    assert r.n_stored == s.n_runs
    assert (r.rho == Results.from_table(s, want.assign(run_key=[t.key for t in s.tasks])).rho).all()


def test_identical_runs_are_reused_not_run_and_the_source_is_untouched(workdir, capsys):
    source = workdir / "results" / "first"
    run_sweep(parse_sweep(_data(controllers=["hold"])), source, jobs=1)
    before = tree(source)
    both = parse_sweep(_data(name="both", controllers=[{"name": "hold", "label": "h"}, "random"]))
    out = workdir / "both"
    done = run_sweep(both, out, jobs=1, reuse=[workdir / "results"])
    assert (done.n_reused, done.n_done) == (both.n_runs // 2, both.n_runs)
    assert tree(source) == before
    fresh = workdir / "fresh"
    run_sweep(both, fresh, jobs=1)
    cols = [c for c in load(out).columns if c != "wall_seconds"]
    pd.testing.assert_frame_equal(load(out)[cols], load(fresh)[cols])
    assert set(load(out).controller) == {"h", "random"}  # this sweep's labels


def test_reuse_takes_counts_only_from_rows_that_have_them(workdir):
    plain = workdir / "results" / "plain-runs"
    run_sweep(parse_sweep(_data(name="plain-runs")), plain, jobs=1)
    counting = parse_sweep(_data(name="counting", keep_counts=True))
    done = run_sweep(counting, workdir / "counting", jobs=1, reuse=[workdir / "results"])
    assert done.n_reused == 0 and done.n_done == counting.n_runs  # no counts there: run again
    assert load(workdir / "counting").counts.notna().all()
    again = parse_sweep(_data(name="again", keep_counts=True))
    done = run_sweep(again, workdir / "again", jobs=1, reuse=[workdir / "counting"])
    assert done.n_reused == again.n_runs
    cols = [c for c in load(workdir / "again").columns if c not in ("wall_seconds", "sweep")]
    pd.testing.assert_frame_equal(load(workdir / "again")[cols], load(workdir / "counting")[cols])
    # a sweep without counts reuses the counting store's rows, and keeps no counts
    done = run_sweep(parse_sweep(_data(name="none")), workdir / "none", jobs=1,
                     reuse=[workdir / "counting"])  # fmt: skip
    assert done.n_reused == counting.n_runs and load(workdir / "none").counts.isna().all()


def test_the_shipped_sweeps_run_by_name(workdir, capsys):
    assert load_sweep("table1-plus").controllers[-1].label == "greedy-predictive"
    assert load_sweep("table1").n_runs == 1040
    plus = load_sweep("table1-plus")
    assert plus.baseline == "kmeans" and plus.ranking == ("kmeans", "hc", "hch", "hchp")
    doc = Path(__file__).resolve().parents[1] / "docs" / "table1-plus.toml"
    assert load_sweep(doc).to_json() == plus.to_json()  # the docs' pointer is the same file


# -------------------------------------------------------------------- hangs
@pytest.fixture
def silent_scheduler():
    """A TCP server that accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    held = []
    stop = threading.Event()

    def accept():
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except OSError:
                continue

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join()
    for c in held:
        c.close()
    server.close()


def test_a_silent_scheduler_is_refused_within_a_bound(workdir, capsys, monkeypatch,
                                                      silent_scheduler):  # fmt: skip
    pytest.importorskip("distributed", reason="needs dask.distributed (the dask extra)")
    monkeypatch.setattr(ex, "CONNECT_SECONDS", 2.0)
    (workdir / "s.toml").write_text(GOOD)
    before = tree(workdir)
    hooked = []
    monkeypatch.setattr(sys, "unraisablehook", hooked.append)
    t0 = time.monotonic()
    refused(capsys, ["sweep", "s.toml", "--backend", "dask", "--scheduler", silent_scheduler],
            "no answer within 2 s")  # fmt: skip
    assert time.monotonic() - t0 < 10
    gc.collect()
    assert hooked == []  # no Client.__del__ complaint after the error line
    assert tree(workdir) == before


def test_a_silent_scheduler_command_ends_with_one_line(workdir, silent_scheduler):
    """The whole command, as a user runs it: one line, well within 20 s, nothing after."""
    pytest.importorskip("distributed", reason="needs dask.distributed (the dask extra)")
    (workdir / "s.toml").write_text(GOOD)
    t0 = time.monotonic()
    p = subprocess.run(
        [sys.executable, "-m", "ctograph", "sweep", "s.toml", "--backend", "dask",
         "--scheduler", silent_scheduler],
        env={**os.environ, "PYTHONPATH": str(SRC)}, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert time.monotonic() - t0 < 20
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "no answer within 10 s" in p.stderr and not (workdir / "results").exists()


def test_jobs_far_above_the_cores_are_capped_and_said(workdir, capsys):
    (workdir / "s.toml").write_text(GOOD)
    assert main(["sweep", "s.toml", "-j", "100000", "--no-figures", "--out", "o"]) == 0
    err = capsys.readouterr().err
    assert "ctograph: note: jobs=100000:" in err and "--oversubscribe" in err
    cores = len(os.sched_getaffinity(0))
    assert f"on {min(cores, 8)} worker" in err or f"on {cores} worker" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("size", ["seeds = { count = 1000000000 }", "seeds = { count = 250001 }"])
def test_plans_too_large_are_refused_quickly(workdir, capsys, size):
    (workdir / "s.toml").write_text(GOOD.replace("seeds = [0, 1]", size))
    t0 = time.monotonic()
    line = refused(capsys, ["sweep", "s.toml"], "runs")
    assert time.monotonic() - t0 < 5
    assert f"{MAX_RUNS:,}" in line  # how many a sweep may hold, and why


# ------------------------------------------------------------- dead workers
KILLER = """
import multiprocessing, os, signal
from ctograph.controllers import Controller

class Suicide(Controller):
    name = "suicide"

    def plan(self, view):
        if multiprocessing.parent_process() is not None:  # in a worker, not in the main process
            os.kill(os.getpid(), signal.SIG{sig})
        return view.observers
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the fork pool is Linux's")
@pytest.mark.parametrize("sig", ["KILL", "SEGV"])
def test_a_killed_worker_is_one_line_naming_the_chunk_and_the_signal(workdir, sig):
    (workdir / f"killer_{sig.lower()}.py").write_text(KILLER.format(sig=sig))
    spec = GOOD.replace('name = "random"', f'name = "killer_{sig.lower()}:Suicide"')
    (workdir / "s.toml").write_text(spec)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), str(workdir)])}
    p = subprocess.run(
        [sys.executable, "-m", "ctograph", "sweep", "s.toml", "-j", "2", "--chunk-size", "2",
         "--no-figures", "-q"],
        env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 1 and len(lines) == 1, p.stderr
    assert f"was killed by SIG{sig}" in lines[0] and "while running chunk" in lines[0]
    assert "cells" in lines[0] and "seeds" in lines[0] and "Traceback" not in p.stderr


# ---------------------------------------------------------- import-path controllers
PLUGIN = """
from ctograph.controllers import Controller, Param
from ctograph.constraints import Interval

class Centre(Controller):
    name = "centre"
    PARAMS = {"pull": Param(1.0, Interval(float, 0.0, 1.0), "fraction of the way")}

    def plan(self, view):
        c = view.targets.mean(axis=0)
        return view.observers + self.params["pull"] * (c - view.observers)
"""


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "sweep_plugin_mod.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(folder))
    old = os.environ.get("PYTHONPATH")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (str(SRC), str(folder), old) if p))
    yield folder
    sys.modules.pop("sweep_plugin_mod", None)


def _plugin_sweep():
    return parse_sweep(_data(name="plug", controllers=[
        "hold", {"name": "sweep_plugin_mod:Centre", "params": {"pull": 0.5}}]))  # fmt: skip


def _table(root):
    return load(root).drop(columns="wall_seconds").reset_index(drop=True)


def test_an_import_path_controller_runs_alike_on_every_local_backend(tmp_path, plugin_dir,
                                                                     monkeypatch):  # fmt: skip
    s = _plugin_sweep()
    assert s.controllers[1].algorithm == "sweep_plugin_mod:Centre"
    run_sweep(s, tmp_path / "one", jobs=1)
    ref = _table(tmp_path / "one")
    assert set(ref.algorithm) == {"hold", "sweep_plugin_mod:Centre"}
    monkeypatch.setattr(ex.threading, "active_count", lambda: 1)  # fork although tests ran threads
    for backend in ("local", "loky"):
        run_sweep(s, tmp_path / backend, jobs=2, backend=backend, chunk_size=2,
                  oversubscribe=True)  # fmt: skip
        assert _table(tmp_path / backend).equals(ref), backend


def test_an_import_path_controller_runs_on_dask_workers(tmp_path, plugin_dir):
    distributed = pytest.importorskip("distributed", reason="needs the dask extra")
    s = _plugin_sweep()
    run_sweep(s, tmp_path / "one", jobs=1)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        run_sweep(s, tmp_path / "dask", backend="dask", scheduler=cluster.scheduler_address)
    assert _table(tmp_path / "dask").equals(_table(tmp_path / "one"))


def test_dask_workers_that_cannot_import_the_controller_are_one_line(tmp_path, monkeypatch):
    import types

    distributed = pytest.importorskip("distributed", reason="needs the dask extra")
    ghost = types.ModuleType("ghost_plugin_mod")  # in this process only: no file to import
    exec(PLUGIN, ghost.__dict__)  # noqa: S102
    monkeypatch.setitem(sys.modules, "ghost_plugin_mod", ghost)
    s = parse_sweep(_data(name="ghost", controllers=["hold", "ghost_plugin_mod:Centre"]))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        with pytest.raises(ConfigError, match="cannot import 'ghost_plugin_mod'") as err:
            run_sweep(s, tmp_path / "dask", backend="dask", scheduler=cluster.scheduler_address)
    assert "\n" not in str(err.value) and not (tmp_path / "dask").exists()


def test_an_installed_plugin_shows_in_ctograph_controllers(tmp_path, plugin_dir, monkeypatch,
                                                          capsys):  # fmt: skip
    from ctograph.controllers import base

    dist = plugin_dir / "centre_sweeps-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: centre-sweeps\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[ctograph.controllers]\ncentre-sweeps = sweep_plugin_mod:Centre\n"
    )
    monkeypatch.setattr(base, "_ENTRY_POINTS_LOADED", False)
    try:
        assert main(["controllers"]) == 0
        out = capsys.readouterr().out
        assert "centre-sweeps:" in out and "pull = 1.0" in out
        s = parse_sweep(_data(controllers=["hold", "centre-sweeps"]))
        assert s.controllers[1].algorithm == "centre-sweeps"
    finally:
        base._REGISTRY.pop("centre-sweeps", None)


# -------------------------------------------------------------- interruptions
@pytest.mark.skipif(not hasattr(os, "killpg"), reason="needs POSIX signals")
def test_sigterm_at_any_moment_loses_and_duplicates_no_run(workdir):
    spec = GOOD.replace("seeds = [0, 1]", "seeds = { count = 24 }").replace(
        "n_steps = 20", "n_steps = 4000"
    )
    (workdir / "s.toml").write_text(spec)
    sweep = load_sweep(workdir / "s.toml")
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    cmd = [sys.executable, "-m", "ctograph", "sweep", "s.toml", "--out", "o", "-j", "2",
           "--chunk-size", "2", "-q", "--no-figures"]  # fmt: skip
    for delay in (0.0, 1.5):  # at the start, and among the parts
        proc = subprocess.Popen(cmd, env=env, start_new_session=True, stderr=subprocess.PIPE)
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=60)
        parts = list((workdir / "o" / "runs").glob("part-*.parquet"))
        if parts:
            rows = pd.concat([pd.read_parquet(p) for p in parts])
            assert rows.run_key.is_unique
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    rows = pd.read_parquet(workdir / "o" / "runs")
    assert len(rows) == sweep.n_runs and set(rows.run_key) == {t.key for t in sweep.tasks}


# --------------------------------------------------------------------- fuzz
SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
)  # fmt: skip
VALUES = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=8,
)
FIELDS = st.sampled_from(["sr", "rv", "ur", "n_steps", "n_targets", "width", "update", "graph",
                          "u_turns", "colour", "algorithm"])  # fmt: skip
SWEEP_DATA = st.fixed_dictionaries(
    {},
    optional={
        "name": st.one_of(st.text(max_size=12), VALUES),
        "mode": st.sampled_from(["grid", "one-at-a-time", "spiral"]),
        "seeds": st.one_of(
            st.lists(st.integers(-5, 2**64), max_size=4),
            st.fixed_dictionaries({}, optional={"start": st.integers(-3, 2**64),
                                                "count": st.integers(-3, 10**10),
                                                "stop": st.integers(-3, 10**10)}),
            VALUES,
        ),
        "base": st.one_of(st.dictionaries(FIELDS, SCALARS, max_size=3), VALUES),
        "vary": st.one_of(st.dictionaries(FIELDS, st.lists(SCALARS, max_size=4), max_size=3),
                          VALUES),
        "controllers": st.one_of(
            st.lists(st.one_of(
                st.sampled_from(["hold", "random", "kmeans", "os:path", "x:y", "rho*"]),
                st.fixed_dictionaries({"name": st.sampled_from(["hold", "kmeans", "hc"])},
                                      optional={"label": VALUES, "params": VALUES}),
                VALUES,
            ), max_size=3),
            VALUES,
        ),
        "baseline": VALUES,
        "ranking": VALUES,
        "compare": st.one_of(st.sampled_from(["table1", "/dev/zero", "."]), VALUES),
    },
)  # fmt: skip


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(SWEEP_DATA)
def test_fuzz_the_sweep_data_gives_a_clean_error_or_a_valid_sweep(data):
    try:
        s = parse_sweep(data, source="sweep file 'fuzz.toml'")
    except ConfigError as exc:
        msg = str(exc)
        assert msg.startswith("sweep file 'fuzz.toml': ") and "\n" not in msg and len(msg) < 2000
        return
    assert s.n_runs == len(s.cells) * len(s.controllers) * len(s.seeds) <= MAX_RUNS
    assert all(0 <= seed < 2**63 for seed in s.seeds)
    assert parse_sweep(s.to_dict()).to_json() == s.to_json()


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.one_of(
    st.text(max_size=300),
    st.lists(st.sampled_from([GOOD, "[", "]", "{", "}", "=", '"', "\n", "[[controllers]]",
                              "seeds = ", "name = ", "0", "1e999", "nan", "\\u0000", "[vary]",
                              "x.y.z = 1", "'''"]), max_size=30).map("".join),
))  # fmt: skip
def test_fuzz_the_sweep_file_gives_a_clean_error_or_a_valid_sweep(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "fuzz.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        load_sweep(path)
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"sweep file {str(path)!r}")


def test_the_hostile_inputs_are_distinct():
    """Every hostile input is its own case: one name, one test id, no input twice."""
    for family in (BAD_SWEEPS, BAD_OPTIONS):
        names = [case[0] for case in family]
        inputs = [repr(case[1]) for case in family]
        assert len(set(names)) == len(names) and len(set(inputs)) == len(inputs)
