"""Score a tracker run against a sequence's ground truth: :func:`score_run`.

The metrics are the entries of :data:`mhhi.metrics.registry.METRICS`; ``score_run`` loops
over them. It gathers the run's inputs (:data:`mhhi.metrics.registry.INPUTS`), for every actor
``i`` of the run (frames ``run.frames``):

* estimated surface ``V_i(t)``: the run's vertices, or the actor model skinned with the
  run's poses when the run stores none; estimated joints: forward kinematics of the poses.
* markers: ground-truth markers against ``V_i`` (:mod:`mhhi.metrics.markers`, the paper's
  section 6: each marker paired with its nearest vertex in the run's first frame, error in mm
  per frame and marker); joints against the ground-truth joints (:mod:`mhhi.metrics.joints`).
* label images (runs with labels only), per camera and frame: the mask ``labels == i + 1``
  against the ground truth (:mod:`mhhi.metrics.segmentation`); ``iou_fg`` reads both images
  only on the pixels that are foreground both in the sequence's input silhouette and in the
  ground truth (how well the two persons are separated, without the background subtraction's
  errors); views where both masks are empty are NaN, skipped in means. ``iou_band`` reads
  both images only on the boundary band between the persons in the ground truth
  (:func:`mhhi.metrics.segmentation.person_boundary_band`), ``iou_contact`` only on the band
  pixels near the projection of the ground-truth contact vertices (below).
* runs marked ``segmentation_only`` (``run.json`` extra) get the segmentation metrics and
  the timing only: their poses are inputs, not estimates.
* surfaces (:mod:`mhhi.metrics.surface`): the run's estimated surface ``V_i`` (with the run's
  faces, else those of ``actors/<actor>``) against the performer's ground-truth surface
  ``seq.gt.surfaces`` (stored per frame, or the performer skinned with the ground-truth poses),
  point-to-surface distances both ways; and the z-buffered projection of all estimated surfaces
  into every ``silhouette_camera_stride``-th camera of the true calibration (``seq.gt.calibration``,
  else ``seq.rig``) against the ground-truth person labels (``silhouette_iou``; the other views
  are NaN, skipped).
* identity over time (:mod:`mhhi.metrics.identity`): all actors' joints, per actor (IDF1,
  HOTA's AssA) and for the pair (identity swaps).
* the pair (:mod:`mhhi.metrics.pair`): all actors' joints (pair PA-MPJPE, root vector
  error) and their roots' depths in the views of the true calibration (depth order).
* contact (:mod:`mhhi.metrics.contact`, two actors): the region contacts of the performers'
  surfaces (``seq.gt.surfaces`` and each vertex's body part) against those of the estimated
  surfaces (their vertex parts); the frames with a ground-truth contact are the frames of the
  ``<metric>@contact`` entries, whose samples are their base metric's at those frames only.
  Interpenetration of the two estimated meshes and, beside it, of the two ground-truth
  surfaces. And the tracker's seconds per frame.

A metric whose inputs the run lacks is skipped (no row). Each remaining metric's compute
function gives samples per actor, reduced by its registry reduction to one summary row per
actor; the pair row (``actor == "all"``) reduces the actors' samples pooled as the input
declares, and pair-level metrics have only that row. Rows are grouped by
:data:`~mhhi.metrics.registry.GROUPS` (pose, label, pair metrics), then by actor (the pair
last), then in registry order. Detail rows (per frame / marker / view) come from the
metrics' breakdowns.

Returned as a :class:`Score` of tidy tables (the columns ``leaderboards`` reads).
"""
from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd

from mhhi.run import Run, RunError
from mhhi.run_validate import RunSequenceWarning, sequence_problems
from mhhi.sequence import Sequence
from mhhi.skeleton import PARTS

from .contact import CONTACT_DISTANCE, BodyPair, contact_frames
from .pair import root_depths
from .reductions import breakdown
from .registry import GROUPS, INPUTS, METRICS, PAIR, Metric
from .segmentation import band_width_px, person_boundary_band, restrict_labels, within_px
from .surface import Surface, project_labels

__all__ = ["Score", "score_run", "SUMMARY_COLUMNS", "TABLE_COLUMNS"]

SUMMARY_COLUMNS = ["sequence", "tracker", "actor", "metric", "value", "unit"]
#: Columns of each :class:`Score` table (the benchmark's results files use the same).
TABLE_COLUMNS = {
    "summary": SUMMARY_COLUMNS,
    "per_frame": ["sequence", "tracker", "actor", "frame", "metric", "value"],
    "per_marker": ["sequence", "tracker", "actor", "marker", "metric", "value"],
    "per_view": ["sequence", "tracker", "actor", "view", "metric", "value"],
    "per_part": ["sequence", "tracker", "actor", "part", "metric", "value"],
}
#: Row nesting of a detail table within one actor: per_frame and per_marker list each
#: metric's rows together, per_view lists each view's metrics together.
_INDEX_OUTER = {"per_frame": False, "per_marker": False, "per_view": True, "per_part": False}


@dataclass
class Score:
    """Tidy tables of one (sequence, run) pair.

    summary : sequence, tracker, actor, metric, value, unit (one row per actor and metric).
    per_frame : sequence, tracker, actor, frame, metric, value (marker_mm, mpjpe_mm, surface_mm, iou;
        for the pair gt_contact, contact_distance_mm, pair_pa_mpjpe_mm).
    per_marker : sequence, tracker, actor, marker, metric, value (marker_mean_mm).
    per_view : sequence, tracker, actor, view, metric, value (iou, boundary_f, iou_band, silhouette_iou).
    per_part : sequence, tracker, actor, part, metric, value (surface_mm per body part).
    """

    sequence: str
    tracker: str
    summary: pd.DataFrame
    per_frame: pd.DataFrame
    per_marker: pd.DataFrame
    per_view: pd.DataFrame
    per_part: pd.DataFrame

    def value(self, metric: str, actor: str = PAIR) -> float:
        """One summary number (NaN when absent)."""
        s = self.summary
        v = s[(s.metric == metric) & (s.actor == actor)].value
        return float(v.iloc[0]) if len(v) else float("nan")

    def to_dict(self) -> dict:
        return {"sequence": self.sequence, "tracker": self.tracker,
                **{k: json.loads(getattr(self, k).to_json(orient="records")) for k in ("summary", "per_frame", "per_marker", "per_view", "per_part")}}

    def table(self) -> str:
        """Human-readable summary: one row per metric, one column per actor and the pair."""
        s = self.summary
        actors = [a for a in dict.fromkeys(s.actor) if a != PAIR] + [PAIR]
        lines = [f"{self.tracker} on {self.sequence}", ""]
        names = [m for m in METRICS if m in set(s.metric)]
        w = max([22, *(len(m) + 1 for m in names)])
        head = f"{'metric':<{w}}" + "".join(f"{a:>12}" for a in actors) + "  unit"
        lines += [head, "-" * len(head)]
        for m in names:
            row = f"{m:<{w}}"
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


class _RunInputs:
    """The inputs (:data:`~mhhi.metrics.registry.INPUTS`) of one run, read when first asked."""

    def __init__(self, seq: Sequence, run: Run, penetration: bool, silhouette_camera_stride: int = 1):
        self.seq, self.run = seq, run
        self.stride = silhouette_camera_stride
        self.frames = run.frames
        # a segmentation-only run carries the poses it was given, not estimates: no pose metrics
        poses = not run.meta.extra.get("segmentation_only", False)
        has_markers = poses and seq.gt.frame(self.frames[0]).markers is not None
        self.spf = run.seconds_per_frame()
        n = seq.n_actors
        labels = run.meta.has_labels
        have = {"markers": has_markers, "joints": poses, "labels": labels, "labels_fg": labels,
                "labels_band": labels and n >= 2, "labels_contact": labels and n == 2,
                "identity": poses and n >= 2, "actor_joints": poses and n >= 2, "depths": poses and n >= 2,
                "contact": poses and n == 2, "surfaces": poses and penetration and n == 2,
                "gt_meshes": poses and penetration and n == 2,
                "timings": bool(self.spf.size and np.any(self.spf > 0)),
                "gt_surface": poses and n >= 1, "projection": poses and n >= 1 and seq.has_stream("gt/person_labels")}
        self.available = {k for k, ok in have.items() if ok}
        #: frame selections (registry FRAME_SELECTIONS) this run has: contact frames need two actors
        self.selections = {"all"} | ({"contact"} if n == 2 else set())
        self.marker_names = list(seq.gt.marker_names) if has_markers else []

    @cached_property
    def gt_joints(self) -> np.ndarray:
        return self.seq.gt.joints(self.frames)  # (T, N, 17, 3)

    @cached_property
    def est_joints(self) -> np.ndarray:
        return np.stack([a.joints(self.run.poses[:, i]) for i, a in enumerate(self.seq.actors)], 1)

    @cached_property
    def meshes(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per actor the run's surface ``(vertices (T, V, 3), faces (F, 3))`` (:meth:`Run.mesh`)."""
        return [self.run.mesh(a.name, a) for a in self.seq.actors]

    @cached_property
    def vertices(self) -> list[np.ndarray]:
        return [v for v, _ in self.meshes]

    @cached_property
    def gt_surfaces(self) -> list[Surface]:
        """Per actor the performer's ground-truth :class:`~mhhi.metrics.surface.Surface`
        (``seq.gt.surfaces`` with the performer's faces and vertex parts), read once."""
        gt = self.seq.gt
        out = []
        for a in self.seq.actors:
            perf = gt.performer(a.name)
            out.append(Surface(gt.surfaces(self.frames, a.name), perf.faces, perf.vertex_parts))
        return out

    @cached_property
    def surfaces(self) -> list[tuple[Surface, Surface]]:
        """Per actor ``(ground truth, estimate)`` :class:`~mhhi.metrics.surface.Surface` (one
        object each, so the metrics share the distances)."""
        out = []
        gt = self.seq.gt
        for a, (v, f), g in zip(self.seq.actors, self.meshes, self.gt_surfaces):
            perf = gt.performer(a.name)
            parts = (a.vertex_parts if v.shape[1] == a.n_vertices
                     else perf.vertex_parts if v.shape[1] == perf.n_vertices else None)
            e = Surface(v, f, parts)
            out.append((g, e))
        return out

    @cached_property
    def gt_bodies(self) -> BodyPair:
        """The two performers' surfaces as a :class:`~mhhi.metrics.contact.BodyPair` (the
        ground truth's region contacts, computed once)."""
        (a, b) = self.gt_surfaces
        return BodyPair(a.vertices, a.parts, b.vertices, b.parts)

    @cached_property
    def est_bodies(self) -> BodyPair:
        (_, a), (_, b) = self.surfaces
        return BodyPair(a.vertices, a.parts, b.vertices, b.parts)

    def frame_mask(self, selection: str) -> np.ndarray:
        """(T,) bool: the run's frames in frame selection ``selection`` (``all``, ``contact``)."""
        if selection == "all":
            return np.ones(len(self.frames), dtype=bool)
        if selection == "contact":
            return contact_frames(self.gt_bodies, distance=CONTACT_DISTANCE)
        raise ValueError(f"unknown frame selection {selection!r}")

    @cached_property
    def projection_rig(self):
        rig = self.seq.gt.calibration
        return self.seq.rig if rig is None else rig

    @cached_property
    def markers(self) -> np.ndarray:
        return self.seq.gt.markers(self.frames)  # (T, N, M, 3), read once

    def get(self, name: str, i: int | None = None):
        """``(gt, estimate)`` of input ``name``, for actor ``i`` of a per-actor input."""
        if name == "markers":
            return self.markers[:, i], self.vertices[i]
        if name == "joints":
            return self.gt_joints[:, i], self.est_joints[:, i]
        if name in ("actor_joints", "identity"):
            return self.gt_joints, self.est_joints
        if name == "depths":
            return root_depths(self.gt_joints, self.projection_rig), root_depths(self.est_joints, self.projection_rig)
        if name == "contact":
            return self.gt_bodies, self.est_bodies
        if name == "surfaces":
            return None, tuple((f, v) for v, f in self.meshes)
        if name == "gt_meshes":
            return tuple((g.faces, g.vertices) for g in self.gt_surfaces), None
        if name == "gt_surface":
            return self.surfaces[i]
        if name == "timings":
            return None, self.spf
        raise ValueError(f"input {name!r} is not read whole (label inputs are read per image)")

    def images(self, cam: str, frame: int, names: set[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """``{name: (gt_labels, pred_labels)}`` of the label inputs ``names`` in one view and frame."""
        seq = self.seq
        gt = seq.gt.person_labels(cam, frame)
        out = {}
        c = seq.camera_index(cam)
        if names & {"labels", "labels_fg", "labels_band", "labels_contact"}:
            pred = self.run.labels(cam, frame)
            out["labels"] = (gt, pred)
            if "labels_fg" in names:
                both = (seq.silhouette(cam, frame) & (gt > 0)) if seq.has_stream("silhouettes") else (gt > 0)
                out["labels_fg"] = restrict_labels(gt, pred, both)
            if names & {"labels_band", "labels_contact"}:
                k = band_width_px(gt.shape[1])
                band = person_boundary_band(gt, k=k)
                out["labels_band"] = restrict_labels(gt, pred, band)
                if "labels_contact" in names:
                    near = self._near_contact(c, frame - self.frames[0], gt.shape, k) if band.any() else band
                    out["labels_contact"] = restrict_labels(gt, pred, band & near)
        if "projection" in names and c % self.stride == 0:
            t = frame - self.frames[0]  # frames are contiguous
            out["projection"] = (gt, project_labels(self.projection_rig[c], [(v[t], f) for v, f in self.meshes]))
        return out

    def _near_contact(self, c: int, t: int, shape: tuple[int, int], k: int) -> np.ndarray:
        """(H, W) bool: the pixels within ``k`` px of the projection of a ground-truth contact
        vertex of frame ``t`` (either performer's vertices within the contact distance of the
        other's) into camera ``c`` of the true calibration (seen or hidden alike)."""
        bodies = self.gt_bodies
        con = bodies.contacts(CONTACT_DISTANCE)
        pts = np.concatenate([bodies.verts_a[t, con.vertices_a[t]], bodies.verts_b[t, con.vertices_b[t]]])
        hit = np.zeros(shape, dtype=bool)
        if not len(pts):
            return hit
        cam = self.projection_rig[c]
        uv = np.rint(cam.project(pts[cam.in_front(pts)])).astype(np.int64).reshape(-1, 2)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < shape[1]) & (uv[:, 1] >= 0) & (uv[:, 1] < shape[0])
        hit[uv[inside, 1], uv[inside, 0]] = True
        return within_px(hit, k)


def _samples(metrics: list[Metric], data: _RunInputs, n_actors: int) -> dict[str, object]:
    """Metric name -> its samples: a list per actor for per-actor inputs, one array for pair
    inputs. Metrics with the same compute function, options and inputs share one computation."""
    out: dict[str, object] = {}
    images = [m for m in metrics if INPUTS[m.inputs].per_image]
    if images:
        seq = data.seq
        arr = {m.name: np.full((len(data.frames), seq.n_cameras, n_actors), np.nan) for m in images}
        names = {m.inputs for m in images}
        for t, f in enumerate(data.frames):
            for c, cam in enumerate(seq.camera_names):
                got = data.images(cam, f, names)
                for m in images:
                    if m.inputs not in got:  # a view the input skips (silhouette_camera_stride): NaN
                        continue
                    g, p = got[m.inputs]
                    for i in range(n_actors):
                        arr[m.name][t, c, i] = m.samples(g, p, person=i + 1)
        out.update({name: [a[..., i] for i in range(n_actors)] for name, a in arr.items()})
    done: dict[tuple, object] = {}
    for m in metrics:
        if INPUTS[m.inputs].per_image:
            continue
        key = (m.inputs, m.compute, tuple(sorted(m.options.items())))
        if key not in done:
            inp = INPUTS[m.inputs]
            if inp.per_actor:
                done[key] = [m.samples(*data.get(m.inputs, i), **({"actor": i} if inp.all_actors else {}))
                             for i in range(n_actors)]
            else:
                done[key] = m.samples(*data.get(m.inputs))
        out[m.name] = done[key]
    for m in metrics:  # a frame selection keeps its base metric's samples at those frames (axis 0)
        if m.frames != "all":
            mask = data.frame_mask(m.frames)
            x = out[m.name]
            out[m.name] = [np.asarray(a)[mask] for a in x] if isinstance(x, list) else np.asarray(x)[mask]
    return out


def score_run(sequence: str | os.PathLike | Sequence, run: str | os.PathLike | Run, *, penetration: bool = True,
              silhouette_camera_stride: int = 1) -> Score:
    """Score ``run`` against the ground truth of ``sequence`` (see the module docstring).

    ``penetration=False`` skips the interpenetration metrics (their inputs are then absent).
    ``silhouette_camera_stride=s`` projects the estimate into cameras ``0, s, 2s, ...`` only
    (``silhouette_iou``; the other views have no sample).
    Raises ValueError naming the sequence or run when the sequence has no ground truth or
    the run does not belong to it (:func:`mhhi.run_validate.sequence_problems`: another
    sequence's fingerprint, naming both sequences; actors, cameras or frames differ). A run
    without a fingerprint (older) is matched by sequence name and frames, with a
    :class:`~mhhi.run_validate.RunSequenceWarning`.
    """
    seq = sequence if isinstance(sequence, Sequence) else Sequence.open(sequence)
    run = run if isinstance(run, Run) else Run.open(run)
    if not seq.has_ground_truth:
        raise ValueError(f"{seq.path}: the sequence has no ground truth to score against")
    problems = sequence_problems(run.meta, run.path, seq)
    errors = [p.message for p in problems if p.severity == "error"]
    if errors:
        raise RunError("; ".join(errors))
    for p in problems:
        warnings.warn(p.message, RunSequenceWarning, stacklevel=2)
    if isinstance(silhouette_camera_stride, bool) or not isinstance(silhouette_camera_stride, int) \
            or silhouette_camera_stride < 1:
        raise ValueError(f"silhouette_camera_stride must be an integer >= 1, got {silhouette_camera_stride!r}")
    data = _RunInputs(seq, run, penetration, silhouette_camera_stride)
    metrics = [m for m in METRICS.values() if m.inputs in data.available and m.frames in data.selections]
    samples = _samples(metrics, data, seq.n_actors)
    index = {"per_frame": list(data.frames), "per_marker": data.marker_names, "per_view": list(seq.camera_names),
             "per_part": list(PARTS)}
    tables: dict[str, list] = {k: [] for k in TABLE_COLUMNS}
    key = (seq.name, run.tracker)
    for group in GROUPS:
        ms = [m for m in metrics if INPUTS[m.inputs].group == group]
        if not ms:
            continue
        if group == "pair":
            _add_rows(tables, key, PAIR, ms, samples, index)
        elif seq.n_actors:
            for i, actor in enumerate(seq.actor_names):
                _add_rows(tables, key, actor, ms, {m.name: samples[m.name][i] for m in ms}, index)
            _add_rows(tables, key, PAIR, ms, {m.name: INPUTS[m.inputs].pool(samples[m.name]) for m in ms}, index)
    return Score(*key, *(pd.DataFrame(tables[k], columns=TABLE_COLUMNS[k]) for k in TABLE_COLUMNS))


def _add_rows(tables: dict[str, list], key: tuple[str, str], actor: str, metrics: list[Metric], samples: dict, index: dict) -> None:
    """One actor's (or the pair's) summary rows of ``metrics`` and their detail rows."""
    for m in metrics:
        tables["summary"].append((*key, actor, m.name, m.value(samples[m.name]), m.unit))
    for table, labels in index.items():
        rows = [(m, b) for m in metrics for b in m.breakdowns if b.table == table and (actor != PAIR or b.pair)]
        if not rows:
            continue
        values = {}
        for m, b in rows:
            v = breakdown(samples[m.name], INPUTS[m.inputs].tables[table])
            values[m.name, b.name] = [x * m.scale for x in v] if m.scale != 1.0 else v
        if _INDEX_OUTER[table]:
            tables[table] += [(*key, actor, lab, b.name, values[m.name, b.name][k])
                              for k, lab in enumerate(labels) for m, b in rows]
        else:
            tables[table] += [(*key, actor, lab, b.name, values[m.name, b.name][k])
                              for m, b in rows for k, lab in enumerate(labels)]
