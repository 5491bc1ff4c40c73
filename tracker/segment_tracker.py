"""Segmentation alone, as a tracker: ``liu2011-seg`` and its ablation variants.

For scoring the segmentation in isolation (issue: paper section 4), every frame is segmented
with the *ground-truth* poses of the previous frame (the first frame with its own initial
poses), so segmentation errors never come from tracking errors. The run's poses are those
previous-frame poses; the run is marked ``segmentation_only`` and ``mhhi score`` reports only
its segmentation metrics. The per-view person labels are the result.

A tracker's previous estimate is never exact, and section 4.2.2's intersections (a hand of the
previous estimate inside the other person) and Fig. 5's lost small parts arise from its errors.
``prev_sigma_deg`` and ``prev_sigma_mm`` (default 0: exact) perturb the ground-truth previous
poses before segmenting, as a tracker's estimate would be off:

    theta_prev = clamp(theta_gt(t-1) + sigma * n),   n ~ N(0, I), one draw per (prev_seed, t), apart from the prior's

with ``sigma_deg`` on every rotation DOF and ``sigma_mm`` on the root's position (the
``noisy-oracle`` baseline's noise model). The first frame keeps its exact initial poses, as the
paper's evaluation initialises the tracker from them.

Variants (the paper's comparisons, section 6 and Figs. 3-6):

==============================  ===============================================
``liu2011-seg``                 the full method
``liu2011-seg-whole-body``      one colour model per person (Fig. 3c)
``liu2011-seg-diffusion``       2D diffusion of the previous part maps (Fig. 4b)
``liu2011-seg-diffusion-occl``  ... with occlusion removal first (Fig. 4c)
``liu2011-seg-no-part-weight``  lambda_j = 1 in Eq. 7 (Fig. 5)
``liu2011-seg-no-intersection`` no culled second projection (Fig. 6)
``liu2011-seg-colour-only``     data term from colour only (section 6)
``liu2011-seg-prior-only``      data term from the shape prior only (section 6)
==============================  ===============================================
"""
from __future__ import annotations

import numpy as np

from mhhi.skeleton import perturb_poses

from .interface import FrameEstimate, Tracker, TrackerError, check_non_negative
from .registry import register
from .segmentation import SWITCHES, SegmentationConfig, Segmenter

__all__ = ["SegmentationTracker", "VARIANTS"]


class SegmentationTracker(Tracker):
    """Liu et al. 2011 section 4 segmentation with ground-truth previous poses (segmentation only)."""

    name = "liu2011-seg"
    defaults = {**SegmentationConfig().to_dict(), "prev_sigma_deg": 0.0, "prev_sigma_mm": 0.0, "prev_seed": 0}
    segments = True
    uses_ground_truth = True
    segmentation_only = True

    def __init__(self, **params):
        super().__init__(**params)
        config = dict(self.params)
        self.prev_sigma = {k: config.pop(k) for k in ("prev_sigma_deg", "prev_sigma_mm")}
        self.prev_seed = config.pop("prev_seed")
        check_non_negative(self.name, self.prev_sigma, self.prev_sigma)
        if isinstance(self.prev_seed, bool) or not isinstance(self.prev_seed, int):
            raise TrackerError(f"tracker {self.name!r}: prev_seed must be an integer, got {self.prev_seed!r}")
        try:
            self.config = SegmentationConfig(**config)
        except (TypeError, ValueError) as e:
            raise TrackerError(f"tracker {self.name!r}: {e}") from None

    def start(self, seq, first_frame, first_poses):
        if not seq.has_ground_truth:
            raise TrackerError(f"{self.name}: segmenting in isolation needs the ground-truth poses, and {seq.path} has none")
        if not seq.has_stream("silhouettes"):
            raise TrackerError(f"{seq.path}: the segmentation needs the 'silhouettes' stream (foreground masks)")
        self.seq, self.first, self.first_poses = seq, first_frame, np.asarray(first_poses, dtype=np.float64)
        self.segmenter = Segmenter(seq.cameras, seq.actors, self.config)
        images = [seq.image(c, first_frame) for c in seq.camera_names]
        sils = [seq.silhouette(c, first_frame) for c in seq.camera_names]
        self.segmenter.learn(images, sils, self.first_poses)

    def previous_poses(self, frame: int) -> np.ndarray:
        """The previous frame's poses the segmentation starts from: the ground truth of
        frame - 1, perturbed by ``prev_sigma_*`` (the first frame: its initial poses, exact)."""
        if frame == self.first:
            return self.first_poses
        prev = self.seq.gt.frame(frame - 1).poses
        if not (self.prev_sigma["prev_sigma_deg"] or self.prev_sigma["prev_sigma_mm"]):
            return prev
        rng = np.random.default_rng([int(self.prev_seed), int(frame), 7])  # a stream apart from the prior's samples
        return perturb_poses(prev, self.prev_sigma["prev_sigma_deg"], self.prev_sigma["prev_sigma_mm"], rng)

    def step(self, frame):
        prev = self.previous_poses(frame)
        images = [self.seq.image(c, frame) for c in self.seq.camera_names]
        sils = [self.seq.silhouette(c, frame) for c in self.seq.camera_names]
        seg = self.segmenter.segment(images, sils, prev, frame)
        return FrameEstimate(prev, None, dict(zip(self.seq.camera_names, seg.labels)), seg.timings)


VARIANTS = {"liu2011-seg": {}, **{f"liu2011-seg-{k}": fixed for k, (fixed, _) in SWITCHES.items()}}
VARIANT_DOCS = {"liu2011-seg": "Liu et al. 2011 section 4 segmentation alone, from the ground-truth previous poses",
                **{f"liu2011-seg-{k}": f"liu2011-seg {doc}" for k, (_, doc) in SWITCHES.items()}}
for _name, _fixed in VARIANTS.items():
    register(_name, SegmentationTracker, VARIANT_DOCS[_name], **_fixed)
