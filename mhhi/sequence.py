"""The lazy reader of the on-disk sequence format.

A sequence is a folder (``docs/format.md`` is the reference)::

    SEQ/meta.json                               SequenceMeta (mhhi.sequence_meta)
    SEQ/calibration/intri.yml, extri.yml        EasyMocap pair (mhhi.calibration_io)
    SEQ/actors/<actor>/                         Actor.save / Actor.load
    SEQ/backgrounds/<cam>.png                   optional clean plates
    SEQ/<stream>/<cam>/<frame:06d>.<ext>        per-camera, per-frame images
    SEQ/gt/...                                  ground truth (mhhi.ground_truth)

``Sequence.open(path)`` reads ``meta.json`` and the calibration, and (by default) checks
the folder structure by *listing* directories; nothing else is read until asked for,
and every accessor reads exactly one file, through :func:`decode_file`. Problems raise
:class:`SequenceError` (a ``ValueError``) whose message names the offending file.

``seq.without_ground_truth(tracker)`` is the :class:`SequenceView` a tracker that does not declare
``uses_ground_truth`` gets: the same reader with the ground truth withheld.

A sequence whose ground truth is stored apart (``SEQ/gt-apart.json`` instead of ``gt/``, as in the
public part of a hidden benchmark release) opens as one without ground truth
(``has_ground_truth`` False, ``gt`` refused saying where it went);
``Sequence.open(path, gt_root=FOLDER)`` reads its ``gt/`` from ``FOLDER/gt/`` instead.

The metadata is :mod:`mhhi.sequence_meta` and the ground truth :mod:`mhhi.ground_truth`
(their names a reader needs are re-exported here); writing is :mod:`mhhi.sequence_writer`,
validation and ``mhhi inspect`` :mod:`mhhi.sequence_validate`.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .limits import check_image_size as limit_image_size
from .ground_truth import GT_APART_FILE, FrameTruth, GroundTruth, read_gt_apart
from .sequence_meta import (
    ACTORS_DIR,
    BACKGROUNDS_DIR,
    CALIBRATION_DIR,
    EXTRI_FILE,
    GT_DIR,
    INTRI_FILE,
    META_FILE,
    STREAMS,
    FrameIndexError,
    GeneratorInfo,
    SequenceError,
    SequenceMeta,
    frame_file,
    mask_to_bool,
)

if TYPE_CHECKING:  # pragma: no cover
    from .actor import Actor
    from .camera import Camera
    from .rig import Rig
    from .sequence_validate import ValidationReport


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


def header_size(data: bytes, ext: str) -> tuple[int, int] | None:
    """``(width, height)`` from a PNG's IHDR chunk or a JPEG's start-of-frame segment, read
    from the bytes without decoding; None when the header cannot be read (the decoder then
    reports the damage)."""
    if ext == "png":
        if len(data) >= 24 and data[12:16] == b"IHDR":
            return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        return None
    if ext in ("jpg", "jpeg"):
        i = 2
        while i + 4 <= len(data):
            if data[i] != 0xFF:
                return None
            marker = data[i + 1]
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # markers without a length
                i += 2
                continue
            n = int.from_bytes(data[i + 2:i + 4], "big")
            # SOF0..SOF15 except DHT (C4), JPG (C8) and DAC (CC): height, then width
            if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC) and i + 9 <= len(data):
                return int.from_bytes(data[i + 7:i + 9], "big"), int.from_bytes(data[i + 5:i + 7], "big")
            i += 2 + n
    return None


def decode_file(path: Path, kind: str, expect: "tuple[tuple[int, int], str] | None" = None) -> np.ndarray:
    """Read and decode one image file as stored (no unit conversion).

    kind: ``"color"`` -> (H, W, 3) uint8 RGB; ``"mask"``/``"label"`` -> (H, W) uint8;
    ``"depth"`` -> (H, W) uint16. Raises SequenceError naming ``path`` when the file is
    missing, truncated, undecodable or of the wrong dtype/channels, and *before decoding*
    when its header gives a size above :mod:`mhhi.limits` or, with ``expect = ((width,
    height), why)``, another size than expected (``why`` says who expects it).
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
    size = header_size(data, ext)
    if size is not None:
        if expect is not None and size != tuple(expect[0]):
            raise SequenceError(f"{path}: image is {size[0]}x{size[1]} but {expect[1]} is "
                                f"{expect[0][0]}x{expect[0][1]} (read from the file's header, not decoded)")
        try:
            limit_image_size(size[0], size[1], f"{path}: image")
        except ValueError as exc:
            raise SequenceError(f"{exc} (read from the file's header, not decoded)") from None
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


def expected_size(cam: "Camera", calib: Path) -> tuple[tuple[int, int], str]:
    """``decode_file``'s ``expect`` for an image of camera ``cam`` of calibration ``calib``."""
    return (cam.width, cam.height), f"the calibration ({calib}) says camera {cam.name!r}"


def check_image_size(arr: np.ndarray, path: Path, cam: "Camera", calib: Path) -> np.ndarray:
    """``arr`` unchanged when its size is the calibration's size of ``cam``, else a
    SequenceError naming ``path`` and the calibration file ``calib``."""
    h, w = arr.shape[:2]
    if (w, h) != (cam.width, cam.height):
        raise SequenceError(
            f"{path}: image is {w}x{h} but the calibration ({calib}) says camera "
            f"{cam.name!r} is {cam.width}x{cam.height}"
        )
    return arr


# --------------------------------------------------------------------------- calibration


def read_calibration(path: str | os.PathLike, meta: SequenceMeta, folder: str = CALIBRATION_DIR) -> "Rig":
    """Read ``calibration/`` (or ``folder``, e.g. ``gt/calibration``) of a sequence and return
    the rig in ``meta.cameras`` order.

    Raises SequenceError naming the file when a file is missing or unreadable, a camera's
    parameters have the wrong shape, or the camera names differ from ``meta.cameras``.
    """
    from .calibration_io import read_easymocap
    from .rig import Rig

    root = Path(path)
    folder = root / folder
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


# --------------------------------------------------------------------------- Sequence


class Sequence:
    """A sequence folder opened for reading. Use :meth:`open`.

    Cameras may be given as an index or a name everywhere; frames are 0-based ints.
    """

    def __init__(self, path: str | os.PathLike, meta: SequenceMeta, rig: "Rig", *,
                 gt_root: str | os.PathLike | None = None) -> None:
        self.path = Path(path)
        self.meta = meta
        self.rig = rig
        #: the folder whose ``gt/`` holds the ground truth: ``path``, or the one given to :meth:`open`
        self.gt_root = Path(gt_root) if gt_root is not None else self.path
        self._gt_elsewhere = gt_root is not None
        #: whether the folder says its ground truth is stored apart (``gt-apart.json``)
        self.gt_stored_apart = (self.path / GT_APART_FILE).is_file()
        self._actors: dict[str, "Actor"] = {}
        self._gt: GroundTruth | None = None

    # ------------------------------------------------------------------ opening

    @classmethod
    def open(cls, path: str | os.PathLike, *, check: bool = True, gt_root: str | os.PathLike | None = None) -> "Sequence":
        """Open a sequence: read meta.json and the calibration.

        With ``check`` (default) also verify the structure by listing directories (every
        camera folder of every declared stream present with exactly ``n_frames`` frame
        files, actors and background plates present); no image is decoded. Raises
        :class:`SequenceError` on the first error found (see
        :func:`mhhi.sequence_validate.validate_sequence` for the full report).

        ``gt_root``: a folder holding this sequence's ``gt/`` (its ground truth stored apart);
        the sequence must declare ``has_ground_truth`` and hold no ``gt/`` of its own.
        """
        root = Path(path)
        if not root.is_dir():
            if root.exists():
                raise SequenceError(f"{root}: not a directory (a sequence is a folder with meta.json)")
            raise SequenceError(f"{root}: no such sequence folder")
        meta = SequenceMeta.load(root / META_FILE)
        rig = read_calibration(root, meta)
        if gt_root is not None:
            gt_root = Path(gt_root)
            if not meta.has_ground_truth:
                raise SequenceError(f"{root / META_FILE}: has_ground_truth is false, so there is no ground truth to "
                                    f"read from {gt_root}")
            if (root / GT_DIR).exists():
                raise SequenceError(f"{root / GT_DIR}: the sequence holds its own ground truth; a gt root ({gt_root}) "
                                    "is for a sequence whose ground truth is stored apart")
            if not (gt_root / GT_DIR).is_dir():
                raise SequenceError(f"{gt_root}: no {GT_DIR}/ folder here (the ground truth of {root})")
        seq = cls(root, meta, rig, gt_root=gt_root)
        if check:
            from .sequence_validate import structure_problems

            errs = [p for p in structure_problems(root, meta, rig, gt_root=gt_root) if p.severity == "error"]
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
        """``meta.has_ground_truth``, unless the ground truth is stored apart and was not given
        (:meth:`open` with ``gt_root``)."""
        return self.meta.has_ground_truth and (not self.gt_stored_apart or self._gt_elsewhere)

    def _no_ground_truth(self) -> str:
        if self.meta.has_ground_truth and self.gt_stored_apart:
            try:
                info = read_gt_apart(self.path) or {}
            except SequenceError as exc:
                info = {"problem": str(exc)}
            where = ", ".join(f"{k} {info[k]}" for k in ("release", "suite", "sequence") if k in info)
            return (f"{self.path / GT_APART_FILE}: the ground truth of this sequence is stored apart"
                    + (f" ({where})" if where else "")
                    + "; give the folder that holds it: mhhi score SEQ RUN --gt-from HIDDEN_DIR (Python: "
                      "Sequence.open(SEQ, gt_root=FOLDER_WITH_GT))")
        return f"{self.path / META_FILE}: sequence has no ground truth (has_ground_truth is false)"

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

    def frame_index(self, frame: int) -> int:
        """``frame`` as an int; FrameIndexError naming the valid range when outside it."""
        if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)):
            raise SequenceError(f"frame must be an integer, got {frame!r}")
        f = int(frame)
        if not 0 <= f < self.n_frames:
            raise FrameIndexError(
                f"{self.path}: frame {f} out of range; valid frames are 0..{self.n_frames - 1} "
                f"(n_frames={self.n_frames})"
            )
        return f

    def require_stream(self, stream: str) -> None:
        """SequenceError naming meta.json unless the sequence declares ``stream``."""
        if stream not in self.streams:
            spec = STREAMS.get(stream)
            if spec is not None and spec.ground_truth and not self.has_ground_truth:
                raise SequenceError(self._no_ground_truth())
            raise SequenceError(
                f"{self.path / META_FILE}: sequence has no {stream!r} stream (streams: {list(self.streams)})"
            )

    def path_of(self, stream: str, cam: int | str | None, frame: int) -> Path:
        """Path of one frame file of a stream (no check that it exists)."""
        spec = STREAMS[stream]
        f = self.frame_index(frame)
        name = frame_file(f, self.meta.ext_of(stream))
        base = self.gt_root if spec.ground_truth else self.path
        if spec.per_camera:
            return base / stream / self.meta.cameras[self.camera_index(cam)] / name
        return base / stream / name

    def background_path(self, cam: int | str) -> Path:
        return self.path / BACKGROUNDS_DIR / f"{self.meta.cameras[self.camera_index(cam)]}.png"

    def read_stream(self, stream: str, cam: int | str, frame: int) -> np.ndarray:
        """One frame file of a per-camera stream, decoded as stored (:func:`decode_file`, no
        unit conversion) and checked against the calibrated image size."""
        self.require_stream(stream)
        i = self.camera_index(cam)
        p = self.path_of(stream, i, frame)
        calib = self.path / CALIBRATION_DIR / INTRI_FILE
        arr = decode_file(p, STREAMS[stream].kind, expect=expected_size(self.rig[i], calib))
        return check_image_size(arr, p, self.rig[i], calib)

    # ------------------------------------------------------------------ images

    def image(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W, 3) uint8 RGB colour image of camera ``cam`` at ``frame``."""
        return self.read_stream("images", cam, frame)

    def silhouette(self, cam: int | str, frame: int) -> np.ndarray:
        """(H, W) bool foreground mask (``silhouettes/`` stream)."""
        return mask_to_bool(self.read_stream("silhouettes", cam, frame))

    def background(self, cam: int | str) -> np.ndarray:
        """(H, W, 3) uint8 RGB clean background plate of a camera."""
        i = self.camera_index(cam)
        p = self.background_path(i)
        if not p.parent.is_dir():
            raise SequenceError(f"{p.parent}: sequence has no background plates")
        calib = self.path / CALIBRATION_DIR / INTRI_FILE
        arr = decode_file(p, "color", expect=expected_size(self.rig[i], calib))
        return check_image_size(arr, p, self.rig[i], calib)

    @property
    def gt(self) -> GroundTruth:
        """Ground-truth accessor; SequenceError when the sequence has none (or it is stored apart
        and was not given: the message says so)."""
        if not self.has_ground_truth:
            raise SequenceError(self._no_ground_truth())
        if self._gt is None:
            self._gt = GroundTruth(self)
        return self._gt

    def without_ground_truth(self, tracker: str = "tracker") -> "SequenceView":
        """This sequence as a tracker that does not declare ``uses_ground_truth`` sees it: a
        :class:`SequenceView` (no ``gt``, no ground-truth streams, actors shared with this one)."""
        view = SequenceView(self.path, self.meta, self.rig, tracker=tracker)
        view._actors = self._actors
        return view

    # ------------------------------------------------------------------ actors

    def actor_name(self, actor: int | str) -> str:
        """Name of an actor given by name or index; SequenceError listing the valid ones."""
        names = self.meta.actors
        if isinstance(actor, str):
            if actor not in names:
                raise SequenceError(f"{self.path}: no actor {actor!r}; actors are {list(names)}")
            return actor
        if isinstance(actor, (int, np.integer)) and not isinstance(actor, bool) and 0 <= int(actor) < len(names):
            return names[int(actor)]
        raise SequenceError(f"{self.path}: actor must be a name or an index 0..{len(names) - 1}, got {actor!r}")

    def actor_path(self, actor: int | str) -> Path:
        return self.path / ACTORS_DIR / self.actor_name(actor)

    def actor(self, actor: int | str) -> "Actor":
        """Load one actor (``mhhi.actor.Actor.load``), cached."""
        name = self.actor_name(actor)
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
    def actors(self) -> list["Actor"]:
        """All actors in meta order (loaded on first access)."""
        return [self.actor(n) for n in self.meta.actors]

    # ------------------------------------------------------------------ reporting

    def validate(self, *, deep: bool = False) -> "ValidationReport":
        from .sequence_validate import validate_sequence

        return validate_sequence(self.path, deep=deep, gt_root=self.gt_root if self._gt_elsewhere else None)

    def disk_usage(self) -> tuple[int, int]:
        """(bytes, files) under the sequence folder."""
        return _disk_usage(self.path)

    def summary(self, *, deep: bool = False, report: "ValidationReport | None" = None) -> str:
        """Text shown by ``mhhi inspect``: name, frames, cameras, actors, ground truth,
        generator, size on disk and the validation result."""
        from .sequence_validate import summary_text

        return summary_text(self, report if report is not None else self.validate(deep=deep))


class GroundTruthWithheldError(AttributeError):
    """``view.gt`` of a :class:`SequenceView`: the ground truth is withheld from this tracker."""


class SequenceView(Sequence):
    """A sequence with its ground truth withheld, as the driver gives it to a tracker that does
    not declare ``uses_ground_truth`` (:meth:`Sequence.without_ground_truth`).

    It reads images, silhouettes, background plates, the calibration and the actors as
    :class:`Sequence` does. It has no ``gt`` (``hasattr(view, "gt")`` is False; reading it raises
    :class:`GroundTruthWithheldError` naming the tracker); its ``meta`` says
    ``has_ground_truth = False``, lists no ground-truth stream and has no ``generator`` (a
    synthetic sequence's recipe and seed); ``path_of``, ``read_stream`` and ``require_stream``
    refuse the ``gt/`` streams; ``validate`` and ``summary`` (which read ``gt/``) are refused;
    ``disk_usage`` leaves ``gt/`` out. No method returns or opens a path under ``gt/``. ``path`` is
    the sequence folder, so a tracker that wants to can still open ``gt/`` files by path: the
    driver detects that (:class:`mhhi.ground_truth.GroundTruthGuard`).
    """

    def __init__(self, path: str | os.PathLike, meta: SequenceMeta, rig: "Rig", *, tracker: str = "tracker") -> None:
        import dataclasses

        own = dataclasses.replace(meta, has_ground_truth=False, generator=None,
                                  streams=tuple(s for s in (meta.streams or ()) if not STREAMS[s].ground_truth))
        super().__init__(path, own, rig)
        self.tracker = tracker
        del self._gt

    def _withheld(self) -> str:
        return (f"ground truth is withheld from tracker {self.tracker!r}; declare uses_ground_truth = True on its class "
                "to read it (the oracle baselines do)")

    @property
    def gt(self) -> GroundTruth:
        raise GroundTruthWithheldError(f"{self.path}: seq.gt: {self._withheld()}")

    def without_ground_truth(self, tracker: str | None = None) -> "SequenceView":
        view = SequenceView(self.path, self.meta, self.rig, tracker=tracker or self.tracker)
        view._actors = self._actors
        return view

    def _refuse_gt_stream(self, stream: str) -> None:
        spec = STREAMS.get(stream)
        if spec is not None and spec.ground_truth:
            raise SequenceError(f"{self.path}: stream {stream!r}: {self._withheld()}")

    def require_stream(self, stream: str) -> None:
        self._refuse_gt_stream(stream)
        super().require_stream(stream)

    def path_of(self, stream: str, cam: int | str | None, frame: int) -> Path:
        self._refuse_gt_stream(stream)
        return super().path_of(stream, cam, frame)

    def validate(self, *, deep: bool = False) -> "ValidationReport":
        raise SequenceError(f"{self.path}: validation reads gt/; {self._withheld()}")

    def summary(self, *, deep: bool = False, report: "ValidationReport | None" = None) -> str:
        raise SequenceError(f"{self.path}: the summary reads gt/; {self._withheld()}")

    def disk_usage(self) -> tuple[int, int]:
        """(bytes, files) under the sequence folder, ``gt/`` left out."""
        return _disk_usage(self.path, skip=GT_DIR)

    def __repr__(self) -> str:
        return super().__repr__().replace("Sequence(", "SequenceView(", 1)[:-1] + f", ground truth withheld from {self.tracker!r})"


def open_sequence(path: str | os.PathLike, *, check: bool = True, gt_root: str | os.PathLike | None = None) -> Sequence:
    """Same as :meth:`Sequence.open`."""
    return Sequence.open(path, check=check, gt_root=gt_root)


__all__ = [
    "FrameIndexError",
    "FrameTruth",
    "GeneratorInfo",
    "GroundTruth",
    "GroundTruthWithheldError",
    "Sequence",
    "SequenceError",
    "SequenceMeta",
    "SequenceView",
    "check_image_size",
    "decode_file",
    "expected_size",
    "header_size",
    "open_sequence",
    "read_calibration",
]


def _disk_usage(root: Path, skip: str | None = None) -> tuple[int, int]:
    """(bytes, files) under ``root``, its top-level folder ``skip`` left out."""
    total = n = 0
    for dirpath, dirs, files in os.walk(root):
        if skip is not None and Path(dirpath) == Path(root) and skip in dirs:
            dirs.remove(skip)
        for f in files:
            try:
                total += os.stat(os.path.join(dirpath, f)).st_size
                n += 1
            except OSError:
                pass
    return total, n
