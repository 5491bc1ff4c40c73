"""mhhi.leaderboards.claims and the suite's [[claims]]: hand-made per-frame tables with known
differences give the verdicts by their definition; the paper row's pooled std by hand."""
import math

import numpy as np
import pandas as pd
import pytest

from mhhi.benchmark.suite import SuiteError, parse_suite
from mhhi.leaderboards.claims import claims_table, paper_rows

SUITE = {
    "name": "t",
    "sequences": [{"name": "a1", "group": "easy"}, {"name": "a2", "group": "easy"},
                  {"name": "b1", "group": "hard"}, {"name": "c1", "group": "mid"}],
    "claims": [{"name": "c", "claim": "full beats ablation", "figure": "Fig. 9", "tracker": "ablation",
                "reference": "full", "metric": "marker_mean_mm"}],
}


def _per_frame(delta_by_seq, n=12, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for seq, delta in delta_by_seq.items():
        base = 20 + rng.normal(0, 3, n)
        for f in range(n):
            extra = delta(f) if callable(delta) else delta
            for actor in ("A", "B"):
                rows.append((seq, "full", actor, f, "marker_mm", base[f]))
                rows.append((seq, "ablation", actor, f, "marker_mm", base[f] + extra))
    return pd.DataFrame(rows, columns=["sequence", "tracker", "actor", "frame", "metric", "value"])


def test_verdicts_follow_the_sign_of_the_paired_difference():
    # easy: the ablation 1 mm worse every frame (holds); hard: 2 mm better (does not hold);
    # mid: +-1 alternating, mean 0 (tie)
    pf = _per_frame({"a1": 1.0, "a2": 1.0, "b1": -2.0, "c1": lambda f: 1.0 if f % 2 else -1.0})
    rows = {r.group: r for r in claims_table(pf, SUITE)}
    assert list(rows) == ["easy", "hard", "mid"]
    assert rows["easy"].verdict == "holds" and rows["easy"].delta == pytest.approx(1.0)
    assert rows["easy"].ci_low == pytest.approx(1.0) and rows["easy"].n_frames == 24
    assert rows["hard"].verdict == "does not hold" and rows["hard"].delta == pytest.approx(-2.0)
    assert rows["mid"].verdict == "tie" and rows["mid"].delta == pytest.approx(0.0)
    assert rows["mid"].ci_low <= 0 <= rows["mid"].ci_high  # blocks of 4 alternating frames: exactly 0


def test_higher_is_better_metrics_flip_the_direction():
    suite = {**SUITE, "claims": [{**SUITE["claims"][0], "metric": "iou"}]}
    pf = _per_frame({"a1": -0.01, "a2": -0.01, "b1": 0.02, "c1": 0.0})
    pf["metric"] = "iou"
    pf = pf[pf["actor"] == "A"].assign(actor="all")
    rows = {r.group: r for r in claims_table(pf, suite)}
    assert rows["easy"].verdict == "holds"  # the ablation's IoU is lower
    assert rows["hard"].verdict == "does not hold"
    assert rows["mid"].verdict == "tie"


def test_a_claim_without_results_gets_a_dash():
    pf = _per_frame({"a1": 1.0})
    rows = {r.group: r for r in claims_table(pf, SUITE)}
    assert rows["easy"].verdict == "holds"
    assert rows["hard"].verdict == "—" and math.isnan(rows["hard"].delta)


def test_paper_rows_pool_the_std_over_sequences():
    res = pd.DataFrame([
        ("a1", "full", "all", "marker_mean_mm", 10.0, "mm"), ("a1", "full", "all", "marker_std_mm", 3.0, "mm"),
        ("a2", "full", "all", "marker_mean_mm", 20.0, "mm"), ("a2", "full", "all", "marker_std_mm", 4.0, "mm"),
    ], columns=["sequence", "tracker", "actor", "metric", "value", "unit"])
    r = paper_rows(res, SUITE, "full")[0]
    # mean 15; E[x^2] = ((9 + 100) + (16 + 400)) / 2 = 262.5; var = 262.5 - 225 = 37.5
    assert r["group"] == "easy" and r["marker_mean_mm"] == pytest.approx(15.0)
    assert r["marker_std_mm"] == pytest.approx(math.sqrt(37.5))


def _suite(**claim):
    return {"name": "s", "sequences": [{"name": "x", "path": "."}],
            "trackers": [{"name": "oracle"}, {"name": "frozen"}],
            "claims": [{"name": "k", "claim": "oracle beats frozen", "tracker": "frozen", "reference": "oracle",
                        "metric": "marker_mean_mm", **claim}]}


def test_suite_claims_are_checked(tmp_path):
    s = parse_suite(_suite(), str(tmp_path / "s.toml"))
    assert s.claims[0].tracker == "frozen" and s.to_dict()["claims"][0]["metric"] == "marker_mean_mm"
    with pytest.raises(SuiteError, match="tracker must name one of the suite's trackers"):
        parse_suite(_suite(tracker="nobody"), "s.toml")
    with pytest.raises(SuiteError, match="is not a metric"):
        parse_suite(_suite(metric="speed"), "s.toml")
    with pytest.raises(SuiteError, match="the same"):
        parse_suite(_suite(tracker="oracle"), "s.toml")
    with pytest.raises(SuiteError, match=r"unknown key\(s\) \['verdict'\]"):
        parse_suite(_suite(verdict="holds"), "s.toml")
