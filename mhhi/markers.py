"""The 38 marker sites of an actor: a marker suit at anatomical landmarks (paper section 6).

The set is Vicon's Plug-in Gait full-body layout without the asymmetric RBAK marker
(Vicon, "Plug-in Gait Reference Guide": head LFHD RFHD LBHD RBHD; trunk C7 T10 CLAV STRN;
per arm SHO UPA ELB FRM WRA WRB FIN; pelvis LASI RASI LPSI RPSI; per leg THI KNE TIB ANK
HEE TOE). Each site is placed on the rest mesh by casting a ray from a point on the bone
(``joint + fraction * (child - joint) + shift``) outwards along a body-frame direction,
and taking the mesh vertex nearest to where the ray leaves the body. A marker is then a
vertex id plus an offset along the vertex normal (the suit and marker radius; 0 by
default, see :meth:`MarkerSet.positions`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import first_ray_hits, vertex_normals
from .skeleton import Skeleton


@dataclass(frozen=True)
class MarkerSite:
    """Where a marker goes: on the bone from ``joint`` towards ``towards`` (a joint or end
    site) at ``fraction``, shifted by ``shift`` (metres, body frame), then out along
    ``direction`` (body frame: +X right, +Y forward, +Z up) to the surface."""

    name: str
    joint: str
    towards: str
    fraction: float
    direction: tuple[float, float, float]
    shift: tuple[float, float, float] = (0.0, 0.0, 0.0)
    part: str = ""  # body part the site must land on (checked by tests)


def _sides() -> list[MarkerSite]:
    sites = [
        MarkerSite("LFHD", "neck", "head_top", 0.72, (-0.45, 1.0, 0.25), part="head"),
        MarkerSite("RFHD", "neck", "head_top", 0.72, (0.45, 1.0, 0.25), part="head"),
        MarkerSite("LBHD", "neck", "head_top", 0.72, (-0.45, -1.0, 0.25), part="head"),
        MarkerSite("RBHD", "neck", "head_top", 0.72, (0.45, -1.0, 0.25), part="head"),
        MarkerSite("C7", "neck", "head_top", 0.0, (0.0, -1.0, 0.2), shift=(0.0, 0.0, -0.01), part="torso|head"),
        MarkerSite("T10", "spine", "neck", 0.35, (0.0, -1.0, 0.0), part="torso"),
        MarkerSite("CLAV", "spine", "neck", 0.88, (0.0, 1.0, 0.0), part="torso"),
        MarkerSite("STRN", "spine", "neck", 0.5, (0.0, 1.0, 0.0), part="torso"),
        MarkerSite("LASI", "pelvis", "hip_l", 0.0, (-0.45, 1.0, 0.0), shift=(-0.06, 0.0, 0.03), part="pelvis"),
        MarkerSite("RASI", "pelvis", "hip_r", 0.0, (0.45, 1.0, 0.0), shift=(0.06, 0.0, 0.03), part="pelvis"),
        MarkerSite("LPSI", "pelvis", "hip_l", 0.0, (-0.2, -1.0, 0.0), shift=(-0.03, 0.0, 0.04), part="pelvis"),
        MarkerSite("RPSI", "pelvis", "hip_r", 0.0, (0.2, -1.0, 0.0), shift=(0.03, 0.0, 0.04), part="pelvis"),
    ]
    for s, sx in (("l", -1.0), ("r", 1.0)):
        S = s.upper()
        sites += [
            MarkerSite(f"{S}SHO", f"shoulder_{s}", f"elbow_{s}", 0.0, (0.3 * sx, 0.0, 1.0), part="torso|upper_arm_" + s),
            MarkerSite(f"{S}UPA", f"shoulder_{s}", f"elbow_{s}", 0.55, (0.0, -0.4, 1.0), part=f"upper_arm_{s}"),
            MarkerSite(f"{S}ELB", f"elbow_{s}", f"wrist_{s}", 0.0, (0.0, -1.0, 0.0), part=f"upper_arm_{s}|forearm_{s}"),
            MarkerSite(f"{S}FRM", f"elbow_{s}", f"wrist_{s}", 0.55, (0.0, -0.3, 1.0), part=f"forearm_{s}"),
            MarkerSite(f"{S}WRA", f"wrist_{s}", f"fingertip_{s}", 0.0, (0.0, 1.0, 0.0), part=f"forearm_{s}|hand_{s}"),
            MarkerSite(f"{S}WRB", f"wrist_{s}", f"fingertip_{s}", 0.0, (0.0, -1.0, 0.0), part=f"forearm_{s}|hand_{s}"),
            MarkerSite(f"{S}FIN", f"wrist_{s}", f"fingertip_{s}", 0.35, (0.0, 0.0, 1.0), part=f"hand_{s}"),
            MarkerSite(f"{S}THI", f"hip_{s}", f"knee_{s}", 0.55, (sx, 0.0, 0.0), part=f"thigh_{s}"),
            MarkerSite(f"{S}KNE", f"knee_{s}", f"ankle_{s}", 0.0, (sx, 0.0, 0.0), part=f"thigh_{s}|shin_{s}"),
            MarkerSite(f"{S}TIB", f"knee_{s}", f"ankle_{s}", 0.55, (sx, 0.0, 0.0), part=f"shin_{s}"),
            MarkerSite(f"{S}ANK", f"ankle_{s}", f"toe_{s}", 0.0, (sx, 0.0, 0.0), part=f"shin_{s}|foot_{s}"),
            MarkerSite(f"{S}HEE", f"ankle_{s}", f"toe_{s}", 0.0, (0.0, -1.0, 0.0), shift=(0.0, 0.0, -0.02), part=f"foot_{s}"),
            MarkerSite(f"{S}TOE", f"ankle_{s}", f"toe_{s}", 0.7, (0.0, 0.0, 1.0), part=f"foot_{s}"),
        ]
    return sites


#: The 38 sites, in a fixed order (the order of marker arrays everywhere in the suite).
MARKER_SITES: tuple[MarkerSite, ...] = tuple(_sides())
MARKER_NAMES: tuple[str, ...] = tuple(s.name for s in MARKER_SITES)
N_MARKERS = len(MARKER_SITES)
assert N_MARKERS == 38


@dataclass
class MarkerSet:
    """Markers attached to mesh vertices.

    vertex_ids : (38,) int, index into the actor's vertices.
    offsets : (38,) float, metres along the vertex normal (marker centre above the skin).
    """

    vertex_ids: np.ndarray
    offsets: np.ndarray

    names = MARKER_NAMES

    def __post_init__(self) -> None:
        self.vertex_ids = np.asarray(self.vertex_ids, dtype=np.int64).reshape(-1)
        self.offsets = np.asarray(self.offsets, dtype=np.float64).reshape(-1)
        if self.vertex_ids.shape != (N_MARKERS,) or self.offsets.shape != (N_MARKERS,):
            raise ValueError(
                f"MarkerSet needs {N_MARKERS} vertex ids and offsets, got {self.vertex_ids.shape} and {self.offsets.shape}"
            )

    def positions(self, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """(..., 38, 3) marker centres for (posed) vertices (..., V, 3)."""
        p = np.asarray(vertices)[..., self.vertex_ids, :]
        if not np.any(self.offsets):
            return p
        n = vertex_normals(vertices, faces)[..., self.vertex_ids, :]
        return p + self.offsets[:, None] * n

    def to_dict(self) -> dict:
        return {"names": list(MARKER_NAMES), "vertex_ids": self.vertex_ids.tolist(), "offsets": self.offsets.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "MarkerSet":
        if list(d.get("names", MARKER_NAMES)) != list(MARKER_NAMES):
            raise ValueError(f"marker names {d.get('names')} do not match the suite's 38 sites {list(MARKER_NAMES)}")
        return cls(np.asarray(d["vertex_ids"]), np.asarray(d["offsets"]))


def place_markers(vertices: np.ndarray, faces: np.ndarray, skeleton: Skeleton, *, offset: float = 0.0) -> MarkerSet:
    """Place the 38 sites on a rest-pose mesh (see module docstring).

    vertices : (V, 3) rest pose; faces : (F, 3). Raises ValueError naming the site when a
    ray from the bone does not reach the surface (bone outside the mesh).
    """
    origins, dirs = [], []
    for s in MARKER_SITES:
        a, b = skeleton.point(s.joint), skeleton.point(s.towards)
        origins.append(a + s.fraction * (b - a) + np.asarray(s.shift))
        d = np.asarray(s.direction, dtype=np.float64)
        dirs.append(d / np.linalg.norm(d))
    origins = np.array(origins)
    dirs = np.array(dirs)
    t, _ = first_ray_hits(origins, dirs, vertices, faces)
    ids = np.empty(N_MARKERS, dtype=np.int64)
    for i, s in enumerate(MARKER_SITES):
        if not np.isfinite(t[i]):
            raise ValueError(f"place_markers: the ray for marker {s.name} from bone {s.joint} does not hit the mesh")
        hit = origins[i] + t[i] * dirs[i]  # where the ray first leaves the body
        ids[i] = int(np.argmin(np.linalg.norm(vertices - hit, axis=1)))
    return MarkerSet(ids, np.full(N_MARKERS, float(offset)))


__all__ = ["MarkerSite", "MarkerSet", "MARKER_SITES", "MARKER_NAMES", "N_MARKERS", "place_markers"]
