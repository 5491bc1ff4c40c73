"""mhhi.tracker.overlay: the inspection pictures of an estimate (tint, mesh outline, skeleton)."""
import numpy as np
import pytest

from mhhi.camera import Camera
from mhhi.raster import rasterize
from mhhi.tracker.overlay import PERSON_TINT, draw_estimate, label_tint, tile


@pytest.fixture
def view(capsule_actor):
    cam = Camera.look_at("c", [0.0, -3.5, 1.0], [0.0, 0.0, 0.9], width=320, height=240, fov_x_deg=50)
    pose = capsule_actor.rest_pose()
    return cam, capsule_actor, pose


def test_label_tint_blends_by_alpha():
    rgb = np.full((2, 3, 3), 100, np.uint8)
    lab = np.array([[0, 1, 2], [0, 0, 1]])
    out = label_tint(rgb, lab, alpha=0.25)
    assert np.array_equal(out[0, 0], [100, 100, 100])
    assert np.array_equal(out[0, 1], np.rint(0.75 * 100 + 0.25 * PERSON_TINT[0]))
    assert np.array_equal(out[0, 2], np.rint(0.75 * 100 + 0.25 * PERSON_TINT[1]))


def test_outline_lies_on_the_projected_mask_boundary_and_joints_are_marked(view):
    cam, actor, pose = view
    img = draw_estimate(np.zeros((240, 320, 3), np.uint8), cam, [actor], [pose], min_width=1)
    assert img.shape == (240, 320, 3)
    bright = np.all(img == np.minimum(255, PERSON_TINT[0] + 80).astype(np.uint8), axis=2)
    assert bright.sum() > 100
    # every outline pixel has both mesh and background in its 3x3 window (an independent
    # rasterisation with face ids), and the mask interior far from the outline is untouched
    m = np.pad(rasterize(cam, actor.skin(pose), actor.faces).mask, 1)
    ys, xs = np.nonzero(bright)
    win = np.stack([m[ys + dy, xs + dx] for dy in range(3) for dx in range(3)], 1)
    assert np.all(win.any(1) & ~win.all(1))
    # each projected joint centre is painted white (filled circle drawn last)
    uv = np.rint(cam.project(actor.joints(pose))).astype(int)
    white = np.all(img[uv[:, 1], uv[:, 0]] == 255, axis=1)
    assert white.mean() > 0.8  # a neighbour's coloured ring may cover a centre where joints crowd


def test_small_views_are_enlarged_with_the_camera(view):
    cam, actor, pose = view
    img = draw_estimate(np.zeros((240, 320, 3), np.uint8), cam, [actor], [pose], min_width=600)
    assert img.shape == (480, 640, 3)
    uv = np.rint(cam.scaled(2).project(actor.joints(pose))).astype(int)
    assert np.all(img[uv[:, 1], uv[:, 0]] == 255, axis=1).mean() > 0.8


def test_two_people_get_their_own_colours_and_bad_input_is_refused(view):
    cam, actor, pose = view
    p2 = pose.copy()
    p2[0] += 0.6  # the second person 0.6 m to the side
    img = draw_estimate(np.zeros((240, 320, 3), np.uint8), cam, [actor, actor], [pose, p2], min_width=1)
    for k in range(2):
        assert np.all(img == np.minimum(255, PERSON_TINT[k] + 80).astype(np.uint8), axis=2).sum() > 100
    with pytest.raises(ValueError, match="rgb"):
        draw_estimate(np.zeros((240, 320), np.uint8), cam, [actor], [pose])


def test_tile_pads_to_a_grid():
    ims = [np.full((2, 3, 3), i, np.uint8) for i in range(3)]
    t = tile(ims)
    assert t.shape == (4, 6, 3)
    assert t[2, 3].tolist() == [0, 0, 0] and t[2, 0].tolist() == [2, 2, 2]
