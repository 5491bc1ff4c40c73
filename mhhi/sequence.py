"""The on-disk sequence format: metadata, layout and a lazy reader.

A sequence is a folder (``docs/format.md`` is the reference)::

    SEQ/meta.json                               SequenceMeta
    SEQ/calibration/intri.yml, extri.yml        EasyMocap pair (mhhi.calibration_io)
    SEQ/actors/<actor>/                         Actor.save / Actor.load
    SEQ/backgrounds/<cam>.png                   optional clean plates
    SEQ/<stream>/<cam>/<frame:06d>.<ext>        per-camera, per-frame images
    SEQ/gt/frames/<frame:06d>.npz               per-frame ground truth arrays
    SEQ/gt/markers.json                         marker names and vertex ids per actor

``Sequence.open(path)`` reads ``meta.json`` and the calibration, and (by default) checks
the folder structure by *listing* directories; nothing else is read until asked for,
and every accessor reads exactly the one file it needs. Problems raise
:class:`SequenceError` (a ``ValueError``) whose message names the offending file.

Writing lives in :mod:`mhhi.sequence_writer` (``SequenceWriter``), validation in
:mod:`mhhi.sequence_validate` (``validate_sequence``, ``inspect_sequence``); both are
re-exported here.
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
from typing import TYPE_CHECKING, Any, Iterable, Mapping

import numpy as np

from .skeleton import N_DOFS, N_JOINTS

if TYPE_CHECKING:  # pragma: no cover
    from .camera import Camera, Rig
    from .sequence_validate import ValidationReport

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
MARKERS_FILE = "gt/markers.json"
DEPTH_SCALE = 1000.0  # stored units per metre (millimetres)
DEPTH_MAX_M = 65535 / DEPTH_SCALE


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

#: Reserved array names of gt/frames/<frame>.npz.
GT_FRAME_KEYS: tuple[str, ...] = ("poses", "joints", "markers", "marker_visible")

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
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise SequenceError(f"{p}: cannot parse meta.json: {exc}") from None
        return cls.from_dict(d, source=p)

    def differences(self, other: "SequenceMeta", *, ignore: Iterable[str] = ("created",)) -> list[str]:
        """Human-readable list of fields that differ (``created`` ignored by default)."""
        a, b = self.to_dict(), other.to_dict()
        skip = set(ignore)
        return [f"{k}: {a[k]!r} != {b[k]!r}" for k in a if k not in skip and a[k] != b[k]]


# --------------------------------------------------------------------------- file reading


def _read_bytes(path: Path) -> bytes:
    """Read a whole file (the one place the reader touches image/label files)."""
    with open(path, "rb") as f:
        return f.read()


_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"IEND\xaeB`\x82"


def _truncation(data: bytes, ext: str) -> str | None:
    """Why ``data`` looks truncated for its format, or None."""
    if ext == "png":
        if not data.startswith(_PNG_SIG):
            return "not a PNG file (bad signature)"
        if not data.endswith(_PNG_END):
            return "truncated PNG (no IEND chunk at the end)"
    elif ext in ("jpg", "jpeg"):
        if not data.startswith(b"\xff\xd8"):
            return "not a JPEG file (bad signature)"
        if not data.rstrip(b"\x00")[-2:] == b"\xff\xd9":
            return "truncated JPEG (no end-of-image marker)"
    return None


def decode_file(path: Path, kind: str) -> np.ndarray:
    """Read and decode one image file as stored (no unit conversion).

    kind: ``"color"`` -> (H, W, 3) uint8 RGB; ``"mask"``/``"label"`` -> (H, W) uint8;
    ``"depth"`` -> (H, W) uint16. Raises SequenceError naming ``path`` when the file is
    missing, truncated, undecodable or of the wrong dtype/channels.
    """
    import cv2

    try:
        data = _read_bytes(path)
    except FileNotFoundError:
        raise SequenceError(f"{path}: missing file") from None
    except OSError as exc:
        raise SequenceError(f"{path}: cannot read: {exc}") from None
    ext = path.suffix.lstrip(".").lower()
    why = _truncation(data, ext)
    if why:
        raise SequenceError(f"{path}: corrupt image: {why}")
    flags = cv2.IMREAD_COLOR if kind == "color" else cv2.IMREAD_UNCHANGED
    arr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)
    if arr is None:
        raise SequenceError(f"{path}: corrupt image: OpenCV cannot decode it")
    if kind == "color":
        if arr.dtype != np.uint8 or arr.ndim != 3 or arr.shape[2] != 3:  # pragma: no cover - IMREAD_COLOR
            raise SequenceError(f"{path}: expected an 8-bit colour image, got {arr.dtype} {arr.shape}")
        return cv2.cvtColor(arr, cv2.COLOR_BGR2RGB)
    want = np.uint16 if kind == "depth" else np.uint8
    if arr.ndim != 2 or arr.dtype != want:
        chans = 1 if arr.ndim == 2 else arr.shape[2]
        raise SequenceError(
            f"{path}: expected a single-channel {np.dtype(want).name} image ({kind}), "
            f"got {chans} channel(s) of {arr.dtype}"
        )
    return arr


def _check_size(arr: np.ndarray, path: Path, cam: "Camera", calib: Path) -> np.ndarray:
    h, w = arr.shape[:2]
    if (w, h) != (cam.width, cam.height):
        raise SequenceError(
            f"{path}: image is {w}x{h} but the calibration ({calib}) says camera "
            f"{cam.name!r} is {cam.width}x{cam.height}"
        )
    return arr


def mask_to_bool(arr: np.ndarray) -> np.ndarray:
    """Stored mask (0/255) -> bool; values >= 128 are foreground."""
    return arr >= 128


def depth_to_metres(arr: np.ndarray) -> np.ndarray:
    """Stored depth (uint16 mm, 0 = none) -> float32 metres with NaN where 0."""
    d = arr.astype(np.float32) / np.float32(DEPTH_SCALE)
    d[arr == 0] = np.nan
    return d


# --------------------------------------------------------------------------- calibration


def read_calibration(path: str | os.PathLike, meta: SequenceMeta) -> "Rig":
    """Read ``calibration/`` of a sequence and return the rig in ``meta.cameras`` order.

    Raises SequenceError naming the file when a file is missing or unreadable, a camera's
    parameters have the wrong shape, or the camera names differ from ``meta.cameras``.
    """
    from .calibration_io import read_easymocap
    from .camera import Rig

    root = Path(path)
    folder = root / CALIBRATION_DIR
    for f in (INTRI_FILE, EXTRI_FILE):
        if not (folder / f).is_file():
            raise SequenceError(f"{folder / f}: missing calibration file")
    try:
        rig = read_easymocap(folder)
    except SequenceError:
        raise
    except Exception as exc:  # noqa: BLE001 - any parse failure becomes a SequenceError naming the files
        msg = str(exc)
        named = str(folder) in msg or INTRI_FILE in msg or EXTRI_FILE in msg
        where = "" if named else f"{folder / INTRI_FILE}, {folder / EXTRI_FILE}: "
        raise SequenceError(f"{where}invalid calibration: {msg}") from exc
    names = list(rig.names)
    if sorted(names) != sorted(meta.cameras):
        missing = [c for c in meta.cameras if c not in names]
        extra = [c for c in names if c not in meta.cameras]
        raise SequenceError(
            f"{folder / INTRI_FILE}: calibration cameras {names} disagree with {root / META_FILE} "
            f"cameras {list(meta.cameras)}"
            + (f"; missing {missing}" if missing else "")
            + (f"; not in meta {extra}" if extra else "")
        )
    if names != list(meta.cameras):
        rig = Rig([rig[n] for n in meta.cameras])
    return rig


# --------------------------------------------------------------------------- ground truth


@dataclass
class FrameTruth:
    """Ground truth of one frame (``gt/frames/<frame>.npz``).

    poses : (n_actors, 39) float64, pose vectors (skeleton.DOFS order; metres/radians)
    joints : (n_actors, 17, 3) float64, world joint positions, metres (skeleton.JOINTS)
    markers : (n_actors, n_markers, 3) float64 world marker positions, metres, or None
    marker_visible : (n_cameras, n_actors, n_markers) bool, or None
    extra : any other arrays stored in the file, by name
    """

    frame: int
    poses: np.ndarray
    joints: np.ndarray
    markers: np.ndarray | None = None
    marker_visible: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, key: str) -> np.ndarray:
        if key in GT_FRAME_KEYS:
            v = getattr(self, key)
            if v is None:
                raise KeyError(key)
            return v
        return self.extra[key]

    def to_dict(self) -> dict[str, np.ndarray]:
        d = {k: getattr(self, k) for k in GT_FRAME_KEYS if getattr(self, k) is not None}
        d.update(self.extra)
        return d


def check_frame_arrays(arrays: Mapping[str, np.ndarray], n_actors: int, n_cameras: int, where: str,
                       n_markers: int | None = None) -> None:
    """Raise SequenceError (prefixed ``where``) unless the arrays of a gt frame have the
    documented shapes and dtypes."""
    def need(key: str, shape: tuple, kinds: str) -> None:
        a = arrays[key]
        if a.shape != shape:
            raise SequenceError(f"{where}: {key} must have shape {shape}, got {a.shape}")
        if a.dtype.kind not in kinds:
            raise SequenceError(f"{where}: {key} has dtype {a.dtype}, expected {'bool' if kinds == 'b' else 'float'}")

    for key in ("poses", "joints"):
        if key not in arrays:
            raise SequenceError(f"{where}: missing array {key!r} (has {sorted(arrays)})")
    need("poses", (n_actors, N_DOFS), "f")
    need("joints", (n_actors, N_JOINTS, 3), "f")
    m = n_markers
    if "markers" in arrays:
        mk = arrays["markers"]
        if mk.ndim != 3:
            raise SequenceError(f"{where}: markers must have shape (n_actors, n_markers, 3), got {mk.shape}")
        if m is None:
            m = mk.shape[1]
        need("markers", (n_actors, m, 3), "f")
    if "marker_visible" in arrays:
        if "markers" not in arrays:
            raise SequenceError(f"{where}: marker_visible is stored without markers")
        need("marker_visible", (n_cameras, n_actors, m), "b")


class GroundTruth:
    """Lazy access to ``gt/`` of a sequence (``seq.gt``). Every call reads one file."""

    def __init__(self, seq: "Sequence") -> None:
        self._seq = seq
        self._markers_info: dict | None = None

    def _labels(self, stream: str, cam: int | str, frame: int) -> np.ndarray:
        return self._seq._read(stream, cam, frame)

    def person_labels(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W) uint8: 0 background, ``i + 1`` where actor ``i`` is the visible surface."""
        return self._labels("gt/person_labels", cam, frame)

    def part_labels(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W) uint8: 0 background, ``p + 1`` for body part ``p`` (skeleton.PARTS) of the
        person given by :meth:`person_labels` at the same pixel."""
        return self._labels("gt/part_labels", cam, frame)

    def depth(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W) float32 camera-frame z of the visible surface, metres; NaN = no surface."""
        return depth_to_metres(self._labels("gt/depth", cam, frame))

    def depth_mm(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W) uint16 depth as stored: millimetres, 0 = no surface."""
        return self._labels("gt/depth", cam, frame)

    def silhouette(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W) bool exact foreground of all actors."""
        return mask_to_bool(self._labels("gt/silhouettes", cam, frame))

    def frame_path(self, frame: int) -> Path:
        return self._seq.path_of("gt/frames", None, frame)

    def _load_npz(self, frame: int, keys: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        seq = self._seq
        seq._require_stream("gt/frames")
        p = self.frame_path(frame)
        if not p.is_file():
            raise SequenceError(f"{p}: missing ground-truth frame file")
        try:
            with np.load(p, allow_pickle=False) as z:
                names = list(z.files)
                want = names if keys is None else [k for k in keys if k in names]
                out = {k: z[k] for k in want}
        except SequenceError:
            raise
        except Exception as exc:  # noqa: BLE001 - zipfile/ValueError/OSError on corrupt files
            raise SequenceError(f"{p}: corrupt ground-truth file: {exc}") from None
        if keys is not None:
            for k in keys:
                if k in ("poses", "joints") and k not in out:
                    raise SequenceError(f"{p}: missing array {k!r} (has {sorted(names)})")
        return out

    def frame(self, frame: int) -> FrameTruth:
        """Ground truth of one frame (reads one npz file)."""
        seq = self._seq
        f = seq._frame_index(frame)
        arrays = self._load_npz(f)
        check_frame_arrays(arrays, seq.meta.n_actors, seq.meta.n_cameras, str(self.frame_path(f)))
        extra = {k: v for k, v in arrays.items() if k not in GT_FRAME_KEYS}
        return FrameTruth(f, arrays["poses"], arrays["joints"], arrays.get("markers"), arrays.get("marker_visible"), extra)

    def _stack(self, key: str, frames: Iterable[int] | None, tail: tuple[int, ...]) -> np.ndarray:
        """Stack array ``key`` over frames; ``tail`` is the per-frame shape (-1: any)."""
        seq = self._seq
        idx = range(seq.n_frames) if frames is None else [seq._frame_index(f) for f in frames]
        out: list[np.ndarray] = []
        for f in idx:
            a = self._load_npz(f, [key])
            if key not in a:
                raise SequenceError(f"{self.frame_path(f)}: missing array {key!r}")
            arr = a[key]
            if arr.ndim != len(tail) or any(t not in (-1, s) for t, s in zip(tail, arr.shape)):
                want = tuple("n" if t == -1 else t for t in tail)
                raise SequenceError(f"{self.frame_path(f)}: {key} must have shape {want}, got {arr.shape}")
            if out and arr.shape != out[0].shape:
                raise SequenceError(
                    f"{self.frame_path(f)}: {key} has shape {arr.shape}, other frames {out[0].shape}"
                )
            out.append(arr)
        if not out:
            return np.zeros((0,) + tuple(max(t, 0) for t in tail))
        return np.stack(out)

    def poses(self, frames: Iterable[int] | None = None) -> np.ndarray:
        """(n_frames, n_actors, 39) float64 pose vectors, read frame by frame (or the
        given frames, in the given order)."""
        return self._stack("poses", frames, (self._seq.n_actors, N_DOFS))

    def joints(self, frames: Iterable[int] | None = None) -> np.ndarray:
        """(n_frames, n_actors, 17, 3) float64 world joint positions, metres."""
        return self._stack("joints", frames, (self._seq.n_actors, N_JOINTS, 3))

    def markers(self, frames: Iterable[int] | None = None) -> np.ndarray:
        """(n_frames, n_actors, n_markers, 3) float64 world marker positions, metres."""
        return self._stack("markers", frames, (self._seq.n_actors, -1, 3))

    # ------------------------------------------------------------------ markers.json

    def markers_info(self) -> dict:
        """Contents of ``gt/markers.json``: ``{"names": [...], "actors": {actor:
        {"vertex_ids": [...], "offsets": [...]}}}`` (validated, cached)."""
        if self._markers_info is None:
            self._markers_info = read_markers_json(self._seq.path / MARKERS_FILE, self._seq.meta)
        return self._markers_info

    @property
    def marker_names(self) -> tuple[str, ...]:
        return tuple(self.markers_info()["names"])

    def marker_set(self, actor: int | str) -> Any:
        """The :class:`mhhi.markers.MarkerSet` of an actor (by index or name)."""
        from .markers import MarkerSet

        name = self._seq._actor_name(actor)
        d = self.markers_info()["actors"][name]
        return MarkerSet(np.asarray(d["vertex_ids"]), np.asarray(d["offsets"]))


def read_markers_json(path: Path, meta: SequenceMeta) -> dict:
    """Parse and check gt/markers.json; SequenceError naming ``path`` on any problem."""
    if not path.is_file():
        raise SequenceError(f"{path}: missing marker file")
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SequenceError(f"{path}: cannot parse: {exc}") from None
    check_markers_dict(d, meta, str(path))
    return d


def check_markers_dict(d: Any, meta: SequenceMeta, where: str) -> None:
    if not isinstance(d, Mapping):
        raise SequenceError(f"{where}: expected a JSON object with keys 'names' and 'actors'")
    unknown = [k for k in d if k not in ("names", "actors")]
    if unknown:
        raise SequenceError(f"{where}: unknown key {unknown[0]!r} (valid keys: names, actors)")
    names = d.get("names")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names) or len(set(names)) != len(names):
        raise SequenceError(f"{where}: 'names' must be a list of unique marker names")
    actors = d.get("actors")
    if not isinstance(actors, Mapping) or sorted(actors) != sorted(meta.actors):
        got = sorted(actors) if isinstance(actors, Mapping) else actors
        raise SequenceError(f"{where}: 'actors' must have one entry per actor {list(meta.actors)}, got {got}")
    for a, ad in actors.items():
        if not isinstance(ad, Mapping) or set(ad) - {"vertex_ids", "offsets"} or "vertex_ids" not in ad:
            raise SequenceError(f"{where}: actors[{a!r}] must be {{'vertex_ids': [...], 'offsets': [...]}}")
        vid = ad["vertex_ids"]
        if not isinstance(vid, list) or len(vid) != len(names) or not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in vid
        ):
            raise SequenceError(f"{where}: actors[{a!r}].vertex_ids must be {len(names)} non-negative integers")
        off = ad.get("offsets", [0.0] * len(names))
        if not isinstance(off, list) or len(off) != len(names) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in off
        ):
            raise SequenceError(f"{where}: actors[{a!r}].offsets must be {len(names)} numbers (metres)")


# --------------------------------------------------------------------------- Sequence


class Sequence:
    """A sequence folder opened for reading. Use :meth:`open`.

    Cameras may be given as an index or a name everywhere; frames are 0-based ints.
    """

    def __init__(self, path: str | os.PathLike, meta: SequenceMeta, rig: "Rig") -> None:
        self.path = Path(path)
        self.meta = meta
        self.rig = rig
        self._actors: dict[str, Any] = {}
        self._gt: GroundTruth | None = None

    # ------------------------------------------------------------------ opening

    @classmethod
    def open(cls, path: str | os.PathLike, *, check: bool = True) -> "Sequence":
        """Open a sequence: read meta.json and the calibration.

        With ``check`` (default) also verify the structure by listing directories (every
        camera folder of every declared stream present with exactly ``n_frames`` frame
        files, actors and background plates present); no image is decoded. Raises
        :class:`SequenceError` on the first error found (see :func:`validate_sequence`
        for the full report).
        """
        root = Path(path)
        if not root.is_dir():
            if root.exists():
                raise SequenceError(f"{root}: not a directory (a sequence is a folder with meta.json)")
            raise SequenceError(f"{root}: no such sequence folder")
        meta = SequenceMeta.load(root / META_FILE)
        rig = read_calibration(root, meta)
        seq = cls(root, meta, rig)
        if check:
            from .sequence_validate import structure_problems

            errs = [p for p in structure_problems(root, meta, rig) if p.severity == "error"]
            if errs:
                more = f" (and {len(errs) - 1} more problem(s); run `mhhi inspect {root}`)" if len(errs) > 1 else ""
                raise SequenceError(f"{errs[0].message}{more}")
        return seq

    # ------------------------------------------------------------------ basics

    @property
    def name(self) -> str:
        return self.meta.name

    @property
    def n_frames(self) -> int:
        return self.meta.n_frames

    def __len__(self) -> int:
        return self.meta.n_frames

    @property
    def fps(self) -> float:
        return self.meta.fps

    @property
    def duration(self) -> float:
        return self.meta.duration

    @property
    def cameras(self) -> list["Camera"]:
        return list(self.rig.cameras)

    @property
    def camera_names(self) -> tuple[str, ...]:
        return self.meta.cameras

    @property
    def n_cameras(self) -> int:
        return self.meta.n_cameras

    @property
    def actor_names(self) -> tuple[str, ...]:
        return self.meta.actors

    @property
    def n_actors(self) -> int:
        return self.meta.n_actors

    @property
    def streams(self) -> tuple[str, ...]:
        return tuple(self.meta.streams or ())

    @property
    def has_ground_truth(self) -> bool:
        return self.meta.has_ground_truth

    def has_stream(self, stream: str) -> bool:
        return stream in self.streams

    @property
    def has_backgrounds(self) -> bool:
        return (self.path / BACKGROUNDS_DIR).is_dir()

    def __repr__(self) -> str:
        return (
            f"Sequence({str(self.path)!r}, name={self.name!r}, n_frames={self.n_frames}, "
            f"cameras={len(self.camera_names)}, actors={list(self.actor_names)})"
        )

    # ------------------------------------------------------------------ indices and paths

    def camera_index(self, cam: int | str) -> int:
        """Index of a camera given by index or name; SequenceError listing the valid ones."""
        names = self.meta.cameras
        if isinstance(cam, str):
            try:
                return names.index(cam)
            except ValueError:
                raise SequenceError(f"{self.path}: no camera {cam!r}; cameras are {list(names)}") from None
        if isinstance(cam, (int, np.integer)) and not isinstance(cam, bool):
            i = int(cam)
            if not 0 <= i < len(names):
                raise FrameIndexError(
                    f"{self.path}: camera index {i} out of range; valid indices are 0..{len(names) - 1}"
                )
            return i
        raise SequenceError(f"camera must be an index or a name, got {cam!r}")

    def camera(self, cam: int | str) -> "Camera":
        return self.rig[self.camera_index(cam)]

    def _frame_index(self, frame: int) -> int:
        if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)):
            raise SequenceError(f"frame must be an integer, got {frame!r}")
        f = int(frame)
        if not 0 <= f < self.n_frames:
            raise FrameIndexError(
                f"{self.path}: frame {f} out of range; valid frames are 0..{self.n_frames - 1} "
                f"(n_frames={self.n_frames})"
            )
        return f

    def _require_stream(self, stream: str) -> None:
        if stream not in self.streams:
            spec = STREAMS.get(stream)
            if spec is not None and spec.ground_truth and not self.has_ground_truth:
                raise SequenceError(f"{self.path / META_FILE}: sequence has no ground truth (has_ground_truth is false)")
            raise SequenceError(
                f"{self.path / META_FILE}: sequence has no {stream!r} stream (streams: {list(self.streams)})"
            )

    def path_of(self, stream: str, cam: int | str | None, frame: int) -> Path:
        """Path of one frame file of a stream (no check that it exists)."""
        spec = STREAMS[stream]
        f = self._frame_index(frame)
        name = frame_file(f, self.meta.ext_of(stream))
        if spec.per_camera:
            return self.path / stream / self.meta.cameras[self.camera_index(cam)] / name
        return self.path / stream / name

    def background_path(self, cam: int | str) -> Path:
        return self.path / BACKGROUNDS_DIR / f"{self.meta.cameras[self.camera_index(cam)]}.png"

    def _read(self, stream: str, cam: int | str, frame: int) -> np.ndarray:
        self._require_stream(stream)
        i = self.camera_index(cam)
        p = self.path_of(stream, i, frame)
        arr = decode_file(p, STREAMS[stream].kind)
        return _check_size(arr, p, self.rig[i], self.path / CALIBRATION_DIR / INTRI_FILE)

    # ------------------------------------------------------------------ images

    def image(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W, 3) uint8 RGB colour image of camera ``cam`` at ``frame``."""
        return self._read("images", cam, frame)

    def silhouette(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W) bool foreground mask (``silhouettes/`` stream)."""
        return mask_to_bool(self._read("silhouettes", cam, frame))

    def background(self, cam: int | str) -> np.ndarray:
        """(H, W, 3) uint8 RGB clean background plate of a camera."""
        i = self.camera_index(cam)
        p = self.background_path(i)
        if not p.parent.is_dir():
            raise SequenceError(f"{p.parent}: sequence has no background plates")
        arr = decode_file(p, "color")
        return _check_size(arr, p, self.rig[i], self.path / CALIBRATION_DIR / INTRI_FILE)

    @property
    def gt(self) -> GroundTruth:
        """Ground-truth accessor; SequenceError when the sequence has none."""
        if not self.has_ground_truth:
            raise SequenceError(f"{self.path / META_FILE}: sequence has no ground truth (has_ground_truth is false)")
        if self._gt is None:
            self._gt = GroundTruth(self)
        return self._gt

    # ------------------------------------------------------------------ actors

    def _actor_name(self, actor: int | str) -> str:
        names = self.meta.actors
        if isinstance(actor, str):
            if actor not in names:
                raise SequenceError(f"{self.path}: no actor {actor!r}; actors are {list(names)}")
            return actor
        if isinstance(actor, (int, np.integer)) and not isinstance(actor, bool) and 0 <= int(actor) < len(names):
            return names[int(actor)]
        raise SequenceError(f"{self.path}: actor must be a name or an index 0..{len(names) - 1}, got {actor!r}")

    def actor_path(self, actor: int | str) -> Path:
        return self.path / ACTORS_DIR / self._actor_name(actor)

    def actor(self, actor: int | str) -> Any:
        """Load one actor (``mhhi.actor.Actor.load``), cached."""
        name = self._actor_name(actor)
        if name not in self._actors:
            from .actor import Actor

            folder = self.path / ACTORS_DIR / name
            if not folder.is_dir():
                raise SequenceError(f"{folder}: missing actor folder")
            try:
                a = Actor.load(folder)
            except SequenceError:
                raise
            except Exception as exc:  # noqa: BLE001
                raise SequenceError(f"{folder}: cannot load actor: {exc}") from exc
            if getattr(a, "name", name) != name:
                raise SequenceError(f"{folder}: actor folder holds actor {a.name!r}, expected {name!r}")
            self._actors[name] = a
        return self._actors[name]

    @property
    def actors(self) -> list[Any]:
        """All actors in meta order (loaded on first access)."""
        return [self.actor(n) for n in self.meta.actors]

    # ------------------------------------------------------------------ reporting

    def validate(self, *, deep: bool = False) -> "ValidationReport":
        from .sequence_validate import validate_sequence

        return validate_sequence(self.path, deep=deep)

    def disk_usage(self) -> tuple[int, int]:
        """(bytes, files) under the sequence folder."""
        total = n = 0
        for dirpath, _dirs, files in os.walk(self.path):
            for f in files:
                try:
                    total += os.stat(os.path.join(dirpath, f)).st_size
                    n += 1
                except OSError:
                    pass
        return total, n

    def summary(self, *, deep: bool = False, report: "ValidationReport | None" = None) -> str:
        """Text shown by ``mhhi inspect``: name, frames, cameras, actors, ground truth,
        generator, size on disk and the validation result."""
        from .sequence_validate import summary_text

        return summary_text(self, report if report is not None else self.validate(deep=deep))


def open_sequence(path: str | os.PathLike, *, check: bool = True) -> Sequence:
    """Same as :meth:`Sequence.open`."""
    return Sequence.open(path, check=check)


_LAZY = {
    "ValidationReport": "sequence_validate",
    "Problem": "sequence_validate",
    "validate_sequence": "sequence_validate",
    "inspect_sequence": "sequence_validate",
    "SequenceWriter": "sequence_writer",
}


def __getattr__(name: str) -> Any:  # lazy re-exports (avoid import cycles)
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{mod}", __package__), name)


__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "STREAMS",
    "FrameIndexError",
    "FrameTruth",
    "GeneratorInfo",
    "GroundTruth",
    "Problem",
    "Sequence",
    "SequenceError",
    "SequenceMeta",
    "SequenceWriter",
    "ValidationReport",
    "frame_file",
    "inspect_sequence",
    "open_sequence",
    "read_calibration",
    "validate_sequence",
]
