"""The description of a sequence: ``meta.json``, the folder layout it declares, and its limits.

A sequence is a folder (``docs/format.md`` is the reference); this module names its files
and folders, its per-frame *streams* (:data:`STREAMS`), the six-digit frame file names, and
holds :class:`SequenceMeta` (the contents of ``meta.json``: every value validated on
construction, at most ``10**6 - 1`` frames, 255 actors) with :class:`GeneratorInfo` (what
produced a synthetic sequence). :class:`SequenceError` is the error of the whole format: a
message naming the file. Reading is :mod:`mhhi.sequence`, ground truth
:mod:`mhhi.ground_truth`, writing :mod:`mhhi.sequence_writer`.
"""
from __future__ import annotations

import json
import math
import numbers
import os
import re
from dataclasses import dataclass, field, fields
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np


# --------------------------------------------------------------------------- constants

FORMAT = "mhhi-sequence"
FORMAT_VERSION = 1
#: format_version values this reader understands.
SUPPORTED_VERSIONS: tuple[int, ...] = (1,)
FRAME_DIGITS = 6
IMAGE_EXTS: tuple[str, ...] = ("png", "jpg")

META_FILE = "meta.json"
CALIBRATION_DIR = "calibration"
INTRI_FILE = "intri.yml"
EXTRI_FILE = "extri.yml"
ACTORS_DIR = "actors"
BACKGROUNDS_DIR = "backgrounds"
GT_DIR = "gt"
#: the true calibration of a sequence whose calibration/ is an estimate (same EasyMocap files)
GT_CALIBRATION_DIR = "gt/calibration"


@dataclass(frozen=True)
class StreamSpec:
    """One per-frame stream. ``name`` is also its folder relative to the sequence root.

    kind: ``"color"`` (8-bit, 3 channels), ``"mask"`` (uint8 0/255), ``"label"`` (uint8),
    ``"depth"`` (uint16 mm), ``"frames"`` (npz per frame, not per camera).
    ``ext`` None means the sequence's ``image_ext``.
    """

    name: str
    kind: str
    ext: str | None
    per_camera: bool
    ground_truth: bool


STREAMS: dict[str, StreamSpec] = {
    s.name: s
    for s in (
        StreamSpec("images", "color", None, True, False),
        StreamSpec("silhouettes", "mask", "png", True, False),
        StreamSpec("gt/silhouettes", "mask", "png", True, True),
        StreamSpec("gt/person_labels", "label", "png", True, True),
        StreamSpec("gt/part_labels", "label", "png", True, True),
        StreamSpec("gt/depth", "depth", "png", True, True),
        StreamSpec("gt/frames", "frames", "npz", False, True),
    )
}
#: ``streams`` of a sequence without ground truth when meta.json does not list them.
DEFAULT_STREAMS_REAL: tuple[str, ...] = ("images",)
#: ``streams`` of a sequence with ground truth when meta.json does not list them (all).
DEFAULT_STREAMS_GT: tuple[str, ...] = tuple(STREAMS)


def mask_to_bool(arr: np.ndarray) -> np.ndarray:
    """Stored mask (0/255, streams of kind ``"mask"``) -> bool; values >= 128 are foreground."""
    return arr >= 128


_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
#: camera names are also EasyMocap key suffixes (``K_<name>``): no dots
_CAMERA_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_-]*$")
_FRAME_RE_CACHE: dict[str, re.Pattern] = {}


def frame_file(frame: int, ext: str) -> str:
    """``000012.png`` for ``frame_file(12, "png")``."""
    return f"{int(frame):0{FRAME_DIGITS}d}.{ext}"


def parse_frame_file(name: str, ext: str) -> int | None:
    """Frame number of a file name ``NNNNNN.<ext>`` (exactly 6 digits), else None."""
    pat = _FRAME_RE_CACHE.get(ext)
    if pat is None:
        pat = _FRAME_RE_CACHE[ext] = re.compile(rf"^(\d{{{FRAME_DIGITS}}})\.{re.escape(ext)}$")
    m = pat.match(name)
    return int(m.group(1)) if m else None


# --------------------------------------------------------------------------- errors


class SequenceError(ValueError):
    """A sequence on disk is missing, malformed or inconsistent; the message names the file."""


class FrameIndexError(SequenceError, IndexError):
    """A frame (or camera) index outside the sequence; the message names the valid range."""


# --------------------------------------------------------------------------- meta


def now_iso() -> str:
    """Current UTC time, ISO 8601 to the second (``2024-05-01T12:00:00+00:00``)."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _check_name(value: Any, what: str, pattern: re.Pattern = _NAME_RE) -> str:
    if not isinstance(value, str) or not pattern.match(value):
        chars = "_ -" if pattern is _CAMERA_NAME_RE else "_ . -"
        raise SequenceError(
            f"{what} must be a non-empty name of letters, digits and {chars} "
            f"(not starting with . or -; it is used as a folder name), got {value!r}"
        )
    return value


def _check_names(value: Any, what: str, *, allow_empty: bool = False, pattern: re.Pattern = _NAME_RE) -> tuple[str, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise SequenceError(f"{what} must be a list of names, got {value!r}")
    names = tuple(_check_name(v, f"{what}[{i}]", pattern) for i, v in enumerate(value))
    if not names and not allow_empty:
        raise SequenceError(f"{what} must not be empty")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SequenceError(f"{what} must be unique, duplicated: {dup}")
    return names


def read_json_file(path: Path, label: str = "") -> Any:
    """The parsed JSON of a sequence file; SequenceError ``"<path>: cannot parse [label]: ..."``
    when it cannot be read or parsed."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SequenceError(f"{path}: cannot parse{' ' + label if label else ''}: {exc}") from None


@dataclass
class GeneratorInfo:
    """What produced a synthetic sequence: program ``name`` and ``version``, its full
    ``config`` (a JSON-able dict) and the random ``seed`` (int or None)."""

    name: str
    version: str
    config: dict = field(default_factory=dict)
    seed: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise SequenceError(f"generator.name must be a non-empty string, got {self.name!r}")
        if isinstance(self.version, numbers.Integral) and not isinstance(self.version, bool):
            self.version = str(int(self.version))
        if not isinstance(self.version, str):
            raise SequenceError(f"generator.version must be a string, got {self.version!r}")
        if not isinstance(self.config, Mapping):
            raise SequenceError(f"generator.config must be a dict, got {type(self.config).__name__}")
        self.config = dict(self.config)
        try:
            json.dumps(self.config, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise SequenceError(f"generator.config must be JSON-serialisable: {exc}") from None
        if self.seed is not None:
            if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral):
                raise SequenceError(f"generator.seed must be an integer or null, got {self.seed!r}")
            self.seed = int(self.seed)

    def to_dict(self) -> dict:
        return {"name": self.name, "version": self.version, "config": _jsonable(self.config), "seed": self.seed}

    @classmethod
    def from_dict(cls, d: Any) -> "GeneratorInfo":
        if not isinstance(d, Mapping):
            raise SequenceError(f"generator must be an object or null, got {d!r}")
        keys = {"name", "version", "config", "seed"}
        unknown = [k for k in d if k not in keys]
        if unknown:
            raise SequenceError(f"unknown key {unknown[0]!r} in generator (valid keys: {sorted(keys)})")
        missing = [k for k in ("name", "version") if k not in d]
        if missing:
            raise SequenceError(f"generator is missing key {missing[0]!r}")
        return cls(d["name"], d["version"], d.get("config", {}), d.get("seed"))


def _jsonable(obj: Any) -> Any:
    """JSON round trip (tuples -> lists, numpy scalars refused by json)."""
    return json.loads(json.dumps(obj, allow_nan=False))


@dataclass
class SequenceMeta:
    """Contents of ``meta.json`` (format_version 1). See docs/format.md.

    Attributes
    ----------
    name : sequence name (folder-safe)
    fps : frames per second (> 0)
    n_frames : number of frames (>= 1); frames are numbered 0 .. n_frames - 1
    cameras : camera names, in order (camera index i is ``cameras[i]``); must equal the
        calibration's camera set
    actors : actor names, in order; person label ``i + 1`` is ``actors[i]``
    image_ext : ``"png"`` or ``"jpg"``, extension of ``images/``
    has_ground_truth : whether ``gt/`` holds ground truth
    streams : per-frame streams present (see :data:`STREAMS`); default: ``("images",)``
        without ground truth, every stream with it
    generator : :class:`GeneratorInfo` of a synthetic sequence, None for real footage
    created : ISO 8601 time of creation
    notes : free text
    format, format_version, units : fixed ``"mhhi-sequence"``, ``1``, ``"m"``
    """

    name: str
    fps: float
    n_frames: int
    cameras: tuple[str, ...]
    actors: tuple[str, ...]
    image_ext: str = "png"
    has_ground_truth: bool = False
    streams: tuple[str, ...] | None = None
    generator: GeneratorInfo | None = None
    created: str = field(default_factory=now_iso)
    notes: str = ""
    format: str = FORMAT
    format_version: int = FORMAT_VERSION
    units: str = "m"

    #: keys of meta.json that may be omitted (with their defaults as above)
    OPTIONAL_KEYS = ("image_ext", "has_ground_truth", "streams", "generator", "created", "notes", "units")

    def __post_init__(self) -> None:
        if self.format != FORMAT:
            raise SequenceError(f"format must be {FORMAT!r}, got {self.format!r}")
        if isinstance(self.format_version, bool) or not isinstance(self.format_version, numbers.Integral):
            raise SequenceError(f"format_version must be an integer, got {self.format_version!r}")
        if int(self.format_version) not in SUPPORTED_VERSIONS:
            raise SequenceError(
                f"unsupported format_version {self.format_version!r}; this reader supports "
                f"{', '.join(map(str, SUPPORTED_VERSIONS))}"
            )
        self.format_version = int(self.format_version)
        self.name = _check_name(self.name, "name")
        if isinstance(self.fps, bool) or not isinstance(self.fps, numbers.Real) or not (
            math.isfinite(self.fps) and self.fps > 0
        ):
            raise SequenceError(f"fps must be a positive number, got {self.fps!r}")
        self.fps = float(self.fps)
        if isinstance(self.n_frames, bool) or not isinstance(self.n_frames, numbers.Integral) or self.n_frames < 1:
            raise SequenceError(f"n_frames must be a positive integer, got {self.n_frames!r}")
        self.n_frames = int(self.n_frames)
        if self.n_frames >= 10**FRAME_DIGITS:
            raise SequenceError(f"n_frames must be below {10**FRAME_DIGITS} (6-digit frame numbers), got {self.n_frames}")
        if self.units != "m":
            raise SequenceError(f"units must be 'm' (metres), got {self.units!r}")
        self.cameras = _check_names(self.cameras, "cameras", pattern=_CAMERA_NAME_RE)
        self.actors = _check_names(self.actors, "actors", allow_empty=True)
        if len(self.actors) > 255:
            raise SequenceError(f"at most 255 actors fit in 8-bit person labels, got {len(self.actors)}")
        if self.image_ext not in IMAGE_EXTS:
            raise SequenceError(f"image_ext must be one of {list(IMAGE_EXTS)}, got {self.image_ext!r}")
        if not isinstance(self.has_ground_truth, bool):
            raise SequenceError(f"has_ground_truth must be true or false, got {self.has_ground_truth!r}")
        if self.streams is None:
            self.streams = DEFAULT_STREAMS_GT if self.has_ground_truth else DEFAULT_STREAMS_REAL
        if isinstance(self.streams, str) or not isinstance(self.streams, Iterable):
            raise SequenceError(f"streams must be a list of stream names, got {self.streams!r}")
        streams = tuple(self.streams)
        for s in streams:
            if s not in STREAMS:
                raise SequenceError(f"unknown stream {s!r} in streams (valid: {list(STREAMS)})")
        if len(set(streams)) != len(streams):
            raise SequenceError(f"streams must be unique, got {list(streams)}")
        if "images" not in streams:
            raise SequenceError("streams must include 'images'")
        gt_streams = [s for s in streams if STREAMS[s].ground_truth]
        if gt_streams and not self.has_ground_truth:
            raise SequenceError(f"streams {gt_streams} are ground truth but has_ground_truth is false")
        if self.has_ground_truth and "gt/frames" not in streams:
            raise SequenceError("has_ground_truth is true, so streams must include 'gt/frames'")
        # keep the canonical order of STREAMS
        self.streams = tuple(s for s in STREAMS if s in streams)
        if self.generator is not None and not isinstance(self.generator, GeneratorInfo):
            self.generator = GeneratorInfo.from_dict(self.generator)
        if not isinstance(self.created, str):
            raise SequenceError(f"created must be an ISO 8601 time string, got {self.created!r}")
        if self.created:
            try:
                datetime.fromisoformat(self.created)
            except ValueError:
                raise SequenceError(f"created must be an ISO 8601 time string, got {self.created!r}") from None
        if not isinstance(self.notes, str):
            raise SequenceError(f"notes must be a string, got {self.notes!r}")

    # ------------------------------------------------------------------ derived

    @property
    def n_cameras(self) -> int:
        return len(self.cameras)

    @property
    def n_actors(self) -> int:
        return len(self.actors)

    @property
    def duration(self) -> float:
        """Seconds: ``n_frames / fps``."""
        return self.n_frames / self.fps

    def ext_of(self, stream: str) -> str:
        """File extension of a stream's files."""
        return STREAMS[stream].ext or self.image_ext

    # ------------------------------------------------------------------ dict

    def to_dict(self) -> dict:
        """The JSON object of meta.json, keys in documented order."""
        return {
            "format": self.format,
            "format_version": self.format_version,
            "name": self.name,
            "fps": self.fps,
            "n_frames": self.n_frames,
            "units": self.units,
            "cameras": list(self.cameras),
            "actors": list(self.actors),
            "image_ext": self.image_ext,
            "has_ground_truth": self.has_ground_truth,
            "streams": list(self.streams or ()),
            "generator": None if self.generator is None else self.generator.to_dict(),
            "created": self.created,
            "notes": self.notes,
        }

    @classmethod
    def from_dict(cls, d: Any, source: str | os.PathLike | None = None) -> "SequenceMeta":
        """Parse a meta.json object. Unknown or missing keys and bad values raise
        :class:`SequenceError`, prefixed with ``source`` (the file) when given."""
        pre = f"{source}: " if source is not None else ""
        if not isinstance(d, Mapping):
            raise SequenceError(f"{pre}meta must be a JSON object, got {type(d).__name__}")
        known = [f.name for f in fields(cls)]
        unknown = [k for k in d if k not in known]
        if unknown:
            raise SequenceError(f"{pre}unknown key {unknown[0]!r} in meta (valid keys: {', '.join(known)})")
        missing = [k for k in known if k not in d and k not in cls.OPTIONAL_KEYS]
        if missing:
            raise SequenceError(f"{pre}missing key {missing[0]!r} in meta")
        # check format/version first so an unsupported version is reported as such
        try:
            if d["format"] != FORMAT:
                raise SequenceError(f"format must be {FORMAT!r}, got {d['format']!r}")
            kwargs = dict(d)
            if kwargs.get("created") is None:
                kwargs["created"] = ""  # unknown (hand-written meta.json); never "now"
            return cls(**kwargs)
        except SequenceError as exc:
            raise SequenceError(f"{pre}{exc}") from None
        except TypeError as exc:  # pragma: no cover - defensive
            raise SequenceError(f"{pre}{exc}") from None

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False, ensure_ascii=False) + "\n"

    @classmethod
    def load(cls, path: str | os.PathLike) -> "SequenceMeta":
        """Read a meta.json file (or the meta.json of a sequence folder)."""
        p = Path(path)
        if p.is_dir():
            p = p / META_FILE
        if not p.is_file():
            raise SequenceError(f"{p}: missing meta.json (not an mhhi sequence folder?)")
        return cls.from_dict(read_json_file(p, "meta.json"), source=p)

    def differences(self, other: "SequenceMeta", *, ignore: Iterable[str] = ("created",)) -> list[str]:
        """Human-readable list of fields that differ (``created`` ignored by default)."""
        a, b = self.to_dict(), other.to_dict()
        skip = set(ignore)
        return [f"{k}: {a[k]!r} != {b[k]!r}" for k in a if k not in skip and a[k] != b[k]]



__all__ = [
    "ACTORS_DIR",
    "BACKGROUNDS_DIR",
    "CALIBRATION_DIR",
    "DEFAULT_STREAMS_GT",
    "DEFAULT_STREAMS_REAL",
    "EXTRI_FILE",
    "FORMAT",
    "FORMAT_VERSION",
    "FRAME_DIGITS",
    "GT_CALIBRATION_DIR",
    "GT_DIR",
    "IMAGE_EXTS",
    "INTRI_FILE",
    "META_FILE",
    "STREAMS",
    "SUPPORTED_VERSIONS",
    "FrameIndexError",
    "GeneratorInfo",
    "SequenceError",
    "SequenceMeta",
    "StreamSpec",
    "frame_file",
    "mask_to_bool",
    "now_iso",
    "read_json_file",
    "parse_frame_file",
]
