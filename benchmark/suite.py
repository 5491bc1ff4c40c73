"""Benchmark suites: which sequences, which trackers (with parameters).

A suite is a small TOML (or JSON) file::

    name = "ci"
    description = "tiny sequences scored in make test"
    rank_by = "marker_mean_mm"              # optional: the leaderboard's ranking metric (default)
    reference = "oracle"                    # optional: a tracker of the suite; the leaderboard adds
                                            # paired per-frame differences of the others against it
    paired = ["marker_mean_mm"]             # optional: the metrics of those sections (default: rank_by)

    [[sequences]]
    name = "tiny-handshake"                 # unique; names the results rows
    synth = { preset = "tiny", interaction = "handshake", seed = 1, n_frames = 12 }

    [[sequences]]
    name = "my-capture"
    path = "data/my_capture"                # an existing sequence, relative to the suite file
    group = "real"                          # optional: paired differences are also pooled per group

    [[trackers]]
    name = "oracle"                         # label in the results; the registry name by default

    [[trackers]]
    name = "noisy-oracle-5deg"
    tracker = "noisy-oracle"                # registry name, plugin name, module:Class or
                                            # path/to/file.py:Class (relative to the suite file)
                                            # (mhhi.tracker.registry)
    params = { sigma_deg = 5.0 }
    frames = 20                             # optional: track only the first N frames
    sequences = ["my-capture"]              # optional: run only on these sequences (default: all)
    reference = "oracle"                    # optional: compare it with this tracker instead of
                                            # the suite's reference on the paired differences

    [[claims]]                              # optional: a claim the leaderboard tests, per group
    name = "fig3-part-colours"              # unique
    claim = "per-part colour models beat one per person"
    figure = "Fig. 3"                       # optional: where the paper shows it
    tracker = "liu2011-seg-whole-body"      # the alternative the claim says is worse
    reference = "liu2011-seg"               # the method the claim is about
    metric = "iou"                          # a metric with per-frame values

A ``synth`` entry is any :class:`mhhi.synth.pipeline.SynthConfig` field set (``name`` defaults to
the entry's name); the runner synthesizes it once into its sequences folder (resumable) and
reuses it afterwards. Unknown keys are errors that name the file and the entry.
"""
from __future__ import annotations

import json
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Suite", "SequenceEntry", "TrackerSpec", "ClaimSpec", "SuiteError", "load_suite"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


class SuiteError(ValueError):
    """A suite file is invalid (the message names the file and the entry)."""


@dataclass(frozen=True)
class SequenceEntry:
    name: str
    path: str | None = None
    synth: dict | None = None
    #: optional group label (e.g. a realism level): the leaderboard pools paired differences per group
    group: str | None = None


@dataclass(frozen=True)
class TrackerSpec:
    name: str
    tracker: str
    params: dict = field(default_factory=dict)
    frames: int | None = None
    sequences: tuple[str, ...] | None = None
    #: another tracker of the suite this one is compared with on the leaderboard's paired
    #: differences (default: the suite's ``reference``); not part of the job
    reference: str | None = None

    def runs_on(self, sequence: str) -> bool:
        return self.sequences is None or sequence in self.sequences


@dataclass(frozen=True)
class ClaimSpec:
    """A claim of the form "``reference`` beats ``tracker`` on ``metric``" that the leaderboard
    tests with paired per-frame differences, per sequence group (:mod:`mhhi.leaderboards.claims`)."""

    name: str
    claim: str
    tracker: str
    reference: str
    metric: str
    figure: str = ""


@dataclass(frozen=True)
class Suite:
    name: str
    sequences: tuple[SequenceEntry, ...]
    trackers: tuple[TrackerSpec, ...]
    description: str = ""
    source: str | None = None
    #: the metric (mhhi.metrics.registry.METRICS) its leaderboard ranks by
    rank_by: str = "marker_mean_mm"
    #: a tracker name of the suite the leaderboard compares the others with, frame by frame
    reference: str | None = None
    #: the metrics of the paired-differences sections (default: ``rank_by`` alone)
    paired: tuple[str, ...] = ()
    #: claims its leaderboard tests (:class:`ClaimSpec`)
    claims: tuple[ClaimSpec, ...] = ()

    def to_dict(self) -> dict:
        return {
            "name": self.name, "description": self.description, "source": self.source, "rank_by": self.rank_by,
            **({"reference": self.reference} if self.reference else {}),
            **({"paired": list(self.paired)} if self.paired else {}),
            "sequences": [{k: v for k, v in vars(s).items() if v is not None} for s in self.sequences],
            "trackers": [{k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(t).items() if v is not None}
                         for t in self.trackers],
            **({"claims": [dict(vars(c)) for c in self.claims]} if self.claims else {}),
        }


def _check_keys(d: Any, allowed: set[str], required: set[str], where: str) -> dict:
    if not isinstance(d, dict):
        raise SuiteError(f"{where}: expected a table, got {type(d).__name__}")
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise SuiteError(f"{where}: unknown key(s) {unknown}; valid: {sorted(allowed)}")
    missing = sorted(required - set(d))
    if missing:
        raise SuiteError(f"{where}: missing key(s) {missing}")
    return d


def parse_suite(d: Any, source: str = "<suite>") -> Suite:
    """Check and build a :class:`Suite` from a parsed TOML/JSON object."""
    _check_keys(d, {"name", "description", "rank_by", "reference", "paired", "sequences", "trackers", "claims"},
                {"name", "sequences", "trackers"}, source)
    name = d["name"]
    rank_by = d.get("rank_by", "marker_mean_mm")
    from mhhi.metrics.registry import METRICS

    if rank_by not in METRICS:
        raise SuiteError(f"{source}: rank_by must be a metric name, one of {sorted(METRICS)}; got {rank_by!r}")
    if not isinstance(name, str) or not _NAME.match(name):
        raise SuiteError(f"{source}: name must be letters, digits, _ . + - (got {name!r})")
    paired = d.get("paired", [])
    if not isinstance(paired, list) or not all(isinstance(m, str) for m in paired):
        raise SuiteError(f"{source}: paired must be a list of metric names, got {paired!r}")
    for m in paired:
        if m not in METRICS:
            raise SuiteError(f"{source}: paired metric {m!r} is not a metric, one of {sorted(METRICS)}")
    base = Path(source).parent if source != "<suite>" else Path(".")
    seqs, trks = [], []
    for k, s in enumerate(d["sequences"] or []):
        where = f"{source}: sequences[{k}]"
        _check_keys(s, {"name", "path", "synth", "group"}, {"name"}, where)
        if not isinstance(s["name"], str) or not _NAME.match(s["name"]):
            raise SuiteError(f"{where}: name must be letters, digits, _ . + - (got {s['name']!r})")
        group = s.get("group")
        if group is not None and (not isinstance(group, str) or not _NAME.match(group)):
            raise SuiteError(f"{where} ({s['name']}): group must be letters, digits, _ . + - (got {group!r})")
        if ("path" in s) == ("synth" in s):
            raise SuiteError(f"{where} ({s['name']}): give exactly one of 'path' (an existing sequence) or 'synth' (a config)")
        if "synth" in s:
            from mhhi.synth.pipeline import ConfigError, SynthConfig

            try:
                SynthConfig.from_dict({"name": s["name"], **s["synth"]}, source=where)
            except (ConfigError, TypeError, ValueError) as e:
                raise SuiteError(f"{where} ({s['name']}): invalid synth config: {e}") from None
            seqs.append(SequenceEntry(s["name"], synth=dict(s["synth"]), group=group))
        else:
            p = Path(s["path"])
            seqs.append(SequenceEntry(s["name"], path=str(p if p.is_absolute() else (base / p)), group=group))
    for k, t in enumerate(d["trackers"] or []):
        where = f"{source}: trackers[{k}]"
        _check_keys(t, {"name", "tracker", "params", "frames", "sequences", "reference"}, {"name"}, where)
        if not isinstance(t["name"], str) or not _NAME.match(t["name"]):
            raise SuiteError(f"{where}: name must be letters, digits, _ . + - (got {t['name']!r})")
        only = t.get("sequences")
        if only is not None:
            unknown = sorted(set(only) - {q.name for q in seqs})
            if isinstance(only, str) or unknown:
                raise SuiteError(f"{where} ({t['name']}): 'sequences' must list names of this suite's sequences; unknown: {unknown or only}")
            only = tuple(only)
        from mhhi.tracker.registry import resolve_file_spec

        tracker = t.get("tracker", t["name"])
        if not isinstance(tracker, str) or not tracker:
            raise SuiteError(f"{where} ({t['name']}): tracker must be a tracker name, got {tracker!r}")
        # path/to/file.py:Class relative to the suite file, made absolute so that workers find it
        spec = TrackerSpec(t["name"], resolve_file_spec(tracker, base), dict(t.get("params", {})), t.get("frames"), only,
                           t.get("reference"))
        if spec.frames is not None and (not isinstance(spec.frames, int) or spec.frames < 1):
            raise SuiteError(f"{where} ({spec.name}): frames must be a positive integer")
        from mhhi.tracker.registry import make_tracker

        try:
            make_tracker(spec.tracker, **spec.params)
        except ValueError as e:
            raise SuiteError(f"{where} ({spec.name}): {e}") from None
        trks.append(spec)
    for what, items in (("sequences", seqs), ("trackers", trks)):
        if not items:
            raise SuiteError(f"{source}: '{what}' is empty")
        names = [i.name for i in items]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise SuiteError(f"{source}: duplicate {what} name(s) {dup}")
    reference = d.get("reference")
    names = [t.name for t in trks]
    if reference is not None and reference not in names:
        raise SuiteError(f"{source}: reference must name one of the suite's trackers {names}; got {reference!r}")
    for k, t in enumerate(trks):
        if t.reference is not None and (t.reference not in names or t.reference == t.name):
            raise SuiteError(f"{source}: trackers[{k}] ({t.name}): reference must name another of the suite's "
                             f"trackers {names}; got {t.reference!r}")
    claims = _parse_claims(d.get("claims", []), names, source)
    return Suite(name, tuple(seqs), tuple(trks), str(d.get("description", "")), source, rank_by, reference,
                 tuple(paired), claims)


def _parse_claims(items: Any, trackers: list[str], source: str) -> tuple[ClaimSpec, ...]:
    from mhhi.metrics.registry import METRICS

    if not isinstance(items, list):
        raise SuiteError(f"{source}: claims must be an array of tables ([[claims]])")
    out = []
    for k, c in enumerate(items):
        where = f"{source}: claims[{k}]"
        _check_keys(c, {"name", "claim", "figure", "tracker", "reference", "metric"},
                    {"name", "claim", "tracker", "reference", "metric"}, where)
        if not isinstance(c["name"], str) or not _NAME.match(c["name"]):
            raise SuiteError(f"{where}: name must be letters, digits, _ . + - (got {c['name']!r})")
        for key in ("tracker", "reference"):
            if c[key] not in trackers:
                raise SuiteError(f"{where} ({c['name']}): {key} must name one of the suite's trackers {trackers}; "
                                 f"got {c[key]!r}")
        if c["tracker"] == c["reference"]:
            raise SuiteError(f"{where} ({c['name']}): tracker and reference are the same ({c['tracker']!r})")
        if c["metric"] not in METRICS:
            raise SuiteError(f"{where} ({c['name']}): metric {c['metric']!r} is not a metric, one of {sorted(METRICS)}")
        for key in ("claim", "figure"):
            if not isinstance(c.get(key, ""), str):
                raise SuiteError(f"{where} ({c['name']}): {key} must be text")
        out.append(ClaimSpec(c["name"], c["claim"], c["tracker"], c["reference"], c["metric"], c.get("figure", "")))
    dup = sorted({c.name for c in out if [x.name for x in out].count(c.name) > 1})
    if dup:
        raise SuiteError(f"{source}: duplicate claims name(s) {dup}")
    return tuple(out)


def load_suite(path: str | os.PathLike) -> Suite:
    """Read a suite file (``.toml`` or ``.json``); SuiteError naming the file on any problem."""
    p = Path(path)
    if not p.is_file():
        raise SuiteError(f"{p}: no such suite file")
    try:
        if p.suffix == ".json":
            d = json.loads(p.read_text(encoding="utf-8"))
        else:
            d = tomllib.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as e:
        raise SuiteError(f"{p}: cannot parse: {e}") from None
    return parse_suite(d, str(p))
