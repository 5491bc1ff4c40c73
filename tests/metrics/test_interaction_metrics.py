"""Interaction metrics (issue 24): region contacts (Hi4D / BUDDI), errors at contact (CHI3D),
the pair (joint PA-MPJPE, root vector, depth order), penetration of the ground truth beside the
estimate's, identity over time (IDF1, HOTA's AssA) and the boundary-band IoUs -- each on a case
whose answer is worked out by hand, then on the CI suite's tiny sequences (oracle perfect,
frozen and noisy-oracle worse)."""
import math

import numpy as np
import pytest
import trimesh

from mhhi.camera import Camera
from mhhi.geometry import winding_numbers
from mhhi.metrics.contact import BodyPair, contact_counts, contact_frames, contact_point_distances, penetration_depth_mm
from mhhi.metrics.identity import HOTA_ALPHAS, hota_assa_terms, idf1_counts
from mhhi.metrics.joints import pa_mpjpe
from mhhi.metrics.pair import depth_order_correct, pair_pa_mpjpe, root_depths, root_vector_error
from mhhi.metrics.reductions import reduce
from mhhi.metrics.registry import FRAME_SELECTIONS, INPUTS, METRICS, PAIR, Breakdown, Metric, at_contact
from mhhi.metrics.segmentation import band_width_px, iou, iou_band, person_boundary_band, within_px
from mhhi.skeleton import PARTS

R = 0.1  # sphere radius (m)


# ------------------------------------------------------------------------------------ contact
@pytest.fixture(scope="module")
def spheres():
    """Sphere A (radius 0.1 m at the origin) and a copy of it mirrored through its centre; ``u``
    the direction of A's vertex ``v0`` with the largest x. Placing the copy's centre at
    ``(2 R + gap) u`` puts its vertex ``-v0 + (2 R + gap) u = (R + gap) u`` exactly ``gap`` from
    ``v0``: the closest vertex pair of the two spheres, on the line of the centres. Regions: A's
    cap facing B (``v . u > 0.9 R``) is ``hand_l``, the rest ``torso``; B's cap facing A is
    ``hand_r``, the rest ``head``."""
    s = trimesh.creation.icosphere(subdivisions=3, radius=R)
    v = np.asarray(s.vertices, dtype=np.float64)
    v0 = v[np.argmax(v[:, 0])]
    u = v0 / np.linalg.norm(v0)
    cap = v @ u > 0.9 * R
    parts_a = np.where(cap, PARTS.index("hand_l"), PARTS.index("torso"))
    parts_b = np.where(cap, PARTS.index("hand_r"), PARTS.index("head"))   # B = -v + c: the same vertices' cap faces A
    faces = np.asarray(s.faces)
    return dict(v=v, u=u, faces=faces, parts_a=parts_a, parts_b=parts_b)


def _b(sp, gap, turned=False):
    """B's vertices with the gap ``gap`` to A; ``turned``: B's cap facing away from A."""
    v = sp["v"] if turned else -sp["v"]
    return v + (2 * R + gap) * sp["u"]


def _pair(sp, gaps, turned=()):
    va = np.stack([sp["v"]] * len(gaps))
    vb = np.stack([_b(sp, g, t in turned) for t, g in enumerate(gaps)])
    return BodyPair(va, sp["parts_a"], vb, sp["parts_b"])


HAND_L, HAND_R, HEAD = PARTS.index("hand_l"), PARTS.index("hand_r"), PARTS.index("head")


def test_two_spheres_touch_below_the_contact_distance_and_not_above(spheres):
    # gaps of 1.5 cm and 1.99 cm are contacts (vertices within 2 cm), 2.01 cm and 5 cm are not
    bodies = _pair(spheres, [0.015, 0.0199, 0.0201, 0.05])
    c = bodies.contacts()
    assert c.pairs.sum(axis=(1, 2)).tolist() == [1, 1, 0, 0]
    assert c.pairs[0, HAND_L, HAND_R] and c.pairs[1, HAND_L, HAND_R]  # the two caps, nothing else
    assert contact_frames(bodies).tolist() == [True, True, False, False]
    # the contact point is the midpoint of the closest vertex pair: (R + gap / 2) u
    np.testing.assert_allclose(c.points[0, HAND_L, HAND_R], (R + 0.0075) * spheres["u"], atol=1e-12)
    assert np.isnan(c.points[2]).all()
    # the contact vertices are the ones within 2 cm of the other body: v0 among them, B's far side not
    v0 = int(np.argmax(spheres["v"][:, 0]))
    assert v0 in c.vertices_a[0] and len(c.vertices_a[2]) == 0
    # a larger contact distance sees the 5 cm gap too
    assert bodies.contacts(0.06).pairs[3, HAND_L, HAND_R]


def test_contact_precision_recall_f1_pool_counts_over_frames_by_hand(spheres):
    # gt:  contact, contact, none, contact
    # est: contact (TP), gap 3 cm (FN), gap 1 cm (FP), B turned: its head touches A's hand (FP + FN)
    gt = _pair(spheres, [0.015, 0.015, 0.05, 0.015])
    est = _pair(spheres, [0.015, 0.03, 0.01, 0.015], turned=(3,))
    assert est.contacts().pairs[3, HAND_L, HEAD] and not est.contacts().pairs[3, HAND_L, HAND_R]
    counts = contact_counts(gt, est)
    np.testing.assert_array_equal(counts, [[1, 0, 0], [0, 0, 1], [0, 1, 0], [0, 1, 1]])
    # pooled: TP 1, FP 2, FN 2 -> precision = recall = 1/3, F1 = 2 / (2 + 2 + 2) = 1/3
    for name in ("contact_precision", "contact_recall", "contact_f1"):
        assert METRICS[name].value(METRICS[name].samples(gt, est)) == pytest.approx(1 / 3)
    # the contact point error of each true contact: 0 (frame 0); frame 1: the estimate's closest
    # pair is 3 cm apart, its midpoint (R + 0.015) u against (R + 0.0075) u -> 7.5 mm; frame 3: B's
    # cap faces away, its midpoint with A's cap is at least 0.9 R farther along u
    d = contact_point_distances(gt, est)
    k = HAND_L * len(PARTS) + HAND_R
    assert d[0, k] == pytest.approx(0.0, abs=1e-12) and d[1, k] == pytest.approx(0.0075, abs=1e-12)
    assert np.isnan(d[2]).all() and d[3, k] >= 0.9 * R
    assert np.isnan(np.delete(d, k, axis=1)).all()  # only true contacts have a distance
    m = METRICS["contact_distance_mm"]
    assert m.value(m.samples(gt, est)) == pytest.approx(1000 * (0.0075 + d[3, k]) / 3)


def test_contact_scores_when_nobody_touches_are_nan_and_the_estimate_itself_is_perfect(spheres):
    apart = _pair(spheres, [0.05, 0.05])
    close = _pair(spheres, [0.01, 0.01])
    assert math.isnan(reduce("pooled_f1", contact_counts(apart, apart)))           # no contact anywhere
    assert math.isnan(reduce("pooled_precision", contact_counts(close, apart)))   # the estimate has none
    assert reduce("pooled_recall", contact_counts(close, apart)) == 0.0
    assert reduce("pooled_f1", contact_counts(close, apart)) == 0.0
    assert reduce("pooled_f1", contact_counts(close, close)) == 1.0
    assert np.nanmax(contact_point_distances(close, close)) == 0.0
    # without vertex parts every contact score is NaN
    no_parts = BodyPair(close.verts_a, None, close.verts_b, None)
    assert np.isnan(contact_counts(close, no_parts)).all()
    with pytest.raises(ValueError, match="parts_a"):
        BodyPair(close.verts_a, spheres["parts_a"][:-1], close.verts_b, None)
    with pytest.raises(ValueError, match="frames"):
        contact_counts(close, _pair(spheres, [0.01]))


# ------------------------------------------------------------------------------ penetration
def test_penetration_of_a_sphere_inside_a_sphere_is_its_depth_by_hand(spheres):
    """B (radius 0.03) inside A (radius 0.1), its centre 0.04 from A's along a vertex direction
    ``d`` of B: B's vertex ``-0.01 d`` is 0.01 from A's centre, 0.09 inside A's surface, the
    deepest; every vertex of B is inside (winding number 1), none of A inside B."""
    small = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    vs = np.asarray(small.vertices)
    d = vs[0] / np.linalg.norm(vs[0])
    vb = vs - 0.04 * d
    va = spheres["v"]
    assert np.allclose(winding_numbers(va, spheres["faces"], vb), 1.0, atol=1e-6)
    assert np.allclose(winding_numbers(vb, small.faces, va), 0.0, atol=1e-6)
    depth = penetration_depth_mm(va[None], vb[None], faces_a=spheres["faces"], faces_b=small.faces)
    assert depth[0] == pytest.approx(90.0, abs=3.0)
    # the ground-truth entries score the ground-truth meshes with the same function
    meshes = ((spheres["faces"], va[None]), (np.asarray(small.faces), vb[None]))
    m = METRICS["gt_penetration_max_mm"]
    assert m.inputs == "gt_meshes" and m.value(m.samples(meshes, None)) == pytest.approx(depth[0])
    apart = ((spheres["faces"], va[None]), (np.asarray(small.faces), vb[None] + [1.0, 0, 0]))
    assert m.value(m.samples(apart, None)) == 0.0


# --------------------------------------------------------------------------------- the pair
def _random_pair(rng, T=5):
    """(T, 2, 17, 3) joints: two persons about a metre apart."""
    g = rng.normal(scale=0.3, size=(T, 2, 17, 3))
    g[:, 1] += [1.0, 0.2, 0.0]
    return g


def _rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_pair_pa_mpjpe_is_invariant_to_one_similarity_of_the_pair_but_not_to_moving_one_person(rng):
    g = _random_pair(rng)
    Rm, s, t = _rotation(rng), 1.3, np.array([0.4, -2.0, 0.7])
    e = s * g @ Rm.T + t
    np.testing.assert_allclose(pair_pa_mpjpe(g, e), 0.0, atol=1e-9)
    moved = g.copy()
    moved[:, 1] += [0.3, 0.0, 0.0]  # person B 30 cm off
    per_actor = [pa_mpjpe(g[:, i], moved[:, i]) for i in range(2)]
    np.testing.assert_allclose(per_actor, 0.0, atol=1e-9)   # each person alone aligns away
    assert (pair_pa_mpjpe(g, moved) > 0.05).all()             # the pair does not
    # ... and the root vector error is the 30 cm, exactly; a common shift is no error
    np.testing.assert_allclose(root_vector_error(g, moved), 0.3, atol=1e-12)
    np.testing.assert_allclose(root_vector_error(g, g + [5.0, 1.0, 0.0]), 0.0, atol=1e-12)
    bad = e.copy()
    bad[2, 0, 4] = np.nan
    assert np.isnan(pair_pa_mpjpe(g, bad)[2]) and np.isfinite(pair_pa_mpjpe(g, bad)[[0, 1, 3, 4]]).all()


def test_depth_order_by_hand():
    # views: B farther (est right), A farther (est wrong), equal depths (no order: NaN),
    # B farther but the estimate has a tie (wrong)
    gt = np.array([[[1.0, 2.0], [3.0, 2.0], [2.0, 2.0], [1.0, 4.0]]])
    est = np.array([[[1.5, 1.6], [2.0, 2.5], [1.0, 2.0], [3.0, 3.0]]])
    c = depth_order_correct(gt, est)
    assert c.shape == (1, 4, 1)
    np.testing.assert_array_equal(c[0, :, 0], [1.0, 0.0, np.nan, 0.0])
    m = METRICS["depth_order_accuracy"]
    assert m.value(m.samples(gt, est)) == pytest.approx(1 / 3)


def test_root_depths_are_the_camera_z_of_the_pelvis():
    K = np.array([[100.0, 0, 50], [0, 100, 50], [0, 0, 1]])
    front = Camera("front", K, np.zeros(5), np.eye(3), np.array([0.0, 0.0, 5.0]), 100, 100)
    # looking along -z from the other side: R = diag(1, -1, -1)
    back = Camera("back", K, np.zeros(5), np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 5.0]), 100, 100)
    j = np.zeros((1, 2, 17, 3))
    j[0, 0, 0] = [0, 0, 1.0]   # A's pelvis
    j[0, 1, 0] = [0, 0, -1.0]  # B's pelvis
    j[0, :, 1:] = 9.0          # other joints do not count
    d = root_depths(j, [front, back])
    np.testing.assert_allclose(d, [[[6.0, 4.0], [4.0, 6.0]]])
    # in front A is farther, from behind B is: an estimate with the two swapped is wrong in both
    assert np.nansum(depth_order_correct(d, d[..., ::-1])) == 0


# ------------------------------------------------------------------------------- identity
def _tracks(T=10, rng=None):
    """(T, 2, 17, 3): actor A's joints about x = 0, B's about x = 1 m (never within 0.2 m)."""
    rng = rng or np.random.default_rng(1)
    g = rng.normal(scale=0.02, size=(T, 2, 17, 3))
    g[:, 1] += [1.0, 0.0, 0.0]
    return g


def _value(name, gt, est):
    m = METRICS[name]
    per = [m.samples(gt, est, actor=i) for i in range(gt.shape[1])]
    return [m.value(s) for s in per] + [m.value(INPUTS[m.inputs].pool(per))]


def test_idf1_and_assa_of_a_swap_in_3_of_10_frames_by_hand():
    g = _tracks()
    e = g.copy()
    e[3:6] = g[3:6, ::-1]  # the estimates exchanged in frames 3, 4, 5
    # IDF1: the best assignment keeps the labels (7 matching frames each, 3 crossed): per actor
    # IDTP 7, IDFP 3, IDFN 3 -> 14 / 20 = 0.7; pooled 28 / 40 = 0.7
    np.testing.assert_allclose(_value("idf1", g, e), [0.7, 0.7, 0.7])
    np.testing.assert_array_equal(idf1_counts(g, e, actor=0)[3:6], [[0, 1, 1]] * 3)
    # AssA: every detection is a TP at every alpha (similarity 1); TPA(A, a) = 7, TPA(A, b) = 3
    # with 10 detections each: A = 7 / (10 + 10 - 7) = 7/13 for 7 TPs, 3 / 17 for 3 TPs
    want = (7 * 7 / 13 + 3 * 3 / 17) / 10
    np.testing.assert_allclose(_value("hota_assa", g, e), [want] * 3)
    assert METRICS["identity_swaps"].value(METRICS["identity_swaps"].samples(g, e)) == 3
    np.testing.assert_allclose(_value("idf1", g, g), 1.0)
    np.testing.assert_allclose(_value("hota_assa", g, g), 1.0)


def test_idf1_and_assa_of_a_track_missing_in_2_frames_and_of_a_5_cm_offset_by_hand():
    g = _tracks()
    e = g.copy()
    e[[2, 7], 1] = np.nan  # B's estimate missing twice
    # B: IDTP 8, IDFP 0, IDFN 2 -> 16/18; A: 1; pooled: 36/38
    np.testing.assert_allclose(_value("idf1", g, e), [1.0, 16 / 18, 36 / 38])
    # B's TPs: A(c) = 8 / (10 + 8 - 8) = 0.8; pooled (10 * 1 + 8 * 0.8) / 18
    np.testing.assert_allclose(_value("hota_assa", g, e), [1.0, 0.8, (10 + 8 * 0.8) / 18])
    # every joint 4.5 cm off: similarity 1 - 0.045 / 0.2 = 0.775, a TP for alpha <= 0.75 only
    shifted = g + [0.045, 0.0, 0.0]
    n_tp = int(np.sum(HOTA_ALPHAS <= 0.775))
    assert n_tp == 15
    np.testing.assert_allclose(_value("hota_assa", g, shifted), n_tp / len(HOTA_ALPHAS))
    np.testing.assert_allclose(_value("idf1", g, shifted), 1.0)  # 4.5 cm < the 0.2 m threshold
    far = g + [0.25, 0.0, 0.0]  # beyond the threshold: no match at all
    np.testing.assert_allclose(_value("idf1", g, far), 0.0)
    terms = hota_assa_terms(g, far, actor=0)
    assert terms.shape == (10, 19, 2) and not terms.any()


# ---------------------------------------------------------------------------- boundary band
def _labels():
    """4 x 8: person 1 in columns 0-3, person 2 in columns 4-7."""
    g = np.zeros((4, 8), dtype=np.uint8)
    g[:, :4], g[:, 4:] = 1, 2
    return g


def test_band_width_scales_with_the_image_width():
    assert [band_width_px(w) for w in (324, 96, 1296, 8, 405)] == [4, 1, 16, 1, 5]


def test_boundary_band_and_its_iou_on_a_tiny_label_image_by_hand():
    g = _labels()
    band = person_boundary_band(g, k=1)
    assert band[:, 3].all() and band[:, 4].all() and band.sum() == 8  # column 3 (person 1), 4 (person 2)
    p = np.zeros_like(g)
    p[:, :5], p[:, 5:] = 1, 2  # person 1 one column too wide
    # W = 8 -> k = max(1, round(4 * 8 / 324)) = 1. Person 1 in the band: predicted columns 3-4
    # (8 px), true column 3 (4 px) -> 4 / 8; person 2: true column 4, predicted none there -> 0
    assert iou_band(g, p, person=1) == pytest.approx(0.5) and iou_band(g, p, person=2) == 0.0
    assert iou(g, p, person=1) == pytest.approx(16 / 20) and iou(g, p, person=2) == pytest.approx(12 / 16)
    # k = round(4 * 8 / 16) = 2: band columns 2-5; person 1: 8 / 12, person 2: 4 / 8
    assert person_boundary_band(g, k=2)[:, 2:6].all() and person_boundary_band(g, k=2).sum() == 16
    assert iou_band(g, p, person=1, ref_width=16) == pytest.approx(8 / 12)
    assert iou_band(g, p, person=2, ref_width=16) == pytest.approx(0.5)
    assert iou_band(g, g, person=1) == 1.0


def test_band_distances_are_euclidean_and_an_empty_band_is_nan():
    g = np.zeros((3, 3), dtype=np.uint8)
    g[0, 0], g[1, 1] = 2, 1  # diagonal neighbours: sqrt(2) apart
    assert not person_boundary_band(g, k=1).any()
    assert person_boundary_band(g, k=1.5).sum() == 2
    assert math.isnan(iou_band(g, g, person=1))  # W = 3 -> k = 1: no band
    one = np.ones((4, 4), dtype=np.uint8)
    assert math.isnan(iou_band(one, one, person=1))  # a single person has no boundary with another
    m = np.zeros((5, 9), dtype=bool)
    m[2, 4] = True
    assert within_px(m, 2).sum() == 13 and within_px(m, 2)[0, 4] and not within_px(m, 2)[0, 3]  # the disk


# ------------------------------------------------------------------------------ the registry
def test_contact_variants_follow_the_name_rule_and_keep_the_base_computation():
    names = [n for n in METRICS if "@" in n]
    assert names == ["marker_mean_mm@contact", "mpjpe_mm@contact", "pa_mpjpe_mm@contact", "surface_mean_mm@contact"]
    for n in names:
        m, base = METRICS[n], METRICS[n.split("@")[0]]
        assert m.frames == "contact" and base.frames == "all" and base.at_contact
        assert (m.inputs, m.compute, m.reduction, m.scale, m.unit, m.direction) == (
            base.inputs, base.compute, base.reduction, base.scale, base.unit, base.direction)
        assert m.breakdowns == () and "contact frames" in m.doc
    assert set(FRAME_SELECTIONS) == {"all", "contact"}
    base = dict(unit="mm", direction="lower", inputs="joints", compute=pa_mpjpe, reduction="mean", doc="d")
    assert at_contact(Metric("x_mm", **base, breakdowns=(Breakdown("per_frame", "x"),))).name == "x_mm@contact"
    for name, frames in (("x_mm@contact", "all"), ("x_mm", "contact"), ("x_mm@all", "all"), ("x_mm@", "all"),
                         ("x_mm@bogus", "bogus"), ("x mm@contact", "contact")):
        with pytest.raises(ValueError, match="x"):
            Metric(name, frames=frames, **base)
    with pytest.raises(ValueError, match="no breakdowns"):
        Metric("x_mm@contact", frames="contact", breakdowns=(Breakdown("per_frame", "x"),), **base)


def test_pooled_reductions_by_hand():
    c = np.array([[2, 1, 0], [1, 0, 3], [np.nan, np.nan, np.nan]])  # TP 3, FP 1, FN 3; the NaN row skipped
    assert reduce("pooled_precision", c) == pytest.approx(3 / 4)
    assert reduce("pooled_recall", c) == pytest.approx(3 / 6)
    assert reduce("pooled_f1", c) == pytest.approx(6 / (6 + 1 + 3))
    assert math.isnan(reduce("pooled_f1", np.zeros((4, 3)))) and math.isnan(reduce("pooled_f1", np.zeros((0, 3))))
    x = np.zeros((3, 2, 2))
    x[:, 0] = [[0.5, 1], [1.0, 1], [0.0, 0]]  # threshold 0: (0.5 + 1) / 2; threshold 1: nothing -> 0
    assert reduce("mean_of_pooled_ratios", x) == pytest.approx((0.75 + 0.0) / 2)
    with pytest.raises(ValueError, match="TP, FP, FN"):
        reduce("pooled_f1", np.zeros((3, 2)))


# ------------------------------------------------------------------- scored runs (CI sequences)
NEW = ["contact_precision", "contact_recall", "contact_f1", "contact_distance_mm", "gt_contact_frames",
       "marker_mean_mm@contact", "mpjpe_mm@contact", "pa_mpjpe_mm@contact", "surface_mean_mm@contact",
       "pair_pa_mpjpe_mm", "root_vector_error_mm", "depth_order_accuracy", "idf1", "hota_assa",
       "penetration_mean_mm", "penetration_max_mm", "gt_penetration_mean_mm", "gt_penetration_max_mm",
       "iou_band", "iou_contact"]
#: what the oracle (the ground truth itself) scores
PERFECT = {"contact_precision": 1.0, "contact_recall": 1.0, "contact_f1": 1.0, "contact_distance_mm": 0.0,
           "marker_mean_mm@contact": 0.0, "mpjpe_mm@contact": 0.0, "pa_mpjpe_mm@contact": 0.0,
           "surface_mean_mm@contact": 0.0, "pair_pa_mpjpe_mm": 0.0, "root_vector_error_mm": 0.0,
           "depth_order_accuracy": 1.0, "idf1": 1.0, "hota_assa": 1.0, "iou_band": 1.0, "iou_contact": 1.0}


@pytest.fixture(scope="module")
def dance_scores(ci_bench):
    """The CI suite's tiny dance (the two touch in every frame) scored for the oracle, frozen and
    the noisy oracle (5 deg)."""
    from mhhi.metrics.score import score_run

    seq = ci_bench / "sequences" / "tiny-dance"
    return {t: score_run(seq, ci_bench / "jobs" / "tiny-dance" / t / "run")
            for t in ("oracle", "frozen", "noisy-oracle-5deg")}


@pytest.mark.slow
def test_the_oracle_is_perfect_on_every_interaction_metric_and_the_others_are_worse(dance_scores):
    s = dance_scores
    assert s["oracle"].value("gt_contact_frames") >= 1  # the dance has contact frames
    for name, want in PERFECT.items():
        for actor in ((PAIR, "A", "B") if METRICS[name].per_actor else (PAIR,)):
            # (the runs store vertices in float32: errors of ~1e-5 mm)
            assert s["oracle"].value(name, actor) == pytest.approx(want, abs=1e-3), (name, actor)
    # the oracle's meshes are the performers' surfaces: its penetration is the ground truth's
    for k in ("mean", "max"):
        assert s["oracle"].value(f"penetration_{k}_mm") == pytest.approx(s["oracle"].value(f"gt_penetration_{k}_mm"))
    for tracker in ("frozen", "noisy-oracle-5deg"):
        worse = []
        for name, want in PERFECT.items():
            v = s[tracker].value(name)
            better = METRICS[name].higher_is_better
            assert (v <= want + 1e-9) if better else (v >= want - 1e-9), (tracker, name, v)
            worse.append(v < want - 1e-6 if better else v > want + 1e-6)
        # worse on the errors at contact, the pair errors and the band IoU at least
        for name in ("mpjpe_mm@contact", "pair_pa_mpjpe_mm", "root_vector_error_mm", "contact_distance_mm", "iou_band"):
            assert worse[list(PERFECT).index(name)], (tracker, name)
    # the ground truth's penetration is the sequence's: the same for every tracker
    assert len({round(x.value("gt_penetration_max_mm"), 9) for x in s.values()}) == 1


@pytest.mark.slow
def test_every_new_metric_is_in_the_table_and_the_json_summary(dance_scores):
    s = dance_scores["noisy-oracle-5deg"]
    assert set(NEW) <= set(s.summary.metric)
    text = s.table()
    for name in NEW:
        assert any(line.split()[0] == name for line in text.splitlines()[3:]), name
    rows = {(r["actor"], r["metric"]) for r in s.to_dict()["summary"]}
    assert ("A", "idf1") in rows and (PAIR, "idf1") in rows and (PAIR, "contact_f1") in rows
    pf = s.per_frame
    flags = pf[(pf.metric == "gt_contact") & (pf.actor == PAIR)].value.to_numpy()
    assert len(flags) == len(s.per_frame.frame.unique()) and set(flags) <= {0.0, 1.0}


@pytest.mark.slow
def test_contact_frames_select_the_frames_of_the_at_contact_metrics(tiny_sequence, tmp_path, monkeypatch):
    """With contact frames 0, 2 and 5 (set here), ``mpjpe_mm@contact`` is the mean of the
    per-frame MPJPE at those frames, per actor and pooled; no contact frame at all gives NaN rows."""
    from mhhi.metrics import score as score_mod
    from mhhi.run import RunWriter
    from mhhi.sequence import Sequence
    from mhhi.skeleton import dof_index

    seq = Sequence.open(tiny_sequence)
    poses = seq.gt.poses().copy()
    poses[:, 0, dof_index("pelvis_tx")] += np.linspace(0.0, 0.05, len(poses))  # A drifts off, frame by frame
    w = RunWriter(tmp_path / "run", tracker="drift", params={}, sequence=seq, frames=range(len(poses)))
    run = w.finalize(poses, timings={"total": np.full(len(poses), 0.1)})
    chosen = np.zeros(len(poses), dtype=bool)
    chosen[[0, 2, 5]] = True
    real = score_mod._RunInputs.frame_mask
    monkeypatch.setattr(score_mod._RunInputs, "frame_mask",
                        lambda self, sel: chosen if sel == "contact" else real(self, sel))
    s = score_mod.score_run(seq, run, penetration=False)
    pf = s.per_frame[s.per_frame.metric == "mpjpe_mm"]
    for actor in ("A", "B"):
        at = pf[pf.actor == actor].set_index("frame").value
        assert s.value("mpjpe_mm@contact", actor) == pytest.approx(at.iloc[[0, 2, 5]].mean())
    both = pf[pf.frame.isin(pf.frame.unique()[[0, 2, 5]])].value.mean()
    assert s.value("mpjpe_mm@contact") == pytest.approx(both)
    monkeypatch.setattr(score_mod._RunInputs, "frame_mask",
                        lambda self, sel: np.zeros(len(poses), bool) if sel == "contact" else real(self, sel))
    s = score_mod.score_run(seq, run, penetration=False)
    assert math.isnan(s.value("mpjpe_mm@contact")) and "mpjpe_mm@contact" in set(s.summary.metric)
