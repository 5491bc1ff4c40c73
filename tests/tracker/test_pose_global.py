"""Eq. 11 consistency error (mhhi.tracker.consistency) and the ISA global search (mhhi.tracker.pose_global)
on the small handshake sequence (4 views, 324x243)."""
import numpy as np
import pytest

from mhhi.sequence import Sequence
from mhhi.skeleton import JOINTS, N_PARTS, PARTS, clamp_to_limits, dof_index
from mhhi.tracker.consistency import (DEFAULT_THRESHOLD, ConsistencyEnergy, consistency_error, consistency_errors,
                                 error_floor, needs_global, part_outside_fractions, prepare_target,
                                 stuck_parts, visible_parts)
from mhhi.tracker.pose_global import (GlobalSearchConfig, adaptive_beta, dofs_of_parts, global_search, isa_select,
                                 limb_parts)

ARM_R = [JOINTS.index("elbow_r"), JOINTS.index("wrist_r")]


@pytest.fixture(scope="module")
def data(small_sequence):
    seq = Sequence.open(small_sequence)
    cams = seq.cameras
    f = 1
    labels = [seq.gt.person_labels(c, f) for c in range(len(cams))]
    vis = visible_parts(seq.actors, seq.gt.frame(f - 1).poses, cams)
    return dict(seq=seq, cams=cams, actors=seq.actors, poses=seq.gt.frame(f).poses, labels=labels, vis=vis)


def _perturbed(pose, **deg):
    p = pose.copy()
    for name, d in deg.items():
        p[dof_index(name)] += np.deg2rad(d)
    return clamp_to_limits(p)


@pytest.mark.slow
def test_visible_parts(data):
    vis = data["vis"]
    assert vis.shape == (2, 4, N_PARTS)
    assert vis[:, :, PARTS.index("torso")].all()  # torsos are seen in every view
    assert not vis.all()  # some parts are hidden (the other person, self-occlusion)


@pytest.mark.slow
def test_gt_pose_is_consistent(data):
    for k in (0, 1):
        for f in (1, 2, 3):
            seq = data["seq"]
            labels = [seq.gt.person_labels(c, f) for c in range(4)]
            vis = visible_parts(data["actors"], seq.gt.frame(f - 1).poses, data["cams"])
            e = consistency_error(data["actors"][k], seq.gt.frame(f).poses[k], data["cams"], labels, k, vis[k])
            # not 0: the z-buffer rasteriser and Mitsuba's labels differ on boundary pixels, a
            # floor of 0.005-0.017 here at 324x243 (the smaller actor B has more boundary per
            # area); measured the same with the visible sets of frame f as of f - 1
            assert e < 0.6 * DEFAULT_THRESHOLD, (k, f, e)
            assert not needs_global(e)


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 1])
def test_wrong_poses_exceed_threshold(data, k):
    gt = data["poses"][k]
    cands = [_perturbed(gt, shoulder_r_raise=20), _perturbed(gt, elbow_r_flex=20), _perturbed(gt, knee_l_flex=20),
             _perturbed(gt, hip_r_flex=20)]
    for axis in range(3):
        p = gt.copy()
        p[axis] += 0.10
        cands.append(p)
    en = ConsistencyEnergy(data["actors"][k], k, data["cams"], data["labels"], data["vis"][k])
    e = en(np.array(cands))
    e_gt = en(gt[None])[0]
    print("person", k, "GT", round(e_gt, 4), "20deg limb / 10cm:", np.round(e, 3))
    assert np.all(e > DEFAULT_THRESHOLD), e
    if k == 0:  # A is hardly occluded; B's right arm is mostly behind A (smaller margin)
        assert np.all(e > 1.4 * DEFAULT_THRESHOLD), e
    assert all(needs_global(x) for x in e)
    assert np.all(e[4:] > 0.2)  # 10 cm of the whole body is far off


@pytest.mark.slow
def test_batch_matches_single_and_vertices(data):
    A = data["actors"][0]
    gt = data["poses"][0]
    poses = np.stack([gt, _perturbed(gt, elbow_r_flex=30), _perturbed(gt, knee_l_flex=-10)])
    target = prepare_target(data["labels"], 0, data["cams"], data["vis"][0])
    batch = consistency_errors(A, poses, target)
    single = [consistency_error(A, p, data["cams"], data["labels"], 0, data["vis"][0]) for p in poses]
    np.testing.assert_allclose(batch, single, rtol=0, atol=1e-12)
    en = ConsistencyEnergy(A, 0, data["cams"], data["labels"], data["vis"][0])
    verts = en.mesh.actor.skin(poses)
    np.testing.assert_allclose(consistency_errors(en.mesh, verts, target), batch, atol=1e-12)
    per_view = consistency_errors(A, poses, target, per_view=True)
    assert per_view.shape == (3, 4) and np.all((per_view >= 0) & (per_view <= 2))
    # the literal reading (other person = background) penalises the occluded person B more
    lit = prepare_target(data["labels"], 1, data["cams"], data["vis"][1], other="background")
    ign = prepare_target(data["labels"], 1, data["cams"], data["vis"][1])
    pB = data["poses"][1]
    assert consistency_errors(data["actors"][1], pB, lit)[0] >= consistency_errors(data["actors"][1], pB, ign)[0]


def test_isa_kernel_and_schedule():
    rng = np.random.default_rng(0)
    e = np.array([0.0, 0.1, 0.5, 1.0])
    idx = np.stack([isa_select(e, 50.0, rng) for _ in range(200)])
    assert np.all(idx[:, 0] == 0)  # the best particle always survives
    assert np.mean(idx == 3) < 0.01
    b = adaptive_beta(np.linspace(0, 1, 100), 0.25)
    w = np.exp(-b * np.linspace(0, 1, 100))
    assert abs(w.sum() ** 2 / (w * w).sum() - 25) < 0.5
    assert set(dofs_of_parts(["forearm_r"])) == {dof_index("elbow_r_flex"), dof_index("shoulder_r_raise"),
                                                 dof_index("shoulder_r_swing"), dof_index("shoulder_r_twist")}


def _arm_err(actor, p, gt):
    return 1000 * np.linalg.norm(actor.joints(p)[ARM_R] - actor.joints(gt)[ARM_R], axis=1).max()


@pytest.mark.slow
def test_global_search_recovers_arm(data):
    A, gt = data["actors"][0], data["poses"][0]
    bad = _perturbed(gt, elbow_r_flex=50, shoulder_r_raise=-40)
    en = ConsistencyEnergy(A, 0, data["cams"], data["labels"], data["vis"][0])
    cfg = GlobalSearchConfig(stuck_parts=("upper_arm_r", "forearm_r"), seed=0)
    pose, info = global_search(A, bad, en, cfg)
    e0, e1 = info["energy0"], info["energy"]
    err0, err1 = _arm_err(A, bad, gt), _arm_err(A, pose, gt)
    print(f"arm: Eq.11 {e0:.3f} -> {e1:.3f}, arm joint error {err0:.0f} -> {err1:.0f} mm, {info['seconds']:.1f} s")
    assert needs_global(e0) and not needs_global(e1)
    assert err0 > 200 and err1 < 50
    assert np.isclose(en(pose[None])[0], e1)


@pytest.mark.slow
def test_global_search_recovers_shift(data):
    A, gt = data["actors"][0], data["poses"][0]
    bad = gt.copy()
    bad[0] += 0.15
    en = ConsistencyEnergy(A, 0, data["cams"], data["labels"], data["vis"][0])
    pose, info = global_search(A, bad, en, GlobalSearchConfig(stuck_global=True, seed=0))
    d = 1000 * np.linalg.norm(pose[:3] - gt[:3])
    print(f"shift: Eq.11 {info['energy0']:.3f} -> {info['energy']:.3f}, pelvis error 150 -> {d:.0f} mm, "
          f"{info['seconds']:.1f} s")
    assert not needs_global(info["energy"])
    assert d < 30


@pytest.mark.slow
def test_global_search_deterministic(data):
    A, gt = data["actors"][0], data["poses"][0]
    bad = _perturbed(gt, elbow_r_flex=30)
    en = ConsistencyEnergy(A, 0, data["cams"], data["labels"], data["vis"][0])
    cfg = GlobalSearchConfig(n_particles=40, n_iterations=4, stuck_parts=("forearm_r",), seed=7)
    p1, i1 = global_search(A, bad, en, cfg)
    p2, i2 = global_search(A, bad, en, cfg)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(i1["history"], i2["history"])
    assert np.all(np.diff(i1["history"]) <= 0) and i1["n_evaluations"] == 160
    p3, _ = global_search(A, bad, en, GlobalSearchConfig(n_particles=40, n_iterations=4, stuck_parts=("forearm_r",),
                                                         seed=8))
    assert not np.array_equal(p1, p3)
    # DOFs with sigma 0 are never touched
    sig = np.zeros(39)
    sig[dof_index("elbow_r_flex")] = 0.3
    p4, _ = global_search(A, bad, en, GlobalSearchConfig(n_particles=20, n_iterations=3, initial_sigma=sig))
    assert np.array_equal(np.delete(p4, dof_index("elbow_r_flex")), np.delete(bad, dof_index("elbow_r_flex")))


def test_floor_is_the_median_of_recent_errors_and_lifts_the_trigger():
    # a real segmentation's floor: a good fit scores ~0.10, not 0 (consistency module doc)
    hist = [0.10, 0.09, 0.12, 0.10, 0.50]  # one bad frame must not raise the floor
    assert error_floor(hist) == pytest.approx(0.10)
    assert error_floor(hist, window=2) == pytest.approx(0.30)  # only the last two
    assert error_floor([]) == 0.0
    with pytest.raises(ValueError, match="window"):
        error_floor(hist, window=0)
    f = error_floor(hist)
    assert not needs_global(0.12, floor=f) and needs_global(0.14, floor=f)  # 0.03 above the floor
    assert needs_global(0.04) and not needs_global(0.04, floor=f)  # the fixed rule would fire on every frame
    assert needs_global(0.0, threshold=-1.0, floor=f)  # a negative margin forces the search


@pytest.mark.slow
def test_part_outside_fractions_name_the_lost_limb(data):
    A, gt = data["actors"][0], data["poses"][0]
    en = ConsistencyEnergy(A, 0, data["cams"], data["labels"], data["vis"][0])
    f_gt = part_outside_fractions(A, gt, en.target)
    assert f_gt.shape == (N_PARTS,) and np.nanmax(f_gt) < 0.2 and stuck_parts(f_gt) == ()
    bad = _perturbed(gt, elbow_r_flex=50, shoulder_r_raise=-40)
    f_bad = part_outside_fractions(A, bad, en.target)
    names = {PARTS[j] for j in stuck_parts(f_bad)}
    assert names and names <= {"upper_arm_r", "forearm_r", "hand_r"}, names  # the lost arm, nothing else
    assert {PARTS[j] for j in limb_parts(stuck_parts(f_bad))} == {"upper_arm_r", "forearm_r", "hand_r"}
    # the fractions split Eq. 11's f_j term by part: with one visible part in one view the
    # fraction is that view's second term
    vis1 = np.zeros_like(data["vis"][0])
    vis1[0, PARTS.index("forearm_r")] = True
    en1 = ConsistencyEnergy(A, 0, data["cams"][:1], data["labels"][:1], vis1[:1])
    f1 = part_outside_fractions(A, bad, en1.target)
    e2 = en1(bad[None])[0] - (en1.target.area_f[0] - _covered(A, bad, en1)) / en1.target.area_f[0]
    assert f1[PARTS.index("forearm_r")] == pytest.approx(e2, abs=1e-6)
    assert np.isnan(f1[PARTS.index("torso")])  # not in J: not counted


def _covered(actor, pose, energy):
    """sum of F under the model's pixels in view 0 (Eq. 11's first term, by hand)."""
    from mhhi.tracker.label_raster import render_labels

    m = energy.mesh
    maps = render_labels(energy.target.cameras, [m.actor.skin(pose[None])], [m.faces],
                         [(m.face_parts + 1).astype(np.uint8)], intersection=False)[0]
    return float(energy.target.fg[0][maps[0] > 0].sum())


def test_limb_parts():
    assert limb_parts(["hand_l"]) == tuple(PARTS.index(p) for p in ("upper_arm_l", "forearm_l", "hand_l"))
    assert limb_parts(["head", "shin_r"]) == tuple(sorted(PARTS.index(p) for p in ("head", "thigh_r", "shin_r", "foot_r")))
    assert limb_parts([]) == ()


def test_stuck_parts_threshold():
    f = np.full(N_PARTS, 0.1)
    f[3], f[7] = 0.41, np.nan
    assert stuck_parts(f) == (3,) and stuck_parts(f, 0.05) == tuple(j for j in range(N_PARTS) if j != 7)
