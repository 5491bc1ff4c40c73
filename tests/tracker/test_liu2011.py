"""The full reference tracker liu2011 (tracker/liu2011.py) and its variants, end to end (its
config: test_liu2011_config.py)."""
import cv2
import numpy as np
import pytest

from mhhi.metrics.score import score_run
from mhhi.sequence import Sequence
from mhhi.tracker.driver import track_sequence
from mhhi.tracker.liu2011 import VARIANTS
from mhhi.tracker.registry import make_tracker, tracker_entry

from mhhi.skeleton import JOINTS

JOINT_WRIST_L = JOINTS.index("wrist_l")
FAST = {"n_samples": 60, "global_particles": 40, "global_iterations": 5}
#: the stages of timings.csv, in their order (frame 0 reports the first six and consistency)
STAGES = ["silhouettes", "seg_prior", "seg_appearance", "seg_graphcut", "seg_contours", "sift", "consistency", "other",
          "depth", "contours", "pose_local", "pose_global", "texture", "surface"]


def test_variants_are_registered_with_their_switches():
    assert tracker_entry("liu2011-no-segmentation").fixed == {"segmentation": False}
    assert tracker_entry("liu2011-no-sift").fixed == {"use_sift": False}
    assert tracker_entry("liu2011-no-texture-search").fixed == {"texture_search": False}
    assert tracker_entry("liu2011-diffusion").fixed == {"prior": "diffusion"}
    for name in VARIANTS:
        t = make_tracker(name)
        assert t.segments and t.params["n_samples"] == 300  # the paper's default


@pytest.fixture(scope="module")
def liu_run(small_sequence, tmp_path_factory):
    return track_sequence(small_sequence, "liu2011", tmp_path_factory.mktemp("liu") / "run", params=FAST, progress=False)


@pytest.mark.slow
def test_full_tracker_writes_a_complete_run(small_sequence, liu_run):
    seq = Sequence.open(small_sequence)
    assert liu_run.meta.has_labels and liu_run.meta.has_vertices
    np.testing.assert_allclose(liu_run.poses[0], seq.gt.frame(0).poses)  # initialised from the first frame
    assert liu_run.meta.stages == STAGES
    assert list(dict.fromkeys(liu_run.timings().stage)) == STAGES
    assert (liu_run.timings().seconds >= 0).all()
    v = liu_run.vertices("A")
    assert v.shape == (seq.n_frames, seq.actors[0].n_vertices, 3) and np.isfinite(v).all()
    assert (liu_run.path / "overlays" / "last_frame.png").is_file()


@pytest.mark.slow
def test_full_tracker_follows_both_persons(small_sequence, liu_run, tmp_path):
    """Measured on this fixture (4 views at 324x243, background-subtraction silhouettes):
    MPJPE about 10-40 mm per person; the bounds leave room for machine differences but
    catch a tracker that loses a person (hundreds of mm) or swaps them."""
    seq = Sequence.open(small_sequence)
    s = score_run(seq, liu_run)
    assert s.value("identity_swaps") == 0
    for a in ("A", "B"):
        assert s.value("mpjpe_mm", a) < 60.0, s.table()
        assert s.value("pck150", a) > 0.9
    assert s.value("iou_fg") > 0.9
    # tracking beats holding the first pose still only where the motion is large; here it must
    # at least stay within a few centimetres of the frozen baseline
    frozen = score_run(seq, track_sequence(seq, "frozen", tmp_path / "frozen", progress=False), penetration=False)
    assert s.value("mpjpe_mm") < frozen.value("mpjpe_mm") + 40.0


@pytest.fixture(scope="module")
def two_frame_runs(small_sequence, tmp_path_factory):
    out = tmp_path_factory.mktemp("liu_switches")
    runs = {}
    for name, extra in [("liu2011", {"global_margin": -10.0}), ("liu2011-no-global", {}),
                        ("liu2011-no-sift", {}), ("liu2011-no-surface", {}), ("liu2011-no-texture-search", {}),
                        ("liu2011-no-silhouette-refinement", {}), ("liu2011-no-silhouette-completion", {})]:
        runs[name] = track_sequence(small_sequence, name, out / name, params={**FAST, **extra}, frames=range(0, 2),
                                    progress=False, overlays="none")
    return runs


@pytest.mark.slow
def test_each_switch_changes_what_it_says(small_sequence, two_frame_runs):
    seq = Sequence.open(small_sequence)
    t = {k: r.timings().pivot(index="frame", columns="stage", values="seconds") for k, r in two_frame_runs.items()}
    # global search: forced on every frame by a zero threshold, never run with the switch off
    assert t["liu2011"].loc[1, "pose_global"] > 0 and (t["liu2011-no-global"].loc[1, "pose_global"] == 0)
    # colour search over the head's twist: timed on frame 1 normally, never run without it
    assert t["liu2011"].loc[1, "texture"] > 0 and t["liu2011-no-texture-search"].loc[1, "texture"] == 0
    # SIFT: matched on frame 1 normally, never without it
    assert t["liu2011"].loc[1, "sift"] > 0 and t["liu2011-no-sift"].loc[1, "sift"] == 0
    # surface: the refined vertices differ from the skinned pose; without it they are the skinned pose
    for name, refined in (("liu2011", True), ("liu2011-no-surface", False)):
        r = two_frame_runs[name]
        skinned = seq.actors[0].skin(r.poses[1, 0])
        dev = np.abs(r.vertices("A")[1] - skinned).max()
        assert (dev > 1e-4) if refined else (dev < 1e-5), (name, dev)
    # silhouette completion and refinement (on by default): the labelled foreground is the input
    # completed inside the previous estimate's projection (frame 0: the truth), then matted;
    # without the completion, the matted input silhouette; without refinement, the input
    from mhhi.raster import depth_map
    from mhhi.tracker.silhouette_refine import refine_silhouette

    matted = added = 0
    for c, cam in zip(seq.camera_names, seq.cameras):
        sil, img = seq.silhouette(c, 1), seq.image(c, 1)
        fg_on = two_frame_runs["liu2011"].labels(c, 1) > 0
        fg_nocomp = two_frame_runs["liu2011-no-silhouette-completion"].labels(c, 1) > 0
        fg_off = two_frame_runs["liu2011-no-silhouette-refinement"].labels(c, 1) > 0
        assert np.array_equal(fg_off, sil)
        refined = refine_silhouette(img, seq.background(c), sil)
        assert (fg_nocomp != refined).mean() < 1e-3  # (the noise sigma is measured on frame 0)
        matted += (fg_nocomp != sil).sum()
        model = np.zeros(sil.shape, bool)
        for a, p in zip(seq.actors, seq.gt.frame(0).poses):
            model |= np.isfinite(depth_map(cam, a.skin(p), a.faces))
        new = fg_on & ~fg_nocomp
        near = cv2.dilate(model.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0  # the matting's radius 2
        assert not (new & ~near).any()
        added += new.sum()
    assert matted > 0 and added > 0


@pytest.mark.slow
def test_no_segmentation_fits_both_persons_to_the_same_silhouette(small_sequence):
    """Fig. 7b: without the segmentation both persons' masks are the silhouette and their
    contours its one boundary; with it each person has its label as mask and its own contour."""
    seq = Sequence.open(small_sequence)
    out = {}
    for name in ("liu2011", "liu2011-no-segmentation"):
        trk = make_tracker(name, **FAST)
        trk.start(seq, 0, seq.gt.frame(0).poses)
        out[name] = trk.frame_inputs(1)
        assert all(s is None for p in out[name] for s in p.sift)  # no previous frame yet: no SIFT matches
    for c in range(seq.n_cameras):
        a, b = (set(map(tuple, out["liu2011-no-segmentation"][k].contours[c][0].astype(int))) for k in range(2))
        assert a == b and len(a) > 50  # one unlabelled silhouette contour for both
        ma, mb = (out["liu2011-no-segmentation"][k].masks[c] for k in range(2))
        np.testing.assert_array_equal(ma, mb)
        sa, sb = (set(map(tuple, out["liu2011"][k].contours[c][0].astype(int))) for k in range(2))
        assert len(sa & sb) < 0.1 * min(len(sa), len(sb))  # labelled contours: each person its own
        la, lb = (out["liu2011"][k].masks[c] for k in range(2))
        assert not (la & lb).any() and la.any() and lb.any()  # the labels: disjoint person masks
        assert ((la | lb) == ma).mean() > 0.999  # ... of the same (refined) foreground


@pytest.mark.slow
def test_keyframe_switch_adds_the_first_frames_matches(small_sequence):
    """``liu2011`` matches the current features to the previous frame's and to the first
    frame's (lifted once onto its known pose); ``liu2011-no-sift-keyframe`` to the previous
    frame's only: in every view its correspondences are a prefix of liu2011's, and liu2011 has
    more of them in all."""
    seq = Sequence.open(small_sequence)
    out = {}
    for name in ("liu2011", "liu2011-no-sift-keyframe"):
        trk = make_tracker(name, **FAST)
        trk.start(seq, 0, seq.gt.frame(0).poses)
        trk.step(0)
        assert (trk.keyframe is not None) == (name == "liu2011")
        out[name] = trk.frame_inputs(1)[0].sift
    n_on = n_off = 0
    for on, off in zip(out["liu2011"], out["liu2011-no-sift-keyframe"]):
        m = len(off[0])
        for a, b in zip(on, off):
            np.testing.assert_array_equal(a[:m], b)
        n_on, n_off = n_on + len(on[0]), n_off + m
    assert n_on > n_off > 0


@pytest.mark.slow
def test_a_lost_arm_triggers_the_global_search_and_is_recovered(small_sequence):
    """The adaptive trigger (error above the person's floor by ``global_margin``) stays quiet
    while the fit is good and fires when the previous pose has lost an arm: the first frame
    seeds the floor with the ground-truth pose's error; frame 1 starts person A from a pose with
    the left arm 50 degrees off at the shoulder, which the local fit cannot pull back from
    contours alone. The search is stochastic, so this is a rate over the seeds 0-5 of the
    search: with 200 particles x 20 iterations at least 5 of 6 must bring the wrist within 60 mm
    (median under 45; about one miss in twelve seeds). The tracker's default, 100 x 10, recovers
    for some seeds only (a bigger search tracks worse over long runs, docs/experiments.md)."""
    from mhhi.skeleton import dof_index

    seq = Sequence.open(small_sequence)
    gt = seq.gt.frame(1).poses
    errs = []
    for seed in range(6):
        trk = make_tracker("liu2011", n_samples=60, use_sift=False, use_surface=False, seed=seed,
                           global_particles=200, global_iterations=20)
        trk.start(seq, 0, seq.gt.frame(0).poses)
        trk.step(0)
        floor = trk.errors[0][0]
        assert len(trk.errors[0]) == 1 and 0 < floor < 0.15  # the ground truth scores ~0.08 on real silhouettes
        bad = trk.poses.copy()
        bad[0, dof_index("shoulder_l_raise")] += np.radians(50)
        trk.reset_estimate(bad)
        est = trk.step(1)
        wrist = seq.actors[0].joints(est.poses[0])[JOINT_WRIST_L]
        errs.append(1000 * np.linalg.norm(wrist - seq.actors[0].joints(gt[0])[JOINT_WRIST_L]))
        start_mm = 1000 * np.linalg.norm(seq.actors[0].joints(bad[0])[JOINT_WRIST_L] - seq.actors[0].joints(gt[0])[JOINT_WRIST_L])
        assert start_mm > 200
        assert est.timings["pose_global"] > 0 and trk.n_global >= 1  # the trigger fires every time
    print("wrist error after the search per seed (mm):", " ".join(f"{e:.0f}" for e in errs))
    assert sum(e < 60 for e in errs) >= 5 and np.median(errs) < 45, errs


@pytest.mark.slow
def test_reset_estimate_replaces_the_poses_and_surfaces(small_sequence):
    seq = Sequence.open(small_sequence)
    trk = make_tracker("liu2011", **FAST)
    trk.start(seq, 0, seq.gt.frame(0).poses)
    p = seq.gt.frame(2).poses
    trk.reset_estimate(p)
    np.testing.assert_array_equal(trk.poses, p)
    for k, a in enumerate(seq.actors):
        np.testing.assert_array_equal(trk.verts[k], a.skin(p[k]))  # the surfaces the next step starts from
    from mhhi.tracker.interface import TrackerError

    with pytest.raises(TrackerError, match="shape"):
        trk.reset_estimate(p[:1])
