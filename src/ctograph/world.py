"""A World: a Scenario and a seed made concrete (docs/model.md §1-§3 and §7).

The world holds the road graph, the initial observer and target states and
the random streams. It does not depend on the controller, so every
controller run with the same seed sees the same graph, the same start and
the same target trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ctograph import graph as graphs
from ctograph import roads, targets
from ctograph.config import Scenario
from ctograph.rng import Streams, streams


def build_graph(scenario: Scenario, rng: np.random.Generator) -> graphs.RoadGraph:
    """The road graph of a scenario: drawn (``delaunay``), given, or loaded from its source.

    A map is loaded through :func:`ctograph.roads.load` (cached by content) and
    must still be the one the scenario was validated with: its digest is
    checked against ``scenario.graph_digest``.
    """
    if scenario.graph == "delaunay":
        return graphs.delaunay(scenario.n_vertices, scenario.width, scenario.height, rng)
    if isinstance(scenario.graph, graphs.RoadGraph):
        return scenario.graph
    digest = roads.source_digest(scenario.graph)
    if digest != scenario.graph_digest:
        raise graphs.GraphError(
            f"graph={scenario.graph!r}: the file changed since this scenario was made "
            f"(sha256 {digest[:12]}..., expected {scenario.graph_digest[:12]}...); "
            "build the scenario again to use the new file"
        )
    fit = (scenario.width, scenario.height) if scenario.fit_field else None
    graph = roads.load(scenario.graph, fit)
    if not fit and graph.extent != (scenario.width, scenario.height):
        raise graphs.GraphError(
            f"graph={scenario.graph!r}: its field is {graph.extent[0]:.6g} x "
            f"{graph.extent[1]:.6g} m, the scenario says {scenario.width:.6g} x "
            f"{scenario.height:.6g}; build the scenario again"
        )
    return graph


@dataclass(frozen=True, eq=False)
class World:
    """Everything fixed by ``(scenario, seed)`` before the first step.

    Attributes
    ----------
    scenario : Scenario
    seed : int
    graph : RoadGraph
    observers : ndarray of shape (N, 2)
        Initial observer positions, uniform in the field (read-only).
    targets : TargetState
        Initial target edge states, uniform on the graph (copy before mutating).
    streams : Streams
    """

    scenario: Scenario
    seed: int
    graph: graphs.RoadGraph
    observers: np.ndarray
    targets: targets.TargetState
    streams: Streams

    @classmethod
    def build(cls, scenario: Scenario, seed: int) -> World:
        """Draw the world of ``(scenario, seed)``; ``seed`` is an integer >= 0."""
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            from ctograph.constraints import ConfigError

            raise ConfigError(f"seed={seed!r}: must be an integer >= 0")
        s = streams(int(seed))
        g = build_graph(scenario, s.graph)
        target_state = targets.place(g, scenario.n_targets, s.init)
        observers = s.init.uniform(
            (0.0, 0.0), (scenario.width, scenario.height), size=(scenario.n_observers, 2)
        )
        observers.setflags(write=False)
        return cls(scenario, int(seed), g, observers, target_state, s)

    @cached_property
    def pace(self) -> np.ndarray | None:
        """Per CSR slot, the share of RV trips drive at (``Traffic.pace``, (2E,), read-only),
        when ``road_speeds = "map"`` and the motion is ``trips``; else None."""
        s = self.scenario
        if s.road_speeds != "map" or s.target_motion != "trips":
            return None
        if not self.graph.has_speeds:
            raise graphs.GraphError(
                f"graph={s.graph!r}: road_speeds='map' but the graph states no road speeds"
            )
        from ctograph.traffic import slot_pace

        pace = slot_pace(self.graph, s.seconds_per_step, s.target_speed)
        pace.setflags(write=False)
        return pace

    @cached_property
    def routes(self) -> np.ndarray:
        """The graph's shortest-path table ``hop[d, v]`` (V, V) int32, built once per world
        (:func:`ctograph.traffic.route_table`, by travel time where :attr:`pace` is set;
        read-only)."""
        from ctograph.traffic import route_table

        hop = route_table(self.graph, self.pace)
        hop.setflags(write=False)
        return hop
