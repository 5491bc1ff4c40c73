"""The full reference tracker liu2011 (tracker/liu2011.py) and its variants, end to end."""
import numpy as np
import pytest

from metrics.score import score_run
from mhhi.sequence import Sequence
from tracker.driver import track_sequence
from tracker.liu2011 import VARIANTS
from tracker.registry import make_tracker, tracker_entry

FAST = {"n_samples": 60, "global_particles": 40, "global_iterations": 5}


def test_variants_are_registered_with_their_switches():
    assert tracker_entry("liu2011-no-segmentation").fixed == {"segmentation": False}
    assert tracker_entry("liu2011-no-sift").fixed == {"use_sift": False}
    assert tracker_entry("liu2011-diffusion").fixed == {"prior": "diffusion"}
    for name in VARIANTS:
        t = make_tracker(name)
        assert t.segments and t.params["n_samples"] == 300  # the paper's default


@pytest.fixture(scope="module")
def liu_run(small_sequence, tmp_path_factory):
    return track_sequence(small_sequence, "liu2011", tmp_path_factory.mktemp("liu") / "run", params=FAST, progress=False)


def test_full_tracker_writes_a_complete_run(small_sequence, liu_run):
    seq = Sequence.open(small_sequence)
    assert liu_run.meta.has_labels and liu_run.meta.has_vertices
    np.testing.assert_allclose(liu_run.poses[0], seq.gt.frame(0).poses)  # initialised from the first frame
    stages = set(liu_run.timings().stage)
    assert {"seg_prior", "seg_graphcut", "pose_local", "surface", "sift"} <= stages
    v = liu_run.vertices("A")
    assert v.shape == (seq.n_frames, seq.actors[0].n_vertices, 3) and np.isfinite(v).all()
    assert (liu_run.path / "overlays" / "last_frame.png").is_file()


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
