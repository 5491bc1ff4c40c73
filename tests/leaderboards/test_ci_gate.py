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
