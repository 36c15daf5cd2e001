"""The two systems as meshcat scenes: System S (HPN arm on the PRA) and System A (delta on the OMAV).

System S: the arm as a chain of cylinders through the base and segment end frames the plant reports
(``T_world_segments``; each segment drawn as its chord), a triad at every segment end, the end
effector and goal frames, and the PRA as a disk turning with ``theta_rot`` about the world z axis.
System A: the hexacopter's body and six arms at the base pose, the delta's proximal and distal links
through its shoulders, elbows and wrists, the end-effector point and its reference.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .scene import (
    ARM_COLOUR,
    ARM_RADIUS_M,
    EE_COLOUR,
    GOAL_COLOUR,
    OfflineWindow,
    add_ground,
    add_link,
    add_pra,
    add_triad,
    animate,
    frame_pose,
    frame_rate,
    frame_view,
    key_link,
    key_pose,
    new_scene,
    rot_z,
)

#: Drawn sizes [m] of System A.
BODY_ARM_RADIUS_M = 0.012
DELTA_LINK_RADIUS_M = 0.006


def soft_arm_scene(replay: Any) -> OfflineWindow:
    """The scene of a :class:`~qpsoft.viz.replay.SoftArmReplay`: arm, frames, goal, PRA, animated."""
    scene, window = new_scene()
    vis = scene["replay"]
    segs = replay.T_world_segments
    n_seg = segs.shape[1] - 1
    for i in range(n_seg):
        add_link(vis, f"arm/segment{i}", ARM_RADIUS_M, ARM_COLOUR)
        add_triad(vis, f"frames/segment{i}", 0.04)
    add_triad(vis, "frames/base", 0.06)
    add_triad(vis, "ee", 0.08, EE_COLOUR)
    add_triad(vis, "goal", 0.1, GOAL_COLOUR)
    add_pra(vis, "pra")

    def draw(anim: Any, k: int) -> None:
        p = segs[k, :, :3, 3]
        for i in range(n_seg):
            key_link(anim, vis, f"arm/segment{i}", k, p[i], p[i + 1])
            key_pose(anim, vis, f"frames/segment{i}", k, segs[k, i + 1])
        key_pose(anim, vis, "frames/base", k, segs[k, 0])
        key_pose(anim, vis, "ee", k, replay.T_world_ee[k])
        key_pose(anim, vis, "goal", k, replay.T_goal[k])
        key_pose(anim, vis, "pra", k, rot_z(float(replay.theta_rot[k])))

    animate(vis, len(replay.t), frame_rate(replay.t), draw)
    pts = np.concatenate([segs[:, :, :3, 3].reshape(-1, 3), replay.T_goal[:, :3, 3]])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    span = max(float(np.max(pts.max(axis=0) - pts.min(axis=0))), 0.3)
    add_ground(vis, "ground", 1.0, 0.1)
    frame_view(scene, "replay", centre, span * np.array([1.3, -1.6, 0.9]))
    return window


def aerial_scene(replay: Any) -> OfflineWindow:
    """The scene of a :class:`~qpsoft.viz.replay_aerial.AerialReplay`: vehicle, delta, EE and its
    reference, animated."""
    scene, window = new_scene()
    vis = scene["replay"]
    n_rotor = replay.rotor_positions.shape[0]
    for j in range(n_rotor):
        add_link(vis, f"vehicle/arm{j}", BODY_ARM_RADIUS_M, 0x444444)
    add_triad(vis, "vehicle/frame", 0.15)
    for i in range(3):
        add_link(vis, f"delta/proximal{i}", DELTA_LINK_RADIUS_M, ARM_COLOUR)
        add_link(vis, f"delta/distal{i}", DELTA_LINK_RADIUS_M, 0xFFB000)
    add_triad(vis, "ee", 0.05, EE_COLOUR)
    add_triad(vis, "ee_reference", 0.05, GOAL_COLOUR)

    def draw(anim: Any, k: int) -> None:
        T_B = replay.T_world_base[k]
        rotors = replay.rotor_positions @ T_B[:3, :3].T + T_B[:3, 3]
        for j in range(n_rotor):
            key_link(anim, vis, f"vehicle/arm{j}", k, T_B[:3, 3], rotors[j])
        key_pose(anim, vis, "vehicle/frame", k, T_B)
        for i in range(3):
            key_link(anim, vis, f"delta/proximal{i}", k, replay.shoulders[k, i], replay.elbows[k, i])
            key_link(anim, vis, f"delta/distal{i}", k, replay.elbows[k, i], replay.wrists[k, i])
        key_pose(anim, vis, "ee", k, frame_pose(T_B[:3, :3], replay.p_E[k]))
        key_pose(anim, vis, "ee_reference", k, frame_pose(np.eye(3), replay.p_E_ref[k]))

    animate(vis, len(replay.t), frame_rate(replay.t), draw)
    centre = np.mean(replay.T_world_base[:, :3, 3], axis=0)
    add_ground(vis, "ground", 2.0, 0.25)
    frame_view(scene, "replay", centre, np.array([1.0, -1.3, 0.6]))
    return window
