"""Ground truth of a sequence: the ``gt/`` folder (docs/format.md, "Ground truth").

::

    SEQ/gt/frames/<frame:06d>.npz               FrameTruth: poses, joints, markers, marker_visible, extra
    SEQ/gt/markers.json                         marker names and vertex ids per actor
    SEQ/gt/person_labels|part_labels/<cam>/     uint8 label images (0 background, index + 1)
    SEQ/gt/depth/<cam>/                         uint16 millimetres, 0 = no surface
    SEQ/gt/silhouettes/<cam>/                   exact foreground masks
    SEQ/gt/calibration/{intri,extri}.yml        the true calibration (only when calibration/ is an estimate)
    SEQ/gt/performers/<actor>/                  the rendered person (body + garments), an actor folder (optional)
    SEQ/gt/surfaces/<frame:06d>.npz             the performers' posed vertices, one (V, 3) float32 per actor (optional)
    SEQ/gt-apart.json                           instead of gt/: the ground truth is stored apart (a release's hidden part)

:class:`GroundTruth` (``Sequence.gt``) reads these lazily, one file per call, under the
sequence's ``gt_root`` (the sequence folder, or the folder holding its ``gt/`` elsewhere:
``Sequence.open(path, gt_root=...)``); the array
checks (:func:`check_frame_arrays`, :func:`check_markers_dict`) are shared with the writer
(:mod:`mhhi.sequence_writer`) and the validator (:mod:`mhhi.sequence_validate`), so what is
written is what is read (likewise :func:`check_gt_surfaces` for ``gt/surfaces/``). Depth z (metres) is stored as ``clip(rint(z * DEPTH_SCALE), 1, 65535)``
millimetres, 0 where there is no surface. :class:`GroundTruthGuard` detects a tracker that opens
files under ``gt/`` by path (the driver runs trackers that do not declare ``uses_ground_truth``
under it).
"""
from __future__ import annotations

import os
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping

import numpy as np

from .sequence_meta import (ACTORS_DIR, GT_CALIBRATION_DIR, GT_DIR, SequenceError, SequenceMeta, frame_file, mask_to_bool,
                            parse_frame_file, read_json_file)
from .skeleton import N_DOFS, N_JOINTS

if TYPE_CHECKING:  # pragma: no cover
    from .actor import Actor
    from .markers import MarkerSet
    from .sequence import Sequence

MARKERS_FILE = "gt/markers.json"
#: The performers (what was rendered: body plus garments), one actor folder each (optional).
GT_PERFORMERS_DIR = "gt/performers"
#: Per-frame surfaces of the performers (optional, any subset of the frames).
GT_SURFACES_DIR = "gt/surfaces"
DEPTH_SCALE = 1000.0  # stored units per metre (millimetres)
DEPTH_MAX_M = 65535 / DEPTH_SCALE
#: Reserved array names of gt/frames/<frame>.npz.
GT_FRAME_KEYS: tuple[str, ...] = ("poses", "joints", "markers", "marker_visible")
#: In a sequence folder instead of ``gt/``: the sequence has ground truth (``has_ground_truth``
#: stays true) but it is stored apart, e.g. in the hidden part of a benchmark release.
GT_APART_FILE = "gt-apart.json"
GT_APART_FORMAT = "mhhi-gt-apart"


def read_gt_apart(seq_path: str | os.PathLike) -> dict | None:
    """The contents of ``SEQ/gt-apart.json`` (``{"format": "mhhi-gt-apart", "version": 1, ...}``;
    other keys say where the ground truth went), or None when the file is absent. SequenceError
    naming the file when it is not such an object."""
    p = Path(seq_path) / GT_APART_FILE
    if not p.is_file():
        return None
    d = read_json_file(p)
    if not isinstance(d, Mapping) or d.get("format") != GT_APART_FORMAT or d.get("version") != 1:
        raise SequenceError(f"{p}: expected a JSON object with format {GT_APART_FORMAT!r} and version 1")
    return dict(d)



def depth_to_metres(arr: np.ndarray) -> np.ndarray:
    """Stored depth (uint16 mm, 0 = none) -> float32 metres with NaN where 0."""
    d = arr.astype(np.float32) / np.float32(DEPTH_SCALE)
    d[arr == 0] = np.nan
    return d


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


def actor_vertex_count(folder: Path) -> int | None:
    """``n_vertices`` of the actor folder ``folder`` from its ``actor.json`` (the mesh is not
    read), or None when the folder holds no finished actor (no ``actor.json``)."""
    j = Path(folder) / "actor.json"
    if not j.is_file():
        return None
    n = read_json_file(j).get("n_vertices")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise SequenceError(f"{j}: n_vertices must be a positive integer, got {n!r}")
    return n


def performer_folder(seq_path: Path, actor: str, gt_root: Path | None = None) -> Path:
    """The folder of actor ``actor``'s performer: ``gt/performers/<actor>/`` (under ``gt_root``,
    default ``seq_path``) when it holds a finished actor (``actor.json``), else ``actors/<actor>/``
    (the performer is the actor)."""
    p = Path(gt_root if gt_root is not None else seq_path) / GT_PERFORMERS_DIR / actor
    return p if (p / "actor.json").is_file() else Path(seq_path) / ACTORS_DIR / actor


def check_gt_surfaces(arrays: Mapping[str, np.ndarray], actors: Iterable[str],
                      n_vertices: Mapping[str, int | None], where: str) -> None:
    """Raise SequenceError (prefixed ``where``) unless ``arrays`` (one ``gt/surfaces/`` frame)
    holds exactly one array per actor of ``actors``, each ``(n_vertices[actor], 3)`` (any
    row count where ``n_vertices`` gives None: the performer's size is unknown) float and finite."""
    actors = list(actors)
    names = sorted(arrays)
    if sorted(actors) != names:
        raise SequenceError(f"{where}: must hold one array per actor {actors}, got {names}")
    for a in actors:
        v = arrays[a]
        n = n_vertices.get(a)
        if v.ndim != 2 or v.shape[1] != 3 or (n is not None and v.shape[0] != n):
            want = f"({n}, 3)" if n is not None else "(V, 3)"
            raise SequenceError(f"{where}: surface of actor {a!r} must have shape {want} (the performer's vertices), "
                                f"got {v.shape}")
        if v.dtype.kind != "f":
            raise SequenceError(f"{where}: surface of actor {a!r} has dtype {v.dtype}, expected float")
        if not np.all(np.isfinite(v)):
            raise SequenceError(f"{where}: surface of actor {a!r} contains NaN or inf")


class GroundTruth:
    """Lazy access to ``gt/`` of a sequence (``seq.gt``), under its ``gt_root``. Every call reads one file."""

    def __init__(self, seq: "Sequence") -> None:
        self._seq = seq
        #: the folder holding gt/: the sequence's own, or the one it was opened with (``gt_root``)
        self._root = Path(getattr(seq, "gt_root", seq.path))
        self._markers_info: dict | None = None
        self._performers: dict[str, "Actor"] = {}
        self._counts: dict[str, int | None] | None = None

    @property
    def calibration(self):
        """The true rig of ``gt/calibration/`` (a sequence whose ``calibration/`` is an estimate),
        in ``meta.cameras`` order; None when the folder is absent (``calibration/`` is exact)."""
        from .sequence import read_calibration

        if not (self._root / GT_CALIBRATION_DIR).is_dir():
            return None
        return read_calibration(self._root, self._seq.meta, GT_CALIBRATION_DIR)

    def _labels(self, stream: str, cam: int | str, frame: int) -> np.ndarray:
        return self._seq.read_stream(stream, cam, frame)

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

    def frame_arrays(self, frame: int, keys: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """The arrays of ``gt/frames/<frame>.npz`` as stored (all, or those of ``keys``
        present; ``poses`` and ``joints`` must be there when asked for), unchecked shapes."""
        self._seq.require_stream("gt/frames")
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
        f = seq.frame_index(frame)
        arrays = self.frame_arrays(f)
        check_frame_arrays(arrays, seq.meta.n_actors, seq.meta.n_cameras, str(self.frame_path(f)))
        extra = {k: v for k, v in arrays.items() if k not in GT_FRAME_KEYS}
        return FrameTruth(f, arrays["poses"], arrays["joints"], arrays.get("markers"), arrays.get("marker_visible"), extra)

    def _stack(self, key: str, frames: Iterable[int] | None, tail: tuple[int, ...]) -> np.ndarray:
        """Stack array ``key`` over frames; ``tail`` is the per-frame shape (-1: any)."""
        seq = self._seq
        idx = range(seq.n_frames) if frames is None else [seq.frame_index(f) for f in frames]
        out: list[np.ndarray] = []
        for f in idx:
            a = self.frame_arrays(f, [key])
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
            if key in ("poses", "joints") and not np.all(np.isfinite(arr)):
                raise SequenceError(f"{self.frame_path(f)}: {key} must be finite (it holds NaN or inf)")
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

    # ------------------------------------------------------------------ performers and surfaces

    @property
    def has_performers(self) -> bool:
        """True when ``gt/performers/`` holds a performer of at least one actor (else every
        performer is the actor of ``actors/``: old sequences, the ``clean`` level)."""
        return any((self._root / GT_PERFORMERS_DIR / a / "actor.json").is_file() for a in self._seq.actor_names)

    def performer_path(self, actor: int | str) -> Path:
        """Folder of the actor's performer: ``gt/performers/<actor>/``, or ``actors/<actor>/``
        when the sequence has none for it."""
        return performer_folder(self._seq.path, self._seq.actor_name(actor), self._root)

    def performer(self, actor: int | str) -> "Actor":
        """The rendered person of ``actor`` (body plus garments; its own topology), an
        :class:`mhhi.actor.Actor` from ``gt/performers/<actor>/``, or the sequence's actor
        ``actors/<actor>/`` when that folder is absent. Loaded once, cached."""
        name = self._seq.actor_name(actor)
        if name not in self._performers:
            folder = self._root / GT_PERFORMERS_DIR / name
            if not (folder / "actor.json").is_file():
                self._performers[name] = self._seq.actor(name)
            else:
                from .actor import Actor

                try:
                    a = Actor.load(folder)
                except Exception as exc:  # noqa: BLE001 - ActorError, zip errors of a corrupt file
                    raise SequenceError(f"{folder}: cannot load performer: {exc}") from exc
                if a.name != name:
                    raise SequenceError(f"{folder}: performer folder holds actor {a.name!r}, expected {name!r}")
                self._performers[name] = a
        return self._performers[name]

    def performer_faces(self, actor: int | str) -> np.ndarray:
        """(F, 3) int64 triangles of the performer's surface (indices into :meth:`surface`)."""
        return self.performer(actor).faces

    def performer_vertex_counts(self) -> dict[str, int | None]:
        """Actor name -> vertex count of its performer (from ``actor.json``; None when neither
        ``gt/performers/<actor>/`` nor ``actors/<actor>/`` holds an actor)."""
        if self._counts is None:
            self._counts = {a: actor_vertex_count(performer_folder(self._seq.path, a, self._root))
                            for a in self._seq.actor_names}
        return dict(self._counts)

    def surface_path(self, frame: int) -> Path:
        return self._root / GT_SURFACES_DIR / frame_file(self._seq.frame_index(frame), "npz")

    def has_surface(self, frame: int) -> bool:
        """Whether ``gt/surfaces/<frame>.npz`` exists (else :meth:`surface` skins the performer)."""
        return self.surface_path(frame).is_file()

    def surface_frames(self) -> list[int]:
        """Frames that have a ``gt/surfaces/`` file, ascending (one directory listing)."""
        d = self._root / GT_SURFACES_DIR
        if not d.is_dir():
            return []
        n = self._seq.n_frames
        out = [parse_frame_file(e.name, "npz") for e in os.scandir(d) if e.is_file()]
        return sorted(f for f in out if f is not None and f < n)

    def surface_arrays(self, frame: int) -> dict[str, np.ndarray]:
        """The arrays of ``gt/surfaces/<frame>.npz`` as stored, checked with
        :func:`check_gt_surfaces` against the performers' vertex counts."""
        p = self.surface_path(frame)
        if not p.is_file():
            raise SequenceError(f"{p}: missing ground-truth surface file")
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except Exception as exc:  # noqa: BLE001 - zipfile/ValueError/OSError on corrupt files
            raise SequenceError(f"{p}: corrupt ground-truth surface file: {exc}") from None
        check_gt_surfaces(arrays, self._seq.actor_names, self.performer_vertex_counts(), str(p))
        return arrays

    def surface(self, frame: int, actor: int | str) -> np.ndarray:
        """(V, 3) float64 world metres: the performer's vertices in ``frame`` (topology of
        :meth:`performer`): ``gt/surfaces/<frame>.npz`` when stored, else the performer
        skinned with the frame's ground-truth pose (``Actor.skin``; exact for sequences whose
        performer is the actor)."""
        return self.surfaces([frame], actor)[0]

    def surfaces(self, frames: Iterable[int] | None, actor: int | str) -> np.ndarray:
        """(T, V, 3) float64: :meth:`surface` of each of ``frames`` (None: all), in order.
        Frames without a stored surface are skinned together, in one call."""
        seq = self._seq
        name = seq.actor_name(actor)
        i = seq.actor_names.index(name)
        idx = list(range(seq.n_frames)) if frames is None else [seq.frame_index(f) for f in frames]
        perf = self.performer(name)
        out = np.empty((len(idx), perf.n_vertices, 3))
        missing = []
        for t, f in enumerate(idx):
            if self.has_surface(f):
                out[t] = self.surface_arrays(f)[name]
            else:
                missing.append(t)
        if missing:
            poses = self.poses([idx[t] for t in missing])[:, i]
            out[missing] = perf.skin(poses)
        return out

    # ------------------------------------------------------------------ markers.json

    def markers_info(self) -> dict:
        """Contents of ``gt/markers.json``: ``{"names": [...], "actors": {actor:
        {"vertex_ids": [...], "offsets": [...]}}}`` (validated, cached)."""
        if self._markers_info is None:
            self._markers_info = read_markers_json(self._root / MARKERS_FILE, self._seq.meta)
        return self._markers_info

    @property
    def marker_names(self) -> tuple[str, ...]:
        return tuple(self.markers_info()["names"])

    def marker_set(self, actor: int | str) -> "MarkerSet":
        """The :class:`mhhi.markers.MarkerSet` of an actor (by index or name)."""
        from .markers import MarkerSet

        name = self._seq.actor_name(actor)
        d = self.markers_info()["actors"][name]
        return MarkerSet(np.asarray(d["vertex_ids"]), np.asarray(d["offsets"]))


def read_markers_json(path: Path, meta: SequenceMeta) -> dict:
    """Parse and check gt/markers.json; SequenceError naming ``path`` on any problem."""
    if not path.is_file():
        raise SequenceError(f"{path}: missing marker file")
    d = read_json_file(path)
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



# --------------------------------------------------------------------------- withholding gt/ from trackers


class GroundTruthAccessError(PermissionError):
    """A guarded tracker opened a file under a sequence's ``gt/`` (:class:`GroundTruthGuard`)."""


#: thread id -> the guard active in that thread (the audit hook is process-wide, the guards are not)
_ACTIVE_GUARDS: dict[int, "GroundTruthGuard"] = {}
_HOOK_INSTALLED = False


def _audit_open(event: str, args: tuple) -> None:
    """``sys.addaudithook`` hook: an ``open`` of a path under the active guard's ``gt/`` raises."""
    if event != "open" or not _ACTIVE_GUARDS:
        return
    guard = _ACTIVE_GUARDS.get(threading.get_ident())
    if guard is not None and not guard._inside:
        guard._check(args[0] if args else None)


class GroundTruthGuard:
    """Detects a tracker that opens files under a sequence's ``gt/`` by path (the sequence view
    of :meth:`mhhi.sequence.Sequence.without_ground_truth` offers none). ``guard.call(fn, *a)``
    runs ``fn`` with an audit hook (``sys.addaudithook``, event ``open``: ``open()``, ``io.open``,
    ``os.open`` and everything built on them, e.g. ``np.load``) active in the calling thread that
    raises :class:`GroundTruthAccessError` for such a path (symbolic links resolved) and records
    it, so a tracker that catches the error is still found: ``violation`` holds the first path.

    Native code that opens files itself (OpenCV's ``imread``, a subprocess) raises no audit
    event and is not seen. The hook is installed once per process and costs one dict look-up
    per audited event while no guard is active.
    """

    def __init__(self, seq_path: str | os.PathLike, tracker: str = "tracker") -> None:
        self.root = os.path.realpath(os.path.join(os.fspath(seq_path), GT_DIR))
        self.tracker = tracker
        self.violation: str | None = None
        self._inside = False

    def _check(self, path: Any) -> None:
        if not isinstance(path, (str, bytes, os.PathLike)):
            return  # a file descriptor: opened before, by path
        self._inside = True
        try:
            p = os.path.realpath(os.fsdecode(path))
        except (OSError, ValueError):  # e.g. a deleted current directory: not ours to judge
            return
        finally:
            self._inside = False
        if p == self.root or p.startswith(self.root + os.sep):
            if self.violation is None:
                self.violation = p
            raise GroundTruthAccessError(13, f"ground truth is withheld from tracker {self.tracker!r} (it does not "
                                             "declare uses_ground_truth = True)", p)

    def call(self, fn, *args, **kwargs):
        """``fn(*args, **kwargs)`` with the guard active in this thread."""
        global _HOOK_INSTALLED
        if not _HOOK_INSTALLED:
            sys.addaudithook(_audit_open)
            _HOOK_INSTALLED = True
        me = threading.get_ident()
        outer = _ACTIVE_GUARDS.get(me)
        _ACTIVE_GUARDS[me] = self
        try:
            return fn(*args, **kwargs)
        finally:
            if outer is None:
                _ACTIVE_GUARDS.pop(me, None)
            else:
                _ACTIVE_GUARDS[me] = outer


__all__ = [
    "DEPTH_MAX_M",
    "DEPTH_SCALE",
    "GT_APART_FILE",
    "GT_APART_FORMAT",
    "GT_FRAME_KEYS",
    "GT_PERFORMERS_DIR",
    "GT_SURFACES_DIR",
    "MARKERS_FILE",
    "FrameTruth",
    "GroundTruth",
    "GroundTruthAccessError",
    "GroundTruthGuard",
    "actor_vertex_count",
    "check_frame_arrays",
    "check_gt_surfaces",
    "check_markers_dict",
    "depth_to_metres",
    "performer_folder",
    "read_gt_apart",
    "read_markers_json",
]
