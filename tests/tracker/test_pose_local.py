"""Local pose fit of one person (mhhi.tracker.pose_local, mhhi.tracker.contour_matching,
mhhi.tracker.sift_matching): rim vertices, contour and SIFT
correspondences, pose recovery from a perturbed start on `small_sequence`."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from mhhi.raster import rasterize
from mhhi.sequence import Sequence
from mhhi.skeleton import DOFS, clamp_to_limits, dof_index, within_limits
from mhhi.camera import Camera
from mhhi.tracker.contour import contour_pixels, label_contours
from mhhi.tracker.contour_matching import contour_normals_from_mask, mask_boundary, projected_normals, rim_vertices
from mhhi.tracker.pose_local import LocalFitConfig, fit_pose, neutral_diag, prior_cost, prior_diag
from mhhi.tracker.sift_matching import (
    keyframe_correspondences,
    keyframe_features,
    lift_to_mesh,
    match_features,
    sift_correspondences,
    sift_features,
)

FRAME = 1
IS_ROT = np.array([d.kind == "r" for d in DOFS])


@pytest.fixture(scope="module")
def scene(small_sequence):
    seq = Sequence.open(small_sequence)
    cams, actors = seq.cameras, seq.actors
    P = seq.gt.frame(FRAME).poses
    Vgt = [a.skin(P[k]) for k, a in enumerate(actors)]
    ras = [[rasterize(c, Vgt[k], actors[k].faces) for k in range(2)] for c in cams]
    contours = [[], []]
    for ci in range(len(cams)):
        lab = seq.gt.person_labels(ci, FRAME)
        cmap = label_contours(lab, np.stack([ras[ci][0].depth, ras[ci][1].depth]))
        for k in range(2):
            px = contour_pixels(cmap, k + 1)
            contours[k].append((px, contour_normals_from_mask(lab == k + 1, px)))
    occ = [[ras[ci][1 - k].depth for ci in range(len(cams))] for k in range(2)]
    return dict(seq=seq, cams=cams, actors=actors, P=P, Vgt=Vgt, ras=ras, contours=contours, occ=occ)


def perturbed(pose, seed):
    rng = np.random.default_rng(seed)
    p = pose.copy()
    p[IS_ROT] += np.deg2rad(4.0) * rng.choice([-1.0, 1.0], IS_ROT.sum())
    d = rng.normal(size=3)
    p[:3] += 0.030 * d / np.linalg.norm(d)
    return clamp_to_limits(p)


def errors_mm(actor, pose, pose_gt, v_gt):
    ve = np.linalg.norm(actor.skin(pose) - v_gt, axis=1).mean() * 1000
    je = np.linalg.norm(actor.joints(pose) - actor.joints(pose_gt), axis=1).mean() * 1000
    return ve, je


def test_projected_normals_are_unit_image_directions():
    """A normal along the world x axis seen by a camera looking down y: the image direction is
    +u (the camera's x axis is world x)."""
    cam = Camera.look_at("c", (0.0, -3.0, 1.0), (0.0, 0.0, 1.0), width=100, height=80, fov_x_deg=50.0)
    X = np.array([[0.0, 0.0, 1.0], [0.3, 0.2, 1.2]])
    n2 = projected_normals(cam, X, np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(np.linalg.norm(n2, axis=1), 1.0)
    np.testing.assert_allclose(n2[0], [1.0, 0.0], atol=1e-12)
    assert n2[1, 0] > 0.9


@pytest.mark.slow
def test_rim_vertices_lie_on_mask_boundary(scene):
    for k, actor in enumerate(scene["actors"]):
        for ci, cam in enumerate(scene["cams"]):
            r = scene["ras"][ci][k]
            rim = rim_vertices(cam, scene["Vgt"][k], actor.faces, depth=r.depth)
            assert len(rim) > 50
            by, bx = np.nonzero(mask_boundary(r.mask))
            bpx = np.stack([bx, by], 1).astype(float)
            uv = cam.project(scene["Vgt"][k][rim])
            d, _ = cKDTree(bpx).query(uv)
            assert (d <= 1.5).mean() >= 0.9
            # and they cover the outline: most boundary pixels have a rim vertex within 4 px
            dc, _ = cKDTree(uv).query(bpx)
            assert (dc <= 4.0).mean() >= 0.8


@pytest.mark.slow
def test_rim_vertices_from_a_depth_window_equal_those_from_the_whole_map(scene):
    from mhhi.raster import depth_crop

    for k, actor in enumerate(scene["actors"]):
        for ci, cam in enumerate(scene["cams"]):
            V = scene["Vgt"][k]
            full = rim_vertices(cam, V, actor.faces, depth=scene["ras"][ci][k].depth, occluder_depth=scene["occ"][k][ci])
            crop, x0, y0 = depth_crop(cam, V, actor.faces)
            assert crop.size < scene["ras"][ci][k].depth.size
            win = rim_vertices(cam, V, actor.faces, depth=crop, depth_origin=(x0, y0), occluder_depth=scene["occ"][k][ci])
            np.testing.assert_array_equal(win, full)
            np.testing.assert_array_equal(rim_vertices(cam, V, actor.faces, occluder_depth=scene["occ"][k][ci]), full)


@pytest.mark.slow
def test_rim_vertices_drop_vertices_behind_the_other_person(scene):
    # camera with the largest overlap: some rim vertices of the back person get dropped
    dropped = 0
    for ci, cam in enumerate(scene["cams"]):
        for k, actor in enumerate(scene["actors"]):
            r = scene["ras"][ci][k]
            a = rim_vertices(cam, scene["Vgt"][k], actor.faces, depth=r.depth)
            b = rim_vertices(cam, scene["Vgt"][k], actor.faces, depth=r.depth, occluder_depth=scene["occ"][k][ci])
            assert set(b) <= set(a)
            dropped += len(a) - len(b)
    assert dropped > 0


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 1])
def test_fit_recovers_perturbed_pose(scene, k):
    actor, P, Vgt = scene["actors"][k], scene["P"], scene["Vgt"][k]
    p0 = perturbed(P[k], seed=10 + k)
    v0, j0 = errors_mm(actor, p0, P[k], Vgt)
    p, info = fit_pose(actor, p0, scene["cams"], scene["contours"][k], None, LocalFitConfig(), scene["occ"][k])
    v1, j1 = errors_mm(actor, p, P[k], Vgt)
    print(f"person {k}: vertex {v0:.1f} -> {v1:.1f} mm, MPJPE {j0:.1f} -> {j1:.1f} mm, rms {info['rms_px']}")
    assert v1 <= 0.5 * v0 and j1 <= 0.5 * j0
    assert v1 < 25.0 and j1 < 20.0
    assert within_limits(p)  # (d)
    assert info["rms_px"][-1] < info["rms_px"][0]


@pytest.mark.slow
def test_fit_respects_joint_limits_when_start_is_at_the_limit(scene):
    actor, P = scene["actors"][0], scene["P"]
    p0 = P[0].copy()
    knee = [i for i, d in enumerate(DOFS) if d.name in ("knee_l_flex", "knee_r_flex", "elbow_l_flex")]
    p0[knee] = 0.0  # at the lower limit
    p, _ = fit_pose(actor, p0, scene["cams"], scene["contours"][0], None,
                    LocalFitConfig(outer_iterations=2, lm_iterations=5), scene["occ"][0])
    assert within_limits(p, tol=0.0)


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 1])
def test_perfect_start_stays_put(scene, k):
    actor, P, Vgt = scene["actors"][k], scene["P"], scene["Vgt"][k]
    p, info = fit_pose(actor, P[k], scene["cams"], scene["contours"][k], None, LocalFitConfig(), scene["occ"][k])
    v1, j1 = errors_mm(actor, p, P[k], Vgt)
    print(f"person {k}: perfect start -> vertex {v1:.1f} mm, MPJPE {j1:.1f} mm")
    # the energy minimum is not exactly the truth (pixel discretisation): a few mm at most
    assert v1 < 10.0 and j1 < 10.0


def _sift_terms(scene, k):
    seq, cams, actor = scene["seq"], scene["cams"], scene["actors"][k]
    P0 = seq.gt.frame(FRAME - 1).poses
    Vprev = actor.skin(P0[k])
    Vprev_other = scene["actors"][1 - k].skin(P0[1 - k])
    out = []
    for ci, cam in enumerate(cams):
        lab0, lab1 = seq.gt.person_labels(ci, FRAME - 1), seq.gt.person_labels(ci, FRAME)
        occ0 = rasterize(cam, Vprev_other, scene["actors"][1 - k].faces).depth
        out.append(sift_correspondences(cam, Vprev, actor.faces, seq.image(ci, FRAME - 1), lab0 == k + 1,
                                        seq.image(ci, FRAME), lab1 == k + 1, occluder_depth_prev=occ0, max_px=30.0))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 1])
def test_sift_correspondences_are_accurate(scene, k):
    actor, Vgt = scene["actors"][k], scene["Vgt"][k]
    errs = []
    for ci, (fid, bary, tg) in enumerate(_sift_terms(scene, k)):
        X = np.einsum("mk,mki->mi", bary, Vgt[actor.faces[fid]])
        errs.append(np.linalg.norm(scene["cams"][ci].project(X) - tg, axis=1))
    e = np.concatenate(errs)
    print(f"person {k}: {len(e)} SIFT matches, {np.mean(e <= 3.0):.0%} within 3 px, median {np.median(e):.2f} px")
    assert len(e) >= 20
    assert np.mean(e <= 3.0) >= 0.7


@pytest.mark.slow
def test_sift_helpers_basic(scene):
    seq = scene["seq"]
    lab = seq.gt.person_labels(0, FRAME)
    kp, desc = sift_features(seq.image(0, FRAME), lab == 1)
    assert len(kp) == len(desc) and desc.shape[1] == 128
    assert np.all(lab[np.rint(kp[:, 1]).astype(int).clip(0, lab.shape[0] - 1),
                      np.rint(kp[:, 0]).astype(int).clip(0, lab.shape[1] - 1)] == 1)
    pairs = match_features(desc, desc)
    assert len(pairs) == len(desc) and np.all(pairs[:, 0] == pairs[:, 1])
    fid, bary = lift_to_mesh(scene["cams"][0], scene["Vgt"][0], scene["actors"][0].faces, kp, scene["ras"][0][0])
    ok = fid >= 0
    assert ok.any() and np.allclose(bary[ok].sum(1), 1.0) and np.all(bary[ok] >= 0)


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 1])
def test_sift_does_not_hurt_the_fit(scene, k):
    actor, P, Vgt = scene["actors"][k], scene["P"], scene["Vgt"][k]
    p0 = perturbed(P[k], seed=10 + k)
    sift = _sift_terms(scene, k)
    pc, _ = fit_pose(actor, p0, scene["cams"], scene["contours"][k], None, LocalFitConfig(), scene["occ"][k])
    ps, info = fit_pose(actor, p0, scene["cams"], scene["contours"][k], sift, LocalFitConfig(), scene["occ"][k])
    vc, jc = errors_mm(actor, pc, P[k], Vgt)
    vs, js = errors_mm(actor, ps, P[k], Vgt)
    print(f"person {k}: contour only {vc:.1f} mm / {jc:.1f} mm, with SIFT ({info['n_sift'][0]}) {vs:.1f} mm / {js:.1f} mm")
    assert info["n_sift"][0] > 0
    assert vs <= vc + 2.0 and js <= jc + 2.0
    assert within_limits(ps)


def _keyframe(scene, k):
    """Person k's features of frame 0 (its ground-truth pose) lifted, per view."""
    seq, actor = scene["seq"], scene["actors"][k]
    P0 = seq.gt.frame(0).poses
    V0, V0_other = actor.skin(P0[k]), scene["actors"][1 - k].skin(P0[1 - k])
    out = []
    for ci, cam in enumerate(scene["cams"]):
        lab = seq.gt.person_labels(ci, 0)
        occ = rasterize(cam, V0_other, scene["actors"][1 - k].faces).depth
        out.append(keyframe_features(cam, V0, actor.faces, sift_features(seq.image(ci, 0), lab == k + 1),
                                     occluder_depth=occ))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 1])
def test_keyframe_correspondences_do_not_inherit_the_previous_error(scene, k):
    """Invariant: a key-frame correspondence names a mesh point of the key frame's known pose,
    so a wrong previous estimate (4 degrees on every joint, 3 cm off) only moves the prediction
    that gates the match, not the matched mesh point. Frame-to-frame correspondences lifted onto
    that wrong estimate name the wrong mesh points: against the true current mesh they are
    farther off."""
    seq, actor, cams = scene["seq"], scene["actors"][k], scene["cams"]
    cur = 3
    Vgt = actor.skin(seq.gt.frame(cur).poses[k])
    Vwrong = actor.skin(perturbed(seq.gt.frame(cur - 1).poses[k], seed=20 + k))
    key = _keyframe(scene, k)
    ek, ec = [], []
    for ci, cam in enumerate(cams):
        lab_prev, lab = seq.gt.person_labels(ci, cur - 1), seq.gt.person_labels(ci, cur)
        feats = sift_features(seq.image(ci, cur), lab == k + 1)
        for corr, out in ((keyframe_correspondences(cam, key[ci], Vwrong, actor.faces, feats, max_px=30.0), ek),
                          (sift_correspondences(cam, Vwrong, actor.faces, seq.image(ci, cur - 1), lab_prev == k + 1,
                                                seq.image(ci, cur), lab == k + 1, max_px=30.0), ec)):
            fid, bary, tg = corr
            out.append(np.linalg.norm(cam.project(np.einsum("mk,mki->mi", bary, Vgt[actor.faces[fid]])) - tg, axis=1))
    ek, ec = np.concatenate(ek), np.concatenate(ec)
    print(f"person {k}: key frame {len(ek)} matches, median {np.median(ek):.2f} px, {np.mean(ek <= 3):.0%} within 3 px; "
          f"frame to frame {len(ec)}, median {np.median(ec):.2f} px")
    assert len(ek) >= 20
    assert np.mean(ek <= 3.0) >= 0.7
    assert np.median(ek) < np.median(ec)


@pytest.mark.slow
def test_keyframe_points_far_from_their_prediction_or_hidden_are_not_matched(scene):
    """The gates: the previous estimate 1 m to the camera's right puts every prediction beyond ``max_px``; the
    previous estimate turned by 180 degrees about the vertical hides the key frame's points
    (they face away), so almost none is matched; at the key pose itself every key point matches
    its own feature. The foreshortening gate: see below."""
    seq, actor, cam = scene["seq"], scene["actors"][0], scene["cams"][0]
    P0 = seq.gt.frame(0).poses[0]
    V0 = actor.skin(P0)
    lab = seq.gt.person_labels(0, 0)
    feats = sift_features(seq.image(0, 0), lab == 1)
    key = keyframe_features(cam, V0, actor.faces, feats)
    assert len(key[0]) >= 20
    fid, bary, tg = keyframe_correspondences(cam, key, V0, actor.faces, feats, max_px=10.0)
    assert len(fid) >= 0.9 * len(key[0])
    X = np.einsum("mk,mki->mi", bary, V0[actor.faces[fid]])
    assert np.median(np.linalg.norm(cam.project(X) - tg, axis=1)) < 1.0
    far = keyframe_correspondences(cam, key, V0 + cam.R[0], actor.faces, feats, max_px=10.0)  # 1 m to the right
    assert len(far[0]) == 0
    c = V0.mean(0)
    R = np.diag([-1.0, -1.0, 1.0])  # 180 degrees about z
    turned = keyframe_correspondences(cam, key, (V0 - c) @ R.T + c, actor.faces, feats, max_px=10.0)
    assert len(turned[0]) <= 0.1 * len(key[0])
    # turned by 45 degrees: the normals of a standing body's sides turn by about that much, so
    # the 30-degree gate drops nearly all key points that a 90-degree gate keeps
    a = np.deg2rad(45.0)
    R45 = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    V45 = (V0 - c) @ R45.T + c
    n30 = len(keyframe_correspondences(cam, key, V45, actor.faces, feats, max_px=1e4)[0])
    n90 = len(keyframe_correspondences(cam, key, V45, actor.faces, feats, max_px=1e4, max_turn_deg=90.0)[0])
    print(f"turned 45 degrees: {n30} matches with the 30-degree gate, {n90} with a 90-degree one, of {len(key[0])}")
    assert n90 >= 10 and n30 <= 0.2 * n90


@pytest.mark.slow
def test_sift_at_reduced_scale_reports_full_size_pixels(scene):
    """Known answer: an image blown up 2x by pixel repetition, searched at scale 0.5 (area
    averaging gives back the original exactly), yields the original's features with keypoints
    at 2 (u + 0.5) - 0.5."""
    import cv2

    seq = scene["seq"]
    img, lab = seq.image(0, FRAME), seq.gt.person_labels(0, FRAME) == 1
    big = cv2.resize(img, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    big_mask = cv2.resize(lab.astype(np.uint8), None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST) > 0
    kp, desc = sift_features(img, lab)
    kp2, desc2 = sift_features(big, big_mask, scale=0.5)
    assert len(kp) > 20 and len(kp2) == len(kp)
    np.testing.assert_allclose(kp2, 2 * (kp + 0.5) - 0.5, atol=1e-3)
    np.testing.assert_array_equal(desc2, desc)
    with pytest.raises(ValueError, match="scale"):
        sift_features(img, lab, scale=0.0)


def test_neutral_prior_pulls_the_head_twist_back():
    """Known answer of the prior alone: with pose0 = theta0 and only the two quadratic terms
    (temporal weight p, neutral weight n), the minimiser of p (t - t0)^2 + n t^2 is
    t0 p / (p + n); the cost and its LM quantities are built from the same diagonal."""
    from dataclasses import replace as _replace

    cfg = _replace(LocalFitConfig(), neutral_weight=300.0)
    d = dof_index("neck_twist")
    n, p = neutral_diag(cfg), prior_diag(cfg)
    assert n[d] == 300.0 and np.count_nonzero(n) == 1
    assert not np.any(neutral_diag(LocalFitConfig()))  # off by default
    pose0 = np.zeros(39)
    pose0[d] = np.radians(60)
    t = np.linspace(-1, 2, 3001)
    costs = []
    for v in t:
        q = pose0.copy()
        q[d] = v
        costs.append(prior_cost(q, pose0, cfg))
    assert t[int(np.argmin(costs))] == pytest.approx(pose0[d] * p[d] / (p[d] + n[d]), abs=1e-3)


@pytest.mark.slow
def test_neutral_prior_acts_in_the_fit(scene):
    """In the LM fit the silhouettes barely constrain the head's twist: started 50 degrees off,
    the fit leaves it far off without the neutral prior and brings it towards 0 with it."""
    from dataclasses import replace as _replace

    k = 0
    actor, P = scene["actors"][k], scene["P"]
    d = dof_index("neck_twist")
    p0 = P[k].copy()
    p0[d] += np.radians(50)
    out = {}
    for w in (0.0, 3000.0):
        pose, _ = fit_pose(actor, p0, scene["cams"], scene["contours"][k], None,
                           _replace(LocalFitConfig(), neutral_weight=w), scene["occ"][k])
        out[w] = pose[d]
    print("neck twist after the fit (deg): without %.1f, with %.1f; truth %.1f"
          % (np.degrees(out[0.0]), np.degrees(out[3000.0]), np.degrees(P[k][d])))
    assert abs(out[3000.0]) < abs(out[0.0]) - np.radians(10)
