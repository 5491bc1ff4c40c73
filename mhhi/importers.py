"""Real multi-view captures in: EasyMocap, Pose2Sim and CMU Panoptic folders to a sequence folder.

:func:`find_capture` reads a capture's calibration (:func:`mhhi.calibration_io.read_rig`'s
readers) and matches its cameras by name to one video file or image folder each;
:func:`import_capture` extracts the chosen frames once into ``images/`` (OpenCV), writes the
sequence without ground truth (``mhhi.sequence_writer.SequenceWriter``) and, given a
segmentation function, ``backgrounds/`` and ``silhouettes/`` against a plate per camera (given,
or the per-pixel median of the extracted frames). ``mhhi import`` (``mhhi/app/import_cmd.py``)
is the command; docs/format.md "Imported captures" is the reference.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence as SequenceABC

import numpy as np

from .atomic import atomic_write_bytes
from .calibration_io import CalibrationError, read_easymocap, read_panoptic, read_pose2sim
from .rig import Rig
from .sequence_meta import ACTORS_DIR, META_FILE, SequenceError, SequenceMeta

FORMATS: tuple[str, ...] = ("easymocap", "pose2sim", "panoptic")
#: file name endings taken for videos (case-insensitive)
VIDEO_EXTS: tuple[str, ...] = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".mpg", ".mpeg", ".webm")
#: file name endings taken for frames of an image folder and for background plates
FRAME_EXTS: tuple[str, ...] = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")
#: leading name parts dropped when matching a video to a camera (``vid_cam1``, ``hd_00_03``)
SOURCE_PREFIXES: tuple[str, ...] = ("vid", "video", "hd")
#: default number of frames whose per-pixel median is a camera's plate when none is given
PLATE_FRAMES = 50
#: a silhouette with less than this share of foreground pixels counts as empty (warning)
EMPTY_SILHOUETTE = 1e-3

#: ``segment(image, plate) -> (H, W) bool`` foreground; both (H, W, 3) uint8 RGB
SegmentFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


class CaptureImportError(ValueError):
    """A capture cannot be imported; the message names the file, folder, camera or option."""


# --------------------------------------------------------------------------- name matching


def name_key(name: str) -> tuple[str, ...]:
    """The key a camera name and a video's file stem are matched by: lower case, split into
    runs of letters and of digits (numbers without leading zeros), a leading ``vid``/``video``/
    ``hd`` part dropped. ``cam_01``, ``cam01``, ``vid_cam1`` -> ``("cam", "1")``; ``hd_00_03``,
    ``00_03`` -> ``("0", "3")``."""
    parts = re.findall(r"[a-z]+|\d+", name.lower())
    parts = [str(int(p)) if p.isdigit() else p for p in parts]
    if len(parts) > 1 and parts[0] in SOURCE_PREFIXES:
        parts = parts[1:]
    return tuple(parts)


def match_sources(cameras: SequenceABC[str], sources: dict[str, Path], where: str) -> tuple[dict[str, Path], list[str]]:
    """Match each camera to the source whose name (file stem) equals it, else whose
    :func:`name_key` equals its key. Returns ``({camera: path}, unmatched source names)``;
    one CaptureImportError listing every camera without a source (and the unmatched sources)
    or every ambiguous match. ``where`` names the folder(s) in messages."""
    out: dict[str, Path] = {}
    missing, ambiguous = [], []
    used: set[str] = set()
    for cam in cameras:
        if cam in sources:
            hits = [cam]
        else:
            hits = [s for s in sources if name_key(s) == name_key(cam)]
        if len(hits) == 1:
            out[cam] = sources[hits[0]]
            used.add(hits[0])
        elif hits:
            ambiguous.append(f"{cam!r} matches {sorted(hits)}")
        else:
            missing.append(cam)
    rest = sorted(set(sources) - used)
    if ambiguous:
        raise CaptureImportError(f"{where}: ambiguous video names: " + "; ".join(ambiguous) + " (rename them)")
    if missing:
        raise CaptureImportError(
            f"{where}: no video or image folder for calibrated camera(s) {missing}; "
            f"unmatched sources there: {rest or 'none'} (a source matches a camera by name: "
            f"cam_01 = cam01.mp4 = vid_cam1.avi; pass --cameras to import a subset)")
    return out, rest


# --------------------------------------------------------------------------- sources


def _natural_key(name: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


@dataclass
class CameraSource:
    """One camera's frames: a video file (``kind == "video"``) or a folder of image files
    (``"images"``, frames in natural name order)."""

    camera: str
    path: Path
    kind: str
    _files: list[Path] | None = field(default=None, repr=False)

    @property
    def files(self) -> list[Path]:
        if self._files is None:
            self._files = sorted((p for p in self.path.iterdir() if not p.name.startswith(".") and p.is_file()
                                  and p.suffix.lower() in FRAME_EXTS), key=lambda p: _natural_key(p.name))
        return self._files

    def _open(self):
        import cv2

        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise CaptureImportError(f"{self.path}: OpenCV cannot open this video (camera {self.camera!r})")
        return cap

    def count(self) -> int:
        """Number of frames: the video's frame count (decoded to the end when the container
        does not say), or the number of image files."""
        if self.kind == "images":
            return len(self.files)
        import cv2

        cap = self._open()
        try:
            n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            if n <= 0:
                n = 0
                while cap.grab():
                    n += 1
            return n
        finally:
            cap.release()

    def fps(self) -> float | None:
        """The video's frame rate (None for image folders or when the container has none)."""
        if self.kind == "images":
            return None
        import cv2

        cap = self._open()
        try:
            f = float(cap.get(cv2.CAP_PROP_FPS))
        finally:
            cap.release()
        return f if math.isfinite(f) and f > 0 else None

    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the frames (the first image of a folder)."""
        if self.kind == "images":
            if not self.files:
                raise CaptureImportError(f"{self.path}: no image files ({', '.join(FRAME_EXTS)}) for camera {self.camera!r}")
            return _read_color(self.files[0]).shape[1::-1]
        import cv2

        cap = self._open()
        try:
            return int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        finally:
            cap.release()

    def frames(self, indices: SequenceABC[int], skip: Callable[[int], bool] = lambda k: False
               ) -> Iterator[tuple[int, np.ndarray | None, bytes | None]]:
        """For the ``k``-th of ``indices`` (increasing source frame numbers): ``(k, BGR image,
        file bytes or None)``; ``(k, None, None)`` where ``skip(k)`` (not decoded). Raises
        CaptureImportError naming the camera when the source ends first."""
        if self.kind == "images":
            for k, i in enumerate(indices):
                if i >= len(self.files):
                    self._short(i, len(self.files))
                if skip(k):
                    yield k, None, None
                    continue
                data = self.files[i].read_bytes()
                yield k, _decode(data, self.files[i]), data
            return
        cap = self._open()
        try:
            pos = 0
            for k, i in enumerate(indices):
                while pos < i:
                    if not cap.grab():
                        self._short(i, pos)
                    pos += 1
                if skip(k):
                    ok, img = cap.grab(), None
                else:
                    ok, img = cap.read()
                if not ok:
                    self._short(i, pos)
                pos += 1
                yield k, img, None
        finally:
            cap.release()

    def _short(self, wanted: int, have: int):
        raise CaptureImportError(f"camera {self.camera!r}: {self.path} ends after {have} frame(s); "
                                 f"frame {wanted} was needed (pass a smaller --frames)")


def _decode(data: bytes, path: Path) -> np.ndarray:
    import cv2

    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise CaptureImportError(f"{path}: OpenCV cannot decode this image")
    return img


def _read_color(path: Path) -> np.ndarray:
    """(H, W, 3) uint8 BGR of an image file."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CaptureImportError(f"{path}: cannot read: {exc}") from None
    return _decode(data, path)


def _list_sources(folder: Path, *, videos: bool = True, image_folders: bool = True) -> dict[str, Path]:
    """``{name: path}`` of the videos (by stem) and image folders (by name) in ``folder``."""
    out: dict[str, Path] = {}
    if not folder.is_dir():
        return out
    for p in sorted(folder.iterdir()):
        if p.name.startswith("."):
            continue
        if videos and p.is_file() and p.suffix.lower() in VIDEO_EXTS:
            out.setdefault(p.stem, p)
        elif image_folders and p.is_dir():
            out.setdefault(p.name, p)
    return out


# --------------------------------------------------------------------------- finding a capture


@dataclass
class Capture:
    """A capture found on disk: its format, folder, calibration file, the rig (cameras in
    import order, metres) and one :class:`CameraSource` per camera; ``warnings`` (sources
    without a calibrated camera) for the caller to print."""

    format: str
    source: Path
    calibration: Path
    rig: Rig
    sources: dict[str, CameraSource]
    warnings: list[str] = field(default_factory=list)

    @property
    def cameras(self) -> list[str]:
        return list(self.rig.names)


def _one(paths: list[Path], what: str, where: Path) -> Path | None:
    if len(paths) > 1:
        raise CaptureImportError(f"{where}: several {what} files {[p.name for p in paths]}; choose one with --calibration FILE")
    return paths[0] if paths else None


def _glob_ci(folder: Path, pattern: str) -> list[Path]:
    rx = re.compile(pattern, re.IGNORECASE)
    return sorted(p for p in folder.iterdir() if p.is_file() and rx.fullmatch(p.name)) if folder.is_dir() else []


def _pose2sim_calibration(src: Path) -> Path:
    tried = [src / "calibration", src / "calib-2d", src, src.parent / "calibration"]
    for folder in tried:
        hit = _one(_glob_ci(folder, r"calib.*\.toml"), "Calib*.toml", folder)
        if hit is not None:
            return hit
    raise CaptureImportError(f"{src}: no Pose2Sim calibration Calib*.toml in "
                             + ", ".join(str(t) for t in tried) + " (or pass --calibration FILE)")


def find_capture(fmt: str, source: str | os.PathLike, *, calibration: str | os.PathLike | None = None,
                 cameras: SequenceABC[str] | None = None) -> Capture:
    """Find a capture of format ``fmt`` (:data:`FORMATS`) in the folder ``source``.

    * ``easymocap``: ``SOURCE/intri.yml`` + ``extri.yml``; frames from ``SOURCE/images/<cam>/``
      (image files) where present, else ``SOURCE/videos/<cam>.<video>``. Image sizes missing from
      ``intri.yml`` are taken from the frames.
    * ``pose2sim``: a project (trial) folder: ``calibration/Calib*.toml`` (also ``calib-2d/``,
      the folder itself, or the parent's ``calibration/`` of a batch session); ``videos/`` (or the
      older ``raw-2d/``) with one video or image folder per camera.
    * ``panoptic``: ``SOURCE/calibration_<seq>.json`` (its ``hd`` cameras, metres, Z up) and
      ``SOURCE/hdVideos/hd_00_XX.mp4``.

    ``calibration`` overrides the calibration file (or EasyMocap folder); ``cameras`` picks and
    orders a subset (default: every calibrated camera, in the calibration's order). Cameras are
    matched to sources by :func:`match_sources`; each source's frame size must be its
    calibration's. Raises CaptureImportError naming what is missing or wrong.
    """
    if fmt not in FORMATS:
        raise CaptureImportError(f"unknown capture format {fmt!r}; expected one of {', '.join(FORMATS)}")
    src = Path(source)
    if not src.is_dir():
        raise CaptureImportError(f"{src}: capture folder does not exist" if not src.exists() else f"{src}: not a folder")
    calib = Path(calibration) if calibration is not None else None
    if fmt == "easymocap":
        calib = calib if calib is not None else src
        if calib.is_file():
            calib = calib.parent
        if not ((calib / "intri.yml").is_file() and (calib / "extri.yml").is_file()):
            raise CaptureImportError(f"{calib}: missing EasyMocap calibration intri.yml + extri.yml")
        found = _list_sources(src / "videos", image_folders=False)
        found.update(_list_sources(src / "images", videos=False))  # image folders win over videos
        where = f"{src / 'images'} / {src / 'videos'}"
    elif fmt == "pose2sim":
        calib = calib if calib is not None else _pose2sim_calibration(src)
        vids = next((d for d in (src / "videos", src / "raw-2d") if d.is_dir()), None)
        if vids is None:
            raise CaptureImportError(f"{src}: no Pose2Sim videos/ (or raw-2d/) folder")
        found, where = _list_sources(vids), str(vids)
    else:
        if calib is None:
            calib = _one(_glob_ci(src, r"calibration_.*\.json"), "calibration_*.json", src)
            if calib is None:
                raise CaptureImportError(f"{src}: no Panoptic calibration_<seq>.json (or pass --calibration FILE)")
        vids = src / "hdVideos"
        if not vids.is_dir():
            raise CaptureImportError(f"{src}: no Panoptic hdVideos/ folder")
        found, where = _list_sources(vids, image_folders=False), str(vids)
    if not calib.exists():
        raise CaptureImportError(f"{calib}: calibration does not exist")
    if not found:
        raise CaptureImportError(f"{where}: no videos ({', '.join(VIDEO_EXTS)}) or image folders")

    def size_from_frames(name: str, placeholder=None):
        """A camera's frame size for an intri.yml without W_/H_; for a camera without frames the
        placeholder: it is reported by match_sources, or not imported."""
        hit = found.get(name) or next((p for s, p in found.items() if name_key(s) == name_key(name)), None)
        return placeholder if hit is None else CameraSource(name, hit, "images" if hit.is_dir() else "video").size()

    try:
        if fmt == "easymocap":
            # image sizes missing from intri.yml come from the frames
            attempts = (None, size_from_frames, lambda n: size_from_frames(n, (1, 1)))
            for i, size in enumerate(attempts):
                try:
                    rig = read_easymocap(calib, image_size=size)
                    break
                except CalibrationError as exc:
                    if "no image size" not in str(exc) or i == len(attempts) - 1:
                        raise
        elif fmt == "pose2sim":
            rig = read_pose2sim(calib)
        else:
            rig = read_panoptic(calib)
    except CalibrationError as exc:
        raise CaptureImportError(str(exc)) from None
    if cameras is not None:
        cams = [c for c in cameras]
        unknown = [c for c in cams if c not in rig.names]
        if unknown:
            raise CaptureImportError(f"--cameras: {unknown} not in the calibration {calib}; its cameras are {rig.names}")
        if len(set(cams)) != len(cams) or not cams:
            raise CaptureImportError(f"--cameras: expected distinct camera names, got {cams}")
        rig = rig.subset(cams)
    matched, rest = match_sources(rig.names, found, where)
    warnings = [] if cameras is not None or not rest else [f"{where}: sources without a calibrated camera (not imported): {rest}"]
    sources = {c: CameraSource(c, p, "images" if p.is_dir() else "video") for c, p in matched.items()}
    for cam in rig:
        w, h = sources[cam.name].size()
        if (w, h) != (cam.width, cam.height):
            raise CaptureImportError(f"camera {cam.name!r}: {sources[cam.name].path} has {w}x{h} frames but the "
                                     f"calibration {calib} says {cam.width}x{cam.height}")
    return Capture(fmt, src, calib, rig, sources, warnings)


# --------------------------------------------------------------------------- frames, plates, actors


def frame_range(counts: dict[str, int], first: int = 0, step: int = 1, frames: int | None = None) -> list[int]:
    """The source frame numbers to import, ``first + step * k``: ``frames`` of them, or (None)
    as many as every camera has. One CaptureImportError naming the short camera(s) when a camera
    has fewer, or when the cameras' counts differ and ``frames`` is None."""
    for name, v, lo in (("--first", first, 0), ("--step", step, 1), ("--frames", frames, 1)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo):
            raise CaptureImportError(f"{name} must be an integer >= {lo}, got {v!r}")
    avail = {c: max(0, -(-(n - first) // step)) for c, n in counts.items()}
    what = f"from frame {first}" + (f" every {step}" if step > 1 else "")
    listing = ", ".join(f"{c} {n}" for c, n in counts.items())
    if frames is None:
        if len(set(avail.values())) > 1:
            lo = min(avail.values())
            short = [c for c, n in avail.items() if n == lo]
            raise CaptureImportError(f"camera(s) {short} have fewer frames than the others (frame counts: {listing}); "
                                     f"pass --frames N (at most {lo} {what}) to import the common part")
        n = next(iter(avail.values()))
        if n == 0:
            raise CaptureImportError(f"--first {first} is beyond the end of the capture (frame counts: {listing})")
        frames = n
    else:
        short = [c for c, n in avail.items() if n < frames]
        if short:
            raise CaptureImportError(f"camera(s) {short} have too few frames for {frames} {what} (the last would be "
                                     f"frame {first + step * (frames - 1)}; frame counts: {listing})")
    if frames >= 10**6:
        raise CaptureImportError(f"--frames: at most 999999 frames fit a sequence, got {frames}")
    return [first + step * k for k in range(frames)]


def median_plate(images: SequenceABC[np.ndarray], rows: int = 64) -> np.ndarray:
    """Per-pixel, per-channel median of ``images`` (N, H, W, 3) uint8 (computed in bands of
    ``rows`` rows to bound memory), rounded to uint8: the empty scene where every pixel shows
    the background in more than half of the frames."""
    stack = np.asarray(images)
    if stack.ndim != 4 or stack.shape[0] < 1:
        raise ValueError(f"median_plate: expected (N, H, W, 3) images, got {stack.shape}")
    out = np.empty(stack.shape[1:], np.uint8)
    for r in range(0, stack.shape[1], rows):
        out[r:r + rows] = np.rint(np.median(stack[:, r:r + rows], axis=0)).astype(np.uint8)
    return out


def find_actor_folders(actors: SequenceABC[str] | None, actors_from: str | os.PathLike | None) -> tuple[tuple[str, ...], dict[str, Path]]:
    """Actor names and their folders: ``actors_from`` is a sequence (its ``actors/`` and, without
    ``actors``, its actor order), or a folder of actor folders (``mhhi actor --out``, a
    sequence's ``actors/``; without ``actors``, every folder with an ``actor.json``, sorted).
    Without ``actors_from``: ``(actors, {})``. CaptureImportError names a missing actor."""
    names = tuple(actors or ())
    if actors_from is None:
        return names, {}
    root = Path(actors_from)
    if (root / META_FILE).is_file():
        if not names:
            try:
                names = SequenceMeta.load(root).actors
            except SequenceError as exc:
                raise CaptureImportError(f"--actors-from: {exc}") from None
        root = root / ACTORS_DIR
    if not root.is_dir():
        raise CaptureImportError(f"--actors-from: {root} is not a folder")
    if not names:
        names = tuple(sorted(p.name for p in root.iterdir() if (p / "actor.json").is_file()))
        if not names:
            raise CaptureImportError(f"--actors-from: {root} holds no actor folder (<name>/actor.json)")
    missing = [n for n in names if not (root / n / "actor.json").is_file()]
    if missing:
        raise CaptureImportError(f"--actors-from: no actor folder {missing} in {root} (each needs actor.json)")
    return names, {n: root / n for n in names}


def _plates_from(folder: Path, rig: Rig) -> dict[str, np.ndarray]:
    """One RGB plate per camera from ``folder`` (``<cam>.png``/``.jpg``..., matched by name)."""
    import cv2

    if not folder.is_dir():
        raise CaptureImportError(f"--background: {folder} is not a folder")
    files = {p.stem: p for p in sorted(folder.iterdir()) if p.is_file() and p.suffix.lower() in FRAME_EXTS
             and not p.name.startswith(".")}
    try:
        matched, _ = match_sources(rig.names, files, str(folder))
    except CaptureImportError as exc:
        raise CaptureImportError(f"--background: {exc}".replace("no video or image folder", "no plate")) from None
    plates = {}
    for cam in rig:
        img = _read_color(matched[cam.name])
        if img.shape[:2] != (cam.height, cam.width):
            raise CaptureImportError(f"--background: {matched[cam.name]} is {img.shape[1]}x{img.shape[0]} but camera "
                                     f"{cam.name!r} is {cam.width}x{cam.height}")
        plates[cam.name] = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return plates


# --------------------------------------------------------------------------- the import


def sequence_name(out: str | os.PathLike) -> str:
    """A valid sequence name from a folder name: characters other than letters, digits and
    ``_ . -`` become ``_``; a leading ``.`` or ``-`` is dropped (``capture`` if nothing is left)."""
    s = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(out).resolve().name).lstrip(".-")
    return s or "capture"


@dataclass
class ImportResult:
    """What :func:`import_capture` wrote: the sequence folder, its meta, the source frame
    numbers imported, how the plates were made (``"given"``, ``"median"`` or None without
    silhouettes), the validation report and ``warnings`` (cameras whose silhouettes are mostly
    empty: a median plate that holds the people)."""

    path: Path
    meta: SequenceMeta
    source_frames: list[int]
    plates: str | None
    report: object
    warnings: list[str] = field(default_factory=list)


def _write_silhouettes(writer, seq, cam: str, segment: SegmentFn, plate: np.ndarray | None, plate_frames: int,
                       bar) -> str:
    """Camera ``cam``'s plate (``plate``, or the median of up to ``plate_frames`` of its imported
    frames; an existing ``backgrounds/<cam>.png`` is kept) and the silhouettes not written yet.
    Returns ``"<cam> <empty>/<n>"`` when most silhouettes are (nearly) empty, else ``""``."""
    n = seq.n_frames
    if seq.background_path(cam).is_file():
        plate = seq.background(cam)
    else:
        if plate is None:
            pick = np.unique(np.rint(np.linspace(0, n - 1, min(plate_frames, n))).astype(int))
            plate = median_plate([seq.image(cam, int(k)) for k in pick])
        writer.write_background(cam, plate)
    empty = 0
    for k in range(n):
        if writer.path_of("silhouettes", cam, k).is_file():
            mask = seq.silhouette(cam, k)
        else:
            mask = np.asarray(segment(seq.image(cam, k), plate)).astype(bool)
            writer.write_silhouette(cam, k, mask)
        empty += mask.mean() < EMPTY_SILHOUETTE
        if bar is not None:
            bar.update(1)
    return f"{cam} {empty}/{n}" if 2 * empty > n else ""


def import_capture(capture: Capture, out: str | os.PathLike, *, first: int = 0, step: int = 1,
                   frames: int | None = None, png: bool = False, fps: float | None = None, name: str | None = None,
                   actors: SequenceABC[str] | None = None, actors_from: str | os.PathLike | None = None,
                   segment: SegmentFn | None = None, background: str | os.PathLike | None = None,
                   plate_frames: int = PLATE_FRAMES, jpeg_quality: int = 95, overwrite: bool = False,
                   progress: bool = True) -> ImportResult:
    """Write ``capture`` as a sequence without ground truth at ``out``; returns an ImportResult.

    Frames ``first + step * k`` (:func:`frame_range`; every camera the same count) are decoded
    once and written to ``images/<cam>/<k>.jpg`` (``png``: ``.png``); JPEG source files are copied
    byte for byte. ``fps``: the capture's frame rate (default: the videos', which must agree);
    the sequence's is ``fps / step``. Actors: ``actors`` and their folders from ``actors_from``
    (:func:`find_actor_folders`), copied into ``actors/``. With ``segment`` the meta declares
    ``silhouettes``: per camera a plate (from the folder ``background``, else the per-pixel
    median of up to ``plate_frames`` extracted frames spread over the range) is written to
    ``backgrounds/<cam>.png`` and every frame's ``segment(image, plate)`` to ``silhouettes/``.
    A rerun with the same options resumes (only missing files are written); other options on
    an existing sequence are refused unless ``overwrite``. The result is validated.
    """
    import cv2

    from .actor import Actor
    from .sequence import Sequence
    from .sequence_writer import SequenceWriter

    rig = capture.rig
    counts = {c: capture.sources[c].count() for c in rig.names}
    idx = frame_range(counts, first, step, frames)
    if fps is None:
        rates = {c: capture.sources[c].fps() for c in rig.names}
        known = {c: r for c, r in rates.items() if r is not None}
        if not known:
            raise CaptureImportError(f"{capture.source}: the frame rate is unknown (image folders); pass --fps")
        lo, hi = min(known.values()), max(known.values())
        if hi - lo > 1e-3 * hi:
            raise CaptureImportError("the videos' frame rates differ (" + ", ".join(f"{c} {r:g}" for c, r in known.items())
                                     + "); pass --fps to set the capture's rate")
        fps = float(np.median(list(known.values())))
    elif isinstance(fps, bool) or not isinstance(fps, (int, float)) or not (math.isfinite(fps) and fps > 0):
        raise CaptureImportError(f"--fps must be a positive number, got {fps!r}")
    if isinstance(plate_frames, bool) or not isinstance(plate_frames, int) or plate_frames < 1:
        raise CaptureImportError(f"--plate-frames must be an integer >= 1, got {plate_frames!r}")
    actor_names, actor_dirs = find_actor_folders(actors, actors_from)
    plates = _plates_from(Path(background), rig) if segment is not None and background is not None else None
    ext = "png" if png else "jpg"
    how = None if segment is None else ("given" if plates is not None else "median")
    notes = (f"imported from {capture.format} {capture.source.resolve()} (calibration {capture.calibration.resolve()}), "
             f"source frames {idx[0]}..{idx[-1]} step {step}"
             + ("" if how is None else "; silhouettes by background subtraction against "
                + ("the given plates" if how == "given" else f"the median of {min(plate_frames, len(idx))} frames")))
    try:
        meta = SequenceMeta(name=name or sequence_name(out), fps=float(fps) / step, n_frames=len(idx),
                            cameras=tuple(rig.names), actors=actor_names, image_ext=ext, has_ground_truth=False,
                            streams=("images",) + (("silhouettes",) if segment is not None else ()), notes=notes)
        writer = SequenceWriter(out, meta, rig, overwrite=overwrite, jpeg_quality=jpeg_quality)
    except SequenceError as exc:
        raise CaptureImportError(str(exc).replace("overwrite=True", "--overwrite")) from None

    def progress_bar(desc: str):
        if not progress:
            return None
        from tqdm import tqdm

        return tqdm(total=len(idx) * len(rig), unit="frame", desc=desc)

    bar = progress_bar(f"import {capture.format} {meta.name}")
    try:
        for cam in rig.names:
            src = capture.sources[cam]
            paths = [writer.path_of("images", cam, k) for k in range(len(idx))]
            for k, bgr, data in src.frames(idx, skip=lambda k: paths[k].is_file()):
                if bgr is not None:
                    if bgr.shape[:2] != (rig[cam].height, rig[cam].width):
                        raise CaptureImportError(f"camera {cam!r}: frame {idx[k]} of {src.path} is "
                                                 f"{bgr.shape[1]}x{bgr.shape[0]}, not the calibration's "
                                                 f"{rig[cam].width}x{rig[cam].height}")
                    suffix = src.files[idx[k]].suffix.lower() if src.kind == "images" else ""
                    if data is not None and ext == "jpg" and suffix in (".jpg", ".jpeg"):
                        atomic_write_bytes(paths[k], data)  # already JPEG: no second loss
                    else:
                        writer.write_image(cam, k, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    for n in actor_names:
        if n in actor_dirs and not writer.has_actor(n):
            try:
                actor = Actor.load(actor_dirs[n])
            except Exception as exc:  # noqa: BLE001 - one message naming the folder
                raise CaptureImportError(f"--actors-from: {actor_dirs[n]}: cannot load actor: {exc}") from None
            if actor.name != n:
                raise CaptureImportError(f"--actors-from: {actor_dirs[n]} holds actor {actor.name!r}, expected {n!r}")
            writer.write_actor(actor)
    warnings: list[str] = []
    if segment is not None:
        seq = Sequence.open(out, check=False)
        bar = progress_bar(f"silhouettes {meta.name}")
        try:
            mostly_empty = [_write_silhouettes(writer, seq, cam, segment, None if plates is None else plates[cam],
                                               plate_frames, bar) for cam in rig.names]
        finally:
            if bar is not None:
                bar.close()
        mostly_empty = [m for m in mostly_empty if m]
        if mostly_empty:
            warnings.append(f"the silhouettes of most frames are (nearly) empty in camera(s) {', '.join(mostly_empty)}"
                            + ("; the median plate holds the people (too few frames, or they stand still): pass "
                               "--background with empty plates" if how == "median" else ""))
    try:
        report = writer.finalize()
    except SequenceError as exc:
        raise CaptureImportError(str(exc)) from None
    return ImportResult(Path(out), writer.meta, idx, how, report, warnings)


__all__ = ["FORMATS", "VIDEO_EXTS", "FRAME_EXTS", "PLATE_FRAMES", "Capture", "CameraSource", "CaptureImportError",
           "ImportResult", "find_actor_folders", "find_capture", "frame_range", "import_capture", "match_sources",
           "median_plate", "name_key", "sequence_name"]
