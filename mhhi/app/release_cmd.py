"""``mhhi release SUITE --out DIR [--version V] [--hidden]``: :func:`mhhi.benchmark.release.write_release`;
``mhhi release --verify DIR``: :func:`mhhi.benchmark.release.verify_release`, every problem printed
(exit 1 if any); and the check of ``mhhi bench SUITE --release DIR`` before its jobs run."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _describe(folder: Path) -> str:
    """``release 'V' of suite 'S': N sequence(s), M files`` over the parts of a release folder."""
    from mhhi.benchmark.release import read_manifest, release_parts

    parts = [read_manifest(p) for p in release_parts(folder)]
    n_files = sum(len(m.get("files", {})) + sum(len(s.get("files", {})) for s in m.get("sequences", {}).values())
                  for m in parts)
    m = parts[0]
    names = "/".join(str(p.get("part")) for p in parts)
    return (f"release {m.get('release')!r} of suite {m.get('suite')!r} ({names}): "
            f"{len(m.get('sequences', {}))} sequence(s), {n_files} files")


def run_release(args: argparse.Namespace) -> int:
    from mhhi.benchmark.release import HIDDEN_DIR, PUBLIC_DIR, ReleaseError, verify_release, write_release
    from mhhi.benchmark.suite import SuiteError
    from mhhi.sequence_meta import SequenceError

    if args.verify is not None:
        if args.suite or args.out or args.hidden:
            print("mhhi release: --verify DIR takes no SUITE, --out or --hidden", file=sys.stderr)
            return 2
        try:
            problems = verify_release(args.verify, progress=True)
            what = _describe(Path(args.verify))
        except ReleaseError as exc:
            print(f"mhhi release: {exc}", file=sys.stderr)
            return 2
        for p in problems:
            print(f"error: {p}")
        if problems:
            print(f"{args.verify}: does NOT verify: {len(problems)} problem(s) ({what})")
            return 1
        print(f"{args.verify}: verified: {what}, every file as its manifest lists")
        return 0
    if not args.suite or not args.out:
        print("mhhi release: SUITE and --out DIR are required (or --verify DIR)", file=sys.stderr)
        return 2
    try:
        res = write_release(args.suite, args.out, version=args.release_version, hidden=args.hidden,
                            sequences_dir=args.sequences, workers=args.workers, scheduler=args.scheduler, progress=True)
    except (ReleaseError, SuiteError, SequenceError, ValueError) as exc:
        print(f"mhhi release: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    print(f"mhhi release: {out}: {_describe(out)}, {res.n_bytes / 1e6:.1f} MB; written and verified")
    if args.hidden:
        print(f"  give out {out / PUBLIC_DIR} (no ground truth; first poses for `mhhi track --init` in "
              f"{out / PUBLIC_DIR / 'first_poses'}), keep {out / HIDDEN_DIR}")
        print(f"  score a submitted run: mhhi score {out / PUBLIC_DIR / 'sequences'}/<name> RUN --gt-from {out / HIDDEN_DIR}")
    else:
        print(f"  benchmark it: mhhi bench {res.suite_file} --out RESULTS   (verifies the release first)")
    print(f"  check it later: mhhi release --verify {out}")
    return 0


def check_bench_release(args: argparse.Namespace) -> int:
    """``mhhi bench SUITE --release DIR``: 0 when ``DIR`` verifies (or the suite lives in it, so that
    the runner verifies it anyway), else 2 with one error naming the file."""
    from mhhi.benchmark.release import ReleaseError, suite_releases, verify_release
    from mhhi.benchmark.suite import SuiteError, load_suite

    try:
        suite = load_suite(args.suite)
        if Path(args.release).resolve() in suite_releases(suite):
            return 0
        problems = verify_release(args.release, progress=True)
    except (ReleaseError, SuiteError) as exc:
        print(f"mhhi bench: {exc}", file=sys.stderr)
        return 2
    if problems:
        more = f" (and {len(problems) - 1} more; run `mhhi release --verify {args.release}`)" if len(problems) > 1 else ""
        print(f"mhhi bench: release {args.release} does not verify: {problems[0]}{more}", file=sys.stderr)
        return 2
    return 0
