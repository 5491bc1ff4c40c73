"""``mhhi track``: parse the command line's tracker options and call :func:`mhhi.tracker.driver.track_sequence`."""
from __future__ import annotations

import argparse
import json
import sys


def parse_params(items: list[str] | None) -> dict:
    """``["sigma_deg=5", "labels=false"]`` -> {"sigma_deg": 5, "labels": False}: each value is
    read as JSON when it parses, else kept as a string. ValueError names a bad item."""
    out = {}
    for it in items or []:
        if "=" not in it:
            raise ValueError(f"--param {it!r}: expected KEY=VALUE")
        k, v = it.split("=", 1)
        try:
            out[k.strip()] = json.loads(v)
        except json.JSONDecodeError:
            out[k.strip()] = v
    return out


def run_track(args: argparse.Namespace) -> int:
    from mhhi.run import RunError
    from mhhi.sequence_meta import SequenceError

    from mhhi.tracker.driver import track_sequence
    from mhhi.tracker.interface import TrackerError
    from mhhi.tracker.registry import tracker_entry, tracker_names

    if args.list:
        for n in tracker_names():
            print(f"{n:<24} {tracker_entry(n).doc}")
        return 0
    if not args.sequence or not args.out:
        print("mhhi track: SEQUENCE and --out are required (or --list)", file=sys.stderr)
        return 2
    try:
        frames = None
        if args.frames is not None:
            frames = range(args.first, args.first + args.frames)
        elif args.first:
            from mhhi.sequence import Sequence

            frames = range(args.first, Sequence.open(args.sequence).n_frames)
        run = track_sequence(args.sequence, args.tracker, args.out, params=parse_params(args.param), frames=frames,
                             init=args.init, overwrite=args.overwrite, overlays=args.overlays)
    except (TrackerError, RunError, SequenceError, ValueError) as exc:
        print(f"mhhi track: {exc}", file=sys.stderr)
        return 2
    spf = run.seconds_per_frame()
    print(f"mhhi track: {run.path}: {args.tracker} on {run.meta.sequence_name}, {run.n_frames} frames, "
          f"median {float(sorted(spf)[len(spf) // 2]):.3f} s/frame; score it with: mhhi score {args.sequence} {run.path}")
    return 0


def run_segment(args: argparse.Namespace) -> int:
    """``mhhi segment SEQ --out RUN [--variant NAME]``: segmentation alone (ground-truth previous
    poses), per-view labels and an overlay picture per frame."""
    from mhhi.run import RunError
    from mhhi.sequence_meta import SequenceError

    from mhhi.tracker.driver import track_sequence
    from mhhi.tracker.interface import TrackerError
    from mhhi.tracker.segment_tracker import VARIANTS

    if args.variant not in VARIANTS:
        print(f"mhhi segment: unknown variant {args.variant!r}; valid: {', '.join(VARIANTS)}", file=sys.stderr)
        return 2
    try:
        frames = range(args.first, args.first + args.frames) if args.frames is not None else None
        run = track_sequence(args.sequence, args.variant, args.out, params=parse_params(args.param), frames=frames,
                             overwrite=args.overwrite, overlays="all")
    except (TrackerError, RunError, SequenceError, ValueError) as exc:
        print(f"mhhi segment: {exc}", file=sys.stderr)
        return 2
    t = run.timings().groupby("stage")["seconds"].median()
    print(f"mhhi segment: {run.path}: {args.variant} on {run.meta.sequence_name}, {run.n_frames} frames; median s/frame by stage: "
          + ", ".join(f"{k} {v:.3f}" for k, v in t.items()))
    print(f"  labels: {run.path / 'labels'}   overlays: {run.path / 'overlays' / 'frames'}")
    print(f"  score it with: mhhi score {args.sequence} {run.path}")
    return 0
