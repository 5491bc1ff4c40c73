"""mhhi.fingerprint: a sequence's fingerprint is stable across reopening, copying, re-rendering
and the volatile meta.json keys, and changes with the meta, the calibration and the frames;
RunWriter records it in run.json and Run exposes it (older run.json without it still read)."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil

import numpy as np
import pytest

from conftest import make_capsule_actor
from mhhi.calibration_io import write_easymocap
from mhhi.fingerprint import fingerprint_document, is_fingerprint, sequence_fingerprint, short_fingerprint
from mhhi.rig import Rig, rig_preset
from mhhi.run import Run, RunError, RunWriter
from mhhi.sequence import Sequence
from mhhi.sequence_meta import SequenceMeta
from mhhi.sequence_writer import SequenceWriter
from mhhi.skeleton import N_DOFS

N_FRAMES = 3


def write_sequence(path, skeleton, *, name="fp", n_frames=N_FRAMES, seed=0):
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name=name, fps=25, n_frames=n_frames, cameras=rig.names, actors=("A", "B"),
                        has_ground_truth=True, streams=["images", "gt/frames"])
    w = SequenceWriter(path, meta, rig)
    actors = [make_capsule_actor(skeleton, a) for a in ("A", "B")]
    for a in actors:
        w.write_actor(a)
    rng = np.random.default_rng(seed)
    for f in range(n_frames):
        for cam in rig:
            w.write_image(cam.name, f, rng.integers(0, 255, (cam.height, cam.width, 3), dtype=np.uint8))
        p = np.stack([skeleton.rest_pose(), skeleton.rest_pose()])
        p[0, 0], p[1, 0] = -0.5, 0.5
        w.write_gt_frame(f, poses=p, joints=np.stack([a.joints(x) for a, x in zip(actors, p)]))
    return path


@pytest.fixture(scope="module")
def original(tmp_path_factory, skeleton):
    return write_sequence(tmp_path_factory.mktemp("fp") / "seq", skeleton)


@pytest.fixture
def copy(original, tmp_path):
    dst = tmp_path / "copy"
    shutil.copytree(original, dst)
    return dst


def _edit_meta(path, **changes):
    d = json.loads((path / "meta.json").read_text())
    d.update(changes)
    (path / "meta.json").write_text(json.dumps(d))


def test_the_fingerprint_is_a_sha256_stable_across_reopening_and_copying(original, copy):
    fp = sequence_fingerprint(original)
    assert is_fingerprint(fp) and short_fingerprint(fp) == fp[:12] and short_fingerprint(None) == "none"
    assert sequence_fingerprint(Sequence.open(original)) == fp == sequence_fingerprint(Sequence.open(original))
    assert sequence_fingerprint(copy) == fp  # the folder's location is not part of it
    # it is the SHA-256 of the canonical document, which holds no path
    doc = fingerprint_document(original)
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    assert hashlib.sha256(text.encode()).hexdigest() == fp
    assert str(original) not in text
    assert [c["name"] for c in doc["calibration"]] == list(Sequence.open(original).camera_names)
    assert doc["images"] == [{"camera": c, "frames": N_FRAMES} for c in Sequence.open(original).camera_names]


def test_created_notes_and_the_layout_of_meta_json_do_not_change_it(original, copy):
    fp = sequence_fingerprint(original)
    _edit_meta(copy, created="2001-01-01T00:00:00+00:00", notes="re-written later")
    assert sequence_fingerprint(copy) == fp
    d = json.loads((copy / "meta.json").read_text())
    for k in ("units", "image_ext", "generator"):  # optional keys at their defaults
        d.pop(k)
    (copy / "meta.json").write_text(json.dumps(dict(reversed(list(d.items()))), indent=7))
    assert sequence_fingerprint(copy) == fp


def test_image_bytes_are_not_read(original, copy):
    """Documented: a re-rendered sequence (other pixels, same meta, calibration and frames) keeps
    its fingerprint."""
    seq = Sequence.open(copy)
    for cam in seq.camera_names:
        p = seq.path_of("images", cam, 1)
        p.write_bytes(b"\x89PNG not even an image")
    assert sequence_fingerprint(copy) == sequence_fingerprint(original)


@pytest.mark.parametrize("change", ["fps", "name", "actors"])
def test_a_changed_meta_changes_it(original, copy, change):
    values = {"fps": 30.0, "name": "other", "actors": ["B", "A"]}
    _edit_meta(copy, **{change: values[change]})
    assert sequence_fingerprint(copy) != sequence_fingerprint(original)


def test_a_changed_calibration_changes_it_and_rounding_noise_does_not(original, copy):
    fp = sequence_fingerprint(original)
    rig = Sequence.open(copy).rig
    cam = rig[1]
    write_easymocap(Rig([rig[0], dataclasses.replace(cam, t=cam.t + [0, 0, 1e-13])]), copy / "calibration")
    assert sequence_fingerprint(copy) == fp  # below the 1e-10 rounding
    K = cam.K.copy()
    K[0, 0] += 0.5  # half a pixel of focal length
    write_easymocap(Rig([rig[0], dataclasses.replace(cam, K=K)]), copy / "calibration")
    assert sequence_fingerprint(copy) != fp


def test_the_frame_count_and_the_image_listing_change_it(original, copy):
    fp = sequence_fingerprint(original)
    seq = Sequence.open(copy)
    for cam in seq.camera_names:  # a sequence cut to 2 frames, consistently
        seq.path_of("images", cam, 2).unlink()
    (copy / "gt" / "frames" / "000002.npz").unlink()
    assert sequence_fingerprint(copy) != fp  # the listing alone already differs
    _edit_meta(copy, n_frames=2)
    cut = sequence_fingerprint(Sequence.open(copy))
    assert cut != fp


def test_the_writer_records_it_and_an_older_run_json_without_it_still_reads(original, tmp_path):
    seq = Sequence.open(original)
    w = RunWriter(tmp_path / "run", tracker="t", params={}, sequence=seq, frames=range(N_FRAMES))
    run = w.finalize(np.zeros((N_FRAMES, 2, N_DOFS)))
    d = json.loads((tmp_path / "run" / "run.json").read_text())
    assert d["sequence_fingerprint"] == sequence_fingerprint(seq) == run.sequence_fingerprint
    assert d["sequence_name"] == "fp" == run.sequence_name
    assert Run.open(tmp_path / "run").sequence_fingerprint == d["sequence_fingerprint"]
    del d["sequence_fingerprint"]
    (tmp_path / "run" / "run.json").write_text(json.dumps(d))
    old = Run.open(tmp_path / "run")
    assert old.sequence_fingerprint is None and old.sequence_name == "fp" and old.poses.shape == (N_FRAMES, 2, N_DOFS)
    d["sequence_fingerprint"] = "ab12"
    (tmp_path / "run" / "run.json").write_text(json.dumps(d))
    with pytest.raises(RunError, match="run.json: sequence_fingerprint must be 64 lowercase hex digits, got 'ab12'"):
        Run.open(tmp_path / "run")
