"""Formatting shared by the renderers of ``benchmarks/docs.py`` and its section modules."""

from __future__ import annotations

import _common


def _load(d) -> str:
    return f"load average {d['load_before']} -> {d['load_after']}"


def _prov(d) -> str:
    """The provenance line of a result: command, start, load before -> after, git revision."""
    cmd = _common.scrub(d["command"])
    return f"_`{cmd}`, {d['started']}, {_load(d)}, git {d['machine']['git']}._"


def _missing(command: str) -> str:
    return f"_(no results yet: run `{command}`)_"


def _dur(seconds: float) -> str:
    """A duration in s (from 1 s, 2 decimals), else ms (from 10 ms, no decimal, else one)."""
    if seconds >= 1.0:
        return f"{seconds:.2f} s"
    ms = seconds * 1e3
    return f"{ms:.0f} ms" if ms >= 10 else f"{ms:.1f} ms"


def _stats(s: dict, fmt=_dur, keys=("median", "min", "max")) -> list[str]:
    """The ``keys`` of a :func:`_common.summary`, each formatted by ``fmt``."""
    return [fmt(s[k]) for k in keys]


def _rate(x: float) -> str:
    """A rate: three significant digits from 1,000 on (``152,000``), else an integer."""
    if x >= 1000:
        digits = len(str(int(x))) - 3
        return f"{round(x, -digits):,.0f}"
    return f"{x:.0f}"


def _pct(share: float) -> str:
    return f"{100 * share:.0f} %"


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _ms(s: dict) -> str:
    """Median and range of a timing summary (seconds), in ms or s."""
    if s["median"] >= 1.0:
        return f"{s['median']:.2f} s ({s['min']:.2f}-{s['max']:.2f})"
    return f"{s['median'] * 1e3:.1f} ms ({s['min'] * 1e3:.1f}-{s['max'] * 1e3:.1f})"


def _us(us: float) -> str:
    """A duration given in microseconds: s from 1 s, ms from 1 ms, else us (3 digits or so)."""
    if us >= 1e6:
        return f"{us / 1e6:.2f} s"
    if us >= 1e3:
        return f"{us / 1e3:.0f} ms" if us >= 1e4 else f"{us / 1e3:.1f} ms"
    return f"{us:.0f} us" if us >= 10 else f"{us:.1f} us"


def _changes(changes: dict) -> str:
    """The world of a run: the base configuration, or it with the ``--set`` changes."""
    if not changes:
        return "base configuration (docs/model.md §8)"
    sets = ", ".join(f"{k} = {v:,}" if isinstance(v, int) else f"{k} = {v}"
                     for k, v in changes.items())  # fmt: skip
    return f"base configuration (docs/model.md §8) with {sets}"
