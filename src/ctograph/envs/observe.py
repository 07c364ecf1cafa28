"""Spaces, observations and the meaning of actions, for one world or B at once (docs/rl.md).

Every builder here takes arrays with a leading axis of B worlds, so the
single, the vector and the multi-agent environments share one code path.

Positions in observations are divided by the field size, ``(x / W, y / H)``
in [0, 1]; relative offsets by the view's scale (the field size, or the
communication radius R for ``view="radius"``), in [-1, 1]. All observations
are float32.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from ctograph.envs.options import EnvOptions

__all__ = [
    "action_space",
    "agent_action_space",
    "agent_observation_space",
    "agent_observations",
    "central_observation_space",
    "central_observations",
    "destinations",
    "nearest",
    "to_actions",
]

F32 = np.float32


# --------------------------------------------------------------------------- actions
def action_space(opts: EnvOptions) -> spaces.Box:
    """The central command's action: the N observers' destinations, shape (N, 2).

    ``unit`` and ``offset``: float32 in [-1, 1]; ``field``: float64 in
    [0, W] x [0, H], field units.
    """
    s = opts.scenario
    n = s.n_observers
    if opts.actions == "field":
        high = np.tile(np.array([s.width, s.height]), (n, 1))
        return spaces.Box(np.zeros((n, 2)), high, dtype=np.float64)
    return spaces.Box(-1.0, 1.0, shape=(n, 2), dtype=F32)


def agent_action_space(opts: EnvOptions) -> spaces.Box:
    """One observer agent's action: its destination, shape (2,), as :func:`action_space`."""
    s = opts.scenario
    if opts.actions == "field":
        return spaces.Box(np.zeros(2), np.array([s.width, s.height]), dtype=np.float64)
    return spaces.Box(-1.0, 1.0, shape=(2,), dtype=F32)


def _bounds(opts: EnvOptions):
    s = opts.scenario
    if opts.actions == "field":
        return np.zeros(2), np.array([s.width, s.height])
    return -1.0, 1.0


def destinations(actions, observers: np.ndarray, opts: EnvOptions, out=None) -> np.ndarray:
    """The destinations, field units, that actions of shape (B, N, 2) command.

    Actions are clipped to their space first. ``unit``: ``(a + 1) * (W/2, H/2)``;
    ``field``: ``a``; ``offset``: ``observers + a * reach``, reach the distance an
    observer flies in one env step. ``out`` (B, N, 2) float64 receives them if given.
    Non-finite actions raise ``ValueError``.
    """
    a = np.asarray(actions, dtype=np.float64)
    if a.shape != observers.shape:
        raise ValueError(f"actions: shape {a.shape}, expected {observers.shape}")
    if not np.isfinite(a).all():
        raise ValueError("actions: must be finite numbers (no NaN or infinity)")
    lo, hi = _bounds(opts)
    out = np.empty(observers.shape) if out is None else out
    np.clip(a, lo, hi, out=out)
    s = opts.scenario
    if opts.actions == "unit":
        out += 1.0
        out *= np.array([0.5 * s.width, 0.5 * s.height])
    elif opts.actions == "offset":
        out *= opts.reach
        out += observers
    return out


def to_actions(dest: np.ndarray, observers: np.ndarray, opts: EnvOptions) -> np.ndarray:
    """Actions that command destinations ``dest`` (..., N, 2), field units (inverse of
    :func:`destinations`, up to rounding; exact for ``field``).

    ``offset`` keeps the direction: a destination farther than one env step's
    flight is pulled in along the line to it, which the observer flies alike.
    """
    s = opts.scenario
    if opts.actions == "field":
        return np.clip(dest, 0.0, np.array([s.width, s.height]))
    if opts.actions == "unit":
        a = dest / np.array([0.5 * s.width, 0.5 * s.height]) - 1.0
        return np.clip(a, -1.0, 1.0).astype(F32)
    v = (dest - observers) / opts.reach
    big = np.maximum(np.abs(v).max(axis=-1, keepdims=True), 1.0)
    return np.clip(v / big, -1.0, 1.0).astype(F32)


# ------------------------------------------------------------------ nearest points
def nearest(origins, points, k: int, scale, radius: float = np.inf, self_excluded=False):
    """The k nearest points of each origin, as rows ``(dx, dy, seen)``, shape (B, N, k, 3).

    Parameters
    ----------
    origins : ndarray of shape (B, N, 2), float64
        Field units.
    points : ndarray of shape (B, M, 2), float64
        Field units.
    k : int
        Rows per origin; missing points (fewer than k, or farther than
        ``radius``) are rows of zeros.
    scale : array_like of shape (2,)
        ``dx`` and ``dy`` are divided by it.
    radius : float, default inf
        Points farther than this (Euclidean, field units) are not seen.
    self_excluded : bool, default False
        ``points`` are the origins themselves (M = N): origin i does not see point i.

    Returns
    -------
    ndarray of shape (B, N, k, 3), float32
        Nearest first (ties by index); ``seen`` is 1.0 for a seen point, else 0.
    """
    b, n, _ = origins.shape
    m = points.shape[1]
    out = np.zeros((b, n, k, 3), dtype=F32)
    if k == 0 or m == 0:
        return out
    d = points[:, None, :, :] - origins[:, :, None, :]
    d2 = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]
    if self_excluded:
        d2[:, np.arange(n), np.arange(n)] = np.inf
    kk = min(k, m)
    order = np.argsort(d2, axis=-1, kind="stable")[..., :kk]
    near = np.take_along_axis(d, order[..., None], axis=2)
    near_d2 = np.take_along_axis(d2, order, axis=2)
    seen = np.isfinite(near_d2) & (near_d2 <= radius * radius)
    out[..., :kk, :2] = np.where(seen[..., None], near / np.asarray(scale, dtype=float), 0.0)
    out[..., :kk, 2] = seen
    return out


# ------------------------------------------------------------- the central command
def central_observation_space(opts: EnvOptions) -> spaces.Space:
    """What the central command observes (docs/rl.md).

    A ``Dict`` of ``observers`` (N, 2), ``destinations`` (N, 2), ``targets``
    (M, 2), ``time`` (1,) (t / T) and, with ``local=K`` > 0, ``local`` (N, K, 3)
    (each observer's K nearest targets, :func:`nearest`); or all of them
    flattened, in that order, into one Box (``observation="flat"``); or the N
    observer agents' observations, a Box (N, D) (``observation="agents"``,
    :func:`agent_observation_space`).
    """
    if opts.observation == "agents":
        one = agent_observation_space(opts)
        n = opts.scenario.n_observers
        return spaces.Box(np.tile(one.low, (n, 1)), np.tile(one.high, (n, 1)), dtype=F32)
    s = opts.scenario
    n, m, k = s.n_observers, s.n_targets, opts.local
    parts = {
        "observers": spaces.Box(0.0, 1.0, (n, 2), F32),
        "destinations": spaces.Box(0.0, 1.0, (n, 2), F32),
        "targets": spaces.Box(0.0, 1.0, (m, 2), F32),
        "time": spaces.Box(0.0, 1.0, (1,), F32),
    }
    if k:
        parts["local"] = spaces.Box(-1.0, 1.0, (n, k, 3), F32)
    if opts.observation == "dict":
        return spaces.Dict(parts)
    low = np.concatenate([p.low.ravel() for p in parts.values()]).astype(F32)
    high = np.concatenate([p.high.ravel() for p in parts.values()]).astype(F32)
    return spaces.Box(low, high, dtype=F32)


def _unit(xy: np.ndarray, s) -> np.ndarray:
    return (xy / np.array([s.width, s.height])).astype(F32)


def central_observations(opts: EnvOptions, observers, dest, targets, t) -> dict | np.ndarray:
    """The central observations of B worlds (leading axis B; ``t`` (B,) steps done)."""
    if opts.observation == "agents":
        return agent_observations(opts, observers, dest, targets, t)
    s = opts.scenario
    b = observers.shape[0]
    parts = {
        "observers": _unit(observers, s),
        "destinations": _unit(dest, s),
        "targets": _unit(targets, s),
        "time": (np.asarray(t, dtype=np.float64) / s.n_steps).astype(F32).reshape(b, 1),
    }
    if opts.local:
        scale = (s.width, s.height)
        parts["local"] = nearest(observers, targets, opts.local, scale)
    if opts.observation == "dict":
        return parts
    return np.concatenate([p.reshape(b, -1) for p in parts.values()], axis=1)


# ---------------------------------------------------------------- observer agents
def _agent_view(opts: EnvOptions):
    s = opts.scenario
    if opts.view == "all":
        return s.n_targets, s.n_observers - 1, (s.width, s.height), np.inf
    r = opts.comm_radius
    return opts.seen_targets, opts.seen_observers, (r, r), r


def agent_observation_space(opts: EnvOptions) -> spaces.Box:
    """One observer agent's observation: a flat float32 Box (docs/rl.md).

    ``[x/W, y/H, dest_x/W, dest_y/H, t/T]``, then the nearest targets as
    ``(dx, dy, seen)`` rows and then the nearest other observers alike
    (:func:`nearest`): all M targets and N - 1 observers for ``view="all"``
    (offsets over W and H), or the ``seen_targets`` and ``seen_observers``
    nearest within ``comm_radius`` R, padded with zeros (offsets over R).
    """
    kt, ko, _, _ = _agent_view(opts)
    low = np.concatenate([np.zeros(5), np.tile([-1.0, -1.0, 0.0], kt + ko)]).astype(F32)
    high = np.ones(5 + 3 * (kt + ko), dtype=F32)
    return spaces.Box(low, high, dtype=F32)


def agent_observations(opts: EnvOptions, observers, dest, targets, t) -> np.ndarray:
    """Every observer agent's observation in B worlds: shape (B, N, D), float32."""
    s = opts.scenario
    b, n, _ = observers.shape
    kt, ko, scale, radius = _agent_view(opts)
    own = np.empty((b, n, 5), dtype=F32)
    own[..., :2] = _unit(observers, s)
    own[..., 2:4] = _unit(dest, s)
    own[..., 4] = (np.asarray(t, dtype=np.float64) / s.n_steps)[:, None]
    seen_t = nearest(observers, targets, kt, scale, radius)
    seen_o = nearest(observers, observers, ko, scale, radius, self_excluded=True)
    return np.concatenate([own, seen_t.reshape(b, n, -1), seen_o.reshape(b, n, -1)], axis=2)
