"""How much memory a run needs, checked before anything is allocated.

:func:`run_bytes` estimates the memory one run holds: the world (road graph,
start), the run's state, the per-step counts, the trajectories if recorded,
and the controller's scratch (its ``memory_bytes``). :func:`check_memory`
compares an estimate with what the machine has and refuses, with one line
that says how much would be needed and how much there is, before a run or a
sweep allocates anything it cannot hold.
"""

from __future__ import annotations

import os

from ctograph.constraints import ConfigError

__all__ = ["ResourceError", "available_bytes", "check_memory", "human", "run_bytes"]

#: Bytes of state per target: edge state (5 x 8), position (16), the World's copy (40).
TARGET_BYTES = 96
#: Bytes per observer: position, destination, a command, the World's copy (4 x 16).
OBSERVER_BYTES = 64
#: Bytes per road vertex of a Delaunay graph (coordinates, CSR rows, about 6 edge slots).
VERTEX_BYTES = 160


class ResourceError(ConfigError):
    """A run or a sweep would need more memory than the machine has."""


def human(n: float) -> str:
    """``n`` bytes, readable: ``'12.3 GB'``."""
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(n) < 1000 or unit == "PB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n:.1f} PB"  # pragma: no cover


def available_bytes() -> int | None:
    """Memory the machine can give a new allocation now, bytes (None if unknown).

    ``MemAvailable`` of ``/proc/meminfo`` on Linux, else the free physical pages.
    """
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def run_bytes(scenario, controller, record: bool = False) -> dict[str, int]:
    """Estimated memory of one run, bytes, by part (keys say what).

    Parameters
    ----------
    scenario : Scenario
    controller : Controller
        The instance that will run (its ``memory_bytes(scenario)``, if it has one).
    record : bool
        Whether the run is recorded: (T + 1) rows of positions and destinations
        (16 bytes each per observer), and of positions, edge and observer count
        (28 bytes per target).
    """
    s = scenario
    n, m, t = s.n_observers, s.n_targets, s.n_steps
    parts = {
        "world and state": TARGET_BYTES * m + OBSERVER_BYTES * n + VERTEX_BYTES * s.n_vertices,
        "per-step counts": 8 * t,
    }
    if record:
        parts["trajectories"] = (t + 1) * (32 * n + 28 * m)
    memory = getattr(controller, "memory_bytes", None)
    if memory is not None:
        parts["controller scratch"] = int(memory(s))
    return parts


def check_memory(parts: dict[str, int], what: str = "the run", copies: int = 1) -> None:
    """Refuse (``ResourceError``) if ``copies`` x the parts need more than is available."""
    need = copies * sum(parts.values())
    have = available_bytes()
    if have is None or need <= have:
        return
    biggest = max(parts, key=parts.get)
    times = f"{copies} x " if copies > 1 else ""
    raise ResourceError(
        f"{what} would need about {human(need)} of memory ({times}{biggest} "
        f"{human(parts[biggest])}), and this machine has {human(have)} available"
    )
