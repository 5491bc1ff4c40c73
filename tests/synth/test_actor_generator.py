"""Procedural actors end to end: determinism, variety, UV atlas, clothing texture that SIFT
can use, and the 38 marker sites at their anatomical landmarks."""
import cv2
import numpy as np
import pytest

from mhhi.synth.actors.generator import generate_actor
from mhhi.markers import MARKER_SITES, N_MARKERS
from mhhi.synth.actors.proportions import ShapeParams
from mhhi.skeleton import PARTS
from mhhi.synth.actors.uv import GRID


@pytest.fixture(scope="module")
def actor_a():
    return generate_actor("A", ShapeParams(height=1.8, femininity=0.0), seed=1)


@pytest.fixture(scope="module")
def actor_b():
    return generate_actor("B", None, seed=2)


def test_same_seed_same_actor(actor_a):
    again = generate_actor("A", ShapeParams(height=1.8, femininity=0.0), seed=1)
    np.testing.assert_array_equal(again.vertices, actor_a.vertices)
    np.testing.assert_array_equal(again.weights, actor_a.weights)
    np.testing.assert_array_equal(again.texture, actor_a.texture)
    np.testing.assert_array_equal(again.markers.vertex_ids, actor_a.markers.vertex_ids)


def test_different_seeds_look_different(actor_a, actor_b):
    assert actor_a.meta["shape"] != actor_b.meta["shape"]
    assert actor_a.clothing.to_dict() != actor_b.clothing.to_dict()
    diff = np.abs(actor_a.texture.astype(int) - actor_b.texture.astype(int)).mean()
    assert diff > 20  # grey levels: different colours and patterns


def test_stature_and_floor(actor_a):
    assert actor_a.vertices[:, 2].max() == pytest.approx(1.8, rel=0.01)
    assert abs(actor_a.vertices[:, 2].min()) < 0.002


def test_every_part_has_vertices(actor_a):
    counts = np.bincount(actor_a.vertex_parts, minlength=len(PARTS))
    assert np.all(counts > 20), dict(zip(PARTS, counts))


def test_uv_faces_stay_inside_their_part_tile(actor_a):
    uv = actor_a.uv
    assert uv.min() >= 0 and uv.max() <= 1
    tile = np.floor(uv * GRID).astype(int)  # (F, 3, 2)
    idx = tile[..., 1] * GRID + tile[..., 0]
    assert np.all(idx == idx[:, :1]), "a face spans two tiles"
    np.testing.assert_array_equal(idx[:, 0], actor_a.face_parts)


def test_clothing_texture_gives_sift_features_on_the_body(actor_a):
    from mhhi.app.preview import render_actor

    img = render_actor(actor_a, actor_a.vertices, "front", "texture", size=(600, 600))
    gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    body = np.any(img < 250, axis=2)
    kps = cv2.SIFT_create().detect(gray, body.astype(np.uint8) * 255)
    assert len(kps) > 150, len(kps)


def test_markers_land_on_their_parts_and_sides(actor_a, actor_b):
    for a in (actor_a, actor_b):
        ids = a.markers.vertex_ids
        assert len(set(ids.tolist())) == N_MARKERS
        parts = a.vertex_parts[ids]
        pos = a.vertices[ids]
        pelvis = a.skeleton.rest_joints[0]
        for site, part, p in zip(MARKER_SITES, parts, pos):
            assert PARTS[part] in site.part.split("|"), (a.name, site.name, PARTS[part])
            if site.name[0] == "L":
                assert p[0] < pelvis[0], site.name  # person's left is -X
            if site.name[0] == "R":
                assert p[0] > pelvis[0], site.name
        named = dict(zip(a.markers.names, pos))
        assert named["LFHD"][1] > named["LBHD"][1]  # front of the head is +Y
        assert named["STRN"][1] > named["T10"][1]
        assert named["LASI"][1] > named["LPSI"][1]
        assert named["LTOE"][1] > named["LHEE"][1]
        assert named["LFHD"][2] > named["C7"][2] > named["STRN"][2] > named["LASI"][2] > named["LKNE"][2] > named["LANK"][2]


def test_markers_follow_the_skin(actor_a):
    pose = actor_a.rest_pose()
    pose[3] = 0.5  # yaw
    pose[:3] += [1.0, 2.0, 0.0]
    v = actor_a.skin(pose)
    np.testing.assert_allclose(actor_a.marker_positions(pose), v[actor_a.markers.vertex_ids])


def test_bad_face_budget_is_rejected():
    with pytest.raises(ValueError, match="target_faces"):
        generate_actor("A", seed=0, target_faces=100)


def test_texture_is_periodic_across_the_uv_seam(actor_a, actor_b):
    """The tile holds φ in [0, 1 + WRAP]; columns φ and φ + 1 must show the same cloth, so
    faces straddling the seam are textured seamlessly."""
    from mhhi.synth.actors.uv import tile_coordinates

    for a in (actor_a, actor_b):
        tile = a.texture.shape[0] // GRID
        phi, _ = tile_coordinates(tile)
        phi = phi[0]
        for part in ("torso", "thigh_l", "upper_arm_r"):
            k = PARTS.index(part)
            r, c = divmod(k, GRID)
            t = a.texture[r * tile:(r + 1) * tile, c * tile:(c + 1) * tile].astype(float)
            i0 = int(np.argmin(np.abs(phi - 0.05)))
            i1 = int(np.argmin(np.abs(phi - 1.05)))
            seam = np.abs(t[:, i0] - t[:, i1]).mean()
            neighbours = np.abs(t[:, i0] - t[:, i0 + 1]).mean()  # fabric grain + pattern edges
            assert seam < 1.5 * neighbours + 2, (a.name, part, seam, neighbours)
