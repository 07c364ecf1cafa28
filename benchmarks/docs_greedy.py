"""Renderers of docs/performance.md: the sections of ``greedy-predictive`` (speed, stages).

Each renderer reads ``benchmarks/results/*.json`` through ``_common.read`` and
returns the Markdown between its ``<!-- begin:NAME -->`` and ``<!-- end:NAME
-->`` markers; :data:`SECTIONS` is merged into ``docs.DOCUMENTS``.
"""

from __future__ import annotations

#: marker name -> renderer, for docs/performance.md
SECTIONS: dict = {}
