"""The label rasteriser (mhhi.tracker.label_raster) and the 3D shape prior (mhhi.tracker.shape_prior),
paper sections 4.2.1-4.2.2, on the ``small_sequence`` fixture (4 x 324x243, handshake)."""
import numpy as np
import pytest

from mhhi.raster import rasterize
from mhhi.skeleton import PARTS, clamp_to_limits
from mhhi.tracker import label_raster as lr
from mhhi.tracker.shape_prior import ShapePriorConfig, diffused_prior, shape_prior

HAND_R, TORSO = PARTS.index("hand_r"), PARTS.index("torso")
SCALE = 1 / 3  # 324x243 -> 108x81 (0.25 would give a non-integer height)


@pytest.fixture(scope="module")
def seq(small_sequence):
    from mhhi.sequence import Sequence

    return Sequence.open(small_sequence)


@pytest.fixture(scope="module")
def scene(seq):
    return list(seq.cameras), seq.actors


@pytest.fixture(scope="module")
def prior1(seq, scene):
    """The 3D prior of frame 1 from the ground-truth poses of frame 0."""
    cams, actors = scene
    sils = [seq.silhouette(c, 1) for c in range(len(cams))]
    return shape_prior(cams, actors, seq.gt.frame(0).poses, sils, ShapePriorConfig(scale=SCALE), frame=1)


def _full_meshes(actors):
    faces = [a.faces for a in actors]
    codes = [lr.label_code(k, a.face_parts) for k, a in enumerate(actors)]
    return faces, codes


def _gt_small(img):
    """Ground-truth label image sampled at the prior's pixel centres ((i + 0.5) * 3 - 0.5 = 3 i + 1)."""
    return img[1::3, 1::3]


def test_label_codes():
    assert lr.label_code(0, 0) == 1 and lr.label_code(1, 14) == 30 == lr.N_CODES
    assert lr.code_person(np.array([0, 1, 15, 16, 30])).tolist() == [-1, 0, 0, 1, 1]
    assert lr.code_part(np.array([0, 1, 15, 16, 30])).tolist() == [-1, 0, 14, 0, 14]


@pytest.mark.slow
def test_raster_matches_mhhi_raster(seq, scene):
    cams, actors = scene
    poses = seq.gt.frame(0).poses
    verts = [a.skin(poses[k]) for k, a in enumerate(actors)]
    faces, codes = _full_meshes(actors)
    labels = lr.render_labels(cams, [v[None] for v in verts], faces, codes, intersection=False)[0]
    allv = np.concatenate(verts)
    allf = np.concatenate([faces[0], faces[1] + len(verts[0])])
    allc = np.concatenate(codes)
    for c, cam in enumerate(cams):
        r = rasterize(cam, allv, allf)
        ref = np.where(r.face_id >= 0, allc[np.maximum(r.face_id, 0)], 0)
        assert (ref > 0).sum() > 1000
        assert (labels[c] == ref).mean() >= 0.99
        fg = (ref > 0) | (labels[c] > 0)
        assert (labels[c][fg] == ref[fg]).mean() >= 0.97
    # with intersection handling the two persons of the fixture (not intersecting) change little
    comb = lr.render_labels(cams, [v[None] for v in verts], faces, codes, intersection=True)[0]
    assert (comb == labels).mean() >= 0.99


def test_front_faces_are_what_a_zbuffer_shows():
    """Sign convention: faces labelled by their true facing (outward normal towards the camera)
    -> the normal layer shows only front faces, the culled layer only back faces."""
    import trimesh

    from mhhi.rig import rig_preset

    cam = rig_preset("small")[0]
    sph = trimesh.creation.icosphere(subdivisions=4, radius=0.4)
    v = sph.vertices + [0.0, 0.0, 1.0]
    f = sph.faces
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert np.all(np.einsum("fi,fi->f", n, v[f].mean(1) - [0, 0, 1]) > 0)  # CCW seen from outside
    facing = np.einsum("fi,fi->f", n, cam.center - v[f].mean(1)) > 0
    codes = np.where(facing, 1, 2).astype(np.uint8)
    normal = lr.render_labels([cam], [v[None]], [f], [codes], layer="normal")[0, 0]
    culled = lr.render_labels([cam], [v[None]], [f], [codes], layer="culled")[0, 0]
    ref = rasterize(cam, v, f).mask
    assert ref.sum() > 200
    assert (normal[ref] == 1).mean() > 0.99 and (normal[~ref] == 0).all()
    assert (culled[ref] == 2).mean() > 0.99


def _hand_in_chest(seq, actors):
    """Frame-0 poses with B moved so that B's right hand sits in the middle of A's torso."""
    poses = seq.gt.frame(0).poses.copy()
    va = actors[0].skin(poses[0])
    vb = actors[1].skin(poses[1])
    chest = va[actors[0].vertex_parts == TORSO].mean(0)
    hand = vb[actors[1].vertex_parts == HAND_R].mean(0)
    poses[1, :3] += chest - hand
    return poses


@pytest.mark.slow
def test_front_face_culling_shows_hand_inside_chest(seq, scene):
    cams, actors = scene
    poses = _hand_in_chest(seq, actors)
    verts = [a.skin(poses[k])[None] for k, a in enumerate(actors)]
    faces, codes = _full_meshes(actors)
    hand_code, torso_code = lr.label_code(1, HAND_R), lr.label_code(0, TORSO)
    with_h = lr.render_labels(cams, verts, faces, codes, intersection=True)[0]
    without = lr.render_labels(cams, verts, faces, codes, intersection=False)[0]
    hand_alone = lr.render_labels(cams, [verts[1]], [faces[1]], [codes[1]], intersection=False)[0] == hand_code
    hidden = hand_alone & (without == torso_code)  # hand pixels covered by A's chest
    fracs = []
    for c in range(len(cams)):
        if hidden[c].sum() >= 10:
            fracs.append((with_h[c][hidden[c]] == hand_code).mean())
            assert (without[c][hidden[c]] == hand_code).sum() == 0
    assert len(fracs) >= 2, "the construction should hide the hand in several views"
    assert min(fracs) > 0.5 and np.mean(fracs) > 0.7, fracs
    # outside the hand region the intersection rule changes (almost) nothing of person A
    far = ~hand_alone & (without > 0) & (lr.code_person(without) == 0)
    assert (with_h[far] == without[far]).mean() > 0.95


@pytest.mark.slow
def test_prior_person_agrees_with_ground_truth(seq, prior1):
    pp = prior1.person_prob()
    C, h, w = pp.shape[:3]
    assert prior1.prob.shape == (C, h, w, 2, 15) and prior1.prob.dtype == np.float32
    assert (h, w) == (81, 108)
    agree = []
    for c in range(C):
        gt = _gt_small(seq.gt.person_labels(c, 1))
        m = gt > 0
        agree.append((pp[c].argmax(-1)[m] + 1 == gt[m]).mean())
    assert min(agree) >= 0.9, agree


@pytest.mark.slow
def test_prior_probabilities_are_normalised(seq, prior1):
    import cv2

    total = prior1.prob.sum((-1, -2))
    assert total.max() <= 1 + 1e-4 and prior1.prob.min() >= 0
    for c in range(total.shape[0]):
        gt = _gt_small(seq.gt.silhouette(c, 1)).astype(np.uint8)
        core = cv2.erode(gt, np.ones((3, 3), np.uint8)) > 0
        assert core.sum() > 100
        assert np.median(total[c][core]) > 0.99 and total[c][core].mean() > 0.95
        assert total[c][cv2.dilate(gt, np.ones((15, 15), np.uint8)) == 0].max() < 1e-6
    up = prior1.at_resolution(0, 243, 324)
    assert up.shape == (243, 324, 2, 15)
    assert abs(up.sum() / (9 * prior1.prob[0].sum()) - 1) < 0.05


@pytest.mark.slow
def test_weights_determinism_and_sample_zero(seq, scene, prior1):
    cams, actors = scene
    prev = seq.gt.frame(0).poses
    w = prior1.weights
    assert w.shape == (300,) and abs(w.sum() - 1) < 1e-9 and np.all(w >= 0)
    assert np.allclose(prior1.samples[0], clamp_to_limits(prev))
    # neither degenerate nor uniform: ESS near its target (0.2 * 300)
    assert 30 < prior1.ess < 120
    assert w.max() < 0.2
    sils = [seq.silhouette(c, 1) for c in range(len(cams))]
    cfg = ShapePriorConfig(scale=SCALE, n_samples=60)
    a = shape_prior(cams, actors, prev, sils, cfg, frame=1)
    b = shape_prior(cams, actors, prev, sils, cfg, frame=1)
    assert np.array_equal(a.weights, b.weights) and np.array_equal(a.prob, b.prob)
    assert np.array_equal(a.samples, prior1.samples[:60])  # same generator, seeded by (seed, frame)
    c2 = shape_prior(cams, actors, prev, sils, ShapePriorConfig(scale=SCALE, n_samples=60, seed=1), frame=1)
    assert not np.array_equal(c2.samples[1:], a.samples[1:])
    # the best-fitting samples get the largest weights (Eq. 8 is monotone in d)
    order = np.argsort(a.distances)
    assert np.all(np.diff(a.weights[order]) <= 1e-12)


@pytest.mark.slow
def test_part_weighting_lambdas(seq, scene, prior1):
    lam = prior1.lambdas
    assert lam.shape == (2, 15) and abs(lam.mean() - 1) < 1e-9
    for k in range(2):
        assert lam[k, HAND_R] > 3 * lam[k, TORSO]
    cams, actors = scene
    sils = [seq.silhouette(c, 1) for c in range(len(cams))]
    off = shape_prior(cams, actors, seq.gt.frame(0).poses, sils,
                      ShapePriorConfig(scale=SCALE, n_samples=40, part_weighting=False), frame=1)
    assert np.all(off.lambdas == 1)
    assert not np.allclose(off.distances, prior1.distances[:40])


@pytest.mark.slow
def test_occlusion_removal_2d_prior_misses_hidden_part(seq, scene, prior1):
    """Fig. 4: a part hidden (by the other person) in the previous frame has zero probability
    in the occlusion-removed 2D prior; the 3D posterior still gives it probability."""
    cams, actors = scene
    prev = seq.gt.frame(0).poses
    cfg = ShapePriorConfig(scale=SCALE)
    occl = diffused_prior(cams, actors, prev, cfg, occlusion_removal=True)
    plain = diffused_prior(cams, actors, prev, cfg, occlusion_removal=False)
    assert occl.prob.shape == prior1.prob.shape
    assert occl.prob.sum((-1, -2)).max() <= 1 + 1e-5 and plain.prob.sum((-1, -2)).max() <= 1 + 1e-5
    found = []
    for c in range(len(cams)):
        for k in range(2):
            for j in range(15):
                if occl.prob[c, ..., k, j].max() == 0 and plain.prob[c, ..., k, j].max() > 0:
                    found.append((prior1.prob[c, ..., k, j].sum(), c, k, j))
    assert found, "the handshake fixture hides some part of one person behind the other"
    mass, c, k, j = max(found)
    assert prior1.prob[c, ..., k, j].max() > 0.05
    # where the ground truth of frame 1 shows that part, the 3D prior is not zero
    gt = _gt_small(seq.gt.part_labels(c, 1)) == j + 1
    gt &= _gt_small(seq.gt.person_labels(c, 1)) == k + 1
    if gt.sum():
        assert prior1.prob[c, ..., k, j][gt].mean() > occl.prob[c, ..., k, j][gt].mean() == 0


@pytest.mark.slow
def test_intersection_handling_switch_in_prior(seq, scene):
    cams, actors = scene
    poses = _hand_in_chest(seq, actors)
    verts = [a.skin(poses[k]) for k, a in enumerate(actors)]
    cams_s = lr.scaled_cameras(cams, SCALE)
    faces, codes = _full_meshes(actors)
    sils = lr.render_labels(cams, [v[None] for v in verts], faces, codes, intersection=False)[0] > 0
    hand = lr.label_code(1, HAND_R) - 1
    res = {}
    for on in (True, False):
        cfg = ShapePriorConfig(scale=SCALE, n_samples=30, intersection_handling=on, mesh_cell_m=None)
        res[on] = shape_prior(cams, actors, poses, list(sils), cfg, frame=0).prob.reshape(len(cams_s), 81, 108, -1)
    assert res[True][..., hand].sum() > 1.5 * res[False][..., hand].sum()


@pytest.mark.slow
def test_two_pass_chunked_prior_equals_single_pass(seq, scene):
    """Above the label-memory budget the prior renders twice in chunks: same result."""
    cams, actors = scene
    sils = [seq.silhouette(c, 1) for c in range(len(cams))]
    cfg = ShapePriorConfig(scale=SCALE, n_samples=40)
    one = shape_prior(cams, actors, seq.gt.frame(0).poses, sils, cfg, frame=1)
    cfg.max_label_bytes = len(cams) * 81 * 108  # chunks of one sample; the crops of 40 do not fit
    two = shape_prior(cams, actors, seq.gt.frame(0).poses, sils, cfg, frame=1)
    assert two.timings["two_pass"] and not one.timings["two_pass"]
    assert np.allclose(one.weights, two.weights) and np.allclose(one.prob, two.prob, atol=1e-6)
