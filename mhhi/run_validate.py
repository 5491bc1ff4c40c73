"""Validation of run folders (the submission check): :func:`validate_run`, and the check that a
run belongs to a sequence (:func:`sequence_problems`, used by the scorer).

:func:`validate_run` checks a run folder against ``docs/format.md`` (*Run format*) and returns
every problem found, never raising for a bad run: ``run.json`` (present, JSON, the format and
version, known and required keys of the right types, contiguous frames, the fingerprint's form);
``poses.npy`` (present, not empty, a readable ``.npy``, shape ``(T, n_actors, 39)``, floats,
finite); ``timings.csv`` (the header ``frame,stage,seconds``, three fields a line, the run's
frames, stages of ``run.json``, seconds finite and >= 0, no repeats); ``vertices/`` when
``has_vertices`` (shape ``(T, V, 3)``, floats, finite; faces ``(F, 3)`` integers indexing the
vertices; without faces, the sequence's vertex count of that actor); ``labels/`` when
``has_labels`` (every camera and frame; each PNG's header and end, 8-bit single channel, one
size per camera or the sequence's camera size; the first frame of each camera decoded and its
values in ``0..n_actors``, every frame with ``deep``). With a sequence it also checks that the
run was made on it (:func:`sequence_problems`). Each :class:`~mhhi.sequence_validate.Problem`'s
message begins with the file or folder concerned.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .fingerprint import is_fingerprint, sequence_fingerprint, short_fingerprint
from .run import RUN_FORMAT, SUPPORTED_RUN_VERSIONS, RunError, RunMeta, load_npy
from .sequence_meta import ACTORS_DIR, SequenceError, frame_file
from .sequence_validate import Problem
from .skeleton import DOFS

if TYPE_CHECKING:  # pragma: no cover
    from .sequence import Sequence

__all__ = ["RunSequenceWarning", "sequence_problems", "validate_run"]

_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"IEND\xaeB`\x82"
#: frames of a vertices file checked for finiteness at a time (bounded memory)
_CHUNK = 64


class RunSequenceWarning(UserWarning):
    """A run is scored against a sequence it cannot be matched to exactly (no fingerprint)."""


def _err(out: list[Problem], path: Path | str, message: str) -> None:
    out.append(Problem("error", str(path), message))


def _warn(out: list[Problem], path: Path | str, message: str) -> None:
    out.append(Problem("warning", str(path), message))


# --------------------------------------------------------------------------- run.json


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _names(x: Any) -> bool:
    return isinstance(x, list) and all(isinstance(n, str) and n for n in x) and len(set(x)) == len(x)


#: key -> (test, what it must be)
_KEY_TYPES: dict[str, tuple] = {
    "tracker": (lambda x: isinstance(x, str) and x != "", "a non-empty string"),
    "params": (lambda x: isinstance(x, dict), "an object"),
    "sequence": (lambda x: isinstance(x, str), "a string (the sequence folder)"),
    "sequence_name": (lambda x: isinstance(x, str) and x != "", "a non-empty string"),
    "actors": (_names, "a list of unique names"),
    "cameras": (lambda x: _names(x) and len(x) > 0, "a non-empty list of unique names"),
    "frames": (lambda x: isinstance(x, list) and len(x) > 0 and all(_is_int(f) and f >= 0 for f in x)
               and all(b == a + 1 for a, b in zip(x, x[1:])),
               "a non-empty list of contiguous increasing frame indices >= 0"),
    "stages": (lambda x: isinstance(x, list) and all(isinstance(s, str) and s for s in x) and len(set(x)) == len(x),
               "a list of unique stage names"),
    "has_vertices": (lambda x: isinstance(x, bool), "true or false"),
    "has_labels": (lambda x: isinstance(x, bool), "true or false"),
    "created": (lambda x: isinstance(x, str), "a string (ISO time)"),
    "extra": (lambda x: isinstance(x, dict), "an object"),
    "sequence_fingerprint": (lambda x: x == "" or is_fingerprint(x), "64 lowercase hex digits"),
    "uses_ground_truth": (lambda x: x is None or isinstance(x, bool), "true, false or null"),
}
_REQUIRED = ("tracker", "params", "sequence", "sequence_name", "actors", "cameras", "frames")


def _read_meta(root: Path, out: list[Problem]) -> RunMeta | None:
    mj = root / "run.json"
    if not mj.is_file():
        _err(out, mj, f"{mj}: missing; the run is unfinished (the tracker did not complete) or this is not a run folder")
        return None
    try:
        d = json.loads(mj.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        _err(out, mj, f"{mj}: cannot read ({e})")
        return None
    except json.JSONDecodeError as e:
        _err(out, mj, f"{mj}: invalid JSON ({e})")
        return None
    if not isinstance(d, dict):
        _err(out, mj, f"{mj}: expected a JSON object, got {type(d).__name__}")
        return None
    n = len(out)
    if d.get("format") != RUN_FORMAT:
        _err(out, mj, f"{mj}: 'format' must be {RUN_FORMAT!r}, got {d.get('format')!r}")
    if not _is_int(d.get("format_version")) or d.get("format_version") not in SUPPORTED_RUN_VERSIONS:
        _err(out, mj, f"{mj}: unsupported format_version {d.get('format_version')!r} "
                      f"(supported: {', '.join(map(str, SUPPORTED_RUN_VERSIONS))})")
    known = set(RunMeta.__dataclass_fields__)
    unknown = sorted(set(d) - known)
    if unknown:
        _err(out, mj, f"{mj}: unknown key(s) {unknown} (known: {sorted(known)})")
    missing = [k for k in _REQUIRED if k not in d]
    if missing:
        _err(out, mj, f"{mj}: missing key(s) {missing}")
    for k, (ok, what) in _KEY_TYPES.items():
        if k in d and not ok(d[k]):
            _err(out, mj, f"{mj}: {k!r} must be {what}, got {_short(d[k])}")
    if len(out) > n:
        return None
    try:
        return RunMeta.from_dict(d, str(mj))
    except (RunError, TypeError) as e:  # pragma: no cover - the checks above cover from_dict's
        _err(out, mj, str(e) if isinstance(e, RunError) else f"{mj}: {e}")
        return None


def _short(x: Any) -> str:
    s = json.dumps(x) if not isinstance(x, str) else repr(x)
    return s if len(s) <= 60 else s[:57] + "..."


# --------------------------------------------------------------------------- the sequence


def sequence_problems(meta: RunMeta, run_path: str | os.PathLike, seq: "Sequence") -> list[Problem]:
    """Whether the run (its ``run.json`` ``meta``, at ``run_path``) was made on ``seq``.

    A run with a fingerprint that differs from ``seq``'s: one error naming both sequences
    (names and short fingerprints) and nothing else. A run without one (written before runs
    recorded it): a warning, and an error when its sequence name differs. Then errors for
    actors or cameras other than the sequence's, or frames past its end."""
    where = Path(run_path)
    mj = where / "run.json"
    out: list[Problem] = []
    if meta.sequence_fingerprint:
        fp = sequence_fingerprint(seq)
        if meta.sequence_fingerprint != fp:
            msg = (f"{where}: the run was made on sequence {meta.sequence_name!r} (fingerprint "
                   f"{short_fingerprint(meta.sequence_fingerprint)}), not on {seq.name!r} ({short_fingerprint(fp)}) "
                   f"at {seq.path}")
            if meta.sequence_name == seq.name:
                msg += "; same name, other content: its meta.json, calibration or frame count changed since the run was made"
            return [Problem("error", str(where), msg)]
    else:
        _warn(out, mj, f"{mj}: no sequence_fingerprint (a run written before runs recorded it): checked against "
                       f"{seq.path} by sequence name and frame count only")
        if meta.sequence_name != seq.name:
            _err(out, where, f"{where}: the run was made on sequence {meta.sequence_name!r}, not on {seq.name!r} "
                             f"at {seq.path} (the run records no fingerprint)")
            return out
    if list(meta.actors) != list(seq.actor_names):
        _err(out, mj, f"{mj}: run actors {list(meta.actors)} differ from the sequence's {list(seq.actor_names)}")
    if list(meta.cameras) != list(seq.camera_names):
        _err(out, mj, f"{mj}: run cameras {list(meta.cameras)} differ from the sequence's {list(seq.camera_names)}")
    if meta.frames and meta.frames[-1] >= seq.n_frames:
        _err(out, mj, f"{mj}: run frames go to {meta.frames[-1]}, the sequence has {seq.n_frames} "
                      f"(frames 0..{seq.n_frames - 1})")
    return out


# --------------------------------------------------------------------------- files


def _check_poses(root: Path, meta: RunMeta, out: list[Problem]) -> None:
    pp = root / "poses.npy"
    try:
        poses = load_npy(pp, mmap=True)
    except RunError as e:
        _err(out, pp, str(e))
        return
    want = (len(meta.frames), len(meta.actors), len(DOFS))
    if poses.shape != want:
        _err(out, pp, f"{pp}: shape {poses.shape}, run.json implies (frames, actors, DOFs) = {want}")
    elif poses.dtype.kind != "f":
        _err(out, pp, f"{pp}: dtype {poses.dtype}, expected float64")
    elif not np.all(np.isfinite(poses)):
        _err(out, pp, f"{pp}: {int(np.sum(~np.isfinite(poses)))} NaN or inf value(s)")
    del poses


def _check_timings(root: Path, meta: RunMeta, out: list[Problem]) -> None:
    p = root / "timings.csv"
    if not p.is_file():
        _err(out, p, f"{p}: missing file (frame, stage, seconds: the wall time per frame and stage)")
        return
    try:
        rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        _err(out, p, f"{p}: cannot read as CSV text ({e})")
        return
    if not rows or rows[0] != ["frame", "stage", "seconds"]:
        _err(out, p, f"{p}: the first line must be the header frame,stage,seconds, got "
                     f"{_short(','.join(rows[0])) if rows else 'an empty file'}")
        return
    frames, stages, seen = set(meta.frames), set(meta.stages), set()
    for n, row in enumerate(rows[1:], 2):
        if not row:
            continue
        why = None
        if len(row) != 3:
            why = f"expected 3 fields (frame, stage, seconds), got {len(row)}"
        else:
            f, stage, sec = row
            try:
                f = int(f)
            except ValueError:
                why = f"frame {f!r} is not an integer"
            else:
                try:
                    s = float(sec)
                except ValueError:
                    s = float("nan")
                if f not in frames:
                    why = f"frame {f} is not a frame of the run ({meta.frames[0]}..{meta.frames[-1]})"
                elif meta.stages and stage not in stages:
                    why = f"stage {stage!r} is not one of run.json's stages {list(meta.stages)}"
                elif not (math.isfinite(s) and s >= 0):
                    why = f"seconds {sec!r} is not a finite number >= 0"
                elif (f, stage) in seen:
                    why = f"frame {f} stage {stage!r} is listed twice"
                seen.add((f, stage))
        if why:
            _err(out, p, f"{p}: line {n}: {why}")
            return


def _check_vertices(root: Path, meta: RunMeta, seq: "Sequence | None", out: list[Problem]) -> None:
    if not meta.has_vertices:
        return
    vd = root / "vertices"
    if not vd.is_dir():
        _err(out, vd, f"{vd}: missing folder; run.json says has_vertices")
        return
    T, found = len(meta.frames), 0
    for actor in meta.actors:
        vp, fp = vd / f"{actor}.npy", vd / f"{actor}.faces.npy"
        if not vp.is_file():
            if fp.exists():
                _err(out, fp, f"{fp}: faces without their vertices ({vp.name} is missing)")
            continue
        found += 1
        try:
            v = load_npy(vp, mmap=True)
        except RunError as e:
            _err(out, vp, str(e))
            continue
        if v.ndim != 3 or v.shape[0] != T or v.shape[2] != 3 or v.shape[1] < 1:
            _err(out, vp, f"{vp}: shape {v.shape}, expected (frames={T}, vertices, 3)")
            continue
        if v.dtype.kind != "f":
            _err(out, vp, f"{vp}: dtype {v.dtype}, expected float32")
            continue
        bad = next((t for t in range(0, T, _CHUNK) if not np.all(np.isfinite(v[t:t + _CHUNK]))), None)
        if bad is not None:
            _err(out, vp, f"{vp}: NaN or inf values (from row {bad} on)")
        n_v = v.shape[1]
        del v
        if fp.is_file():
            try:
                f = load_npy(fp)
            except RunError as e:
                _err(out, fp, str(e))
                continue
            if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu" or not len(f):
                _err(out, fp, f"{fp}: faces must be (F, 3) integers with F >= 1, got {f.dtype} {f.shape}")
            elif f.min() < 0 or f.max() >= n_v:
                _err(out, fp, f"{fp}: face indices {int(f.min())}..{int(f.max())} outside the {n_v} vertices of {vp.name}")
        elif seq is not None:
            from .ground_truth import actor_vertex_count

            try:
                n = actor_vertex_count(seq.path / ACTORS_DIR / actor)
            except SequenceError:
                n = None  # the sequence's own problem (mhhi inspect)
            if n is not None and n != n_v:
                _err(out, vp, f"{vp}: {n_v} vertices per frame and no {fp.name}; the sequence's {ACTORS_DIR}/{actor} "
                              f"has {n} (a surface of another topology needs its faces file)")
    if not found:
        _err(out, vd, f"{vd}: no <actor>.npy of the run's actors {list(meta.actors)}, but run.json says has_vertices")


def _png_header(p: Path) -> tuple[str | None, tuple[int, int] | None]:
    """(why the file is not a complete 8-bit single-channel PNG or None, (width, height))."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(33)
            size = fh.seek(0, os.SEEK_END)
            fh.seek(max(0, size - len(_PNG_END)))
            tail = fh.read()
    except OSError as e:
        return f"cannot read ({e})", None
    if not head:
        return "empty file (0 bytes)", None
    if not head.startswith(_PNG_SIG) or head[12:16] != b"IHDR" or len(head) < 33:
        return "not a PNG file (bad signature or header)", None
    w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if head[24] != 8 or head[25] != 0:
        return f"expected an 8-bit single-channel PNG, got bit depth {head[24]}, colour type {head[25]}", (w, h)
    if tail != _PNG_END:
        return "truncated PNG (no IEND chunk at the end)", (w, h)
    return None, (w, h)


def _check_labels(root: Path, meta: RunMeta, seq: "Sequence | None", deep: bool, out: list[Problem]) -> None:
    if not meta.has_labels:
        return
    from .sequence import decode_file

    ld = root / "labels"
    if not ld.is_dir():
        _err(out, ld, f"{ld}: missing folder; run.json says has_labels")
        return
    for d in sorted(ld.iterdir()):
        if d.is_dir() and not d.name.startswith(".") and d.name not in meta.cameras:
            _warn(out, d, f"{d}: not a camera of the run ({list(meta.cameras)}); ignored")
    n_act, T = len(meta.actors), len(meta.frames)
    for cam in meta.cameras:
        cd = ld / cam
        if not cd.is_dir():
            _err(out, cd, f"{cd}: missing folder; with has_labels every camera has a label image per frame")
            continue
        names = set(os.listdir(cd))
        missing = [f for f in meta.frames if frame_file(f, "png") not in names]
        if missing:
            _err(out, cd, f"{cd}: {len(missing)} of {T} label images missing (first: {frame_file(missing[0], 'png')})")
        want = None
        if seq is not None:
            c = seq.camera(cam)
            want = (c.width, c.height)
        bad: dict[str, list[str]] = {}  # kind (file, size, values) -> messages
        decoded = False
        for f in meta.frames:
            if f in missing:
                continue
            p = cd / frame_file(f, "png")
            why, size = _png_header(p)
            kind = "file"
            if why is None and want is None:
                want = size  # without the sequence: one size per camera
            if why is None and size != want:
                where = f"the sequence's camera {cam!r} is" if seq is not None else "the first label image of this camera is"
                why, kind = f"label image is {size[0]}x{size[1]}, {where} {want[0]}x{want[1]}", "size"
            if why is None and (deep or not decoded):
                decoded = True
                try:
                    lab = decode_file(p, "label")
                except SequenceError as e:
                    why = str(e).removeprefix(f"{p}: ")
                else:
                    if int(lab.max()) > n_act:
                        why, kind = (f"label value {int(lab.max())} > {n_act} (0 background, i + 1 = actors[i], "
                                     f"actors {list(meta.actors)})"), "values"
            if why:
                bad.setdefault(kind, []).append(f"{p}: {why}")
        for msgs in bad.values():
            more = f" (and {len(msgs) - 1} more label image(s) of {cd} alike)" if len(msgs) > 1 else ""
            _err(out, cd, msgs[0] + more)


# --------------------------------------------------------------------------- entry


def validate_run(path: str | os.PathLike, sequence: "Sequence | str | os.PathLike | None" = None, *,
                 deep: bool = False) -> list[Problem]:
    """Every problem of the run folder ``path`` (see the module docstring), in the order
    run.json, the sequence, poses, timings, vertices, labels; an empty list for a valid run.
    ``sequence`` (a :class:`~mhhi.sequence.Sequence` or folder) adds the checks against it;
    ``deep`` decodes every label image (else the first of each camera)."""
    from .sequence import Sequence

    root = Path(path)
    out: list[Problem] = []
    if not root.is_dir():
        _err(out, root, f"{root}: not a folder (a run is a folder with run.json)" if root.exists()
             else f"{root}: no such run folder")
        return out
    seq = None
    if sequence is not None:
        try:
            seq = sequence if isinstance(sequence, Sequence) else Sequence.open(sequence)
        except SequenceError as e:
            _err(out, str(sequence), f"{e} (the sequence to check the run against)")
    meta = _read_meta(root, out)
    if meta is None:
        return out
    if seq is not None:
        sp = sequence_problems(meta, root, seq)
        out += sp
        if any(p.severity == "error" for p in sp):
            seq = None  # another sequence (or not matching it): no per-file comparisons with it
    _check_poses(root, meta, out)
    _check_timings(root, meta, out)
    _check_vertices(root, meta, seq, out)
    _check_labels(root, meta, seq, deep, out)
    return out
