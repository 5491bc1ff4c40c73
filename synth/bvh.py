"""BVH motion capture files: reading, forward kinematics and retargeting onto the suite skeleton.

Reading
-------
``read_bvh(path)`` parses the HIERARCHY (ROOT / JOINT / End Site blocks, OFFSET, CHANNELS in
any order) and the MOTION section (``Frames:``, ``Frame Time:`` and one line of numbers per
frame). CRLF and LF line endings are both accepted. Malformed input raises :class:`BvhError`
(a ``ValueError``) whose message starts with ``"<file>:<line>:"``.

Forward kinematics (the BVH convention)
---------------------------------------
Each joint's local transform is a translation by ``OFFSET`` (plus its position channels, if it
has any — usually only the root) followed by the rotation channels composed **in the order they
are listed**, intrinsically: ``Zrotation Yrotation Xrotation`` gives ``R = Rz · Ry · Rx``
(the first listed channel is the outermost rotation). Angles are degrees, rotations
right-handed. ``x_j = x_p + R_p · (offset_j + t_j)``, ``R_j = R_p · R_local_j``.
End sites are named ``"<parent>_End"`` (``"<parent>_End2"``, ... if a joint has several).

Retargeting
-----------
``retarget`` / ``retarget_fit`` turn a BVH motion into 39-DOF suite poses (see
``mhhi/skeleton.py``). Method, per frame:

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

import os
from dataclasses import dataclass, field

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

__all__ = [
    "BvhError",
    "BvhMotion",
    "read_bvh",
    "parse_bvh",
    "write_bvh",
    "channel_rotation",
    "euler_from_matrix",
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

_ROT_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
_POS_CHANNELS = ("Xposition", "Yposition", "Zposition")
_VALID_CHANNELS = _ROT_CHANNELS + _POS_CHANNELS


class BvhError(ValueError):
    """Malformed BVH input; the message names the file and line."""


@dataclass
class BvhMotion:
    """A parsed BVH file.

    Attributes
    ----------
    names : joint names in file order (a parent precedes its children).
    parents : parent index per joint (-1 for a root).
    offsets : (J, 3) OFFSET of each joint, file units.
    channels : per joint, the tuple of its channel names in file order.
    end_sites : list of ``(name, parent_joint_index, offset (3,))``; names are ``"<parent>_End"``.
    frame_time : seconds per frame.
    motion : (T, n_channels) channel values, file order (positions in file units, angles degrees).
    source : the file name (for messages), or ``"<string>"``.
    """

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    channels: list[tuple[str, ...]]
    end_sites: list[tuple[str, int, np.ndarray]]
    frame_time: float
    motion: np.ndarray
    source: str = "<string>"
    _channel_start: list[int] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        self.offsets = np.asarray(self.offsets, dtype=np.float64).reshape(-1, 3)
        self.motion = np.asarray(self.motion, dtype=np.float64).reshape(-1, self.n_channels)
        starts, s = [], 0
        for ch in self.channels:
            starts.append(s)
            s += len(ch)
        self._channel_start = starts

    @property
    def n_joints(self) -> int:
        return len(self.names)

    @property
    def n_channels(self) -> int:
        return sum(len(c) for c in self.channels)

    @property
    def n_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def end_site_names(self) -> list[str]:
        return [e[0] for e in self.end_sites]

    def index(self, name: str) -> int:
        """Index of a joint; raises ``KeyError`` naming the joints of the file."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"{self.source}: no joint {name!r}; joints: {', '.join(self.names)}") from None

    def channel(self, joint: str, channel: str) -> np.ndarray:
        """(T,) values of one channel of one joint."""
        j = self.index(joint)
        try:
            c = self.channels[j].index(channel)
        except ValueError:
            raise KeyError(f"{self.source}: joint {joint!r} has no channel {channel!r}") from None
        return self.motion[:, self._channel_start[j] + c]

    def _fk(self, scale: float) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (T, J, 3, 3) and positions (T, J, 3) of the joints."""
        T, J = self.n_frames, self.n_joints
        rot = np.empty((T, J, 3, 3))
        pos = np.empty((T, J, 3))
        for j in range(J):
            start = self._channel_start[j]
            local_t = np.broadcast_to(self.offsets[j], (T, 3)).copy()
            local_r = np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
            for c, name in enumerate(self.channels[j]):
                v = self.motion[:, start + c]
                if name in _POS_CHANNELS:
                    local_t[:, _POS_CHANNELS.index(name)] += v
                else:
                    local_r = local_r @ channel_rotation(name, v)
            p = self.parents[j]
            if p < 0:
                rot[:, j] = local_r
                pos[:, j] = local_t * scale
            else:
                rot[:, j] = rot[:, p] @ local_r
                pos[:, j] = pos[:, p] + np.einsum("tij,tj->ti", rot[:, p], local_t) * scale
        return rot, pos

    def global_positions(self, scale: float = 1.0) -> np.ndarray:
        """(T, J, 3) world joint positions in file axes, multiplied by ``scale``."""
        return self._fk(scale)[1]

    def global_end_sites(self, scale: float = 1.0) -> np.ndarray:
        """(T, E, 3) world end-site positions in file axes (order of ``end_sites``)."""
        rot, pos = self._fk(scale)
        out = np.empty((self.n_frames, len(self.end_sites), 3))
        for e, (_, j, off) in enumerate(self.end_sites):
            out[:, e] = pos[:, j] + (rot[:, j] @ off) * scale
        return out

    def points(self, scale: float = 1.0) -> dict[str, np.ndarray]:
        """Name -> (T, 3) world position for every joint and end site."""
        rot, pos = self._fk(scale)
        out = {n: pos[:, j] for j, n in enumerate(self.names)}
        for name, j, off in self.end_sites:
            out[name] = pos[:, j] + (rot[:, j] @ off) * scale
        return out


def channel_rotation(channel: str, degrees: np.ndarray) -> np.ndarray:
    """(..., 3, 3) right-handed rotation about the axis of ``channel`` ("Xrotation", ...)."""
    a = np.deg2rad(np.asarray(degrees, dtype=np.float64))
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    if channel == "Xrotation":
        m = [[o, z, z], [z, c, -s], [z, s, c]]
    elif channel == "Yrotation":
        m = [[c, z, s], [z, o, z], [-s, z, c]]
    elif channel == "Zrotation":
        m = [[c, -s, z], [s, c, z], [z, z, o]]
    else:
        raise ValueError(f"not a rotation channel: {channel!r}")
    return np.stack([np.stack(r, -1) for r in m], -2)


def euler_from_matrix(R: np.ndarray, order: str = "ZYX") -> np.ndarray:
    """Intrinsic Euler angles, degrees, of rotation matrices (..., 3, 3) for a BVH channel order
    such as ``"ZYX"`` (``R = Rz(a) Ry(b) Rx(c)``, returns ``(..., 3)`` = ``(a, b, c)``).

    Only Tait-Bryan orders (three distinct axes) are supported.
    """
    order = order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"order must be a permutation of XYZ, got {order!r}")
    i, j, k = ("XYZ".index(a) for a in order)
    R = np.asarray(R, dtype=np.float64)
    # sign of the permutation (i, j, k): +1 for cyclic orders
    sgn = 1.0 if (j - i) % 3 == 1 else -1.0
    # For R = R_i(a) R_j(b) R_k(c): R[i, k] = sgn * sin(b)
    b = np.arcsin(np.clip(sgn * R[..., i, k], -1.0, 1.0))
    a = np.arctan2(-sgn * R[..., j, k], R[..., k, k])
    c = np.arctan2(-sgn * R[..., i, j], R[..., i, i])
    return np.rad2deg(np.stack([a, b, c], -1))


# ----------------------------------------------------------------------------- parsing


def read_bvh(path: str | os.PathLike) -> BvhMotion:
    """Read a BVH file (CRLF or LF). Raises :class:`BvhError` naming the file and line."""
    path = os.fspath(path)
    with open(path, "rb") as f:
        data = f.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return parse_bvh(text, source=path)


def parse_bvh(text: str, source: str = "<string>") -> BvhMotion:
    """Parse BVH text; ``source`` names the input in error messages."""
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")

    def err(lineno: int, msg: str) -> BvhError:
        return BvhError(f"{source}:{lineno}: {msg}")

    # Tokens of the hierarchy, with line numbers, up to the MOTION line.
    tokens: list[tuple[str, int]] = []
    motion_line = None
    for n, line in enumerate(lines, start=1):
        stripped = line.strip()
        if stripped.upper() == "MOTION" or stripped.upper().startswith("MOTION "):
            motion_line = n
            break
        for tok in stripped.replace("{", " { ").replace("}", " } ").split():
            tokens.append((tok, n))
    last_line = len(lines)
    if motion_line is None:
        raise err(last_line, "missing MOTION section")

    pos = 0

    def peek() -> tuple[str, int]:
        if pos >= len(tokens):
            return ("", motion_line)
        return tokens[pos]

    def take(expected: str | None = None) -> tuple[str, int]:
        nonlocal pos
        tok, ln = peek()
        if tok == "":
            raise err(ln, f"unexpected end of HIERARCHY (expected {expected or 'more input'})")
        if expected is not None and tok.upper() != expected.upper():
            raise err(ln, f"expected {expected!r}, got {tok!r}")
        pos += 1
        return tok, ln

    def take_float() -> float:
        tok, ln = take()
        try:
            return float(tok)
        except ValueError:
            raise err(ln, f"expected a number, got {tok!r}") from None

    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    end_sites: list[tuple[str, int, np.ndarray]] = []

    def parse_joint(parent: int) -> None:
        # after ROOT/JOINT keyword
        name_tok, ln = take()
        if name_tok in ("{", "}"):
            raise err(ln, "joint name missing")
        idx = len(names)
        names.append(name_tok)
        parents.append(parent)
        offsets.append([0.0, 0.0, 0.0])
        channels.append(())
        take("{")
        seen_offset = False
        while True:
            tok, ln = peek()
            key = tok.upper()
            if key == "OFFSET":
                take()
                offsets[idx] = [take_float() for _ in range(3)]
                seen_offset = True
            elif key == "CHANNELS":
                take()
                ctok, cln = take()
                try:
                    nch = int(ctok)
                except ValueError:
                    raise err(cln, f"expected a channel count, got {ctok!r}") from None
                chs = []
                for _ in range(nch):
                    c, chln = take()
                    canon = {v.upper(): v for v in _VALID_CHANNELS}.get(c.upper())
                    if canon is None:
                        raise err(chln, f"unknown channel name {c!r} for joint {name_tok!r}; valid: {', '.join(_VALID_CHANNELS)}")
                    chs.append(canon)
                if len(set(chs)) != len(chs):
                    raise err(cln, f"joint {name_tok!r} lists a channel twice: {chs}")
                channels[idx] = tuple(chs)
            elif key == "JOINT":
                take()
                parse_joint(idx)
            elif key == "END":
                take()
                take("Site")
                take("{")
                off = np.zeros(3)
                while peek()[0] != "}":
                    t2, l2 = take()
                    if t2.upper() != "OFFSET":
                        raise err(l2, f"unexpected {t2!r} in End Site of {name_tok!r}")
                    off = np.array([take_float() for _ in range(3)])
                take("}")
                count = sum(1 for e in end_sites if e[1] == idx)
                ename = f"{name_tok}_End" + (str(count + 1) if count else "")
                end_sites.append((ename, idx, off))
            elif key == "}":
                take()
                break
            elif key == "":
                raise err(ln, f"unexpected end of HIERARCHY inside joint {name_tok!r} (missing '}}')")
            else:
                raise err(ln, f"unexpected {tok!r} in joint {name_tok!r}")
        if not seen_offset:
            raise err(ln, f"joint {name_tok!r} has no OFFSET")

    tok, ln = peek()
    if tok.upper() != "HIERARCHY":
        raise err(ln if tok else 1, f"expected 'HIERARCHY', got {tok!r}")
    take()
    while pos < len(tokens):
        tok, ln = take()
        if tok.upper() != "ROOT":
            raise err(ln, f"expected 'ROOT', got {tok!r}")
        parse_joint(-1)
    if not names:
        raise err(motion_line, "HIERARCHY defines no joint")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise err(motion_line, f"duplicate joint names {dup}")

    n_channels = sum(len(c) for c in channels)

    # MOTION header
    n = motion_line
    header: dict[str, tuple[str, int]] = {}
    while len(header) < 2:
        n += 1
        if n > last_line:
            raise err(last_line, "MOTION section lacks 'Frames:' / 'Frame Time:'")
        s = lines[n - 1].strip()
        if not s:
            continue
        low = s.lower()
        if low.startswith("frames:"):
            header["frames"] = (s.split(":", 1)[1].strip(), n)
        elif low.startswith("frame time:"):
            header["time"] = (s.split(":", 1)[1].strip(), n)
        else:
            raise err(n, f"expected 'Frames:' or 'Frame Time:', got {s[:40]!r}")
    try:
        n_frames = int(header["frames"][0])
    except ValueError:
        raise err(header["frames"][1], f"bad frame count {header['frames'][0]!r}") from None
    try:
        frame_time = float(header["time"][0])
    except ValueError:
        raise err(header["time"][1], f"bad frame time {header['time'][0]!r}") from None
    if n_frames < 0 or not frame_time > 0:
        raise err(header["time"][1], f"need Frames >= 0 and Frame Time > 0, got {n_frames}, {frame_time}")

    rows = []
    for m in range(n, last_line):
        s = lines[m].strip()
        if not s:
            continue
        parts = s.split()
        if len(parts) != n_channels:
            raise err(m + 1, f"motion line has {len(parts)} values, the hierarchy declares {n_channels} channels")
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            bad = next(p for p in parts if not _is_float(p))
            raise err(m + 1, f"non-numeric motion value {bad!r}") from None
    if len(rows) != n_frames:
        raise err(last_line, f"'Frames: {n_frames}' but the file holds {len(rows)} motion lines")
    motion = np.array(rows, dtype=np.float64).reshape(n_frames, n_channels)
    return BvhMotion(names, parents, np.array(offsets), channels, end_sites, frame_time, motion, source)


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def write_bvh(path: str | os.PathLike, motion: BvhMotion, *, newline: str = "\n") -> None:
    """Write ``motion`` as a BVH file (``newline`` "\\n" or "\\r\\n")."""
    out: list[str] = ["HIERARCHY"]
    children = {j: [c for c in range(motion.n_joints) if motion.parents[c] == j] for j in range(motion.n_joints)}

    def emit(j: int, depth: int) -> None:
        ind = "\t" * depth
        kw = "ROOT" if motion.parents[j] < 0 else "JOINT"
        out.append(f"{ind}{kw} {motion.names[j]}")
        out.append(f"{ind}{{")
        out.append(f"{ind}\tOFFSET " + " ".join(f"{v:.6f}" for v in motion.offsets[j]))
        ch = motion.channels[j]
        out.append(f"{ind}\tCHANNELS {len(ch)}" + "".join(" " + c for c in ch))
        for c in children[j]:
            emit(c, depth + 1)
        for _, pj, off in motion.end_sites:
            if pj == j:
                out.extend([f"{ind}\tEnd Site", f"{ind}\t{{", f"{ind}\t\tOFFSET " + " ".join(f"{v:.6f}" for v in off), f"{ind}\t}}"])
        out.append(f"{ind}}}")

    for j in range(motion.n_joints):
        if motion.parents[j] < 0:
            emit(j, 0)
    out += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {motion.frame_time:.7f}"]
    out += [" ".join(f"{v:.6f}" for v in row) for row in motion.motion]
    with open(path, "w", newline="") as f:
        f.write(newline.join(out) + newline)


# ----------------------------------------------------------------------------- retargeting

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
