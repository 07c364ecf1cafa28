"""Renderers of docs/traffic.md: the traffic comparison (rho and prediction quality).

Each renderer reads ``benchmarks/results/*.json`` through ``_common.read`` and
returns the Markdown between its ``<!-- begin:NAME -->`` and ``<!-- end:NAME
-->`` markers; :data:`SECTIONS` is merged into ``docs.DOCUMENTS``.
"""

from __future__ import annotations

#: marker name -> renderer, for docs/traffic.md
SECTIONS: dict = {}
