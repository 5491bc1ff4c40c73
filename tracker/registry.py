"""Trackers addressable by name: ``make_tracker("noisy-oracle", sigma_deg=5)``.

The registry maps a name to a :class:`mhhi.tracker.interface.Tracker` subclass and, for a variant,
fixed parameter overrides (``register("liu2011-no-sift", Liu2011, use_sift=False)``), in the
spirit of xrmocap's registries. Wherever a tracker name is accepted (``make_tracker``,
``mhhi track --tracker``, a suite's ``tracker =``) it may be:

* a registered name: the built-ins, and a user's own ``register("mine", MyTracker)``;
* the name of an entry point of the group ``mhhi.trackers`` (an installed plugin whose value is
  ``module:Class``), loaded on first use; a registered name wins over a plugin of the same name,
  and of two plugins of one name the first the metadata lists;
* ``module:Class`` (imported with importlib) or ``path/to/file.py:Class`` (loaded from the file
  under a module name derived from its resolved path; a relative path is taken relative to the
  current directory; the tracker's name is then ``/absolute/path/to/file.py:Class``).

Worker processes resolve the same string again, so each form works on a process pool and on
Dask; a name registered by ``register()`` is known where the module that calls it is imported
(a benchmark job names that module, and its worker imports it first; a script's ``__main__``
cannot be imported again).
:func:`tracker_sources` says where each listed name comes from.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import re
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .interface import Tracker, TrackerError

__all__ = ["register", "make_tracker", "tracker_names", "tracker_entry", "tracker_sources", "TrackerEntry",
           "ENTRY_POINT_GROUP", "is_file_spec", "resolve_file_spec"]

#: The entry-point group of tracker plugins (``[project.entry-points."mhhi.trackers"]``).
ENTRY_POINT_GROUP = "mhhi.trackers"
BUILTIN = "built-in"


@dataclass(frozen=True)
class TrackerEntry:
    name: str
    cls: type
    fixed: dict = field(default_factory=dict)
    doc: str = ""
    #: where it comes from: ``built-in``, ``entry point DIST==VERSION``, ``module NAME``, ``file PATH``
    source: str = BUILTIN

    @property
    def defaults(self) -> dict:
        return {**self.cls.defaults, **self.fixed}


_REGISTRY: dict[str, TrackerEntry] = {}
#: ``module:Class`` and ``file.py:Class`` trackers resolved in this process (not listed by name)
_RESOLVED: dict[str, TrackerEntry] = {}
_LOADING = threading.RLock()


def _doc_of(cls: type) -> str:
    return ((cls.__doc__ or "").strip().splitlines() or [""])[0]


def _add(name: str, cls: type, doc: str, fixed: dict, source: str) -> TrackerEntry:
    if not (isinstance(cls, type) and issubclass(cls, Tracker)):
        raise TypeError(f"{cls!r} is not a mhhi.tracker.interface.Tracker subclass")
    unknown = sorted(set(fixed) - set(cls.defaults))
    if unknown:
        raise ValueError(f"register({name!r}): unknown parameter(s) {unknown} of {cls.__name__}")
    old = _REGISTRY.get(name)
    if old is not None and (old.cls is not cls or old.fixed != fixed):
        raise ValueError(f"tracker name {name!r} is already registered for {old.cls.__name__} {old.fixed}")
    entry = TrackerEntry(name, cls, dict(fixed), doc or _doc_of(cls), source)
    _REGISTRY[name] = entry
    return entry


def register(name: str, cls: type, doc: str = "", **fixed: Any) -> TrackerEntry:
    """Register ``cls`` under ``name`` with ``fixed`` parameter overrides. Re-registering a
    name with another class raises ValueError (one name, one tracker); a name with ``:`` is
    refused (it would read as ``module:Class``). Its source is the module that calls
    ``register`` (a benchmark worker imports that module to know the name)."""
    if not isinstance(name, str) or not name or ":" in name:
        raise ValueError(f"register({name!r}): a tracker name is a non-empty string without ':'")
    module = sys._getframe(1).f_globals.get("__name__") or getattr(cls, "__module__", "")
    return _add(name, cls, doc, fixed, BUILTIN if module.startswith("mhhi.") else f"module {module}")


def _load_builtin() -> None:
    from . import baselines  # noqa: F401  (registers oracle, frozen, noisy-oracle)
    from . import segment_tracker  # noqa: F401  (registers liu2011-seg and its variants)
    from . import liu2011  # noqa: F401  (registers liu2011 and its variants)


# --------------------------------------------------------------------------- entry points


def _entry_points() -> dict:
    """{name: entry point} of the group ``mhhi.trackers`` (the first of a name wins)."""
    from importlib.metadata import entry_points

    out: dict = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        out.setdefault(ep.name, ep)
    return out


def _dist_of(ep) -> str:
    dist = getattr(ep, "dist", None)
    return f"{dist.name}=={dist.version}" if dist is not None else "an unknown distribution"


def _load_entry_point(name: str, ep) -> TrackerEntry:
    where = f"tracker plugin {name!r} (entry point {ep.value!r} of {_dist_of(ep)})"
    try:
        cls = ep.load()
    except Exception as e:  # noqa: BLE001 - any failure of a plugin's import is reported as one error
        raise TrackerError(f"{where} cannot be loaded: {type(e).__name__}: {e}") from None
    if not (isinstance(cls, type) and issubclass(cls, Tracker)):
        raise TrackerError(f"{where}: {ep.value} is {cls!r}, not a mhhi.tracker.interface.Tracker subclass")
    try:
        return _add(name, cls, "", {}, f"entry point {_dist_of(ep)}")
    except ValueError as e:
        raise TrackerError(f"{where}: {e}") from None


# --------------------------------------------------------------------------- module:Class, file.py:Class


def _split(spec: str) -> tuple[str, str]:
    target, _, attr = spec.rpartition(":")
    if not target or not re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*", attr):
        raise TrackerError(f"tracker {spec!r}: expected module:Class or path/to/file.py:Class")
    return target, attr


def is_file_spec(spec: str) -> bool:
    """Whether ``spec`` names a tracker class in a file: ``path/to/file.py:Class``."""
    target = spec.rpartition(":")[0]
    return bool(target) and (target.endswith(".py") or "/" in target or "\\" in target)


def resolve_file_spec(spec: str, base: str | Path | None = None) -> str:
    """``spec`` with a relative file path made absolute against ``base`` (default: the current
    directory) and resolved; any other tracker name unchanged."""
    if not isinstance(spec, str) or not is_file_spec(spec):
        return spec
    target, attr = _split(spec)
    p = Path(target).expanduser()
    if not p.is_absolute():
        p = Path(base if base is not None else Path.cwd()) / p
    return f"{p.resolve()}:{attr}"


def _file_module(path: Path) -> str:
    """The stable module name of a tracker file: its stem and a hash of its resolved path."""
    stem = re.sub(r"\W", "_", path.stem)
    return f"mhhi_tracker_file_{stem}_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"


def _load_spec(spec: str) -> TrackerEntry:
    target, attr = _split(spec)
    if is_file_spec(spec):
        spec = resolve_file_spec(spec)
        path = Path(spec.rpartition(":")[0])
        where, source, what = f"tracker {spec!r}", f"file {path}", str(path)
        if spec in _RESOLVED:
            return _RESOLVED[spec]
        if not path.is_file():
            raise TrackerError(f"{where}: no such file {path}")
        modname = _file_module(path)
        module = sys.modules.get(modname)
        if module is None:
            ispec = importlib.util.spec_from_file_location(modname, path)
            if ispec is None or ispec.loader is None:
                raise TrackerError(f"{where}: {path} cannot be loaded as a Python module")
            module = importlib.util.module_from_spec(ispec)
            sys.modules[modname] = module  # before exec: dataclasses and pickling look it up
            try:
                ispec.loader.exec_module(module)
            except Exception as e:  # noqa: BLE001 - the user's file failed: one error naming it
                sys.modules.pop(modname, None)
                raise TrackerError(f"{where}: importing {path} failed: {type(e).__name__}: {e}") from None
    else:
        where, source, what = f"tracker {spec!r}", f"module {target}", f"module {target}"
        if spec in _RESOLVED:
            return _RESOLVED[spec]
        try:
            module = importlib.import_module(target)
        except Exception as e:  # noqa: BLE001
            raise TrackerError(f"{where}: cannot import module {target!r}: {type(e).__name__}: {e}") from None
    obj: Any = module
    try:
        for part in attr.split("."):
            obj = getattr(obj, part)
    except AttributeError:
        raise TrackerError(f"{where}: {what} has no {attr!r}") from None
    if not (isinstance(obj, type) and issubclass(obj, Tracker)):
        raise TrackerError(f"{where}: {attr} is {obj!r}, not a mhhi.tracker.interface.Tracker subclass")
    entry = TrackerEntry(spec, obj, {}, _doc_of(obj), source)
    _RESOLVED[spec] = entry
    return entry


# --------------------------------------------------------------------------- lookup


def tracker_names() -> list[str]:
    """Registered names and the names of installed plugins (``mhhi.trackers`` entry points, not
    loaded), sorted."""
    _load_builtin()
    return sorted(set(_REGISTRY) | set(_entry_points()))


def tracker_sources() -> dict[str, str]:
    """{name: where it comes from} of :func:`tracker_names`: ``built-in``, ``module NAME``
    (``register()``), ``entry point DIST==VERSION`` (plugins are not loaded for this)."""
    _load_builtin()
    out = {n: e.source for n, e in _REGISTRY.items()}
    for n, ep in _entry_points().items():
        out.setdefault(n, f"entry point {_dist_of(ep)}")
    return dict(sorted(out.items()))


def tracker_entry(name: str) -> TrackerEntry:
    """The entry of a registered name, an installed plugin's name, ``module:Class`` or
    ``path/to/file.py:Class`` (see the module docstring); one TrackerError naming what failed."""
    _load_builtin()
    if not isinstance(name, str):
        raise TrackerError(f"tracker must be a name, got {name!r}")
    if name in _REGISTRY:
        return _REGISTRY[name]
    with _LOADING:  # one import of a plugin per process, also with threaded (Dask) workers
        if name in _REGISTRY:
            return _REGISTRY[name]
        if ":" in name:
            return _load_spec(name)
        ep = _entry_points().get(name)
        if ep is not None:
            return _load_entry_point(name, ep)
    raise TrackerError(f"unknown tracker {name!r}; registered: {', '.join(tracker_names())} (or give module:Class, "
                       f"path/to/file.py:Class, or install a plugin of the entry-point group {ENTRY_POINT_GROUP!r}; "
                       "a name registered by register() is known only where that module is imported)")


def make_tracker(name: str, **params: Any) -> Tracker:
    """A new tracker ``name`` with ``params`` over its defaults (TrackerError for an unknown
    name or parameter, naming it; a variant's fixed parameters cannot be overridden)."""
    entry = tracker_entry(name)
    clash = sorted(set(params) & set(entry.fixed))
    if clash:
        raise TrackerError(f"tracker {name!r}: parameter(s) {clash} are fixed by this variant; use the base tracker to change them")
    t = entry.cls(**{**entry.fixed, **params})
    t.registry_name = entry.name
    return t
