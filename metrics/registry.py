"""The suite's metrics, by name: how each is computed and reduced, its unit, which way is better.

Every number in a results table (``benchmark``) and on a leaderboard carries one of these
names in its ``metric`` column. :data:`METRICS` is the single source of truth for how a
metric is computed (:func:`mhhi.metrics.score.score_run` loops over it), for units and for
the direction used by ranking and by the CI gate (``leaderboards``).

Like TrackEval's metric classes, each entry (:class:`Metric`) declares its fields:

* ``inputs``: the data it reads, a key of :data:`INPUTS`. A run that lacks them (no labels,
  no ground-truth markers, a single actor, no timings, ...) is not scored on the metric: it
  gets no row.
* ``compute(gt, estimate, **options)``: the metric function, arguments in that order,
  options keyword-only (``options`` of the entry; the person ``k`` too for label images).
  It returns the *samples*, frame first: per frame, per (frame, marker), per (frame, joint)
  or per limb; label-image metrics give one number per (frame, view) image.
* ``reduction``: a name of :data:`mhhi.metrics.reductions.REDUCTIONS`, samples -> value;
  the summary value is ``scale * reduction(samples)`` (``scale`` 1000 turns metres to mm).
* ``unit`` (:data:`UNITS`), ``direction`` (:data:`DIRECTIONS`), ``doc`` (one-line
  definition, shown on the leaderboards; the full definitions are in the functions).
* ``breakdowns``: rows of the detail tables (per frame / marker / view) it adds: the mean
  of the non-NaN samples at each frame, marker or view, times ``scale``.
* ``frames``: the frames whose samples it reduces (:data:`FRAME_SELECTIONS`): ``"all"``, or
  ``"contact"``, the frames where the ground truth has a region-pair contact
  (:func:`mhhi.metrics.contact.contact_frames`). Name rule: a metric's name is an identifier
  (letters, digits, ``_``), followed for a selection other than ``"all"`` by ``@`` and the
  selection: ``mpjpe_mm@contact`` is ``mpjpe_mm`` computed as always, its samples kept only at
  the contact frames, then reduced (and pooled for the pair) the same way. Such entries are
  derived from their base entry (:func:`at_contact`, for the entries flagged ``at_contact``),
  have no breakdowns of their own (their per-frame values are the base's per-frame rows at
  the contact frames; the pair's ``gt_contact`` per-frame rows say which frames those are),
  and exist only where contact frames do (two actors with ground-truth surfaces).

Metrics of a per-actor input get one row per actor and one for the pair
(``actor == PAIR``), whose samples pool those of the actors as the input declares
(:attr:`Input.pool`); metrics of a pair-level input get the pair row only. A per-actor input
may give every actor's data to each call, with ``actor=i`` naming the one whose samples to
return (:attr:`Input.all_actors`: identity over time needs all tracks at once).
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .contact import CONTACT_DISTANCE, contact_counts, contact_frames, contact_point_distances, penetration_depth_mm
from .identity import HOTA_D0, IDENTITY_THRESHOLD, hota_assa_terms, identity_swaps, idf1_counts
from .joints import mpjpe, pa_mpjpe, pck_correct, pcp_correct
from .markers import marker_errors_mm
from .pair import depth_order_correct, pair_pa_mpjpe, root_vector_error
from .reductions import REDUCTIONS, reduce
from .segmentation import BAND_K0, iou, person_boundary_f
from .surface import part_surface_distance, surface_distances, symmetric_surface_distance

__all__ = ["PAIR", "UNITS", "DIRECTIONS", "GROUPS", "TABLE_NAMES", "FRAME_SELECTIONS", "Input", "INPUTS", "Breakdown",
           "Metric", "at_contact", "build_registry", "METRICS", "metric_info"]

#: ``actor`` value of rows that describe the pair / the whole run, not one actor.
PAIR = "all"
#: Units a metric may carry (its values' unit; "fraction" is 0-1, "frames" a count).
UNITS = ("mm", "fraction", "frames", "s")
#: Which way is better: "lower" (errors, counts, time) or "higher" (fractions correct).
DIRECTIONS = ("lower", "higher")
#: Row groups, in the order of the summary table: pose metrics, label metrics, pair metrics.
GROUPS = ("poses", "labels", "pair")
#: Detail tables a breakdown may add rows to.
TABLE_NAMES = ("per_frame", "per_marker", "per_view", "per_part")
#: Frame selections a metric may reduce over (its ``frames``; the name suffix ``@<selection>``).
FRAME_SELECTIONS = {
    "all": "every frame of the run",
    "contact": "the frames where the ground truth has a region-pair contact (two actors; mhhi.metrics.contact)",
}


def _pool_markers(samples: list) -> np.ndarray:
    return np.concatenate(samples, axis=1)


def _pool_frames(samples: list) -> np.ndarray:
    return np.concatenate(samples, axis=0)


def _pool_persons(samples: list) -> np.ndarray:
    return np.stack(samples, axis=-1)


def _pool_per_frame(samples: list) -> np.ndarray:
    """(T,) or (T, n_k) samples per actor -> (T, sum n_k): a frame's samples are all actors'."""
    arrays = [np.asarray(s) for s in samples]
    return np.concatenate([a.reshape(len(a), int(np.prod(a.shape[1:]))) for a in arrays], axis=1)


@dataclass(frozen=True, eq=False)
class Input:
    """Data a metric reads, as ``(gt, estimate)`` given to its compute function.

    group : row group (:data:`GROUPS`); ``"pair"`` inputs describe the pair, the others one
        actor each.
    per_image : compute is called once per (frame, view) label image with ``person=k``
        (1-based), giving samples (T, C) per actor; otherwise once per actor (or pair).
    tables : detail table -> axis of the samples it breaks down (frames are axis 0).
    pool : per-actor samples (list, actor order) -> the pair's samples; None for pair inputs.
    doc : what gt and estimate are, and which runs have them.
    all_actors : per-actor input whose ``(gt, estimate)`` hold every actor; compute is called
        once per actor with ``actor=i`` (0-based) and returns actor i's samples.
    """

    name: str
    group: str
    per_image: bool
    tables: Mapping[str, int]
    pool: Callable[[list], np.ndarray] | None
    doc: str
    all_actors: bool = False

    @property
    def per_actor(self) -> bool:
        return self.group != "pair"


#: Input name -> :class:`Input`.
INPUTS: dict[str, Input] = {i.name: i for i in (
    Input("markers", "poses", False, {"per_frame": 0, "per_marker": 1}, _pool_markers,
          "gt: the actor's ground-truth markers (T, M, 3); estimate: its estimated surface (T, V, 3) "
          "(the run's vertices, or the actor model skinned with the run's poses); runs that estimate "
          "poses, on sequences with markers. Pair: a frame's markers are those of both actors (T, N M)."),
    Input("joints", "poses", False, {"per_frame": 0}, _pool_frames,
          "gt / estimate: the actor's joints (T, 17, 3), estimate by forward kinematics of the run's "
          "poses; runs that estimate poses. Pair: each actor's frames count as frames of their own (N T)."),
    Input("gt_surface", "poses", False, {"per_frame": 0, "per_part": 1}, _pool_per_frame,
          "gt: the performer's surface (mhhi.metrics.surface.Surface: seq.gt.surfaces, the performer's faces); "
          "estimate: the run's surface (its vertices with its faces, else the faces of actors/<actor>; without "
          "vertices actors/<actor> skinned with the run's poses); runs that estimate poses. Pair: a frame's "
          "samples are those of both actors (T, sum)."),
    Input("projection", "poses", True, {"per_frame": 0, "per_view": 1}, _pool_persons,
          "gt: the ground-truth person labels (H, W) of one (frame, view); estimate: the z-buffered projection "
          "of all actors' estimated surfaces into that view of the true calibration (gt/calibration/, else "
          "calibration/); runs that estimate poses, on sequences with gt/person_labels. Pair: (T, C, N)."),
    Input("labels", "labels", True, {"per_frame": 0, "per_view": 1}, _pool_persons,
          "gt / estimate: person-label images (H, W) of one (frame, view), ground truth and the run's; "
          "runs with labels. Pair: every (frame, view) holds both persons (T, C, N)."),
    Input("labels_fg", "labels", True, {"per_frame": 0, "per_view": 1}, _pool_persons,
          "as labels, both images set to 0 outside the pixels that are foreground in the sequence's "
          "input silhouette and in the ground truth (in the ground truth only, without silhouettes)."),
    Input("labels_band", "labels", True, {"per_frame": 0, "per_view": 1}, _pool_persons,
          "as labels, both images set to 0 outside the boundary band between the persons of the ground-truth "
          "labels (mhhi.metrics.segmentation.person_boundary_band: each person's pixels within k px of the other "
          "person, k = max(1, round(4 W / 324)) for images W px wide); empty band: NaN."),
    Input("labels_contact", "labels", True, {"per_frame": 0, "per_view": 1}, _pool_persons,
          "as labels_band, the band further restricted to the pixels within k px of the projection (true "
          "calibration) of a ground-truth contact vertex (a vertex of one performer's surface within the contact "
          "distance, 2 cm, of the other's); runs with labels, exactly two actors. No such pixel (no contact in the "
          "frame, or its band not seen in the view): NaN."),
    Input("identity", "poses", False, {}, _pool_frames,
          "gt / estimate: the joints of all actors (T, N, 17, 3), given whole with actor=i (all_actors): the "
          "samples are actor i's; runs that estimate poses, two or more actors. Pair: the actors' frames "
          "count as frames of their own (N T).", all_actors=True),
    Input("actor_joints", "pair", False, {"per_frame": 0}, None,
          "gt / estimate: the joints of all actors (T, N, 17, 3); runs that estimate poses, two or more actors."),
    Input("contact", "pair", False, {"per_frame": 0}, None,
          "gt: the two performers' surfaces as a mhhi.metrics.contact.BodyPair (seq.gt.surfaces, each vertex's "
          "body part); estimate: the two estimated surfaces as a BodyPair (their vertex parts: the actor's, or the "
          "performer's for the performer's topology); runs that estimate poses, exactly two actors."),
    Input("depths", "pair", False, {}, None,
          "gt / estimate: (T, C, N) camera-frame depth of each actor's root joint (the pelvis) in each view of "
          "the true calibration (gt/calibration/, else calibration/; mhhi.metrics.pair.root_depths); runs that "
          "estimate poses, two or more actors."),
    Input("surfaces", "pair", False, {}, None,
          "gt: None (no ground truth); estimate: the two estimated meshes ((faces, vertices) per actor); "
          "runs that estimate poses, exactly two actors, penetration scoring on."),
    Input("gt_meshes", "pair", False, {}, None,
          "gt: the two performers' ground-truth surfaces ((faces, vertices (T, V, 3)) per actor: seq.gt.surfaces "
          "with the performers' faces); estimate: None; the runs of the surfaces input (shown beside them)."),
    Input("timings", "pair", False, {}, None,
          "gt: None; estimate: the tracker's wall time per frame (T,) s; runs that recorded timings."),
)}


@dataclass(frozen=True)
class Breakdown:
    """Rows ``name`` of detail table ``table`` (:data:`TABLE_NAMES`): the metric's samples
    averaged (non-NaN mean) at each frame, marker or view, times its scale; ``pair``: the
    pair gets these rows too."""

    table: str
    name: str
    pair: bool = False


@dataclass(frozen=True, eq=False)
class Metric:
    """One registry entry (see the module docstring for the fields).

    name: column value; unit: one of :data:`UNITS`; direction: one of :data:`DIRECTIONS`;
    inputs: key of :data:`INPUTS`; compute: ``(gt, estimate, **options) -> samples``;
    reduction: key of :data:`mhhi.metrics.reductions.REDUCTIONS`; doc: one-line definition;
    options: keyword options of compute; scale: multiplies the reduced value; breakdowns:
    detail rows; frames: the frame selection (:data:`FRAME_SELECTIONS`; the name rule in the
    module docstring); at_contact: the registry also scores it on the contact frames, as the
    derived entry ``<name>@contact`` (:func:`at_contact`). ValueError naming the metric and the
    field when one is invalid.
    """

    name: str
    unit: str
    direction: str
    inputs: str
    compute: Callable[..., Any]
    reduction: str
    doc: str
    options: Mapping[str, Any] = field(default_factory=dict)
    scale: float = 1.0
    breakdowns: tuple[Breakdown, ...] = ()
    frames: str = "all"
    at_contact: bool = False

    def __post_init__(self):
        where = f"metric {self.name!r}"
        base, at, selection = self.name.partition("@") if isinstance(self.name, str) else ("", "", "")
        if not base.isidentifier() or (at and not selection):
            raise ValueError(f"{where}: name must be an identifier (letters, digits, _), optionally followed by "
                             f"'@' and a frame selection ({', '.join(s for s in FRAME_SELECTIONS if s != 'all')})")
        if self.frames not in FRAME_SELECTIONS:
            raise ValueError(f"{where}: frames must be one of {', '.join(FRAME_SELECTIONS)}; got {self.frames!r}")
        if (selection or "all") != self.frames or selection == "all":
            raise ValueError(f"{where}: a metric of frames {self.frames!r} is named "
                             + ("without a suffix" if self.frames == "all" else f"'<base>@{self.frames}'"))
        if self.frames != "all" and (self.breakdowns or self.at_contact):
            raise ValueError(f"{where}: a metric of a frame selection has no breakdowns and no at_contact variant "
                             "(its per-frame values are its base metric's)")
        for fld, valid in (("unit", UNITS), ("direction", DIRECTIONS), ("inputs", tuple(INPUTS)),
                           ("reduction", tuple(REDUCTIONS))):
            if getattr(self, fld) not in valid:
                raise ValueError(f"{where}: {fld} must be one of {', '.join(valid)}; got {getattr(self, fld)!r}")
        if not callable(self.compute):
            raise ValueError(f"{where}: compute must be callable, got {self.compute!r}")
        if not (isinstance(self.doc, str) and self.doc.strip()):
            raise ValueError(f"{where}: doc must be a non-empty one-line definition")
        if not (isinstance(self.scale, (int, float)) and np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"{where}: scale must be a finite number > 0, got {self.scale!r}")
        tables = INPUTS[self.inputs].tables
        for b in self.breakdowns:
            if not isinstance(b, Breakdown) or b.table not in tables:
                raise ValueError(f"{where}: breakdowns must be Breakdown rows of the tables its inputs "
                                 f"{self.inputs!r} have ({', '.join(tables) or 'none'}), got {b!r}")

    @property
    def higher_is_better(self) -> bool:
        """Ranking direction: True when a higher value is better."""
        return self.direction == "higher"

    @property
    def per_actor(self) -> bool:
        """Rows exist per actor (and pooled for the pair) or only for the pair."""
        return INPUTS[self.inputs].per_actor

    def samples(self, gt, estimate, **extra) -> np.ndarray:
        """``compute(gt, estimate, **extra, **options)`` as an array (``extra``: ``person``
        for label images)."""
        return np.asarray(self.compute(gt, estimate, **extra, **self.options))

    def value(self, samples) -> float:
        """The summary value ``scale * reduction(samples)``."""
        v = reduce(self.reduction, samples)
        return v * self.scale if self.scale != 1.0 else v


def _penetration_samples(gt: None, estimate) -> np.ndarray:
    """Per-frame interpenetration depth (mm) of the two estimated meshes
    ``((faces_a, verts_a), (faces_b, verts_b))``; there is no ground truth (``gt`` unused)."""
    (fa, va), (fb, vb) = estimate
    return penetration_depth_mm(va, vb, faces_a=fa, faces_b=fb)


def _gt_penetration_samples(gt, estimate: None) -> np.ndarray:
    """Per-frame interpenetration depth (mm) of the two ground-truth surfaces
    ``((faces_a, verts_a), (faces_b, verts_b))``, by the same function as the estimate's
    (``estimate`` unused)."""
    (fa, va), (fb, vb) = gt
    return penetration_depth_mm(va, vb, faces_a=fa, faces_b=fb)


def _gt_contact_samples(gt, estimate, *, distance: float) -> np.ndarray:
    """(T,) 1.0 at the frames where the ground truth has a region-pair contact, else 0.0
    (:func:`mhhi.metrics.contact.contact_frames`; ``estimate`` unused)."""
    return contact_frames(gt, distance=distance).astype(np.float64)


def at_contact(base: Metric) -> Metric:
    """The entry ``<base.name>@contact``: ``base`` with its samples kept at the contact frames
    only (module docstring, ``frames``), no breakdowns."""
    return replace(base, name=f"{base.name}@contact", frames="contact", at_contact=False, breakdowns=(),
                               doc=f"{base.doc}; over the contact frames only (ground-truth region contact)")


def _with_contact_variants(entries: list[Metric]) -> list[Metric]:
    """``entries``, then the :func:`at_contact` entries of those flagged ``at_contact``."""
    return [*entries, *(at_contact(m) for m in entries if m.at_contact)]


def _timing_samples(gt: None, estimate) -> np.ndarray:
    """The tracker's seconds per frame (T,), as recorded by the run (``gt`` unused)."""
    return np.asarray(estimate, dtype=np.float64)


def build_registry(entries: Iterable[Metric]) -> dict[str, Metric]:
    """``{entry.name: entry}`` in the given order; ValueError naming a name given twice."""
    out: dict[str, Metric] = {}
    for m in entries:
        if not isinstance(m, Metric):
            raise ValueError(f"registry entries must be Metric, got {m!r}")
        if m.name in out:
            raise ValueError(f"metric {m.name!r} is registered twice")
        out[m.name] = m
    return out


_MARKER_ROWS = (Breakdown("per_frame", "marker_mm"), Breakdown("per_marker", "marker_mean_mm"))

#: Metric name -> :class:`Metric`, in the order of the summary tables.
METRICS: dict[str, Metric] = build_registry([*_with_contact_variants([
    Metric("marker_mean_mm", "mm", "lower", "markers", marker_errors_mm, "nanmean",
           "paper sec. 6 marker-to-vertex error, mean over markers and frames", breakdowns=_MARKER_ROWS,
           at_contact=True),
    Metric("marker_std_mm", "mm", "lower", "markers", marker_errors_mm, "nanstd",
           "standard deviation of the marker-to-vertex errors (all markers, all frames)"),
    Metric("marker_median_mm", "mm", "lower", "markers", marker_errors_mm, "nanmedian",
           "median marker-to-vertex error"),
    Metric("marker_p90_mm", "mm", "lower", "markers", marker_errors_mm, "nanp90",
           "90th percentile of the marker-to-vertex errors"),
    Metric("marker_max_mm", "mm", "lower", "markers", marker_errors_mm, "nanmax",
           "largest marker-to-vertex error"),
    Metric("marker_frame_max_mm", "mm", "lower", "markers", marker_errors_mm, "max_of_frame_means",
           "largest per-frame mean marker-to-vertex error"),
    Metric("mpjpe_mm", "mm", "lower", "joints", mpjpe, "mean",
           "mean per-joint position error over the 17 joints (no alignment)", scale=1000.0,
           breakdowns=(Breakdown("per_frame", "mpjpe_mm"),), at_contact=True),
    Metric("pa_mpjpe_mm", "mm", "lower", "joints", pa_mpjpe, "mean",
           "MPJPE after per-frame Procrustes alignment (rotation, translation, scale)", scale=1000.0, at_contact=True),
    Metric("pck50", "fraction", "higher", "joints", pck_correct, "mean",
           "fraction of joints within 50 mm (no alignment)", options={"threshold": 0.05}),
    Metric("pck100", "fraction", "higher", "joints", pck_correct, "mean",
           "fraction of joints within 100 mm", options={"threshold": 0.10}),
    Metric("pck150", "fraction", "higher", "joints", pck_correct, "mean",
           "fraction of joints within 150 mm", options={"threshold": 0.15}),
    Metric("pcp", "fraction", "higher", "joints", pcp_correct, "mean",
           "percentage of correct parts, Shelf/Campus rule, alpha = 0.5", options={"alpha": 0.5}),
    Metric("surface_mean_mm", "mm", "lower", "gt_surface", symmetric_surface_distance, "mean",
           "symmetric mean point-to-surface distance, estimated vs performer surface (vertices), mean over frames",
           scale=1000.0, breakdowns=(Breakdown("per_frame", "surface_mm"),), at_contact=True),
    Metric("surface_p90_mm", "mm", "lower", "gt_surface", surface_distances, "nanp90",
           "90th percentile of the pooled point-to-surface distances, both directions, all frames", scale=1000.0),
    Metric("surface_part_mean_mm", "mm", "lower", "gt_surface", part_surface_distance, "nanmean",
           "mean over body parts and frames of the per-part mean point-to-surface distance (both directions; a "
           "vertex's part by its largest skinning weight); per actor also per part", scale=1000.0,
           breakdowns=(Breakdown("per_part", "surface_mm"),)),
    Metric("silhouette_iou", "fraction", "higher", "projection", iou, "nanmean",
           "IoU of the projected estimated surfaces' person masks with the ground-truth person labels, mean over "
           "views and frames", breakdowns=(Breakdown("per_view", "silhouette_iou"),)),
    ]),
    Metric("iou", "fraction", "higher", "labels", iou, "nanmean",
           "person-label IoU, mean over views and frames",
           breakdowns=(Breakdown("per_frame", "iou", pair=True), Breakdown("per_view", "iou", pair=True))),
    Metric("iou_fg", "fraction", "higher", "labels_fg", iou, "nanmean",
           "person-label IoU on the pixels that are foreground in both the input silhouette and the ground "
           "truth (separation quality, free of background-subtraction errors)"),
    Metric("boundary_f", "fraction", "higher", "labels", person_boundary_f, "nanmean",
           "boundary F-score of the person masks (2 px tolerance), mean over views and frames",
           options={"tolerance_px": 2.0}, breakdowns=(Breakdown("per_view", "boundary_f"),)),
    Metric("iou_band", "fraction", "higher", "labels_band", iou, "nanmean",
           f"person-label IoU on the boundary band between the persons (ground-truth pixels of each person within "
           f"k = max(1, round({BAND_K0:g} W / 324)) px of the other), mean over the views and frames with a band",
           breakdowns=(Breakdown("per_frame", "iou_band", pair=True), Breakdown("per_view", "iou_band"))),
    Metric("iou_contact", "fraction", "higher", "labels_contact", iou, "nanmean",
           "person-label IoU on the band pixels within k px of a projected ground-truth contact vertex (the "
           "persons' touching region in the image), mean over the views and frames that have such pixels",
           breakdowns=(Breakdown("per_frame", "iou_contact", pair=True),)),
    Metric("idf1", "fraction", "higher", "identity", idf1_counts, "pooled_f1",
           f"IDF1 (Ristani et al. 2016, as TrackEval): 2 IDTP / (2 IDTP + IDFP + IDFN) under the track-to-actor "
           f"assignment maximising the matches, a match = mean joint distance below {IDENTITY_THRESHOLD * 1000:g} mm",
           options={"threshold": IDENTITY_THRESHOLD}),
    Metric("hota_assa", "fraction", "higher", "identity", hota_assa_terms, "mean_of_pooled_ratios",
           f"HOTA association accuracy AssA (Luiten et al. 2021, as TrackEval), similarity max(0, 1 - d / "
           f"{HOTA_D0 * 1000:g} mm) of the mean joint distance d, mean over alpha = 0.05..0.95",
           options={"d0": HOTA_D0}),
    Metric("identity_swaps", "frames", "lower", "actor_joints", identity_swaps, "sum",
           "frames where an estimate lies closer to the other actor's ground truth"),
    Metric("contact_precision", "fraction", "higher", "contact", contact_counts, "pooled_precision",
           f"estimated region-pair contacts (15 body parts each, vertices within {CONTACT_DISTANCE * 100:g} cm) that "
           "the ground truth has too, pooled over frames", options={"distance": CONTACT_DISTANCE}),
    Metric("contact_recall", "fraction", "higher", "contact", contact_counts, "pooled_recall",
           "ground-truth region-pair contacts the estimate has too, pooled over frames",
           options={"distance": CONTACT_DISTANCE}),
    Metric("contact_f1", "fraction", "higher", "contact", contact_counts, "pooled_f1",
           "F1 of the estimated region-pair contacts, 2 TP / (2 TP + FP + FN) pooled over frames (NaN: no contact "
           "on either side)", options={"distance": CONTACT_DISTANCE}),
    Metric("contact_distance_mm", "mm", "lower", "contact", contact_point_distances, "nanmean",
           "distance between the estimated and the true contact point (midpoint of the regions' closest vertex pair) "
           "of each true region-pair contact, mean over contacts and frames", options={"distance": CONTACT_DISTANCE},
           scale=1000.0, breakdowns=(Breakdown("per_frame", "contact_distance_mm", pair=True),)),
    Metric("gt_contact_frames", "frames", "lower", "contact", _gt_contact_samples, "sum",
           "frames where the ground truth has a region-pair contact (the frames of the @contact metrics; a property "
           "of the sequence)", options={"distance": CONTACT_DISTANCE},
           breakdowns=(Breakdown("per_frame", "gt_contact", pair=True),)),
    Metric("pair_pa_mpjpe_mm", "mm", "lower", "actor_joints", pair_pa_mpjpe, "mean",
           "MPJPE of both actors' 34 joints after ONE similarity alignment of the pair per frame, mean over frames",
           scale=1000.0, breakdowns=(Breakdown("per_frame", "pair_pa_mpjpe_mm", pair=True),)),
    Metric("root_vector_error_mm", "mm", "lower", "actor_joints", root_vector_error, "mean",
           "error of the root-to-root (pelvis) vector between the actors, mean over frames", scale=1000.0),
    Metric("depth_order_accuracy", "fraction", "higher", "depths", depth_order_correct, "nanmean",
           "fraction of (frame, view) where the estimate orders the two roots' camera depths as the ground truth "
           "(views of the true calibration)"),
    Metric("penetration_mean_mm", "mm", "lower", "surfaces", _penetration_samples, "mean",
           "interpenetration depth of the two estimated meshes, mean over frames"),
    Metric("gt_penetration_mean_mm", "mm", "lower", "gt_meshes", _gt_penetration_samples, "mean",
           "interpenetration depth of the two ground-truth surfaces, mean over frames (the floor for the estimate's)"),
    Metric("penetration_max_mm", "mm", "lower", "surfaces", _penetration_samples, "max",
           "interpenetration depth of the two estimated meshes, max over frames"),
    Metric("gt_penetration_max_mm", "mm", "lower", "gt_meshes", _gt_penetration_samples, "max",
           "interpenetration depth of the two ground-truth surfaces, max over frames"),
    Metric("seconds_per_frame", "s", "lower", "timings", _timing_samples, "median",
           "tracker wall time per frame, median over frames"),
])


def metric_info(name: str) -> Metric:
    """Entry of metric ``name``; ValueError naming the valid names otherwise."""
    try:
        return METRICS[name]
    except KeyError:
        raise ValueError(f"unknown metric {name!r}; valid: {', '.join(METRICS)}") from None
