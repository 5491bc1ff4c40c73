"""Trackers addressable by name: ``make_tracker("noisy-oracle", sigma_deg=5)``.

The registry maps a name to a :class:`mhhi.tracker.interface.Tracker` subclass and, for a variant,
fixed parameter overrides (``register("liu2011-no-sift", Liu2011, use_sift=False)``), in the
spirit of xrmocap's registries. A user's own tracker registers itself the same way::

    from mhhi.tracker.registry import register
    register("mine", MyTracker)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .interface import Tracker, TrackerError

__all__ = ["register", "make_tracker", "tracker_names", "tracker_entry", "TrackerEntry"]


@dataclass(frozen=True)
class TrackerEntry:
    name: str
    cls: type
    fixed: dict = field(default_factory=dict)
    doc: str = ""

    @property
    def defaults(self) -> dict:
        return {**self.cls.defaults, **self.fixed}


_REGISTRY: dict[str, TrackerEntry] = {}


def register(name: str, cls: type, doc: str = "", **fixed: Any) -> TrackerEntry:
    """Register ``cls`` under ``name`` with ``fixed`` parameter overrides. Re-registering a
    name with another class raises ValueError (one name, one tracker)."""
    if not issubclass(cls, Tracker):
        raise TypeError(f"{cls!r} is not a mhhi.tracker.interface.Tracker subclass")
    unknown = sorted(set(fixed) - set(cls.defaults))
    if unknown:
        raise ValueError(f"register({name!r}): unknown parameter(s) {unknown} of {cls.__name__}")
    old = _REGISTRY.get(name)
    if old is not None and (old.cls is not cls or old.fixed != fixed):
        raise ValueError(f"tracker name {name!r} is already registered for {old.cls.__name__} {old.fixed}")
    doc = doc or ((cls.__doc__ or "").strip().splitlines() or [""])[0]
    entry = TrackerEntry(name, cls, dict(fixed), doc)
    _REGISTRY[name] = entry
    return entry


def _load_builtin() -> None:
    from . import baselines  # noqa: F401  (registers oracle, frozen, noisy-oracle)
    from . import segment_tracker  # noqa: F401  (registers liu2011-seg and its variants)
    from . import liu2011  # noqa: F401  (registers liu2011 and its variants)


def tracker_names() -> list[str]:
    _load_builtin()
    return sorted(_REGISTRY)


def tracker_entry(name: str) -> TrackerEntry:
    _load_builtin()
    if name not in _REGISTRY:
        raise TrackerError(f"unknown tracker {name!r}; registered: {', '.join(sorted(_REGISTRY))}")
    return _REGISTRY[name]


def make_tracker(name: str, **params: Any) -> Tracker:
    """A new tracker ``name`` with ``params`` over its defaults (TrackerError for an unknown
    name or parameter, naming it; a variant's fixed parameters cannot be overridden)."""
    entry = tracker_entry(name)
    clash = sorted(set(params) & set(entry.fixed))
    if clash:
        raise TrackerError(f"tracker {name!r}: parameter(s) {clash} are fixed by this variant; use the base tracker to change them")
    t = entry.cls(**{**entry.fixed, **params})
    t.registry_name = name
    return t
