"""Leaderboards: ranking, Markdown / HTML pages, plots, the CI gate, bad input, and a real
headless-browser render of the HTML page."""
import base64
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from mhhi.leaderboards import build_leaderboard, check, overall, rank, write_baseline
from mhhi.leaderboards.gate import read_baseline
from mhhi.leaderboards.plots import frames_yscale, plot_frames
from mhhi.leaderboards.results import format_value
from mhhi.metrics.registry import METRICS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _row(seq, tracker, metric, value, actor="all"):
    return {"sequence": seq, "tracker": tracker, "actor": actor, "metric": metric, "value": value,
            "unit": METRICS[metric].unit}


def small_results():
    """Two sequences, three trackers. seq1: alpha 10.0 < beta 12.5 == gamma 12.5 (tie).
    seq2: beta 8.0 < alpha 9.0 < gamma 20.0. gamma has no iou (non-segmenting)."""
    rows = []
    spec = {
        ("seq1", "alpha"): dict(marker_mean_mm=10.0, marker_std_mm=2.0, mpjpe_mm=30.25, pck100=0.95, iou=0.81),
        ("seq1", "beta"): dict(marker_mean_mm=12.5, marker_std_mm=3.0, mpjpe_mm=28.0, pck100=0.97, iou=0.85),
        ("seq1", "gamma"): dict(marker_mean_mm=12.5, marker_std_mm=4.0, mpjpe_mm=40.0, pck100=0.90),
        ("seq2", "alpha"): dict(marker_mean_mm=9.0, marker_std_mm=1.0, mpjpe_mm=25.0, pck100=0.96, iou=0.80),
        ("seq2", "beta"): dict(marker_mean_mm=8.0, marker_std_mm=1.5, mpjpe_mm=24.0, pck100=0.99, iou=0.88),
        ("seq2", "gamma"): dict(marker_mean_mm=20.0, marker_std_mm=5.0, mpjpe_mm=55.0, pck100=0.70),
    }
    for (s, t), ms in spec.items():
        for m, v in ms.items():
            rows.append(_row(s, t, m, v))
            if m in ("marker_mean_mm", "mpjpe_mm"):
                rows += [_row(s, t, m, v - 1, "A"), _row(s, t, m, v + 1, "B")]
        rows.append(_row(s, t, "identity_swaps", 2.0 if t == "gamma" else 0.0))
        rows.append(_row(s, t, "seconds_per_frame", 0.5))
    return pd.DataFrame(rows)


def write_folder(path, results=None, failures=True):
    path.mkdir(parents=True, exist_ok=True)
    res = small_results() if results is None else results
    res.to_csv(path / "results.csv", index=False)
    pf, pm, pv = [], [], []
    for s in ("seq1", "seq2"):
        for k, t in enumerate(("alpha", "beta", "gamma")):
            for f in range(30):
                pf.append((s, t, "all", f, "marker_mm", 10 + 3 * k + 2 * np.sin(f / 4 + k)))
            for i, mk in enumerate(("LFHD", "RFHD", "C7", "LELB", "RELB", "LKNE", "RKNE")):
                pm.append((s, t, "all", mk, "marker_mean_mm", 8 + i + 2 * k))
            if t != "gamma":
                for j, v in enumerate(("cam0", "cam1", "cam2", "cam3")):
                    pv.append((s, t, "all", v, "iou", 0.75 + 0.03 * j + 0.02 * k))
    pd.DataFrame(pf, columns=["sequence", "tracker", "actor", "frame", "metric", "value"]).to_csv(path / "per_frame.csv", index=False)
    pd.DataFrame(pm, columns=["sequence", "tracker", "actor", "marker", "metric", "value"]).to_csv(path / "per_marker.csv", index=False)
    pd.DataFrame(pv, columns=["sequence", "tracker", "actor", "view", "metric", "value"]).to_csv(path / "per_view.csv", index=False)
    if failures:
        pd.DataFrame([("seq2", "delta", "RuntimeError: solver diverged | frame 12")],
                     columns=["sequence", "tracker", "error"]).to_csv(path / "failures.csv", index=False)
    (path / "suite.json").write_text(json.dumps({"name": "Test suite", "sequences": ["seq1", "seq2"]}))
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("lb")
    res_dir = write_folder(root / "results")
    info = build_leaderboard(res_dir, root / "out")
    return root, info


# --- ranking -------------------------------------------------------------------------------

def test_rank_orders_by_the_marker_error_and_ties_share_a_rank():
    r = rank(small_results())
    s1 = r[r["sequence"] == "seq1"]
    assert list(s1["tracker"]) == ["alpha", "beta", "gamma"]
    assert list(s1["rank"]) == [1, 2, 2]  # tie shares rank 2
    s2 = r[r["sequence"] == "seq2"]
    assert list(s2["tracker"]) == ["beta", "alpha", "gamma"]
    assert list(s2["rank"]) == [1, 2, 3]
    assert s1["marker_mean_mm"].tolist() == [10.0, 12.5, 12.5]
    assert np.isnan(s1.loc[s1["tracker"] == "gamma", "iou"].iloc[0])


def test_rank_by_a_higher_is_better_metric_puts_trackers_without_it_last():
    r = rank(small_results(), primary="pck100")
    s1 = r[r["sequence"] == "seq1"]
    assert list(s1["tracker"]) == ["beta", "alpha", "gamma"]
    assert list(s1["rank"]) == [1, 2, 3]
    r = rank(small_results(), primary="iou")  # gamma has no iou: listed last, unranked
    s1 = r[r["sequence"] == "seq1"]
    assert list(s1["tracker"]) == ["beta", "alpha", "gamma"]
    assert s1["rank"].iloc[:2].tolist() == [1, 2] and np.isnan(s1["rank"].iloc[2])


def test_overall_is_the_mean_rank_with_the_mean_value_as_tiebreak():
    ov = overall(small_results())
    # alpha ranks 1, 2 (mean 1.5, mean 9.5 mm); beta 2, 1 (mean 1.5, 10.25 mm); gamma 2, 3
    assert list(ov["tracker"]) == ["alpha", "beta", "gamma"]
    assert list(ov["rank"]) == [1, 2, 3]
    assert ov["mean_rank"].tolist() == [1.5, 1.5, 2.5]
    assert ov.loc[0, "marker_mean_mm"] == pytest.approx(9.5)
    assert {"mpjpe_mm", "pck100", "iou", "seconds_per_frame"} <= set(ov.columns)
    # exact tie on both keys -> shared rank
    df = pd.DataFrame([_row("s", "x", "marker_mean_mm", 5.0), _row("s", "y", "marker_mean_mm", 5.0),
                       _row("s", "z", "marker_mean_mm", 6.0)])
    ov = overall(df)
    assert list(ov["rank"]) == [1, 1, 3]


def test_overall_counts_missing_sequence_as_last():
    df = small_results()
    df = df[~((df["sequence"] == "seq2") & (df["tracker"] == "alpha"))]  # alpha failed on seq2
    ov = overall(df).set_index("tracker")
    assert ov.loc["alpha", "mean_rank"] == pytest.approx((1 + 3) / 2)
    assert ov.loc["alpha", "sequences"] == 1 and ov.loc["alpha", "of"] == 2


def test_format_value_uses_the_metrics_unit_and_precision():
    assert format_value("marker_mean_mm", 12.345) == "12.3"
    assert format_value("marker_mean_mm", 12.345, with_unit=True) == "12.3 mm"
    assert format_value("pck100", 0.95) == "0.9500"
    assert format_value("identity_swaps", 3.0) == "3"
    assert format_value("iou", float("nan")) == "—"


# --- Markdown / HTML / plots ------------------------------------------------------------------

def _table_rows(md, heading):
    sec = md.split(heading, 1)[1].split("\n## ", 1)[0]
    return [line for line in sec.splitlines() if line.startswith("| ") and not line.startswith("| Rank")]


def test_markdown_page_ranks_formats_and_defines_every_metric(built):
    root, info = built
    md = (root / "out" / "leaderboard.md").read_text()
    assert md.startswith("# Test suite\n")
    rows = _table_rows(md, "## Sequence: seq1")
    assert rows[0].startswith("| 1 | alpha | **10.0 ± 2.0** |")
    assert rows[1].startswith("| 2 | beta | 12.5 ± 3.0 |")
    assert rows[2].startswith("| 2 | gamma | 12.5 ± 4.0 |")
    assert "| 30.2 |" in rows[0] or "| 30.3 |" in rows[0]  # MPJPE, 1 decimal
    assert "**0.9700**" in rows[1]  # best PCK@100, 4 decimals
    assert rows[2].count("—") == 1  # gamma: no IoU
    header = [line for line in md.split("## Sequence: seq1", 1)[1].splitlines() if line.startswith("| Rank")][0]
    assert "Boundary F" not in header and "Median" not in header  # no tracker has them: no empty columns
    assert rows[0].endswith("| 0.5 |")  # equal s/frame everywhere: nothing in bold
    s2 = _table_rows(md, "## Sequence: seq2")
    assert s2[0].startswith("| 1 | beta |")
    assert any(r.startswith("| — | delta (failed) |") for r in s2)
    ov = _table_rows(md, "## Overall")
    assert [r.split("|")[2].strip() for r in ov[:3]] == ["alpha", "beta", "gamma"]
    assert "## Failures" in md and "solver diverged \\| frame 12" in md
    assert "## Definitions" in md
    for name, info_ in METRICS.items():
        assert f"(`{name}`)" in md and info_.doc in md
    assert "Per actor:" in md
    for p in info["plots"]:
        assert f"](plots/{p.name})" in md


def test_plots_written_and_deterministic(built, tmp_path):
    root, info = built
    names = sorted(p.name for p in info["plots"])
    assert names == sorted(f"{s}_{k}.png" for s in ("seq1", "seq2") for k in ("frames", "markers", "views"))
    for p in info["plots"]:
        b = p.read_bytes()
        assert b.startswith(PNG_MAGIC) and b"Software" not in b and b"matplotlib" not in b.lower()
    # identical bytes on a rebuild
    again = build_leaderboard(root / "results", tmp_path / "out2")
    for a, b in zip(sorted(info["plots"]), sorted(again["plots"])):
        assert a.read_bytes() == b.read_bytes()
    assert plot_frames(pd.DataFrame(columns=["sequence", "tracker", "actor", "frame", "metric", "value"]), "seq1") is None


def test_plots_without_data_are_skipped(tmp_path):
    d = write_folder(tmp_path / "r")
    (d / "per_view.csv").unlink()
    (d / "per_marker.csv").write_text("sequence,tracker,actor,marker,metric,value\n")
    info = build_leaderboard(d, tmp_path / "o", title="Custom")
    assert sorted(p.name for p in info["plots"]) == ["seq1_frames.png", "seq2_frames.png"]
    assert (tmp_path / "o" / "leaderboard.md").read_text().startswith("# Custom\n")


def test_html_page_is_self_contained_with_embedded_plots(built):
    root, _ = built
    html = (root / "out" / "leaderboard.html").read_text()
    assert "<script" not in html.lower()
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", html, re.I)
    assert "http://" not in html and "https://" not in html
    assert "<link" not in html.lower() and "@import" not in html
    srcs = re.findall(r'<img[^>]+src="([^"]+)"', html)
    assert len(srcs) == 6
    for s in srcs:
        assert s.startswith("data:image/png;base64,")
        assert base64.b64decode(s.split(",", 1)[1]).startswith(PNG_MAGIC)
    assert html.count("<table") == 1 + 2 + 2 + 1  # overall, 2 sequences, 2 per-actor, failures
    assert "<td class=\"num best rank1\">" not in html  # rank cell is not a metric
    assert "12.5 ± 3.0" in html and "delta (failed)" in html


def test_build_is_atomic_leaves_no_temp_files(built):
    root, _ = built
    leftovers = [p for p in (root / "out").rglob("*") if p.name.startswith(".")]
    assert leftovers == []


# --- bad input ------------------------------------------------------------------------------

def test_missing_results_csv_names_file(tmp_path):
    (tmp_path / "r").mkdir()
    with pytest.raises(ValueError, match=r"results\.csv"):
        build_leaderboard(tmp_path / "r", tmp_path / "o")


def test_malformed_results_csv_names_file(tmp_path):
    d = tmp_path / "r"
    d.mkdir()
    (d / "results.csv").write_text("sequence,tracker,metric,value\ns,t,marker_mean_mm,1\n")
    with pytest.raises(ValueError, match=r"results\.csv.*missing column.*actor"):
        build_leaderboard(d, tmp_path / "o")
    (d / "results.csv").write_text("sequence,tracker,actor,metric,value,unit\ns,t,all,marker_mean_cm,1,cm\n")
    with pytest.raises(ValueError, match=r"results\.csv.*unknown metric.*marker_mean_cm"):
        build_leaderboard(d, tmp_path / "o")
    (d / "results.csv").write_text("sequence,tracker,actor,metric,value,unit\ns,t,all,marker_mean_mm,abc,mm\n")
    with pytest.raises(ValueError, match=r"results\.csv.*non-numeric"):
        build_leaderboard(d, tmp_path / "o")
    assert not (tmp_path / "o" / "leaderboard.md").exists()


def test_malformed_detail_table_names_file(tmp_path):
    d = write_folder(tmp_path / "r")
    (d / "per_frame.csv").write_text("sequence,tracker,value\n")
    with pytest.raises(ValueError, match=r"per_frame\.csv.*missing column"):
        build_leaderboard(d, tmp_path / "o")


def test_empty_failures_file_is_fine(tmp_path):
    d = write_folder(tmp_path / "r", failures=False)
    (d / "failures.csv").write_text("")
    info = build_leaderboard(d, tmp_path / "o")
    assert info["failures"] == 0
    assert "## Failures\n\nNone." in (tmp_path / "o" / "leaderboard.md").read_text()


# --- CI gate ----------------------------------------------------------------------------------

@pytest.fixture
def baseline(tmp_path):
    path = tmp_path / "baseline.json"
    write_baseline(small_results(), path, suite="Test suite")
    return path


def test_baseline_file_format_and_default_tolerances(baseline):
    b = json.loads(baseline.read_text())
    assert b["format"] == "mhhi-baseline" and b["version"] == 1 and b["suite"] == "Test suite"
    e = {(x["sequence"], x["tracker"], x["actor"], x["metric"]): x for x in b["entries"]}
    assert e[("seq1", "alpha", "all", "marker_mean_mm")]["tolerance"] == pytest.approx(1.0)  # 10 % of 10 mm
    assert e[("seq1", "alpha", "A", "marker_mean_mm")]["tolerance"] == pytest.approx(0.9)
    assert e[("seq2", "beta", "all", "marker_std_mm")]["tolerance"] == pytest.approx(0.5)  # floor 0.5 mm
    assert e[("seq1", "alpha", "all", "pck100")]["tolerance"] == pytest.approx(0.02)
    assert e[("seq1", "alpha", "all", "identity_swaps")]["tolerance"] == pytest.approx(1.0)
    assert not any(k[3] == "seconds_per_frame" for k in e)  # machine-dependent: not gated
    assert read_baseline(baseline) == b


def test_baseline_explicit_metrics_and_tolerances(tmp_path):
    p = tmp_path / "b.json"
    b = write_baseline(small_results(), p, tolerances={"seconds_per_frame": 0.1, "mpjpe_mm": 3.0},
                       metrics=["mpjpe_mm", "seconds_per_frame"])
    assert {x["metric"] for x in b["entries"]} == {"mpjpe_mm", "seconds_per_frame"}
    assert {x["tolerance"] for x in b["entries"]} == {0.1, 3.0}


def test_gate_passes_on_identical_results(baseline):
    rep = check(small_results(), baseline)
    assert rep.ok and not rep.regressions and not rep.improvements and not rep.missing
    assert rep.checked > 0
    assert rep.text().startswith("CI gate: PASSED")


def test_gate_fails_on_regression_with_readable_diff(baseline):
    df = small_results()
    m = (df["sequence"] == "seq1") & (df["tracker"] == "beta") & (df["actor"] == "all")
    df.loc[m & (df["metric"] == "marker_mean_mm"), "value"] = 15.0  # 12.5 -> 15.0, tolerance 1.25
    df.loc[m & (df["metric"] == "pck100"), "value"] = 0.96  # -0.01, within 0.02
    df.loc[m & (df["metric"] == "iou"), "value"] = 0.80  # -0.05, higher is better: regression
    rep = check(df, baseline)
    assert not rep.ok
    assert {(d.metric) for d in rep.regressions} == {"marker_mean_mm", "iou"}
    text = rep.text()
    assert text.startswith("CI gate: FAILED")
    assert ("seq1 / beta / all / marker_mean_mm: baseline 12.50 mm, now 15.00 mm "
            "(worse by 2.50 mm, tolerance 1.25 mm)") in text
    assert "seq1 / beta / all / iou: baseline 0.850, now 0.800 (worse by 0.050, tolerance 0.020)" in text
    assert "pck100" not in text


def test_gate_passes_but_reports_improvement(baseline):
    df = small_results()
    m = (df["sequence"] == "seq2") & (df["tracker"] == "gamma") & (df["actor"] == "all") & (df["metric"] == "mpjpe_mm")
    df.loc[m, "value"] = 40.0  # 55 -> 40, tolerance 5.5
    rep = check(df, baseline)
    assert rep.ok and len(rep.improvements) == 1 and not rep.regressions
    text = rep.text()
    assert "CI gate: PASSED" in text
    assert "seq2 / gamma / all / mpjpe_mm: baseline 55.00 mm, now 40.00 mm (better by 15.00 mm" in text
    assert "baseline can be raised" in text and "mhhi leaderboard baseline" in text


def test_gate_fails_on_a_missing_entry_and_lists_new_ones(baseline):
    df = small_results()
    df = df[~((df["sequence"] == "seq2") & (df["tracker"] == "alpha") & (df["metric"] == "iou"))]
    df = pd.concat([df, pd.DataFrame([_row("seq3", "alpha", "marker_mean_mm", 7.0)])], ignore_index=True)
    rep = check(df, baseline)
    assert not rep.ok and not rep.regressions
    assert [(e["sequence"], e["tracker"], e["metric"]) for e in rep.missing] == [("seq2", "alpha", "iou")]
    assert rep.new == [("seq3", "alpha", "all", "marker_mean_mm")]
    text = rep.text()
    assert "seq2 / alpha / all / iou: baseline 0.800, now no result" in text
    assert "seq3 / alpha / all / marker_mean_mm" in text


def test_gate_accepts_results_folder_and_rejects_bad_baseline(tmp_path, baseline):
    d = write_folder(tmp_path / "r")
    assert check(d, baseline).ok
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(ValueError, match=r"bad\.json"):
        check(d, bad)
    with pytest.raises(ValueError, match=r"nope\.json"):
        check(d, tmp_path / "nope.json")


# --- real browser ---------------------------------------------------------------------------

def _chromium():
    for name in ("chromium", "chromium-browser"):
        p = shutil.which(name)
        if p:
            return p
    pytest.skip("chromium not installed: make test installs it as root on Debian")


def _browser(exe, *args, timeout=60):
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
           "--no-first-run", "--no-default-browser-check", "--hide-scrollbars", *args]
    return subprocess.run(cmd, capture_output=True, timeout=timeout)


@pytest.mark.slow  # a real headless-browser render
def test_html_renders_in_headless_chromium(built, tmp_path):
    from matplotlib.image import imread

    exe = _chromium()
    root, _ = built
    page = (root / "out" / "leaderboard.html").resolve()
    shot = tmp_path / "shot.png"
    r = _browser(exe, f"--screenshot={shot}", "--window-size=1200,2000", f"--user-data-dir={tmp_path / 'p1'}",
                 page.as_uri())
    assert shot.is_file() and shot.stat().st_size > 0, r.stderr.decode(errors="replace")[-2000:]
    img = imread(shot)[..., :3]
    assert img.shape[:2] == (2000, 1200)
    q = np.round(img.reshape(-1, 3) * 255).astype(np.uint8)
    colours = np.unique(q // 16, axis=0)
    assert len(colours) >= 8, "screenshot has almost no distinct colours: blank page?"
    non_white = float(np.mean(np.any(q < 235, axis=1)))
    assert non_white > 0.05, f"screenshot is {non_white:.1%} non-white: blank page?"
    r = _browser(exe, "--dump-dom", f"--user-data-dir={tmp_path / 'p2'}", page.as_uri())
    dom = r.stdout.decode(errors="replace")
    assert dom.count("<table") == 6, r.stderr.decode(errors="replace")[-2000:]
    assert "Sequence: seq1" in dom and ">alpha<" in dom and "data:image/png;base64," in dom


def test_build_ranks_by_the_suites_rank_by_metric(tmp_path):
    """A suite's ``rank_by`` (here IoU, higher is better) orders the page; ``primary`` given
    to the build overrides it; an unknown metric is one error naming it."""
    d = write_folder(tmp_path / "r")
    (d / "suite.json").write_text(json.dumps({"name": "Seg", "rank_by": "iou"}))
    info = build_leaderboard(d, tmp_path / "o")
    assert info["rank_by"] == "iou"
    md = (tmp_path / "o" / "leaderboard.md").read_text()
    overall_table = md.split("## Overall")[1].split("##")[0]
    rows = [r for r in overall_table.splitlines() if r.startswith("| ") and r[2].isdigit()]
    # iou: beta 0.85/0.88 beats alpha 0.81/0.80 on both sequences; gamma has none
    assert "beta" in rows[0] and "alpha" in rows[1] and "gamma" in rows[2]
    assert build_leaderboard(d, tmp_path / "o2", primary="marker_mean_mm")["rank_by"] == "marker_mean_mm"
    with pytest.raises(ValueError, match="nope"):
        build_leaderboard(d, tmp_path / "o3", primary="nope")


def test_tracker_colours_stay_distinct_beyond_ten_trackers():
    from mhhi.leaderboards.plots import tracker_colors

    names = [f"t{i:02d}" for i in range(24)]
    c = tracker_colors(names)
    assert len(set(c.values())) == 24
    assert tracker_colors(names[:3]) == {n: c[n] for n in names[:3]}  # by sorted name, stable


def test_frames_plot_goes_logarithmic_only_when_a_baseline_dwarfs_the_trackers():
    trackers = [10.0, 12.0, 15.0, 9.0]       # mm: a linear axis shows them
    assert frames_yscale(trackers) == "linear"
    assert frames_yscale(trackers + [0.0, 0.0, 150.0]) == "linear"  # an oracle's zeros, one outlier under 20x
    assert frames_yscale(trackers + [3000.0]) == "symlog"          # a frozen baseline metres off
    assert frames_yscale([0.0, 0.0, np.nan]) == "linear"


def test_surface_error_per_body_part_section_means_per_tracker_and_group(tmp_path):
    """per_part.csv rows (surface_mm): the page's per-part table holds, per tracker and group,
    the mean over the group's sequences and actors, by hand: alpha's pelvis in group g1 is the
    mean of 10 and 14 (actors A and B of seq1) = 12.0 mm."""
    from mhhi.skeleton import PARTS

    d = write_folder(tmp_path / "results")
    rows = []
    for s in ("seq1", "seq2"):
        for t, base in (("alpha", 10.0), ("beta", 20.0)):
            for a, extra in (("A", 0.0), ("B", 4.0)):
                for i, p in enumerate(PARTS):
                    rows.append((s, t, a, p, "surface_mm", base + extra + i + (100.0 if s == "seq2" else 0.0)))
    pd.DataFrame(rows, columns=["sequence", "tracker", "actor", "part", "metric", "value"]).to_csv(d / "per_part.csv", index=False)
    (d / "suite.json").write_text(json.dumps({"name": "Test suite", "sequences": [
        {"name": "seq1", "group": "g1"}, {"name": "seq2", "group": "g2"}]}))
    md = build_leaderboard(d, tmp_path / "out")["markdown"].read_text()
    assert "## Surface error per body part" in md
    section = md.split("## Surface error per body part")[1].split("\n## ")[0]
    line = next(l for l in section.splitlines() if l.startswith("| alpha | g1 |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[2] == "12.0" and cells[3] == "13.0"  # pelvis, then the next part: +1 mm
    line = next(l for l in section.splitlines() if l.startswith("| beta | g2 |"))
    assert [c.strip() for c in line.strip("|").split("|")][2] == "122.0"


# --- interaction metrics: the "Interaction" tables and names with '@' ---------------------------

def interaction_results():
    """small_results plus the interaction metrics (names with '@' among them) on seq1 for alpha
    and beta; gamma has none."""
    rows = [r for r in small_results().to_dict("records")]
    spec = {"alpha": dict(contact_f1=0.8, contact_distance_mm=12.0, pair_pa_mpjpe_mm=20.0, idf1=1.0, hota_assa=0.9,
                          penetration_max_mm=15.0, gt_penetration_max_mm=4.0, iou_band=0.7),
            "beta": dict(contact_f1=0.6, contact_distance_mm=30.0, pair_pa_mpjpe_mm=25.0, idf1=0.7, hota_assa=0.5,
                         penetration_max_mm=9.0, gt_penetration_max_mm=4.0, iou_band=0.75)}
    for t, ms in spec.items():
        ms["marker_mean_mm@contact"] = 11.0 if t == "alpha" else 14.0
        ms["mpjpe_mm@contact"] = 31.0 if t == "alpha" else 29.0
        for m, v in ms.items():
            rows.append(_row("seq1", t, m, v))
        rows.append(_row("seq1", t, "mpjpe_mm@contact", 30.0, "A"))
    return pd.DataFrame(rows)


def test_interaction_tables_show_contact_identity_and_penetration_beside_the_ground_truths(tmp_path):
    res_dir = write_folder(tmp_path / "results", interaction_results())
    info = build_leaderboard(res_dir, tmp_path / "out")
    md = info["markdown"].read_text()
    html = info["html"].read_text()
    assert "## Interaction" in md and 'id="interaction"' in html
    seq1 = md.split("## Sequence: seq1", 1)[1].split("## Sequence: seq2", 1)[0]
    assert "Interaction:" in seq1 and "Interaction:" not in md.split("## Sequence: seq2", 1)[1]  # seq2 has none
    table = [line for line in seq1.split("Interaction:", 1)[1].splitlines() if line.startswith("|")]
    head = [h.strip() for h in table[0].strip("|").split("|")]
    assert head[:3] == ["Tracker", "Contact F1 ↑", "Contact point error (mm) ↓"]
    assert "Marker mean @contact (mm) ↓" in head and "IDF1 ↑" in head and "Band IoU ↑" in head
    # the estimate's penetration right beside the ground truth's
    assert head.index("GT penetration max (mm) ↓") == head.index("Penetration max (mm) ↓") + 1
    rows = {r.split("|")[1].strip(): r for r in table[2:]}
    assert set(rows) == {"alpha", "beta", "gamma"}
    assert "**0.8000**" in rows["alpha"] and "**30.0**" not in rows["beta"]  # best F1 in bold; worst distance not
    assert "| 4.0 |" in rows["alpha"] and "**4.0**" not in md  # equal ground truth: nothing stands out
    # '@' names reach the definitions, and the HTML escapes nothing away
    assert "(`marker_mean_mm@contact`)" in md and "<code>mpjpe_mm@contact</code>" in html
    assert "Marker mean @contact (mm) ↓" in html
    # results without the interaction metrics get no interaction table (pages as before)
    plain = build_leaderboard(write_folder(tmp_path / "plain"), tmp_path / "plain_out")["markdown"].read_text()
    assert "Interaction" not in plain


def test_plot_file_names_are_safe_for_metric_names_with_an_at():
    from mhhi.leaderboards.plots import plot_filename, safe_name

    assert safe_name("mpjpe_mm@contact") == "mpjpe_mm_contact"
    assert safe_name("marker_mean_mm") == "marker_mean_mm"  # unchanged for the existing names
    assert plot_filename("seq 1/a", "frames@contact") == "seq_1_a_frames_contact.png"
    assert plot_filename("seq1", "frames") == "seq1_frames.png"


def test_gate_baselines_and_checks_metric_names_with_an_at(tmp_path):
    df = interaction_results()
    p = tmp_path / "b.json"
    b = write_baseline(df, p, metrics=["mpjpe_mm@contact", "contact_f1"])
    keys = {(e["tracker"], e["actor"], e["metric"]) for e in b["entries"]}
    assert ("alpha", "all", "mpjpe_mm@contact") in keys and ("alpha", "A", "mpjpe_mm@contact") in keys
    assert read_baseline(p) == b
    assert check(df, p).ok
    worse = df.copy()
    sel = (worse["tracker"] == "alpha") & (worse["metric"] == "mpjpe_mm@contact") & (worse["actor"] == "all")
    worse.loc[sel, "value"] += 10.0
    rep = check(worse, p)
    assert not rep.ok and "seq1 / alpha / all / mpjpe_mm@contact: baseline 31.00 mm, now 41.00 mm" in rep.text()
    res_dir = write_folder(tmp_path / "res", worse)
    r = subprocess.run([sys.executable, "-m", "mhhi", "leaderboard", "check", str(res_dir), "--baseline", str(p)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "mpjpe_mm@contact" in r.stdout
