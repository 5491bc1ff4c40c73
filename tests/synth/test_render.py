"""Mitsuba renderer (mhhi.synth.render): sensor conversion, labels, depth, colour, determinism.

Two generated actors stand face to face (mhhi.app.demo.facing_pair) in four cameras of the
``small`` rig (324x243). The rendered labels are checked against OpenCV projection
(Camera.project) of the mesh vertices and against mhhi.raster's z-buffer; the contact sheet
out/render_check.png is written for a human to look at.
"""
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from mhhi.synth.actors.generator import generate_actor  # noqa: E402
from mhhi.camera import Camera  # noqa: E402
from mhhi.rig import Rig, rig_preset
from mhhi.app.demo import facing_pair  # noqa: E402
from mhhi.raster import rasterize  # noqa: E402
from mhhi.synth import render  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CAMS = ["cam00", "cam03", "cam06", "cam09"]


@pytest.fixture(scope="module")
def scene():
    actors = [generate_actor("A", seed=0), generate_actor("B", seed=1)]
    poses = facing_pair(*actors)
    verts = [a.skin(p) for a, p in zip(actors, poses)]
    rig = rig_preset("small").subset(CAMS)
    r = render.Renderer(rig, actors)
    r.set_poses(verts)
    labels = r.render_all_labels()  # batched (one batch sensor); checked against per-camera below
    return {"actors": actors, "verts": verts, "rig": rig, "renderer": r, "labels": labels}


def _joined(actors, verts):
    offs = np.cumsum([0] + [len(v) for v in verts])[:-1]
    return np.concatenate(verts), np.concatenate([a.faces + o for a, o in zip(actors, offs)])


def _dilate(m):
    import cv2

    return cv2.dilate(m.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0


def _two_ring_parts(actor):
    """(V, 15) bool: the parts of the faces within two rings of each vertex (and its own part)."""
    allowed = np.zeros((actor.n_vertices, 15), bool)
    allowed[np.arange(actor.n_vertices), actor.vertex_parts] = True
    for j in range(3):
        allowed[actor.faces[:, j], actor.face_parts] = True
    face_allowed = allowed[actor.faces].any(1)
    grown = allowed.copy()
    for j in range(3):
        np.logical_or.at(grown, actor.faces[:, j], face_allowed)
    return grown


def _visible_vertex_pixels(cam, V, depth, tol=0.015):
    """Vertices whose camera z agrees with the rendered depth at their rounded pixel."""
    uv = cam.project(V)
    z = cam.depth(V)
    ij = np.rint(uv).astype(np.int64)
    inside = (z > 0) & (ij[:, 0] >= 0) & (ij[:, 0] < cam.width) & (ij[:, 1] >= 0) & (ij[:, 1] < cam.height)
    idx = np.flatnonzero(inside)
    d = depth[ij[idx, 1], ij[idx, 0]]
    with np.errstate(invalid="ignore"):
        vis = np.abs(d - z[idx]) < tol
    idx = idx[vis]
    return idx, ij[idx], z[idx]


# --------------------------------------------------------------------------- sensor dict


def test_sensor_dict_values():
    cam = Camera.look_at("c", (4, 0, 1.5), (0, 0, 1), width=320, height=240, fov_x_deg=60, cx=150.0, cy=130.0)
    d = render.camera_to_sensor_dict(cam)
    assert d["type"] == "perspective" and d["fov_axis"] == "x"
    assert d["fov"] == pytest.approx(np.degrees(2 * np.arctan(320 / (2 * cam.K[0, 0]))))
    assert d["principal_point_offset_x"] == pytest.approx((160 - 0.5 - 150.0) / 320)
    assert d["principal_point_offset_y"] == pytest.approx((120 - 0.5 - 130.0) / 240)
    assert (d["film"]["width"], d["film"]["height"]) == (320, 240)
    M = np.array(d["to_world"].matrix, dtype=np.float64)
    assert np.allclose(M[:3, 3], cam.center)
    assert np.allclose(M[:3, 2], cam.R[2])  # Mitsuba looks along +z of its frame: the optical axis
    assert np.allclose(M[:3, 0], -cam.R[0]) and np.allclose(M[:3, 1], -cam.R[1])


def test_distortion_raises_naming_camera():
    rig = rig_preset("tiny", distortion=(-0.1, 0.01, 0, 0, 0))
    with pytest.raises(NotImplementedError, match="cam00"):
        render.camera_to_sensor_dict(rig[0])


# --------------------------------------------------------------------------- labels


@pytest.mark.slow
def test_labels_are_exact_integers(scene):
    for lab in scene["labels"]:
        assert lab["person"].dtype == np.uint8 and lab["part"].dtype == np.uint8
        assert set(np.unique(lab["person"])) <= {0, 1, 2}
        assert set(np.unique(lab["part"])) <= set(range(16))
        assert ((lab["person"] > 0) == (lab["part"] > 0)).all()
        assert (np.isnan(lab["depth"]) == (lab["person"] == 0)).all()
    seen = set(np.concatenate([np.unique(lab["person"]) for lab in scene["labels"]]).tolist())
    assert seen == {0, 1, 2}


@pytest.mark.slow
def test_projected_vertices_land_on_their_labels(scene):
    """The acceptance test: >= 99 % of the visible vertices of each camera hit a pixel with their
    own person and part label. A part-border vertex touches two parts, and the centre of its
    rounded pixel lies up to 0.71 px (~1.1 cm here) from it, beyond the ring of faces around the
    vertex where the mesh is fine (hands, wrists): the pixel's part may be that of any face
    within two rings. Where the two people touch (a hand on the other's arm) a 1.5 cm depth test
    cannot tell whose surface a vertex is under; those few vertices make each actor's own rate
    only >= 98 % in views where an actor is mostly hidden (a few hundred visible vertices)."""
    for cam, lab in zip(scene["rig"], scene["labels"]):
        n_ok = n_all = 0
        for k, (actor, V) in enumerate(zip(scene["actors"], scene["verts"])):
            allowed = _two_ring_parts(actor)
            idx, ij, _ = _visible_vertex_pixels(cam, V, lab["depth"])
            assert len(idx) > 200, (cam.name, actor.name, len(idx))
            person = lab["person"][ij[:, 1], ij[:, 0]]
            part = lab["part"][ij[:, 1], ij[:, 0]].astype(np.int64)
            ok = (person == k + 1) & (part > 0) & allowed[idx, np.clip(part - 1, 0, 14)]
            assert np.mean(ok) >= 0.98, (cam.name, actor.name, np.mean(ok))
            n_ok, n_all = n_ok + ok.sum(), n_all + len(ok)
        assert n_ok / n_all >= 0.99, (cam.name, n_ok / n_all)


@pytest.mark.slow
def test_silhouette_matches_rasterizer(scene):
    V, F = _joined(scene["actors"], scene["verts"])
    for cam, lab in zip(scene["rig"], scene["labels"]):
        ref = rasterize(cam, V, F).mask
        sil = lab["person"] > 0
        assert sil.sum() > 1000
        # within one pixel: no pixel of one silhouette lies outside the dilated other
        assert not (sil & ~_dilate(ref)).any() and not (ref & ~_dilate(sil)).any(), cam.name
        assert (sil ^ ref).sum() <= 0.005 * sil.sum(), (cam.name, (sil ^ ref).sum(), sil.sum())
        # and the labels agree with the rasterizer's face ids pixel by pixel
        both = sil & ref
        fid = rasterize(cam, V, F).face_id[both]
        n_a = len(scene["actors"][0].faces)
        assert np.mean(lab["person"][both] == np.where(fid < n_a, 1, 2)) > 0.999
        parts = np.concatenate([a.face_parts for a in scene["actors"]]) + 1
        assert np.mean(lab["part"][both] == parts[fid]) > 0.995


@pytest.mark.slow
def test_off_centre_principal_point_and_set_poses(scene):
    """A camera whose principal point is off the image centre by a non-integer number of pixels,
    and a pose change through set_poses: still exactly the rasterizer's silhouette."""
    base = scene["rig"][1]
    K = base.K.copy()
    K[0, 2] += 17.3
    K[1, 2] -= 9.6
    cam = Camera("offc", K, base.dist, base.R, base.t, base.width, base.height)
    r = render.Renderer(Rig([cam]), scene["actors"])
    moved = [scene["verts"][0] + [0.0, -0.3, 0.0], scene["verts"][1] + [0.2, 0.25, 0.05]]
    r.set_poses(moved)
    lab = r.render_labels(0)
    V, F = _joined(scene["actors"], moved)
    ref = rasterize(cam, V, F)
    sil = lab["person"] > 0
    assert not (sil & ~_dilate(ref.mask)).any() and not (ref.mask & ~_dilate(sil)).any()
    assert (sil ^ ref.mask).sum() <= 0.005 * sil.sum()
    # a half-pixel error would show on every silhouette edge; the rasterizer's face ids agree
    F_parts = np.concatenate([a.face_parts for a in scene["actors"]]) + 1
    both = sil & ref.mask
    assert np.mean(lab["part"][both] == F_parts[ref.face_id[both]]) > 0.99


@pytest.mark.slow
def test_depth_is_camera_z(scene):
    """Rendered depth against Camera.depth of the vertices the (independent) rasterizer sees,
    and against the rasterizer's depth image."""
    V, F = _joined(scene["actors"], scene["verts"])
    for cam, lab in zip(scene["rig"], scene["labels"]):
        ras = rasterize(cam, V, F)
        idx, ij, z = _visible_vertex_pixels(cam, V, np.where(ras.mask, ras.depth, np.nan), tol=0.005)
        assert len(idx) > 500
        err = np.abs(lab["depth"][ij[:, 1], ij[:, 0]] - z)
        # the pixel centre lies up to 0.71 px from the vertex: a few mm of depth on slanted surfaces
        assert np.median(err) < 0.003 and np.quantile(err, 0.98) < 0.01, (cam.name, np.quantile(err, [0.5, 0.98]))
        both = ras.mask & (lab["person"] > 0)
        dd = np.abs(lab["depth"][both] - ras.depth[both])
        assert np.median(dd) < 0.001 and np.quantile(dd, 0.99) < 0.01, (cam.name, np.quantile(dd, [0.5, 0.99]))
        assert np.nanmin(lab["depth"]) > 3.0 and np.nanmax(lab["depth"]) < 6.5


@pytest.mark.slow
def test_batched_labels_equal_per_camera_labels(scene):
    for i, lab in enumerate(scene["labels"]):
        one = scene["renderer"].render_labels(i)
        assert np.array_equal(one["person"], lab["person"]) and np.array_equal(one["part"], lab["part"])
        # the batch sensor's pixel positions differ from a single sensor's by float rounding
        assert np.nanmax(np.abs(one["depth"] - lab["depth"])) < 2e-3


# --------------------------------------------------------------------------- colour


@pytest.fixture(scope="module")
def colour(scene):
    return scene["renderer"].render_color(1, spp=16, seed=3)


@pytest.mark.slow
def test_colour_is_deterministic(scene, colour):
    again = scene["renderer"].render_color(1, spp=16, seed=3)
    assert colour.dtype == np.uint8 and colour.shape == (243, 324, 3)
    assert np.array_equal(colour, again)
    other = scene["renderer"].render_color(1, spp=16, seed=4)
    assert not np.array_equal(colour, other)


@pytest.mark.slow
def test_colour_is_identical_across_renderer_instances(scene, colour):
    """A new Renderer of the same scene gives the same image for the same seed (Mitsuba's
    shape order varies between loads; the single-emitter studio keeps sampling fixed)."""
    fresh = render.Renderer(scene["rig"], scene["actors"])
    fresh.set_poses(scene["verts"])
    assert np.array_equal(fresh.render_color(1, spp=16, seed=3), colour)


@pytest.mark.slow
def test_batched_colour_is_deterministic_and_matches_single_renders(scene, colour):
    r = scene["renderer"]
    a = r.render_colors(spp=16, seed=3)
    assert len(a) == len(scene["rig"]) and all(x.shape == (243, 324, 3) and x.dtype == np.uint8 for x in a)
    assert all(np.array_equal(x, y) for x, y in zip(a, r.render_colors(spp=16, seed=3)))
    assert not np.array_equal(a[1], r.render_colors(spp=16, seed=4)[1])
    # the same image up to sampling noise: camera 1's tile differs from its single render no
    # more than two single renders with different seeds differ
    diff = a[1].astype(np.float64) - colour
    noise = np.abs(r.render_color(1, spp=16, seed=4).astype(np.float64) - colour).mean()
    assert abs(diff.mean()) < 1.0 and np.abs(diff).mean() < 1.15 * noise, (diff.mean(), np.abs(diff).mean(), noise)


@pytest.mark.slow
def test_colour_shows_textured_actors(scene, colour):
    import cv2

    sil = scene["labels"][1]["person"] > 0
    inner = cv2.erode(sil.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    ring = _dilate(_dilate(_dilate(sil))) & ~_dilate(sil)
    img = colour.astype(np.float64)
    inside, around = img[inner].mean(0), img[ring].mean(0)
    assert np.abs(inside - around).max() > 20, (inside, around)
    # the clothes' pattern shows: strong variation inside the silhouette
    assert img[inner].std(0).max() > 25
    # the studio is lit and not burnt out
    assert 40 < img[~sil].mean() < 220


@pytest.mark.slow
def test_contact_sheet(scene):
    import cv2

    sheet = render.contact_sheet(scene["renderer"], range(len(scene["rig"])), spp=16)
    assert sheet.shape == (2 * 243, 2 * 324, 3)
    out = ROOT / "out" / "render_check.png"
    out.parent.mkdir(exist_ok=True)
    assert cv2.imwrite(str(out), sheet[..., ::-1])
