"""The CI gate: compare a results table with a stored baseline.

Baseline file (JSON, written by :func:`write_baseline`, rewritten by
``mhhi leaderboard baseline``)::

    {
      "format": "mhhi-baseline",
      "version": 1,
      "suite": "<suite name or null>",
      "entries": [
        {"sequence": "seq01", "tracker": "tracker_a", "actor": "all",
         "metric": "marker_mean_mm", "value": 23.41, "tolerance": 2.341},
        ...
      ]
    }

``tolerance`` is absolute, in the metric's unit (:data:`mhhi.metrics.registry.METRICS`). A result
is a *regression* when it is worse than the baseline value by more than the tolerance (in the
metric's direction: higher is worse for errors, lower is worse for PCK / IoU / ...), an
*improvement* when it is better by more than the tolerance (the gate passes; the baseline can
be tightened). The gate fails on any regression and on any *missing* entry (a baseline entry
with no finite result: the tracker failed or the metric disappeared). Results not in the
baseline are *new* (informational). A baseline that gates nothing (no entries), or none of the
results' (sequence, tracker) pairs, fails too (``GateReport.reason``): it would check nothing.

Default tolerances (``write_baseline``), per unit:

- ``mm``: ``max(0.5 mm, default_relative * |value|)`` (default_relative = 10 %)
- ``fraction``: 0.02
- ``frames``: 1
- ``s``: ``max(0.05 s, 50 % of value)`` -- but ``seconds_per_frame`` is machine-dependent and
  is only gated when listed in ``metrics`` or ``tolerances`` explicitly.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from mhhi.metrics.registry import METRICS, metric_info
from mhhi.atomic import atomic_write_text

from .results import load_results_folder, read_results_csv, validate_results

__all__ = ["BASELINE_FORMAT", "BASELINE_VERSION", "UNGATED_BY_DEFAULT", "GateDelta", "GateReport",
           "default_tolerance", "write_baseline", "read_baseline", "check"]

BASELINE_FORMAT = "mhhi-baseline"
BASELINE_VERSION = 1
#: Metrics left out of a baseline unless listed explicitly (they depend on the machine).
UNGATED_BY_DEFAULT = frozenset({"seconds_per_frame"})
_KEY = ("sequence", "tracker", "actor", "metric")
_EPS = 1e-9


def default_tolerance(metric: str, value: float, default_relative: float = 0.10) -> float:
    unit = metric_info(metric).unit
    if unit == "mm":
        return max(0.5, default_relative * abs(value))
    if unit == "fraction":
        return 0.02
    if unit == "frames":
        return 1.0
    if unit == "s":
        return max(0.05, 0.5 * abs(value))
    return max(1e-6, default_relative * abs(value))


def _as_results(results, suite: str | None = None) -> tuple[pd.DataFrame, str | None]:
    """A DataFrame, a results folder or a results.csv path -> (validated table, suite name)."""
    if isinstance(results, pd.DataFrame):
        return validate_results(results, "results table"), suite
    p = Path(results)
    if p.is_dir():
        f = load_results_folder(p)
        return f.results, suite or f.suite.get("name")
    return read_results_csv(p), suite


def write_baseline(
    results,
    path: str | os.PathLike,
    tolerances: dict[str, float] | None = None,
    metrics=None,
    default_relative: float = 0.10,
    *,
    suite: str | None = None,
) -> dict:
    """Write a baseline of ``results`` (DataFrame, results folder or results.csv) to ``path``.

    ``metrics``: the metrics to gate (default: every metric of the table except
    :data:`UNGATED_BY_DEFAULT`); ``tolerances``: metric -> absolute tolerance, overriding the
    defaults (listing a metric here also gates it). Rows with NaN values are left out.
    Returns the baseline dict."""
    df, suite = _as_results(results, suite)
    tolerances = dict(tolerances or {})
    for m in tolerances:
        metric_info(m)
        if not (math.isfinite(tolerances[m]) and tolerances[m] >= 0):
            raise ValueError(f"tolerance for {m!r} must be a finite number >= 0, got {tolerances[m]!r}")
    if metrics is None:
        gated = {m for m in set(df["metric"]) if m not in UNGATED_BY_DEFAULT} | set(tolerances)
    else:
        gated = set(metrics)
        for m in gated:
            metric_info(m)
    order = {m: i for i, m in enumerate(METRICS)}
    rows = df[df["metric"].isin(gated) & df["value"].map(lambda v: math.isfinite(v))]
    rows = rows.assign(_o=rows["metric"].map(order)).sort_values(["sequence", "tracker", "actor", "_o"], kind="mergesort")
    entries = []
    for r in rows.itertuples(index=False):
        v = float(r.value)
        tol = tolerances[r.metric] if r.metric in tolerances else default_tolerance(r.metric, v, default_relative)
        entries.append({"sequence": r.sequence, "tracker": r.tracker, "actor": r.actor, "metric": r.metric,
                        "value": v, "tolerance": float(round(tol, 12))})
    baseline = {"format": BASELINE_FORMAT, "version": BASELINE_VERSION, "suite": suite, "entries": entries}
    atomic_write_text(path, json.dumps(baseline, indent=2, ensure_ascii=False) + "\n")
    return baseline


def read_baseline(path: str | os.PathLike) -> dict:
    """Read and check a baseline file (ValueError naming the file on any problem)."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: baseline file not found (write one with `mhhi leaderboard baseline`)")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"{p}: not valid JSON: {e}") from None
    return _check_baseline(data, str(p))


def _check_baseline(data, source: str) -> dict:
    if not isinstance(data, dict) or data.get("format") != BASELINE_FORMAT:
        raise ValueError(f"{source}: not a baseline (expected \"format\": \"{BASELINE_FORMAT}\")")
    if data.get("version") != BASELINE_VERSION:
        raise ValueError(f"{source}: unsupported baseline version {data.get('version')!r} (this code reads {BASELINE_VERSION})")
    entries = data.get("entries")
    if not isinstance(entries, list):
        raise ValueError(f"{source}: \"entries\" must be a list")
    seen = set()
    for i, e in enumerate(entries):
        if not isinstance(e, dict):
            raise ValueError(f"{source}: entry {i} is not an object")
        miss = [k for k in (*_KEY, "value", "tolerance") if k not in e]
        if miss:
            raise ValueError(f"{source}: entry {i} lacks {', '.join(miss)}")
        if e["metric"] not in METRICS:
            raise ValueError(f"{source}: entry {i}: unknown metric {e['metric']!r}")
        for k in ("value", "tolerance"):
            if not isinstance(e[k], (int, float)) or isinstance(e[k], bool) or not math.isfinite(e[k]):
                raise ValueError(f"{source}: entry {i}: {k} must be a finite number, got {e[k]!r}")
        if e["tolerance"] < 0:
            raise ValueError(f"{source}: entry {i}: negative tolerance")
        key = tuple(str(e[k]) for k in _KEY)
        if key in seen:
            raise ValueError(f"{source}: entry {i}: duplicate {' / '.join(key)}")
        seen.add(key)
    return data


def _fmt(metric: str, v: float) -> str:
    unit = METRICS[metric].unit
    if unit == "mm":
        return f"{v:.2f} mm"
    if unit == "fraction":
        return f"{v:.3f}"
    if unit == "frames":
        return f"{v:g} frame" + ("" if abs(v) == 1 else "s")
    if unit == "s":
        return f"{v:.4g} s"
    return f"{v:g}"


@dataclass(frozen=True)
class GateDelta:
    """One baseline entry compared with its result. ``delta`` > 0 means worse."""

    sequence: str
    tracker: str
    actor: str
    metric: str
    baseline: float
    value: float
    tolerance: float

    @property
    def delta(self) -> float:
        d = self.value - self.baseline
        return -d if METRICS[self.metric].higher_is_better else d

    def where(self) -> str:
        return f"{self.sequence} / {self.tracker} / {self.actor} / {self.metric}"

    def line(self) -> str:
        m = self.metric
        word = "worse" if self.delta > 0 else "better"
        return (f"{self.where()}: baseline {_fmt(m, self.baseline)}, now {_fmt(m, self.value)} "
                f"({word} by {_fmt(m, abs(self.delta))}, tolerance {_fmt(m, self.tolerance)})")


@dataclass
class GateReport:
    """Outcome of :func:`check`. ``ok`` is False on any regression or missing entry."""

    ok: bool
    regressions: list[GateDelta] = field(default_factory=list)
    improvements: list[GateDelta] = field(default_factory=list)
    missing: list[dict] = field(default_factory=list)
    new: list[tuple[str, str, str, str]] = field(default_factory=list)
    checked: int = 0
    notes: list[str] = field(default_factory=list)
    #: why the gate failed without comparing anything (empty baseline, no shared pairs); "" otherwise
    reason: str = ""

    def text(self) -> str:
        n_bad = len(self.regressions) + len(self.missing)
        head = "CI gate: PASSED" if self.ok else "CI gate: FAILED"
        out = [f"{head} ({self.checked} baseline entries: {len(self.regressions)} regression(s), "
               f"{len(self.missing)} missing, {len(self.improvements)} improvement(s), {len(self.new)} new)"]
        out += [f"note: {n}" for n in self.notes]
        if self.reason:
            return "\n".join([*out, "", self.reason]) + "\n"
        if self.regressions:
            out += ["", "Regressions (worse than baseline beyond tolerance):"]
            out += [f"  {d.line()}" for d in self.regressions]
        if self.missing:
            out += ["", "Missing (in the baseline, no result now -- tracker failed or metric not produced):"]
            out += [f"  {e['sequence']} / {e['tracker']} / {e['actor']} / {e['metric']}: baseline "
                    f"{_fmt(e['metric'], float(e['value']))}, now no result" for e in self.missing]
        if self.improvements:
            out += ["", "Improvements beyond tolerance (the baseline can be raised: `mhhi leaderboard baseline` rewrites it):"]
            out += [f"  {d.line()}" for d in self.improvements]
        if self.new:
            out += ["", "New results not in the baseline (not gated):"]
            out += [f"  {' / '.join(k)}" for k in self.new]
        if self.ok and n_bad == 0 and not self.improvements:
            out += ["", "All gated numbers are within tolerance of the baseline."]
        return "\n".join(out) + "\n"


def _pairs_text(pairs) -> str:
    pairs = sorted(pairs)
    s = ", ".join(f"{a} / {b}" for a, b in pairs[:4])
    return s + (f" and {len(pairs) - 4} more" if len(pairs) > 4 else "")


def check(results, baseline, *, suite: str | None = None, gated_metrics_only: bool = False) -> GateReport:
    """Compare ``results`` (DataFrame, results folder or results.csv) with ``baseline``
    (a baseline dict or the path of a baseline file). Fails (``reason``) when the baseline has
    no entries or gates none of the results' (sequence, tracker) pairs. ``gated_metrics_only``:
    results of metrics the baseline does not gate are not listed as new."""
    df, suite = _as_results(results, suite)
    base = _check_baseline(baseline, "baseline") if isinstance(baseline, dict) else read_baseline(baseline)
    if gated_metrics_only:
        res_pairs = set(zip(df["sequence"], df["tracker"]))
        df = df[df["metric"].isin({e["metric"] for e in base["entries"]})].reset_index(drop=True)
    else:
        res_pairs = None
    values = {tuple(k): float(v) for k, v in zip(df[list(_KEY)].itertuples(index=False, name=None), df["value"])}
    report = GateReport(ok=True)
    if suite and base.get("suite") and suite != base["suite"]:
        report.notes.append(f"baseline is for suite {base['suite']!r}, results are for {suite!r}")
    in_base = set()
    for e in base["entries"]:
        key = tuple(str(e[k]) for k in _KEY)
        in_base.add(key)
        report.checked += 1
        v = values.get(key, math.nan)
        if not math.isfinite(v):
            report.missing.append(dict(e))
            continue
        d = GateDelta(*key, baseline=float(e["value"]), value=v, tolerance=float(e["tolerance"]))
        if d.delta > d.tolerance + _EPS:
            report.regressions.append(d)
        elif -d.delta > d.tolerance + _EPS:
            report.improvements.append(d)
    gated_metrics = {e["metric"] for e in base["entries"]}
    report.new = sorted(k for k, v in values.items()
                        if k not in in_base and math.isfinite(v) and (k[3] in gated_metrics or k[3] not in UNGATED_BY_DEFAULT))
    report.ok = not report.regressions and not report.missing
    if res_pairs is None:
        res_pairs = set(zip(df["sequence"], df["tracker"]))
    base_pairs = {(str(e["sequence"]), str(e["tracker"])) for e in base["entries"]}
    if not base["entries"]:
        report.reason = ("The baseline gates nothing (no entries), so it cannot catch a regression; write one from "
                         "trusted results with `mhhi leaderboard baseline RESULTS --baseline FILE`.")
    elif res_pairs and not (res_pairs & base_pairs):
        report.reason = (f"The baseline gates none of the results' (sequence, tracker) pairs: it gates "
                         f"{_pairs_text(base_pairs)}; the results have {_pairs_text(res_pairs)}. Wrong baseline "
                         "or results folder? (`mhhi leaderboard baseline` rewrites the baseline.)")
    if report.reason:
        report.ok = False
    return report
