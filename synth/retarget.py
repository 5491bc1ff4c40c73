"""Retargeting a BVH motion (:mod:`mhhi.synth.bvh_io`) onto the suite's 39-DOF skeleton
(``mhhi/skeleton.py``): ``retarget`` / ``retarget_fit``.

Method, per frame:

1. BVH world positions are scaled to metres (``scale``) and mapped to the suite world by
   ``world_transform`` (default :data:`Y_UP_TO_Z_UP`, the proper rotation
   ``(x, y, z) -> (x, -z, y)`` that puts BVH +Y on suite +Z).
2. For every suite bone (joint or end site ``k`` with parent joint ``p``) whose two ends are both
   in ``joint_map``, the target is the **direction** ``u_k`` of the mapped BVH segment. Bone
   lengths of the BVH subject and of the suite actor differ, so only directions are fitted.
3. The 36 rotation DOFs are solved by projected Levenberg-Marquardt on the residuals
   ``d_k(θ) - u_k`` (``d_k`` the suite bone's unit direction) with the analytic Jacobian
   ``∂d_k/∂θ_d = ω_d × d_k`` (``ω_d`` from ``Posed.dof_axes``) for every DOF ``d`` upstream of
   ``k``; every step is clipped to the joint limits, each frame is warm-started from the previous
   one, and twists that directions cannot see (neck twist: the head top sits straight above the
   neck; an arm twist with a straight elbow) are pulled weakly towards 0 (:data:`TWIST_PRIOR`;
   every other joint angle gets a much weaker pull, the pelvis angles none). The first frame is
   cold-started from the rest pose turned to the recorded hip axis and iterated to convergence.
4. The pelvis translation is the recorded (scaled, transformed) Hips position, so two people of
   one session retargeted with the same ``world_transform`` keep their recorded relation. A
   single constant vertical offset is then added to all frames (not per frame): it is chosen so
   that over the first ``FLOOR_FRAMES`` frames the lowest foot point (ankle or toe, each measured
   relative to its rest-pose height, i.e. "sole height") touches z = 0.

Known limits: the suite neck has no lateral bend and no forearm pronation, so those motions
of the source show up as residual (or as wrist deviation at its limit); constant rest-shape
differences between the two skeletons (CMU's hip joints sit lower and further forward of
``Hips`` than the suite's, about 25 degrees on the pelvis-to-hip bones) remain as a constant
direction error. Feet are not pinned: with other leg lengths than the source they may slide or
dip a few centimetres while the pelvis follows its recorded path.

``RetargetResult`` also reports per-frame fit quality: the mean angle between suite bones and
BVH segments (degrees) and the mean distance between the suite joints and the "rescaled" BVH
targets (BVH segment directions chained from the pelvis with suite bone lengths).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mhhi.kinematics import end_site_positions, forward_kinematics
from mhhi.skeleton import (
    DOF_JOINT,
    DOF_NAMES,
    END_SITES,
    JOINTS,
    LOWER,
    N_DOFS,
    PARENTS,
    UPPER,
    Skeleton,
    descendants_mask,
)

from .bvh_io import BvhMotion

__all__ = [
    "CMU_JOINT_MAP",
    "CMU_SCALE",
    "Y_UP_TO_Z_UP",
    "FLOOR_FRAMES",
    "TWIST_PRIOR",
    "RetargetResult",
    "sole_height",
    "retarget",
    "retarget_fit",
]

#: Suite joint / end site -> CMU BVH joint (or end site ``"<joint>_End"``, or a tuple of
#: names whose mean position is used). "Left" in CMU names
#: is the subject's left, as in the suite. Choices:
#:
#: * ``spine <- Spine``: CMU's ``LowerBack`` sits exactly on ``Hips`` (zero offset); ``Spine`` is
#:   the first vertebral point above it (about 12 cm up), the suite's lower-back joint.
#: * ``neck <- Neck1``: CMU's ``Neck`` (= end of ``Spine1``) lies at chest level below the
#:   shoulders; ``Neck1`` is at shoulder height, the base of the neck like the suite's ``neck``.
#: * ``clavicle <- midpoint of LeftShoulder and Neck1`` (a tuple value means the mean of the
#:   named points): CMU's LeftShoulder lies on the midline at chest level, about 7 cm below
#:   the shoulder joint (its segment to LeftArm rises 23 degrees at rest), Neck1 on the midline
#:   slightly above shoulder height (segment falls 9 degrees); their midpoint rises about 7
#:   degrees to LeftArm, as the suite's clavicle bone does at rest (8 degrees). Mapping
#:   LeftShoulder alone fits a shrugged clavicle and drives arms-down poses into the
#:   ``shoulder_*_raise`` limit.
#: * ``head_top <- Head_End`` (the top of the skull); ``fingertip <- LeftHandIndex1`` (knuckle
#:   of the index finger: hand direction without finger curl); ``toe <- LeftToeBase`` (ball
#:   of the foot).
#:
#: Unused CMU joints: LHipJoint/RHipJoint, LowerBack (coincide with Hips), Spine1, Neck,
#: Head (its direction from Neck1 is close to Neck1 -> Head_End), Left/RightFingerBase,
#: LThumb/RThumb and the toe and finger end sites.
CMU_JOINT_MAP: dict[str, str | tuple[str, ...]] = {
    "pelvis": "Hips",
    "spine": "Spine",
    "neck": "Neck1",
    "head_top": "Head_End",
    "clavicle_l": ("LeftShoulder", "Neck1"),
    "shoulder_l": "LeftArm",
    "elbow_l": "LeftForeArm",
    "wrist_l": "LeftHand",
    "fingertip_l": "LeftHandIndex1",
    "clavicle_r": ("RightShoulder", "Neck1"),
    "shoulder_r": "RightArm",
    "elbow_r": "RightForeArm",
    "wrist_r": "RightHand",
    "fingertip_r": "RightHandIndex1",
    "hip_l": "LeftUpLeg",
    "knee_l": "LeftLeg",
    "ankle_l": "LeftFoot",
    "toe_l": "LeftToeBase",
    "hip_r": "RightUpLeg",
    "knee_r": "RightLeg",
    "ankle_r": "RightFoot",
    "toe_r": "RightToeBase",
}

#: Metres per CMU length unit (the ASF "length 0.45" unit: 1/0.45 inch).
CMU_SCALE = 0.056444

#: BVH Y-up -> suite Z-up: the proper rotation (x, y, z) -> (x, -z, y).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

#: Number of leading frames that choose the constant floor offset.
FLOOR_FRAMES = 10

#: Weight of the pull towards 0 of each DOF (residual units: a unit-direction difference).
#: Twists are the DOFs direction targets see least; the pelvis angles get none.
TWIST_PRIOR: dict[str, float] = {
    "neck_twist": 0.3,
    "spine_twist": 0.02,
    "shoulder_l_twist": 0.03,
    "shoulder_r_twist": 0.03,
    "hip_l_twist": 0.03,
    "hip_r_twist": 0.03,
}
_DEFAULT_PRIOR = 0.005

_POINTS: tuple[str, ...] = JOINTS + tuple(END_SITES)
_POINT_PARENT: tuple[int, ...] = tuple(PARENTS) + tuple(JOINTS.index(END_SITES[s]) for s in END_SITES)
_ROT = np.arange(3, N_DOFS)


@dataclass
class RetargetResult:
    """Output of :func:`retarget_fit`.

    poses : (T, 39) suite pose vectors, inside the joint limits.
    direction_error_deg : (T,) mean angle between the suite bones and the mapped BVH segments.
    position_error : (T,) mean distance (m) between the suite joints/end sites and the BVH
        segment directions chained from the pelvis with the suite's bone lengths.
    floor_offset : the constant (m) added to every frame's pelvis z.
    frames : (T,) indices of the BVH frames used.
    iterations : (T,) Levenberg-Marquardt iterations per frame.
    """

    poses: np.ndarray
    direction_error_deg: np.ndarray
    position_error: np.ndarray
    floor_offset: float
    frames: np.ndarray
    iterations: np.ndarray


def _world_points(motion: BvhMotion, joint_map: dict[str, str], scale: float, world_transform) -> dict[str, np.ndarray]:
    W = Y_UP_TO_Z_UP if world_transform is None else np.asarray(world_transform, dtype=np.float64)
    if W.shape == (4, 4):
        R, t = W[:3, :3], W[:3, 3]
    elif W.shape == (3, 3):
        R, t = W, np.zeros(3)
    else:
        raise ValueError(f"world_transform must be (3, 3) or (4, 4), got {W.shape}")
    if not (np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0):
        raise ValueError("world_transform's rotation part must be a proper rotation (orthonormal, det +1)")
    pts = motion.points(scale)
    names = {v for v in joint_map.values() for v in ((v,) if isinstance(v, str) else v)}
    unknown_suite = sorted(set(joint_map) - set(_POINTS))
    if unknown_suite:
        raise KeyError(f"joint_map: unknown suite names {unknown_suite}; valid: {list(_POINTS)}")
    missing = sorted(v for v in names if v not in pts)
    if missing:
        raise KeyError(f"{motion.source}: joint_map names {missing} not in the file; joints and end sites: {sorted(pts)}")
    if "pelvis" not in joint_map:
        raise KeyError("joint_map must map 'pelvis'")
    out = {}
    for k, v in joint_map.items():
        src = (v,) if isinstance(v, str) else tuple(v)
        if not src:
            raise ValueError(f"joint_map[{k!r}] names no BVH point")
        out[k] = np.mean([pts[n] for n in src], axis=0) @ R.T + t
    return out


def retarget(
    motion: BvhMotion,
    skeleton: Skeleton,
    *,
    joint_map: dict = CMU_JOINT_MAP,
    scale: float = CMU_SCALE,
    frames=None,
    world_transform=None,
    floor_offset: float | None = None,
) -> np.ndarray:
    """(T, 39) suite poses for ``motion`` (see the module docstring and :func:`retarget_fit`)."""
    return retarget_fit(
        motion, skeleton, joint_map=joint_map, scale=scale, frames=frames,
        world_transform=world_transform, floor_offset=floor_offset,
    ).poses


def retarget_fit(
    motion: BvhMotion,
    skeleton: Skeleton,
    *,
    joint_map: dict = CMU_JOINT_MAP,
    scale: float = CMU_SCALE,
    frames=None,
    world_transform=None,
    floor_offset: float | None = None,
    max_iterations: int = 20,
    tolerance: float = 1e-4,
) -> RetargetResult:
    """Retarget ``motion`` onto ``skeleton`` and report the per-frame fit residuals.

    Parameters
    ----------
    joint_map : suite joint/end-site name -> BVH joint or end-site name (``"<joint>_End"``),
        or a tuple of such names (their mean position).
        Bones whose two ends are both mapped are fitted; ``pelvis`` is required.
    scale : metres per file unit.
    frames : None (all), a slice, or an index array of BVH frames, solved in that order.
    world_transform : (3, 3) rotation or (4, 4) rigid transform from scaled BVH axes to the
        suite world; default :data:`Y_UP_TO_Z_UP`.
    floor_offset : constant added to pelvis z; None chooses it from the first
        :data:`FLOOR_FRAMES` frames so that the lowest sole point touches z = 0.
    """
    idx = np.arange(motion.n_frames)
    if frames is not None:
        idx = idx[frames] if isinstance(frames, slice) else np.asarray(frames, dtype=int).reshape(-1)
        if idx.size and (idx.min() < -motion.n_frames or idx.max() >= motion.n_frames):
            raise IndexError(f"frames out of range for {motion.n_frames} frames")
    if idx.size == 0:
        raise ValueError(f"{motion.source}: no frames selected to retarget")
    world = _world_points(motion, joint_map, scale, world_transform)
    world = {k: v[idx] for k, v in world.items()}
    T = idx.size

    lacking = [s for s in END_SITES if s not in skeleton.end_sites]
    if lacking:
        raise ValueError(f"skeleton lacks end sites {lacking}; retargeting needs all of {list(END_SITES)}")
    rest_pts = np.concatenate([skeleton.rest_joints, np.array([skeleton.end_sites[s] for s in END_SITES])])
    bones = [k for k in range(1, len(_POINTS)) if _POINTS[k] in world and _POINTS[_POINT_PARENT[k]] in world]
    if not bones:
        raise ValueError("joint_map maps no suite bone (both ends of a joint/end site and its parent joint)")
    bones = np.array(bones)
    bparent = np.array([_POINT_PARENT[k] for k in bones])
    rest_vec = rest_pts[bones] - rest_pts[bparent]
    rest_len = np.linalg.norm(rest_vec, axis=1)
    rest_dir = rest_vec / rest_len[:, None]
    # target directions (T, K, 3)
    seg = np.stack([world[_POINTS[k]] - world[_POINTS[p]] for k, p in zip(bones, bparent)], axis=1)
    seg_len = np.linalg.norm(seg, axis=-1)
    valid = seg_len > 1e-9 * max(scale, 1e-12)
    target = np.where(valid[..., None], seg / np.where(valid, seg_len, 1.0)[..., None], 0.0)
    # DOF d moves bone k iff its joint is an ancestor-or-self of the bone's parent joint
    desc = descendants_mask()
    affects = desc[DOF_JOINT[_ROT][:, None], bparent[None, :]]  # (36, K)

    prior = np.full(N_DOFS, _DEFAULT_PRIOR)
    prior[:6] = 0.0
    for name, w in TWIST_PRIOR.items():
        prior[DOF_NAMES.index(name)] = w
    prior_r = prior[_ROT]
    lo, hi = LOWER[_ROT], UPPER[_ROT]

    poses = np.zeros((T, N_DOFS))
    iters = np.zeros(T, dtype=int)
    dir_err = np.zeros(T)
    pelvis = world["pelvis"]

    def residual(theta_full, t):
        posed = forward_kinematics(skeleton, theta_full)
        R = posed.rotations[bparent]
        d = np.einsum("kij,kj->ki", R, rest_dir)
        w = valid[t][:, None]
        r = np.concatenate([((d - target[t]) * w).ravel(), prior_r * theta_full[_ROT]])
        return r, d, posed

    def jacobian(d, posed, t):
        om = posed.dof_axes[_ROT]  # (36, 3)
        cr = np.cross(om[:, None, :], d[None, :, :]) * (affects[..., None] & valid[t][None, :, None])
        Jd = cr.transpose(1, 2, 0).reshape(-1, _ROT.size)
        return np.concatenate([Jd, np.diag(prior_r)])

    theta = skeleton.rest_pose()
    for t in range(T):
        theta = theta.copy()
        theta[:3] = pelvis[t]
        n_iter, tol = max_iterations, tolerance
        if t == 0:  # cold start: iterate to convergence
            tol = 1e-10
            theta[3:] = 0.0
            theta[3] = _initial_yaw(world, t)
            n_iter = max(10 * max_iterations, 200)
        r, d, posed = residual(theta, t)
        cost = r @ r
        mu = 1e-3
        k = 0
        for k in range(1, n_iter + 1):
            J = jacobian(d, posed, t)
            A = J.T @ J
            g = J.T @ r
            step_ok = False
            for _ in range(12):
                delta = -np.linalg.solve(A + mu * (np.diag(np.diag(A)) + 1e-6 * np.eye(A.shape[0])), g)
                cand = theta.copy()
                cand[_ROT] = np.clip(theta[_ROT] + delta, lo, hi)
                r2, d2, posed2 = residual(cand, t)
                c2 = r2 @ r2
                if c2 < cost:
                    step_ok = True
                    break
                mu *= 4.0
            if not step_ok:
                break
            gain = cost - c2
            theta_prev = theta[_ROT]
            theta, r, d, posed, cost = cand, r2, d2, posed2, c2
            mu = max(mu / 3.0, 1e-7)
            if gain < tol * max(cost, 1e-12) or np.max(np.abs(cand[_ROT] - theta_prev)) < 1e-5:
                break
        poses[t] = theta
        iters[t] = k
        cosang = np.clip(np.sum(d * target[t], axis=1), -1.0, 1.0)
        dir_err[t] = np.degrees(np.arccos(cosang[valid[t]])).mean() if valid[t].any() else 0.0

    posed = forward_kinematics(skeleton, poses)
    ends = np.einsum("tkij,kj->tki", posed.rotations[:, _END_PARENTS], _end_rest(skeleton) - skeleton.rest_joints[_END_PARENTS])
    all_pts = np.concatenate([posed.positions, posed.positions[:, _END_PARENTS] + ends], axis=1)  # (T, 22, 3)

    # floor: lowest sole point (ankles and toes relative to their rest heights) over the first frames
    if floor_offset is None:
        sole = all_pts[: FLOOR_FRAMES, _FEET, 2] - rest_pts[_FEET, 2]
        floor_offset = float(-sole.min()) if sole.size else 0.0
    poses[:, 2] += floor_offset
    all_pts[..., 2] += floor_offset

    # position error against the rescaled chain of BVH directions
    chain = np.zeros((T, len(_POINTS), 3))
    have = np.zeros(len(_POINTS), dtype=bool)
    chain[:, 0] = poses[:, :3]
    have[0] = True
    for kk, (k, p) in enumerate(zip(bones, bparent)):  # bones are in topological order
        if have[p]:
            chain[:, k] = chain[:, p] + rest_len[kk] * target[:, kk]
            have[k] = True
    pos_err = np.linalg.norm(all_pts[:, have] - chain[:, have], axis=-1).mean(axis=1)
    return RetargetResult(poses, dir_err, pos_err, float(floor_offset), idx, iters)


_FEET = [_POINTS.index(n) for n in ("ankle_l", "ankle_r", "toe_l", "toe_r")]


def sole_height(skeleton: Skeleton, poses: np.ndarray) -> np.ndarray:
    """(...,) height above z = 0 of the lowest sole point of posed skeletons: the minimum over
    both ankles and toes of their height minus their rest-pose height (0 when a foot stands as
    at rest; negative when it dips under the floor)."""
    posed = forward_kinematics(skeleton, poses)
    ends = end_site_positions(skeleton, posed)
    z = [posed.positions[..., JOINTS.index(n), 2] - skeleton.rest_joints[JOINTS.index(n), 2] for n in ("ankle_l", "ankle_r")]
    z += [ends[n][..., 2] - skeleton.end_sites[n][2] for n in ("toe_l", "toe_r")]
    return np.min(np.stack(z, -1), -1)


_END_PARENTS = np.array([JOINTS.index(END_SITES[s]) for s in END_SITES])


def _end_rest(skeleton: Skeleton) -> np.ndarray:
    return np.array([skeleton.end_sites[s] for s in END_SITES])


def _initial_yaw(world: dict[str, np.ndarray], t: int) -> float:
    """Pelvis yaw that turns the rest pose's left-to-right hip axis (+X) onto the recorded one."""
    for a, b in (("hip_l", "hip_r"), ("shoulder_l", "shoulder_r"), ("clavicle_l", "clavicle_r")):
        if a in world and b in world:
            v = world[b][t] - world[a][t]
            if np.hypot(v[0], v[1]) > 1e-9:
                return float(np.arctan2(v[1], v[0]))
    return 0.0
