"""Two-person interaction generators (synth/interactions.py) and body contact (synth/contact.py)."""
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from mhhi.skeleton import JOINTS, within_limits
from synth.contact import PENETRATION_TOLERANCE, interpenetration, resolve_by_separation
from synth.interactions import INTERACTIONS, MotionClip, generate_interaction

FPS = 44.0
N = 40
#: joint speed bound (m/s) between consecutive frames; fast arm moves stay below ~4 m/s
MAX_JOINT_SPEED = 5.0
CONTACT = [n for n in INTERACTIONS if INTERACTIONS[n].contact]


# ----------------------------------------------------------------------------- interpenetration
def _sphere(centre, r=0.1, sub=3):
    s = trimesh.creation.icosphere(subdivisions=sub, radius=r)
    return SimpleNamespace(faces=s.faces), s.vertices + np.asarray(centre)


def test_spheres_overlapping_depth():
    a, va = _sphere([0, 0, 0])
    b, vb = _sphere([0.15, 0, 0])
    depth, dist = interpenetration(a, va, b, vb)
    # deepest vertex: A's pole at x = 0.1 lies 0.05 inside B (and B's pole inside A)
    assert depth.shape == (1,)
    assert abs(depth[0] - 0.05) < 0.003
    assert dist[0] == pytest.approx(-depth[0])


def test_spheres_apart_zero_depth_and_gap():
    a, va = _sphere([0, 0, 0])
    b, vb = _sphere([0.0, 0.0, 0.35])
    depth, dist = interpenetration(a, va, b, vb)
    assert depth[0] == 0.0
    assert dist[0] == pytest.approx(0.15, abs=1e-6)  # both poles are vertices
    # batched frames: a second frame touching at 0.02 m gap, a third overlapping by 0.03
    vb2 = np.stack([vb, vb - [0, 0, 0.13], vb - [0, 0, 0.2]])
    va2 = np.stack([va] * 3)
    depth, dist = interpenetration(a, va2, b, vb2)
    np.testing.assert_allclose(depth, [0, 0, 0.05], atol=0.003)
    np.testing.assert_allclose(dist[:2], [0.15, 0.02], atol=1e-6)


def test_resolution_pushes_overlapping_bodies_apart(actors):
    a, b = actors
    pa, pb = a.rest_pose(), b.rest_pose()
    pa[:2], pb[:2] = (0.0, -0.05), (0.0, 0.05)  # one T-pose 10 cm behind the other: deep overlap
    poses = np.stack([np.stack([pa, pb])] * 3)
    before, _ = interpenetration(a, a.skin(poses[:, 0]), b, b.skin(poses[:, 1]))
    assert before.min() > 0.05
    out, depth, dist = resolve_by_separation(actors, poses)
    assert np.all(depth <= PENETRATION_TOLERANCE)
    again, _ = interpenetration(a, a.skin(out[:, 0]), b, b.skin(out[:, 1]))
    np.testing.assert_allclose(again, depth)
    assert np.all(out[:, 1, 1] - out[:, 0, 1] > 0.15)  # moved apart along y
    np.testing.assert_allclose(out[:, :, 0], poses[:, :, 0])


# ----------------------------------------------------------------------------- generators
@pytest.fixture(scope="module")
def actors():
    from mhhi.actor_generator import generate_actor
    from mhhi.proportions import ShapeParams

    return (generate_actor("A", ShapeParams(height=1.80, build=0.55, femininity=0.0), seed=1),
            generate_actor("B", ShapeParams(height=1.66, build=0.40, femininity=1.0), seed=2))


@pytest.fixture(scope="module")
def clips(actors):
    return {n: generate_interaction(n, actors, N, fps=FPS, seed=0) for n in INTERACTIONS}


def test_registry_names():
    assert {"handshake", "dance", "walk-around"} <= set(INTERACTIONS)


def test_unknown_name_and_param(actors):
    with pytest.raises(ValueError, match="valid names:.*handshake"):
        generate_interaction("tango", actors, 4)
    with pytest.raises(ValueError, match="'wobble'"):
        generate_interaction("handshake", actors, 4, wobble=1)


@pytest.mark.parametrize("name", sorted(INTERACTIONS))
def test_clip_shape_limits_floor(name, clips, actors):
    c = clips[name]
    assert isinstance(c, MotionClip) and c.name == name and c.fps == FPS and c.seed == 0
    assert c.poses.shape == (N, 2, 39) and c.poses.dtype == np.float64
    assert c.penetration_mm.shape == (N,) and c.contact_mm.shape == (N,)
    assert np.all(within_limits(c.poses))
    for k, actor in enumerate(actors):
        zmin = actor.skin(c.poses[:, k])[..., 2].min(axis=-1)
        assert zmin.min() >= -0.01, f"{name}: actor {k} below the floor ({zmin.min():.3f} m)"
        assert zmin.max() <= 0.02, f"{name}: actor {k} floats ({zmin.max():.3f} m)"


@pytest.mark.parametrize("name", sorted(INTERACTIONS))
def test_clip_smooth(name, clips, actors):
    c = clips[name]
    for k, actor in enumerate(actors):
        J = actor.joints(c.poses[:, k])
        speed = np.linalg.norm(np.diff(J, axis=0), axis=-1) * c.fps
        f, j = np.unravel_index(speed.argmax(), speed.shape)
        assert speed.max() < MAX_JOINT_SPEED, f"{name}: actor {k} {JOINTS[j]} at {speed.max():.2f} m/s (frame {f})"
    # the generated motion actually moves
    assert np.abs(np.diff(c.poses[:, :, 3:], axis=0)).max() > 1e-3


@pytest.mark.parametrize("name", sorted(INTERACTIONS))
def test_penetration_within_tolerance_and_recorded(name, clips, actors):
    c = clips[name]
    a, b = actors
    depth, dist = interpenetration(a, a.skin(c.poses[:, 0]), b, b.skin(c.poses[:, 1]))
    np.testing.assert_allclose(c.penetration_mm, depth * 1000)
    np.testing.assert_allclose(c.contact_mm, dist * 1000)
    assert np.all(c.penetration_mm <= PENETRATION_TOLERANCE * 1000 + 1e-9)


@pytest.mark.parametrize("name", CONTACT)
def test_contact_interactions_touch(name, clips):
    c = clips[name]
    assert c.contact_mm.min() < 50.0, f"{name}: bodies never closer than {c.contact_mm.min():.1f} mm"


def test_walk_around_keeps_distance(clips):
    c = clips["walk-around"]
    assert c.contact_mm.min() > 100.0
    # they walk: each pelvis travels at a walking pace
    v = np.linalg.norm(np.diff(c.poses[:, :, :2], axis=0), axis=-1) * c.fps
    assert 0.4 < v.mean() < 1.5


@pytest.mark.parametrize("name", sorted(INTERACTIONS))
def test_deterministic_and_seeded(name, actors):
    x = generate_interaction(name, actors, 8, seed=3)
    y = generate_interaction(name, actors, 8, seed=3)
    z = generate_interaction(name, actors, 8, seed=4)
    np.testing.assert_array_equal(x.poses, y.poses)
    assert not np.allclose(x.poses, z.poses)


def test_bvh_interaction_keeps_the_recorded_relation(tmp_path):
    """Two copies of the CMU file, the second shifted 1 m along BVH x: the retargeted pelvises
    stay exactly that far apart (one shared world transform), and poses respect the limits."""
    from pathlib import Path

    from mhhi.actor_generator import generate_actor
    from mhhi.skeleton import within_limits
    from synth.bvh import read_bvh, write_bvh
    from synth.interactions import generate_interaction

    src = Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "mocap" / "cmu_19_01.bvh"
    if not src.exists():
        pytest.skip(f"fixture {src} not present")
    m = read_bvh(src)
    root_x = m.channels[0].index("Xposition")  # the root's channels come first in a motion line
    m.motion[:, root_x] += 1.0 / 0.056444  # one metre in CMU units
    shifted = tmp_path / "shifted.bvh"
    write_bvh(shifted, m)
    actors = [generate_actor("A", seed=11, target_faces=5000), generate_actor("B", seed=12, target_faces=5000)]
    clip = generate_interaction("bvh", actors, 12, fps=44.0, files=[src, shifted])
    assert clip.poses.shape == (12, 2, 39) and np.all(within_limits(clip.poses))
    d = clip.poses[:, 1, :2] - clip.poses[:, 0, :2]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-4)
    with pytest.raises(ValueError, match="files"):
        generate_interaction("bvh", actors, 12)
