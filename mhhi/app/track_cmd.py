"""``mhhi track``: parse the command line's tracker options and call :func:`mhhi.tracker.driver.track_sequence`."""
from __future__ import annotations

import argparse
import json
import sys

from .choices import RegistryChoices


class TrackerChoices(RegistryChoices):
    """``--tracker``'s choices: the registered and plugin names (listed by ``--help`` and an
    invalid choice), and any ``module:Class`` or ``path/to/file.py:Class``, resolved by the driver."""

    def __contains__(self, name: object) -> bool:
        return (isinstance(name, str) and ":" in name) or super().__contains__(name)


def list_trackers() -> None:
    """``mhhi track --list``: every registered and plugin tracker, where it comes from, its
    one-line description (marked when it declares ``uses_ground_truth``); a plugin that cannot be
    loaded shows why, the others list as usual."""
    from mhhi.tracker.interface import TrackerError
    from mhhi.tracker.registry import tracker_entry, tracker_sources

    rows = []
    for n, source in tracker_sources().items():
        try:
            e = tracker_entry(n)
            doc = ("[reads ground truth] " if getattr(e.cls, "uses_ground_truth", False) else "") + e.doc
        except TrackerError as err:
            doc = f"BROKEN: {err}"
        rows.append((n, source, doc))
    wn, ws = (max(len(r[k]) for r in rows) for k in (0, 1))
    for n, source, doc in rows:
        print(f"{n:<{wn}}  {source:<{ws}}  {doc}")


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
    if args.list:
        list_trackers()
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
    from mhhi.sequence import Sequence

    has_gt = Sequence.open(args.sequence, check=False).has_ground_truth
    then = f"score it with: mhhi score {args.sequence} {run.path}" if has_gt else "the sequence has no ground truth to score against"
    print(f"mhhi track: {run.path}: {args.tracker} on {run.meta.sequence_name}, {run.n_frames} frames, "
          f"median {float(sorted(spf)[len(spf) // 2]):.3f} s/frame; {then}")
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
