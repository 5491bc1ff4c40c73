"""``mhhi score SEQ RUN [--json]``: :func:`mhhi.metrics.score.score_run`, printed as a table or JSON."""
from __future__ import annotations

import argparse
import json
import sys


def run_score(args: argparse.Namespace) -> int:
    from mhhi.run import RunError
    from mhhi.sequence_meta import SequenceError

    from mhhi.metrics.score import score_run

    try:
        score = score_run(args.sequence, args.run)
    except (RunError, SequenceError, ValueError) as exc:
        print(f"mhhi score: {exc}", file=sys.stderr)
        return 2
    if args.json:
        d = score.to_dict()
        if not args.details:
            d = {k: d[k] for k in ("sequence", "tracker", "summary")}
        json.dump(d, sys.stdout, indent=1, allow_nan=True)
        print()
    else:
        print(score.table())
    return 0
