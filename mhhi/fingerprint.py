"""A sequence's fingerprint: a SHA-256 that tells whether a run was made on this sequence.

:func:`sequence_fingerprint` hashes, as one canonical JSON document,

* ``meta.json`` as parsed (:class:`~mhhi.sequence_meta.SequenceMeta`, so key order, spacing
  and omitted defaults do not matter) without ``created`` and ``notes`` (when and why it
  was written, not what it holds);
* the calibration as read: every camera of ``calibration/`` (and of ``gt/calibration/``
  when present) in ``meta.json`` order, name, image size, K, dist, R, t rounded to 1e-10;
* the image listing: per camera of ``images/`` the number of frame files with the image
  extension. The image bytes are *not* read (that would read the whole sequence): a
  re-rendered sequence with the same meta, calibration and frame count has the same
  fingerprint, and so do two copies of a sequence in different folders.

:func:`short_fingerprint` is the 12-hex-digit form for messages. ``RunWriter`` records the
fingerprint in ``run.json`` (``sequence_fingerprint``) and the scorer compares it.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .sequence_meta import GT_CALIBRATION_DIR, parse_frame_file

if TYPE_CHECKING:  # pragma: no cover
    from .rig import Rig
    from .sequence import Sequence

__all__ = ["FINGERPRINT_VERSION", "SHORT_LENGTH", "fingerprint_document", "sequence_fingerprint",
           "short_fingerprint", "is_fingerprint"]

#: Changes when what is hashed changes (part of the hashed document).
FINGERPRINT_VERSION = 1
#: hex digits of :func:`short_fingerprint`
SHORT_LENGTH = 12
#: meta.json keys left out of the hash: they say when and why, not what
VOLATILE_META_KEYS = ("created", "notes")


def _cameras(rig: "Rig") -> list[dict]:
    def num(a) -> list:
        return (np.round(np.asarray(a, dtype=np.float64), 10) + 0.0).tolist()  # + 0.0: no -0.0

    return [{"name": c.name, "width": int(c.width), "height": int(c.height), "K": num(c.K), "dist": num(c.dist),
             "R": num(c.R), "t": num(c.t)} for c in rig]


def _image_listing(seq: "Sequence") -> list[dict]:
    ext = seq.meta.image_ext
    out = []
    for cam in seq.camera_names:
        folder = seq.path / "images" / cam
        try:
            n = sum(1 for e in os.scandir(folder) if parse_frame_file(e.name, ext) is not None)
        except OSError:
            n = 0
        out.append({"camera": cam, "frames": n})
    return out


def fingerprint_document(sequence: "Sequence | str | os.PathLike") -> dict:
    """The JSON-able document :func:`sequence_fingerprint` hashes (see the module docstring)."""
    from .sequence import Sequence, read_calibration

    seq = sequence if isinstance(sequence, Sequence) else Sequence.open(sequence, check=False)
    meta = {k: v for k, v in seq.meta.to_dict().items() if k not in VOLATILE_META_KEYS}
    gt_rig = None
    if seq.has_ground_truth and (Path(seq.path) / GT_CALIBRATION_DIR).is_dir():
        gt_rig = read_calibration(seq.path, seq.meta, GT_CALIBRATION_DIR)
    return {"fingerprint_version": FINGERPRINT_VERSION, "meta": meta, "calibration": _cameras(seq.rig),
            "gt_calibration": None if gt_rig is None else _cameras(gt_rig),
            "image_ext": seq.meta.image_ext, "images": _image_listing(seq)}


def sequence_fingerprint(sequence: "Sequence | str | os.PathLike") -> str:
    """SHA-256 (64 hex digits) of a sequence's meta.json without ``created``/``notes``, its
    calibration as read and its image listing (counts, not bytes). ``sequence`` is a
    :class:`~mhhi.sequence.Sequence` or a folder (SequenceError when it is not one)."""
    text = json.dumps(fingerprint_document(sequence), sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def short_fingerprint(fingerprint: str | None) -> str:
    """The first :data:`SHORT_LENGTH` hex digits (``"none"`` for a missing fingerprint)."""
    return fingerprint[:SHORT_LENGTH] if fingerprint else "none"


def is_fingerprint(value: object) -> bool:
    """Whether ``value`` is a full fingerprint: 64 lowercase hex digits."""
    return isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value)
