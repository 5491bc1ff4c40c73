"""mhhi.metrics.score.score_run on real runs, with answers known by construction."""
import json
import subprocess
import sys

import numpy as np
import pytest

from mhhi.metrics.score import score_run
from mhhi.run import RunWriter
from mhhi.sequence import Sequence
from mhhi.skeleton import dof_index


def _write_run(seq, path, poses, tracker="test"):
    w = RunWriter(path, tracker=tracker, params={}, sequence=seq, frames=range(len(poses)))
    return w.finalize(poses, timings={"total": np.full(len(poses), 0.5)})


def test_a_rigid_shift_of_10_mm_gives_10_mm_everywhere(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    gt = seq.gt.poses()
    shifted = gt.copy()
    shifted[:, :, dof_index("pelvis_tx")] += 0.006
    shifted[:, :, dof_index("pelvis_ty")] -= 0.008  # |(6, -8, 0)| = 10 mm
    s = score_run(seq, _write_run(seq, tmp_path / "run", shifted))
    for actor in ("A", "B", "all"):
        assert s.value("mpjpe_mm", actor) == pytest.approx(10.0, abs=1e-6)
        assert s.value("pa_mpjpe_mm", actor) == pytest.approx(0.0, abs=1e-6)
        assert s.value("pck50", actor) == 1.0 and s.value("pcp", actor) == 1.0
    # markers pair with their nearest vertex of the shifted first-frame mesh: the shift is
    # rigid, so every error is the same as in frame 0 (a few mm from the 10 mm shift at most
    # one edge length away) and the per-frame means are constant
    pf = s.per_frame[(s.per_frame.metric == "marker_mm") & (s.per_frame.actor == "A")].value.to_numpy()
    assert 3.0 < pf.mean() < 15.0
    assert s.value("seconds_per_frame") == 0.5
    assert s.value("identity_swaps") == 0
    assert "iou" not in set(s.summary.metric)  # no labels, no segmentation metrics


def test_swapped_estimates_are_identity_swaps(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    gt = seq.gt.poses()
    swapped = gt[:, ::-1].copy()
    s = score_run(seq, _write_run(seq, tmp_path / "run", swapped), penetration=False)
    assert s.value("identity_swaps") == seq.n_frames
    assert s.value("mpjpe_mm") > 200


def test_score_cli_table_and_json(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    _write_run(seq, tmp_path / "run", seq.gt.poses(), tracker="exact")
    r = subprocess.run([sys.executable, "-m", "mhhi", "score", str(tiny_sequence), str(tmp_path / "run")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    line = next(l for l in r.stdout.splitlines() if l.startswith("marker_mean_mm"))
    assert line.split()[1:4] == ["0.00", "0.00", "0.00"]
    r = subprocess.run([sys.executable, "-m", "mhhi", "score", str(tiny_sequence), str(tmp_path / "run"), "--json"],
                       capture_output=True, text=True, timeout=300)
    d = json.loads(r.stdout)
    rows = {(x["actor"], x["metric"]): x["value"] for x in d["summary"]}
    assert rows[("all", "mpjpe_mm")] == 0.0 and d["tracker"] == "exact"


def test_score_refuses_a_run_of_another_sequence(tiny_sequence, tmp_path, ci_bench):
    other = Sequence.open(ci_bench / "sequences" / "tiny-dance")
    seq = Sequence.open(tiny_sequence)
    run = _write_run(seq, tmp_path / "run", seq.gt.poses())
    run.meta.frames = list(range(40))  # pretend it ran past the sequence's end
    with pytest.raises(ValueError, match="frames go to 39"):
        score_run(other, run)
