"""The 15-part, 39-DOF skeleton of the paper (Liu et al. 2011, section 3).

The skeleton is a tree of 17 joints. Each joint owns one bone; bones map onto the
paper's 15 body parts (the two clavicle bones belong to the torso part). A pose is
a vector of 39 numbers: the world position of the pelvis (3, metres), the global
rotation of the pelvis (3, radians) and 33 joint angles (radians). Table in
``docs/skeleton.md``.

Frames. World and body frames are right-handed with Z up. At the rest pose (a T-pose
with palms down) the body faces +Y, so +X is the person's right; every joint frame
is then aligned with the world axes. A joint's rotation is the product, in the listed
order, of rotations about its DOF axes (fixed vectors in the joint's frame), so the
first listed DOF is the outermost rotation. Axes are signed so that a positive angle
is the motion named by the DOF (flexion, raising, turning left, ...).

Rest pose. ``Skeleton.rest_joints`` holds world joint positions at the rest pose.
The pose vector ``Skeleton.rest_pose()`` (all angles zero, pelvis at its rest
position) reproduces them exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Joint names, in topological order (a parent precedes its children).
JOINTS: tuple[str, ...] = (
    "pelvis", "spine", "neck",
    "clavicle_l", "shoulder_l", "elbow_l", "wrist_l",
    "clavicle_r", "shoulder_r", "elbow_r", "wrist_r",
    "hip_l", "knee_l", "ankle_l",
    "hip_r", "knee_r", "ankle_r",
)
#: Parent index of each joint (-1 for the root).
PARENTS: tuple[int, ...] = (-1, 0, 1, 1, 3, 4, 5, 1, 7, 8, 9, 0, 11, 12, 0, 14, 15)

#: The 15 body parts. Label images store ``part index + 1`` (0 is background).
PARTS: tuple[str, ...] = (
    "pelvis", "torso", "head",
    "upper_arm_l", "forearm_l", "hand_l",
    "upper_arm_r", "forearm_r", "hand_r",
    "thigh_l", "shin_l", "foot_l",
    "thigh_r", "shin_r", "foot_r",
)
#: Body part of each joint's bone.
JOINT_PART: tuple[int, ...] = tuple(
    PARTS.index(p)
    for p in (
        "pelvis", "torso", "head",
        "torso", "upper_arm_l", "forearm_l", "hand_l",
        "torso", "upper_arm_r", "forearm_r", "hand_r",
        "thigh_l", "shin_l", "foot_l",
        "thigh_r", "shin_r", "foot_r",
    )
)

#: End sites (rigidly attached to a joint's bone): name -> parent joint.
END_SITES: dict[str, str] = {
    "head_top": "neck",
    "fingertip_l": "wrist_l",
    "fingertip_r": "wrist_r",
    "toe_l": "ankle_l",
    "toe_r": "ankle_r",
}

N_JOINTS = len(JOINTS)
N_PARTS = len(PARTS)

_X = (1.0, 0.0, 0.0)
_Y = (0.0, 1.0, 0.0)
_Z = (0.0, 0.0, 1.0)
_NX = (-1.0, 0.0, 0.0)
_NY = (0.0, -1.0, 0.0)
_NZ = (0.0, 0.0, -1.0)
_INF = np.inf


@dataclass(frozen=True)
class Dof:
    """One degree of freedom of the pose vector.

    kind is ``"t"`` (translation of the pelvis along a world axis, metres) or ``"r"``
    (rotation about ``axis`` in the joint frame, radians). ``lower``/``upper`` are the
    joint limits in the same units (``±inf`` where unlimited).
    """

    name: str
    joint: str
    kind: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    meaning: str


def _r(name, joint, axis, lo_deg, hi_deg, meaning):
    return Dof(name, joint, "r", axis, np.deg2rad(lo_deg), np.deg2rad(hi_deg), meaning)


#: The 39 DOFs, in pose-vector order. Left side is the person's left (-X at rest).
DOFS: tuple[Dof, ...] = (
    Dof("pelvis_tx", "pelvis", "t", _X, -_INF, _INF, "pelvis world x (m)"),
    Dof("pelvis_ty", "pelvis", "t", _Y, -_INF, _INF, "pelvis world y (m)"),
    Dof("pelvis_tz", "pelvis", "t", _Z, -_INF, _INF, "pelvis world z (m)"),
    _r("pelvis_yaw", "pelvis", _Z, -_INF, _INF, "turn left about world Z"),
    _r("pelvis_pitch", "pelvis", _NX, -90, 90, "lean forward"),
    _r("pelvis_roll", "pelvis", _Y, -90, 90, "lean to the right"),
    _r("spine_flex", "spine", _NX, -30, 80, "bend forward"),
    _r("spine_lateral", "spine", _Y, -40, 40, "bend to the right"),
    _r("spine_twist", "spine", _Z, -50, 50, "twist chest to the left"),
    _r("neck_flex", "neck", _NX, -50, 70, "nod forward"),
    _r("neck_twist", "neck", _Z, -80, 80, "look to the left"),
    _r("clavicle_l_elevate", "clavicle_l", _Y, -15, 40, "shrug left shoulder up"),
    _r("clavicle_l_protract", "clavicle_l", _NZ, -20, 30, "left shoulder forward"),
    _r("shoulder_l_raise", "shoulder_l", _Y, -95, 90, "left arm up from T-pose"),
    _r("shoulder_l_swing", "shoulder_l", _NZ, -45, 135, "left arm forward from T-pose"),
    _r("shoulder_l_twist", "shoulder_l", _NX, -90, 90, "left arm twist about the bone"),
    _r("elbow_l_flex", "elbow_l", _NZ, 0, 150, "left elbow flexion"),
    _r("wrist_l_flex", "wrist_l", _NY, -70, 80, "left wrist flexion (palm side)"),
    _r("wrist_l_deviate", "wrist_l", _NZ, -30, 30, "left hand towards the front"),
    _r("clavicle_r_elevate", "clavicle_r", _NY, -15, 40, "shrug right shoulder up"),
    _r("clavicle_r_protract", "clavicle_r", _Z, -20, 30, "right shoulder forward"),
    _r("shoulder_r_raise", "shoulder_r", _NY, -95, 90, "right arm up from T-pose"),
    _r("shoulder_r_swing", "shoulder_r", _Z, -45, 135, "right arm forward from T-pose"),
    _r("shoulder_r_twist", "shoulder_r", _X, -90, 90, "right arm twist about the bone"),
    _r("elbow_r_flex", "elbow_r", _Z, 0, 150, "right elbow flexion"),
    _r("wrist_r_flex", "wrist_r", _Y, -70, 80, "right wrist flexion (palm side)"),
    _r("wrist_r_deviate", "wrist_r", _Z, -30, 30, "right hand towards the front"),
    _r("hip_l_flex", "hip_l", _X, -30, 120, "left thigh forward"),
    _r("hip_l_abduct", "hip_l", _Y, -30, 70, "left thigh outwards"),
    _r("hip_l_twist", "hip_l", _Z, -40, 50, "left thigh external rotation"),
    _r("knee_l_flex", "knee_l", _NX, 0, 150, "left knee flexion"),
    _r("ankle_l_flex", "ankle_l", _X, -50, 30, "left toes up (dorsiflexion)"),
    _r("ankle_l_invert", "ankle_l", _NY, -25, 35, "left sole inwards"),
    _r("hip_r_flex", "hip_r", _X, -30, 120, "right thigh forward"),
    _r("hip_r_abduct", "hip_r", _NY, -30, 70, "right thigh outwards"),
    _r("hip_r_twist", "hip_r", _NZ, -40, 50, "right thigh external rotation"),
    _r("knee_r_flex", "knee_r", _NX, 0, 150, "right knee flexion"),
    _r("ankle_r_flex", "ankle_r", _X, -50, 30, "right toes up (dorsiflexion)"),
    _r("ankle_r_invert", "ankle_r", _Y, -25, 35, "right sole inwards"),
)
N_DOFS = len(DOFS)
DOF_NAMES: tuple[str, ...] = tuple(d.name for d in DOFS)
#: Index of the owning joint of each DOF.
DOF_JOINT: np.ndarray = np.array([JOINTS.index(d.joint) for d in DOFS])
#: Pose-vector indices of the pelvis translation.
TRANSLATION_DOFS = np.array([i for i, d in enumerate(DOFS) if d.kind == "t"])
#: Lower and upper joint limits, (39,) each.
LOWER: np.ndarray = np.array([d.lower for d in DOFS])
UPPER: np.ndarray = np.array([d.upper for d in DOFS])

assert N_DOFS == 39 and N_PARTS == 15 and N_JOINTS == len(PARENTS) == len(JOINT_PART)


def dof_index(name: str) -> int:
    """Index of a DOF in the pose vector; raises ``KeyError`` naming the valid choices."""
    try:
        return DOF_NAMES.index(name)
    except ValueError:
        raise KeyError(f"unknown DOF {name!r}; valid names: {', '.join(DOF_NAMES)}") from None


def descendants_mask() -> np.ndarray:
    """(17, 17) bool: ``mask[j, b]`` is True when bone ``b`` lies in the subtree of joint ``j``
    (``b == j`` included), i.e. when rotating joint ``j`` moves bone ``b``."""
    m = np.eye(N_JOINTS, dtype=bool)
    for b in range(N_JOINTS):
        p = PARENTS[b]
        while p >= 0:
            m[p, b] = True
            p = PARENTS[p]
    return m


@dataclass
class Skeleton:
    """A skeleton of the fixed topology above with actor-specific bone lengths.

    Attributes
    ----------
    rest_joints : (17, 3) float, metres, world positions at the rest pose.
    end_sites : dict name -> (3,) float, metres, world positions at the rest pose of the
        points in ``END_SITES`` (head top, fingertips, toes).
    """

    rest_joints: np.ndarray
    end_sites: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.rest_joints = np.asarray(self.rest_joints, dtype=np.float64)
        if self.rest_joints.shape != (N_JOINTS, 3):
            raise ValueError(
                f"Skeleton.rest_joints must have shape ({N_JOINTS}, 3), got {self.rest_joints.shape}"
            )
        unknown = set(self.end_sites) - set(END_SITES)
        if unknown:
            raise ValueError(f"Skeleton.end_sites: unknown names {sorted(unknown)}; valid: {list(END_SITES)}")
        self.end_sites = {k: np.asarray(v, dtype=np.float64).reshape(3) for k, v in self.end_sites.items()}

    @property
    def offsets(self) -> np.ndarray:
        """(17, 3) rest offset of each joint from its parent (the root's is its rest position)."""
        off = self.rest_joints.copy()
        for j, p in enumerate(PARENTS):
            if p >= 0:
                off[j] = self.rest_joints[j] - self.rest_joints[p]
        return off

    def point(self, name: str) -> np.ndarray:
        """(3,) rest position of a joint (``JOINTS``) or an end site (``END_SITES``)."""
        if name in END_SITES:
            return self.end_sites[name]
        return self.rest_joints[JOINTS.index(name)]

    def rest_pose(self) -> np.ndarray:
        """(39,) pose vector of the rest pose: all angles 0, pelvis at its rest position."""
        pose = np.zeros(N_DOFS)
        pose[TRANSLATION_DOFS] = self.rest_joints[0]
        return pose

    def stature(self) -> float:
        """Height of the rest skeleton, metres: z of the head top (rest skeletons stand
        with their soles on z = 0)."""
        top = self.end_sites.get("head_top", self.rest_joints[JOINTS.index("neck")])
        return float(top[2])

    def to_dict(self) -> dict:
        return {
            "joints": list(JOINTS),
            "rest_joints": self.rest_joints.tolist(),
            "end_sites": {k: v.tolist() for k, v in self.end_sites.items()},
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Skeleton":
        if list(d.get("joints", JOINTS)) != list(JOINTS):
            raise ValueError(f"skeleton joint list {d.get('joints')} does not match {list(JOINTS)}")
        return cls(np.asarray(d["rest_joints"]), {k: np.asarray(v) for k, v in d.get("end_sites", {}).items()})


def clamp_to_limits(poses: np.ndarray) -> np.ndarray:
    """Clip pose vectors (..., 39) to the joint limits."""
    return np.clip(poses, LOWER, UPPER)


def dof_sigma(sigma_deg: float, sigma_mm: float) -> np.ndarray:
    """(39,) per-DOF standard deviations of a pose perturbation: ``sigma_mm`` (as metres) on the
    translation DOFs, ``sigma_deg`` (as radians) on every rotation DOF."""
    return np.array([sigma_mm * 1e-3 if d.kind == "t" else np.deg2rad(sigma_deg) for d in DOFS])


def perturb_poses(poses: np.ndarray, sigma_deg: float, sigma_mm: float, rng: np.random.Generator) -> np.ndarray:
    """``clamp(poses + dof_sigma(sigma_deg, sigma_mm) * n)``, ``n ~ N(0, I)`` drawn from ``rng``
    with the shape of ``poses (..., 39)``."""
    p = np.asarray(poses, np.float64)
    return clamp_to_limits(p + rng.standard_normal(p.shape) * dof_sigma(sigma_deg, sigma_mm))


def within_limits(poses: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """(...,) bool: every DOF of the pose is inside its limits (up to ``tol``)."""
    p = np.asarray(poses)
    return np.all((p >= LOWER - tol) & (p <= UPPER + tol), axis=-1)


def check_pose_shape(poses: np.ndarray, name: str = "poses") -> np.ndarray:
    """Return ``poses`` as float64, raising a ValueError naming ``name`` unless its last axis is 39."""
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != N_DOFS:
        raise ValueError(f"{name} must have shape (..., {N_DOFS}), got {p.shape}")
    return p


def dof_table_markdown() -> str:
    """The DOF table of docs/skeleton.md, generated from :data:`DOFS` (a test keeps them equal)."""
    rows = ["| # | DOF | joint | axis (joint frame) | lower | upper | positive means |", "|---|---|---|---|---|---|---|"]
    for i, d in enumerate(DOFS):
        ax = "".join(("-" if c < 0 else "+") + "XYZ"[k] for k, c in enumerate(d.axis) if c != 0)
        if d.kind == "t":
            lo, hi = "-inf", "+inf"
        else:
            lo = "-inf" if not np.isfinite(d.lower) else f"{np.degrees(d.lower):.0f}°"
            hi = "+inf" if not np.isfinite(d.upper) else f"{np.degrees(d.upper):.0f}°"
        rows.append(f"| {i} | `{d.name}` | {d.joint} | {'translation ' if d.kind == 't' else ''}{ax} | {lo} | {hi} | {d.meaning} |")
    return "\n".join(rows)


def part_table_markdown() -> str:
    """The body-part table of docs/skeleton.md: label value, part, the joints whose bones form it."""
    rows = ["| label | part | bones (joints) |", "|---|---|---|"]
    for k, p in enumerate(PARTS):
        bones = ", ".join(j for j, jp in zip(JOINTS, JOINT_PART) if jp == k)
        rows.append(f"| {k + 1} | `{p}` | {bones} |")
    return "\n".join(rows)
