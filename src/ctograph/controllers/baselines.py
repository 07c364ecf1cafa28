"""Two reference controllers: ``hold`` and ``random``."""

from ctograph._kernels import dispatch
from ctograph.controllers.base import register
from ctograph.controllers.compiled import CompiledController


@register
class Hold(CompiledController):
    """Observers never move: each destination is the observer's own position."""

    name = "hold"
    summary = "observers never move"
    kernel_id = dispatch.HOLD


@register
class RandomWaypoint(CompiledController):
    """Each observer heads to a uniform random point of the field, a new one every update."""

    name = "random"
    summary = "each observer heads to a new uniform random point at every update"
    kernel_id = dispatch.RANDOM
