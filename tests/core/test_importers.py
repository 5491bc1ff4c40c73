"""``mhhi.importers``: real captures (EasyMocap, Pose2Sim, Panoptic folders) to sequences, on small fake
captures made here: two 96x72 cameras filming a textured wall with a red square that moves 14 px a
frame (so every pixel shows the wall in all frames but at most one, and each frame is recognisable)."""
from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

from conftest import make_capsule_actor
from mhhi.calibration_io import read_easymocap, write_easymocap, write_panoptic, write_pose2sim
from mhhi.camera import Camera
from mhhi.importers import (CaptureImportError, find_actor_folders, find_capture, frame_range, import_capture,
                            match_sources, median_plate, name_key, sequence_name)
from mhhi.rig import Rig, rig_preset
from mhhi.sequence import Sequence

N = 6
FPS = 25.0
SQ = 10  # side of the square, pixels


def wall(c: int, h: int = 72, w: int = 96) -> np.ndarray:
    """Camera ``c``'s background: seeded smooth texture, RGB uint8."""
    rng = np.random.default_rng([7, c])
    noise = rng.integers(40, 200, (h, w, 3)).astype(np.float32)
    return np.clip(cv2.GaussianBlur(noise, (0, 0), 2.0) * 1.0, 0, 255).astype(np.uint8)


def square(i: int, h: int = 72, w: int = 96) -> np.ndarray:
    m = np.zeros((h, w), bool)
    x = 5 + 14 * i
    m[30:30 + SQ, x:x + SQ] = True
    return m


def frame(c: int, i: int) -> np.ndarray:
    img = wall(c).copy()
    img[square(i)] = (250, 30 + 100 * c, 30)
    return img


def write_video(path, frames, fps=FPS):
    h, w = frames[0].shape[:2]
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    assert vw.isOpened()
    for f in frames:
        vw.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    vw.release()


def write_images(folder, frames, ext="png"):
    folder.mkdir(parents=True, exist_ok=True)
    for i, f in enumerate(frames):
        cv2.imwrite(str(folder / f"{i:06d}.{ext}"), cv2.cvtColor(f, cv2.COLOR_RGB2BGR))


@pytest.fixture
def rig():
    return rig_preset("tiny", n_cameras=2)


def easymocap(root, rig, kind="video", counts=None):
    """An EasyMocap capture folder: calibration + ``videos/<cam>.mp4`` or ``images/<cam>/`` (png/jpg)."""
    root.mkdir(parents=True, exist_ok=True)
    write_easymocap(rig, root)
    for c, cam in enumerate(rig.names):
        frames = [frame(c, i) for i in range((counts or {}).get(cam, N))]
        if kind == "video":
            (root / "videos").mkdir(exist_ok=True)
            write_video(root / "videos" / f"{cam}.mp4", frames)
        else:
            write_images(root / "images" / cam, frames, kind)
    return root


def psnr(a, b):
    return cv2.PSNR(np.ascontiguousarray(a), np.ascontiguousarray(b))


def diff_segment(image, plate):
    return np.abs(image.astype(int) - plate.astype(int)).max(axis=2) > 40


# --------------------------------------------------------------------------- matching and ranges


def test_name_key_matches_the_usual_spellings():
    assert name_key("cam_01") == name_key("cam01") == name_key("vid_cam1") == name_key("CAM-1") == ("cam", "1")
    assert name_key("hd_00_03") == name_key("00_03") == ("0", "3")
    assert name_key("cam1") != name_key("cam11")
    assert name_key("hd") == ("hd",)  # a prefix alone is the name


def test_match_sources_by_name_and_its_errors(tmp_path):
    src = {"cam_00": tmp_path / "cam_00.mp4", "cam01": tmp_path / "cam01.mp4", "extra": tmp_path / "extra.mp4"}
    got, rest = match_sources(["cam00", "cam01"], src, "V")
    assert got == {"cam00": src["cam_00"], "cam01": src["cam01"]} and rest == ["extra"]
    with pytest.raises(CaptureImportError, match=r"camera\(s\) \['cam02'\].*unmatched sources there: \['cam01', 'cam_00', 'extra'\]"):
        match_sources(["cam02"], src, "V")
    with pytest.raises(CaptureImportError, match="ambiguous.*'c1' matches \\['c01', 'c_1'\\]"):
        match_sources(["c1"], {"c01": tmp_path, "c_1": tmp_path}, "V")
    # an exact name wins over keys that also match
    assert match_sources(["c1"], {"c1": tmp_path / "a", "c01": tmp_path / "b"}, "V")[0] == {"c1": tmp_path / "a"}


def test_frame_range_hand_computed():
    assert frame_range({"a": 10, "b": 10}) == list(range(10))
    assert frame_range({"a": 10, "b": 10}, first=1, step=3) == [1, 4, 7]  # frame 10 does not exist
    assert frame_range({"a": 10, "b": 11}, first=1, step=3, frames=3) == [1, 4, 7]
    with pytest.raises(CaptureImportError, match=r"camera\(s\) \['a'\] have fewer frames.*a 10, b 11.*at most 3"):
        frame_range({"a": 10, "b": 11}, first=1, step=3)  # b has frame 10, a has not
    with pytest.raises(CaptureImportError, match=r"camera\(s\) \['a'\] have too few frames for 4.*frame 10"):
        frame_range({"a": 10, "b": 11}, first=1, step=3, frames=4)
    with pytest.raises(CaptureImportError, match="--first 10 is beyond the end"):
        frame_range({"a": 10}, first=10)
    for kw, opt in (({"step": 0}, "--step"), ({"first": -1}, "--first"), ({"frames": 0}, "--frames")):
        with pytest.raises(CaptureImportError, match=opt):
            frame_range({"a": 10}, **kw)


def test_median_plate_hand_computed():
    imgs = np.zeros((4, 2, 3, 3), np.uint8)
    imgs[:, 0, 0, 0] = [0, 10, 200, 7]      # even count: mean of the middle two, 7 and 10 -> 8.5 -> 8 (round half to even)
    imgs[:3, 1, 2, 1] = [255, 3, 3]
    imgs[3, 1, 2, 1] = 3
    plate = median_plate(imgs, rows=1)
    assert plate.dtype == np.uint8 and plate.shape == (2, 3, 3)
    assert plate[0, 0, 0] == 8 and plate[1, 2, 1] == 3 and plate.sum() == 11
    with pytest.raises(ValueError):
        median_plate(np.zeros((2, 3, 3), np.uint8))


def test_sequence_name_from_the_folder(tmp_path):
    assert sequence_name(tmp_path / "my capture#1") == "my_capture_1"
    assert sequence_name(tmp_path / ".-x") == "x"


# --------------------------------------------------------------------------- imports


def test_png_image_folders_lossless_with_median_plates(tmp_path, rig):
    """PNG in, PNG out: the imported frames are the source frames first + step * k exactly; the
    median plate is the wall exactly (the square covers a pixel in at most one frame); the
    silhouettes are the squares; fps = --fps / step."""
    src = easymocap(tmp_path / "cap", rig, kind="png")
    cap = find_capture("easymocap", src)
    assert cap.rig.allclose(rig) and [s.kind for s in cap.sources.values()] == ["images", "images"]
    res = import_capture(cap, tmp_path / "seq", first=1, step=2, png=True, fps=30.0, segment=diff_segment,
                         progress=False)
    assert res.source_frames == [1, 3, 5] and res.plates == "median" and res.report.ok
    seq = Sequence.open(tmp_path / "seq")
    assert (seq.n_frames, seq.fps, seq.has_ground_truth, seq.meta.image_ext) == (3, 15.0, False, "png")
    assert seq.streams == ("images", "silhouettes") and seq.meta.generator is None and seq.has_backgrounds
    assert seq.rig.allclose(rig, atol=1e-12)
    for c, cam in enumerate(rig.names):
        np.testing.assert_array_equal(seq.background(cam), wall(c))
        for k, i in enumerate([1, 3, 5]):
            np.testing.assert_array_equal(seq.image(cam, k), frame(c, i))
            np.testing.assert_array_equal(seq.silhouette(cam, k), square(i))
    assert res.warnings == []


def test_videos_frames_rate_and_range(tmp_path, rig):
    """mp4v videos: fps from the container, divided by --step; each imported frame is closest to
    its own source frame (PSNR > 30 dB after the codec and JPEG)."""
    cap = find_capture("easymocap", easymocap(tmp_path / "cap", rig))
    assert [s.kind for s in cap.sources.values()] == ["video", "video"]
    res = import_capture(cap, tmp_path / "seq", first=1, frames=2, step=2, progress=False)
    seq = Sequence.open(tmp_path / "seq")
    assert res.source_frames == [1, 3] and seq.n_frames == 2 and seq.fps == FPS / 2 and seq.meta.image_ext == "jpg"
    assert seq.streams == ("images",) and not seq.has_backgrounds
    for c, cam in enumerate(rig.names):
        for k, i in enumerate(res.source_frames):
            scores = [psnr(seq.image(cam, k), frame(c, j)) for j in range(N)]
            assert scores[i] > 30 and int(np.argmax(scores)) == i, scores


def test_jpeg_frames_are_copied_byte_for_byte(tmp_path, rig):
    src = easymocap(tmp_path / "cap", rig, kind="jpg")
    import_capture(find_capture("easymocap", src), tmp_path / "seq", fps=10, progress=False)
    for cam in rig.names:
        for i in range(N):
            assert (tmp_path / "seq/images" / cam / f"{i:06d}.jpg").read_bytes() == \
                (src / "images" / cam / f"{i:06d}.jpg").read_bytes()


def test_given_plates_and_actors(tmp_path, rig, skeleton):
    src = easymocap(tmp_path / "cap", rig, kind="png")
    plates = tmp_path / "plates"
    write_images(plates, [wall(c) for c in range(2)])  # 000000.png, 000001.png: not the camera names
    with pytest.raises(CaptureImportError, match=r"--background: .*no plate for calibrated camera\(s\) \['cam00', 'cam01'\]"):
        import_capture(find_capture("easymocap", src), tmp_path / "x", fps=10, segment=diff_segment,
                       background=plates, progress=False)
    for c, cam in enumerate(rig.names):
        (plates / f"{c:06d}.png").rename(plates / f"{cam}.png")
    actors = tmp_path / "actors"
    for n in ("B", "A"):
        make_capsule_actor(skeleton, n).save(actors / n)
    res = import_capture(find_capture("easymocap", src), tmp_path / "seq", fps=10, png=True, segment=diff_segment,
                         background=plates, actors_from=actors, progress=False)
    seq = Sequence.open(tmp_path / "seq")
    assert res.plates == "given" and seq.actor_names == ("A", "B")  # sorted without --actors
    np.testing.assert_array_equal(seq.actor("B").vertices, make_capsule_actor(skeleton, "B").vertices)
    for c, cam in enumerate(rig.names):
        np.testing.assert_array_equal(seq.background(cam), wall(c))
        assert all(np.array_equal(seq.silhouette(cam, i), square(i)) for i in range(N))
    # a sequence as --actors-from gives its actor order; a missing actor is named
    assert find_actor_folders(None, tmp_path / "seq")[0] == ("A", "B")
    assert find_actor_folders(["B"], tmp_path / "seq")[1] == {"B": tmp_path / "seq/actors/B"}
    with pytest.raises(CaptureImportError, match=r"no actor folder \['C'\]"):
        find_actor_folders(["A", "C"], actors)


def test_rerun_resumes_and_other_options_are_refused(tmp_path, rig):
    src = easymocap(tmp_path / "cap", rig, kind="png")
    import_capture(find_capture("easymocap", src), tmp_path / "seq", fps=10, segment=diff_segment, progress=False)
    f = tmp_path / "seq/images/cam01/000003.jpg"
    stamp = f.stat().st_mtime_ns
    f2 = tmp_path / "seq/silhouettes/cam00/000002.png"
    f2.unlink()
    import_capture(find_capture("easymocap", src), tmp_path / "seq", fps=10, segment=diff_segment, progress=False)
    assert f.stat().st_mtime_ns == stamp and f2.is_file()
    with pytest.raises(CaptureImportError, match="fps: 10.0 -> 5.0.*--overwrite"):
        import_capture(find_capture("easymocap", src), tmp_path / "seq", fps=10, step=2, progress=False)
    res = import_capture(find_capture("easymocap", src), tmp_path / "seq", fps=10, step=2, overwrite=True, progress=False)
    assert Sequence.open(res.path).n_frames == 3


def test_short_camera_is_named(tmp_path, rig):
    cap = find_capture("easymocap", easymocap(tmp_path / "cap", rig, counts={"cam01": 4}))
    with pytest.raises(CaptureImportError, match=r"camera\(s\) \['cam01'\] have fewer frames.*cam00 6, cam01 4"):
        import_capture(cap, tmp_path / "a", progress=False)
    with pytest.raises(CaptureImportError, match=r"camera\(s\) \['cam01'\] have too few frames for 5"):
        import_capture(cap, tmp_path / "b", frames=5, progress=False)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()  # refused before writing
    assert Sequence.open(import_capture(cap, tmp_path / "c", frames=4, progress=False).path).n_frames == 4


def test_camera_without_video_extra_video_and_size(tmp_path, rig):
    src = easymocap(tmp_path / "cap", rig)
    (src / "videos/cam01.mp4").rename(src / "videos/side.mp4")
    with pytest.raises(CaptureImportError, match=r"no video or image folder for calibrated camera\(s\) \['cam01'\]; "
                                                 r"unmatched sources there: \['side'\]"):
        find_capture("easymocap", src)
    shutil.copy(src / "videos/side.mp4", src / "videos/cam01.mp4")
    cap = find_capture("easymocap", src)
    assert "side" in cap.warnings[0] and cap.cameras == ["cam00", "cam01"]
    assert find_capture("easymocap", src, cameras=["cam01"]).warnings == []  # a subset: others are expected
    big = Rig([Camera(c.name, c.K, c.dist, c.R, c.t, 2 * c.width, 2 * c.height) for c in rig])
    write_easymocap(big, src)
    with pytest.raises(CaptureImportError, match=r"camera 'cam00': .*cam00.mp4 has 96x72 frames but the calibration .* says 192x144"):
        find_capture("easymocap", src)


def test_cameras_subset_in_order(tmp_path):
    rig = rig_preset("tiny", n_cameras=3)
    src = easymocap(tmp_path / "cap", rig, kind="png")
    cap = find_capture("easymocap", src, cameras=["cam02", "cam00"])
    assert cap.cameras == ["cam02", "cam00"] and cap.rig.allclose(rig.subset(["cam02", "cam00"]))
    with pytest.raises(CaptureImportError, match=r"--cameras: \['cam9'\] not in the calibration"):
        find_capture("easymocap", src, cameras=["cam00", "cam9"])


def test_easymocap_without_image_sizes_takes_them_from_the_frames(tmp_path, rig):
    src = easymocap(tmp_path / "cap", rig, kind="png")
    intri = src / "intri.yml"
    intri.write_text("\n".join(line for line in intri.read_text().splitlines() if not line.startswith(("H_", "W_"))) + "\n")
    with pytest.raises(Exception, match="no image size"):
        read_easymocap(src)
    assert read_easymocap(src, image_size=lambda name: (96, 72)).allclose(rig)
    assert find_capture("easymocap", src).rig.allclose(rig)


def test_missing_calibration_is_named(tmp_path, rig):
    e = easymocap(tmp_path / "e", rig)
    (e / "extri.yml").unlink()
    with pytest.raises(CaptureImportError, match=f"{e}: missing EasyMocap calibration intri.yml \\+ extri.yml"):
        find_capture("easymocap", e)
    (tmp_path / "p/videos").mkdir(parents=True)
    with pytest.raises(CaptureImportError, match=r"no Pose2Sim calibration Calib\*.toml in .*p/calibration"):
        find_capture("pose2sim", tmp_path / "p")
    (tmp_path / "q/hdVideos").mkdir(parents=True)
    with pytest.raises(CaptureImportError, match=r"q: no Panoptic calibration_<seq>.json"):
        find_capture("panoptic", tmp_path / "q")
    with pytest.raises(CaptureImportError, match="capture folder does not exist"):
        find_capture("panoptic", tmp_path / "nope")
    with pytest.raises(CaptureImportError, match="unknown capture format 'vicon'"):
        find_capture("vicon", tmp_path)


def test_pose2sim_layouts(tmp_path, rig):
    """Pose2Sim >= 0.4 (calibration/Calib_board.toml, videos/cam_00.mp4), the older one (calib-2d/,
    raw-2d/vid_cam0.mp4) and a batch session (the calibration in the parent folder)."""
    frames = {c: [frame(c, i) for i in range(N)] for c in range(2)}
    new = tmp_path / "new"
    (new / "calibration").mkdir(parents=True)
    write_pose2sim(rig, new / "calibration/Calib_board.toml")
    (new / "videos").mkdir()
    for c in range(2):
        write_video(new / f"videos/cam_{c:02d}.mp4", frames[c])
    cap = find_capture("pose2sim", new)
    assert cap.calibration.name == "Calib_board.toml" and cap.rig.allclose(rig, atol=1e-12)
    assert [s.path.name for s in cap.sources.values()] == ["cam_00.mp4", "cam_01.mp4"]
    old = tmp_path / "old"
    (old / "calib-2d").mkdir(parents=True)
    write_pose2sim(rig, old / "calib-2d/Calib.toml")
    (old / "raw-2d").mkdir()
    for c in range(2):
        write_video(old / f"raw-2d/vid_cam{c}.mp4", frames[c])
    assert [s.path.name for s in find_capture("pose2sim", old).sources.values()] == ["vid_cam0.mp4", "vid_cam1.mp4"]
    batch = tmp_path / "session"
    (batch / "calibration").mkdir(parents=True)
    write_pose2sim(rig, batch / "calibration/Calib_scene.toml")
    shutil.copytree(new / "videos", batch / "trial1/videos")
    assert find_capture("pose2sim", batch / "trial1").calibration == batch / "calibration/Calib_scene.toml"
    write_pose2sim(rig, new / "calibration/Calib_scene.toml")
    with pytest.raises(CaptureImportError, match=r"several Calib\*.toml files \['Calib_board.toml', 'Calib_scene.toml'\]"):
        find_capture("pose2sim", new)
    assert find_capture("pose2sim", new, calibration=new / "calibration/Calib_scene.toml").rig.allclose(rig, atol=1e-12)


def test_panoptic_layout(tmp_path, rig):
    """calibration_<seq>.json (centimetres, Y down in the file) + hdVideos/hd_00_XX.mp4: the rig comes
    back in metres, Z up, cameras named as in the file."""
    pan = Rig([Camera(f"00_{i:02d}", c.K, c.dist, c.R, c.t, c.width, c.height) for i, c in enumerate(rig)])
    src = tmp_path / "171204_pose1"
    (src / "hdVideos").mkdir(parents=True)
    write_panoptic(pan, src / "calibration_171204_pose1.json")
    for c in range(2):
        write_video(src / f"hdVideos/hd_00_{c:02d}.mp4", [frame(c, i) for i in range(N)])
    cap = find_capture("panoptic", src)
    assert cap.cameras == ["00_00", "00_01"] and cap.rig.allclose(pan, atol=1e-12)
    res = import_capture(cap, tmp_path / "seq", frames=3, progress=False)
    assert res.meta.cameras == ("00_00", "00_01") and res.meta.fps == FPS
