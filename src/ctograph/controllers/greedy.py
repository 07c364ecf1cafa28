"""``greedy-predictive``: receding-horizon greedy on the expected coverage of predicted targets.

At every update the planner looks H steps ahead. It takes each target's exact
graph prediction (:mod:`ctograph.prediction`) at a few sample times of that
horizon; for each observer and each *move* (track a target or a close pair of
targets, go to a fixed point, stay, keep its destination) it works out what
the observer would see on the way, flying at full speed; it gives every
observer one move, greedily on the expected number of target-steps observed,
and improves the choice by local search. Observers that already cover well
keep their place because staying on their targets is one of their moves and
wins whenever moving costs more than it brings. An observer that no move helps
heads for the most uncovered predicted mass. See
:mod:`ctograph._kernels.greedy` for the exact rules and ``docs/planner.md`` for
the design and the measured ablation.

:func:`plan_greedy_np` is the readable NumPy twin of
``_kernels.greedy.plan_greedy_nb``: bit-identical destinations, because every
score is an integer sum and every coordinate the same floating-point
expression.
"""

from __future__ import annotations

import math

import numpy as np

from ctograph._kernels import greedy as K
from ctograph.constraints import Boolean, ConfigError, Interval, Options
from ctograph.controllers.base import Param, register
from ctograph.controllers.compiled import CompiledController
from ctograph.prediction import (
    PREDICTORS,
    default_limits,
    effective_kind_np,
    empty_predicted,
    predict_turns_np,
)

__all__ = ["GreedyPredictive", "plan_greedy_np", "plan_points_np", "schedule"]

#: Longest horizon H, steps: the prediction's work grows with it.
MAX_HORIZON = 100_000
_HORIZON_WHY = "the prediction's work grows with the horizon"

_IDLE = {"keep": K.KEEP, "stay": K.STAY, "seek": K.SEEK}


def schedule(horizon, n_samples, period, discount=1.0):
    """Sample blocks of the horizon, and the block each update window aims at.

    Steps 1 .. ``horizon`` are cut into ``n = min(n_samples, horizon)`` blocks
    of consecutive steps of equal length (``K.SPACING``): block b ends at step
    ``(b + 1) * horizon // n``. A block stands for its middle step and weighs
    ``sum of discount ** (i - 1)`` over its steps i (``K.TAIL_WEIGHT``: no
    other factor after the first update period), in units of ``1 /
    WEIGHT_QUANT`` (rounded). Window w (steps ``w P + 1 .. (w + 1) P``) aims at
    step ``w P + max(1, round(K.AIM * P))``, the window's last step, that is at
    the block whose step is nearest (the earlier among equals).

    Parameters
    ----------
    horizon : int
        H, steps, >= 1.
    n_samples : int
        Blocks wanted, >= 1.
    period : int
        P, the update period, steps, >= 1.
    discount : float, default 1.0
        Factor per step, in (0, 1] (the ``discount`` of :class:`GreedyPredictive`).

    Returns
    -------
    steps, weights : ndarray of shape (n,), int64
        Representative step and integer weight of each block.
    window_blocks : ndarray of shape (ceil(steps[-1] / P),), int64
        Block each window aims at.

    Examples
    --------
    >>> steps, weights, windows = schedule(24, 6, 4)
    >>> steps.tolist(), windows.tolist()
    ([2, 6, 10, 14, 18, 22], [0, 1, 2, 3, 4, 5])
    """
    n = min(n_samples, horizon)
    steps, weights = [], []
    lo = 1
    for b in range(n):
        end = ((b + 1) * horizon) // n  # n <= horizon: every block has at least one step
        w = sum(discount ** (i - 1) for i in range(lo, end + 1))
        steps.append((lo + end) // 2)
        weights.append(int(round(K.WEIGHT_QUANT * w)))
        lo = end + 1
    steps = np.array(steps, np.int64)
    n_windows = -(-int(steps[-1]) // period)
    offset = max(1, int(round(K.AIM * period)))
    aims = np.arange(n_windows) * period + offset
    window_blocks = np.abs(aims[:, None] - steps[None, :]).argmin(axis=1).astype(np.int64)
    return steps, np.array(weights, np.int64), window_blocks


@register
class GreedyPredictive(CompiledController):
    """Greedy expected coverage of the predicted targets over a receding horizon.

    The parameters come in four groups, in this order: the horizon and how it
    is sampled (``horizon``, ``horizon_scale``, ``discount``, ``n_samples``,
    ``max_paths``, ``max_expansions``), the moves considered (``track``, ``pairs``,
    ``max_moves``), how a move is scored (``travel``, ``commit``) and the
    optimisation (``local_sweeps``, ``swap_sweeps``, ``idle``). Settings whose
    alternatives measured no gain are constants of
    :mod:`ctograph._kernels.greedy` (``TAIL_WEIGHT``, ``SPACING``, ``ANCHOR``,
    ``MAX_PARTNERS``, ``N_TOP``, ``CANDIDATE_TIMES``, ``REACH``,
    ``KEEP_RADIUS``, ``LOOKAHEAD``, ``AIM``, ``STAY_MOVE``, ``STATIC``), each
    with its measured figure; docs/planner.md lists them and the ablation.

    Parameters
    ----------
    horizon : int, default 0
        H, steps looked ahead; 0 = ``max(1, ceil(horizon_scale * SR / v), P)``,
        v the observer speed and P the update period round(1 / UR).
    horizon_scale : float, default 2.0
        Shortest automatic horizon, in units of the time an observer takes to fly
        one SR (30 steps at SR = 15).
    discount : float, default 0.95
        Weight of step i of the horizon: ``discount ** (i - 1)``, in (0, 1]
        (nearer steps count more: the plan will be revised).
    n_samples : int, default 6
        Sample times in the horizon (each stands for a block of equal length).
    max_paths : int, default 16
        Predicted points kept per target and sample time (the most likely).
    max_expansions : int, default -1
        The prediction's expansion budget per target and sample time (docs/model.md
        §6.8): after this many branchings each path is followed along its first
        allowed turns to one point. -1: the default, 2 max(256, 8 max_paths) (512
        at ``max_paths`` 16). The budget binds only where targets pass many
        vertices within the horizon (dense graphs); a smaller one makes those plans
        cheaper (docs/performance.md, the large world).
    track : bool, default True
        Tracking moves: follow a target (or a close pair) window by window,
        aiming at its predicted position at the end of each update window.
    pairs : bool, default True
        Pair anchors and midpoints of targets within 2 SR.
    max_moves : int, default 16
        Tracking and fixed-point moves considered per observer, those whose first
        destination is nearest (0: all); bounds the work per update.
    travel : bool, default True
        Score what an observer sees on the way (False: as if it were there at once).
    commit : float, default 1.0
        Bonus, in expected target-steps, of a move (with a positive gain) that
        keeps to the observer's current destination (heads within
        ``KEEP_RADIUS`` = 0.5 SR of it): against churn.
    local_sweeps : int, default 2
        Sweeps of one-observer local search after the greedy pass.
    swap_sweeps : int, default 2
        Sweeps of two-observer goal swaps after that.
    idle : {"seek", "stay", "keep"}, default "seek"
        What an observer does that no move helps: head to the most uncovered
        predicted mass, stay, or keep its destination.
    predictor : {"uniform", "learned", "oracle"}, default "uniform"
        How predicted targets turn (docs/traffic.md): uniformly (the paper's
        prediction), by the turns the observers have seen (Dirichlet prior),
        or by the true motion model. With ``road_speeds = "map"``, ``learned``
        also learns each road's speed and ``oracle`` knows it (a time-budget
        prediction, docs/model.md §6.8).
    """

    name = "greedy-predictive"
    summary = "greedy expected coverage of the predicted targets over a receding horizon"
    Params = K.GreedyParams
    kernel = K.plan_greedy_nb
    PARAMS = {
        # the horizon and its sampling
        "horizon": Param(
            0,
            Interval(int, 0, MAX_HORIZON, why=_HORIZON_WHY),
            "look-ahead H, steps, >= 0 (0: automatic)",
        ),
        "horizon_scale": Param(
            2.0,
            Interval(float, 0.0, 10_000.0, why="at most 10,000"),
            "shortest automatic horizon, in units of SR / observer speed (steps), >= 0",
        ),
        "discount": Param(
            0.95, Interval(float, 0.0, 1.0, low_open=True), "per-step weight factor, in (0, 1]"
        ),
        "n_samples": Param(
            6, Interval(int, 1, 1000, why="at most 1,000"), "sample times in the horizon, >= 1"
        ),
        "max_paths": Param(
            16,
            Interval(int, 1, 4096, why="scratch grows as samples x M x max_paths"),
            "predicted points per target and time, >= 1",
        ),
        "max_expansions": Param(
            -1,
            Interval(int, -1, 10_000_000, why="at most 10^7"),
            "prediction expansions per target and time before paths go to one point, >= 0 "
            "(-1: 2 max(256, 8 max_paths))",
        ),
        # the moves
        "track": Param(True, Boolean(), "tracking moves (follow a target or a pair)"),
        "pairs": Param(True, Boolean(), "pair anchors and midpoints of targets within 2 SR"),
        "max_moves": Param(
            16,
            Interval(int, 0, 100_000, why="at most 100,000"),
            "tracking and fixed-point moves per observer, nearest first, >= 0 (0: all)",
        ),
        # the scoring
        "travel": Param(True, Boolean(), "score the flight (False: as if already there)"),
        "commit": Param(
            1.0,
            Interval(float, 0.0, 1e6, why="at most 10^6"),
            "bonus of keeping to the current plan, target-steps, >= 0",
        ),
        # the optimisation
        "local_sweeps": Param(
            2, Interval(int, 0, 1000, why="at most 1,000"), "one-observer local search sweeps, >= 0"
        ),
        "swap_sweeps": Param(
            2, Interval(int, 0, 1000, why="at most 1,000"), "two-observer goal swap sweeps, >= 0"
        ),
        "idle": Param(
            "seek",
            Options(tuple(_IDLE)),
            "observer no move helps: 'seek' uncovered mass, 'stay', or 'keep' its destination",
        ),
        # the prediction (docs/traffic.md)
        "predictor": Param(
            "uniform",
            Options(tuple(PREDICTORS)),
            "how predicted targets turn: 'uniform', 'learned' from the turns seen, 'oracle'",
        ),
    }

    def horizon(self, scenario) -> int:
        """H, steps looked ahead (see the ``horizon`` parameter)."""
        p = self.params
        if p["horizon"] > 0:
            return p["horizon"]
        shortest = p["horizon_scale"] * scenario.sensor_range / scenario.observer_speed
        automatic = max(1, scenario.period + K.LOOKAHEAD)
        if shortest > MAX_HORIZON or automatic > MAX_HORIZON:
            raise ConfigError(
                f"greedy-predictive: the automatic horizon max(horizon_scale * SR / v, P) = "
                f"{max(shortest, automatic):.3g} steps is over {MAX_HORIZON:,} ({_HORIZON_WHY}); "
                "give horizon = ... or a smaller horizon_scale (model §6.9)"
            )
        return max(math.ceil(shortest), automatic)

    def memory_bytes(self, scenario) -> int:
        """Per plan: the predicted points (6 arrays of samples x M x max_paths) and the goals
        (anchors and fixed points, 4 arrays of at least M; close pairs are found on a grid,
        so there is no M^2 term: their number is that of the pairs actually within 2 SR)."""
        m = scenario.n_targets
        samples = min(self.params["n_samples"], self.horizon(scenario))
        return 48 * samples * m * self.params["max_paths"] + 32 * m

    @staticmethod
    def twin(params, work, call, key, state, graph, rules, out):
        plan_greedy_np(params, work, call, key, state, graph, rules, out)

    def params_record(self, scenario) -> K.GreedyParams:
        p = self.params
        horizon = self.horizon(scenario)
        period = scenario.period
        steps, weights, window_blocks = schedule(horizon, p["n_samples"], period, p["discount"])
        return K.GreedyParams(
            horizon=float(horizon),
            period=int(period),
            speed=float(scenario.observer_speed),
            steps=steps,
            weights=weights,
            window_blocks=window_blocks,
            max_paths=int(p["max_paths"]),
            max_expansions=int(p["max_expansions"]),
            track=bool(p["track"]),
            pairs=bool(p["pairs"]),
            max_moves=int(p["max_moves"]),
            travel=bool(p["travel"]),
            commit=float(p["commit"]),
            local_sweeps=int(p["local_sweeps"]),
            swap_sweeps=int(p["swap_sweeps"]),
            idle=_IDLE[p["idle"]],
            predictor=PREDICTORS[p["predictor"]],
        )


# --------------------------------------------------------------------------------------
# NumPy twin (readable; the same integers, hence the same destinations, as the kernel).
# collect_points_np, fixed_points_np, anchors_np, plan_points_np and plan_greedy_np have
# their kernels' signatures; the rest are vectorised counterparts of parts of covers_nb,
# greedy_nb, local_search_nb and seek_nb, on dense (move x point) matrices.


def collect_points_np(params, targets, graph, rules, pts, ax, ay, traffic):
    """Twin of ``_kernels.greedy.collect_points_nb``: same arguments, same output."""
    m = targets.prev.shape[0]
    max_paths = params.max_paths
    limits = default_limits(max_paths)
    if params.max_expansions >= 0:
        limits = limits._replace(max_expansions=params.max_expansions)
    rank = np.tile(np.arange(max_paths), m)
    target = np.repeat(np.arange(m), max_paths)
    n = 0
    kind = effective_kind_np(params.predictor, traffic)
    for b, step in enumerate(params.steps):
        pred = empty_predicted(m, max_paths)
        distance = rules.target_speed * step
        predict_turns_np(graph, targets, distance, rules.u_turns, limits, pred, kind, traffic, 0)
        keep = rank < np.repeat(pred.count, max_paths)
        q = np.floor(np.where(keep, pred.prob, 0.0) * K.QUANT + 0.5).astype(np.int64)
        keep &= q > 0
        rows = slice(n, n + int(keep.sum()))
        pts.px[rows] = pred.xy[keep, 0]
        pts.py[rows] = pred.xy[keep, 1]
        pts.pw[rows] = q[keep] * params.weights[b]
        pts.pb[rows] = b
        pts.pj[rows] = target[keep]
        pts.pr[rows] = rank[keep]
        n = rows.stop
        # centroids: np.bincount adds in index order, as the kernel's loop does
        qf = q[keep].astype(np.float64)
        sq = np.bincount(target[keep], qf, minlength=m)
        sx = np.bincount(target[keep], qf * pred.xy[keep, 0], minlength=m)
        sy = np.bincount(target[keep], qf * pred.xy[keep, 1], minlength=m)
        likely = pred.xy[::max_paths]
        with np.errstate(divide="ignore", invalid="ignore"):
            ax[b * m : (b + 1) * m] = np.where(sq == 0.0, likely[:, 0], sx / sq)
            ay[b * m : (b + 1) * m] = np.where(sq == 0.0, likely[:, 1], sy / sq)
    return n


def head_np(pts, n):
    """Twin of ``_kernels.greedy.head_nb``: the first ``n`` points of ``pts`` (views)."""
    return K.Points(*(a[:n] for a in pts))


def fixed_points_np(pts, n_blocks, n_targets, pairs, r2):
    """Twin of ``_kernels.greedy.fixed_points_nb``: same arguments, same output."""
    mid = n_blocks // 2
    top = (pts.pr < K.N_TOP) & (pts.pb == mid)
    fixed = [np.stack([pts.px[top], pts.py[top]], axis=1)]
    if pairs:
        first = np.full(n_targets, -1)
        in_mid = np.flatnonzero(pts.pb == mid)
        for p in in_mid[::-1]:  # the first point of each target wins
            first[pts.pj[p]] = p
        a, b = np.triu_indices(n_targets, 1)
        both = (first[a] >= 0) & (first[b] >= 0)
        pa, pb = first[a[both]], first[b[both]]
        dx = pts.px[pb] - pts.px[pa]
        dy = pts.py[pb] - pts.py[pa]
        close = dx * dx + dy * dy <= 4.0 * r2
        pa, pb = pa[close], pb[close]
        mx = 0.5 * (pts.px[pa] + pts.px[pb])
        my = 0.5 * (pts.py[pa] + pts.py[pb])
        fixed.append(np.stack([mx, my], axis=1))
    fixed = np.concatenate(fixed)
    return fixed[:, 0].copy(), fixed[:, 1].copy()


def anchors_np(ax, ay, n_targets, block, pairs, r2):
    """Twin of ``_kernels.greedy.anchors_nb``: same arguments, same output."""
    a = np.arange(n_targets)
    b = np.full(n_targets, -1)
    if pairs:
        x = ax[block * n_targets : (block + 1) * n_targets]
        y = ay[block * n_targets : (block + 1) * n_targets]
        dx = x[None, :] - x[:, None]
        dy = y[None, :] - y[:, None]
        close = dx * dx + dy * dy <= 4.0 * r2  # [a, b], as the kernel computes it
        pa, pb = np.nonzero(np.triu(close, 1))
        a, b = np.concatenate([a, pa]), np.concatenate([b, pb])
    return a.astype(np.int64), b.astype(np.int64)


def toward_np(origin, goal, travelled):
    """Twin of ``_kernels.greedy._legs_nb``, broadcast over leading axes of (..., 2) points."""
    delta = goal - origin
    d = np.sqrt(delta[..., 0] * delta[..., 0] + delta[..., 1] * delta[..., 1])
    arrived = travelled >= d
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(arrived, 0.0, travelled / d)
    return np.where(arrived[..., None], goal, origin + delta * f[..., None])


def trajectory_np(origins, goals, period, speed, steps, travel):
    """The trajectories of ``covers_nb``: (n_moves, n_blocks, 2) positions.

    ``origins`` (n_moves, 2), ``goals`` (n_moves, n_windows, 2).
    """
    n_windows = goals.shape[1]
    if not travel:
        return np.repeat(goals[:, :1], len(steps), axis=1)
    out = np.empty((origins.shape[0], len(steps), 2))
    start = origins
    w = 0
    for b, step in enumerate(steps):
        while step > (w + 1) * period:
            start = toward_np(start, goals[:, min(w, n_windows - 1)], speed * period)
            w += 1
        out[:, b] = toward_np(start, goals[:, min(w, n_windows - 1)], speed * (step - w * period))
    return out


def move_goals_np(observers, destinations, goals, window_blocks):
    """``move_goals_nb`` for all moves at once: (N, width, n_windows, 2) destinations."""
    n, m = observers.shape[0], goals.n_targets
    idx = window_blocks[None, :] * m  # (1, W)
    a, b = goals.first[:, None], goals.second[:, None]
    single = (b < 0)[..., None]
    bb = np.maximum(b, 0)
    ga = np.stack([goals.ax[idx + a], goals.ay[idx + a]], axis=-1)  # (A, W, 2)
    gb = np.stack([goals.ax[idx + bb], goals.ay[idx + bb]], axis=-1)
    track = np.where(single, ga, 0.5 * (ga + gb))
    fixed = np.stack([goals.cx, goals.cy], axis=1)
    n_windows = window_blocks.shape[0]
    fixed_goals = np.concatenate(
        [np.broadcast_to(fixed, (n,) + fixed.shape), observers[:, None], destinations[:, None]],
        axis=1,
    )  # (N, C + 2, 2)
    fixed_goals = np.repeat(fixed_goals[:, :, None], n_windows, axis=2)
    return np.concatenate([np.broadcast_to(track, (n,) + track.shape), fixed_goals], axis=1)


def considered_np(goals, observers, n_goal, max_moves):
    """``valid`` of ``covers_nb``: which moves are considered, (N * width,) bool.

    ``goals`` (N, width, n_windows, 2) as from :func:`move_goals_np`.
    """
    n, width = goals.shape[:2]
    valid = np.ones((n, width), bool)
    if 0 < max_moves < n_goal:
        delta = goals[:, :n_goal, 0] - observers[:, None]
        d2 = delta[..., 0] * delta[..., 0] + delta[..., 1] * delta[..., 1]
        rank = np.argsort(np.argsort(d2, axis=1, kind="stable"), axis=1, kind="stable")
        valid[:, :n_goal] = rank < max_moves
    return valid.ravel()


def covers_np(goals, observers, valid, travel, speed, period, steps, pts, r2):
    """The cover lists of ``covers_nb`` as a boolean (n_moves, n_points) matrix."""
    n, width = goals.shape[:2]
    origins = np.repeat(observers, width, axis=0)
    traj = trajectory_np(origins, goals.reshape(n * width, -1, 2), period, speed, steps, travel)
    q = traj[:, pts.pb]  # (n_moves, n_points, 2): the observer at each point's block
    dx = pts.px[None] - q[..., 0]
    dy = pts.py[None] - q[..., 1]
    return (dx * dx + dy * dy <= r2) & valid[:, None]


def bonus_np(goals, destinations, keep2, commit):
    """The bonus of ``covers_nb``: (n_moves,) int64."""
    delta = goals[:, :, 0] - destinations[:, None]
    near = delta[..., 0] * delta[..., 0] + delta[..., 1] * delta[..., 1] <= keep2
    return np.where(near, commit, 0).astype(np.int64).ravel()


def with_bonus(gain, bonus):
    """Value of moves: the gain, plus the bonus where the gain is positive."""
    return np.where(gain > 0, gain + bonus, gain)


def greedy_np(cover, valid, bonus, pw, n_obs, width):
    """``greedy_nb`` on the cover matrix: the chosen move column of each observer (-1: none)."""
    chosen = np.full(n_obs, -1)
    covered = np.zeros(cover.shape[1], bool)
    for _ in range(n_obs):
        gain = with_bonus((cover & ~covered) @ pw, bonus)
        free = np.repeat(chosen < 0, width) & valid
        gain = np.where(free, gain, 0)
        best = int(np.argmax(gain))
        if gain[best] <= 0:
            break
        chosen[best // width] = best % width
        covered |= cover[best]
    return chosen


def local_search_np(cover, valid, bonus, pw, n_obs, width, n_goal, sweeps, swaps, chosen):
    """``local_search_nb`` on the cover matrix: improves ``chosen`` in place, returns the
    cover counts."""
    rows = cover.reshape(n_obs, width, -1)
    ok = valid.reshape(n_obs, width)
    extra = bonus.reshape(n_obs, width)
    count = np.zeros(cover.shape[1], np.int64)
    for k in range(n_obs):
        if chosen[k] >= 0:
            count += rows[k, chosen[k]]
    for _ in range(sweeps):
        changed = False
        for k in range(n_obs):
            if chosen[k] >= 0:
                count -= rows[k, chosen[k]]
            free = count == 0
            current = 0
            if chosen[k] >= 0:
                current = int(with_bonus(pw[rows[k, chosen[k]] & free].sum(), extra[k, chosen[k]]))
            gains = np.where(ok[k], with_bonus((rows[k] & free) @ pw, extra[k]), -1)
            best = int(np.argmax(gains))
            if gains[best] > current:
                chosen[k] = best
                changed = True
            if chosen[k] >= 0:
                count += rows[k, chosen[k]]
        if not changed:
            break

    def pair_value(k1, c1, k2, c2):
        # what (k1, c1) then (k2, c2) add to the other observers' coverage
        first = rows[k1, c1] & (count == 0)
        second = rows[k2, c2] & (count == 0) & ~first
        return int(with_bonus(pw[first].sum(), extra[k1, c1])) + int(
            with_bonus(pw[second].sum(), extra[k2, c2])
        )

    for _ in range(swaps):
        changed = False
        for k1 in range(n_obs):
            for k2 in range(k1 + 1, n_obs):
                c1, c2 = chosen[k1], chosen[k2]
                if min(c1, c2) < 0 or max(c1, c2) >= n_goal or c1 == c2:
                    continue
                if not (ok[k1, c2] and ok[k2, c1]):
                    continue
                count -= rows[k1, c1]
                count -= rows[k2, c2]
                if pair_value(k1, c2, k2, c1) > pair_value(k1, c1, k2, c2):
                    chosen[k1], chosen[k2] = c2, c1
                    changed = True
                count += rows[k1, chosen[k1]]
                count += rows[k2, chosen[k2]]
        if not changed:
            break
    return count


def seek_np(observers, idle, cand, horizon, pts, count, r2, out):
    """``seek_nb`` on dense distances: idle observers head for the most uncovered mass."""
    dx = pts.px[None] - cand[:, 0:1]
    dy = pts.py[None] - cand[:, 1:2]
    near = dx * dx + dy * dy <= r2  # (C, n_points)
    for k in np.flatnonzero(idle):
        value = (near & (count == 0)) @ pts.pw
        delta = cand - observers[k]
        d = np.sqrt(delta[:, 0] * delta[:, 0] + delta[:, 1] * delta[:, 1])
        score = np.where(value > 0, value * horizon / (horizon + d), 0.0)
        if not score.size:
            continue
        best = int(np.argmax(score))
        if score[best] <= 0.0:
            continue
        out[k] = cand[best]
        count[near[best] & (count == 0)] = 1


def plan_points_np(params, observers, destinations, pts, ax, ay, n_targets, rules, out):
    """Twin of ``_kernels.greedy.plan_points_nb``: same arguments, same output."""
    n_blocks = params.steps.shape[0]
    window_blocks = params.window_blocks
    n, m = observers.shape[0], n_targets
    sensor_range = rules.sensor_range
    r2 = sensor_range * sensor_range

    cx, cy = fixed_points_np(pts, n_blocks, m, params.pairs, r2)
    first, second = np.empty(0, np.int64), np.empty(0, np.int64)
    if params.track:
        first, second = anchors_np(ax, ay, m, window_blocks[0], params.pairs, r2)
    n_anchor, n_fixed = first.shape[0], cx.shape[0]
    goals = K.Goals(ax, ay, m, first, second, cx, cy)
    fixed = np.stack([goals.cx, goals.cy], axis=1)
    moves = move_goals_np(observers, destinations, goals, window_blocks)
    n_goal = n_anchor + n_fixed
    valid = considered_np(moves, observers, n_goal, params.max_moves)
    cover = covers_np(
        moves, observers, valid, params.travel, params.speed, params.period, params.steps, pts,
        r2,
    )  # fmt: skip
    keep = K.KEEP_RADIUS * sensor_range
    commit = int(math.floor(params.commit * K.QUANT * K.WEIGHT_QUANT + 0.5))
    bonus = bonus_np(moves, destinations, keep * keep, commit)
    width = n_goal + 2
    pw = pts.pw
    chosen = greedy_np(cover, valid, bonus, pw, n, width)
    count = local_search_np(
        cover, valid, bonus, pw, n, width, n_goal, params.local_sweeps, params.swap_sweeps, chosen
    )
    rows = cover.reshape(n, width, -1)
    idle_rule = params.idle
    fallback = observers if idle_rule == K.STAY else destinations
    idle = np.zeros(n, bool)
    for k in range(n):
        c = chosen[k]
        if c < 0 or not (rows[k, c] & (count == 1) & (pw > 0)).any():
            idle[k] = True
            if c >= 0:
                count -= rows[k, c]
            out[k] = fallback[k]
        else:
            out[k] = moves[k, c, 0]
    if idle_rule == K.SEEK:
        seek_np(observers, idle, fixed, params.horizon, pts, count, r2, out)


def plan_greedy_np(params, work, call, key, state, graph, rules, out) -> None:
    """NumPy twin of ``_kernels.greedy.plan_greedy_nb``: same arguments, same output."""
    n_blocks = params.steps.shape[0]
    tg = state.targets
    m = tg.prev.shape[0]
    cap = n_blocks * m * params.max_paths
    pts = K.Points(
        np.empty(cap), np.empty(cap), *(np.empty(cap, np.int64) for _ in range(4))
    )  # fmt: skip
    ax, ay = np.empty(n_blocks * m), np.empty(n_blocks * m)
    n = collect_points_np(params, tg, graph, rules, pts, ax, ay, state.traffic)
    plan_points_np(
        params, state.observers, state.destinations, head_np(pts, n), ax, ay, m, rules, out
    )
