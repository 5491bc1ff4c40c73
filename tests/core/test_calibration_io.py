"""Tests for mhhi.calibration_io: EasyMocap YAML, CMU Panoptic JSON, suite JSON, atomic writes."""
from __future__ import annotations

import builtins
import json
import os

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mhhi.atomic
import mhhi.calibration_io as cio
from mhhi.calibration_io import (
    PANOPTIC_TO_WORLD,
    CalibrationError,
    CalibrationFileNotFoundError,
    read_easymocap,
    read_json,
    read_panoptic,
    write_easymocap,
    write_json,
    write_panoptic,
)
from mhhi.camera import Camera
from mhhi.rig import Rig, rig_preset

DIST = (-0.21, 0.05, 0.0012, -0.0008, -0.004)


@pytest.fixture
def rig() -> Rig:
    """A rig with non-trivial rotations, translations, intrinsics and distortion."""
    rng = np.random.default_rng(2024)
    cams = []
    for i in range(5):
        fx = rng.uniform(400, 1400)
        K = np.array([[fx, 0, rng.uniform(300, 350)], [0, fx * 1.01, rng.uniform(230, 250)], [0, 0, 1]])
        cams.append(Camera(f"c{i:02d}", K, rng.normal(0, 0.05, 5), Rotation.random(random_state=rng).as_matrix(),
                           rng.uniform(-4, 4, 3), 640 + 16 * i, 480))
    return Rig(cams)


def _listing(folder) -> list[str]:
    return sorted(os.listdir(folder))


# --------------------------------------------------------------------------- EasyMocap


def test_easymocap_roundtrip(tmp_path, rig):
    intri, extri = write_easymocap(rig, tmp_path / "calib")
    assert intri.name == "intri.yml" and extri.name == "extri.yml"
    back = read_easymocap(tmp_path / "calib")
    assert back.names == rig.names
    assert back.allclose(rig, atol=1e-9)
    assert back == rig  # 17 significant digits: exact
    assert _listing(tmp_path / "calib") == ["extri.yml", "intri.yml"]
    preset = rig_preset("studio", distortion=DIST)
    write_easymocap(preset, tmp_path / "studio")
    assert read_easymocap(tmp_path / "studio") == preset


def test_easymocap_layout(tmp_path, rig):
    """The files carry exactly EasyMocap's keys, shapes and conventions."""
    write_easymocap(rig, tmp_path)
    fi = cv2.FileStorage(str(tmp_path / "intri.yml"), cv2.FILE_STORAGE_READ)
    fe = cv2.FileStorage(str(tmp_path / "extri.yml"), cv2.FILE_STORAGE_READ)
    for fs in (fi, fe):
        node = fs.getNode("names")
        assert node.isSeq() and [node.at(i).string() for i in range(node.size())] == rig.names
    for c in rig:
        n = c.name
        assert fi.getNode(f"K_{n}").mat().shape == (3, 3)
        assert fi.getNode(f"dist_{n}").mat().shape == (1, 5)
        assert int(fi.getNode(f"H_{n}").real()) == c.height and int(fi.getNode(f"W_{n}").real()) == c.width
        rvec, Rot, T = (fe.getNode(f"{k}_{n}").mat() for k in ("R", "Rot", "T"))
        assert rvec.shape == (3, 1) and Rot.shape == (3, 3) and T.shape == (3, 1)
        np.testing.assert_allclose(cv2.Rodrigues(rvec)[0], Rot, atol=1e-12)
        np.testing.assert_array_equal(Rot, c.R)
        np.testing.assert_array_equal(T.ravel(), c.t)
    fi.release()
    fe.release()


EASYMOCAP_INTRI = """%YAML:1.0
---
names:
   - "01"
   - "02"
K_01: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1000., 0., 511.5, 0., 1000., 383.5, 0., 0., 1. ]
dist_01: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.1, 0.01, 0., 0., 0. ]
K_02: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 900., 0., 511.5, 0., 900., 383.5, 0., 0., 1. ]
dist_02: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
"""

EASYMOCAP_EXTRI = """%YAML:1.0
---
names:
   - "01"
   - "02"
R_01: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0., 0. ]
Rot_01: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T_01: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.5, 0., 3. ]
R_02: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 1.5707963267948966, 0. ]
T_02: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0., 4. ]
"""


def _write_pair(folder, intri=EASYMOCAP_INTRI, extri=EASYMOCAP_EXTRI):
    folder.mkdir(parents=True, exist_ok=True)
    if intri is not None:
        (folder / "intri.yml").write_text(intri)
    if extri is not None:
        (folder / "extri.yml").write_text(extri)
    return folder


def test_easymocap_hand_written_files_need_image_size(tmp_path):
    folder = _write_pair(tmp_path)
    with pytest.raises(CalibrationError, match=r"intri\.yml.*no image size \(W_01/H_01\).*image_size=\(width, height\)"):
        read_easymocap(folder)
    rig = read_easymocap(folder, image_size=(1024, 768))
    assert rig.names == ["01", "02"]
    assert rig["01"].image_size == (1024, 768)
    np.testing.assert_allclose(rig["01"].dist, [-0.1, 0.01, 0, 0, 0])
    np.testing.assert_allclose(rig["01"].center, [-0.5, 0, -3])
    # camera 02 has no Rot_: taken from the Rodrigues vector (90 degrees about y)
    np.testing.assert_allclose(rig["02"].R, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-12)
    # the point (0.1, 0.2, 1) in camera 01 coordinates projects by hand: r^2 = 0.05,
    # radial = 1 - 0.1 * 0.05 + 0.01 * 0.0025 = 0.995025
    X = rig["01"].camera_to_world([0.1, 0.2, 1.0])
    np.testing.assert_allclose(rig["01"].project(X), [511.5 + 99.5025, 383.5 + 199.005], atol=1e-9)


def test_easymocap_image_size_conflict(tmp_path, rig):
    write_easymocap(rig.subset(["c00"]), tmp_path / "one")
    assert read_easymocap(tmp_path / "one", image_size=(640, 480))["c00"].image_size == (640, 480)
    write_easymocap(rig, tmp_path)
    with pytest.raises(CalibrationError, match=r"'c01' has image size 656x480.*image_size=\(640, 480\)"):
        read_easymocap(tmp_path, image_size=(640, 480))


def test_easymocap_missing_file_is_an_error_naming_it(tmp_path):
    folder = _write_pair(tmp_path, extri=None)
    with pytest.raises(CalibrationFileNotFoundError, match=r"extri\.yml does not exist") as info:
        read_easymocap(folder, image_size=(1024, 768))
    assert isinstance(info.value, FileNotFoundError) and isinstance(info.value, ValueError)
    with pytest.raises(CalibrationFileNotFoundError, match=r"intri\.yml does not exist"):
        read_easymocap(tmp_path / "nowhere")


def test_easymocap_matrix_of_wrong_shape_is_an_error_naming_the_key(tmp_path):
    bad = EASYMOCAP_INTRI.replace(
        "K_02: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 900., 0., 511.5, 0., 900., 383.5, 0., 0., 1. ]",
        "K_02: !!opencv-matrix\n   rows: 2\n   cols: 3\n   dt: d\n   data: [ 900., 0., 511.5, 0., 900., 383.5 ]",
    )
    assert bad != EASYMOCAP_INTRI
    folder = _write_pair(tmp_path, intri=bad)
    with pytest.raises(CalibrationError, match=r"intri\.yml: key 'K_02' has shape 2x3, expected 3x3"):
        read_easymocap(folder, image_size=(1024, 768))


def test_easymocap_name_without_keys(tmp_path):
    intri = EASYMOCAP_INTRI.replace('   - "02"\n', '   - "02"\n   - cam9\n', 1)
    folder = _write_pair(tmp_path / "a", intri=intri, extri=EASYMOCAP_EXTRI.replace('   - "02"\n', '   - "02"\n   - cam9\n', 1))
    with pytest.raises(CalibrationError, match=r"intri\.yml: missing key 'K_cam9'"):
        read_easymocap(folder, image_size=(1024, 768))
    # extrinsics missing for a camera
    extri = EASYMOCAP_EXTRI.split("R_02:")[0]
    folder = _write_pair(tmp_path / "b", extri=extri)
    with pytest.raises(CalibrationError, match=r"extri\.yml: missing key 'R_02'"):
        read_easymocap(folder, image_size=(1024, 768))
    # names that disagree between the two files
    folder = _write_pair(tmp_path / "c", extri=EASYMOCAP_EXTRI.replace('   - "02"\n', '   - "03"\n', 1))
    with pytest.raises(CalibrationError, match=r"extri\.yml: 'names'.*differ"):
        read_easymocap(folder, image_size=(1024, 768))
    # no names at all
    folder = _write_pair(tmp_path / "d", intri=EASYMOCAP_INTRI.replace("names:", "cameras:"))
    with pytest.raises(CalibrationError, match=r"intri\.yml: missing key 'names'"):
        read_easymocap(folder, image_size=(1024, 768))


def test_easymocap_bad_rotation_and_garbage(tmp_path):
    extri = EASYMOCAP_EXTRI.replace("data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]", "data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1.1 ]")
    folder = _write_pair(tmp_path / "a", extri=extri)
    with pytest.raises(CalibrationError, match=r"extri\.yml: Rot_01 and Rodrigues\(R_01\) disagree"):
        read_easymocap(folder, image_size=(1024, 768))
    folder = _write_pair(tmp_path / "b", intri="names: [ : garbage")
    with pytest.raises(CalibrationError, match=r"intri\.yml: not a readable OpenCV YAML file"):
        read_easymocap(folder, image_size=(1024, 768))


def test_easymocap_refuses_bad_names_before_writing(tmp_path, rig):
    write_easymocap(rig, tmp_path)
    before = {p: (tmp_path / p).read_bytes() for p in _listing(tmp_path)}
    bad = Rig([rig[0].renamed("cam 1")])
    with pytest.raises(ValueError, match=r"'cam 1'.*letters, digits"):
        write_easymocap(bad, tmp_path)
    assert {p: (tmp_path / p).read_bytes() for p in _listing(tmp_path)} == before


# --------------------------------------------------------------------------- Panoptic


def _panoptic_camera(name, type_, C_cm, R, K=None, dist=None, res=(1920, 1080)):
    R = np.asarray(R, dtype=float)
    t = -R @ np.asarray(C_cm, dtype=float)
    return {
        "name": name, "type": type_, "resolution": list(res), "panel": 0, "node": 0,
        "K": (K if K is not None else [[1400.0, 0, 959.5], [0, 1400.0, 539.5], [0, 0, 1]]),
        "distCoef": list(dist if dist is not None else [-0.2, 0.1, 0.0, 0.0, 0.0]),
        "R": R.tolist(), "t": [[v] for v in t],
    }


def test_panoptic_hand_written_minimal(tmp_path):
    # Panoptic frame: Y down, centimetres. The HD camera sits at (0, -200, 300) cm, i.e.
    # 2 m above the floor and 3 m along +Z_pan, looking back at the origin along -Z_pan
    # with its image "down" along +Y_pan (world down).
    R_hd = np.array([[-1.0, 0, 0], [0, 1, 0], [0, 0, -1]])
    data = {
        "calibDataSource": "160422_haggling1",
        "cameras": [
            _panoptic_camera("01_01", "vga", (100, -150, -300), np.eye(3), res=(640, 480)),
            _panoptic_camera("00_00", "hd", (0, -200, 300), R_hd),
        ],
    }
    path = tmp_path / "calibration_160422_haggling1.json"
    path.write_text(json.dumps(data))
    rig = read_panoptic(path)
    assert rig.names == ["00_00"]
    cam = rig["00_00"]
    np.testing.assert_allclose(cam.center, [0.0, 3.0, 2.0], atol=1e-12)
    assert cam.image_size == (1920, 1080)
    np.testing.assert_array_equal(cam.dist, [-0.2, 0.1, 0, 0, 0])
    # ours = A @ panoptic / 100, and projections agree with the raw Panoptic camera
    raw = read_panoptic(path, convert_world=False)["00_00"]
    np.testing.assert_allclose(raw.center, [0, -200, 300], atol=1e-9)
    X_pan = np.array([[10.0, -170.0, 20.0], [-30.0, -50.0, -40.0], [0.0, 0.0, 0.0]])  # cm, Y down
    X_ours = X_pan @ PANOPTIC_TO_WORLD.T / 100.0
    np.testing.assert_allclose(X_ours[0], [0.1, 0.2, 1.7])
    np.testing.assert_allclose(cam.project(X_ours), raw.project(X_pan), atol=1e-9)
    # the world up direction (-Y_pan, +Z ours) is image up in both
    assert cam.project([0, 0, 1.0])[1] < cam.project([0, 0, 0.0])[1]
    # type filter
    vga = read_panoptic(path, camera_type="vga")
    assert vga.names == ["01_01"] and vga["01_01"].image_size == (640, 480)
    assert len(read_panoptic(path, camera_type=None)) == 2
    with pytest.raises(CalibrationError, match=r"no cameras of type 'kinect-color'.*\['hd', 'vga'\]"):
        read_panoptic(path, camera_type="kinect-color")


def test_panoptic_roundtrip(tmp_path, rig):
    path = tmp_path / "calibration_x.json"
    write_panoptic(rig, path)
    back = read_panoptic(path)
    assert back.names == rig.names
    assert back.allclose(rig, atol=1e-9)
    for a, b in zip(back, rig):
        np.testing.assert_array_equal(a.R, b.R)  # the axis change is a signed permutation: exact
    data = json.loads(path.read_text())
    cam0 = data["cameras"][0]
    assert cam0["type"] == "hd" and cam0["resolution"] == [640, 480]
    assert np.shape(cam0["t"]) == (3, 1) and np.shape(cam0["K"]) == (3, 3) and len(cam0["distCoef"]) == 5
    # stored in Panoptic's frame: camera centre in centimetres, Y down
    C_pan = -np.array(cam0["R"]).T @ np.array(cam0["t"]).ravel()
    np.testing.assert_allclose(PANOPTIC_TO_WORLD @ C_pan / 100.0, rig[0].center, atol=1e-9)
    # raw mode round trips too, and vga type is kept
    write_panoptic(rig, path, camera_type="vga", convert_world=False)
    assert read_panoptic(path, camera_type="vga", convert_world=False) == rig


def test_panoptic_errors_name_the_file_and_the_key(tmp_path):
    p = tmp_path / "calibration_bad.json"
    p.write_text(json.dumps({"calibDataSource": "x", "cams": []}))
    with pytest.raises(CalibrationError, match=r"calibration_bad\.json.*key 'cameras'"):
        read_panoptic(p)
    p.write_text("{not json")
    with pytest.raises(CalibrationError, match=r"calibration_bad\.json: invalid JSON at line 1"):
        read_panoptic(p)
    cam = _panoptic_camera("00_03", "hd", (0, -200, 300), np.eye(3))
    cam["K"] = [[1, 0, 0], [0, 1, 0]]
    p.write_text(json.dumps({"cameras": [cam]}))
    with pytest.raises(CalibrationError, match=r"calibration_bad\.json: cameras\[0\] \(name '00_03'\) key 'K' has shape \(2, 3\), expected \(3, 3\)"):
        read_panoptic(p)
    cam = _panoptic_camera("00_04", "hd", (0, -200, 300), np.diag([1.0, 1.0, 1.2]))
    p.write_text(json.dumps({"cameras": [cam]}))
    with pytest.raises(CalibrationError, match=r"calibration_bad\.json: camera '00_04': R must be a rotation"):
        read_panoptic(p)
    cam = _panoptic_camera("00_05", "hd", (0, -200, 300), np.eye(3))
    del cam["distCoef"]
    p.write_text(json.dumps({"cameras": [cam]}))
    with pytest.raises(CalibrationError, match=r"cameras\[0\] \(name '00_05'\) is missing key 'distCoef'"):
        read_panoptic(p)
    with pytest.raises(CalibrationFileNotFoundError, match="missing.json does not exist"):
        read_panoptic(tmp_path / "missing.json")


# --------------------------------------------------------------------------- suite JSON


def test_suite_json_roundtrip(tmp_path, rig):
    path = tmp_path / "calibration.json"
    write_json(rig, path)
    data = json.loads(path.read_text())
    assert data["format"] == "mhhi-calibration" and data["version"] == 1
    assert len(data["cameras"]) == len(rig)
    assert read_json(path) == rig


def test_suite_json_errors_name_the_file_and_the_key(tmp_path, rig):
    path = tmp_path / "calibration.json"
    write_json(rig, path)
    data = json.loads(path.read_text())
    path.write_text(json.dumps({**data, "format": "other"}))
    with pytest.raises(CalibrationError, match=r"calibration\.json: 'format' is 'other', expected 'mhhi-calibration'"):
        read_json(path)
    path.write_text(json.dumps({**data, "version": 2}))
    with pytest.raises(CalibrationError, match=r"'version' is 2, expected 1"):
        read_json(path)
    bad = json.loads(json.dumps(data))
    del bad["cameras"][1]["K"]
    path.write_text(json.dumps(bad))
    with pytest.raises(CalibrationError, match=r"calibration\.json: cameras\[1\] \(name 'c01'\).*missing \['K'\]"):
        read_json(path)
    bad = json.loads(json.dumps(data))
    bad["cameras"][2]["R"] = [[1, 0, 0], [0, 1, 0], [0, 0, 2]]
    path.write_text(json.dumps(bad))
    with pytest.raises(CalibrationError, match=r"calibration\.json: cameras\[2\]: camera 'c02': R must be a rotation"):
        read_json(path)


# --------------------------------------------------------------------------- atomic writes


class _Boom(OSError):
    pass


def _failing_open(fail_on_call: int):
    """An ``open`` that, on its n-th call (1-based), writes half the data and then raises."""
    calls = {"n": 0}

    def fake_open(file, mode="r", *args, **kwargs):
        f = builtins.open(file, mode, *args, **kwargs)
        calls["n"] += 1
        if calls["n"] != fail_on_call or "r" in mode:
            return f
        real_write = f.write

        def write(data):
            real_write(data[: len(data) // 2])
            f.flush()
            raise _Boom("disk full (simulated)")

        f.write = write
        return f

    return fake_open


@pytest.mark.parametrize("writer", [write_json, write_panoptic], ids=["json", "panoptic"])
def test_json_writes_are_atomic(tmp_path, rig, monkeypatch, writer):
    path = tmp_path / "calib.json"
    path.write_text("old content\n")
    monkeypatch.setattr(mhhi.atomic, "open", _failing_open(1), raising=False)
    with pytest.raises(_Boom):
        writer(rig, path)
    assert path.read_text() == "old content\n"
    assert _listing(tmp_path) == ["calib.json"]
    monkeypatch.undo()
    # a failing rename also leaves the old file and no temporary
    monkeypatch.setattr(mhhi.atomic.os, "replace", lambda *a, **k: (_ for _ in ()).throw(_Boom("rename failed")))
    with pytest.raises(_Boom):
        writer(rig, path)
    monkeypatch.undo()
    assert path.read_text() == "old content\n"
    assert _listing(tmp_path) == ["calib.json"]
    # and without faults it is replaced
    writer(rig, path)
    assert _listing(tmp_path) == ["calib.json"]
    assert (read_json(path) if writer is write_json else read_panoptic(path)).allclose(rig)


@pytest.mark.parametrize("fail_on", [1, 2], ids=["intri", "extri"])
def test_easymocap_writes_are_atomic(tmp_path, rig, monkeypatch, fail_on):
    old = rig_preset("tiny")
    write_easymocap(old, tmp_path)
    before = {p: (tmp_path / p).read_bytes() for p in _listing(tmp_path)}
    monkeypatch.setattr(cio, "open", _failing_open(fail_on), raising=False)
    with pytest.raises(_Boom):
        write_easymocap(rig, tmp_path)
    monkeypatch.undo()
    assert {p: (tmp_path / p).read_bytes() for p in _listing(tmp_path)} == before
    assert read_easymocap(tmp_path) == old
    write_easymocap(rig, tmp_path)
    assert read_easymocap(tmp_path) == rig
    assert _listing(tmp_path) == ["extri.yml", "intri.yml"]


# --------------------------------------------------------------------------- Pose2Sim TOML and read_rig

POSE2SIM_SNIPPET = """
[cam_01]
name = "M11139"
size = [ 480.0, 640.0]
matrix = [ [ 1000.0, 0.0, 239.5], [ 0.0, 1100.0, 321.25], [ 0.0, 0.0, 1.0]]
distortions = [ -0.1, 0.02, 0.001, -0.002]
rotation = [ 0.0, 0.0, 1.5707963267948966]
translation = [ 0.1, -0.2, 3.0]
fisheye = false

[metadata]
adjusted = false
error = 0.0
"""


def test_pose2sim_round_trip_is_exact(rig, tmp_path):
    p = cio.write_pose2sim(rig, tmp_path / "Calib.toml")
    back = cio.read_pose2sim(p)
    assert back.names == rig.names
    for a, b in zip(back, rig):
        assert (a.width, a.height) == (b.width, b.height)
        assert np.array_equal(a.K, b.K) and np.array_equal(a.dist, b.dist) and np.array_equal(a.t, b.t)
        assert np.allclose(a.R, b.R, rtol=0, atol=1e-14)  # Rodrigues round trip
    assert cio.read_rig(p).allclose(rig, atol=1e-14)
    # k3 = 0 is written as Pose2Sim's 4 coefficients and read back as 0
    flat = Rig([Camera("a", rig[0].K, [0.1, -0.02, 0.001, 0.002, 0.0], rig[0].R, rig[0].t, 48, 64)])
    text = cio.pose2sim_toml(flat)
    assert "distortions = [ 0.1, -0.02, 0.001, 0.002]" in text and "fisheye = false" in text and "[metadata]" in text
    cio.write_pose2sim(flat, tmp_path / "flat.toml")
    assert cio.read_pose2sim(tmp_path / "flat.toml")[0].dist.tolist() == [0.1, -0.02, 0.001, 0.002, 0.0]


def test_pose2sim_hand_written_snippet(tmp_path):
    p = tmp_path / "Calib.toml"
    p.write_text(POSE2SIM_SNIPPET)
    (cam,) = cio.read_pose2sim(p)
    assert (cam.name, cam.width, cam.height) == ("M11139", 480, 640)
    assert cam.K.tolist() == [[1000.0, 0.0, 239.5], [0.0, 1100.0, 321.25], [0.0, 0.0, 1.0]]
    assert cam.dist.tolist() == [-0.1, 0.02, 0.001, -0.002, 0.0]
    # Rodrigues (0, 0, pi/2): a quarter turn about z
    assert np.allclose(cam.R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert cam.t.tolist() == [0.1, -0.2, 3.0]
    # projection agrees with OpenCV given the file's numbers
    X = np.random.default_rng(3).uniform(-0.5, 0.5, (50, 3))
    ref = cv2.projectPoints(X, np.array([0.0, 0.0, np.pi / 2]), np.array([0.1, -0.2, 3.0]),
                            np.array([[1000.0, 0, 239.5], [0, 1100.0, 321.25], [0, 0, 1]]),
                            np.array([-0.1, 0.02, 0.001, -0.002]))[0].reshape(-1, 2)
    assert np.allclose(cam.project(X), ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("edit, match", [
    (lambda s: s.replace("fisheye = false", "fisheye = true"), r"\[cam_01\].*fisheye"),
    (lambda s: s.replace('name = "M11139"\n', ""), r"\[cam_01\].*'name'"),
    (lambda s: s.replace("distortions = [ -0.1, 0.02, 0.001, -0.002]", "distortions = [ -0.1]"), r"\[cam_01\].*'distortions'"),
    (lambda s: s.replace("translation", "translatio"), r"\[cam_01\].*'translation'"),
    (lambda s: s.replace("size = [ 480.0, 640.0]", "size = [ 480.5, 640.0]"), r"\[cam_01\].*'size'"),
    (lambda s: s.replace("[ 0.0, 0.0, 1.0]]", "[ 0.0, 0.5, 1.0]]"), r"\[cam_01\].*M11139.*K"),
    (lambda s: s.replace("[cam_01]", "[cam_01"), "not a readable TOML"),
    (lambda s: s.split("[cam_01]")[0] + "[metadata]\n", "no camera tables"),
])
def test_pose2sim_errors_name_file_and_key(tmp_path, edit, match):
    p = tmp_path / "Calib.toml"
    p.write_text(edit(POSE2SIM_SNIPPET))
    with pytest.raises(CalibrationError, match=match) as e:
        cio.read_pose2sim(p)
    assert str(p) in str(e.value)


def test_read_rig_tells_formats_apart(rig, tmp_path):
    write_easymocap(rig, tmp_path / "emc")
    write_json(rig, tmp_path / "mine.json")
    write_panoptic(rig, tmp_path / "pan.json")
    cio.write_pose2sim(rig, tmp_path / "p2s.toml")
    assert cio.read_rig(tmp_path / "emc") == read_easymocap(tmp_path / "emc")
    assert cio.read_rig(tmp_path / "emc" / "intri.yml") == read_easymocap(tmp_path / "emc")
    assert cio.read_rig(tmp_path / "mine.json") == rig
    assert cio.read_rig(tmp_path / "pan.json") == read_panoptic(tmp_path / "pan.json")
    assert cio.read_rig(tmp_path / "p2s.toml").allclose(rig, atol=1e-14)
    (tmp_path / "empty").mkdir()
    (tmp_path / "other.json").write_text('{"cameras": [{"f": 1}]}')
    (tmp_path / "c.txt").write_text("x")
    for bad, match in [("empty", "folder without intri.yml"), ("other.json", "neither an mhhi-calibration"),
                       ("c.txt", "unknown calibration file type '.txt'"), ("nope.toml", "does not exist")]:
        with pytest.raises(CalibrationError, match=match) as e:
            cio.read_rig(tmp_path / bad)
        assert bad in str(e.value)
