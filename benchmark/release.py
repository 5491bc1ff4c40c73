"""Frozen benchmark releases: a suite's sequences, a suite file pointing at them and a manifest
of every file's SHA-256, so that everyone benchmarks exactly the same data.

``write_release(suite, out)`` (``mhhi release SUITE --out DIR``) writes::

    DIR/manifest.json                     format "mhhi-release", version 1 (below); written last
    DIR/suite.json                        the suite, its sequences as ``path = "sequences/<name>"``
    DIR/sequences/<name>/                 each sequence: synthesized as ``mhhi bench`` does
                                          (:func:`mhhi.benchmark.runner.prepare_sequence`) or copied

and with ``hidden=True`` (``--hidden``) two parts, each a release with its own manifest::

    DIR/public/manifest.json, suite.json  what is given out
    DIR/public/sequences/<name>/          the sequence without gt/: meta.json keeps has_ground_truth
                                          (without ``generator``, the recipe that would regenerate
                                          the ground truth) and gt-apart.json says where it went
    DIR/public/first_poses/<name>.npy     the first frame's poses (n_actors, 39): ``mhhi track --init``
    DIR/hidden/manifest.json              what is kept: per sequence the public fingerprint
    DIR/hidden/sequences/<name>/gt/       each sequence's gt/ folder
    DIR/synthesized/<name>/               (default ``sequences_dir``) the full synthesized sequences,
                                          part of neither

``manifest.json``: ``format``, ``version``, ``release`` (the release's version string), ``suite``,
``part`` (``full``, ``public`` or ``hidden``), ``created``, ``files`` (top-level files: relative
path -> ``{"sha256", "size"}``), ``sequences`` (name -> ``path``, ``fingerprint``
(:func:`mhhi.fingerprint.sequence_fingerprint`), ``ground_truth`` (``included``, ``apart``,
``none``), ``files`` relative to the sequence folder), and ``checksum``: the SHA-256 of the
canonical JSON of every other key (it tells an edited manifest; it is no signature).

:func:`verify_release` lists every problem (missing, changed (size first, then SHA-256) or extra
file; an edited manifest), each naming the file. :func:`check_suite_release` is what
:func:`~mhhi.benchmark.runner.run_suite` calls before any job: a suite whose file or ``path``
sequences lie in a release folder (a ``manifest.json`` of format ``mhhi-release`` there or in a
folder above) is run only when the release verifies. :func:`resolve_gt_root` finds a public
sequence's ground truth in a hidden part (``mhhi score SEQ RUN --gt-from HIDDEN``).
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from mhhi.atomic import atomic_path, atomic_write_bytes, write_json_atomic
from mhhi.ground_truth import GT_APART_FILE, GT_APART_FORMAT
from mhhi.sequence_meta import GT_DIR, META_FILE, SequenceError, SequenceMeta, now_iso

from .suite import Suite, load_suite

__all__ = ["RELEASE_FORMAT", "RELEASE_VERSION", "MANIFEST_FILE", "PUBLIC_DIR", "HIDDEN_DIR", "ReleaseError", "ReleaseResult",
           "write_release", "verify_release", "release_parts", "read_manifest", "manifest_checksum", "file_sha256",
           "find_release", "suite_releases", "check_suite_release", "resolve_gt_root"]

RELEASE_FORMAT = "mhhi-release"
RELEASE_VERSION = 1
MANIFEST_FILE = "manifest.json"
SUITE_FILE = "suite.json"
SEQUENCES_DIR = "sequences"
FIRST_POSES_DIR = "first_poses"
PUBLIC_DIR, HIDDEN_DIR, SYNTH_DIR = "public", "hidden", "synthesized"
PARTS = ("full", "public", "hidden")
#: what an unfinished release folder may hold (anything else: the folder is not ours to write into)
_OWN_ENTRIES = {SEQUENCES_DIR, SUITE_FILE, FIRST_POSES_DIR, PUBLIC_DIR, HIDDEN_DIR, SYNTH_DIR}
_VERSION_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}$")
_CHUNK = 1 << 20


class ReleaseError(ValueError):
    """A release cannot be written, is not a release, or does not verify (the message names the file)."""


@dataclass
class ReleaseResult:
    """What :func:`write_release` wrote: the manifests by part, the suite file(s), counts."""

    out: Path
    manifests: dict[str, Path] = field(default_factory=dict)
    suite_file: Path | None = None
    sequences: list[str] = field(default_factory=list)
    n_files: int = 0
    n_bytes: int = 0


# --------------------------------------------------------------------------- hashing and manifests


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 (64 hex digits) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()


def manifest_checksum(manifest: dict) -> str:
    """SHA-256 of the canonical JSON (sorted keys, no spaces, UTF-8) of ``manifest`` less ``checksum``."""
    body = {k: v for k, v in manifest.items() if k != "checksum"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _is_release_manifest(path: Path) -> bool:
    """Whether ``path`` is a file whose JSON says ``"format": "mhhi-release"`` (other manifest.json
    files, e.g. of other tools, are not releases)."""
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(d, dict) and d.get("format") == RELEASE_FORMAT


def read_manifest(folder: str | os.PathLike) -> dict:
    """The parsed ``manifest.json`` of a release part; ReleaseError naming the file when it is
    missing, not JSON, not of format ``mhhi-release`` or of an unsupported version."""
    p = Path(folder) / MANIFEST_FILE
    if not p.is_file():
        raise ReleaseError(f"{Path(folder)}: no {MANIFEST_FILE} (not a release folder)")
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReleaseError(f"{p}: cannot parse: {exc}") from None
    if not isinstance(d, dict) or d.get("format") != RELEASE_FORMAT:
        raise ReleaseError(f"{p}: not a release manifest (format must be {RELEASE_FORMAT!r})")
    if d.get("version") != RELEASE_VERSION:
        raise ReleaseError(f"{p}: unsupported release manifest version {d.get('version')!r} (this reader: {RELEASE_VERSION})")
    return d


def _safe_rel(rel: Any) -> bool:
    if not isinstance(rel, str) or not rel or "\\" in rel:
        return False
    p = PurePosixPath(rel)
    return not p.is_absolute() and ".." not in p.parts and "." not in p.parts


def _check_listing(files: Any, where: str) -> str | None:
    """Why a ``files`` table is malformed, or None."""
    if not isinstance(files, dict):
        return f"{where}: 'files' must be an object of relative path -> {{sha256, size}}"
    for rel, e in files.items():
        if not _safe_rel(rel):
            return f"{where}: file path {rel!r} must be a relative path inside the release"
        if (not isinstance(e, dict) or not isinstance(e.get("sha256"), str) or len(e["sha256"]) != 64
                or not isinstance(e.get("size"), int) or isinstance(e.get("size"), bool) or e["size"] < 0):
            return f"{where}: files[{rel!r}] must be {{\"sha256\": 64 hex digits, \"size\": bytes}}"
    return None


def _listed(root: Path, m: dict, mpath: Path) -> tuple[list[tuple[Path, int, str]], list[Path], list[str]]:
    """(every listed file as (path, size, sha256), the sequence folders, problems of the manifest's form)."""
    entries: list[tuple[Path, int, str]] = []
    folders: list[Path] = []
    bad = _check_listing(m.get("files", {}), str(mpath))
    if bad:
        return [], [], [bad]
    entries += [(root / rel, e["size"], e["sha256"]) for rel, e in sorted(m.get("files", {}).items())]
    seqs = m.get("sequences")
    if not isinstance(seqs, dict):
        return [], [], [f"{mpath}: 'sequences' must be an object of sequence name -> entry"]
    for name, s in sorted(seqs.items()):
        where = f"{mpath}: sequences[{name!r}]"
        if not isinstance(s, dict) or not _safe_rel(s.get("path")):
            return [], [], [f"{where}: must hold 'path', a relative folder inside the release"]
        bad = _check_listing(s.get("files"), where)
        if bad:
            return [], [], [bad]
        folder = root / s["path"]
        folders.append(folder)
        entries += [(folder / rel, e["size"], e["sha256"]) for rel, e in sorted(s["files"].items())]
    return entries, folders, []


def _walk_files(folder: Path) -> list[Path]:
    """Every file under ``folder`` (dot files included), sorted."""
    out = []
    for d, dirs, files in os.walk(folder):
        dirs.sort()
        out += [Path(d) / f for f in sorted(files)]
    return out


def _verify_part(root: Path, progress: bool) -> list[str]:
    mpath = root / MANIFEST_FILE
    try:
        m = read_manifest(root)
    except ReleaseError as exc:
        return [str(exc)]
    problems = []
    if m.get("checksum") != manifest_checksum(m):
        problems.append(f"{mpath}: checksum mismatch: the manifest was changed after it was written")
    entries, folders, bad = _listed(root, m, mpath)
    if bad:
        return problems + bad
    listed = {p for p, _, _ in entries}
    gone = [f for f in folders if not f.is_dir()]
    problems += [f"{f}: missing sequence folder (listed in {mpath})" for f in gone]
    to_hash = []
    for p, size, sha in entries:  # sizes first: cheap, and most changes show there
        if any(f in p.parents for f in gone):
            continue
        try:
            st = p.stat()
        except OSError:
            problems.append(f"{p}: missing (listed in {mpath})")
            continue
        if not p.is_file():
            problems.append(f"{p}: not a file (listed in {mpath})")
        elif st.st_size != size:
            problems.append(f"{p}: changed: {st.st_size} bytes, {mpath} lists {size}")
        else:
            to_hash.append((p, sha))
    for folder in folders:
        if folder.is_dir():
            problems += [f"{p}: extra file, not in {mpath}" for p in _walk_files(folder) if p not in listed]
    # a sequence folder that the manifest does not list
    parents = {f.parent for f in folders} | ({root / SEQUENCES_DIR} if (root / SEQUENCES_DIR).is_dir() else set())
    for parent in sorted(parents):
        if parent != root and parent.is_dir():
            for e in sorted(os.scandir(parent), key=lambda e: e.name):
                if Path(e.path) not in folders:
                    problems.append(f"{e.path}: extra {'folder' if e.is_dir() else 'file'}, not a sequence of {mpath}")
    bar = None
    if progress and to_hash:
        from tqdm import tqdm

        bar = tqdm(total=len(to_hash), unit="file", desc=f"verify {root}")
    try:
        for p, sha in to_hash:
            try:
                if file_sha256(p) != sha:
                    problems.append(f"{p}: changed: its SHA-256 differs from the one {mpath} lists")
            except OSError as exc:
                problems.append(f"{p}: cannot read: {exc}")
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return problems


def release_parts(folder: str | os.PathLike) -> list[Path]:
    """The release parts in ``folder``: itself when it holds a manifest.json, else its ``public/``
    and ``hidden/`` that do (a hidden release's top folder); ReleaseError when there is none."""
    root = Path(folder)
    if not root.is_dir():
        raise ReleaseError(f"{root}: no such release folder")
    if (root / MANIFEST_FILE).is_file():
        return [root]
    parts = [root / d for d in (PUBLIC_DIR, HIDDEN_DIR) if (root / d / MANIFEST_FILE).is_file()]
    if not parts:
        raise ReleaseError(f"{root}: no {MANIFEST_FILE} (not a release folder, nor one of public/ and hidden/ parts)")
    return parts


def verify_release(folder: str | os.PathLike, *, progress: bool = False) -> list[str]:
    """Every problem of a release folder, each a message beginning with the file concerned:
    the manifest unreadable or changed (checksum), a listed file missing, of another size or
    (sizes equal) another SHA-256, a file or sequence folder that the manifest does not list.
    An empty list: the release is exactly as written. A hidden release's top folder verifies
    both parts. ReleaseError when ``folder`` holds no release at all."""
    problems = []
    for part in release_parts(folder):
        problems += _verify_part(part, progress)
    return problems


# --------------------------------------------------------------------------- releases of a suite


def find_release(path: str | os.PathLike) -> Path | None:
    """The nearest folder at or above ``path`` (a file's folder for a file) holding a release
    ``manifest.json``, or None."""
    p = Path(path).resolve()
    if not p.is_dir():
        p = p.parent
    for d in (p, *p.parents):
        if _is_release_manifest(d / MANIFEST_FILE):
            return d
    return None


def suite_releases(suite: Suite) -> list[Path]:
    """The release folders that hold ``suite``'s file or any of its ``path`` sequences."""
    found: list[Path] = []
    where = ([suite.source] if suite.source and suite.source != "<suite>" else []) + \
            [s.path for s in suite.sequences if s.path is not None]
    for w in where:
        r = find_release(w)
        if r is not None and r not in found:
            found.append(r)
    return found


def check_suite_release(suite: Suite, release: str | os.PathLike | None = None, *, progress: bool = False) -> list[Path]:
    """Verify every release ``suite`` lives in (:func:`suite_releases`) and ``release`` when given;
    ReleaseError naming the first changed, missing or extra file. Returns the folders verified."""
    folders = suite_releases(suite)
    if release is not None and Path(release).resolve() not in folders:
        folders.append(Path(release).resolve())
    for folder in folders:
        problems = verify_release(folder, progress=progress)
        if problems:
            more = f" (and {len(problems) - 1} more problem(s); run `mhhi release --verify {folder}`)" if len(problems) > 1 else ""
            raise ReleaseError(f"release {folder} does not verify: {problems[0]}{more}")
    return folders


# --------------------------------------------------------------------------- writing


def _copy_hashed(src: Path, dst: Path) -> tuple[str, int]:
    """Copy ``src`` to ``dst`` atomically; (sha256, size) of the bytes written."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    h, n = hashlib.sha256(), 0
    with atomic_path(dst) as tmp:
        with open(src, "rb") as fi, open(tmp, "xb") as fo:
            for chunk in iter(lambda: fi.read(_CHUNK), b""):
                h.update(chunk)
                fo.write(chunk)
                n += len(chunk)
    return h.hexdigest(), n


def _write_hashed(dst: Path, data: bytes) -> tuple[str, int]:
    dst.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(dst, data)
    return hashlib.sha256(data).hexdigest(), len(data)


def _sequence_files(folder: Path) -> list[str]:
    """Relative POSIX paths of a sequence's files, sorted; names starting with ``.`` (temporary
    files of writes in progress, as everywhere in the format) are left out."""
    out = []
    for d, dirs, files in os.walk(folder):
        dirs[:] = sorted(x for x in dirs if not x.startswith("."))
        rel = Path(d).relative_to(folder)
        out += [(rel / f).as_posix() for f in sorted(files) if not f.startswith(".")]
    return out


def _existing_release(out: Path) -> Path | None:
    for d in (out, out / PUBLIC_DIR, out / HIDDEN_DIR):
        if (d / MANIFEST_FILE).exists():
            return d / MANIFEST_FILE
    return None


def _check_out(out: Path) -> None:
    """Refuse a folder that holds a release, or anything but an unfinished release's own entries."""
    if out.exists() and not out.is_dir():
        raise ReleaseError(f"{out}: exists and is not a folder")
    m = _existing_release(out)
    if m is not None:
        try:
            d = read_manifest(m.parent)
            what = f"release {d.get('release')!r} of suite {d.get('suite')!r} ({d.get('part')} part, written {d.get('created')})"
        except ReleaseError:
            what = "a release manifest"
        raise ReleaseError(f"{out}: already holds {what} in {m}; a release is frozen: choose another --out, or remove "
                           f"{out} to write it again")
    if out.is_dir():
        other = sorted(e.name for e in os.scandir(out) if e.name not in _OWN_ENTRIES and not e.name.startswith("."))
        if other:
            raise ReleaseError(f"{out}: not empty and not an unfinished release (holds {', '.join(other[:5])}); choose a new "
                               "or empty folder")


def _suite_dict(suite: Suite, paths: dict[str, str]) -> dict:
    """The suite as a file of the release: its sequences by ``path`` (relative to the file)."""
    d: dict[str, Any] = {"name": suite.name}
    if suite.description:
        d["description"] = suite.description
    d["rank_by"] = suite.rank_by
    if suite.reference:
        d["reference"] = suite.reference
    if suite.paired:
        d["paired"] = list(suite.paired)
    d["sequences"] = [{"name": s.name, "path": paths[s.name], **({"group": s.group} if s.group else {})}
                      for s in suite.sequences]
    d["trackers"] = [{k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(t).items() if v is not None}
                     for t in suite.trackers]
    if suite.claims:
        d["claims"] = [{k: v for k, v in vars(c).items() if v != "" or k != "figure"} for c in suite.claims]
    return d


def _finish_manifest(m: dict) -> dict:
    m["checksum"] = manifest_checksum(m)
    return m


def _npy_bytes(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(arr, dtype=np.float64), allow_pickle=False)
    return buf.getvalue()


def write_release(suite: Suite | str | os.PathLike, out: str | os.PathLike, *, version: str = "1", hidden: bool = False,
                  sequences_dir: str | os.PathLike | None = None, workers: int | None = None, scheduler: Any = None,
                  progress: bool = True) -> ReleaseResult:
    """Write the release of ``suite`` into ``out`` (see the module docstring) and verify it.

    ``sequences_dir``: where ``synth`` sequences are synthesized or reused (as ``mhhi bench
    --sequences``); default ``out/sequences`` (in place), with ``hidden`` ``out/synthesized``.
    ``path`` sequences must validate (``mhhi inspect``) and are copied, files whose names start
    with ``.`` left out. Every file is written atomically and the manifests last; ``out`` holding
    a release, or anything but an unfinished release, is refused (ReleaseError)."""
    from mhhi.fingerprint import sequence_fingerprint
    from mhhi.sequence import Sequence
    from mhhi.sequence_validate import validate_sequence

    from .runner import prepare_sequence

    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    out = Path(out)
    if not isinstance(version, str) or not _VERSION_RE.match(version):
        raise ReleaseError(f"release version must be 1-64 letters, digits, _ . + - (starting with a letter or digit), "
                           f"got {version!r}")
    _check_out(out)
    out.mkdir(parents=True, exist_ok=True)
    pub = out / PUBLIC_DIR if hidden else out
    hid = out / HIDDEN_DIR if hidden else None
    seq_root = Path(sequences_dir) if sequences_dir else (out / SYNTH_DIR if hidden else out / SEQUENCES_DIR)
    if any(e.synth is not None for e in suite.sequences):
        seq_root.mkdir(parents=True, exist_ok=True)

    # 1. every sequence ready (synthesized as mhhi bench does, or an existing one that validates)
    sources: dict[str, Path] = {}
    for entry in suite.sequences:
        try:
            src = prepare_sequence(entry, seq_root, workers=workers, scheduler=scheduler, progress=progress)
        except SequenceError as exc:
            raise ReleaseError(f"sequence {entry.name!r}: {exc}") from None
        report = validate_sequence(src)
        if not report.ok:
            raise ReleaseError(f"sequence {entry.name!r}: {report.errors[0].message} (run `mhhi inspect {src}`)")
        sources[entry.name] = Path(src)

    # 2. copy (or hash in place), splitting gt/ off with hidden
    plan = {name: _sequence_files(src) for name, src in sources.items()}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(len(v) for v in plan.values()), unit="file", desc=f"release {suite.name}")
    pub_seqs: dict[str, dict] = {}
    hid_seqs: dict[str, dict] = {}
    top: dict[str, dict] = {}
    res = ReleaseResult(out, sequences=list(sources))
    try:
        for name, src in sources.items():
            rel_dir = f"{SEQUENCES_DIR}/{name}"
            dst = pub / rel_dir
            meta = SequenceMeta.load(src / META_FILE)
            split = hidden and meta.has_ground_truth and (src / GT_DIR).is_dir()
            in_place = src.resolve() == dst.resolve()
            if in_place and split:
                raise ReleaseError(f"{src}: with --hidden the full sequences must lie outside the public part {pub} "
                                   "(--sequences)")
            pub_files: dict[str, dict] = {}
            hid_files: dict[str, dict] = {}
            for rel in plan[name]:
                s = src / rel
                if split and rel.startswith(GT_DIR + "/"):
                    sha, n = _copy_hashed(s, hid / rel_dir / rel)
                    hid_files[rel] = {"sha256": sha, "size": n}
                elif split and rel == META_FILE:  # the recipe (generator) would regenerate the ground truth
                    public_meta = SequenceMeta.from_dict({**meta.to_dict(), "generator": None})
                    sha, n = _write_hashed(dst / rel, public_meta.to_json().encode("utf-8"))
                    pub_files[rel] = {"sha256": sha, "size": n}
                elif in_place:  # synthesized where the release keeps it
                    pub_files[rel] = {"sha256": file_sha256(s), "size": s.stat().st_size}
                else:
                    sha, n = _copy_hashed(s, dst / rel)
                    pub_files[rel] = {"sha256": sha, "size": n}
                if bar is not None:
                    bar.update(1)
            if split:
                marker = {"format": GT_APART_FORMAT, "version": 1, "release": version, "suite": suite.name,
                          "sequence": name, "hidden_path": f"{HIDDEN_DIR}/{rel_dir}"}
                sha, n = _write_hashed(dst / GT_APART_FILE, (json.dumps(marker, indent=2) + "\n").encode("utf-8"))
                pub_files[GT_APART_FILE] = {"sha256": sha, "size": n}
                poses = Sequence.open(src).gt.frame(0).poses
                rel = f"{FIRST_POSES_DIR}/{name}.npy"
                sha, n = _write_hashed(pub / rel, _npy_bytes(poses))
                top[rel] = {"sha256": sha, "size": n}
            fp = sequence_fingerprint(Sequence.open(dst, check=False))
            apart = split or (src / GT_APART_FILE).is_file()
            gt_state = ("apart" if apart else "included") if meta.has_ground_truth else "none"
            pub_seqs[name] = {"path": rel_dir, "fingerprint": fp, "ground_truth": gt_state,
                              "n_files": len(pub_files), "bytes": sum(e["size"] for e in pub_files.values()),
                              "files": dict(sorted(pub_files.items()))}
            if split:
                hid_seqs[name] = {"path": rel_dir, "fingerprint": fp, "full_fingerprint": sequence_fingerprint(src),
                                  "generator": None if meta.generator is None else meta.generator.to_dict(),
                                  "n_files": len(hid_files), "bytes": sum(e["size"] for e in hid_files.values()),
                                  "files": dict(sorted(hid_files.items()))}
            res.n_files += len(pub_files) + len(hid_files)
            res.n_bytes += pub_seqs[name]["bytes"] + (hid_seqs[name]["bytes"] if split else 0)
    finally:
        if bar is not None:
            bar.close()

    # 3. the suite, pointing at the release's sequences; it must load as it is
    suite_file = pub / SUITE_FILE
    data = (json.dumps(_suite_dict(suite, {n: s["path"] for n, s in pub_seqs.items()}), indent=2) + "\n").encode("utf-8")
    sha, n = _write_hashed(suite_file, data)
    top[SUITE_FILE] = {"sha256": sha, "size": n}
    load_suite(suite_file)
    res.suite_file = suite_file

    # 4. the manifests, last (the hidden part names the public manifest's checksum)
    head = {"format": RELEASE_FORMAT, "version": RELEASE_VERSION, "release": version, "suite": suite.name,
            "created": now_iso()}
    public = _finish_manifest({**head, "part": "public" if hidden else "full", "files": dict(sorted(top.items())),
                               "sequences": pub_seqs})
    if hidden:
        hidden_m = _finish_manifest({**head, "part": "hidden", "public_checksum": public["checksum"], "files": {},
                                     "sequences": hid_seqs})
        write_json_atomic(hid / MANIFEST_FILE, hidden_m)
        res.manifests["hidden"] = hid / MANIFEST_FILE
    write_json_atomic(pub / MANIFEST_FILE, public)
    res.manifests[public["part"]] = pub / MANIFEST_FILE

    # 5. read back: every file as listed, and with hidden each public sequence valid alone and with its gt/
    problems = verify_release(out, progress=progress)
    if hidden and not problems:
        for name, s in pub_seqs.items():
            for gt_root in ([None, hid / s["path"]] if name in hid_seqs else [None]):
                report = validate_sequence(pub / s["path"], gt_root=gt_root)
                if not report.ok:
                    problems.append(f"{pub / s['path']}: invalid in the release"
                                    + (f" with its ground truth {gt_root}" if gt_root else "")
                                    + f": {report.errors[0].message}")
    if problems:  # not a release: the manifests go, so that a corrected run can write it
        for m in res.manifests.values():
            m.unlink(missing_ok=True)
        raise ReleaseError(f"{out}: the release was written but does not verify: {problems[0]}"
                           + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else "")
                           + "; its manifests were removed")
    return res


# --------------------------------------------------------------------------- the hidden ground truth


def resolve_gt_root(gt_from: str | os.PathLike, sequence: str | os.PathLike) -> Path:
    """The folder holding the ``gt/`` of the (public) sequence folder ``sequence``, from
    ``gt_from``: a release's hidden part (its ``manifest.json``; the sequence is the one its
    ``gt-apart.json`` names, else the one of the same fingerprint; it must have the fingerprint
    the hidden manifest records, and its files must verify), or a folder that holds a ``gt/``
    (inside a hidden part: it must be that sequence's; elsewhere it is taken as it is).
    ReleaseError naming the folder otherwise."""
    from mhhi.fingerprint import sequence_fingerprint, short_fingerprint
    from mhhi.ground_truth import read_gt_apart
    from mhhi.sequence import Sequence

    g, seq_path = Path(gt_from), Path(sequence)
    if not g.is_dir():
        raise ReleaseError(f"{g}: no such folder (--gt-from: a release's hidden part, or a folder holding gt/)")
    if (g / MANIFEST_FILE).is_file():
        m = read_manifest(g)
        if m.get("part") != "hidden":
            raise ReleaseError(f"{g / MANIFEST_FILE}: the {m.get('part')!r} part of release {m.get('release')!r}, not a "
                               f"hidden part (give the release's {HIDDEN_DIR}/ folder)")
        entries, _, bad = _listed(g, m, g / MANIFEST_FILE)
        if bad:
            raise ReleaseError(bad[0])
        seqs = m["sequences"]
        fp = sequence_fingerprint(Sequence.open(seq_path, check=False))
        info = read_gt_apart(seq_path) or {}
        name = info.get("sequence")
        if name is None or name not in seqs:
            names = [n for n, s in seqs.items() if s.get("fingerprint") == fp]
            if not names:
                raise ReleaseError(f"{g}: holds the ground truth of {sorted(seqs)} (release {m.get('release')!r}), none with "
                                   f"the fingerprint of {seq_path} ({short_fingerprint(fp)})")
            name = names[0]
        entry = seqs[name]
        if entry.get("fingerprint") != fp:
            raise ReleaseError(f"{seq_path}: fingerprint {short_fingerprint(fp)}, but {g / MANIFEST_FILE} holds the ground "
                               f"truth of sequence {name!r} for fingerprint {short_fingerprint(entry.get('fingerprint'))}: "
                               "not the sequence of this release")
        folder = g / entry["path"]
        for p, size, sha in entries:
            if folder in p.parents:
                if not p.is_file():
                    raise ReleaseError(f"{p}: missing (listed in {g / MANIFEST_FILE})")
                if p.stat().st_size != size or file_sha256(p) != sha:
                    raise ReleaseError(f"{p}: changed since the release was written (listed in {g / MANIFEST_FILE})")
        return folder
    if (g / GT_DIR).is_dir():
        part = find_release(g)
        if part is not None and part.resolve() != g.resolve():  # a sequence folder of a hidden part: it must be this one's
            want = resolve_gt_root(part, seq_path)
            if want.resolve() != g.resolve():
                raise ReleaseError(f"{g}: the ground truth of another sequence of {part} than {seq_path} (its own is {want})")
        return g
    raise ReleaseError(f"{g}: neither a release's hidden part ({MANIFEST_FILE}) nor a folder holding {GT_DIR}/")
