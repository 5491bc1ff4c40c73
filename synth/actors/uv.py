"""UV coordinates of an actor: one atlas tile per body part, cylindrical within the tile.

Convention: ``uv`` in [0, 1]², (0, 0) is the top-left corner of the atlas image, u grows to
the right and v downwards (image order; a renderer that puts v = 0 at the bottom flips v).

Each of the 15 parts gets a tile of a 4 x 4 grid. Inside a tile a surface point ``p`` of
the part with axis origin ``a``, unit axis ``e`` and reference direction ``r ⟂ e`` maps to

    s = ((p - a) · e - t_min) / (t_max - t_min)                          (along the part)
    φ = (atan2((p - a) · (e × r), (p - a) · r) / 2π + 1/2) mod 1          (around it)

so φ = 1/2 faces the reference direction (front for trunk, head and legs, up for arms,
hands and feet) and the seam φ = 0 sits behind it. UVs are per face corner: every corner
of a face is mapped with the face's part (the majority part of its corners), so
a face never spans two tiles; across the seam the small φ of a face are raised by 1, and
the tile holds φ ∈ [0, 1 + WRAP] so those faces stay inside (the texture is periodic in φ).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mhhi.geometry import face_majority
from mhhi.skeleton import JOINT_PART, JOINTS, N_PARTS, PARTS, Skeleton

GRID = 4
WRAP = 0.15  # extra φ range per tile for faces across the seam
MARGIN = 0.02  # fraction of a tile kept empty on each side (mip-map / filtering bleed)

# Axis of each part: from a joint (or end site) to another, and its reference direction.
_PART_AXES: dict[str, tuple[str, str, tuple[float, float, float]]] = {
    "pelvis": ("hip_l", "spine", (0.0, 1.0, 0.0)),
    "torso": ("spine", "neck", (0.0, 1.0, 0.0)),
    "head": ("neck", "head_top", (0.0, 1.0, 0.0)),
    "upper_arm_l": ("shoulder_l", "elbow_l", (0.0, 0.0, 1.0)),
    "forearm_l": ("elbow_l", "wrist_l", (0.0, 0.0, 1.0)),
    "hand_l": ("wrist_l", "fingertip_l", (0.0, 0.0, 1.0)),
    "thigh_l": ("hip_l", "knee_l", (0.0, 1.0, 0.0)),
    "shin_l": ("knee_l", "ankle_l", (0.0, 1.0, 0.0)),
    "foot_l": ("ankle_l", "toe_l", (0.0, 0.0, 1.0)),
}
for _k in list(_PART_AXES):
    if _k.endswith("_l"):
        a, b, r = _PART_AXES[_k]
        _PART_AXES[_k[:-2] + "_r"] = (a[:-2] + "_r", b[:-2] + "_r", r)


@dataclass
class PartFrame:
    """Cylindrical frame of one part: origin (3,), axis e (3,), reference r (3,), binormal
    ``e × r``, the covered range [t_min, t_max] along e (m) and the median radius (m)."""

    origin: np.ndarray
    axis: np.ndarray
    ref: np.ndarray
    t_min: float
    t_max: float
    radius: float

    @property
    def length(self) -> float:
        return self.t_max - self.t_min

    @property
    def circumference(self) -> float:
        return 2 * np.pi * self.radius


def part_frames(skeleton: Skeleton, vertices: np.ndarray, vertex_parts: np.ndarray) -> list[PartFrame]:
    """The 15 part frames for a rest mesh (``vertex_parts`` (V,) part index per vertex)."""
    frames = []
    for k, part in enumerate(PARTS):
        a_name, b_name, ref = _PART_AXES[part]
        a, b = skeleton.point(a_name), skeleton.point(b_name)
        if part == "pelvis":
            a = 0.5 * (skeleton.point("hip_l") + skeleton.point("hip_r"))
        e = (b - a) / np.linalg.norm(b - a)
        r = np.asarray(ref, dtype=np.float64)
        r = r - (r @ e) * e
        r /= np.linalg.norm(r)
        pv = vertices[vertex_parts == k] - a
        if len(pv) == 0:
            frames.append(PartFrame(a, e, r, 0.0, 1.0, 0.05))
            continue
        t = pv @ e
        rad = np.linalg.norm(pv - t[:, None] * e, axis=1)
        frames.append(PartFrame(a, e, r, float(t.min()), float(t.max()), float(np.median(rad))))
    return frames


def tile_origin(part_index: int) -> tuple[float, float]:
    """Top-left (u, v) of a part's tile in the atlas."""
    return (part_index % GRID) / GRID, (part_index // GRID) / GRID


def cylindrical_uv(
    vertices: np.ndarray, faces: np.ndarray, vertex_parts: np.ndarray, frames: list[PartFrame]
) -> tuple[np.ndarray, np.ndarray]:
    """Per-corner atlas UVs.

    Returns ``uv (F, 3, 2)`` in [0, 1] and ``face_parts (F,)``: the part of each face
    (majority of its corners, ties to the first corner).
    """
    face_parts = face_majority(vertex_parts, faces)
    origin = np.array([f.origin for f in frames])[face_parts]  # (F, 3)
    e = np.array([f.axis for f in frames])[face_parts]
    r = np.array([f.ref for f in frames])[face_parts]
    b = np.cross(e, r)
    tmin = np.array([f.t_min for f in frames])[face_parts]
    tlen = np.array([max(f.length, 1e-6) for f in frames])[face_parts]
    d = vertices[faces] - origin[:, None, :]  # (F, 3, 3)
    s = np.clip((np.einsum("fci,fi->fc", d, e) - tmin[:, None]) / tlen[:, None], 0.0, 1.0)
    phi = (np.arctan2(np.einsum("fci,fi->fc", d, b), np.einsum("fci,fi->fc", d, r)) / (2 * np.pi) + 0.5) % 1.0
    across = phi.max(1) - phi.min(1) > 0.5
    phi = np.where(across[:, None] & (phi < 0.5), phi + 1.0, phi)
    phi = np.minimum(phi, 1.0 + WRAP)
    u0 = (face_parts % GRID) / GRID
    v0 = (face_parts // GRID) / GRID
    inner = (1.0 - 2 * MARGIN) / GRID
    u = u0[:, None] + (MARGIN / GRID) + phi / (1.0 + WRAP) * inner
    v = v0[:, None] + (MARGIN / GRID) + s * inner
    return np.stack([u, v], -1), face_parts


def tile_coordinates(size: int) -> tuple[np.ndarray, np.ndarray]:
    """For a tile of ``size`` pixels, the (φ, s) of each pixel centre: (size, size) each,
    φ ∈ [0, 1 + WRAP] across, s ∈ [0, 1] down (inverse of the mapping above)."""
    c = (np.arange(size) + 0.5) / size
    t = (c - MARGIN) / (1.0 - 2 * MARGIN)
    phi = np.clip(t, 0, 1) * (1.0 + WRAP)
    s = np.clip(t, 0, 1)
    return np.meshgrid(phi, s)


assert len(_PART_AXES) == N_PARTS and len(JOINT_PART) == len(JOINTS)
