"""How many reference-count operations a run makes, and in which kernel.

numba counts a reference to every array a compiled function holds, with a
call to ``NRT_incref`` / ``NRT_decref``: an atomic add each, about 6 ns on the
benchmark machine. Its pruning pass removes most pairs, but not those of a
called kernel with a loop, nor those of records of arrays inlined into a loop;
such counts, repeated at every call, were a sixth of a ``greedy-predictive``
run before the ``leaf`` kernels (``ctograph._kernels.leaf``).

This script counts them. Before anything is compiled it redefines numba's two
runtime functions so that each call also stores its return address in a ring
buffer (the ``NRT_incref`` and ``NRT_decref`` numba builds when its runtime
starts; nothing else changes). Every kernel is then compiled afresh into a
temporary numba cache (so that numba holds their machine code and symbol
names), a warm-up run is made, and the calls of ``--runs`` runs of the base
configuration are attributed to the kernel whose code holds the return
address. Figures: calls per run, by kernel and in total. A diagnostic: the
redefined functions are slower than numba's, so it times nothing.

Usage::

    python benchmarks/count_refs.py [--controller greedy-predictive] [--runs 3]

``--set KEY=VALUE`` changes the base configuration, ``--name`` the result file
(default ``refcounts``).
"""

from __future__ import annotations

import argparse
import atexit
import gc
import os
import re
import shutil
import tempfile
import time

import numba.core.config
import numba.core.runtime.nrtdynmod as nrtdynmod
import numpy as np
from llvmlite import ir
from numba.core import cgutils
from numba.core.registry import CPUDispatcher

import _common

#: Calls kept per function: the last ``RING`` return addresses (a uniform sample of the
#: calls of the runs when there are more).
RING = 1 << 24
_I64 = ir.IntType(64)
# slot 0 counts the calls; slots 1 .. RING hold return addresses (allocated when recording
# starts)
_rings: dict[str, np.ndarray] = {}


def _start_recording() -> None:
    """Make numba's ``NRT_incref`` and ``NRT_decref`` record their callers, and compile every
    kernel afresh into a temporary cache (removed at exit), so that numba keeps their
    symbols. Before ``ctograph`` is imported: its kernels take the cache folder when they
    are defined, numba's runtime its two functions when it starts."""
    _common.setup_env()
    cache = tempfile.mkdtemp(prefix="ctograph-refs-")
    atexit.register(shutil.rmtree, cache, ignore_errors=True)
    os.environ["NUMBA_CACHE_DIR"] = cache
    numba.core.config.reload_config()
    for which in ("incref", "decref"):
        _rings[which] = np.zeros(RING + 1, np.uint64)
    nrtdynmod._define_nrt_incref = _recording(nrtdynmod._define_nrt_incref, "incref", "NRT_incref")
    nrtdynmod._define_nrt_decref = _recording(nrtdynmod._define_nrt_decref, "decref", "NRT_decref")


def _record_return_address(builder, module, ring):
    """Emit: ring[1 + (ring[0] % RING)] = return address; ring[0] += 1."""
    returnaddress = cgutils.get_or_insert_function(
        module, ir.FunctionType(ir.IntType(8).as_pointer(), [ir.IntType(32)]),
        "llvm.returnaddress",
    )  # fmt: skip
    address = builder.ptrtoint(builder.call(returnaddress, [ir.Constant(ir.IntType(32), 0)]), _I64)
    base = ring.ctypes.data
    counter = builder.inttoptr(ir.Constant(_I64, base), _I64.as_pointer())
    calls = builder.load(counter)
    slot = builder.add(builder.and_(calls, ir.Constant(_I64, RING - 1)), ir.Constant(_I64, 1))
    where = builder.add(ir.Constant(_I64, base), builder.mul(slot, ir.Constant(_I64, 8)))
    builder.store(address, builder.inttoptr(where, _I64.as_pointer()))
    builder.store(builder.add(calls, ir.Constant(_I64, 1)), counter)


def _recording(define, which, name):
    def define_recording(module, atomic):
        define(module, atomic)
        fn = module.get_global(name)
        body = fn.blocks[0]
        first = fn.insert_basic_block(0, name="record")
        builder = ir.IRBuilder(first)
        _record_return_address(builder, module, _rings[which])
        builder.branch(body)

    return define_recording


def _symbols() -> tuple[np.ndarray, list[str]]:
    """Start address and Python name of every function numba compiled in this process."""
    by_address = {}
    for obj in gc.get_objects():
        if not isinstance(obj, CPUDispatcher):
            continue
        for cres in obj.overloads.values():
            library = cres.library
            module = getattr(library, "_final_module", None)
            if module is None:
                continue
            for fn in module.functions:
                if fn.is_declaration:
                    continue
                address = library.get_pointer_to_function(fn.name)
                if address:
                    by_address[address] = _python_name(fn.name)
    addresses = sorted(by_address)
    return np.array(addresses, dtype=np.uint64), [by_address[a] for a in addresses]


def _python_name(symbol: str) -> str:
    """``ctograph._kernels.greedy.covers_nb`` from numba's mangled symbol (a run of
    length-prefixed names after ``_ZN``, up to the first that is not one)."""
    if not symbol.startswith("_ZN"):
        return symbol
    names = []
    i = 3
    while i < len(symbol) and symbol[i].isdigit():
        j = i
        while symbol[j].isdigit():
            j += 1
        length = int(symbol[i:j])
        names.append(symbol[j : j + length])
        i = j + length
    name = ".".join(names) or symbol
    return re.sub(r"_3clocals_3e", "<locals>", name)


def _by_kernel(ring: np.ndarray, n_runs: int, addresses, names) -> dict[str, float]:
    calls = int(ring[0])
    kept = ring[1 : min(calls, RING) + 1]
    scale = calls / max(len(kept), 1) / n_runs
    unique, counts = np.unique(kept, return_counts=True)
    owner = np.searchsorted(addresses, unique, side="right") - 1
    out: dict[str, float] = {}
    for i, count in zip(owner, counts, strict=True):
        name = names[i] if i >= 0 else "(outside compiled code)"
        out[name] = out.get(name, 0.0) + count * scale
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--controller", default="greedy-predictive")
    p.add_argument("--runs", type=int, default=3)
    _common.add_set_option(p)
    p.add_argument("--name", default="refcounts", help="name of the result file")
    args = p.parse_args(argv)
    if args.runs < 1:
        p.error(f"--runs: an integer >= 1, not {args.runs}")
    changes = _common.settings(args.set)
    started, load_before = time.time(), _common.load()
    _start_recording()
    from ctograph import ControllerSpec, Scenario, simulate
    from ctograph.constraints import ConfigError

    try:
        scenario = Scenario(**changes)
        controller = ControllerSpec(args.controller)
    except (ConfigError, TypeError) as e:  # TypeError: an unknown --set field
        p.error(str(e))
    simulate(scenario, controller, 0)  # compiles every kernel of the run
    for ring in _rings.values():
        ring[:] = 0
    for seed in range(args.runs):
        simulate(scenario, controller, seed)
    addresses, names = _symbols()
    data = {"scenario": scenario.to_dict(), "changes": changes, "controller": args.controller,
            "runs": args.runs}  # fmt: skip
    for which, ring in _rings.items():
        kernels = _by_kernel(ring, args.runs, addresses, names)
        data[which] = {"per_run": int(ring[0]) / args.runs, "by_kernel": kernels}
        print(f"NRT_{which}: {data[which]['per_run']:,.0f} calls a run")
        for name, count in list(kernels.items())[:12]:
            print(f"  {count:12,.0f}  {name}")
    _common.write(args.name, data, started, load_before)
    return data


if __name__ == "__main__":
    main()
