"""The composed loop (dualmm.loop.compose): the loop of seams' results to 1e-12, its generated module
and numba cache, the driver's chunks, stops and interruptions, and concurrent cold compilation."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from seam_comparison import assert_close

from dualmm.cli import main
from dualmm.control.controller import NumericalMethodsController
from dualmm.core import compile
from dualmm.errors import InvalidParameterError, KinematicsMismatchError
from dualmm.loop import compose, generated
from dualmm.loop.simulation import simulate
from dualmm.plants import IdealPlant
from dualmm.robots.bundled import YOUBOT5_URDF
from dualmm.robots.examples import load_example_robot
from dualmm.robots.loading import load_robot
from dualmm.tasks import FormationTask
from dualmm.tasks.formation import Formation
from dualmm.trajectories import FunctionTrajectory, line, paper


def _h0(robot, angles="spherical"):
    return Formation(robot, angles).coordinates(robot.home)


def _meeting(robot):
    """The tools brought together in 5 s: the formation turns singular (d → 1e-9 m, below its
    singular distance; hd with d = 0 is refused before a run) and the run stops."""
    h0 = _h0(robot)

    def towards_zero_distance(t):
        h = np.tile(h0, (np.size(t), 1))
        h[:, 3] = np.maximum(h0[3] * (1.0 - np.asarray(t) / 5.0), 1e-9)
        return h

    return FunctionTrajectory("meeting", towards_zero_distance, 8.0, {})


RUNS = {
    # name: (robot, trajectory, simulate's options, controller options)
    "default (actuated plant)": (load_robot, lambda r: paper(_h0(r)), {}, {}),
    "ideal plant": (load_robot, lambda r: paper(_h0(r)), {"plant": IdealPlant()}, {}),
    "weighted, euler, paper angles": (
        load_robot,
        lambda r: paper(_h0(r, "paper")),
        {"plant": IdealPlant("euler"), "angles": "paper", "integrator": "euler"},
        {"solver": "weighted", "weights": [4.0] * 3 + [1.0] * 8},
    ),
    "too fast line (saturation)": (
        load_robot,
        lambda r: line(_h0(r), displacement=(3.0, 0.0, 0.0), speed=1.0),
        {"duration": 8.0},
        {},
    ),
    "singular formation stop": (load_robot, _meeting, {}, {}),
    "pr2 (continuous joints)": (
        lambda: load_example_robot("pr2"),
        lambda r: paper(_h0(r)),
        {"duration": 10.0},
        {},
    ),
    "youbot5": (lambda: load_robot(YOUBOT5_URDF), lambda r: paper(_h0(r)), {"duration": 10.0}, {}),
}


def run_both(case):
    make_robot, make_trajectory, options, controller_options = RUNS[case]
    robot = make_robot()
    controller = NumericalMethodsController(0.05, 0.9, **controller_options)
    trajectory = make_trajectory(robot)
    return [
        simulate(robot, controller, trajectory, kinematics=kinematics, **options)
        for kinematics in ("auto", "pinocchio")
    ]


@pytest.mark.parametrize("case", list(RUNS))
def test_the_composed_loop_gives_the_loop_of_seams_to_1e_12(case):
    composed, seams = run_both(case)
    assert composed.parameters["kinematics"] == "compiled" and seams.parameters["kinematics"] == "pinocchio"
    assert (composed.status, composed.reason) == (seams.status, seams.reason)
    assert_close(composed, seams)
    assert composed.parameters["stages"]["host"] == seams.parameters["stages"]["host"]
    assert (
        seams.parameters["stages"]["compiled"] == []
        and "formation task" in composed.parameters["stages"]["compiled"]
    )
    ignored = {"kinematics": None, "stages": None}
    assert {**composed.parameters, **ignored} == {**seams.parameters, **ignored}


def test_the_cases_reach_what_they_are_named_for():
    saturated, _ = run_both("too fast line (saturation)")
    assert np.any(saturated.v_command[:-1, :3] != saturated.v[:-1, :3])  # the wheels saturate
    stopped, _ = run_both("singular formation stop")
    assert stopped.status == "stopped" and "SingularFormationError" in stopped.reason
    assert 0 < len(stopped.t) < 161


def test_an_interrupted_run_keeps_the_rows_it_computed(robot):
    """Ctrl-C (KeyboardInterrupt) from the callback at step 100: 101 rows, those of the loop of seams."""
    trajectory, controller = paper(_h0(robot)), NumericalMethodsController(0.05, 0.9)
    seen: dict[str, list[int]] = {"auto": [], "pinocchio": []}

    def results():
        for kinematics in seen:

            def interrupt(k, t, q, v, kinematics=kinematics):
                seen[kinematics].append(k)
                if k == 100:
                    raise KeyboardInterrupt

            yield simulate(robot, controller, trajectory, callback=interrupt, kinematics=kinematics)

    composed, seams = results()
    assert seen["auto"] == seen["pinocchio"] == list(range(101))  # every step, in order
    assert composed.status == seams.status == "interrupted" and composed.reason == seams.reason
    assert len(composed.t) == 101 and composed.parameters["kinematics"] == "compiled"
    assert_close(composed, seams)


def test_ctrl_c_during_a_compiled_chunk_keeps_every_row_done(robot, monkeypatch):
    """SIGINT while the compiled loop runs a chunk (no callback: chunks of ≈ 0.1 s): the run ends
    "interrupted" at the end of that chunk with every row it computed, those of the loop of seams."""
    controller = NumericalMethodsController(0.05, 0.9)
    simulate(robot, controller, paper(_h0(robot)), duration=1.0, plant=IdealPlant())  # compiled first:
    original = compose.ComposedSteps.advance  # the signal lands in a running chunk, not in numba
    timers: list[threading.Timer] = []

    def advance(self, start, stop):
        if not timers:  # the signal 0.02 s into the loop (its 400 001 steps take ≈ 0.2 s)
            timers.append(threading.Timer(0.02, os.kill, (os.getpid(), signal.SIGINT)))
            timers[0].start()
        original(self, start, stop)

    monkeypatch.setattr(compose.ComposedSteps, "advance", advance)
    # Ctrl-C raises KeyboardInterrupt here, whatever handler an earlier test of this process left
    # (the CLI's, which ignores SIGINT once the command is done)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        result = simulate(robot, controller, paper(_h0(robot)), duration=20000.0, plant=IdealPlant())
    finally:
        signal.signal(signal.SIGINT, previous)
    timers[0].join()
    rows = len(result.t)
    assert result.status == "interrupted" and 1000 < rows < 400_001, (result.status, rows)
    assert result.reason.startswith(f"t = {rows * 0.05:.6g} s (step {rows}): interrupted")  # the next step
    assert np.all(result.solver_status == "ok")
    seams = simulate(
        robot,
        controller,
        paper(_h0(robot)),
        duration=(rows - 1) * 0.05,
        plant=IdealPlant(),
        kinematics="pinocchio",
    )
    assert_close(result, seams)


class _UsersFormation(FormationTask):
    """A user's own Python task (here the formation's formula): a host stage, never composed."""


def test_kinematics_pinocchio_forced_and_compiled_refused_where_the_loop_does_not_apply(robot):
    trajectory = paper(_h0(robot))
    users = _UsersFormation(robot)
    with pytest.raises(InvalidParameterError, match="kinematics"):
        simulate(
            robot,
            NumericalMethodsController(0.05, 0.9, solver="qp"),
            trajectory,
            duration=0.2,
            task=users,
            kinematics="compiled",
        )
    with pytest.raises(InvalidParameterError, match="kinematics"):
        simulate(robot, NumericalMethodsController(0.05, 0.9), trajectory, duration=0.2, kinematics="numba")
    hosted = simulate(
        robot, NumericalMethodsController(0.05, 0.9, solver="qp"), trajectory, duration=0.2, task=users
    )
    assert hosted.parameters["kinematics"] == "pinocchio"
    qp = simulate(robot, NumericalMethodsController(0.05, 0.9, solver="qp"), trajectory, duration=0.2)
    assert qp.parameters["kinematics"] == "compiled"
    forced = simulate(
        robot,
        NumericalMethodsController(0.05, 0.9, solver="qp"),
        trajectory,
        duration=0.2,
        kinematics="pinocchio",
    )
    assert forced.parameters["kinematics"] == "pinocchio"


def test_a_model_the_compiled_kinematics_do_not_cover_runs_on_pinocchio(robot, monkeypatch):
    composed = simulate(robot, NumericalMethodsController(0.05, 0.9), paper(_h0(robot)), duration=3.0)
    monkeypatch.setattr(compose, "compiled_kinematics_supports", lambda model: False)
    uncovered = load_robot(visuals=False)  # a robot compose has not seen (it keeps each robot's table)
    fallback = simulate(uncovered, NumericalMethodsController(0.05, 0.9), paper(_h0(robot)), duration=3.0)
    assert (
        fallback.parameters["kinematics"] == "pinocchio" and composed.parameters["kinematics"] == "compiled"
    )
    assert_close(composed, fallback)


def test_kinematics_that_disagree_with_pinocchio_at_q0_fall_back_with_a_warning(robot, monkeypatch):
    def disagree(*args, **kwargs):
        raise KinematicsMismatchError("the compiled kinematics disagree with Pinocchio")

    monkeypatch.setattr(compose, "check_against_pinocchio", disagree)
    with pytest.warns(RuntimeWarning, match="keeps Pinocchio's kinematics"):
        result = simulate(robot, NumericalMethodsController(0.05, 0.9), paper(_h0(robot)), duration=0.5)
    assert result.parameters["kinematics"] == "pinocchio" and result.status == "completed"
    with pytest.raises(KinematicsMismatchError):
        simulate(
            robot,
            NumericalMethodsController(0.05, 0.9),
            paper(_h0(robot)),
            duration=0.5,
            kinematics="compiled",
        )


def test_the_generated_module_is_cached_where_numba_keeps_its_index(robot):
    simulate(robot, NumericalMethodsController(0.05, 0.9), paper(_h0(robot)), duration=0.5)
    loops = [loop for loop in generated._LOADED.values() if "actuated plant" in loop.module.__doc__]
    assert loops, "the default run's loop was generated"
    loop = loops[0]
    assert loop.path.parent == generated.folder() and loop.path.read_text(encoding="utf-8").startswith(
        '"""A composed'
    )
    assert sys.modules[loop.module.__name__] is loop.module
    assert loop.cached and generated.index_path(loop.path, loop.run).is_file()
    assert list(loop.path.parent.parent.glob(f"*/{loop.path.stem}.run-*.nbi")) == [
        generated.index_path(loop.path, loop.run)
    ]


def test_the_module_key_covers_every_kernel_the_loop_reaches():
    """The loop's kernels call kernels of other modules (inlined): their sources are in the key."""
    modules = compile.kernel_modules(["dualmm.control.law", "dualmm.tasks._formation_kernels"])
    assert {"dualmm.control.law", "dualmm.core.angles", "dualmm.tasks._formation_kernels"} <= set(modules)
    assert "dualmm.kinematics.tool_kinematics" in modules  # via tools_and_formation_into


_COMPILED_HERE = """
import json, sys
from pathlib import Path
from dualmm.cli import main
code = main(sys.argv[2:])
compiled = []  # (kernel, signature) this process compiled: numba's cache misses of its dispatchers
for name, module in list(sys.modules.items()):
    if name.startswith(("dualmm.", "dualmm_loop_")):
        for value in list(vars(module).values()):
            function = getattr(value, "py_func", None)
            if getattr(function, "__module__", None) == name:
                misses = getattr(value, "_cache_misses", {})
                compiled += [f"{name}.{function.__qualname__}{signature}" for signature in misses]
Path(sys.argv[1]).write_text(json.dumps(compiled))
sys.exit(code)
"""
"""``python -c`` of a ``dualmm`` command (argv[2:]) that writes the kernels it compiled to argv[1]."""


def test_four_concurrent_first_runs_on_an_empty_cache_compile_once_and_agree(tmp_path):
    """4 processes at once on one empty NUMBA_CACHE_DIR: every one exits 0 with the same arrays, the
    notice printed by at least one, and each kernel and loop compiled by one of them only (the others
    wait for it and load it from the cache); a fifth, warm, prints nothing about compiling and
    compiles nothing."""
    environment = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def start(name):
        out = tmp_path / name
        command = [
            sys.executable,
            "-c",
            _COMPILED_HERE,
            str(tmp_path / f"{name}.json"),
            "simulate",
            "--duration",
            "1",
            "--no-plots",
            "--no-html",
            "--out",
            str(out),
        ]
        return out, subprocess.Popen(
            command, env=environment, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )

    runs = [start(f"run{i}") for i in range(4)]
    outputs = [(out, *process.communicate(timeout=900), process.returncode) for out, process in runs]
    for _, _, stderr, code in outputs:
        assert code == 0, stderr
        assert "Traceback" not in stderr, stderr
    assert any(generated.COMPILING_NOTICE in stderr for _, _, stderr, _ in outputs)
    arrays = [dict(np.load(out / "result.npz", allow_pickle=False)) for out, *_ in outputs]
    for other in arrays[1:]:
        assert other.keys() == arrays[0].keys()
        for name, values in arrays[0].items():
            if name != "metadata":  # its JSON holds each run's wall time
                np.testing.assert_array_equal(other[name], values, err_msg=name)
    summary = json.loads((outputs[0][0] / "summary.json").read_text())
    assert summary["parameters"]["kinematics"] == "compiled"
    compiled = [json.loads((tmp_path / f"run{i}.json").read_text()) for i in range(4)]
    every = [kernel for kernels in compiled for kernel in kernels]
    assert any(kernel.startswith("dualmm_loop_") for kernel in every)
    assert any(kernel.startswith("dualmm.kinematics.compiled.frames_into") for kernel in every)
    twice = sorted({kernel for kernel in every if every.count(kernel) > 1})
    assert twice == [], f"compiled by more than one of the 4 processes: {twice}"
    _, warm = start("warm")
    _, stderr = warm.communicate(timeout=600)
    assert warm.returncode == 0, stderr
    assert generated.COMPILING_NOTICE not in stderr and "compiling" not in stderr
    assert json.loads((tmp_path / "warm.json").read_text()) == []


def test_the_default_run_of_the_command_line_takes_the_composed_loop(tmp_path):
    assert main(["simulate", "--out", str(tmp_path / "run"), "--no-plots", "--no-html"]) == 0
    summary = json.loads(Path(tmp_path / "run" / "summary.json").read_text())
    assert summary["parameters"]["kinematics"] == "compiled"
