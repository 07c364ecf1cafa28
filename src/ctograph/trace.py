"""A recorded run as a table of one row per (step, agent), and reading any saved run back.

:func:`write_trace` writes the trace of a recorded run as Parquet or CSV;
:func:`load_run` reads a trace or an ``.npz`` export (:mod:`ctograph.export`)
back into a :class:`~ctograph.result.RunResult` with its trajectories.

Columns of a trace (row ``step = s`` is the state after s steps, s = 0 the start):

========== ======= ================================================================
step       int32   steps done, 0 .. T
kind       string  ``observer`` or ``target``
id         int32   the agent's index, 0 .. N-1 or 0 .. M-1
x, y       float64 position, field units
dest_x,    float64 observers: the destination held (during step s-1), field units;
dest_y             empty for targets
edge       int32   targets: index of the undirected road edge in the metadata's
                   ``edges``; empty for observers
from_vertex int32  targets: the edge's from-vertex u (the target drives u -> v)
to_vertex  int32   targets: the to-vertex v
observed   int32   targets: how many observers have it within SR (0: unobserved;
                   docs/model.md §5); empty for observers
========== ======= ================================================================

Rows come step by step, observers before targets, each by id. The run's
metadata (scenario, controller, seed, per-step counts, the road graph's
vertices and edges) is JSON: in the Parquet schema metadata under the key
``ctograph``, and in a CSV file as its first line, ``# ctograph {...}``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ctograph.atomic import atomic_path
from ctograph.constraints import ConfigError
from ctograph.result import RunResult

__all__ = ["TRACE_SUFFIXES", "StoredController", "TraceError", "load_run", "write_trace"]

#: File name endings a trace may have.
TRACE_SUFFIXES = (".parquet", ".csv")
#: What :func:`load_run` reads.
RUN_SUFFIXES = (".npz", *TRACE_SUFFIXES)
#: Key of the metadata in a Parquet file's schema, and the first word of a CSV file.
META_KEY = "ctograph"
FORMAT = "ctograph-trace"
FORMAT_VERSION = 1

COLUMNS = ("step", "kind", "id", "x", "y", "dest_x", "dest_y", "edge", "from_vertex",
           "to_vertex", "observed")  # fmt: skip


class TraceError(ConfigError):
    """A file is not a run this package can read; the message says what is wrong."""


@dataclass(frozen=True)
class StoredController:
    """A controller named in a saved run that is not installed here (name and parameters)."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)


def run_meta(result: RunResult) -> dict:
    """The run's metadata as a JSON-able dict (scenario, controller, seed, figures)."""
    s = result.scenario
    return {
        "sensor_range": s.sensor_range,
        "target_speed": s.target_speed,
        "width": s.width,
        "height": s.height,
        "steps": s.n_steps,
        "seed": result.seed,
        "algorithm": result.controller.name,
        "params": dict(result.controller.params),
        "rho": result.rho,
        "anot": result.anot,
        "n_plans": result.n_plans,
        "wall_seconds": result.wall_seconds,
        "backend": result.backend,
        "version": result.version,
        "scenario": s.to_dict(),
    }


def _require_recorded(result: RunResult) -> None:
    if not result.recorded or result.destinations is None or result.observed is None:
        raise ValueError("the run was not recorded: simulate(..., record=True)")


def edge_index(graph, edges: np.ndarray) -> np.ndarray:
    """Index in ``graph.edges`` of each (u, v) pair of ``edges`` (..., 2), either direction."""
    n = graph.n_vertices
    lo = np.minimum(edges[..., 0], edges[..., 1]).astype(np.int64)
    hi = np.maximum(edges[..., 0], edges[..., 1]).astype(np.int64)
    keys = graph.edges[:, 0] * n + graph.edges[:, 1]  # sorted: edges are sorted, u < v
    return np.searchsorted(keys, lo * n + hi).astype(np.int32)


def trace_table(result: RunResult):
    """The trace of a recorded run as a ``pyarrow.Table`` (columns: see the module)."""
    import pyarrow as pa

    _require_recorded(result)
    obs, tgt = result.observers, result.targets
    rows, n = obs.shape[:2]
    m = tgt.shape[1]
    per = n + m
    step = np.repeat(np.arange(rows, dtype=np.int32), per)
    ids = np.tile(np.concatenate([np.arange(n), np.arange(m)]).astype(np.int32), rows)
    kind = np.tile(np.concatenate([np.zeros(n, np.int8), np.ones(m, np.int8)]), rows)
    xy = np.concatenate([obs, tgt], axis=1).reshape(-1, 2)
    is_obs = np.tile(np.arange(per) < n, rows)

    def column(obs_part, tgt_part, dtype):
        # one value per row: the observers' part, then the targets', step by step
        return np.concatenate([obs_part, tgt_part], axis=1).reshape(-1).astype(dtype)

    empty_t = np.zeros((rows, m))
    empty_o = np.zeros((rows, n), dtype=np.int32)
    dest, te = result.destinations, result.target_edges
    kinds = pa.DictionaryArray.from_arrays(pa.array(kind), pa.array(["observer", "target"]))

    def of_observers(values):
        return pa.array(column(values, empty_t, np.float64), mask=~is_obs)

    def of_targets(values):
        return pa.array(column(empty_o, values, np.int32), mask=is_obs)

    table = pa.table(
        {
            "step": step,
            "kind": kinds,
            "id": ids,
            "x": xy[:, 0],
            "y": xy[:, 1],
            "dest_x": of_observers(dest[..., 0]),
            "dest_y": of_observers(dest[..., 1]),
            "edge": of_targets(edge_index(result.graph, te)),
            "from_vertex": of_targets(te[..., 0]),
            "to_vertex": of_targets(te[..., 1]),
            "observed": of_targets(result.observed),
        }
    )
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        **run_meta(result),
        "counts": result.counts.tolist(),
        "vertices": result.graph.xy.tolist(),
        "edges": result.graph.edges.tolist(),
    }
    return table.replace_schema_metadata({META_KEY: json.dumps(meta)})


def write_trace(result: RunResult, path, fmt: str | None = None) -> Path:
    """Write the trace of a recorded run to ``path``, atomically.

    Parameters
    ----------
    result : RunResult
        A recorded run.
    path : str or Path
    fmt : {"parquet", "csv"}, optional
        The file's format; by default from ``path``'s ending (``.parquet``, ``.csv``).
    """
    path = Path(path)
    fmt = path.suffix.lower()[1:] if fmt is None else fmt
    if f".{fmt}" not in TRACE_SUFFIXES:
        raise ValueError(f"{path}: a trace is .parquet or .csv (got format {fmt!r})")
    table = trace_table(result)
    with atomic_path(path) as tmp:
        if fmt == "parquet":
            import pyarrow.parquet as pq

            pq.write_table(table, tmp, compression="zstd")
        else:
            import pyarrow.csv as pacsv

            meta = table.schema.metadata[META_KEY.encode()].decode()
            with open(tmp, "wb") as fh:
                fh.write(f"# {META_KEY} {meta}\n".encode())
                pacsv.write_csv(table.replace_schema_metadata(None), fh)
    return path


# ------------------------------------------------------------------------------ reading
def _read_parquet(path: Path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise TraceError(f"{path}: not a readable Parquet file ({exc})") from None
    raw = (table.schema.metadata or {}).get(META_KEY.encode())
    if raw is None:
        raise TraceError(f"{path}: a Parquet file without ctograph trace metadata")
    return table, json.loads(raw)


def _read_csv(path: Path):
    import pyarrow as pa
    import pyarrow.csv as pacsv

    with open(path, "rb") as fh:
        first = fh.readline().decode("utf-8", errors="replace")
        prefix = f"# {META_KEY} "
        if not first.startswith(prefix):
            raise TraceError(f"{path}: a CSV trace starts with a line '# {META_KEY} {{...}}'")
        meta = json.loads(first[len(prefix) :])
        types = {"step": pa.int32(), "kind": pa.string(), "id": pa.int32(), "x": pa.float64(),
                 "y": pa.float64(), "dest_x": pa.float64(), "dest_y": pa.float64(),
                 "edge": pa.int32(), "from_vertex": pa.int32(), "to_vertex": pa.int32(),
                 "observed": pa.int32()}  # fmt: skip
        try:
            table = pacsv.read_csv(fh, convert_options=pacsv.ConvertOptions(column_types=types))
        except pa.ArrowException as exc:
            raise TraceError(f"{path}: not a readable CSV trace ({exc})") from None
    return table, meta


def _scenario(data: dict):
    from ctograph.config import Scenario

    graph = data.get("graph", "delaunay")
    if graph != "delaunay" and not data.get("graph_digest") and not Path(graph).is_file():
        # the run's road file need not exist here: its graph is stored in the file (a
        # scenario with the map's digest is taken as it is, without reading the map)
        plain = {k: v for k, v in data.items() if k not in ("graph", "graph_digest")}
        scenario = Scenario.from_dict(plain, "the run's scenario")
        object.__setattr__(scenario, "graph", graph)
        return scenario
    return Scenario.from_dict(data, "the run's scenario")


def _controller(name: str, params: dict):
    from ctograph.controllers import ControllerSpec

    try:
        return ControllerSpec(name, params)
    except ConfigError:  # a plug-in that is not installed here
        return StoredController(name, dict(params))


def _result(meta: dict, vertices, edges, counts, arrays: dict) -> RunResult:
    from ctograph import metric
    from ctograph.graph import from_edges

    scenario = _scenario(meta["scenario"])
    counts = np.asarray(counts, dtype=np.int64)
    return RunResult(
        scenario=scenario,
        controller=_controller(meta["algorithm"], meta.get("params", {})),
        seed=int(meta["seed"]),
        counts=counts,
        anot=metric.anot(counts),
        rho=metric.rho(counts, scenario.n_targets),
        wall_seconds=float(meta.get("wall_seconds", 0.0)),
        n_plans=int(meta.get("n_plans", -1)),
        backend=str(meta.get("backend", "unknown")),
        version=str(meta.get("version", "unknown")),
        graph=from_edges(np.asarray(vertices, dtype=np.float64), np.asarray(edges)),
        **arrays,
    )


def _column(table, name, dtype):
    col = table.column(name)
    return col.to_numpy(zero_copy_only=False).astype(dtype)


def _from_table(path: Path, table, meta: dict) -> RunResult:
    missing = [c for c in COLUMNS if c not in table.column_names]
    if missing or meta.get("format") != FORMAT:
        what = f"no column {missing[0]!r}" if missing else "not a ctograph trace"
        raise TraceError(f"{path}: {what}")
    s = meta["scenario"]
    n, m = int(s["n_observers"]), int(s["n_targets"])
    step = _column(table, "step", np.int64)
    rows = int(s["n_steps"]) + 1
    kind = table.column("kind").cast("string").to_numpy(zero_copy_only=False)
    ids = _column(table, "id", np.int64)
    is_obs = kind == "observer"
    is_tgt = kind == "target"
    if not (is_obs | is_tgt).all() or is_obs.sum() != rows * n or is_tgt.sum() != rows * m:
        raise TraceError(f"{path}: expected {rows} steps of {n} observers and {m} targets")
    if step.min() < 0 or step.max() >= rows or ids.min() < 0:
        raise TraceError(f"{path}: a step or an id out of range")
    x = _column(table, "x", np.float64)
    y = _column(table, "y", np.float64)
    o_step, o_id = step[is_obs], ids[is_obs]
    t_step, t_id = step[is_tgt], ids[is_tgt]
    if o_id.max(initial=0) >= n or t_id.max(initial=0) >= m:
        raise TraceError(f"{path}: an agent id out of range")
    for st, i, k, what in ((o_step, o_id, n, "observer"), (t_step, t_id, m, "target")):
        if np.unique(st * k + i).size != st.size:
            raise TraceError(f"{path}: a {what} appears twice in one step")

    def grid(values, st, i, width, dtype):
        out = np.zeros((rows, width), dtype=dtype)
        out[st, i] = values
        return out

    observers = np.stack([grid(x[is_obs], o_step, o_id, n, float),
                          grid(y[is_obs], o_step, o_id, n, float)], axis=-1)  # fmt: skip
    targets = np.stack([grid(x[is_tgt], t_step, t_id, m, float),
                        grid(y[is_tgt], t_step, t_id, m, float)], axis=-1)  # fmt: skip
    dest = np.stack(
        [grid(_column(table, c, np.float64)[is_obs], o_step, o_id, n, float)
         for c in ("dest_x", "dest_y")], axis=-1,
    )  # fmt: skip
    edges = np.stack(
        [grid(_column(table, c, np.float64)[is_tgt], t_step, t_id, m, np.int32)
         for c in ("from_vertex", "to_vertex")], axis=-1,
    )  # fmt: skip
    observed = grid(_column(table, "observed", np.float64)[is_tgt], t_step, t_id, m, np.int32)
    arrays = {"observers": observers, "targets": targets, "destinations": dest,
              "observed": observed, "target_edges": edges}  # fmt: skip
    return _result(meta, meta["vertices"], meta["edges"], meta["counts"], arrays)


def _from_npz(path: Path) -> RunResult:
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise TraceError(f"{path}: not a readable .npz file ({exc})") from None
    need = ("vertices", "edges", "observers", "targets", "counts", "meta")
    missing = [k for k in need if k not in data]
    if missing:
        raise TraceError(f"{path}: no array {missing[0]!r} (not a ctograph run)")
    meta = json.loads(str(data["meta"]))
    arrays = {"observers": data["observers"], "targets": data["targets"]}
    for key in ("destinations", "observed", "target_edges"):
        arrays[key] = data.get(key)
    return _result(meta, data["vertices"], data["edges"], data["counts"], arrays)


def load_run(path) -> RunResult:
    """Read a saved run: a trace (``.parquet``, ``.csv``) or an ``.npz`` export.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    RunResult
        With its scenario, controller, seed, per-step counts, road graph and
        trajectories (``observers``, ``targets``; ``destinations``,
        ``observed`` and ``target_edges`` where the file has them). A
        controller not installed here is a :class:`StoredController`.

    Raises
    ------
    TraceError
        The file does not exist, has another ending, or is not a ctograph run.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in RUN_SUFFIXES:
        raise TraceError(f"{path}: a saved run ends in {', '.join(RUN_SUFFIXES)}")
    if not path.is_file():
        raise TraceError(f"{path}: no such file")
    if suffix == ".npz":
        return _from_npz(path)
    table, meta = _read_parquet(path) if suffix == ".parquet" else _read_csv(path)
    return _from_table(path, table, meta)
