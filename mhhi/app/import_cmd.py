"""``mhhi import FORMAT SOURCE --out SEQ``: a real capture (EasyMocap, Pose2Sim, CMU Panoptic) to a
sequence without ground truth: :func:`mhhi.importers.find_capture` and
:func:`mhhi.importers.import_capture`, plus the silhouette step, background subtraction with
:func:`mhhi.synth.pipeline.background_subtraction` (the app may import synth; the core may not),
and the optional conversion of the calibration's world to Z up (:mod:`mhhi.synth.rig_config`)."""
from __future__ import annotations

import argparse
import functools
import sys


def _names(text: str | None, option: str) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ValueError(f"{option}: expected comma-separated names, got {text!r}")
    return names


#: ``mhhi.importers.FORMATS`` and ``PLATE_FRAMES``, repeated so that building the parser imports
#: neither numpy nor OpenCV (a test keeps them equal)
FORMATS = ("easymocap", "pose2sim", "panoptic")
PLATE_FRAMES = 50


def add_import_parser(sub) -> argparse.ArgumentParser:
    """The ``import`` sub-command's arguments (called by :func:`mhhi.app.cli.build_parser`)."""
    s = sub.add_parser("import", help="convert a real multi-view capture (EasyMocap, Pose2Sim, Panoptic) into a sequence "
                                      "folder without ground truth")
    s.add_argument("format", choices=FORMATS, help="easymocap (intri.yml + extri.yml, images/<cam>/ or videos/<cam>.mp4), "
                                                   "pose2sim (calibration/Calib*.toml + videos/), "
                                                   "panoptic (calibration_<seq>.json + hdVideos/hd_00_XX.mp4)")
    s.add_argument("source", help="the capture's folder")
    s.add_argument("--out", required=True, help="sequence folder to write (a rerun with the same options resumes)")
    s.add_argument("--calibration", default=None, metavar="FILE", help="the calibration file (EasyMocap: folder) "
                                                                       "instead of the format's usual place")
    s.add_argument("--cameras", default=None, metavar="A,B,C", help="import these calibrated cameras, in this order "
                                                                    "(default: all, in the calibration's order)")
    s.add_argument("--first", type=int, default=0, help="first source frame (default 0)")
    s.add_argument("--frames", type=int, default=None, help="number of frames (default: all; every camera must have as many)")
    s.add_argument("--step", type=int, default=1, help="take every S-th source frame (default 1); the sequence's fps is fps / S")
    s.add_argument("--fps", type=float, default=None, help="the capture's frame rate (default: the videos'; required for "
                                                           "image folders)")
    s.add_argument("--png", action="store_true", help="write images/ as PNG (default JPEG)")
    s.add_argument("--jpeg-quality", type=int, default=95, help="JPEG quality of re-encoded frames (default 95)")
    s.add_argument("--name", default=None, help="sequence name (default: the --out folder's name)")
    s.add_argument("--actors", default=None, metavar="A,B", help="actor names (person label i+1 is the i-th)")
    s.add_argument("--actors-from", default=None, metavar="DIR",
                   help="copy the actor folders from here: a sequence, its actors/ or an 'mhhi actor --out' folder "
                        "(the tracker needs the templates)")
    s.add_argument("--background", default=None, metavar="DIR",
                   help="one clean plate per camera (<cam>.png/.jpg) for the silhouettes (default: the per-pixel median "
                        "of the extracted frames)")
    s.add_argument("--plate-frames", type=int, default=PLATE_FRAMES,
                   help=f"frames, spread over the range, whose median is a camera's plate (default {PLATE_FRAMES})")
    s.add_argument("--bg-threshold", type=float, default=28.0,
                   help="background subtraction threshold on the smoothed colour difference, 8-bit units (default 28)")
    s.add_argument("--no-silhouettes", action="store_true", help="write no silhouettes/ (liu2011 needs them)")
    s.add_argument("--up", default="z", choices=("x", "y", "z", "-x", "-y", "-z"),
                   help="the calibration world's up axis (default z); converted to the suite's Z up")
    s.add_argument("--floor", type=float, default=0.0, help="the floor's coordinate along --up, metres (default 0)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing sequence in --out")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    return s


def run_import(args: argparse.Namespace) -> int:
    """Find the capture, convert its world, import it; ``mhhi import: <message>`` and exit 2 on bad input."""
    from mhhi.importers import CaptureImportError, find_capture, import_capture

    from mhhi.synth.pipeline import background_subtraction
    from mhhi.synth.rig_config import blind_cameras, to_suite_world

    try:
        cap = find_capture(args.format, args.source, calibration=args.calibration,
                           cameras=_names(args.cameras, "--cameras"))
        for w in cap.warnings:
            print(f"mhhi import: warning: {w}", file=sys.stderr)
        if args.up != "z" or args.floor != 0.0:
            cap.rig = to_suite_world(cap.rig, args.up, args.floor)
        blind = blind_cameras(cap.rig)
        if blind:
            print(f"mhhi import: warning: camera(s) {blind} see none of the capture volume (3 x 3 x 2 m on the floor at "
                  "z = 0) or lie below the floor: check --up / --floor and the calibration's units", file=sys.stderr)
        segment = None if args.no_silhouettes else functools.partial(background_subtraction, threshold=args.bg_threshold)
        res = import_capture(cap, args.out, first=args.first, step=args.step, frames=args.frames, png=args.png,
                             fps=args.fps, name=args.name, actors=_names(args.actors, "--actors"),
                             actors_from=args.actors_from, segment=segment, background=args.background,
                             plate_frames=args.plate_frames, jpeg_quality=args.jpeg_quality, overwrite=args.overwrite,
                             progress=not args.quiet)
    except (CaptureImportError, ValueError) as exc:
        print(f"mhhi import: {exc}", file=sys.stderr)
        return 2
    for w in res.warnings + [p.message for p in res.report.warnings]:
        print(f"mhhi import: warning: {w}", file=sys.stderr)
    m = res.meta
    sil = {None: "no silhouettes", "given": "silhouettes against the given plates",
           "median": "silhouettes against median plates"}[res.plates]
    print(f"mhhi import: {res.path}: {m.n_frames} frames x {m.n_cameras} cameras at {m.fps:g} fps from {cap.format} "
          f"{cap.source} (source frames {res.source_frames[0]}..{res.source_frames[-1]}), {sil}, actors "
          f"{list(m.actors) or 'none'}; validated")
    print(f"  track it with: mhhi track {res.path} --tracker liu2011 --init POSES.npy --out RUN  "
          f"(POSES.npy: the first frame's poses, shape ({m.n_actors}, 39))")
    return 0
