"""Tracker results ("runs"): the folder a tracker writes and the metrics read.

A run holds, for a contiguous range of a sequence's frames, each actor's estimated pose,
optionally its estimated surface, optionally per-view person labels (trackers that segment),
and per-frame timings split by stage. The layout (``docs/format.md``, section *Run format*)::

    RUN/
      run.json                       metadata: tracker, params, sequence (path, name, fingerprint),
                                     actors, frames, stages
      poses.npy                      (T, n_actors, 39) float64 estimated pose vectors
      vertices/<actor>.npy           (T, V, 3) float32 estimated surface (optional; without it
                                     the surface is the actor model skinned with ``poses``)
      vertices/<actor>.faces.npy     (F, 3) int32 triangles of that surface (optional; without it
                                     the vertices are in the topology of the sequence's actors/<actor>)
      labels/<cam>/<frame:06d>.png   uint8 person labels, 0 background, i + 1 = actors[i]
                                     (optional, all cameras and frames when present)
      timings.csv                    frame, stage, seconds (one row per frame and stage)
      overlays/...                   pictures for people (free form, never read back)

Writes are atomic per file (:mod:`mhhi.atomic`); ``run.json`` is written last by
:meth:`RunWriter.finalize`, so a folder without it is an unfinished run, and
:meth:`Run.open` refuses it with a message that says so.
"""
from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_path, atomic_write_text, remove_stale_temps, write_image_atomic, write_json_atomic
from .fingerprint import is_fingerprint, sequence_fingerprint
from .sequence import decode_file
from .sequence_meta import ACTORS_DIR, frame_file, now_iso
from .skeleton import DOFS

RUN_FORMAT = "mhhi-run"
#: Written by :class:`RunWriter`. Version 2 added ``vertices/<actor>.faces.npy`` (a version-1
#: reader would take such vertices for the actor's topology).
RUN_FORMAT_VERSION = 2
#: Versions :meth:`Run.open` reads (a version-1 run has no faces files; it reads unchanged).
SUPPORTED_RUN_VERSIONS = (1, 2)

__all__ = ["RunError", "RunMeta", "RunWriter", "Run", "RUN_FORMAT", "RUN_FORMAT_VERSION", "SUPPORTED_RUN_VERSIONS",
           "load_npy"]


class RunError(ValueError):
    """A run folder is missing, unfinished or inconsistent (the message names the file)."""


@dataclass
class RunMeta:
    """Contents of ``run.json``.

    tracker : registry name of the tracker; params : its parameters (JSON values).
    sequence : path of the sequence as given to the tracker; sequence_name : its ``meta.name``.
    actors, cameras : names, in the sequence's order. frames : sequence frame indices of the
    rows of ``poses.npy`` (contiguous, increasing). stages : timing stage names.
    has_vertices, has_labels : which optional parts exist.
    sequence_fingerprint : :func:`mhhi.fingerprint.sequence_fingerprint` of the sequence the run
    was made on ("" in runs written before it: those are matched by name and frames only).
    """

    tracker: str
    params: dict
    sequence: str
    sequence_name: str
    actors: list[str]
    cameras: list[str]
    frames: list[int]
    stages: list[str] = field(default_factory=list)
    has_vertices: bool = False
    has_labels: bool = False
    created: str = ""
    format: str = RUN_FORMAT
    format_version: int = RUN_FORMAT_VERSION
    extra: dict = field(default_factory=dict)
    sequence_fingerprint: str = ""
    #: whether the tracker declares ``uses_ground_truth`` (it was given the sequence's ground
    #: truth: the oracle baselines, ``liu2011-seg*``); None in runs written before this was recorded
    uses_ground_truth: bool | None = None

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, d: Any, where: str) -> "RunMeta":
        if not isinstance(d, dict):
            raise RunError(f"{where}: expected a JSON object")
        if d.get("format") != RUN_FORMAT:
            raise RunError(f"{where}: 'format' must be {RUN_FORMAT!r}, got {d.get('format')!r}")
        if d.get("format_version") not in SUPPORTED_RUN_VERSIONS:
            raise RunError(f"{where}: unsupported format_version {d.get('format_version')!r} "
                           f"(this reader: {', '.join(map(str, SUPPORTED_RUN_VERSIONS))})")
        unknown = sorted(set(d) - set(cls.__dataclass_fields__))
        if unknown:
            raise RunError(f"{where}: unknown key(s) {unknown}")
        missing = [k for k in ("tracker", "params", "sequence", "sequence_name", "actors", "cameras", "frames") if k not in d]
        if missing:
            raise RunError(f"{where}: missing key(s) {missing}")
        fp = d.get("sequence_fingerprint", "")
        if fp != "" and not is_fingerprint(fp):
            raise RunError(f"{where}: sequence_fingerprint must be 64 lowercase hex digits, got {fp!r}")
        return cls(**d)


class RunWriter:
    """Write a run folder: ``write_labels`` / ``write_overlay`` as frames are done, then
    ``finalize(poses, vertices, timings)``.

    Refuses (RunError) a folder that already holds a finished run unless ``overwrite``;
    an unfinished folder (no ``run.json``) is reused.
    """

    def __init__(self, path: str | os.PathLike, *, tracker: str, params: dict, sequence, frames, overwrite: bool = False,
                 uses_ground_truth: bool | None = None):
        self.path = Path(path)
        if (self.path / "run.json").exists() and not overwrite:
            raise RunError(f"{self.path}: already holds a finished run (run.json); pass --overwrite (overwrite=True) "
                           f"to replace it, or choose another --out")
        if self.path.exists() and not self.path.is_dir():
            raise RunError(f"{self.path}: exists and is not a folder")
        self.path.mkdir(parents=True, exist_ok=True)
        #: temporary files a killed writer of this folder left, removed now (one writer per run folder)
        self.removed_temps = remove_stale_temps(self.path)
        self.frames = [int(f) for f in frames]
        if not self.frames or any(b != a + 1 for a, b in zip(self.frames, self.frames[1:])):
            raise RunError(f"{self.path}: frames must be a non-empty contiguous increasing range, got {self.frames[:5]}...")
        self.meta = RunMeta(tracker=str(tracker), params=_jsonable(params), sequence=str(sequence.path),
                            sequence_name=sequence.name, actors=list(sequence.actor_names),
                            cameras=list(sequence.camera_names), frames=self.frames,
                            sequence_fingerprint=sequence_fingerprint(sequence), uses_ground_truth=uses_ground_truth)
        self._labels: set[tuple[str, int]] = set()
        self._seq_path = Path(sequence.path)

    def write_labels(self, cam: str, frame: int, labels: np.ndarray) -> None:
        """Person labels of camera ``cam`` at sequence frame ``frame`` ((H, W) ints 0..n_actors)."""
        lab = np.asarray(labels)
        if lab.ndim != 2 or lab.min() < 0 or lab.max() > len(self.meta.actors):
            raise RunError(f"labels {cam} frame {frame}: must be (H, W) with values 0..{len(self.meta.actors)}")
        if cam not in self.meta.cameras:
            raise RunError(f"labels: unknown camera {cam!r}")
        d = self.path / "labels" / cam
        d.mkdir(parents=True, exist_ok=True)
        write_image_atomic(d / frame_file(frame, "png"), lab.astype(np.uint8))
        self._labels.add((cam, int(frame)))

    def write_overlay(self, relpath: str, rgb: np.ndarray) -> Path:
        """A picture (RGB uint8) under ``overlays/``."""
        p = self.path / "overlays" / relpath
        p.parent.mkdir(parents=True, exist_ok=True)
        write_image_atomic(p, np.ascontiguousarray(np.asarray(rgb, dtype=np.uint8)[..., ::-1]))
        return p

    def finalize(self, poses: np.ndarray, *, vertices: dict[str, np.ndarray] | None = None,
                 timings: dict[str, np.ndarray] | None = None, extra: dict | None = None,
                 faces: dict[str, np.ndarray] | None = None) -> "Run":
        """Write poses (T, n_actors, 39), optional vertices {actor: (T, V, 3)}, their optional
        faces {actor: (F, 3) int} (a surface of another topology than the sequence's
        ``actors/<actor>``; without faces the vertex count must be that actor's), timings
        {stage: (T,) seconds}, then ``run.json``. Returns the opened run."""
        T, N = len(self.frames), len(self.meta.actors)
        poses = np.asarray(poses, dtype=np.float64)
        if poses.shape != (T, N, len(DOFS)):
            raise RunError(f"{self.path}: poses must be {(T, N, len(DOFS))}, got {poses.shape}")
        if not np.all(np.isfinite(poses)):
            raise RunError(f"{self.path}: poses contain NaN or inf")
        with atomic_path(self.path / "poses.npy") as tmp:
            with open(tmp, "wb") as fh:
                np.save(fh, poses)
        faces = dict(faces or {})
        for name in faces:
            if name not in (vertices or {}):
                raise RunError(f"{self.path}: faces for actor {name!r} without its vertices")
        if vertices:
            (self.path / "vertices").mkdir(exist_ok=True)
            checked: dict[str, tuple[np.ndarray, np.ndarray | None]] = {}
            for name, v in vertices.items():
                if name not in self.meta.actors:
                    raise RunError(f"{self.path}: vertices for unknown actor {name!r}")
                v = np.asarray(v, dtype=np.float32)
                if v.ndim != 3 or v.shape[0] != T or v.shape[2] != 3:
                    raise RunError(f"{self.path}: vertices of {name} must be (T={T}, V, 3), got {v.shape}")
                f = None
                if name in faces:
                    f = np.asarray(faces[name])
                    if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu" or not len(f) \
                            or f.min() < 0 or f.max() >= v.shape[1]:
                        raise RunError(f"{self.path}: faces of {name} must be (F, 3) integers indexing its "
                                       f"{v.shape[1]} vertices, got {f.dtype} {f.shape}")
                else:
                    from .ground_truth import actor_vertex_count

                    n = actor_vertex_count(self._seq_path / ACTORS_DIR / name)
                    if n is not None and n != v.shape[1]:
                        raise RunError(f"{self.path}: vertices of {name} have {v.shape[1]} vertices per frame, the "
                                       f"sequence's actors/{name} has {n}; a surface of another topology needs its faces")
                checked[name] = (v, f)
            for name, (v, f) in checked.items():
                with atomic_path(self.path / "vertices" / f"{name}.npy") as tmp:
                    with open(tmp, "wb") as fh:
                        np.save(fh, v)
                fp = self.path / "vertices" / f"{name}.faces.npy"
                if f is not None:
                    with atomic_path(fp) as tmp:
                        with open(tmp, "wb") as fh:
                            np.save(fh, f.astype(np.int32))
                elif fp.exists():  # a reused unfinished folder: no stale faces
                    fp.unlink()
            self.meta.has_vertices = True
        timings = timings or {}
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["frame", "stage", "seconds"])
        for stage, sec in timings.items():
            sec = np.asarray(sec, dtype=np.float64)
            if sec.shape != (T,):
                raise RunError(f"{self.path}: timings[{stage!r}] must have one value per frame ({T}), got {sec.shape}")
            for f, s in zip(self.frames, sec):
                w.writerow([f, stage, f"{s:.6f}"])
        atomic_write_text(self.path / "timings.csv", buf.getvalue())
        self.meta.stages = list(timings)
        if self._labels:
            need = {(c, f) for c in self.meta.cameras for f in self.frames}
            if need - self._labels:
                raise RunError(f"{self.path}: labels written for {len(self._labels)} of {len(need)} (camera, frame) pairs; "
                               "a segmenting tracker must write all")
            self.meta.has_labels = True
        self.meta.extra = _jsonable(extra or {})
        self.meta.created = now_iso()
        write_json_atomic(self.path / "run.json", self.meta.to_dict())
        return Run.open(self.path)


class Run:
    """Read a finished run folder. ``Run.open(path)``."""

    def __init__(self, path: Path, meta: RunMeta, poses: np.ndarray):
        self.path, self.meta, self.poses = path, meta, poses

    @classmethod
    def open(cls, path: str | os.PathLike) -> "Run":
        path = Path(path)
        mj = path / "run.json"
        if not path.is_dir():
            raise RunError(f"{path}: no such run folder")
        if not mj.is_file():
            raise RunError(f"{mj}: missing; the run is unfinished (the tracker did not complete) or this is not a run folder")
        try:
            meta = RunMeta.from_dict(json.loads(mj.read_text(encoding="utf-8")), str(mj))
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise RunError(f"{mj}: invalid JSON ({e})") from None
        pp = path / "poses.npy"
        poses = load_npy(pp)
        want = (len(meta.frames), len(meta.actors), len(DOFS))
        if poses.shape != want:
            raise RunError(f"{pp}: shape {poses.shape}, run.json implies {want}")
        if poses.dtype.kind != "f" or not np.all(np.isfinite(poses)):
            raise RunError(f"{pp}: poses must be finite floats, got {poses.dtype}"
                           + (" with NaN or inf" if poses.dtype.kind == "f" else ""))
        return cls(path, meta, poses)

    @property
    def sequence_name(self) -> str:
        """``meta.name`` of the sequence the run was made on."""
        return self.meta.sequence_name

    @property
    def sequence_fingerprint(self) -> str | None:
        """:func:`mhhi.fingerprint.sequence_fingerprint` of the sequence the run was made on;
        None for a run written before runs recorded it."""
        return self.meta.sequence_fingerprint or None

    @property
    def tracker(self) -> str:
        return self.meta.tracker

    @property
    def frames(self) -> list[int]:
        return list(self.meta.frames)

    @property
    def n_frames(self) -> int:
        return len(self.meta.frames)

    def vertices(self, actor: str | int) -> np.ndarray | None:
        """(T, V, 3) float64 estimated surface of ``actor``, or None if the run has none."""
        name = self.meta.actors[actor] if isinstance(actor, int) else actor
        p = self.path / "vertices" / f"{name}.npy"
        if not self.meta.has_vertices or not p.is_file():
            return None
        return load_npy(p).astype(np.float64)

    def faces(self, actor: str | int) -> np.ndarray | None:
        """(F, 3) int64 triangles of the run's surface of ``actor`` (``vertices/<actor>.faces.npy``),
        or None: the run's vertices, if any, are then in the topology of the sequence's
        ``actors/<actor>``."""
        name = self.meta.actors[actor] if isinstance(actor, int) else actor
        p = self.path / "vertices" / f"{name}.faces.npy"
        if not self.meta.has_vertices or not p.is_file():
            return None
        f = load_npy(p)
        if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
            raise RunError(f"{p}: faces must be (F, 3) integers, got {f.dtype} {f.shape}")
        return f.astype(np.int64)

    def mesh(self, actor: str | int, template) -> tuple[np.ndarray, np.ndarray]:
        """``(vertices (T, V, 3) float64, faces (F, 3) int64)``: the run's estimated surface of
        ``actor``: its vertices with its faces; its vertices with ``template``'s faces (the
        sequence's :class:`mhhi.actor.Actor` of that name) when no faces are stored; without
        vertices, ``template`` skinned with the run's poses (``Actor.skin``). RunError naming
        the run and actor when stored vertices without faces do not have the template's
        vertex count, or faces index past the vertices."""
        name = self.meta.actors[actor] if isinstance(actor, int) else actor
        i = self.meta.actors.index(name)
        v = self.vertices(name)
        if v is None:
            return template.skin(self.poses[:, i]), np.asarray(template.faces, dtype=np.int64)
        f = self.faces(name)
        if f is None:
            if v.shape[1] != template.n_vertices:
                raise RunError(f"{self.path}: vertices of actor {name!r} have {v.shape[1]} vertices per frame and no "
                               f"faces file; the sequence's actors/{name} has {template.n_vertices}")
            return v, np.asarray(template.faces, dtype=np.int64)
        if len(f) == 0 or f.min() < 0 or f.max() >= v.shape[1]:
            raise RunError(f"{self.path}: faces of actor {name!r} must index its {v.shape[1]} vertices")
        return v, f

    def labels(self, cam: str | int, frame: int) -> np.ndarray | None:
        """(H, W) uint8 person labels at sequence frame ``frame``, or None without labels."""
        if not self.meta.has_labels:
            return None
        name = self.meta.cameras[cam] if isinstance(cam, int) else cam
        return decode_file(self.path / "labels" / name / frame_file(frame, "png"), "label")

    def timings(self):
        """pandas DataFrame (frame, stage, seconds); RunError naming ``timings.csv`` when it is
        missing, unparsable or lacks those columns."""
        import pandas as pd

        p = self.path / "timings.csv"
        try:
            df = pd.read_csv(p)
        except (OSError, ValueError, UnicodeDecodeError) as e:  # pandas' parser errors are ValueErrors
            raise RunError(f"{p}: cannot read ({type(e).__name__}: {e})") from None
        if list(df.columns) != ["frame", "stage", "seconds"]:
            raise RunError(f"{p}: the header must be frame,stage,seconds, got {','.join(map(str, df.columns))}")
        if len(df) and not (pd.api.types.is_integer_dtype(df["frame"]) and pd.api.types.is_numeric_dtype(df["seconds"])):
            raise RunError(f"{p}: frame must be integers and seconds numbers")
        return df

    def seconds_per_frame(self) -> np.ndarray:
        """(T,) total seconds per frame over all stages (zeros if no timings)."""
        df = self.timings()
        tot = df.groupby("frame")["seconds"].sum()
        return np.array([float(tot.get(f, 0.0)) for f in self.frames])


def load_npy(path: Path, *, mmap: bool = False) -> np.ndarray:
    """``np.load`` of one ``.npy`` file of a run (no pickles; memory-mapped read-only with
    ``mmap``); RunError naming the file when it is missing, empty (0 bytes), truncated or not
    an ``.npy`` array."""
    path = Path(path)
    if not path.is_file():
        raise RunError(f"{path}: missing file")
    if path.stat().st_size == 0:
        raise RunError(f"{path}: empty file (0 bytes)")
    try:
        arr = np.load(path, allow_pickle=False, mmap_mode="r" if mmap else None)
    except (OSError, ValueError, EOFError) as e:
        raise RunError(f"{path}: cannot read as a .npy array (truncated or not .npy: {e})") from None
    if not isinstance(arr, np.ndarray):  # an .npz archive under a .npy name
        arr.close()
        raise RunError(f"{path}: an .npz archive, not a .npy array")
    return arr


def _jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))
