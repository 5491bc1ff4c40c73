"""Frozen releases (mhhi.benchmark.release) on small hand-written sequences: the manifest lists
every file with its SHA-256, verification names each changed, missing or extra file, the runner
refuses a release that does not verify before any job, and the hidden split: a public sequence
that stores its ground truth apart (valid alone, read with ``gt_root``) and its hidden gt/."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import make_capsule_actor
from mhhi.benchmark.release import (ReleaseError, file_sha256, manifest_checksum, read_manifest, resolve_gt_root,
                                    verify_release, write_release)
from mhhi.benchmark.runner import run_suite
from mhhi.benchmark.suite import load_suite, parse_suite
from mhhi.fingerprint import sequence_fingerprint
from mhhi.ground_truth import GT_APART_FILE
from mhhi.rig import Rig, rig_preset
from mhhi.sequence import Sequence
from mhhi.sequence_meta import GeneratorInfo, SequenceError, SequenceMeta
from mhhi.sequence_validate import validate_sequence
from mhhi.sequence_writer import SequenceWriter

N_FRAMES = 3


def write_capsule_sequence(path: Path, skeleton, name: str, seed: int) -> Path:
    """2 tiny cameras, 3 frames: seeded noise images, person labels, poses and joints; a
    generator (the recipe a hidden release withholds) and an estimated calibration with the
    true one in gt/calibration/."""
    true_rig = rig_preset("tiny", n_cameras=2)
    est = Rig([dataclasses.replace(c, t=c.t + 0.002) for c in true_rig])
    meta = SequenceMeta(name=name, fps=25, n_frames=N_FRAMES, cameras=true_rig.names, actors=("A", "B"),
                        has_ground_truth=True, streams=["images", "gt/person_labels", "gt/frames"],
                        generator=GeneratorInfo("test", "1", {"seed": seed}, seed))
    w = SequenceWriter(path, meta, est, true_rig=true_rig)
    actors = [make_capsule_actor(skeleton, a) for a in ("A", "B")]
    for a in actors:
        w.write_actor(a)
    rng = np.random.default_rng(seed)
    for f in range(N_FRAMES):
        for cam in true_rig:
            w.write_image(cam.name, f, rng.integers(0, 256, (cam.height, cam.width, 3), dtype=np.uint8))
            lab = np.zeros((cam.height, cam.width), np.uint8)
            lab[:, : 10 + f], lab[:, -10:] = 1, 2
            w.write_gt_labels(cam.name, f, person=lab)
        p = np.stack([skeleton.rest_pose(), skeleton.rest_pose()])
        p[0, 0], p[1, 0] = -0.5 - 0.01 * f, 0.5
        w.write_gt_frame(f, poses=p, joints=np.stack([a.joints(x) for a, x in zip(actors, p)]))
    w.finalize()
    return path


def _suite_file(folder: Path, seqs: dict[str, Path]) -> Path:
    lines = ['name = "tiny-release"']
    for n, p in seqs.items():
        lines += ["[[sequences]]", f'name = "{n}"', f'path = "{p}"']
    lines += ["[[trackers]]", 'name = "frozen"', "[[trackers]]", 'name = "oracle"']
    (folder / "suite.toml").write_text("\n".join(lines) + "\n")
    return folder / "suite.toml"


@pytest.fixture(scope="module")
def sources(tmp_path_factory, skeleton):
    root = tmp_path_factory.mktemp("rel_src")
    seqs = {"hug": write_capsule_sequence(root / "hug", skeleton, "hug-s1", 1),
            "dance": write_capsule_sequence(root / "dance", skeleton, "dance-s2", 2)}
    return _suite_file(root, seqs), seqs


@pytest.fixture(scope="module")
def release(sources, tmp_path_factory):
    out = tmp_path_factory.mktemp("rel") / "r"
    write_release(sources[0], out, version="2025.1", progress=False)
    return out


@pytest.fixture(scope="module")
def hidden(sources, tmp_path_factory):
    out = tmp_path_factory.mktemp("hrel") / "h"
    write_release(sources[0], out, version="7", hidden=True, progress=False)
    return out


@pytest.fixture
def copy(release, tmp_path):
    shutil.copytree(release, tmp_path / "r")
    return tmp_path / "r"


def _files(folder: Path) -> set[str]:
    return {(Path(d) / f).relative_to(folder).as_posix() for d, _, fs in os.walk(folder) for f in fs}


def test_manifest_lists_every_file_with_its_sha256_and_the_fingerprint(release, sources):
    m = read_manifest(release)
    assert (m["format"], m["version"], m["release"], m["suite"], m["part"]) == ("mhhi-release", 1, "2025.1", "tiny-release", "full")
    assert m["checksum"] == manifest_checksum(m)
    assert set(m["sequences"]) == {"hug", "dance"}
    for name, src in sources[1].items():
        s = m["sequences"][name]
        assert s["path"] == f"sequences/{name}" and s["ground_truth"] == "included"
        assert set(s["files"]) == _files(src) == _files(release / s["path"])  # every file, nothing else
        img = "images/cam00/000001.png"
        assert s["files"][img] == {"sha256": hashlib.sha256((src / img).read_bytes()).hexdigest(),
                                   "size": (src / img).stat().st_size}
        assert all((release / s["path"] / rel).read_bytes() == (src / rel).read_bytes() for rel in s["files"])
        assert s["fingerprint"] == sequence_fingerprint(src) == sequence_fingerprint(release / s["path"])
    assert set(m["files"]) == {"suite.json"} and m["files"]["suite.json"]["sha256"] == file_sha256(release / "suite.json")
    # the suite copy points at the release's own sequences
    suite = load_suite(release / "suite.json")
    assert [(s.name, Path(s.path)) for s in suite.sequences] == [(n, release / "sequences" / n) for n in ("hug", "dance")]
    assert [t.name for t in suite.trackers] == ["frozen", "oracle"]
    assert verify_release(release) == []


def test_a_changed_byte_a_removed_an_extra_file_and_an_edited_manifest_are_each_named(copy):
    assert verify_release(copy) == []
    img = copy / "sequences" / "hug" / "images" / "cam01" / "000002.png"
    data = bytearray(img.read_bytes())
    data[len(data) // 2] ^= 0x01  # same size: found by its SHA-256
    img.write_bytes(bytes(data))
    assert verify_release(copy) == [f"{img}: changed: its SHA-256 differs from the one {copy / 'manifest.json'} lists"]
    frame = copy / "sequences" / "dance" / "gt" / "frames" / "000001.npz"
    frame.write_bytes(frame.read_bytes()[:-1])  # one byte shorter: found by its size
    gone = copy / "sequences" / "dance" / "calibration" / "intri.yml"
    gone.unlink()
    extra = copy / "sequences" / "hug" / "images" / "cam00" / ".leftover.tmp-0123456789abcdef"
    extra.write_bytes(b"x")
    (copy / "sequences" / "stray").mkdir()
    problems = verify_release(copy)
    assert len(problems) == 5
    assert any(p.startswith(f"{frame}: changed: {frame.stat().st_size} bytes") for p in problems)
    assert f"{gone}: missing (listed in {copy / 'manifest.json'})" in problems
    assert f"{extra}: extra file, not in {copy / 'manifest.json'}" in problems
    assert any(p.startswith(f"{copy / 'sequences' / 'stray'}: extra folder") for p in problems)
    shutil.rmtree(copy / "sequences" / "dance")  # a whole sequence gone: one problem, not one per file
    assert [p for p in verify_release(copy) if "dance" in p] == [
        f"{copy / 'sequences' / 'dance'}: missing sequence folder (listed in {copy / 'manifest.json'})"]
    m = json.loads((copy / "manifest.json").read_text())
    m["release"] = "2025.2"
    (copy / "manifest.json").write_text(json.dumps(m))
    assert verify_release(copy)[0] == f"{copy / 'manifest.json'}: checksum mismatch: the manifest was changed after it was written"


def test_a_folder_holding_a_release_or_other_files_is_refused(release, sources, tmp_path):
    before = read_manifest(release)
    with pytest.raises(ReleaseError, match=r"already holds release '2025.1' of suite 'tiny-release'.*choose another --out"):
        write_release(sources[0], release, progress=False)
    assert read_manifest(release) == before
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ReleaseError, match=r"not empty and not an unfinished release \(holds notes.txt\)"):
        write_release(sources[0], tmp_path, progress=False)
    with pytest.raises(ReleaseError, match="release version must be"):
        write_release(sources[0], tmp_path / "new", version="1 beta", progress=False)
    with pytest.raises(ReleaseError, match=r"no manifest.json \(not a release folder"):
        verify_release(tmp_path)


def test_the_runner_refuses_a_release_that_does_not_verify_before_any_job(copy, sources, tmp_path):
    (copy / "sequences" / "hug" / "meta.json").write_text("{}")
    out = tmp_path / "bench"
    with pytest.raises(ReleaseError, match=rf"release {re.escape(str(copy.resolve()))} does not verify: .*hug/meta.json: changed"):
        run_suite(copy / "suite.json", out, workers=1, progress=False)
    assert not (out / "jobs").exists()
    # a suite elsewhere that names a sequence of the release by path is checked too, and release= names one
    suite = parse_suite({"name": "x", "sequences": [{"name": "d", "path": str(copy / "sequences" / "dance")}],
                         "trackers": [{"name": "oracle"}]})
    with pytest.raises(ReleaseError, match="does not verify"):
        run_suite(suite, out, workers=1, progress=False)
    outside = parse_suite({"name": "x", "sequences": [{"name": "d", "path": str(sources[1]["dance"])}],
                           "trackers": [{"name": "oracle"}]})
    with pytest.raises(ReleaseError, match="hug/meta.json: changed"):
        run_suite(outside, out, workers=1, progress=False, release=copy)
    assert not (out / "jobs").exists()


def test_hidden_split_public_without_gt_hidden_with_exactly_the_gt_files(hidden, sources):
    pub, hid = hidden / "public", hidden / "hidden"
    mp, mh = read_manifest(pub), read_manifest(hid)
    assert (mp["part"], mh["part"], mh["public_checksum"]) == ("public", "hidden", mp["checksum"])
    assert verify_release(hidden) == [] and not (hidden / "synthesized").exists()
    for name, src in sources[1].items():
        p, h = pub / "sequences" / name, hid / "sequences" / name
        assert not (p / "gt").exists() and (p / GT_APART_FILE).is_file()
        src_gt = {f for f in _files(src) if f.startswith("gt/")}
        assert _files(h) == src_gt and all((h / f).read_bytes() == (src / f).read_bytes() for f in src_gt)
        assert _files(p) == (_files(src) - src_gt) | {GT_APART_FILE}
        # meta.json keeps has_ground_truth and the streams, not the recipe that would regenerate the ground truth
        m, orig = SequenceMeta.load(p), SequenceMeta.load(src)
        assert m.has_ground_truth and m.streams == orig.streams and m.generator is None and orig.generator is not None
        assert m.to_dict() == {**orig.to_dict(), "generator": None}
        assert mp["sequences"][name]["ground_truth"] == "apart"
        assert mp["sequences"][name]["fingerprint"] == mh["sequences"][name]["fingerprint"] == sequence_fingerprint(p)
        assert mh["sequences"][name]["full_fingerprint"] == sequence_fingerprint(src) != sequence_fingerprint(p)
        assert mh["sequences"][name]["generator"] == orig.generator.to_dict()
        np.testing.assert_array_equal(np.load(pub / "first_poses" / f"{name}.npy"), Sequence.open(src).gt.frame(0).poses)
    # the public suite points at the public sequences
    assert [Path(s.path) for s in load_suite(pub / "suite.json").sequences] == [pub / "sequences" / n for n in ("hug", "dance")]


def test_a_tracker_gets_from_the_public_sequence_what_the_view_of_the_full_one_gives(hidden, sources):
    src = sources[1]["hug"]
    full, public = Sequence.open(src), Sequence.open(hidden / "public" / "sequences" / "hug")
    a, b = full.without_ground_truth("t"), public.without_ground_truth("t")
    assert a.meta.to_dict() == b.meta.to_dict()
    assert a.rig.names == b.rig.names and all(np.array_equal(x.K, y.K) and np.array_equal(x.t, y.t) for x, y in zip(a.rig, b.rig))
    for f in range(N_FRAMES):
        np.testing.assert_array_equal(a.image(1, f), b.image(1, f))
    assert [x.n_vertices for x in a.actors] == [x.n_vertices for x in b.actors]


def test_public_sequence_is_valid_alone_says_its_ground_truth_is_apart_and_reads_it_with_gt_root(hidden, sources):
    p, h, src = hidden / "public" / "sequences" / "hug", hidden / "hidden" / "sequences" / "hug", sources[1]["hug"]
    rep = validate_sequence(p, deep=True)
    assert rep.ok and not rep.warnings, rep.format()
    seq = Sequence.open(p)
    assert seq.meta.has_ground_truth and seq.gt_stored_apart and not seq.has_ground_truth
    with pytest.raises(SequenceError, match=r"gt-apart.json: the ground truth of this sequence is stored apart "
                                            r"\(release 7, suite tiny-release, sequence hug\).*--gt-from"):
        seq.gt  # noqa: B018
    assert "ground truth  stored apart (gt-apart.json: release 7" in seq.summary()
    # joined with its gt/ it is the full sequence again
    assert validate_sequence(p, deep=True, gt_root=h).ok
    joined, full = Sequence.open(p, gt_root=h), Sequence.open(src)
    assert joined.has_ground_truth and joined.gt_root == h
    np.testing.assert_array_equal(joined.gt.poses(), full.gt.poses())
    np.testing.assert_array_equal(joined.gt.person_labels("cam01", 2), full.gt.person_labels("cam01", 2))
    assert joined.gt.calibration.names == full.gt.calibration.names
    assert np.array_equal(joined.gt.calibration[0].t, full.gt.calibration[0].t)
    assert joined.gt.performer_vertex_counts() == full.gt.performer_vertex_counts()
    assert sequence_fingerprint(joined) == sequence_fingerprint(seq)  # what a run made on the public part records


def test_gt_root_and_the_stored_apart_rule_refuse_what_is_unclear(hidden, sources, tmp_path):
    src = sources[1]["hug"]
    with pytest.raises(SequenceError, match="holds its own ground truth"):
        Sequence.open(src, gt_root=hidden / "hidden" / "sequences" / "hug")
    p = tmp_path / "p"
    shutil.copytree(hidden / "public" / "sequences" / "hug", p)
    with pytest.raises(SequenceError, match=rf"{re.escape(str(tmp_path))}: no gt/ folder here"):
        Sequence.open(p, gt_root=tmp_path)
    # gt/ beside gt-apart.json: one of them is wrong
    shutil.copytree(src / "gt", p / "gt")
    rep = validate_sequence(p)
    assert [e.message for e in rep.errors] == [f"{p / 'gt'}: present although {p / GT_APART_FILE} says the ground truth "
                                               "is stored apart (keep one of them)"]
    shutil.rmtree(p / "gt")
    (p / GT_APART_FILE).write_text('{"format": "other"}')
    assert [e.path for e in validate_sequence(p).errors] == [str(p / GT_APART_FILE)]


def test_resolve_gt_root_finds_the_sequence_checks_its_fingerprint_and_its_files(hidden, tmp_path):
    pub, hid = hidden / "public" / "sequences", hidden / "hidden"
    assert resolve_gt_root(hid, pub / "dance") == hid / "sequences" / "dance"
    assert resolve_gt_root(hid / "sequences" / "dance", pub / "dance") == hid / "sequences" / "dance"  # a folder with gt/
    with pytest.raises(ReleaseError, match="not a hidden part"):
        resolve_gt_root(hidden / "public", pub / "dance")
    with pytest.raises(ReleaseError, match="neither a release's hidden part"):
        resolve_gt_root(tmp_path, pub / "dance")
    # a sequence that is not the released one (its meta changed) is refused
    other = tmp_path / "dance"
    shutil.copytree(pub / "dance", other)
    m = json.loads((other / "meta.json").read_text())
    m["fps"] = 30.0
    (other / "meta.json").write_text(json.dumps(m))
    with pytest.raises(ReleaseError, match=r"fingerprint .* holds the ground truth of sequence 'dance' .* not the sequence"):
        resolve_gt_root(hid, other)
    # a changed hidden file is named
    h2 = tmp_path / "hidden"
    shutil.copytree(hid, h2)
    f = h2 / "sequences" / "dance" / "gt" / "frames" / "000000.npz"
    f.write_bytes(f.read_bytes()[:-2])
    with pytest.raises(ReleaseError, match=rf"{re.escape(str(f))}: changed since the release was written"):
        resolve_gt_root(h2, pub / "dance")
