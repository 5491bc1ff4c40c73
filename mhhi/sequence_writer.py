"""Writing sequence folders (docs/format.md). Every file is written atomically.

``SequenceWriter(path, meta, rig)`` creates the layout (meta.json, calibration, one
folder per camera and stream). On an existing sequence it either resumes (same meta,
apart from ``created``, and same calibration: nothing is rewritten and
:meth:`SequenceWriter.missing_frames` tells what is left) or refuses with a
:class:`~mhhi.sequence_meta.SequenceError` saying what differs, touching nothing; with
``overwrite=True`` the old sequence is removed first.

With ``lock=True`` the writer also holds the exclusive lock file ``<path>/.mhhi-writer.lock``
(pid, host, meta hash) until :meth:`SequenceWriter.close`: a second locking writer with another
meta fails at once, one with the same meta waits for the first and then resumes, a lock of a
dead process on this host is taken over with a :class:`WriterLockWarning`.
"""
from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
import socket
import time
import warnings
from collections.abc import Mapping, Sequence as SequenceABC
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_write_bytes, encode_image, is_temp_name, remove_stale_temps, write_json_atomic, write_npz_atomic
from .ground_truth import (DEPTH_MAX_M, DEPTH_SCALE, GT_FRAME_KEYS, GT_PERFORMERS_DIR, GT_SURFACES_DIR, MARKERS_FILE,
                           actor_vertex_count, check_frame_arrays, check_gt_surfaces, check_markers_dict, performer_folder)
from .sequence import read_calibration
from .sequence_meta import (
    ACTORS_DIR,
    BACKGROUNDS_DIR,
    CALIBRATION_DIR,
    EXTRI_FILE,
    GT_CALIBRATION_DIR,
    GT_DIR,
    INTRI_FILE,
    META_FILE,
    STREAMS,
    FrameIndexError,
    SequenceError,
    SequenceMeta,
    frame_file,
    parse_frame_file,
)
from .skeleton import N_PARTS

#: the writer lock file inside a sequence folder (a dot-file: readers and the validator ignore it)
LOCK_FILE = ".mhhi-writer.lock"
#: how long a writer with the same meta waits for the lock by default (seconds)
LOCK_TIMEOUT_S = 3600.0


class WriterLockWarning(RuntimeWarning):
    """A stale writer lock was taken over, or a writer waits for another one."""


def meta_digest(meta: SequenceMeta) -> str:
    """SHA-256 (hex) of ``meta`` as JSON with sorted keys, ``created`` left out."""
    d = meta.to_dict()
    d.pop("created", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True, allow_nan=False).encode()).hexdigest()


def _differing_keys(a: Any, b: Any, prefix: str = "") -> list[str]:
    """Dotted keys where two JSON objects differ (``created`` at the top ignored)."""
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        out: list[str] = []
        for k in list(a) + [k for k in b if k not in a]:
            if not prefix and k == "created":
                continue
            key = f"{prefix}{k}"
            if k not in a or k not in b:
                out.append(key)
            elif a[k] != b[k]:
                out += _differing_keys(a[k], b[k], key + ".")
        return out
    return [] if a == b else [prefix[:-1] or "meta"]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OSError, OverflowError, ValueError):
        return False
    return True


class _WriterLock:
    """The lock file of one sequence folder (see the module doc). ``acquire`` takes it with
    ``os.open(O_CREAT | O_EXCL)``; ``release`` removes it if it is still this one's."""

    def __init__(self, root: Path, meta: SequenceMeta, timeout: float, poll: float) -> None:
        self.path = root / LOCK_FILE
        self.root = root
        self.meta = meta
        self.timeout = float(timeout)
        self.poll = float(poll)
        self.token = secrets.token_hex(8)
        self.held = False

    def _payload(self) -> bytes:
        d = {"pid": os.getpid(), "host": socket.gethostname(), "meta_sha256": meta_digest(self.meta),
             "token": self.token, "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "meta": self.meta.to_dict()}
        return (json.dumps(d, allow_nan=False, ensure_ascii=False) + "\n").encode()

    def _try_create(self) -> bool:
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        try:
            os.write(fd, self._payload())
        finally:
            os.close(fd)
        self.held = True
        return True

    def _read(self) -> dict | None:
        """The holder's record; None when the file is gone; {} when unreadable (being written)."""
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        except OSError:
            return {}
        try:
            d = json.loads(text)
        except ValueError:
            return {}
        return d if isinstance(d, dict) else {}

    def _take_over(self, old: dict, why: str) -> None:
        warnings.warn(f"{self.root}: taking over the writer lock {self.path} ({why})", WriterLockWarning, stacklevel=4)
        if self._read() == old:  # still the stale one (not replaced by another taker meanwhile)
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass

    def acquire(self) -> None:
        mine = meta_digest(self.meta)
        host = socket.gethostname()
        t0 = time.monotonic()
        told = False
        while not self._try_create():
            old = self._read()
            if old is None:
                continue  # released meanwhile: try again
            if not old or "pid" not in old:
                try:
                    age = time.time() - self.path.stat().st_mtime
                except FileNotFoundError:
                    continue
                if age > 10.0:  # a writer killed between creating and filling it
                    self._take_over(old, "unreadable and 10 s old")
                    continue
            else:
                pid, ohost = old.get("pid"), old.get("host")
                if ohost == host and isinstance(pid, int) and not _pid_alive(pid):
                    self._take_over(old, f"its writer, pid {pid} on {ohost}, is no longer running")
                    continue
                who = f"pid {pid} on host {ohost}"
                if old.get("meta_sha256") != mine:
                    keys = _differing_keys(old.get("meta") or {}, self.meta.to_dict()) or ["meta"]
                    raise SequenceError(
                        f"{self.root}: another writer ({who}, lock {self.path}) is writing a sequence with a "
                        f"different meta into this folder (differing keys: {', '.join(keys)}); nothing was "
                        f"written. Choose another folder, or wait for it to finish"
                    )
                if not told:
                    warnings.warn(f"{self.root}: another writer ({who}) is writing the same sequence; waiting up "
                                  f"to {self.timeout:g} s for it to finish, then resuming", WriterLockWarning,
                                  stacklevel=3)
                    told = True
            if time.monotonic() - t0 > self.timeout:
                holder = f"pid {old.get('pid')} on host {old.get('host')}" if old else "an unknown writer"
                raise SequenceError(
                    f"{self.root}: timed out after {self.timeout:g} s waiting for the writer lock {self.path} "
                    f"held by {holder}; if that writer is no longer running, remove the file"
                )
            time.sleep(self.poll)

    def release(self) -> None:
        if not self.held:
            return
        self.held = False
        old = self._read()
        if old and old.get("token") == self.token:
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass


#: entries of a sequence folder that ``overwrite=True`` removes (meta.json last)
_LAYOUT_ENTRIES = (CALIBRATION_DIR, ACTORS_DIR, BACKGROUNDS_DIR, "images", "silhouettes", GT_DIR)


def _short(v: Any, limit: int = 60) -> str:
    r = repr(v)
    return r if len(r) <= limit else r[: limit - 3] + "..."


def _meta_diff(old: Mapping[str, Any], new: Mapping[str, Any], *, ignore=("created",), prefix: str = "",
              limit: int = 8) -> list[str]:
    """The keys that differ between two meta dicts, as ``key: old -> new`` with nested keys
    dotted (``generator.config.seed: 0 -> 1``); a key on one side only reads ``(absent)``.
    Lists compare whole; values are shortened; at most ``limit`` lines (then ``... and N more``)."""
    out: list[str] = []

    def walk(a: Mapping[str, Any], b: Mapping[str, Any], pre: str) -> None:
        for k in list(a) + [k for k in b if k not in a]:
            key = f"{pre}{k}"
            if not pre and k in ignore:
                continue
            va, vb = a.get(k, _ABSENT), b.get(k, _ABSENT)
            if isinstance(va, Mapping) and isinstance(vb, Mapping):
                walk(va, vb, key + ".")
            elif va != vb or type(va) is not type(vb) and (isinstance(va, bool) or isinstance(vb, bool)):
                out.append(f"{key}: {'(absent)' if va is _ABSENT else _short(va)} -> "
                           f"{'(absent)' if vb is _ABSENT else _short(vb)}")

    walk(old, new, prefix)
    return out if len(out) <= limit else out[:limit] + [f"... and {len(out) - limit} more"]


_ABSENT = object()


class SequenceWriter:
    """Create (or resume) a sequence folder and write its files.

    Parameters
    ----------
    path : the sequence folder (created if missing; must be empty if it exists and is
        not a sequence)
    meta : :class:`SequenceMeta`; ``meta.cameras`` must equal ``rig.names`` in order
    rig : :class:`mhhi.rig.Rig`, metres, world frame Z up: the calibration written to ``calibration/``
    true_rig : the true calibration when ``rig`` is an estimate of it, written to
        ``gt/calibration/`` (None = ``rig`` is exact; nothing written)
    overwrite : replace an existing sequence whose meta or calibration differs
    jpeg_quality : quality of ``images/`` when ``meta.image_ext == "jpg"``
    fsync : fsync every file (power-loss durability; slow)
    lock : hold the folder's writer lock (:data:`LOCK_FILE`, see the module doc) until
        :meth:`close` (or the end of a ``with`` block); taken before anything is read or
        written. Only the main writer of a run locks; workers that reopen the folder do not.
    lock_timeout, lock_poll : seconds to wait at most for a writer of the same meta, and
        between looks at its lock
    """

    def __init__(self, path: str | os.PathLike, meta: SequenceMeta, rig: Any, *, overwrite: bool = False,
                 jpeg_quality: int = 95, fsync: bool = False, true_rig: Any = None, lock: bool = False,
                 lock_timeout: float = LOCK_TIMEOUT_S, lock_poll: float = 0.5) -> None:
        if not isinstance(meta, SequenceMeta):
            raise TypeError(f"meta must be a SequenceMeta, got {type(meta).__name__}")
        names = list(rig.names)
        if names != list(meta.cameras):
            raise ValueError(f"rig cameras {names} must equal meta.cameras {list(meta.cameras)} (same order)")
        self.path = Path(path)
        self.meta = meta
        self.rig = rig
        if true_rig is not None and not meta.has_ground_truth:
            raise ValueError("true_rig is ground truth (gt/calibration/); the meta has has_ground_truth=False")
        if true_rig is not None and list(true_rig.names) != names:
            raise ValueError(f"true_rig cameras {list(true_rig.names)} must equal rig cameras {names} (same order)")
        self.true_rig = true_rig
        self.jpeg_quality = int(jpeg_quality)
        self.fsync = fsync
        self.resumed = False
        self._lock: _WriterLock | None = None
        #: leftover temporary files of killed writers removed when the lock was taken
        self.removed_temps: list[Path] = []
        root = self.path
        if root.exists() and not root.is_dir():
            raise SequenceError(f"{root}: exists and is not a directory")
        made = not root.exists()
        if lock:
            root.mkdir(parents=True, exist_ok=True)
            self._lock = _WriterLock(root, meta, lock_timeout, lock_poll)
        try:
            if self._lock is not None:
                self._lock.acquire()
                # the lock holder is the folder's only writer: what killed writers left goes now
                self.removed_temps = remove_stale_temps(root)
            self._open(overwrite)
        except BaseException:
            self.close()
            if made and root.is_dir() and not any(os.scandir(root)):
                root.rmdir()
            raise

    def _open(self, overwrite: bool) -> None:
        root = self.path
        meta_p = root / META_FILE
        if meta_p.exists():
            diffs = self._differences()
            if not diffs:
                self.resumed = True
                self.meta = SequenceMeta.load(meta_p)  # keep its 'created'
            elif overwrite:
                self._clear()
            else:
                raise SequenceError(
                    f"{root}: already holds a sequence whose meta differs from the new one ("
                    + "; ".join(diffs)
                    + "); nothing was written. Rerun with --overwrite to replace it (overwrite=True in Python), "
                    "or choose another folder"
                )
        elif root.is_dir() and any(not e.name.startswith(".") for e in os.scandir(root)):
            raise SequenceError(
                f"{root}: folder is not empty and holds no {META_FILE}; refusing to write a sequence into it"
            )
        self._create()

    # ------------------------------------------------------------------ setup

    def _differences(self) -> list[str]:
        root = self.path
        try:
            old = SequenceMeta.load(root / META_FILE)
        except SequenceError as exc:
            return [f"existing meta.json is unreadable: {exc}"]
        # notes are free text (they name the Mitsuba variant that rendered): not a setting
        diffs = _meta_diff(old.to_dict(), self.meta.to_dict(), ignore=("created", "notes"))
        if diffs:
            return diffs
        calib = root / CALIBRATION_DIR
        if (calib / INTRI_FILE).exists() or (calib / EXTRI_FILE).exists():
            try:
                old_rig = read_calibration(root, old)
            except SequenceError as exc:
                return [f"existing calibration is unreadable: {exc}"]
            if not old_rig.allclose(self.rig, atol=1e-9):
                return [f"calibration in {calib} differs from the new rig"]
        gt_calib = root / GT_CALIBRATION_DIR
        if self.true_rig is not None and ((gt_calib / INTRI_FILE).exists() or (gt_calib / EXTRI_FILE).exists()):
            try:
                old_true = read_calibration(root, old, GT_CALIBRATION_DIR)
            except SequenceError as exc:
                return [f"existing true calibration is unreadable: {exc}"]
            if not old_true.allclose(self.true_rig, atol=1e-9):
                return [f"true calibration in {gt_calib} differs from the new rig"]
        return []

    def _clear(self) -> None:
        root = self.path
        for name in _LAYOUT_ENTRIES:
            p = root / name
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            elif p.exists() or p.is_symlink():
                p.unlink()
        for e in os.scandir(root):
            if is_temp_name(e.name):
                (shutil.rmtree if e.is_dir() else os.unlink)(e.path)
        (root / META_FILE).unlink()

    def _create(self) -> None:
        from .calibration_io import write_easymocap

        root = self.path
        root.mkdir(parents=True, exist_ok=True)
        if not (root / META_FILE).exists():
            write_json_atomic(root / META_FILE, self.meta.to_dict(), fsync=self.fsync)
        calib = root / CALIBRATION_DIR
        if not ((calib / INTRI_FILE).is_file() and (calib / EXTRI_FILE).is_file()):
            calib.mkdir(exist_ok=True)
            write_easymocap(self.rig, calib)
        gt_calib = root / GT_CALIBRATION_DIR
        if self.true_rig is not None and not ((gt_calib / INTRI_FILE).is_file() and (gt_calib / EXTRI_FILE).is_file()):
            gt_calib.mkdir(parents=True, exist_ok=True)
            write_easymocap(self.true_rig, gt_calib)
        for stream in self.meta.streams or ():
            if STREAMS[stream].per_camera:
                for cam in self.meta.cameras:
                    (root / stream / cam).mkdir(parents=True, exist_ok=True)
            else:
                (root / stream).mkdir(parents=True, exist_ok=True)
        if self.meta.actors:
            (root / ACTORS_DIR).mkdir(exist_ok=True)

    # ------------------------------------------------------------------ indices and paths

    def _cam(self, cam: int | str) -> int:
        names = self.meta.cameras
        if isinstance(cam, str):
            if cam not in names:
                raise SequenceError(f"{self.path}: no camera {cam!r}; cameras are {list(names)}")
            return names.index(cam)
        if isinstance(cam, (int, np.integer)) and not isinstance(cam, bool) and 0 <= int(cam) < len(names):
            return int(cam)
        raise FrameIndexError(f"{self.path}: camera {cam!r} out of range; valid indices are 0..{len(names) - 1}")

    def _frame(self, frame: int) -> int:
        n = self.meta.n_frames
        if isinstance(frame, (int, np.integer)) and not isinstance(frame, bool) and 0 <= int(frame) < n:
            return int(frame)
        raise FrameIndexError(f"{self.path}: frame {frame!r} out of range; valid frames are 0..{n - 1} (n_frames={n})")

    def _stream(self, stream: str) -> None:
        if stream not in (self.meta.streams or ()):
            raise SequenceError(
                f"{self.path / META_FILE}: stream {stream!r} is not declared in meta.streams {list(self.meta.streams or ())}"
            )

    def path_of(self, stream: str, cam: int | str | None, frame: int) -> Path:
        """Path of one frame file of a stream."""
        name = frame_file(self._frame(frame), self.meta.ext_of(stream))
        if STREAMS[stream].per_camera:
            return self.path / stream / self.meta.cameras[self._cam(cam)] / name
        return self.path / stream / name

    def _hw(self, cam: int) -> tuple[int, int]:
        c = self.rig[cam]
        return c.height, c.width

    def _check_2d(self, arr: Any, cam: int, what: str) -> np.ndarray:
        a = np.asarray(arr)
        if a.shape != self._hw(cam):
            h, w = self._hw(cam)
            raise ValueError(f"{what} for camera {self.meta.cameras[cam]!r} must have shape ({h}, {w}), got {a.shape}")
        return a

    def _write_png(self, path: Path, arr: np.ndarray) -> Path:
        return atomic_write_bytes(path, encode_image(".png", arr), fsync=self.fsync)

    # ------------------------------------------------------------------ images

    def write_image(self, cam: int | str, frame: int, rgb: np.ndarray) -> Path:
        """Write a colour image: (H, W, 3) uint8 RGB (stored as BGR by OpenCV)."""
        import cv2

        self._stream("images")
        i = self._cam(cam)
        a = np.asarray(rgb)
        h, w = self._hw(i)
        if a.shape != (h, w, 3) or a.dtype != np.uint8:
            raise ValueError(f"image for camera {self.meta.cameras[i]!r} must be ({h}, {w}, 3) uint8 RGB, got {a.dtype} {a.shape}")
        p = self.path_of("images", i, frame)
        bgr = cv2.cvtColor(np.ascontiguousarray(a), cv2.COLOR_RGB2BGR)
        params = [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality] if self.meta.image_ext == "jpg" else None
        return atomic_write_bytes(p, encode_image(p, bgr, params), fsync=self.fsync)

    @staticmethod
    def _mask(arr: np.ndarray, what: str) -> np.ndarray:
        if arr.dtype == bool:
            return arr.astype(np.uint8) * np.uint8(255)
        if arr.dtype.kind not in "iu":
            raise ValueError(f"{what} must be bool or integer (nonzero = foreground), got {arr.dtype}")
        return np.where(arr != 0, np.uint8(255), np.uint8(0))

    def write_silhouette(self, cam: int | str, frame: int, mask: np.ndarray) -> Path:
        """Write a foreground mask (H, W): bool, or integers with nonzero = foreground."""
        self._stream("silhouettes")
        i = self._cam(cam)
        m = self._mask(self._check_2d(mask, i, "silhouette"), "silhouette")
        return self._write_png(self.path_of("silhouettes", i, frame), m)

    def write_background(self, cam: int | str, rgb: np.ndarray) -> Path:
        """Write the clean background plate of a camera: (H, W, 3) uint8 RGB."""
        import cv2

        i = self._cam(cam)
        a = np.asarray(rgb)
        h, w = self._hw(i)
        if a.shape != (h, w, 3) or a.dtype != np.uint8:
            raise ValueError(f"background for camera {self.meta.cameras[i]!r} must be ({h}, {w}, 3) uint8 RGB, got {a.dtype} {a.shape}")
        (self.path / BACKGROUNDS_DIR).mkdir(exist_ok=True)
        p = self.path / BACKGROUNDS_DIR / f"{self.meta.cameras[i]}.png"
        return self._write_png(p, cv2.cvtColor(np.ascontiguousarray(a), cv2.COLOR_RGB2BGR))

    # ------------------------------------------------------------------ ground truth

    def write_gt_labels(self, cam: int | str, frame: int, *, person: np.ndarray | None = None,
                        part: np.ndarray | None = None, depth: np.ndarray | None = None,
                        silhouette: np.ndarray | None = None) -> list[Path]:
        """Write any of the per-camera ground-truth images of one frame.

        person : (H, W) int, 0 background, ``i + 1`` for actor ``i``
        part : (H, W) int, 0 background, ``p + 1`` for body part ``p`` (skeleton.PARTS);
            must be nonzero exactly where ``person`` is (checked when both are given)
        depth : (H, W) float camera-frame z in metres (NaN, inf or <= 0 = no surface),
            stored as uint16 millimetres rounded to nearest; or (H, W) uint16 already in mm
        silhouette : (H, W) bool exact foreground
        """
        i = self._cam(cam)
        f = self._frame(frame)
        out: list[tuple[str, np.ndarray]] = []
        if person is not None:
            self._stream("gt/person_labels")
            a = self._check_2d(person, i, "person labels")
            if a.dtype.kind not in "iub" or (a.size and (a.min() < 0 or a.max() > self.meta.n_actors)):
                raise ValueError(f"person labels must be integers in 0..{self.meta.n_actors} (n_actors), got {a.dtype} "
                                 f"range {a.min() if a.size else 0}..{a.max() if a.size else 0}")
            out.append(("gt/person_labels", a.astype(np.uint8)))
        if part is not None:
            self._stream("gt/part_labels")
            a = self._check_2d(part, i, "part labels")
            if a.dtype.kind not in "iu" or (a.size and (a.min() < 0 or a.max() > N_PARTS)):
                raise ValueError(f"part labels must be integers in 0..{N_PARTS}, got {a.dtype} "
                                 f"range {a.min() if a.size else 0}..{a.max() if a.size else 0}")
            if person is not None and np.any((np.asarray(person) > 0) != (a > 0)):
                raise ValueError("part labels must be nonzero exactly where person labels are nonzero")
            out.append(("gt/part_labels", a.astype(np.uint8)))
        if depth is not None:
            self._stream("gt/depth")
            a = self._check_2d(depth, i, "depth")
            if a.dtype == np.uint16:
                mm = a
            else:
                d = a.astype(np.float64)
                surf = np.isfinite(d) & (d > 0)
                if np.any(d[surf] > DEPTH_MAX_M + 0.5 / DEPTH_SCALE):
                    raise ValueError(f"depth exceeds {DEPTH_MAX_M} m, the uint16 millimetre range")
                mm = np.zeros(d.shape, np.uint16)
                mm[surf] = np.clip(np.rint(d[surf] * DEPTH_SCALE), 1, 65535).astype(np.uint16)
            out.append(("gt/depth", mm))
        if silhouette is not None:
            self._stream("gt/silhouettes")
            out.append(("gt/silhouettes", self._mask(self._check_2d(silhouette, i, "gt silhouette"), "gt silhouette")))
        return [self._write_png(self.path_of(s, i, f), a) for s, a in out]

    def write_gt_frame(self, frame: int, *, poses: np.ndarray, joints: np.ndarray,
                       markers: np.ndarray | None = None, marker_visible: np.ndarray | None = None,
                       **extra: np.ndarray) -> Path:
        """Write ``gt/frames/<frame>.npz``.

        poses (n_actors, 39), joints (n_actors, 17, 3), markers (n_actors, n_markers, 3)
        float64 metres / radians, world frame; marker_visible (n_cameras, n_actors,
        n_markers) bool; ``extra`` arrays are stored under their names.
        """
        self._stream("gt/frames")
        f = self._frame(frame)
        arrays: dict[str, np.ndarray] = {
            "poses": np.asarray(poses, dtype=np.float64),
            "joints": np.asarray(joints, dtype=np.float64),
        }
        if markers is not None:
            arrays["markers"] = np.asarray(markers, dtype=np.float64)
        if marker_visible is not None:
            arrays["marker_visible"] = np.asarray(marker_visible, dtype=bool)
        for k, v in extra.items():
            if k in GT_FRAME_KEYS:  # pragma: no cover - python forbids duplicate kwargs
                raise ValueError(f"{k!r} is a reserved ground-truth array name")
            arrays[k] = np.asarray(v)
        p = self.path_of("gt/frames", None, f)
        check_frame_arrays(arrays, self.meta.n_actors, self.meta.n_cameras, str(p))
        return write_npz_atomic(p, fsync=self.fsync, **arrays)

    def write_markers_json(self, marker_sets: Mapping[str, Any] | SequenceABC[Any], names: SequenceABC[str] | None = None) -> Path:
        """Write ``gt/markers.json``.

        marker_sets : per actor (dict by name, or list in ``meta.actors`` order) a
            :class:`mhhi.markers.MarkerSet` or a dict ``{"vertex_ids": [...], "offsets": [...]}``
        names : marker names (default: the MarkerSet names, else mhhi.markers.MARKER_NAMES)
        """
        if not self.meta.has_ground_truth:
            raise SequenceError(f"{self.path / META_FILE}: has_ground_truth is false; gt/markers.json not allowed")
        if not isinstance(marker_sets, Mapping):
            sets = list(marker_sets)
            if len(sets) != self.meta.n_actors:
                raise ValueError(f"need one marker set per actor {list(self.meta.actors)}, got {len(sets)}")
            marker_sets = dict(zip(self.meta.actors, sets))
        actors: dict[str, dict] = {}
        for a in self.meta.actors:
            if a not in marker_sets:
                raise ValueError(f"no marker set for actor {a!r}")
            ms = marker_sets[a]
            d = ms.to_dict() if hasattr(ms, "to_dict") else dict(ms)
            if names is None and "names" in d:
                names = list(d["names"])
            vid = [int(v) for v in np.asarray(d["vertex_ids"]).reshape(-1)]
            off = [float(v) for v in np.asarray(d.get("offsets", np.zeros(len(vid)))).reshape(-1)]
            actors[a] = {"vertex_ids": vid, "offsets": off}
        if names is None:
            from .markers import MARKER_NAMES

            names = MARKER_NAMES
        doc = {"names": list(names), "actors": actors}
        p = self.path / MARKERS_FILE
        check_markers_dict(doc, self.meta, str(p))
        p.parent.mkdir(parents=True, exist_ok=True)
        return write_json_atomic(p, doc, fsync=self.fsync)

    # ------------------------------------------------------------------ actors

    def actor_path(self, name: str) -> Path:
        return self.path / ACTORS_DIR / name

    def has_actor(self, name: str) -> bool:
        return (self.actor_path(name) / "actor.json").is_file()

    def write_actor(self, actor: Any, *, overwrite: bool = False) -> Path:
        """Save an actor (``actor.save``) into ``actors/<actor.name>/``; its name must be in
        ``meta.actors``. An existing actor folder is replaced only with ``overwrite``."""
        name = getattr(actor, "name", None)
        if name not in self.meta.actors:
            raise ValueError(f"actor name {name!r} is not one of meta.actors {list(self.meta.actors)}")
        (self.path / ACTORS_DIR).mkdir(exist_ok=True)
        return Path(actor.save(self.actor_path(name), overwrite=overwrite))

    # ------------------------------------------------------------------ performers and surfaces

    def _require_gt(self, what: str) -> None:
        if not self.meta.has_ground_truth:
            raise SequenceError(f"{self.path / META_FILE}: has_ground_truth is false; {what} not allowed")

    def performer_path(self, name: str) -> Path:
        return self.path / GT_PERFORMERS_DIR / name

    def has_performer(self, name: str) -> bool:
        return (self.performer_path(name) / "actor.json").is_file()

    def write_performer(self, actor: Any, *, overwrite: bool = False) -> Path:
        """Save the *performer* of an actor, the person as rendered (body plus garments, its own
        topology), into ``gt/performers/<actor.name>/`` (an actor folder, ``actor.save``); its
        name must be in ``meta.actors``. Write it before :meth:`write_gt_surfaces`. Without it
        the performer is ``actors/<name>/``. An existing folder is replaced only with ``overwrite``."""
        self._require_gt("gt/performers/")
        name = getattr(actor, "name", None)
        if name not in self.meta.actors:
            raise ValueError(f"performer name {name!r} is not one of meta.actors {list(self.meta.actors)}")
        (self.path / GT_PERFORMERS_DIR).mkdir(parents=True, exist_ok=True)
        return Path(actor.save(self.performer_path(name), overwrite=overwrite))

    def surface_path(self, frame: int) -> Path:
        return self.path / GT_SURFACES_DIR / frame_file(self._frame(frame), "npz")

    def has_gt_surfaces(self, frame: int) -> bool:
        """Whether ``gt/surfaces/<frame>.npz`` exists (files appear only complete)."""
        return self.surface_path(frame).is_file()

    def write_gt_surfaces(self, frame: int, vertices: Mapping[str, np.ndarray]) -> Path:
        """Write ``gt/surfaces/<frame>.npz`` (compressed): the performers' posed vertices.

        vertices : {actor name: (V_k, 3) float} world metres, exactly one per actor of
            ``meta.actors``, in the topology of the performer (``gt/performers/<name>/``, else
            ``actors/<name>/``); ``V_k`` must be that folder's vertex count when it is written
            already (else any); finite. Stored as float32.
        """
        self._require_gt("gt/surfaces/")
        f = self._frame(frame)
        if not isinstance(vertices, Mapping):
            raise ValueError(f"vertices must be a dict {{actor name: (V, 3) array}}, got {type(vertices).__name__}")
        arrays = {}
        for k, v in vertices.items():
            a = np.asarray(v)
            if a.dtype.kind not in "fiu":
                raise ValueError(f"gt surface of actor {k!r} frame {f}: must be numeric (V, 3), got {a.dtype}")
            arrays[str(k)] = a.astype(np.float32)
        p = self.surface_path(f)
        counts = {a: actor_vertex_count(performer_folder(self.path, a)) for a in self.meta.actors}
        check_gt_surfaces(arrays, self.meta.actors, counts, str(p))
        p.parent.mkdir(parents=True, exist_ok=True)
        return write_npz_atomic(p, compress=True, fsync=self.fsync, **arrays)

    # ------------------------------------------------------------------ progress

    def _frame_streams(self) -> list[str]:
        return list(self.meta.streams or ())

    def frame_files(self, frame: int) -> list[Path]:
        """Every file frame ``frame`` needs (all declared streams, all cameras)."""
        files = []
        for s in self._frame_streams():
            if STREAMS[s].per_camera:
                files += [self.path_of(s, c, frame) for c in range(self.meta.n_cameras)]
            else:
                files.append(self.path_of(s, None, frame))
        return files

    def frame_complete(self, frame: int) -> bool:
        """True when every file of the frame (all streams, all cameras) exists. Files
        appear only complete (atomic writes), so existence means fully written."""
        return all(p.is_file() for p in self.frame_files(frame))

    def missing_frames(self) -> list[int]:
        """Frames not fully written, ascending (one directory listing per folder)."""
        n = self.meta.n_frames
        complete = set(range(n))
        for s in self._frame_streams():
            ext = self.meta.ext_of(s)
            folders = [self.path / s / c for c in self.meta.cameras] if STREAMS[s].per_camera else [self.path / s]
            for d in folders:
                present = set()
                if d.is_dir():
                    for e in os.scandir(d):
                        f = parse_frame_file(e.name, ext)
                        if f is not None and e.is_file():
                            present.add(f)
                complete &= present
        return sorted(set(range(n)) - complete)

    def finalize(self, *, deep: bool = False):
        """Validate the written sequence; raise SequenceError listing the problems if it
        is invalid, else return the :class:`~mhhi.sequence_validate.ValidationReport`."""
        from .sequence_validate import validate_sequence

        report = validate_sequence(self.path, deep=deep)
        report.raise_if_invalid()
        return report

    @property
    def locked(self) -> bool:
        """Whether this writer holds the folder's lock."""
        return self._lock is not None and self._lock.held

    def close(self) -> None:
        """Release the writer lock (if held; idempotent). Writing stays possible."""
        if self._lock is not None:
            self._lock.release()

    def __enter__(self) -> "SequenceWriter":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"SequenceWriter({str(self.path)!r}, name={self.meta.name!r}, resumed={self.resumed})"


__all__ = ["LOCK_FILE", "LOCK_TIMEOUT_S", "SequenceWriter", "WriterLockWarning", "meta_digest"]
