"""The demo's clip (``mhhi.app.demo.DEMO_CLIP``): its measurements on hand-computed cases, its
validation, and, on its ground-truth motion for several seeds (generated as the synthesizer
does, without rendering), real motion and contact."""
import numpy as np
import pytest

from mhhi.app.demo import DEMO_CLIP, DemoClip, mean_joint_speed, surface_distance_mm


def _translated(actor, n_frames, step):
    """(n_frames, 2, 39): the rest pose for both persons, the pelvis moved by ``step`` (3,) per frame."""
    p = np.repeat(actor.rest_pose()[None, None], 2, 1).repeat(n_frames, 0)
    p[:, :, :3] += np.arange(n_frames)[:, None, None] * np.asarray(step)
    return p


def test_mean_joint_speed_of_a_translation_is_its_speed(capsule_actor):
    # every joint moves by |step| per frame, so at fps frames per second the speed is |step| * fps
    poses = _translated(capsule_actor, 5, [0.03, 0.04, 0.0])
    assert mean_joint_speed([capsule_actor, capsule_actor], poses, fps=44.0) == pytest.approx(0.05 * 44.0)
    assert mean_joint_speed([capsule_actor, capsule_actor], _translated(capsule_actor, 3, [0, 0, 0]), fps=44.0) == 0.0


def test_mean_joint_speed_needs_two_frames(capsule_actor):
    with pytest.raises(ValueError, match="poses must be"):
        mean_joint_speed([capsule_actor, capsule_actor], _translated(capsule_actor, 1, [0, 0, 0]), fps=44.0)


def test_surface_distance_of_one_body_and_its_translate(capsule_actor):
    # a body and its copy moved by d along X: the gap is at most d and at least d minus the body's X extent
    d = 3.0
    poses = np.repeat(capsule_actor.rest_pose()[None, None], 2, 1).repeat(2, 0)
    poses[1, 1, 0] += d
    extent = np.ptp(capsule_actor.skin(poses[0, 0])[:, 0])
    dist = surface_distance_mm([capsule_actor, capsule_actor], poses)
    assert dist[0] <= 0.0  # frame 0: the two copies coincide, so they touch
    assert (d - extent) * 1000.0 <= dist[1] <= d * 1000.0


@pytest.mark.parametrize("field, value", [("n_frames", 1), ("spp", 0), ("seed", -1), ("n_frames", 2.5), ("interaction", 3)])
def test_demo_clip_rejects_bad_numbers_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"DemoClip.{field}"):
        DemoClip(**{field: value})


@pytest.mark.parametrize("field, value", [("interaction", "no-such-dance"), ("interaction", "walk-around"), ("preset", "huge")])
def test_demo_clip_rejects_unknown_or_contactless_names(field, value):
    # the demo is of close interaction: an interaction without contact (walk-around) is refused too
    with pytest.raises(ValueError, match=f"DemoClip.{field}"):
        DemoClip(**{field: value}).synth_config()


def test_demo_clip_config_is_the_rendered_one():
    cfg = DEMO_CLIP.synth_config()
    assert (cfg.interaction, cfg.n_frames, cfg.seed, cfg.preset, cfg.spp) == (
        DEMO_CLIP.interaction, DEMO_CLIP.n_frames, DEMO_CLIP.seed, DEMO_CLIP.preset, DEMO_CLIP.spp)
    assert len(cfg.rig()) == 12


@pytest.fixture(scope="module")
def demo_actors():
    from mhhi.synth.pipeline import generate_actors

    return generate_actors(DEMO_CLIP.synth_config())


#: Real motion: a pair standing still (breathing, a slow reach) moves its joints by a few cm/s,
#: a walk by about 1 m/s.
MIN_JOINT_SPEED = 0.15  # m/s
#: Holding the first frame (the ``frozen`` baseline) must miss by far more than a tracker's few mm.
MIN_FROZEN_ERROR_MM = 20.0


@pytest.mark.slow  # generates the demo's two full-size actors and three clips of motion (no rendering)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_demo_clip_moves_and_touches_whatever_the_seed(demo_actors, seed):
    from mhhi.metrics.markers import marker_errors
    from mhhi.synth.pipeline import generate_motion

    clip = DemoClip(interaction=DEMO_CLIP.interaction, n_frames=DEMO_CLIP.n_frames, seed=seed,
                    preset=DEMO_CLIP.preset, spp=DEMO_CLIP.spp)
    cfg = clip.synth_config()
    poses, _ = generate_motion(cfg, demo_actors)  # the motion synthesize() renders
    assert poses.shape == (clip.n_frames, 2, 39)
    assert mean_joint_speed(demo_actors, poses, cfg.fps) > MIN_JOINT_SPEED
    assert np.any(surface_distance_mm(demo_actors, poses) <= 0.0), "the two bodies never touch"
    # the frozen baseline's marker error: each marker against its nearest vertex of the first
    # frame (marker_errors' default pairing), that vertex held still
    errs = []
    for k, a in enumerate(demo_actors):
        verts = a.skin(poses[:, k])
        markers = np.stack([a.marker_positions(p, v) for p, v in zip(poses[:, k], verts)])
        held = np.repeat(verts[:1], len(verts), 0)
        errs.append(marker_errors(markers, held))
    assert np.nanmean(np.concatenate(errs, 1)) * 1000.0 > MIN_FROZEN_ERROR_MM
