"""The liu2011 tracker's parameters (tracker/liu2011_config.py, tracker/typed_config.py) and its
stage timer (tracker/stage_timer.py): typed, range-checked when the tracker is built, with the
registry's defaults."""
import dataclasses

import numpy as np
import pytest

from mhhi.tracker.driver import track_sequence
from mhhi.tracker.interface import TrackerError
from mhhi.tracker.liu2011 import TRACK_DEFAULTS, VARIANTS, Liu2011Config
from mhhi.tracker.registry import make_tracker, tracker_entry
from mhhi.tracker.segmentation import SegmentationConfig
from mhhi.tracker.stage_timer import StageTimer


@pytest.mark.parametrize("param, value, words", [
    # wrong type
    ("global_particles", 2.5, "an integer"),
    ("global_window", True, "an integer"),
    ("use_sift", "yes", "true or false"),
    ("use_global", 1, "true or false"),
    ("sift_keyframe_px", "8", "a number"),
    ("texture_dofs", 3, "a string"),
    ("n_samples", 10.0, "an integer"),
    ("sigma_deg", False, "a number"),
    # out of range
    ("global_window", 0, ">= 1"),
    ("global_particles", 0, ">= 1"),
    ("sift_keyframe_px", 0.0, "> 0"),
    ("complete_erode_px", -1, ">= 0"),
    ("complete_clearance", float("nan"), "finite"),
    ("floor_height", float("inf"), "finite"),
    ("stuck_fraction", 1.5, "<= 1"),
    ("neck_twist_prior", -1.0, ">= 0"),
    ("n_samples", 0, ">= 1"),
    ("seed", -1, ">= 0"),
    ("prior", "2d", "one of"),
    ("texture_dofs", "neck_twist, nose_wiggle", "nose_wiggle"),
])
def test_a_bad_parameter_is_one_tracker_error_naming_it_at_construction(param, value, words):
    with pytest.raises(TrackerError, match=param) as e:
        make_tracker("liu2011", **{param: value})
    assert words in str(e.value) and str(e.value).startswith("tracker 'liu2011': ")


def test_an_unknown_parameter_is_one_tracker_error_naming_it():
    with pytest.raises(TrackerError, match="global_particle"):
        make_tracker("liu2011", global_particle=100)
    with pytest.raises(ValueError, match="nope"):
        Liu2011Config.from_params({"nope": 1})


def test_a_bad_parameter_fails_before_any_sequence_is_read(tmp_path):
    """The tracker is built before the sequence is opened: a sequence that does not exist is
    never looked at."""
    with pytest.raises(TrackerError, match="global_window"):
        track_sequence(tmp_path / "no-such-sequence", "liu2011", tmp_path / "run", params={"global_window": 0},
                       progress=False)
    assert not (tmp_path / "run").exists()


def test_defaults_are_the_registrys():
    fields = [f.name for f in dataclasses.fields(Liu2011Config) if f.name != "seg"]
    assert list(TRACK_DEFAULTS) == fields
    assert Liu2011Config().to_dict() == tracker_entry("liu2011").defaults
    assert list(Liu2011Config().to_dict()) == list(tracker_entry("liu2011").defaults)  # the order of run.json
    for name in VARIANTS:
        entry = tracker_entry(name)
        trk = make_tracker(name)
        assert trk.config == Liu2011Config.from_params(entry.defaults)
        assert trk.config.to_dict() == entry.defaults and trk.params == entry.defaults
    assert make_tracker("liu2011-no-sift").config.use_sift is False
    assert make_tracker("liu2011-diffusion").config.seg.prior == "diffusion"


def test_values_are_stored_as_their_type_and_recorded_as_given():
    trk = make_tracker("liu2011", global_margin=-10, n_samples=np.int64(100), use_sift=np.bool_(False),
                       sift_max_width=324)
    c = trk.config
    assert c.global_margin == -10.0 and type(c.global_margin) is float
    assert c.seg.n_samples == 100 and type(c.seg.n_samples) is int
    assert c.use_sift is False and c.sift_max_width == 324
    assert trk.params["global_margin"] == -10 and type(trk.params["global_margin"]) is int  # run.json: as given


def test_configs_are_frozen_and_the_texture_dofs_parsed():
    c = Liu2011Config(texture_dofs=" neck_twist , neck_flex ,")
    assert c.texture_dof_names == ["neck_twist", "neck_flex"]
    assert dataclasses.replace(c, texture_search=False).texture_dof_names == []
    assert Liu2011Config(texture_dofs="").texture_dof_names == []
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.use_sift = False
    with pytest.raises(dataclasses.FrozenInstanceError):
        SegmentationConfig().n_samples = 3
    with pytest.raises(ValueError, match="seg must be"):
        Liu2011Config(seg={"n_samples": 3})


def test_stage_timer_counts_nested_stages_exclusively(monkeypatch):
    """With a clock that reads 0, 1, 3, 6, 10, 15, ... (steps 1, 2, 3, 4, 5): an outer stage
    entered at 0 runs an inner one from 1 to 3 and ends at 6, so outer = 1 + 3, inner = 2; the
    declared stage stays 0 and the stages keep their first-seen order."""
    clock = iter(np.cumsum([0, 1, 2, 3, 4, 5, 6]).tolist())
    monkeypatch.setattr("mhhi.tracker.stage_timer.perf_counter", lambda: next(clock))
    t = StageTimer()
    t.add("seg_prior", 0.5)
    t.declare("sift")
    with t("contours"):      # 0
        with t("sift"):      # 1 .. 3
            pass
    t.declare("texture")     # 6 (contours' end)
    with t("sift"):          # 10 .. 15
        pass
    assert t.seconds == {"seg_prior": 0.5, "sift": 2 + 5, "contours": 1 + 3, "texture": 0.0}
    assert list(t.seconds) == ["seg_prior", "sift", "contours", "texture"]


def test_stage_timer_stops_the_clock_on_an_exception():
    t = StageTimer()
    with pytest.raises(RuntimeError):
        with t("pose_local"):
            raise RuntimeError("boom")
    with t("surface"):
        pass
    assert set(t.seconds) == {"pose_local", "surface"} and all(v >= 0 for v in t.seconds.values())
