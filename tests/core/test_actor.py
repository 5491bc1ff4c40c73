"""Actor container: derived parts, render arrays, and the actor folder round trip."""
import json

import numpy as np
import pytest

from mhhi.actor import Actor, ActorError
from mhhi.markers import N_MARKERS, MarkerSet
from mhhi.outfit import PATTERNS, Clothing, PartClothing
from mhhi.skeleton import JOINT_PART, N_JOINTS, PARTS


def some_clothing(rng) -> Clothing:
    """A clothing description with random colours, patterns and seeds on every part."""
    parts = {p: PartClothing("tshirt", tuple(rng.random(3)), tuple(rng.random(3)), str(rng.choice(PATTERNS)),
                             float(rng.uniform(0.04, 0.14)), int(rng.integers(2**31))) for p in PARTS}
    return Clothing(parts, top="longsleeve", bottom="shorts")


@pytest.fixture
def dressed(capsule_actor, rng):
    a = capsule_actor
    a.uv = rng.random((len(a.faces), 3, 2))
    a.texture = rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    a.clothing = some_clothing(rng)
    a.markers = MarkerSet(rng.integers(0, a.n_vertices, N_MARKERS), np.full(N_MARKERS, 0.01))
    a.meta = {"source": "test", "seed": 7}
    return a


def test_vertex_parts_follow_the_largest_weight(capsule_actor):
    bone = np.argmax(capsule_actor.weights, 1)
    np.testing.assert_array_equal(capsule_actor.vertex_parts, np.asarray(JOINT_PART)[bone])


def test_render_arrays_reproduce_corners(dressed):
    vid, uv, faces = dressed.render_arrays()
    np.testing.assert_array_equal(vid[faces], dressed.faces)
    np.testing.assert_allclose(uv[faces], dressed.uv)
    assert len(vid) <= 3 * len(dressed.faces)


def test_save_load_round_trip_is_exact(dressed, tmp_path, rng):
    dressed.save(tmp_path / "A")
    back = Actor.load(tmp_path / "A")
    np.testing.assert_array_equal(back.vertices, dressed.vertices)
    np.testing.assert_array_equal(back.faces, dressed.faces)
    np.testing.assert_array_equal(back.weights, dressed.weights)
    np.testing.assert_allclose(back.uv, dressed.uv, atol=1e-7)
    np.testing.assert_array_equal(back.texture, dressed.texture)
    np.testing.assert_array_equal(back.markers.vertex_ids, dressed.markers.vertex_ids)
    assert back.clothing.to_dict() == dressed.clothing.to_dict()
    assert back.meta == dressed.meta and back.skinning == dressed.skinning
    np.testing.assert_allclose(back.skeleton.rest_joints, dressed.skeleton.rest_joints)
    pose = dressed.rest_pose() + rng.normal(size=39) * 0.3
    np.testing.assert_array_equal(back.skin(pose), dressed.skin(pose))
    np.testing.assert_allclose(back.marker_positions(pose), dressed.marker_positions(pose))


def test_save_refuses_to_overwrite(dressed, tmp_path):
    dressed.save(tmp_path / "A")
    before = (tmp_path / "A" / "actor.json").read_bytes()
    with pytest.raises(ActorError, match="already exists"):
        dressed.save(tmp_path / "A")
    assert (tmp_path / "A" / "actor.json").read_bytes() == before


def test_load_errors_name_the_file(dressed, tmp_path):
    with pytest.raises(ActorError, match="actor.json"):
        Actor.load(tmp_path / "missing")
    dressed.save(tmp_path / "A")
    (tmp_path / "A" / "mesh.npz").write_bytes(b"garbage")
    with pytest.raises(ActorError, match=r"mesh\.npz"):
        Actor.load(tmp_path / "A")
    dressed.save(tmp_path / "B")
    doc = json.loads((tmp_path / "B" / "actor.json").read_text())
    doc["version"] = 99
    (tmp_path / "B" / "actor.json").write_text(json.dumps(doc))
    with pytest.raises(ActorError, match="version"):
        Actor.load(tmp_path / "B")


def test_invalid_arrays_are_rejected(capsule_actor):
    a = capsule_actor
    with pytest.raises(ActorError, match="weights must be"):
        Actor("X", a.skeleton, a.vertices, a.faces, np.ones((a.n_vertices, N_JOINTS)))
    with pytest.raises(ActorError, match="faces must be"):
        Actor("X", a.skeleton, a.vertices, a.faces + a.n_vertices, a.weights)


def test_marker_offset_moves_along_the_normal(dressed):
    pose = dressed.rest_pose()
    with_offset = dressed.marker_positions(pose)
    dressed.markers = MarkerSet(dressed.markers.vertex_ids, np.zeros(N_MARKERS))
    on_skin = dressed.marker_positions(pose)
    np.testing.assert_allclose(np.linalg.norm(with_offset - on_skin, axis=1), 0.01, atol=1e-12)
