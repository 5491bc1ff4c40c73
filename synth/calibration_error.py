"""Calibration error: the *estimated* calibration a checkerboard calibration of the true rig
would give, written to a sequence's ``calibration/`` (``SynthConfig.calibration_error``).

Per camera ``c`` (index in the rig) a unit-scale error shape is drawn with
``numpy.random.default_rng([seed, c])``, each term Gaussian with the typical spread of a
checkerboard calibration (:data:`ERROR_SHAPE`):

    f'_x = f_x (1 + s e_fx),   f'_y = f_y (1 + s e_fy)        relative focal lengths, independent
    c'_x = c_x + s e_cx w/1296, c'_y = c_y + s e_cy w/1296    principal point, px (at the paper's width)
    k'_1 = k_1 + s e_k1,       k'_2 = k_2 + s e_k2            radial distortion, absolute
    R'   = exp([s e_r]_x) R                                   rotation, small axis-angle, rad
    C'   = C + s e_C,          t' = -R' C'                    camera centre, metres

(``w`` the camera's image width, ``C = -R^T t``). The common scale ``s >= 0`` is then solved
so that the reprojection RMS of :func:`mhhi.calibration_compare.camera_reprojection_rms` between
the true and the estimated camera over the capture volume's points equals the target

    RMS_c(s) = rms_px * w / 1296,

i.e. ``rms_px`` is stated at the paper's 1296-px width (default 0.3 px) and scaled with the
camera's width, so every resolution gets the same error in angle. ``RMS_c(s)`` grows
monotonically from 0 for the small errors of a calibration; ``s`` is bracketed by doubling and
found by bisection to :data:`RMS_RTOL` of the target.
"""
from __future__ import annotations

import numpy as np

from mhhi.calibration_compare import camera_reprojection_rms, capture_volume_points
from mhhi.camera import Camera
from mhhi.rig import Rig
from mhhi.rotation import axis_angle_matrix

#: width (px) at which ``rms_px`` is stated: the paper's cameras (1296 x 972)
PAPER_WIDTH_PX = 1296
DEFAULT_RMS_PX = 0.3
#: relative tolerance of the achieved RMS
RMS_RTOL = 1e-3
#: standard deviations of the unit-scale error shape (focal: relative; principal point: px at
#: the paper's width; k1, k2: absolute; rotation: rad per axis; centre: metres per axis)
ERROR_SHAPE = {"focal": 2e-3, "principal_px": 1.0, "k1": 5e-3, "k2": 5e-3, "rotation_rad": 1e-3, "centre_m": 3e-3}


def _rotation(w: np.ndarray) -> np.ndarray:
    """Rotation matrix ``exp([w]_x)`` of an axis-angle vector (identity for a zero vector)."""
    th = float(np.linalg.norm(w))
    return np.eye(3) if th < 1e-15 else axis_angle_matrix(w / th, th)


def error_shape(seed: int, cam: int) -> dict[str, np.ndarray]:
    """The unit-scale error of camera ``cam``, drawn from ``default_rng([seed, cam])``."""
    rng = np.random.default_rng([int(seed), int(cam)])
    g = ERROR_SHAPE
    return {
        "focal": rng.normal(0.0, g["focal"], 2),
        "principal_px": rng.normal(0.0, g["principal_px"], 2),
        "k12": rng.normal(0.0, [g["k1"], g["k2"]]),
        "rotation": rng.normal(0.0, g["rotation_rad"], 3),
        "centre": rng.normal(0.0, g["centre_m"], 3),
    }


def apply_error(cam: Camera, shape: dict[str, np.ndarray], scale: float) -> Camera:
    """The estimated camera: ``cam`` with ``scale`` times ``shape`` (module docstring)."""
    s = float(scale)
    K = np.array(cam.K, dtype=np.float64)
    K[0, 0] *= 1.0 + s * shape["focal"][0]
    K[1, 1] *= 1.0 + s * shape["focal"][1]
    K[:2, 2] += s * shape["principal_px"] * cam.width / PAPER_WIDTH_PX
    dist = np.zeros(5)
    dist[: len(cam.dist)] = cam.dist
    dist[:2] += s * shape["k12"]
    R = _rotation(s * shape["rotation"]) @ cam.R
    C = cam.center + s * shape["centre"]
    return Camera(cam.name, K, dist, R, -R @ C, cam.width, cam.height)


def target_rms(cam: Camera, rms_px: float) -> float:
    """The camera's target RMS, px: ``rms_px * width / 1296``."""
    return float(rms_px) * cam.width / PAPER_WIDTH_PX


def perturb_camera(cam: Camera, rms_px: float, seed: int, index: int, points: np.ndarray | None = None) -> Camera:
    """The estimated camera whose reprojection RMS to ``cam`` is :func:`target_rms`."""
    X = capture_volume_points() if points is None else points
    target = target_rms(cam, rms_px)
    shape = error_shape(seed, index)

    def rms(s: float) -> float:
        return camera_reprojection_rms(cam, apply_error(cam, shape, s), X)

    if not np.isfinite(rms(0.0)):
        raise ValueError(f"camera {cam.name!r} sees none of the capture volume; cannot scale its calibration error")
    lo, hi = 0.0, 1.0
    for _ in range(60):
        if rms(hi) >= target:
            break
        lo, hi = hi, 2.0 * hi
    else:
        raise ValueError(f"camera {cam.name!r}: no calibration error reaches a reprojection RMS of {target:g} px")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        r = rms(mid)
        if abs(r - target) <= RMS_RTOL * target:
            return apply_error(cam, shape, mid)
        lo, hi = (mid, hi) if r < target else (lo, mid)
    return apply_error(cam, shape, 0.5 * (lo + hi))


def perturb_rig(rig: Rig, rms_px: float = DEFAULT_RMS_PX, seed: int = 0, points: np.ndarray | None = None) -> Rig:
    """The estimated calibration of ``rig``: every camera perturbed (:func:`perturb_camera`)."""
    if not (np.isfinite(rms_px) and rms_px > 0):
        raise ValueError(f"rms_px must be a positive number, got {rms_px!r}")
    return Rig([perturb_camera(c, rms_px, seed, i, points) for i, c in enumerate(rig)])


__all__ = ["PAPER_WIDTH_PX", "DEFAULT_RMS_PX", "ERROR_SHAPE", "error_shape", "apply_error", "target_rms",
           "perturb_camera", "perturb_rig"]
