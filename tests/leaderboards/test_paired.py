"""Paired per-frame differences against a reference tracker (mhhi.leaderboards.paired): known
answers, the bootstrap's calibration on series with known spread, bad input, and the
leaderboard section and forest plot it adds."""
import json
import math

import numpy as np
import pandas as pd
import pytest

from mhhi.benchmark.suite import SuiteError, parse_suite
from mhhi.leaderboards import build_leaderboard
from mhhi.leaderboards.paired import block_bootstrap_means, paired_differences
from mhhi.leaderboards.tables import format_delta, paired_table

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def per_frame(series: dict, metric="iou", actor="all"):
    """{(sequence, tracker): values per frame} -> a per_frame table."""
    rows = [(s, t, actor, f, metric, float(v)) for (s, t), vals in series.items() for f, v in enumerate(vals)]
    return pd.DataFrame(rows, columns=["sequence", "tracker", "actor", "frame", "metric", "value"])


def test_constant_offsets_give_exact_deltas_and_verdicts_in_the_metrics_direction():
    """A tracker = reference + c on every frame: delta c exactly, every resample too (interval
    [c, c]); IoU is higher-better, so +c is better and -c worse; an identical copy ties."""
    rng = np.random.default_rng(0)
    ref = {s: 0.8 + 0.05 * rng.standard_normal(20) for s in ("s1", "s2")}
    series = {}
    for s, r in ref.items():
        series[(s, "ref")] = r
        series[(s, "up")] = r + 0.001
        series[(s, "down")] = r - 0.002
        series[(s, "copy")] = r.copy()
    t = paired_differences(per_frame(series), "ref", "iou").table.set_index(["tracker", "sequence"])
    assert t.loc[("up", "pooled"), "delta"] == pytest.approx(0.001, abs=1e-12)
    assert t.loc[("up", "pooled"), "ci_low"] == pytest.approx(0.001, abs=1e-12)
    assert t.loc[("up", "pooled"), "ci_high"] == pytest.approx(0.001, abs=1e-12)
    assert t.loc[("up", "pooled"), "verdict"] == "better"
    assert t.loc[("down", "s1"), "verdict"] == "worse"
    assert t.loc[("down", "pooled"), "delta"] == pytest.approx(-0.002, abs=1e-12)
    assert t.loc[("copy", "pooled"), "verdict"] == "tie"
    assert t.loc[("up", "pooled"), "n_frames"] == 40
    assert t.loc[("up", "s1"), "reference_mean"] == pytest.approx(ref["s1"].mean())


def test_lower_is_better_metric_from_per_actor_rows():
    """marker_mean_mm: its per-frame rows are per actor (marker_mm); the pair's value is their
    mean, and a tracker 1 mm higher on both actors is worse by 1 mm."""
    rows = []
    for f in range(12):
        for a, base in (("A", 10.0), ("B", 14.0)):
            rows.append(("s", "ref", a, f, "marker_mm", base + math.sin(f)))
            rows.append(("s", "trk", a, f, "marker_mm", base + math.sin(f) + 1.0))
    pf = pd.DataFrame(rows, columns=["sequence", "tracker", "actor", "frame", "metric", "value"])
    t = paired_differences(pf, "ref", "marker_mean_mm").table.set_index(["tracker", "sequence"])
    assert t.loc[("trk", "pooled"), "delta"] == pytest.approx(1.0)
    assert t.loc[("trk", "pooled"), "reference_mean"] == pytest.approx(12.0 + np.mean(np.sin(np.arange(12))))
    assert t.loc[("trk", "pooled"), "verdict"] == "worse"


def test_pairing_finds_a_difference_the_spread_over_frames_hides():
    """Frames vary by +-0.05 (what the unpaired means see), the tracker is 0.002 below the
    reference on every frame with +-0.0005 noise: paired, the interval excludes 0."""
    rng = np.random.default_rng(1)
    r = 0.85 + 0.05 * rng.standard_normal(48)
    t_ = r - 0.002 + 0.0005 * rng.standard_normal(48)
    res = paired_differences(per_frame({("s", "ref"): r, ("s", "trk"): t_}), "ref").table
    row = res[res["sequence"] == "pooled"].iloc[0]
    assert row["verdict"] == "worse"
    assert row["ci_high"] < 0 < 0.05  # while the frame spread is 25 times the effect
    assert row["delta"] == pytest.approx(-0.002, abs=3e-4)


def test_block_bootstrap_spread_matches_the_standard_error_of_independent_frames():
    """Independent N(0, 1) frames, n = 400: the resampled means' variance is s^2 / n on average
    over 30 series (within 10 %; one series' estimate from 20 blocks scatters by ~30 %), and the
    95 % interval of the mean covers the true mean 0 in about 95 % of 200 series; a constant
    series has no spread."""
    rng = np.random.default_rng(2)
    ratios = []
    for _ in range(30):
        d = rng.standard_normal(400)
        b = block_bootstrap_means(d, 2000, rng)
        ratios.append(np.var(b) / (d.var() / 400))
    assert np.mean(ratios) == pytest.approx(1.0, abs=0.1)
    covered = 0
    for _ in range(200):
        d = rng.standard_normal(100)
        lo, hi = np.quantile(block_bootstrap_means(d, 1000, rng), [0.025, 0.975])
        covered += lo <= 0.0 <= hi
    assert 0.85 <= covered / 200 <= 0.99
    assert np.ptp(block_bootstrap_means(np.full(30, 0.7), 100, np.random.default_rng(0))) == 0.0


def test_block_bootstrap_widens_for_correlated_frames():
    """A series correlated over ~10 frames (AR(1), rho 0.9) has a standard error of the mean
    sqrt((1 + rho) / (1 - rho)) = 4.4 times that of independent frames of the same variance;
    the block bootstrap (blocks of 20 at n = 400) sees most of it, resampling single frames would
    not (ratio 1)."""
    rng = np.random.default_rng(4)
    rho, n = 0.9, 400
    e = rng.standard_normal(n)
    d = np.empty(n)
    d[0] = e[0]
    for i in range(1, n):
        d[i] = rho * d[i - 1] + math.sqrt(1 - rho**2) * e[i]
    b = block_bootstrap_means(d, 4000, np.random.default_rng(5))
    assert np.std(b) / (d.std() / math.sqrt(n)) > 2.5


def test_paired_differences_are_reproducible_and_drop_frames_one_tracker_lacks():
    """The same call gives the same intervals; frames only one of the pair has do not count."""
    rng = np.random.default_rng(6)
    r = rng.standard_normal(30)
    pf = per_frame({("s", "ref"): r, ("s", "trk"): r + 0.1 * rng.standard_normal(30)})
    a = paired_differences(pf, "ref").table
    b = paired_differences(pf, "ref").table
    pd.testing.assert_frame_equal(a, b)
    short = pf[~((pf["tracker"] == "trk") & (pf["frame"] >= 20))]
    t = paired_differences(short, "ref").table
    assert int(t[t["sequence"] == "s"]["n_frames"].iloc[0]) == 20


def test_a_tracker_can_be_paired_with_its_own_reference():
    """An ablation run under a changed condition is compared with the full model under that
    condition: no-int-noisy against full-noisy (0.001 apart), not against full (0.05 apart)."""
    rng = np.random.default_rng(9)
    full = 0.9 + 0.01 * rng.standard_normal(16)
    series = {("s", "full"): full, ("s", "full-noisy"): full - 0.05, ("s", "ablation-noisy"): full - 0.051}
    res = paired_differences(per_frame(series), "full", references={"ablation-noisy": "full-noisy"})
    t = res.table.set_index(["tracker", "sequence"])
    assert t.loc[("ablation-noisy", "pooled"), "reference"] == "full-noisy"
    assert t.loc[("ablation-noisy", "pooled"), "delta"] == pytest.approx(-0.001, abs=1e-12)
    assert t.loc[("full-noisy", "pooled"), "delta"] == pytest.approx(-0.05, abs=1e-12)
    tab = paired_table(res)
    assert tab.headers[1] == "Against"
    assert [r[1].text for r in tab.rows] == ["full-noisy", "full"]
    with pytest.raises(ValueError, match="'gone'"):
        paired_differences(per_frame(series), "full", references={"ablation-noisy": "gone"})


def test_bad_reference_or_metric_is_one_clear_error():
    pf = per_frame({("s", "ref"): [0.8, 0.9], ("s", "trk"): [0.7, 0.8]})
    with pytest.raises(ValueError, match="'nobody'"):
        paired_differences(pf, "nobody")
    with pytest.raises(ValueError, match="boundary_f"):
        paired_differences(pf, "ref", "boundary_f")


def test_format_delta_signs_and_rounds_in_the_metrics_precision():
    assert format_delta("iou", -0.00029) == "−0.00029"
    assert format_delta("iou", 0.0) == "0.00000"
    assert format_delta("iou", -1e-9) == "0.00000"
    assert format_delta("marker_mean_mm", 0.7104) == "+0.71"
    assert format_delta("marker_mean_mm", float("nan")) == "—"


def test_paired_table_orders_best_first():
    rng = np.random.default_rng(7)
    r = 0.8 + 0.01 * rng.standard_normal(10)
    res = paired_differences(per_frame({("s", "ref"): r, ("s", "good"): r + 0.01, ("s", "bad"): r - 0.02}), "ref")
    tab = paired_table(res)
    assert [row[0].text for row in tab.rows] == ["good", "bad"]
    assert tab.rows[0][2].text == "better" and tab.rows[1][2].text == "worse"
    assert tab.rows[1][1].text.startswith("−0.02000 [")


def _results_folder(path, reference=None):
    """Two sequences, trackers ref / ablation (0.01 IoU lower on every frame) / seedcopy
    (the reference plus zero-mean noise)."""
    path.mkdir(parents=True)
    rng = np.random.default_rng(8)
    rows, pf = [], []
    for s in ("seq1", "seq2"):
        base = 0.85 + 0.03 * rng.standard_normal(24)
        vals = {"ref": base, "ablation": base - 0.01, "seedcopy": base + 0.001 * rng.standard_normal(24)}
        for t, v in vals.items():
            rows.append((s, t, "all", "iou", float(v.mean()), "fraction"))
            rows.append((s, t, "all", "seconds_per_frame", 1.0, "s"))
            pf += [(s, t, "all", f, "iou", float(x)) for f, x in enumerate(v)]
    pd.DataFrame(rows, columns=["sequence", "tracker", "actor", "metric", "value", "unit"]).to_csv(path / "results.csv", index=False)
    pd.DataFrame(pf, columns=["sequence", "tracker", "actor", "frame", "metric", "value"]).to_csv(path / "per_frame.csv", index=False)
    suite = {"name": "paired test", "rank_by": "iou"}
    if reference:
        suite["reference"] = reference
    (path / "suite.json").write_text(json.dumps(suite))
    return path


def test_leaderboard_section_and_forest_plot_from_the_suites_reference(tmp_path):
    res = _results_folder(tmp_path / "res", reference="ref")
    suite = json.loads((res / "suite.json").read_text())
    suite["trackers"] = [{"name": "ref"}, {"name": "ablation"}, {"name": "seedcopy", "reference": "ref"}]
    (res / "suite.json").write_text(json.dumps(suite))
    info = build_leaderboard(res, tmp_path / "out")
    assert info["reference"] == "ref"
    md = (tmp_path / "out" / "leaderboard.md").read_text()
    assert "## Paired differences against ref" in md
    line = next(ln for ln in md.splitlines() if ln.startswith("| ablation |"))
    assert r"−0.01000 \[−0.01000, −0.01000\]" in line and "**worse**" in line  # brackets escaped
    assert next(ln for ln in md.splitlines() if ln.startswith("| seedcopy |")).count("tie") == 3
    png = tmp_path / "out" / "plots" / "paired_iou.png"
    assert png.read_bytes().startswith(PNG_MAGIC)
    assert "plots/paired_iou.png" in md
    html = (tmp_path / "out" / "leaderboard.html").read_text()
    assert 'id="paired"' in html and "data:image/png;base64," in html


def test_leaderboard_without_reference_has_no_section_and_bad_reference_names_it(tmp_path):
    res = _results_folder(tmp_path / "res")
    build_leaderboard(res, tmp_path / "out")
    assert "Paired differences" not in (tmp_path / "out" / "leaderboard.md").read_text()
    with pytest.raises(ValueError, match="'nobody'"):
        build_leaderboard(res, tmp_path / "out2", reference="nobody")
    with pytest.raises(ValueError, match="per-frame"):
        build_leaderboard(res, tmp_path / "out3", primary="seconds_per_frame", reference="ref")


def test_suite_reference_must_be_one_of_its_trackers():
    d = {"name": "s", "sequences": [{"name": "a", "path": "x"}], "trackers": [{"name": "oracle"}]}
    assert parse_suite({**d, "reference": "oracle"}).reference == "oracle"
    assert parse_suite({**d, "reference": "oracle"}).to_dict()["reference"] == "oracle"
    assert "reference" not in parse_suite(d).to_dict()
    with pytest.raises(SuiteError, match="reference must name one of"):
        parse_suite({**d, "reference": "frozen"})
    two = {**d, "trackers": [{"name": "oracle"}, {"name": "frozen", "reference": "oracle"}]}
    suite = parse_suite(two)
    assert suite.trackers[1].reference == "oracle" and suite.to_dict()["trackers"][1]["reference"] == "oracle"
    with pytest.raises(SuiteError, match=r"trackers\[1\] \(frozen\): reference must name another"):
        parse_suite({**d, "trackers": [{"name": "oracle"}, {"name": "frozen", "reference": "frozen"}]})


def test_groups_pool_their_own_sequences_and_the_table_shows_them():
    """Two groups of two sequences: a tracker is +0.01 on group a's sequences and -0.02 on group
    b's (constant offsets): each group's pooled row has exactly its offset and verdict, the
    overall pooled row the mean over all four sequences, and the table a column per group."""
    rng = np.random.default_rng(1)
    series, groups = {}, {}
    for s, g, c in (("a1", "a", 0.01), ("a2", "a", 0.01), ("b1", "b", -0.02), ("b2", "b", -0.02)):
        r = 0.7 + 0.05 * rng.standard_normal(12)
        series[(s, "ref")], series[(s, "t")] = r, r + c
        groups[s] = g
    res = paired_differences(per_frame(series), "ref", "iou", groups=groups)
    t = res.table.set_index(["tracker", "sequence"])
    assert res.groups() == ["a", "b"]
    assert t.loc[("t", "pooled a"), "delta"] == pytest.approx(0.01, abs=1e-12)
    assert t.loc[("t", "pooled a"), "verdict"] == "better"
    assert t.loc[("t", "pooled b"), "delta"] == pytest.approx(-0.02, abs=1e-12)
    assert t.loc[("t", "pooled b"), "verdict"] == "worse"
    assert t.loc[("t", "pooled"), "delta"] == pytest.approx(-0.005, abs=1e-12)
    assert t.loc[("t", "pooled a"), "n_frames"] == 24
    table = paired_table(res)
    assert "a (pooled) [95% CI]" in table.headers and "b (pooled) [95% CI]" in table.headers
    assert list(res.pooled()["tracker"]) == ["t"]  # group rows are not overall pooled rows


def test_suite_groups_and_paired_metrics_are_checked():
    base = {"name": "s", "trackers": [{"name": "oracle"}],
            "sequences": [{"name": "x", "path": "x", "group": "studio"}]}
    suite = parse_suite({**base, "paired": ["marker_mean_mm"]})
    assert suite.sequences[0].group == "studio" and suite.paired == ("marker_mean_mm",)
    assert suite.to_dict()["sequences"][0]["group"] == "studio"
    with pytest.raises(SuiteError, match="paired metric 'nope'"):
        parse_suite({**base, "paired": ["nope"]})
    with pytest.raises(SuiteError, match="group must be"):
        parse_suite({**base, "sequences": [{"name": "x", "path": "x", "group": "a b"}]})
