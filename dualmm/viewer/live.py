"""The live views of the command line: ``dualmm view RESULT.npz`` and ``dualmm simulate --meshcat``."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

import numpy as np
import numpy.typing as npt

from ..core.checks import positive_int
from ..model.robot import Robot
from .server import LoopbackServer
from .visualizer import ResultLike, Visualizer

__all__ = ["LiveView", "live_callback", "view"]


def view(result: ResultLike, robot: Robot, speed: float = 1.0, stream: TextIO | None = None) -> int:
    """Serve ``result`` in Meshcat until interrupted: print the URL, play the run, wait.

    The browser plays the run once and holds the last frame; its "Animations" controls replay and
    seek. Ctrl-C (SIGINT) ends the wait; the server process is ended on the way out.

    Args:
        result: the run (``t``, ``q``, ``hd``, ``h``), e.g. ``Result.load(path)``.
        robot: the robot it was computed with.
        speed: playback speed (2 = twice real time).
        stream: where to print the URL (default: stdout).

    Returns:
        The exit status: 0 after Ctrl-C, 1 if the server process died.

    Raises:
        InvalidArrayError: malformed result.
        ViewerServerError: the server could not start.
    """
    stream = sys.stdout if stream is None else stream
    with LoopbackServer() as server, Visualizer(robot, server=server) as viz:
        viz.play(result, speed=speed)
        print(f"Meshcat viewer at {viz.url}  (Ctrl-C to stop)", file=stream, flush=True)
        try:
            while server.running:
                time.sleep(0.2)
        except KeyboardInterrupt:
            print("viewer stopped", file=stream, flush=True)
            return 0
    print("the Meshcat server process ended unexpectedly", file=sys.stderr)
    return 1


class LiveView:
    """A simulation callback ``callback(k, t_k, q_k, v_k)`` that shows each step in Meshcat.

    Args:
        robot: the simulated robot.
        trajectory: anything with ``sample(t) -> hd (6,)`` (a ``dualmm.trajectories.Trajectory``):
            draws the desired path and point as the run goes; None draws neither.
        every: show one step in ``every`` (the paths still get every shown step).
        stream: where to print the URL (default: stdout).

    Attributes:
        visualizer: the :class:`Visualizer` (its server ends with the process, or :meth:`close`).
    """

    def __init__(
        self, robot: Robot, trajectory: Any = None, every: int = 1, stream: TextIO | None = None
    ) -> None:
        self.every = positive_int("every", every)
        self.trajectory = trajectory
        self.visualizer = Visualizer(robot)
        stream = sys.stdout if stream is None else stream
        print(f"Meshcat viewer at {self.visualizer.url}", file=stream, flush=True)

    def __call__(self, k: int, t: float, q: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> None:
        if k % self.every:
            return
        hd_point = None
        if self.trajectory is not None:
            hd_point = np.asarray(self.trajectory.sample(float(t)), dtype=np.float64).reshape(-1)[:3]
        self.visualizer.update(q, hd_point)

    def close(self) -> None:
        """End the viewer and its server."""
        self.visualizer.close()


def live_callback(robot: Robot, trajectory: Any = None, every: int = 1) -> LiveView:
    """The callback for ``simulate(..., callback=...)`` that shows the run live (:class:`LiveView`)."""
    return LiveView(robot, trajectory=trajectory, every=every)
