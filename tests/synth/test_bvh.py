"""BVH reading, forward kinematics and retargeting onto the suite skeleton (synth/bvh.py)."""
from pathlib import Path

import numpy as np
import pytest

from mhhi.kinematics import end_site_positions, forward_kinematics
from mhhi.synth.actors.proportions import ShapeParams, skeleton_from_shape
from mhhi.skeleton import END_SITES, JOINTS, LOWER, N_DOFS, PARENTS, UPPER, within_limits
from mhhi.synth.bvh import (
    CMU_JOINT_MAP,
    CMU_SCALE,
    FLOOR_FRAMES,
    Y_UP_TO_Z_UP,
    BvhError,
    BvhMotion,
    euler_from_matrix,
    parse_bvh,
    read_bvh,
    retarget,
    retarget_fit,
    sole_height,
    write_bvh,
)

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


# ----------------------------------------------------------------------------- suite skeleton as BVH

_SUITE_ORDERS = {"pelvis": "ZYX", "spine": "XYZ", "shoulder_l": "YZX", "hip_r": "ZXY"}


def _suite_as_bvh(skeleton, poses, unit=100.0):
    """A BVH (Y-up, centimetres) whose hierarchy is the suite skeleton and whose channels
    reproduce ``poses``; end sites head_top, fingertips and toes."""
    W = Y_UP_TO_Z_UP  # BVH -> suite; suite -> BVH is W.T
    posed = forward_kinematics(skeleton, poses)
    offsets = skeleton.offsets.copy()
    offsets[0] = 0.0
    channels, cols = [], []
    for j, name in enumerate(JOINTS):
        order = _SUITE_ORDERS.get(name, "ZYX")
        p = PARENTS[j]
        R_loc = posed.rotations[:, j] if p < 0 else np.swapaxes(posed.rotations[:, p], -1, -2) @ posed.rotations[:, j]
        ang = euler_from_matrix(W.T @ R_loc @ W, order)
        chans = tuple(f"{a}rotation" for a in order)
        if p < 0:
            chans = ("Xposition", "Yposition", "Zposition") + chans
            cols.append(poses[:, :3] @ W * unit)  # W.T @ x for each row
        channels.append(chans)
        cols.append(ang)
    ends = []
    for s, pj in END_SITES.items():
        j = JOINTS.index(pj)
        ends.append((f"{pj}_End", j, W.T @ (skeleton.end_sites[s] - skeleton.rest_joints[j]) * unit))
    return BvhMotion(
        names=list(JOINTS), parents=list(PARENTS), offsets=(offsets @ W) * unit, channels=channels,
        end_sites=ends, frame_time=1 / 60, motion=np.concatenate(cols, axis=1), source="<suite>",
    )


_IDENTITY_MAP = {**{j: j for j in JOINTS}, **{s: f"{p}_End" for s, p in END_SITES.items()}}


def _all_points(skeleton, poses):
    posed = forward_kinematics(skeleton, poses)
    ends = end_site_positions(skeleton, posed)
    return np.concatenate([posed.positions, np.stack([ends[s] for s in END_SITES], -2)], axis=-2)


def _suite_motion(skeleton, rng, T=24):
    lo = np.where(np.isfinite(LOWER), LOWER, -np.pi)
    hi = np.where(np.isfinite(UPPER), UPPER, np.pi)
    target = rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo))
    target[3] = rng.uniform(-2.5, 2.5)
    a = np.linspace(0.0, 1.0, T)[:, None]
    poses = skeleton.rest_pose() + a * (target - skeleton.rest_pose())
    poses[:, :3] = skeleton.rest_joints[0] + a * np.array([0.8, -0.5, 0.0])
    return np.clip(poses, LOWER, UPPER)


def test_suite_bvh_matches_suite_fk(skeleton, rng):
    poses = _suite_motion(skeleton, rng, T=6)
    m = _suite_as_bvh(skeleton, poses)
    pts = m.points(0.01)
    for j, name in enumerate(JOINTS):
        np.testing.assert_allclose(pts[name] @ Y_UP_TO_Z_UP.T, forward_kinematics(skeleton, poses).positions[:, j], atol=1e-9)


def test_retarget_suite_bvh_recovers_positions(skeleton, rng, tmp_path):
    poses = _suite_motion(skeleton, rng)
    f = tmp_path / "suite.bvh"
    write_bvh(f, _suite_as_bvh(skeleton, poses), newline="\r\n")
    m = read_bvh(f)
    res = retarget_fit(m, skeleton, joint_map=_IDENTITY_MAP, scale=0.01, floor_offset=0.0)
    assert res.poses.shape == (len(poses), N_DOFS)
    assert within_limits(res.poses).all()
    err = np.linalg.norm(_all_points(skeleton, res.poses) - _all_points(skeleton, poses), axis=-1)
    assert err.max() < 0.01, err.max()
    assert res.direction_error_deg.max() < 0.5
    assert res.position_error.max() < 0.01
    # automatic floor: the lowest sole point of the first frames is put on z = 0, one constant
    auto = retarget_fit(m, skeleton, joint_map=_IDENTITY_MAP, scale=0.01)
    expected = -sole_height(skeleton, poses[:FLOOR_FRAMES]).min()
    assert auto.floor_offset == pytest.approx(expected, abs=2e-3)
    np.testing.assert_allclose(auto.poses[:, 2] - res.poses[:, 2], auto.floor_offset, atol=1e-12)
    assert sole_height(skeleton, auto.poses[:FLOOR_FRAMES]).min() == pytest.approx(0.0, abs=1e-9)


def test_retarget_rejects_bad_maps(skeleton):
    m = parse_bvh(_small_text()[0], source="small.bvh")
    with pytest.raises(KeyError, match="small.bvh"):
        retarget(m, skeleton)  # the CMU map names joints this file lacks
    with pytest.raises(KeyError, match="unknown suite names"):
        retarget(m, skeleton, joint_map={"pelvis": "Hips", "tail": "Spine"})
    with pytest.raises(ValueError, match="proper rotation"):
        retarget(m, skeleton, joint_map={"pelvis": "Hips", "spine": "Spine"}, world_transform=np.diag([1.0, 1.0, -1.0]))


# ----------------------------------------------------------------------------- real CMU fixture


@pytest.fixture(scope="module")
def cmu():
    from conftest import shared_fixture

    return read_bvh(shared_fixture(CMU_FIXTURE))


@pytest.fixture(scope="module")
def cmu_fit(cmu):
    sk = skeleton_from_shape(ShapeParams(height=1.6))
    return sk, retarget_fit(cmu, sk)


def test_cmu_fixture_reads(cmu):
    assert cmu.n_frames == 304 and cmu.fps == pytest.approx(120.0, rel=1e-4)
    assert cmu.n_joints == 31 and cmu.n_channels == 96
    assert all(c[-3:] == ("Zrotation", "Yrotation", "Xrotation") for c in cmu.channels)
    mapped = {n for v in CMU_JOINT_MAP.values() for n in ((v,) if isinstance(v, str) else v)}
    assert mapped <= set(cmu.names) | set(cmu.end_site_names)
    pts = cmu.points(CMU_SCALE)
    # frame 0 is the standing reference pose: top of the head over the lowest foot point
    feet = min(pts[n][0, 1] for n in ("LeftFoot", "RightFoot", "LeftToeBase_End", "RightToeBase_End"))
    stature = pts["Head_End"][0, 1] - feet
    assert 1.45 < stature < 1.95, stature


def test_cmu_retarget_quality(cmu, cmu_fit):
    sk, res = cmu_fit
    assert res.poses.shape == (304, N_DOFS)
    assert within_limits(res.poses).all()
    e = res.direction_error_deg
    # measured (height 1.6 actor): median 3.9 deg, 90th pct 4.7, max 5.1 (mostly rest-shape differences)
    assert np.median(e) < 8.0 and e.max() < 12.0, (np.median(e), e.max())
    assert np.median(res.position_error) < 0.06 and res.position_error.max() < 0.08


def test_cmu_feet_and_pelvis_path(cmu, cmu_fit):
    sk, res = cmu_fit
    sole = sole_height(sk, res.poses)
    assert sole[:FLOOR_FRAMES].min() == pytest.approx(0.0, abs=1e-9)
    assert abs(np.median(sole)) < 0.03
    # the recorded toe itself dips about 5 cm below its standing height while stepping (frame ~260)
    assert -0.08 < sole.min() <= 1e-9, sole.min()
    hips = cmu.global_positions(CMU_SCALE)[:, cmu.index("Hips")] @ Y_UP_TO_Z_UP.T
    np.testing.assert_allclose(res.poses[:, :2], hips[:, :2], atol=1e-9)
    np.testing.assert_allclose(res.poses[:, 2] - hips[:, 2], res.floor_offset, atol=1e-9)
    assert np.ptp(hips[:, 0]) + np.ptp(hips[:, 1]) > 0.1  # the subject does move


def test_cmu_shared_world_transform_keeps_relation(cmu):
    sk = skeleton_from_shape(ShapeParams(height=1.6))
    c, s = np.cos(0.7), np.sin(0.7)
    M = np.eye(4)
    M[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ Y_UP_TO_Z_UP
    M[:3, 3] = [2.0, -1.0, 0.0]
    a = retarget(cmu, sk, frames=slice(0, 12), world_transform=M)
    b = retarget(cmu, sk, frames=slice(0, 12))
    hips = cmu.global_positions(CMU_SCALE)[:12, cmu.index("Hips")]
    np.testing.assert_allclose(a[:, :2], (hips @ M[:3, :3].T + M[:3, 3])[:, :2], atol=1e-9)
    # the same body pose, turned by the extra yaw
    np.testing.assert_allclose(np.angle(np.exp(1j * (a[:, 3] - b[:, 3] - 0.7))), 0.0, atol=1e-3)
    np.testing.assert_allclose(a[:, 4:], b[:, 4:], atol=2e-3)
