"""``mhhi score`` validates the run first (every problem, exit 2, no traceback) and refuses a run
of another sequence naming both; ``mhhi check-run``; ``score_run``'s own check; the bench runner
still scores the runs it makes (called in-process through ``mhhi.app.cli.main``)."""
from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pytest

from conftest import write_capsule_sequence
from mhhi.app.cli import main
from mhhi.fingerprint import sequence_fingerprint, short_fingerprint
from mhhi.metrics.score import score_run
from mhhi.run import RunError, RunWriter
from mhhi.run_validate import RunSequenceWarning

N_FRAMES = 3


@pytest.fixture(scope="module")
def world(tmp_path_factory, skeleton):
    root = tmp_path_factory.mktemp("sc")
    seq = write_capsule_sequence(root / "hug", skeleton, "hug-small-s1")
    other = write_capsule_sequence(root / "dance", skeleton, "dance-small-s1")
    w = RunWriter(root / "run", tracker="exact", params={}, sequence=seq, frames=range(N_FRAMES))
    for cam in seq.camera_names:
        for f in range(N_FRAMES):
            w.write_labels(cam, f, seq.gt.person_labels(cam, f))
    w.finalize(seq.gt.poses(), timings={"total": np.full(N_FRAMES, 0.5)})
    return seq, other, root / "run"


@pytest.fixture
def run(world, tmp_path):
    shutil.copytree(world[2], tmp_path / "run")
    return tmp_path / "run"


def test_score_scores_a_valid_run(world, capsys):
    seq, _, run = world
    assert main(["score", str(seq.path), str(run), "--json"]) == 0
    out = capsys.readouterr()
    rows = {(r["actor"], r["metric"]): r["value"] for r in json.loads(out.out)["summary"]}
    assert rows[("all", "mpjpe_mm")] == 0.0 and rows[("all", "iou")] == 1.0 and rows[("all", "seconds_per_frame")] == 0.5
    assert out.err == ""


def test_score_refuses_a_run_of_another_sequence_naming_both(world, capsys):
    seq, other, run = world
    assert main(["score", str(other.path), str(run)]) == 2
    out = capsys.readouterr()
    fa, fb = short_fingerprint(sequence_fingerprint(seq)), short_fingerprint(sequence_fingerprint(other))
    assert out.out == ""
    assert out.err == (f"mhhi score: {run}: the run was made on sequence 'hug-small-s1' (fingerprint {fa}), "
                       f"not on 'dance-small-s1' ({fb}) at {other.path}\n")


@pytest.mark.parametrize("damage, file, says", [
    (lambda r: (r / "poses.npy").write_bytes(b""), "poses.npy", "empty file (0 bytes)"),  # EOFError before
    (lambda r: (r / "timings.csv").write_text("x;y\n1;2\n"), "timings.csv", "the first line must be the header"),  # KeyError
    (lambda r: (r / "labels" / "cam00" / "000001.png").write_bytes(b"\x89PNG\r\n\x1a\n"), "labels/cam00/000001.png",
     "not a PNG file"),
    (lambda r: (r / "run.json").write_text("{"), "run.json", "invalid JSON"),
], ids=["zero-byte poses", "garbage timings", "header-only png", "broken run.json"])
def test_score_prints_the_problem_of_a_damaged_run_and_exits_2(world, run, capsys, damage, file, says):
    damage(run)
    assert main(["score", str(world[0].path), str(run)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"mhhi score: {run / file}: ") and says in err[0], err


def test_score_prints_every_problem(world, run, capsys):
    (run / "poses.npy").write_bytes(b"")
    (run / "timings.csv").write_text("garbage\n")
    shutil.rmtree(run / "labels" / "cam01")
    assert main(["score", str(world[0].path), str(run)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert [e.split(": ")[1] for e in err] == [str(run / "poses.npy"), str(run / "timings.csv"), str(run / "labels" / "cam01")]
    assert all(e.startswith("mhhi score: ") for e in err)


def test_an_older_run_is_scored_with_one_warning_line(world, run, capsys):
    d = json.loads((run / "run.json").read_text())
    del d["sequence_fingerprint"]
    (run / "run.json").write_text(json.dumps(d))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the CLI prints the warning itself, once
        assert main(["score", str(world[0].path), str(run)]) == 0
    out = capsys.readouterr()
    assert out.err.count("\n") == 1 and out.err.startswith(f"mhhi score: warning: {run / 'run.json'}: no sequence_fingerprint")
    assert "marker_mean_mm" not in out.out and "mpjpe_mm" in out.out
    assert main(["score", str(world[1].path), str(run)]) == 2  # by name: not dance-small-s1
    assert "the run was made on sequence 'hug-small-s1', not on 'dance-small-s1'" in capsys.readouterr().err


def test_score_run_itself_refuses_another_sequence_and_warns_for_an_older_run(world, run):
    seq, other, _ = world
    with pytest.raises(RunError, match=r"made on sequence 'hug-small-s1' \(fingerprint [0-9a-f]{12}\), not on 'dance-small-s1'"):
        score_run(other, run)
    d = json.loads((run / "run.json").read_text())
    del d["sequence_fingerprint"]
    (run / "run.json").write_text(json.dumps(d))
    with pytest.warns(RunSequenceWarning, match="no sequence_fingerprint"):
        s = score_run(seq, run)
    assert s.value("mpjpe_mm") == 0.0


def test_check_run_prints_problems_and_a_verdict(world, run, capsys, tmp_path):
    seq, other, good = world
    assert main(["check-run", str(good)]) == 0
    assert capsys.readouterr().out.startswith(f"{good}: valid (format only")
    assert main(["check-run", str(good), "--sequence", str(seq.path), "--deep"]) == 0
    assert capsys.readouterr().out == f"{good}: valid against {seq.path}\n"
    assert main(["check-run", str(good), "--sequence", str(other.path)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"error: {good}: the run was made on sequence 'hug-small-s1'")
    assert out[1] == f"{good}: invalid: 1 error(s) against {other.path}"
    (run / "poses.npy").write_bytes(b"")
    assert main(["check-run", str(run)]) == 1
    assert f"error: {run / 'poses.npy'}: empty file (0 bytes)" in capsys.readouterr().out
    assert main(["check-run", str(good), "--sequence", str(tmp_path / "none")]) == 2
    assert capsys.readouterr().err.startswith(f"mhhi check-run: {tmp_path / 'none'}")


def test_the_bench_runner_scores_its_own_runs_and_reuses_them(world, tmp_path):
    from mhhi.benchmark.runner import _job_spec, run_job
    from mhhi.benchmark.suite import TrackerSpec

    seq = world[0]
    job = {**_job_spec("hug", str(seq.path), TrackerSpec(name="frozen", tracker="frozen")), "dir": str(tmp_path / "job")}
    created = []
    for _ in range(2):  # the second reuses the run
        with warnings.catch_warnings():
            warnings.simplefilter("error", RunSequenceWarning)
            res = run_job(job)
        d = json.loads((tmp_path / "job" / "score.json").read_text())
        rows = {(r["actor"], r["metric"]): r["value"] for r in d["summary"]}
        assert rows[("all", "mpjpe_mm")] == 0.0  # the ground truth stands still: frozen is exact
        meta = json.loads((tmp_path / "job" / "run" / "run.json").read_text())
        assert meta["sequence_fingerprint"] == sequence_fingerprint(seq)
        created.append((tmp_path / "job" / "run" / "run.json").stat().st_mtime_ns)
    assert created[0] == created[1] and res["score"] == str(tmp_path / "job" / "score.json")
