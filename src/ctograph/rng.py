"""Random streams of one run (docs/model.md §7).

One integer seed fixes a run. ``numpy.random.SeedSequence(seed).spawn(5)``
gives five independent children, in this order: graph, initial positions,
target branch choices, update losses, controller. The first two are used as
ordinary NumPy generators (they run once per run); the last three become
64-bit keys of the counter-based generator used inside the compiled loop, so
that every draw is a pure function of (key, counters).
"""

from dataclasses import dataclass

import numpy as np

STREAM_NAMES = ("graph", "init", "branches", "losses", "controller")


@dataclass(frozen=True)
class Streams:
    """The independent random streams of one run.

    Attributes
    ----------
    graph, init : numpy.random.Generator
        For drawing the road graph and the initial positions.
    branches_key, losses_key, controller_key : int
        uint64 keys of the counter-based streams for target branch choices,
        lossy update draws, and the controller's own draws.
    controller_seed : numpy.random.SeedSequence
        The controller stream, for user-written controllers that want a
        ``numpy.random.Generator`` (``numpy.random.default_rng(controller_seed)``).
    """

    graph: np.random.Generator
    init: np.random.Generator
    branches_key: int
    losses_key: int
    controller_key: int
    controller_seed: np.random.SeedSequence


def _key(seed_sequence: np.random.SeedSequence) -> int:
    return int(seed_sequence.generate_state(1, dtype=np.uint64)[0])


def streams(seed: int) -> Streams:
    """Spawn the streams of a run from its integer ``seed`` (>= 0)."""
    graph, init, branches, losses, controller = np.random.SeedSequence(seed).spawn(
        len(STREAM_NAMES)
    )
    return Streams(
        graph=np.random.default_rng(graph),
        init=np.random.default_rng(init),
        branches_key=_key(branches),
        losses_key=_key(losses),
        controller_key=_key(controller),
        controller_seed=controller,
    )
