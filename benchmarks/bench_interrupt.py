"""How fast Ctrl-C stops a long compiled run: SIGINT to exit, in wall and CPU time.

The kernels are compiled first (so SIGINT hits the run, not the compiler).
Each trial starts ``ctograph run`` on a world big enough to take about a
minute (``hold``, 100,000 targets, 100,000 steps), waits until the run itself
burns CPU, sends SIGINT, and times the exit. The command is expected to exit
with status 130 and the line ``ctograph: interrupted``; a trial that does not
is reported as failed, not dropped.

Usage::

    python benchmarks/bench_interrupt.py [--trials 5]
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _common

COMMAND = ["-m", "ctograph", "run", "-a", "hold", "--targets", "100000", "--steps", "100000"]


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a live process (0 once it is gone)."""
    import os

    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def trial(busy_seconds: float) -> dict:
    """One run interrupted after ``busy_seconds`` of its CPU time; its exit timed."""
    with tempfile.TemporaryDirectory() as folder:
        # a shell's background job ignores SIGINT, and its children inherit that: the run
        # gets Ctrl-C's default disposition back, as in a terminal
        p = subprocess.Popen([sys.executable, *COMMAND], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=folder,
                             env=_common.subprocess_env(), preexec_fn=_default_sigint)  # fmt: skip
        deadline = time.monotonic() + 300
        while p.poll() is None and time.monotonic() < deadline:
            if _cpu_seconds(p.pid) >= busy_seconds:
                break
            time.sleep(0.05)
        sent = time.monotonic()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        wall = time.monotonic() - sent
        written = sorted(x.name for x in Path(folder).iterdir())
    ok = p.returncode == 130 and "interrupted" in err and not written
    return {"exit_seconds": round(wall, 4), "status": p.returncode, "ok": ok}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=5)
    p.add_argument("--busy", type=float, default=4.0, help="CPU seconds before the SIGINT")
    args = p.parse_args(argv)
    _common.setup_env()
    started, load_before = time.time(), _common.load()
    warm = [sys.executable, *COMMAND[:-1], "10"]  # compile once, so the trials interrupt runs
    subprocess.run(warm, check=True, capture_output=True, env=_common.subprocess_env())
    trials = [trial(args.busy) for _ in range(args.trials)]
    for t in trials:
        print(f"exit after SIGINT: {t['exit_seconds'] * 1e3:7.1f} ms  status {t['status']}")
    exits = [t["exit_seconds"] for t in trials if t["ok"]]
    _common.write("interrupt", {
        "run": "python " + " ".join(COMMAND),
        "busy_seconds": args.busy,
        "trials": trials,
        "failed": sum(not t["ok"] for t in trials),
        "exit_seconds": _common.summary(exits),
    }, started, load_before)  # fmt: skip
    return 0 if all(t["ok"] for t in trials) else 1


if __name__ == "__main__":
    sys.exit(main())
