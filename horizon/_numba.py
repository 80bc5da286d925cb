"""The one place that sets numba options for every kernel of horizon.

Cached on disk (``cache=True`` in effect: the cache of each kernel is made at its first
use and loads without numba's registries, :func:`horizon._numba_load.no_fill_cache`) so a
new process loads compiled kernels from disk instead of compiling;
fastmath without the no-NaN / no-Inf flags, because seismic and raster data have gaps and
the kernels test for them, and without ``reassoc``, so sums keep their order and results
do not depend on how a compilation vectorised them (measured: no slower without it).

Compile time (a cold cache): no kernel is called as a first-class function, so none
gets the C-callable wrapper (``no_cfunc_wrapper``); kernels called only by other
kernels (:func:`jit_internal`: ``_curve_eval``, ``optimize_curve``, ``_lag_ncc_work``
...) get no Python wrapper either. Each kernel compiles for one signature: the Python
side fixes dtypes and layouts, and a kernel called from another compiles for the
argument types, never for literal constants (:func:`_by_type`). Whole-volume
``prange`` passes whose outputs do not depend on the schedule compile their parallel
kernel only for large inputs (:func:`jit_parallel_sized`). Every kernel compiles through
:class:`_Compiler`: numba's own pipeline with a linear ``inline="always"`` pass (each
inlined helper's untyped IR built once per process and copied once per call site; the
same code as numba's inliner) and an SSA reconstruction that visits only the blocks
each variable appears in (numba's pass, the same IR, without its violators x statements
walk), and gives numba's ``@overload`` implementations one
flag set for :func:`jit` and :func:`jit_internal` callers, so each compiles once
(``tests/test_one_signature.py`` checks the first calls compile each kernel once).
``benchmarks/compile_profile.py`` lists what compiles,
``benchmarks/compile_passes.py`` where the time goes.
"""

from __future__ import annotations

import copy
import functools
import types as pytypes
from collections import defaultdict

import numba
from numba.core import compiler, config, errors, ir, ir_utils, postproc, types
from numba.core import inline_closurecall as _icc
from numba.core import ssa as _ssa
from numba.core import untyped_passes as _up
from numba.core.analysis import compute_cfg_from_blocks
from numba.core.compiler_machinery import register_pass
from numba.core.targetconfig import ConfigStack

from ._numba_load import no_fill_cache

FASTMATH = {"nsz", "arcp", "contract", "afn"}
# ``cache``: every kernel is cached (``cache=True`` in effect), its cache made at its
# first use by :func:`horizon._numba_load.no_fill_cache` (numba would make it at import)
_OPTS = {"cache": False, "fastmath": FASTMATH, "nogil": True, "no_cfunc_wrapper": True}


def _by_type(dispatcher):
    """``dispatcher``, compiled for the types of the arguments a kernel calls it with,
    never for their literal values: numba types a constant argument (``f(x, 0)``) as
    ``Literal[int](0)`` and compiles the callee once more for it (and for every other
    constant), next to the signature Python's calls compile. Calls from Python are
    typed by value already."""
    get_call_template = getattr(dispatcher, "get_call_template", None)
    if get_call_template is None:  # NUMBA_DISABLE_JIT: the plain function
        return dispatcher

    def by_type(args, kws):
        return get_call_template(tuple(types.unliteral(a) for a in args),
                                 {n: types.unliteral(a) for n, a in kws.items()})

    dispatcher.get_call_template = by_type
    return no_fill_cache(dispatcher)


# -- a linear inliner ---------------------------------------------------------------------
# numba's ``inline="always"`` pass (``InlineInlinables``) re-runs the callee's untyped
# pipeline at every call site (inlining the callee's own inline callees again, so a
# helper inside a helper is processed once per site of each) and deep-copies the
# callee's IR twice per site, block by block with a fresh memo each, so the callee's
# whole variable scope once per block (numba issue #8989): quadratic in the flattened
# size of the callee. The pass below produces the same IR (the same untyped pipeline,
# the same renaming and relabelling) with the untyped IR of each callee built once per
# process and copied once per site with one memo. It is used only by horizon's kernels
# (their ``pipeline_class``), never installed into numba. Like numba, it reads a callee's
# globals when it builds its IR (here once per process).

_UNTYPED_IR = {}  # (function, the flags the untyped passes read) -> its untyped IR


def _untyped_pipeline(state):
    pm = compiler.DefaultPassBuilder.define_untyped_pipeline(state)
    pm.passes = [(_OURS.get(p, p), d) for p, d in pm.passes]
    return pm


def _copy_ir(the_ir):
    kernel_copy = the_ir.copy()
    kernel_copy.blocks = copy.deepcopy(the_ir.blocks)  # one memo: the scope copied once
    return kernel_copy


class _InlineWorker(_icc.InlineWorker):
    """numba's :class:`InlineWorker` with the callee's untyped IR cached and copied once."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._compiler_pipeline = _untyped_pipeline

    def run_untyped_passes(self, func, enable_ssa=False):
        par = self.flags.auto_parallel  # closures / prange are inlined by these options
        key = (func, enable_ssa, self.flags.no_rewrites,
               tuple(getattr(par, name) for name in par.__slots__))
        cached = _UNTYPED_IR.get(key)
        if cached is None:
            cached = _UNTYPED_IR[key] = super().run_untyped_passes(func, enable_ssa)
        self.flags.enable_ssa = enable_ssa  # what the uncached call does to the flags
        return cached

    def inline_ir(self, caller_ir, block, i, callee_ir, callee_freevars, arg_typs=None):
        # numba's ``InlineWorker.inline_ir`` (0.68) with ``_copy_ir`` and without the
        # second, unmutated copy it returns (which the inlining pass drops)
        callee_ir = _copy_ir(callee_ir)
        if self.validator is not None:
            self.validator(callee_ir)
        scope = block.scope
        instr = block.body[i]
        call_expr = instr.value
        callee_blocks = callee_ir.blocks
        max_label = max(ir_utils._the_max_label.next(), max(caller_ir.blocks.keys()))
        callee_blocks = _icc.add_offset_to_labels(callee_blocks, max_label + 1)
        callee_blocks = _icc.simplify_CFG(callee_blocks)
        callee_ir.blocks = callee_blocks
        min_label = min(callee_blocks.keys())
        max_label = max(callee_blocks.keys())
        ir_utils._the_max_label.update(max_label)
        callee_scopes = _icc._get_all_scopes(callee_blocks)
        assert len(callee_scopes) == 1
        callee_scope = callee_scopes[0]
        var_dict = {}
        for var in tuple(callee_scope.localvars._con.values()):
            if var.name not in callee_freevars:
                inlined_name = _icc._created_inlined_var_name(
                    callee_ir.func_id.unique_name, var.name)
                new_var = scope.redefine(inlined_name, loc=var.loc)
                callee_scope.redefine(inlined_name, loc=var.loc)
                var_dict[var.name] = new_var
        _icc.replace_vars(callee_blocks, var_dict)
        args = _icc._get_callee_args(call_expr, callee_ir.func_id.func, block.body[i].loc,
                                     caller_ir)
        if self._permit_update_type_and_call_maps:
            if arg_typs is None:
                raise TypeError("arg_typs should have a value not None")
            self.update_type_and_call_maps(callee_ir, arg_typs)
            callee_blocks = callee_ir.blocks
        _icc._replace_args_with(callee_blocks, args)
        new_blocks = []
        new_block = ir.Block(scope, block.loc)
        new_block.body = block.body[i + 1:]
        new_label = _icc.next_label()
        caller_ir.blocks[new_label] = new_block
        new_blocks.append((new_label, new_block))
        block.body = block.body[:i]
        block.body.append(ir.Jump(min_label, instr.loc))
        topo_order = _icc.find_topo_order(callee_blocks)
        _icc._replace_returns(callee_blocks, instr.target, new_label)
        if (instr.target.name in caller_ir._definitions
                and call_expr in caller_ir._definitions[instr.target.name]):
            caller_ir._definitions[instr.target.name].remove(call_expr)
        for label in topo_order:
            blk = callee_blocks[label]
            blk.scope = scope
            _icc._add_definitions(caller_ir, blk)
            caller_ir.blocks[label] = blk
            new_blocks.append((label, blk))
        return None, callee_blocks, var_dict, new_blocks


@register_pass(mutates_CFG=True, analysis_only=False)
class _InlineOnce(_up.InlineInlinables):
    """``InlineInlinables`` with :class:`_InlineWorker` (same name, same decisions)."""

    _name = "inline_inlinables"

    def run_pass(self, state):
        worker = _InlineWorker(state.typingctx, state.targetctx, state.locals,
                               state.pipeline, state.flags,
                               validator=_icc.callee_ir_validator)
        modified = False
        work_list = list(state.func_ir.blocks.items())
        while work_list:
            _label, block = work_list.pop()
            for i, instr in enumerate(block.body):
                if not isinstance(instr, ir.Assign):
                    continue
                expr = instr.value
                if (isinstance(expr, ir.Expr) and expr.op == "call"
                        and ir_utils.guard(self._do_work, state, work_list, block, i, expr,
                                           worker)):
                    modified = True
                    break  # the block structure changed
        if modified:
            cfg = compute_cfg_from_blocks(state.func_ir.blocks)
            for dead in cfg.dead_nodes():
                del state.func_ir.blocks[dead]
            postproc.PostProcessor(state.func_ir).run()
            state.func_ir.blocks = ir_utils.simplify_CFG(state.func_ir.blocks)
        return True


# -- SSA reconstruction that visits only the blocks a variable is in ----------------------
# numba's ``ReconstructSSA`` fixes one SSA-violating variable at a time, and for each it
# rewrites every block of the function twice (fresh names for its assignments, then
# its uses re-pointed to the reaching definition, phi nodes where needed), statement by
# statement through a generator with a debug log call per statement: violators x
# statements. The march kernels, flattened by the inliner, have some 600 violators and
# ~20k statements (measured: 2.7 s CPU of a ~49 s cold start, 1.25 s in ``march_curve``
# alone). A block in which the variable neither is assigned nor used comes out of both
# rewrites with the same statements, so the pass below hands the two rewrites of
# numba 0.68 only the blocks the variable appears in (found once, before any rewrite:
# renaming one variable never adds another to a block) and keeps the others; the
# handlers, their order and so the names and phi nodes are numba's own. The IR is the
# same (``tests/test_numba_pipeline.py`` compares it with numba's pass on the kernels).


def _ssa_rewrite(blocks, states, handler, labels):
    """numba's ``_run_block_rewrite`` on the blocks in ``labels`` (in block order); the
    others are kept as they are."""
    newblocks = {}
    for label, blk in blocks.items():
        if label not in labels:
            newblocks[label] = blk
            continue
        states["label"] = label
        states["block"] = blk
        newblk = ir.Block(scope=blk.scope, loc=blk.loc)
        newblk.body = [handler.on_assign(states, stmt) if isinstance(stmt, ir.Assign)
                       else handler.on_other(states, stmt) for stmt in blk.body]
        newblocks[label] = newblk
    return newblocks


def _run_ssa(blocks):
    """numba 0.68's ``ssa._run_ssa``, each variable's rewrites restricted to its blocks."""
    if not blocks:
        return {}
    cfg = compute_cfg_from_blocks(blocks)
    df_plus = _ssa._iterated_domfronts(cfg)
    violators = _ssa._find_defs_violators(blocks, cfg)
    cache_list_vars = _ssa._CacheListVars()
    where = defaultdict(set)  # variable name -> labels of the blocks it appears in
    for label, blk in blocks.items():
        for stmt in blk.body:
            for var in stmt.list_vars():
                where[var.name].add(label)
    for varname in violators:
        labels = where[varname]
        # ``_fresh_vars``: fresh names for the assignments to the variable
        states = _ssa._make_states(blocks)
        states["varname"] = varname
        states["defmap"] = defmap = defaultdict(list)
        blocks = _ssa_rewrite(blocks, states, _ssa._FreshVarHandler(), labels)
        # ``_fix_ssa_vars``: each use re-pointed to its reaching definition
        states = _ssa._make_states(blocks)
        states["varname"] = varname
        states["defmap"] = defmap
        states["phimap"] = phimap = defaultdict(list)
        states["cfg"] = cfg
        states["phi_locations"] = _ssa._compute_phi_locations(df_plus, defmap)
        newblocks = _ssa_rewrite(blocks, states, _ssa._FixSSAVars(cache_list_vars), labels)
        for label, philist in phimap.items():
            curblk = newblocks[label]
            if curblk is blocks[label]:  # a kept block: a new one, as numba's pass makes
                fresh = ir.Block(scope=curblk.scope, loc=curblk.loc)
                fresh.body = list(curblk.body)
                newblocks[label] = curblk = fresh
            curblk.body = philist + curblk.body
        blocks = newblocks
    if compute_cfg_from_blocks(blocks) != cfg:
        raise errors.CompilerError("CFG mutated in SSA pass")
    return blocks


@register_pass(mutates_CFG=True, analysis_only=False)
class _SSAOnce(_up.ReconstructSSA):
    """``ReconstructSSA`` with :func:`_run_ssa` (same name, same IR)."""

    _name = "reconstruct_ssa"

    def run_pass(self, state):
        # numba 0.68's ``ReconstructSSA.run_pass`` with this module's ``_run_ssa``
        state.func_ir.blocks = _run_ssa(state.func_ir.blocks)
        self._patch_locals(state)
        state.func_ir._definitions = ir_utils.build_definitions(state.func_ir.blocks)
        postproc.PostProcessor(state.func_ir).run(emit_dels=False)
        if config.DEBUG or config.DUMP_SSA:
            print(f"SSA IR DUMP: {state.func_ir.func_id.func_qualname}".center(80, "-"))
            state.func_ir.dump()
        return True


#: numba's passes and the ones horizon's pipeline runs in their place
_OURS = {_up.InlineInlinables: _InlineOnce, _up.ReconstructSSA: _SSAOnce}


class _Compiler(compiler.CompilerBase):
    """numba's default nopython pipeline with :class:`_InlineOnce` for its inliner."""

    def define_pipelines(self):
        # numba caches the compiled ``@overload`` implementations a kernel calls
        # (``np.empty``, ``min``, ...) by argument types *and* the caller's flags (the
        # top of the ``ConfigStack``, a copy of this compilation's flags), so a
        # :func:`jit_internal` kernel, which differs from a :func:`jit` one only in
        # ``no_cpython_wrapper``, compiled its own copy of each. An overload inherits
        # only nrt, fastmath, error_model and forceinline from that entry, and nothing
        # in numba reads ``no_cpython_wrapper`` from it (the wrapper is decided by
        # ``self.state.flags``), so the entry is given one value for all kernels: one
        # compilation of each overload, the same machine code.
        stack = ConfigStack()
        if stack:
            stack.top().no_cpython_wrapper = False
        pm = compiler.DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.passes = [(_OURS.get(p, p), d) for p, d in pm.passes]
        pm.finalize()
        return [pm]


# numba's internals the pass reuses (present from 0.59 to 0.68 at least); without one of
# them, numba's own pipeline (slower to compile, the same code). The pass copies numba
# 0.68's ``inline_ir`` line for line, so it is used only on the numba minor version it was
# checked against (``tests/test_numba_pipeline.py`` compares the LLVM code with numba's);
# on any other version numba's own inliner runs.
_CHECKED_NUMBA = ("0.68",)
_SSA_NEEDS = ("_iterated_domfronts", "_find_defs_violators", "_CacheListVars", "_make_states",
              "_FreshVarHandler", "_FixSSAVars", "_compute_phi_locations")
if not all(hasattr(_ssa, name) for name in _SSA_NEEDS):
    del _OURS[_up.ReconstructSSA]
_NEEDS = ("add_offset_to_labels", "simplify_CFG", "_get_all_scopes",
          "_created_inlined_var_name", "replace_vars", "_get_callee_args",
          "_replace_args_with", "next_label", "find_topo_order", "_replace_returns",
          "_add_definitions", "callee_ir_validator")
if (numba.__version__.startswith(_CHECKED_NUMBA)
        and all(hasattr(_icc, name) for name in _NEEDS)
        and hasattr(ir_utils, "_the_max_label")):
    _OPTS["pipeline_class"] = _Compiler

_jit = numba.njit(**_OPTS)
_jit_internal = numba.njit(**_OPTS, no_cpython_wrapper=True)


def jit(func):
    """Decorator for serial kernels."""
    return _by_type(_jit(func))


def jit_internal(func):
    """Decorator for kernels called only from other kernels (never from Python): no
    Python wrapper is lowered and compiled for them."""
    return _by_type(_jit_internal(func))


def jit_internal_literal(func):
    """:func:`jit_internal` for a kernel whose literal arguments select code at compile
    time (``_curve_eval``'s ``want_grad``: one specialisation with and one without the
    gradient), so compiled once per literal value."""
    return no_fill_cache(_jit_internal(func))


_jit_inline = numba.njit(**_OPTS, inline="always")


def jit_inline(func):
    """Decorator for small helpers inlined into kernels (a few are called from Python
    as well, e.g. ``bspline.interp``: their cache loads as the kernels' do)."""
    return no_fill_cache(_jit_inline(func))


_jit_exact = numba.njit(**{**_OPTS, "fastmath": False})


def jit_exact(func):
    """Decorator for serial kernels that replace NumPy expressions and must round as
    NumPy does (no fast-math: a division stays a division, no multiply-add is fused)."""
    return _by_type(_jit_exact(func))


_jit_internal_no_nan = numba.njit(cache=False, nogil=True, no_cpython_wrapper=True,
                                  no_cfunc_wrapper=True, fastmath={"nnan", "nsz"})


def jit_internal_no_nan(func):
    """Decorator for a helper that only ever sees finite floats (its caller has
    checked): without NaN (``nnan``) LLVM vectorises a max/min reduction; signed zeros
    may come out either way (``nsz``), so only for values that are compared, not
    returned as data. No Python wrapper (kernels call it), and not inlined by numba:
    numba's inlining would give the body the caller's flags; as a call, LLVM inlines it
    with these flags kept."""
    return no_fill_cache(_jit_internal_no_nan(func))


def jit_parallel(func):
    """Decorator for kernels with a ``numba.prange`` outer loop."""
    return _by_type(numba.njit(**_OPTS, parallel=True)(func))


def jit_parallel_sized(min_size):
    """Decorator for a ``numba.prange`` kernel that pays only on large inputs: one body,
    two kernels, chosen per call by the size of the first argument (an array): serial
    below ``min_size`` elements, parallel from it. A small input (every first session,
    the tests, small volumes) compiles only the serial kernel, ~3x cheaper than the
    parallel one; results are the same (each prange iteration writes its own outputs).

    The serial kernel is compiled from a copy of the function under its own qualified
    name, so that the two have separate disk-cache entries (numba keys a cache entry by
    the function's name, signature and bytecode, not by ``parallel``).
    """
    def decorate(func):
        twin = pytypes.FunctionType(func.__code__, func.__globals__, func.__name__,
                                    func.__defaults__, func.__closure__)
        twin.__qualname__ = func.__qualname__ + "_serial"
        twin.__module__ = func.__module__
        twin.__doc__ = func.__doc__
        serial = jit(twin)
        parallel = jit_parallel(func)

        @functools.wraps(func)
        def kernel(*args):
            return (parallel if args[0].size >= min_size else serial)(*args)

        kernel.serial = serial
        kernel.parallel = parallel
        return kernel

    return decorate
