"""Forward kinematics against hand-computed poses, and the DOF table's sign conventions."""
import numpy as np
import pytest

from mhhi.kinematics import end_site_positions, forward_kinematics
from mhhi.skeleton import (
    DOFS, JOINTS, LOWER, N_DOFS, N_PARTS, PARTS, UPPER, clamp_to_limits, dof_index, within_limits,
)

J = {n: i for i, n in enumerate(JOINTS)}


def test_counts_match_the_paper():
    # paper section 3: 39 DOF, 15 body parts
    assert N_DOFS == 39 and len(DOFS) == 39
    assert N_PARTS == 15 and len(set(PARTS)) == 15
    assert sum(d.kind == "t" for d in DOFS) == 3


def test_rest_pose_reproduces_rest_joints(skeleton):
    posed = forward_kinematics(skeleton, skeleton.rest_pose())
    np.testing.assert_allclose(posed.positions, skeleton.rest_joints, atol=1e-12)
    np.testing.assert_allclose(posed.rotations, np.broadcast_to(np.eye(3), (17, 3, 3)), atol=1e-12)
    assert within_limits(skeleton.rest_pose())


def test_translation_moves_everything(skeleton):
    pose = skeleton.rest_pose()
    pose[:3] = [1.0, 2.0, 3.0]
    p = forward_kinematics(skeleton, pose).positions
    np.testing.assert_allclose(p, skeleton.rest_joints - skeleton.rest_joints[0] + [1.0, 2.0, 3.0], atol=1e-12)


def test_elbow_flexion_90_degrees_hand_computed(skeleton):
    pose = skeleton.rest_pose()
    pose[dof_index("elbow_l_flex")] = np.pi / 2
    p = forward_kinematics(skeleton, pose).positions
    e, w = skeleton.rest_joints[J["elbow_l"]], skeleton.rest_joints[J["wrist_l"]]
    o = w - e  # forearm along -X at rest; flexion about -Z by 90 deg: (x, y, z) -> (-y, -x, z)... computed:
    # Rot(-Z, 90) = Rot(Z, -90): (x, y, z) -> (y, -x, z)
    expected = e + np.array([o[1], -o[0], o[2]])
    np.testing.assert_allclose(p[J["wrist_l"]], expected, atol=1e-12)
    assert expected[1] - e[1] > 0.2  # the forearm now points forward
    # the joints above the elbow did not move
    np.testing.assert_allclose(p[: J["elbow_l"] + 1], skeleton.rest_joints[: J["elbow_l"] + 1], atol=1e-12)


def test_knee_flexion_90_degrees_hand_computed(skeleton):
    pose = skeleton.rest_pose()
    pose[dof_index("knee_r_flex")] = np.pi / 2
    p = forward_kinematics(skeleton, pose).positions
    k, a = skeleton.rest_joints[J["knee_r"]], skeleton.rest_joints[J["ankle_r"]]
    o = a - k  # Rot(-X, 90) = Rot(X, -90): (x, y, z) -> (x, z, -y)
    np.testing.assert_allclose(p[J["ankle_r"]], k + np.array([o[0], o[2], -o[1]]), atol=1e-12)
    assert p[J["ankle_r"], 1] < k[1] - 0.3  # the shin points backwards


def test_yaw_turns_left(skeleton):
    pose = skeleton.rest_pose()
    pose[dof_index("pelvis_yaw")] = np.pi / 2
    posed = forward_kinematics(skeleton, pose)
    toe = end_site_positions(skeleton, posed)["toe_l"]
    d = skeleton.end_sites["toe_l"] - skeleton.rest_joints[0]
    np.testing.assert_allclose(toe, skeleton.rest_joints[0] + [-d[1], d[0], d[2]], atol=1e-12)


def test_arm_down_puts_wrist_below_shoulder(skeleton):
    pose = skeleton.rest_pose()
    pose[dof_index("shoulder_l_raise")] = -np.pi / 2
    p = forward_kinematics(skeleton, pose).positions
    s = skeleton.rest_joints[J["shoulder_l"]]
    length = np.linalg.norm(skeleton.rest_joints[J["wrist_l"]] - s)
    np.testing.assert_allclose(p[J["wrist_l"], [0, 2]], [s[0], s[2] - length], atol=2e-2)
    assert np.linalg.norm(p[J["wrist_l"]] - s) == pytest.approx(length, abs=1e-12)


# For each rotation DOF: a point it moves, and the direction a small positive angle moves it.
_X, _Y, _Z = np.eye(3)
SIGNS = {
    "pelvis_yaw": ("toe_l", -_X), "pelvis_pitch": ("neck", _Y), "pelvis_roll": ("neck", _X),
    "spine_flex": ("neck", _Y), "spine_lateral": ("neck", _X), "spine_twist": ("shoulder_r", _Y),
    "neck_flex": ("head_top", _Y), "neck_twist": None,
    "clavicle_l_elevate": ("shoulder_l", _Z), "clavicle_l_protract": ("shoulder_l", _Y),
    "shoulder_l_raise": ("elbow_l", _Z), "shoulder_l_swing": ("elbow_l", _Y), "shoulder_l_twist": None,
    "elbow_l_flex": ("wrist_l", _Y), "wrist_l_flex": ("fingertip_l", -_Z), "wrist_l_deviate": ("fingertip_l", _Y),
    "clavicle_r_elevate": ("shoulder_r", _Z), "clavicle_r_protract": ("shoulder_r", _Y),
    "shoulder_r_raise": ("elbow_r", _Z), "shoulder_r_swing": ("elbow_r", _Y), "shoulder_r_twist": None,
    "elbow_r_flex": ("wrist_r", _Y), "wrist_r_flex": ("fingertip_r", -_Z), "wrist_r_deviate": ("fingertip_r", _Y),
    "hip_l_flex": ("knee_l", _Y), "hip_l_abduct": ("knee_l", -_X), "hip_l_twist": ("toe_l", -_X),
    "knee_l_flex": ("ankle_l", -_Y), "ankle_l_flex": ("toe_l", _Z), "ankle_l_invert": None,
    "hip_r_flex": ("knee_r", _Y), "hip_r_abduct": ("knee_r", _X), "hip_r_twist": ("toe_r", _X),
    "knee_r_flex": ("ankle_r", -_Y), "ankle_r_flex": ("toe_r", _Z), "ankle_r_invert": None,
}


@pytest.mark.parametrize("name", [d.name for d in DOFS if d.kind == "r"])
def test_positive_angle_is_the_documented_motion(skeleton, name):
    point, direction = SIGNS[name] or (None, None)
    if point is None:  # twist about a bone / no joint moves: check a rotation happened instead
        pose = skeleton.rest_pose()
        pose[dof_index(name)] = 0.3
        R = forward_kinematics(skeleton, pose).rotations[J[DOFS[dof_index(name)].joint]]
        assert np.degrees(np.arccos((np.trace(R) - 1) / 2)) == pytest.approx(np.degrees(0.3))
        return

    def where(angle):
        pose = skeleton.rest_pose()
        pose[dof_index(name)] = angle
        posed = forward_kinematics(skeleton, pose)
        if point in JOINTS:
            return posed.positions[J[point]]
        return end_site_positions(skeleton, posed)[point]

    move = where(0.05) - where(0.0)
    assert np.linalg.norm(move) > 1e-4
    assert move @ direction / np.linalg.norm(move) > 0.7, (name, move)


def test_limits_are_ordered_and_clamp(rng):
    assert np.all(LOWER < UPPER)
    assert np.all(LOWER[3:][np.isfinite(LOWER[3:])] >= -np.pi) and np.all(UPPER[np.isfinite(UPPER)] <= np.pi)
    p = rng.normal(size=(10, 39)) * 3
    c = clamp_to_limits(p)
    assert np.all(within_limits(c))
    assert not within_limits(p).all()
    np.testing.assert_array_equal(c[within_limits(p)], p[within_limits(p)])


def test_batched_equals_single(skeleton, rng):
    poses = skeleton.rest_pose() + rng.normal(size=(4, 3, 39)) * 0.3
    batch = forward_kinematics(skeleton, poses)
    for i in range(4):
        for k in range(3):
            single = forward_kinematics(skeleton, poses[i, k])
            np.testing.assert_allclose(batch.positions[i, k], single.positions, atol=1e-12)
            np.testing.assert_allclose(batch.rotations[i, k], single.rotations, atol=1e-12)


def test_bone_lengths_are_preserved(skeleton, rng):
    from mhhi.skeleton import PARENTS

    poses = skeleton.rest_pose() + rng.normal(size=(20, 39))
    p = forward_kinematics(skeleton, poses).positions
    for j, par in enumerate(PARENTS):
        if par >= 0:
            np.testing.assert_allclose(
                np.linalg.norm(p[:, j] - p[:, par], axis=-1),
                np.linalg.norm(skeleton.rest_joints[j] - skeleton.rest_joints[par]), atol=1e-12,
            )


def test_bad_pose_shape_names_the_parameter(skeleton):
    with pytest.raises(ValueError, match=r"poses must have shape \(\.\.\., 39\)"):
        forward_kinematics(skeleton, np.zeros(38))
