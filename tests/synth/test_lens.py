"""Lens distortion by warping (mhhi.synth.lens): the remap tables against OpenCV's own distortion
model, and distorted renders against cv2.projectPoints of the actors' vertices.

A distorted camera is rendered as an undistorted pinhole camera (slightly larger, so that every
distorted pixel maps inside it) and resampled: colour bilinearly, labels and depth by nearest
pixel (exact integers, NaN kept)."""
import numpy as np
import pytest

import cv2
from mhhi.camera import Camera
from mhhi.rig import rig_preset
from mhhi.synth import lens

BARREL = (-0.28, 0.09, 0.0012, -0.0009, -0.01)
PINCUSHION = (0.12, 0.02, -0.001, 0.0015, 0.0)


def _cam(dist, width=324, height=243):
    return rig_preset("small", n_cameras=3, width=width, height=height, distortion=dist)[1]


@pytest.mark.parametrize("dist", [BARREL, PINCUSHION], ids=["barrel", "pincushion"])
def test_warp_maps_round_trip_through_opencv(dist):
    cam = _cam(dist)
    w = lens.lens_warp(cam)
    v = w.virtual
    assert not np.any(v.dist) and v.K[0, 0] == v.K[1, 1]
    assert w.map_x.shape == (cam.height, cam.width)
    # every distorted pixel samples inside the virtual image (with room for bilinear weights)
    assert w.map_x.min() >= 1 and w.map_x.max() <= v.width - 2
    assert w.map_y.min() >= 1 and w.map_y.max() <= v.height - 2
    # the virtual pixel's ray, projected by OpenCV with the distortion, lands on the pixel
    x = (w.map_x.astype(np.float64) - v.K[0, 2]) / v.K[0, 0]
    y = (w.map_y.astype(np.float64) - v.K[1, 2]) / v.K[1, 1]
    rays = np.stack([x, y, np.ones_like(x)], -1).reshape(-1, 1, 3)
    uv, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), cam.K, np.asarray(dist, np.float64))
    gu, gv = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    err = np.abs(uv.reshape(cam.height, cam.width, 2) - np.stack([gu, gv], -1))
    assert err.max() < 0.1, err.max()  # float32 maps: ~1e-4 px
    # and OpenCV's iterative undistortion of the pixel grid gives the same map
    pts = np.stack([gu, gv], -1).reshape(-1, 1, 2).astype(np.float64)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    und = cv2.undistortPoints(pts, cam.K, np.asarray(dist, np.float64), R=None, P=v.K, criteria=crit).reshape(cam.height, cam.width, 2)
    assert np.abs(und - np.stack([w.map_x, w.map_y], -1)).max() < 0.1
    # the library's own inverse
    back = lens.distorted_pixels(cam, np.stack([w.map_x, w.map_y], -1), v.K)
    assert np.abs(back - np.stack([gu, gv], -1)).max() < 0.1


def test_barrel_needs_a_larger_virtual_camera():
    w = lens.lens_warp(_cam(BARREL))
    assert w.virtual.width > 324 and w.virtual.height > 243
    assert not lens.needs_warp(rig_preset("small", n_cameras=1)[0])
    assert lens.needs_warp(_cam(BARREL))


def test_resampling_colour_bilinear_labels_nearest():
    cam = _cam(BARREL, width=96, height=72)
    w = lens.lens_warp(cam)
    v = w.virtual
    u, vv = np.meshgrid(np.arange(v.width, dtype=np.float64), np.arange(v.height, dtype=np.float64))
    # a smooth (linear) image is reproduced exactly by bilinear interpolation
    img = np.stack([0.01 * u, 0.02 * vv, 0.5 + 0 * u], -1).astype(np.float32)
    out = w.color(img)
    assert out.shape == (72, 96, 3)
    assert np.abs(out[..., 0] - 0.01 * w.map_x).max() < 1e-3 and np.abs(out[..., 1] - 0.02 * w.map_y).max() < 1e-3
    # labels: every output value is an input value at the nearest virtual pixel centre
    lab = ((u.astype(np.int64) * 7 + vv.astype(np.int64) * 3) % 5).astype(np.uint8)
    got = w.nearest(lab)
    assert got.dtype == np.uint8
    assert np.array_equal(got, lab[np.rint(w.map_y).astype(int), np.rint(w.map_x).astype(int)])
    depth = np.where(lab > 2, np.float32(4.0), np.float32(np.nan))
    dd = w.nearest(depth)
    assert np.array_equal(np.isnan(dd), w.nearest(lab) <= 2)


# --------------------------------------------------------------------------- rendering

SMALL_ACTORS = dict(actor_faces=5000, texture_size=256)


@pytest.fixture(scope="module")
def actors():
    pytest.importorskip("mitsuba")  # (only the rendering tests need it)
    from mhhi.synth.pipeline import SynthConfig, generate_actors

    return generate_actors(SynthConfig(preset="tiny", **SMALL_ACTORS))


@pytest.fixture(scope="module")
def distorted_scene(actors):
    from mhhi.app.demo import facing_pair
    from mhhi.synth.render import Renderer

    verts = [a.skin(p) for a, p in zip(actors, facing_pair(*actors))]
    rig = rig_preset("small", distortion=BARREL).subset(["cam00", "cam03", "cam07"])
    r = Renderer(rig, actors)
    r.set_poses(verts)
    return {"actors": actors, "verts": verts, "rig": rig, "renderer": r, "labels": r.render_all_labels()}


@pytest.mark.slow
def test_distorted_labels_agree_with_cv2_projection(distorted_scene):
    """>= 97 % of the visible vertices (camera z within 1.5 cm of the rendered depth at their
    pixel) projected by cv2.projectPoints with the distortion land on their own person label."""
    s = distorted_scene
    for cam, lab in zip(s["rig"], s["labels"]):
        assert lab["person"].shape == (cam.height, cam.width) and lab["person"].dtype == np.uint8
        assert set(np.unique(lab["person"])) <= {0, 1, 2} and set(np.unique(lab["part"])) <= set(range(16))
        assert (np.isnan(lab["depth"]) == (lab["person"] == 0)).all()
        rvec, _ = cv2.Rodrigues(cam.R)
        n_ok = n_all = 0
        for k, V in enumerate(s["verts"]):
            uv, _ = cv2.projectPoints(V.reshape(-1, 1, 3), rvec, cam.t, cam.K, cam.dist)
            ij = np.rint(uv.reshape(-1, 2)).astype(np.int64)
            z = cam.depth(V)
            inside = (z > 0) & (ij[:, 0] >= 0) & (ij[:, 0] < cam.width) & (ij[:, 1] >= 0) & (ij[:, 1] < cam.height)
            idx = np.flatnonzero(inside)
            with np.errstate(invalid="ignore"):
                vis = np.abs(lab["depth"][ij[idx, 1], ij[idx, 0]] - z[idx]) < 0.015
            idx = idx[vis]
            assert len(idx) > 100, (cam.name, k, len(idx))
            ok = lab["person"][ij[idx, 1], ij[idx, 0]] == k + 1
            n_ok, n_all = n_ok + ok.sum(), n_all + len(ok)
        assert n_ok / n_all >= 0.97, (cam.name, n_ok / n_all)


@pytest.mark.slow
def test_distortion_moves_the_silhouette(distorted_scene):
    """The warp is really applied: the pinhole render's silhouette differs from the distorted one,
    and the distorted one matches the rasteriser of mhhi.raster with the distorted camera
    (which distorts vertices: exact at vertices, close for small triangles)."""
    from mhhi.raster import rasterize
    from mhhi.synth.render import Renderer

    s = distorted_scene
    V = np.concatenate(s["verts"])
    offs = np.cumsum([0] + [len(v) for v in s["verts"]])[:-1]
    F = np.concatenate([a.faces + o for a, o in zip(s["actors"], offs)])
    cam = s["rig"][0]
    pin = Camera(cam.name, cam.K, np.zeros(5), cam.R, cam.t, cam.width, cam.height)
    rp = Renderer([pin], s["actors"])
    rp.set_poses(s["verts"])
    sil_pin = rp.render_labels(0)["person"] > 0
    sil = s["labels"][0]["person"] > 0
    ref = rasterize(cam, V, F).mask
    assert (sil ^ sil_pin).sum() > 0.05 * sil.sum()
    # within one pixel: nearest-pixel resampling moves edges by up to half a pixel, and the
    # rasteriser's straight edges between distorted vertices add their own sub-pixel error
    grow = lambda m: cv2.dilate(m.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0  # noqa: E731
    assert not (sil & ~grow(ref)).any() and not (ref & ~grow(sil)).any()
    assert (sil ^ ref).sum() < 0.1 * sil.sum(), ((sil ^ ref).sum(), sil.sum())


@pytest.mark.slow
def test_distorted_colour_and_batching(distorted_scene):
    r = distorted_scene["renderer"]
    imgs = r.render_colors(spp=4, seed=1)
    assert all(im.shape == (243, 324, 3) and im.dtype == np.uint8 for im in imgs)
    assert all(np.array_equal(a, b) for a, b in zip(imgs, r.render_colors(spp=4, seed=1)))
    sil = distorted_scene["labels"][0]["person"] > 0
    assert 40 < imgs[0][~sil].mean() < 220  # lit, and no black border from sampling outside


@pytest.mark.slow
def test_pipeline_with_distortion_end_to_end(tmp_path, actors, monkeypatch):
    from mhhi.sequence import Sequence
    from mhhi.sequence_validate import validate_sequence
    from mhhi.app.demo import wave_motion
    from mhhi.synth.pipeline import SynthConfig, synthesize

    cfg = SynthConfig(preset="tiny", n_frames=1, spp=4, seed=3, interaction="wave", distortion=list(BARREL),
                      n_cameras=2, **SMALL_ACTORS)
    assert SynthConfig.from_dict(cfg.to_dict()) == cfg and cfg.to_dict()["distortion"] == list(BARREL)
    assert "distortion" not in SynthConfig(preset="tiny").to_dict()
    import mhhi.synth.pipeline as pipeline

    monkeypatch.setattr(pipeline, "generate_actors", lambda c: actors)  # the same config's actors
    out = synthesize(cfg, tmp_path / "d", poses=wave_motion(actors, 1), workers=1, progress=False)
    assert validate_sequence(out, deep=True).ok
    seq = Sequence.open(out)
    assert np.allclose(seq.cameras[0].dist, BARREL)
    assert set(np.unique(seq.gt.person_labels(0, 0))) == {0, 1, 2}
    with pytest.raises(Exception, match="distortion"):
        SynthConfig(preset="tiny", distortion=[0.1, 0.2])
