"""Reading a benchmark *results folder* and formatting its numbers.

A results folder (written by the benchmark runner) holds:

- ``results.csv``: ``sequence, tracker, actor, metric, value, unit``; one row per
  (sequence, tracker, actor, metric). ``actor`` is an actor name or ``"all"``
  (:data:`mhhi.metrics.registry.PAIR`: pooled over actors, or a pair-level metric). Metric
  names are keys of :data:`mhhi.metrics.registry.METRICS`. Required.
- ``per_frame.csv``: ``sequence, tracker, actor, frame, metric, value`` (optional).
- ``per_marker.csv``: ``sequence, tracker, actor, marker, metric, value`` (optional).
- ``per_view.csv``: ``sequence, tracker, actor, view, metric, value`` (optional).
- ``per_part.csv``: ``sequence, tracker, actor, part, metric, value`` (optional).
- ``failures.csv``: ``sequence, tracker, error`` (optional, may be empty).
- ``suite.json``: the suite config; its ``name`` is the default title (optional).

Every problem with a file raises ``ValueError`` whose message starts with the file's path.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mhhi.metrics.registry import METRICS, PAIR

__all__ = [
    "ground_truth_readers",
    "RESULTS_COLUMNS",
    "ResultsFolder",
    "load_results_folder",
    "read_results_csv",
    "validate_results",
    "format_value",
    "metric_value",
    "DASH",
]

DASH = "—"
RESULTS_COLUMNS = ["sequence", "tracker", "actor", "metric", "value", "unit"]
_DETAIL_COLUMNS = {
    "per_frame.csv": ["sequence", "tracker", "actor", "frame", "metric", "value"],
    "per_marker.csv": ["sequence", "tracker", "actor", "marker", "metric", "value"],
    "per_view.csv": ["sequence", "tracker", "actor", "view", "metric", "value"],
    "per_part.csv": ["sequence", "tracker", "actor", "part", "metric", "value"],
}
_FAILURE_COLUMNS = ["sequence", "tracker", "error"]
_KEY = ["sequence", "tracker", "actor", "metric"]


@dataclass
class ResultsFolder:
    """Everything in one results folder; optional tables are empty frames when absent."""

    path: Path | None
    results: pd.DataFrame
    per_frame: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=_DETAIL_COLUMNS["per_frame.csv"]))
    per_marker: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=_DETAIL_COLUMNS["per_marker.csv"]))
    per_view: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=_DETAIL_COLUMNS["per_view.csv"]))
    per_part: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=_DETAIL_COLUMNS["per_part.csv"]))
    failures: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=_FAILURE_COLUMNS))
    suite: dict[str, Any] = field(default_factory=dict)
    #: labels of the trackers whose runs were given the ground truth (``run.json``
    #: ``uses_ground_truth``: baselines such as ``oracle``, not trackers), from ``jobs/``
    ground_truth_readers: list[str] = field(default_factory=list)


def _read_csv(path: Path, columns: list[str], *, text_columns: list[str]) -> pd.DataFrame:
    try:
        df = pd.read_csv(path, dtype={c: str for c in text_columns}, keep_default_na=False, na_values=[""])
    except pd.errors.EmptyDataError:
        return pd.DataFrame(columns=columns)
    except (pd.errors.ParserError, UnicodeDecodeError, OSError) as e:
        raise ValueError(f"{path}: cannot be read as CSV: {e}") from None
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}; expected {', '.join(columns)}")
    df = df[columns + [c for c in df.columns if c not in columns]].copy()
    for c in text_columns:
        if c in df.columns:
            bad = df[c].isna()
            if bad.any():
                raise ValueError(f"{path}: empty {c!r} in row(s) {_rows(bad)}")
            df[c] = df[c].astype(str).str.strip()
    if "value" in df.columns:
        num = pd.to_numeric(df["value"], errors="coerce")
        bad = num.isna() & df["value"].notna() & ~df["value"].astype(str).str.strip().str.lower().isin(["nan", ""])
        if bad.any():
            raise ValueError(f"{path}: non-numeric 'value' in row(s) {_rows(bad)}")
        df["value"] = num.astype(float)
    return df


def _rows(mask: pd.Series) -> str:
    # CSV line numbers: header is line 1
    idx = [int(i) + 2 for i in np.flatnonzero(mask.to_numpy())]
    more = f" (+{len(idx) - 5} more)" if len(idx) > 5 else ""
    return ", ".join(f"line {i}" for i in idx[:5]) + more


def validate_results(df: pd.DataFrame, source: str = "results.csv") -> pd.DataFrame:
    """Check a results table (columns, metric names, units, duplicates); return a clean copy.

    ``source`` names the file in error messages."""
    missing = [c for c in RESULTS_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{source}: missing column(s) {', '.join(missing)}; expected {', '.join(RESULTS_COLUMNS)}")
    df = df.reset_index(drop=True).copy()
    for c in ("sequence", "tracker", "actor", "metric"):
        if df[c].isna().any():
            raise ValueError(f"{source}: empty {c!r} in row(s) {_rows(df[c].isna())}")
        df[c] = df[c].astype(str).str.strip()
    unknown = sorted(set(df["metric"]) - set(METRICS))
    if unknown:
        raise ValueError(f"{source}: unknown metric name(s) {', '.join(map(repr, unknown))}; valid: {', '.join(METRICS)}")
    df["value"] = pd.to_numeric(df["value"], errors="coerce").astype(float)
    units = df["unit"].fillna("").astype(str).str.strip()
    expected = df["metric"].map(lambda m: METRICS[m].unit)
    bad = (units != expected) & (units != "")
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise ValueError(
            f"{source}: unit {units.iloc[i]!r} for metric {df['metric'].iloc[i]!r} (row {_rows(bad)}), expected {expected.iloc[i]!r}"
        )
    df["unit"] = expected
    dup = df.duplicated(_KEY, keep=False)
    if dup.any():
        r = df[dup].iloc[0]
        raise ValueError(
            f"{source}: duplicate rows for (sequence, tracker, actor, metric) = "
            f"({r['sequence']}, {r['tracker']}, {r['actor']}, {r['metric']}) at {_rows(dup)}"
        )
    return df


def read_results_csv(path: str | os.PathLike) -> pd.DataFrame:
    """Read and validate ``results.csv`` (ValueError naming the file on any problem)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: results.csv not found")
    df = _read_csv(path, RESULTS_COLUMNS, text_columns=["sequence", "tracker", "actor", "metric", "unit"])
    return validate_results(df, str(path))


def load_results_folder(results_dir: str | os.PathLike) -> ResultsFolder:
    """Read a results folder (see the module docstring)."""
    d = Path(results_dir)
    if not d.is_dir():
        raise ValueError(f"{d}: results folder not found")
    folder = ResultsFolder(path=d, results=read_results_csv(d / "results.csv"))
    folder.ground_truth_readers = ground_truth_readers(d)
    for name, cols in _DETAIL_COLUMNS.items():
        p = d / name
        if p.is_file():
            text = ["sequence", "tracker", "actor", "metric"] + [c for c in ("marker", "view", "part") if c in cols]
            df = _read_csv(p, cols, text_columns=text)
            if "frame" in df.columns and len(df):
                fr = pd.to_numeric(df["frame"], errors="coerce")
                if fr.isna().any():
                    raise ValueError(f"{p}: non-numeric 'frame' in row(s) {_rows(fr.isna())}")
                df["frame"] = fr
            setattr(folder, name[:-4], df)
    p = d / "failures.csv"
    if p.is_file():
        df = _read_csv(p, _FAILURE_COLUMNS, text_columns=["sequence", "tracker"])
        df["error"] = df["error"].fillna("").astype(str)
        folder.failures = df
    p = d / "suite.json"
    if p.is_file():
        try:
            suite = json.loads(p.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as e:
            raise ValueError(f"{p}: not valid JSON: {e}") from None
        if not isinstance(suite, dict):
            raise ValueError(f"{p}: expected a JSON object, got {type(suite).__name__}")
        folder.suite = suite
    return folder


def metric_value(results: pd.DataFrame, sequence: str, tracker: str, metric: str, actor: str = PAIR) -> float:
    """One number from a results table, NaN when absent."""
    m = (
        (results["sequence"] == sequence)
        & (results["tracker"] == tracker)
        & (results["actor"] == actor)
        & (results["metric"] == metric)
    )
    v = results.loc[m, "value"]
    return float(v.iloc[0]) if len(v) else math.nan


def _finite(v: Any) -> bool:
    try:
        return v is not None and math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


def format_value(metric_or_unit: str, value: Any, *, with_unit: bool = False) -> str:
    """Format ``value`` for a leaderboard cell: mm with 1 decimal, fractions with 4 (the
    segmentation ablations differ in the 4th decimal of the IoU),
    frames as integers (1 decimal when averaged), seconds with 3 significant digits;
    ``—`` when absent. ``metric_or_unit`` is a metric name or a unit."""
    unit = METRICS[metric_or_unit].unit if metric_or_unit in METRICS else metric_or_unit
    if not _finite(value):
        return DASH
    v = float(value)
    if unit == "mm":
        s = f"{v:.1f}"
    elif unit == "fraction":
        s = f"{v:.4f}"
    elif unit == "frames":
        s = f"{v:.0f}" if abs(v - round(v)) < 1e-9 else f"{v:.1f}"
    elif unit == "s":
        s = f"{v:.3g}"
    else:
        s = f"{v:.4g}"
    if with_unit and unit != "fraction":
        s += f" {unit}"
    return s


def ground_truth_readers(folder: str | os.PathLike) -> list[str]:
    """Labels of the trackers of a results folder whose runs were given the ground truth: a
    ``jobs/<sequence>/<label>/run/run.json`` with ``uses_ground_truth`` true (or, from a driver of
    before the key, ``extra.uses_ground_truth``). Sorted; empty without ``jobs/``."""
    out: set[str] = set()
    for p in sorted(Path(folder).glob("jobs/*/*/run/run.json")):
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        flag = d.get("uses_ground_truth")
        if flag is None and isinstance(d.get("extra"), dict):
            flag = d["extra"].get("uses_ground_truth")
        if flag is True:
            out.add(p.parent.parent.name)
    return sorted(out)
