"""The replay's geometry from a run's arrays: keyframe clips, quaternions, the carried object's
poses, the platform's outline and the rows drawn."""

from __future__ import annotations

from typing import Any, Protocol

import meshcat.geometry as mg
import numpy as np
import numpy.typing as npt
import pinocchio as pin
from meshcat.animation import Animation, AnimationClip

from ..core.checks import as_array

COLORS = {
    "desired": 0x00B050,  # green: desired path of the point of interest, and its target point
    "actual": 0xE00000,  # red: the path the point of interest took, and the point itself
    "tool1": 0x00A0E0,  # cyan
    "tool2": 0xA040FF,  # violet
    "carried": 0x1050FF,  # blue bar
    "segment": 0xFFD000,  # yellow formation segment p1–p2
}
"""Colours (0xRRGGBB) of the overlays; the youBot itself is orange, grey and black."""

__all__ = [
    "COLORS",
    "ResultLike",
    "draw_overlays",
    "even_indices",
    "object_poses",
    "path_clip",
    "platform_corners",
    "pose_row",
    "quaternions_xyzw",
    "segment_frame",
]


class ResultLike(Protocol):
    """What the visualiser reads of a run."""

    t: npt.NDArray[np.float64]  # (K,) [s]
    q: npt.NDArray[np.float64]  # (K, nq)
    hd: npt.NDArray[np.float64]  # (K, 6)
    h: npt.NDArray[np.float64]  # (K, 6)


def path_clip(animation: Animation, path: Any) -> AnimationClip:
    """The animation's clip of the node at ``path`` (created at the animation's frame rate)."""
    if path not in animation.clips:
        animation.clips[path] = AnimationClip(fps=animation.default_framerate)
    clip: AnimationClip = animation.clips[path]
    return clip


def quaternions_xyzw(rotations: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(F, 4) unit quaternions [x, y, z, w], w ≥ 0 (three.js' order, Meshcat's sign), of (F, 3, 3)
    rotation matrices R, all at once.

    Shepperd's method: of 4w² = 1 + tr R, 4x² = 1 + R₀₀ − R₁₁ − R₂₂, 4y² = 1 − R₀₀ + R₁₁ − R₂₂,
    4z² = 1 − R₀₀ − R₁₁ + R₂₂, the largest gives one component as a square root (never near 0);
    the three others follow from the off-diagonal sums and differences divided by it (e.g.
    4wx = R₂₁ − R₁₂, 4xy = R₀₁ + R₁₀). Exact to round-off for any rotation, including half turns.
    """
    r = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    d0, d1, d2 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    squares = np.stack(
        [1.0 + d0 + d1 + d2, 1.0 + d0 - d1 - d2, 1.0 - d0 + d1 - d2, 1.0 - d0 - d1 + d2], axis=1
    )
    largest = np.argmax(squares, axis=1)  # 0: w, 1: x, 2: y, 3: z
    root = 2.0 * np.sqrt(np.maximum(squares[np.arange(len(r)), largest], 1e-300))  # 4 × that component
    wx, wy, wz = r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]  # 4w·(x, y, z)
    xy, xz, yz = r[:, 0, 1] + r[:, 1, 0], r[:, 0, 2] + r[:, 2, 0], r[:, 1, 2] + r[:, 2, 1]  # 4(xy, xz, yz)
    quaternion = (
        np.stack(  # [x, y, z, w] × (4 × the largest component), one row per case
            [
                np.stack([wx, wy, wz, 0.25 * root**2], axis=1),
                np.stack([0.25 * root**2, xy, xz, wx], axis=1),
                np.stack([xy, 0.25 * root**2, yz, wy], axis=1),
                np.stack([xz, yz, 0.25 * root**2, wz], axis=1),
            ],
            axis=1,
        )[np.arange(len(r)), largest]
        / root[:, None]
    )
    quaternion /= np.linalg.norm(quaternion, axis=1, keepdims=True)
    quaternion[quaternion[:, 3] < 0.0] *= -1.0
    return quaternion


def segment_frame(
    p1: npt.NDArray[np.float64], p2: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], float]:
    """Rotation (3, 3) whose x axis is along r = p2 − p1 and whose z axis is as close to the
    vertical as it can be, and the length ‖r‖ [m]. Any frame for r = 0."""
    r = p2 - p1
    length = float(np.linalg.norm(r))
    x = r / length if length > 1e-12 else np.array([1.0, 0.0, 0.0])
    up = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.99 else np.array([0.0, 1.0, 0.0])
    y = np.cross(up, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)]), length


def object_poses(result: ResultLike, steps: int) -> npt.NDArray[np.float64] | None:
    """(K, 4, 4) world placements of the carried object recorded by a physics plant, or None.

    Raises:
        InvalidArrayError: recorded poses of the wrong shape or not finite.
    """
    extras = getattr(result, "extras", None) or {}
    if "object_position" not in extras or "object_quaternion" not in extras:
        return None
    position = as_array("result.extras['object_position']", extras["object_position"], (steps, 3))
    wxyz = as_array("result.extras['object_quaternion']", extras["object_quaternion"], (steps, 4))
    poses = np.tile(np.eye(4), (steps, 1, 1))
    for k in range(steps):
        w, x, y, z = wxyz[k] / np.linalg.norm(wxyz[k])
        poses[k, :3, :3] = pin.Quaternion(w, x, y, z).toRotationMatrix()
    poses[:, :3, 3] = position
    return poses


def pose_row(poses: npt.NDArray[np.float64] | None, k: int) -> npt.NDArray[np.float64] | None:
    return None if poses is None else poses[k]


def platform_corners(q: npt.NDArray[np.float64], half_diagonal: float = 0.35) -> npt.NDArray[np.float64]:
    """(4n, 3) points around each platform position (q[:, :2]) at floor level [m]."""
    offsets = half_diagonal * np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=float)
    xy = (q[:, None, :2] + offsets[None]).reshape(-1, 2)
    return np.column_stack([xy, np.zeros(len(xy))])


def even_indices(count: int, most: int) -> npt.NDArray[np.int64]:
    """At most ``most`` (≥ 2) indices spread evenly over range(count), first and last included."""
    if count <= most:
        return np.arange(count)
    return np.unique(np.round(np.linspace(0, count - 1, max(most, 2))).astype(np.int64))


def draw_overlays(root: Any, width: float) -> None:
    """The carried bar (stretched to d by its node's scale), its segment, the midpoint and the target
    point under the viewer node ``root``; ``width`` [m] the bar's thickness."""
    bar = mg.MeshLambertMaterial(color=COLORS["carried"], opacity=0.75, transparent=True)
    root["carried/scaled/bar"].set_object(mg.Box([1.0, width, width]), bar)  # stretched to d
    segment = np.array([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]]).T.astype(np.float32)
    root["carried/scaled/segment"].set_object(
        mg.Line(mg.PointsGeometry(segment), mg.LineBasicMaterial(color=COLORS["segment"]))
    )
    root["midpoint"].set_object(mg.Sphere(0.6 * width), mg.MeshLambertMaterial(color=COLORS["actual"]))
    root["target"].set_object(mg.Sphere(0.4 * width), mg.MeshLambertMaterial(color=COLORS["desired"]))
