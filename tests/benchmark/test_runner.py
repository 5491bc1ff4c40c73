"""Benchmark suites and the runner: tidy tables, failures kept apart, reruns skip, Dask."""
import pandas as pd
import pytest

from mhhi.benchmark.runner import run_suite
from mhhi.benchmark.suite import SuiteError, load_suite, parse_suite
from mhhi.metrics.registry import METRICS


def test_ci_suite_results_are_tidy(ci_bench):
    df = pd.read_csv(ci_bench / "results.csv")
    assert list(df.columns) == ["sequence", "tracker", "actor", "metric", "value", "unit"]
    assert not df.duplicated(["sequence", "tracker", "actor", "metric"]).any()
    assert set(df.metric) <= set(METRICS)
    assert set(df.sequence) == {"tiny-handshake", "tiny-dance", "small4-dance"}
    assert set(df.tracker) == {"oracle", "frozen", "noisy-oracle-2deg", "noisy-oracle-5deg", "liu2011", "liu2011-no-segmentation"}
    assert set(df[df.tracker == "liu2011"].sequence) == {"small4-dance"}
    v = df[df.actor == "all"].pivot_table(index=["sequence", "tracker"], columns="metric", values="value")
    for s in ("tiny-handshake", "tiny-dance"):
        assert v.loc[(s, "oracle"), "marker_mean_mm"] == pytest.approx(0.0, abs=1e-3)
        assert v.loc[(s, "oracle"), "iou"] == 1.0
        assert v.loc[(s, "frozen"), "marker_mean_mm"] > 1.0
        assert v.loc[(s, "noisy-oracle-2deg"), "marker_mean_mm"] < v.loc[(s, "noisy-oracle-5deg"), "marker_mean_mm"]
    for t in ("per_frame", "per_marker", "per_view"):
        assert len(pd.read_csv(ci_bench / f"{t}.csv")) > 0


def test_suite_errors_name_the_file_and_entry(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('name = "x"\n[[sequences]]\nname = "a"\npath = "p"\nsynth = {preset = "tiny"}\n[[trackers]]\nname = "oracle"\n')
    with pytest.raises(SuiteError, match=r"s.toml: sequences\[0\] \(a\): give exactly one"):
        load_suite(p)
    with pytest.raises(SuiteError, match=r"trackers\[0\] \(t\): unknown tracker 'nope'"):
        parse_suite({"name": "x", "sequences": [{"name": "a", "path": "p"}], "trackers": [{"name": "t", "tracker": "nope"}]})
    with pytest.raises(SuiteError, match="unknown key"):
        parse_suite({"name": "x", "sequences": [{"name": "a", "path": "p", "colour": 1}], "trackers": [{"name": "oracle"}]})
    with pytest.raises(SuiteError, match="invalid synth config.*preset"):
        parse_suite({"name": "x", "sequences": [{"name": "a", "synth": {"preset": "huge"}}], "trackers": [{"name": "oracle"}]})
    with pytest.raises(SuiteError, match="duplicate trackers"):
        parse_suite({"name": "x", "sequences": [{"name": "a", "path": "p"}], "trackers": [{"name": "oracle"}, {"name": "oracle"}]})
    with pytest.raises(SuiteError, match="no such suite file"):
        load_suite(tmp_path / "missing.toml")


@pytest.fixture
def no_gt_sequence(tmp_path):
    import numpy as np

    from mhhi.camera import rig_preset
    from mhhi.sequence import SequenceMeta
    from mhhi.sequence_writer import SequenceWriter

    rig = rig_preset("tiny", n_cameras=2)
    w = SequenceWriter(tmp_path / "real", SequenceMeta(name="real", fps=44, n_frames=2, cameras=rig.names, actors=[]), rig)
    for f in range(2):
        for c, cam in enumerate(rig):
            w.write_image(c, f, np.zeros((cam.height, cam.width, 3), np.uint8))
    w.finalize()
    return tmp_path / "real"


def test_failed_jobs_are_reported_others_kept_and_reruns_skip(ci_bench, no_gt_sequence, tmp_path):
    suite = parse_suite({
        "name": "mixed",
        "sequences": [{"name": "good", "path": str(ci_bench / "sequences" / "tiny-handshake")},
                      {"name": "no-gt", "path": str(no_gt_sequence)}],
        "trackers": [{"name": "frozen", "frames": 4}, {"name": "oracle", "frames": 4}],
    })
    res = run_suite(suite, tmp_path / "out", workers=1, progress=False)
    assert sorted((s, t) for s, t, _ in res.failures) == [("no-gt", "frozen"), ("no-gt", "oracle")]
    assert all("ground truth" in e for _, _, e in res.failures)
    df = pd.read_csv(tmp_path / "out" / "results.csv")
    assert set(df.sequence) == {"good"} and set(df.tracker) == {"frozen", "oracle"}
    fails = pd.read_csv(tmp_path / "out" / "failures.csv")
    assert len(fails) == 2 and set(fails.columns) == {"sequence", "tracker", "error"}
    again = run_suite(suite, tmp_path / "out", workers=1, progress=False)
    assert again.skipped == 2 and len(again.failures) == 2
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "out" / "results.csv"), df)


def test_suite_runs_on_a_dask_local_cluster(ci_bench, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    suite = parse_suite({
        "name": "dask",
        "sequences": [{"name": "dance", "path": str(ci_bench / "sequences" / "tiny-dance")}],
        "trackers": [{"name": "oracle", "frames": 3}, {"name": "n", "tracker": "noisy-oracle", "frames": 3, "params": {"seed": 1}}],
    })
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        res = run_suite(suite, tmp_path / "out", scheduler=cluster, progress=False)
    assert res.ok and res.ran == 2
    df = pd.read_csv(tmp_path / "out" / "results.csv")
    assert set(df.tracker) == {"oracle", "n"}
    # the same jobs run locally give the same numbers (all but the wall time)
    run_suite(suite, tmp_path / "local", workers=1, progress=False)
    local = pd.read_csv(tmp_path / "local" / "results.csv")
    keep = df.metric != "seconds_per_frame"
    pd.testing.assert_frame_equal(local[keep], df[keep])


@pytest.mark.parametrize("path", sorted((__import__("pathlib").Path(__file__).resolve().parents[2] / "benchmark" / "suites").glob("*.toml")))
def test_committed_suites_parse(path):
    suite = load_suite(path)
    assert suite.sequences and suite.trackers


def test_suite_rank_by_is_checked_and_kept():
    base = {"name": "x", "sequences": [{"name": "a", "path": "p"}], "trackers": [{"name": "oracle"}]}
    assert parse_suite(base).rank_by == "marker_mean_mm"
    s = parse_suite({**base, "rank_by": "iou"})
    assert s.rank_by == "iou" and s.to_dict()["rank_by"] == "iou"
    with pytest.raises(SuiteError, match="rank_by"):
        parse_suite({**base, "rank_by": "speed"})


def test_a_synthesized_sequence_is_reused_by_the_entry_named_as_its_default_name():
    """`mhhi synth` without --name records name=None; a suite entry named like the default
    sequence name (<interaction>-<preset>-s<seed>) makes the same sequence, any other name or
    field does not."""
    from mhhi.benchmark.runner import _same_sequence
    from mhhi.synth.pipeline import SynthConfig

    made = SynthConfig(preset="tiny", interaction="hug", seed=1, n_frames=12)
    assert _same_sequence(made, SynthConfig(preset="tiny", interaction="hug", seed=1, n_frames=12, name="hug-tiny-s1"))
    assert not _same_sequence(made, SynthConfig(preset="tiny", interaction="hug", seed=1, n_frames=12, name="other"))
    assert not _same_sequence(made, SynthConfig(preset="tiny", interaction="hug", seed=2, n_frames=12, name="hug-tiny-s1"))
    assert not _same_sequence(made, SynthConfig(preset="tiny", interaction="hug", seed=1, n_frames=13, name="hug-tiny-s1"))


def test_a_changed_tracker_default_makes_a_new_job(tiny_sequence, monkeypatch):
    """The job identity holds the tracker's parameters with its defaults resolved: changing a
    default (not only a suite's explicit parameter) reruns the jobs that relied on it."""
    from mhhi.benchmark.runner import _job_spec
    from mhhi.benchmark.suite import TrackerSpec
    from mhhi.tracker.registry import tracker_entry

    spec = TrackerSpec("noisy", "noisy-oracle", {"seed": 1})
    before = _job_spec("tiny", str(tiny_sequence), spec)
    assert before["resolved_params"]["seed"] == 1
    assert before == _job_spec("tiny", str(tiny_sequence), spec)  # deterministic
    cls = tracker_entry("noisy-oracle").cls
    monkeypatch.setattr(cls, "defaults", {**cls.defaults, "sigma_deg": cls.defaults["sigma_deg"] + 1.0})
    after = _job_spec("tiny", str(tiny_sequence), spec)
    assert after != before and after["params"] == before["params"]
