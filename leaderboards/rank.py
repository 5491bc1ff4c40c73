"""Ranking trackers per sequence and overall.

Direction (lower or higher is better) comes from :data:`mhhi.metrics.registry.METRICS`. Only
rows with ``actor == "all"`` (pooled over actors) are ranked.

Per sequence, trackers are ordered by the primary metric; equal values share a rank
("competition" ranking: 1, 1, 3). A tracker that has results on a sequence but no primary
value there (NaN or absent) is listed last with no rank.

Overall, each tracker's score is its mean rank over all sequences of the table; on a
sequence where it has no primary value (it failed, or was not run) it counts as
``1 + number of ranked trackers`` there (worse than every ranked tracker). Equal mean ranks
are broken by the mean primary value over the sequences the tracker was ranked on; trackers
equal on both share the overall rank.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mhhi.metrics.registry import METRICS, PAIR, metric_info

from .results import validate_results

__all__ = ["KEY_METRICS", "rank", "overall", "wide"]

#: Metrics shown as columns of the overall ranking (means over sequences).
KEY_METRICS = [
    "marker_mean_mm",
    "surface_mean_mm",
    "silhouette_iou",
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

_EPS = 1e-9


def wide(results: pd.DataFrame, actor: str = PAIR) -> pd.DataFrame:
    """Rows of ``actor`` as one row per (sequence, tracker), one column per metric."""
    r = results[results["actor"] == actor]
    if r.empty:
        return pd.DataFrame(columns=["sequence", "tracker"])
    w = r.pivot_table(index=["sequence", "tracker"], columns="metric", values="value", aggfunc="first", dropna=False)
    w.columns.name = None
    return w.reset_index()


def _competition_rank(values: np.ndarray, higher_is_better: bool) -> np.ndarray:
    """Rank 1 = best; equal values (within 1e-9) share the smallest rank; NaN -> NaN."""
    v = np.asarray(values, float)
    key = -v if higher_is_better else v
    out = np.full(len(v), np.nan)
    ok = np.isfinite(key)
    for i in np.flatnonzero(ok):
        out[i] = 1 + int(np.sum(key[ok] < key[i] - _EPS))
    return out


def rank(results: pd.DataFrame, primary: str = "marker_mean_mm") -> pd.DataFrame:
    """Per-sequence ranking by ``primary`` (actor ``"all"``).

    Returns one row per (sequence, tracker): ``sequence, rank, tracker, <primary>`` and
    then every other metric of the table as a column (NaN where absent), sorted by sequence
    (as first seen in ``results``) then rank then tracker. ``rank`` is a float column
    (NaN for a tracker without a primary value)."""
    info = metric_info(primary)
    results = validate_results(results, "results table")
    w = wide(results)
    seq_order = list(dict.fromkeys(results["sequence"]))
    metrics = [m for m in METRICS if m in w.columns and m != primary]
    cols = ["sequence", "rank", "tracker", primary] + metrics
    if w.empty:
        return pd.DataFrame(columns=cols)
    if primary not in w.columns:
        w[primary] = np.nan
    parts = []
    for seq in seq_order:
        g = w[w["sequence"] == seq].copy()
        if g.empty:
            continue
        g["rank"] = _competition_rank(g[primary].to_numpy(), info.higher_is_better)
        g["_k"] = g["rank"].fillna(math.inf)
        g = g.sort_values(["_k", "tracker"], kind="mergesort").drop(columns="_k")
        parts.append(g)
    out = pd.concat(parts, ignore_index=True)
    return out[cols]


def overall(results: pd.DataFrame, primary: str = "marker_mean_mm", metrics: list[str] | None = None) -> pd.DataFrame:
    """Overall ranking across sequences (see the module docstring for the rule).

    Columns: ``rank, tracker, mean_rank, sequences`` (number of sequences the tracker was
    ranked on), ``of`` (number of sequences in the table), then ``metrics`` (default
    :data:`KEY_METRICS`, the primary metric first) as the mean over the tracker's sequences
    of the actor-``"all"`` values (NaN where it has none)."""
    info = metric_info(primary)
    per_seq = rank(results, primary)
    metrics = list(metrics) if metrics is not None else list(KEY_METRICS)
    metrics = [primary] + [m for m in metrics if m != primary]
    for m in metrics:
        metric_info(m)
    cols = ["rank", "tracker", "mean_rank", "sequences", "of"] + metrics
    if per_seq.empty:
        return pd.DataFrame(columns=cols)
    seqs = list(dict.fromkeys(per_seq["sequence"]))
    trackers = sorted(set(per_seq["tracker"]))
    penalty = {s: 1 + int(per_seq.loc[per_seq["sequence"] == s, "rank"].notna().sum()) for s in seqs}
    rows = []
    for t in trackers:
        g = per_seq[per_seq["tracker"] == t]
        ranks = {s: r for s, r in zip(g["sequence"], g["rank"]) if np.isfinite(r)}
        mean_rank = float(np.mean([ranks.get(s, penalty[s]) for s in seqs]))
        row = {"tracker": t, "mean_rank": mean_rank, "sequences": len(ranks), "of": len(seqs)}
        ranked = g[g["rank"].notna()]
        for m in metrics:
            src = ranked if m == primary else g
            vals = src[m].to_numpy(float) if m in src.columns else np.array([])
            vals = vals[np.isfinite(vals)]
            row[m] = float(vals.mean()) if len(vals) else math.nan
        rows.append(row)
    df = pd.DataFrame(rows)
    sign = -1.0 if info.higher_is_better else 1.0
    k1 = np.round(df["mean_rank"].to_numpy(float), 9)
    k2 = np.round(sign * df[primary].to_numpy(float), 9)
    k2 = np.where(np.isfinite(k2), k2, math.inf)
    order = np.lexsort((df["tracker"].to_numpy(), k2, k1))
    df = df.iloc[order].reset_index(drop=True)
    k1, k2 = k1[order], k2[order]
    ranks = []
    for i in range(len(df)):
        if i and k1[i] == k1[i - 1] and k2[i] == k2[i - 1]:
            ranks.append(ranks[-1])
        else:
            ranks.append(i + 1)
    df["rank"] = ranks
    return df[cols]
