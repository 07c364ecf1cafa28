"""Inputs a hostile or careless user gives ``ctograph run``, and how each must end.

:func:`run_inputs` lists (label, argv, setup) triples: ``setup(folder)`` makes
whatever files the input needs in an empty folder and returns the argv with
their paths filled in. Every input must end either with exit status 0 (a
valid run) or with exit status 2 and exactly one line on stderr that starts
with ``ctograph: error:`` — never a traceback, never a hang — and a failed
input must leave the folder as it found it.

Run ``python tests/hostile.py`` to try them all and print the tally.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path

#: Command-line options of the world and values a careless user gives them.
NUMBER_OPTIONS = ("--width", "--height", "--observers", "--targets", "--vertices", "--steps",
                  "--sr", "--rv", "--observer-speed", "--ur", "--seed")  # fmt: skip
BAD_NUMBERS = [
    "-1", "0", "-0.0", "1e308", "-1e308", "1e-320", "nan", "inf", "-inf", "abc", "", " ",
    "1e3000", "9" * 400, "0x10", "1_000", "2.5", "1e9", "10000000000000000000000", "١٢",
    "1,5", "--", "true",
]  # fmt: skip
BAD_STRINGS = {
    "--update": ["", "Periodic ", "lossy;rm", "x" * 5000, "periodic\n", "none"],
    "--algorithm": ["", "nope", "HC", "os:system", "json:loads", "a:b:c", ":", "..", "x" * 300],
    "--backend": ["", "gpu", "NUMBA", "numpy2"],
}
BAD_PARAMS = [
    ["-a", "hc", "--param", "n_candidates=0"],
    ["-a", "hc", "--param", "n_candidates=-5"],
    ["-a", "hc", "--param", "n_candidates=1e12"],
    ["-a", "hc", "--param", "n_candidates=abc"],
    ["-a", "hc", "--param", "delta=0"],
    ["-a", "hc", "--param", "delta=nan"],
    ["-a", "hc", "--param", "nope=1"],
    ["-a", "hc", "--param", "=1"],
    ["-a", "hc", "--param", "n_candidates"],
    ["-a", "hchp", "--param", "horizon=-2"],
    ["-a", "hchp", "--param", "horizon=10000000"],
    ["-a", "hchp", "--param", "max_paths=0"],
    ["-a", "hchp", "--param", "max_paths=100000000"],
    ["-a", "kmeans", "--param", "alpha=0"],
    ["-a", "kmeans", "--param", "alpha=1.5"],
    ["-a", "kmeans", "--param", "max_iter=0"],
    ["-a", "kmeans", "--param", "max_iter=1e300"],
    ["-a", "greedy-predictive", "--param", "n_samples=0"],
    ["-a", "greedy-predictive", "--param", "idle=wander"],
    ["-a", "greedy-predictive", "--param", "horizon=1e9"],
    ["-a", "greedy-predictive", "--param", "horizon_scale=1e6"],
    ["-a", "greedy-predictive", "--observer-speed", "1e-9"],
    ["-a", "greedy-predictive", "--sr", "1e8"],
    ["-a", "hold", "--param", "x=1"],
]
#: Sizes beyond memory or time.
TOO_BIG = [
    ["--observers", "100000000"],
    ["--targets", "1000000000"],
    ["--vertices", "100000000"],
    ["--steps", "1000000000"],
    ["--steps", "90000000", "--targets", "5000000", "--save", "{dir}/big.npz"],
    ["--rv", "1e8"],
    ["--ur", "1e-20"],
    ["-a", "hc", "--param", "n_candidates=900000", "--observers", "90000"],
]
#: Valid inputs, run for a few steps.
VALID = [
    [],
    ["-a", "kmeans", "--sr", "20", "--rv", "0.75", "--ur", "0.5"],
    ["-a", "random", "--update", "lossy", "--no-u-turns"],
    ["-a", "hc", "--param", "n_candidates=3", "--param", "delta=2.5"],
    ["-a", "hold", "--observers", "1", "--targets", "1", "--vertices", "3"],
    ["-a", "kmeans-mason", "--width", "1e-3", "--height", "1e-3", "--sr", "1e-4", "--rv", "0"],
    ["-a", "hchp", "--param", "horizon=-1", "--ur", "0.05"],
    ["-a", "greedy-predictive", "--ur", "1"],
    ["-a", "hold", "--save", "{dir}/out/run.npz", "--snapshot", "{dir}/out/run.png"],
    ["-a", "hold", "--rv", "0", "--json"],
    ["--seed", "18446744073709551615", "-a", "hold"],
]


def _files(folder: Path) -> dict[str, Path]:
    """Files and folders of every kind an input may point at."""
    f = folder
    (f / "a_dir").mkdir()
    (f / "empty.toml").write_text("")
    (f / "bad.toml").write_text("n_observers = = 3\n")
    (f / "deep.toml").write_text("a = " + "[" * 3000 + "]" * 3000 + "\n")
    (f / "unknown.toml").write_text("speed = 3\n")
    (f / "wrongtype.toml").write_text('n_observers = "many"\n')
    (f / "ctrl_not_table.toml").write_text('controller = "hc"\n')
    (f / "bad_param.toml").write_text('[controller]\nname = "hc"\nn_candidates = -1\n')
    (f / "binary.toml").write_bytes(bytes(range(256)) * 4)
    (f / "latin1.toml").write_bytes("n_observers = 3 # caf\xe9\n".encode("latin-1"))
    (f / "ok.toml").write_text('n_steps = 10\n[controller]\nname = "hc"\nn_candidates = 5\n')
    (f / "a_file").write_text("x")
    (f / "no_xy.graphml").write_text(
        '<graphml xmlns="http://graphml.graphdrawing.org/xmlns"><graph edgedefault="undirected">'
        '<node id="a"/><node id="b"/><edge source="a" target="b"/></graph></graphml>'
    )
    (f / "not_xml.graphml").write_text("this is not xml <<<")
    (f / "empty.graphml").write_text("")
    (f / "bomb.graphml").write_text(
        '<?xml version="1.0"?><!DOCTYPE g [<!ENTITY a "aaaaaaaaaa">'
        '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]>'
        '<graphml xmlns="http://graphml.graphdrawing.org/xmlns"><graph edgedefault="undirected">'
        '<node id="&c;"/></graph></graphml>'
    )
    levels = '<!ENTITY a0 "aaaaaaaaaa">' + "".join(
        f'<!ENTITY a{i} "{f"&a{i - 1};" * 10}">' for i in range(1, 10)
    )
    (f / "big_bomb.graphml").write_text(
        f'<?xml version="1.0"?><!DOCTYPE g [{levels}]>'
        '<graphml xmlns="http://graphml.graphdrawing.org/xmlns"><graph edgedefault="undirected">'
        '<node id="&a9;"/></graph></graphml>'
    )
    (f / "external.graphml").write_text(
        '<?xml version="1.0"?><!DOCTYPE g [<!ENTITY e SYSTEM "file:///etc/passwd">]>'
        '<graphml xmlns="http://graphml.graphdrawing.org/xmlns"><graph edgedefault="undirected">'
        '<node id="&e;"/></graph></graphml>'
    )
    ro = f / "read_only"
    ro.mkdir()
    ro.chmod(0o500)
    if not (f / "zero").exists():
        os.symlink("/dev/zero", f / "zero")
    return {
        "dir": f,
        "a_dir": f / "a_dir",
        "a_file": f / "a_file",
        "read_only": ro,
        "zero": f / "zero",
    }


def run_inputs():
    """Every input of the corpus: (label, argv with ``{dir}`` for the folder)."""
    out = []
    for option in NUMBER_OPTIONS:
        for value in BAD_NUMBERS:
            out.append((f"{option}={value!r}", [option, value, "--steps", "5"]))
    for option, values in BAD_STRINGS.items():
        for value in values:
            out.append((f"{option}={value[:20]!r}", [option, value, "--steps", "5"]))
    for argv in BAD_PARAMS + TOO_BIG:
        out.append((" ".join(argv)[:60], argv))
    configs = ["empty", "bad", "deep", "unknown", "wrongtype", "ctrl_not_table", "bad_param",
               "binary", "latin1", "ok"]  # fmt: skip
    for name in configs:
        out.append((f"--config {name}.toml", ["--config", f"{{dir}}/{name}.toml", "--steps", "5"]))
    for target in ("{dir}/a_dir", "{dir}/zero", "{dir}/missing.toml", "{dir}/a_file/x.toml"):
        out.append((f"--config {target}", ["--config", target]))
    for name in ("no_xy", "not_xml", "empty", "bomb", "big_bomb", "external"):
        out.append((f"--graph {name}", ["--graph", f"{{dir}}/{name}.graphml", "--steps", "5"]))
    for target in ("{dir}/a_dir", "{dir}/zero", "{dir}/missing.graphml", ""):
        out.append((f"--graph {target!r}", ["--graph", target, "--steps", "5"]))
    outputs = ["{dir}/a_dir", "{dir}/a_file/run", "{dir}/read_only/run", "{dir}/run.txt",
               "{dir}/zero", "{dir}/.", "{dir}/a_dir/"]  # fmt: skip
    for option, suffix in (("--save", ".npz"), ("--snapshot", ".png")):
        for target in outputs:
            path = (
                target if target.endswith(("/", ".", "_dir", "zero", ".txt")) else target + suffix
            )
            out.append((f"{option} {path}", ["-a", "hold", option, path, "--steps", "5"]))
    # one output fine, the other not: neither is written
    out.append(("--save ok --snapshot bad", ["-a", "hold", "--save", "{dir}/ok.npz", "--snapshot",
                                             "{dir}/a_dir", "--steps", "5"]))  # fmt: skip
    for a, b in itertools.combinations(["--observers", "--targets", "--steps"], 2):
        out.append((f"{a} 0 {b} -1", [a, "0", b, "-1"]))
    for argv in VALID:
        steps = [] if "--steps" in argv else ["--steps", "30"]
        out.append(("valid: " + " ".join(argv)[:50], argv + steps))
    return out


def fill(argv, folder: Path) -> list[str]:
    return [a.replace("{dir}", str(folder)) for a in argv]


def listing(folder: Path) -> dict[str, int]:
    """Every file under ``folder`` with its size (what a failed input must leave as it was)."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(root) / name
            out[str(p.relative_to(folder))] = p.lstat().st_size if p.is_file() else -1
    return out


def run_one(argv, folder: Path):
    """(status, stdout, stderr) of ``ctograph run`` with ``argv``, in process."""
    import contextlib
    import io

    from ctograph.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["run", *fill(argv, folder)])
    return status, out.getvalue(), err.getvalue()


def verdict(status, stdout, stderr, before, after) -> str | None:
    """What is wrong with how an input ended (None: it ended as promised)."""
    if "Traceback" in stderr or "Traceback" in stdout:
        return "traceback"
    if status == 0:
        return None
    if status != 2:
        return f"exit status {status}"
    lines = stderr.strip().splitlines()
    if len(lines) != 1 or not lines[0].startswith("ctograph: error: "):
        return f"stderr is not one error line: {stderr[:200]!r}"
    if before != after:
        changed = sorted(set(before.items()) ^ set(after.items()))
        return f"a failed input changed files: {changed[:3]}"
    return None


def main() -> None:  # pragma: no cover - a tool
    import tempfile
    import time

    bad = []
    inputs = run_inputs()
    for label, argv in inputs:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            _files(folder)
            before = listing(folder)
            t0 = time.perf_counter()
            try:
                status, out, err = run_one(argv, folder)
            except BaseException as exc:  # noqa: BLE001 - the tally counts it
                status, out, err = -1, "", f"Traceback: {type(exc).__name__}: {exc}"
            took = time.perf_counter() - t0
            problem = verdict(status, out, err, before, listing(folder))
            if problem is None and took > 30:
                problem = f"took {took:.0f} s"
            if problem:
                bad.append((label, problem))
            (folder / "read_only").chmod(0o700)
    print(f"{len(inputs)} inputs, {len(inputs) - len(bad)} ended as promised, {len(bad)} did not")
    for label, problem in bad:
        print(f"  {label}: {problem}")


if __name__ == "__main__":  # pragma: no cover
    main()
