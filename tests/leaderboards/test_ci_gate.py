"""The CI gate: the committed CI suite's numbers against leaderboards/baseline.json.

`make test` runs the CI suite (benchmark/suites/ci.toml, the `ci_bench` fixture) and this
check; a number that worsens beyond its tolerance fails here with the readable diff. After a
real improvement, `make baseline` rewrites the baseline and the committed leaderboard."""
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]
BASELINE = ROOT / "leaderboards" / "baseline.json"


def mhhi(*args):
    return subprocess.run([sys.executable, "-m", "mhhi", *args], capture_output=True, text=True, timeout=300, cwd=ROOT)


@pytest.mark.slow
def test_ci_suite_meets_the_committed_baseline(ci_bench):
    r = mhhi("leaderboard", "check", str(ci_bench), "--baseline", str(BASELINE))
    assert r.returncode == 0, "\n" + r.stdout + r.stderr
    assert "CI gate: PASSED" in r.stdout


def _worsened(ci_bench, tmp_path, tracker, metric, delta):
    out = tmp_path / "res"
    shutil.copytree(ci_bench, out, ignore=shutil.ignore_patterns("sequences", "jobs"))
    df = pd.read_csv(out / "results.csv")
    sel = (df.tracker == tracker) & (df.metric == metric) & (df.actor == "all") & (df.sequence == "tiny-dance")
    assert sel.sum() == 1
    df.loc[sel, "value"] += delta
    df.to_csv(out / "results.csv", index=False)
    return out


@pytest.mark.slow
def test_gate_fails_with_a_readable_diff_when_a_number_worsens(ci_bench, tmp_path):
    out = _worsened(ci_bench, tmp_path, "noisy-oracle-2deg", "marker_mean_mm", +25.0)
    r = mhhi("leaderboard", "check", str(out), "--baseline", str(BASELINE))
    assert r.returncode == 1
    assert "CI gate: FAILED" in r.stdout
    line = next(l for l in r.stdout.splitlines() if "tiny-dance / noisy-oracle-2deg / all / marker_mean_mm" in l)
    assert "worse by 25.0" in line and "tolerance" in line


@pytest.mark.slow
def test_gate_fails_on_a_lower_iou_and_passes_reporting_a_lower_marker_error(ci_bench, tmp_path):
    out = _worsened(ci_bench, tmp_path, "frozen", "iou", -1.0)  # a lower IoU is worse ...
    r = mhhi("leaderboard", "check", str(out), "--baseline", str(BASELINE))
    assert r.returncode == 1 and "tiny-dance / frozen / all / iou" in r.stdout
    df = pd.read_csv(ci_bench / "results.csv")
    sel = (df.tracker == "frozen") & (df.metric == "marker_mean_mm") & (df.actor == "all") & (df.sequence == "tiny-dance")
    out2 = _worsened(ci_bench, tmp_path / "b", "frozen", "marker_mean_mm", -0.5 * float(df.loc[sel, "value"].iloc[0]))
    r = mhhi("leaderboard", "check", str(out2), "--baseline", str(BASELINE))
    assert r.returncode == 0 and "baseline can be raised" in r.stdout


def test_committed_ci_leaderboard_pages_exist_and_name_every_tracker():
    md = (ROOT / "leaderboards" / "ci" / "leaderboard.md").read_text()
    for t in ("oracle", "frozen", "noisy-oracle-2deg", "noisy-oracle-5deg", "liu2011", "liu2011-no-segmentation"):
        assert t in md
    assert (ROOT / "leaderboards" / "ci" / "leaderboard.html").is_file()


# ----------------------------------------------------------------------------- a baseline that gates nothing fails
def _results_folder(path, rows):
    path.mkdir(parents=True)
    pd.DataFrame(rows, columns=["sequence", "tracker", "actor", "metric", "value", "unit"]).to_csv(
        path / "results.csv", index=False)
    return path


def _baseline_file(path, entries):
    import json

    path.write_text(json.dumps({"format": "mhhi-baseline", "version": 1, "suite": None, "entries": entries}))
    return path


_ROWS = [("s1", "oracle", "all", "marker_mean_mm", 1.0, "mm"), ("s1", "frozen", "all", "marker_mean_mm", 40.0, "mm")]


def test_an_empty_baseline_fails_the_gate_with_one_clear_message(tmp_path):
    from mhhi.leaderboards.gate import check

    res = _results_folder(tmp_path / "res", _ROWS)
    base = _baseline_file(tmp_path / "base.json", [])
    report = check(res, base)
    assert not report.ok and "gates nothing" in report.reason
    r = mhhi("leaderboard", "check", str(res), "--baseline", str(base))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "CI gate: FAILED" in r.stdout and "gates nothing" in r.stdout
    assert "within tolerance" not in r.stdout and "Traceback" not in r.stderr


def test_a_baseline_of_other_sequence_tracker_pairs_fails_naming_both_sides(tmp_path):
    from mhhi.leaderboards.gate import check

    res = _results_folder(tmp_path / "res", _ROWS)
    base = _baseline_file(tmp_path / "base.json", [
        {"sequence": "s2", "tracker": "oracle", "actor": "all", "metric": "marker_mean_mm", "value": 1.0, "tolerance": 0.5}])
    report = check(res, base)
    assert not report.ok
    assert "none of the results' (sequence, tracker) pairs" in report.reason
    assert "s2 / oracle" in report.reason and "s1 / frozen" in report.reason and "s1 / oracle" in report.reason
    r = mhhi("leaderboard", "check", str(res), "--baseline", str(base))
    assert r.returncode == 1 and "none of the results' (sequence, tracker) pairs" in r.stdout


def test_a_baseline_gating_one_of_the_pairs_still_passes_and_lists_the_rest_as_new(tmp_path):
    from mhhi.leaderboards.gate import check

    res = _results_folder(tmp_path / "res", _ROWS + [("s1", "oracle", "all", "pck100", 0.9, "fraction")])
    base = _baseline_file(tmp_path / "base.json", [
        {"sequence": "s1", "tracker": "oracle", "actor": "all", "metric": "marker_mean_mm", "value": 1.2, "tolerance": 0.5}])
    report = check(res, base)
    assert report.ok and report.reason == "" and report.checked == 1
    assert ("s1", "frozen", "all", "marker_mean_mm") in report.new
    r = mhhi("leaderboard", "check", str(res), "--baseline", str(base))
    assert r.returncode == 0 and "CI gate: PASSED" in r.stdout and "within tolerance" in r.stdout
    assert "s1 / frozen / all / marker_mean_mm" in r.stdout and "pck100" not in r.stdout  # only gated metrics are new
