"""Baseline trackers that make the metrics meaningful.

* ``oracle``: the ground-truth poses, surfaces and person labels. The sanity upper bound:
  marker error 0 mm (marker noise off), IoU 1.0, surface distance 0 mm. Its surfaces are the
  performers' (``seq.gt.surface``: the person as rendered, body plus garments, in the
  performer's topology), so their faces are the performers' too: ``surface_faces``
  (``{actor: (F, 3)}``), which the driver writes with the vertices
  (``RunWriter.finalize(faces=...)``).
* ``frozen``: the first frame's poses held for the whole sequence (a lower bound any tracker
  must beat).
* ``noisy-oracle``: ground truth plus seeded Gaussian pose noise, independently per frame:
  ``sigma_deg`` on every rotational DOF and ``sigma_mm`` on each coordinate of the pelvis
  position; results are clamped to the joint limits. The error grows with the noise, so the
  metrics can be checked for monotonicity. The noise of frame ``f`` comes from
  ``np.random.default_rng([seed, f])``, so any frame range gives the same values per frame.

``frozen`` and ``noisy-oracle`` segment by projection: each camera's person labels are the
z-buffered projection of the two estimated meshes (:func:`mhhi.raster.rasterize`, the
nearest surface wins). With ``mask_silhouette=True`` they are kept only inside the
sequence's foreground silhouette (background subtraction, which at low resolution also
holds floor shadows and misses, so it lowers the IoU of a correct pose; off by default so
the IoU of these baselines measures their pose error in the image).
"""
from __future__ import annotations

import numpy as np

from mhhi.raster import rasterize
from mhhi.skeleton import perturb_poses

from .interface import FrameEstimate, Tracker, TrackerError, check_non_negative
from .registry import register

__all__ = ["OracleTracker", "FrozenTracker", "NoisyOracleTracker", "projected_labels"]


def projected_labels(seq, frame: int, vertices: list[np.ndarray], *, use_silhouette: bool = True) -> dict[str, np.ndarray]:
    """Person labels per camera from z-buffered projection of ``vertices`` (one (V, 3) per
    actor, in the sequence's actor order), masked by the foreground silhouette."""
    actors = seq.actors
    faces = np.concatenate([a.faces + sum(len(v) for v in vertices[:i]) for i, a in enumerate(actors)])
    owner = np.concatenate([np.full(len(a.faces), i + 1, dtype=np.uint8) for i, a in enumerate(actors)])
    allv = np.concatenate(vertices)
    mask_ok = use_silhouette and seq.has_stream("silhouettes")
    out = {}
    for cam, name in zip(seq.cameras, seq.camera_names):
        r = rasterize(cam, allv, faces)
        lab = np.where(r.face_id >= 0, owner[np.maximum(r.face_id, 0)], 0).astype(np.uint8)
        if mask_ok:
            lab[~seq.silhouette(name, frame)] = 0
        out[name] = lab
    return out


class _GroundTruthTracker(Tracker):
    uses_ground_truth = True

    def start(self, seq, first_frame, first_poses):
        if not seq.has_ground_truth:
            raise TrackerError(f"tracker {self.name!r} reads the ground truth, and {seq.path} has none")
        self.seq = seq


class OracleTracker(_GroundTruthTracker):
    """Ground truth poses, surfaces and person labels (sanity upper bound)."""

    name = "oracle"
    segments = True

    def start(self, seq, first_frame, first_poses):
        super().start(seq, first_frame, first_poses)
        #: the faces of the surfaces ``step`` returns (the performers'), for RunWriter.finalize(faces=...)
        self.surface_faces = {a: seq.gt.performer_faces(a) for a in seq.actor_names}

    def step(self, frame):
        poses = self.seq.gt.frame(frame).poses
        verts = {a: self.seq.gt.surface(frame, a) for a in self.seq.actor_names}
        labels = {c: self.seq.gt.person_labels(c, frame) for c in self.seq.camera_names}
        return FrameEstimate(poses, verts, labels)


class FrozenTracker(Tracker):
    """First-frame poses held for every frame (lower bound)."""

    name = "frozen"
    segments = True
    defaults = {"labels": True, "mask_silhouette": False}

    def start(self, seq, first_frame, first_poses):
        self.seq, self.poses = seq, np.asarray(first_poses, dtype=np.float64).copy()
        self.verts = [a.skin(p) for a, p in zip(seq.actors, self.poses)]

    def step(self, frame):
        labels = projected_labels(self.seq, frame, self.verts, use_silhouette=self.params["mask_silhouette"]) if self.params["labels"] else None
        return FrameEstimate(self.poses.copy(), None, labels)


class NoisyOracleTracker(_GroundTruthTracker):
    """Ground truth plus seeded Gaussian pose noise (sigma_deg on angles, sigma_mm on the pelvis position)."""

    name = "noisy-oracle"
    segments = True
    defaults = {"sigma_deg": 5.0, "sigma_mm": 20.0, "seed": 0, "labels": True, "mask_silhouette": False}

    def __init__(self, **params):
        super().__init__(**params)
        check_non_negative(self.name, self.params, ("sigma_deg", "sigma_mm"))

    def step(self, frame):
        gt = self.seq.gt.frame(frame).poses
        rng = np.random.default_rng([int(self.params["seed"]), int(frame)])
        poses = perturb_poses(gt, self.params["sigma_deg"], self.params["sigma_mm"], rng)
        verts = [a.skin(p) for a, p in zip(self.seq.actors, poses)]
        labels = projected_labels(self.seq, frame, verts, use_silhouette=self.params["mask_silhouette"]) if self.params["labels"] else None
        return FrameEstimate(poses, {a.name: v for a, v in zip(self.seq.actors, verts)}, labels)


register("oracle", OracleTracker, "ground truth poses, surfaces and labels: the sanity upper bound")
register("frozen", FrozenTracker, "the first frame's poses held: the lower bound")
register("noisy-oracle", NoisyOracleTracker, "ground truth plus seeded Gaussian pose noise (sigma_deg, sigma_mm)")
