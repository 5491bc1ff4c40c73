"""The preview rasteriser against hand-computed coverage and depth."""
import numpy as np

from mhhi.camera import Camera
from mhhi.raster import depth_map, rasterize


def _cam():
    K = np.array([[100.0, 0, 49.5], [0, 100.0, 49.5], [0, 0, 1]])
    return Camera("c", K, np.zeros(5), np.eye(3), np.zeros(3), 100, 100)


def _square(half, z):
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def test_square_covers_the_hand_computed_pixels():
    # x in [-0.5, 0.5] at z = 2 projects to u in [24.5, 74.5]: pixel centres 25..74
    v, f = _square(0.5, 2.0)
    r = rasterize(_cam(), v, f)
    expected = np.zeros((100, 100), bool)
    expected[25:75, 25:75] = True
    np.testing.assert_array_equal(r.mask, expected)
    np.testing.assert_allclose(r.depth[r.mask], 2.0)
    np.testing.assert_allclose(r.bary[r.mask].sum(-1), 1.0)


def test_nearer_surface_wins():
    v1, f1 = _square(0.5, 2.0)
    v2, f2 = _square(0.2, 1.0)
    r = rasterize(_cam(), np.concatenate([v1, v2]), np.concatenate([f1, f2 + 4]))
    # the small square at z = 1 covers u in [29.5, 69.5]: centres 30..69
    assert set(np.unique(r.face_id[30:70, 30:70])) <= {2, 3}
    np.testing.assert_allclose(r.depth[30:70, 30:70], 1.0)
    assert set(np.unique(r.face_id[25:30, 25:75])) <= {0, 1}


def test_behind_camera_is_not_drawn():
    v, f = _square(0.5, -2.0)
    assert not rasterize(_cam(), v, f).mask.any()


def test_depth_map_equals_the_full_rasteriser():
    """depth_map draws only the projected bounding box, without face ids: the same depth,
    bit for bit, for a body mesh in view, one partly outside the image, one partly behind the
    camera, and one wholly outside."""
    import trimesh

    cam = _cam()
    rng = np.random.default_rng(0)
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.4)
    for centre in ([0.0, 0.0, 2.0], [0.45, -0.3, 1.5], [0.0, 0.0, 0.2], [5.0, 0.0, 2.0]):
        v = sphere.vertices * (1 + 0.1 * rng.random((len(sphere.vertices), 1))) + centre
        ref = rasterize(cam, v, sphere.faces).depth
        got = depth_map(cam, v, sphere.faces)
        np.testing.assert_array_equal(got, ref)
    assert np.isfinite(depth_map(cam, sphere.vertices + [0.45, -0.3, 1.5], sphere.faces)).any()
    assert not np.isfinite(depth_map(cam, sphere.vertices + [5.0, 0.0, 2.0], sphere.faces)).any()


def test_depth_crop_is_the_map_inside_it_and_inf_outside():
    import trimesh

    from mhhi.raster import depth_crop

    cam = _cam()
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.4)
    for centre in ([0.0, 0.0, 2.0], [0.45, -0.3, 1.5]):
        v = sphere.vertices + centre
        full = rasterize(cam, v, sphere.faces).depth
        crop, x0, y0 = depth_crop(cam, v, sphere.faces)
        assert 0 < crop.size < full.size
        np.testing.assert_array_equal(crop, full[y0:y0 + crop.shape[0], x0:x0 + crop.shape[1]])
        rest = full.copy()
        rest[y0:y0 + crop.shape[0], x0:x0 + crop.shape[1]] = np.inf
        assert not np.isfinite(rest).any()
    crop, _, _ = depth_crop(cam, sphere.vertices + [5.0, 0.0, 2.0], sphere.faces)
    assert crop.size == 0


def test_rasterize_2d_covers_pixel_centres_with_barycentrics():
    """A right triangle (0,0), (4,0), (0,4) in a 6x6 image covers the pixel centres with
    x + y <= 4 (15 of them), and the barycentric weights rebuild each centre."""
    from mhhi.raster import rasterize_2d

    corners = np.array([[[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]]])
    fid, bary = rasterize_2d(corners, 6, 6)
    ys, xs = np.mgrid[0:6, 0:6]
    assert np.array_equal(fid == 0, xs + ys <= 4) and (fid[xs + ys > 4] == -1).all()
    rebuilt = np.einsum("hwk,kc->hwc", bary, corners[0])
    assert np.allclose(rebuilt[fid == 0], np.stack([xs, ys], -1)[fid == 0])
