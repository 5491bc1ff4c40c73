"""Reprojection error between two calibrations of the same rig, over the capture volume.

For camera ``c`` with true parameters ``P_c`` and estimated ``P'_c`` and the sample points
``X_i`` of the capture volume that the true camera sees (in front, inside the image),

    RMS_c = sqrt( mean_i || pi(P_c, X_i) - pi(P'_c, X_i) ||^2 )   (pixels),

``pi`` the full projection of :meth:`mhhi.camera.Camera.project`. It is the image-space error
a tracker makes by projecting with the estimated camera instead of the true one; the synthesizer
(:mod:`mhhi.synth.calibration_error`) scales its perturbations to it and ``mhhi inspect``
reports it, so both use this one definition.

The capture volume (:data:`CAPTURE_VOLUME_M`) is a box centred at the origin on the floor
(metres, Z up, floor z = 0), sampled on a regular grid.
"""
from __future__ import annotations

import numpy as np

from .rig import Rig

#: capture volume every camera must see part of: a box centred at the origin on the floor, metres
CAPTURE_VOLUME_M = (3.0, 3.0, 2.0)
_GRID = (7, 7, 5)  # sample points of the box per axis


def capture_volume_points() -> np.ndarray:
    """(N, 3) grid of points filling :data:`CAPTURE_VOLUME_M` (centred at the origin, 0 <= z)."""
    sx, sy, sz = CAPTURE_VOLUME_M
    axes = [np.linspace(-sx / 2, sx / 2, _GRID[0]), np.linspace(-sy / 2, sy / 2, _GRID[1]), np.linspace(0.0, sz, _GRID[2])]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def camera_reprojection_rms(true_cam, est_cam, points: np.ndarray) -> float:
    """``RMS_c`` of the module docstring for one camera (NaN when it sees none of ``points``)."""
    X = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    X = X[true_cam.visible(X)]
    if len(X) == 0:
        return float("nan")
    d = true_cam.project(X) - est_cam.project(X)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=-1))))


def reprojection_rms(true_rig: Rig, est_rig: Rig, points: np.ndarray | None = None) -> np.ndarray:
    """Per camera of ``true_rig`` (matched by name in ``est_rig``) its ``RMS_c``, pixels, over
    ``points`` (default :func:`capture_volume_points`). Raises ValueError when the names differ."""
    if sorted(true_rig.names) != sorted(est_rig.names):
        raise ValueError(f"the calibrations have different cameras: {true_rig.names} vs {est_rig.names}")
    X = capture_volume_points() if points is None else points
    return np.array([camera_reprojection_rms(c, est_rig[c.name], X) for c in true_rig])


__all__ = ["CAPTURE_VOLUME_M", "capture_volume_points", "camera_reprojection_rms", "reprojection_rms"]
