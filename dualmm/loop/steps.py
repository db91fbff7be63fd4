"""The steps of a run: what the simulation's chunked driver calls, and which runs compose.

:func:`dualmm.loop.simulation.simulate` runs every run through one driver,
:class:`dualmm.loop.driver.ComposedSteps`: the run's compiled stages (:mod:`dualmm.loop.compose`)
a chunk of steps a call where every stage compiles, its host stages
(:mod:`dualmm.loop.host_stages`) a step a call otherwise. Each step records row k of the run's series.
"""

from __future__ import annotations

from typing import Protocol

from ..control.controller import Controller, NumericalMethodsController
from ..plants import IdealPlant, Plant
from ..tasks import Task
from .host_stages import NonFinite
from .task_stages import compiled_task

__all__ = ["NonFinite", "Steps", "paper_loop"]


class Steps(Protocol):
    """The periods of a run: each records row k of Q, V, H, P (the tools' relative pose),
    statuses and the next state Q[k + 1].

    ``rows`` is the number of recorded rows (k + 1 once the state of step k is recorded); ``k`` the
    step under way (the one that failed or was interrupted, else the next).
    """

    @property
    def rows(self) -> int: ...

    @property
    def k(self) -> int: ...

    def advance(self, start: int, stop: int) -> None:
        """Steps start … stop − 1, in order. Raises DualmmError or NonFinite when a step fails."""

    def close(self) -> None:
        """After the last step: complete the records."""


def paper_loop(
    task: Task, controller: Controller, plant: Plant, plants: tuple[type[Plant], ...] = (IdealPlant,)
) -> bool:
    """Whether the run is the paper's loop the compiled stages cover: the formation task itself or
    a task whose stages compile (:func:`dualmm.loop.task_stages.compiled_task`: a stack of the
    formation and the grasp tasks), a NumericalMethodsController whose ``step`` is not overridden,
    the plant itself one of ``plants`` (the ideal plant by default). Its refinement, if any, is the
    controller's own (:class:`~dualmm.control.refinement.Refinement`, whose corrections the composed
    loop's refinement stage runs)."""
    if not compiled_task(task) or type(plant) not in plants:
        return False
    if not isinstance(controller, NumericalMethodsController):
        return False
    return type(controller).step is NumericalMethodsController.step
