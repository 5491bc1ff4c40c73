"""``mhhi actor``: generate procedural actors into a folder, with a preview contact sheet."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from mhhi.skeleton import dof_index


def sample_pose(actor) -> np.ndarray:
    """A pose that exercises the joints: arms down and bent, one knee and hip flexed."""
    p = actor.rest_pose()
    for name, deg in (
        ("shoulder_l_raise", -75), ("shoulder_r_raise", -60), ("shoulder_r_swing", 40), ("elbow_l_flex", 90),
        ("elbow_r_flex", 60), ("hip_l_flex", 60), ("knee_l_flex", 90), ("spine_twist", 15), ("neck_twist", -20),
    ):
        p[dof_index(name)] = np.deg2rad(deg)
    return p


def write_actor_sheet(actors, path: Path) -> Path:
    """Contact sheet PNG of actors: textured front/back, parts front/side, a sample pose."""
    import cv2

    from mhhi.atomic import write_image_atomic
    from mhhi.app.preview import actor_sheet

    panels = [("rest", "front", "texture"), ("rest", "back", "texture"), ("rest", "front", "parts"),
              ("rest", "right", "parts"), ("posed", "front", "texture"), ("posed", "right", "parts")]
    img = actor_sheet(actors, {"posed": sample_pose}, panels)
    write_image_atomic(path, cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    return path


def generate_actor_command(out: str, *, names: list[str], seeds: list[int] | None, faces: int, preview: bool = True) -> int:
    """Generate ``names`` actors (seeds 1, 2, ... unless given) into ``out/<name>``."""
    from mhhi.synth.actors.generator import generate_actor

    seeds = seeds or list(range(1, len(names) + 1))
    if len(seeds) != len(names):
        print(f"mhhi actor: --seeds needs one seed per name ({len(names)}), got {len(seeds)}", file=sys.stderr)
        return 2
    out_dir = Path(out)
    for n in names:
        if (out_dir / n / "actor.json").exists():
            print(f"mhhi actor: {out_dir / n} already holds an actor; choose another --out or remove it", file=sys.stderr)
            return 2
    actors = []
    for n, s in zip(names, seeds):
        t0 = time.perf_counter()
        a = generate_actor(n, seed=s, target_faces=faces)
        a.save(out_dir / n)
        sh = a.meta["shape"]
        print(f"actor {n}: seed {s}, height {sh['height']:.2f} m, femininity {sh['femininity']:.0f}, "
              f"{a.n_vertices} vertices, {len(a.faces)} faces, {a.clothing.top}/{a.clothing.bottom}, "
              f"{time.perf_counter() - t0:.1f} s -> {out_dir / n}")
        actors.append(a)
    if preview:
        p = write_actor_sheet(actors, out_dir / "actors_preview.png")
        print(f"preview: {p}")
    return 0
