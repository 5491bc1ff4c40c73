"""``mhhi export RUN|SEQ --format bvh|gltf|c3d|csv --out DIR``: a run's motion (or, with
``--ground-truth``, a sequence's ground truth) through :func:`mhhi.export.export_motion`."""
from __future__ import annotations

import argparse
import sys


def run_export(args: argparse.Namespace) -> int:
    from mhhi.export import FORMATS, export_motion, motion_from_ground_truth, motion_from_run

    def fail(msg: str) -> int:
        print(f"mhhi export: {msg}", file=sys.stderr)
        return 2

    if args.format not in FORMATS:
        return fail(f"unknown format {args.format!r}; choose one of {', '.join(FORMATS)}")
    if args.ground_truth and args.sequence:
        return fail("--sequence names a run's sequence; with --ground-truth the source itself is the sequence")
    try:
        if args.ground_truth:
            motion = motion_from_ground_truth(args.source)
        else:
            motion = motion_from_run(args.source, args.sequence, markers=args.format == "c3d")
        files = export_motion(motion, args.format, args.out, overwrite=args.overwrite, bvh_units=args.bvh_units)
    except (ValueError, OSError) as exc:  # ExportError, and RunError / SequenceError from deeper reads
        return fail(str(exc))
    what = "ground truth of" if args.ground_truth else "run"
    print(f"exported {what} {motion.name} ({motion.n_frames} frames at {motion.fps:g} fps, actors "
          f"{', '.join(motion.actor_names)}) as {args.format}:")
    for f in files:
        print(f"  {f}")
    return 0
