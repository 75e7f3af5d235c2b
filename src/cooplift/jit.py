"""How the project compiles with numba.

``jit``: a compiled function of its own, cached on disk, called (LLVM inlines the small ones).
It is compiled once per argument *type*: numba would compile it again for every constant value
an argument takes (``at3(A, i, 13)``, ``at3(A, i, 4)``, ...: 8 versions of that one helper for
3.2.2), which made a first run compile 40 % longer. Compiled code calls a twin of it, compiled
without the CPython wrapper that a call from Python needs (numba builds one with every
compile; nothing here uses the C-callable wrapper it also builds, so none is built).

``inline``: a block of the closed loop, inlined at numba's IR level into the ``kernel`` that
calls it. The closed loop runs at full speed only inlined this way (as calls, even with LLVM's
``alwaysinline``, 3.2.2 ran 20-45 % slower: docs/performance.md).

``kernel``: an integrator kernel. The components of a run (system.Params) are its arguments,
``None`` when absent; a block tests ``component is not None``. numba's inliner would inline
every block, the branches of absent components included, and prune them only afterwards, so
its pipeline here prunes each block's branches on the kernel's argument types *before*
inlining it (:class:`PrunedInlining`): each structure's kernel compiles only its own code.
A kernel is compiled without numba's SSA reconstruction and its rewrites after typing
(:class:`_Compiler`).
"""

from __future__ import annotations

import copy
from types import FunctionType

from numba import config, njit, typeof, types
from numba.core import ir
from numba.core.analysis import compute_cfg_from_blocks, dead_branch_prune
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import register_pass
from numba.core.inline_closurecall import InlineWorker
from numba.core.ir_utils import (build_definitions, get_definition, guard,
                                 resolve_func_from_module)
from numba.core.registry import CPUDispatcher
from numba.core.typed_passes import NopythonRewrites
from numba.core.untyped_passes import InlineInlinables


#: Only the kernels are called from Python by the library, and nothing takes a C address: a
#: C-callable wrapper would be compiled, for every function, in vain.
_OPTIONS = {"nopython": True, "error_model": "numpy", "no_cfunc_wrapper": True}


class _Dispatcher(CPUDispatcher):
    """A dispatcher that types calls by the arguments' types, not their constant values."""

    def get_call_template(self, args, kws):
        return super().get_call_template(tuple(types.unliteral(a) for a in args),
                                          {k: types.unliteral(v) for k, v in kws.items()})


class _Helper(CPUDispatcher):
    """A helper as Python calls it (compiled with a CPython wrapper); compiled code types and
    calls ``compiled``, its twin without one (a first run compiles about 35 helpers)."""

    def __init__(self, py_func):
        super().__init__(py_func=py_func, locals={}, targetoptions=_OPTIONS)
        self.enable_caching()
        twin = FunctionType(py_func.__code__, py_func.__globals__, py_func.__name__,
                            py_func.__defaults__, py_func.__closure__)
        twin.__qualname__ = f"{py_func.__qualname__}.compiled"   # numba's cache names files by it
        self.compiled = _Dispatcher(py_func=twin, locals={},
                                    targetoptions={**_OPTIONS, "no_cpython_wrapper": True})
        self.compiled.enable_caching()

    @property
    def _numba_type_(self):
        return self.compiled._numba_type_


def jit(func):
    """Compile ``func`` (cached on disk, numpy's error model: 1/0 is inf, not an exception)."""
    if config.DISABLE_JIT:
        return func
    return _Helper(func)


inline = njit(cache=True, error_model="numpy", no_cfunc_wrapper=True, inline="always")

_UNKNOWN = types.int64   # an argument type the pruning cannot decide on


class _Present:
    """A kernel argument known not to be None: ``x is None`` is False (numba's pruning reads
    a ``literal_type`` off the argument's type, which a record type lacks)."""

    literal_type = "present"


class _Fresh(ir.Block):
    """A callee's block copied for one inlining. numba's inliner deep-copies a callee's
    blocks twice more, each block with the function's whole variable scope (most of the time
    of inlining); a block used once needs no copy."""

    def __deepcopy__(self, memo):
        return self


@register_pass(mutates_CFG=True, analysis_only=False)
class PrunedInlining(InlineInlinables):
    """numba's InlineInlinables, with each callee's branches on ``None`` arguments pruned
    (by the types the call site passes from the kernel's arguments) before it is inlined, and
    each callee's untyped IR built once per process."""

    _name = "pruned_inlining"
    _ir = {}

    def _do_work(self, state, work_list, block, i, expr, inline_worker):
        to_inline = guard(get_definition, state.func_ir, expr.func)
        if getattr(to_inline, "op", None) == "getattr":   # module.function
            func = guard(resolve_func_from_module, state.func_ir, to_inline)
        else:
            func = getattr(to_inline, "value", None)
        options = getattr(func, "targetoptions", None)
        if not options or options.get("inline") != "always" or expr.kws or expr.vararg:
            return super()._do_work(state, work_list, block, i, expr, inline_worker)
        callee = self._pruned(func.py_func, [self._type_of(state, a) for a in expr.args],
                              inline_worker)
        fresh = list(callee.blocks.values())
        for b in fresh:
            b.__class__ = _Fresh
        _, _, _, new_blocks = inline_worker.inline_ir(state.func_ir, block, i, callee,
                                                      func.py_func.__code__.co_freevars)
        for b in fresh:
            b.__class__ = ir.Block
        work_list.extend(new_blocks)
        return True

    @staticmethod
    def _type_of(state, var):
        """The type of a call argument when it is (an alias of) a kernel argument or None."""
        d = guard(get_definition, state.func_ir, var)
        if isinstance(d, ir.Arg):
            ty = state.args[d.index]
            return ty if isinstance(ty, (types.NoneType, types.Optional)) else _Present()
        if isinstance(d, (ir.Const, ir.Global, ir.FreeVar)) and d.value is None:
            return types.none
        return _UNKNOWN

    def _pruned(self, py_func, arg_types, worker: InlineWorker):
        if py_func not in self._ir:   # without inlining its own callees: pruned first, here
            worker._compiler_pipeline = _untyped_pipeline
            self._ir[py_func] = worker.run_untyped_passes(py_func)
        source = self._ir[py_func]
        callee = source.copy()
        callee.blocks = copy.deepcopy(source.blocks)
        callee._definitions = build_definitions(callee.blocks)
        dead_branch_prune(callee, arg_types)
        for dead in compute_cfg_from_blocks(callee.blocks).dead_nodes():
            del callee.blocks[dead]
        callee._definitions = build_definitions(callee.blocks)
        return callee


def _untyped_pipeline(state):
    pm = DefaultPassBuilder.define_untyped_pipeline(state)
    pm.passes = [(p, d) for p, d in pm.passes if p is not InlineInlinables]
    return pm


class _Compiler(CompilerBase):
    """numba's nopython pipeline with :class:`PrunedInlining`, without SSA and without the
    rewrites after typing (numba's ``enable_ssa = False`` path). An inlined block's IR is
    built without SSA (numba's inliner does so), and a kernel has no array expressions to
    fuse (it allocates nothing): rebuilding SSA over the whole inlined closed loop and
    scanning it for rewrites took 0.8-1.7 s of each first compile, for the same runs, bit for
    bit, at the same speed (docs/performance.md)."""

    def define_pipelines(self):
        self.state.flags.enable_ssa = False
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.passes = [(PrunedInlining, d) if p is InlineInlinables else (p, d)
                     for p, d in pm.passes if p is not NopythonRewrites]
        pm.finalize()
        return [pm]


kernel = njit(cache=True, error_model="numpy", _nrt=False, nogil=True, no_cfunc_wrapper=True,
              pipeline_class=_Compiler)
#: A kernel with reference counting, for a structure whose models allocate arrays (the
#: aerial manipulators' full dynamics, models/manipulator.py): without it, numba refuses a
#: callee that returns a new array.
kernel_nrt = njit(cache=True, error_model="numpy", nogil=True, no_cfunc_wrapper=True,
                  pipeline_class=_Compiler)


def entry(dispatcher, args):
    """The compiled entry point of ``dispatcher`` for ``args`` (compiled, or loaded from the
    cache, by one call with them), to call without numba's dispatch: microseconds a call
    with a kernel's many arguments. Under NUMBA_DISABLE_JIT, the Python function itself."""
    if config.DISABLE_JIT:
        return dispatcher
    dispatcher(*args)
    return dispatcher.overloads[tuple(typeof(a) for a in args)].entry_point
