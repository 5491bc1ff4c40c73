"""Push-apart resolution of interpenetrating generated motion.

Depth and distance are measured with :func:`mhhi.contact.interpenetration` (method and
accuracy are documented there).

Resolution (:func:`resolve_by_separation`)
------------------------------------------
Generators call :func:`resolve_by_separation`: where a frame's depth exceeds
:data:`PENETRATION_TOLERANCE` the two people are moved apart horizontally, each by half of a
separation ``s``, along the line between their pelvises; ``s`` is grown in steps until the
frame is within tolerance, then the per-frame separations are smoothed in time (running max,
then moving average, which never lowers any frame's value) so the motion stays smooth, and
depth and distance are measured again *after* resolution.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d

from mhhi.contact import interpenetration

#: Interpenetration depth (m) a generator accepts after resolution.
PENETRATION_TOLERANCE = 0.015

__all__ = ["PENETRATION_TOLERANCE", "interpenetration", "measure", "resolve_by_separation"]


def _shift(poses: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Move the two people (poses (T, 2, 39)) apart horizontally by s (T,) in total."""
    out = poses.copy()
    d = poses[:, 1, :2] - poses[:, 0, :2]
    n = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    out[:, 0, :2] -= 0.5 * s[:, None] * n
    out[:, 1, :2] += 0.5 * s[:, None] * n
    return out


def measure(actors, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth and minimum distance (T,) each, metres, of a (T, 2, 39) two-person clip."""
    a, b = actors
    return interpenetration(a, a.skin(poses[:, 0]), b, b.skin(poses[:, 1]))


def resolve_by_separation(
    actors, poses: np.ndarray, *, tolerance: float = PENETRATION_TOLERANCE, step: float = 0.005,
    max_separation: float = 0.5, smooth_frames: int = 5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Push the two people apart where they interpenetrate by more than ``tolerance``.

    poses : (T, 2, 39). Returns ``(poses, depth, min_distance)`` with depth and distance
    measured after resolution. Raises RuntimeError if a frame cannot be brought within
    tolerance by ``max_separation`` metres.
    """
    base = np.asarray(poses, dtype=np.float64)
    T = base.shape[0]
    s = np.zeros(T)
    depth, dist = measure(actors, base)
    k = 2 * smooth_frames + 1
    for _ in range(6):
        bad = np.flatnonzero(depth > tolerance)
        if bad.size == 0:
            return _shift(base, s), depth, dist
        need = s.copy()
        for t in bad:
            st, d = s[t], depth[t]
            while d > tolerance:
                st += max(step, d - tolerance + 0.5 * step)
                if st > max_separation:
                    raise RuntimeError(f"frame {t}: interpenetration {depth[t]:.3f} m not resolved by {max_separation} m separation")
                d = measure(actors, _shift(base[t:t + 1], np.array([st])))[0][0]
            need[t] = st
        s = np.maximum(uniform_filter1d(maximum_filter1d(need, k, mode="nearest"), k, mode="nearest"), need)
        depth, dist = measure(actors, _shift(base, s))
    if np.any(depth > tolerance):
        raise RuntimeError("interpenetration not resolved within tolerance after 6 rounds")
    return _shift(base, s), depth, dist
