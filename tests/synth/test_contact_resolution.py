"""Interpenetration of two bodies and its resolution by separation (mhhi.synth.contact)."""
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from mhhi.synth.contact import PENETRATION_TOLERANCE, interpenetration, resolve_by_separation


@pytest.fixture(scope="module")
def actors():
    from mhhi.synth.actors.generator import generate_actor
    from mhhi.synth.actors.proportions import ShapeParams

    return (generate_actor("A", ShapeParams(height=1.80, build=0.55, femininity=0.0), seed=1),
            generate_actor("B", ShapeParams(height=1.66, build=0.40, femininity=1.0), seed=2))


def _sphere(centre, r=0.1, sub=3):
    s = trimesh.creation.icosphere(subdivisions=sub, radius=r)
    return SimpleNamespace(faces=s.faces), s.vertices + np.asarray(centre)


def test_overlapping_spheres_depth_is_the_overlap():
    a, va = _sphere([0, 0, 0])
    b, vb = _sphere([0.15, 0, 0])
    depth, dist = interpenetration(a, va, b, vb)
    # deepest vertex: A's pole at x = 0.1 lies 0.05 inside B (and B's pole inside A)
    assert depth.shape == (1,)
    assert abs(depth[0] - 0.05) < 0.003
    assert dist[0] == pytest.approx(-depth[0])


def test_separate_spheres_have_no_depth_and_their_gap_as_distance():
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


def test_crumpled_patch_is_not_read_as_deep_inside():
    """A patch of A's surface turned inside out (its faces' winding reversed, as a crumpled
    patch of a refined mesh) makes the nearest-sample normal test call a sphere hovering 5 cm
    above it "inside"; the winding-number check rejects that."""
    a, va = _sphere([0, 0, 0])
    top = va[a.faces].mean(1)[:, 2] > 0.085
    faces = a.faces.copy()
    faces[top] = faces[top][:, ::-1]
    bad = SimpleNamespace(faces=faces)
    b, vb = _sphere([0, 0, 0.2], r=0.05)  # 5 cm above A's pole, not touching
    depth, dist = interpenetration(bad, va, b, vb)
    assert depth[0] == 0.0
    assert dist[0] == pytest.approx(0.05, abs=0.003)
    # and a real overlap with the same crumpled mesh is still measured (away from the patch)
    depth, _ = interpenetration(bad, va, b, vb + [0.12, 0, -0.2])  # 3 cm into A from the side
    assert depth[0] == pytest.approx(0.03, abs=0.004)
