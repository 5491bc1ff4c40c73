"""``mhhi demo`` (``make demo``): what the suite does today, end to end, in about a minute.

Two procedural actors are generated and saved, the paper's 12-camera studio is calibrated
and written as EasyMocap YAML, and two pictures show the actors (textures, body parts, a
posed body) and the two actors together in four studio views. Then (when the ``mhhi demo``
command passes the synthesizer's ``synth_demo`` hook; ``mhhi`` itself never imports
``synth``) a 10-frame Mitsuba-rendered ``small`` sequence (12 cameras, 324x243, 16 spp) is
synthesized into ``<out>/sequence``, validated, and ``<out>/contact_sheet.png`` shows its 12
views of one frame with person outlines. Finally (``score_demo`` hook) the baseline trackers
are run and scored on it (``<out>/bench/results.csv``) and the leaderboard page is written
(``<out>/leaderboard/leaderboard.html``).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from mhhi.skeleton import dof_index


def facing_pair(a, b, gap: float = 0.75) -> tuple[np.ndarray, np.ndarray]:
    """Poses for two actors standing ``gap`` metres apart face to face, right hands reaching out."""
    pa, pb = a.rest_pose(), b.rest_pose()
    pa[:2], pb[:2] = (-gap / 2, 0.0), (gap / 2, 0.0)
    pa[dof_index("pelvis_yaw")] = -np.pi / 2  # face +X
    pb[dof_index("pelvis_yaw")] = np.pi / 2  # face -X
    for p in (pa, pb):
        p[dof_index("shoulder_l_raise")] = np.deg2rad(-80)
        p[dof_index("shoulder_r_raise")] = np.deg2rad(-45)
        p[dof_index("shoulder_r_swing")] = np.deg2rad(70)
        p[dof_index("elbow_r_flex")] = np.deg2rad(25)
        p[dof_index("elbow_l_flex")] = np.deg2rad(20)
    return pa, pb


def studio_views(actors, poses, rig, cameras=(0, 3, 6, 9)) -> np.ndarray:
    """Both actors rasterised together into some studio cameras, each tinted by person."""
    from mhhi.app.preview import PART_COLORS, label
    from mhhi.raster import rasterize, shade

    verts = [a.skin(p) for a, p in zip(actors, poses)]
    offs = np.cumsum([0] + [len(v) for v in verts])[:-1]
    V = np.concatenate(verts)
    F = np.concatenate([a.faces + o for a, o in zip(actors, offs)])
    tint = [np.array([0.35, 0.55, 1.0]), np.array([1.0, 0.45, 0.35])]
    colors = np.concatenate([0.5 * PART_COLORS[a.face_parts] + 0.5 * tint[i % 2] for i, a in enumerate(actors)])
    tiles = []
    for c in cameras:
        cam = rig[c]
        tiles.append(label(shade(rasterize(cam, V, F), V, F, cam, face_colors=colors), cam.name))
    top = np.concatenate(tiles[: len(tiles) // 2], 1)
    bottom = np.concatenate(tiles[len(tiles) // 2:], 1)
    return np.concatenate([top, bottom], 0)


def run_demo(out: str | Path = "out/demo", synth_demo=None, score_demo=None) -> int:
    """Run the demo into ``out``. ``synth_demo(out) -> dict`` (``mhhi.app.synth_cmd.demo_sequence``)
    adds the rendered sequence and its contact sheet; ``score_demo(out, sequence) -> dict``
    (``mhhi.app.demo_score.score_demo``) scores trackers on it and writes the leaderboard page;
    without them only the core part runs."""
    import cv2

    from mhhi.synth.actors.generator import generate_actor
    from mhhi.app.actor_tools import write_actor_sheet
    from mhhi.atomic import write_image_atomic
    from mhhi.calibration_io import write_easymocap
    from mhhi.camera import rig_preset
    from mhhi.synth.actors.proportions import ShapeParams

    out = Path(out)
    t0 = time.perf_counter()
    print("mhhi demo: generating two procedural actors ...", flush=True)
    actors = [
        generate_actor("A", ShapeParams(height=1.80, build=0.55, femininity=0.0), seed=1),
        generate_actor("B", ShapeParams(height=1.66, build=0.40, femininity=1.0), seed=2),
    ]
    for a in actors:
        a.save(out / "actors" / a.name, overwrite=True)
        print(f"  actor {a.name}: {a.n_vertices} vertices, {len(a.faces)} faces, stature "
              f"{a.vertices[:, 2].max():.3f} m, outfit {a.clothing.top}/{a.clothing.bottom} -> {out / 'actors' / a.name}")
    rig = rig_preset("studio")
    write_easymocap(rig, out / "calibration")
    print(f"  studio rig: {len(rig)} cameras at {rig[0].width}x{rig[0].height} -> {out / 'calibration'}")
    sheet = write_actor_sheet(actors, out / "actors.png")
    print(f"  picture: {sheet}")
    small = rig_preset("small")
    views = studio_views(actors, facing_pair(*actors), small)
    write_image_atomic(out / "studio_views.png", cv2.cvtColor(views, cv2.COLOR_RGB2BGR))
    print(f"  picture: {out / 'studio_views.png'}")
    if synth_demo is not None:
        print("mhhi demo: synthesizing a 10-frame 'small' sequence (12 cameras, Mitsuba) ...", flush=True)
        r = synth_demo(out)
        print(f"  sequence: {r['sequence']} ({r['report']}; motion: {r['motion']}; {r['seconds']:.0f} s)")
        print(f"  picture: {r['contact_sheet']} (all 12 views of frame {r['frame']}, person outlines)")
        if score_demo is not None:
            print("mhhi demo: tracking and scoring the baseline trackers and the reference tracker liu2011 on it ...", flush=True)
            s = score_demo(out, r["sequence"])
            rk = s["ranking"]
            for row in rk.itertuples(index=False):
                print(f"  #{row.rank} {row.tracker:<20} marker error {row.marker_mean_mm:7.1f} mm   "
                      f"MPJPE {row.mpjpe_mm:7.1f} mm   IoU {getattr(row, 'iou', float('nan')):.3f}")
            for seq_name, trk, err in s["failures"]:
                print(f"  FAILED {trk} on {seq_name}: {err}")
            print(f"  results: {s['results']}")
            print(f"  leaderboard page: {s['html']} (Markdown: {s['markdown']})")
    print(f"mhhi demo: done in {time.perf_counter() - t0:.0f} s.")
    return 0
