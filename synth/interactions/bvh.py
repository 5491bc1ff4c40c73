"""``bvh``: two recorded people, one BVH file each, retargeted onto the two actors.

Both files are retargeted with one shared world transform (:func:`mhhi.synth.retarget.retarget`),
so the recorded relation between the two people is kept; the clip is resampled to ``fps`` by the
nearest recorded frame from BVH frame ``start`` on (CMU's frame 0 is a static reference pose).
Interpenetration is measured, not resolved: the recorded relation is the ground truth.

Parameters: ``files`` (``[A.bvh, B.bvh]``, one person each, in the order of the actors),
``start`` (the first BVH frame used).
"""
from __future__ import annotations

import numpy as np

from ..bvh_io import read_bvh
from ..contact import measure
from ..retarget import retarget
from .common import MotionClip


def generate(actors, n_frames: int, fps: float, seed: int, params: dict) -> MotionClip:
    """The ``bvh`` clip of ``params["files"]`` (see the module doc); ``seed`` is only recorded."""
    files = params.get("files")
    if not files or len(files) != 2:
        raise ValueError("interaction 'bvh' needs params files=[A.bvh, B.bvh] (two files, one actor each)")
    t = np.arange(n_frames) / float(fps)
    out = []
    for actor, f in zip(actors, files):
        motion = read_bvh(f)
        idx = int(params.get("start", 1)) + np.round(t * motion.fps).astype(int)
        if idx[-1] >= motion.n_frames:
            raise ValueError(f"{f}: {n_frames} frames at {fps} fps need {idx[-1] + 1} BVH frames, the file has {motion.n_frames}")
        out.append(retarget(motion, actor.skeleton, frames=idx))
    poses = np.stack(out, 1)
    depth, dist = measure(actors, poses)
    return MotionClip("bvh", poses, float(fps), int(seed), {**params, "files": [str(f) for f in files]},
                      depth * 1000.0, dist * 1000.0)
