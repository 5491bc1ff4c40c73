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
        cfg = config_from_args(args)
        timings: dict = {}
        out = synthesize(cfg, args.out, workers=args.workers, scheduler=args.scheduler, timings=timings)
    except (ConfigError, SequenceError, ImportError, ValueError, RuntimeError) as exc:
        print(f"mhhi synth: {exc}", file=sys.stderr)
        return 2
    n = timings.get("frames_rendered", 0)
    print(f"mhhi synth: {out}: {cfg.n_frames} frames x {len(cfg.rig())} cameras "
          f"({n} rendered now, {cfg.n_frames - n} already there), validated, {timings.get('total', 0):.1f} s")
    return 0


# --------------------------------------------------------------------------- make demo

DEMO_FRAMES = 10
DEMO_SPP = 16


def wave_motion(actors, n_frames: int):
    """(n_frames, 2, 39) real poses without mhhi.synth.interactions: the two actors of
    :func:`mhhi.app.demo.facing_pair` stand face to face; over the first half their arms rise from
    the rest pose into the facing pose (linear interpolation of the arm angles, smoothstep in
    time), and the right forearm waves (elbow flexion +-20 degrees, one and a half periods over
    the clip, B half a period behind A)."""
    import numpy as np

    from mhhi.app.demo import facing_pair
    from mhhi.skeleton import dof_index

    face = facing_pair(*actors)
    arm = [dof_index(n) for n in ("shoulder_l_raise", "shoulder_r_raise", "shoulder_r_swing", "elbow_r_flex", "elbow_l_flex")]
    elbow = dof_index("elbow_r_flex")
    out = np.zeros((n_frames, 2, 39))
    for k, (a, pf) in enumerate(zip(actors, face)):
        start = pf.copy()
        start[arm] = a.rest_pose()[arm]
        for t in range(n_frames):
            s = min(1.0, t / max(1.0, (n_frames - 1) / 2))
            s = s * s * (3 - 2 * s)
            p = start + s * (pf - start)
            p[elbow] += s * np.deg2rad(20) * np.sin(2 * np.pi * (1.5 * t / max(1, n_frames - 1) - 0.5 * k))
            out[t, k] = p
    return out


def demo_sequence(out) -> dict:
    """The synthesizer part of ``make demo``: a 10-frame ``small`` sequence (12 cameras,
    324x243, 16 spp) of ``handshake``, validated; a contact sheet of all 12 views of frame 5 with person
    outlines. Returns what it did (paths, motion source, seconds)."""
    import time
    from pathlib import Path

    import cv2
    import numpy as np

    from mhhi.atomic import write_image_atomic
    from mhhi.sequence import Sequence
    from mhhi.sequence_validate import validate_sequence

    from mhhi.synth.pipeline import SynthConfig, synthesize
    from mhhi.synth.render import label_outlines

    out = Path(out)
    t0 = time.perf_counter()
    shapes = ({"height": 1.80, "build": 0.55, "femininity": 0.0}, {"height": 1.66, "build": 0.40, "femininity": 1.0})
    cfg = SynthConfig(preset="small", interaction="handshake", n_frames=DEMO_FRAMES, spp=DEMO_SPP, seed=0,
                      actor_shapes=shapes, name="demo-handshake")
    seq_dir = out / "sequence"
    synthesize(cfg, seq_dir, workers=1, overwrite=True)
    report = validate_sequence(seq_dir, deep=True)
    report.raise_if_invalid()
    seq = Sequence.open(seq_dir)
    f = seq.n_frames // 2
    tiles = []
    for c, name in enumerate(seq.camera_names):
        img = label_outlines(seq.image(c, f), seq.gt.person_labels(c, f))
        cv2.putText(img, name, (5, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(img)
    cols = 4
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    sheet = np.concatenate([np.concatenate(tiles[i:i + cols], 1) for i in range(0, len(tiles), cols)], 0)
    sheet_path = out / "contact_sheet.png"
    write_image_atomic(sheet_path, cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    return {"sequence": seq_dir, "contact_sheet": sheet_path, "motion": "mhhi.synth.interactions handshake", "frame": f,
            "report": report.headline(), "seconds": time.perf_counter() - t0}
