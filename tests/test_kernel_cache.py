"""How dualmm's kernels are inlined and cached (dualmm.core.compile): numba inlines a kernel into
another kernel, LLVM inlines the once-compiled kernel into a generated loop, and a kernel's cache
entry is keyed on the files of the kernels it inlines too."""

from __future__ import annotations

import importlib
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import numpy as np

from dualmm.core import compile
from dualmm.core.bounds import VelocityBounds, intersect_into
from dualmm.core.compile import read_only, read_only_view
from dualmm.kinematics.configuration import Configuration, tool_positions
from dualmm.scene.carried_object import CarriedObject, object_frame_into
from dualmm.tasks._formation_kernels import convention_code, formation_into, formation_task_one
from dualmm.tasks._grasp_geometry import check_tool_axis
from dualmm.tasks._grasp_kernels import twist_into
from dualmm.tasks.formation import Formation, formation_coordinates
from dualmm.tasks.formation_task import FormationTask
from dualmm.tasks.object_twist_task import ObjectTwistTask

ROOT = Path(__file__).resolve().parents[1]

INNER = """
from dualmm.core.compile import compiled


@compiled
def inner(x):
    return x + {increment}
"""

OUTER = """
from dualmm.core.compile import compiled
from probe_kernels.inner import inner


@compiled
def outer(x):
    return 2.0 * inner(x)
"""

LOOP = """
import numba

from probe_kernels.outer import outer


@numba.njit(error_model="numpy")
def run(x):
    total = 0.0
    for _ in range(3):
        total += outer(x)
    return total
"""


def _package(root: Path, increment: float) -> None:
    package = root / "probe_kernels"
    package.mkdir(exist_ok=True)
    (package / "__init__.py").write_text("", encoding="utf-8")
    (package / "inner.py").write_text(INNER.format(increment=increment), encoding="utf-8")
    (package / "outer.py").write_text(OUTER, encoding="utf-8")
    (root / "probe_loop.py").write_text(LOOP, encoding="utf-8")


def _outer_in_a_new_process(root: Path, cache: Path) -> tuple[float, int]:
    """outer(1.0) in a fresh process on ``cache``, and numba's count of cache hits for it."""
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(root)!r})
        from probe_kernels.outer import outer
        value = outer(1.0)
        print(value, sum(outer.stats.cache_hits.values()))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        env={**os.environ, "NUMBA_CACHE_DIR": str(cache)},
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    value, hits = done.stdout.split()
    return float(value), int(hits)


def test_an_edit_to_an_inlined_kernel_in_another_file_compiles_its_callers_again(tmp_path):
    """outer (outer.py) inlines inner (inner.py). numba keys outer's cache entry on outer.py alone;
    dualmm's stamp adds inner.py, so editing inner compiles outer again (and the next run loads it)."""
    root, cache = tmp_path / "source", tmp_path / "cache"
    root.mkdir()
    _package(root, 1.0)
    assert _outer_in_a_new_process(root, cache) == (4.0, 0)  # 2 (1 + 1), compiled
    assert _outer_in_a_new_process(root, cache) == (4.0, 1)  # loaded from the cache
    _package(root, 2.0)  # inner.py edited, outer.py as it was
    assert _outer_in_a_new_process(root, cache) == (6.0, 0)  # 2 (1 + 2): compiled again, not stale
    assert _outer_in_a_new_process(root, cache) == (6.0, 1)


def test_kernels_inline_into_kernels_and_a_loop_calls_them_compiled_once(tmp_path, monkeypatch):
    """In a kernel's module a kernel call is inlined by numba (inner never compiled on its own); a
    generated module's function calls the kernel compiled once (outer has its own compilation) and
    LLVM inlines it (no call of outer left in the loop's optimised IR)."""
    _package(tmp_path, 1.0)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    for name in ("probe_kernels", "probe_kernels.inner", "probe_kernels.outer", "probe_loop"):
        sys.modules.pop(name, None)
    loop = importlib.import_module("probe_loop")
    inner = importlib.import_module("probe_kernels.inner").inner
    outer = importlib.import_module("probe_kernels.outer").outer
    assert loop.run(1.0) == 12.0
    assert outer.signatures and not inner.signatures
    assert {"probe_kernels.inner", "probe_kernels.outer"} <= compile._KERNEL_MODULES
    assert compile.kernel_modules(["probe_kernels.outer"]) == ["probe_kernels.inner", "probe_kernels.outer"]
    (loop_library,) = [compiled_loop.library for compiled_loop in loop.run.overloads.values()]
    outer_library = outer.overloads[outer.signatures[0]].library
    assert outer_library in loop_library._linking_libraries  # the loop links outer compiled once …
    (ir,) = loop.run.inspect_llvm().values()
    mangled = re.escape(outer.overloads[outer.signatures[0]].fndesc.mangled_name)
    assert not re.search(rf"call [^\n]*@\"?{mangled}", ir)  # … and LLVM inlined it: not called
    assert isinstance(loop.run, numba.core.registry.CPUDispatcher)


def test_a_dependency_stamp_covers_the_files_of_the_kernels_a_module_reaches():
    """The stamp of the formation kernels' module covers the tools' kinematics and the Lie kernels
    they call, and is computed once a process (memoised)."""
    modules = compile.kernel_modules(["dualmm.tasks._formation_kernels"])
    assert modules == [
        "dualmm.core.compile",
        "dualmm.core.lie",
        "dualmm.kinematics.tool_kinematics",
        "dualmm.tasks._formation_kernels",
    ]
    stamp = compile.dependency_stamp("dualmm.tasks._formation_kernels")
    assert re.fullmatch("[0-9a-f]{64}", stamp)
    assert compile.dependency_stamp("dualmm.tasks._formation_kernels") == stamp


def _all_finite_in_a_new_process(root: Path, cache: Path) -> tuple[str, int, int]:
    """``all_finite`` of dualmm's copy at ``root`` called in a fresh process on ``cache``: the file
    it came from and numba's counts of cache hits and misses (compilations) for it."""
    script = textwrap.dedent(
        """
        import numpy as np
        from dualmm.core import compile
        assert compile.all_finite(np.ones(3))
        stats = compile.all_finite.stats
        print(compile.__file__, sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        env={**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(cache)},
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    file, hits, misses = done.stdout.split()
    return file, int(hits), int(misses)


def test_copies_of_the_same_source_at_other_paths_share_the_cache_and_an_edited_copy_does_not(tmp_path):
    """numba names a cache folder after the kernel file's path; dualmm after the kernel's module
    and the content it depends on, so the package at another path (an install beside an editable
    checkout, a second clone) loads what the first compiled, while a copy whose source differs
    compiles its own, into a folder of its own."""
    cache = tmp_path / "cache"
    copies = [tmp_path / name for name in ("first", "second", "edited")]
    ignore = shutil.ignore_patterns("__pycache__")
    for copy in copies:
        shutil.copytree(ROOT / "dualmm", copy / "dualmm", ignore=ignore)
    edited = copies[2] / "dualmm" / "core" / "compile.py"
    edited.write_text(edited.read_text(encoding="utf-8") + "\n# edited\n", encoding="utf-8")

    file, hits, misses = _all_finite_in_a_new_process(copies[0], cache)
    assert file.startswith(str(copies[0])) and (hits, misses) == (0, 1)  # compiled
    file, hits, misses = _all_finite_in_a_new_process(copies[1], cache)
    assert file.startswith(str(copies[1])) and (hits, misses) == (1, 0)  # the first copy's, loaded
    file, hits, misses = _all_finite_in_a_new_process(copies[2], cache)
    assert file.startswith(str(copies[2])) and (hits, misses) == (0, 1)  # other source: compiled
    assert len(list((cache / "dualmm_kernels" / "dualmm.core.compile").iterdir())) == 2  # two sources
    assert not list(cache.glob("core_*"))  # numba's folder of the file's path ("core_<sha1 of the path>")


@numba.njit
def _twist_as_a_loop_calls_it(p_tools, R_tools, J_tools, column, h, J):
    """A generated loop's call of the twist kernel on its own (writable) arrays."""
    return twist_into(read_only(p_tools), read_only(R_tools), read_only(J_tools), column, h, J)


def test_read_only_gives_a_loop_the_per_call_compilation_of_a_kernel(robot):
    """numba compiles a kernel once a signature, and a read-only array is another type: the per-call
    task passes a Configuration's read-only tools, a loop its writable ones through ``read_only``,
    which the kernel's compilation for the per-call API serves (no second signature), with the same
    bits and the arrays' data unchanged."""
    configuration = Configuration(robot, robot.home)
    task = ObjectTwistTask(robot)
    h, J = task.compute(configuration)
    signatures = list(twist_into.signatures)
    tools = [np.array(a) for a in (configuration.p_tools, configuration.R_tools, configuration.J_tools)]
    assert all(array.flags.writeable for array in tools)
    h_loop, J_loop = np.empty_like(h), np.empty_like(J)
    code, _ = _twist_as_a_loop_calls_it(*tools, check_tool_axis(task.axis), h_loop, J_loop)
    assert code == 0 and twist_into.signatures == signatures
    assert np.array_equal(h_loop, h) and np.array_equal(J_loop, J)


@numba.njit
def _formation_as_a_loop_calls_it(p_tools, J_tools, convention, state, grad, h, J):
    """A generated loop's call of the formation kernel on its own (writable) tools
    (:func:`dualmm.loop.stages.formation_task`)."""
    return formation_into(read_only(p_tools), read_only(J_tools), convention, state, grad, h, J)


def test_the_formation_task_computes_by_the_loops_kernel_and_its_one_compilation(robot):
    """FormationTask.compute and Formation.coordinates call the composed loop's formation kernel
    with a Configuration's read-only tools; the loop passes its own through ``read_only``, so the
    compilation for the per-call API serves the loop (no second signature), with the bits of the
    free function's kernel (formation_task_one) and of formation_coordinates."""
    configuration = Configuration(robot, robot.home)
    for angles in ("spherical", "paper"):
        h, J = FormationTask(robot, angles).compute(configuration)
        signatures = list(formation_into.signatures)
        p_tools, J_tools = np.array(configuration.p_tools), np.array(configuration.J_tools)
        assert p_tools.flags.writeable and J_tools.flags.writeable
        h_loop, J_loop = np.empty(6), np.empty((6, robot.nv))
        code, _ = _formation_as_a_loop_calls_it(
            p_tools, J_tools, convention_code(angles), np.empty(6), np.empty((3, 3)), h_loop, J_loop
        )
        assert code == 0 and formation_into.signatures == signatures
        assert np.array_equal(h_loop, h) and np.array_equal(J_loop, J)
        h_free, J_free = formation_task_one(
            p1=p_tools[0], p2=p_tools[1], J1=J_tools[0, :3], J2=J_tools[1, :3], angles=angles
        )
        assert np.array_equal(h_free, h) and np.array_equal(J_free, J)
        h_coordinates = Formation(robot, angles).coordinates(robot.home)
        assert np.array_equal(h_coordinates, h)
        assert np.array_equal(formation_coordinates(*tool_positions(robot, robot.home), angles), h)


def test_read_only_view_is_the_array_or_a_read_only_view_of_it_never_a_copy():
    array = np.arange(6.0)
    view = read_only_view(array)
    assert not view.flags.writeable and np.shares_memory(view, array) and array.flags.writeable
    assert read_only_view(view) is view
    assert numba.typeof(view) == numba.typeof(array).copy(readonly=True)


def _read_only_arguments(kernel, positions):
    """Whether every compiled signature of ``kernel`` types the arguments at ``positions`` read only."""
    return all(all(not signature[i].mutable for i in positions) for signature in kernel.signatures)


def test_host_callers_give_the_object_frame_and_the_bounds_intersection_one_signature(robot):
    """A Configuration's tools and a limit's bounds are read only, the collision report's tools and
    another limit's bounds writable: the host callers pass both as read-only views, so numba compiles
    ``object_frame_into`` and ``intersect_into`` once (a pillar run compiled each twice), with the
    same numbers."""
    configuration = Configuration(robot, robot.home)
    carried = CarriedObject.between_tools(configuration.p_tools)
    frames = []
    for p_tools in (configuration.p_tools, np.array(configuration.p_tools)):
        frame = np.empty(12)
        carried.placement_into(p_tools, frame)
        frames.append(frame)
    assert np.array_equal(frames[0], frames[1])
    assert _read_only_arguments(object_frame_into, (0,))
    nv = robot.nv
    writable = VelocityBounds.box(np.full(nv, -1.0), np.full(nv, 2.0))
    frozen_lower, frozen_upper = np.full(nv, -2.0), np.full(nv, 1.0)
    frozen_lower.setflags(write=False)
    frozen_upper.setflags(write=False)
    frozen = VelocityBounds.box(frozen_lower, frozen_upper)
    assert writable.lower.flags.writeable and not frozen.lower.flags.writeable
    for first, second in ((writable, frozen), (frozen, writable)):
        combined = VelocityBounds.combine([first, second])
        assert np.array_equal(combined.lower, np.full(nv, -1.0))
        assert np.array_equal(combined.upper, np.full(nv, 1.0))
    assert _read_only_arguments(intersect_into, (2, 3))
