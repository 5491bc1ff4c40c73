"""Atomic file writes: a file appears under its final name complete, or not at all.

Every writer here puts its bytes in a temporary file in the *same directory* as the
target (so the final ``os.replace`` is a rename within one file system, which POSIX
and Windows both perform atomically) and renames it onto the target only after the
whole content is written. If anything fails first (an exception, an encoder error,
Ctrl-C) the temporary file is removed and an existing target is left untouched. A
process killed hard (SIGKILL, power loss) can leave a temporary file behind; its name
never looks like a finished file:

    .<final name>.tmp-<16 hex digits>      e.g.  .000012.png.tmp-3f9c0a1b2c3d4e5f

Readers must ignore names that start with ``.`` (see :func:`is_temp_name`); the
sequence validator reports leftovers as warnings.

Durability: by default the data is not ``fsync``-ed (an interrupted *process* cannot
leave a half-written target, but after a power cut the OS may lose recent files).
Pass ``fsync=True`` for power-loss durability at a large cost in speed.
"""
from __future__ import annotations

import io
import json
import os
import secrets
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import numpy as np

TEMP_MARK = ".tmp-"


def temp_name_for(path: str | os.PathLike) -> Path:
    """A fresh temporary sibling of ``path``: ``<dir>/.<name>.tmp-<random>``."""
    p = Path(path)
    return p.with_name(f".{p.name}{TEMP_MARK}{secrets.token_hex(8)}")


def is_temp_name(name: str) -> bool:
    """True for names written by this module while a write is in progress (or left by a
    killed process). Readers ignore every dot-file anyway; this names the specific kind."""
    base = os.path.basename(name)
    return base.startswith(".") and TEMP_MARK in base


def _remove(p: Path) -> None:
    try:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
    except FileNotFoundError:
        pass


def remove_stale_temps(root: str | os.PathLike, *, recursive: bool = True) -> list[Path]:
    """Delete the temporary files (and folders) that killed writers left anywhere under
    ``root`` (directly in it with ``recursive=False``; :func:`is_temp_name`); the removed
    paths, sorted. Call it only while no other writer works there (the sequence writer holds
    its lock; a run folder has one writer)."""
    root = Path(root)
    found: list[Path] = []
    if not root.is_dir():
        return found
    for dirpath, dirnames, filenames in os.walk(root):
        if not recursive:
            found.extend(Path(dirpath, n) for n in dirnames + filenames if is_temp_name(n))
            break
        for name in list(dirnames):
            if is_temp_name(name):
                found.append(Path(dirpath, name))
                dirnames.remove(name)  # do not walk into a half-written folder
        found.extend(Path(dirpath, n) for n in filenames if is_temp_name(n))
    for p in found:
        _remove(p)
    return sorted(found)


def _fsync_dir(d: Path) -> None:
    if os.name != "posix":
        return
    fd = os.open(d, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | os.PathLike, *, fsync: bool = False) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    The caller creates the temporary *file* (or *directory*) at the yielded path. On a
    clean exit it is moved onto ``path`` with ``os.replace`` (an existing file is
    replaced atomically). For a directory whose target already exists, the old
    directory is first renamed aside and removed after the swap (two renames: readers
    may briefly see no directory, but never a mixed or partial one). If the body raises,
    or the caller created nothing, or the rename fails, the temporary is removed, the
    target is left as it was, and the exception propagates.

    The parent directory must exist.
    """
    target = Path(path)
    if not target.parent.is_dir():
        raise FileNotFoundError(f"cannot write {target}: directory {target.parent} does not exist")
    tmp = temp_name_for(target)
    try:
        yield tmp
        if not os.path.lexists(tmp):
            raise FileNotFoundError(f"atomic write of {target}: nothing was written to the temporary path {tmp}")
        if fsync and tmp.is_file():
            with open(tmp, "rb") as f:
                os.fsync(f.fileno())
        if tmp.is_dir() and target.is_dir() and not target.is_symlink():
            old = target.with_name(f".{target.name}.old{TEMP_MARK}{secrets.token_hex(8)}")
            os.replace(target, old)
            try:
                os.replace(tmp, target)
            except BaseException:
                os.replace(old, target)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, target)
        if fsync:
            _fsync_dir(target.parent)
    except BaseException:
        _remove(tmp)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes | bytearray | memoryview, *, fsync: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically. Returns ``Path(path)``."""
    target = Path(path)
    with atomic_path(target, fsync=fsync) as tmp:
        with open(tmp, "xb") as f:
            f.write(data)
    return target


def atomic_write_text(path: str | os.PathLike, text: str, *, encoding: str = "utf-8", fsync: bool = False) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8, ``\\n`` line ends on every OS)."""
    return atomic_write_bytes(path, text.encode(encoding), fsync=fsync)


def encode_image(path_or_ext: str | os.PathLike, array: np.ndarray, params: list[int] | None = None) -> bytes:
    """Encode ``array`` with ``cv2.imencode`` for the extension of ``path_or_ext``.

    OpenCV conventions apply: 3-channel arrays are taken as BGR. Raises ValueError when
    OpenCV cannot encode the array in that format.
    """
    import cv2

    s = str(path_or_ext)
    ext = os.path.splitext(s)[1] or s
    if not ext.startswith("."):
        ext = "." + ext
    arr = np.ascontiguousarray(array)
    ok, buf = cv2.imencode(ext, arr, params or [])
    if not ok:
        raise ValueError(f"OpenCV could not encode a {arr.dtype} array of shape {arr.shape} as {ext}")
    return buf.tobytes()


def write_image_atomic(
    path: str | os.PathLike, array: np.ndarray, params: list[int] | None = None, *, fsync: bool = False
) -> Path:
    """Encode ``array`` (OpenCV layout: BGR / gray / uint16 gray) in the format named
    by the file extension, in memory, then write it atomically."""
    data = encode_image(path, array, params)
    return atomic_write_bytes(path, data, fsync=fsync)


def write_npz_atomic(path: str | os.PathLike, *, compress: bool = False, fsync: bool = False, **arrays: Any) -> Path:
    """``np.savez`` (or ``savez_compressed``) of ``arrays`` to ``path``, atomically.

    Unlike ``np.savez`` with a file name, no ``.npz`` is appended: the file is written
    exactly at ``path``. Object arrays are refused (files must load with
    ``allow_pickle=False``).
    """
    for k, v in arrays.items():
        if np.asarray(v).dtype == object:
            raise ValueError(f"write_npz_atomic({path}): array {k!r} has dtype object; it would need pickle")
    buf = io.BytesIO()
    (np.savez_compressed if compress else np.savez)(buf, **arrays)
    return atomic_write_bytes(path, buf.getbuffer(), fsync=fsync)


def write_json_atomic(path: str | os.PathLike, obj: Any, *, indent: int | None = 2, fsync: bool = False) -> Path:
    """Write ``obj`` as strict JSON (NaN/inf refused) with a trailing newline, atomically."""
    text = json.dumps(obj, indent=indent, allow_nan=False, ensure_ascii=False)
    return atomic_write_text(path, text + "\n", fsync=fsync)


__all__ = [
    "remove_stale_temps",
    "TEMP_MARK",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "encode_image",
    "is_temp_name",
    "temp_name_for",
    "write_image_atomic",
    "write_json_atomic",
    "write_npz_atomic",
]
