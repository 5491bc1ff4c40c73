"""Metric functions (mhhi.metrics.*), called as (gt, estimate, *, options): hand-computed
answers, invariants, argument checks."""
import math

import numpy as np
import pytest
import trimesh

from mhhi.metrics.contact import penetration_depth_mm
from mhhi.metrics.identity import identity_swaps
from mhhi.metrics.joints import (PCP_LIMBS, joint_errors, mpjpe, pa_mpjpe, pck, pck_correct, pcp, pcp_correct,
                                 procrustes_align)
from mhhi.metrics.markers import error_summary, marker_errors, marker_errors_mm, pair_markers
from mhhi.metrics.segmentation import boundary_fscore, boundary_mask, iou, person_boundary_f, segmentation_scores
from mhhi.skeleton import JOINTS


def _rot(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


# ------------------------------------------------------------------------------------ markers
VERTS = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])


def test_pair_markers_nearest_vertex():
    markers = np.array([[0.9, 0.1, 0.0], [0.1, 0.1, 0.1], [0.0, 0.2, 0.95], [0.2, 0.7, 0.0]])
    np.testing.assert_array_equal(pair_markers(markers, VERTS), [1, 0, 3, 2])
    assert pair_markers(markers, VERTS).dtype.kind == "i"


def test_pair_markers_missing_marker_is_unpaired():
    markers = np.array([[0.9, 0, 0], [np.nan, 0, 0]])
    np.testing.assert_array_equal(pair_markers(markers, VERTS), [1, -1])


def test_marker_errors_pair_on_first_frame_then_fixed():
    # marker 0 sits on vertex 1 in frame 0; in frame 1 vertex 1 moves by (0.03, 0.04, 0) and
    # vertex 0 moves under the marker -- the pairing stays with vertex 1: error 0.05 m
    markers = np.array([[[1.0, 0, 0]], [[1.0, 0, 0]]])
    v1 = VERTS.copy()
    v1[1] += [0.03, 0.04, 0.0]
    v1[0] = [1.0, 0, 0]
    verts = np.stack([VERTS, v1])
    e = marker_errors(markers, verts)
    assert e.shape == (2, 1)
    np.testing.assert_allclose(e, [[0.0], [0.05]], atol=1e-12)
    # explicit pairing to vertex 3: distances sqrt(2) and |(1,0,0)-(0,0,1)| = sqrt(2)
    np.testing.assert_allclose(marker_errors(markers, verts, pairing=np.array([3])), [[math.sqrt(2)]] * 2)
    np.testing.assert_allclose(marker_errors_mm(markers, verts), [[0.0], [50.0]], atol=1e-9)


def test_marker_errors_match_a_loop_nan_stays_missing_and_frame_order_does_not_matter(rng):
    T, M, V = 6, 5, 40
    verts = rng.normal(size=(T, V, 3))
    markers = verts[:, :M] + rng.normal(scale=0.01, size=(T, M, 3))
    markers[3, 2] = np.nan
    pairing = pair_markers(markers[0], verts[0])
    e = marker_errors(markers, verts, pairing=pairing)
    ref = np.array([[np.linalg.norm(markers[t, m] - verts[t, pairing[m]]) for m in range(M)] for t in range(T)])
    np.testing.assert_allclose(e, ref)
    assert np.isnan(e[3, 2]) and np.isfinite(np.delete(e.ravel(), 3 * M + 2)).all()
    perm = rng.permutation(T)
    np.testing.assert_allclose(marker_errors(markers[perm], verts[perm], pairing=pairing), e[perm])
    s = error_summary(1000 * e)
    sp = error_summary(1000 * e[perm])
    assert s == pytest.approx(sp)


def test_error_summary_hand_computed():
    s = error_summary(np.array([[1.0, 2.0, np.nan], [3.0, 4.0, np.nan]]))
    assert set(s) == {"mean", "std", "median", "p90", "max"}
    assert s["mean"] == pytest.approx(2.5)
    assert s["std"] == pytest.approx(math.sqrt(1.25))  # population: mean of (1.5^2, .5^2, .5^2, 1.5^2)
    assert s["median"] == pytest.approx(2.5)
    assert s["p90"] == pytest.approx(3.7)  # linear: position 0.9 * 3 = 2.7 between 3 and 4
    assert s["max"] == 4.0
    assert all(isinstance(v, float) for v in s.values())


@pytest.mark.parametrize("x", [np.zeros(0), np.full((3, 2), np.nan)])
def test_error_summary_empty_is_nan(x):
    assert all(math.isnan(v) for v in error_summary(x).values())


def test_marker_argument_errors():
    with pytest.raises(ValueError, match="markers0"):
        pair_markers(np.zeros((3, 2)), VERTS)
    with pytest.raises(ValueError, match="vertices0"):
        pair_markers(np.zeros((3, 3)), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="markers"):
        marker_errors(np.zeros((2, 3)), np.zeros((2, 4, 3)))
    with pytest.raises(ValueError, match="vertices"):
        marker_errors(np.zeros((2, 3, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="frames"):
        marker_errors(np.zeros((2, 3, 3)), np.zeros((3, 4, 3)))
    with pytest.raises(ValueError, match="pairing"):
        marker_errors(np.zeros((2, 3, 3)), np.zeros((2, 4, 3)), pairing=np.array([0, 1]))
    with pytest.raises(ValueError, match="pairing"):
        marker_errors(np.zeros((2, 3, 3)), np.zeros((2, 4, 3)), pairing=np.array([0, 1, 4]))
    with pytest.raises(ValueError, match="infinite"):
        error_summary(np.array([1.0, np.inf]))


# ------------------------------------------------------------------------------------- joints
def test_mpjpe_hand_computed():
    gt = np.zeros((2, 3, 3))
    pred = gt.copy()
    pred[0] += [3.0, 4.0, 0.0]            # every joint off by 5
    pred[1, :, 2] = [1.0, 2.0, 3.0]       # errors 1, 2, 3 -> mean 2
    np.testing.assert_allclose(mpjpe(gt, pred), [5.0, 2.0])
    np.testing.assert_allclose(joint_errors(gt, pred), [[5.0] * 3, [1.0, 2.0, 3.0]])


def test_mpjpe_frame_order_does_not_matter_and_a_nan_joint_spoils_only_its_frame(rng):
    gt = rng.normal(size=(5, 17, 3))
    pred = gt + rng.normal(scale=0.05, size=gt.shape)
    perm = rng.permutation(5)
    np.testing.assert_allclose(mpjpe(gt[perm], pred[perm]), mpjpe(gt, pred)[perm])
    pred[2, 4] = np.nan
    m = mpjpe(gt, pred)
    assert np.isnan(m[2]) and np.isfinite(np.delete(m, 2)).all()


def test_procrustes_recovers_similarity_copy(rng):
    gt = rng.normal(size=(17, 3))
    pred = 1.7 * gt @ _rot([1, 2, 3], 0.9).T + [0.3, -2.0, 5.0]
    np.testing.assert_allclose(procrustes_align(gt, pred), gt, atol=1e-10)
    # without scale the rotation and translation are still found, the size is not
    al = procrustes_align(gt, pred, scale=False)
    np.testing.assert_allclose(al - al.mean(0), 1.7 * (gt - gt.mean(0)), atol=1e-10)
    frames = np.stack([pred, gt, 0.5 * gt @ _rot([0, 0, 1], 2.5).T])
    np.testing.assert_allclose(pa_mpjpe(np.stack([gt] * 3), frames), 0.0, atol=1e-10)


def test_procrustes_hand_computed_scale():
    # gt: (+-1,0,0), (0,+-1,0); pred stretched along x: (+-2,0,0), (0,+-1,0). By symmetry
    # R = I, t = 0; Sigma = G^T P / 4 = diag(1, 1/2, 0), sigma_p^2 = 10/4, c = 1.5/2.5 = 0.6:
    # aligned (+-1.2,0,0), (0,+-0.6,0), errors 0.2, 0.2, 0.4, 0.4 -> PA-MPJPE 0.3
    gt = np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
    pred = gt * [2.0, 1.0, 1.0]
    np.testing.assert_allclose(procrustes_align(gt, pred), pred * 0.6, atol=1e-12)
    moved = pred @ _rot([1, 1, 0], 1.1).T * 3 + 7
    np.testing.assert_allclose(pa_mpjpe(np.stack([gt, gt]), np.stack([pred, moved])), [0.3, 0.3], atol=1e-12)


def test_procrustes_excludes_reflection(rng):
    gt = rng.normal(size=(17, 3))
    mirrored = gt * [-1.0, 1.0, 1.0]
    assert pa_mpjpe(gt[None], mirrored[None])[0] > 0.1
    al = procrustes_align(gt, mirrored)
    # the fitted map is a proper rotation: orientation of any 4 points is preserved
    a, b = al[:4] - al[0], mirrored[:4] - mirrored[0]
    assert np.sign(np.linalg.det(a[1:])) == np.sign(np.linalg.det(b[1:]))


def test_pa_mpjpe_is_at_most_mpjpe_and_equals_the_aligned_error_frame_by_frame(rng):
    gt = rng.normal(size=(8, 17, 3))
    pred = gt + rng.normal(scale=0.1, size=gt.shape) + [0.2, 0.0, 0.0]
    pa = pa_mpjpe(gt, pred)
    assert (pa <= mpjpe(gt, pred) + 1e-12).all()
    perm = rng.permutation(8)
    np.testing.assert_allclose(pa_mpjpe(gt[perm], pred[perm]), pa[perm])
    for t in range(8):
        np.testing.assert_allclose(pa[t], np.linalg.norm(procrustes_align(gt[t], pred[t]) - gt[t], axis=1).mean())


def test_pck_hand_computed():
    gt = np.zeros((1, 5, 3))
    pred = np.zeros((1, 5, 3))
    pred[0, :, 0] = [0.03, 0.05, 0.12, 0.2, np.nan]  # exact errors; the NaN one is incorrect
    r = pck(gt, pred)
    assert list(r) == [0.05, 0.10, 0.15]
    assert r == {0.05: 0.4, 0.10: 0.4, 0.15: 0.6}
    assert pck(gt, pred, thresholds=(0.2,)) == {0.2: 0.8}
    np.testing.assert_array_equal(pck_correct(gt, pred, threshold=0.12), [[True, True, True, False, False]])


def _pcp_frames(torso_end_error):
    # all limbs exact except the torso (pelvis, neck -- joints used by no other limb);
    # gt torso length 1, pelvis error 0.375, neck error as given
    gt = np.zeros((17, 3))
    gt[:, 0] = np.arange(17) * 0.25
    gt[JOINTS.index("pelvis")] = [0.0, 0.0, 0.0]
    gt[JOINTS.index("neck")] = [0.0, 0.0, 1.0]
    pred = gt.copy()
    pred[JOINTS.index("pelvis")] += [0.375, 0, 0]
    pred[JOINTS.index("neck")] += [0, torso_end_error, 0]
    return pred, gt


def test_pcp_alpha_rule_inside_and_outside():
    p_in, g = _pcp_frames(0.625)       # (0.375 + 0.625) / 2 = 0.5 <= 0.5 * 1: correct
    p_out, _ = _pcp_frames(0.6875)     # (0.375 + 0.6875) / 2 = 0.53125 > 0.5: incorrect
    overall, per = pcp(g[None], p_in[None])
    assert overall == 1.0 and per.shape == (9,) and (per == 1).all()
    overall, per = pcp(g[None], p_out[None])
    assert overall == pytest.approx(8 / 9)
    assert per[PCP_LIMBS.index(("pelvis", "neck"))] == 0.0
    overall, per = pcp(np.stack([g, g]), np.stack([p_in, p_out]))
    assert overall == pytest.approx(17 / 18)
    assert per[-1] == 0.5 and (per[:-1] == 1).all()
    np.testing.assert_array_equal(pcp_correct(np.stack([g, g]), np.stack([p_in, p_out])), [[True] * 9, [True] * 8 + [False]])
    # frame order does not matter; a stricter alpha makes the torso wrong
    assert pcp(np.stack([g, g]), np.stack([p_out, p_in]))[0] == pytest.approx(17 / 18)
    assert pcp(g[None], p_in[None], alpha=0.4)[1][-1] == 0.0


def test_pcp_limbs_are_the_nine_shelf_campus_parts_without_the_head():
    assert len(PCP_LIMBS) == 9
    assert all(a in JOINTS and b in JOINTS for a, b in PCP_LIMBS)
    assert ("pelvis", "neck") in PCP_LIMBS and ("knee_r", "ankle_r") in PCP_LIMBS


def test_pcp_matches_a_loop_over_frames_and_limbs(rng):
    gt = rng.normal(size=(4, 17, 3))
    pred = gt + rng.normal(scale=0.3, size=gt.shape)
    overall, per = pcp(gt, pred)
    ok = np.zeros((4, 9))
    for t in range(4):
        for k, (a, b) in enumerate(PCP_LIMBS):
            s, e = JOINTS.index(a), JOINTS.index(b)
            err = (np.linalg.norm(pred[t, s] - gt[t, s]) + np.linalg.norm(pred[t, e] - gt[t, e])) / 2
            ok[t, k] = err <= 0.5 * np.linalg.norm(gt[t, s] - gt[t, e])
    np.testing.assert_allclose(per, ok.mean(0))
    assert overall == pytest.approx(ok.mean())


def test_joint_argument_errors():
    a = np.zeros((2, 17, 3))
    for fn in (joint_errors, mpjpe, pa_mpjpe, pck, pcp, pcp_correct):
        with pytest.raises(ValueError, match=f"{fn.__name__}: gt must"):
            fn(np.zeros((17, 3)), a)
        with pytest.raises(ValueError, match=f"{fn.__name__}: estimate must"):
            fn(a, np.zeros((2, 17, 2)))
        with pytest.raises(ValueError, match="gt and estimate shapes differ"):
            fn(a, np.zeros((3, 17, 3)))
    with pytest.raises(ValueError, match="gt must"):
        procrustes_align(np.zeros((2, 17, 3)), np.zeros((17, 3)))
    with pytest.raises(ValueError, match="estimate must"):
        procrustes_align(np.zeros((17, 3)), np.zeros((16, 3)))
    with pytest.raises(ValueError, match="17 joints"):
        pcp(np.zeros((2, 5, 3)), np.zeros((2, 5, 3)))
    with pytest.raises(ValueError, match="limbs"):
        pcp(a, a, limbs=(("pelvis", "head"),))
    with pytest.raises(ValueError, match="threshold"):
        pck_correct(a, a, threshold=-0.1)
    with pytest.raises(TypeError):
        mpjpe(a, a, 0.1)  # options are keyword-only


# ------------------------------------------------------------------------------- segmentation
def test_iou_rectangles_hand_computed():
    pred = np.zeros((10, 10), int)
    gt = np.zeros((10, 10), int)
    pred[0:4, 0:6] = 1     # 24 px
    gt[2:6, 3:9] = 1       # 24 px; overlap rows 2-3, cols 3-5 = 6 px; union 42
    gt[8:, 8:] = 2         # another person: ignored for person 1
    assert iou(gt, pred, person=1) == pytest.approx(6 / 42)
    assert iou(pred, gt, person=1) == pytest.approx(6 / 42)
    assert iou(gt, pred, person=2) == 0.0
    assert math.isnan(iou(gt, pred, person=3))
    assert iou(gt, gt, person=2) == 1.0


def test_boundary_mask_is_the_inner_ring_and_ignores_the_image_border():
    m = np.zeros((5, 5), bool)
    m[1:4, 1:4] = True
    b = boundary_mask(m)
    ring = m.copy()
    ring[2, 2] = False
    np.testing.assert_array_equal(b, ring)
    # the image border is not a contour: a mask filling the left half has a 1-px boundary
    # only along its right edge
    h = np.zeros((4, 6), bool)
    h[:, :3] = True
    expect = np.zeros_like(h)
    expect[:, 2] = True
    np.testing.assert_array_equal(boundary_mask(h), expect)


def _square(x0, y0=5, n=10, shape=(30, 40)):
    m = np.zeros(shape, bool)
    m[y0:y0 + n, x0:x0 + n] = True
    return m


def _brute_f(gm, pm, tol):
    def bnd(m):
        out = np.zeros_like(m)
        H, W = m.shape
        for y in range(H):
            for x in range(W):
                if m[y, x]:
                    nb = [(y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)]
                    out[y, x] = any(0 <= a < H and 0 <= c < W and not m[a, c] for a, c in nb)
        return out

    bp, bg = np.argwhere(bnd(pm)), np.argwhere(bnd(gm))
    P = np.mean([np.min(np.hypot(*(bg - q).T)) <= tol for q in bp])
    R = np.mean([np.min(np.hypot(*(bp - q).T)) <= tol for q in bg])
    return 0.0 if P + R == 0 else 2 * P * R / (P + R)


def test_boundary_fscore_of_shifted_squares_by_hand_and_by_brute_force():
    gt = _square(5)
    assert boundary_fscore(gt, gt) == 1.0
    assert boundary_fscore(gt, _square(6), tolerance_px=2.0) == 1.0   # every boundary pixel within 1 px
    # 5 px shift, tolerance 2 (by hand): of the 36 ring pixels of the shifted square, the top
    # and bottom rows match at x = 10..16 (7 + 7) and the left column at rows 6, 7, 12, 13
    # (4); the right column does not: 18 / 36 = 0.5; recall the same by symmetry -> F = 0.5
    assert boundary_fscore(gt, _square(10), tolerance_px=2.0) == pytest.approx(0.5)
    for x0, tol in ((10, 2.0), (6, 0.0), (7, 1.0), (8, 1.5), (9, 3.0)):
        assert boundary_fscore(gt, _square(x0), tolerance_px=tol) == pytest.approx(_brute_f(gt, _square(x0), tol)), (x0, tol)
    blob = np.zeros((30, 40), bool)
    blob[3:20, 20:26] = True
    blob[10:14, 15:30] = True
    assert boundary_fscore(gt, blob, tolerance_px=2.0) == pytest.approx(_brute_f(gt, blob, 2.0))
    assert boundary_fscore(gt, blob, tolerance_px=2.0) == pytest.approx(boundary_fscore(blob, gt, tolerance_px=2.0))


def test_boundary_fscore_is_nan_for_two_empty_masks_and_0_for_one():
    empty = np.zeros((30, 40), bool)
    assert math.isnan(boundary_fscore(empty, empty))
    assert boundary_fscore(_square(5), empty) == 0.0
    assert boundary_fscore(empty, _square(5)) == 0.0


def test_segmentation_scores_per_person_hand_computed():
    pred = np.zeros((30, 40), int)
    gt = np.zeros((30, 40), int)
    pred[_square(6)] = 1
    gt[_square(5)] = 1
    pred[_square(25, y0=15)] = 2
    gt[_square(25, y0=15)] = 2
    s = segmentation_scores(gt, pred, n_persons=3)
    assert list(s) == [1, 2, 3]
    assert s[1] == (pytest.approx(90 / 110), 1.0)   # overlap 10 x 9, union 110
    assert s[2] == (1.0, 1.0)
    assert all(math.isnan(v) for v in s[3])
    assert person_boundary_f(gt, pred, person=1) == boundary_fscore(gt == 1, pred == 1) == 1.0


def test_segmentation_argument_errors():
    a = np.zeros((4, 5), int)
    with pytest.raises(ValueError, match="gt_labels"):
        iou(np.zeros((4, 5, 1), int), a, person=1)
    with pytest.raises(ValueError, match="pred_labels"):
        iou(a, np.zeros((4, 5)), person=1)            # float labels
    with pytest.raises(ValueError, match="gt_labels and pred_labels"):
        iou(a, np.zeros((5, 4), int), person=1)
    with pytest.raises(ValueError, match="gt_mask"):
        boundary_fscore(np.zeros(5, bool), np.zeros((4, 5), bool))
    with pytest.raises(ValueError, match="gt_mask and pred_mask"):
        boundary_fscore(np.zeros((4, 5), bool), np.zeros((5, 4), bool))
    with pytest.raises(ValueError, match="pred_labels"):
        segmentation_scores(a, np.zeros((5, 4), int), n_persons=2)
    with pytest.raises(ValueError, match="person_boundary_f: gt_labels and pred_labels"):
        person_boundary_f(a, np.zeros((5, 4), int), person=1)


# ----------------------------------------------------------------------------------- identity
def test_identity_swaps_flag_exchanged_estimates_but_not_missing_ones(rng):
    T, J = 4, 17
    gt = np.stack([rng.normal(size=(T, J, 3)), rng.normal(size=(T, J, 3)) + [3.0, 0, 0]], axis=1)
    pred = gt + rng.normal(scale=0.02, size=gt.shape)
    pred[2] = pred[2, ::-1]                       # frame 2: the two estimates exchanged
    np.testing.assert_array_equal(identity_swaps(gt, pred), [False, False, True, False])
    perm = rng.permutation(T)
    np.testing.assert_array_equal(identity_swaps(gt[perm], pred[perm]), identity_swaps(gt, pred)[perm])
    # only one estimate jumping onto the other actor is a swap too
    pred[1, 0] = gt[1, 1]
    assert identity_swaps(gt, pred)[1]
    # a missing estimate (NaN) is not a swap
    pred[3, 0] = np.nan
    assert not identity_swaps(gt, pred)[3]


def test_identity_swaps_hand_computed_three_actors():
    gt = np.zeros((2, 3, 1, 3))
    gt[:, :, 0, 0] = [0.0, 1.0, 2.0]
    pred = gt.copy()
    pred[0, 0, 0, 0] = 0.49          # 0.49 from own gt, 0.51 from actor 1: no swap
    pred[1, 2, 0, 0] = 1.4           # 0.6 from own gt (2.0), 0.4 from actor 1: swap
    np.testing.assert_array_equal(identity_swaps(gt, pred), [False, True])
    pred[0, 0, 0, 0] = 0.5           # a tie is not a swap
    assert not identity_swaps(gt, pred)[0]
    assert not identity_swaps(gt[:, :1], pred[:, :1]).any()   # one actor: never a swap


def test_identity_argument_errors():
    a = np.zeros((2, 2, 17, 3))
    with pytest.raises(ValueError, match="gt_joints"):
        identity_swaps(np.zeros((2, 17, 3)), a)
    with pytest.raises(ValueError, match="est_joints"):
        identity_swaps(a, np.zeros((2, 2, 17)))
    with pytest.raises(ValueError, match="gt_joints and est_joints"):
        identity_swaps(a, np.zeros((2, 3, 17, 3)))


# ------------------------------------------------------------------------------------ contact
def test_penetration_depth_of_overlapping_icospheres_is_their_overlap():
    s = trimesh.creation.icosphere(subdivisions=3, radius=0.1)
    v = np.asarray(s.vertices)
    # frame 0: centres 0.15 apart -> deepest vertex (a pole) 0.05 m inside the other sphere;
    # frame 1: centres 0.18 apart -> 0.02 m; frame 2: 0.25 apart -> apart, depth 0
    offsets = [0.15, 0.18, 0.25]
    va = np.stack([v] * 3)
    vb = np.stack([v + [d, 0, 0] for d in offsets])
    depth = penetration_depth_mm(va, vb, faces_a=s.faces, faces_b=s.faces)
    assert depth.shape == (3,)
    np.testing.assert_allclose(depth[:2], [50.0, 20.0], atol=3.0)
    assert depth[2] == 0.0
    # symmetric in the two meshes
    np.testing.assert_allclose(penetration_depth_mm(vb, va, faces_a=s.faces, faces_b=s.faces), depth)


def test_contact_argument_errors():
    s = trimesh.creation.icosphere(subdivisions=1, radius=0.1)
    v = np.asarray(s.vertices)[None]
    with pytest.raises(ValueError, match="verts_a"):
        penetration_depth_mm(v[0], v, faces_a=s.faces, faces_b=s.faces)
    with pytest.raises(ValueError, match="faces_b"):
        penetration_depth_mm(v, v, faces_a=s.faces, faces_b=s.faces[:, :2])
    with pytest.raises(ValueError, match="faces_b"):
        penetration_depth_mm(v, v, faces_a=s.faces, faces_b=s.faces + 1000)
    with pytest.raises(ValueError, match="frames"):
        penetration_depth_mm(v, np.concatenate([v, v]), faces_a=s.faces, faces_b=s.faces)
