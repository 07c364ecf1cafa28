"""A recorded run as one self-contained HTML file that replays it in the browser.

The page holds the run's data (JSON, the per-step arrays as base64) and the
viewer's script (``viewer.js``, plain JavaScript, no library), so it opens
without network access. It plays the run on a canvas: play/pause, speed, a
step slider, toggles for sensor disks, destinations and trails, hover on an
agent for its id and state, and the coverage curve under the map with a
cursor at the current step.

Positions are stored as 16-bit fractions of the field (``x = q / 65535 * W``:
steps of W / 65535, 0.0023 field units for W = 150), so that a run of 1,500
steps and 1,000 targets stays about 20 MB; the counts and the observed
targets are exact.
"""

from __future__ import annotations

import base64
import html
import json
from importlib import resources
from pathlib import Path

import numpy as np

from ctograph.atomic import write_text
from ctograph.result import RunResult
from ctograph.viz.scene import require_recorded

__all__ = ["QUANT", "page", "save_html"]

#: Positions are stored as round(x / W * QUANT) in uint16.
QUANT = 65535


def _packed(a: np.ndarray) -> dict:
    a = np.ascontiguousarray(a)
    dtype = {np.uint8: "uint8", np.uint16: "uint16", np.int32: "int32", np.float32: "float32"}
    return {
        "dtype": dtype[a.dtype.type],
        "shape": list(a.shape),
        "base64": base64.b64encode(a.astype(a.dtype.newbyteorder("<")).tobytes()).decode(),
    }


def quantize(xy: np.ndarray, width: float, height: float) -> np.ndarray:
    """(..., 2) positions, field units, as uint16 fractions of the field (``QUANT`` = 1)."""
    scale = np.array([QUANT / width, QUANT / height])
    return np.rint(np.clip(xy * scale, 0, QUANT)).astype(np.uint16)


def payload(result: RunResult) -> dict:
    """The data the page embeds: metadata, road graph, counts and the per-step arrays."""
    require_recorded(result)
    s = result.scenario
    w, h = s.width, s.height
    data = {
        "meta": {
            "algorithm": result.algorithm, "seed": result.seed, "rho": result.rho,
            "anot": result.anot, "n_steps": int(result.counts.size),
            "n_observers": s.n_observers, "n_targets": s.n_targets, "width": w, "height": h,
            "sensor_range": s.sensor_range, "target_speed": s.target_speed,
            "update_rate": s.update_rate, "scenario": s.to_dict(),
        },
        "vertices": result.graph.xy.tolist(),
        "edges": result.graph.edges.tolist(),
        "counts": result.counts.tolist(),
        "observers": _packed(quantize(result.observers, w, h)),
        "targets": _packed(quantize(result.targets, w, h)),
    }  # fmt: skip
    if result.destinations is not None:
        data["destinations"] = _packed(quantize(result.destinations, w, h))
    if result.observed is not None:
        data["observed"] = _packed(np.minimum(result.observed, 65535).astype(np.uint16))
    if result.target_edges is not None:
        small = result.graph.n_vertices <= 65536
        data["target_edges"] = _packed(result.target_edges.astype(np.uint16 if small else np.int32))
    return data


def _asset(name: str) -> str:
    return resources.files("ctograph.viz").joinpath(name).read_text(encoding="utf-8")


def page(result: RunResult, title: str | None = None) -> str:
    """The viewer page of a recorded run, as HTML text."""
    s = result.scenario
    title = title or (
        f"ctograph replay: {result.algorithm}, seed {result.seed}, "
        f"SR={s.sensor_range:g} RV={s.target_speed:g} UR={s.update_rate:g}"
    )
    # "</" inside a script would end it: JSON allows the escape "<\/"
    data = json.dumps(payload(result), separators=(",", ":")).replace("</", "<\\/")
    script = _asset("viewer.js")
    if "</script" in script.lower():
        raise ValueError("viewer.js may not contain '</script'")
    return (
        _asset("viewer.html")
        .replace("__TITLE__", html.escape(title))
        .replace("__SCRIPT__", script)
        .replace("__DATA__", data)
    )


def save_html(result: RunResult, path, title: str | None = None) -> Path:
    """Write the viewer page of a recorded run to ``path`` (atomically)."""
    return write_text(path, page(result, title))
