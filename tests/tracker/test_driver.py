"""Tracker contract, registry, baselines, driver and the run format (mhhi/run.py)."""
import json

import numpy as np
import pytest

from mhhi.metrics.score import score_run
from mhhi.run import Run, RunError, RunWriter
from mhhi.sequence import Sequence
from mhhi.skeleton import within_limits
from mhhi.tracker.driver import track_sequence
from mhhi.tracker.interface import FrameEstimate, Tracker, TrackerError
from mhhi.tracker.registry import make_tracker, register, tracker_entry, tracker_names


# ----------------------------------------------------------------------------- registry
def test_registry_lists_baselines_and_rejects_unknown_names_and_params():
    assert {"oracle", "frozen", "noisy-oracle"} <= set(tracker_names())
    with pytest.raises(TrackerError, match="unknown tracker 'nope'.*oracle"):
        make_tracker("nope")
    with pytest.raises(TrackerError, match="unknown parameter.*sigma"):
        make_tracker("frozen", sigma=3)
    with pytest.raises(TrackerError, match="sigma_deg must be a number >= 0"):
        make_tracker("noisy-oracle", sigma_deg=-1)
    assert make_tracker("noisy-oracle", sigma_deg=3).params["sigma_deg"] == 3


class _Const(Tracker):
    name = "const"
    defaults = {"value": 0.0, "scale": 1.0}

    def start(self, seq, first_frame, first_poses):
        self.p = np.asarray(first_poses)

    def step(self, frame):
        return FrameEstimate(self.p, timings={"a": 0.0})


def test_variants_fix_parameters_and_names_are_unique():
    register("const-test", _Const)
    register("const-test-half", _Const, scale=0.5)
    t = make_tracker("const-test-half")
    assert t.params == {"value": 0.0, "scale": 0.5} and t.registry_name == "const-test-half"
    assert tracker_entry("const-test-half").defaults["scale"] == 0.5
    with pytest.raises(TrackerError, match="fixed by this variant"):
        make_tracker("const-test-half", scale=2.0)
    register("const-test-half", _Const, scale=0.5)  # same registration again: fine
    with pytest.raises(ValueError, match="already registered"):
        register("const-test-half", _Const, scale=0.25)
    with pytest.raises(ValueError, match="unknown parameter"):
        register("const-bad", _Const, nope=1)


# ----------------------------------------------------------------------------- baselines
@pytest.mark.slow
def test_oracle_reproduces_ground_truth(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    run = track_sequence(seq, "oracle", tmp_path / "run", progress=False)
    np.testing.assert_array_equal(run.poses, seq.gt.poses())
    assert run.meta.has_labels and run.meta.has_vertices and run.meta.extra["uses_ground_truth"]
    np.testing.assert_array_equal(run.labels("cam01", 5), seq.gt.person_labels("cam01", 5))
    np.testing.assert_allclose(run.vertices("B")[3], seq.actors[1].skin(seq.gt.frame(3).poses[1]), atol=1e-6)
    s = score_run(seq, run)
    assert s.value("marker_mean_mm") == pytest.approx(0.0, abs=1e-3)
    assert s.value("marker_max_mm") == pytest.approx(0.0, abs=1e-3)
    assert s.value("mpjpe_mm") == pytest.approx(0.0, abs=1e-6)
    assert s.value("iou") == 1.0 and s.value("boundary_f") == 1.0
    assert s.value("identity_swaps") == 0
    assert (tmp_path / "run" / "overlays" / "last_frame.png").is_file()


@pytest.mark.slow
def test_frozen_holds_the_first_pose_and_is_worse(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    run = track_sequence(seq, "frozen", tmp_path / "run", frames=range(2, 12), progress=False)
    assert run.frames == list(range(2, 12))
    np.testing.assert_array_equal(run.poses, np.repeat(seq.gt.frame(2).poses[None], 10, 0))
    s = score_run(seq, run)
    per_frame = s.per_frame[(s.per_frame.metric == "mpjpe_mm") & (s.per_frame.actor == "A")].value.to_numpy()
    assert per_frame[0] == pytest.approx(0.0, abs=1e-6) and per_frame[-1] > 1.0  # drifts as the motion goes on
    assert s.value("marker_mean_mm") > 1.0 and s.value("iou") < 1.0


@pytest.mark.slow
def test_noisy_oracle_error_grows_with_noise_and_is_seeded(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    errs = []
    for k, sig in enumerate([0.0, 1.0, 3.0, 9.0]):
        run = track_sequence(seq, "noisy-oracle", tmp_path / f"r{k}", params={"sigma_deg": sig, "sigma_mm": 4 * sig, "seed": 3},
                             progress=False)
        assert within_limits(run.poses.reshape(-1, 39)).all()
        errs.append(score_run(seq, run, penetration=False).value("marker_mean_mm"))
    assert errs[0] == pytest.approx(0.0, abs=1e-3)
    assert errs[0] < errs[1] < errs[2] < errs[3]
    # the noise of a frame depends only on (seed, frame): a sub-range gives the same poses
    a = Run.open(tmp_path / "r2").poses[4:8]
    b = track_sequence(seq, "noisy-oracle", tmp_path / "sub", params={"sigma_deg": 3.0, "sigma_mm": 12.0, "seed": 3},
                       frames=range(4, 8), progress=False).poses
    np.testing.assert_array_equal(a, b)


# ----------------------------------------------------------------------------- driver and run format
@pytest.mark.slow
def test_driver_init_from_file_and_timings(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    init = seq.gt.frame(0).poses + 0.01
    np.save(tmp_path / "init.npy", init)
    run = track_sequence(seq, _Const(), tmp_path / "run", init=tmp_path / "init.npy", progress=False)
    np.testing.assert_array_equal(run.poses, np.repeat(init[None], seq.n_frames, 0))
    t = run.timings()
    assert set(t.stage) == {"a", "other"} and len(t) == 2 * seq.n_frames and (t.seconds >= 0).all()
    assert not run.meta.has_labels and run.vertices("A") is None
    np.save(tmp_path / "bad.npy", np.zeros((3, 39)))
    with pytest.raises(TrackerError, match="bad.npy.*shape"):
        track_sequence(seq, _Const(), tmp_path / "run2", init=tmp_path / "bad.npy", progress=False)
    with pytest.raises(TrackerError, match="frames"):
        track_sequence(seq, _Const(), tmp_path / "run3", frames=range(5, 40), progress=False)


@pytest.mark.slow
def test_run_refuses_overwrite_and_unfinished_runs(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    track_sequence(seq, "frozen", tmp_path / "run", frames=range(0, 3), progress=False)
    before = (tmp_path / "run" / "poses.npy").read_bytes()
    with pytest.raises(RunError, match="already holds a finished run"):
        track_sequence(seq, "oracle", tmp_path / "run", frames=range(0, 3), progress=False)
    assert (tmp_path / "run" / "poses.npy").read_bytes() == before  # nothing lost
    # an unfinished run (no run.json) is refused by the reader with a message that says so
    w = RunWriter(tmp_path / "half", tracker="x", params={}, sequence=seq, frames=[0, 1])
    w.write_labels("cam00", 0, np.zeros((seq.cameras[0].height, seq.cameras[0].width), np.uint8))
    with pytest.raises(RunError, match="unfinished"):
        Run.open(tmp_path / "half")
    with pytest.raises(RunError, match="poses must be"):
        w.finalize(np.zeros((3, 2, 39)))
    with pytest.raises(RunError, match="labels written for 1 of"):
        w.finalize(np.zeros((2, 2, 39)))
    with pytest.raises(RunError, match="values 0..2"):
        w.write_labels("cam00", 1, np.full((4, 4), 3))


@pytest.mark.slow
def test_run_json_is_documented_and_strict(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    run = track_sequence(seq, "frozen", tmp_path / "run", frames=range(0, 2), progress=False)
    meta = json.loads((run.path / "run.json").read_text())
    assert meta["format"] == "mhhi-run" and meta["frames"] == [0, 1] and meta["tracker"] == "frozen"
    meta["surprise"] = 1
    (run.path / "run.json").write_text(json.dumps(meta))
    with pytest.raises(RunError, match="unknown key.*surprise"):
        Run.open(run.path)
