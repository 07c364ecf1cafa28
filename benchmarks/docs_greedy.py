"""Renderers of docs/performance.md: the sections of ``greedy-predictive`` (speed, stages).

Each renderer reads ``benchmarks/results/*.json`` through ``_common.read`` and
returns the Markdown between its ``<!-- begin:NAME -->`` and ``<!-- end:NAME
-->`` markers; :data:`SECTIONS` is merged into ``docs.DOCUMENTS``.
"""

from __future__ import annotations

import functools

import _common
from _docs_format import _changes, _missing, _pct, _prov, _row, _us

#: What each stage of ``profile_greedy.py`` times (``plan_points_nb``'s order).
STAGE_LABELS = {
    "prediction": "prediction and points (`collect_points_nb`)",
    "grid": "grid",
    "goals": "goals: fixed points, anchors and their close pairs",
    "covers": "cover lists (`covers_nb`)",
    "greedy": "greedy",
    "local_search": "local search and swaps",
    "idle_seek": "idle observers (seek)",
}


def _run_ms(ms: float) -> str:
    """A per-run time given in ms: one decimal below 1 s, else seconds with two."""
    return f"{ms / 1e3:.2f} s" if ms >= 1e3 else f"{ms:.1f} ms"


def _share(share: float) -> str:
    return "<1 %" if share < 0.005 else _pct(share)


def _ratio(s: dict) -> str:
    """A paired speed-up: the median of the rounds' ratios and the range over the rounds."""
    rounds = s["rounds"]
    if len(rounds) == 1:
        return f"x{s['median']:.2f} (1 round)"
    return f"x{s['median']:.2f} (rounds {min(rounds):.2f}-{max(rounds):.2f})"


def greedy_pair(name: str = "greedy_pair") -> str:
    """``bench_greedy_pair.py``: per-run time against a pinned base revision, paired by round."""
    d = _common.read(name)
    if d is None:
        return _missing("python benchmarks/bench_greedy_pair.py")
    base, ours = d["per_run_ms"]["base"], d["per_run_ms"]["ours"]
    runs = d["rounds"] * d["seeds_per_round"]
    same = d["bit_identical_runs"]
    identity = (
        f"all {runs} bit-identical" if same == runs else f"**{same} of {runs} bit-identical**"
    )
    loads = [x[0] for x in d["load_per_round"]]
    rows = [
        f"| | base (`{d['base_revision']}`) | this code (`{d['ours_revision']}`) |",
        "|---|---:|---:|",
        _row(["per run, wall, median (min-max)",
              *(f"{_run_ms(s['wall']['median'])} ({_run_ms(s['wall']['min'])}-"
                f"{_run_ms(s['wall']['max'])})" for s in (base, ours))]),
        _row(["per run, CPU of the process, median (min-max)",
              *(f"{_run_ms(s['cpu']['median'])} ({_run_ms(s['cpu']['min'])}-"
                f"{_run_ms(s['cpu']['max'])})" for s in (base, ours))]),
        _row(["speed-up per run, wall: median of the rounds' base / ours (range over rounds)",
              "", _ratio(d["speedup_wall"])]),
        _row(["speed-up per run, CPU: median of the rounds' base / ours (range over rounds)",
              "", _ratio(d["speedup_cpu"])]),
        _row(["runs compared (per-step counts of observed targets)", runs, identity]),
    ]  # fmt: skip
    return (
        f"`{d['controller']}`, {_changes(d['changes'])}: {d['rounds']} rounds of "
        f"{d['seeds_per_round']} seeds, both sides run every seed on the same worlds, in "
        f"one process; load average {min(loads):.1f}-{max(loads):.1f} at the rounds' starts."
        "\n\n" + "\n".join(rows) + "\n\n" + _prov(d)
    )


def greedy_profile(name: str = "greedy_profile") -> str:
    """``profile_greedy.py``: microseconds per plan of each stage, fastest repeat, and shares."""
    d = _common.read(name)
    if d is None:
        return _missing("python benchmarks/profile_greedy.py")
    reps = d["us_per_plan_per_repeat"]
    rows = [
        f"| stage | per plan, fastest of {len(reps)} repeats | share "
        f"| range over the {len(reps)} repeats |",
        "|---|---:|---:|---:|",
    ]
    for i, stage in enumerate(d["stages"]):
        each = [r[i] for r in reps]
        rows.append(_row([
            STAGE_LABELS.get(stage, stage), _us(d["fastest_repeat_us"][stage]),
            _share(d["fastest_repeat_share"][stage]), f"{_us(min(each))}-{_us(max(each))}",
        ]))  # fmt: skip
    totals = [sum(r) for r in reps]
    rows.append(_row([
        "**total per plan**", f"**{_us(d['fastest_repeat_total_us'])}**", "100 %",
        f"{_us(min(totals))}-{_us(max(totals))}",
    ]))  # fmt: skip
    return (
        f"`{d['controller']}`, {_changes(d['changes'])}: every plan of {d['seeds']} "
        f"run{'s' if d['seeds'] > 1 else ''} ({d['calls_per_repeat']:,} plans) replayed stage "
        "by stage inside compiled code, each replayed plan equal to the recorded one; the "
        "fastest repeat is the one with the smallest total."
        "\n\n" + "\n".join(rows) + "\n\n" + _prov(d)
    )


def plan_latency_greedy() -> str:
    """``bench_plan.py --controllers greedy-predictive``: per-plan median / p99 / max."""
    d = _common.read("plan_latency_greedy")
    if d is None:
        return _missing(
            "python benchmarks/bench_plan.py --controllers greedy-predictive --name "
            "plan_latency_greedy"
        )

    def f3(s):
        return f"{s['median']:,.0f} / {s['p99']:,.0f} / {s['max']:,.0f}"

    w = d["scenario"]
    rows = [
        "| controller | calls (runs) | compiled: median / p99 / max | compiled, best of repeats: "
        "median / p99 / max | Python raw: median / p99 / max | Python, thread CPU time, net "
        "of `hold`: median / p99 | vs paper (2 s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in d["controllers"]:
        if "error" in c:
            rows.append(f"| `{c['controller']}` | failed: {c['error']} ||||||")
            continue
        b = c["compiled_best_of_repeats_us"]
        rows.append(
            f"| `{c['controller']}` | {c['n_calls']:,} ({len(c.get('seeds', ()))}) "
            f"| {f3(c['compiled_us'])} | {f3(b)} "
            f"| {f3(c['python_raw_us'])} "
            f"| {c['python_cpu_net_us']['median']:.0f} / {c['python_cpu_net_us']['p99']:.0f} "
            f"| x{_common.PAPER_PLAN_SECONDS * 1e6 / b['median']:,.0f} |"
        )
    return (
        f"N = {w['n_observers']:,}, M = {w['n_targets']:,}, V = {w['n_vertices']:,}, "
        f"{w['n_steps']:,} steps a run: every planning call of the recorded runs replayed "
        f"{d['repeats']} times; "
        "microseconds per plan. The pooled figures count every replay, so time slices lost to "
        "other jobs show in their p99 and max; the best of the repeats keeps each call's "
        "fastest replay."
        "\n\n" + "\n".join(rows) + "\n\n" + _prov(d)
    )


def _settings(params: dict) -> str:
    return ", ".join(f"`{k}={v}`" for k, v in params.items()) or "the defaults"


def greedy_fast_settings() -> str:
    """``greedy_fast_settings.py``: coarser settings, their CPU speed-up and rho paired."""
    d = _common.read("greedy_fast_settings")
    if d is None:
        return _missing("python benchmarks/greedy_fast_settings.py")
    bar = d["bar"]
    rows = [
        "| variant: settings changed from the defaults | CPU speed-up | mean rho "
        "| worst interval end (its column) "
        f"| columns outside ±{bar} | inside ±{bar} |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for v in d["variants"].values():
        ends = {
            col: max(abs(c["diff"] - c["half"]), abs(c["diff"] + c["half"]))
            for col, c in v["columns"].items()
        }
        worst = max(ends, key=ends.get)
        outside = sum(e > bar for e in ends.values())
        worst_cell = f"{v['worst_interval_end']:.4f}" + (
            f" (`{worst}`)" if v["worst_interval_end"] > 0 else ""
        )
        rows.append(_row([
            _settings(v["params"]), f"x{v['speedup']:.2f}",
            f"{v['mean_rho']:.4f}", worst_cell, f"{outside} of {len(ends)}",
            "yes" if v["inside_bar"] else "**no**",
        ]))  # fmt: skip
    n_cols = len(next(iter(d["variants"].values()))["columns"])
    return (
        f"`greedy-predictive` on the {n_cols} columns of Table 1, seeds 0-{d['seeds'] - 1} "
        "each: CPU speed-up = the defaults' CPU time over the variant's (the same runs, "
        "summed); mean rho over the columns; per column the paired rho difference against "
        "the defaults with its 95 % Student-t interval, and the worst interval end "
        f"(|difference ± half-width|, largest over the columns) against the bar of ±{bar}."
        "\n\n" + "\n".join(rows) + "\n\n" + _prov(d)
    )


def greedy_budget() -> str:
    """``greedy_budget.py``: the prediction's budget and points per target at city scale."""
    d = _common.read("greedy_budget")
    if d is None:
        return _missing("python benchmarks/greedy_budget.py")
    names = list(d["worlds"])
    head = "| settings changed from the defaults |" + "".join(
        f" {w}: CPU a plan | speed-up | rho | rho difference, 95 % CI |" for w in names
    )
    rows = [head, "|---|" + "---:|---:|---:|---:|" * len(names)]
    for v in next(iter(d["worlds"].values()))["variants"]:
        cells = [_settings(d["worlds"][names[0]]["variants"][v]["params"])]
        for w in names:
            r = d["worlds"][w]["variants"][v]
            diff = "(the reference)" if not r["params"] else f"{r['diff']:+.4f} ± {r['half']:.4f}"
            cells += [_run_ms(r["cpu_per_plan_ms"]), f"x{r['speedup']:.2f}",
                      f"{r['mean_rho']:.4f}", diff]  # fmt: skip
        rows.append(_row(cells))
    return (
        f"`greedy-predictive` on the worlds {' and '.join(names)} (the base 150 x 150 field, "
        f"seeds 0-{d['seeds'] - 1}, T = {d['steps']} steps): CPU time a plan (each run's CPU "
        "time over its plans, mean over the seeds), its speed-up over the defaults, the mean "
        "rho, and the rho difference to the defaults, paired by seed, with its 95 % "
        "Student-t interval. `max_expansions=-1` (the default) is a budget of 512 here."
        "\n\n" + "\n".join(rows) + "\n\n" + _prov(d)
    )


def _us_or_ms(us: float) -> str:
    return f"{us / 1e3:,.0f} ms" if us >= 1e4 else f"{us:.1f} us"


def prediction_pair() -> str:
    """``bench_prediction_pair.py``: a plan's prediction against a pinned revision's kernel,
    on the base world and the large one (``prediction_pair_large``), bit-identical."""
    found = [(n, _common.read(n)) for n in ("prediction_pair", "prediction_pair_large")]
    found = [(n, d) for n, d in found if d is not None]
    if not found:
        return _missing("python benchmarks/bench_prediction_pair.py")
    rows = [
        "| world | plans | base: prediction a plan, fastest repeat | this code | speed-up, "
        "fastest repeats (range over the repeats) | every output |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for _, d in found:
        fastest = d["fastest_us_per_plan"]
        paired = d["speedup_per_repeat"]
        rows.append(_row([
            f"{_changes(d['changes'])}, `max_paths` {d['max_paths']}", d["plans"],
            f"{_us_or_ms(fastest['base'])} (`{d['base_revision']}`)",
            f"{_us_or_ms(fastest['ours'])} (`{d['ours_revision']}`)",
            f"x{d['speedup_fastest']:.2f} ({min(paired):.2f}-{max(paired):.2f})",
            "bit-identical" if d["bit_identical"] else "**differs**",
        ]))  # fmt: skip
    return (
        "The prediction of every recorded `greedy-predictive` plan (each target at each "
        "sample distance), by this kernel and by the base revision's, in one process, the "
        "repeats alternating which goes first."
        "\n\n" + "\n".join(rows) + "\n\n" + "\n\n".join(_prov(d) for _, d in found)
    )


def refcounts() -> str:
    """``count_refs.py``: reference-count operations a base run makes, by kernel, before the
    ``leaf`` kernels (``refcounts_before``, if kept) and now."""
    now = _common.read("refcounts")
    if now is None:
        return _missing("python benchmarks/count_refs.py")
    before = _common.read("refcounts_before")
    found = [d for d in (before, now) if d is not None]

    def ops(d, kernel=None):
        if kernel is None:
            return d["incref"]["per_run"] + d["decref"]["per_run"]
        return d["incref"]["by_kernel"].get(kernel, 0.0) + d["decref"]["by_kernel"].get(kernel, 0.0)

    kernels = []
    for d in found:
        ranked = sorted({*d["incref"]["by_kernel"], *d["decref"]["by_kernel"]},
                        key=lambda k, d=d: -ops(d, k))  # fmt: skip
        kernels += [k for k in ranked[:8] if k not in kernels]
    kernels.sort(key=lambda k: -ops(found[0], k))
    head = " | ".join(f"`{d['machine']['git'].split('+')[0]}`" for d in found)
    rows = [f"| kernel | {head} |", "|---|" + "---:|" * len(found)]
    for k in kernels:
        name = k.removeprefix("ctograph._kernels.")
        rows.append(_row([f"`{name}`", *(f"{ops(d, k):,.0f}" for d in found)]))
    rows.append(_row(["**every kernel**", *(f"**{ops(d):,.0f}**" for d in found)]))
    return (
        f"`{now['controller']}`, {_changes(now['changes'])}: calls of `NRT_incref` and "
        f"`NRT_decref` (an atomic add each) per run, the mean of {now['runs']} runs, by the "
        "kernel whose code made them (the eight largest of each revision)."
        "\n\n" + "\n".join(rows) + "\n\n" + "\n\n".join(_prov(d) for d in found)
    )


#: marker name -> renderer, for docs/performance.md
SECTIONS: dict = {
    "prediction_pair": prediction_pair,
    "greedy_pair": greedy_pair,
    "greedy_profile": greedy_profile,
    "greedy_profile_large": functools.partial(greedy_profile, "greedy_profile_large"),
    "plan_latency_greedy": plan_latency_greedy,
    "greedy_fast_settings": greedy_fast_settings,
    "greedy_budget": greedy_budget,
    "refcounts": refcounts,
}
