"""Paired differences of trackers against a reference tracker, frame by frame, with
block-bootstrap confidence intervals: :func:`paired_differences`.

An ablation is usually a small change of one tracker, so its effect can be far smaller than
the spread of the metric over frames and sequences: a leaderboard's means alone cannot say
whether 0.8624 against 0.8625 is a difference. Comparing on the *same* frames removes that
spread. For a metric with per-frame values (``per_frame.csv``: its pair rows ``actor ==
"all"``, or where it has none, the mean over the actors) and a reference tracker ``R``, for every other tracker ``T`` and every sequence ``s`` on which
both have per-frame values:

    d_s(t) = x_T(s, t) - x_R(s, t)        for the frames t both have
    Delta_s = mean_t d_s(t)
    Delta   = mean_s Delta_s              (pooled: the mean over sequences, as the overall table)

**Interval.** A 95 % percentile interval from a moving-block bootstrap over frames (frames
next to each other are correlated, so single frames are not independent draws): per sequence,
``ceil(n_s / L)`` blocks of ``L = ceil(sqrt(n_s))`` consecutive frames are drawn with
replacement and cut to ``n_s`` frames; the pooled interval resamples every sequence
independently and averages. ``n_boot`` resamples from ``np.random.default_rng(seed)``. The
interval covers the frame-to-frame variation *and* a tracker's own randomness (an
importance-sampling prior draws new samples on every frame), so two runs of one tracker with
different seeds should come out ``tie``: the segmentation suite carries such rows as a check.

A tracker can name its own reference (``references``; a suite's ``[[trackers]] reference``):
an ablation run from noisy previous poses is compared with the full model run from the same
noisy poses, not with the full model from exact ones.

**Verdict.** ``better`` / ``worse`` (than the reference, in the metric's better direction)
when the interval excludes 0, else ``tie``; ``—`` (:data:`mhhi.leaderboards.results.DASH`) with fewer
than two paired frames.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mhhi.metrics.registry import METRICS, PAIR

from .results import DASH

__all__ = ["PER_FRAME_METRIC", "PairedResult", "paired_differences", "block_bootstrap_means"]

#: results metric -> the per-frame metric it is the mean of (``per_frame.csv``)
PER_FRAME_METRIC = {"marker_mean_mm": "marker_mm", "mpjpe_mm": "mpjpe_mm", "iou": "iou", "surface_mean_mm": "surface_mm",
                    "iou_band": "iou_band", "iou_contact": "iou_contact"}


@dataclass
class PairedResult:
    """``table``: one row per (tracker, sequence) and per tracker with ``sequence == "pooled"``;
    columns ``tracker, reference`` (the tracker it is compared with), ``sequence, n_frames,
    reference_mean, tracker_mean, delta, ci_low, ci_high, verdict``. ``metric`` is the results
    metric, ``per_frame_metric`` the per-frame one, ``sequences`` the reference's sequences in
    order."""

    reference: str
    metric: str
    per_frame_metric: str
    table: pd.DataFrame
    sequences: list[str]
    #: (relative path, PNG bytes) of its forest plot, set by the leaderboard builder
    plot: tuple[str, bytes] | None = None

    def groups(self) -> list[str]:
        """The group labels with pooled rows (``sequence == "pooled <group>"``), in order."""
        return [s[len("pooled "):] for s in dict.fromkeys(self.table["sequence"]) if str(s).startswith("pooled ")]

    def pooled(self) -> pd.DataFrame:
        """The pooled rows, best difference first (ties by tracker name)."""
        p = self.table[self.table["sequence"] == "pooled"]
        sign = -1.0 if METRICS[self.metric].higher_is_better else 1.0
        order = np.lexsort((p["tracker"].to_numpy(str), sign * p["delta"].to_numpy(float)))
        return p.iloc[order]


def block_bootstrap_means(d: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """(n_boot,) means of moving-block bootstrap resamples of the series ``d`` (blocks of
    ``ceil(sqrt(n))`` consecutive values, cut to ``n`` values; see the module docstring)."""
    d = np.asarray(d, np.float64)
    n = d.size
    L = max(1, math.ceil(math.sqrt(n)))
    k = math.ceil(n / L)
    starts = rng.integers(0, n - L + 1, size=(n_boot, k))
    idx = (starts[:, :, None] + np.arange(L)).reshape(n_boot, k * L)[:, :n]
    return d[idx].mean(axis=1)


def _verdict(lo: float, hi: float, higher_is_better: bool) -> str:
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return DASH
    if lo > 0 or hi < 0:
        return "better" if (lo > 0) == higher_is_better else "worse"
    return "tie"


def paired_differences(per_frame: pd.DataFrame, reference: str, metric: str = "iou", *,
                       references: dict[str, str] | None = None, groups: dict[str, str] | None = None,
                       n_boot: int = 2000, seed: int = 0, level: float = 0.95) -> PairedResult:
    """Paired per-frame differences of every tracker against ``reference`` (module docstring).

    per_frame : the ``per_frame.csv`` table (``sequence, tracker, actor, frame, metric, value``)
    reference : the tracker every other one is compared with
    metric : a results metric with per-frame values (:data:`PER_FRAME_METRIC`)
    references : tracker -> its own reference instead (an ablation run under a changed
        condition against the full model under the same condition)
    groups : sequence -> group label; each group also gets pooled rows over its sequences
        (``sequence == "pooled <group>"``, pooled and resampled like the overall row)
    Pooled rows average the sequences with at least two paired frames (a single frame has no
    spread to resample; its own row shows its difference without an interval).
    Raises ValueError naming the metric or the reference when there is nothing to compare."""
    if metric not in PER_FRAME_METRIC:
        raise ValueError(f"paired differences: metric {metric!r} has no per-frame values; "
                         f"one of {sorted(PER_FRAME_METRIC)}")
    pfm = PER_FRAME_METRIC[metric]
    hib = METRICS[metric].higher_is_better
    d = per_frame[per_frame["metric"] == pfm]
    d = d[np.isfinite(d["value"].astype(float))]
    if (d["actor"] == PAIR).any():
        d = d[d["actor"] == PAIR]
    else:  # per-actor rows only (marker_mm): the pair's value is the mean over the actors
        d = d.groupby(["sequence", "tracker", "frame"], as_index=False, sort=False)["value"].mean()
    if reference not in set(d["tracker"]):
        raise ValueError(f"paired differences: the reference tracker {reference!r} has no per-frame "
                         f"{pfm!r} values (trackers with some: {sorted(set(d['tracker']))})")
    references = dict(references or {})
    for trk, ref in references.items():
        if trk in set(d["tracker"]) and ref not in set(d["tracker"]):
            raise ValueError(f"paired differences: tracker {trk!r}'s reference {ref!r} has no per-frame {pfm!r} values")
    wide = d.pivot_table(index=["sequence", "frame"], columns="tracker", values="value", aggfunc="mean")
    sequences = list(dict.fromkeys(d.loc[d["tracker"] == reference, "sequence"]))
    alpha = (1.0 - level) / 2.0
    rng = np.random.default_rng(seed)
    rows = []
    for trk in wide.columns:
        ref = references.get(trk, reference)
        if trk == ref:
            continue
        boots, deltas, n_tot, ref_means, trk_means, done = [], [], 0, [], [], []
        for seq in sequences:
            if seq not in wide.index.get_level_values(0):
                continue
            pair = wide.loc[seq, [ref, trk]].dropna()
            if pair.empty:
                continue
            diff = (pair[trk] - pair[ref]).to_numpy()
            n = diff.size
            if n >= 2:
                b = block_bootstrap_means(diff, n_boot, rng)
                lo, hi = np.quantile(b, [alpha, 1 - alpha])
                boots.append(b)
            else:
                lo = hi = math.nan
            deltas.append(diff.mean())
            ref_means.append(pair[ref].mean())
            trk_means.append(pair[trk].mean())
            n_tot += n
            done.append((seq, n, b if n >= 2 else None))
            rows.append((trk, ref, seq, n, ref_means[-1], trk_means[-1], deltas[-1], lo, hi, _verdict(lo, hi, hib)))
        if not deltas:
            continue
        # a sequence with a single paired frame has no interval of its own and would enter the
        # pooled one without its spread: the pooled rows take the sequences with two or more frames
        pooled = [i for i, (_, n, _) in enumerate(done) if n >= 2]
        pools = [("pooled", pooled)]
        for g in dict.fromkeys((groups or {}).values()):
            pools.append((f"pooled {g}", [i for i in pooled if (groups or {}).get(done[i][0]) == g]))
        for label, idx in pools:
            if not idx:
                continue
            bs = [done[i][2] for i in idx]
            if all(b is not None for b in bs):
                lo, hi = np.quantile(np.mean(bs, axis=0), [alpha, 1 - alpha])
            else:
                lo = hi = math.nan
            rows.append((trk, ref, label, int(sum(done[i][1] for i in idx)), float(np.mean([ref_means[i] for i in idx])),
                         float(np.mean([trk_means[i] for i in idx])), float(np.mean([deltas[i] for i in idx])),
                         lo, hi, _verdict(lo, hi, hib)))
    table = pd.DataFrame(rows, columns=["tracker", "reference", "sequence", "n_frames", "reference_mean", "tracker_mean", "delta",
                                        "ci_low", "ci_high", "verdict"])
    return PairedResult(reference, metric, pfm, table, sequences)
