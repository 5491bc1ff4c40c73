"""``mhhi demo`` (``make demo``): what the suite does today, end to end, in 2-3 minutes on 2 cores.

Two procedural actors are generated and saved, the paper's 12-camera studio is calibrated
and written as EasyMocap YAML, and two pictures show the actors (textures, body parts, a
posed body) and the two actors together in four studio views. Then (``synth_demo`` hook,
:func:`demo_sequence`) the demo clip :data:`DEMO_CLIP` is rendered with Mitsuba into
``<out>/sequence`` and validated, and ``<out>/contact_sheet.png`` shows its 12 views of one
frame with person outlines. Finally (``score_demo`` hook, :func:`mhhi.app.demo_score.score_demo`)
the baseline trackers and the reference tracker ``liu2011`` are run and scored on it
(``<out>/bench/results.csv``, an overlay of each run's last frame) and the leaderboard page is
written (``<out>/leaderboard/leaderboard.html``).

The demo clip is the first 12 frames (0.27 s at 44 fps) of ``dance`` on the ``small`` preset
(12 cameras, 324x243, 16 spp), chosen for what holds whatever the seed: the dance starts in a
two-hand hold (A's hands on B's, placed by inverse kinematics) with the pair swaying side to
side and bouncing in the knees from the first frame, and the turn is still ahead (the left
hands begin to let go at ``turn_start - 0.15`` = 0.2 s over a 0.45 s ramp, so they are still
almost fully joined on the last frame, 0.25 s; B's right arm rises from 0.35 s). So the hands
stay joined while the whole bodies move: holding the first frame (``frozen``) falls behind a
tracker that follows the motion, and the segmentation has two touching people to separate. A
later start would reach the turn, where the hands part, and make the motion generation longer.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mhhi.skeleton import dof_index

#: The demo's two actors (``mhhi.synth.actors.proportions.ShapeParams`` fields; seeds 1 and 2):
#: a taller male and a shorter female build, so the two are told apart at a glance.
DEMO_SHAPES: tuple[dict, dict] = ({"height": 1.80, "build": 0.55, "femininity": 0.0},
                                  {"height": 1.66, "build": 0.40, "femininity": 1.0})


@dataclass(frozen=True)
class DemoClip:
    """The sequence the demo renders and scores: frames ``0 .. n_frames - 1`` of the registered
    interaction ``interaction`` (``mhhi.synth.interactions``, one whose bodies touch), motion and renders seeded by
    ``seed``, on the synthesizer preset ``preset`` at ``spp`` samples per pixel, with the actors
    of :data:`DEMO_SHAPES`. Bad fields raise ValueError naming the field: the numbers when the
    clip is made, the interaction and preset names (against their registries) in
    :meth:`synth_config`, so importing this module does not import the synthesizer."""

    interaction: str = "dance"
    n_frames: int = 12
    seed: int = 0
    preset: str = "small"
    spp: int = 16

    def __post_init__(self) -> None:
        for key in ("interaction", "preset"):
            if not isinstance(getattr(self, key), str):
                raise ValueError(f"DemoClip.{key} must be a name, got {getattr(self, key)!r}")
        for key, low in (("n_frames", 2), ("seed", 0), ("spp", 1)):  # a speed needs two frames
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"DemoClip.{key} must be an integer >= {low}, got {v!r}")

    def synth_config(self):
        """The :class:`mhhi.synth.pipeline.SynthConfig` that renders this clip."""
        from mhhi.synth.interactions import INTERACTIONS
        from mhhi.synth.pipeline import PRESETS, SynthConfig

        touching = sorted(n for n, e in INTERACTIONS.items() if e.contact)  # a demo of close interaction
        if self.interaction not in touching:
            raise ValueError(f"DemoClip.interaction: {self.interaction!r} is not a registered interaction whose "
                             f"bodies touch ({', '.join(touching)})")
        if self.preset not in PRESETS:
            raise ValueError(f"DemoClip.preset: {self.preset!r} is not a synthesizer preset ({', '.join(sorted(PRESETS))})")
        return SynthConfig(preset=self.preset, interaction=self.interaction, n_frames=int(self.n_frames),
                           spp=int(self.spp), seed=int(self.seed), actor_shapes=DEMO_SHAPES,
                           name=f"demo-{self.interaction}")


#: The clip ``make demo`` renders (see the module docstring for why this one).
DEMO_CLIP = DemoClip()


def mean_joint_speed(actors, poses: np.ndarray, fps: float) -> float:
    """Mean joint speed of a clip, m/s: ``mean over t = 1..T-1, actors k, joints j of
    |J_kj(t) - J_kj(t-1)| * fps``, the joints ``J`` by forward kinematics of ``poses (T, K, 39)``."""
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[0] < 2 or poses.shape[1] != len(actors):
        raise ValueError(f"mean_joint_speed: poses must be (T >= 2, {len(actors)}, 39), got {poses.shape}")
    J = np.stack([a.joints(poses[:, k]) for k, a in enumerate(actors)], 1)  # (T, K, 17, 3)
    return float(np.linalg.norm(np.diff(J, axis=0), axis=-1).mean() * fps)


def surface_distance_mm(actors, poses: np.ndarray) -> np.ndarray:
    """(T,) smallest distance between the two skinned bodies per frame, mm, negative when they
    interpenetrate (:func:`mhhi.synth.contact.measure`); ``<= 0`` means the bodies touch."""
    from mhhi.synth.contact import measure

    _, dist = measure(actors, np.asarray(poses, dtype=np.float64))
    return dist * 1000.0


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


def wave_motion(actors, n_frames: int):
    """(n_frames, 2, 39) real poses without mhhi.synth.interactions: the two actors of
    :func:`facing_pair` stand face to face; over the first half their arms rise from
    the rest pose into the facing pose (linear interpolation of the arm angles, smoothstep in
    time), and the right forearm waves (elbow flexion +-20 degrees, one and a half periods over
    the clip, B half a period behind A)."""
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


def studio_views(actors, poses, rig, cameras=(0, 3, 6, 9)) -> np.ndarray:
    """Both actors rasterised together into some studio cameras, each tinted by person."""
    from mhhi.app.preview import PART_COLORS, label
    from mhhi.geometry import join_meshes
    from mhhi.raster import rasterize, shade

    verts = [a.skin(p) for a, p in zip(actors, poses)]
    V, F = join_meshes([(v, a.faces) for v, a in zip(verts, actors)])
    tint = [np.array([0.35, 0.55, 1.0]), np.array([1.0, 0.45, 0.35])]
    colors = np.concatenate([0.5 * PART_COLORS[a.face_parts] + 0.5 * tint[i % 2] for i, a in enumerate(actors)])
    tiles = []
    for c in cameras:
        cam = rig[c]
        tiles.append(label(shade(rasterize(cam, V, F), V, F, cam, face_colors=colors), cam.name))
    top = np.concatenate(tiles[: len(tiles) // 2], 1)
    bottom = np.concatenate(tiles[len(tiles) // 2:], 1)
    return np.concatenate([top, bottom], 0)


def demo_sequence(out, clip: DemoClip = DEMO_CLIP) -> dict:
    """The synthesizer part of ``make demo``: ``clip`` rendered into ``out/sequence`` and
    validated; a contact sheet of all its views of the middle frame with person outlines;
    the clip's mean joint speed and the frames on which the two bodies touch, measured on
    the ground truth read back. Returns what it did (paths, clip, measurements, seconds)."""
    import cv2

    from mhhi.atomic import write_image_atomic
    from mhhi.sequence import Sequence
    from mhhi.sequence_validate import validate_sequence
    from mhhi.synth.pipeline import synthesize
    from mhhi.synth.render import label_outlines

    out = Path(out)
    t0 = time.perf_counter()
    seq_dir = out / "sequence"
    synthesize(clip.synth_config(), seq_dir, workers=1, overwrite=True)
    report = validate_sequence(seq_dir, deep=True)
    report.raise_if_invalid()
    seq = Sequence.open(seq_dir)
    poses = seq.gt.poses()
    dist = surface_distance_mm(seq.actors, poses)
    f = seq.n_frames // 2
    tiles = []
    for c, name in enumerate(seq.camera_names):
        img = label_outlines(seq.image(c, f), seq.gt.person_labels(c, f))
        cv2.putText(img, name, (5, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(img)
    height, width = tiles[0].shape[:2]
    cols = 4
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    sheet = np.concatenate([np.concatenate(tiles[i:i + cols], 1) for i in range(0, len(tiles), cols)], 0)
    sheet_path = out / "contact_sheet.png"
    write_image_atomic(sheet_path, cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    return {"sequence": seq_dir, "contact_sheet": sheet_path, "frame": f, "clip": clip,
            "n_frames": seq.n_frames, "fps": seq.fps, "n_cameras": len(seq.camera_names), "resolution": (width, height),
            "mean_joint_speed": mean_joint_speed(seq.actors, poses, seq.fps),
            "touch_frames": int(np.sum(dist <= 0.0)), "min_distance_mm": float(dist.min()),
            "report": report.headline(), "seconds": time.perf_counter() - t0}


def run_demo(out: str | Path = "out/demo", synth_demo=None, score_demo=None) -> int:
    """Run the demo into ``out``. ``synth_demo(out) -> dict`` (:func:`demo_sequence`) adds the
    rendered clip and its contact sheet; ``score_demo(out, sequence) -> dict``
    (``mhhi.app.demo_score.score_demo``) scores trackers on it and writes the leaderboard page;
    without them only the actor and studio part runs."""
    import cv2

    from mhhi.app.actor_tools import write_actor_sheet
    from mhhi.atomic import write_image_atomic
    from mhhi.calibration_io import write_easymocap
    from mhhi.rig import rig_preset
    from mhhi.synth.actors.generator import generate_actor
    from mhhi.synth.actors.proportions import ShapeParams

    out = Path(out)
    t0 = time.perf_counter()
    print("mhhi demo: generating two procedural actors ...", flush=True)
    actors = [generate_actor(n, ShapeParams(**s), seed=sd) for n, s, sd in zip("AB", DEMO_SHAPES, (1, 2))]
    for a in actors:
        a.save(out / "actors" / a.name, overwrite=True)
        print(f"  actor {a.name}: {a.n_vertices} vertices, {len(a.faces)} faces, stature "
              f"{a.vertices[:, 2].max():.3f} m, outfit {a.clothing.top}/{a.clothing.bottom} -> {out / 'actors' / a.name}")
    rig = rig_preset("studio")
    write_easymocap(rig, out / "calibration")
    print(f"  studio rig: {len(rig)} cameras at {rig[0].width}x{rig[0].height} -> {out / 'calibration'}")
    sheet = write_actor_sheet(actors, out / "actors.png")
    print(f"  picture: {sheet} (the two actors: textures, body parts, a posed body)")
    small = rig_preset("small")
    views = studio_views(actors, facing_pair(*actors), small)
    write_image_atomic(out / "studio_views.png", cv2.cvtColor(views, cv2.COLOR_RGB2BGR))
    print(f"  picture: {out / 'studio_views.png'} (both actors in four studio cameras)")
    if synth_demo is not None:
        print("mhhi demo: rendering the demo clip with Mitsuba ...", flush=True)
        r = synth_demo(out)
        c, (w, h) = r["clip"], r["resolution"]
        print(f"  clip: '{c.interaction}' (seed {c.seed}), frames 0-{r['n_frames'] - 1} ({r['n_frames'] / r['fps']:.2f} s at "
              f"{r['fps']:g} fps), {r['n_cameras']} cameras at {w}x{h}, {c.spp} spp; mean joint speed "
              f"{r['mean_joint_speed']:.2f} m/s; the two bodies touch on {r['touch_frames']} of {r['n_frames']} frames")
        print(f"  sequence: {r['sequence']} ({r['report']}; {r['seconds']:.0f} s)")
        print(f"  picture: {r['contact_sheet']} (all {r['n_cameras']} views of frame {r['frame']}, person outlines)")
        if score_demo is not None:
            print("mhhi demo: tracking and scoring the baseline trackers and the reference tracker liu2011 on it ...", flush=True)
            s = score_demo(out, r["sequence"])
            rk = s["ranking"]
            print("  ranking by marker error (mean distance of the ground-truth markers to the estimated surface; lower is better):")
            for row in rk.itertuples(index=False):
                print(f"  #{row.rank} {row.tracker:<20} marker error {row.marker_mean_mm:7.1f} mm   "
                      f"MPJPE {row.mpjpe_mm:7.1f} mm   IoU {getattr(row, 'iou', float('nan')):.3f}")
            for seq_name, trk, err in s["failures"]:
                print(f"  FAILED {trk} on {seq_name}: {err}")
            err = dict(zip(rk["tracker"], rk["marker_mean_mm"]))
            if "liu2011" in err and "frozen" in err:
                print(f"  the reference tracker liu2011 is off by {err['liu2011']:.1f} mm; holding the first frame "
                      f"(frozen) by {err['frozen']:.1f} mm")
            print(f"  results: {s['results']}")
            for trk in ("liu2011", "frozen"):
                if trk in s["overlays"]:
                    print(f"  picture: {s['overlays'][trk]} ({trk}'s estimate on the last frame)")
            print(f"  leaderboard page: {s['html']} (Markdown: {s['markdown']}; plots in {Path(s['html']).parent / 'plots'})")
    print(f"mhhi demo: done in {time.perf_counter() - t0:.0f} s.")
    return 0
