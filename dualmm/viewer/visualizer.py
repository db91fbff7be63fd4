"""The Meshcat scene of a dual-arm mobile manipulator carrying an object along a path.

What is drawn, under the Meshcat node ``/meshcat/dualmm``:

- ``robot``: the robot from its URDF visuals (through Pinocchio's ``MeshcatVisualizer``);
- ``carried``: the carried object, a bar from tool 1 to tool 2 (its length is d = ‖p2 − p1‖,
  it turns with the segment r = p2 − p1), with the formation segment p1–p2 drawn inside it; in
  the replay of a run whose plant recorded the object's pose (``result.extras["object_position"]``
  (K, 3) and ``["object_quaternion"]`` (K, 4) [w, x, y, z], the MuJoCo plant), the bar is drawn
  at that pose, so that its twist about the segment shows;
- ``midpoint``: the point of interest c = (p1 + p2)/2; ``target``: the desired point hd[:3];
- ``paths/desired``: the desired path of the point of interest (a line, drawn whole);
- ``paths/actual``, ``paths/tool1``, ``paths/tool2``: the paths of c and of the two tools,
  traced as the robot moves.

The scene (and Meshcat's grid, the floor) is offset so that the run is centred on the origin,
the point the camera orbits.

A *result* is any object with ``t`` (K,) [s], ``q`` (K, nq), ``hd`` (K, m) and ``h`` (K, m), m ≥ 3
(``hd[:, :3]`` and ``h[:, :3]`` are the desired and actual point of interest [m]), such as
:class:`dualmm.results.result.Result`.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from types import TracebackType
from typing import Any

import coal
import meshcat
import numpy as np
import numpy.typing as npt
import pinocchio as pin
from meshcat.animation import Animation, AnimationTrack

from ..core.atomic import write_text
from ..core.checks import as_array, positive_finite, positive_int
from ..errors import InvalidArrayError, InvalidParameterError
from ..kinematics.configuration import tool_positions
from ..model.robot import Robot
from ..results.collision_run import recorded_scene
from ..scene.obstacles import Scene
from ._pinocchio_meshcat import MeshcatVisualizer
from ._replay_geometry import (
    COLORS,
    ResultLike,
    draw_overlays,
    even_indices,
    object_poses,
    path_clip,
    platform_corners,
    pose_row,
    quaternions_xyzw,
    segment_frame,
)
from .legend import with_legend
from .obstacles import SCENE_ROOT, SceneDrawing
from .recorder import meshcat_viewer
from .server import LoopbackServer, ViewerServerError
from .trace import TracedPath

__all__ = ["COLORS", "ResultLike", "Visualizer"]


BACKGROUND = ([0.96, 0.96, 0.97], [0.78, 0.79, 0.82])
"""Top and bottom colours (RGB in [0, 1]) of the background gradient: neutral greys."""

ROOT = "dualmm"
ROBOT = f"{ROOT}/robot"
TRACED = ("actual", "tool1", "tool2")

_FIELD_OF_VIEW = math.radians(75.0)  # Meshcat's default camera, vertical
_VIEW_DIRECTION = np.array([0.75, -1.0, 0.65]) / np.linalg.norm([0.75, -1.0, 0.65])  # front right, above


class Visualizer:
    """Meshcat view of a :class:`~dualmm.model.robot.Robot`: live, animated, or exported as HTML.

    Starts its own :class:`~dualmm.viewer.server.LoopbackServer` (127.0.0.1, free ports) unless
    one is given, or ``offline``; :meth:`close` (or leaving a ``with`` block, or the interpreter's
    exit) ends it.

    Args:
        robot: the robot to draw.
        server: a running server to draw into (not closed by :meth:`close`); None starts one.
        offline: no server: the scene is built in this process
            (:class:`~dualmm.viewer.recorder.RecordingWindow`), for :meth:`save_html`,
            :meth:`static_html` and :meth:`render_static` only (no :attr:`url`: nothing is served).
        object_width: side of the carried bar's square cross-section [m].
        max_path_points: at most this many points per path of a result (evenly subsampled).

    Raises:
        InvalidParameterError: ``object_width`` or ``max_path_points`` not > 0.
        ViewerServerError: the server process could not start.

    Example::

        with Visualizer(robot) as viz:
            print(viz.url)
            viz.play(result)            # the browser plays the run; seek with its time slider
            viz.save_html(result, "replay.html")
    """

    def __init__(
        self,
        robot: Robot,
        *,
        server: LoopbackServer | None = None,
        offline: bool = False,
        object_width: float = 0.03,
        max_path_points: int = 2000,
    ) -> None:
        self.robot = robot
        self.max_path_points = positive_int("max_path_points", max_path_points)
        width = positive_finite("object_width", object_width)
        if offline and server is not None:
            raise InvalidParameterError("an offline Visualizer draws into no server; give server or offline")
        self._own_server = server is None and not offline
        self.server = LoopbackServer() if self._own_server else server
        try:
            self._build_scene(width)
        except BaseException:
            if self._own_server and self.server is not None:
                self.server.close()
            raise

    def _build_scene(self, width: float) -> None:
        robot = self.robot
        self.viewer = meshcat_viewer(self.server)
        self._robot = MeshcatVisualizer(robot.model, None, robot.visual_model)
        self._robot.initViewer(viewer=self.viewer)
        self._robot.loadViewerModel(rootNodeName=ROBOT)
        self._robot_nodes = [
            self._robot.getViewerNodeName(geometry, pin.GeometryType.VISUAL)
            for geometry in robot.visual_model.geometryObjects
        ]
        for node, geometry in zip(self._robot_nodes, robot.visual_model.geometryObjects):
            # Rigid placement on the node, mesh scale on the object below it: animation tracks
            # hold position and rotation only. Primitives keep the object matrix Pinocchio gave
            # them (a cylinder's turns meshcat's y axis onto the URDF's z axis).
            if not isinstance(geometry.geometry, coal.ShapeBase):
                self.viewer[node]["<object>"].set_transform(np.diag([*geometry.meshScale, 1.0]))
        # Meshcat's axes would mark the run's centre (see frame_camera), not the world's origin.
        self.viewer["/Axes"].set_property("visible", False)
        self.viewer["/Background"].set_property("top_color", BACKGROUND[0])
        self.viewer["/Background"].set_property("bottom_color", BACKGROUND[1])
        draw_overlays(self.viewer[ROOT], width)
        self.paths = {
            name: TracedPath(self.viewer[f"{ROOT}/paths/{name}"], COLORS[name])
            for name in ("desired", *TRACED)
        }
        self._result: dict[str, Any] | None = None
        self._scene: SceneDrawing | None = None
        self._animation_loaded = False
        self._live = False
        q_home = robot.home
        self.show(q_home)
        self.frame_camera(np.vstack(tool_positions(robot, q_home)), margin=1.0)

    # -- lifetime -------------------------------------------------------------------------------

    @property
    def url(self) -> str:
        """The page to open in a browser (``http://127.0.0.1:PORT/static/``); ViewerServerError when
        offline (nothing is served)."""
        if self.server is None:
            raise ViewerServerError("an offline Visualizer serves no page; save the replay with save_html")
        return self.server.web_url

    def close(self) -> None:
        """Disconnect and end the server process (if this visualiser started it). Idempotent."""
        if self.server is None:
            return
        self.viewer.window.zmq_socket.close(linger=0)
        if self._own_server:
            self.server.close()

    def __enter__(self) -> Visualizer:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()

    # -- one configuration ----------------------------------------------------------------------

    def show(self, q: npt.ArrayLike, hd_point: npt.ArrayLike | None = None) -> None:
        """Place the robot, the carried object, the midpoint (and the target point) at ``q``.

        Args:
            q: (nq,) configuration.
            hd_point: (3,) desired point of interest [m], world frame; None leaves it.

        Raises:
            InvalidArrayError: ``q`` or ``hd_point`` malformed.
        """
        self._stop_animation()
        q = self.robot.check_configuration(q)
        self._place(self.viewer, q, None if hd_point is None else as_array("hd_point", hd_point, (3,)))

    def show_scene(self, scene: Scene, t: float = 0.0) -> None:
        """Draw the obstacles of ``scene`` (replacing any drawn before), moving ones at time t [s];
        replays (:meth:`show_frame`, :meth:`record`) then move them with the run's time."""
        self.viewer[SCENE_ROOT].delete()
        self._scene = SceneDrawing(self.viewer, scene)
        self._scene.place(self.viewer, t)

    def set_robot_visible(self, visible: bool) -> None:
        """Show or hide the robot (the overlays stay)."""
        self.viewer[ROBOT].set_property("visible", bool(visible))

    def update(self, q: npt.ArrayLike, hd_point: npt.ArrayLike | None = None) -> None:
        """Live hook, one call per simulation step: show ``q`` and extend the traced paths.

        Costs a few dozen small messages, whatever the length of the run (the paths are re-sent
        in chunks). The first call after :meth:`load` clears the paths of that result.

        Args:
            q: (nq,) configuration.
            hd_point: (3,) desired point of interest [m]; extends the desired path when given.

        Raises:
            InvalidArrayError: ``q`` or ``hd_point`` malformed.
        """
        q = self.robot.check_configuration(q)
        if not self._live:
            for path in self.paths.values():
                path.set_points(np.empty((0, 3)))
            self._result = None
            self._live = True
        self.show(q, hd_point)
        p1, p2 = tool_positions(self.robot, q)
        for name, point in zip(TRACED, (0.5 * (p1 + p2), p1, p2)):
            self.paths[name].append(point)
        if hd_point is not None:
            self.paths["desired"].append(hd_point)

    # -- a result -------------------------------------------------------------------------------

    def load(self, result: ResultLike) -> None:
        """Draw the desired path of ``result``, prepare its traced paths, aim the camera, show
        its first frame; draw the scene it went through (``parameters["scene"]``,
        :mod:`dualmm.results.collision_run`).

        Raises:
            InvalidArrayError: ``result.t``, ``q``, ``hd`` or ``h`` of the wrong shape, or not finite.
        """
        self._stop_animation()
        scene = recorded_scene(getattr(result, "parameters", None) or {})  # a run through a scene
        if scene is not None:
            self.show_scene(scene)
        t = as_array("result.t", result.t, (None,))
        steps = len(t)
        if steps == 0:
            raise InvalidArrayError("result.t must hold at least one time; got an empty run")
        q = as_array("result.q", result.q, (steps, self.robot.nq))
        # any task led by the formation (formation+twist: 7 rows, object-pose: 12): its x, y, z rows
        # are the point of interest the replay draws
        labels = tuple(getattr(result, "labels", ("x", "y", "z")))[:3]
        if labels != ("x", "y", "z"):
            raise InvalidArrayError(
                f"the replay draws the point of interest, the task's first rows x, y, z; this result's "
                f"task starts with {list(labels)}"
            )
        hd = as_array("result.hd", result.hd, (steps, None))
        h = as_array("result.h", result.h, (steps, hd.shape[1]))
        path_rows = even_indices(steps, self.max_path_points)
        tools = np.array([np.vstack(tool_positions(self.robot, q[k])) for k in path_rows])  # (n, 2, 3)
        points = {
            "desired": hd[path_rows, :3],
            "actual": h[path_rows, :3],
            "tool1": tools[:, 0],
            "tool2": tools[:, 1],
        }
        for name, path in self.paths.items():
            path.set_points(points[name])
        self.paths["desired"].show(len(path_rows))
        poses = object_poses(result, steps)
        self._result = {"t": t, "q": q, "hd": hd, "path_rows": path_rows, "object": poses}
        self._live = False
        self.frame_camera(np.vstack([*points.values(), platform_corners(q[path_rows])]))
        self.show_frame(0)

    def show_frame(self, k: int) -> None:
        """Show row ``k`` of the loaded result (negative counts from the end), paths traced up
        to it.

        Raises:
            InvalidParameterError: no result loaded, or ``k`` out of range.
        """
        run = self._loaded()
        steps = len(run["t"])
        if not -steps <= k < steps:
            raise InvalidParameterError(f"frame k must be in [{-steps}, {steps}); got {k}")
        k %= steps
        self._stop_animation()
        q = self.robot.check_configuration(run["q"][k])
        self._place(self.viewer, q, run["hd"][k, :3], pose_row(run["object"], k))
        if self._scene is not None:
            self._scene.place(self.viewer, float(run["t"][k]))
        count = int(np.searchsorted(run["path_rows"], k, side="right"))
        for name in TRACED:
            self.paths[name].show(count)

    def seek(self, t: float) -> int:
        """Show the loaded result at time ``t`` [s] (the last row at or before it); returns the row."""
        times = self._loaded()["t"]
        k = int(np.clip(np.searchsorted(times, float(t), side="right") - 1, 0, len(times) - 1))
        self.show_frame(k)
        return k

    def animate(self, result: ResultLike | None = None, speed: float = 1.0, fps: float = 30.0) -> None:
        """Play a result from Python, in real time × ``speed``, at most ``fps`` updates per
        second; blocks until the end. ``result`` None replays the loaded one."""
        speed, fps = positive_finite("speed", speed), positive_finite("fps", fps)
        if result is not None:
            self.load(result)
        times = self._loaded()["t"]
        start, last = time.monotonic(), -1
        while last < len(times) - 1:
            now = times[0] + (time.monotonic() - start) * speed
            k = int(np.clip(np.searchsorted(times, now, side="right") - 1, 0, len(times) - 1))
            if k != last:
                self.show_frame(k)
                last = k
            time.sleep(1.0 / fps)

    def record(self, result: ResultLike, max_frames: int = 300, speed: float = 1.0) -> Animation:
        """The Meshcat animation of ``result``: robot, object, points and traced paths.

        Keyframes are at the run's own times (÷ ``speed``) [s], on at most ``max_frames`` rows
        evenly spread over the run; each chunk of a traced path appears when the robot reaches
        it. Also loads the result into the scene (every path drawn; the animation hides what is
        not reached yet).

        Raises:
            InvalidArrayError: malformed result.
            InvalidParameterError: ``max_frames`` or ``speed`` not > 0.
        """
        speed = positive_finite("speed", speed)
        frames = even_indices(len(result.t), positive_int("max_frames", max_frames))
        self.load(result)
        run = self._loaded()
        seconds = (run["t"] - run["t"][0]) / speed
        animation = Animation(default_framerate=1)  # 1 frame per second: keyframe "frames" are times [s]
        self._record_robot(animation, run, frames, seconds[frames])
        if self._scene is not None:
            for k in frames:
                self._scene.place(animation.at_frame(self.viewer, seconds[k]), float(run["t"][k]))
        for name in TRACED:
            path = self.paths[name]
            path.show(len(path.points))
            for j in range(path.chunk_count(len(path.points))):
                node = path.node[path.chunk_name(j)]
                reached = seconds[run["path_rows"][path.chunk_start(j) + 1]]
                animation.at_frame(node, 0.0).set_property("visible", "boolean", bool(reached <= 0.0))
                animation.at_frame(node, reached).set_property("visible", "boolean", True)
        return animation

    def play(self, result: ResultLike, speed: float = 1.0, max_frames: int = 300) -> Animation:
        """Send the animation of ``result`` (:meth:`record`) to the browser, which plays it (once,
        then holds the last frame); its controls pause, replay and seek. Returns at once."""
        animation = self.record(result, max_frames=max_frames, speed=speed)
        self.viewer.set_animation(animation, play=True, repetitions=1)
        self._animation_loaded = True
        return animation

    # -- export ---------------------------------------------------------------------------------

    def static_html(self) -> str:
        """The current scene (with its animation, if any) as one self-contained HTML page:
        meshcat's three.js bundle and every command are inlined, so it opens with no network."""
        return self.viewer.static_html()

    def save_html(self, result: ResultLike, path: str | Path, max_frames: int = 300) -> Path:
        """Write the replay of ``result`` (:meth:`play`, at most ``max_frames`` keyframes) as a
        self-contained HTML file, with a legend of the overlay colours
        (:mod:`dualmm.viewer.legend`); returns its path. A few MB at most for the defaults."""
        self.play(result, max_frames=max_frames)
        # atomic (OutputError if it cannot be written), with a legend of what each colour is
        return write_text(path, with_legend(self.static_html(), COLORS))

    def jupyter_cell(self, height: int = 400) -> Any:
        """An IPython ``HTML`` object embedding the live viewer (last expression of a cell); the
        notebook's browser must run on this machine (the server is on loopback).

        Raises:
            ViewerServerError: an offline visualiser (nothing is served).
        """
        self.url  # noqa: B018 - raises for an offline visualiser
        return self.viewer.jupyter_cell(height=height)

    def render_static(self, height: int = 400) -> Any:
        """An IPython ``HTML`` object embedding a snapshot of the scene (with its animation) as a
        self-contained page: works in a saved notebook and on a remote kernel."""
        return self.viewer.render_static(height=height)

    # -- camera ---------------------------------------------------------------------------------

    def frame_camera(self, points: npt.ArrayLike, margin: float = 0.15) -> None:
        """Centre the scene on ``points`` (n, 3) [m] and place the camera to see all of them.

        The scene node is shifted so that the centre of the points' bounding box (floor
        included) is the origin, the point Meshcat's camera orbits, and the grid (the floor) by
        as much; the camera looks at it from the front right, above, at a distance at which their
        bounding sphere (+ ``margin`` [m]) fills the 75° field of view.
        """
        points = as_array("points", points, (None, 3))
        low, high = points.min(axis=0), points.max(axis=0)
        centre = 0.5 * (np.minimum(low, [np.inf, np.inf, 0.0]) + high)  # the floor (z = 0) included
        self.viewer[ROOT].set_transform(pin.SE3(np.eye(3), -centre).homogeneous)
        self.viewer["/Grid"].set_transform(pin.SE3(np.eye(3), np.array([0.0, 0.0, -centre[2]])).homogeneous)
        radius = np.max(np.linalg.norm(points - centre, axis=1)) + margin
        x, y, z = _VIEW_DIRECTION * radius / math.tan(0.5 * _FIELD_OF_VIEW)
        # The camera node is in three.js's y-up frame: world (x, y, z) is (x, z, −y) there.
        self.viewer["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    # -- internals ------------------------------------------------------------------------------

    def _record_robot(
        self,
        animation: Animation,
        run: dict[str, Any],
        frames: npt.NDArray[np.intp],
        times: npt.NDArray[np.float64],
    ) -> None:
        """The keyframes of the robot, the carried bar and the points at ``frames``, built as
        arrays (one track per node and property) rather than frame by frame: the placements
        (F, 4, 4) of every node, their quaternions computed at once."""
        model, data = self.robot.model, self._robot.data
        nodes = [*self._robot_nodes, f"{ROOT}/carried", f"{ROOT}/midpoint", f"{ROOT}/target"]
        placements = np.empty((len(nodes), len(frames), 4, 4))
        scales = np.empty((len(frames), 3))
        for f, k in enumerate(frames):
            q = run["q"][k]
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, self.robot.visual_model, self._robot.visual_data)
            for n, placement in enumerate(self._robot.visual_data.oMg):
                placements[n, f] = placement.homogeneous
            p1, p2 = tool_positions(self.robot, q)
            rotation, length = segment_frame(p1, p2)
            midpoint = 0.5 * (p1 + p2)
            pose = pose_row(run["object"], k)
            placements[-3, f] = pin.SE3(rotation, midpoint).homogeneous if pose is None else pose
            placements[-2, f] = pin.SE3(np.eye(3), midpoint).homogeneous
            placements[-1, f] = pin.SE3(np.eye(3), run["hd"][k, :3]).homogeneous
            scales[f] = [max(length, 1e-6), 1.0, 1.0]
        keys = times.tolist()
        for node, series in zip(nodes, placements):
            clip = path_clip(animation, self.viewer[node].path)
            clip.tracks["position"] = AnimationTrack("position", "vector3", keys, series[:, :3, 3].tolist())
            quaternions = quaternions_xyzw(series[:, :3, :3])
            clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", keys, quaternions.tolist())
        clip = path_clip(animation, self.viewer[f"{ROOT}/carried/scaled"].path)
        clip.tracks["scale"] = AnimationTrack("scale", "vector3", keys, scales.tolist())

    def _place(
        self,
        scene: Any,
        q: npt.NDArray[np.float64],
        hd_point: npt.NDArray[np.float64] | None,
        object_pose: npt.NDArray[np.float64] | None = None,
    ) -> None:
        """Set the transforms of ``q`` on ``scene``: the live viewer or one frame of an animation
        (``AnimationFrameVisualizer``, which keeps position and rotation, not scale). The bar is
        at ``object_pose`` (4, 4) when given, else along the segment p1–p2."""
        model, data = self.robot.model, self._robot.data
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, self.robot.visual_model, self._robot.visual_data)
        for node, placement in zip(self._robot_nodes, self._robot.visual_data.oMg):
            scene[node].set_transform(placement.homogeneous)
        p1, p2 = tool_positions(self.robot, q)
        rotation, length = segment_frame(p1, p2)
        midpoint = 0.5 * (p1 + p2)
        carried = pin.SE3(rotation, midpoint).homogeneous if object_pose is None else object_pose
        scene[f"{ROOT}/carried"].set_transform(carried)
        scale = [max(length, 1e-6), 1.0, 1.0]
        if isinstance(scene, meshcat.Visualizer):
            scene[f"{ROOT}/carried/scaled"].set_transform(np.diag([*scale, 1.0]))
        else:
            scene[f"{ROOT}/carried/scaled"].set_property("scale", "vector3", scale)
        scene[f"{ROOT}/midpoint"].set_transform(pin.SE3(np.eye(3), midpoint).homogeneous)
        if hd_point is not None:
            scene[f"{ROOT}/target"].set_transform(pin.SE3(np.eye(3), hd_point).homogeneous)

    def _loaded(self) -> dict[str, Any]:
        if self._result is None:
            raise InvalidParameterError("no result loaded; call load(result) (or play/record) first")
        return self._result

    def _stop_animation(self) -> None:
        """Unload the browser's animation (it would hold its last frame over new poses)."""
        if self._animation_loaded:
            self.viewer.set_animation(Animation(), play=False)
            self._animation_loaded = False
