"""How dualmm compiles its small numerical kernels (numba), and the one kernel every check uses.

numpy's per-call overhead dominates on arrays of a few entries (docs/DESIGN.md §8), so the loop's
small formulas are compiled, each beside its concept (the formation kernels with the formation
task, the solver kernels with the solvers, the bound kernels with the limits). A compiled kernel
takes positional arrays, output buffers included; callers use the typed, keyword-only wrapper next
to it, which allocates the outputs and turns codes into exceptions.

**Inlining.** A kernel called from another dualmm kernel is inlined there by numba (its IR, typed
in the caller). A kernel called from a generated module (a composed loop, a batch,
:mod:`dualmm.loop.generated`) is compiled once, on its own, cached, and called: the loop's
compilation types only the call, and LLVM inlines the compiled body into the loop (``alwaysinline``,
numba's ``forceinline``). So the kernels a test suite's fifty loops share are compiled once, not once
a loop (the cold suite's compilation: 1150 → 538 s of CPU, issue 22). :func:`compiled_inline`
kernels are inlined by numba into the loops too, with their own callees inlined into them (the step
measured faster so), and called, compiled once, from the package's kernels;
:func:`compiled_once` kernels (large ones that several compiled callers share) are never inlined by
numba, only by LLVM; :func:`out_of_line` kernels are never inlined (rare paths).

**Concurrent first calls.** The first call of a kernel from Python in a process loads or compiles it
under a file lock of that kernel (:func:`_lock_first_compilations`), as a loop's first call does
under the loop's (:mod:`dualmm.loop.generated`): processes that start at once on an empty cache
compile each kernel once, the others load it.

**The cache.** Compiled code is cached on disk (numba's ``cache=True``) in numba's cache folder,
``NUMBA_CACHE_DIR`` (:mod:`dualmm.core.numba_cache` sets it to a per-user folder unless the user
did), in one sub-folder a module and source, ``dualmm_kernels/<module>/<stamp>``
(:class:`_ModuleFolderLocator`), not one a file path as numba's own locator does: the installed
package and an editable checkout of the same source, two clones or a worktree load each other's
kernels instead of compiling them again. With no writable folder the kernels are compiled once per
process. numba keys a cache entry on the content of the kernel's own file; a kernel of this module's
decorators is keyed also on the files of the modules whose kernels it reaches
(:func:`kernel_modules`, :func:`dependency_stamp`), so that an edit to an inlined kernel in another
file compiles its callers again instead of loading stale code.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import math
import sys
import threading
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt
from numba.core import caching, cgutils, config, types
from numba.extending import intrinsic

from . import numba_cache  # sets numba's cache folder before any kernel is decorated
from .file_lock import locked

__all__ = [
    "all_finite",
    "all_finite_pair",
    "borrowed",
    "compiled",
    "compiled_inline",
    "compiled_once",
    "copy_into",
    "copy_matrix_into",
    "dependency_stamp",
    "keep_alive",
    "kernel_modules",
    "out_of_line",
    "read_only",
    "read_only_view",
    "update_with_source",
]

Function = TypeVar("Function", bound=Callable[..., Any])

_KERNEL_MODULES: set[str] = set()
"""The modules with kernels of this module's decorators (dualmm's, and any that use them)."""


def compiled(function: Function) -> Function:
    """``function`` compiled by numba in nopython mode on its first call (its signature kept for
    mypy), cached on disk when some cache directory is writable (else compiled once per process);
    division by zero gives inf/NaN as in numpy rather than raising. Called from another dualmm
    kernel it is inlined there by numba (:func:`_inlined_in_package`); called from a generated loop
    it is compiled once and inlined by LLVM (module docstring)."""
    return cast(
        "Function", _njit(function, error_model="numpy", inline=_inlined_in_package, forceinline=True)
    )


def compiled_inline(function: Function) -> Function:
    """:func:`compiled`, but inlined by numba into the generated loops too, its own callees inlined
    into it by numba as into any kernel of the package: for a kernel on every step whose LLVM-inlined
    copy made the loop slower (the minimum-norm solve: the default run's step 0.70 against 0.61 µs;
    measured again in session 10, 0.44–0.48 against 0.39–0.44× the bare Pinocchio calls, against
    the goal's 0.5). Its callees called compiled once instead (session 11, a88e4e3) cost the steps
    10–17 % (session 15) and the batched engine up to a fifth (session 17, the two versions at once
    on the two cores, swapped, four pairs: the default loop's minima 558–593 against 608–704 ns a
    step; a batch's 666–699 against 818–880 ns in three pairs, even in the fourth); the default
    loop's optimised function: 8281 LLVM instructions and 857 loads without the copies, 6630 and
    607 with them.
    The copies cost each loop 1–2 s more to compile (callees cached: the default loop 3.5–4.5
    against 2.4–3.5 s, the qp loop 7.0–9.8 against 5.0–6.0 s). Into the package's kernels (the
    per-call solvers, the refinement's correction) it is not copied: they call it compiled once,
    and LLVM inlines it."""
    return cast("Function", _njit(function, error_model="numpy", inline=_inlined_in_loops, forceinline=True))


def _njit(function: Callable[..., Any], **options: Any) -> Any:
    """numba's ``njit(nogil=True, **options)`` of ``function``, cached on disk when some cache
    directory is writable (its entries keyed on :func:`dependency_stamp` too), else compiled once per
    process."""
    _KERNEL_MODULES.add(function.__module__)
    dispatcher = numba.njit(nogil=True, **options)(function)
    try:  # what njit(cache=True) does (Dispatcher.enable_caching), with the dependencies' stamp
        dispatcher._cache = _KernelCache(function)
    except RuntimeError:  # numba found no writable cache directory
        return dispatcher
    _lock_first_compilations(dispatcher)
    return dispatcher


_COMPILING = threading.local()
"""``held``: this thread is inside a compilation of :func:`_lock_first_compilations`."""


def _lock_first_compilations(dispatcher: Any) -> None:
    """Wrap the compilation numba starts on a call from Python (``Dispatcher._compile_for_args``, which
    numba calls only when no compiled version matches the arguments: it loads one from the cache or
    compiles and saves it) in :func:`dualmm.core.file_lock.locked` on this kernel's lock file in
    numba's cache folder: of several processes calling the kernel first at once (a sweep's workers,
    two terminals), one compiles it and the others wait and load it. The compilations nested in it
    (the callees numba compiles to type it) take no lock of their own."""
    compile_for_args = dispatcher._compile_for_args
    name = f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__qualname__}"

    def compile_locked(*args: Any, **kwargs: Any) -> Any:
        if getattr(_COMPILING, "held", False):
            return compile_for_args(*args, **kwargs)
        folder = Path(numba_cache.configure()) / "dualmm_kernels"
        with contextlib.suppress(OSError):  # not writable: `locked` then takes no lock
            folder.mkdir(exist_ok=True)
        with locked(folder / f"{name}.lock"):
            _COMPILING.held = True
            try:
                return compile_for_args(*args, **kwargs)
            finally:
                _COMPILING.held = False

    dispatcher._compile_for_args = compile_locked


def _inlined(call: Any, caller: Any, callee: Any) -> bool:
    """numba's inlining decision for a call of a kernel from another compiled function: every call
    but one that unpacks ``*args`` (which numba's inliner does not take)."""
    return call.vararg is None


def _inlined_in_loops(call: Any, caller: Any, callee: Any) -> bool:
    """:func:`_inlined` where the caller is a generated module's function (a loop), not a kernel of
    the package, which calls the kernel compiled once (LLVM inlines it there)."""
    return _inlined(call, caller, callee) and caller.func_id.modname not in _KERNEL_MODULES


def _inlined_in_package(call: Any, caller: Any, callee: Any) -> bool:
    """:func:`_inlined` where the caller is a kernel of a module with kernels of these decorators
    (the package's, a :func:`compiled_inline` kernel included); not into a generated module's
    function, which calls the kernel compiled once."""
    return _inlined(call, caller, callee) and caller.func_id.modname in _KERNEL_MODULES


def kernel_modules(modules: Iterable[str]) -> list[str]:
    """The modules whose source kernels of ``modules`` depend on: those, and, transitively, the
    modules of the compiled kernels (numba dispatchers of these decorators) their globals hold."""
    seen: list[str] = []
    pending = list(modules)
    while pending:
        name = pending.pop()
        if name in seen:
            continue
        seen.append(name)
        module = sys.modules.get(name) or importlib.import_module(name)
        for value in list(vars(module).values()):
            function = getattr(value, "py_func", None)  # a numba dispatcher
            owner = getattr(function, "__module__", None)
            if isinstance(owner, str) and owner in _KERNEL_MODULES and owner not in seen:
                pending.append(owner)
    return sorted(seen)


_STAMPS: dict[str, str] = {}


def update_with_source(digest: Any, name: str) -> None:
    """The name of the imported module ``name`` and its source file's bytes into ``digest`` (a
    hashlib object)."""
    file = getattr(sys.modules[name], "__file__", None)
    digest.update(name.encode())
    if file is not None:
        digest.update(Path(file).read_bytes())


def dependency_stamp(module: str) -> str:
    """SHA-256 of the source files of :func:`kernel_modules` ``([module])`` (their names too), once
    a process per module: the part of a kernel's cache key numba does not compute."""
    stamp = _STAMPS.get(module)
    if stamp is None:
        digest = hashlib.sha256()
        for name in kernel_modules([module]):
            update_with_source(digest, name)
        stamp = _STAMPS[module] = digest.hexdigest()
    return stamp


def _stamped(locator: Any) -> Any:
    """numba's cache ``locator`` class whose source stamp also covers :func:`dependency_stamp`."""

    class Stamped(locator):  # type: ignore[misc, valid-type]
        def get_source_stamp(self) -> Any:
            return (super().get_source_stamp(), dependency_stamp(self.dualmm_module))

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            found = super().from_function(py_func, py_file)
            if found is not None:
                found.dualmm_module = py_func.__module__
            return found

    Stamped.__name__ = Stamped.__qualname__ = f"Stamped{locator.__name__}"
    return Stamped


class _ModuleFolderLocator(caching.UserProvidedCacheLocator):
    """numba's locator in its cache folder (``NUMBA_CACHE_DIR``, always set by
    :mod:`dualmm.core.numba_cache`), with the sub-folder named after the kernel's module and the
    content it depends on, ``dualmm_kernels/<module>/<first 16 hex digits of its dependency_stamp>``,
    instead of after the path of its file: copies of the same source at other paths (an install and
    an editable checkout, two clones, a worktree) load each other's compiled kernels, and copies of
    different sources (two versions, two branches) keep theirs apart, so that processes of both
    running at once never overwrite each other's files. numba checks the content again when it
    loads an entry (the source stamp: the SHA-256 of the kernel's file, with
    :func:`dependency_stamp`)."""

    def __init__(self, py_func: Any, py_file: str) -> None:
        super().__init__(py_func, py_file)
        folder = Path(config.CACHE_DIR) / "dualmm_kernels"  # type: ignore[attr-defined]  # set at numba import
        module = py_func.__module__
        self._cache_path = str(folder / module / dependency_stamp(module)[:16])


class _KernelCacheImpl(caching.CompileResultCacheImpl):
    _locator_classes = [  # noqa: RUF012  numba reads the class attribute
        _stamped(locator)
        for locator in (_ModuleFolderLocator, *caching.CompileResultCacheImpl._locator_classes)
    ]


class _KernelCache(caching.FunctionCache):
    """numba's cache of a compiled function, its entries invalid when a dependency's file changes."""

    _impl_class = _KernelCacheImpl


@intrinsic
def borrowed(typingctx: Any, array: Any) -> Any:
    """Inside a compiled function: the same array (data, shape, strides) without a reference to its
    memory, so that neither it nor any view of it (``A[k]``, ``A[i:j]``, an argument of an inlined
    kernel) is reference counted. numba counts every view's reference with an atomic increment and a
    decrement (``NRT_incref``/``NRT_decref``); in the composed loop, whose stages take a few dozen views
    a step, they were more than half of the step's time (benchmarks/README.md, issue 22).

    Safe only while something else holds the array: an argument of the function (its caller holds
    it for the call), or a local array the function keeps alive past its last borrowed use
    (:func:`keep_alive`). A borrowed array must not leave the function (returned, stored, boxed)."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context: Any, builder: Any, signature: Any, arguments: Any) -> Any:
        return _unreferenced_view(context, builder, array, array, arguments[0])

    return array(array), codegen


@intrinsic
def read_only(typingctx: Any, array: Any) -> Any:
    """Inside a compiled function: :func:`borrowed`, typed read only. numba compiles a kernel once a
    signature, and a read-only array is another type than a writable one; the per-call API passes
    read-only arrays (a Configuration's tools, a task's parameters), so a generated loop passes its
    own through this to the kernels it shares with it: one compilation serves both."""
    if not isinstance(array, types.Array):
        return None
    result = array.copy(readonly=True)

    def codegen(context: Any, builder: Any, signature: Any, arguments: Any) -> Any:
        return _unreferenced_view(context, builder, array, result, arguments[0])

    return result(array), codegen


def read_only_view(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """``array`` itself if read only, else a read-only view of it (no copy): what a host caller
    passes a kernel that a Configuration's or a limit's read-only arrays reach too, so that numba
    compiles it for one signature (:func:`read_only` is the same inside compiled code)."""
    if not array.flags.writeable:
        return array
    view = array.view()
    view.flags.writeable = False
    return view


def _unreferenced_view(context: Any, builder: Any, source_type: Any, view_type: Any, value: Any) -> Any:
    """The LLVM value of an array of ``view_type`` with the data, shape and strides of the array
    ``value`` of ``source_type``, its memory not referenced (meminfo and parent NULL)."""
    source = context.make_array(source_type)(context, builder, value=value)
    view = context.make_array(view_type)(context, builder)
    for name in ("nitems", "itemsize", "data", "shape", "strides"):
        setattr(view, name, getattr(source, name))
    view.meminfo = cgutils.get_null_value(view.meminfo.type)  # NRT_incref/decref skip NULL
    view.parent = cgutils.get_null_value(view.parent.type)
    return view._getvalue()


def _keep_alive(array: npt.NDArray[Any]) -> None:
    """Nothing: a use of ``array`` that keeps a local array alive until this call (numba releases a
    local after its last use), past the loop that reads it through :func:`borrowed` views. Never
    inlined, so that the use stays."""


keep_alive = _njit(_keep_alive, inline="never", forceinline=False)


@compiled
def copy_into(source: npt.NDArray[np.float64], target: npt.NDArray[np.float64]) -> None:
    """target[i] = source[i] for the (n,) arrays: ``target[:] = source`` without numba's shape check,
    whose error message alone took 1.5 s to compile in each loop that assigned an array."""
    for i in range(target.shape[0]):
        target[i] = source[i]


@compiled
def copy_matrix_into(source: npt.NDArray[np.float64], target: npt.NDArray[np.float64]) -> None:
    """target[i, j] = source[i, j] for the (m, n) arrays (:func:`copy_into`'s, in two dimensions)."""
    for i in range(target.shape[0]):
        for j in range(target.shape[1]):
            target[i, j] = source[i, j]


def compiled_once(function: Function) -> Function:
    """:func:`compiled`, but never inlined by numba, in the package's kernels either: compiled once
    (per signature), cached, called, and inlined by LLVM (``alwaysinline``). For a large kernel that
    several compiled callers share (the refinement's correction: the composed loop's stage and the
    per-call corrections), so that its IR is typed and lowered once, not once per caller."""
    return cast("Function", _njit(function, error_model="numpy", inline="never", forceinline=True))


def out_of_line(function: Function) -> Function:
    """:func:`compiled` but never inlined, by numba or by LLVM: compiled once and called. For a kernel
    on a rare path (σ_min by LAPACK, the qp's steps 2–3), and for the tools' kinematics
    (:func:`dualmm.kinematics.compiled.frames_into`): its inlined copy cost 2.5–3.5 s of CPU to compile
    in every generated loop, its call 1.5–2.5 % of the default run's step
    (``benchmarks/out_of_line.py frames_into``)."""
    return cast("Function", _njit(function, error_model="numpy", inline="never", forceinline=False))


@compiled
def all_finite(flat: npt.NDArray[np.float64]) -> bool:
    """Whether every entry of the 1-D array ``flat`` is finite (no NaN, no ±inf)."""
    for value in flat:
        if not math.isfinite(value):
            return False
    return True


@compiled
def all_finite_pair(first: npt.NDArray[np.float64], second: npt.NDArray[np.float64]) -> bool:
    """Whether every entry of both 1-D arrays is finite: one compiled pass over two arrays."""
    return all_finite(first) and all_finite(second)
