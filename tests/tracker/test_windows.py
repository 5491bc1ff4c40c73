"""The tracker's windowed computations (issue 25): every one equals, bit for bit, the
full-image computation it replaced (tests/tracker/full_image_reference.py, verbatim from
d8b18c9), function by function and for the whole tracker on the test frames."""
import cv2
import numpy as np
import pytest

from mhhi.raster import depth_map, rasterize
from mhhi.sequence import Sequence
from mhhi.tracker import contour, contour_matching, segmentation, silhouette_refine, sift_matching, texture_search
from mhhi.tracker.windows import DepthWindow, RasterWindow, mask_box, sample, window_min_at

import full_image_reference as ref


@pytest.fixture(scope="module")
def seq(small_sequence):
    return Sequence.open(small_sequence)


@pytest.fixture(scope="module")
def posed(seq):
    """Both actors skinned at frame 1's true pose, and their depth maps in every view."""
    poses = seq.gt.frame(1).poses
    verts = [a.skin(p) for a, p in zip(seq.actors, poses)]
    return poses, verts


def _boxed_map(rng, H, W):
    """An (H, W) depth map that is inf outside a random box, and that box as a DepthWindow."""
    x0, y0 = rng.integers(0, W - 2), rng.integers(0, H - 2)
    x1, y1 = rng.integers(x0 + 1, W), rng.integers(y0 + 1, H)
    crop = rng.uniform(2.0, 5.0, (y1 - y0, x1 - x0))
    crop[rng.random(crop.shape) < 0.3] = np.inf
    full = np.full((H, W), np.inf)
    full[y0:y1, x0:x1] = crop
    return full, DepthWindow(crop, int(x0), int(y0), H, W)


def test_window_min_and_sample_equal_the_full_map():
    rng = np.random.default_rng(0)
    for _ in range(40):
        full, win = _boxed_map(rng, 60, 80)
        uv = rng.uniform(-6, 86, (400, 2))
        uv[::23] = np.nan
        uv[::29, 0] = np.inf
        uv[::31] = np.rint(uv[::31]) + 0.5  # ties of the rounding
        for r in (0, 1, 2, 3):
            expect = ref._window_min_at(full, uv, r)
            np.testing.assert_array_equal(window_min_at(full, uv, r), expect)
            np.testing.assert_array_equal(window_min_at(win, uv, r), expect)
        np.testing.assert_array_equal(win.sample(uv), ref._sample(full, uv, np.inf))
        np.testing.assert_array_equal(win.full(), full)
        rows, cols = rng.integers(0, 60, 300), rng.integers(0, 80, 300)
        np.testing.assert_array_equal(win.at(rows, cols), full[rows, cols])
    assert window_min_at(np.zeros((0, 0)), np.zeros((3, 2)), 1).tolist() == [np.inf] * 3
    assert mask_box(np.zeros((4, 5), bool), 2) is None
    m = np.zeros((10, 12), bool)
    m[3, 4] = m[5, 10] = True
    assert mask_box(m, 2) == (slice(1, 8), slice(2, 12))


def test_depth_and_raster_windows_equal_the_full_maps(seq, posed):
    _, verts = posed
    for cam in seq.cameras:
        for a, v in zip(seq.actors, verts):
            full = depth_map(cam, v, a.faces)
            w = DepthWindow.of_mesh(cam, v, a.faces)
            np.testing.assert_array_equal(w.full(), full)
            p = DepthWindow.of_projected(cam.project(v), cam.depth(v), a.faces, cam.height, cam.width)
            np.testing.assert_array_equal(p.full(), full)
            box = (w.x0 + 7, w.y0 + 11, w.x0 + 40, w.y0 + 30)
            b = DepthWindow.of_mesh_in(cam, v, a.faces, box)
            np.testing.assert_array_equal(b.crop, full[box[1]:box[3] + 1, box[0]:box[2] + 1])
            r, rw = rasterize(cam, v, a.faces), RasterWindow.of_mesh(cam, v, a.faces)
            np.testing.assert_array_equal(rw.depth_window().full(), full)
            for name, fill in (("face_id", -1), ("depth", np.inf), ("bary", 0.0)):
                got = np.full(getattr(r, name).shape, fill, getattr(r, name).dtype)
                got[rw.y0:rw.y0 + rw.face_id.shape[0], rw.x0:rw.x0 + rw.face_id.shape[1]] = getattr(rw, name)
                np.testing.assert_array_equal(got, getattr(r, name))
            uv = np.random.default_rng(1).uniform(-3, cam.width + 3, (500, 2))
            np.testing.assert_array_equal(sample(rw.face_id, uv, -1, origin=rw.origin, shape=rw.shape),
                                          ref._sample(r.face_id, uv, -1))


def test_lift_to_mesh_on_a_window_equals_the_full_raster(seq, posed):
    _, verts = posed
    rng = np.random.default_rng(2)
    for cam in seq.cameras:
        occ = depth_map(cam, verts[1], seq.actors[1].faces)
        a, v = seq.actors[0], verts[0]
        w = RasterWindow.of_mesh(cam, v, a.faces)
        lo, hi = np.array([w.x0 - 3, w.y0 - 3]), np.array([w.x0 + w.face_id.shape[1] + 3, w.y0 + w.face_id.shape[0] + 3])
        kp = rng.uniform(lo, hi, (600, 2))
        expect = ref.lift_to_mesh(cam, v, a.faces, kp, rasterize(cam, v, a.faces), occluder_depth=occ)
        for raster, o in ((None, DepthWindow.of_mesh(cam, verts[1], seq.actors[1].faces)),
                          (RasterWindow.of_mesh(cam, v, a.faces), occ)):
            got = sift_matching.lift_to_mesh(cam, v, a.faces, kp, raster, occluder_depth=o)
            np.testing.assert_array_equal(got[0], expect[0])
            np.testing.assert_array_equal(got[1], expect[1])
        assert (expect[0] >= 0).sum() > 50


def test_rim_vertices_with_window_occluders_and_projections(seq, posed):
    _, verts = posed
    a, v = seq.actors[0], verts[0]
    for cam in seq.cameras:
        occ = depth_map(cam, verts[1], seq.actors[1].faces)
        expect = ref.rim_vertices(cam, v, a.faces, occluder_depth=occ)
        got = contour_matching.rim_vertices(cam, v, a.faces, occluder_depth=DepthWindow.of_mesh(cam, verts[1],
                                                                                              seq.actors[1].faces),
                                            uv=cam.project(v), z=cam.depth(v))
        np.testing.assert_array_equal(got, expect)
        assert len(expect) > 30


def test_label_contours_equals_the_reference():
    rng = np.random.default_rng(3)
    for t in range(120):
        H, W = rng.integers(3, 50, 2)
        lab = rng.integers(0, 3, (H, W)).astype(np.uint8)
        if t % 2:  # blobs rather than noise
            lab = np.kron(rng.integers(0, 3, (H // 4 + 1, W // 4 + 1)), np.ones((4, 4)))[:H, :W].astype(np.uint8)
        dep = rng.uniform(2.0, 5.0, (2, H, W))
        dep[rng.random(dep.shape) < 0.3] = np.inf
        r = int(rng.integers(0, 4))
        np.testing.assert_array_equal(contour.label_contours(lab, dep, r), ref.label_contours(lab, dep, r))
        # a coarser map read through index arrays equals the repeated map
        small = rng.uniform(2.0, 5.0, (2, H // 2 + 1, W // 3 + 1))
        rows, cols = np.arange(H) // 2, np.arange(W) // 3
        np.testing.assert_array_equal(contour.label_contours(lab, small, r, rows=rows, cols=cols),
                                      ref.label_contours(lab, small[:, rows][:, :, cols], r))


def test_contour_normals_equal_the_whole_image():
    """The box's width keeps OpenCV's vector loops on the columns they cover in the whole image
    (a plain box differs in the last bits on the columns its scalar tail computes)."""
    rng = np.random.default_rng(4)
    n = 0
    for W, H in ((324, 243), (1296, 972), (96, 72), (330, 250)):
        for _ in range(25):
            m = np.zeros((H, W), np.uint8)
            centre = (int(rng.integers(-20, W + 20)), int(rng.integers(-20, H + 20)))
            axes = (int(rng.integers(2, W // 2)), int(rng.integers(2, H // 2)))
            cv2.ellipse(m, centre, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
            if not m.any():
                continue
            ys, xs = np.nonzero(m ^ cv2.erode(m, np.ones((3, 3), np.uint8)))
            px = np.concatenate([np.stack([xs, ys], 1), rng.integers(0, [W, H], (5, 2))])
            for sigma in (1.5, 0.7, 3.0):
                np.testing.assert_array_equal(contour_matching.contour_normals_from_mask(m > 0, px, sigma),
                                              ref.contour_normals_from_mask(m > 0, px, sigma))
                n += 1
    assert n > 200


def test_bilinear_at_equals_the_reference():
    rng = np.random.default_rng(5)
    g = rng.random((61, 81, 2, 15), dtype=np.float32)
    ys, xs = rng.integers(0, 243, 20000), rng.integers(0, 324, 20000)
    got = segmentation.bilinear_at(g, ys, xs, 0.25)
    assert got.dtype == np.float32 and got.shape == (20000, 2, 15)
    np.testing.assert_array_equal(got, ref.bilinear_at(g, ys, xs, 0.25))
    np.testing.assert_array_equal(segmentation.bilinear_at(g[..., 0, 0], ys, xs, 0.25),
                                  ref.bilinear_at(g[..., 0, 0], ys, xs, 0.25))


def test_refine_silhouette_equals_the_reference(seq):
    for c in seq.camera_names:
        img, plate, sil = seq.image(c, 1), seq.background(c), seq.silhouette(c, 1)
        sigma = silhouette_refine.background_noise_sigma(img, plate, sil)
        for kw in ({"sigma": sigma}, {"sigma": sigma, "grow": True}, {"sigma": sigma, "radius": 3}, {}):
            np.testing.assert_array_equal(silhouette_refine.refine_silhouette(img, plate, sil, **kw),
                                          ref.refine_silhouette(img, plate, sil, **kw))
    # the completion inside the model's projection, with and without erosion, at the corner too
    rng = np.random.default_rng(7)
    img, plate, sil = seq.image(seq.camera_names[0], 1), seq.background(seq.camera_names[0]), seq.silhouette(seq.camera_names[0], 1)
    for _ in range(6):
        model = np.zeros(sil.shape, bool)
        y, x = rng.integers(0, sil.shape[0] - 20), rng.integers(0, sil.shape[1] - 20)
        model[y:y + int(rng.integers(5, 120)), x:x + int(rng.integers(5, 120))] = True
        model[:int(rng.integers(0, 9)), -int(rng.integers(1, 9)):] = True
        for e in (0, 1, 2):
            np.testing.assert_array_equal(
                silhouette_refine.complete_silhouette(img, plate, sil, model, sigma=1.5, erode_px=e),
                ref.complete_silhouette(img, plate, sil, model, sigma=1.5, erode_px=e))
    # a silhouette at the image's corner
    rng = np.random.default_rng(6)
    img, plate = rng.integers(0, 255, (40, 50, 3)).astype(np.uint8), rng.integers(0, 255, (40, 50, 3)).astype(np.uint8)
    sil = np.zeros((40, 50), bool)
    sil[:12, 41:] = True
    np.testing.assert_array_equal(silhouette_refine.refine_silhouette(img, plate, sil, sigma=2.0, grow=True),
                                  ref.refine_silhouette(img, plate, sil, sigma=2.0, grow=True))


def test_segmentation_equals_the_full_view_reference(seq, monkeypatch):
    from mhhi.tracker.segmentation import SegmentationConfig, Segmenter

    names = seq.camera_names
    images, sils = [seq.image(c, 1) for c in names], [seq.silhouette(c, 1) for c in names]
    prev = seq.gt.frame(0).poses
    for cfg in (SegmentationConfig(n_samples=60), SegmentationConfig(n_samples=60, mode="colour_only"),
                SegmentationConfig(n_samples=60, mode="prior_only", prior="diffusion")):
        seg = Segmenter(seq.cameras, seq.actors, cfg)
        seg.learn([seq.image(c, 0) for c in names], [seq.silhouette(c, 0) for c in names], prev)
        got = seg.segment(images, sils, prev, 1)
        with monkeypatch.context() as m:
            m.setattr(Segmenter, "segment", ref.segment)
            m.setattr(Segmenter, "_contours", ref._contours)
            expect = seg.segment(images, sils, prev, 1)
        for a, b in zip(got.labels + got.contours, expect.labels + expect.contours):
            np.testing.assert_array_equal(a, b)
        assert all((lab == 1).any() and (lab == 2).any() for lab in got.labels)


def test_colour_search_equals_the_reference(seq, posed):
    poses, verts = posed
    images = [seq.image(c, 1) for c in seq.camera_names]
    occ = [depth_map(cam, verts[1], seq.actors[1].faces) for cam in seq.cameras]
    a = seq.actors[0]
    model = texture_search.learn_vertex_colours(verts[0], a.faces, seq.cameras, images, occ)
    pose = poses[0].copy()
    pose[texture_search.dof_index("neck_twist")] += 0.3
    expect = ref.search_rotation(a, pose, "neck_twist", model, seq.cameras, images, occ)
    for o in (occ, [DepthWindow.of_mesh(cam, verts[1], seq.actors[1].faces) for cam in seq.cameras]):
        got = texture_search.search_rotation(a, pose, "neck_twist", model, seq.cameras, images, o)
        np.testing.assert_array_equal(got[0], expect[0])
        np.testing.assert_array_equal(got[1]["costs"], expect[1]["costs"])
    assert expect[1]["samples"] > 30


def test_sift_box_keeps_the_whole_images_coordinates(seq):
    """SIFT in the silhouette's box (an approximate change, docs/experiments.md): keypoints in
    the whole image's pixels, nearly all of them the whole image's features (within 0.05 px:
    the box's blurs round differently in their last columns)."""
    from scipy.spatial import cKDTree

    for c in seq.camera_names:
        img, sil = seq.image(c, 1), seq.silhouette(c, 1)
        full = sift_matching.sift_features(img, sil)
        box = sift_matching.sift_features(img, sil, box_margin=16)
        d, j = cKDTree(box[0]).query(full[0], k=4, distance_upper_bound=0.05)  # duplicates: one per orientation
        ok = np.isfinite(d)
        desc = np.linalg.norm(full[1][:, None] - box[1][np.where(ok, j, 0)], axis=2)
        same = (ok & (desc < 20.0)).any(1)  # descriptors have norm 512
        assert same.sum() >= 0.8 * len(full[0]), (c, same.sum(), len(full[0]))
        px = np.rint(box[0]).astype(int)
        assert sil[px[:, 1], px[:, 0]].all()


@pytest.mark.slow
def test_tracker_equals_the_full_image_reference(seq, monkeypatch):
    """Three frames of liu2011 on the test sequence: poses, surfaces and labels of the windowed
    tracker are those of the full-image one."""
    from mhhi.tracker.registry import make_tracker

    def run():
        trk = make_tracker("liu2011", n_samples=60, surface_iterations=2)  # the second pass as well
        trk.start(seq, 0, seq.gt.frame(0).poses)
        return [trk.step(f) for f in range(3)]

    got = run()
    with monkeypatch.context() as m:
        ref.install(m)
        expect = run()
    for g, e in zip(got, expect):
        np.testing.assert_array_equal(g.poses, e.poses)
        for k in e.vertices:
            np.testing.assert_array_equal(g.vertices[k], e.vertices[k])
        for k in e.labels:
            np.testing.assert_array_equal(g.labels[k], e.labels[k])
    assert not np.array_equal(got[2].poses, got[0].poses)


def test_combined_labels_are_the_rule_on_the_two_layers(seq):
    """The prior's render (tracker/label_raster.py, B~ cleared and read only where it can be
    drawn): its combined labels are the section 4.2.2 rule applied to the normal and the culled
    layer rendered on their own, for closed meshes, with both persons pushed into each other."""
    from mhhi.tracker import label_raster as lr
    from mhhi.tracker.shape_prior import ShapePriorConfig, sample_poses

    poses = seq.gt.frame(1).poses.copy()
    poses[1, :2] += 0.5 * (poses[0, :2] - poses[1, :2])  # halfway into each other
    samples = sample_poses(poses, ShapePriorConfig(n_samples=12, sigma_deg=10.0, sigma_mm=60.0), 1)
    cams = lr.scaled_cameras(seq.cameras, 1 / 3)
    verts = [a.skin(samples[:, k]) for k, a in enumerate(seq.actors)]
    faces = [a.faces for a in seq.actors]
    codes = [lr.label_code(k, a.face_parts) for k, a in enumerate(seq.actors)]
    B = lr.render_labels(cams, verts, faces, codes, intersection=False)
    Bt = lr.render_labels(cams, verts, faces, codes, layer="culled")
    swap = (B > 0) & (Bt > 0) & (lr.code_person(B) != lr.code_person(Bt))
    got = lr.render_labels(cams, verts, faces, codes, intersection=True)
    np.testing.assert_array_equal(got, np.where(swap, Bt, B))
    assert swap.sum() > 100
    np.testing.assert_array_equal(lr.render_labels(cams, verts, faces, codes, layer="normal"), B)


def test_nonzero_2d_is_nonzero():
    rng = np.random.default_rng(8)
    from mhhi.tracker.windows import nonzero_2d

    for _ in range(30):
        m = np.zeros((40, 50), np.uint8)
        m[rng.integers(0, 40, 5), rng.integers(0, 50, 5)] = rng.integers(1, 3, 5)
        for a, b in zip(nonzero_2d(m), np.nonzero(m)):
            np.testing.assert_array_equal(a, b)
    assert [len(a) for a in nonzero_2d(np.zeros((3, 4)))] == [0, 0]
