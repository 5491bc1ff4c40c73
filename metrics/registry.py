"""The suite's metric names: what each summary number means, its unit, which way is better.

Every number in a results table (``benchmark``) and on a leaderboard carries one of these
names in its ``metric`` column. :data:`METRICS` is the single source of truth for units and
for the direction used by ranking and by the CI gate (``leaderboards``).
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MetricInfo", "METRICS", "metric_info", "PAIR"]

#: ``actor`` value of rows that describe the pair / the whole run, not one actor.
PAIR = "all"


@dataclass(frozen=True)
class MetricInfo:
    """name: column value; unit: "mm", "fraction", "frames", "s"; higher_is_better: ranking
    direction; per_actor: rows exist per actor (and for the pair, ``actor == "all"``, pooled)
    or only for the pair; doc: one-line definition (full definitions in the functions)."""

    name: str
    unit: str
    higher_is_better: bool
    per_actor: bool
    doc: str


_M = [
    MetricInfo("marker_mean_mm", "mm", False, True, "paper sec. 6 marker-to-vertex error, mean over markers and frames"),
    MetricInfo("marker_std_mm", "mm", False, True, "standard deviation of the marker-to-vertex errors (all markers, all frames)"),
    MetricInfo("marker_median_mm", "mm", False, True, "median marker-to-vertex error"),
    MetricInfo("marker_p90_mm", "mm", False, True, "90th percentile of the marker-to-vertex errors"),
    MetricInfo("marker_max_mm", "mm", False, True, "largest marker-to-vertex error"),
    MetricInfo("marker_frame_max_mm", "mm", False, True, "largest per-frame mean marker-to-vertex error"),
    MetricInfo("mpjpe_mm", "mm", False, True, "mean per-joint position error over the 17 joints (no alignment)"),
    MetricInfo("pa_mpjpe_mm", "mm", False, True, "MPJPE after per-frame Procrustes alignment (rotation, translation, scale)"),
    MetricInfo("pck50", "fraction", True, True, "fraction of joints within 50 mm (no alignment)"),
    MetricInfo("pck100", "fraction", True, True, "fraction of joints within 100 mm"),
    MetricInfo("pck150", "fraction", True, True, "fraction of joints within 150 mm"),
    MetricInfo("pcp", "fraction", True, True, "percentage of correct parts, Shelf/Campus rule, alpha = 0.5"),
    MetricInfo("iou", "fraction", True, True, "person-label IoU, mean over views and frames"),
    MetricInfo("iou_fg", "fraction", True, True, "person-label IoU on the pixels that are foreground in both the input silhouette and the ground truth (separation quality, free of background-subtraction errors)"),
    MetricInfo("boundary_f", "fraction", True, True, "boundary F-score of the person masks (2 px tolerance), mean over views and frames"),
    MetricInfo("identity_swaps", "frames", False, False, "frames where an estimate lies closer to the other actor's ground truth"),
    MetricInfo("penetration_mean_mm", "mm", False, False, "interpenetration depth of the two estimated meshes, mean over frames"),
    MetricInfo("penetration_max_mm", "mm", False, False, "interpenetration depth of the two estimated meshes, max over frames"),
    MetricInfo("seconds_per_frame", "s", False, False, "tracker wall time per frame, median over frames"),
]

METRICS: dict[str, MetricInfo] = {m.name: m for m in _M}


def metric_info(name: str) -> MetricInfo:
    """Info of metric ``name``; ValueError naming the valid names otherwise."""
    try:
        return METRICS[name]
    except KeyError:
        raise ValueError(f"unknown metric {name!r}; valid: {', '.join(METRICS)}") from None
