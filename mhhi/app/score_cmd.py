"""``mhhi score SEQ RUN [--json] [--gt-from HIDDEN_DIR]``: :func:`mhhi.run_validate.validate_run`
(every problem, exit 2), then :func:`mhhi.metrics.score.score_run` printed as a table or JSON; a
sequence whose ground truth is stored apart is scored with it read from ``--gt-from`` (a release's
hidden part, :func:`mhhi.benchmark.release.resolve_gt_root`). ``mhhi check-run RUN [--sequence SEQ]
[--deep]``: the validator alone."""
from __future__ import annotations

import argparse
import json
import sys
import warnings


def run_score(args: argparse.Namespace) -> int:
    from mhhi.run import RunError
    from mhhi.run_validate import RunSequenceWarning, validate_run
    from mhhi.sequence import Sequence
    from mhhi.sequence_meta import SequenceError

    from mhhi.metrics.score import score_run

    gt_from = getattr(args, "gt_from", None)
    try:
        if gt_from is not None:
            from mhhi.benchmark.release import resolve_gt_root

            seq = Sequence.open(args.sequence, gt_root=resolve_gt_root(gt_from, args.sequence))
        else:
            seq = Sequence.open(args.sequence)
    except (SequenceError, ValueError) as exc:  # ReleaseError is a ValueError
        print(f"mhhi score: {exc}", file=sys.stderr)
        return 2
    if seq.meta.has_ground_truth and not seq.has_ground_truth:  # stored apart and not given: say where it is
        try:
            seq.gt  # noqa: B018 - raises, naming gt-apart.json and --gt-from
        except SequenceError as exc:
            print(f"mhhi score: {exc}", file=sys.stderr)
            return 2
    problems = validate_run(args.run, seq)
    for p in problems:
        if p.severity == "warning":
            print(f"mhhi score: warning: {p.message}", file=sys.stderr)
    errors = [p for p in problems if p.severity == "error"]
    if errors:
        for p in errors:
            print(f"mhhi score: {p.message}", file=sys.stderr)
        return 2
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RunSequenceWarning)  # printed above
            score = score_run(seq, args.run)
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


def run_check_run(args: argparse.Namespace) -> int:
    """Print every problem of a run folder (``error: ...`` / ``warning: ...``) and a verdict.
    Exit 0 when valid (warnings allowed), 1 with errors (as ``mhhi inspect``), 2 when the
    ``--sequence`` folder is not a sequence."""
    from mhhi.run_validate import validate_run
    from mhhi.sequence import Sequence
    from mhhi.sequence_meta import SequenceError

    seq = None
    if args.sequence is not None:
        try:
            seq = Sequence.open(args.sequence)
        except SequenceError as exc:
            print(f"mhhi check-run: {exc}", file=sys.stderr)
            return 2
    problems = validate_run(args.run, seq, deep=args.deep)
    for p in problems:
        print(p)
    n_err = sum(p.severity == "error" for p in problems)
    n_warn = len(problems) - n_err
    against = f" against {args.sequence}" if seq is not None else " (format only; --sequence SEQ also checks it belongs to SEQ)"
    verdict = "valid" if not n_err else f"invalid: {n_err} error(s)"
    print(f"{args.run}: {verdict}{f', {n_warn} warning(s)' if n_warn else ''}{against}")
    return 1 if n_err else 0
