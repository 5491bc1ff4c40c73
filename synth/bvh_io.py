"""BVH motion capture files: reading, writing and the file's own forward kinematics.

Reading
-------
``read_bvh(path)`` parses the HIERARCHY (ROOT / JOINT / End Site blocks, OFFSET, CHANNELS in
any order) and the MOTION section (``Frames:``, ``Frame Time:`` and one line of numbers per
frame). CRLF and LF line endings are both accepted. Malformed input raises :class:`BvhError`
(a ``ValueError``) whose message starts with ``"<file>:<line>:"``. ``write_bvh`` writes a
:class:`BvhMotion` back (tab-indented, six decimals).

Forward kinematics (the BVH convention)
---------------------------------------
Each joint's local transform is a translation by ``OFFSET`` (plus its position channels, if it
has any — usually only the root) followed by the rotation channels composed **in the order they
are listed**, intrinsically: ``Zrotation Yrotation Xrotation`` gives ``R = Rz · Ry · Rx``
(the first listed channel is the outermost rotation). Angles are degrees, rotations
right-handed. ``x_j = x_p + R_p · (offset_j + t_j)``, ``R_j = R_p · R_local_j``.
End sites are named ``"<parent>_End"`` (``"<parent>_End2"``, ... if a joint has several).

Retargeting onto the suite skeleton is :mod:`mhhi.synth.retarget`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "BvhError",
    "BvhMotion",
    "read_bvh",
    "parse_bvh",
    "write_bvh",
    "channel_rotation",
    "euler_from_matrix",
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
