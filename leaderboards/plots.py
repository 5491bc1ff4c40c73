"""Leaderboard plots as PNG bytes (matplotlib Agg, no pyplot state).

Deterministic: fixed figure size and dpi, fixed colours per tracker (sorted names), and no
``Software``/date metadata in the PNG, so the same tables give byte-identical files.
Each function returns ``None`` when there is no data for the plot.
"""
from __future__ import annotations

import io
import math
import re

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mhhi.metrics.registry import PAIR

__all__ = ["tracker_colors", "frames_yscale", "plot_frames", "plot_markers", "plot_views", "plot_paired", "sequence_plots",
           "plot_filename", "safe_name", "DPI"]

DPI = 100
_WIDTH = 10.0
# tab10, then the light tab20 shades and four dark hues: 24 distinct colours before they repeat
_PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22",
            "#aec7e8", "#ff9896", "#98df8a", "#ffbb78", "#c5b0d5", "#c49c94", "#f7b6d2", "#9edae5", "#c7c7c7", "#dbdb8d",
            "#525252", "#393b79", "#637939", "#843c39"]
_STYLES = ["-", "--", ":", "-."]


def tracker_colors(trackers) -> dict[str, str]:
    """A fixed colour per tracker (by sorted name), the same in every plot; distinct for up to
    24 trackers."""
    return {t: _PALETTE[i % len(_PALETTE)] for i, t in enumerate(sorted(set(map(str, trackers))))}


def _png(fig: Figure) -> bytes:
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def _select(df: pd.DataFrame, sequence: str, metric: str) -> pd.DataFrame:
    if df is None or df.empty:
        return pd.DataFrame(columns=[] if df is None else df.columns)
    d = df[(df["sequence"] == sequence) & (df["metric"] == metric)]
    return d[np.isfinite(d["value"].to_numpy(float))]


def _actors(d: pd.DataFrame) -> list[str]:
    """Pooled rows when there are any, else one panel per actor."""
    actors = sorted(set(d["actor"]))
    return [PAIR] if PAIR in actors else actors


def _new_figure(height: float) -> Figure:
    fig = Figure(figsize=(_WIDTH, height), dpi=DPI, layout="constrained")
    return fig


def frames_yscale(values) -> str:
    """``"symlog"`` when the largest per-frame error is over 20 times the median of the positive
    ones (a baseline that drifts by metres next to trackers within centimetres: on a linear axis
    the trackers' lines lie flat on zero), else ``"linear"``."""
    v = np.asarray(values, np.float64)
    v = v[np.isfinite(v)]
    pos = v[v > 0]
    return "symlog" if len(pos) and v.max() > 20.0 * np.median(pos) else "linear"


def plot_frames(per_frame: pd.DataFrame, sequence: str, colors: dict[str, str] | None = None,
                metric: str = "marker_mm", ylabel: str = "mean marker error (mm)") -> bytes | None:
    """Per-frame error over frames, one line per tracker (per actor when not pooled)."""
    d = _select(per_frame, sequence, metric)
    if d.empty:
        return None
    colors = colors or tracker_colors(d["tracker"])
    actors = _actors(d)
    fig = _new_figure(4.0)
    ax = fig.add_subplot()
    for t in sorted(set(d["tracker"])):
        for j, a in enumerate(actors):
            g = d[(d["tracker"] == t) & (d["actor"] == a)].sort_values("frame")
            if g.empty:
                continue
            label = t if a == PAIR else f"{t} ({a})"
            ax.plot(g["frame"].to_numpy(float), g["value"].to_numpy(float), _STYLES[j % len(_STYLES)],
                    color=colors.get(t, "#000000"), lw=1.4, label=label)
    scale = frames_yscale(d["value"])
    ax.set_title(f"{sequence}: {ylabel.split(' (')[0]} over frames" + (" (log scale above 1)" if scale == "symlog" else ""))
    ax.set_xlabel("frame")
    ax.set_ylabel(ylabel)
    if scale == "symlog":
        ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    return _png(fig)


def _grouped_bars(d: pd.DataFrame, key: str, sequence: str, title: str, ylabel: str,
                  colors: dict[str, str] | None, ylim: tuple[float, float] | None = None) -> bytes | None:
    if d.empty:
        return None
    colors = colors or tracker_colors(d["tracker"])
    actors = _actors(d)
    trackers = sorted(set(d["tracker"]))
    fig = _new_figure(1.0 + 3.0 * len(actors))
    axes = fig.subplots(len(actors), 1, squeeze=False)[:, 0]
    for ax, a in zip(axes, actors):
        da = d[d["actor"] == a]
        cats = list(dict.fromkeys(da[key]))  # order as in the table
        x = np.arange(len(cats))
        width = 0.8 / len(trackers)
        for i, t in enumerate(trackers):
            g = da[da["tracker"] == t].groupby(key)["value"].mean()
            vals = np.array([g.get(c, np.nan) for c in cats], float)
            ax.bar(x - 0.4 + width * (i + 0.5), vals, width, color=colors.get(t, "#000000"), label=t)
        ax.set_xticks(x)
        ax.set_xticklabels([str(c) for c in cats], rotation=90 if len(cats) > 8 else 0, fontsize=7 if len(cats) > 20 else 9)
        ax.set_xlim(-0.6, len(cats) - 0.4)
        ax.set_ylabel(ylabel)
        if ylim:
            ax.set_ylim(*ylim)
        ax.grid(True, axis="y", alpha=0.3)
        ax.set_title(title if a == PAIR else f"{title}, actor {a}")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    return _png(fig)


def plot_markers(per_marker: pd.DataFrame, sequence: str, colors: dict[str, str] | None = None) -> bytes | None:
    """Mean error per marker, grouped bars per tracker (one panel per actor when not pooled)."""
    d = _select(per_marker, sequence, "marker_mean_mm")
    return _grouped_bars(d, "marker", sequence, f"{sequence}: mean error per marker", "error (mm)", colors)


def plot_views(per_view: pd.DataFrame, sequence: str, colors: dict[str, str] | None = None) -> bytes | None:
    """IoU per camera view, grouped bars per tracker."""
    d = _select(per_view, sequence, "iou")
    return _grouped_bars(d, "view", sequence, f"{sequence}: person IoU per view", "IoU", colors, ylim=(0.0, 1.05))


def safe_name(text: str, default: str = "plot") -> str:
    """``text`` as a portable file-name part: runs of characters other than letters, digits,
    ``.``, ``_`` and ``-`` (a metric's ``@``, spaces, slashes) become one ``_``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(text)).strip("._") or default


def plot_filename(sequence: str, kind: str) -> str:
    """File name of a plot: the sequence name made safe, then the kind (made safe too)."""
    return f"{safe_name(sequence, 'sequence')}_{safe_name(kind)}.png"


def sequence_plots(per_frame, per_marker, per_view, sequence: str, colors: dict[str, str] | None = None) -> dict[str, tuple[str, bytes]]:
    """kind -> (caption, PNG bytes) for the plots of one sequence that have data."""
    out = {}
    for kind, caption, png in (
        ("frames", f"{sequence}: marker error over frames", plot_frames(per_frame, sequence, colors)),
        ("markers", f"{sequence}: error per marker", plot_markers(per_marker, sequence, colors)),
        ("views", f"{sequence}: IoU per view", plot_views(per_view, sequence, colors)),
    ):
        if png is not None:
            out[kind] = (caption, png)
    return out


def plot_paired(result, colors: dict[str, str] | None = None) -> bytes | None:
    """Forest plot of :func:`mhhi.leaderboards.paired.paired_differences`: per tracker its pooled
    difference from the reference (dot) and 95 % interval (bar), a line at 0, the better side
    marked. The axis is symmetric-logarithmic when the largest difference is over 20 times the
    median one (a baseline far off next to ablations within a fraction of a millimetre)."""
    from mhhi.metrics.registry import METRICS

    from .tables import COLUMN_LABELS

    p = result.pooled()
    if p.empty:
        return None
    hib = METRICS[result.metric].higher_is_better
    colors = colors or tracker_colors(p["tracker"])
    fig = _new_figure(1.2 + 0.32 * len(p))
    ax = fig.subplots()
    y = np.arange(len(p))[::-1]
    lo = p["ci_low"].to_numpy(float)
    hi = p["ci_high"].to_numpy(float)
    d = p["delta"].to_numpy(float)
    for yi, di, l, h, trk, v in zip(y, d, lo, hi, p["tracker"], p["verdict"]):
        c = colors.get(trk, "#000000")
        if np.isfinite(l) and np.isfinite(h):
            ax.plot([l, h], [yi, yi], color=c, lw=2.5, solid_capstyle="butt")
        ax.plot([di], [yi], "o", color=c, mfc=c if v != "tie" else "white", ms=6)
    ax.axvline(0.0, color="#444444", lw=1)
    ax.set_yticks(y)
    ax.set_yticklabels([f"{trk}{'' if ref == result.reference else f' − {ref}'} ({v})"
                        for trk, ref, v in zip(p["tracker"], p["reference"], p["verdict"])], fontsize=8)
    mag = np.abs(np.concatenate([d, lo, hi]))
    mag = mag[np.isfinite(mag) & (mag > 0)]
    if len(mag) and mag.max() > 20.0 * np.median(mag):
        lin = float(np.median(mag))
        ax.set_xscale("symlog", linthresh=lin)
        decades = 10.0 ** np.arange(math.floor(math.log10(lin)) + 1, math.ceil(math.log10(mag.max())) + 1)
        lo_all, hi_all = np.nanmin(np.concatenate([d, lo])), np.nanmax(np.concatenate([d, hi]))
        ticks = [-x for x in decades[::-1] if -x >= lo_all * 1.5] + [0.0] + [x for x in decades if x <= hi_all * 1.5]
        ax.set_xticks(ticks)
        ax.set_xticklabels([f"{v:g}".replace("-", "−") for v in ticks], fontsize=8)
    unit = METRICS[result.metric].unit
    label = COLUMN_LABELS.get(result.metric, result.metric)
    side = "right" if hib else "left"
    ax.set_xlabel(f"Δ {label} against {result.reference}"
                  f"{'' if unit in ('fraction', 's') else f' ({unit})'}; better to the {side}")
    ax.grid(True, axis="x", alpha=0.3)
    ax.set_title(f"Paired differences against {result.reference}: pooled Δ and 95% interval\n"
                 "(filled: the interval excludes 0)", fontsize=10)
    return _png(fig)
