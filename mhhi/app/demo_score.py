"""The scoring part of ``make demo``: the baseline trackers on the demo's sequence, a results
table and the leaderboard page (``score_demo``)."""
from __future__ import annotations

from pathlib import Path

#: The trackers the demo scores (suite labels -> registry entries): the baselines and the
#: reference tracker.
DEMO_TRACKERS = [
    {"name": "oracle"},
    {"name": "frozen"},
    {"name": "noisy-oracle-2deg", "tracker": "noisy-oracle", "params": {"sigma_deg": 2.0, "sigma_mm": 10.0, "seed": 1}},
    {"name": "noisy-oracle-5deg", "tracker": "noisy-oracle", "params": {"sigma_deg": 5.0, "sigma_mm": 20.0, "seed": 1}},
    {"name": "liu2011"},
]


def score_demo(out: str | Path, sequence: str | Path, extra_trackers: list[dict] | None = None) -> dict:
    """Run :data:`DEMO_TRACKERS` (plus ``extra_trackers``) on ``sequence`` into ``out/bench``
    and build ``out/leaderboard``. Returns paths (results, leaderboard page, each run's
    last-frame overlay by tracker), the overall ranking and the failed jobs."""
    from mhhi.benchmark.runner import run_suite
    from mhhi.benchmark.suite import parse_suite

    from mhhi.leaderboards.build import build_leaderboard
    from mhhi.leaderboards.rank import overall

    out = Path(out)
    seq_name = Path(sequence).name if Path(sequence).name != "sequence" else "demo"
    suite = parse_suite({"name": "demo", "description": "baseline trackers on the demo sequence",
                         "sequences": [{"name": seq_name, "path": str(Path(sequence).resolve())}],
                         "trackers": DEMO_TRACKERS + list(extra_trackers or [])})
    res = run_suite(suite, out / "bench", workers=1)
    info = build_leaderboard(out / "bench", out / "leaderboard", title="mhhi demo: the baselines and liu2011 on the demo sequence")
    overlays = {t.name: p for t in suite.trackers
                if (p := out / "bench" / "jobs" / seq_name / t.name / "run" / "overlays" / "last_frame.png").is_file()}
    return {"results": out / "bench" / "results.csv", "html": info["html"], "markdown": info["markdown"],
            "ranking": overall(res.results), "failures": res.failures, "overlays": overlays}
