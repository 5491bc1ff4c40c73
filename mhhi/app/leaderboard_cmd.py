"""``mhhi leaderboard [build|check|baseline] RESULTS``: build the pages, gate on the baseline,
or rewrite the baseline from RESULTS."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

#: What the CI baseline gates: these metrics, for each actor and for the pair ("all").
GATED_METRICS = ("marker_mean_mm", "marker_std_mm", "marker_max_mm", "mpjpe_mm", "pa_mpjpe_mm", "pck100", "pcp",
                 "iou", "boundary_f", "identity_swaps", "penetration_max_mm")


def run_leaderboard(args: argparse.Namespace) -> int:
    from mhhi.leaderboards.build import build_leaderboard
    from mhhi.leaderboards.gate import check, write_baseline
    from mhhi.leaderboards.results import load_results_folder

    try:
        if args.action == "build":
            out = Path(args.out) if args.out else Path(args.results) / "leaderboard"
            info = build_leaderboard(args.results, out, title=args.title, primary=getattr(args, "rank_by", None),
                                     reference=getattr(args, "reference", None))
            print(f"mhhi leaderboard: {info['html']} (and {info['markdown']}): "
                  f"{len(info['trackers'])} tracker(s) on {len(info['sequences'])} sequence(s), ranked by {info['rank_by']}"
                  + (f", paired differences against {info['reference']}" if info["reference"] else ""))
            return 0
        if args.action == "check":
            from mhhi.leaderboards.gate import read_baseline

            base = read_baseline(args.baseline)
            res = load_results_folder(args.results).results
            report = check(res, base, suite=base.get("suite"), gated_metrics_only=True)
            print(report.text(), end="")
            return 0 if report.ok else 1
        folder = load_results_folder(args.results)
        base = write_baseline(folder.results, args.baseline, metrics=GATED_METRICS,
                              suite=(folder.suite or {}).get("name"))
        print(f"mhhi leaderboard: wrote {len(base['entries'])} baseline entries to {args.baseline}")
        return 0
    except (OSError, ValueError) as exc:
        print(f"mhhi leaderboard: {exc}", file=sys.stderr)
        return 2
