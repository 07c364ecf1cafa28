"""Compiled planners, selected by the type of their parameter record.

A compiled controller has a typed parameter record (a ``NamedTuple`` class of
its own) and one planning kernel with the signature::

    kernel(params, work, call, key, state, graph, rules, out)

``params`` its record, ``work`` its :class:`~ctograph._kernels.state.Work`
scratch, ``call`` the number of commands issued before in the run and ``key``
the controller stream's key (draw i of call c is ``uniform_nb(key, c, i)``),
``state``/``graph``/``rules`` the records of :mod:`ctograph._kernels.state`
(read only), ``out`` the (N, 2) destinations to write.

:func:`register_planner` ties the record type to the kernel. :func:`plan`
calls the kernel of its ``params``' type, from Python or from compiled code.
Inside compiled code the choice is made while compiling, so the whole-run
loop is specialised per controller and compiles only that controller's kernels.
"""

from numba.extending import overload

_PLANNERS = {}


def register_planner(params_type, kernel):
    """Make ``kernel`` the planner of parameter records of class ``params_type``."""
    _PLANNERS[params_type] = kernel
    return kernel


def kernel_of(params_type):
    """The kernel registered for records of class ``params_type``; KeyError if none."""
    return _PLANNERS[params_type]


def plan(params, work, call, key, state, graph, rules, out):
    """Run the planner of ``type(params)``: write N x 2 destinations into ``out``."""
    _PLANNERS[type(params)](params, work, call, key, state, graph, rules, out)


@overload(plan, inline="always", jit_options={"cache": False})
def _plan_compiled(params, work, call, key, state, graph, rules, out):
    # Resolved while compiling: the caller is specialised on the record type.
    kernel = _PLANNERS.get(getattr(params, "instance_class", None))
    if kernel is None:
        return None

    def impl(params, work, call, key, state, graph, rules, out):
        kernel(params, work, call, key, state, graph, rules, out)

    return impl
