"""``mhhi import FORMAT SOURCE --out SEQ``: fake real captures made from a tiny synthesized sequence
(one mp4v video per camera, the calibration in each format's files) come back as sequences without
ground truth with the same cameras and images, which ``mhhi inspect`` validates and ``mhhi track
--init`` runs on; bad input gets one ``mhhi import: ...`` line and exit 2."""
from __future__ import annotations

import contextlib
import io
import subprocess
import sys

import cv2
import numpy as np
import pytest

from mhhi.app.cli import main
from mhhi.calibration_io import write_easymocap, write_panoptic, write_pose2sim
from mhhi.camera import Camera
from mhhi.rig import Rig, rig_preset
from mhhi.run import Run
from mhhi.sequence import Sequence

FORMATS = ("easymocap", "pose2sim", "panoptic")


def write_video(path, frames_rgb, fps):
    h, w = frames_rgb[0].shape[:2]
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    assert vw.isOpened()
    for f in frames_rgb:
        vw.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    vw.release()


def panoptic_rig(rig):
    """The rig with Panoptic's camera names ``00_XX``."""
    return Rig([Camera(f"00_{i:02d}", c.K, c.dist, c.R, c.t, c.width, c.height) for i, c in enumerate(rig)])


def make_capture(root, fmt, rig, frames, fps):
    """A capture folder of ``fmt`` holding ``rig`` and ``frames[cam] = [RGB, ...]`` as one video per camera."""
    root.mkdir(parents=True, exist_ok=True)
    if fmt == "easymocap":
        write_easymocap(rig, root)
        vids, names = root / "videos", rig.names
    elif fmt == "pose2sim":
        (root / "calibration").mkdir()
        write_pose2sim(rig, root / "calibration" / "Calib_board.toml")
        vids, names = root / "videos", [n.replace("cam", "cam_") for n in rig.names]  # matched by name key
    else:
        write_panoptic(panoptic_rig(rig), root / "calibration_tiny.json")
        vids, names = root / "hdVideos", [f"hd_00_{i:02d}" for i in range(len(rig))]
    vids.mkdir()
    for cam, name in zip(rig.names, names):
        write_video(vids / f"{name}.mp4", frames[cam], fps)
    return root


def run_cli(*args):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main([str(a) for a in args])
    return rc, err.getvalue()


def test_parser_constants_are_the_core_ones():
    from mhhi.app import import_cmd
    from mhhi import importers

    assert import_cmd.FORMATS == importers.FORMATS and import_cmd.PLATE_FRAMES == importers.PLATE_FRAMES


# --------------------------------------------------------------------------- clear errors (fast)


@pytest.fixture
def small(tmp_path):
    rig = rig_preset("tiny", n_cameras=2)
    rng = np.random.default_rng(3)
    frames = {c: [rng.integers(0, 255, (72, 96, 3), dtype=np.uint8) for _ in range(5)] for c in rig.names}
    return rig, frames


@pytest.mark.parametrize("fmt, remove, message", [
    ("easymocap", "intri.yml", "missing EasyMocap calibration intri.yml + extri.yml"),
    ("pose2sim", "calibration/Calib_board.toml", "no Pose2Sim calibration Calib*.toml"),
    ("panoptic", "calibration_tiny.json", "no Panoptic calibration_<seq>.json"),
])
def test_missing_calibration(tmp_path, small, fmt, remove, message):
    src = make_capture(tmp_path / fmt, fmt, *small, fps=20)
    (src / remove).unlink()
    rc, err = run_cli("import", fmt, src, "--out", tmp_path / "seq", "--quiet")
    assert rc == 2 and err.startswith("mhhi import: ") and message in err and str(src) in err, err
    assert not (tmp_path / "seq").exists()


def test_camera_without_video(tmp_path, small):
    src = make_capture(tmp_path / "p", "pose2sim", *small, fps=20)
    (src / "videos/cam_01.mp4").unlink()
    rc, err = run_cli("import", "pose2sim", src, "--out", tmp_path / "seq", "--quiet")
    assert rc == 2 and "no video or image folder for calibrated camera(s) ['cam01']" in err, err
    assert err.count("\n") == 1  # one line
    rc, _ = run_cli("import", "pose2sim", src, "--out", tmp_path / "seq", "--cameras", "cam00", "--quiet",
                    "--no-silhouettes")
    assert rc == 0 and Sequence.open(tmp_path / "seq").camera_names == ("cam00",)


def test_frame_count_mismatch_names_the_short_camera(tmp_path, small):
    rig, frames = small
    frames["cam00"] = frames["cam00"][:3]
    src = make_capture(tmp_path / "e", "easymocap", rig, frames, fps=20)
    rc, err = run_cli("import", "easymocap", src, "--out", tmp_path / "seq", "--quiet")
    assert rc == 2 and "camera(s) ['cam00'] have fewer frames than the others (frame counts: cam00 3, cam01 5)" in err, err
    rc, err = run_cli("import", "easymocap", src, "--out", tmp_path / "seq", "--frames", "4", "--quiet")
    assert rc == 2 and "camera(s) ['cam00'] have too few frames for 4" in err, err
    rc, err = run_cli("import", "easymocap", src, "--out", tmp_path / "seq", "--frames", "3", "--png", "--quiet")
    assert rc == 0, err
    seq = Sequence.open(tmp_path / "seq")
    assert seq.n_frames == 3 and seq.fps == 20 and seq.has_stream("silhouettes") and seq.has_backgrounds


# --------------------------------------------------------------------------- from a synthesized sequence (slow)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """The tiny synthetic sequence (4 frames), its captures in the three formats, each imported with
    the synthetic actors (median plates), and the true first poses as an init file."""
    root = tmp_path_factory.mktemp("import")
    subprocess.run([sys.executable, "-m", "mhhi", "synth", "--preset", "tiny", "--frames", "4", "--workers", "1",
                    "--out", str(root / "tiny")], check=True, capture_output=True, timeout=600)
    truth = Sequence.open(root / "tiny")
    frames = {c: [truth.image(c, f) for f in range(truth.n_frames)] for c in truth.camera_names}
    seqs, errs = {}, {}
    for fmt in FORMATS:
        src = make_capture(root / "cap" / fmt, fmt, truth.rig, frames, truth.fps)
        rc, errs[fmt] = run_cli("import", fmt, src, "--out", root / f"seq-{fmt}", "--actors", "A,B",
                                "--actors-from", root / "tiny", "--quiet")
        assert rc == 0, errs[fmt]
        seqs[fmt] = Sequence.open(root / f"seq-{fmt}")
    np.save(root / "init.npy", truth.gt.frame(0).poses)
    return root, truth, seqs, errs


@pytest.mark.slow
@pytest.mark.parametrize("fmt", FORMATS)
def test_imported_sequence_equals_the_capture(world, fmt):
    root, truth, seqs, errs = world
    seq = seqs[fmt]
    want = panoptic_rig(truth.rig) if fmt == "panoptic" else truth.rig
    assert seq.rig.allclose(want, atol=1e-9)
    assert (seq.n_frames, seq.fps, seq.has_ground_truth, seq.actor_names) == (4, truth.fps, False, ("A", "B"))
    assert seq.streams == ("images", "silhouettes") and seq.meta.generator is None
    for c in range(truth.n_cameras):
        for f in range(truth.n_frames):
            assert cv2.PSNR(seq.image(c, f), truth.image(c, f)) > 30
    np.testing.assert_array_equal(seq.actor("A").vertices, truth.actor("A").vertices)
    # 4 frames of people who hardly move: the median plate holds them, and the import says so
    assert "median plate holds the people" in errs[fmt]
    assert run_cli("inspect", seq.path, "--deep")[0] == 0


@pytest.mark.slow
@pytest.mark.parametrize("fmt", FORMATS)
def test_track_with_init_on_an_imported_sequence(world, fmt):
    """``mhhi track --init``: the frozen tracker holds the init poses on every frame; the overlay
    picture is written; ``mhhi score`` says there is no ground truth."""
    root, truth, seqs, _ = world
    run_dir = root / f"run-frozen-{fmt}"
    rc, err = run_cli("track", seqs[fmt].path, "--tracker", "frozen", "--init", root / "init.npy", "--out", run_dir)
    assert rc == 0, err
    run = Run.open(run_dir)
    np.testing.assert_array_equal(run.poses, np.broadcast_to(truth.gt.frame(0).poses, (4, 2, 39)))
    assert (run_dir / "overlays" / "last_frame.png").is_file()
    rc, err = run_cli("score", seqs[fmt].path, run_dir)
    assert rc == 2 and "the sequence has no ground truth to score against" in err, err


@pytest.mark.slow
def test_given_plates_silhouettes_and_liu2011(world):
    """With the synthetic empty plates as --background the silhouettes match the exact ones (after the
    video codec); liu2011 tracks two frames of the imported sequence from --init."""
    root, truth, _, _ = world
    rc, err = run_cli("import", "easymocap", root / "cap" / "easymocap", "--out", root / "seq-bg", "--actors", "A,B",
                      "--actors-from", root / "tiny", "--background", truth.path / "backgrounds", "--quiet")
    assert rc == 0 and "warning" not in err, err
    seq = Sequence.open(root / "seq-bg")
    iou = []
    for c in range(truth.n_cameras):
        np.testing.assert_array_equal(seq.background(c), truth.background(c))
        for f in range(truth.n_frames):
            a, b = seq.silhouette(c, f), truth.gt.silhouette(c, f)
            iou.append((a & b).sum() / (a | b).sum())
    assert min(iou) > 0.6, iou
    run_dir = root / "run-liu2011"
    rc, err = run_cli("track", seq.path, "--tracker", "liu2011", "--init", root / "init.npy", "--frames", "2",
                      "--out", run_dir)
    assert rc == 0, err
    run = Run.open(run_dir)
    assert run.poses.shape == (2, 2, 39) and np.isfinite(run.poses).all()
    assert (run_dir / "overlays" / "last_frame.png").is_file()


def test_up_axis_converted_to_z_up(tmp_path, small):
    """A calibration in a Y-up world with the floor at y = 0.5 comes back as the Z-up rig it was made from."""
    from mhhi.synth.rig_config import UP_AXES

    rig, frames = small
    A, floor = UP_AXES["y"], 0.5
    # X_suite = A X_file - floor e_z, so x_cam = R X_suite + t = (R A) X_file + t - floor R e_z
    y_up = Rig([Camera(c.name, c.K, c.dist, c.R @ A, c.t - floor * c.R[:, 2], c.width, c.height) for c in rig])
    src = make_capture(tmp_path / "e", "easymocap", y_up, frames, fps=20)
    rc, err = run_cli("import", "easymocap", src, "--out", tmp_path / "seq", "--up", "y", "--floor", floor,
                      "--no-silhouettes", "--quiet")
    assert rc == 0, err
    assert Sequence.open(tmp_path / "seq").rig.allclose(rig, atol=1e-9)
