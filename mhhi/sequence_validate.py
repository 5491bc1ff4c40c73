"""Validation of sequence folders and the ``mhhi inspect`` text.

Three levels of checking (see docs/format.md, "Validation"):

* structure (``Sequence.open``): meta.json, calibration, and directory *listings* —
  every declared stream has a folder per camera holding exactly the frame files
  ``000000 .. n_frames-1``, actor folders and background plates are present. Nothing is
  decoded.
* shallow (``validate_sequence(path)``): structure, plus the first frame of every
  camera of every stream is decoded and checked (dtype, channels, size against the
  calibration), the first ground-truth frame file and gt/markers.json are parsed, and
  gt/calibration/ (when present) is read and checked against calibration/ (cameras, sizes).
* deep (``validate_sequence(path, deep=True)``): every file is decoded and checked,
  including label value ranges, part/person label consistency, and every actor is
  loaded.

Problems are errors (the sequence is invalid) or warnings (leftover temporary files
from an interrupted write, unexpected extra files, undeclared folders).

Ground truth stored apart: a sequence with ``has_ground_truth`` and a ``gt-apart.json``
(:data:`mhhi.ground_truth.GT_APART_FILE`) instead of ``gt/`` is valid without its ground truth,
which is then not checked (a ``gt/`` beside that file is an error); with ``gt_root`` (the folder
holding its ``gt/``) the ground truth is checked there.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Iterable

import numpy as np

from .atomic import is_temp_name
from .calibration_compare import reprojection_rms
from .ground_truth import GT_APART_FILE, MARKERS_FILE, check_frame_arrays, read_gt_apart, read_markers_json
from .sequence import Sequence, check_image_size, decode_file, expected_size, read_calibration
from .sequence_meta import (
    ACTORS_DIR,
    BACKGROUNDS_DIR,
    CALIBRATION_DIR,
    GT_CALIBRATION_DIR,
    GT_DIR,
    INTRI_FILE,
    META_FILE,
    STREAMS,
    SequenceError,
    SequenceMeta,
    frame_file,
    parse_frame_file,
)
from .skeleton import N_PARTS

#: at most this many file names are listed in one message
_LIST_MAX = 5


@dataclass(frozen=True)
class Problem:
    """One finding. ``message`` names the file (and is the whole story); ``path`` is the
    file or folder concerned."""

    severity: str  # "error" | "warning"
    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.severity}: {self.message}"


@dataclass
class ValidationReport:
    """Result of :func:`validate_sequence`: a list of :class:`Problem`."""

    path: str
    deep: bool = False
    problems: list[Problem] = field(default_factory=list)

    @property
    def errors(self) -> list[Problem]:
        return [p for p in self.problems if p.severity == "error"]

    @property
    def warnings(self) -> list[Problem]:
        return [p for p in self.problems if p.severity == "warning"]

    @property
    def ok(self) -> bool:
        """True when there is no error (warnings allowed)."""
        return not self.errors

    def __iter__(self):
        return iter(self.problems)

    def __len__(self) -> int:
        return len(self.problems)

    def error(self, path: Path | str, message: str) -> None:
        self.problems.append(Problem("error", str(path), message))

    def warning(self, path: Path | str, message: str) -> None:
        self.problems.append(Problem("warning", str(path), message))

    def headline(self) -> str:
        level = "deep" if self.deep else "shallow"
        ne, nw = len(self.errors), len(self.warnings)
        w = f", {nw} warning{'s' if nw != 1 else ''}" if nw else ""
        if ne:
            return f"INVALID ({level} check): {ne} error{'s' if ne != 1 else ''}{w}"
        return f"valid ({level} check){w}"

    def format(self, limit: int | None = 50) -> str:
        lines = [self.headline()]
        shown = self.errors + self.warnings
        for p in shown[: limit if limit is not None else len(shown)]:
            lines.append(f"  {p}")
        if limit is not None and len(shown) > limit:
            lines.append(f"  ... and {len(shown) - limit} more")
        return "\n".join(lines)

    __str__ = format

    def raise_if_invalid(self) -> None:
        """Raise SequenceError listing the errors, if any."""
        if self.errors:
            raise SequenceError(f"{self.path}: invalid sequence:\n" + self.format())


def _names(files: Iterable[str]) -> str:
    fs = sorted(files)
    s = ", ".join(fs[:_LIST_MAX])
    return s + (f", ... ({len(fs)} in all)" if len(fs) > _LIST_MAX else "")


def _frame_listing(folder: Path, ext: str, n_frames: int, rep: ValidationReport, what: str) -> set[int] | None:
    """Check that ``folder`` holds exactly frames 0..n-1 with extension ``ext``.

    Returns the set of present frames (None when the folder is missing)."""
    if not folder.is_dir():
        rep.error(folder, f"{folder}: missing {what} folder")
        return None
    present: set[int] = set()
    for entry in os.scandir(folder):
        name = entry.name
        if name.startswith("."):
            if is_temp_name(name):
                rep.warning(Path(folder, name), f"{Path(folder, name)}: leftover temporary file of an interrupted write (safe to delete)")
            continue
        f = parse_frame_file(name, ext) if entry.is_file() else None
        if f is None:
            rep.warning(Path(folder, name), f"{Path(folder, name)}: unexpected {'folder' if entry.is_dir() else 'file'} (frame files are NNNNNN.{ext})")
            continue
        present.add(f)
    expected = set(range(n_frames))
    missing = expected - present
    extra = present - expected
    if missing or extra:
        parts = []
        if missing:
            parts.append(f"missing {_names(frame_file(f, ext) for f in missing)}")
        if extra:
            parts.append(f"frames beyond the last ({n_frames - 1}): {_names(frame_file(f, ext) for f in extra)}")
        rep.error(
            folder,
            f"{folder}: {what} folder has {len(present)} frame files but meta.json says n_frames={n_frames}: "
            + "; ".join(parts),
        )
    return present


def _gt_apart_problems(root: Path, meta: SequenceMeta, rep: ValidationReport) -> bool:
    """Check ``gt-apart.json``; True when the sequence's ground truth is stored apart (has
    ground truth, the file is present), so its ``gt/`` is not looked for here."""
    marker = root / GT_APART_FILE
    if not marker.exists():
        return False
    try:
        read_gt_apart(root)
    except SequenceError as exc:
        rep.error(marker, str(exc))
    if not meta.has_ground_truth:
        rep.warning(marker, f"{marker}: present but has_ground_truth is false (ignored)")
        return False
    if (root / GT_DIR).exists():
        rep.error(root / GT_DIR, f"{root / GT_DIR}: present although {marker} says the ground truth is stored apart "
                                 "(keep one of them)")
    return True


def structure_problems(root: Path, meta: SequenceMeta, rig=None, rep: ValidationReport | None = None, *,
                       gt_root: Path | None = None) -> list[Problem]:
    """Directory-listing checks (no file is decoded). See module docstring. ``gt_root``: the
    folder holding the sequence's ``gt/`` when it is stored apart (default: ``root``)."""
    root = Path(root)
    rep = rep if rep is not None else ValidationReport(str(root))
    start = len(rep.problems)
    n = meta.n_frames
    declared = set(meta.streams or ())
    gt_base = Path(gt_root) if gt_root is not None else root
    apart = gt_root is None and _gt_apart_problems(root, meta, rep)
    for stream in meta.streams or ():
        spec = STREAMS[stream]
        if spec.ground_truth and apart:
            continue  # stored apart: checked together with the folder that holds it
        ext = meta.ext_of(stream)
        base = (gt_base if spec.ground_truth else root) / stream
        if spec.per_camera:
            if not base.is_dir():
                rep.error(base, f"{base}: missing {stream} folder (meta.json streams lists {stream!r})")
                continue
            for cam in meta.cameras:
                _frame_listing(base / cam, ext, n, rep, f"camera {cam!r} {stream}")
            for entry in os.scandir(base):
                if entry.name.startswith("."):
                    continue
                if entry.name not in meta.cameras:
                    rep.warning(Path(base, entry.name), f"{Path(base, entry.name)}: not a camera of meta.json (ignored)")
        else:
            _frame_listing(base, ext, n, rep, stream)
    # folders of undeclared streams
    for stream, spec in STREAMS.items():
        folder = (gt_base if spec.ground_truth else root) / stream
        if stream not in declared and folder.exists():
            rep.warning(folder, f"{folder}: folder present but {stream!r} is not in meta.json streams (ignored)")
    if not meta.has_ground_truth and (root / GT_DIR).exists():
        rep.warning(root / GT_DIR, f"{root / GT_DIR}: present but has_ground_truth is false (ignored)")
    # backgrounds (optional as a whole; complete if present)
    bg = root / BACKGROUNDS_DIR
    if bg.is_dir():
        for cam in meta.cameras:
            if not (bg / f"{cam}.png").is_file():
                rep.error(bg / f"{cam}.png", f"{bg / (cam + '.png')}: missing background plate (backgrounds/ must hold one per camera)")
        for entry in os.scandir(bg):
            if entry.name.startswith("."):
                if is_temp_name(entry.name):
                    rep.warning(Path(bg, entry.name), f"{Path(bg, entry.name)}: leftover temporary file of an interrupted write (safe to delete)")
                continue
            if not (entry.name.endswith(".png") and entry.name[:-4] in meta.cameras):
                rep.warning(Path(bg, entry.name), f"{Path(bg, entry.name)}: unexpected file in backgrounds/ (ignored)")
    # actors
    for a in meta.actors:
        folder = root / ACTORS_DIR / a
        if not (folder / "actor.json").is_file():
            msg = f"{folder}: missing actor folder (actors/<name>/actor.json)"
            if meta.has_ground_truth:
                rep.error(folder, msg)
            else:
                rep.warning(folder, msg + "; a tracker will need the actor models from elsewhere")
    if (root / ACTORS_DIR).is_dir():
        for entry in os.scandir(root / ACTORS_DIR):
            if not entry.name.startswith(".") and entry.name not in meta.actors:
                rep.warning(Path(root, ACTORS_DIR, entry.name), f"{Path(root, ACTORS_DIR, entry.name)}: not an actor of meta.json (ignored)")
    # temp files at the top level and in calibration/ or gt/
    for d in (root, root / CALIBRATION_DIR, gt_base / GT_DIR, gt_base / GT_CALIBRATION_DIR):
        if d.is_dir():
            for entry in os.scandir(d):
                if is_temp_name(entry.name):
                    rep.warning(Path(d, entry.name), f"{Path(d, entry.name)}: leftover temporary file of an interrupted write (safe to delete)")
    return rep.problems[start:]


def _check_image(seq: Sequence, stream: str, cam: int, frame: int, rep: ValidationReport, deep: bool) -> np.ndarray | None:
    spec = STREAMS[stream]
    p = seq.path_of(stream, cam, frame)
    if not p.is_file():
        return None  # already reported by the listing
    try:
        calib = seq.path / CALIBRATION_DIR / INTRI_FILE
        arr = decode_file(p, spec.kind, expect=expected_size(seq.rig[cam], calib))
        check_image_size(arr, p, seq.rig[cam], calib)
    except SequenceError as exc:
        rep.error(p, str(exc))
        return None
    if deep:
        if spec.kind == "mask":
            bad = np.setdiff1d(np.unique(arr), [0, 255])
            if bad.size:
                rep.error(p, f"{p}: mask values must be 0 or 255, found {bad[:5].tolist()}")
        elif stream == "gt/person_labels":
            if arr.max(initial=0) > seq.n_actors:
                rep.error(p, f"{p}: person label {int(arr.max())} but the sequence has {seq.n_actors} actors (labels 0..{seq.n_actors})")
        elif stream == "gt/part_labels":
            if arr.max(initial=0) > N_PARTS:
                rep.error(p, f"{p}: part label {int(arr.max())} exceeds {N_PARTS} (labels 0..{N_PARTS})")
    return arr


def _check_gt_frame(seq: Sequence, frame: int, rep: ValidationReport, n_markers: int | None) -> None:
    p = seq.path_of("gt/frames", None, frame)
    if not p.is_file():
        return
    try:
        arrays = seq.gt.frame_arrays(frame)
        check_frame_arrays(arrays, seq.n_actors, seq.n_cameras, str(p), n_markers)
    except SequenceError as exc:
        rep.error(p, str(exc))
        return
    if "markers" in arrays and not (seq.gt_root / MARKERS_FILE).is_file():
        rep.error(seq.gt_root / MARKERS_FILE, f"{seq.gt_root / MARKERS_FILE}: missing, but {p} stores markers")
    for k in ("poses", "joints", "markers"):
        if k in arrays and not np.all(np.isfinite(arrays[k])):
            rep.error(p, f"{p}: {k} contains NaN or inf")


def _check_true_calibration(root: Path, meta: SequenceMeta, rig, rep: ValidationReport, gt_base: Path | None = None) -> None:
    """``gt/calibration/`` (optional, under ``gt_base``, default ``root``): parses, and has the
    cameras and image sizes of ``calibration/``."""
    gt_base = root if gt_base is None else gt_base
    folder = gt_base / GT_CALIBRATION_DIR
    if not folder.exists():
        return
    try:
        true_rig = read_calibration(gt_base, meta, GT_CALIBRATION_DIR)
    except SequenceError as exc:
        rep.error(folder, str(exc))
        return
    for est, true in zip(rig, true_rig):
        if est.image_size != true.image_size:
            rep.error(folder / INTRI_FILE, f"{folder / INTRI_FILE}: camera {true.name!r} is {true.width}x{true.height} "
                      f"but {est.width}x{est.height} in {root / CALIBRATION_DIR / INTRI_FILE}")


def validate_sequence(path: str | os.PathLike, *, deep: bool = False, gt_root: str | os.PathLike | None = None) -> ValidationReport:
    """Check a sequence folder; never raises for a bad sequence (problems are reported).

    ``deep=False`` decodes the first frame of every camera and stream; ``deep=True``
    decodes every file and loads every actor. ``gt_root``: the folder holding the
    sequence's ``gt/`` when its ground truth is stored apart (checked there).
    """
    root = Path(path)
    rep = ValidationReport(str(root), deep=deep)
    if not root.is_dir():
        rep.error(root, f"{root}: no such sequence folder")
        return rep
    if gt_root is not None and not (Path(gt_root) / GT_DIR).is_dir():
        rep.error(gt_root, f"{gt_root}: no {GT_DIR}/ folder here (the ground truth of {root})")
        return rep
    try:
        meta = SequenceMeta.load(root / META_FILE)
    except SequenceError as exc:
        rep.error(root / META_FILE, str(exc))
        return rep
    try:
        rig = read_calibration(root, meta)
    except SequenceError as exc:
        rep.error(root / CALIBRATION_DIR, str(exc))
        rig = None
    structure_problems(root, meta, rig, rep, gt_root=Path(gt_root) if gt_root is not None else None)
    if rig is None:
        return rep
    seq = Sequence(root, meta, rig, gt_root=gt_root)
    if seq.has_ground_truth or not meta.has_ground_truth:  # not when stored apart
        _check_true_calibration(root, meta, rig, rep, seq.gt_root)
    frames = range(meta.n_frames) if deep else range(1)
    # images and per-camera ground truth (not when it is stored apart)
    for stream in meta.streams or ():
        if not STREAMS[stream].per_camera or stream == "gt/part_labels":
            continue
        if STREAMS[stream].ground_truth and not seq.has_ground_truth:
            continue
        for c in range(meta.n_cameras):
            for f in frames:
                person = _check_image(seq, stream, c, f, rep, deep)
                if stream == "gt/person_labels" and "gt/part_labels" in meta.streams:
                    part = _check_image(seq, "gt/part_labels", c, f, rep, deep)
                    if deep and person is not None and part is not None and person.shape == part.shape:
                        mismatch = (person > 0) != (part > 0)
                        if mismatch.any():
                            p = seq.path_of("gt/part_labels", c, f)
                            rep.error(p, f"{p}: {int(mismatch.sum())} pixels where exactly one of person and part label is background")
    if seq.has_ground_truth and "gt/part_labels" in (meta.streams or ()) and "gt/person_labels" not in meta.streams:
        for c in range(meta.n_cameras):
            for f in frames:
                _check_image(seq, "gt/part_labels", c, f, rep, deep)
    # backgrounds
    if seq.has_backgrounds:
        for c in range(meta.n_cameras):
            p = seq.background_path(c)
            if p.is_file():
                try:
                    seq.background(c)
                except SequenceError as exc:
                    rep.error(p, str(exc))
    # frame ground truth and markers
    if seq.has_ground_truth:
        n_markers = None
        mpath = seq.gt_root / MARKERS_FILE
        if mpath.is_file():
            try:
                n_markers = len(read_markers_json(mpath, meta)["names"])
            except SequenceError as exc:
                rep.error(mpath, str(exc))
        for f in frames:
            _check_gt_frame(seq, f, rep, n_markers)
    # actors
    if deep and meta.actors:
        try:
            import mhhi.actor  # noqa: F401
        except ImportError as exc:
            rep.warning(root / ACTORS_DIR, f"{root / ACTORS_DIR}: actors not checked (cannot import mhhi.actor: {exc})")
        else:
            for a in meta.actors:
                if (root / ACTORS_DIR / a / "actor.json").is_file():
                    try:
                        seq.actor(a)
                    except SequenceError as exc:
                        rep.error(root / ACTORS_DIR / a, str(exc))
    return rep


# --------------------------------------------------------------------------- summary / inspect


def _size(n: int) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n} B"  # pragma: no cover


def _calibration_error_line(seq: Sequence) -> str | None:
    """With ``gt/calibration/``: the reprojection RMS of ``calibration/`` against it over the
    capture volume (:func:`mhhi.calibration_compare.reprojection_rms`), mean over cameras and worst."""
    if not seq.has_ground_truth or not (seq.gt_root / GT_CALIBRATION_DIR).exists():
        return None
    try:
        true_rig = seq.gt.calibration
        rms = reprojection_rms(true_rig, seq.rig)
    except (SequenceError, ValueError) as exc:
        return f"calibration   estimate; {GT_CALIBRATION_DIR} unreadable: {exc}"
    ok = np.isfinite(rms)
    if not ok.any():
        return f"calibration   estimate; no camera sees the capture volume (reprojection RMS to {GT_CALIBRATION_DIR} undefined)"
    worst = int(np.nanargmax(rms))
    return (f"calibration   estimate: reprojection RMS to {GT_CALIBRATION_DIR} over the capture volume "
            f"{float(np.mean(rms[ok])):.3g} px mean, {rms[worst]:.3g} px worst ({true_rig.names[worst]})")


#: at most this many frames (evenly spaced) enter the template-to-performer distance of ``mhhi inspect``
MODEL_ERROR_FRAMES = 25


def model_error(seq: Sequence, frames: Iterable[int] | None = None) -> dict[str, dict[str, float]] | None:
    """How much a perfect skeleton tracker must still miss: per actor, the template of
    ``actors/`` skinned by the true poses against the performer's true surface
    (``gt/surfaces/``), by :func:`mhhi.surface_distance.surface_to_surface` (vertices of each
    to the other's surface, pooled both ways): ``{"mean_mm", "p90_mm", "frames"}``. None
    without ground-truth surfaces. ``frames`` default: :data:`MODEL_ERROR_FRAMES` evenly spaced."""
    from .surface_distance import surface_to_surface

    if not seq.has_ground_truth or not (seq.gt_root / "gt" / "surfaces").is_dir():
        return None
    n = seq.meta.n_frames
    if frames is None:
        frames = np.unique(np.linspace(0, n - 1, min(n, MODEL_ERROR_FRAMES)).round().astype(int))
    frames = [int(f) for f in frames if seq.gt.has_surface(int(f))]
    if not frames:
        return None
    poses = seq.gt.poses(frames)
    out = {}
    for k, name in enumerate(seq.meta.actors):
        template = seq.actor(name)
        faces_p = seq.gt.performer_faces(name)
        d = []
        for vt, vp in zip(template.skin(poses[:, k]), seq.gt.surfaces(frames, name)):
            d_tp, d_pt = surface_to_surface(vt, template.faces, vp, faces_p)
            d.append(np.concatenate([d_tp, d_pt]))
        d = 1000.0 * np.concatenate(d)
        out[name] = {"mean_mm": float(d.mean()), "p90_mm": float(np.percentile(d, 90)), "frames": len(frames)}
    return out


def _model_error_line(seq: Sequence) -> str | None:
    if seq.has_ground_truth and (seq.gt_root / "gt" / "surfaces").is_dir() and not seq.gt.has_performers:
        return "model error   none: the template in actors/ is the rendered performer (no gt/performers/)"
    try:
        err = model_error(seq)
    except (SequenceError, ValueError, OSError) as exc:
        return f"model error   unreadable: {exc}"
    if not err:
        return None
    parts = [f"{a} {e['mean_mm']:.1f} mm mean, {e['p90_mm']:.1f} mm p90" for a, e in err.items()]
    nf = next(iter(err.values()))["frames"]
    return (f"model error   actors/ skinned at the true pose vs the performer (gt/surfaces, {nf} frames): "
            + "; ".join(parts))


def summary_text(seq: Sequence, report: ValidationReport | None) -> str:
    m = seq.meta
    cams = [f"{c.name} {c.width}x{c.height}" for c in seq.rig]
    sizes = {(c.width, c.height) for c in seq.rig}
    if len(sizes) == 1:
        (w, h), = sizes
        cam_line = f"{m.n_cameras} at {w}x{h}: {', '.join(m.cameras)}"
    else:
        cam_line = f"{m.n_cameras}: {', '.join(cams)}"
    if m.has_ground_truth and not seq.has_ground_truth:  # stored apart, not given
        try:
            info = read_gt_apart(seq.path) or {}
        except SequenceError:
            info = {}
        where = ", ".join(f"{k} {info[k]}" for k in ("release", "suite", "sequence") if k in info)
        gt_line = (f"stored apart ({GT_APART_FILE}{': ' + where if where else ''}); score runs with "
                   f"mhhi score SEQ RUN --gt-from HIDDEN_DIR")
    elif m.has_ground_truth:
        gt = [s for s in (m.streams or ()) if STREAMS[s].ground_truth]
        extra = " + gt/markers.json" if (seq.gt_root / MARKERS_FILE).is_file() else ""
        gt_line = "yes: " + ", ".join(gt) + extra
        if seq.gt_root != seq.path:
            gt_line += f" (in {seq.gt_root})"
    else:
        gt_line = "no"
    g = m.generator
    gen_line = "none (real footage)" if g is None else f"{g.name} {g.version}, seed {g.seed}"
    if g is None and m.has_ground_truth and seq.gt_stored_apart:
        gen_line = "none given (kept with the ground truth)"
    nbytes, nfiles = seq.disk_usage()
    lines = [
        f"sequence      {m.name}   ({seq.path})",
        f"format        {m.format} v{m.format_version}",
        f"frames        {m.n_frames} at {m.fps:g} fps = {m.duration:.2f} s",
        f"cameras       {cam_line}",
        f"actors        {m.n_actors}: {', '.join(m.actors) if m.actors else '-'}",
        f"streams       {', '.join(m.streams or ())} (images .{m.image_ext})"
        + ("; background plates" if seq.has_backgrounds else ""),
        f"ground truth  {gt_line}",
        f"generator     {gen_line}",
        f"created       {m.created or '-'}",
    ]
    calib_line = _calibration_error_line(seq)
    if calib_line:
        lines.append(calib_line)
    model_line = _model_error_line(seq)
    if model_line:
        lines.append(model_line)
    if m.notes:
        lines.append(f"notes         {m.notes}")
    lines.append(f"size on disk  {_size(nbytes)} in {nfiles} files")
    if report is not None:
        lines.append(f"validation    {report.format()}")
    return "\n".join(lines)


def inspect_sequence(path: str | os.PathLike, deep: bool = False, *, file: IO[str] | None = None) -> int:
    """Print the summary and validation result of a sequence (``mhhi inspect SEQ``).

    Returns the exit code: 0 when the sequence is valid (warnings allowed), 1 otherwise.
    """
    out = file if file is not None else sys.stdout
    report = validate_sequence(path, deep=deep)
    try:
        seq = Sequence.open(path, check=False)
    except SequenceError as exc:
        print(f"cannot open {path}: {exc}", file=out)
        print(f"validation    {report.format()}", file=out)
        return 1
    print(summary_text(seq, report), file=out)
    return 0 if report.ok else 1


__all__ = ["Problem", "ValidationReport", "inspect_sequence", "model_error", "structure_problems", "summary_text", "validate_sequence"]
