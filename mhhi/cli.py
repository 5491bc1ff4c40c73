"""The ``mhhi`` command line: parse arguments, call one function.

This is the one module that sees every package of the suite; it imports them lazily
inside the handlers, so ``import mhhi`` never pulls in a downstream package.
"""
from __future__ import annotations

import argparse
import sys

# Subcommands that later issues fill in: name -> (help, what brings it).
_PENDING = {
    "track": ("run a tracker on a sequence", "the metrics/benchmark issue (#4)"),
    "score": ("score a tracker run against ground truth", "the metrics/benchmark issue (#4)"),
    "bench": ("run a benchmark suite of (sequence, tracker) jobs", "the metrics/benchmark issue (#4)"),
    "leaderboard": ("rank trackers and gate CI on accuracy numbers", "the metrics/benchmark issue (#4)"),
}


def _pending(name: str):
    def run(args: argparse.Namespace) -> int:
        print(f"mhhi {name}: not available yet; it arrives with {_PENDING[name][1]}.", file=sys.stderr)
        return 2

    return run


def _inspect(args: argparse.Namespace) -> int:
    from .sequence import inspect_sequence

    return inspect_sequence(args.sequence, deep=args.deep)


def _actor(args: argparse.Namespace) -> int:
    from .actor_tools import generate_actor_command

    return generate_actor_command(args.out, names=args.names, seeds=args.seeds, faces=args.faces, preview=not args.no_preview)


def _demo(args: argparse.Namespace) -> int:
    from synth.cli_entry import demo_sequence

    from .demo import run_demo

    return run_demo(args.out, synth_demo=demo_sequence)


def _synth(args: argparse.Namespace) -> int:
    from synth.cli_entry import run_synth

    return run_synth(args)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mhhi",
        description="Markerless motion capture of closely interacting people: synthesis, tracking, metrics, leaderboards.",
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
    s.add_argument("--preset", choices=["paper", "small", "tiny"], default=None,
                   help="paper: 12 x 1296x972; small: 12 x 324x243; tiny: 4 x 96x72 (default small)")
    s.add_argument("--interaction", default=None,
                   help="dance, martial-arts, hug, handshake, leapfrog, walk-around, bvh (default handshake)")
    s.add_argument("--seed", type=int, default=None, help="seed of motion, renders and noise (default 0)")
    s.add_argument("--frames", type=int, default=None, help="number of frames (default 44)")
    s.add_argument("--out", required=True, help="output sequence folder (an existing one with the same config resumes)")
    s.add_argument("--spp", type=int, default=None, help="samples per pixel of the colour images (default 16)")
    s.add_argument("--config", default=None, help="JSON synth config (keys of synth.pipeline.SynthConfig); options given here override it")
    s.add_argument("--workers", type=int, default=None, help="local worker processes (1 = in this process; default: one per core)")
    s.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786) to render frames on a cluster")
    s.add_argument("--bvh", nargs=2, metavar=("A.bvh", "B.bvh"), default=None, help="drive the two actors from two BVH files (interaction bvh)")
    s.set_defaults(func=_synth)

    for name, (help_text, _) in _PENDING.items():
        s = sub.add_parser(name, help=f"{help_text} (not available yet)")
        s.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
        s.set_defaults(func=_pending(name))
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
