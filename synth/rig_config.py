"""A calibrated rig given to the synthesizer (``SynthConfig.calibration``): its conversion to
the suite's world frame and the check that every camera sees the capture volume.

World frame of the suite: metres, Z up, floor at z = 0. A calibration whose world has another
up axis or its floor elsewhere is converted with ``world_transform = {"up": u, "floor": h}``
(``u`` one of :data:`UP_AXES`, the file's up direction; ``h`` the floor's coordinate along it,
metres) by the 4x4 transform

    X_suite = T X_file,   T = [[A, -h e_z], [0, 0, 0, 1]],

where ``A`` is the rotation of :data:`UP_AXES` taking the file's up axis to ``e_z = (0, 0, 1)``
(so ``z_suite = u . X_file - h``). A camera ``x_cam = R X_file + t`` becomes ``R' = R A^T``,
``t' = t + h R' e_z`` (``K``, distortion and image size unchanged).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from mhhi.calibration_compare import CAPTURE_VOLUME_M, capture_volume_points
from mhhi.camera import Camera
from mhhi.rig import Rig

#: up axis of the file's world -> rotation A with ``A @ up = e_z`` (right-handed, det +1)
UP_AXES: dict[str, np.ndarray] = {
    "z": np.eye(3),
    "-z": np.diag([1.0, -1.0, -1.0]),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "-y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
    "x": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    "-x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
}
WORLD_TRANSFORM_KEYS = ("up", "floor")


def parse_world_transform(value: Any) -> dict | None:
    """Validate ``{"up": <UP_AXES key>, "floor": metres}`` (both optional: ``z``, ``0.0``); None stays None."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise ValueError(f"world_transform must be null or an object with keys {list(WORLD_TRANSFORM_KEYS)}, got {value!r}")
    extra = sorted(set(value) - set(WORLD_TRANSFORM_KEYS))
    if extra:
        raise ValueError(f"world_transform: unknown keys {extra}; expected some of {list(WORLD_TRANSFORM_KEYS)}")
    up = value.get("up", "z")
    if up not in UP_AXES:
        raise ValueError(f"world_transform.up must be one of {list(UP_AXES)}, got {up!r}")
    floor = value.get("floor", 0.0)
    if isinstance(floor, bool) or not isinstance(floor, (int, float)) or not np.isfinite(floor):
        raise ValueError(f"world_transform.floor must be a finite number of metres, got {floor!r}")
    return {"up": up, "floor": float(floor)}


def world_transform_matrix(up: str = "z", floor: float = 0.0) -> np.ndarray:
    """The 4x4 ``T`` of the module docstring: ``X_suite = T @ [X_file, 1]``."""
    T = np.eye(4)
    T[:3, :3] = UP_AXES[up]
    T[2, 3] = -float(floor)
    return T


def to_suite_world(rig: Rig, up: str = "z", floor: float = 0.0) -> Rig:
    """Every camera re-expressed in the suite's world: ``R' = R A^T``, ``t' = t + h R' e_z``."""
    A = UP_AXES[up]
    if up == "z" and floor == 0.0:
        return rig
    cams = []
    for c in rig:
        R = c.R @ A.T
        cams.append(Camera(c.name, c.K, c.dist, R, c.t + float(floor) * R[:, 2], c.width, c.height))
    return Rig(cams)


def blind_cameras(rig: Rig) -> list[str]:
    """Names of the cameras that see none of the capture volume's sample points (in front, in the
    image), and of those below the floor (centre z < 0), which would film the volume through it:
    both mean a wrong up axis, floor height or sign in the calibration."""
    X = capture_volume_points()
    return [c.name for c in rig if c.center[2] < 0.0 or not np.any(c.visible(X))]


__all__ = ["UP_AXES", "CAPTURE_VOLUME_M", "parse_world_transform", "world_transform_matrix", "to_suite_world",
           "capture_volume_points", "blind_cameras"]
