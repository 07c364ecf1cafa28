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
from ctograph.constraints import Boolean, Interval, Options
from ctograph.controllers.base import Param, register
from ctograph.controllers.compiled import CompiledController

__all__ = ["GreedyPredictive", "plan_greedy_np", "plan_points_np", "schedule"]

_IDLE = {"keep": K.KEEP, "stay": K.STAY, "seek": K.SEEK}
_ANCHOR = {"centroid": K.CENTROID, "likely": K.LIKELY}
_SPACING = ("uniform", "geometric")


def schedule(horizon, n_samples, period, discount=1.0, tail_weight=1.0, spacing="uniform", aim=1.0):
    """Sample blocks of the horizon, and the block each update window aims at.

    Steps 1 .. ``horizon`` are cut into ``min(n_samples, horizon)`` blocks of
    consecutive steps, of equal length (``uniform``) or growing geometrically
    (``geometric``: block b ends near ``horizon ** ((b + 1) / n)``). A block
    stands for its middle step and weighs ``sum of w(i)`` over its steps, with
    ``w(i) = discount ** (i - 1)``, times ``tail_weight`` after the first
    update period, in units of ``1 / WEIGHT_QUANT`` (rounded). Window w
    (steps ``w P + 1 .. (w + 1) P``) aims at step ``w P + max(1, round(aim P))``,
    that is at the block whose step is nearest (the earlier among equals).

    Parameters
    ----------
    horizon : int
        H, steps, >= 1.
    n_samples : int
        Blocks wanted, >= 1.
    period : int
        P, the update period, steps, >= 1.
    discount, tail_weight, spacing, aim
        As the parameters of :class:`GreedyPredictive`.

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
    ends = []
    prev = 0
    for b in range(n):
        if spacing == "uniform":
            end = ((b + 1) * horizon) // n
        else:
            end = int(round(horizon ** ((b + 1) / n)))
        end = min(max(end, prev + 1), horizon - (n - 1 - b))
        ends.append(end)
        prev = end
    steps, weights = [], []
    lo = 1
    for end in ends:
        w = sum(discount ** (i - 1) * (1.0 if i <= period else tail_weight)
                for i in range(lo, end + 1))  # fmt: skip
        steps.append((lo + end) // 2)
        weights.append(int(round(K.WEIGHT_QUANT * w)))
        lo = end + 1
    steps = np.array(steps, np.int64)
    n_windows = -(-int(steps[-1]) // period)
    offset = max(1, int(round(aim * period)))
    aims = np.arange(n_windows) * period + offset
    window_blocks = np.abs(aims[:, None] - steps[None, :]).argmin(axis=1).astype(np.int64)
    return steps, np.array(weights, np.int64), window_blocks


@register
class GreedyPredictive(CompiledController):
    """Greedy expected coverage of the predicted targets over a receding horizon.

    Parameters
    ----------
    horizon : int, default 0
        H, steps looked ahead; 0 = ``max(ceil(horizon_scale * SR / v), P + lookahead)``,
        v the observer speed and P the update period round(1 / UR).
    horizon_scale : float, default 2.0
        Shortest automatic horizon, in units of the time an observer takes to fly
        one SR (30 steps at SR = 15).
    lookahead : int, default 0
        Steps looked at beyond the next periodic update (automatic horizon).
    discount : float, default 0.95
        Weight of step i of the horizon: ``discount ** (i - 1)`` (nearer steps
        count more: the plan will be revised).
    tail_weight : float, default 1.0
        Extra factor of the steps after the next update.
    n_samples : int, default 6
        Sample times in the horizon (each stands for a block of steps).
    spacing : {"uniform", "geometric"}, default "uniform"
        Blocks of equal length, or growing geometrically.
    max_paths : int, default 16
        Predicted points kept per target and sample time (the most likely).
    track : bool, default True
        Tracking moves: follow a target (or a close pair) window by window.
    anchor : {"centroid", "likely"}, default "centroid"
        Where a tracked target is taken to be: the centroid of its predicted
        points, or its most likely point.
    aim : float, default 1.0
        How far into each update window a tracking move aims, in [0, 1] of P.
    pairs : bool, default True
        Pair anchors and midpoints of targets within 2 SR.
    max_partners : int, default 0
        Pair anchors kept per target: a pair is kept if either target is among
        the other's ``max_partners`` nearest within 2 SR (0: all pairs).
    static : bool, default True
        Fixed-point moves (likely target points, pair midpoints).
    n_top : int, default 1
        Fixed points per target and candidate time (its most likely points).
    candidate_times : int, default 1
        Sample times, spread evenly, whose points are fixed points (0: all).
    stay : bool, default True
        Let an observer stay where it is.
    max_moves : int, default 16
        Tracking and fixed-point moves considered per observer, those whose first
        destination is nearest (0: all); bounds the work per update.
    reach : float, default 0.0
        Only destinations within ``reach * (v * H + SR)`` of the observer are
        considered (0: any distance). Stay and keep always are.
    travel : bool, default True
        Score what an observer sees on the way (False: as if it were there at once).
    commit : float, default 1.0
        Bonus, in expected target-steps, of a move (with a positive gain) that
        keeps to the observer's current destination: against churn.
    keep_radius : float, default 0.5
        A move keeps to the current destination if its own first destination is
        within ``keep_radius * SR`` of it, fraction of SR.
    local_sweeps : int, default 2
        Sweeps of one-observer local search after the greedy pass.
    swap_sweeps : int, default 2
        Sweeps of two-observer goal swaps after that.
    idle : {"seek", "stay", "keep"}, default "seek"
        What an observer does that no move helps: head to the most uncovered
        predicted mass, stay, or keep its destination.
    """

    name = "greedy-predictive"
    summary = "greedy expected coverage of the predicted targets over a receding horizon"
    Params = K.GreedyParams
    kernel = K.plan_greedy_nb
    PARAMS = {
        "horizon": Param(0, Interval(int, 0), "look-ahead H, steps, >= 0 (0: automatic)"),
        "horizon_scale": Param(
            2.0,
            Interval(float, 0.0),
            "shortest automatic horizon, in units of SR / observer speed (steps), >= 0",
        ),
        "lookahead": Param(0, Interval(int, 0), "steps looked at beyond the next update, >= 0"),
        "discount": Param(
            0.95, Interval(float, 0.0, 1.0, low_open=True), "per-step weight factor, in (0, 1]"
        ),
        "tail_weight": Param(
            1.0, Interval(float, 0.0, 1.0), "factor of the steps after the next update, in [0, 1]"
        ),
        "n_samples": Param(6, Interval(int, 1), "sample times in the horizon, >= 1"),
        "spacing": Param("uniform", Options(_SPACING), "sample blocks: 'uniform' or 'geometric'"),
        "max_paths": Param(16, Interval(int, 1), "predicted points per target and time, >= 1"),
        "track": Param(True, Boolean(), "tracking moves (follow a target or a pair)"),
        "anchor": Param(
            "centroid", Options(tuple(_ANCHOR)), "tracked point: 'centroid' or 'likely' point"
        ),
        "aim": Param(
            1.0, Interval(float, 0.0, 1.0), "how far into a window tracking aims, fraction of P"
        ),
        "pairs": Param(True, Boolean(), "pair anchors and midpoints of targets within 2 SR"),
        "max_partners": Param(
            0, Interval(int, 0), "pair anchors per target, nearest first, >= 0 (0: all)"
        ),
        "static": Param(True, Boolean(), "fixed-point moves (target points, pair midpoints)"),
        "n_top": Param(1, Interval(int, 1), "fixed points per target and time, >= 1"),
        "candidate_times": Param(
            1, Interval(int, 0), "sample times whose points are fixed points, >= 0 (0: all)"
        ),
        "stay": Param(True, Boolean(), "an observer may stay where it is"),
        "max_moves": Param(
            16,
            Interval(int, 0),
            "tracking and fixed-point moves per observer, nearest first, >= 0 (0: all)",
        ),
        "reach": Param(
            0.0,
            Interval(float, 0.0),
            "consider only destinations within reach * (v * H + SR) of the observer (0: all)",
        ),
        "travel": Param(True, Boolean(), "score the flight (False: as if already there)"),
        "commit": Param(
            1.0, Interval(float, 0.0), "bonus of keeping to the current plan, target-steps, >= 0"
        ),
        "keep_radius": Param(
            0.5,
            Interval(float, 0.0),
            "a move keeps to the plan if it heads within keep_radius * SR of it, fraction of SR",
        ),
        "local_sweeps": Param(2, Interval(int, 0), "one-observer local search sweeps, >= 0"),
        "swap_sweeps": Param(2, Interval(int, 0), "two-observer goal swap sweeps, >= 0"),
        "idle": Param(
            "seek",
            Options(tuple(_IDLE)),
            "observer no move helps: 'seek' uncovered mass, 'stay', or 'keep' its destination",
        ),
    }

    def horizon(self, scenario) -> int:
        """H, steps looked ahead (see the ``horizon`` parameter)."""
        p = self.params
        if p["horizon"] > 0:
            return p["horizon"]
        shortest = math.ceil(p["horizon_scale"] * scenario.sensor_range / scenario.observer_speed)
        return max(1, shortest, scenario.period + p["lookahead"])

    @staticmethod
    def twin(params, work, call, key, state, graph, rules, out):
        plan_greedy_np(params, state, graph, rules, out)

    def params_record(self, scenario) -> K.GreedyParams:
        p = self.params
        horizon = self.horizon(scenario)
        period = scenario.period
        steps, weights, window_blocks = schedule(
            horizon, p["n_samples"], period, p["discount"], p["tail_weight"], p["spacing"],
            p["aim"],
        )  # fmt: skip
        return K.GreedyParams(
            max_paths=int(p["max_paths"]),
            speed=float(scenario.observer_speed),
            stay=bool(p["stay"]),
            travel=bool(p["travel"]),
            pairs=bool(p["pairs"]),
            local_sweeps=int(p["local_sweeps"]),
            idle=_IDLE[p["idle"]],
            n_top=int(p["n_top"]),
            candidate_times=int(p["candidate_times"]),
            horizon=float(horizon),
            period=int(period),
            anchor=_ANCHOR[p["anchor"]],
            track=bool(p["track"]),
            static=bool(p["static"]),
            commit=float(p["commit"]),
            keep_radius=float(p["keep_radius"]),
            reach=float(p["reach"]),
            max_partners=int(p["max_partners"]),
            max_moves=int(p["max_moves"]),
            swap_sweeps=int(p["swap_sweeps"]),
            steps=steps,
            weights=weights,
            window_blocks=window_blocks,
        )


# --------------------------------------------------------------------------------------
# NumPy twin (readable; the same integers, hence the same destinations, as the kernel)


def collect_points_np(
    xy, indptr, indices, lengths, tprev, tnext, toffset, tlength, target_speed, u_turns,
    steps, weights, max_paths, anchor,
):  # fmt: skip
    """Twin of ``collect_points_nb``.

    Returns
    -------
    pts : dict
        px, py, pw, pb, pj, pr arrays of shape (P,), in (block, target, rank) order.
    ax, ay : ndarray of shape (n_blocks * M,)
        Anchor position of target j at block b, at ``b * M + j``.
    """
    from ctograph.prediction import default_expansions, default_frontier, predict_states_np

    m = tprev.shape[0]
    rows = m * max_paths
    frontier = default_frontier(max_paths)
    parts, ax, ay = [], [], []
    for b, step in enumerate(steps):
        oxy = np.empty((rows, 2))
        oprob = np.empty(rows)
        ocount = np.empty(m, dtype=np.int64)
        predict_states_np(
            xy, indptr, indices, lengths, tprev, tnext, toffset, tlength,
            target_speed * step, u_turns, max_paths, frontier, default_expansions(frontier),
            oxy, oprob, ocount, np.empty(rows, np.int64), np.empty(rows, np.int64),
            np.empty(rows), np.empty(m), np.empty(m, np.bool_),
        )  # fmt: skip
        rank = np.tile(np.arange(max_paths), m)
        target = np.repeat(np.arange(m), max_paths)
        keep = rank < np.repeat(ocount, max_paths)
        q = np.floor(np.where(keep, oprob, 0.0) * K.QUANT + 0.5).astype(np.int64)
        keep &= q > 0
        parts.append(
            dict(
                px=oxy[keep, 0], py=oxy[keep, 1], pw=q[keep] * weights[b],
                pb=np.full(keep.sum(), b, np.int64), pj=target[keep], pr=rank[keep],
            )
        )  # fmt: skip
        # centroids: np.bincount adds in index order, as the kernel's loop does
        qf = q[keep].astype(np.float64)
        sq = np.bincount(target[keep], qf, minlength=m)
        sx = np.bincount(target[keep], qf * oxy[keep, 0], minlength=m)
        sy = np.bincount(target[keep], qf * oxy[keep, 1], minlength=m)
        likely = oxy[::max_paths]
        use_likely = (anchor == K.LIKELY) | (sq == 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ax.append(np.where(use_likely, likely[:, 0], sx / sq))
            ay.append(np.where(use_likely, likely[:, 1], sy / sq))
    pts = {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}
    return pts, np.concatenate(ax), np.concatenate(ay)


def fixed_points_np(pts, n_blocks, n_targets, n_top, n_times, pairs, r2):
    """Twin of ``fixed_points_nb``: the fixed points, shape (C, 2)."""
    if n_times <= 0 or n_times >= n_blocks:
        use = np.ones(n_blocks, bool)
    else:
        use = np.zeros(n_blocks, bool)
        use[((2 * np.arange(n_times) + 1) * n_blocks) // (2 * n_times)] = True
    top = (pts["pr"] < n_top) & use[pts["pb"]]
    out = [np.stack([pts["px"][top], pts["py"][top]], axis=1)]
    if pairs:
        first = np.full(n_targets, -1)
        in_mid = np.flatnonzero(pts["pb"] == n_blocks // 2)
        for p in in_mid[::-1]:  # the first point of each target wins
            first[pts["pj"][p]] = p
        a, b = np.triu_indices(n_targets, 1)
        both = (first[a] >= 0) & (first[b] >= 0)
        pa, pb = first[a[both]], first[b[both]]
        dx = pts["px"][pb] - pts["px"][pa]
        dy = pts["py"][pb] - pts["py"][pa]
        close = dx * dx + dy * dy <= 4.0 * r2
        pa, pb = pa[close], pb[close]
        mx = 0.5 * (pts["px"][pa] + pts["px"][pb])
        my = 0.5 * (pts["py"][pa] + pts["py"][pb])
        out.append(np.stack([mx, my], axis=1))
    return np.concatenate(out)


def anchors_np(ax, ay, n_targets, block, pairs, r2, max_partners=0):
    """Twin of ``anchors_nb``: (first, second) target indices of the anchors."""
    first = [np.arange(n_targets)]
    second = [np.full(n_targets, -1)]
    if pairs:
        x = ax[block * n_targets : (block + 1) * n_targets]
        y = ay[block * n_targets : (block + 1) * n_targets]
        dx = x[None, :] - x[:, None]
        dy = y[None, :] - y[:, None]
        d2 = dx * dx + dy * dy  # d2[a, b], as the kernel computes it
        close = d2 <= 4.0 * r2
        np.fill_diagonal(close, False)
        keep = close.copy()
        if max_partners > 0:
            # rank of b among a's partners: nearer first, then lower index
            key = np.where(close, d2, np.inf)
            order = np.lexsort((np.broadcast_to(np.arange(n_targets), key.shape), key), axis=1)
            rank = np.empty_like(order)
            np.put_along_axis(rank, order, np.arange(n_targets)[None, :].repeat(n_targets, 0), 1)
            near = close & (rank < max_partners)
            keep = near | near.T
        a, b = np.nonzero(np.triu(keep, 1))
        first.append(a)
        second.append(b)
    return np.concatenate(first), np.concatenate(second)


def toward_np(origin, goal, travelled):
    """Twin of ``toward_nb``, broadcast over leading axes of (..., 2) points."""
    delta = goal - origin
    d = np.sqrt(delta[..., 0] * delta[..., 0] + delta[..., 1] * delta[..., 1])
    arrived = travelled >= d
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(arrived, 0.0, travelled / d)
    return np.where(arrived[..., None], goal, origin + delta * f[..., None])


def trajectory_np(origins, goals, period, speed, steps, travel):
    """Twin of the trajectories of ``covers_nb``: (n_moves, n_blocks, 2) positions.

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


def move_goals_np(observers, destinations, ax, ay, first, second, fixed, window_blocks, m):
    """Twin of ``move_goals_nb`` for all moves: (N, width, n_windows, 2) destinations."""
    n = observers.shape[0]
    idx = window_blocks[None, :] * m  # (1, W)
    a, b = first[:, None], second[:, None]
    single = (b < 0)[..., None]
    bb = np.maximum(b, 0)
    ga = np.stack([ax[idx + a], ay[idx + a]], axis=-1)  # (A, W, 2)
    gb = np.stack([ax[idx + bb], ay[idx + bb]], axis=-1)
    track = np.where(single, ga, 0.5 * (ga + gb))
    n_windows = window_blocks.shape[0]
    fixed_goals = np.concatenate(
        [np.broadcast_to(fixed, (n,) + fixed.shape), observers[:, None], destinations[:, None]],
        axis=1,
    )  # (N, C + 2, 2)
    fixed_goals = np.repeat(fixed_goals[:, :, None], n_windows, axis=2)
    return np.concatenate([np.broadcast_to(track, (n,) + track.shape), fixed_goals], axis=1)


def considered_np(goals, observers, n_anchor, n_fixed, static, stay, reach2, max_moves):
    """Twin of ``valid`` of ``covers_nb``: which moves are considered, (N * width,) bool."""
    n, width = goals.shape[:2]
    n_goal = n_anchor + n_fixed
    delta = goals[:, :n_goal, 0] - observers[:, None]
    d2 = delta[..., 0] * delta[..., 0] + delta[..., 1] * delta[..., 1]
    ok = d2 <= reach2
    if not static:
        d2[:, n_anchor:] = np.inf
        ok[:, n_anchor:] = False
    if 0 < max_moves < n_goal:
        rank = np.argsort(np.argsort(d2, axis=1, kind="stable"), axis=1, kind="stable")
        ok &= rank < max_moves
    valid = np.ones((n, width), bool)
    valid[:, :n_goal] = ok
    valid[:, n_goal] = stay
    return valid.ravel()


def covers_np(goals, observers, valid, travel, speed, period, steps, pts, r2):
    """Twin of the cover lists of ``covers_nb``: boolean (n_moves, n_points) matrix."""
    n, width = goals.shape[:2]
    origins = np.repeat(observers, width, axis=0)
    traj = trajectory_np(origins, goals.reshape(n * width, -1, 2), period, speed, steps, travel)
    q = traj[:, pts["pb"]]  # (n_moves, n_points, 2): the observer at each point's block
    dx = pts["px"][None] - q[..., 0]
    dy = pts["py"][None] - q[..., 1]
    return (dx * dx + dy * dy <= r2) & valid[:, None]


def bonus_np(goals, destinations, keep2, commit):
    """Twin of the bonus of ``covers_nb``: (n_moves,) int64."""
    delta = goals[:, :, 0] - destinations[:, None]
    near = delta[..., 0] * delta[..., 0] + delta[..., 1] * delta[..., 1] <= keep2
    return np.where(near, commit, 0).astype(np.int64).ravel()


def with_bonus(gain, bonus):
    """Value of moves: the gain, plus the bonus where the gain is positive."""
    return np.where(gain > 0, gain + bonus, gain)


def greedy_np(cover, valid, bonus, pw, n_obs, width):
    """Twin of ``greedy_nb``: the chosen move column of each observer (-1: none)."""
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
    """Twin of ``local_search_nb``: improves ``chosen`` in place, returns the cover counts."""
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
    """Twin of ``seek_nb``: idle observers head for the most uncovered mass, in order."""
    dx = pts["px"][None] - cand[:, 0:1]
    dy = pts["py"][None] - cand[:, 1:2]
    near = dx * dx + dy * dy <= r2  # (C, n_points)
    for k in np.flatnonzero(idle):
        value = (near & (count == 0)) @ pts["pw"]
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


def plan_points_np(params, observers, destinations, pts, ax, ay, steps, n_targets, sensor_range,
                   out):  # fmt: skip
    """Twin of ``_kernels.greedy.plan_points_nb``; ``pts`` as from :func:`collect_points_np`."""
    speed = params.speed
    pairs = params.pairs
    nb = len(steps)
    window_blocks = params.window_blocks
    n, m = observers.shape[0], n_targets
    r2 = sensor_range * sensor_range

    fixed = fixed_points_np(
        pts, nb, m, params.n_top, params.candidate_times, pairs, r2
    )  # fmt: skip
    first, second = anchors_np(ax, ay, m, window_blocks[0], pairs, r2, params.max_partners)
    if not params.track:
        first, second = first[:0], second[:0]
    n_anchor, n_fixed = first.shape[0], fixed.shape[0]
    goals = move_goals_np(observers, destinations, ax, ay, first, second, fixed, window_blocks, m)
    reach = params.reach * (speed * steps[-1] + sensor_range)
    reach2 = reach * reach if params.reach > 0.0 else np.inf
    valid = considered_np(
        goals, observers, n_anchor, n_fixed, params.static, params.stay, reach2, params.max_moves,
    )  # fmt: skip
    cover = covers_np(
        goals, observers, valid, params.travel, speed, params.period,
        steps, pts, r2,
    )  # fmt: skip
    keep = params.keep_radius * sensor_range
    commit = int(math.floor(params.commit * K.QUANT * K.WEIGHT_QUANT + 0.5))
    bonus = bonus_np(goals, destinations, keep * keep, commit)
    width = n_anchor + n_fixed + 2
    pw = pts["pw"]
    chosen = greedy_np(cover, valid, bonus, pw, n, width)
    count = local_search_np(
        cover, valid, bonus, pw, n, width, n_anchor + n_fixed, params.local_sweeps,
        params.swap_sweeps, chosen,
    )  # fmt: skip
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
            out[k] = goals[k, c, 0]
    if idle_rule == K.SEEK:
        seek_np(observers, idle, fixed, params.horizon, pts, count, r2, out)


def plan_greedy_np(params, state, graph, rules, out) -> None:
    """NumPy twin of ``_kernels.greedy.plan_greedy_nb``; writes (N, 2) into ``out``."""
    steps, weights = params.steps, params.weights
    tg = state.targets
    pts, ax, ay = collect_points_np(
        graph.xy, graph.indptr, graph.indices, graph.lengths, tg.prev, tg.next, tg.offset,
        tg.length, rules.target_speed, rules.u_turns, steps, weights, params.max_paths,
        params.anchor,
    )  # fmt: skip
    plan_points_np(params, state.observers, state.destinations, pts, ax, ay, steps,
                   tg.prev.shape[0], rules.sensor_range, out)  # fmt: skip
