"""Shared helpers of the benchmarks: machine description, timers, result files.

Every benchmark script writes one JSON file to ``benchmarks/results/`` holding
its figures, the machine it ran on (CPU model, cores, load average before
and after) and the command that produced it, so that ``docs/performance.md``
can quote each figure with its provenance.
"""

from __future__ import annotations

import json
import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
#: Where results go; ``run_all.py --quick`` points this elsewhere so that a smoke run
#: does not overwrite the figures the report quotes.
RESULTS = Path(os.environ.get("CTOGRAPH_BENCH_RESULTS", BENCH / "results"))
DOCS = ROOT / "docs"
SRC = ROOT / "src"

#: Benchmarks compile into their own numba cache, one directory per version of the
#: package's source (:func:`source_hash`): numba's cache keys a function on its own file
#: only, so a kernel whose callee (in another file) changed would otherwise be loaded
#: stale, and two kernels compiled at different times could even disagree.
NUMBA_CACHE_ROOT = BENCH / ".numba_cache"


def source_hash() -> str:
    """SHA-1 (12 hex digits) of every ``.py`` file of the package, names and contents."""
    import hashlib

    h = hashlib.sha1()
    for path in sorted((SRC / "ctograph").rglob("*.py")):
        h.update(str(path.relative_to(SRC)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


NUMBA_CACHE = NUMBA_CACHE_ROOT / source_hash()

#: The paper's Table 1 took 93 hours on a Core i7 (Maia & Figueredo); one HC+h
#: planning cycle up to 2 s.
PAPER_TABLE1_SECONDS = 93 * 3600.0
PAPER_PLAN_SECONDS = 2.0
#: A straightforward Mesa implementation of the same model on this machine, per run of
#: the base configuration (figures given in the issue): kmeans 0.2 s, hchp 1.1 s; about
#: 7 minutes for the whole Table 1 on both cores.
MESA_RUN_SECONDS = {"kmeans": 0.2, "hchp": 1.1}
MESA_TABLE1_SECONDS = 7 * 60.0


def setup_env() -> None:
    """Point numba at the benchmarks' cache and ``src`` on the path (call before importing)."""
    os.environ.setdefault("NUMBA_CACHE_DIR", str(NUMBA_CACHE))
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(SRC)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    )


def subprocess_env(**extra) -> dict[str, str]:
    """Environment for a child Python: ``src`` on the path, the benchmarks' numba cache."""
    setup_env()
    env = dict(os.environ)
    env.update({k: str(v) for k, v in extra.items()})
    return env


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _lscpu() -> dict[str, str]:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return {}
    d = {}
    for line in out.splitlines():
        if ":" in line:
            k, v = line.split(":", 1)
            d[k.strip()] = v.strip()
    return d


def machine() -> dict:
    """What the figures were measured on."""
    import numba
    import scipy

    ls = _lscpu()
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    mem = None
    try:
        import psutil

        mem = round(psutil.virtual_memory().total / 2**30, 1)
    except ImportError:
        pass
    return {
        "cpu_model": cpu_model(),
        "cpu_family_model": f"{ls.get('CPU family', '?')}/{ls.get('Model', '?')}",
        "cores": cores,
        "threads_per_core": ls.get("Thread(s) per core"),
        "l2": ls.get("L2 cache"),
        "l3": ls.get("L3 cache"),
        "hypervisor": ls.get("Hypervisor vendor"),
        "memory_gib": mem,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "platform": platform.platform(),
        "git": git_revision(),
    }


def git_revision() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                             capture_output=True, text=True, timeout=10).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev + ("+dirty" if dirty.strip() else "")


def load() -> list[float]:
    """1, 5 and 15 minute load averages (other work on the machine inflates timings)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def portable(arg: str) -> str:
    """``arg`` as a command anyone can type from the repository root: no machine's paths.

    An interpreter becomes ``python``, a path inside the repository becomes
    relative to its root, and any other absolute path ``<its name>``.
    """
    interpreter = re.fullmatch(r"python[0-9.]*", os.path.basename(arg))
    if arg == sys.executable or (os.path.isabs(arg) and interpreter):
        return "python"
    if os.path.isabs(arg) or os.path.exists(arg):
        full = Path(os.path.abspath(arg))
        if full == ROOT or ROOT in full.parents:
            return os.path.relpath(full, ROOT)
        if os.path.isabs(arg):
            return f"<{full.name}>"
    return arg


def _quote(arg: str) -> str:
    return shlex.quote(arg) if not arg or re.search(r"[\s'\"\\;&|]", arg) else arg


def display(cmd) -> str:
    """A child's command line (a list of arguments) for the records, with :func:`portable`."""
    return " ".join(_quote(portable(str(a))) for a in cmd)


def scrub(text: str) -> str:
    """``text`` (a child's output) with the interpreter's and the repository's paths removed."""
    return text.replace(sys.executable, "python").replace(str(ROOT) + os.sep, "")


def command() -> str:
    """The command line that is running, as one would type it at the repository root."""
    return "python " + display(sys.argv)


def summary(values, unit_scale: float = 1.0) -> dict:
    """median, mean, p90, p99, p99.9, max, min and n of ``values`` (times ``unit_scale``)."""
    v = np.asarray(values, dtype=np.float64) * unit_scale
    if v.size == 0:
        return {"n": 0}
    q = np.percentile(v, [50, 90, 99, 99.9])
    return {
        "n": int(v.size),
        "median": float(q[0]),
        "mean": float(v.mean()),
        "p90": float(q[1]),
        "p99": float(q[2]),
        "p99_9": float(q[3]),
        "max": float(v.max()),
        "min": float(v.min()),
    }


def write(name: str, data: dict, started: float, load_before) -> Path:
    """Write ``benchmarks/results/<name>.json`` with provenance."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    doc = {
        "benchmark": name,
        "command": command(),
        "started": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(started)),
        "seconds": round(time.time() - started, 2),
        "load_before": load_before,
        "load_after": load(),
        "machine": machine(),
        **data,
    }
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(doc, indent=1, default=_jsonable) + "\n")
    print(f"wrote {portable(str(path))}", file=sys.stderr)
    return path


def read(name: str) -> dict | None:
    path = RESULTS / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def _jsonable(x):
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)


def _git(*args, cwd=ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True,
                          timeout=60).stdout.strip()  # fmt: skip


def is_repository(spec: str) -> bool:
    """Whether ``spec`` names this repository's own tree (``.``, its root, or nothing)."""
    return not spec or (os.path.isdir(spec) and Path(spec).resolve() == ROOT)


def describe_source(spec: str, parts=("src",)) -> str:
    """A portable name of a source: its git revision, ``+dirty`` if its ``parts`` have changes.

    ``spec`` as in :func:`copy_source`; only the parts that are copied count.
    """
    if is_repository(spec) or os.path.isdir(spec):
        where = ROOT if is_repository(spec) else Path(spec)
        try:
            rev = _git("rev-parse", "--short", "HEAD", cwd=where)
            dirty = _git("status", "--porcelain", "--untracked-files=no", "--", *parts, cwd=where)
        except (OSError, subprocess.SubprocessError):
            return f"<{where.name}>"
        return rev + ("+dirty" if dirty else "")
    return _git("rev-parse", "--short", spec)


IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", ".numba_cache", "results", "results-*")


def copy_source(spec: str, where: Path, parts=("src", "benchmarks")) -> Path:
    """A private copy of the ``parts`` of a source tree in ``where`` (created); returns ``where``.

    ``spec`` is a directory holding ``src/`` (this repository, or another
    checkout, left untouched: nothing is ever written into it) or a git
    revision of this repository (exported with ``git archive``). Caches,
    bytecode and results are not copied, so both sides of a comparison start
    alike.
    """
    where = Path(where)
    where.mkdir(parents=True, exist_ok=True)
    if is_repository(spec) or os.path.isdir(spec):
        src_root = ROOT if is_repository(spec) else Path(spec)
        for part in parts:
            if (src_root / part).is_dir():
                shutil.copytree(src_root / part, where / part, ignore=IGNORE)
    else:
        rev = _git("rev-parse", "--verify", f"{spec}^{{commit}}")
        present = [p for p in parts if _git("ls-tree", "--name-only", rev, p)]
        tar = subprocess.run(["git", "archive", "--format=tar", rev, *present], cwd=ROOT,
                             capture_output=True, check=True, timeout=120).stdout  # fmt: skip
        subprocess.run(["tar", "-x", "-C", str(where)], input=tar, check=True, timeout=120)
    if not (where / "src" / "ctograph").is_dir():
        raise FileNotFoundError(f"{spec}: no src/ctograph in it")
    return where


def compile_bytecode(tree: Path) -> None:
    """Compile the bytecode of a copied tree (as an installed package has it), untimed."""
    dirs = [str(Path(tree) / d) for d in ("src", "benchmarks") if (Path(tree) / d).is_dir()]
    subprocess.run([sys.executable, "-m", "compileall", "-q", *dirs], check=True,
                   capture_output=True, timeout=600)  # fmt: skip


def child_env(tree: Path, cache: Path, **extra) -> dict[str, str]:
    """Environment of a child Python running the package of ``tree``: nothing of this tree.

    ``PYTHONPATH`` is ``tree/src`` alone and numba compiles into ``cache``.
    """
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR", "CTOGRAPH_BENCH_RESULTS")}  # fmt: skip
    env.update(PYTHONPATH=str(Path(tree) / "src"), NUMBA_CACHE_DIR=str(cache))
    env.update({k: str(v) for k, v in extra.items()})
    return env


def cpu_seconds(fn, *args, **kwargs):
    """(result, wall seconds, CPU seconds of this process) of one call."""
    c0 = time.process_time()
    w0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - w0, time.process_time() - c0


def fit_power(x, y, tail: int | None = None) -> dict:
    """Least-squares fit of ``y = a * x**b`` in log-log over the last ``tail`` points."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = (x > 0) & (y > 0)
    x, y = x[keep], y[keep]
    if tail is not None:
        x, y = x[-tail:], y[-tail:]
    if x.size < 2:
        return {"exponent": float("nan"), "coefficient": float("nan"), "points": int(x.size)}
    b, log_a = np.polyfit(np.log(x), np.log(y), 1)
    return {"exponent": float(b), "coefficient": float(np.exp(log_a)), "points": int(x.size)}


def quiet_enough(threshold: float | None = None) -> bool:
    """Whether the 1-minute load is below ``threshold`` (default: the number of cores)."""
    la = load()
    if not la:
        return True
    limit = threshold if threshold is not None else (os.cpu_count() or 1)
    return la[0] < limit


def add_set_option(parser) -> None:
    """``--set KEY=VALUE`` (repeatable): changes to the base configuration; see :func:`settings`."""
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a change to the base configuration (repeatable)")  # fmt: skip


def settings(items) -> dict:
    """``KEY=VALUE`` strings as a dict; a VALUE that is JSON (a number, true) is decoded."""
    out = {}
    for item in items:
        key, _, text = item.partition("=")
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out
