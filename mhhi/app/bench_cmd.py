"""``mhhi bench SUITE --out DIR``: :func:`mhhi.benchmark.runner.run_suite` with a one-screen report."""
from __future__ import annotations

import argparse
import sys


def run_bench(args: argparse.Namespace) -> int:
    from mhhi.sequence_meta import SequenceError

    from mhhi.benchmark.runner import run_suite
    from mhhi.benchmark.suite import SuiteError

    try:
        if args.scheduler:
            from mhhi.executor import require_dask

            require_dask(args.scheduler)
        res = run_suite(args.suite, args.out, workers=args.workers, scheduler=args.scheduler, sequences_dir=args.sequences)
    except (SuiteError, SequenceError, ValueError) as exc:
        print(f"mhhi bench: {exc}", file=sys.stderr)
        return 2
    print(f"mhhi bench: {res.out}: {res.ran} job(s) run, {res.skipped} already done, {len(res.failures)} failed, "
          f"{res.seconds:.1f} s; results in {res.out / 'results.csv'}")
    for seq, trk, err in res.failures:
        print(f"  FAILED {seq} / {trk}: {err}", file=sys.stderr)
    return 1 if res.failures else 0
