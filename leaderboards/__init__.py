"""Leaderboards: rank trackers, render Markdown / HTML pages with plots, gate CI on a baseline.

Entry points: :func:`build_leaderboard` (results folder -> ``leaderboard.md``,
``leaderboard.html``, ``plots/``), :func:`rank` / :func:`overall`, and the CI gate
:func:`write_baseline` / :func:`check`.
"""
from .build import build_leaderboard
from .gate import GateReport, check, read_baseline, write_baseline
from .rank import KEY_METRICS, overall, rank
from .results import ResultsFolder, load_results_folder, read_results_csv, validate_results

__all__ = [
    "build_leaderboard",
    "rank",
    "overall",
    "KEY_METRICS",
    "write_baseline",
    "read_baseline",
    "check",
    "GateReport",
    "ResultsFolder",
    "load_results_folder",
    "read_results_csv",
    "validate_results",
]
