"""Run a tracker over a sequence and write the run folder: :func:`track_sequence`.

``mhhi track SEQ --tracker NAME --out RUN`` calls this. Per frame the driver calls
``tracker.step(frame)``, measures its wall time (``time.perf_counter``), writes the labels,
and at the end writes poses, surfaces and timings (:class:`mhhi.run.RunWriter`) plus an
overlay picture of the last frame (``overlays/last_frame.png``, :mod:`mhhi.tracker.overlay`: the
images of up to four cameras tinted with the estimated person labels (or the projected
estimated meshes' for trackers that do not segment), with each person's estimated mesh
outline and skeleton). A tracker that does not declare ``uses_ground_truth`` is given the
sequence without its ground truth and is watched for opening ``gt/`` files; the driver reads
the first poses and writes the run from the full sequence.
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from mhhi.ground_truth import GroundTruthGuard
from mhhi.run import Run, RunWriter
from mhhi.sequence import GroundTruthWithheldError, Sequence

from .interface import FrameEstimate, Tracker, TrackerError
from .overlay import draw_estimate, tile
from .registry import make_tracker

__all__ = ["track_sequence"]


def _overlay(seq, frame: int, est: FrameEstimate, all_views: bool = False) -> np.ndarray:
    """Up to four views (all with ``all_views``) of the estimate (:func:`mhhi.tracker.overlay.draw_estimate`):
    the images tinted with the estimated labels (or, for trackers that do not segment, the
    labels of the projected estimated meshes), each person's mesh outline and skeleton."""
    from .baselines import projected_labels

    cams = list(seq.camera_names) if all_views else list(seq.camera_names)[:: max(1, seq.n_cameras // 4)][:4]
    # a surface in another topology than the template's (the oracle's performer) is drawn as the
    # template skinned by the estimated poses
    verts = [est.vertices[a.name] if est.vertices and len(est.vertices.get(a.name, ())) == a.n_vertices else a.skin(p)
             for a, p in zip(seq.actors, est.poses)]
    labels = est.labels if est.labels is not None else projected_labels(seq, frame, verts, use_silhouette=False)
    # the per-frame pictures of every view stay at the views' size (12 tiles are wide enough)
    min_width = 1 if all_views else 600
    return tile([draw_estimate(seq.image(c, frame), seq.camera(c), seq.actors, est.poses, verts, labels[c],
                               min_width=min_width) for c in cams])


def _first_poses(seq, first: int, init: str | os.PathLike | np.ndarray | None) -> np.ndarray:
    want = (seq.n_actors, 39)
    if init is None:
        if not seq.has_ground_truth:
            raise TrackerError(f"{seq.path}: no ground truth to initialise from; pass init poses (a .npy of shape {want})")
        return seq.gt.frame(first).poses
    if isinstance(init, np.ndarray):
        arr = init
    else:
        try:
            arr = np.load(init, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise TrackerError(f"{init}: cannot read initial poses ({e})") from None
    arr = np.asarray(arr, dtype=np.float64)
    if arr.shape != want:
        raise TrackerError(f"{init if not isinstance(init, np.ndarray) else 'init'}: initial poses must have shape {want}, got {arr.shape}")
    return arr


class _Calls:
    """Calls of a tracker's ``start``/``step``: under ``guard`` (a
    :class:`mhhi.ground_truth.GroundTruthGuard`, or None for a tracker that declares
    ``uses_ground_truth``), with a read of the view's ``gt`` or an open of a ``gt/`` file
    turned into one TrackerError naming the tracker (also when the tracker caught the error)."""

    def __init__(self, name: str, guard: GroundTruthGuard | None) -> None:
        self.name, self.guard = name, guard

    def __call__(self, fn, *args):
        if self.guard is None:
            return fn(*args)
        try:
            out = self.guard.call(fn, *args)
        except GroundTruthWithheldError as e:  # the message names the sequence, the tracker and the remedy
            raise TrackerError(str(e)) from None
        except Exception:
            if self.guard.violation is None:
                raise
            out = None
        if self.guard.violation is not None:
            raise TrackerError(f"tracker {self.name!r} opened {self.guard.violation}, a ground-truth file: ground truth is "
                               "withheld from trackers that do not declare uses_ground_truth = True") from None
        return out


def track_sequence(
    sequence: str | os.PathLike | Sequence,
    tracker: str | Tracker,
    out: str | os.PathLike,
    *,
    params: dict[str, Any] | None = None,
    frames: range | None = None,
    init: str | os.PathLike | np.ndarray | None = None,
    overwrite: bool = False,
    progress: bool = True,
    overlays: str = "last",
) -> Run:
    """Track ``frames`` (default: all) of ``sequence`` with ``tracker`` (a registry name, with
    ``params``, or a Tracker) and write the run to ``out``. Returns the opened run.

    The first tracked frame's poses come from ``init`` (array or .npy file, (n_actors, 39))
    or, by default, the sequence's ground truth, read here before the tracker runs. A tracker
    that does not declare ``uses_ground_truth = True`` gets ``seq.without_ground_truth()``
    and runs under a :class:`mhhi.ground_truth.GroundTruthGuard`: reading ``seq.gt`` or
    opening a file under ``gt/`` fails the run with a TrackerError naming the tracker.
    ``run.json`` records ``uses_ground_truth``. Refuses an ``out`` that holds a finished
    run unless ``overwrite``. ``overlays``: ``"last"`` writes ``overlays/last_frame.png``,
    ``"all"`` also one picture per frame (``overlays/frames/<frame>.png``), ``"none"``.
    """
    trk = make_tracker(tracker, **(params or {})) if isinstance(tracker, str) else tracker
    seq = sequence if isinstance(sequence, Sequence) else Sequence.open(sequence)
    name = getattr(trk, "registry_name", trk.name)
    frames = range(seq.n_frames) if frames is None else frames
    if len(frames) == 0 or frames.step != 1 or frames.start < 0 or frames.stop > seq.n_frames:
        raise TrackerError(f"frames {frames} must be a non-empty step-1 range inside 0..{seq.n_frames - 1}")
    uses_gt = bool(getattr(trk, "uses_ground_truth", False))
    writer = RunWriter(out, tracker=name, params=trk.params, sequence=seq, frames=list(frames), overwrite=overwrite,
                       uses_ground_truth=uses_gt)
    first = _first_poses(seq, frames.start, init)  # read here, before the tracker runs
    # the tracker's sequence: the full one for those that declare uses_ground_truth, else the view
    # without it, and their calls watched for opens of gt/ files; the driver keeps `seq` for itself
    call = _Calls(name, None if uses_gt else GroundTruthGuard(seq.path, name))
    tseq = seq if uses_gt else seq.without_ground_truth(name)
    call(trk.start, tseq, frames.start, first)
    T = len(frames)
    poses = np.zeros((T, seq.n_actors, 39))
    verts: dict[str, list] = {}
    stage_rows: list[dict[str, float]] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=T, unit="frame", desc=f"track {name} {seq.name}")
    est = None
    try:
        for k, f in enumerate(frames):
            t0 = time.perf_counter()
            est = call(trk.step, f)
            total = time.perf_counter() - t0
            p = np.asarray(est.poses, dtype=np.float64)
            if p.shape != (seq.n_actors, 39):
                raise TrackerError(f"tracker {name!r} frame {f}: poses must be {(seq.n_actors, 39)}, got {p.shape}")
            poses[k] = p
            if est.vertices:
                for a, v in est.vertices.items():
                    verts.setdefault(a, []).append(np.asarray(v, dtype=np.float32))
            if est.labels is not None:
                missing = set(seq.camera_names) - set(est.labels)
                if missing:
                    raise TrackerError(f"tracker {name!r} frame {f}: labels missing for camera(s) {sorted(missing)}")
                for c, lab in est.labels.items():
                    writer.write_labels(c, f, lab)
            row = {s: float(v) for s, v in (est.timings or {}).items()}
            if row:
                row["other"] = max(total - sum(row.values()), 0.0)
            else:
                row["total"] = total
            stage_rows.append(row)
            if overlays == "all":
                writer.write_overlay(f"frames/{f:06d}.png", _overlay(seq, f, est, all_views=True))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    stages = list(dict.fromkeys(s for r in stage_rows for s in r))
    timings = {s: np.array([r.get(s, 0.0) for r in stage_rows]) for s in stages}
    vertices = None
    if verts:
        if any(len(v) != T for v in verts.values()):
            raise TrackerError(f"tracker {name!r}: vertices must be given on every frame or on none")
        vertices = {a: np.stack(v) for a, v in verts.items()}
    if est is not None and overlays != "none":
        writer.write_overlay("last_frame.png", _overlay(seq, frames[-1], est))
    return writer.finalize(poses, vertices=vertices, timings=timings, faces=getattr(trk, "surface_faces", None),
                           extra={"uses_ground_truth": bool(getattr(trk, "uses_ground_truth", False)),
                                  "segmentation_only": bool(getattr(trk, "segmentation_only", False))})
