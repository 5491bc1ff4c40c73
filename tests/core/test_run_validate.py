"""mhhi.run_validate.validate_run on hand-damaged run folders: each damage gives its one message,
naming the file; a valid run gives none; a run of another sequence gives one error naming both
sequences; an older run without a fingerprint gives a warning and is matched by name and frames.
Also Run's readers name the file (issue 23: zero-byte poses.npy, garbage timings.csv, truncated
vertices)."""
from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from conftest import make_capsule_actor
from mhhi.fingerprint import sequence_fingerprint, short_fingerprint
from mhhi.rig import rig_preset
from mhhi.run import Run, RunError, RunWriter
from mhhi.run_validate import sequence_problems, validate_run
from mhhi.sequence import Sequence
from mhhi.sequence_meta import SequenceMeta
from mhhi.sequence_writer import SequenceWriter
from mhhi.skeleton import N_DOFS

N_FRAMES = 3
ACTORS = ("A", "B")


def write_sequence(path, skeleton, *, name, n_frames=N_FRAMES):
    """Two capsule actors, two 96x72 cameras, ground-truth frames and (empty) person labels."""
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name=name, fps=25, n_frames=n_frames, cameras=rig.names, actors=ACTORS,
                        has_ground_truth=True, streams=["images", "gt/person_labels", "gt/frames"])
    w = SequenceWriter(path, meta, rig)
    actors = [make_capsule_actor(skeleton, a) for a in ACTORS]
    for a in actors:
        w.write_actor(a)
    for f in range(n_frames):
        for cam in rig:
            w.write_image(cam.name, f, np.zeros((cam.height, cam.width, 3), np.uint8))
            w.write_gt_labels(cam.name, f, person=np.zeros((cam.height, cam.width), np.uint8))
        p = np.stack([skeleton.rest_pose(), skeleton.rest_pose()])
        p[0, 0], p[1, 0] = -0.5 + 0.01 * f, 0.5
        w.write_gt_frame(f, poses=p, joints=np.stack([a.joints(x) for a, x in zip(actors, p)]))
    return Sequence.open(path)


def write_run(path, seq):
    """poses, timings, labels (actor A left half, B right half) in every view and frame, A's
    surface with its own faces, B's in the topology of actors/B."""
    w = RunWriter(path, tracker="t", params={"k": 1}, sequence=seq, frames=range(seq.n_frames))
    for cam in seq.cameras:
        lab = np.zeros((cam.height, cam.width), np.uint8)
        lab[:, : cam.width // 2], lab[:, cam.width // 2:] = 1, 2
        for f in range(seq.n_frames):
            w.write_labels(cam.name, f, lab)
    poses = seq.gt.poses()
    verts = {a.name: a.skin(poses[:, i]) for i, a in enumerate(seq.actors)}
    return w.finalize(poses, vertices=verts, faces={"A": seq.actor("A").faces},
                      timings={"fit": np.full(seq.n_frames, 0.25), "other": np.full(seq.n_frames, 0.01)})


@pytest.fixture(scope="module")
def world(tmp_path_factory, skeleton):
    root = tmp_path_factory.mktemp("rv")
    seq = write_sequence(root / "seq", skeleton, name="hug-small-s1")
    other = write_sequence(root / "other", skeleton, name="dance-small-s1", n_frames=2)
    write_run(root / "run", seq)
    return seq, other, root / "run"


@pytest.fixture
def run(world, tmp_path):
    dst = tmp_path / "run"
    shutil.copytree(world[2], dst)
    return dst


def errors(problems):
    return [p for p in problems if p.severity == "error"]


def test_a_valid_run_has_no_problem_with_or_without_its_sequence(world):
    seq, _, run = world
    assert validate_run(run) == []
    assert validate_run(run, seq, deep=True) == []
    assert validate_run(run, seq.path) == []  # the sequence as a folder


def _json(run, **changes):
    d = json.loads((run / "run.json").read_text())
    d.update(changes)
    for k, v in changes.items():
        if v is DELETE:
            del d[k]
    (run / "run.json").write_text(json.dumps(d))


DELETE = object()


def _save(path, arr):
    with open(path, "wb") as fh:
        np.save(fh, arr)


def _truncate(path):
    b = path.read_bytes()
    path.write_bytes(b[: len(b) // 2])


def _label(run, cam, frame, arr):
    cv2.imwrite(str(run / "labels" / cam / f"{frame:06d}.png"), arr)


#: name -> (damage(run), file the message names, what it says)
DAMAGES = {
    "no run.json": (lambda r: (r / "run.json").unlink(), "run.json", "missing; the run is unfinished"),
    "run.json not JSON": (lambda r: (r / "run.json").write_text('{"format": "mhhi-run",'), "run.json", "invalid JSON"),
    "run.json a list": (lambda r: (r / "run.json").write_text("[1, 2]"), "run.json", "expected a JSON object, got list"),
    "wrong format": (lambda r: _json(r, format="mhhi-sequence"), "run.json",
                     "'format' must be 'mhhi-run', got 'mhhi-sequence'"),
    "wrong version": (lambda r: _json(r, format_version=7), "run.json", "unsupported format_version 7"),
    "unknown key": (lambda r: _json(r, colour="red"), "run.json", "unknown key(s) ['colour']"),
    "missing key": (lambda r: _json(r, actors=DELETE), "run.json", "missing key(s) ['actors']"),
    "gappy frames": (lambda r: _json(r, frames=[0, 2, 3]), "run.json", "'frames' must be a non-empty list of contiguous"),
    "bad fingerprint": (lambda r: _json(r, sequence_fingerprint="ab12"), "run.json",
                        "'sequence_fingerprint' must be 64 lowercase hex digits, got 'ab12'"),
    "no poses": (lambda r: (r / "poses.npy").unlink(), "poses.npy", "missing file"),
    "zero-byte poses": (lambda r: (r / "poses.npy").write_bytes(b""), "poses.npy", "empty file (0 bytes)"),
    "truncated poses": (lambda r: _truncate(r / "poses.npy"), "poses.npy", "cannot read as a .npy array"),
    "poses of wrong shape": (lambda r: _save(r / "poses.npy", np.zeros((N_FRAMES, 2, N_DOFS - 1))), "poses.npy",
                             f"shape ({N_FRAMES}, 2, {N_DOFS - 1}), run.json implies (frames, actors, DOFs) = "
                             f"({N_FRAMES}, 2, {N_DOFS})"),
    "integer poses": (lambda r: _save(r / "poses.npy", np.zeros((N_FRAMES, 2, N_DOFS), np.int64)), "poses.npy",
                      "dtype int64, expected float64"),
    "NaN pose": (lambda r: _save(r / "poses.npy", np.where(np.arange(N_DOFS) == 5, np.nan, np.load(r / "poses.npy"))),
                 "poses.npy", f"{N_FRAMES * 2} NaN or inf value(s)"),
    "no timings": (lambda r: (r / "timings.csv").unlink(), "timings.csv", "missing file"),
    "garbage timings": (lambda r: (r / "timings.csv").write_text("hello world\nno csv here\n"), "timings.csv",
                        "the first line must be the header frame,stage,seconds, got 'hello world'"),
    "binary timings": (lambda r: (r / "timings.csv").write_bytes(b"\xff\xfe\x00garbage"), "timings.csv",
                       "cannot read as CSV text"),
    "bad seconds": (lambda r: (r / "timings.csv").write_text("frame,stage,seconds\n0,fit,0.1\n1,fit,abc\n"),
                    "timings.csv", "line 3: seconds 'abc' is not a finite number >= 0"),
    "foreign frame in timings": (lambda r: (r / "timings.csv").write_text("frame,stage,seconds\n9,fit,0.1\n"),
                                 "timings.csv", "line 2: frame 9 is not a frame of the run (0..2)"),
    "unknown stage": (lambda r: (r / "timings.csv").write_text("frame,stage,seconds\n0,dance,0.1\n"),
                      "timings.csv", "line 2: stage 'dance' is not one of run.json's stages ['fit', 'other']"),
    "truncated vertices": (lambda r: _truncate(r / "vertices" / "B.npy"), "vertices/B.npy", "cannot read as a .npy array"),
    "zero-byte vertices": (lambda r: (r / "vertices" / "A.npy").write_bytes(b""), "vertices/A.npy", "empty file (0 bytes)"),
    "vertices of wrong shape": (lambda r: _save(r / "vertices" / "A.npy", np.zeros((N_FRAMES, 10, 2), np.float32)),
                                "vertices/A.npy", f"shape ({N_FRAMES}, 10, 2), expected (frames={N_FRAMES}, vertices, 3)"),
    "faces past the vertices": (lambda r: _save(r / "vertices" / "A.faces.npy", np.array([[0, 1, 10 ** 6]], np.int32)),
                                "vertices/A.faces.npy", "face indices 0..1000000 outside the"),
    "faces without vertices": (lambda r: (r / "vertices" / "A.npy").unlink(), "vertices/A.faces.npy",
                               "faces without their vertices (A.npy is missing)"),
    "no vertices folder": (lambda r: shutil.rmtree(r / "vertices"), "vertices", "missing folder; run.json says has_vertices"),
    "missing label": (lambda r: (r / "labels" / "cam01" / "000001.png").unlink(), "labels/cam01",
                      "1 of 3 label images missing (first: 000001.png)"),
    "no labels of a camera": (lambda r: shutil.rmtree(r / "labels" / "cam00"), "labels/cam00", "missing folder"),
    "truncated label": (lambda r: _truncate(r / "labels" / "cam00" / "000002.png"), "labels/cam00/000002.png",
                        "truncated PNG (no IEND chunk at the end)"),
    "colour label": (lambda r: _label(r, "cam00", 1, np.zeros((72, 96, 3), np.uint8)), "labels/cam00/000001.png",
                     "expected an 8-bit single-channel PNG, got bit depth 8, colour type 2"),
    "label of another size": (lambda r: _label(r, "cam01", 2, np.zeros((40, 50), np.uint8)), "labels/cam01/000002.png",
                              "label image is 50x40, the first label image of this camera is 96x72"),
    "label values past the actors": (lambda r: _label(r, "cam01", 0, np.full((72, 96), 7, np.uint8)),
                                     "labels/cam01/000000.png", "label value 7 > 2"),
}


@pytest.mark.parametrize("name", list(DAMAGES))
def test_each_damage_gives_its_one_message_naming_the_file(run, name):
    damage, file, says = DAMAGES[name]
    damage(run)
    problems = validate_run(run)
    assert len(problems) == 1 and problems[0].severity == "error", problems
    msg = problems[0].message
    assert msg.startswith(str(run / file)) and says in msg, msg
    assert problems[0].path.startswith(str(run / file.split("/")[0]))


def test_every_problem_is_reported_at_once(run):
    (run / "poses.npy").write_bytes(b"")
    (run / "timings.csv").write_text("garbage\n")
    _truncate(run / "vertices" / "A.npy")
    _label(run, "cam00", 0, np.full((72, 96), 9, np.uint8))
    files = [p.message.split(":")[0] for p in validate_run(run)]
    assert files == [str(run / "poses.npy"), str(run / "timings.csv"), str(run / "vertices" / "A.npy"),
                     str(run / "labels" / "cam00" / "000000.png")]


def test_without_the_sequence_label_images_are_compared_among_themselves(run):
    for f in range(N_FRAMES):
        _label(run, "cam01", f, np.zeros((40, 50), np.uint8))
    assert validate_run(run) == []  # one size per camera: nothing to say without the sequence


def test_against_the_sequence_label_sizes_vertex_counts_and_frames_are_checked(world, run):
    seq = world[0]
    for f in range(N_FRAMES):
        _label(run, "cam01", f, np.zeros((40, 50), np.uint8))
    _save(run / "vertices" / "B.npy", np.zeros((N_FRAMES, 12, 3), np.float32))
    msgs = [p.message for p in validate_run(run, seq)]
    n_b = seq.actor("B").n_vertices
    assert msgs == [
        f"{run / 'vertices' / 'B.npy'}: 12 vertices per frame and no B.faces.npy; the sequence's actors/B has {n_b} "
        "(a surface of another topology needs its faces file)",
        f"{run / 'labels' / 'cam01' / '000000.png'}: label image is 50x40, the sequence's camera 'cam01' is 96x72 "
        f"(and 2 more label image(s) of {run / 'labels' / 'cam01'} alike)",
    ]


def test_deep_decodes_every_label_image(run):
    _label(run, "cam00", 2, np.full((72, 96), 3, np.uint8))
    assert validate_run(run) == []  # shallow: the first frame of each camera only
    (p,) = validate_run(run, deep=True)
    assert p.message.startswith(str(run / "labels" / "cam00" / "000002.png")) and "label value 3 > 2" in p.message


def test_a_run_of_another_sequence_is_one_error_naming_both(world):
    seq, other, run = world
    problems = validate_run(run, other)
    assert len(problems) == 1, problems  # not also its frames past the other's end
    fa, fb = short_fingerprint(sequence_fingerprint(seq)), short_fingerprint(sequence_fingerprint(other))
    assert problems[0].message == (f"{run}: the run was made on sequence 'hug-small-s1' (fingerprint {fa}), "
                                   f"not on 'dance-small-s1' ({fb}) at {other.path}")


def test_the_same_name_with_other_content_says_so(world, tmp_path):
    seq, _, run = world
    changed = tmp_path / "seq"
    shutil.copytree(seq.path, changed)
    d = json.loads((changed / "meta.json").read_text())
    d["fps"] = 50.0
    (changed / "meta.json").write_text(json.dumps(d))
    (p,) = validate_run(run, changed)
    assert "made on sequence 'hug-small-s1'" in p.message and "not on 'hug-small-s1'" in p.message
    assert "same name, other content" in p.message


def test_an_older_run_without_a_fingerprint_is_matched_by_name_and_frames_with_a_warning(world, run):
    seq, other, _ = world
    _json(run, sequence_fingerprint=DELETE)
    (w,) = validate_run(run, seq)
    assert w.severity == "warning" and "no sequence_fingerprint" in w.message and "name and frame count only" in w.message
    assert w.message.startswith(str(run / "run.json"))
    probs = validate_run(run, other)
    assert [p.severity for p in probs] == ["warning", "error"]
    assert probs[1].message == (f"{run}: the run was made on sequence 'hug-small-s1', not on 'dance-small-s1' at "
                                f"{other.path} (the run records no fingerprint)")
    _json(run, sequence_name="dance-small-s1")  # same name: the frames still tell
    msgs = [p.message for p in errors(validate_run(run, other))]
    assert msgs == [f"{run / 'run.json'}: run frames go to 2, the sequence has 2 (frames 0..1)"]


def test_cameras_and_actors_other_than_the_sequences_are_named(world, run):
    seq = world[0]
    meta = Run.open(run).meta
    meta.cameras, meta.actors = ["cam01", "cam00"], ["B", "A"]
    msgs = [p.message for p in sequence_problems(meta, run, seq)]
    assert msgs == [f"{run / 'run.json'}: run actors ['B', 'A'] differ from the sequence's ['A', 'B']",
                    f"{run / 'run.json'}: run cameras ['cam01', 'cam00'] differ from the sequence's ['cam00', 'cam01']"]


def test_no_run_folder_and_no_sequence_are_named(tmp_path, world):
    assert [p.message for p in validate_run(tmp_path / "nope")] == [f"{tmp_path / 'nope'}: no such run folder"]
    (p,) = validate_run(world[2], tmp_path / "noseq")
    assert p.message.startswith(str(tmp_path / "noseq")) and "(the sequence to check the run against)" in p.message


@pytest.mark.parametrize("name, read", [
    ("zero-byte poses", lambda r: Run.open(r)),
    ("truncated vertices", lambda r: Run.open(r).vertices("B")),
    ("garbage timings", lambda r: Run.open(r).seconds_per_frame()),
    ("NaN pose", lambda r: Run.open(r)),
])
def test_the_run_reader_names_the_damaged_file(run, name, read):
    damage, file, _ = DAMAGES[name]
    damage(run)
    with pytest.raises(RunError) as e:
        read(run)
    assert str(e.value).startswith(str(run / file)), e.value
