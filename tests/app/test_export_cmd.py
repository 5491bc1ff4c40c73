"""``mhhi export``: the command line over mhhi.export (files, messages, exit codes), and once on a
real synthesized sequence tracked by the oracle (slow)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from conftest import make_capsule_actor
from mhhi.app.cli import main
from mhhi.markers import MarkerSet
from mhhi.rig import rig_preset
from mhhi.run import RunWriter
from mhhi.sequence import Sequence
from mhhi.sequence_meta import SequenceMeta
from mhhi.sequence_writer import SequenceWriter


@pytest.fixture(scope="module")
def seq_and_run(tmp_path_factory, skeleton):
    """Two capsule actors with markers, 2 frames of ground truth, and a run of both frames."""
    root = tmp_path_factory.mktemp("export_cmd")
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name="s", fps=25, n_frames=2, cameras=rig.names, actors=("A", "B"), has_ground_truth=True,
                        streams=["images", "gt/frames"])
    w = SequenceWriter(root / "seq", meta, rig)
    actors = []
    for name in ("A", "B"):
        a = make_capsule_actor(skeleton, name)
        a.markers = MarkerSet(np.arange(38) * 9, np.zeros(38))
        w.write_actor(a)
        actors.append(a)
    poses = np.stack([skeleton.rest_pose()] * 2)
    poses[1, 0] += 1.0
    for f in range(2):
        for cam in rig:
            w.write_image(cam.name, f, np.zeros((cam.height, cam.width, 3), np.uint8))
        w.write_gt_frame(f, poses=poses, joints=np.stack([a.joints(p) for a, p in zip(actors, poses)]),
                         markers=np.stack([a.marker_positions(p) for a, p in zip(actors, poses)]))
    w.write_markers_json({a.name: a.markers for a in actors})
    w.finalize()
    rw = RunWriter(root / "run", tracker="test", params={}, sequence=Sequence.open(root / "seq"), frames=range(2))
    rw.finalize(np.stack([poses, poses]))
    return root


def export(*args):
    return main(["export", *map(str, args)])


@pytest.mark.parametrize("fmt, files", [("bvh", ["A.bvh", "B.bvh"]), ("gltf", ["motion.glb"]), ("c3d", ["markers.c3d"]),
                                        ("csv", ["joints.csv", "poses.csv"])])
def test_each_format_writes_its_files_and_lists_them(seq_and_run, tmp_path, capsys, fmt, files):
    out = tmp_path / "out"
    assert export(seq_and_run / "run", "--format", fmt, "--out", out) == 0
    assert sorted(p.name for p in out.iterdir()) == files
    text = capsys.readouterr().out
    assert "test on s (2 frames at 25 fps, actors A, B)" in text and all(str(out / f) in text for f in files)
    assert export(seq_and_run / "seq", "--ground-truth", "--format", fmt, "--out", tmp_path / "gt") == 0
    assert sorted(p.name for p in (tmp_path / "gt").iterdir()) == files


@pytest.mark.parametrize("args, message", [
    (["{root}/nothing", "--format", "bvh"], "{root}/nothing: no such run folder"),
    (["{root}/run", "--format", "fbx"], "unknown format 'fbx'; choose one of bvh, gltf, c3d, csv"),
    (["{root}/seq", "--format", "csv"], "is a sequence folder, not a run"),
    (["{root}/run", "--format", "csv", "--sequence", "{root}/elsewhere"], "name it with --sequence"),
    (["{root}/run", "--format", "csv", "--ground-truth"], "is a run folder, not a sequence"),
    (["{root}/seq", "--format", "csv", "--ground-truth", "--sequence", "{root}/seq"], "with --ground-truth the source"),
])
def test_bad_input_gets_one_line_naming_it_and_exit_2(seq_and_run, tmp_path, capsys, args, message):
    root = seq_and_run
    assert export(*[a.format(root=root) for a in args], "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err
    assert err.startswith("mhhi export: ") and message.format(root=root) in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_an_existing_output_is_refused_unless_overwrite(seq_and_run, tmp_path, capsys):
    assert export(seq_and_run / "run", "--format", "csv", "--out", tmp_path) == 0
    assert export(seq_and_run / "run", "--format", "csv", "--out", tmp_path) == 2
    assert f"{tmp_path / 'joints.csv'}: already exists; pass --overwrite" in capsys.readouterr().err
    assert export(seq_and_run / "run", "--format", "csv", "--out", tmp_path, "--overwrite") == 0


def test_export_has_help_in_the_program():
    r = subprocess.run([sys.executable, "-m", "mhhi", "export", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "usage: mhhi export" in r.stdout and "--ground-truth" in r.stdout


@pytest.mark.slow
def test_a_synthesized_sequence_tracked_by_the_oracle_exports_in_every_format(tmp_path):
    """`mhhi synth --preset tiny --frames 3`, the oracle tracker, then every export: the BVH joints
    are the ground truth's (the oracle's poses are the truth), the ground-truth C3D holds the
    sequence's markers, the run's C3D the actors' marker sites on the oracle's surface."""
    import ezc3d

    from mhhi.synth.bvh_io import read_bvh
    from mhhi.synth.retarget import Y_UP_TO_Z_UP
    from mhhi.tracker.driver import track_sequence

    seq_dir = tmp_path / "seq"
    assert main(["synth", "--preset", "tiny", "--frames", "3", "--workers", "1", "--out", str(seq_dir)]) == 0
    track_sequence(seq_dir, "oracle", tmp_path / "run", progress=False, overlays="none")
    seq = Sequence.open(seq_dir)
    for fmt in ("bvh", "gltf", "c3d", "csv"):
        assert export(tmp_path / "run", "--format", fmt, "--out", tmp_path / "run_out") == 0
        assert export(seq_dir, "--ground-truth", "--format", fmt, "--out", tmp_path / "gt_out") == 0
    joints = seq.gt.joints()
    for i, name in enumerate(seq.actor_names):
        bvh = read_bvh(tmp_path / "run_out" / f"{name}.bvh")
        assert bvh.fps == pytest.approx(seq.fps)
        assert np.abs(bvh.global_positions(0.01) @ Y_UP_TO_Z_UP.T - joints[:, i]).max() < 1e-4  # 0.1 mm
    c = ezc3d.c3d(str(tmp_path / "gt_out" / "markers.c3d"))
    pts = c["data"]["points"][:3].transpose(2, 1, 0).reshape(seq.gt.markers().shape) / 1000.0
    assert np.abs(pts - seq.gt.markers()).max() < 1e-5
    run_c = ezc3d.c3d(str(tmp_path / "run_out" / "markers.c3d"))
    est = run_c["data"]["points"][:3].transpose(2, 1, 0).reshape(pts.shape) / 1000.0
    skinned = np.stack([a.marker_positions(seq.gt.poses()[:, i]) for i, a in enumerate(seq.actors)], 1)
    assert np.abs(est - skinned).max() < 1e-5
    import trimesh

    scene = trimesh.load(tmp_path / "gt_out" / "motion.glb")
    assert sorted(scene.geometry) == sorted(f"{a}:body" for a in seq.actor_names)
    assert [len(scene.geometry[f"{a.name}:body"].faces) for a in seq.actors] == [len(a.faces) for a in seq.actors]
