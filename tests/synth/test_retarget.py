"""Retargeting BVH motion onto the suite skeleton (mhhi.synth.retarget): a BVH written from
known suite poses is recovered, bad joint maps are refused, the CMU fixture is fitted with
small residuals, a grounded floor and its recorded pelvis path, and a shared world transform
keeps two people's relation."""
import numpy as np
import pytest

from mhhi.kinematics import end_site_positions, forward_kinematics
from mhhi.skeleton import END_SITES, JOINTS, LOWER, N_DOFS, PARENTS, UPPER, within_limits
from mhhi.synth.actors.proportions import ShapeParams, skeleton_from_shape
from mhhi.synth.bvh_io import BvhMotion, euler_from_matrix, read_bvh, write_bvh
from mhhi.synth.retarget import (
    CMU_JOINT_MAP,
    CMU_SCALE,
    FLOOR_FRAMES,
    Y_UP_TO_Z_UP,
    retarget,
    retarget_fit,
    sole_height,
)

CMU_FIXTURE = "mocap/cmu_19_01.bvh"


def _two_joint_motion(source="small.bvh"):
    """A BVH motion of two joints (Hips, Spine) and two frames, not CMU's hierarchy."""
    return BvhMotion(names=["Hips", "Spine"], parents=[-1, 0], offsets=[[0.0, 0.0, 0.0], [0.0, 10.0, 0.0]],
                     channels=[("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"),
                               ("Zrotation", "Yrotation", "Xrotation")],
                     end_sites=[("Spine_End", 1, np.array([0.0, 5.0, 0.0]))], frame_time=0.04,
                     motion=np.zeros((2, 9)), source=source)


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
    m = _two_joint_motion()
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


def test_cmu_joint_map_names_points_of_the_file(cmu):
    mapped = {n for v in CMU_JOINT_MAP.values() for n in ((v,) if isinstance(v, str) else v)}
    assert mapped <= set(cmu.names) | set(cmu.end_site_names)


def test_cmu_retarget_quality(cmu, cmu_fit):
    sk, res = cmu_fit
    assert res.poses.shape == (304, N_DOFS)
    assert within_limits(res.poses).all()
    e = res.direction_error_deg
    # mostly the constant rest-shape difference of the two skeletons (module doc: known limits)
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
