"""BVH files (mhhi.synth.bvh_io): reading, writing, malformed input named by file and line,
the file's own forward kinematics against a hand-written chain, Euler angles, the CMU fixture."""
import numpy as np
import pytest

from mhhi.synth.bvh_io import BvhError, euler_from_matrix, parse_bvh, read_bvh, write_bvh

CMU_FIXTURE = "mocap/cmu_19_01.bvh"


# ----------------------------------------------------------------------------- hand-made BVH

SMALL = """HIERARCHY
ROOT Hips
{
  OFFSET 1.0 2.0 3.0
  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
  JOINT Spine
  {
    OFFSET 0.0 10.0 0.0
    CHANNELS 3 Xrotation Zrotation Yrotation
    JOINT Head
    {
      OFFSET 0.0 8.0 1.0
      CHANNELS 3 Zrotation Yrotation Xrotation
      End Site
      {
        OFFSET 0.0 5.0 0.0
      }
    }
    JOINT LArm
    {
      OFFSET 4.0 6.0 0.0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LForeArm
      {
        OFFSET 7.0 0.0 0.0
        CHANNELS 1 Zrotation
        End Site
        {
          OFFSET 6.0 0.0 0.0
        }
      }
    }
  }
  JOINT LUpLeg
  {
    OFFSET 3.0 -2.0 0.0
    CHANNELS 3 XROTATION yrotation Zrotation
    JOINT LLeg
    {
      OFFSET 0.0 -12.0 0.0
      CHANNELS 1 Xrotation
      End Site
      {
        OFFSET 0.0 -11.0 2.0
      }
    }
  }
}
MOTION
"""


def _small_text(newline="\n"):
    head, motion = SMALL.split("MOTION\n")
    rows = [
        [0.0] * 20,
        [5.0, 90.0, -2.0, 30, -20, 10, 15, -40, 25, 5, 10, -15, -30, 20, 45, 60, 10, -25, 35, -50],
        [-3.5, 91.5, 4.0, -120, 45, -60, 80, 10, -5, -35, 25, 60, 90, -45, 10, -100, -40, 60, -20, 80],
    ]
    text = head + "MOTION\nFrames: 3\nFrame Time: 0.04\n" + "\n".join(" ".join(str(v) for v in r) for r in rows) + "\n"
    return text.replace("\n", newline), np.array(rows, dtype=float)


def _R(axis, deg):
    a = np.deg2rad(deg)
    c, s = np.cos(a), np.sin(a)
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _hand_fk(row):
    """World positions of the SMALL hierarchy, written out joint by joint."""
    tx, ty, tz, hy, hx, hz, sx, sz, sy, dz, dy, dx, az, ax, ay, fz, ux, uy, uz, lx = row
    R_hips = _R("Y", hy) @ _R("X", hx) @ _R("Z", hz)
    p_hips = np.array([1.0, 2.0, 3.0]) + [tx, ty, tz]
    R_spine = R_hips @ _R("X", sx) @ _R("Z", sz) @ _R("Y", sy)
    p_spine = p_hips + R_hips @ [0, 10, 0]
    R_head = R_spine @ _R("Z", dz) @ _R("Y", dy) @ _R("X", dx)
    p_head = p_spine + R_spine @ [0, 8, 1]
    head_end = p_head + R_head @ [0, 5, 0]
    R_arm = R_spine @ _R("Z", az) @ _R("X", ax) @ _R("Y", ay)
    p_arm = p_spine + R_spine @ [4, 6, 0]
    R_fore = R_arm @ _R("Z", fz)
    p_fore = p_arm + R_arm @ [7, 0, 0]
    hand_end = p_fore + R_fore @ [6, 0, 0]
    R_up = R_hips @ _R("X", ux) @ _R("Y", uy) @ _R("Z", uz)
    p_up = p_hips + R_hips @ [3, -2, 0]
    R_leg = R_up @ _R("X", lx)
    p_leg = p_up + R_up @ [0, -12, 0]
    foot_end = p_leg + R_leg @ [0, -11, 2]
    joints = np.array([p_hips, p_spine, p_head, p_arm, p_fore, p_up, p_leg])
    ends = np.array([head_end, hand_end, foot_end])
    return joints, ends


def test_read_small_hierarchy(tmp_path):
    text, rows = _small_text()
    f = tmp_path / "small.bvh"
    f.write_text(text)
    m = read_bvh(f)
    assert m.names == ["Hips", "Spine", "Head", "LArm", "LForeArm", "LUpLeg", "LLeg"]
    assert m.parents == [-1, 0, 1, 1, 3, 0, 5]
    np.testing.assert_allclose(m.offsets[3], [4, 6, 0])
    np.testing.assert_allclose(m.offsets[0], [1, 2, 3])
    assert m.channels[0] == ("Xposition", "Yposition", "Zposition", "Yrotation", "Xrotation", "Zrotation")
    assert m.channels[5] == ("Xrotation", "Yrotation", "Zrotation")  # case-insensitive names
    assert m.channels[6] == ("Xrotation",)
    assert m.end_site_names == ["Head_End", "LForeArm_End", "LLeg_End"]
    assert m.n_frames == 3 and m.n_channels == 20
    assert m.frame_time == pytest.approx(0.04) and m.fps == pytest.approx(25.0)
    np.testing.assert_allclose(m.motion, rows)
    np.testing.assert_allclose(m.channel("LArm", "Xrotation"), rows[:, 13])

    for scale in (1.0, 0.01):
        pos = m.global_positions(scale)
        ends = m.global_end_sites(scale)
        assert pos.shape == (3, 7, 3) and ends.shape == (3, 3, 3)
        for t in range(3):
            hj, he = _hand_fk(rows[t])
            np.testing.assert_allclose(pos[t], hj * scale, atol=1e-9)
            np.testing.assert_allclose(ends[t], he * scale, atol=1e-9)
    # zero pose: offsets add up
    np.testing.assert_allclose(m.global_positions()[0, 2], [1, 20, 4])


def test_crlf_and_lf_agree(tmp_path):
    lf, _ = _small_text("\n")
    crlf, _ = _small_text("\r\n")
    (tmp_path / "lf.bvh").write_bytes(lf.encode())
    (tmp_path / "crlf.bvh").write_bytes(crlf.encode())
    a, b = read_bvh(tmp_path / "lf.bvh"), read_bvh(tmp_path / "crlf.bvh")
    assert a.names == b.names and a.channels == b.channels
    np.testing.assert_array_equal(a.motion, b.motion)
    np.testing.assert_array_equal(a.global_positions(), b.global_positions())


def test_write_read_round_trip(tmp_path):
    text, _ = _small_text()
    m = parse_bvh(text)
    for nl in ("\n", "\r\n"):
        write_bvh(tmp_path / "out.bvh", m, newline=nl)
        m2 = read_bvh(tmp_path / "out.bvh")
        assert m2.names == m.names and m2.parents == m.parents and m2.channels == m.channels
        np.testing.assert_allclose(m2.global_end_sites(), m.global_end_sites(), atol=1e-5)


@pytest.mark.parametrize(
    "mutate, marker, words",
    [
        (lambda t: t.replace(" ".join(["0.0"] * 20), " ".join(["0.0"] * 21), 1), " ".join(["0.0"] * 21), "21 values"),
        (lambda t: t.split("MOTION")[0], None, "missing MOTION"),
        (lambda t: t.replace("CHANNELS 1 Zrotation", "CHANNELS 1 Wrotation"), "Wrotation", "unknown channel name 'Wrotation'"),
        (lambda t: t.replace("Frames: 3", "Frames: 4"), None, "Frames: 4"),
        (lambda t: t.replace("5.0 90.0", "5.0 abc"), "5.0 abc", "non-numeric"),
        (lambda t: t.replace("OFFSET 7.0 0.0 0.0", "OFFSET 7.0 0.0"), "CHANNELS 1 Zrotation", "expected a number"),
        (lambda t: t.replace("HIERARCHY", "HIERARCHIE"), "HIERARCHIE", "expected 'HIERARCHY'"),
    ],
)
def test_malformed_files_name_file_and_line(tmp_path, mutate, marker, words):
    text, _ = _small_text()
    bad = mutate(text)
    assert bad != text
    f = tmp_path / "broken.bvh"
    f.write_text(bad)
    with pytest.raises(BvhError) as e:
        read_bvh(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}:") and words in msg, msg
    if marker:
        line = next(i for i, ln in enumerate(bad.split("\n"), 1) if marker in ln)
        assert msg.startswith(f"{f}:{line}:"), msg


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_euler_from_matrix_round_trip(order, rng):
    ang = np.column_stack([rng.uniform(-170, 170, 50), rng.uniform(-80, 80, 50), rng.uniform(-170, 170, 50)])
    R = np.stack([_R(order[0], a) @ _R(order[1], b) @ _R(order[2], c) for a, b, c in ang])
    np.testing.assert_allclose(euler_from_matrix(R, order), ang, atol=1e-8)


# ----------------------------------------------------------------------------- real CMU fixture


@pytest.fixture(scope="module")
def cmu():
    from conftest import shared_fixture

    return read_bvh(shared_fixture(CMU_FIXTURE))


def test_cmu_fixture_reads(cmu):
    assert cmu.n_frames == 304 and cmu.fps == pytest.approx(120.0, rel=1e-4)
    assert cmu.n_joints == 31 and cmu.n_channels == 96
    assert all(c[-3:] == ("Zrotation", "Yrotation", "Xrotation") for c in cmu.channels)
    pts = cmu.points(0.056444)  # CMU length units -> metres
    # frame 0 is the standing reference pose: top of the head over the lowest foot point
    feet = min(pts[n][0, 1] for n in ("LeftFoot", "RightFoot", "LeftToeBase_End", "RightToeBase_End"))
    stature = pts["Head_End"][0, 1] - feet
    assert 1.45 < stature < 1.95, stature
