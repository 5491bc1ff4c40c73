"""Benchmark suites and the runner: tidy tables, failures kept apart, reruns skip, Dask."""
import pandas as pd
import pytest

from mhhi.benchmark.runner import run_suite
from mhhi.benchmark.suite import SuiteError, load_suite, parse_suite
from mhhi.metrics.registry import METRICS


@pytest.mark.slow
def test_ci_suite_results_are_tidy_and_hold_the_expected_runs(ci_bench):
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


def test_suite_errors_name_the_file_and_the_entry(tmp_path):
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

    from mhhi.rig import rig_preset
    from mhhi.sequence import SequenceMeta
    from mhhi.sequence_writer import SequenceWriter

    rig = rig_preset("tiny", n_cameras=2)
    w = SequenceWriter(tmp_path / "real", SequenceMeta(name="real", fps=44, n_frames=2, cameras=rig.names, actors=[]), rig)
    for f in range(2):
        for c, cam in enumerate(rig):
            w.write_image(c, f, np.zeros((cam.height, cam.width, 3), np.uint8))
    w.finalize()
    return tmp_path / "real"


@pytest.mark.slow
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


@pytest.mark.slow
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
def test_committed_suites_parse_with_sequences_and_trackers(path):
    suite = load_suite(path)
    assert suite.sequences and suite.trackers


def test_suite_rank_by_must_be_a_registered_metric_and_is_kept():
    base = {"name": "x", "sequences": [{"name": "a", "path": "p"}], "trackers": [{"name": "oracle"}]}
    assert parse_suite(base).rank_by == "marker_mean_mm"
    s = parse_suite({**base, "rank_by": "iou"})
    assert s.rank_by == "iou" and s.to_dict()["rank_by"] == "iou"
    with pytest.raises(SuiteError, match="rank_by"):
        parse_suite({**base, "rank_by": "speed"})


def _synthesized_looking_sequence(path, config: dict):
    """A 2-frame, actor-less sequence whose meta.json records ``config`` as its generator's
    configuration, as ``mhhi synth`` writes it, without rendering anything."""
    import numpy as np

    from mhhi.rig import rig_preset
    from mhhi.sequence import GeneratorInfo, SequenceMeta
    from mhhi.sequence_writer import SequenceWriter

    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name=path.name, fps=44, n_frames=2, cameras=rig.names, actors=[],
                        generator=GeneratorInfo("mhhi.synth", "3", config, config.get("seed")))
    w = SequenceWriter(path, meta, rig)
    for f in range(2):
        for c, cam in enumerate(rig):
            w.write_image(c, f, np.zeros((cam.height, cam.width, 3), np.uint8))
    w.finalize()
    return path


def test_a_synthesized_sequence_is_reused_by_the_entry_named_as_its_default_name(tmp_path, monkeypatch):
    """`mhhi synth` without --name records name=None; a suite entry named like the default
    sequence name (<interaction>-<preset>-s<seed>) with the same fields reuses the sequence,
    any other name or field synthesizes anew."""
    import mhhi.synth.pipeline
    from mhhi.benchmark.runner import prepare_sequence
    from mhhi.benchmark.suite import SequenceEntry
    from mhhi.synth.pipeline import SynthConfig

    made = SynthConfig(preset="tiny", interaction="hug", seed=1, n_frames=12).to_dict()
    assert made["name"] is None
    root = tmp_path / "sequences"
    for folder in ("hug-tiny-s1", "other"):
        _synthesized_looking_sequence(root / folder, made)
    synthesized = []
    monkeypatch.setattr(mhhi.synth.pipeline, "synthesize", lambda cfg, out, **kw: synthesized.append((cfg.name, cfg.seed)))
    fields = {"preset": "tiny", "interaction": "hug", "seed": 1, "n_frames": 12}
    assert prepare_sequence(SequenceEntry("hug-tiny-s1", synth=fields), root, progress=False) == root / "hug-tiny-s1"
    assert synthesized == []
    prepare_sequence(SequenceEntry("other", synth=fields), root, progress=False)
    prepare_sequence(SequenceEntry("hug-tiny-s1", synth={**fields, "seed": 2}), root, progress=False)
    prepare_sequence(SequenceEntry("hug-tiny-s1", synth={**fields, "n_frames": 13}), root, progress=False)
    assert synthesized == [("other", 1), ("hug-tiny-s1", 2), ("hug-tiny-s1", 1)]


@pytest.mark.slow
def test_a_changed_tracker_default_reruns_the_jobs_that_relied_on_it(tiny_sequence, tmp_path, monkeypatch):
    """The job identity holds the tracker's parameters with its defaults resolved: a rerun
    skips an unchanged job, and changing a default (not only a suite's explicit parameter)
    reruns the job that relied on it."""
    import json

    from mhhi.tracker.registry import tracker_entry

    suite = parse_suite({"name": "defaults", "sequences": [{"name": "tiny", "path": str(tiny_sequence)}],
                         "trackers": [{"name": "noisy", "tracker": "noisy-oracle", "frames": 2, "params": {"seed": 1}}]})
    out = tmp_path / "out"
    assert run_suite(suite, out, workers=1, progress=False).ran == 1
    again = run_suite(suite, out, workers=1, progress=False)
    assert (again.ran, again.skipped) == (0, 1)
    cls = tracker_entry("noisy-oracle").cls
    monkeypatch.setattr(cls, "defaults", {**cls.defaults, "sigma_deg": cls.defaults["sigma_deg"] + 1.0})
    changed = run_suite(suite, out, workers=1, progress=False)
    assert (changed.ran, changed.skipped) == (1, 0)
    job = json.loads((out / "jobs" / "tiny" / "noisy" / "score.json").read_text())["job"]
    assert job["resolved_params"]["sigma_deg"] == cls.defaults["sigma_deg"] and job["params"] == {"seed": 1}
