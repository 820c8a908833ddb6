"""Geometry of the MoPOR agent shared by the simulator and the simulator-free code.

The URDF in ``tasks/assets/mopor_base.urdf`` uses these numbers (a sim test checks that the
rendered camera agrees with :func:`camera_pose`).
"""

from __future__ import annotations

import math

import numpy as np

from .episode import Pose2D

__all__ = [
    "AGENT_RADIUS_M",
    "BASE_TOP_M",
    "CAMERA_FAR_M",
    "CAMERA_FORWARD_M",
    "CAMERA_FOV_RAD",
    "CAMERA_HEIGHT_M",
    "CAMERA_NEAR_M",
    "CAMERA_PITCH_RAD",
    "REACH_M",
    "camera_pose",
    "intrinsics",
]

AGENT_RADIUS_M = 0.22
BASE_TOP_M = 0.45
"""Height of the top of the base's collision cylinder: a thing lower than this can be hit by the base."""
CAMERA_HEIGHT_M = 1.3
CAMERA_FORWARD_M = 0.05
CAMERA_PITCH_RAD = 0.4363   # 25 degrees down
CAMERA_FOV_RAD = math.radians(90.0)  # vertical field of view
CAMERA_NEAR_M = 0.05
CAMERA_FAR_M = 20.0
REACH_M = 1.5
"""Horizontal distance from the base centre within which the magic grasp can pick or place."""


def camera_pose(base: Pose2D) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), rotation (3, 3)) of the head camera for a base pose.

    Rotation columns are the camera's forward, left and up axes in the world (SAPIEN camera
    convention: x forward, y left, z up).
    """
    c, s = math.cos(base.yaw), math.sin(base.yaw)
    pos = np.array([base.x + c * CAMERA_FORWARD_M, base.y + s * CAMERA_FORWARD_M, CAMERA_HEIGHT_M])
    cp, sp = math.cos(CAMERA_PITCH_RAD), math.sin(CAMERA_PITCH_RAD)
    yaw_R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    pitch_R = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])  # rotation about +y (pitches x down)
    return pos, yaw_R @ pitch_R


def intrinsics(width: int, height: int, fov_y: float = CAMERA_FOV_RAD) -> np.ndarray:
    """3x3 pinhole intrinsics (OpenCV convention) for the head camera at a resolution."""
    fy = (height / 2) / math.tan(fov_y / 2)
    return np.array([[fy, 0, width / 2], [0, fy, height / 2], [0, 0, 1.0]])
