"""The ``mhhi`` command line: parse arguments, call one function.

This is the one module that sees every package of the suite; it imports them lazily
inside the handlers, so ``import mhhi`` never pulls in a downstream package.
"""
from __future__ import annotations

import argparse
import sys

from . import choices
from .choices import RegistryChoices


def _inspect(args: argparse.Namespace) -> int:
    from mhhi.sequence_validate import inspect_sequence

    return inspect_sequence(args.sequence, deep=args.deep)


def _actor(args: argparse.Namespace) -> int:
    from mhhi.app.actor_tools import generate_actor_command

    return generate_actor_command(args.out, names=args.names, seeds=args.seeds, faces=args.faces, preview=not args.no_preview)


def _demo(args: argparse.Namespace) -> int:
    from mhhi.app.demo import demo_sequence, run_demo
    from mhhi.app.demo_score import score_demo

    return run_demo(args.out, synth_demo=demo_sequence, score_demo=score_demo)


def _synth(args: argparse.Namespace) -> int:
    from mhhi.app.synth_cmd import run_synth

    return run_synth(args)


def _import(args: argparse.Namespace) -> int:
    from mhhi.app.import_cmd import run_import

    return run_import(args)


def _track(args: argparse.Namespace) -> int:
    from mhhi.app.track_cmd import run_track

    return run_track(args)


def _segment(args: argparse.Namespace) -> int:
    from mhhi.app.track_cmd import run_segment

    return run_segment(args)


def _score(args: argparse.Namespace) -> int:
    from mhhi.app.score_cmd import run_score

    return run_score(args)


def _check_run(args: argparse.Namespace) -> int:
    from mhhi.app.score_cmd import run_check_run

    return run_check_run(args)


def _export(args: argparse.Namespace) -> int:
    from mhhi.app.export_cmd import run_export

    return run_export(args)


def _bench(args: argparse.Namespace) -> int:
    if getattr(args, "release", None):
        from mhhi.app.release_cmd import check_bench_release

        rc = check_bench_release(args)
        if rc:
            return rc
    from mhhi.app.bench_cmd import run_bench

    return run_bench(args)


def _release(args: argparse.Namespace) -> int:
    from mhhi.app.release_cmd import run_release

    return run_release(args)


def _leaderboard(args: argparse.Namespace) -> int:
    from mhhi.app.leaderboard_cmd import run_leaderboard

    return run_leaderboard(args)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mhhi",
        description="Markerless motion capture of closely interacting people: synthesis, tracking, metrics, leaderboards.",
        epilog="--debug (anywhere on the command line) shows the Python traceback of an error.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    s = sub.add_parser("inspect", help="print a summary of a sequence folder and validate it")
    s.add_argument("sequence", help="sequence folder (contains meta.json)")
    s.add_argument("--deep", action="store_true", help="also decode every image (slow)")
    s.set_defaults(func=_inspect)

    s = sub.add_parser("actor", help="generate procedural actors (mesh, rig, clothing, markers) into a folder")
    s.add_argument("--out", required=True, help="output folder; one sub-folder per actor")
    s.add_argument("--names", nargs="+", default=["A", "B"], help="actor names (default: A B)")
    s.add_argument("--seeds", nargs="+", type=int, default=None, help="one seed per actor (default: 1 2 ...)")
    s.add_argument("--faces", type=int, default=15000, help="triangle budget per actor, 5000..20000 (default 15000)")
    s.add_argument("--no-preview", action="store_true", help="skip the preview contact sheet")
    s.set_defaults(func=_actor)

    s = sub.add_parser("demo", help="the main job: what the suite can do today, end to end")
    s.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    s.set_defaults(func=_demo)

    s = sub.add_parser("synth", help="render a synthetic two-person sequence with ground truth")
    s.add_argument("--preset", choices=RegistryChoices(choices.synth_presets), default=None, metavar="PRESET",
                   help="cameras and resolution: %(choices)s (paper: 12 x 1296x972; small: 12 x 324x243; "
                        "tiny: 4 x 96x72; default small)")
    s.add_argument("--interaction", default=None, choices=RegistryChoices(choices.interactions), metavar="NAME",
                   help="registered interaction: %(choices)s (default handshake)")
    s.add_argument("--seed", type=int, default=None, help="seed of motion, renders and noise (default 0)")
    s.add_argument("--frames", type=int, default=None, help="number of frames (default 44)")
    s.add_argument("--out", required=True, help="output sequence folder (an existing one with the same config resumes)")
    s.add_argument("--spp", type=int, default=None, help="samples per pixel of the colour images (default 16)")
    s.add_argument("--config", default=None, help="JSON synth config (keys of mhhi.synth.pipeline.SynthConfig), or a synthesized "
                                                  "sequence's meta.json to regenerate it; options given here override it")
    s.add_argument("--rig", default=None, metavar="FILE",
                   help="render with this calibration instead of the preset's cameras (embedded in the saved config): "
                        "an EasyMocap folder or intri.yml, a Pose2Sim .toml, a Panoptic or mhhi-calibration .json; "
                        "the preset then only gives the frame rate")
    s.add_argument("--realism", default=None, choices=RegistryChoices(choices.realism_levels), metavar="LEVEL",
                   help="how the filmed person differs from the tracker's template: %(choices)s (clean: not at all; "
                        "studio: scanned template, everyday simulated garments, body deformation; hard: a skirt or "
                        "dress and a loose top on both actors; default clean)")
    s.add_argument("--workers", type=int, default=None, help="local worker processes (1 = in this process; default: one per core)")
    s.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786) to render frames on a cluster")
    s.add_argument("--bvh", nargs=2, metavar=("A.bvh", "B.bvh"), default=None, help="drive the two actors from two BVH files (interaction bvh)")
    s.add_argument("--overwrite", action="store_true",
                   help="replace an existing sequence in --out made with other settings (default: refuse, naming what differs)")
    s.set_defaults(func=_synth)

    from .import_cmd import add_import_parser  # stdlib only at import time

    add_import_parser(sub).set_defaults(func=_import)

    from .track_cmd import TrackerChoices  # stdlib only: the registry is asked when argparse checks a name

    s = sub.add_parser("track", help="run a tracker on a sequence and write a run folder")
    s.add_argument("sequence", nargs="?", help="sequence folder")
    s.add_argument("--tracker", default="liu2011", choices=TrackerChoices(choices.trackers), metavar="NAME",
                   help="a registered or plugin tracker (see --list), module:Class or path/to/file.py:Class "
                        "(default liu2011)")
    s.add_argument("--out", help="run folder to write")
    s.add_argument("--param", action="append", metavar="KEY=VALUE", help="tracker parameter (repeatable; VALUE read as JSON)")
    s.add_argument("--first", type=int, default=0, help="first frame to track (default 0)")
    s.add_argument("--frames", type=int, default=None, help="number of frames to track (default: to the end)")
    s.add_argument("--init", default=None, help=".npy of first-frame poses (n_actors, 39) (default: the ground truth)")
    s.add_argument("--overwrite", action="store_true", help="replace a finished run in --out")
    s.add_argument("--overlays", choices=("last", "all", "none"), default="last",
                   help="inspection pictures: the last frame (default), also every frame and view, or none")
    s.add_argument("--list", action="store_true",
                   help="list the built-in, registered and plugin trackers with where each comes from, and exit")
    s.set_defaults(func=_track)

    s = sub.add_parser("segment", help="segment a sequence into the two persons (paper section 4), given ground-truth previous poses")
    s.add_argument("sequence", help="sequence folder (with ground truth and silhouettes)")
    s.add_argument("--out", required=True, help="run folder to write (labels/, overlays/frames/)")
    s.add_argument("--variant", default="liu2011-seg", choices=RegistryChoices(choices.segmentation_variants),
                   metavar="NAME", help="liu2011-seg (default) or one of its ablations: %(choices)s")
    s.add_argument("--param", action="append", metavar="KEY=VALUE", help="segmentation parameter, e.g. n_samples=300 (repeatable)")
    s.add_argument("--first", type=int, default=0, help="first frame (default 0)")
    s.add_argument("--frames", type=int, default=None, help="number of frames (default: to the end)")
    s.add_argument("--overwrite", action="store_true", help="replace a finished run in --out")
    s.set_defaults(func=_segment)

    s = sub.add_parser("score", help="score a tracker run against the sequence's ground truth")
    s.add_argument("sequence", help="sequence folder")
    s.add_argument("run", help="run folder (written by mhhi track)")
    s.add_argument("--json", action="store_true", help="machine-readable JSON instead of the table")
    s.add_argument("--details", action="store_true", help="with --json: also per-frame, per-marker and per-view tables")
    s.add_argument("--gt-from", default=None, metavar="HIDDEN_DIR",
                   help="the ground truth of a sequence that stores it apart: a release's hidden/ part (mhhi release "
                        "--hidden) or a folder holding its gt/")
    s.set_defaults(func=_score)

    s = sub.add_parser("check-run", help="validate a run folder (the submission check); exit 1 when it has errors")
    s.add_argument("run", help="run folder")
    s.add_argument("--sequence", default=None, metavar="SEQ", help="also check that the run was made on this sequence and fits it")
    s.add_argument("--deep", action="store_true", help="decode every label image (default: the first of each camera)")
    s.set_defaults(func=_check_run)

    s = sub.add_parser("export", help="write a run's motion (or a sequence's ground truth) as BVH, glTF, C3D or CSV")
    s.add_argument("source", help="run folder (written by mhhi track); with --ground-truth a sequence folder")
    s.add_argument("--format", required=True, metavar="FORMAT",
                   help="bvh (one file per actor), gltf (motion.glb, both actors skinned and animated), "
                        "c3d (markers.c3d, the 38 markers per actor in mm) or csv (joints.csv in mm, poses.csv)")
    s.add_argument("--out", required=True, help="output folder (created; existing files are refused unless --overwrite)")
    s.add_argument("--ground-truth", action="store_true", help="export the ground truth of the sequence SOURCE")
    s.add_argument("--sequence", default=None, metavar="SEQ", help="the run's sequence (default: the folder recorded in run.json)")
    s.add_argument("--bvh-units", choices=("cm", "m"), default="cm", help="BVH lengths in centimetres (default) or metres")
    s.add_argument("--overwrite", action="store_true", help="replace existing export files in --out")
    s.set_defaults(func=_export)

    s = sub.add_parser("bench", help="run a benchmark suite of (sequence, tracker) jobs into one results table")
    s.add_argument("suite", help="suite file (.toml or .json; see benchmark/suites/)")
    s.add_argument("--out", required=True, help="results folder (a rerun skips finished jobs)")
    s.add_argument("--workers", type=int, default=None, help="local worker processes (1 = in this process; default: one per core)")
    s.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786) to run jobs on a cluster")
    s.add_argument("--sequences", default=None, help="folder for synthesized suite sequences (default OUT/sequences)")
    s.add_argument("--release", default=None, metavar="DIR",
                   help="verify this release folder before any job runs (a suite inside a release is always verified)")
    s.set_defaults(func=_bench)

    s = sub.add_parser("release", help="freeze a suite into a release folder (sequences, suite, SHA-256 manifest), or verify one")
    s.add_argument("suite", nargs="?", help="suite file (.toml or .json)")
    s.add_argument("--out", default=None, help="release folder to write (new or empty; a folder holding a release is refused)")
    s.add_argument("--version", dest="release_version", default="1", metavar="V", help="the release's version string (default 1)")
    s.add_argument("--hidden", action="store_true",
                   help="split into OUT/public (sequences without gt/, first poses) and OUT/hidden (each gt/ folder)")
    s.add_argument("--verify", default=None, metavar="DIR",
                   help="check every file of the release DIR against its manifest, print each problem; exit 1 if any")
    s.add_argument("--sequences", default=None,
                   help="folder for synthesized suite sequences (default OUT/sequences; with --hidden OUT/synthesized)")
    s.add_argument("--workers", type=int, default=None, help="local worker processes for synthesis (default: one per core)")
    s.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786) to synthesize on a cluster")
    s.set_defaults(func=_release)

    s = sub.add_parser("leaderboard", help="rank trackers (Markdown + HTML), or gate CI on a baseline")
    s.add_argument("action", nargs="?", choices=["build", "check", "baseline"], default="build",
                   help="build (default): write the leaderboard; check: compare with the baseline; baseline: rewrite it")
    s.add_argument("results", help="results folder written by mhhi bench")
    s.add_argument("--out", default=None, help="build: output folder (default RESULTS/leaderboard)")
    s.add_argument("--baseline", default="leaderboards/baseline.json", help="check/baseline: baseline file (default leaderboards/baseline.json)")
    s.add_argument("--title", default=None, help="build: page title (default: the suite name)")
    s.add_argument("--rank-by", default=None, metavar="METRIC",
                   help="build: the metric to rank by (default: the suite's rank_by, else marker_mean_mm)")
    s.add_argument("--reference", default=None, metavar="TRACKER",
                   help="build: add paired per-frame differences of every tracker against this one "
                        "(default: the suite's reference, if any)")
    s.set_defaults(func=_leaderboard)
    return p


#: What an interrupted command kept and how to go on (Ctrl-C; ``mhhi synth`` says it itself, with counts).
_RESUME = {
    "synth": "the frames finished so far are kept in --out; run the same command again to render only the missing ones",
    "bench": "finished jobs are kept in --out; run the same command again to run only the unfinished ones",
    "release": "run the same command again: finished sequences are reused, and --verify checks a release",
    "track": "nothing of this run was finalized (no run.json); run the same command again to start it over",
    "segment": "nothing of this run was finalized (no run.json); run the same command again to start it over",
}


def main(argv: list[str] | None = None) -> int:
    """Run one command; its exit status. Expected problems (bad input, a full or read-only
    disk, Ctrl-C, too little memory) are one line on stderr naming the command, never a Python
    traceback; ``--debug`` (anywhere on the line) or ``MHHI_DEBUG=1`` lets the exception
    through with its traceback."""
    import os

    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv or os.environ.get("MHHI_DEBUG", "") not in ("", "0")
    argv = [a for a in argv if a != "--debug"]
    args = build_parser().parse_args(argv)
    cmd = f"mhhi {args.command}"
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        if debug:
            raise
        print(f"{cmd}: interrupted; {_RESUME.get(args.command, 'nothing was changed that a rerun does not redo')}",
              file=sys.stderr)
        return 130
    except MemoryError:
        if debug:
            raise
        print(f"{cmd}: out of memory; try fewer --workers, fewer frames or a smaller preset "
              f"(rerun with --debug for the traceback)", file=sys.stderr)
        return 1
    except OSError as exc:
        if debug:
            raise
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"{cmd}: {where}{exc.strerror or exc} (rerun with --debug for the traceback)", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - the last resort: one line, the traceback only with --debug
        if debug:
            raise
        print(f"{cmd}: internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback; "
              f"please report it)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
