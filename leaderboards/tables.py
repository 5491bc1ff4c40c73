"""Leaderboard tables as plain data (header, cells, best-of-column flags), shared by the
Markdown and HTML renderers so both show exactly the same numbers."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from mhhi.metrics.registry import METRICS, PAIR

from .rank import KEY_METRICS, overall, rank
from .results import DASH, format_value

__all__ = ["Cell", "Table", "overall_table", "sequence_table", "actor_table", "interaction_table", "paired_table", "part_table",
           "failures_table", "claims_view", "paper_view", "definitions", "COLUMN_LABELS", "INTERACTION_METRICS", "format_delta"]

#: Short column labels of the metrics.
COLUMN_LABELS = {
    "marker_mean_mm": "Marker mean",
    "marker_std_mm": "Marker std",
    "marker_median_mm": "Median",
    "marker_p90_mm": "P90",
    "marker_max_mm": "Max",
    "marker_frame_max_mm": "Frame max",
    "mpjpe_mm": "MPJPE",
    "surface_mean_mm": "Surface mean",
    "surface_p90_mm": "Surface P90",
    "silhouette_iou": "Silhouette IoU",
    "pa_mpjpe_mm": "PA-MPJPE",
    "pck50": "PCK@50",
    "pck100": "PCK@100",
    "pck150": "PCK@150",
    "pcp": "PCP",
    "iou": "IoU",
    "boundary_f": "Boundary F",
    "identity_swaps": "Swaps",
    "penetration_mean_mm": "Penetration mean",
    "penetration_max_mm": "Penetration max",
    "seconds_per_frame": "s/frame",
    "marker_mean_mm@contact": "Marker mean @contact",
    "mpjpe_mm@contact": "MPJPE @contact",
    "pa_mpjpe_mm@contact": "PA-MPJPE @contact",
    "surface_mean_mm@contact": "Surface mean @contact",
    "iou_fg": "IoU (foreground)",
    "iou_band": "Band IoU",
    "iou_contact": "Contact IoU",
    "idf1": "IDF1",
    "hota_assa": "AssA",
    "contact_precision": "Contact precision",
    "contact_recall": "Contact recall",
    "contact_f1": "Contact F1",
    "contact_distance_mm": "Contact point error",
    "gt_contact_frames": "Contact frames",
    "pair_pa_mpjpe_mm": "Pair PA-MPJPE",
    "root_vector_error_mm": "Root vector error",
    "depth_order_accuracy": "Depth order",
    "gt_penetration_mean_mm": "GT penetration mean",
    "gt_penetration_max_mm": "GT penetration max",
}

#: Metric columns of a per-sequence table, after "Marker mean ± std".
SEQUENCE_METRICS = [
    "marker_median_mm",
    "marker_p90_mm",
    "marker_max_mm",
    "mpjpe_mm",
    "pa_mpjpe_mm",
    "pck100",
    "pcp",
    "iou",
    "boundary_f",
    "identity_swaps",
    "penetration_max_mm",
    "seconds_per_frame",
]
ACTOR_METRICS = ["mpjpe_mm", "pa_mpjpe_mm", "pck100", "pcp", "iou", "boundary_f"]
#: Columns of the "Interaction" tables: contact, errors at contact, the pair, identity over
#: time, the estimate's interpenetration beside the ground truth's, and the band IoUs of label runs.
INTERACTION_METRICS = [
    "contact_f1",
    "contact_distance_mm",
    "marker_mean_mm@contact",
    "mpjpe_mm@contact",
    "pair_pa_mpjpe_mm",
    "root_vector_error_mm",
    "depth_order_accuracy",
    "idf1",
    "hota_assa",
    "identity_swaps",
    "penetration_max_mm",
    "gt_penetration_max_mm",
    "iou_band",
    "iou_contact",
]


@dataclass
class Cell:
    text: str
    best: bool = False
    numeric: bool = True


@dataclass
class Table:
    headers: list[str]
    rows: list[list[Cell]]
    notes: list[str] = field(default_factory=list)


def header(metric: str, label: str | None = None) -> str:
    """``Label (unit) ↓`` / ``Label ↑``: unit (fractions have none) and better direction."""
    info = METRICS[metric]
    label = label or COLUMN_LABELS.get(metric, metric)
    unit = "" if info.unit in ("fraction", "s") else f" ({info.unit})"
    return f"{label}{unit} {'↑' if info.higher_is_better else '↓'}"


#: Metrics that describe the sequence, not the tracker (the ground truth's own): never in bold.
SEQUENCE_PROPERTIES = frozenset({"gt_penetration_mean_mm", "gt_penetration_max_mm", "gt_contact_frames"})


def _best_mask(values: list[float], metric: str) -> list[bool]:
    if metric in SEQUENCE_PROPERTIES:
        return [False] * len(values)
    v = np.array([x if x is not None else math.nan for x in values], float)
    ok = np.isfinite(v)
    if ok.sum() < 2:
        return [False] * len(v)
    if np.nanmax(v) - np.nanmin(v) <= 1e-9:  # all equal: nothing stands out
        return [False] * len(v)
    best = np.nanmax(v) if METRICS[metric].higher_is_better else np.nanmin(v)
    return [bool(o and abs(x - best) <= 1e-9) for x, o in zip(v, ok)]


def _metric_cells(df: pd.DataFrame, metric: str) -> list[Cell]:
    vals = df[metric].tolist() if metric in df.columns else [math.nan] * len(df)
    best = _best_mask(vals, metric)
    return [Cell(format_value(metric, v), b) for v, b in zip(vals, best)]


def _mean_std_cells(df: pd.DataFrame) -> list[Cell]:
    cells = _metric_cells(df, "marker_mean_mm")
    stds = df["marker_std_mm"].tolist() if "marker_std_mm" in df.columns else [math.nan] * len(df)
    for c, s in zip(cells, stds):
        if c.text != DASH and s is not None and np.isfinite(s):
            c.text = f"{c.text} ± {format_value('marker_std_mm', s)}"
    return cells


def _rank_text(r) -> str:
    return DASH if r is None or not np.isfinite(r) else str(int(r))


def _columns(cols: list[list[Cell]]) -> list[list[Cell]]:
    return [list(r) for r in zip(*cols)] if cols and cols[0] else []


def overall_table(results: pd.DataFrame, primary: str = "marker_mean_mm") -> Table:
    ov = overall(results, primary)
    # columns no tracker has a value in (e.g. marker errors on a segmentation-only page) are left out
    metrics = [primary] + [m for m in KEY_METRICS if m != primary and m in ov.columns and ov[m].notna().any()]
    headers = ["Rank", "Tracker", "Mean rank", "Sequences"] + [header(m) for m in metrics]
    cols = [
        [Cell(_rank_text(r)) for r in ov["rank"]],
        [Cell(str(t), numeric=False) for t in ov["tracker"]],
        [Cell(f"{v:.2f}") for v in ov["mean_rank"]],
        [Cell(f"{n}/{o}") for n, o in zip(ov["sequences"], ov["of"])],
    ] + [_metric_cells(ov, m) for m in metrics]
    return Table(headers, _columns(cols))


def sequence_table(ranked: pd.DataFrame, failed: dict[str, str] | None = None) -> Table:
    """``ranked``: the rows of :func:`rank` for one sequence; ``failed``: tracker -> error
    for trackers that failed on it without results (listed last, marked "failed")."""
    has = [m for m in SEQUENCE_METRICS if m in ranked.columns and ranked[m].notna().any()]  # drop empty columns
    with_markers = "marker_mean_mm" in ranked.columns and ranked["marker_mean_mm"].notna().any()
    headers = ["Rank", "Tracker"] + (["Marker mean ± std (mm) ↓"] if with_markers else []) + [header(m) for m in has]
    cols = [
        [Cell(_rank_text(r)) for r in ranked["rank"]],
        [Cell(str(t), numeric=False) for t in ranked["tracker"]],
    ] + ([_mean_std_cells(ranked)] if with_markers else []) + [_metric_cells(ranked, m) for m in has]
    rows = _columns(cols)
    for t in sorted(failed or {}):
        if t not in set(ranked["tracker"]):
            rows.append([Cell(DASH), Cell(f"{t} (failed)", numeric=False)] + [Cell(DASH) for _ in headers[2:]])
    return Table(headers, rows)


def actor_table(results: pd.DataFrame, sequence: str) -> Table | None:
    """Per-actor numbers of one sequence (rows with an actor name), or None when none."""
    r = results[(results["sequence"] == sequence) & (results["actor"] != PAIR)]
    if r.empty:
        return None
    w = r.pivot_table(index=["tracker", "actor"], columns="metric", values="value", aggfunc="first").reset_index()
    w.columns.name = None
    w = w.sort_values(["tracker", "actor"], kind="mergesort").reset_index(drop=True)
    metrics = [m for m in ACTOR_METRICS if m in w.columns and w[m].notna().any()]  # drop empty columns
    headers = ["Tracker", "Actor", "Marker mean ± std (mm) ↓"] + [header(m) for m in metrics]
    cols = [
        [Cell(str(t), numeric=False) for t in w["tracker"]],
        [Cell(str(a), numeric=False) for a in w["actor"]],
        [Cell(c.text) for c in _mean_std_cells(w)],
    ] + [[Cell(format_value(m, v)) for v in (w[m] if m in w.columns else [math.nan] * len(w))] for m in metrics]
    return Table(headers, _columns(cols))


def interaction_table(rows: pd.DataFrame, with_rank: bool = False) -> Table | None:
    """The interaction metrics (:data:`INTERACTION_METRICS`) of ``rows``: one row per tracker
    (``rows``: the :func:`rank` rows of one sequence, or the :func:`overall` rows, means over
    the sequences, with ``with_rank``), the columns that some tracker has a value in; None when
    none has any. The estimate's interpenetration stands beside the ground truth's."""
    metrics = [m for m in INTERACTION_METRICS if m in rows.columns and rows[m].notna().any()]
    if rows.empty or not metrics or not any(m != "identity_swaps" for m in metrics):
        return None
    headers = (["Rank"] if with_rank else []) + ["Tracker"] + [header(m) for m in metrics]
    cols = ([[Cell(_rank_text(r)) for r in rows["rank"]]] if with_rank else []) + [
        [Cell(str(t), numeric=False) for t in rows["tracker"]]] + [_metric_cells(rows, m) for m in metrics]
    notes = [("Means over each tracker's sequences. " if with_rank else "")
             + "Contact: region pairs (15 body parts per person) whose vertices come within 2 cm, pooled over frames; "
             "@contact: the error over the frames where the ground truth has a contact; GT penetration: the same "
             "interpenetration measure on the ground-truth surfaces (the sequence's own, the same for every tracker; "
             "never in bold)."]
    return Table(headers, _columns(cols), notes)


def part_table(per_part: pd.DataFrame, groups: dict[str, str] | None = None) -> Table | None:
    """The surface error per body part (``per_part.csv`` rows ``surface_mm``): one row per
    tracker (and sequence group), the mean over its sequences and actors per part, in mm; None
    without such rows."""
    from mhhi.skeleton import PARTS

    d = per_part[per_part["metric"] == "surface_mm"] if len(per_part) else per_part
    if d is None or d.empty:
        return None
    d = d.assign(value=pd.to_numeric(d["value"], errors="coerce"))
    d = d.assign(group=[(groups or {}).get(s, "") for s in d["sequence"]])
    w = d.groupby(["tracker", "group", "part"], sort=False)["value"].mean().unstack("part")
    w = w.reset_index().sort_values(["group", "tracker"], kind="mergesort")
    show_group = bool(groups)
    headers = ["Tracker"] + (["Group"] if show_group else []) + [str(p) for p in PARTS]
    rows = []
    for _, r in w.iterrows():
        row = [Cell(str(r["tracker"]), numeric=False)] + ([Cell(str(r["group"]), numeric=False)] if show_group else [])
        row += [Cell(format_value("surface_mean_mm", r[p]) if p in w.columns else DASH) for p in PARTS]
        rows.append(row)
    return Table(headers, rows, ["Mean point-to-surface distance per body part (mm, both directions, the mean "
                                 "over the group's sequences and the actors; a vertex's part: its largest skinning weight)."])


def format_delta(metric: str, v: float) -> str:
    """A signed difference of ``metric``: fractions (IoU) to 5 decimals, mm to 2, seconds to 3."""
    if v is None or not np.isfinite(v):
        return DASH
    unit = METRICS[metric].unit
    digits = {"fraction": 5, "s": 3}.get(unit, 2)
    text = f"{v:+.{digits}f}"
    return text.replace("-", "−") if text.lstrip("+-").strip("0.") else f"{0:.{digits}f}"


def paired_table(result) -> Table:
    """The paired differences of :func:`mhhi.leaderboards.paired.paired_differences`: one row per
    tracker, best pooled difference first; the tracker it is compared with when not the page's
    reference (column "Against"), the pooled difference with its interval, the verdict, the
    paired frames, then each sequence's difference and verdict."""
    t = result.table
    m = result.metric
    pooled = result.pooled()
    seqs = [s for s in result.sequences if (t["sequence"] == s).any()]
    groups = result.groups()
    against = bool((pooled["reference"] != result.reference).any())
    headers = (["Tracker"] + (["Against"] if against else []) + [f"Δ {COLUMN_LABELS.get(m, m)} [95% CI]", "Verdict", "Frames"]
               + [f"{g} (pooled) [95% CI]" for g in groups] + [str(s) for s in seqs])
    rows = []
    for _, r in pooled.iterrows():
        ci = (f" [{format_delta(m, r['ci_low'])}, {format_delta(m, r['ci_high'])}]"
              if np.isfinite(r["ci_low"]) else "")
        row = [Cell(str(r["tracker"]), numeric=False)]
        if against:
            row.append(Cell(str(r["reference"]), numeric=False))
        row += [Cell(format_delta(m, r["delta"]) + ci),
                Cell(str(r["verdict"]), r["verdict"] not in ("tie", DASH), numeric=False),
                Cell(str(int(r["n_frames"])))]
        for g in groups:
            q = t[(t["tracker"] == r["tracker"]) & (t["sequence"] == f"pooled {g}")]
            if q.empty:
                row.append(Cell(DASH))
                continue
            q = q.iloc[0]
            ci = f" [{format_delta(m, q['ci_low'])}, {format_delta(m, q['ci_high'])}]" if np.isfinite(q["ci_low"]) else ""
            row.append(Cell(f"{format_delta(m, q['delta'])}{ci} {q['verdict']}"))
        for s in seqs:
            q = t[(t["tracker"] == r["tracker"]) & (t["sequence"] == s)]
            row.append(Cell(DASH) if q.empty else
                       Cell(f"{format_delta(m, q['delta'].iloc[0])} {q['verdict'].iloc[0]}"))
        rows.append(row)
    unit = METRICS[m].unit
    who = f"{result.reference} (or the tracker under Against)" if against else result.reference
    notes = [f"Δ = tracker − {who}, frame by frame on the frames both have "
             f"({'' if unit == 'fraction' else unit + ', '}{'higher' if METRICS[m].higher_is_better else 'lower'} "
             "is better), averaged per sequence; the pooled Δ is the mean over the sequences. "
             "95% CI: moving-block bootstrap over frames (blocks of ceil(sqrt(n)) frames, 2000 resamples). "
             "better / worse: the interval excludes 0; tie: it does not."
             + (" A group's column pools its sequences the same way." if groups else "")]
    return Table(headers, rows, notes)


def claims_view(rows, groups: list[str]) -> Table:
    """The claims of :func:`mhhi.leaderboards.claims.claims_table`: one row per claim, one column
    per group with the paired difference (alternative − method), its interval and the verdict."""
    by: dict[str, dict[str, object]] = {}
    for r in rows:
        by.setdefault(r.name, {})[r.group] = r
    headers = ["Claim", "Figure", "Method", "Alternative", "Metric"] + [f"{g}: Δ [95% CI] verdict" for g in groups]
    out = []
    for name, per in by.items():
        first = next(iter(per.values()))
        row = [Cell(first.claim, numeric=False), Cell(first.figure or DASH, numeric=False),
               Cell(first.reference, numeric=False), Cell(first.tracker, numeric=False),
               Cell(COLUMN_LABELS.get(first.metric, first.metric), numeric=False)]
        for g in groups:
            r = per.get(g)
            if r is None or not np.isfinite(r.delta):
                row.append(Cell(DASH, numeric=False))
                continue
            ci = f" [{format_delta(r.metric, r.ci_low)}, {format_delta(r.metric, r.ci_high)}]" if np.isfinite(r.ci_low) else ""
            row.append(Cell(f"{format_delta(r.metric, r.delta)}{ci} {r.verdict}", r.verdict == "holds", numeric=False))
        out.append(row)
    notes = ["Δ = alternative − method, frame by frame, averaged per sequence and over the group's sequences; "
             "95% CI: moving-block bootstrap over frames. holds: the interval excludes 0 on the method's side; "
             "tie: it contains 0 (not resolved, no loss); does not hold: it excludes 0 on the alternative's side."]
    return Table(headers, out, notes)


def paper_view(rows: list[dict], tracker: str, paper: dict, resolutions: list[str]) -> Table:
    """The reference tracker's marker error per group beside the paper's."""
    w, h = paper["resolution"]
    res = ", ".join(resolutions) if resolutions else "not recorded"
    out = [[Cell(f"paper ({paper['source']})", numeric=False), Cell(f"{w}x{h}", numeric=False), Cell(str(paper["frames"])),
            Cell(f"{paper['marker_mean_mm']:.2f}"), Cell(f"{paper['marker_std_mm']:.2f}")]]
    for r in rows:
        out.append([Cell(f"{tracker} at {r['group']} ({r['sequences']} sequences)", numeric=False), Cell(res, numeric=False),
                    Cell(str(r.get("frames", 0)) if r.get("frames") else DASH),
                    Cell(f"{r['marker_mean_mm']:.2f}" if np.isfinite(r["marker_mean_mm"]) else DASH),
                    Cell(f"{r['marker_std_mm']:.2f}" if np.isfinite(r["marker_std_mm"]) else DASH)])
    notes = ["Marker mean: mean marker-to-vertex distance, mm (here the mean over the group's sequences, both actors); "
             "std: over all markers and frames (here pooled over the group's sequences). The paper's number is on real "
             "footage with raw PhaseSpace markers (their own error included); ours on synthetic sequences at the "
             "resolution stated."]
    return Table(["Run", "Resolution", "Frames", "Marker mean (mm)", "Marker std (mm)"], out, notes)


def _one_line(text: str, limit: int = 300) -> str:
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 1] + "…"


def failures_table(failures: pd.DataFrame) -> Table | None:
    if failures is None or failures.empty:
        return None
    f = failures.sort_values(["sequence", "tracker"], kind="mergesort")
    rows = [
        [Cell(str(s), numeric=False), Cell(str(t), numeric=False), Cell(_one_line(e), numeric=False)]
        for s, t, e in zip(f["sequence"], f["tracker"], f["error"])
    ]
    return Table(["Sequence", "Tracker", "Error"], rows)


def definitions(primary: str = "marker_mean_mm") -> list[tuple[str, str, str]]:
    """(label, metric name, "unit, lower/higher is better: doc") for every metric."""
    out = []
    for m, info in METRICS.items():
        unit = {"fraction": "fraction 0–1", "s": "seconds"}.get(info.unit, info.unit)
        direction = "higher is better" if info.higher_is_better else "lower is better"
        out.append((COLUMN_LABELS.get(m, m), m, f"{unit}, {direction}: {info.doc}"))
    return out


RANKING_RULE = (
    "Trackers are ranked per sequence by {primary} (pooled over actors); equal values share a rank. "
    "The overall rank is the mean rank over all sequences, a sequence without a result for the "
    "tracker counting as one place behind the last ranked tracker; ties are broken by the mean "
    "{primary}. Overall metric columns are means over the tracker's sequences. "
    "Best value of each column in bold; — = not measured."
)
