"""mhhi.metrics.score.score_run on real runs, with answers known by construction; the rows
it writes follow the registry (every metric on a run with all inputs, the stated order)."""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from mhhi.metrics.registry import GROUPS, INPUTS, METRICS, PAIR
from mhhi.metrics.score import score_run
from mhhi.run import RunWriter
from mhhi.sequence import Sequence
from mhhi.skeleton import dof_index

pytestmark = pytest.mark.slow  # every test scores a CI sequence (the ci_bench fixture)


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


def test_swapped_estimates_are_identity_swaps_and_penetration_off_skips_its_rows(tiny_sequence, tmp_path):
    seq = Sequence.open(tiny_sequence)
    gt = seq.gt.poses()
    swapped = gt[:, ::-1].copy()
    s = score_run(seq, _write_run(seq, tmp_path / "run", swapped), penetration=False)
    assert s.value("identity_swaps") == seq.n_frames
    assert s.value("mpjpe_mm") > 200
    assert not {"penetration_mean_mm", "penetration_max_mm"} & set(s.summary.metric)


def test_score_cli_prints_the_table_and_the_json_summary(tiny_sequence, tmp_path):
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
    with pytest.raises(ValueError, match=r"was made on sequence '\S+' \(fingerprint \w+\), not on 'tiny-dance'"):
        score_run(other, run)
    run.meta.frames = list(range(40))  # pretend it ran past the sequence's end
    run.meta.sequence_fingerprint = ""  # an older run: checked by name and frames
    with pytest.raises(ValueError, match="frames go to 39|was made on sequence"):
        score_run(other, run)


@pytest.fixture(scope="module")
def liu2011_score(ci_bench):
    """The CI suite's liu2011 run on small4-dance scored here: it has every input (markers,
    labels, two actors, timings)."""
    run = ci_bench / "jobs" / "small4-dance" / "liu2011" / "run"
    return score_run(ci_bench / "sequences" / "small4-dance", run).to_dict()


def test_a_run_with_every_input_is_scored_on_every_registered_metric(liu2011_score):
    summary = pd.DataFrame(liu2011_score["summary"])
    assert set(summary.metric) == set(METRICS)
    for name, m in METRICS.items():
        rows = summary[summary.metric == name]
        assert set(rows.actor) == ({"A", "B", PAIR} if m.per_actor else {PAIR}), name
        assert set(rows.unit) == {m.unit}, name
    assert not summary.duplicated(["actor", "metric"]).any()


def test_summary_rows_are_ordered_by_group_then_actor_then_registry(liu2011_score):
    summary = pd.DataFrame(liu2011_score["summary"])
    order = list(METRICS)
    actors = ["A", "B", PAIR]
    key = [(GROUPS.index(INPUTS[METRICS[m].inputs].group), actors.index(a), order.index(m))
           for a, m in zip(summary.actor, summary.metric)]
    assert key == sorted(key)


def test_detail_rows_come_from_the_breakdowns(liu2011_score):
    """per_frame: marker_mm, mpjpe_mm and surface_mm per actor, iou, iou_band and iou_contact per actor and pair,
    contact_distance_mm, gt_contact and pair_pa_mpjpe_mm for the pair; per_marker:
    marker_mean_mm per actor; per_view: iou (actors and pair), boundary_f, iou_band and
    silhouette_iou (actors); per_part: surface_mm (actors); the per-frame rows of an actor
    average to its summary value where that is a plain mean."""
    d = liu2011_score
    actors, with_pair = ("A", "B"), ("A", "B", PAIR)
    want = {(t, m, a) for t, m, who in (("per_frame", "marker_mm", actors), ("per_frame", "mpjpe_mm", actors),
                                        ("per_frame", "surface_mm", actors),
                                        ("per_frame", "iou", with_pair), ("per_marker", "marker_mean_mm", actors),
                                        ("per_frame", "iou_band", with_pair), ("per_frame", "iou_contact", with_pair),
                                        ("per_frame", "contact_distance_mm", (PAIR,)), ("per_frame", "gt_contact", (PAIR,)),
                                        ("per_frame", "pair_pa_mpjpe_mm", (PAIR,)),
                                        ("per_view", "iou", with_pair), ("per_view", "boundary_f", actors),
                                        ("per_view", "iou_band", actors),
                                        ("per_view", "silhouette_iou", actors), ("per_part", "surface_mm", actors))
            for a in who}
    got = {(t, r["metric"], r["actor"]) for t in ("per_frame", "per_marker", "per_view", "per_part") for r in d[t]}
    assert got == want
    pf = pd.DataFrame(d["per_frame"])
    summary = pd.DataFrame(d["summary"]).set_index(["actor", "metric"]).value
    for actor in ("A", "B"):
        mpjpe_rows = pf[(pf.actor == actor) & (pf.metric == "mpjpe_mm")].value
        assert len(mpjpe_rows) == pf.frame.nunique()
        assert mpjpe_rows.mean() == pytest.approx(summary[actor, "mpjpe_mm"])
