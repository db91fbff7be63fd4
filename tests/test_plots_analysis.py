"""The analysis figures (dualmm.plots.analysis): every figure draws something, with its panels."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

import dualmm.analysis as analysis
import dualmm.plots as plots
from dualmm.control.controller import NumericalMethodsController
from dualmm.tasks.formation import Formation
from dualmm.trajectories import paper


def pixel_std(figure) -> float:
    """Standard deviation of the rendered figure's pixels (0 for a blank canvas)."""
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    return float(np.asarray(canvas.buffer_rgba(), dtype=np.float64)[..., :3].std())


def test_every_figure_draws_something(robot, configurations, paper_run):
    comparison = analysis.compare_task_jacobians(robot, configurations[:8])
    sigma = analysis.task_singular_values(robot, configurations[:8])
    headings = np.linspace(0.0, math.pi, 30)
    sweep = {"paper": analysis.task_sigma_min(robot, [robot.configuration(psi=p) for p in headings], "paper")}
    t, e = analysis.linear_plant_errors(
        robot,
        NumericalMethodsController(0.05, 0.9),
        paper(Formation(robot).coordinates(robot.home)),
        duration=2.0,
    )
    figures = {
        "jacobian errors": plots.plot_jacobian_errors([comparison, comparison]),
        "singular values": plots.plot_task_singular_values(sigma),
        "conditioning maps": plots.plot_shape_conditioning_maps(n_azimuth=24, n_elevation=12),
        "sigma sweep": plots.plot_task_sigma_min(headings, sweep, "ψ [rad]"),
        "contraction": plots.plot_error_contraction(t, {"linear": e, "real": paper_run.e[: len(t)]}, 0.9),
        "solvers": plots.plot_solver_comparison({"a": paper_run, "b": paper_run}, "title", robot),
        "split": plots.plot_motion_split(robot, {"a": paper_run}),
    }
    panels = {"conditioning maps": 3, "solvers": 6, "split": 2, "contraction": 2}
    for name, figure in figures.items():
        assert pixel_std(figure) > 10.0, name
        assert len(figure.axes) >= panels.get(name, 1), name


def test_solver_comparison_leaves_out_the_wheel_panel_without_wheels(paper_run):
    no_wheels = dataclasses.replace(paper_run, limits={**paper_run.limits, "max_wheel_speed": None})
    assert len(plots.plot_solver_comparison({"run": no_wheels}).axes) == 4
    assert len(plots.plot_solver_comparison({"run": paper_run}).axes) == 5


def test_every_public_figure_function_imports_from_dualmm_plots():
    """`from dualmm.plots import plot_x` works for every public function of the package's files."""
    import inspect

    from dualmm.plots import analysis as analysis_figures
    from dualmm.plots import paper, plant_comparison

    for module in (paper, analysis_figures, plant_comparison):
        public = {
            name
            for name, obj in vars(module).items()
            if inspect.isfunction(obj) and obj.__module__ == module.__name__ and not name.startswith("_")
        }
        assert public <= set(module.__all__), (
            f"{module.__name__}: not in __all__: {public - set(module.__all__)}"
        )
        assert set(module.__all__) <= set(plots.__all__)
        for name in module.__all__:
            assert getattr(plots, name) is getattr(module, name)
