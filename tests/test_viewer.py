"""The Meshcat visualiser: scene contents, animation, loopback server, and real-browser rendering."""

from __future__ import annotations

import base64
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import psutil
import pytest
from browser import (
    changed_fraction,
    hue_pixels,
    launch,
    next_frames,
    robot_mesh_count_js,
    screenshot,
)

from dualmm.errors import InvalidArrayError, InvalidParameterError, ViewerServerError
from dualmm.kinematics.configuration import tool_positions
from dualmm.results.result import Result
from dualmm.tasks.formation import formation_coordinates
from dualmm.viewer._replay_geometry import quaternions_xyzw, segment_frame
from dualmm.viewer.server import LoopbackServer
from dualmm.viewer.trace import TracedPath
from dualmm.viewer.visualizer import COLORS, ROBOT, Visualizer

REPO = Path(__file__).resolve().parents[1]
LOOPBACK = {"127.0.0.1", "::1"}
SCENE_TIMEOUT_MS = 60_000


# -- data ---------------------------------------------------------------------------------------


def synthetic_result(robot, steps: int = 120, duration: float = 3.0) -> SimpleNamespace:
    """A run from the home pose to another pose inside the limits: q interpolated on the
    configuration manifold, h from the tool positions, hd = h with a vertical wave [m]."""
    t = np.linspace(0.0, duration, steps)
    q_start = robot.home
    q_end = robot.configuration(
        x=0.6, y=0.3, psi=0.5, arm1=(1.2, 1.0, -1.1, -0.2), arm2=(1.9, 1.5, -1.6, -0.6)
    )
    q = np.array([pin.interpolate(robot.model, q_start, q_end, s) for s in t / duration])
    h = np.array([formation_coordinates(*tool_positions(robot, q_k)) for q_k in q])
    hd = h.copy()
    hd[:, 2] += 0.05 * np.sin(2.0 * np.pi * t / duration)
    return SimpleNamespace(t=t, q=q, h=h, hd=hd)


@pytest.fixture(scope="module")
def run(robot) -> SimpleNamespace:
    return synthetic_result(robot)


@pytest.fixture
def viz(robot):
    with Visualizer(robot) as visualizer:
        yield visualizer


@pytest.fixture(scope="module")
def chromium():
    yield from launch()


def placements(robot, q) -> list[pin.SE3]:
    """World placements of every visual geometry at q (an independent Pinocchio pass)."""
    data, geometry_data = robot.model.createData(), robot.visual_model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, geometry_data)
    return [pin.SE3(m) for m in geometry_data.oMg]


def listening_addresses(pid: int) -> list[tuple[str, int]]:
    return [
        (c.laddr.ip, c.laddr.port)
        for c in psutil.Process(pid).net_connections(kind="inet")
        if c.status == psutil.CONN_LISTEN
    ]


def ended(pid: int, timeout: float = 30.0) -> bool:
    """True once ``pid`` is gone (or a zombie: no code, no sockets) within ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                return True
        except psutil.NoSuchProcess:
            return True
        time.sleep(0.05)
    return False


# -- paths, frames, animation (no browser) --------------------------------------------------------


class _RecordingNode:
    """Stands for a meshcat node: records the lines set on, and deletions of, its children."""

    def __init__(self, lines: dict[str, np.ndarray], sends: list[str], path: str = "") -> None:
        self.lines, self.sends, self.path = lines, sends, path

    def __getitem__(self, name: str) -> _RecordingNode:
        return _RecordingNode(self.lines, self.sends, f"{self.path}/{name}")

    def set_object(self, line) -> None:
        self.lines[self.path] = line.geometry.position.T.astype(np.float64)
        self.sends.append(self.path)

    def delete(self) -> None:
        for key in [k for k in self.lines if k == self.path or k.startswith(self.path + "/")]:
            del self.lines[key]


def test_traced_path_draws_exactly_the_first_points_and_resends_only_the_last_chunk():
    rng = np.random.default_rng(5)
    points = rng.normal(size=(57, 3))
    lines, sends = {}, []
    path = TracedPath(_RecordingNode(lines, sends), color=0xFF0000, chunk=10)
    path.set_points(points)

    def drawn() -> np.ndarray:
        chunks = [lines[name] for name in sorted(lines)]
        return np.vstack([chunks[0]] + [c[1:] for c in chunks[1:]]) if chunks else np.empty((0, 3))

    for count in (0, 1, 2, 11, 12, 37, 57, 23, 57, 5):
        path.show(count)
        expected = points[:count] if count >= 2 else np.empty((0, 3))
        np.testing.assert_allclose(drawn(), expected, atol=1e-6)  # float32 on the wire
        assert len(lines) == path.chunk_count(count)
    path.set_points(np.empty((0, 3)))
    sends.clear()
    for point in points:
        path.append(point)
    assert len(sends) == len(points) - 1  # one chunk re-sent per step, whatever the length
    np.testing.assert_allclose(drawn(), points, atol=1e-6)


def test_quaternions_of_rotation_matrices_are_pinocchios_with_w_at_least_zero():
    rng = np.random.default_rng(7)
    half_turns = [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    rotations = np.array([pin.exp3(rng.normal(size=3) * 2.0) for _ in range(500)] + half_turns + [np.eye(3)])
    quaternions = quaternions_xyzw(rotations)
    for (x, y, z, w), rotation in zip(quaternions, rotations):
        np.testing.assert_allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), rotation, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(quaternions, axis=1), 1.0, atol=1e-15)
    assert np.all(quaternions[:, 3] >= 0.0)
    expected = np.array([pin.Quaternion(rotation).coeffs() for rotation in rotations[:500]])
    expected[expected[:, 3] < 0.0] *= -1.0
    np.testing.assert_allclose(quaternions[:500], expected, atol=1e-14)


def test_segment_frame_has_its_x_axis_along_the_tools_and_its_z_axis_up():
    rng = np.random.default_rng(7)
    for _ in range(50):
        p1, p2 = rng.normal(size=3), rng.normal(size=3)
        rotation, length = segment_frame(p1, p2)
        np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(length * rotation[:, 0], p2 - p1, atol=1e-12)
        assert rotation[2, 1] == pytest.approx(0.0, abs=1e-12)  # y axis horizontal: no roll
        assert rotation[2, 2] > 0.0
    rotation, length = segment_frame(np.zeros(3), np.array([0.0, 0.0, 0.3]))  # vertical object
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(0.3 * rotation[:, 0], [0.0, 0.0, 0.3], atol=1e-12)


def test_record_places_every_visual_and_the_object_where_pinocchio_does(robot, run, viz):
    animation = viz.record(run, max_frames=25, speed=2.0)
    clips = {str(path.lower()): clip for path, clip in animation.clips.items()}
    frames = np.unique(np.round(np.linspace(0, len(run.t) - 1, 25)).astype(int))
    names = [g.name for g in robot.visual_model.geometryObjects]
    for k in frames[[0, 7, -1]]:
        index = list(frames).index(k)
        expected = placements(robot, run.q[k])
        for name, placement in zip(names, expected):
            tracks = clips[f"/meshcat/{ROBOT}/visuals/{name}"].tracks
            assert tracks["position"].frames[index] == pytest.approx(run.t[k] / 2.0)  # keyframe [s]
            np.testing.assert_allclose(tracks["position"].values[index], placement.translation, atol=1e-12)
            x, y, z, w = tracks["quaternion"].values[index]
            np.testing.assert_allclose(
                pin.Quaternion(w, x, y, z).toRotationMatrix(), placement.rotation, atol=1e-9
            )
        p1, p2 = tool_positions(robot, run.q[k])
        carried = clips["/meshcat/dualmm/carried"].tracks
        np.testing.assert_allclose(carried["position"].values[index], 0.5 * (p1 + p2), atol=1e-12)
        scale = clips["/meshcat/dualmm/carried/scaled"].tracks["scale"].values[index]
        np.testing.assert_allclose(scale, [np.linalg.norm(p2 - p1), 1.0, 1.0], atol=1e-12)
        target = clips["/meshcat/dualmm/target"].tracks["position"].values[index]
        np.testing.assert_allclose(target, run.hd[k, :3], atol=1e-12)
    actual = viz.paths["actual"]
    for j in range(actual.chunk_count(len(actual.points))):
        keys = clips[f"/meshcat/dualmm/paths/actual/{actual.chunk_name(j)}"].tracks["visible"]
        reached = run.t[actual.chunk_start(j) + 1] / 2.0
        assert keys.values == [False, True]
        assert keys.frames == pytest.approx([0.0, reached])


def test_update_traces_the_midpoint_and_tool_paths_step_by_step(robot, run, viz):
    steps = 30
    for k in range(steps):
        viz.update(run.q[k], run.hd[k, :3])
    tools = np.array([np.vstack(tool_positions(robot, q)) for q in run.q[:steps]])
    np.testing.assert_allclose(viz.paths["tool1"].points, tools[:, 0], atol=1e-12)
    np.testing.assert_allclose(viz.paths["tool2"].points, tools[:, 1], atol=1e-12)
    np.testing.assert_allclose(viz.paths["actual"].points, tools.mean(axis=1), atol=1e-12)
    np.testing.assert_allclose(viz.paths["desired"].points, run.hd[:steps, :3], atol=1e-12)
    assert all(path.shown == steps for path in viz.paths.values())


def test_show_frame_and_load_reject_what_they_cannot_show(robot, run, viz):
    with pytest.raises(InvalidParameterError, match="no result loaded"):
        viz.show_frame(0)
    with pytest.raises(InvalidArrayError, match=r"result.q must have shape \(120, 12\)"):
        viz.load(SimpleNamespace(t=run.t, q=run.q[:, :11], h=run.h, hd=run.hd))
    viz.load(run)
    with pytest.raises(InvalidParameterError, match=r"frame k must be in \[-120, 120\); got 120"):
        viz.show_frame(120)
    assert viz.seek(1.0) == int(np.searchsorted(run.t, 1.0, side="right") - 1)


def test_save_html_is_self_contained_and_a_few_megabytes(robot, run, viz, tmp_path):
    path = viz.save_html(run, tmp_path / "replay.html")
    html = path.read_text(encoding="utf-8")
    assert path.stat().st_size < 5_000_000
    assert "new MeshCat.Viewer" in html and "set_animation" not in html.split("<script>")[0]
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", html)  # nothing loaded from a URL
    assert "<script src" not in html.replace(" ", "")


_UUID = re.compile(rb"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


def _commands(page: str) -> list[bytes]:
    """The meshcat commands a static page replays, in order (each object's random UUID blanked)."""
    blobs = re.findall(r"base64,([A-Za-z0-9+/=]+)", page)
    return [_UUID.sub(b"<uuid>", base64.b64decode(blob)) for blob in blobs]


def test_an_offline_replay_is_the_page_the_server_sends_and_starts_no_process(robot, run, viz):
    children = {child.pid for child in psutil.Process().children(recursive=True)}
    with Visualizer(robot, offline=True) as offline:
        assert offline.server is None
        assert {child.pid for child in psutil.Process().children(recursive=True)} == children
        offline.play(run)
        page = offline.static_html()
        with pytest.raises(ViewerServerError, match="serves no page"):
            offline.url
    viz.play(run)
    served = viz.static_html()
    assert len(_commands(page)) > 50  # the robot's visuals, the overlays, the paths, the animation
    assert _commands(page) == _commands(served)
    assert re.sub(r"base64,[A-Za-z0-9+/=]+", "", page) == re.sub(r"base64,[A-Za-z0-9+/=]+", "", served)
    with pytest.raises(InvalidParameterError, match="offline"):
        Visualizer(robot, offline=True, server=viz.server)


# -- the server -----------------------------------------------------------------------------------


def test_server_listens_on_loopback_only_and_is_gone_after_close():
    with LoopbackServer() as server:
        pid = server.pid
        addresses = listening_addresses(pid)
        ports = {port for _, port in addresses}
        web_port = int(re.search(r":(\d+)/", server.web_url).group(1))
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert {web_port, zmq_port} <= ports
        assert {ip for ip, _ in addresses} <= LOOPBACK, addresses
    assert not psutil.pid_exists(pid)


def test_visualizer_context_ends_its_server(robot):
    with Visualizer(robot) as viz:
        pid = viz.server.pid
        assert {ip for ip, _ in listening_addresses(pid)} <= LOOPBACK
    assert not psutil.pid_exists(pid)


def test_server_ends_when_its_parent_is_killed():
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import time; from dualmm.viewer.server import LoopbackServer; "
            "s = LoopbackServer(); print(s.pid, flush=True); time.sleep(600)",
        ],
        stdout=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])},
    )
    try:
        child = int(parent.stdout.readline())
        assert psutil.pid_exists(child)
        parent.kill()  # SIGKILL: no atexit, no finally
        parent.wait()
        assert ended(child), "the server process outlived its parent"
    finally:
        parent.kill()
        parent.stdout.close()


# -- in a real browser ----------------------------------------------------------------------------


def wait_for_scene(page, robot) -> None:
    """Wait until every visual of the robot is a three.js mesh of meshcat's viewer."""
    count = len(robot.visual_model.geometryObjects)
    page.wait_for_function(f"() => ({robot_mesh_count_js()})() === {count}", timeout=SCENE_TIMEOUT_MS)


@pytest.mark.browser
def test_live_page_draws_the_robot_the_carried_object_and_the_paths(robot, run, viz, chromium):
    viz.load(run)
    viz.show_frame(len(run.t) - 1)  # every path traced
    page = chromium.new_page(viewport={"width": 960, "height": 720})
    page.goto(viz.url)
    wait_for_scene(page, robot)
    webgl = page.evaluate(
        "() => { const gl = viewer.renderer.getContext();"
        " return [gl instanceof WebGL2RenderingContext, gl.isContextLost(), gl.getParameter(gl.VERSION)]; }"
    )
    assert webgl[0] and not webgl[1], webgl
    shown = screenshot(page, "live_robot_shown")
    viz.set_robot_visible(False)
    page.wait_for_function(
        f"() => !viewer.scene_tree.find({['meshcat', *ROBOT.split('/')]!r}).object.visible"
    )
    hidden = screenshot(page, "live_robot_hidden")
    changed = changed_fraction(shown, hidden)
    print(f"robot hidden: {changed:.1%} of the pixels changed")
    assert changed > 0.02
    orange = 0xFF7300  # the youBot's arms
    assert hue_pixels(shown, orange) > 2000 and hue_pixels(hidden, orange) < 50
    counts = {name: hue_pixels(hidden, COLORS[name]) for name in ("carried", "desired", "actual")}
    print(f"pixels of each colour with the robot hidden: {counts}")
    assert counts["carried"] > 300
    assert counts["desired"] > 40 and counts["actual"] > 40  # 1-pixel lines
    page.close()


@pytest.mark.browser
def test_live_page_turns_every_primitive_as_the_urdf_does(robot, run, viz, chromium):
    """The three.js mesh of each URDF box and cylinder has the world orientation Pinocchio gives it.

    meshcat draws a cylinder along its y axis, a URDF cylinder runs along z: the object's own
    matrix must carry that turn (a bug once overwrote it, laying every link on its side).
    """
    viz.load(run)
    viz.show_frame(len(run.t) - 1)
    page = chromium.new_page(viewport={"width": 640, "height": 480})
    page.goto(viz.url)
    wait_for_scene(page, robot)
    geometries = robot.visual_model.geometryObjects
    visuals = ["meshcat", *ROBOT.split("/"), "visuals"]
    rotations = page.evaluate(
        """([visuals, names]) => {
            const frame = viewer.scene_tree.find(visuals).object;
            frame.updateMatrixWorld(true);
            const inverse = frame.matrixWorld.clone().invert();
            return names.map(name => {
                const mesh = viewer.scene_tree.find([...visuals, name, "<object>"]).object;
                const e = inverse.clone().multiply(mesh.matrixWorld).elements;  // column-major
                return [[e[0], e[4], e[8]], [e[1], e[5], e[9]], [e[2], e[6], e[10]]];
            });
        }""",
        [visuals, [geometry.name for geometry in geometries]],
    )
    checked = 0
    for geometry, placement, rotation in zip(geometries, placements(robot, run.q[-1]), rotations):
        rotation, kind = np.array(rotation), type(geometry.geometry).__name__
        if kind == "Cylinder":  # three.js axis ±y ↔ URDF axis z (a cylinder is symmetric)
            alignment = abs(rotation[:, 1] @ placement.rotation[:, 2])
            np.testing.assert_allclose(alignment, 1.0, atol=1e-6, err_msg=geometry.name)
            checked += 1
        elif kind == "Box":
            np.testing.assert_allclose(rotation, placement.rotation, atol=1e-5, err_msg=geometry.name)
            checked += 1
    assert checked >= 15  # platform, wheels, plates, links, gripper parts
    page.close()


@pytest.mark.browser
def test_static_replay_from_disk_seeks_the_animation_to_two_poses(robot, run, chromium, tmp_path):
    with Visualizer(robot, offline=True) as offline:  # as `dualmm simulate` writes replay.html
        path = offline.save_html(run, tmp_path / "replay.html")
    context = chromium.new_context(viewport={"width": 960, "height": 720}, offline=True)
    page = context.new_page()
    requests = []
    page.on("request", lambda request: requests.append(request.url))
    page.goto(path.as_uri())
    wait_for_scene(page, robot)
    page.wait_for_function("() => viewer.animator.actions.length > 0", timeout=SCENE_TIMEOUT_MS)
    base = robot.visual_model.geometryObjects[0].name
    node = ["meshcat", *ROBOT.split("/"), "visuals", base]
    images, positions = [], []
    page.evaluate("() => viewer.animator.pause()")
    for k in (0, len(run.t) - 1):
        page.evaluate(f"() => viewer.animator.seek({run.t[k]})")
        next_frames(page)
        positions.append(page.evaluate(f"() => viewer.scene_tree.find({node!r}).object.position.toArray()"))
        images.append(screenshot(page, f"replay_t{run.t[k]:.1f}"))
        np.testing.assert_allclose(positions[-1], placements(robot, run.q[k])[0].translation, atol=1e-4)
    changed = changed_fraction(*images)
    print(f"replay at t = 0 and t = {run.t[-1]}: {changed:.1%} of the pixels differ")
    assert changed > 0.02
    assert all(url.startswith(("file:", "data:")) for url in requests), requests
    context.close()


@pytest.mark.browser
def test_jupyter_cell_embeds_the_live_scene(robot, viz, chromium):
    html = viz.jupyter_cell(height=500).data
    assert viz.url in html
    page = chromium.new_page()
    page.set_content(html)
    frame = page.wait_for_selector("iframe").content_frame()
    wait_for_scene(frame, robot)
    page.close()
    snapshot = viz.render_static(height=500).data  # for saved notebooks: the page inlined in srcdoc
    assert "<iframe srcdoc=" in snapshot and "new MeshCat.Viewer" in snapshot


@pytest.mark.browser
def test_view_command_serves_on_loopback_plays_and_ends_on_ctrl_c(robot, run, chromium, tmp_path):
    zeros = np.zeros(len(run.t))
    result = Result(
        t=run.t,
        q=run.q,
        v=np.zeros((len(run.t), robot.nv)),
        h=run.h,
        hd=run.hd,
        e=run.hd - run.h,
        wheels=np.zeros((len(run.t), 4)),
        joints=np.zeros((len(run.t), robot.nv - 3)),
        solver_status=np.array(["ok"] * len(zeros)),
    )
    saved = result.save(tmp_path / "result.npz")
    command = subprocess.Popen(
        [sys.executable, "-m", "dualmm", "view", str(saved)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])},
    )
    try:
        output, match = [], None
        for line in command.stdout:  # until the URL is printed, or the command ends
            output.append(line)
            if match := re.search(r"http://\S+", line):
                break
        assert match, f"'dualmm view' printed no URL: {''.join(output)}"
        url = match.group(0)
        servers = psutil.Process(command.pid).children(recursive=True)
        assert len(servers) == 1
        server = servers[0].pid
        assert {ip for ip, _ in listening_addresses(server)} <= LOOPBACK
        page = chromium.new_page(viewport={"width": 960, "height": 720})
        page.goto(url)
        wait_for_scene(page, robot)
        page.wait_for_function("() => viewer.animator.actions.length > 0", timeout=SCENE_TIMEOUT_MS)
        screenshot(page, "view_command")
        page.close()
        command.send_signal(signal.SIGINT)  # Ctrl-C
        assert command.wait(timeout=20) == 0
        assert ended(server)
        assert not psutil.pid_exists(server)
    finally:
        command.kill()
        command.stdout.close()
