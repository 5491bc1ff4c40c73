"""The segmentation step (tracker/segmentation.py) and the liu2011-seg tracker with its switches."""
import subprocess
import sys

import numpy as np
import pytest

from mhhi.metrics.score import score_run
from mhhi.sequence import Sequence
from mhhi.tracker.driver import track_sequence
from mhhi.tracker.registry import make_tracker, tracker_names
from mhhi.tracker.segment_tracker import VARIANTS
from mhhi.tracker.segmentation import SegmentationConfig, Segmenter, bilinear_at, prior_scale_for


def test_prior_scale_gives_integer_sizes():
    assert prior_scale_for(1296, 972, 324) == 0.25
    assert prior_scale_for(324, 243, 324) == 1.0
    assert prior_scale_for(96, 72, 324) == 1.0
    s = prior_scale_for(1920, 1080, 324)
    assert (1920 * s).is_integer() and (1080 * s).is_integer() and abs(1920 * s - 324) <= 10


def test_bilinear_sampling_matches_pixel_centres():
    grid = np.arange(12, dtype=np.float32).reshape(3, 4)[..., None]  # value = 4 * row + col
    ys, xs = np.array([0, 2, 5, 11]), np.array([0, 3, 7, 15])      # full resolution 12x16, scale 0.25
    got = bilinear_at(grid, ys, xs, 0.25)[:, 0]
    fy = np.clip((ys + 0.5) * 0.25 - 0.5, 0, 2)
    fx = np.clip((xs + 0.5) * 0.25 - 0.5, 0, 3)
    np.testing.assert_allclose(got, 4 * fy + fx, atol=1e-6)  # the grid is linear, so bilinear is exact


def test_config_rejects_bad_switches():
    with pytest.raises(ValueError, match="prior must be one of"):
        SegmentationConfig(prior="2d")
    with pytest.raises(ValueError, match="mode must be"):
        SegmentationConfig(mode="colour")
    with pytest.raises(ValueError, match="unknown parameter"):
        make_tracker("liu2011-seg", n_sample=3)
    assert set(VARIANTS) <= set(tracker_names())


@pytest.fixture(scope="module")
def seg_runs(small_sequence, tmp_path_factory):
    out = tmp_path_factory.mktemp("seg")
    runs = {}
    for v in ("liu2011-seg", "liu2011-seg-colour-only", "liu2011-seg-whole-body"):
        runs[v] = track_sequence(small_sequence, v, out / v, params={"n_samples": 100}, progress=False)
    return runs


@pytest.mark.slow
def test_segmentation_separates_the_two_persons(small_sequence, seg_runs):
    seq = Sequence.open(small_sequence)
    s = score_run(seq, seg_runs["liu2011-seg"], penetration=False)
    assert s.value("iou_fg") >= 0.93, s.table()
    assert s.value("iou") >= 0.75  # bounded by the background subtraction at this resolution
    assert "marker_mean_mm" not in set(s.summary.metric)  # segmentation-only runs have no pose metrics
    # labels only inside the foreground, both persons present in every view
    run = seg_runs["liu2011-seg"]
    for c in seq.camera_names:
        lab = run.labels(c, 2)
        assert not lab[~seq.silhouette(c, 2)].any()
        assert {1, 2} <= set(np.unique(lab))
    t = run.timings()
    assert {"prior", "appearance", "graphcut", "contours"} <= set(t.stage)


@pytest.mark.slow
def test_switches_change_the_result_and_per_part_colour_helps(small_sequence, seg_runs):
    seq = Sequence.open(small_sequence)
    full = score_run(seq, seg_runs["liu2011-seg"], penetration=False).value("iou_fg")
    colour = score_run(seq, seg_runs["liu2011-seg-colour-only"], penetration=False).value("iou_fg")
    whole = score_run(seq, seg_runs["liu2011-seg-whole-body"], penetration=False).value("iou_fg")
    a = seg_runs["liu2011-seg"].labels("cam01", 3)
    b = seg_runs["liu2011-seg-colour-only"].labels("cam01", 3)
    assert (a != b).any()
    assert full >= colour - 0.01  # the shape prior does not hurt (paper section 6)
    assert whole <= full + 0.01   # per-part colour is at least as good as whole-body (Fig. 3)


@pytest.mark.slow
def test_contour_labels_stay_apart_from_the_segmentation(small_sequence):
    """Contour labelling (section 5) says whose *contour* a boundary pixel is: on an occlusion
    boundary both sides go to the front person. It is returned as its own map and not written
    into the segmentation, whose far-side pixels show the occluded person: where the two
    disagree, the segmentation matches the ground truth more often than the contour owner."""
    seq = Sequence.open(small_sequence)
    seg = Segmenter(seq.cameras, seq.actors, SegmentationConfig(n_samples=60))
    seg.learn([seq.image(c, 0) for c in seq.camera_names], [seq.silhouette(c, 0) for c in seq.camera_names],
              seq.gt.frame(0).poses)
    f = 2
    fs = seg.segment([seq.image(c, f) for c in seq.camera_names], [seq.silhouette(c, f) for c in seq.camera_names],
                     seq.gt.frame(f - 1).poses, f)
    seg_right = own_right = disagree = 0
    for c, cam in enumerate(seq.camera_names):
        gt = seq.gt.person_labels(cam, f)
        lab, cn = fs.labels[c], fs.contours[c]
        assert not cn[lab == 0].any()  # contours lie on the segmented foreground
        m = (cn > 0) & (cn != lab) & (gt > 0)
        disagree += int(m.sum())
        seg_right += int((lab[m] == gt[m]).sum())
        own_right += int((cn[m] == gt[m]).sum())
    assert disagree >= 20  # the persons overlap: contour owners differ from labels somewhere
    assert seg_right > own_right, (seg_right, own_right, disagree)


@pytest.mark.slow
def test_segmenter_requires_learning_first(small_sequence):
    seq = Sequence.open(small_sequence)
    seg = Segmenter(seq.cameras, seq.actors, SegmentationConfig(n_samples=10))
    with pytest.raises(RuntimeError, match="learn"):
        seg.segment([seq.image(c, 1) for c in seq.camera_names], [seq.silhouette(c, 1) for c in seq.camera_names],
                    seq.gt.frame(0).poses, 1)


@pytest.mark.slow
def test_segment_cli_writes_labels_and_overlays(small_sequence, tmp_path):
    r = subprocess.run([sys.executable, "-m", "mhhi", "segment", str(small_sequence), "--out", str(tmp_path / "run"),
                        "--frames", "2", "--param", "n_samples=30"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "run" / "labels" / "cam00" / "000001.png").is_file()
    assert (tmp_path / "run" / "overlays" / "frames" / "000001.png").is_file()
    r = subprocess.run([sys.executable, "-m", "mhhi", "score", str(small_sequence), str(tmp_path / "run")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "iou_fg" in r.stdout
    r = subprocess.run([sys.executable, "-m", "mhhi", "segment", str(small_sequence), "--out", str(tmp_path / "x"),
                        "--variant", "nope"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "'nope'" in r.stderr  # one error naming the bad variant


@pytest.mark.slow
def test_previous_poses_are_exact_by_default_and_perturbed_as_asked(small_sequence):
    """prev_sigma_* perturbs the ground-truth previous poses: seeded, the first frame exact, the
    per-DOF spread the asked sigma, the joint limits kept."""
    from mhhi.skeleton import DOFS, clamp_to_limits

    seq = Sequence.open(small_sequence)
    first = seq.gt.frame(0).poses
    exact = make_tracker("liu2011-seg", n_samples=10)
    exact.seq, exact.first, exact.first_poses = seq, 0, first
    np.testing.assert_array_equal(exact.previous_poses(3), seq.gt.frame(2).poses)

    def noisy(seed):
        t = make_tracker("liu2011-seg", n_samples=10, prev_sigma_deg=2.0, prev_sigma_mm=20.0, prev_seed=seed)
        t.seq, t.first, t.first_poses = seq, 0, first
        return t

    t = noisy(0)
    np.testing.assert_array_equal(t.previous_poses(0), first)  # the initial poses stay exact
    np.testing.assert_array_equal(t.previous_poses(3), noisy(0).previous_poses(3))  # seeded
    assert not np.array_equal(t.previous_poses(3), noisy(1).previous_poses(3))
    diffs = np.concatenate([t.previous_poses(f) - seq.gt.frame(f - 1).poses for f in range(1, seq.meta.n_frames)])
    rot = np.array([d.kind != "t" for d in DOFS])
    for f in range(1, seq.meta.n_frames):
        p = t.previous_poses(f)
        np.testing.assert_array_equal(p, clamp_to_limits(p))
    # DOFs clamped at a limit move less, so the spread of the free ones is checked
    free = np.abs(diffs) > 1e-12
    assert np.std(np.rad2deg(diffs[:, rot][free[:, rot]])) == pytest.approx(2.0, rel=0.25)
    assert np.std(diffs[:, ~rot][free[:, ~rot]] * 1e3) == pytest.approx(20.0, rel=0.6)


def test_previous_pose_noise_is_checked():
    from mhhi.tracker.interface import TrackerError

    with pytest.raises(TrackerError, match="prev_sigma_deg"):
        make_tracker("liu2011-seg", prev_sigma_deg=-1)
    with pytest.raises(TrackerError, match="prev_seed"):
        make_tracker("liu2011-seg", prev_seed=0.5)
