"""Camera rigs (ordered sets of uniquely named cameras) and the studio presets.

The studio preset reproduces the capture setup of Liu et al. (CVPR 2011): 12 synchronised,
calibrated cameras at 1296x972 recording at 44 fps around a roughly 3 m x 3 m area, on a ring
looking at the capture volume (Z up, metres, OpenCV cameras: :mod:`mhhi.camera`).
"""
from __future__ import annotations

import inspect
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .camera import Camera, as_int_size, as_points

@dataclass(eq=False)
class Rig:
    """An ordered set of cameras with unique names.

    ``rig[i]`` and ``rig["cam03"]`` both return a :class:`Camera`.
    """

    cameras: list[Camera]

    def __post_init__(self) -> None:
        self.cameras = list(self.cameras)
        if not self.cameras:
            raise ValueError("rig: cameras must contain at least one Camera, got none")
        for i, cam in enumerate(self.cameras):
            if not isinstance(cam, Camera):
                raise ValueError(f"rig: cameras[{i}] must be a Camera, got {type(cam).__name__}")
        names = [c.name for c in self.cameras]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"rig: camera names must be unique, duplicated: {dup}")

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.cameras]

    def __len__(self) -> int:
        return len(self.cameras)

    def __iter__(self) -> Iterator[Camera]:
        return iter(self.cameras)

    def __getitem__(self, key: int | str) -> Camera:
        if isinstance(key, str):
            for c in self.cameras:
                if c.name == key:
                    return c
            raise KeyError(f"no camera named {key!r} in rig; valid names: {self.names}")
        if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
            return self.cameras[int(key)]
        raise TypeError(f"rig index must be an int or a camera name, got {type(key).__name__}")

    def __contains__(self, name: object) -> bool:
        return any(c.name == name for c in self.cameras)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Rig):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    __hash__ = None  # type: ignore[assignment]

    def allclose(self, other: "Rig", atol: float = 1e-9) -> bool:
        """Same camera names in the same order and :meth:`Camera.allclose` for each."""
        return len(self) == len(other) and all(a.allclose(b, atol) for a, b in zip(self, other))

    def subset(self, names: Sequence[str]) -> "Rig":
        """The rig of the named cameras, in the given order."""
        return Rig([self[n] for n in names])

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project world points into every camera.

        points : (..., 3) float, metres, world frame -> (n_cams, ..., 2) float, pixels
        """
        X = as_points(points, 3, "points")
        return np.stack([c.project(X) for c in self.cameras])

    def depth(self, points: np.ndarray) -> np.ndarray:
        """points : (..., 3) -> (n_cams, ...) camera-frame z, metres."""
        X = as_points(points, 3, "points")
        return np.stack([c.depth(X) for c in self.cameras])

    def visible(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """points : (..., 3) -> (n_cams, ...) bool, in front and inside each image."""
        X = as_points(points, 3, "points")
        return np.stack([c.visible(X, margin) for c in self.cameras])

    def scaled(self, factor: float) -> "Rig":
        """Every camera :meth:`Camera.scaled` by ``factor``."""
        return Rig([c.scaled(factor) for c in self.cameras])

    def to_dict(self) -> dict[str, Any]:
        """``{"cameras": [Camera.to_dict(), ...]}``."""
        return {"cameras": [c.to_dict() for c in self.cameras]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "rig") -> "Rig":
        """Inverse of :meth:`to_dict`; ``where`` prefixes error messages (e.g. a file name)."""
        if not isinstance(d, Mapping) or "cameras" not in d:
            raise ValueError(f"{where}: expected a dict with key 'cameras', got {type(d).__name__}"
                             + (f" with keys {list(d)}" if isinstance(d, Mapping) else ""))
        cams = d["cameras"]
        if not isinstance(cams, list):
            raise ValueError(f"{where}: 'cameras' must be a list, got {type(cams).__name__}")
        cameras = [Camera.from_dict(c, f"{where}: cameras[{i}]") for i, c in enumerate(cams)]
        try:
            return cls(cameras)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from exc


# --------------------------------------------------------------------------- presets

#: Default studio geometry (see :func:`studio`).
STUDIO_RADIUS_M = 4.5
STUDIO_HEIGHTS_M = (1.2, 2.4)
STUDIO_TARGET_M = (0.0, 0.0, 1.0)
STUDIO_FOV_X_DEG = 60.0


def ring_rig(
    n_cameras: int,
    width: int,
    height: int,
    *,
    radius: float = STUDIO_RADIUS_M,
    heights: Sequence[float] = STUDIO_HEIGHTS_M,
    target: Sequence[float] = STUDIO_TARGET_M,
    fov_x_deg: float = STUDIO_FOV_X_DEG,
    azimuth_offset_deg: float = 0.0,
    distortion: Sequence[float] | None = None,
    name_format: str = "cam{:02d}",
) -> Rig:
    """Cameras evenly spaced on a horizontal ring, all looking at ``target``.

    Camera ``i`` sits at ``eye_i = (tx + r cos a_i, ty + r sin a_i, heights[i % len(heights)])``
    with ``a_i = azimuth_offset + 360 i / n`` degrees, and is built by
    :meth:`Camera.look_at` with world up ``+Z``, square pixels, centred principal point.
    ``distortion = (k1, k2, p1, p2, k3)`` is applied to every camera (default zero).
    """
    n = as_int_size(n_cameras, "n_cameras")
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive number of metres, got {radius!r}")
    hs = [float(h) for h in np.atleast_1d(np.asarray(heights, dtype=np.float64))]
    if not hs:
        raise ValueError("heights must contain at least one camera height (metres), got none")
    tgt = np.asarray(target, dtype=np.float64).reshape(3)
    if distortion is not None:
        dd = np.asarray(distortion, dtype=np.float64)
        if dd.shape != (5,):
            raise ValueError(
                f"distortion must be 5 coefficients (k1, k2, p1, p2, k3), got shape {dd.shape}"
            )
    else:
        dd = None
    cams = []
    for i in range(n):  # loop over cameras, not points
        a = math.radians(azimuth_offset_deg + 360.0 * i / n)
        eye = (tgt[0] + radius * math.cos(a), tgt[1] + radius * math.sin(a), hs[i % len(hs)])
        cams.append(
            Camera.look_at(
                name_format.format(i), eye, tgt, width=width, height=height,
                fov_x_deg=fov_x_deg, dist=dd,
            )
        )
    return Rig(cams)


def studio(
    n_cameras: int = 12,
    width: int = 1296,
    height: int = 972,
    *,
    radius: float = STUDIO_RADIUS_M,
    heights: Sequence[float] = STUDIO_HEIGHTS_M,
    target: Sequence[float] = STUDIO_TARGET_M,
    fov_x_deg: float = STUDIO_FOV_X_DEG,
    azimuth_offset_deg: float = 0.0,
    distortion: Sequence[float] | None = None,
    name_format: str = "cam{:02d}",
) -> Rig:
    """The paper's capture studio (Liu et al. CVPR 2011): 12 cameras at 1296x972.

    Cameras on a ring of radius 4.5 m around the centre of a ~3 m x 3 m capture area,
    alternately at 1.2 m and 2.4 m height, all aimed at (0, 0, 1.0) m, horizontal field of
    view 60 degrees (vertical about 46.8 degrees, fx = fy ~ 1122 px at 1296x972), names
    ``cam00``..``cam11``. With these values a 1.9 m tall person standing anywhere within 1 m
    of the centre (body radius up to 0.3 m, i.e. a cylinder of radius 1.3 m, 0..1.9 m high)
    projects inside every image with at least 8.9 % of the image height as margin (the
    tightest direction is vertical, for the upper cameras); even the full inscribed circle of
    the 3 m x 3 m area (radius 1.5 m) keeps ~4.8 %. A person at the centre is ~470 px tall.
    See :func:`ring_rig`.
    """
    return ring_rig(
        n_cameras, width, height, radius=radius, heights=heights, target=target,
        fov_x_deg=fov_x_deg, azimuth_offset_deg=azimuth_offset_deg, distortion=distortion,
        name_format=name_format,
    )


def small(n_cameras: int = 12, width: int = 324, height: int = 243, **kwargs: Any) -> Rig:
    """The studio geometry at quarter resolution (324x243). Keywords as :func:`studio`."""
    return studio(n_cameras, width, height, **kwargs)


def tiny(n_cameras: int = 4, width: int = 96, height: int = 72, **kwargs: Any) -> Rig:
    """Four studio-geometry cameras at 96x72, for fast tests. Keywords as :func:`studio`."""
    return studio(n_cameras, width, height, **kwargs)


#: Rig presets by name; each is called as ``RIG_PRESETS[name](**overrides)``.
RIG_PRESETS: dict[str, Callable[..., Rig]] = {"studio": studio, "small": small, "tiny": tiny}


def rig_preset(name: str, **overrides: Any) -> Rig:
    """Build the preset rig ``name`` (``"studio"``, ``"small"``, ``"tiny"``) with keyword overrides.

    Example: ``rig_preset("studio", n_cameras=8, distortion=(-0.2, 0.05, 0, 0, 0))``.
    """
    if name not in RIG_PRESETS:
        raise ValueError(f"unknown rig preset {name!r}; expected one of {sorted(RIG_PRESETS)}")
    fn = RIG_PRESETS[name]
    accepted = set(inspect.signature(studio).parameters) | set(inspect.signature(fn).parameters)
    unknown = sorted(set(overrides) - accepted - {"kwargs"})
    if unknown:
        raise ValueError(
            f"rig preset {name!r}: unknown overrides {unknown}; expected some of "
            f"{sorted(accepted - {'kwargs'})}"
        )
    return fn(**overrides)
