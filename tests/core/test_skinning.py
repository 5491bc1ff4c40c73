"""Skinning: identity at rest, rigidity, batch consistency, Jacobian vs finite differences,
and the volume loss at a bent elbow that motivates dual-quaternion skinning."""
import numpy as np
import pytest

from mhhi.rotation import (
    axis_angle_matrix, dual_quaternion_multiply, dual_quaternion_transform, matrix_to_quaternion,
    quaternion_to_matrix, rigid_to_dual_quaternion,
)
from mhhi.skeleton import JOINTS, N_JOINTS, dof_index
from mhhi.skinning import skin_vertices, skinning_jacobian

J = {n: i for i, n in enumerate(JOINTS)}


def random_weights(rng, V, k=3):
    W = np.zeros((V, N_JOINTS))
    for v in range(V):
        idx = rng.choice(N_JOINTS, size=k, replace=False)
        W[v, idx] = rng.random(k) + 0.05
    return W / W.sum(1, keepdims=True)


@pytest.fixture
def cloud(rng, skeleton):
    V = 60
    x = skeleton.rest_joints[rng.integers(0, 17, V)] + rng.normal(size=(V, 3)) * 0.05
    return x, random_weights(rng, V)


def test_quaternion_round_trip(rng):
    axes = rng.normal(size=(50, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    R = axis_angle_matrix(axes, rng.uniform(-np.pi, np.pi, 50))
    np.testing.assert_allclose(quaternion_to_matrix(matrix_to_quaternion(R)), R, atol=1e-12)


def test_dual_quaternion_applies_rigid_motion_and_composes(rng):
    R1 = axis_angle_matrix(np.array([0, 0, 1.0]), 0.7)
    R2 = axis_angle_matrix(np.array([1.0, 0, 0]), -1.1)
    t1, t2 = np.array([0.1, -0.2, 0.3]), np.array([-1.0, 0.5, 2.0])
    x = rng.normal(size=(10, 3))
    q1, q2 = rigid_to_dual_quaternion(R1, t1), rigid_to_dual_quaternion(R2, t2)
    np.testing.assert_allclose(dual_quaternion_transform(q1, x), x @ R1.T + t1, atol=1e-12)
    # (q2 * q1) applies q1 first, then q2
    np.testing.assert_allclose(
        dual_quaternion_transform(dual_quaternion_multiply(q2, q1), x), (x @ R1.T + t1) @ R2.T + t2, atol=1e-12
    )


@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_identity_at_rest_pose(skeleton, cloud, method):
    x, W = cloud
    np.testing.assert_allclose(skin_vertices(skeleton, W, x, skeleton.rest_pose(), method=method), x, atol=1e-12)


@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_single_bone_vertices_move_rigidly(skeleton, rng, method):
    x = skeleton.rest_joints[J["elbow_l"]] + rng.normal(size=(30, 3)) * 0.04
    W = np.zeros((30, N_JOINTS))
    W[:, J["elbow_l"]] = 1
    pose = skeleton.rest_pose() + rng.normal(size=39) * 0.5
    v = skin_vertices(skeleton, W, x, pose, method=method)
    d0 = np.linalg.norm(x[:, None] - x[None], axis=-1)
    d1 = np.linalg.norm(v[:, None] - v[None], axis=-1)
    np.testing.assert_allclose(d1, d0, atol=1e-12)


@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_batch_equals_loop(skeleton, cloud, rng, method):
    x, W = cloud
    poses = skeleton.rest_pose() + rng.normal(size=(2, 3, 39)) * 0.4
    batch = skin_vertices(skeleton, W, x, poses, method=method)
    assert batch.shape == (2, 3, len(x), 3)
    for i in range(2):
        for k in range(3):
            np.testing.assert_allclose(batch[i, k], skin_vertices(skeleton, W, x, poses[i, k], method=method), atol=1e-12)


@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_jacobian_matches_central_differences(skeleton, cloud, rng, method):
    x, W = cloud
    pose = skeleton.rest_pose() + rng.normal(size=39) * 0.5
    Jac = skinning_jacobian(skeleton, W, x, pose, method=method)
    assert Jac.shape == (len(x), 39, 3)
    eps = 1e-6
    num = np.empty_like(Jac)
    for d in range(39):
        e = np.zeros(39)
        e[d] = eps
        num[:, d] = (skin_vertices(skeleton, W, x, pose + e, method=method) - skin_vertices(skeleton, W, x, pose - e, method=method)) / (2 * eps)
    np.testing.assert_allclose(Jac, num, atol=1e-7)
    # translation columns are the identity
    np.testing.assert_allclose(Jac[:, :3, :], np.broadcast_to(np.eye(3), (len(x), 3, 3)), atol=1e-12)


def test_jacobian_batched(skeleton, cloud, rng):
    x, W = cloud
    poses = skeleton.rest_pose() + rng.normal(size=(3, 39)) * 0.3
    Jb = skinning_jacobian(skeleton, W, x, poses)
    for i in range(3):
        np.testing.assert_allclose(Jb[i], skinning_jacobian(skeleton, W, x, poses[i]), atol=1e-12)


def _elbow_tube(skeleton, radius=0.04, n_ring=32, n_len=41):
    """A tube around the left upper arm + forearm, weights blending linearly over +-6 cm of the elbow."""
    s, e, w = (skeleton.rest_joints[J[n]] for n in ("shoulder_l", "elbow_l", "wrist_l"))
    half = min(s[0] - e[0], e[0] - w[0]) * 0.9
    xs = e[0] + np.linspace(-half, half, n_len)  # along the arm, the middle ring at the elbow
    ang = np.linspace(0, 2 * np.pi, n_ring, endpoint=False)
    pts, wts = [], []
    for xv in xs:
        t = np.clip((e[0] - xv) / 0.12 + 0.5, 0, 1)  # 0 upper arm .. 1 forearm
        for a in ang:
            pts.append([xv, e[1] + radius * np.cos(a), e[2] + radius * np.sin(a)])
            row = np.zeros(N_JOINTS)
            row[J["shoulder_l"]], row[J["elbow_l"]] = 1 - t, t
            wts.append(row)
    return np.array(pts), np.array(wts), e


def test_dqs_keeps_the_elbow_radius_lbs_does_not(skeleton):
    """At a 90-degree elbow, LBS collapses the joint (radius ~ cos 45 = 0.71 of rest at the
    crease); DQS keeps it (Kavan et al. 2008)."""
    x, W, e = _elbow_tube(skeleton)
    pose = skeleton.rest_pose()
    pose[dof_index("elbow_l_flex")] = np.pi / 2
    ring = np.isclose(W[:, J["elbow_l"]], 0.5)  # the middle of the blend: at the elbow
    assert ring.sum() > 0
    radii = {}
    for m in ("lbs", "dqs"):
        v = skin_vertices(skeleton, W, x, pose, method=m)[ring]
        radii[m] = np.min(np.linalg.norm(v - e, axis=1)) / 0.04  # the elbow centre stays put
    assert radii["lbs"] == pytest.approx(np.cos(np.pi / 4), abs=0.02)
    assert radii["dqs"] == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_compiled_kernels_match_numpy_reference(skeleton, cloud, rng, method):
    from mhhi.skinning import skin_vertices_reference

    x, W = cloud
    poses = skeleton.rest_pose() + rng.normal(size=(7, 39)) * 0.6
    np.testing.assert_allclose(
        skin_vertices(skeleton, W, x, poses, method=method),
        skin_vertices_reference(skeleton, W, x, poses, method=method), atol=1e-12,
    )


def test_compiled_jacobian_matches_numpy_reference(skeleton, cloud, rng):
    """The one-pose DQS kernel against the plain-numpy expressions it replaces."""
    x, W = cloud
    for _ in range(3):
        pose = skeleton.rest_pose() + rng.normal(size=39) * 0.6
        np.testing.assert_allclose(skinning_jacobian(skeleton, W, x, pose),
                                   skinning_jacobian(skeleton, W, x, pose, reference=True), atol=1e-12)
