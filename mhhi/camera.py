"""Pinhole cameras with OpenCV distortion: the camera model every package shares.

Conventions
-----------
* World frame: right-handed, Z up, metres.
* Camera frame (OpenCV): x right, y down, z forward (along the optical axis).
  A world point ``X`` maps to camera coordinates ``x_cam = R @ X + t``; ``R`` is the
  world-to-camera rotation, the camera centre is ``C = -R^T t``.
* Pixels: OpenCV's convention, pixel centres at integer coordinates, so an image of
  width ``w`` covers ``u`` in ``[-0.5, w - 0.5]``; ``u`` grows to the right, ``v`` down.
* Distortion: OpenCV's 5-coefficient model ``(k1, k2, p1, p2, k3)`` on normalised
  coordinates ``(x, y) = (X_c / Z_c, Y_c / Z_c)``, ``r^2 = x^2 + y^2``::

      x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
      y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
      [u, v, 1]^T = K [x_d, y_d, 1]^T

  (with zero skew ``K[0, 1]`` this is exactly ``cv2.projectPoints``; OpenCV ignores the
  skew term, this module applies the full ``K``).

Frame rate is a property of a sequence, not of a camera; the paper's value is
:data:`PAPER_FPS`. Rigs of cameras and the studio presets are in :mod:`mhhi.rig`.
"""
from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .limits import check_image_size

#: Frame rate of the paper's recordings (frames per second).
PAPER_FPS: float = 44.0

#: Tolerance on ``R R^T = I`` (max abs entry) and ``det R = 1``.
ROTATION_TOL: float = 1e-6

_CAMERA_KEYS = ("name", "width", "height", "K", "dist", "R", "t")


# --------------------------------------------------------------------------- helpers


def as_points(points: Any, dim: int, what: str) -> np.ndarray:
    """(Shared with :mod:`mhhi.rig`.) ``points`` as a float64 array of shape (..., dim); ValueError naming ``what`` otherwise."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != dim:
        raise ValueError(f"{what} must have shape (..., {dim}), got shape {arr.shape}")
    return arr


def as_int_size(value: Any, what: str) -> int:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{what} must be a positive integer, got {value!r}")
    if not float(value).is_integer() or value <= 0:
        raise ValueError(f"{what} must be a positive integer, got {value!r}")
    return int(value)


def apply_distortion(xy: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Distort normalised image coordinates with OpenCV's 5-coefficient model.

    ``x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)``,
    ``y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y``.

    Parameters
    ----------
    xy : (..., 2) float, undistorted normalised coordinates ``(X_c/Z_c, Y_c/Z_c)``
    dist : (5,) float, ``(k1, k2, p1, p2, k3)``

    Returns
    -------
    (..., 2) float, distorted normalised coordinates
    """
    xy = as_points(xy, 2, "xy")
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=np.float64).reshape(5)
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def remove_distortion(
    xy_d: np.ndarray, dist: np.ndarray, max_iter: int = 50, tol: float = 1e-14
) -> np.ndarray:
    """Invert :func:`apply_distortion` by Newton's method (vectorised over points).

    Solves ``apply_distortion(xy, dist) = xy_d`` for ``xy``, starting at ``xy = xy_d``
    and using the analytic 2x2 Jacobian of the distortion map. Points where the
    iteration does not reach a residual below ``1e-10`` (far outside the range where
    the polynomial model is invertible) are returned as NaN.

    Parameters
    ----------
    xy_d : (..., 2) float, distorted normalised coordinates
    dist : (5,) float, ``(k1, k2, p1, p2, k3)``

    Returns
    -------
    (..., 2) float, undistorted normalised coordinates
    """
    xy_d = as_points(xy_d, 2, "xy_d")
    dist = np.asarray(dist, dtype=np.float64).reshape(5)
    if not np.any(dist):
        return xy_d.copy()
    k1, k2, p1, p2, k3 = dist
    xy = xy_d.copy()
    with np.errstate(all="ignore"):
        for _ in range(max_iter):
            res = apply_distortion(xy, dist) - xy_d
            if not np.nanmax(np.abs(res), initial=0.0) > tol:
                break
            x, y = xy[..., 0], xy[..., 1]
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            g = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
            a = radial + 2.0 * g * x * x + 2.0 * p1 * y + 6.0 * p2 * x  # d x_d / d x
            b = 2.0 * g * x * y + 2.0 * p1 * x + 2.0 * p2 * y  # d x_d / d y == d y_d / d x
            d = radial + 2.0 * g * y * y + 6.0 * p1 * y + 2.0 * p2 * x  # d y_d / d y
            det = a * d - b * b
            dx = (d * res[..., 0] - b * res[..., 1]) / det
            dy = (a * res[..., 1] - b * res[..., 0]) / det
            xy = xy - np.stack([dx, dy], axis=-1)
        res = np.abs(apply_distortion(xy, dist) - xy_d).max(axis=-1)
    bad = ~(res < 1e-10)
    if np.any(bad):
        xy = xy.copy()
        xy[bad] = np.nan
    return xy


# --------------------------------------------------------------------------- Camera


@dataclass(eq=False)
class Camera:
    """A calibrated pinhole camera with OpenCV distortion.

    Attributes
    ----------
    name : str, unique within a rig
    K : (3, 3) float, intrinsics ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, pixels
    dist : (5,) float, distortion ``(k1, k2, p1, p2, k3)``
    R : (3, 3) float, world-to-camera rotation (orthonormal, det +1)
    t : (3,) float, metres; ``x_cam = R @ X + t``
    width, height : int, image size in pixels

    Inputs are copied to float64 arrays; ``dist`` and ``t`` may be given as any array
    with 5 resp. 3 elements (e.g. (1, 5) or (3, 1)).
    """

    name: str
    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray
    t: np.ndarray
    width: int
    height: int

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"camera name must be a non-empty string, got {self.name!r}")
        who = f"camera {self.name!r}"

        def arr(value: Any, field_name: str) -> np.ndarray:
            try:
                a = np.array(value, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{who}: {field_name} must be numeric, got {value!r}") from exc
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{who}: {field_name} must be finite, got {a.tolist()}")
            return a

        K = arr(self.K, "K")
        if K.shape != (3, 3):
            raise ValueError(f"{who}: K must have shape (3, 3), got shape {K.shape}")
        if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or abs(K[2, 2] - 1.0) > 1e-12:
            raise ValueError(
                f"{who}: K must be upper-triangular with K[2, 2] == 1 "
                f"([[fx, s, cx], [0, fy, cy], [0, 0, 1]]), got {K.tolist()}"
            )
        if not (K[0, 0] > 0 and K[1, 1] > 0):
            raise ValueError(
                f"{who}: K focal lengths must be positive, got fx={float(K[0, 0])!r}, fy={float(K[1, 1])!r}"
            )
        dist = arr(self.dist, "dist")
        if dist.size != 5:
            raise ValueError(
                f"{who}: dist must have 5 coefficients (k1, k2, p1, p2, k3), "
                f"got shape {dist.shape}"
            )
        R = arr(self.R, "R")
        if R.shape != (3, 3):
            raise ValueError(f"{who}: R must have shape (3, 3), got shape {R.shape}")
        ortho_err = float(np.abs(R @ R.T - np.eye(3)).max())
        det = float(np.linalg.det(R))
        if ortho_err > ROTATION_TOL or abs(det - 1.0) > ROTATION_TOL:
            raise ValueError(
                f"{who}: R must be a rotation (orthonormal, det +1, within {ROTATION_TOL:g}), "
                f"got max|R R^T - I| = {ortho_err:.3g}, det = {det:.6g}"
            )
        t = arr(self.t, "t")
        if t.size != 3:
            raise ValueError(f"{who}: t must have 3 elements, got shape {t.shape}")
        self.K = K
        self.dist = dist.reshape(5)
        self.R = R
        self.t = t.reshape(3)
        self.width = as_int_size(self.width, f"{who}: width")
        self.height = as_int_size(self.height, f"{who}: height")
        check_image_size(self.width, self.height, f"{who}: image size")

    # ------------------------------------------------------------------ basics

    def __eq__(self, other: object) -> bool:
        """Exact equality of name, size and all parameters."""
        if not isinstance(other, Camera):
            return NotImplemented
        return (
            self.name == other.name
            and self.width == other.width
            and self.height == other.height
            and all(
                np.array_equal(getattr(self, f), getattr(other, f)) for f in ("K", "dist", "R", "t")
            )
        )

    __hash__ = None  # type: ignore[assignment]  # mutable

    def allclose(self, other: "Camera", atol: float = 1e-9) -> bool:
        """Same name and size, and every parameter within ``atol`` (absolute)."""
        return (
            self.name == other.name
            and self.width == other.width
            and self.height == other.height
            and all(
                np.allclose(getattr(self, f), getattr(other, f), rtol=0.0, atol=atol)
                for f in ("K", "dist", "R", "t")
            )
        )

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        return (self.width, self.height)

    @property
    def center(self) -> np.ndarray:
        """Camera centre ``C = -R^T t``: (3,) float, metres, world frame."""
        return -self.R.T @ self.t

    @property
    def projection_matrix(self) -> np.ndarray:
        """``P = K [R | t]``: (3, 4) float (ignores distortion)."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def fov_deg(self) -> tuple[float, float]:
        """Horizontal and vertical field of view in degrees, ignoring distortion and skew.

        ``fov_x = atan((cx + 0.5) / fx) + atan((w - 0.5 - cx) / fx)``, likewise for y.
        """
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        fx_deg = math.degrees(math.atan((cx + 0.5) / fx) + math.atan((self.width - 0.5 - cx) / fx))
        fy_deg = math.degrees(math.atan((cy + 0.5) / fy) + math.atan((self.height - 0.5 - cy) / fy))
        return (fx_deg, fy_deg)

    # ------------------------------------------------------------------ geometry

    def world_to_camera(self, points: np.ndarray) -> np.ndarray:
        """``x_cam = R @ X + t``.

        points : (..., 3) float, metres, world frame -> (..., 3) float, metres, camera frame
        """
        X = as_points(points, 3, "points")
        return X @ self.R.T + self.t

    def camera_to_world(self, points_cam: np.ndarray) -> np.ndarray:
        """``X = R^T (x_cam - t)``.

        points_cam : (..., 3) float, metres, camera frame -> (..., 3) float, metres, world frame
        """
        x = as_points(points_cam, 3, "points_cam")
        return (x - self.t) @ self.R

    def depth(self, points: np.ndarray) -> np.ndarray:
        """Camera-frame z of world points, ``z = R[2] @ X + t[2]``.

        points : (..., 3) float, metres, world frame -> (...) float, metres
        """
        X = as_points(points, 3, "points")
        return X @ self.R[2] + self.t[2]

    def in_front(self, points: np.ndarray, min_depth: float = 0.0) -> np.ndarray:
        """Whether points lie in front of the camera, ``depth > min_depth``.

        points : (..., 3) float, metres, world frame -> (...) bool
        """
        return self.depth(points) > min_depth

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project world points to pixels with the full OpenCV distortion model.

        ``x_cam = R X + t``; ``(x, y) = (x_cam / z_cam, y_cam / z_cam)``; distort (module
        docstring); ``[u, v, 1] = K [x_d, y_d, 1]``. Same as ``cv2.projectPoints`` for zero
        skew. Points with ``z_cam <= 0`` give meaningless (or inf/NaN) pixels, as in
        OpenCV; mask them with :meth:`in_front`.

        Parameters
        ----------
        points : (..., 3) float, metres, world frame

        Returns
        -------
        (..., 2) float, pixels ``(u, v)``
        """
        xc = self.world_to_camera(points)
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = xc[..., :2] / xc[..., 2:3]
        if np.any(self.dist):
            xy = apply_distortion(xy, self.dist)
        K = self.K
        u = K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2]
        v = K[1, 1] * xy[..., 1] + K[1, 2]
        return np.stack([u, v], axis=-1)

    def projection_jacobian(self, points: np.ndarray) -> np.ndarray:
        """Exact Jacobian ``d (u, v) / d X`` of :meth:`project`, distortion included.

        By the chain rule through ``x_cam = R X + t``, the perspective division and the
        distortion polynomial (module docstring)::

            J = K[:2, :2] D P R,   P = [[1/z, 0, -x/z], [0, 1/z, -y/z]] = d(x, y) / d x_cam,
            D = d(x_d, y_d) / d(x, y)   (the identity without distortion)

        points : (..., 3) float, metres, world frame (flattened to N points)
        -> (N, 2, 3) float, pixels per metre
        """
        X = np.asarray(points, np.float64).reshape(-1, 3)
        xc = X @ self.R.T + self.t
        z = xc[:, 2]
        iz = 1.0 / z
        x, y = xc[:, 0] * iz, xc[:, 1] * iz
        P = np.zeros((len(X), 2, 3))
        P[:, 0, 0] = iz
        P[:, 1, 1] = iz
        P[:, 0, 2] = -x * iz
        P[:, 1, 2] = -y * iz
        K = self.K
        if np.any(self.dist):
            k1, k2, p1, p2, k3 = np.asarray(self.dist, np.float64).reshape(5)
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            g = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
            a = radial + 2.0 * g * x * x + 2.0 * p1 * y + 6.0 * p2 * x
            b = 2.0 * g * x * y + 2.0 * p1 * x + 2.0 * p2 * y
            d = radial + 2.0 * g * y * y + 6.0 * p1 * y + 2.0 * p2 * x
            D = np.stack([np.stack([a, b], -1), np.stack([b, d], -1)], -2)  # (N, 2, 2)
            A = np.einsum("ij,njk->nik", K[:2, :2], D)
        else:
            A = np.broadcast_to(K[:2, :2], (len(X), 2, 2))
        return np.einsum("nij,njk,kl->nil", A, P, self.R)

    def in_image(self, pixels: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether pixels lie inside the image, shrunk by ``margin`` pixels on each side.

        ``-0.5 + margin <= u <= width - 0.5 - margin`` and likewise for ``v``.
        pixels : (..., 2) float -> (...) bool
        """
        p = as_points(pixels, 2, "pixels")
        lo = -0.5 + margin
        return (
            (p[..., 0] >= lo)
            & (p[..., 0] <= self.width - 0.5 - margin)
            & (p[..., 1] >= lo)
            & (p[..., 1] <= self.height - 0.5 - margin)
        )

    def visible(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """In front of the camera and projecting inside the image (no occlusion test).

        points : (..., 3) float, metres, world frame -> (...) bool
        """
        return self.in_front(points) & self.in_image(self.project(points), margin)

    def normalized_coordinates(self, pixels: np.ndarray) -> np.ndarray:
        """Undistorted normalised coordinates ``(X_c/Z_c, Y_c/Z_c)`` of pixels.

        ``[x_d, y_d, 1] = K^-1 [u, v, 1]``, then :func:`remove_distortion`.
        pixels : (..., 2) float -> (..., 2) float (NaN where undistortion fails)
        """
        p = as_points(pixels, 2, "pixels")
        K = self.K
        yd = (p[..., 1] - K[1, 2]) / K[1, 1]
        xd = (p[..., 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
        return remove_distortion(np.stack([xd, yd], axis=-1), self.dist)

    def pixel_rays(self, pixels: np.ndarray) -> np.ndarray:
        """Unit viewing directions of pixels, world frame.

        ``d = R^T [x, y, 1] / |[x, y, 1]|`` with ``(x, y)`` the undistorted normalised
        coordinates; the ray is ``C + s d``, ``s >= 0``.
        pixels : (..., 2) float -> (..., 3) float, unit vectors, world frame
        """
        xy = self.normalized_coordinates(pixels)
        d = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
        return d @ self.R

    def unproject(self, pixels: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """World points seen at ``pixels`` at camera-frame depth ``depth`` (inverse of project).

        ``x_cam = depth * [x, y, 1]``, ``X = R^T (x_cam - t)``.

        Parameters
        ----------
        pixels : (..., 2) float
        depth : (...) float, metres, camera z (broadcast against ``pixels[..., 0]``)

        Returns
        -------
        (..., 3) float, metres, world frame
        """
        xy = self.normalized_coordinates(pixels)
        z = np.asarray(depth, dtype=np.float64)[..., None]
        xy, z = np.broadcast_arrays(xy, z)
        xc = np.concatenate([xy * z, z[..., :1]], axis=-1)
        return self.camera_to_world(xc)

    # ------------------------------------------------------------------ variants

    def scaled(self, factor: float) -> "Camera":
        """The same camera at a resolution scaled by ``factor``.

        With pixel centres at integer coordinates, a pixel coordinate maps as
        ``p' = (p + 0.5) s - 0.5``, hence ``fx' = s fx``, ``fy' = s fy``, ``skew' = s skew``,
        ``cx' = (cx + 0.5) s - 0.5``, ``cy' = (cy + 0.5) s - 0.5``; distortion and pose are
        unchanged. ``width * factor`` and ``height * factor`` must be integers.
        """
        s = float(factor)
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"camera {self.name!r}: scale factor must be positive, got {factor!r}")
        w, h = self.width * s, self.height * s
        if abs(w - round(w)) > 1e-6 or abs(h - round(h)) > 1e-6:
            raise ValueError(
                f"camera {self.name!r}: scale factor {factor!r} gives a non-integer image size "
                f"{w:g}x{h:g} from {self.width}x{self.height}; expected integer width and height"
            )
        K = self.K.copy()
        K[0, 0] *= s
        K[0, 1] *= s
        K[1, 1] *= s
        K[0, 2] = (K[0, 2] + 0.5) * s - 0.5
        K[1, 2] = (K[1, 2] + 0.5) * s - 0.5
        return Camera(self.name, K, self.dist.copy(), self.R.copy(), self.t.copy(), round(w), round(h))

    def renamed(self, name: str) -> "Camera":
        """A copy with another name."""
        return Camera(name, self.K.copy(), self.dist.copy(), self.R.copy(), self.t.copy(), self.width, self.height)

    @classmethod
    def look_at(
        cls,
        name: str,
        eye: Sequence[float],
        target: Sequence[float],
        up: Sequence[float] = (0.0, 0.0, 1.0),
        *,
        width: int,
        height: int,
        fov_x_deg: float | None = None,
        fx: float | None = None,
        fy: float | None = None,
        cx: float | None = None,
        cy: float | None = None,
        dist: Sequence[float] | None = None,
    ) -> "Camera":
        """A camera at ``eye`` whose optical axis passes through ``target``.

        Axes (rows of ``R``): ``z = (target - eye) / |.|``, ``x = z x up / |.|`` (right),
        ``y = z x x`` (down in the image); ``t = -R eye``. Give exactly one of
        ``fov_x_deg`` (then ``fx = (width / 2) / tan(fov_x / 2)``, the full image width
        ``[-0.5, width - 0.5]`` spanning the field of view) and ``fx``; ``fy`` defaults to
        ``fx`` (square pixels), the principal point to the image centre
        ``((width - 1) / 2, (height - 1) / 2)``; ``dist`` to zero.

        eye, target, up : (3,) float, metres, world frame
        """
        eye_a = as_points(eye, 3, "eye").reshape(3)
        tgt = as_points(target, 3, "target").reshape(3)
        up_a = as_points(up, 3, "up").reshape(3)
        z = tgt - eye_a
        nz = np.linalg.norm(z)
        if not nz > 0:
            raise ValueError(f"camera {name!r}: target must differ from eye, both are {eye_a.tolist()}")
        z = z / nz
        x = np.cross(z, up_a)
        nx = np.linalg.norm(x)
        if not nx > 1e-9 * max(np.linalg.norm(up_a), 1e-300):
            raise ValueError(
                f"camera {name!r}: up {up_a.tolist()} must not be parallel to the viewing "
                f"direction {z.tolist()}"
            )
        x = x / nx
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        t = -R @ eye_a
        width = as_int_size(width, f"camera {name!r}: width")
        height = as_int_size(height, f"camera {name!r}: height")
        if (fov_x_deg is None) == (fx is None):
            raise ValueError(
                f"camera {name!r}: give exactly one of fov_x_deg and fx, got "
                f"fov_x_deg={fov_x_deg!r}, fx={fx!r}"
            )
        if fov_x_deg is not None:
            if not (0.0 < fov_x_deg < 180.0):
                raise ValueError(
                    f"camera {name!r}: fov_x_deg must be in (0, 180) degrees, got {fov_x_deg!r}"
                )
            fx = 0.5 * width / math.tan(math.radians(fov_x_deg) / 2.0)
        fy = fx if fy is None else fy
        cx = (width - 1) / 2.0 if cx is None else cx
        cy = (height - 1) / 2.0 if cy is None else cy
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        d = np.zeros(5) if dist is None else dist
        return cls(name, K, d, R, t, width, height)

    # ------------------------------------------------------------------ serialisation

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict: ``name, width, height, K (3x3 lists), dist (5), R (3x3), t (3)``."""
        return {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "K": self.K.tolist(),
            "dist": self.dist.tolist(),
            "R": self.R.tolist(),
            "t": self.t.tolist(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "camera") -> "Camera":
        """Inverse of :meth:`to_dict`; ``where`` prefixes error messages (e.g. a file name)."""
        if not isinstance(d, Mapping):
            raise ValueError(f"{where}: expected a dict with keys {list(_CAMERA_KEYS)}, got {type(d).__name__}")
        missing = [k for k in _CAMERA_KEYS if k not in d]
        extra = [k for k in d if k not in _CAMERA_KEYS]
        if missing or extra:
            raise ValueError(
                f"{where} (name {d.get('name')!r}): expected keys {list(_CAMERA_KEYS)}, "
                f"missing {missing}, unexpected {extra}"
            )
        try:
            return cls(d["name"], d["K"], d["dist"], d["R"], d["t"], d["width"], d["height"])
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from exc
