"""Segmentation alone, as a tracker: ``liu2011-seg`` and its ablation variants.

For scoring the segmentation in isolation (issue: paper section 4), every frame is segmented
with the *ground-truth* poses of the previous frame (the first frame with its own initial
poses), so segmentation errors never come from tracking errors. The run's poses are those
previous-frame poses; the run is marked ``segmentation_only`` and ``mhhi score`` reports only
its segmentation metrics. The per-view person labels are the result.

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

from .interface import FrameEstimate, Tracker, TrackerError
from .registry import register
from .segmentation import SegmentationConfig, Segmenter

__all__ = ["SegmentationTracker", "VARIANTS"]


class SegmentationTracker(Tracker):
    """Liu et al. 2011 section 4 segmentation with ground-truth previous poses (segmentation only)."""

    name = "liu2011-seg"
    defaults = SegmentationConfig().to_dict()
    segments = True
    uses_ground_truth = True
    segmentation_only = True

    def __init__(self, **params):
        super().__init__(**params)
        try:
            self.config = SegmentationConfig(**self.params)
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

    def step(self, frame):
        prev = self.first_poses if frame == self.first else self.seq.gt.frame(frame - 1).poses
        images = [self.seq.image(c, frame) for c in self.seq.camera_names]
        sils = [self.seq.silhouette(c, frame) for c in self.seq.camera_names]
        seg = self.segmenter.segment(images, sils, prev, frame)
        return FrameEstimate(prev, None, dict(zip(self.seq.camera_names, seg.labels)), seg.timings)


VARIANTS = {
    "liu2011-seg": {},
    "liu2011-seg-whole-body": {"appearance": "whole-body"},
    "liu2011-seg-diffusion": {"prior": "diffusion"},
    "liu2011-seg-diffusion-occl": {"prior": "diffusion-occlusion"},
    "liu2011-seg-no-part-weight": {"part_weighting": False},
    "liu2011-seg-no-intersection": {"intersection_handling": False},
    "liu2011-seg-colour-only": {"mode": "colour_only"},
    "liu2011-seg-prior-only": {"mode": "prior_only"},
}
for _name, _fixed in VARIANTS.items():
    register(_name, SegmentationTracker, **_fixed)
