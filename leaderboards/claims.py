"""A suite's claims tested on its results: "``reference`` beats ``tracker`` on ``metric``", per
sequence group (e.g. a realism level), with the paired verdict of
:func:`mhhi.leaderboards.paired.paired_differences`; and the reference tracker's marker error
beside the paper's.

For a claim and a group ``g`` the paired difference is ``Delta_g = mean_s mean_t (x_tracker -
x_reference)`` over the group's sequences ``s`` and their frames ``t``, with its 95 % block-bootstrap
interval. The claim

* **holds** when the interval excludes 0 on the reference's side (the paired verdict of the
  alternative is ``worse``),
* **tie** when the interval contains 0 (not resolved at the page's resolution: no loss, no win),
* **does not hold** when it excludes 0 on the alternative's side (verdict ``better``),

and ``—`` with fewer than two paired frames or no results. A claim that does not hold is
reported as such; the page names what it measured, nothing is tuned away.

Paper row: Liu et al. 2011 (section 6) report 29.61 mm mean marker-to-vertex distance with a
standard deviation of 25.50 mm, over 500 frames of real footage at 1296x972 (12 cameras, 44 fps).
Beside it, per group, the mean over the group's sequences of ``marker_mean_mm`` (all actors) and
the pooled standard deviation ``sqrt(mean_s(sd_s^2 + m_s^2) - mean_s(m_s)^2)`` (every sequence
weighted equally, as the mean is).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mhhi.metrics.registry import PAIR

from .paired import PER_FRAME_METRIC, paired_differences
from .results import DASH

__all__ = ["PAPER", "ClaimRow", "claims_table", "paper_rows", "VERDICTS"]

#: the paper's quantitative result (Liu et al. 2011, section 6)
PAPER = {"marker_mean_mm": 29.61, "marker_std_mm": 25.50, "resolution": (1296, 972), "frames": 500,
         "source": "Liu et al. 2011, section 6 (real footage, 12 cameras, 44 fps)"}

#: paired verdict of the alternative -> the claim's verdict
VERDICTS = {"worse": "holds", "tie": "tie", "better": "does not hold", DASH: DASH}


@dataclass
class ClaimRow:
    name: str
    claim: str
    figure: str
    metric: str
    tracker: str
    reference: str
    group: str
    n_frames: int
    reference_mean: float
    tracker_mean: float
    delta: float
    ci_low: float
    ci_high: float
    verdict: str


def _groups(suite: dict) -> dict[str, str]:
    return {s["name"]: s["group"] for s in suite.get("sequences", [])
            if isinstance(s, dict) and s.get("group") and "name" in s}


def group_order(suite: dict) -> list[str]:
    """The suite's groups in the order of first appearance, or ``["all"]`` without groups."""
    g = list(dict.fromkeys(_groups(suite).values()))
    return g or ["all"]


def claims_table(per_frame: pd.DataFrame, suite: dict, *, n_boot: int = 2000, seed: int = 0) -> list[ClaimRow]:
    """One :class:`ClaimRow` per (claim of ``suite["claims"]``, group); without groups one row per
    claim with group ``"all"``. ValueError naming the claim when its metric has no per-frame values."""
    groups = _groups(suite)
    order = group_order(suite)
    rows: list[ClaimRow] = []
    for c in suite.get("claims", []) or []:
        metric = c["metric"]
        if metric not in PER_FRAME_METRIC:
            raise ValueError(f"claim {c['name']!r}: metric {metric!r} has no per-frame values; "
                             f"one of {sorted(PER_FRAME_METRIC)}")
        sub = per_frame[per_frame["tracker"].isin([c["tracker"], c["reference"]])]
        table = None
        try:
            table = paired_differences(sub, c["reference"], metric, groups=groups, n_boot=n_boot, seed=seed).table
        except ValueError:
            pass  # the reference has no values: every group gets a dash
        for g in order:
            label = "pooled" if g == "all" else f"pooled {g}"
            q = None if table is None else table[(table["tracker"] == c["tracker"]) & (table["sequence"] == label)]
            if q is None or q.empty:
                rows.append(ClaimRow(c["name"], c["claim"], c.get("figure", ""), metric, c["tracker"], c["reference"], g,
                                     0, math.nan, math.nan, math.nan, math.nan, math.nan, DASH))
                continue
            r = q.iloc[0]
            rows.append(ClaimRow(c["name"], c["claim"], c.get("figure", ""), metric, c["tracker"], c["reference"], g,
                                 int(r["n_frames"]), float(r["reference_mean"]), float(r["tracker_mean"]),
                                 float(r["delta"]), float(r["ci_low"]), float(r["ci_high"]), VERDICTS[str(r["verdict"])]))
    return rows


def paper_rows(results: pd.DataFrame, suite: dict, tracker: str, per_frame: pd.DataFrame | None = None) -> list[dict]:
    """Per group ``{"group", "sequences", "frames", "marker_mean_mm", "marker_std_mm"}`` of
    ``tracker`` (module docstring: mean over sequences, pooled std; ``frames``: the frames with a
    per-frame marker error in ``per_frame``, 0 without it); NaN where it has no marker results."""
    groups = _groups(suite)
    counted: dict[str, int] = {}
    if per_frame is not None and not per_frame.empty:
        q = per_frame[(per_frame["tracker"] == tracker) & (per_frame["metric"] == "marker_mm")]
        counted = q.drop_duplicates(["sequence", "frame"]).groupby("sequence").size().to_dict()
    r = results[(results["tracker"] == tracker) & (results["actor"] == PAIR)]
    wide = r.pivot_table(index="sequence", columns="metric", values="value", aggfunc="first")
    out = []
    for g in group_order(suite):
        seqs = [s for s in wide.index if (groups.get(s) == g or g == "all")]
        if not seqs or "marker_mean_mm" not in wide or "marker_std_mm" not in wide:
            out.append({"group": g, "sequences": len(seqs), "frames": 0, "marker_mean_mm": math.nan,
                        "marker_std_mm": math.nan})
            continue
        m = wide.loc[seqs, "marker_mean_mm"].to_numpy(float)
        sd = wide.loc[seqs, "marker_std_mm"].to_numpy(float)
        ok = np.isfinite(m) & np.isfinite(sd)
        m, sd = m[ok], sd[ok]
        mean = float(m.mean()) if m.size else math.nan
        std = float(math.sqrt(max(0.0, float(np.mean(sd**2 + m**2)) - mean**2))) if m.size else math.nan
        out.append({"group": g, "sequences": int(m.size), "frames": int(sum(counted.get(q, 0) for q in seqs)),
                    "marker_mean_mm": mean, "marker_std_mm": std})
    return out


def sequence_resolutions(results_dir: str | Path | None, sequences: list[str]) -> list[str]:
    """The distinct ``WxH`` of the cameras of the results folder's ``sequences/<name>/`` (read from
    their calibrations; empty where the folder does not hold them)."""
    if results_dir is None:
        return []
    from mhhi.calibration_io import CalibrationError
    from mhhi.sequence import Sequence
    from mhhi.sequence_meta import SequenceError

    seen: dict[str, None] = {}
    for s in sequences:
        p = Path(results_dir) / "sequences" / s
        if not (p / "meta.json").is_file():
            continue
        try:
            rig = Sequence.open(p, check=False).rig
        except (SequenceError, CalibrationError, OSError, ValueError):
            continue
        for cam in rig:
            seen[f"{cam.width}x{cam.height}"] = None
    return list(seen)
