"""Score a tracker run against a sequence's ground truth: :func:`score_run`.

For every actor ``i`` of the run (frames ``run.frames``):

* estimated surface ``V_i(t)``: the run's vertices, or the actor model skinned with the
  run's poses when the run stores none; estimated joints: forward kinematics of the poses.
* marker-to-vertex error (:mod:`mhhi.metrics.markers`, the paper's section 6): every ground-truth
  marker is paired with its nearest vertex of ``V_i`` in the run's first frame; the error of
  frame ``t`` is the distance between marker and paired vertex, in mm. Summary over all
  (frame, marker) entries: mean, std, median, p90, max, plus the largest per-frame mean.
* joints (:mod:`mhhi.metrics.joints`): MPJPE, PA-MPJPE, PCK@50/100/150 mm, PCP (alpha 0.5).
* segmentation (:mod:`mhhi.metrics.segmentation`, runs with labels only): per camera and frame
  the IoU and boundary F-score of the mask ``labels == i + 1`` against the ground truth;
  ``iou_fg`` is the IoU on the pixels that are foreground both in the sequence's input
  silhouette and in the ground truth (how well the two persons are separated, without the
  background subtraction's errors); views where both masks are empty are skipped in means.
* runs marked ``segmentation_only`` (``run.json`` extra) get the segmentation metrics and
  the timing only: their poses are inputs, not estimates.
* pair rows (``actor == "all"``): pooled versions of the per-actor metrics (all markers /
  joints / views of both actors), identity swaps (:mod:`mhhi.metrics.identity`),
  interpenetration depth of the two estimated meshes (:mod:`mhhi.metrics.contact`), and the
  median tracker seconds per frame.

Returned as a :class:`Score` of tidy tables (the columns ``leaderboards`` reads).
"""
from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mhhi.run import Run
from mhhi.sequence import Sequence

from .contact import penetration_depth_mm
from .identity import identity_swaps
from .joints import mpjpe, pa_mpjpe, pck, pcp
from .markers import error_summary, marker_errors, pair_markers
from .registry import METRICS, PAIR
from .segmentation import boundary_fscore, iou

__all__ = ["Score", "score_run", "SUMMARY_COLUMNS", "TABLE_COLUMNS"]

SUMMARY_COLUMNS = ["sequence", "tracker", "actor", "metric", "value", "unit"]
#: Columns of each :class:`Score` table (the benchmark's results files use the same).
TABLE_COLUMNS = {
    "summary": SUMMARY_COLUMNS,
    "per_frame": ["sequence", "tracker", "actor", "frame", "metric", "value"],
    "per_marker": ["sequence", "tracker", "actor", "marker", "metric", "value"],
    "per_view": ["sequence", "tracker", "actor", "view", "metric", "value"],
}


@dataclass
class Score:
    """Tidy tables of one (sequence, run) pair.

    summary : sequence, tracker, actor, metric, value, unit (one row per actor and metric).
    per_frame : sequence, tracker, actor, frame, metric, value (marker_mm, mpjpe_mm, iou).
    per_marker : sequence, tracker, actor, marker, metric, value (marker_mean_mm).
    per_view : sequence, tracker, actor, view, metric, value (iou, boundary_f).
    """

    sequence: str
    tracker: str
    summary: pd.DataFrame
    per_frame: pd.DataFrame
    per_marker: pd.DataFrame
    per_view: pd.DataFrame

    def value(self, metric: str, actor: str = PAIR) -> float:
        """One summary number (NaN when absent)."""
        s = self.summary
        v = s[(s.metric == metric) & (s.actor == actor)].value
        return float(v.iloc[0]) if len(v) else float("nan")

    def to_dict(self) -> dict:
        return {"sequence": self.sequence, "tracker": self.tracker,
                **{k: json.loads(getattr(self, k).to_json(orient="records")) for k in ("summary", "per_frame", "per_marker", "per_view")}}

    def table(self) -> str:
        """Human-readable summary: one row per metric, one column per actor and the pair."""
        s = self.summary
        actors = [a for a in dict.fromkeys(s.actor) if a != PAIR] + [PAIR]
        lines = [f"{self.tracker} on {self.sequence}", ""]
        head = f"{'metric':<22}" + "".join(f"{a:>12}" for a in actors) + "  unit"
        lines += [head, "-" * len(head)]
        for m in [m for m in METRICS if m in set(s.metric)]:
            row = f"{m:<22}"
            for a in actors:
                v = s[(s.metric == m) & (s.actor == a)].value
                row += f"{_fmt(float(v.iloc[0]), METRICS[m].unit):>12}" if len(v) else f"{'':>12}"
            lines.append(row + f"  {METRICS[m].unit}")
        return "\n".join(lines)


def _fmt(v: float, unit: str) -> str:
    if not np.isfinite(v):
        return "—"
    if unit == "fraction":
        return f"{v:.3f}"
    if unit == "frames":
        return f"{v:.0f}"
    if unit == "s":
        return f"{v:.3f}"
    return f"{v:.2f}"


def score_run(sequence: str | os.PathLike | Sequence, run: str | os.PathLike | Run, *, penetration: bool = True) -> Score:
    """Score ``run`` against the ground truth of ``sequence`` (see the module docstring).

    Raises ValueError naming the sequence or run when the sequence has no ground truth or
    the run does not belong to it (actors, cameras or frames differ).
    """
    seq = sequence if isinstance(sequence, Sequence) else Sequence.open(sequence)
    run = run if isinstance(run, Run) else Run.open(run)
    if not seq.has_ground_truth:
        raise ValueError(f"{seq.path}: the sequence has no ground truth to score against")
    if list(run.meta.actors) != list(seq.actor_names):
        raise ValueError(f"{run.path}: run actors {run.meta.actors} differ from the sequence's {list(seq.actor_names)}")
    if run.meta.frames[-1] >= seq.n_frames:
        raise ValueError(f"{run.path}: run frames go to {run.meta.frames[-1]}, the sequence has {seq.n_frames}")
    frames = run.frames
    name, trk = seq.name, run.tracker
    summary, per_frame, per_marker, per_view = [], [], [], []

    def add(actor, metric, value):
        summary.append((name, trk, actor, metric, float(value), METRICS[metric].unit))

    # a segmentation-only run carries the poses it was given, not estimates: no pose metrics
    pose_metrics = not run.meta.extra.get("segmentation_only", False)
    if pose_metrics:
        gt_joints = seq.gt.joints(frames)  # (T, N, 17, 3)
        est_joints = np.stack([a.joints(run.poses[:, i]) for i, a in enumerate(seq.actors)], 1)
        verts = []
        for i, a in enumerate(seq.actors):
            v = run.vertices(a.name)
            verts.append(v if v is not None else a.skin(run.poses[:, i]))
    has_markers = pose_metrics and seq.gt.frame(frames[0]).markers is not None
    markers = seq.gt.markers(frames) if has_markers else None  # (T, N, M, 3), read once
    all_err, all_j = [], []
    for i, a in enumerate(seq.actors if pose_metrics else []):
        if markers is not None:
            mk = markers[:, i]
            err = marker_errors(mk, verts[i], pair_markers(mk[0], verts[i][0])) * 1000.0  # (T, M) mm
            all_err.append(err)
            _marker_rows(add, a.name, err)
            for t, f in enumerate(frames):
                per_frame.append((name, trk, a.name, f, "marker_mm", float(np.nanmean(err[t]))))
            for m, mname in enumerate(seq.gt.marker_names):
                per_marker.append((name, trk, a.name, mname, "marker_mean_mm", float(np.nanmean(err[:, m]))))
        j_pred, j_gt = est_joints[:, i], gt_joints[:, i]
        all_j.append((j_pred, j_gt))
        _joint_rows(add, a.name, j_pred, j_gt)
        for t, f in enumerate(frames):
            per_frame.append((name, trk, a.name, f, "mpjpe_mm", float(mpjpe(j_pred[t:t + 1], j_gt[t:t + 1])[0] * 1000.0)))
    if all_err:
        _marker_rows(add, PAIR, np.concatenate(all_err, axis=1))
    if all_j:  # pooled over actors: each actor's frames count as frames of their own
        _joint_rows(add, PAIR, np.concatenate([p for p, _ in all_j], 0), np.concatenate([g for _, g in all_j], 0))

    if run.meta.has_labels:
        N = seq.n_actors
        ious = np.full((len(frames), seq.n_cameras, N), np.nan)
        bfs, ious_fg = np.full_like(ious, np.nan), np.full_like(ious, np.nan)
        has_sil = seq.has_stream("silhouettes")
        for t, f in enumerate(frames):
            for c, cam in enumerate(seq.camera_names):
                pred, gt = run.labels(cam, f), seq.gt.person_labels(cam, f)
                both = (seq.silhouette(cam, f) & (gt > 0)) if has_sil else (gt > 0)
                for i in range(N):
                    ious[t, c, i] = iou(pred, gt, i + 1)
                    ious_fg[t, c, i] = iou(np.where(both, pred, 0), np.where(both, gt, 0), i + 1)
                    bfs[t, c, i] = boundary_fscore(pred == i + 1, gt == i + 1)
        with np.errstate(all="ignore"), _quiet_nan_means():
            for i, a in enumerate(seq.actors):
                add(a.name, "iou", np.nanmean(ious[..., i]))
                add(a.name, "iou_fg", np.nanmean(ious_fg[..., i]))
                add(a.name, "boundary_f", np.nanmean(bfs[..., i]))
                for t, f in enumerate(frames):
                    per_frame.append((name, trk, a.name, f, "iou", float(np.nanmean(ious[t, :, i]))))
                for c, cam in enumerate(seq.camera_names):
                    per_view.append((name, trk, a.name, cam, "iou", float(np.nanmean(ious[:, c, i]))))
                    per_view.append((name, trk, a.name, cam, "boundary_f", float(np.nanmean(bfs[:, c, i]))))
            add(PAIR, "iou", np.nanmean(ious))
            add(PAIR, "iou_fg", np.nanmean(ious_fg))
            add(PAIR, "boundary_f", np.nanmean(bfs))
            for t, f in enumerate(frames):
                per_frame.append((name, trk, PAIR, f, "iou", float(np.nanmean(ious[t]))))
            for c, cam in enumerate(seq.camera_names):
                per_view.append((name, trk, PAIR, cam, "iou", float(np.nanmean(ious[:, c]))))

    if seq.n_actors >= 2 and pose_metrics:
        add(PAIR, "identity_swaps", int(identity_swaps(est_joints, gt_joints).sum()))
        if penetration and seq.n_actors == 2:
            a, b = seq.actors
            depth = penetration_depth_mm(a.faces, verts[0], b.faces, verts[1])
            add(PAIR, "penetration_mean_mm", float(np.mean(depth)))
            add(PAIR, "penetration_max_mm", float(np.max(depth)))
    spf = run.seconds_per_frame()
    if spf.size and np.any(spf > 0):
        add(PAIR, "seconds_per_frame", float(np.median(spf)))

    return Score(
        name, trk,
        pd.DataFrame(summary, columns=TABLE_COLUMNS["summary"]),
        pd.DataFrame(per_frame, columns=TABLE_COLUMNS["per_frame"]),
        pd.DataFrame(per_marker, columns=TABLE_COLUMNS["per_marker"]),
        pd.DataFrame(per_view, columns=TABLE_COLUMNS["per_view"]),
    )


def _marker_rows(add, actor: str, err_mm: np.ndarray) -> None:
    s = error_summary(err_mm)
    for k in ("mean", "std", "median", "p90", "max"):
        add(actor, f"marker_{k}_mm", s[k])
    with np.errstate(all="ignore"), _quiet_nan_means():
        add(actor, "marker_frame_max_mm", np.nanmax(np.nanmean(err_mm, axis=1)))


def _joint_rows(add, actor: str, pred: np.ndarray, gt: np.ndarray) -> None:
    add(actor, "mpjpe_mm", np.mean(mpjpe(pred, gt)) * 1000.0)
    add(actor, "pa_mpjpe_mm", np.mean(pa_mpjpe(pred, gt)) * 1000.0)
    for thr, v in pck(pred, gt, (0.05, 0.10, 0.15)).items():
        add(actor, f"pck{int(round(thr * 1000))}", v)
    add(actor, "pcp", pcp(pred, gt)[0])


def _quiet_nan_means():
    """Silence numpy's 'mean of empty slice' warnings (NaN is the documented answer)."""
    return warnings.catch_warnings(action="ignore", category=RuntimeWarning)
