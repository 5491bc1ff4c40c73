"""Forward kinematics of the 39-DOF skeleton, vectorised over any batch of poses.

For joint ``j`` with parent ``p`` and rest offset ``o_j = J_j - J_p``:

    R_j = R_p · Π_k Rot(a_jk, θ_jk)          (product over the joint's DOFs, in order)
    x_j = x_p + R_p · o_j                    (x_pelvis = (θ_0, θ_1, θ_2))

The world rotation axis of DOF ``k`` of joint ``j`` — what the Jacobian needs — is
``ω_jk = R_p · Π_{m<k} Rot(a_jm, θ_jm) · a_jk``; rotating that DOF by ``dθ`` moves every
point ``x`` of the subtree of ``j`` by ``dθ · ω_jk × (x - x_j)``.

Skinning transforms map rest-pose points of bone ``b`` to posed points:
``M_b(x) = R_b (x - J_b) + x_b``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rotation import axis_angle_matrix
from .skeleton import DOFS, END_SITES, JOINTS, N_JOINTS, PARENTS, Skeleton, check_pose_shape

# DOF indices grouped by joint, in order.
_JOINT_DOFS: list[list[int]] = [[i for i, d in enumerate(DOFS) if d.joint == name and d.kind == "r"] for name in JOINTS]
_AXES = np.array([d.axis for d in DOFS], dtype=np.float64)


@dataclass
class Posed:
    """Result of forward kinematics for a batch of poses of shape ``(...,)``.

    Attributes
    ----------
    rotations : (..., 17, 3, 3) world rotation of each joint frame.
    positions : (..., 17, 3) world joint positions, metres.
    dof_axes : (..., 39, 3) world axis of each DOF (unit vectors; translation DOFs give
        their world axis).
    """

    rotations: np.ndarray
    positions: np.ndarray
    dof_axes: np.ndarray

    def skinning_transforms(self, skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
        """Rigid bone transforms ``x -> R x + t`` from rest to pose: ``R (..., 17, 3, 3)``,
        ``t (..., 17, 3) = x_b - R_b J_b``."""
        t = self.positions - np.einsum("...bij,bj->...bi", self.rotations, skeleton.rest_joints)
        return self.rotations, t


def forward_kinematics(skeleton: Skeleton, poses: np.ndarray) -> Posed:
    """World joint frames for pose vectors ``poses`` of shape (..., 39). See module docstring."""
    poses = check_pose_shape(poses)
    batch = poses.shape[:-1]
    offsets = skeleton.offsets
    rot = np.empty(batch + (N_JOINTS, 3, 3))
    pos = np.empty(batch + (N_JOINTS, 3))
    axes = np.empty(batch + (len(DOFS), 3))
    axes[..., :3, :] = np.eye(3)
    dof_rot = axis_angle_matrix(_AXES, poses)  # (..., 39, 3, 3), all DOFs at once (translations unused)
    for j in range(N_JOINTS):
        p = PARENTS[j]
        if p < 0:
            R = np.broadcast_to(np.eye(3), batch + (3, 3))
            pos[..., j, :] = poses[..., :3]
        else:
            R = rot[..., p, :, :]
            pos[..., j, :] = pos[..., p, :] + R @ offsets[j]
        for k in _JOINT_DOFS[j]:
            axes[..., k, :] = R @ _AXES[k]
            R = R @ dof_rot[..., k, :, :]
        rot[..., j, :, :] = R
    return Posed(rot, pos, axes)


def end_site_positions(skeleton: Skeleton, posed: Posed) -> dict[str, np.ndarray]:
    """World positions (..., 3) of the skeleton's end sites for the posed skeleton."""
    out = {}
    for name, vec in skeleton.end_sites.items():
        j = JOINTS.index(END_SITES[name])
        out[name] = posed.positions[..., j, :] + posed.rotations[..., j, :, :] @ (vec - skeleton.rest_joints[j])
    return out
