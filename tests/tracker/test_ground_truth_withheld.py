"""Ground truth kept from trackers: the sequence view without it (mhhi.sequence.SequenceView), the
guard against opening gt/ files (mhhi.ground_truth.GroundTruthGuard), and the driver giving
both to every tracker that does not declare uses_ground_truth (also through `mhhi track`)."""
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from gt_peeking import HERE, Shift, fake_sequence
from mhhi.ground_truth import GroundTruth, GroundTruthAccessError, GroundTruthGuard
from mhhi.run import Run
from mhhi.sequence import Sequence, SequenceError, SequenceView
from mhhi.sequence_meta import STREAMS
from mhhi.tracker.driver import track_sequence
from mhhi.tracker.interface import TrackerError
from mhhi.tracker.registry import tracker_entry, tracker_names

GT_STREAMS = [s for s, spec in STREAMS.items() if spec.ground_truth]


@pytest.fixture(scope="module")
def seq_path(tmp_path_factory):
    return fake_sequence(tmp_path_factory.mktemp("withheld") / "fake")


def _files(root: Path) -> list[Path]:
    return [Path(d) / f for d, _, fs in os.walk(root) for f in fs]


# ----------------------------------------------------------------------------- the view
def test_the_view_has_no_ground_truth_and_no_path_into_gt(seq_path):
    seq = Sequence.open(seq_path)
    view = seq.without_ground_truth("mine")
    assert isinstance(view, SequenceView) and isinstance(view, Sequence)
    assert not hasattr(view, "gt")
    with pytest.raises(AttributeError, match=r"withheld from tracker 'mine'; declare uses_ground_truth"):
        view.gt  # noqa: B018
    assert not view.has_ground_truth and not view.meta.has_ground_truth and view.meta.generator is None
    assert view.streams == ("images", "silhouettes")
    assert seq.has_ground_truth and "gt/frames" in seq.streams  # the full sequence is untouched
    for s in GT_STREAMS:
        with pytest.raises(SequenceError, match="withheld from tracker 'mine'"):
            view.path_of(s, 0, 0)
        with pytest.raises(SequenceError, match="withheld"):
            view.require_stream(s)
        if STREAMS[s].per_camera:
            with pytest.raises(SequenceError, match="withheld"):
                view.read_stream(s, 0, 0)
    # a GroundTruth reader built on the view by hand gets nothing either
    with pytest.raises(SequenceError, match="withheld"):
        GroundTruth(view).frame(0)
    with pytest.raises(SequenceError, match="withheld"):
        GroundTruth(view).person_labels(0, 0)
    with pytest.raises(SequenceError, match="withheld"):
        view.validate()
    with pytest.raises(SequenceError, match="withheld"):
        view.summary()
    # what it does read is the same as the full sequence's
    np.testing.assert_array_equal(view.image(1, 2), seq.image(1, 2))
    np.testing.assert_array_equal(view.silhouette("cam00", 1), seq.silhouette("cam00", 1))
    assert view.rig == seq.rig and view.actor_names == seq.actor_names
    assert all(a is b for a, b in zip(view.actors, seq.actors))  # loaded once, shared
    # disk usage leaves exactly the gt/ files out
    gt_files = [p for p in _files(seq_path) if (seq_path / "gt") in p.parents]
    assert gt_files and view.disk_usage() == (seq.disk_usage()[0] - sum(p.stat().st_size for p in gt_files),
                                              seq.disk_usage()[1] - len(gt_files))
    assert "withheld from 'mine'" in repr(view)


def test_no_method_of_the_view_opens_a_gt_file(seq_path):
    """Every reading accessor of the view, called under the guard, opens nothing under gt/ and
    no path it returns lies there."""
    view = Sequence.open(seq_path).without_ground_truth("mine")
    guard = GroundTruthGuard(seq_path, "mine")
    gt = (seq_path / "gt").resolve()

    def read_everything():
        paths = []
        for f in range(view.n_frames):
            for c in view.camera_names:
                view.image(c, f), view.silhouette(c, f)
                paths += [view.path_of(s, c, f) for s in view.streams]
        for c in range(view.n_cameras):
            paths.append(view.background_path(c))
            view.camera(c)
        for a in view.actor_names:
            paths.append(view.actor_path(a))
            view.actor(a).skin(np.zeros(39))
        view.disk_usage()
        view.without_ground_truth("other")
        return paths + [view.path]

    paths = guard.call(read_everything)
    assert guard.violation is None
    assert not [p for p in paths if p.resolve() == gt or gt in p.resolve().parents]


# ----------------------------------------------------------------------------- the guard
def test_the_guard_catches_every_way_of_opening_a_gt_file_and_keeps_the_record(seq_path, tmp_path, monkeypatch):
    gt_file = seq_path / "gt" / "frames" / "000001.npz"
    link = tmp_path / "innocent"
    link.symlink_to(seq_path / "gt")

    def opens(how):
        def fn():
            if how == "open":
                open(gt_file, "rb").close()
            elif how == "os.open":
                os.close(os.open(gt_file, os.O_RDONLY))
            elif how == "np.load":
                np.load(gt_file)
            elif how == "relative":
                monkeypatch.chdir(seq_path / "gt")
                Path("frames/000001.npz").read_bytes()
            elif how == "symlink":
                (link / "frames" / "000001.npz").read_bytes()
        return fn

    for how in ("open", "os.open", "np.load", "relative", "symlink"):
        guard = GroundTruthGuard(seq_path, "t")
        with pytest.raises(GroundTruthAccessError, match="withheld from tracker 't'"):
            guard.call(opens(how))
        assert guard.violation == os.path.realpath(gt_file), how
        monkeypatch.chdir(tmp_path)
    # caught by the tracker: the call returns, the record stays
    guard = GroundTruthGuard(seq_path, "t")

    def swallowed():
        try:
            np.load(gt_file)
        except OSError:
            return "caught"

    assert guard.call(swallowed) == "caught" and guard.violation == os.path.realpath(gt_file)
    # other files are fine; outside the call (and in other threads: other jobs of a threaded
    # Dask worker) gt/ opens as usual
    guard = GroundTruthGuard(seq_path, "t")
    other = []

    def elsewhere():
        (seq_path / "meta.json").read_bytes()
        Sequence.open(seq_path).image(0, 0)
        th = threading.Thread(target=lambda: other.append(len(gt_file.read_bytes())))
        th.start()
        th.join()
        return 1

    assert guard.call(elsewhere) == 1 and guard.violation is None and other and other[0] > 0
    assert np.load(gt_file)["poses"].shape == (2, 39)


# ----------------------------------------------------------------------------- the driver
def test_builtin_trackers_that_read_ground_truth_declare_it():
    """The baselines that read seq.gt (oracle, noisy-oracle) and the segmentation from
    ground-truth previous poses (liu2011-seg*) declare it; frozen and liu2011* do not."""
    declared = {n for n in tracker_names() if getattr(tracker_entry(n).cls, "uses_ground_truth", False)}
    assert declared == {"oracle", "noisy-oracle"} | {n for n in tracker_names() if n.startswith("liu2011-seg")}
    assert {"frozen", "liu2011"}.isdisjoint(declared)


@pytest.mark.parametrize("cls, params, reason", [
    ("ReadsGt", {}, r"seq\.gt: ground truth is withheld from tracker '.*gt_peeking\.py:ReadsGt'; declare uses_ground_truth"),
    ("OpensGtFile", {}, r"tracker '.*OpensGtFile' opened .*/gt/frames/000000\.npz, a ground-truth file"),
    ("OpensGtFile", {"swallow": False, "in_start": True}, r"opened .*/gt/frames/000000\.npz"),
])
def test_the_driver_fails_a_tracker_that_reads_ground_truth_it_did_not_declare(seq_path, tmp_path, cls, params, reason):
    with pytest.raises(TrackerError, match=reason):
        track_sequence(seq_path, f"{HERE}:{cls}", tmp_path / "run", params=params, progress=False)
    assert not (tmp_path / "run" / "run.json").exists()


def test_the_driver_gives_the_view_and_the_first_poses_and_records_uses_ground_truth(seq_path, tmp_path):
    from mhhi.tracker.baselines import OracleTracker

    seq = Sequence.open(seq_path)
    shift = Shift(dx=0.02)
    run = track_sequence(seq, shift, tmp_path / "shift", frames=range(1, 3), progress=False)
    assert isinstance(shift.seq, SequenceView) and not hasattr(shift.seq, "gt")
    first = seq.gt.frame(1).poses  # read by the driver from the ground truth, before the tracker ran
    np.testing.assert_array_equal(run.poses[0], first)
    np.testing.assert_allclose(run.poses[1, :, 0], first[:, 0] + 0.02)
    assert run.meta.uses_ground_truth is False and run.meta.extra["uses_ground_truth"] is False
    oracle = OracleTracker()
    run = track_sequence(seq, oracle, tmp_path / "oracle", progress=False)
    assert oracle.seq is seq and run.meta.uses_ground_truth is True
    np.testing.assert_array_equal(run.poses, seq.gt.poses())
    # declaring it allows opening gt/ files too
    run = track_sequence(seq_path, f"{HERE}:DeclaresGt", tmp_path / "declares", progress=False)
    np.testing.assert_array_equal(run.poses, seq.gt.poses())
    assert json.loads((tmp_path / "declares" / "run.json").read_text())["uses_ground_truth"] is True
    # frozen reads no ground truth and holds the driver's first poses
    run = track_sequence(seq_path, "frozen", tmp_path / "frozen", progress=False)
    np.testing.assert_array_equal(run.poses, np.repeat(seq.gt.frame(0).poses[None], seq.n_frames, 0))


def test_a_run_json_without_uses_ground_truth_still_reads(seq_path, tmp_path):
    run = track_sequence(seq_path, "frozen", tmp_path / "r", progress=False)
    d = json.loads((run.path / "run.json").read_text())
    del d["uses_ground_truth"]
    (run.path / "run.json").write_text(json.dumps(d))
    assert Run.open(run.path).meta.uses_ground_truth is None


def _mhhi(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mhhi", *args], capture_output=True, text=True, timeout=300, cwd=cwd)


def test_mhhi_track_refuses_peeking_trackers_with_one_clear_error_and_runs_a_file_tracker(seq_path, tmp_path):
    for cls in ("ReadsGt", "OpensGtFile"):
        r = _mhhi("track", str(seq_path), "--tracker", f"{HERE}:{cls}", "--out", str(tmp_path / cls), "--overlays", "none")
        last = r.stderr.strip().splitlines()[-1]  # after the progress bar
        assert r.returncode == 2 and last.startswith("mhhi track: ") and "Traceback" not in r.stderr, r.stderr
        assert "withheld" in last and cls in last
    # a relative file path is relative to the current directory; the run records it resolved
    r = _mhhi("track", str(seq_path), "--tracker", f"{HERE.name}:Shift", "--out", str(tmp_path / "shift"),
              "--overlays", "none", cwd=HERE.parent)
    assert r.returncode == 0, r.stderr
    meta = json.loads((tmp_path / "shift" / "run.json").read_text())
    assert meta["tracker"] == f"{HERE}:Shift" and meta["uses_ground_truth"] is False
