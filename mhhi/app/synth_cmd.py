"""``mhhi synth``: turn the parsed command line into a :class:`mhhi.synth.pipeline.SynthConfig` and
call :func:`mhhi.synth.pipeline.synthesize` (the CLI in :mod:`mhhi.app.cli` only parses)."""
from __future__ import annotations

import argparse
import sys


def config_from_args(args: argparse.Namespace):
    """SynthConfig from ``--config FILE`` (if given) with the explicitly given options on top."""
    from mhhi.synth.pipeline import SynthConfig

    over = {
        "preset": args.preset,
        "interaction": args.interaction,
        "seed": args.seed,
        "n_frames": args.frames,
        "spp": args.spp,
        "calibration": getattr(args, "rig", None),
        "realism": getattr(args, "realism", None),
    }
    if args.bvh:
        over["interaction"] = "bvh"
    if args.config:
        cfg = SynthConfig.load(args.config, **over)
    else:
        cfg = SynthConfig(**{k: v for k, v in over.items() if v is not None})
    if args.bvh:
        cfg.interaction_params = {**cfg.interaction_params, "files": [str(p) for p in args.bvh]}
    return cfg


def run_synth(args: argparse.Namespace) -> int:
    from mhhi.sequence_meta import SequenceError

    from mhhi.synth.pipeline import ConfigError, synthesize

    try:
        if args.scheduler:
            from mhhi.executor import require_dask

            require_dask(args.scheduler)  # before any work: the cluster is the first thing needed
        cfg = config_from_args(args)
        timings: dict = {}
        out = synthesize(cfg, args.out, workers=args.workers, scheduler=args.scheduler, timings=timings,
                         overwrite=bool(getattr(args, "overwrite", False)))
    except (ConfigError, SequenceError, ImportError, ValueError, RuntimeError) as exc:
        print(f"mhhi synth: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # SynthInterrupted says what was kept; before the writer nothing was
        why = str(exc) if exc.args else (f"{args.out}: before any writing began (what it held is unchanged); "
                                         f"run the same command again")
        print(f"mhhi synth: interrupted: {why}", file=sys.stderr)
        return 130
    n = timings.get("frames_rendered", 0)
    print(f"mhhi synth: {out}: {cfg.n_frames} frames x {len(cfg.rig())} cameras "
          f"({n} rendered now, {cfg.n_frames - n} already there), validated, {timings.get('total', 0):.1f} s")
    return 0
