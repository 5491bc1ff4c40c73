"""Build the leaderboard of a results folder: ``leaderboard.md``, ``leaderboard.html`` and
``plots/*.png`` under ``out_dir``. Every file is written atomically (temporary sibling +
``os.replace``), so a reader never sees a half-written page."""
from __future__ import annotations

import os

import numpy as np
from pathlib import Path

from mhhi.atomic import atomic_write_bytes, atomic_write_text

from .html import render_html
from .markdown import render_markdown, sequence_order
from .paired import PER_FRAME_METRIC, paired_differences
from .plots import plot_filename, plot_paired, safe_name, sequence_plots, tracker_colors
from .results import load_results_folder

__all__ = ["build_leaderboard"]


def build_leaderboard(results_dir: str | os.PathLike, out_dir: str | os.PathLike, title: str | None = None,
                      primary: str | None = None, reference: str | None = None) -> dict:
    """Write the leaderboard of ``results_dir`` into ``out_dir``, ranked by ``primary`` (a
    metric name; default: the suite's ``rank_by``, else ``marker_mean_mm``).

    ``reference`` (default: the suite's ``reference``, if any) adds a section of paired
    per-frame differences of every other tracker against that one, or against the tracker its
    suite entry names as its ``reference`` (:func:`mhhi.leaderboards.paired.paired_differences`, on
    ``primary``, or one section per metric of the suite's ``paired`` list; pooled also per
    sequence ``group``) and its forest plot.

    Returns ``{"markdown": Path, "html": Path, "plots": [Path, ...], "title": str, "rank_by": str,
    "reference": str | None, "sequences": [...], "trackers": [...], "failures": int}``. Raises ValueError naming the
    file when ``results.csv`` (or another table) is missing or malformed."""
    from mhhi.metrics.registry import metric_info

    folder = load_results_folder(results_dir)
    primary = primary or folder.suite.get("rank_by") or "marker_mean_mm"
    try:
        metric_info(primary)
    except (KeyError, ValueError) as e:
        raise ValueError(f"leaderboard of {results_dir}: cannot rank by {primary!r}: {e}") from None
    title = title or folder.suite.get("name") or "Leaderboard"
    out = Path(out_dir)
    plot_dir = out / "plots"
    plot_dir.mkdir(parents=True, exist_ok=True)
    seqs = sequence_order(folder)
    trackers = sorted(set(folder.results["tracker"]) | set(folder.failures["tracker"]))
    colors = tracker_colors(trackers)
    md_plots: dict[str, dict[str, str]] = {}
    html_plots: dict[str, dict[str, bytes]] = {}
    written = []
    used = set()
    for seq in seqs:
        for kind, (caption, png) in sequence_plots(folder.per_frame, folder.per_marker, folder.per_view, seq, colors).items():
            name = plot_filename(seq, kind)
            i = 2
            while name in used:  # two sequence names that sanitise alike
                name = plot_filename(f"{seq}_{i}", kind)
                i += 1
            used.add(name)
            written.append(atomic_write_bytes(plot_dir / name, png))
            md_plots.setdefault(seq, {})[caption] = f"plots/{name}"
            html_plots.setdefault(seq, {})[caption] = png
    reference = reference or folder.suite.get("reference")
    paired = []
    if reference:
        metrics = list(folder.suite.get("paired") or [primary])
        for metric in metrics:
            if metric not in PER_FRAME_METRIC:
                raise ValueError(f"leaderboard of {results_dir}: paired differences against {reference!r} need a metric "
                                 f"with per-frame values, one of {sorted(PER_FRAME_METRIC)}; got {metric!r}")
        own = {t["name"]: t["reference"] for t in folder.suite.get("trackers", [])
               if isinstance(t, dict) and t.get("reference") and "name" in t}
        groups = {s["name"]: s["group"] for s in folder.suite.get("sequences", [])
                  if isinstance(s, dict) and s.get("group") and "name" in s}
        for metric in metrics:
            try:
                pr = paired_differences(folder.per_frame, reference, metric, references=own, groups=groups)
            except ValueError as e:
                raise ValueError(f"leaderboard of {results_dir}: {e}") from None
            png = plot_paired(pr, colors)
            if png is not None:
                name = f"paired_{safe_name(metric)}.png"  # a metric name may hold '@' (mpjpe_mm@contact)
                written.append(atomic_write_bytes(plot_dir / name, png))
                pr.plot = (f"plots/{name}", png)
            paired.append(pr)
    claims = None
    if folder.suite.get("claims"):
        from .claims import PAPER, claims_table, group_order, paper_rows, sequence_resolutions
        from .tables import claims_view, paper_view

        try:
            rows = claims_table(folder.per_frame, folder.suite)
        except ValueError as e:
            raise ValueError(f"leaderboard of {results_dir}: {e}") from None
        groups = group_order(folder.suite)
        claims = [claims_view(rows, groups)]
        ref = reference or folder.suite["claims"][0]["reference"]
        paper_tracker = next((c["reference"] for c in folder.suite["claims"] if c["metric"].startswith("marker")), ref)
        prows = paper_rows(folder.results, folder.suite, paper_tracker, folder.per_frame)
        if any(np.isfinite(r.get("marker_mean_mm", np.nan)) for r in prows):  # a segmentation suite has no marker errors
            claims.append(paper_view(prows, paper_tracker, PAPER, sequence_resolutions(results_dir, seqs)))
    md = atomic_write_text(out / "leaderboard.md", render_markdown(folder, title=title, primary=primary, plots=md_plots,
                                                                   paired=paired or None, claims=claims))
    html = atomic_write_text(out / "leaderboard.html", render_html(folder, title=title, primary=primary, plots=html_plots,
                                                                   paired=paired or None, claims=claims))
    return {
        "markdown": md,
        "html": html,
        "plots": written,
        "title": title,
        "rank_by": primary,
        "reference": reference,
        "sequences": seqs,
        "trackers": trackers,
        "failures": int(len(folder.failures)),
    }
