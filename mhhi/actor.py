"""A rigged actor: skeleton + triangle mesh + skinning weights (paper section 3), with UVs,
a clothing texture and 38 marker sites.

Each vertex belongs to the body part of its largest skinning weight
(``skeleton.JOINT_PART[argmax_b w_vb]``). :meth:`Actor.skin` is the single deformation
used by the synthesizer and the tracker (dual-quaternion skinning by default).

On disk an actor is a folder (see docs/format.md, "Actor folder")::

    actor.json   name, source, shape parameters, seed, skinning method, skeleton,
                 markers, clothing (format "mhhi-actor", version 1)
    mesh.npz     vertices (V,3) float64 m, faces (F,3) int32, uv (F,3,2) float32,
                 weights as sparse rows: weight_index (V,k) int8, weight_value (V,k) float64
    texture.png  the clothing atlas (8-bit sRGB; uv (0,0) is its top-left corner)
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .outfit import Clothing
from .geometry import face_majority
from .kinematics import end_site_positions, forward_kinematics
from .markers import MarkerSet
from .skeleton import JOINT_PART, N_JOINTS, Skeleton, check_pose_shape
from .skinning import METHODS, skin_vertices, skinning_jacobian

ACTOR_FORMAT = "mhhi-actor"
ACTOR_VERSION = 1


class ActorError(ValueError):
    """An actor folder or array that cannot be used; the message names the file or field."""


@dataclass
class Actor:
    """A rigged human.

    Attributes
    ----------
    name : identifier used in sequences ("A", "B", ...).
    skeleton : rest skeleton (T-pose, facing +Y, soles on z = 0).
    vertices : (V, 3) float64, metres, rest pose.
    faces : (F, 3) int, counter-clockwise seen from outside.
    weights : (V, 17) float, skinning weights per bone, rows sum to 1.
    uv : (F, 3, 2) float, per-corner atlas coordinates (see :mod:`mhhi.synth.actors.uv`) or None.
    texture : (H, W, 3) uint8 atlas or None.
    clothing : description of the outfit or None.
    markers : the 38 marker sites or None.
    skinning : "dqs" or "lbs".
    meta : free provenance (shape parameters, seed, source file).
    """

    name: str
    skeleton: Skeleton
    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    uv: np.ndarray | None = None
    texture: np.ndarray | None = None
    clothing: Clothing | None = None
    markers: MarkerSet | None = None
    skinning: str = "dqs"
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.vertices = np.asarray(self.vertices, dtype=np.float64)
        self.faces = np.asarray(self.faces, dtype=np.int64)
        self.weights = np.asarray(self.weights, dtype=np.float64)
        V = len(self.vertices)
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3:
            raise ActorError(f"Actor {self.name}: vertices must be (V, 3), got {self.vertices.shape}")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3 or (len(self.faces) and (self.faces.min() < 0 or self.faces.max() >= V)):
            raise ActorError(f"Actor {self.name}: faces must be (F, 3) indices into {V} vertices")
        if self.weights.shape != (V, N_JOINTS):
            raise ActorError(f"Actor {self.name}: weights must be ({V}, {N_JOINTS}), got {self.weights.shape}")
        if np.any(self.weights < -1e-9) or not np.allclose(self.weights.sum(1), 1.0, atol=1e-4):
            raise ActorError(f"Actor {self.name}: weights must be non-negative with rows summing to 1")
        if self.uv is not None:
            self.uv = np.asarray(self.uv, dtype=np.float64)
            if self.uv.shape != (len(self.faces), 3, 2):
                raise ActorError(f"Actor {self.name}: uv must be ({len(self.faces)}, 3, 2), got {self.uv.shape}")
        if self.skinning not in METHODS:
            raise ActorError(f"Actor {self.name}: skinning must be one of {METHODS}, got {self.skinning!r}")

    # -- derived ---------------------------------------------------------------------------
    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def vertex_parts(self) -> np.ndarray:
        """(V,) int body part (0..14) of each vertex: part of the bone of largest weight."""
        return np.asarray(JOINT_PART)[np.argmax(self.weights, axis=1)]

    @property
    def face_parts(self) -> np.ndarray:
        """(F,) int body part of each face: the majority part of its corners."""
        return face_majority(self.vertex_parts, self.faces)

    def rest_pose(self) -> np.ndarray:
        return self.skeleton.rest_pose()

    # -- deformation ----------------------------------------------------------------------
    def skin(self, poses: np.ndarray) -> np.ndarray:
        """Posed vertices (..., V, 3) for pose vectors (..., 39)."""
        return skin_vertices(self.skeleton, self.weights, self.vertices, check_pose_shape(poses), method=self.skinning)

    def jacobian(self, pose: np.ndarray, vertex_ids: np.ndarray | None = None) -> np.ndarray:
        """(..., V', 39, 3) Jacobian of (a subset of) the posed vertices."""
        ids = slice(None) if vertex_ids is None else np.asarray(vertex_ids)
        return skinning_jacobian(self.skeleton, self.weights[ids], self.vertices[ids], pose, method=self.skinning)

    def joints(self, poses: np.ndarray) -> np.ndarray:
        """(..., 17, 3) world joint positions."""
        return forward_kinematics(self.skeleton, poses).positions

    def marker_positions(self, poses: np.ndarray, vertices: np.ndarray | None = None) -> np.ndarray:
        """(..., 38, 3) marker positions (pass already skinned ``vertices`` to save work)."""
        if self.markers is None:
            raise ActorError(f"Actor {self.name} has no marker sites")
        v = self.skin(poses) if vertices is None else vertices
        return self.markers.positions(v, self.faces)

    def end_sites(self, poses: np.ndarray) -> dict[str, np.ndarray]:
        return end_site_positions(self.skeleton, forward_kinematics(self.skeleton, poses))

    def render_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mesh arrays for renderers that need one UV per vertex.

        Returns ``vertex_index (R,)``, ``uv (R, 2)`` and ``faces (F, 3)`` over R render
        vertices: render vertex r sits at actor vertex ``vertex_index[r]`` (posed positions
        are ``posed[vertex_index]``); vertices are split only where UVs differ (seams and
        part borders).
        """
        if self.uv is None:
            return np.arange(self.n_vertices), np.zeros((self.n_vertices, 2)), self.faces.copy()
        corners = np.concatenate([self.faces.reshape(-1, 1).astype(np.float64), self.uv.reshape(-1, 2)], 1)
        uniq, inv = np.unique(corners, axis=0, return_inverse=True)
        return uniq[:, 0].astype(np.int64), uniq[:, 1:], inv.reshape(-1, 3).astype(np.int64)

    # -- persistence ----------------------------------------------------------------------
    def save(self, folder: str | Path, *, overwrite: bool = False) -> Path:
        """Write the actor folder; every file atomically. Refuses to replace an existing
        actor unless ``overwrite``."""
        from .atomic import atomic_write_bytes, encode_image, write_json_atomic, write_npz_atomic

        folder = Path(folder)
        if (folder / "actor.json").exists() and not overwrite:
            raise ActorError(f"{folder / 'actor.json'} already exists; pass overwrite=True to replace it")
        folder.mkdir(parents=True, exist_ok=True)
        k = max(1, int((self.weights > 0).sum(1).max()))  # exact: keep every non-zero influence
        idx = np.argsort(-self.weights, axis=1)[:, :k]
        val = np.take_along_axis(self.weights, idx, 1)
        arrays = dict(
            vertices=self.vertices,
            faces=self.faces.astype(np.int32),
            weight_index=idx.astype(np.int8),
            weight_value=val,
        )
        if self.uv is not None:
            arrays["uv"] = self.uv.astype(np.float32)
        write_npz_atomic(folder / "mesh.npz", compress=True, **arrays)
        if self.texture is not None:
            atomic_write_bytes(folder / "texture.png", encode_image(".png", self.texture[..., ::-1]))
        doc = {
            "format": ACTOR_FORMAT,
            "version": ACTOR_VERSION,
            "name": self.name,
            "skinning": self.skinning,
            "n_vertices": self.n_vertices,
            "n_faces": len(self.faces),
            "skeleton": self.skeleton.to_dict(),
            "markers": None if self.markers is None else self.markers.to_dict(),
            "clothing": None if self.clothing is None else self.clothing.to_dict(),
            "meta": self.meta,
        }
        write_json_atomic(folder / "actor.json", doc)
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> "Actor":
        """Read an actor folder written by :meth:`save`."""
        folder = Path(folder)
        jpath, mpath = folder / "actor.json", folder / "mesh.npz"
        for p in (jpath, mpath):
            if not p.is_file():
                raise ActorError(f"actor file missing: {p}")
        try:
            doc = json.loads(jpath.read_text())
        except json.JSONDecodeError as e:
            raise ActorError(f"{jpath}: not valid JSON ({e})") from None
        if doc.get("format") != ACTOR_FORMAT or doc.get("version") != ACTOR_VERSION:
            raise ActorError(f"{jpath}: expected format {ACTOR_FORMAT!r} version {ACTOR_VERSION}, got {doc.get('format')!r} {doc.get('version')!r}")
        try:
            with np.load(mpath, allow_pickle=False) as z:
                arr = {k: z[k] for k in z.files}
        except Exception as e:  # zipfile / value errors of a corrupt file
            raise ActorError(f"{mpath}: cannot read ({e})") from None
        for key in ("vertices", "faces", "weight_index", "weight_value"):
            if key not in arr:
                raise ActorError(f"{mpath}: array {key!r} missing")
        V = len(arr["vertices"])
        if arr["weight_index"].shape != arr["weight_value"].shape or len(arr["weight_index"]) != V:
            raise ActorError(f"{mpath}: weight arrays must both be ({V}, k)")
        weights = np.zeros((V, N_JOINTS))
        np.put_along_axis(weights, arr["weight_index"].astype(np.int64), arr["weight_value"].astype(np.float64), 1)
        texture = None
        tpath = folder / "texture.png"
        if tpath.is_file():
            import cv2

            img = cv2.imread(str(tpath), cv2.IMREAD_COLOR)
            if img is None:
                raise ActorError(f"{tpath}: not a readable image")
            texture = img[..., ::-1].copy()
        try:
            return cls(
                name=doc["name"],
                skeleton=Skeleton.from_dict(doc["skeleton"]),
                vertices=arr["vertices"],
                faces=arr["faces"],
                weights=weights,
                uv=arr.get("uv"),
                texture=texture,
                clothing=None if doc.get("clothing") is None else Clothing.from_dict(doc["clothing"]),
                markers=None if doc.get("markers") is None else MarkerSet.from_dict(doc["markers"]),
                skinning=doc.get("skinning", "dqs"),
                meta=doc.get("meta", {}),
            )
        except (KeyError, ValueError) as e:
            raise ActorError(f"{folder}: invalid actor ({e})") from None
