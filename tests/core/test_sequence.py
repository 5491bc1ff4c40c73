"""The on-disk sequence format: exact round trip, lazy reading, validation, errors naming
the file, refusal to overwrite, atomic/interrupted writes, resume, sequences without
ground truth (docs/format.md)."""
from __future__ import annotations

import builtins
import io
import json
import os
import re
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from mhhi.actor import Actor
from mhhi.calibration_io import write_easymocap
from mhhi.rig import rig_preset
from mhhi.markers import N_MARKERS, MarkerSet
from mhhi.sequence import Sequence, open_sequence
from mhhi.sequence_meta import FrameIndexError, GeneratorInfo, SequenceError, SequenceMeta
from mhhi.sequence_validate import inspect_sequence, validate_sequence
from mhhi.sequence_writer import SequenceWriter
from mhhi.skeleton import N_DOFS, N_JOINTS, N_PARTS
from mhhi.synth.actors.proportions import ShapeParams, skeleton_from_shape

N_FRAMES = 3
ACTORS = ("A", "B")


def esc(p) -> str:
    return re.escape(str(p))


def make_rig():
    return rig_preset("tiny", n_cameras=3)  # 3 cameras at 96x72


def make_meta(rig, **kw) -> SequenceMeta:
    d = dict(
        name="unit", fps=44.0, n_frames=N_FRAMES, cameras=rig.names, actors=ACTORS, has_ground_truth=True,
        generator=GeneratorInfo("tests", "1", {"rig": "tiny", "nested": {"x": [1, 2]}}, 1234), notes="synthetic",
    )
    d.update(kw)
    return SequenceMeta(**d)


def make_actor(name: str, seed: int):
    sk = skeleton_from_shape(ShapeParams(height=1.6 + 0.1 * seed))
    rng = np.random.default_rng(seed)
    V = np.concatenate([sk.rest_joints, sk.rest_joints + rng.normal(0, 0.02, (N_JOINTS, 3))])
    faces = np.array([[i, i + 1, i + N_JOINTS] for i in range(N_JOINTS - 1)])
    weights = np.concatenate([np.eye(N_JOINTS), np.eye(N_JOINTS)])
    markers = MarkerSet(rng.integers(0, len(V), N_MARKERS), np.full(N_MARKERS, 0.01))
    return Actor(name, sk, V, faces, weights, markers=markers, meta={"seed": seed})


def frame_data(rng, rig, n_actors=2):
    """Random images and labels of one frame for every camera."""
    out = []
    for cam in rig:
        h, w = cam.height, cam.width
        person = rng.integers(0, n_actors + 1, (h, w)).astype(np.uint8)
        part = np.where(person > 0, rng.integers(1, N_PARTS + 1, (h, w)), 0).astype(np.uint8)
        depth = rng.uniform(0.5, 9.0, (h, w))
        depth[person == 0] = np.nan
        out.append(dict(
            image=rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
            silhouette=rng.random((h, w)) > 0.5,
            person=person, part=part, depth=depth, gt_sil=person > 0,
        ))
    return out


def write_frame(w: SequenceWriter, f: int, cams: list[dict], truth: dict, skip=()):
    for c, d in enumerate(cams):
        w.write_image(c, f, d["image"])
        w.write_silhouette(c, f, d["silhouette"])
        labels = dict(person=d["person"], part=d["part"], depth=d["depth"], silhouette=d["gt_sil"])
        for k in skip if c == len(cams) - 1 else ():
            labels.pop(k)
        w.write_gt_labels(c, f, **labels)
    w.write_gt_frame(f, **truth)


def make_truth(rng, n_cams):
    return dict(
        poses=rng.normal(size=(2, N_DOFS)),
        joints=rng.normal(size=(2, N_JOINTS, 3)),
        markers=rng.normal(size=(2, N_MARKERS, 3)),
        marker_visible=rng.random((n_cams, 2, N_MARKERS)) > 0.3,
        contact=rng.random(5),
    )


def write_synthetic(path: Path, seed: int = 0):
    rng = np.random.default_rng(seed)
    rig = make_rig()
    meta = make_meta(rig)
    w = SequenceWriter(path, meta, rig)
    data = {"frames": [], "truth": [], "backgrounds": []}
    for f in range(N_FRAMES):
        cams = frame_data(rng, rig)
        truth = make_truth(rng, len(rig))
        write_frame(w, f, cams, truth)
        data["frames"].append(cams)
        data["truth"].append(truth)
    for c, cam in enumerate(rig):
        bg = rng.integers(0, 256, (cam.height, cam.width, 3), dtype=np.uint8)
        w.write_background(cam.name, bg)
        data["backgrounds"].append(bg)
    data["actors"] = [make_actor(n, i) for i, n in enumerate(ACTORS)]
    for a in data["actors"]:
        w.write_actor(a)
    w.write_markers_json({a.name: a.markers for a in data["actors"]})
    data["report"] = w.finalize(deep=True)
    data["rig"], data["meta"] = rig, w.meta
    return data


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp("seq") / "unit"
    data = write_synthetic(path)
    return path, data


@pytest.fixture
def copy(synthetic, tmp_path):
    """A fresh copy of the synthetic sequence to damage."""
    src, data = synthetic
    dst = tmp_path / "unit"
    shutil.copytree(src, dst)
    return dst, data


def snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


# --------------------------------------------------------------------------- round trip


def test_reader_returns_exactly_what_the_writer_wrote(synthetic):
    path, data = synthetic
    seq = Sequence.open(path)
    assert seq.n_frames == N_FRAMES and seq.fps == 44.0 and seq.name == "unit"
    assert [c.name for c in seq.cameras] == data["rig"].names
    assert seq.rig.allclose(data["rig"], atol=1e-12)
    assert seq.meta == data["meta"]
    for f in range(N_FRAMES):
        for c, d in enumerate(data["frames"][f]):
            img = seq.image(c, f)
            assert img.dtype == np.uint8 and img.shape == d["image"].shape
            assert np.array_equal(img, d["image"])  # RGB, bit-exact with PNG
            sil = seq.silhouette(c, f)
            assert sil.dtype == bool and np.array_equal(sil, d["silhouette"])
            assert np.array_equal(seq.gt.silhouette(c, f), d["gt_sil"])
            pl = seq.gt.person_labels(c, f)
            assert pl.dtype == np.uint8 and np.array_equal(pl, d["person"])
            assert np.array_equal(seq.gt.part_labels(c, f), d["part"])
            depth = seq.gt.depth(c, f)
            assert depth.dtype == np.float32
            assert np.array_equal(np.isnan(depth), np.isnan(d["depth"]))
            ok = ~np.isnan(d["depth"])
            assert np.abs(depth[ok] - d["depth"][ok]).max() <= 0.0005 + 1e-6
        t = seq.gt.frame(f)
        truth = data["truth"][f]
        assert t.frame == f
        for k in ("poses", "joints", "markers", "marker_visible"):
            assert getattr(t, k).dtype == np.asarray(truth[k]).dtype
            assert np.array_equal(getattr(t, k), truth[k]), k
        assert set(t.extra) == {"contact"} and np.array_equal(t["contact"], truth["contact"])
    poses = seq.gt.poses()
    assert poses.shape == (N_FRAMES, 2, N_DOFS)
    assert np.array_equal(poses, np.stack([t["poses"] for t in data["truth"]]))
    assert np.array_equal(seq.gt.joints([2, 0]), np.stack([data["truth"][i]["joints"] for i in (2, 0)]))
    assert np.array_equal(seq.gt.markers(), np.stack([t["markers"] for t in data["truth"]]))
    for c, bg in enumerate(data["backgrounds"]):
        assert np.array_equal(seq.background(c), bg)
    # cameras by name or index
    name = seq.camera_names[2]
    assert np.array_equal(seq.image(name, 1), seq.image(2, 1))
    assert seq.camera(name) is seq.rig[2]


def test_written_meta_json_is_the_documented_object(synthetic):
    path, data = synthetic
    d = json.loads((path / "meta.json").read_text())
    assert list(d)[:3] == ["format", "format_version", "name"]
    assert d["format"] == "mhhi-sequence" and d["format_version"] == 1 and d["units"] == "m"
    assert d["cameras"] == data["rig"].names and d["actors"] == list(ACTORS)
    assert d["generator"] == {"name": "tests", "version": "1", "config": {"rig": "tiny", "nested": {"x": [1, 2]}}, "seed": 1234}
    m = SequenceMeta.from_dict(d)
    assert m == data["meta"] and m.to_dict() == d
    assert m.duration == pytest.approx(N_FRAMES / 44.0)


def test_actors_and_marker_sets_read_back_as_written(synthetic):
    path, data = synthetic
    seq = Sequence.open(path)
    actors = seq.actors
    assert [a.name for a in actors] == list(ACTORS)
    for a, b in zip(actors, data["actors"]):
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
        assert np.allclose(a.weights, b.weights)
        assert np.array_equal(a.skeleton.rest_joints, b.skeleton.rest_joints)
    assert seq.actor("B") is actors[1]  # cached
    assert seq.gt.marker_names[:2] == ("LFHD", "RFHD")
    ms = seq.gt.marker_set("B")
    assert np.array_equal(ms.vertex_ids, data["actors"][1].markers.vertex_ids)
    assert np.array_equal(ms.offsets, data["actors"][1].markers.offsets)


def test_written_sequence_validates_and_inspect_summarises_it(synthetic, capsys):
    path, data = synthetic
    rep = data["report"]
    assert rep.ok and rep.deep and not rep.problems, rep.format()
    assert validate_sequence(path).ok
    assert inspect_sequence(path) == 0
    out = capsys.readouterr().out
    for needle in ("unit", "frames        3 at 44 fps", "3 at 96x72", "A, B", "seed 1234",
                   "gt/person_labels", "size on disk", "valid (shallow check)"):
        assert needle in out, (needle, out)
    assert "INVALID" not in out
    text = Sequence.open(path).summary(deep=True)
    assert "valid (deep check)" in text


# --------------------------------------------------------------------------- laziness


def test_open_reads_meta_and_calibration_only_and_each_accessor_one_file(synthetic, monkeypatch):
    path, _ = synthetic
    opened: list[str] = []
    real_open, real_io_open = builtins.open, io.open
    decodes = []
    real_imdecode = cv2.imdecode

    def rec_open(f, *a, **k):
        opened.append(os.path.abspath(os.fspath(f)) if not isinstance(f, int) else f)
        return real_open(f, *a, **k)

    def rec_io_open(f, *a, **k):
        opened.append(os.path.abspath(os.fspath(f)) if not isinstance(f, int) else f)
        return real_io_open(f, *a, **k)

    def no_imread(*a, **k):  # the reader must not bypass the single read path
        raise AssertionError("cv2.imread called")

    def rec_imdecode(*a, **k):
        decodes.append(1)
        return real_imdecode(*a, **k)

    monkeypatch.setattr(builtins, "open", rec_open)
    monkeypatch.setattr(io, "open", rec_io_open)
    monkeypatch.setattr(cv2, "imread", no_imread)
    monkeypatch.setattr(cv2, "imdecode", rec_imdecode)

    seq = Sequence.open(path)
    root = os.path.abspath(path)
    assert set(opened) <= {os.path.join(root, "meta.json"), os.path.join(root, "calibration", "intri.yml"),
                           os.path.join(root, "calibration", "extri.yml")}, opened
    assert not decodes
    opened.clear()
    img = seq.image(1, 2)
    assert img.shape == (72, 96, 3)
    assert opened == [os.path.join(root, "images", seq.camera_names[1], "000002.png")]
    assert len(decodes) == 1
    opened.clear()
    seq.gt.depth(seq.camera_names[0], 1)
    assert opened == [os.path.join(root, "gt", "depth", seq.camera_names[0], "000001.png")]
    opened.clear()
    seq.gt.frame(2)
    assert opened == [os.path.join(root, "gt", "frames", "000002.npz")]
    opened.clear()
    seq.gt.poses()
    assert opened == [os.path.join(root, "gt", "frames", f"{f:06d}.npz") for f in range(N_FRAMES)]


# --------------------------------------------------------------------------- errors naming the file


def _rewrite_meta(path: Path, **changes):
    p = path / "meta.json"
    d = json.loads(p.read_text())
    d.update(changes)
    p.write_text(json.dumps(d))
    return p


def test_missing_meta_json_is_an_error_naming_it(copy):
    path, _ = copy
    (path / "meta.json").unlink()
    with pytest.raises(SequenceError, match=esc(path / "meta.json")):
        Sequence.open(path)
    assert not validate_sequence(path).ok
    with pytest.raises(SequenceError, match="no such sequence folder"):
        open_sequence(path / "nope")


def test_unsupported_format_version_is_an_error_naming_meta_json(copy):
    path, _ = copy
    p = _rewrite_meta(path, format_version=2)
    with pytest.raises(SequenceError, match=esc(p) + ".*unsupported format_version 2"):
        Sequence.open(path)


def test_unknown_meta_key_is_an_error_naming_it(copy):
    path, data = copy
    p = _rewrite_meta(path, colour_space="sRGB")
    with pytest.raises(SequenceError, match=esc(p) + ".*unknown key 'colour_space'"):
        Sequence.open(path)
    with pytest.raises(SequenceError, match="unknown key 'frobnicate'"):
        SequenceMeta.from_dict({**data["meta"].to_dict(), "frobnicate": 1})
    with pytest.raises(SequenceError, match="unknown key 'colour'"):
        GeneratorInfo.from_dict({"name": "x", "version": "1", "colour": 1})
    rep = validate_sequence(path)
    assert not rep.ok and "colour_space" in rep.errors[0].message


def test_missing_camera_folder_is_an_error_naming_it(copy):
    path, _ = copy
    cam = "cam01"
    shutil.rmtree(path / "images" / cam)
    with pytest.raises(SequenceError, match=esc(path / "images" / cam) + ": missing"):
        Sequence.open(path)
    rep = validate_sequence(path)
    assert not rep.ok and any(str(path / "images" / cam) in p.message for p in rep.errors)


@pytest.mark.parametrize("change", ["fewer", "more"])
def test_frame_count_mismatch_is_an_error_naming_the_folder(copy, change):
    path, _ = copy
    folder = path / "gt" / "part_labels" / "cam02"
    if change == "fewer":
        (folder / "000001.png").unlink()
        expect = "missing 000001.png"
    else:
        shutil.copy(folder / "000000.png", folder / "000003.png")
        expect = "frames beyond the last \\(2\\): 000003.png"
    with pytest.raises(SequenceError, match=esc(folder) + ".*n_frames=3: " + expect):
        Sequence.open(path)
    assert not validate_sequence(path).ok
    seq = Sequence.open(path, check=False)  # opening without the check still works lazily
    assert seq.image(0, 0).shape == (72, 96, 3)


def test_missing_ground_truth_frame_file_is_an_error_naming_it(copy):
    path, _ = copy
    (path / "gt" / "frames" / "000002.npz").unlink()
    with pytest.raises(SequenceError, match=esc(path / "gt" / "frames") + ".*missing 000002.npz"):
        Sequence.open(path)
    with pytest.raises(SequenceError, match=esc(path / "gt" / "frames" / "000002.npz")):
        Sequence.open(path, check=False).gt.frame(2)


def _write_intri(path: Path, rig, K_override=None):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.startWriteStruct("names", cv2.FileNode_SEQ)
    for c in rig:
        fs.write("", c.name)
    fs.endWriteStruct()
    for i, c in enumerate(rig):
        fs.write(f"K_{c.name}", K_override if (i == 0 and K_override is not None) else c.K)
        fs.write(f"dist_{c.name}", c.dist.reshape(1, 5))
        fs.write(f"H_{c.name}", c.height)
        fs.write(f"W_{c.name}", c.width)
    fs.release()


def test_calibration_of_wrong_shape_is_an_error_naming_the_key(copy):
    path, data = copy
    intri = path / "calibration" / "intri.yml"
    _write_intri(intri, data["rig"], K_override=np.zeros((2, 3)))
    with pytest.raises(SequenceError, match=esc(intri) + ".*K_cam00"):
        Sequence.open(path)
    rep = validate_sequence(path)
    assert not rep.ok and str(intri) in rep.errors[0].message


def test_calibration_cameras_must_be_the_meta_cameras_in_any_order(copy):
    path, data = copy
    rig = data["rig"]
    other = type(rig)([rig[0], rig[1], rig[2].renamed("camX")])
    write_easymocap(other, path / "calibration")
    with pytest.raises(SequenceError, match=esc(path / "calibration" / "intri.yml") + ".*disagree.*missing \\['cam02'\\]"):
        Sequence.open(path)
    # same cameras in another order is fine: the rig comes back in meta order
    write_easymocap(type(rig)([rig[2], rig[0], rig[1]]), path / "calibration")
    assert Sequence.open(path).rig.names == rig.names


def test_missing_calibration_file_is_an_error_naming_it(copy):
    path, _ = copy
    (path / "calibration" / "extri.yml").unlink()
    with pytest.raises(SequenceError, match=esc(path / "calibration" / "extri.yml")):
        Sequence.open(path)


def test_image_size_other_than_the_calibration_is_an_error_naming_the_file(copy):
    path, _ = copy
    p = path / "images" / "cam01" / "000001.png"
    cv2.imwrite(str(p), np.zeros((40, 50, 3), np.uint8))
    seq = Sequence.open(path)  # structure is fine; the size shows when reading
    with pytest.raises(SequenceError, match=esc(p) + ": image is 50x40 but the calibration .* 96x72"):
        seq.image("cam01", 1)
    assert validate_sequence(path).ok  # shallow decodes only frame 0
    rep = validate_sequence(path, deep=True)
    assert [e.path for e in rep.errors] == [str(p)]
    # frame 0 is checked by the shallow validation
    p0 = path / "gt" / "depth" / "cam00" / "000000.png"
    cv2.imwrite(str(p0), np.zeros((72, 95), np.uint16))
    assert [e.path for e in validate_sequence(path).errors] == [str(p0)]


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty"])
@pytest.mark.parametrize("stream", ["images", "gt/part_labels", "gt/depth"])
def test_corrupt_image_is_an_error_naming_the_file(copy, damage, stream):
    path, _ = copy
    p = path / stream / "cam00" / "000001.png"
    raw = p.read_bytes()
    p.write_bytes({"garbage": b"not an image at all" * 10, "truncated": raw[: len(raw) // 2], "empty": b""}[damage])
    seq = Sequence.open(path)
    read = {"images": seq.image, "gt/part_labels": seq.gt.part_labels, "gt/depth": seq.gt.depth}[stream]
    with pytest.raises(SequenceError, match=esc(p) + ": corrupt image"):
        read(0, 1)
    rep = validate_sequence(path, deep=True)
    assert [e.path for e in rep.errors] == [str(p)]


def test_label_image_of_wrong_dtype_is_an_error_naming_the_file(copy):
    path, _ = copy
    p = path / "gt" / "person_labels" / "cam00" / "000000.png"
    cv2.imwrite(str(p), np.zeros((72, 96, 3), np.uint8))
    with pytest.raises(SequenceError, match=esc(p) + ": expected a single-channel uint8"):
        Sequence.open(path).gt.person_labels(0, 0)


def test_corrupt_frame_npz_is_an_error_naming_the_file(copy):
    path, _ = copy
    p = path / "gt" / "frames" / "000001.npz"
    p.write_bytes(p.read_bytes()[:40])
    seq = Sequence.open(path)
    with pytest.raises(SequenceError, match=esc(p) + ": corrupt"):
        seq.gt.frame(1)
    with pytest.raises(SequenceError, match=esc(p)):
        seq.gt.poses()
    assert [e.path for e in validate_sequence(path, deep=True).errors] == [str(p)]


def test_frame_npz_of_wrong_shape_is_an_error_naming_the_array(copy):
    path, data = copy
    p = path / "gt" / "frames" / "000000.npz"
    np.savez(p, poses=np.zeros((3, N_DOFS)), joints=np.zeros((2, N_JOINTS, 3)))
    with pytest.raises(SequenceError, match=esc(p) + ": poses must have shape \\(2, 39\\)"):
        Sequence.open(path).gt.frame(0)
    assert not validate_sequence(path).ok


def test_deep_validation_checks_label_and_mask_values(copy):
    path, _ = copy
    p = path / "gt" / "person_labels" / "cam02" / "000002.png"
    lab = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    lab[0, 0] = 7
    cv2.imwrite(str(p), lab)
    assert validate_sequence(path).ok
    rep = validate_sequence(path, deep=True)
    assert str(p) in rep.errors[0].message and "person label 7" in rep.errors[0].message
    q = path / "silhouettes" / "cam00" / "000001.png"
    m = cv2.imread(str(q), cv2.IMREAD_UNCHANGED)
    m[0, 0] = 17
    cv2.imwrite(str(q), m)
    assert any(str(q) in e.message and "0 or 255" in e.message for e in validate_sequence(path, deep=True).errors)


def test_frame_and_camera_out_of_range_name_the_valid_range(synthetic):
    path, _ = synthetic
    seq = Sequence.open(path)
    for bad in (3, -1, 100):
        with pytest.raises(FrameIndexError, match=f"frame {bad} out of range; valid frames are 0..2"):
            seq.image(0, bad)
    with pytest.raises(IndexError, match="valid frames are 0..2"):
        seq.gt.frame(3)
    with pytest.raises(SequenceError, match=r"no camera 'camZ'; cameras are \['cam00', 'cam01', 'cam02'\]"):
        seq.image("camZ", 0)
    with pytest.raises(FrameIndexError, match="valid indices are 0..2"):
        seq.silhouette(3, 0)
    with pytest.raises(SequenceError, match="frame must be an integer"):
        seq.image(0, 1.0)


# --------------------------------------------------------------------------- writer safety


def test_writer_refuses_different_meta_and_touches_nothing(copy):
    path, data = copy
    before = snapshot(path)
    rig = data["rig"]
    with pytest.raises(SequenceError, match=esc(path) + ": already holds a sequence whose meta differs.*fps: 44.0 -> 25.0"):
        SequenceWriter(path, make_meta(rig, fps=25.0), rig)
    other_rig = rig_preset("tiny", n_cameras=3, radius=5.0)
    with pytest.raises(SequenceError, match="calibration .* differs"):
        SequenceWriter(path, make_meta(rig), other_rig)
    assert snapshot(path) == before
    # same meta (only 'created' differs): resume, nothing rewritten
    w = SequenceWriter(path, make_meta(rig, created="2000-01-01T00:00:00+00:00"), rig)
    assert w.resumed and w.missing_frames() == [] and w.meta.created == data["meta"].created
    assert snapshot(path) == before
    # overwrite=True replaces the old sequence
    w = SequenceWriter(path, make_meta(rig, fps=25.0, n_frames=2), rig, overwrite=True)
    assert not w.resumed and w.missing_frames() == [0, 1]
    assert not (path / "gt" / "frames" / "000000.npz").exists() and not (path / "actors" / "A").exists()
    assert SequenceMeta.load(path).fps == 25.0


def test_writer_refuses_foreign_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    rig = make_rig()
    with pytest.raises(SequenceError, match="not empty and holds no meta.json"):
        SequenceWriter(tmp_path, make_meta(rig), rig)
    assert sorted(os.listdir(tmp_path)) == ["notes.txt"]


def test_writer_checks_inputs(tmp_path):
    rig = make_rig()
    w = SequenceWriter(tmp_path / "s", make_meta(rig), rig)
    with pytest.raises(ValueError, match=r"must be \(72, 96, 3\) uint8"):
        w.write_image(0, 0, np.zeros((72, 96, 3), np.float32))
    with pytest.raises(FrameIndexError, match="valid frames are 0..2"):
        w.write_image(0, 3, np.zeros((72, 96, 3), np.uint8))
    with pytest.raises(ValueError, match="person labels must be integers in 0..2"):
        w.write_gt_labels(0, 0, person=np.full((72, 96), 3))
    with pytest.raises(ValueError, match="nonzero exactly where"):
        w.write_gt_labels(0, 0, person=np.ones((72, 96), int), part=np.zeros((72, 96), int))
    with pytest.raises(SequenceError, match=r"poses must have shape \(2, 39\)"):
        w.write_gt_frame(0, poses=np.zeros((1, N_DOFS)), joints=np.zeros((2, N_JOINTS, 3)))
    with pytest.raises(ValueError, match="65.535 m"):
        w.write_gt_labels(0, 0, depth=np.full((72, 96), 70.0))
    with pytest.raises(ValueError, match="must equal meta.cameras"):
        SequenceWriter(tmp_path / "t", make_meta(rig, cameras=["a", "b", "c"]), rig)
    assert w.missing_frames() == [0, 1, 2]


def test_interrupted_write_leaves_old_file_and_no_temp(copy, monkeypatch):
    path, data = copy
    rig = data["rig"]
    w = SequenceWriter(path, make_meta(rig), rig)  # resume
    p = path / "images" / "cam01" / "000002.png"
    folder_before = sorted(os.listdir(p.parent))
    old = p.read_bytes()
    new = np.zeros((72, 96, 3), np.uint8)

    def bad_replace(src, dst):
        raise OSError("interrupted")

    monkeypatch.setattr(os, "replace", bad_replace)
    with pytest.raises(OSError, match="interrupted"):
        w.write_image(1, 2, new)
    monkeypatch.undo()
    assert p.read_bytes() == old and sorted(os.listdir(p.parent)) == folder_before

    def bad_encode(*a, **k):
        raise cv2.error("encoder died")

    monkeypatch.setattr(cv2, "imencode", bad_encode)
    with pytest.raises(cv2.error):
        w.write_gt_labels(1, 2, depth=np.ones((72, 96)))
    monkeypatch.undo()

    real_savez = np.savez

    def half_savez(f, **arrays):  # write part of the archive, then die
        f.write(b"PK\x03\x04 partial")
        raise MemoryError("killed")

    monkeypatch.setattr(np, "savez", half_savez)
    q = path / "gt" / "frames" / "000001.npz"
    old_q = q.read_bytes()
    with pytest.raises(MemoryError):
        w.write_gt_frame(1, **make_truth(np.random.default_rng(5), 3))
    monkeypatch.setattr(np, "savez", real_savez)
    assert q.read_bytes() == old_q
    assert not [f for f in path.rglob(".*")], list(path.rglob(".*"))
    assert validate_sequence(path, deep=True).ok
    assert np.array_equal(Sequence.open(path).image(1, 2), data["frames"][2][1]["image"])


def test_leftover_temp_files_are_ignored(copy):
    path, _ = copy
    tmp = path / "images" / "cam00" / ".000003.png.tmp-0123456789abcdef"
    tmp.write_bytes(b"half")
    seq = Sequence.open(path)
    rep = validate_sequence(path)
    assert rep.ok and [w.path for w in rep.warnings] == [str(tmp)]
    assert "leftover temporary file" in rep.warnings[0].message
    rig = seq.rig
    assert SequenceWriter(path, make_meta(rig), rig).missing_frames() == []


def test_resume_lists_exactly_the_missing_frames(tmp_path):
    rng = np.random.default_rng(3)
    rig = make_rig()
    path = tmp_path / "resume"
    w = SequenceWriter(path, make_meta(rig), rig)
    assert w.missing_frames() == [0, 1, 2] and not w.frame_complete(0)
    write_frame(w, 0, frame_data(rng, rig), make_truth(rng, 3))
    write_frame(w, 1, frame_data(rng, rig), make_truth(rng, 3), skip=("depth",))  # last camera lacks depth
    cams2 = frame_data(rng, rig)
    for c, d in enumerate(cams2):  # frame 2: images only, no ground truth yet
        w.write_image(c, 2, d["image"])
    assert w.missing_frames() == [1, 2]
    meta_bytes = (path / "meta.json").read_bytes()
    del w  # "the run was interrupted"

    w2 = SequenceWriter(path, make_meta(rig), rig)
    assert w2.resumed and (path / "meta.json").read_bytes() == meta_bytes
    assert w2.missing_frames() == [1, 2]
    assert w2.frame_complete(0) and not w2.frame_complete(1) and not w2.frame_complete(2)
    with pytest.raises(SequenceError, match="n_frames=3"):
        Sequence.open(path)
    w2.write_gt_labels(2, 1, depth=np.ones((72, 96)))
    assert w2.missing_frames() == [2]
    write_frame(w2, 2, cams2, make_truth(rng, 3))
    assert w2.missing_frames() == [] and w2.frame_complete(2)
    for i, n in enumerate(ACTORS):
        w2.write_actor(make_actor(n, i))
    with pytest.raises(SequenceError, match="has_ground_truth|invalid"):
        w2.finalize()  # frames store markers but gt/markers.json is missing
    w2.write_markers_json([make_actor(n, i).markers for i, n in enumerate(ACTORS)])
    assert w2.finalize(deep=True).ok


# --------------------------------------------------------------------------- no ground truth


def test_sequence_without_ground_truth(tmp_path):
    rig = make_rig()
    meta = SequenceMeta(name="real", fps=44, n_frames=2, cameras=rig.names, actors=["A", "B"], image_ext="jpg")
    assert meta.streams == ("images",) and meta.generator is None
    w = SequenceWriter(tmp_path / "real", meta, rig)
    imgs = {}
    for f in range(2):
        for c, cam in enumerate(rig):
            yy, xx = np.mgrid[: cam.height, : cam.width]
            smooth = np.stack([200 - xx, 40 + yy, np.full_like(xx, 100 + 20 * f + c)], -1)
            imgs[c, f] = smooth.astype(np.uint8)  # smooth: JPEG stays close; RGB order visible
            w.write_image(c, f, imgs[c, f])
    rep = w.finalize(deep=True)
    assert rep.ok and all("actor" in p.message for p in rep.warnings)
    path = tmp_path / "real"
    assert not (path / "gt").exists()
    seq = Sequence.open(path)
    assert not seq.has_ground_truth
    img = seq.image(1, 1)
    assert img.shape == (72, 96, 3) and img.dtype == np.uint8
    assert np.abs(img.astype(int) - imgs[1, 1]).mean() < 2  # JPEG: lossy but close, channels in RGB order
    with pytest.raises(SequenceError, match="no ground truth"):
        seq.gt
    with pytest.raises(SequenceError, match="no 'silhouettes' stream"):
        seq.silhouette(0, 0)
    assert inspect_sequence(path) == 0


def test_hand_made_real_sequence(tmp_path, capsys):
    """The recipe of docs/format.md: minimal meta.json, EasyMocap calibration, JPEGs."""
    rig = make_rig()
    root = tmp_path / "dance"
    write_easymocap(rig, root / "calibration")
    (root / "meta.json").write_text(json.dumps({
        "format": "mhhi-sequence", "format_version": 1, "name": "dance", "fps": 44,
        "n_frames": 2, "cameras": rig.names, "actors": [], "image_ext": "jpg",
    }))
    for cam in rig:
        (root / "images" / cam.name).mkdir(parents=True)
        for f in range(2):
            cv2.imwrite(str(root / "images" / cam.name / f"{f:06d}.jpg"), np.full((cam.height, cam.width, 3), 90, np.uint8))
    assert validate_sequence(root, deep=True).ok
    seq = Sequence.open(root)
    assert seq.meta.created == "" and seq.meta.streams == ("images",)
    assert seq.image("cam02", 1).shape == (72, 96, 3)
    assert inspect_sequence(root, deep=True) == 0
    assert "none (real footage)" in capsys.readouterr().out
    # an image missing shows in inspect's exit code
    (root / "images" / "cam02" / "000001.jpg").unlink()
    assert inspect_sequence(root) == 1
    assert "INVALID" in capsys.readouterr().out
