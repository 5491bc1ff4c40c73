"""``hold``: an example tracker plugin of mhhi (docs/adding-a-tracker.md).

The first frame's poses, each person moved along the floor with their share of the
silhouettes: in every camera the silhouette pixels go to the person whose projected pelvis (as
last estimated) is nearest; each person's rays through their pixels' centroids are intersected
(least squares), and the person is shifted by how far that point moved since the first frame.
It reads silhouettes and the calibration, never the ground truth.
"""
import numpy as np

from mhhi.tracker.interface import FrameEstimate, Tracker, TrackerError


class HoldTracker(Tracker):
    """The first frame's poses, each person moved along the floor with their share of the silhouettes."""

    name = "hold"
    defaults = {"follow": True}  # False: hold the poses still (the frozen baseline)

    def start(self, seq, first_frame, first_poses):
        if not seq.has_stream("silhouettes"):
            raise TrackerError(f"{seq.path}: tracker 'hold' needs the 'silhouettes' stream")
        self.seq, self.first = seq, np.array(first_poses, dtype=float)  # (n_actors, 39): pelvis x, y, z (m), angles
        self.poses = self.first.copy()
        self.origin = self.centroids(first_frame)

    def centroids(self, frame):
        """(n_actors, 3): per person, the point nearest to the rays through their pixels' centroids."""
        A, b = np.zeros((len(self.poses), 3, 3)), np.zeros((len(self.poses), 3))
        for name in self.seq.camera_names:
            cam = self.seq.camera(name)
            ys, xs = np.nonzero(self.seq.silhouette(name, frame))
            pix = np.stack([xs, ys], axis=1).astype(float)
            near = np.argmin(np.linalg.norm(pix[:, None] - cam.project(self.poses[:, :3])[None], axis=2), axis=1)
            for i in set(near.tolist()):
                d = cam.pixel_rays(pix[near == i].mean(axis=0))
                P = np.eye(3) - np.outer(d, d)  # distance to the ray = |P (x - C)|
                A[i], b[i] = A[i] + P, b[i] + P @ cam.center
        seen = np.linalg.matrix_rank(A) == 3  # by two cameras at least
        return np.array([np.linalg.solve(a, v) if s else np.full(3, np.nan) for a, v, s in zip(A, b, seen)])

    def step(self, frame):
        if self.params["follow"]:
            shift = np.nan_to_num(self.centroids(frame) - self.origin)  # a person unseen stays put
            self.poses = self.first.copy()
            self.poses[:, :2] += shift[:, :2]  # Z is up: along the floor only
        return FrameEstimate(poses=self.poses.copy())
