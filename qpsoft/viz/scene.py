"""A recorded run as a meshcat scene with an animation (keyframes at the recorded frames).

The scene is built through meshcat's own :class:`meshcat.Visualizer` API on an :class:`OfflineWindow`
that keeps the packed drawing commands instead of sending them to a server, so a page can replay
them without one (:mod:`.page`). Every animated object is first placed at its frame-0 pose, so the
scene is complete before the animation is loaded.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

#: Colours (0xRRGGBB) of the scene; tests look for the arm's colour in a screenshot.
ARM_COLOUR = 0xFF6A00
PRA_COLOUR = 0x3C5A99
GOAL_COLOUR = 0x22AA44
EE_COLOUR = 0xEEEEEE
ARM_RADIUS_M = 0.02  # drawn radius of the HPN segments (the real arm is about this thick)
PRA_RADIUS_M = 0.09  # drawn radius of the PRA disk


class OfflineWindow:
    """A meshcat window that records each command as the msgpack bytes a server would forward."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command: Any) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


def new_scene() -> tuple[Any, OfflineWindow]:
    """An empty meshcat visualizer drawing into a fresh :class:`OfflineWindow`."""
    import meshcat

    window = OfflineWindow()
    return meshcat.Visualizer(window=window), window


def axis_to(direction: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) taking the +y axis (meshcat's cylinder axis) onto the unit ``direction``."""
    y = np.array([0.0, 1.0, 0.0])
    d = direction / np.linalg.norm(direction)
    v, c = np.cross(y, d), float(y @ d)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1.0 + c)  # Rodrigues' formula for the shortest rotation


def link_pose(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """Pose (4, 4) and scale of a unit-height cylinder drawn from point ``a`` to ``b`` [m]."""
    d = b - a
    length = float(np.linalg.norm(d))
    T = np.eye(4)
    T[:3, :3] = axis_to(d) if length > 1e-9 else np.eye(3)
    T[:3, 3] = 0.5 * (a + b)
    return T, [1.0, max(length, 1e-6), 1.0]


def rot_z(theta: float) -> np.ndarray:
    """Homogeneous rotation (4, 4) about z by ``theta`` [rad]."""
    c, s = math.cos(theta), math.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def frame_pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Homogeneous pose (4, 4) from a rotation and a position."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _material(colour: int, opacity: float = 1.0) -> Any:
    import meshcat.geometry as g

    return g.MeshLambertMaterial(color=colour, opacity=opacity)


def add_link(vis: Any, path: str, radius: float, colour: int) -> None:
    """A unit-height cylinder at ``path``, stretched and placed per frame by :func:`key_link`."""
    import meshcat.geometry as g

    vis[path].set_object(g.Cylinder(1.0, radius), _material(colour))


def add_triad(vis: Any, path: str, scale: float, marker: int | None = None) -> None:
    """Axes (x red, y green, z blue) at ``path``, with a small sphere of colour ``marker``."""
    import meshcat.geometry as g

    vis[path]["axes"].set_object(g.triad(scale))
    if marker is not None:
        vis[path]["marker"].set_object(g.Sphere(0.012), _material(marker))


def add_pra(vis: Any, path: str) -> None:
    """The PRA: a disk about the world z axis with a rim marker that shows its angle."""
    import meshcat.geometry as g

    disk = frame_pose(axis_to(np.array([0.0, 0.0, 1.0])), np.array([0.0, 0.0, -0.015]))
    vis[path]["disk"].set_object(g.Cylinder(0.02, PRA_RADIUS_M), _material(PRA_COLOUR))
    vis[path]["disk"].set_transform(disk)
    vis[path]["rim"].set_object(g.Box([0.03, 0.03, 0.03]), _material(0xFFFFFF))
    vis[path]["rim"].set_transform(frame_pose(np.eye(3), np.array([PRA_RADIUS_M, 0.0, -0.015])))


def key_pose(anim: Any, vis: Any, path: str, frame: int, T: np.ndarray) -> None:
    """Keyframe (and, at frame 0, the static transform of) ``path``."""
    if frame == 0:
        vis[path].set_transform(T)
    with anim.at_frame(vis, frame) as f:
        f[path].set_transform(T)


def key_link(anim: Any, vis: Any, path: str, frame: int, a: np.ndarray, b: np.ndarray) -> None:
    """Keyframe the cylinder at ``path`` from point ``a`` to ``b``."""
    T, scale = link_pose(a, b)
    if frame == 0:
        vis[path].set_transform(T)
        vis[path].set_property("scale", scale)
    with anim.at_frame(vis, frame) as f:
        f[path].set_transform(T)
        f[path].set_property("scale", "vector3", scale)


def add_ground(vis: Any, path: str, half_size_m: float, step_m: float) -> None:
    """A grid of lines on the world z = 0 plane, ``2 half_size_m`` wide, every ``step_m`` [m]."""
    import meshcat.geometry as g

    ticks = np.arange(-half_size_m, half_size_m + 1e-9, step_m)
    a, b = np.full_like(ticks, -half_size_m), np.full_like(ticks, half_size_m)
    z = np.zeros_like(ticks)
    ends = np.concatenate([np.column_stack([ticks, a, z, ticks, b, z]), np.column_stack([a, ticks, z, b, ticks, z])])
    points = ends.reshape(-1, 3).astype(np.float32).T
    vis[path].set_object(g.LineSegments(g.PointsGeometry(points), g.LineBasicMaterial(color=0x999999)))


def frame_view(vis: Any, root: str, centre: np.ndarray, eye_offset: np.ndarray) -> None:
    """Look from ``centre + eye_offset`` at ``centre`` (world [m]).

    meshcat's orbit controls always aim at the scene origin, so the drawing under ``root`` is shifted
    by ``−centre`` instead, and meshcat's own grid and axes (drawn about that origin) are hidden; draw a
    ground with :func:`add_ground` under ``root``.
    """
    vis[root].set_transform(frame_pose(np.eye(3), -np.asarray(centre, dtype=float)))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    o = np.asarray(eye_offset, dtype=float)
    # the camera sits in meshcat's y-up frame: world (x, y, z) is (x, z, −y) there
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(o[0]), float(o[2]), float(-o[1])])


def animate(vis: Any, n_frames: int, fps: float, draw: Callable[[Any, int], None]) -> None:
    """Call ``draw(anim, k)`` for every frame, then load the animation (paused at frame 0)."""
    from meshcat.animation import Animation

    anim = Animation(default_framerate=fps)
    for k in range(n_frames):
        draw(anim, k)
    vis.set_animation(anim, play=False)


def frame_rate(t: Sequence[float]) -> float:
    """Frames per second of evenly spaced frame times ``t`` [s]."""
    return 1.0 / float(np.median(np.diff(t))) if len(t) > 1 else 1.0
