"""Test trackers that try to read the ground truth, and a small sequence to run them on.

Not a test module: the tests name these trackers as ``<this file>:ReadsGt`` etc., so spawned and
Dask workers load them from the file as any user's tracker file (``mhhi.tracker.registry``).
``fake_sequence`` writes a sequence with ground truth in a fraction of a second (no rendering).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mhhi.tracker.interface import FrameEstimate, Tracker

HERE = Path(__file__).resolve()


class ReadsGt(Tracker):
    """Reads the ground-truth poses through ``seq.gt`` (not declaring uses_ground_truth)."""

    name = "reads-gt"

    def start(self, seq, first_frame, first_poses):
        self.seq = seq

    def step(self, frame):
        return FrameEstimate(self.seq.gt.frame(frame).poses)


class OpensGtFile(Tracker):
    """Opens ``gt/frames/<frame>.npz`` by path from the filesystem and, by default, swallows
    any error (so only the guard's record can give it away)."""

    name = "opens-gt-file"
    defaults = {"swallow": True, "in_start": False}

    def _peek(self, frame):
        path = Path(self.root) / "gt" / "frames" / f"{frame:06d}.npz"
        try:
            with np.load(path) as z:
                return np.array(z["poses"])
        except Exception:
            if not self.params["swallow"]:
                raise
            return None

    def start(self, seq, first_frame, first_poses):
        self.root, self.first = str(seq.path), np.array(first_poses)
        if self.params["in_start"]:
            self._peek(first_frame)

    def step(self, frame):
        p = self._peek(frame)
        return FrameEstimate(self.first if p is None else p)


class DeclaresGt(Tracker):
    """Declares uses_ground_truth and opens gt/ files by path: allowed."""

    name = "declares-gt"
    uses_ground_truth = True

    def start(self, seq, first_frame, first_poses):
        self.root = Path(seq.path)

    def step(self, frame):
        with np.load(self.root / "gt" / "frames" / f"{frame:06d}.npz") as z:
            return FrameEstimate(np.array(z["poses"]))


class Shift(Tracker):
    """The first poses shifted by ``dx`` metres along x per frame; reads every image and silhouette
    (a well-behaved tracker under the view)."""

    name = "shift"
    defaults = {"dx": 0.01}

    def start(self, seq, first_frame, first_poses):
        self.seq, self.first, self.f0 = seq, np.array(first_poses, dtype=float), first_frame

    def step(self, frame):
        for c in self.seq.camera_names:
            self.seq.image(c, frame)
            self.seq.silhouette(c, frame)
        p = self.first.copy()
        p[:, 0] += self.params["dx"] * (frame - self.f0)
        return FrameEstimate(p)


def fake_sequence(path: Path, n_frames: int = 3, n_cameras: int = 2, walk: tuple = (0.03, 0.0)) -> Path:
    """A sequence with ground truth: two capsule actors (tests/conftest.py) side by side, each
    walking ``walk`` metres a frame along x, ``tiny`` cameras, flat images, their projected
    person labels as gt and silhouettes."""
    import sys

    sys.path.insert(0, str(HERE.parents[1]))  # tests/: conftest's capsule actor
    from conftest import make_capsule_actor

    from mhhi.metrics.surface import project_labels
    from mhhi.rig import rig_preset
    from mhhi.sequence_meta import SequenceMeta
    from mhhi.sequence_writer import SequenceWriter
    from mhhi.synth.actors.proportions import ShapeParams, skeleton_from_shape

    skel = skeleton_from_shape(ShapeParams())
    rig = rig_preset("tiny", n_cameras=n_cameras)
    meta = SequenceMeta(name=path.name, fps=25, n_frames=n_frames, cameras=rig.names, actors=("A", "B"),
                        has_ground_truth=True, streams=["images", "silhouettes", "gt/person_labels", "gt/frames"])
    w = SequenceWriter(path, meta, rig)
    actors = [make_capsule_actor(skel, a) for a in ("A", "B")]
    for a in actors:
        w.write_actor(a)
    for f in range(n_frames):
        p = np.stack([skel.rest_pose(), skel.rest_pose()])
        p[0, 0], p[1, 0], p[1, 3] = -0.45 + walk[0] * f, 0.45 + walk[1] * f, np.pi
        w.write_gt_frame(f, poses=p, joints=np.stack([a.joints(x) for a, x in zip(actors, p)]))
        for cam in rig:
            lab = project_labels(cam, [(a.skin(x), a.faces) for a, x in zip(actors, p)])
            w.write_image(cam.name, f, np.full((cam.height, cam.width, 3), 90, np.uint8))
            w.write_silhouette(cam.name, f, lab > 0)
            w.write_gt_labels(cam.name, f, person=lab)
    w.finalize()
    return path
