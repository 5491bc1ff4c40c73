"""mhhi.ground_truth: what SequenceWriter writes into gt/ is what Sequence.gt reads back,
with hand-computed depth encoding and the shared array checks (docs/format.md)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from mhhi.rig import rig_preset
from mhhi.ground_truth import DEPTH_MAX_M, FrameTruth, check_frame_arrays, depth_to_metres
from mhhi.markers import MARKER_NAMES, N_MARKERS, MarkerSet
from mhhi.sequence import Sequence
from mhhi.sequence_meta import SequenceError, SequenceMeta
from mhhi.sequence_writer import SequenceWriter
from mhhi.skeleton import N_DOFS, N_JOINTS, N_PARTS

N_FRAMES = 3
ACTORS = ("A", "B")


def truth(frame: int) -> dict[str, np.ndarray]:
    """Frame-specific values, so a read of the wrong frame shows."""
    rng = np.random.default_rng(frame)
    return dict(
        poses=rng.normal(size=(2, N_DOFS)),
        joints=rng.normal(size=(2, N_JOINTS, 3)),
        markers=rng.normal(size=(2, N_MARKERS, 3)),
        marker_visible=rng.random((2, 2, N_MARKERS)) > 0.5,
        penetration_mm=np.float64(frame * 1.5),
        contact=np.arange(4, dtype=np.int32) + frame,
    )


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A 2-camera sequence with every gt stream written (and the arrays that were written)."""
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name="gt", fps=30, n_frames=N_FRAMES, cameras=rig.names, actors=ACTORS, has_ground_truth=True)
    path = tmp_path_factory.mktemp("gt") / "gt"
    w = SequenceWriter(path, meta, rig)
    rng = np.random.default_rng(7)
    images = {}
    for f in range(N_FRAMES):
        for c, cam in enumerate(rig):
            person = rng.integers(0, 3, (cam.height, cam.width))
            part = np.where(person > 0, rng.integers(1, N_PARTS + 1, person.shape), 0)
            depth = np.where(person > 0, rng.uniform(0.5, 9.0, person.shape), np.nan)
            images[c, f] = dict(person=person, part=part, depth=depth, silhouette=person > 0)
            w.write_gt_labels(c, f, **images[c, f])
        w.write_gt_frame(f, **truth(f))
    sets = {a: MarkerSet(rng.integers(0, 1000, N_MARKERS), rng.uniform(0, 0.02, N_MARKERS)) for a in ACTORS}
    w.write_markers_json(sets)
    return path, images, sets


def test_frame_truth_reads_back_every_written_array_with_its_dtype(written):
    path, _, _ = written
    gt = Sequence.open(path, check=False).gt
    for f in range(N_FRAMES):
        t = gt.frame(f)
        assert isinstance(t, FrameTruth) and t.frame == f
        want = truth(f)
        got = t.to_dict()
        assert sorted(got) == sorted(want)
        for k, v in want.items():
            assert got[k].dtype == np.asarray(v).dtype and np.array_equal(got[k], v), k
        assert set(t.extra) == {"penetration_mm", "contact"} and t["contact"].tolist() == [f, f + 1, f + 2, f + 3]
        assert gt.frame_arrays(f).keys() == want.keys()


def test_stacked_arrays_follow_the_requested_frames(written):
    path, _, _ = written
    gt = Sequence.open(path, check=False).gt
    assert np.array_equal(gt.poses(), np.stack([truth(f)["poses"] for f in range(N_FRAMES)]))
    assert np.array_equal(gt.joints([2, 0]), np.stack([truth(2)["joints"], truth(0)["joints"]]))
    assert np.array_equal(gt.markers([1]), truth(1)["markers"][None])
    assert gt.poses([]).shape == (0, 2, N_DOFS)


def test_label_images_and_silhouettes_read_back_exactly(written):
    path, images, _ = written
    seq = Sequence.open(path, check=False)
    for (c, f), d in images.items():
        assert np.array_equal(seq.gt.person_labels(c, f), d["person"])
        assert np.array_equal(seq.gt.part_labels(c, f), d["part"])
        assert np.array_equal(seq.gt.silhouette(c, f), d["silhouette"])
        depth = seq.gt.depth(c, f)
        assert np.array_equal(np.isnan(depth), np.isnan(d["depth"]))
        ok = ~np.isnan(d["depth"])
        assert np.abs(depth[ok] - d["depth"][ok]).max() <= 0.0005 + 1e-6  # rounded to whole millimetres


def test_markers_json_reads_back_the_written_marker_sets(written):
    path, _, sets = written
    gt = Sequence.open(path, check=False).gt
    doc = json.loads((path / "gt" / "markers.json").read_text())
    assert gt.markers_info() == doc and gt.marker_names == tuple(MARKER_NAMES)
    for i, a in enumerate(ACTORS):
        for who in (a, i):
            ms = gt.marker_set(who)
            assert np.array_equal(ms.vertex_ids, sets[a].vertex_ids) and np.array_equal(ms.offsets, sets[a].offsets)


def test_depth_is_stored_as_rounded_millimetres(tmp_path):
    rig = rig_preset("tiny", n_cameras=1)
    meta = SequenceMeta(name="d", fps=30, n_frames=1, cameras=rig.names, actors=ACTORS, has_ground_truth=True)
    w = SequenceWriter(tmp_path / "d", meta, rig)
    z = np.full((rig[0].height, rig[0].width), np.nan)
    z[0, :8] = [1.2344, 1.2346, 0.0004, DEPTH_MAX_M, -1.0, np.inf, 0.0, 2.0]
    w.write_gt_labels(0, 0, depth=z)
    gt = Sequence.open(tmp_path / "d", check=False).gt
    mm = gt.depth_mm(0, 0)
    # nearer than 1 mm is stored as 1 (0 means no surface); NaN, inf and z <= 0 are no surface
    assert mm.dtype == np.uint16 and mm[0, :8].tolist() == [1234, 1235, 1, 65535, 0, 0, 0, 2000]
    assert not mm[1:].any()
    m = gt.depth(0, 0)
    assert m.dtype == np.float32
    np.testing.assert_array_equal(m[0, :8], np.float32([1.234, 1.235, 0.001, 65.535, np.nan, np.nan, np.nan, 2.0]))
    np.testing.assert_array_equal(depth_to_metres(mm), m)


def test_frame_array_checks_name_the_file_and_the_array():
    good = {k: v for k, v in truth(0).items() if k in ("poses", "joints", "markers", "marker_visible")}
    check_frame_arrays(good, 2, 2, "f.npz")
    with pytest.raises(SequenceError, match=r"f\.npz: missing array 'joints'"):
        check_frame_arrays({"poses": good["poses"]}, 2, 2, "f.npz")
    with pytest.raises(SequenceError, match=r"f\.npz: poses has dtype int64, expected float"):
        check_frame_arrays({**good, "poses": good["poses"].astype(np.int64)}, 2, 2, "f.npz")
    with pytest.raises(SequenceError, match=r"f\.npz: marker_visible must have shape \(3, 2, 38\)"):
        check_frame_arrays(good, 2, 3, "f.npz")
    with pytest.raises(SequenceError, match=r"f\.npz: marker_visible is stored without markers"):
        check_frame_arrays({k: v for k, v in good.items() if k != "markers"}, 2, 2, "f.npz")
    with pytest.raises(SequenceError, match=r"f\.npz: markers must have shape \(2, 10, 3\)"):
        check_frame_arrays(good, 2, 2, "f.npz", n_markers=10)
