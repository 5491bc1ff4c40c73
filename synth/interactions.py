"""Parametric two-person interactions: ``generate_interaction(name, actors, n_frames, ...)``.

Each generator is a smooth function of time built from a few keyframe windows
(smoothstep ramps) and sinusoids; seeded random variation (tempo, amplitudes, phases,
facing direction, a small offset of the pair) comes from one ``np.random.default_rng(seed)``.
Hands are placed with a small damped-least-squares inverse kinematics on the arm
(shoulder raise / swing / elbow, finite-difference Jacobian, clipped to the joint limits),
all frames at once.

Pipeline per clip: body and leg motion in a local frame (A at -X facing +X, B at +X facing
-X) -> each person grounded per frame (pelvis z set so the lowest skinned vertex touches
z = 0) -> arms by IK towards hand targets -> the whole pair rotated about Z by a random
facing angle and shifted -> joint limits clamped -> interpenetration resolved
(:func:`mhhi.synth.contact.resolve_by_separation`, tolerance
:data:`mhhi.synth.contact.PENETRATION_TOLERANCE`) -> depth and minimum surface distance measured
on the final poses (``MotionClip.penetration_mm``, ``MotionClip.contact_mm``).

Implemented so far: ``handshake`` (right hands clasped and shaken, A pats B's right shoulder with
the left hand), ``dance`` (two-hand hold with a side-to-side sway; B turns a full circle
under the raised joined hands while the other hands let go and rejoin), ``walk-around``
(both walk a circle around their common centre, facing along the walk), ``hug`` (walk in,
lean in from the ankles until the chests touch, the gap found from the two bodies' front
profiles; the taller person (A on a tie) opens the arms high and wraps them over the
partner's shoulders, the other opens low and wide and wraps round the partner's waist, so
the arms pass at different heights; the hold arm angles are searched once against the
partner's skinned body (wrist near a target on the back, arm outside the partner, hand on
the back), wrists pushed away where the bodies still interpenetrate; a slow sway of the
pair; release at the end of clips of >= 2.4 s), ``martial-arts`` (seeded
exchanges, the attacker alternating: a straight punch by IK at the partner's face, blocked
by the partner's forearm raised across the punch line, or a front kick, hip flexion with
a knee chamber and extension towards the midsection, while the partner steps back; the
supporting foot grounded), ``leapfrog`` (B crouches, hands on the knees; A runs up,
puts both hands on B's back, vaults with the legs astride and lands in front of B: A is
grounded only before take-off and after landing, the pelvis follows a parabola in between
whose apex is raised until A's body, arms aside, passes above B's with ``clearance``; from
just before take-off into the flight A bends far forward (``plant_lean_deg``) with the palms
flat on B's back (``palm_deg``), lifted where the fingers would sink into it, then swings
the arms out to the sides).
Recorded motion: ``bvh`` (not in :data:`INTERACTIONS`). Hands cannot pronate in this
skeleton, so "holding hands" stacks the two palm-down hands, palms overlapping, A's on top.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d

from mhhi.skeleton import JOINTS, LOWER, PARTS, UPPER, clamp_to_limits, dof_index

from .contact import PENETRATION_TOLERANCE, interpenetration, measure, resolve_by_separation

__all__ = ["MotionClip", "Interaction", "INTERACTIONS", "generate_interaction", "PENETRATION_TOLERANCE"]


@dataclass
class MotionClip:
    """A generated two-person clip.

    poses : (T, 2, 39) float64 pose vectors of actors[0] and actors[1].
    penetration_mm : (T,) interpenetration depth per frame after resolution (mm, >= 0).
    contact_mm : (T,) minimum surface distance between the bodies per frame (mm; negative,
        = -penetration, when they interpenetrate).
    """

    name: str
    poses: np.ndarray
    fps: float
    seed: int
    params: dict
    penetration_mm: np.ndarray
    contact_mm: np.ndarray


@dataclass(frozen=True)
class Interaction:
    name: str
    generate: Callable
    defaults: dict = field(default_factory=dict)
    contact: bool = True  # the two bodies touch on some frames
    doc: str = ""


D = dof_index


# ----------------------------------------------------------------------------- helpers
def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def _window(t, t0, t1, ramp):
    """Smooth 0 -> 1 (from t0 over ``ramp`` s) -> 0 (ending at t1)."""
    return _smoothstep((t - t0) / ramp) * (1 - _smoothstep((t - (t1 - ramp)) / ramp))


def _base_pose(actor, T):
    """(T, 39) standing pose, arms hanging slightly forward, elbows a little bent."""
    p = np.repeat(actor.rest_pose()[None], T, 0)
    for s in "lr":
        p[:, D(f"shoulder_{s}_raise")] = np.deg2rad(-78)
        p[:, D(f"shoulder_{s}_swing")] = np.deg2rad(8)
        p[:, D(f"elbow_{s}_flex")] = np.deg2rad(15)
    return p


def _ground(actor, poses):
    """Set pelvis z per frame so the lowest skinned vertex is at z = 0."""
    out = clamp_to_limits(poses)
    v = actor.skin(out)
    out[:, D("pelvis_tz")] -= v[..., 2].min(axis=-1)
    return out


_ARM = {s: [D(f"shoulder_{s}_raise"), D(f"shoulder_{s}_swing"), D(f"elbow_{s}_flex"), D(f"shoulder_{s}_twist")] for s in "lr"}
#: IK pull of each arm DOF towards its reference trajectory (raise, swing, elbow, twist).
_IK_PRIOR = np.array([2e-3, 2e-3, 2e-3, 2e-2])  # m^2 / rad^2


def _wrist(actor, poses, side):
    return actor.joints(poses)[..., JOINTS.index(f"wrist_{side}"), :]


def _ik(actor, poses, side, targets, iterations=30, init=(-45.0, 40.0, 50.0, 0.0), ref=None):
    """Move the ``side`` arm (shoulder raise, swing, twist, elbow) so the wrist reaches
    ``targets (T, 3)``; all frames at once.

    Each frame minimises ``|wrist - target|^2 + sum_k mu_k (q_k - ref_k)^2`` (Gauss-Newton,
    finite-difference Jacobian, each step clipped to the limits) where ``ref`` (T, 4) radians
    is a designed arm trajectory (default: the constant ``init`` forward reach, degrees
    raise/swing/elbow/twist) and the start. The weak pull towards a smooth reference keeps
    every frame on one IK branch, so the arm moves smoothly and does not flip through the
    shoulder's Euler singularity (swing = 90 deg).
    """
    P = poses.copy()
    T = len(P)
    dofs = _ARM[side]
    k = len(dofs)
    lo, hi = LOWER[dofs], UPPER[dofs]
    eps = 1e-5
    if ref is None:
        ref = np.repeat(np.deg2rad(np.asarray(init, dtype=np.float64))[None], T, 0)
    ref = np.clip(ref, lo, hi)
    mu = np.diag(_IK_PRIOR)
    P[:, dofs] = ref
    for _ in range(iterations):
        x = _wrist(actor, P, side)
        r = targets - x
        Q = np.repeat(P[:, None], k, 1)
        Q[:, np.arange(k), dofs] += eps
        J = np.swapaxes((_wrist(actor, Q, side) - x[:, None]) / eps, 1, 2)  # (T, 3, k)
        Jt = np.swapaxes(J, 1, 2)
        dev = P[:, dofs] - ref
        step = np.linalg.solve(Jt @ J + mu, (Jt @ r[..., None])[..., 0:1] - (dev @ mu)[..., None])[..., 0]
        P[:, dofs] = np.clip(P[:, dofs] + np.clip(step, -0.2, 0.2), lo, hi)
        if np.max(np.abs(step)) < 1e-6:
            break
    # continuity sweep: a frame that landed on another branch than its predecessor (an angle
    # jump > 0.12 rad per frame) is solved again warm-started from the previous frame
    for f in range(1, T):
        if np.max(np.abs(P[f, dofs] - P[f - 1, dofs])) <= 0.12:
            continue
        q = P[f:f + 1].copy()
        q[0, dofs] = P[f - 1, dofs]
        for _ in range(iterations):
            x = _wrist(actor, q, side)
            r = targets[f:f + 1] - x
            Q = np.repeat(q[:, None], k, 1)
            Q[:, np.arange(k), dofs] += eps
            J = np.swapaxes((_wrist(actor, Q, side) - x[:, None]) / eps, 1, 2)[0]
            dev = q[0, dofs] - P[f - 1, dofs]  # pull towards the previous frame this time
            step = np.linalg.solve(J.T @ J + mu, J.T @ r[0] - mu @ dev)
            q[0, dofs] = np.clip(q[0, dofs] + np.clip(step, -0.2, 0.2), lo, hi)
            if np.max(np.abs(step)) < 1e-6:
                break
        if np.max(np.abs(q[0, dofs] - P[f - 1, dofs])) < np.max(np.abs(P[f, dofs] - P[f - 1, dofs])):
            P[f, dofs] = q[0, dofs]
    return P


def _lift_until_clear(actors, pb, arms_a, rounds=3):
    """Solve A's arms with ``arms_a(lift)`` -> (T, 39) (``lift`` (T,) metres added to the
    height of A's hand targets), raising the hands where the bodies interpenetrate by more
    than 60% of the tolerance; a smoothed lift keeps the motion smooth."""
    from scipy.ndimage import maximum_filter1d, uniform_filter1d

    lift = np.zeros(len(pb))
    for _ in range(rounds):
        pa = arms_a(lift)
        depth, _ = measure(actors, np.stack([pa, pb], 1))
        excess = np.maximum(depth - 0.6 * PENETRATION_TOLERANCE, 0.0)
        if not excess.any():
            break
        add = uniform_filter1d(maximum_filter1d(1.5 * excess + 0.003 * (excess > 0), 9, mode="nearest"), 9, mode="nearest")
        lift = lift + add
    return pa


def _place(poses, theta, offset):
    """Rotate the pair (T, 2, 39) about the world Z axis through the origin by ``theta`` and shift."""
    out = poses.copy()
    c, s = np.cos(theta), np.sin(theta)
    x, y = poses[..., 0], poses[..., 1]
    out[..., 0] = c * x - s * y + offset[0]
    out[..., 1] = s * x + c * y + offset[1]
    out[..., D("pelvis_yaw")] += theta
    return out


def _facing(actors, T, gap):
    """Local frame: A at (-gap/2, 0) facing +X, B at (+gap/2, 0) facing -X."""
    pa, pb = _base_pose(actors[0], T), _base_pose(actors[1], T)
    pa[:, 0], pa[:, 1], pa[:, D("pelvis_yaw")] = -gap / 2, 0.0, -np.pi / 2
    pb[:, 0], pb[:, 1], pb[:, D("pelvis_yaw")] = gap / 2, 0.0, np.pi / 2
    return pa, pb


def _arm_length(actor, side):
    j = actor.skeleton.rest_joints
    return float(np.linalg.norm(j[JOINTS.index(f"wrist_{side}")] - j[JOINTS.index(f"shoulder_{side}")]))


def _clasp(point, forward_a):
    """Wrist targets of two palm-down hands held palms overlapping at ``point (T, 3)``: A's
    (pointing along ``forward_a``) on top. Returns (target_a, target_b)."""
    f = np.asarray(forward_a, dtype=np.float64)
    up = np.array([0.0, 0.0, 1.0])
    return point - 0.075 * f + 0.02 * up, point + 0.075 * f - 0.02 * up


def _breathe(P, t, rng, amp_deg=2.0):
    """Small seeded spine / neck motion so nobody stands frozen."""
    ph = rng.uniform(0, 2 * np.pi, 3)
    P[:, D("spine_flex")] += np.deg2rad(amp_deg) * np.sin(2 * np.pi * 0.3 * t + ph[0])
    P[:, D("spine_twist")] += np.deg2rad(amp_deg) * np.sin(2 * np.pi * 0.23 * t + ph[1])
    P[:, D("neck_flex")] += np.deg2rad(amp_deg) * np.sin(2 * np.pi * 0.27 * t + ph[2])
    return P


# ----------------------------------------------------------------------------- generators
def _handshake(actors, t, rng, params):
    a, b = actors
    T = len(t)
    tempo = rng.uniform(0.85, 1.15)
    reach = 0.55 * (_arm_length(a, "r") + _arm_length(b, "r"))
    gap = params["gap"] if params["gap"] is not None else reach * rng.uniform(1.05, 1.2)
    pa, pb = _facing(actors, T, gap)
    pa, pb = _breathe(pa, t, rng), _breathe(pb, t, rng)
    for p in (pa, pb):  # slight lean towards the partner
        p[:, D("spine_flex")] += np.deg2rad(rng.uniform(3, 8))
    pa, pb = _ground(a, pa), _ground(b, pb)
    # right hands: reach in, shake, hold
    sh = [a.skeleton.rest_joints[JOINTS.index("shoulder_r"), 2], b.skeleton.rest_joints[JOINTS.index("shoulder_r"), 2]]
    h = min(sh) - 0.38 + rng.uniform(-0.03, 0.03)
    w = _smoothstep((t - 0.05) / (0.6 / tempo))
    f = params["shake_hz"] * tempo
    amp = rng.uniform(0.025, 0.045)
    shake = amp * np.sin(2 * np.pi * f * (t - 0.3) + rng.uniform(-0.3, 0.3)) * _smoothstep((t - 0.3) / 0.3)
    mid = np.stack([np.full(T, rng.uniform(-0.03, 0.03)), np.full(T, rng.uniform(-0.03, 0.03)), h + shake], 1)
    ta, tb = _clasp(mid, [1.0, 0.0, 0.0])
    da, db = _wrist(a, pa, "r"), _wrist(b, pb, "r")
    pb = _ik(b, pb, "r", (1 - w)[:, None] * db + w[:, None] * tb)
    pa0 = pa
    up = np.array([0.0, 0.0, 1.0])
    if params["pat"]:
        # A's left hand pats B's right shoulder: window from early in the clip
        dur = t[-1] + (t[1] - t[0])
        t0 = min(0.3, 0.2 * dur)
        t1 = max(dur, t0 + 2.0 / tempo) if dur < 3.0 else t0 + 2.0 / tempo  # short clips end mid-pat
        wp = _window(t, t0, t1, 0.6 / tempo)
        shoulder = b.joints(pb)[:, JOINTS.index("shoulder_r")]
        pats = 0.035 * (0.5 - 0.5 * np.cos(2 * np.pi * 2.5 * tempo * (t - t0)))
        target = shoulder + np.array([-0.03, 0.0, 0.0]) + np.stack([np.zeros(T), np.zeros(T), 0.085 + pats], 1)
        dl = _wrist(a, pa0, "l")

    def arms_a(lift):
        p = _ik(a, pa0, "r", (1 - w)[:, None] * da + w[:, None] * (ta + lift[:, None] * up))
        if params["pat"]:
            p = _ik(a, p, "l", (1 - wp)[:, None] * dl + wp[:, None] * (target + lift[:, None] * up), init=(-60.0, 60.0, 40.0, 0.0))
        return p

    pa = _lift_until_clear(actors, pb, arms_a)
    return np.stack([pa, pb], 1)


def _dance(actors, t, rng, params):
    a, b = actors
    T = len(t)
    if not params["bpm"] > 0:
        raise ValueError(f"dance: bpm must be > 0, got {params['bpm']}")
    tempo = params["bpm"] / 60.0 * rng.uniform(0.9, 1.1)  # beats per second
    gap = 0.5 * (_arm_length(a, "l") + _arm_length(b, "r")) * rng.uniform(0.95, 1.05)
    pa, pb = _facing(actors, T, gap)
    # sway: both step side to side together (one sway cycle = 2 beats), weight shift in the knees
    sway_amp = rng.uniform(0.05, 0.09)
    ph = rng.uniform(0, 2 * np.pi)
    sway = sway_amp * np.sin(np.pi * tempo * t + ph)
    for p, sgn in ((pa, 1.0), (pb, 1.0)):
        p[:, 1] += sgn * sway
        p[:, D("pelvis_roll")] += np.deg2rad(3.0) * np.sin(np.pi * tempo * t + ph)
        bounce = np.deg2rad(rng.uniform(6, 12)) * (0.5 - 0.5 * np.cos(2 * np.pi * tempo * t))
        for s in "lr":
            p[:, D(f"knee_{s}_flex")] += bounce + np.deg2rad(4)
            p[:, D(f"hip_{s}_flex")] += 0.5 * bounce + np.deg2rad(2)
            p[:, D(f"ankle_{s}_flex")] -= 0.5 * bounce
    # B turns a full circle under the raised joined hands (A's left, B's right)
    t_turn0 = params["turn_start"]
    turn_dur = 4.0 / tempo  # four beats
    ramp = 0.45
    w_up = _window(t, t_turn0, t_turn0 + turn_dur + 2 * ramp, ramp)
    turn = _smoothstep((t - t_turn0 - ramp) / turn_dur)
    pb[:, D("pelvis_yaw")] += 2 * np.pi * turn * (1 if params["turn"] else 0)
    pa, pb = _ground(a, pa), _ground(b, pb)
    # B's arms follow designed angle keyframes (hold in front; right arm raised overhead
    # during the turn); A's hands follow B's by IK, A's hand on top.
    deg = np.deg2rad
    w_hold = 1 - _window(t, t_turn0 - 0.15, t_turn0 + turn_dur + 2 * ramp + 0.15, ramp)
    if not params["turn"]:
        w_up, w_hold = np.zeros(T), np.ones(T)
    hold = np.array([-50.0, 45.0, 45.0, 0.0]) + rng.uniform(-4, 4, 4) * [1, 1, 1, 0]
    up = np.array([65.0, 25.0, 50.0, 0.0])
    dofs_r, dofs_l = _ARM["r"], _ARM["l"]
    rest_arm = pb[0, dofs_r]
    ang_r = deg(hold)[None] * (1 - w_up)[:, None] + deg(up)[None] * w_up[:, None]
    pb[:, dofs_r] = ang_r
    pb[:, dofs_l] = rest_arm[None] * (1 - w_hold)[:, None] + deg(hold)[None] * w_hold[:, None]
    pb = clamp_to_limits(pb)
    above = np.array([50.0, 35.0, 40.0, 0.0])  # A's left arm reaching forward-up
    ref_l = deg(hold)[None] * (1 - w_up)[:, None] + deg(above)[None] * w_up[:, None]
    ref_r = rest_arm[None] * (1 - w_hold)[:, None] + deg(hold)[None] * w_hold[:, None]
    up_v = np.array([0.0, 0.0, 1.0])
    pa0 = pa

    def arms_a(lift):
        lv = lift[:, None] * up_v
        p = _ik(a, pa0, "l", _wrist(b, pb, "r") + 0.045 * up_v + lv, ref=ref_l)
        da = _wrist(a, p, "r")
        tgt = _wrist(b, pb, "l") + 0.045 * up_v + lv
        return _ik(a, p, "r", (1 - w_hold)[:, None] * da + w_hold[:, None] * tgt, ref=ref_r)

    pa = _lift_until_clear(actors, pb, arms_a)
    return np.stack([pa, pb], 1)


def _walk_around(actors, t, rng, params):
    T = len(t)
    R = params["radius"] * rng.uniform(0.9, 1.1)
    speed = params["speed"] * rng.uniform(0.85, 1.15)
    omega = speed / R * (1 if rng.uniform() < 0.5 else -1)
    phi0 = rng.uniform(0, 2 * np.pi)
    cadence = speed / 0.65 * rng.uniform(0.9, 1.1)  # gait cycles per second (stride ~1.3 m)
    out = []
    for k, actor in enumerate(actors):
        p = _base_pose(actor, T)
        ang = phi0 + np.pi * k + omega * t
        p[:, 0], p[:, 1] = R * np.cos(ang), R * np.sin(ang)
        # walk direction is the circle's tangent; rest facing is +Y, yaw turns it
        heading = ang + np.sign(omega) * np.pi / 2
        p[:, D("pelvis_yaw")] = heading - np.pi / 2
        g = 2 * np.pi * cadence * t + rng.uniform(0, 2 * np.pi)
        hip = np.deg2rad(rng.uniform(18, 24))
        for s, sh in (("l", 0.0), ("r", np.pi)):
            ph = g + sh
            p[:, D(f"hip_{s}_flex")] = np.deg2rad(4) + hip * np.sin(ph)
            p[:, D(f"knee_{s}_flex")] = np.deg2rad(6) + np.deg2rad(28) * (0.5 + 0.5 * np.sin(ph + 0.45 * np.pi)) ** 2
            p[:, D(f"ankle_{s}_flex")] = np.deg2rad(5) * np.sin(ph - 0.3 * np.pi)
            # arms swing opposite to the leg of the same side
            p[:, D(f"shoulder_{s}_swing")] = np.deg2rad(8) - np.deg2rad(rng.uniform(12, 20)) * np.sin(ph)
        p[:, D("pelvis_roll")] = np.deg2rad(2) * np.sin(g)
        p[:, D("spine_twist")] = np.deg2rad(4) * np.sin(g)
        # look at the partner now and then
        p[:, D("neck_twist")] = np.sign(omega) * np.deg2rad(rng.uniform(20, 45)) * (0.5 + 0.5 * np.sin(0.5 * t + rng.uniform(0, 6)))
        out.append(_ground(actor, clamp_to_limits(p)))
    return np.stack(out, 1)


def _heading(poses):
    """Facing (forward) and right unit vectors (T, 3) of poses (T, 39) (rest faces +Y, right +X)."""
    yaw = poses[:, D("pelvis_yaw")]
    z = np.zeros(len(poses))
    return np.stack([-np.sin(yaw), np.cos(yaw), z], 1), np.stack([np.cos(yaw), np.sin(yaw), z], 1)


def _part_vertices(actor, pose, parts):
    """Vertices of body ``parts`` of ``actor`` at ``pose`` (39,) with the pelvis moved to x = y = 0."""
    p = np.array(pose, dtype=np.float64)
    p[:2] = 0.0
    v = actor.skin(p[None])[0]
    return v[np.isin(actor.vertex_parts, [PARTS.index(n) for n in parts])]


def _touch_gap(actors, pa, pb, parts=("pelvis", "torso", "head", "thigh_l", "thigh_r")):
    """Pelvis distance along X at which A (facing +X, pose ``pa`` (39,)) and B (facing -X,
    ``pb``) first touch with ``parts``: the largest sum of their front extents over 2 cm (y, z)
    cells that both occupy."""
    ext = []
    for actor, pose, sgn in ((actors[0], pa, 1.0), (actors[1], pb, -1.0)):
        v = _part_vertices(actor, pose, parts)
        key = np.round(v[:, 1] / 0.02).astype(np.int64) * 100000 + np.round(v[:, 2] / 0.02).astype(np.int64)
        order = np.argsort(key)
        k, x = key[order], sgn * v[order, 0]
        starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
        ext.append(dict(zip(k[starts], np.maximum.reduceat(x, starts))))
    common = ext[0].keys() & ext[1].keys()
    return max(ext[0][c] + ext[1][c] for c in common)


def _back_depth(actor, lo="spine", hi="neck"):
    """Distance (m) from the spine-neck line back to the skin of the back, at rest."""
    j = actor.skeleton.rest_joints
    z0, z1 = j[JOINTS.index(lo), 2], j[JOINTS.index(hi), 2]
    v = actor.vertices[actor.vertex_parts == PARTS.index("torso")]
    v = v[(v[:, 2] > z0) & (v[:, 2] < z1) & (np.abs(v[:, 0]) < 0.06)]
    return float(j[JOINTS.index(lo), 1] - v[:, 1].min())


def _clear_pair(actors, solve, rounds=3):
    """:func:`_lift_until_clear` for both people: ``solve(push)`` -> (pa, pb), ``push`` (T,)
    metres moving the hand targets away from the partner's body, grown (smoothed in time)
    where the bodies interpenetrate by more than 60% of the tolerance."""
    from scipy.ndimage import maximum_filter1d, uniform_filter1d

    push = None
    for _ in range(rounds):
        pa, pb = solve(push)
        push = np.zeros(len(pa)) if push is None else push
        depth, _ = measure(actors, np.stack([pa, pb], 1))
        excess = np.maximum(depth - 0.6 * PENETRATION_TOLERANCE, 0.0)
        if not excess.any():
            break
        push = push + uniform_filter1d(maximum_filter1d(1.5 * excess + 0.003 * (excess > 0), 9, mode="nearest"), 9, mode="nearest")
    return pa, pb


def _arm_radii(actor, side):
    """Radii (m) of ``actor``'s upper arm, forearm and hand about their bones at rest (85th
    percentile of the vertices' distances to the bone segment)."""
    j = actor.skeleton.rest_joints
    ch = [JOINTS.index(f"{n}_{side}") for n in ("shoulder", "elbow", "wrist")]
    out = []
    for (p0, p1), part in zip(((j[ch[0]], j[ch[1]]), (j[ch[1]], j[ch[2]]), (j[ch[2]], 2 * j[ch[2]] - j[ch[1]])),
                              ("upper_arm", "forearm", "hand")):
        v = actor.vertices[actor.vertex_parts == PARTS.index(f"{part}_{side}")]
        d = p1 - p0
        s = np.clip((v - p0) @ d / (d @ d), 0, 1)
        out.append(float(np.percentile(np.linalg.norm(v - p0 - s[:, None] * d, axis=1), 85)))
    return out


def _arm_points(J, side, n=8):
    """(G, 3n, 3) points along the upper arm, forearm and hand (0.45 forearm lengths past the
    wrist) of joint sets ``J (G, 17, 3)``; returns the points and the segment index of each."""
    s, e, w = (J[:, JOINTS.index(f"{k}_{side}")] for k in ("shoulder", "elbow", "wrist"))
    h = w + 0.45 * (w - e)
    f = np.linspace(0.15, 1.0, n)[None, :, None]
    pts = np.concatenate([s[:, None] + f * (e - s)[:, None], e[:, None] + f * (w - e)[:, None], w[:, None] + f * (h - w)[:, None]], 1)
    return pts, np.repeat(np.arange(3), n)


def _hold_arm(me, pose, side, verts, normals, target, pref, clearance=-0.002):
    """Arm angles (raise, swing, elbow, twist; radians, (4,)) of ``me`` at ``pose`` (39,) for a
    hug hold: the wrist near ``target`` (3,) with the arm ``clearance`` outside the partner's
    surface ``verts``/``normals`` (N, 3), near the designed ``pref`` (4,). A coarse grid
    search with the arm as capsules (:func:`_arm_radii`), then a local refinement with the
    skinned vertices of the arm."""
    from scipy.spatial import cKDTree

    from mhhi.skinning import skin_vertices

    dofs = _ARM[side]
    lo, hi = LOWER[dofs], UPPER[dofs]
    rad3 = _arm_radii(me, side)
    rad = np.repeat(np.asarray(rad3), 8) + 0.01
    arm = np.flatnonzero(np.isin(me.vertex_parts, [PARTS.index(f"{p}_{side}") for p in ("upper_arm", "forearm", "hand")]))[::2]
    is_hand = me.vertex_parts[arm] == PARTS.index(f"hand_{side}")
    sh = me.joints(pose[None])[0, JOINTS.index(f"shoulder_{side}")]
    within = np.linalg.norm(verts - sh, axis=1) < 1.1 * _arm_length(me, side) + 0.2  # the partner within reach
    verts, normals = verts[within], normals[within]
    tree = cKDTree(verts, balanced_tree=False, compact_nodes=False)

    def signed(pts):
        d, i = tree.query(pts.reshape(-1, 3), distance_upper_bound=0.1)
        far = ~np.isfinite(d)  # farther than 10 cm from the surface: taken as outside
        i = np.minimum(i, len(verts) - 1)
        inside = (np.einsum("ij,ij->i", pts.reshape(-1, 3) - verts[i], normals[i]) < 0) & ~far
        return np.where(far, 0.1, np.where(inside, -d, d)).reshape(pts.shape[:-1])

    def cost(Q, exact):
        P = np.repeat(pose[None], len(Q), 0)
        P[:, dofs] = Q
        J = me.joints(P)
        on_back = 0.0
        if exact:
            sd = signed(skin_vertices(me.skeleton, me.weights[arm], me.vertices[arm], P, method=me.skinning))
            pen = np.maximum(clearance - sd, 0.0)
            on_back = np.maximum(sd[:, is_hand].min(1) - 0.005, 0.0) ** 2  # the hand lies on the partner
            # and the partner's surface inside the arm (the arm as capsules)
            ch = [J[:, JOINTS.index(f"{n}_{side}")] for n in ("shoulder", "elbow", "wrist")]
            segs = ((ch[0], ch[1]), (ch[1], ch[2]), (ch[2], ch[2] + 0.45 * (ch[2] - ch[1])))
            for (p0, p1), r_ in zip(segs, rad3):
                d = (p1 - p0)[:, None]
                x = verts[None] - p0[:, None]
                u = np.clip(np.einsum("gnk,gnk->gn", x, d) / np.einsum("gnk,gnk->gn", d, d), 0, 1)
                dist = np.linalg.norm(x - u[..., None] * d, axis=-1)
                pen = np.concatenate([pen, np.maximum(r_ + clearance - dist, 0.0)], 1)
        else:
            pen = np.maximum(rad + clearance - signed(_arm_points(J, side)[0]), 0.0)
        err = np.linalg.norm(J[:, JOINTS.index(f"wrist_{side}")] - target, axis=1)
        return err ** 2 + 50.0 * (pen ** 2).sum(1) / (1.0 if exact else 0.1 * len(arm) / 24) + 2e-3 * ((Q - pref) ** 2).sum(1) + 8.0 * on_back

    g = np.meshgrid(*[np.deg2rad(np.arange(a, b + 1e-9, st)) for a, b, st in
                      ((-75, 75, 15), (0, 135, 15), (20, 140, 20), (-90, 90, 30))], indexing="ij")
    Q = np.clip(np.stack([x.ravel() for x in g], 1), lo, hi)
    c = np.concatenate([cost(Q[i:i + 4000], False) for i in range(0, len(Q), 4000)])
    best = Q[np.argmin(c)]
    step = np.deg2rad(np.array([7.5, 7.5, 10.0, 15.0]))
    offs = np.stack(np.meshgrid(*[[-1, 0, 1]] * 4, indexing="ij"), -1).reshape(-1, 4)
    for _ in range(4):
        for _ in range(3):
            cand = np.clip(best + offs * step, lo, hi)
            cc = cost(cand, True)
            if np.argmin(cc) == 40:  # the centre of the 3^4 stencil
                break
            best = cand[np.argmin(cc)]
        step = step / 2
    return best


def _hug(actors, t, rng, params):
    a, b = actors
    T = len(t)
    dur = t[-1] + (t[1] - t[0])
    tempo = rng.uniform(0.85, 1.15)
    deg = np.deg2rad
    pa, pb = _facing(actors, T, 1.0)
    pa, pb = _breathe(pa, t, rng, 1.0), _breathe(pb, t, rng, 1.0)
    # approach -> hold with a sway -> release (clips of >= 2.4 s; shorter ones end in the hold)
    t_in, ramp = 0.05, 0.6 / tempo
    t_out = dur - 0.05 if dur >= 2.4 else dur + 10.0
    w = _window(t, t_in, t_out, ramp)
    for p in (pa, pb):
        p[:, D("pelvis_pitch")] += deg(rng.uniform(6, 9)) * w  # lean in from the ankles: the feet stay apart
        p[:, D("clavicle_l_protract")] += deg(20) * w  # shoulders forward, round the partner
        p[:, D("clavicle_r_protract")] += deg(20) * w
        p[:, D("neck_twist")] += deg(40) * w  # each head turned to its left, beside the partner's
        p[:, D("spine_lateral")] -= deg(3) * w
    # the taller person goes over the partner's shoulders (shoulders raised), the other under
    # the partner's arms (shoulders lowered)
    over = 0 if a.skeleton.stature() >= b.skeleton.stature() else 1
    under = 1 - over
    for k, p in enumerate((pa, pb)):
        for s_ in "lr":
            p[:, D(f"clavicle_{s_}_elevate")] += deg(12.0 if k == over else -12.0) * w
    # gap: chests touching in the hold (from the hold poses' front profiles), apart before
    pa, pb = _ground(a, pa), _ground(b, pb)  # (the height does not depend on x)
    k_hold = int(np.argmax(w))
    g_touch = _touch_gap(actors, pa[k_hold], pb[k_hold])
    gap = (g_touch + params["approach"]) * (1 - w) + (g_touch + rng.uniform(0.0, 0.005)) * w
    pa[:, 0], pb[:, 0] = -gap / 2, gap / 2
    # sway: the pair rocks about the vertical axis through its centre, weight shifting
    sway = w * deg(params["sway_deg"]) * rng.uniform(0.8, 1.2) * np.sin(2 * np.pi * params["sway_hz"] * tempo * (t - t_in) + rng.uniform(-0.5, 0.5))
    c, s = np.cos(sway), np.sin(sway)
    for p in (pa, pb):
        x, y = p[:, 0].copy(), p[:, 1].copy()
        p[:, 0], p[:, 1] = c * x - s * y, s * x + c * y
        p[:, D("pelvis_yaw")] += sway
    # arms: hanging -> open -> round the partner -> open -> hanging. The taller person
    # ("over") opens high, arms above horizontal, and wraps over the partner's shoulders onto
    # the upper back; the other ("under") opens low and wide and wraps under the partner's
    # arms round the waist / lower back, so during the approach the two people's arms pass
    # at different heights. The hold arm poses are searched on the hold frame
    # (:func:`_hold_arm`): the under arms clear of the partner's body, then the over arms
    # clear of the partner's body and arms. Open -> hold is interpolated in angle space.
    from mhhi.geometry import vertex_normals

    w_open = _window(t, t_in, t_out, 0.6 * ramp)
    w_close = _window(t, t_in + 0.4 * ramp, t_out - 0.4 * ramp, 0.6 * ramp)
    base = [pa.copy(), pb.copy()]
    roles = {over: dict(open=np.array([12.0, 40.0, 50.0, 0.0]), wrap=np.array([25.0, 75.0, 100.0, -35.0]),
                        height=0.5, spread=params["spread"]),
             under: dict(open=np.array([-55.0, 35.0, 35.0, 0.0]), wrap=np.array([-45.0, 65.0, 100.0, -10.0]),
                         height=0.1, spread=2 * params["spread"])}
    arm_parts = [PARTS.index(f"{p}_{s}") for p in ("upper_arm", "forearm", "hand") for s in "lr"]

    def frame(k, P):
        """``k``'s partner at poses P (T, 39): spine, neck, forward, right."""
        J = actors[1 - k].joints(P)
        fwd_o, right_o = _heading(P)
        return J[:, JOINTS.index("spine")], J[:, JOINTS.index("neck")], fwd_o, right_o

    hold = {}  # (k, side) -> hold arm angles
    held = [base[0][k_hold].copy(), base[1][k_hold].copy()]
    for h_ in held:
        h_[[D("wrist_l_deviate"), D("wrist_r_deviate")]] = deg(-30.0)  # as in the hold (below)
    for k in (under, over):
        me, other, R = actors[k], actors[1 - k], roles[k]
        po = held[1 - k]
        v = other.skin(po[None])[0]
        f = np.asarray(other.faces)
        n = vertex_normals(v, f)
        keep = ~np.isin(other.vertex_parts, arm_parts) if k == under else np.ones(len(v), bool)
        sp, nk, fwd_o, right_o = (x[0] for x in frame(k, po[None]))
        for side, sgn in (("r", 1.0), ("l", -1.0)):
            target = sp + R["height"] * (nk - sp) - (_back_depth(other) + 0.03) * fwd_o - sgn * R["spread"] * right_o
            q = _hold_arm(me, held[k], side, v[keep], n[keep], target, deg(R["wrap"] * [1, 1, 1, sgn]))
            hold[k, side] = q
            held[k][_ARM[side]] = q

    # the arm trajectories, designed in angle space (the IK then only applies the pushes
    # of :func:`_clear_pair`: its targets are the designed wrist positions, moved away from
    # the partner where the bodies interpenetrate)
    refs = {}
    for k in (0, 1):
        for side, sgn in (("r", 1.0), ("l", -1.0)):
            hang = base[k][:, _ARM[side]]
            open_ = deg(roles[k]["open"] * [1, 1, 1, sgn])[None]
            refs[k, side] = hang + w_open[:, None] * (open_ - hang) + _smoothstep(w_close)[:, None] * (hold[k, side][None] - open_)

    spines = [frame(k, base[1 - k])[0] for k in (0, 1)]  # the partner's spine joint (T, 3)

    def solve(push):
        out = [base[0].copy(), base[1].copy()]
        for k in (0, 1):
            p = out[k]
            sp = spines[k]
            for side in "lr":
                p[:, _ARM[side]] = refs[k, side]
            p = clamp_to_limits(p)
            if push is not None:
                for side in "lr":
                    x = _wrist(actors[k], p, side)
                    away = x - sp
                    away[:, 2] = 0.0
                    away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9)
                    away[:, 2] = 1.0 if k == over else -0.5
                    p = _ik(actors[k], p, side, x + push[:, None] * away, ref=refs[k, side])
            for side in "lr":
                p[:, D(f"wrist_{side}_deviate")] = deg(-30.0) * w_close  # the hand follows the curve of the back
            out[k] = clamp_to_limits(p)
        return out[0], out[1]

    pa, pb = _clear_pair(actors, solve)
    return np.stack([pa, pb], 1)


def _martial_arts(actors, t, rng, params):
    T = len(t)
    deg = np.deg2rad
    tempo = rng.uniform(0.9, 1.1)
    reach = 0.5 * (_arm_length(actors[0], "r") + _arm_length(actors[1], "r"))
    gap = params["gap"] if params["gap"] is not None else reach + rng.uniform(0.33, 0.38)
    P = list(_facing(actors, T, gap))
    guard = np.array([-45.0, 65.0, 115.0, 0.0])
    for k, p in enumerate(P):
        _breathe(p, t, rng, 1.5)
        for side, sgn in (("r", 1.0), ("l", -1.0)):
            p[:, _ARM[side]] = deg(guard + rng.uniform(-4, 4, 4) * [1, 1, 1, 0])
        # fighting stance: left foot forward, knees bent
        p[:, D("hip_l_flex")] += deg(14)
        p[:, D("hip_r_flex")] -= deg(8)
        for s_ in "lr":
            p[:, D(f"knee_{s_}_flex")] += deg(16)
            p[:, D(f"hip_{s_}_flex")] += deg(6)
        p[:, D("spine_twist")] += deg(-10)
    # exchanges: the attacker alternates, the first strike is a punch, then seeded
    period = params["period"] / tempo
    n = max(1, int(np.ceil((t[-1] - 0.1) / period)) + 1)
    first = int(rng.integers(2))
    ex = []
    for k in range(n):
        kind = "punch" if k == 0 else ("punch" if rng.uniform() < 0.5 else "kick")
        ex.append((0.1 + k * period, (first + k) % 2, kind, "r" if rng.uniform() < 0.5 else "l"))
    sgn_dir = (1.0, -1.0)  # attacker k -> defender along +X (A) or -X (B)
    # legs and body: kicks (rear leg: hip flexion, knee chamber then extension), the
    # defender stepping back and leaning away
    w_ref = {(k, s_): np.zeros(T) for k in range(2) for s_ in "lr"}
    strikes = []
    for t0, att, kind, side in ex:
        dfd = 1 - att
        if kind == "kick":
            dk = 0.95 * period
            w = _window(t, t0, t0 + dk, 0.45 * dk)
            w_ext = _window(t, t0 + 0.2 * dk, t0 + 0.8 * dk, 0.25 * dk)
            pa = P[att]
            pa[:, D("hip_r_flex")] += deg(params["kick_deg"]) * w
            pa[:, D("knee_r_flex")] += deg(60) * w - deg(50) * w_ext
            pa[:, D("ankle_r_flex")] -= deg(30) * w
            pa[:, D("spine_flex")] -= deg(10) * w  # counter-lean
            pd = P[dfd]
            w_d = _window(t, t0 - 0.05, t0 + dk + 0.15, 0.35 * dk)
            pd[:, 0] += sgn_dir[att] * params["step_back"] * w_d
            pd[:, D("spine_flex")] += deg(12) * w_d  # folds the midsection away
            pd[:, D("pelvis_pitch")] -= deg(4) * w_d
        else:
            dp = 0.55 / tempo
            w = _window(t, t0, t0 + dp, 0.4 * dp)
            pa = P[att]
            pa[:, 0] += sgn_dir[att] * 0.06 * w  # lunge
            pa[:, D("spine_twist")] += (1 if side == "r" else -1) * deg(18) * w  # punching shoulder forward
            strikes.append((att, side, w, t0, dp))
    P = [_ground(actors[k], P[k]) for k in range(2)]
    # arms: punches by IK straight at the partner's face, blocks with the forearm raised
    # across the punch line in front of the face
    J = [actors[k].joints(P[k]) for k in range(2)]
    tgt = {(k, s_): _wrist(actors[k], P[k], s_) for k in range(2) for s_ in "lr"}
    ref = {(k, s_): np.repeat(P[k][:1, _ARM[s_]], T, 0) * 0 + P[k][:, _ARM[s_]] for k in range(2) for s_ in "lr"}
    used = set()
    for att, side, w, t0, dp in strikes:
        dfd = 1 - att
        dvec = np.array([sgn_dir[att], 0.0, 0.0])
        neck, top = J[dfd][:, JOINTS.index("neck")], actors[dfd].end_sites(P[dfd])["head_top"]
        face = neck + 0.45 * (top - neck) - 0.10 * dvec  # front of the face
        hand = float(np.linalg.norm(actors[att].skeleton.end_sites[f"fingertip_{side}"] - actors[att].skeleton.rest_joints[JOINTS.index(f"wrist_{side}")]))
        fist = face - (params["standoff"] + 0.09 + hand) * dvec
        key = (att, side)
        tgt[key] = tgt[key] + w[:, None] * (fist - tgt[key])
        punch = deg(np.array([-8.0, 88.0, 10.0, 0.0]))
        ref[key] = ref[key] + w[:, None] * (punch - ref[key])
        used.add(key)
        # the defender's lead (left) forearm across the punch line, 12 cm before the face
        wb = _window(t, t0 - 0.08, t0 + dp + 0.1, 0.4 * dp)
        _, right_d = _heading(P[dfd])
        block = face - 0.12 * dvec + right_d * 0.10 + np.array([0.0, 0.0, 0.02])
        keyb = (dfd, "l")
        tgt[keyb] = tgt[keyb] + wb[:, None] * (block - tgt[keyb])
        ref[keyb] = ref[keyb] + wb[:, None] * (deg(np.array([0.0, 75.0, 105.0, 20.0])) - ref[keyb])
        used.add(keyb)
    for (k, s_) in sorted(used):
        P[k] = _ik(actors[k], P[k], s_, tgt[(k, s_)], ref=ref[(k, s_)])
    return np.stack([clamp_to_limits(P[0]), clamp_to_limits(P[1])], 1)


def _crouch(p, deg):
    """Leapfrog "back": bent forward at the hips (back near horizontal), knees bent, head tucked."""
    p[:, D("pelvis_pitch")] += deg(42)
    p[:, D("spine_flex")] += deg(38)
    p[:, D("neck_flex")] += deg(15)
    for s_ in "lr":
        p[:, D(f"hip_{s_}_flex")] += deg(12)
        p[:, D(f"knee_{s_}_flex")] += deg(55)
        p[:, D(f"ankle_{s_}_flex")] += deg(18)
        p[:, D(f"hip_{s_}_abduct")] += deg(6)
    return p


def _over_clearance(a, va, b, vb, radius=0.04):
    """Per frame, how far (m) A's vertices ``va`` (T, V, 3) would have to rise to lie above B's
    vertices ``vb`` (T, W, 3) that are within ``radius`` horizontally (0 where none overlap;
    negative: the smallest vertical clearance)."""
    from scipy.spatial import cKDTree

    out = np.full(len(va), -np.inf)
    for f in range(len(va)):
        tree = cKDTree(vb[f, :, :2])
        near = tree.query_ball_point(va[f, :, :2], radius)
        top = np.array([vb[f, n, 2].max() if n else -np.inf for n in near])
        ok = np.isfinite(top)
        if ok.any():
            out[f] = np.max(top[ok] - va[f, ok, 2])
    return out


def _leapfrog(actors, t, rng, params):
    a, b = actors
    T = len(t)
    deg = np.deg2rad
    dur = t[-1] + (t[1] - t[0])
    face_x = -np.pi / 2  # both face +X: B crouched at the origin, A runs up from behind (-X)
    pb = _base_pose(b, T)
    pb[:, 0], pb[:, 1], pb[:, D("pelvis_yaw")] = 0.0, 0.0, face_x
    pb = _crouch(_breathe(pb, t, rng, 1.0), deg)
    pb = _ground(b, pb)
    kn = {s_: b.joints(pb)[:, JOINTS.index(f"knee_{s_}")] for s_ in "lr"}
    for s_ in "lr":  # hands on the knees
        pb = _ik(b, pb, s_, kn[s_] + np.array([0.06, 0.0, 0.07]), ref=np.repeat(deg([[-70.0, 40.0, 20.0, 0.0]]), T, 0))
    vb = b.skin(pb)
    # timeline: run-up, hands planted, flight (parabolic pelvis), landing in front of B
    Tf = params["flight"] * rng.uniform(0.95, 1.05)
    t_to = float(np.clip(0.3 * dur, 0.45, 0.9))
    t_land = t_to + Tf
    torso = np.isin(b.vertex_parts, [PARTS.index(n) for n in ("torso", "pelvis", "head")])
    back_x = vb[:, torso, 0]
    x_to = float(back_x.min()) - params["takeoff"]  # behind B's buttocks
    x_land = float(back_x.max()) + params["landing"] * rng.uniform(0.9, 1.1)  # in front of B's head
    vx = (x_land - x_to) / Tf
    u = np.clip((t - t_to) / Tf, 0.0, 1.0)
    tau = 0.35
    x = np.where(t < t_to, x_to + vx * (t - t_to), x_to + vx * (t - t_to))
    x = np.where(t > t_land, x_land + vx * tau * (1 - np.exp(-(t - t_land) / tau)), x)  # slows down after landing
    pa = _base_pose(a, T)
    pa[:, 0], pa[:, 1], pa[:, D("pelvis_yaw")] = x, rng.uniform(-0.02, 0.02), face_x
    _breathe(pa, t, rng, 1.0)
    # legs: running gait fading out before take-off -> straddle (hip abduction, thighs
    # forward, knees bent) in flight -> landing on bent knees -> standing
    cad = params["cadence"] * rng.uniform(0.9, 1.1)
    g = 2 * np.pi * cad * (t - t_to) + np.pi / 2
    w_run = 1 - _smoothstep((t - (t_to - 0.3)) / 0.25)
    w_air = _window(t, t_to - 0.05, t_land + 0.05, 0.4)
    w_land = _window(t, t_land - 0.15, t_land + 0.6, 0.25)
    for s_, sh in (("l", 0.0), ("r", np.pi)):
        ph = g + sh
        pa[:, D(f"hip_{s_}_flex")] += w_run * (deg(6) + deg(16) * np.sin(ph)) + w_air * deg(params["straddle_flex"])
        pa[:, D(f"knee_{s_}_flex")] += w_run * deg(10 + 35 * (0.5 + 0.5 * np.sin(ph + 0.45 * np.pi)) ** 2) + w_air * deg(70) + w_land * deg(35)
        pa[:, D(f"hip_{s_}_abduct")] += w_air * deg(params["straddle_deg"])
        pa[:, D(f"hip_{s_}_flex")] += w_land * deg(20)
        pa[:, D(f"shoulder_{s_}_swing")] += w_run * -deg(10) * np.sin(ph)
    pa[:, D("pelvis_pitch")] += deg(10) * w_run + deg(params["lean_deg"]) * w_air + deg(8) * w_land
    pa[:, D("spine_flex")] += deg(20) * w_air
    # the plant: bent far forward over B's back from just before take-off into the first part
    # of the flight, so that the shoulders stay within arm's reach of the hands on the back
    t_rel = t_to + params["release"] * Tf
    w_plant = _smoothstep((t - (t_to - 0.35)) / 0.3) * (1 - _smoothstep((t - (t_rel - 0.5)) / 0.5))
    pa[:, D("pelvis_pitch")] += deg(0.6 * params["plant_lean_deg"]) * w_plant
    pa[:, D("spine_flex")] += deg(0.4 * params["plant_lean_deg"]) * w_plant
    pa = clamp_to_limits(pa)
    z_ground = _ground(a, pa)[:, D("pelvis_tz")]
    k_to, k_land = np.searchsorted(t, t_to), np.searchsorted(t, t_land)

    def with_flight(H):
        p = pa.copy()
        z0 = np.interp(t_to, t, z_ground)
        z1 = np.interp(t_land, t, z_ground)
        fly = (t > t_to) & (t < t_land)
        p[:, D("pelvis_tz")] = np.where(fly, z0 + (z1 - z0) * u + 4 * H * u * (1 - u), z_ground)
        return p

    # apex height: enough for A's body (arms aside) to pass above B's with ``clearance``
    body = ~np.isin(a.vertex_parts, [PARTS.index(n) for n in ("upper_arm_l", "forearm_l", "hand_l", "upper_arm_r", "forearm_r", "hand_r")])
    fly = np.flatnonzero((t > t_to) & (t < t_land))
    H = params["height"]
    if fly.size:
        for _ in range(3):
            need = _over_clearance(a, a.skin(with_flight(H)[fly])[:, body], b, vb[fly]) + params["clearance"]
            arc = 4 * u[fly] * (1 - u[fly])
            # only over B (mid-flight); at take-off and landing A is behind / in front of B
            extra = np.max(np.where((need > 0) & (arc > 0.5), need / arc, 0.0))
            if extra <= 1e-3:
                break
            H += extra
    pa = with_flight(H)
    # hands planted on B's upper back from just before take-off to mid-flight
    # (reaching over 0.45 s, full weight from 0.15 s before take-off until 0.45 s before the release)
    w_hand = _smoothstep((t - (t_to - 0.6)) / 0.45) * (1 - _smoothstep((t - (t_rel - 0.45)) / 0.45))
    # after the push the arms swing out to the sides (clear of B's back) until the landing
    w_out = _smoothstep((t - (t_rel - 0.45)) / 0.5) * (1 - _smoothstep((t - t_land) / 0.3))
    for s_ in "lr":
        pa[:, D(f"shoulder_{s_}_raise")] += w_out * (deg(-15.0) - pa[:, D(f"shoulder_{s_}_raise")])
    on_back = vb[:, np.isin(b.vertex_parts, [PARTS.index("torso")])]
    arms = pa.copy()

    def place_hands(lift):
        p = arms.copy()
        for s_, sgn in (("r", -1.0), ("l", 1.0)):
            xy = np.array([np.quantile(on_back[0, :, 0], params["hands_at"]), sgn * params["hands_apart"] / 2])
            d = np.linalg.norm(on_back[..., :2] - xy, axis=-1)
            near = np.argpartition(d, 20, axis=1)[:, :20]  # the back's surface under the hand
            top = np.take_along_axis(on_back[..., 2], near, 1).max(axis=1)
            target = np.stack([np.full(T, xy[0]), np.full(T, xy[1]), top + 0.03 + lift], 1)  # the wrist above the palm
            rest = _wrist(a, p, s_)
            tgt = rest + w_hand[:, None] * (target - rest)
            # within reach (stretching for an out-of-reach target flips the arm's IK branch)
            sh = a.joints(p)[:, JOINTS.index(f"shoulder_{s_}")]
            r = np.linalg.norm(tgt - sh, axis=1, keepdims=True)
            tgt = sh + (tgt - sh) * np.minimum(1.0, 0.93 * _arm_length(a, s_) / r)
            ref = p[:, _ARM[s_]] + w_hand[:, None] * (deg(np.array([-93.0, 50.0, 10.0, 0.0])) - p[:, _ARM[s_]])
            p = _ik(a, p, s_, tgt, ref=ref)
            # the palm flat on the back: the wrist bent back against the steep forearm
            p[:, D(f"wrist_{s_}_flex")] += w_hand * deg(params["palm_deg"])
        return clamp_to_limits(p)

    # the fingers must not sink into the back (A straddles B, so pushing the two apart cannot
    # undo it): lift the hands where they do, by the measured depth, four times at most
    lift = np.zeros(T)
    pa = place_hands(lift)
    on = np.flatnonzero(w_hand > 1e-3)
    for _ in range(4):
        if not on.size:
            break
        depth, _d = interpenetration(a, a.skin(pa[on]), b, vb[on])
        deep = depth > 0.5 * PENETRATION_TOLERANCE
        if not deep.any():
            break
        lift[on[deep]] += depth[deep] - 0.3 * PENETRATION_TOLERANCE
        lift = uniform_filter1d(maximum_filter1d(lift, 5), 5)  # smooth in time, never lower
        pa = place_hands(lift)
    return np.stack([pa, pb], 1)


INTERACTIONS: dict[str, Interaction] = {
    "handshake": Interaction("handshake", _handshake, {"gap": None, "shake_hz": 2.2, "pat": True}, True,
                             "right hands clasped and shaken; A pats B's right shoulder"),
    "dance": Interaction("dance", _dance, {"bpm": 100.0, "turn": True, "turn_start": 0.35}, True,
                         "two-hand hold with sway; B turns under the raised joined hands"),
    "walk-around": Interaction("walk-around", _walk_around, {"radius": 0.7, "speed": 0.8}, False,
                               "both walk a circle around their common centre"),
    "hug": Interaction("hug", _hug, {"approach": 0.35, "sway_hz": 0.5, "sway_deg": 6.0, "spread": 0.06}, True,
                       "walk in, arms round the partner's back (the taller over the shoulders, the other round the waist), sway, release"),
    "martial-arts": Interaction("martial-arts", _martial_arts,
                                {"gap": None, "period": 1.1, "kick_deg": 75.0, "step_back": 0.22, "standoff": 0.03}, True,
                                "alternating punches (blocked with a raised forearm) and front kicks (partner steps back)"),
    "leapfrog": Interaction("leapfrog", _leapfrog,
                            {"flight": 1.1, "height": 0.25, "clearance": 0.05, "takeoff": 0.5, "landing": 0.35,
                             "cadence": 1.6, "straddle_deg": 55.0, "straddle_flex": 25.0, "lean_deg": 30.0, "plant_lean_deg": 50.0,
                             "release": 0.6, "hands_apart": 0.30, "hands_at": 0.3, "palm_deg": -55.0}, True,
                            "B crouches; A runs up, hands on B's back, vaults over legs astride, lands in front"),
}


BVH_DEFAULTS = {"files": None, "start": 1}


def _from_bvh(actors, n_frames: int, fps: float, seed: int, params: dict) -> MotionClip:
    """Two recorded people, one BVH file each (``params["files"] = [a, b]``), retargeted with
    one shared world transform (:func:`mhhi.synth.bvh.retarget`), so their recorded relation is
    kept; resampled to ``fps`` by nearest recorded frame from BVH frame ``start`` on (CMU's
    frame 0 is a static reference pose). Interpenetration is measured, not resolved: the
    recorded relation is the ground truth."""
    from .bvh import read_bvh, retarget
    from .contact import measure

    files = params.get("files")
    if not files or len(files) != 2:
        raise ValueError("interaction 'bvh' needs params files=[A.bvh, B.bvh] (two files, one actor each)")
    t = np.arange(n_frames) / float(fps)
    out = []
    for actor, f in zip(actors, files):
        motion = read_bvh(f)
        idx = int(params.get("start", 1)) + np.round(t * motion.fps).astype(int)
        if idx[-1] >= motion.n_frames:
            raise ValueError(f"{f}: {n_frames} frames at {fps} fps need {idx[-1] + 1} BVH frames, the file has {motion.n_frames}")
        out.append(retarget(motion, actor.skeleton, frames=idx))
    poses = np.stack(out, 1)
    depth, dist = measure(actors, poses)
    return MotionClip("bvh", poses, float(fps), int(seed), {**BVH_DEFAULTS, **params, "files": [str(f) for f in files]},
                      depth * 1000.0, dist * 1000.0)


def generate_interaction(name: str, actors, n_frames: int, fps: float = 44.0, seed: int = 0, **params) -> MotionClip:
    """Generate a two-person clip of interaction ``name`` (see :data:`INTERACTIONS`).

    actors : two :class:`mhhi.actor.Actor`; poses[:, k] belong to actors[k].
    params : interaction-specific overrides of ``INTERACTIONS[name].defaults``.
    Raises ValueError for an unknown name (listing the valid ones) or parameter (naming it),
    and RuntimeError if interpenetration cannot be resolved.
    """
    if name == "bvh":
        unknown = sorted(set(params) - set(BVH_DEFAULTS))
        if unknown:
            raise ValueError(f"interaction 'bvh': unknown parameter(s) {unknown}; valid: {sorted(BVH_DEFAULTS)}")
        return _from_bvh(actors, int(n_frames), fps, seed, params)
    if name not in INTERACTIONS:
        raise ValueError(f"unknown interaction {name!r}; valid names: {', '.join(sorted(INTERACTIONS))}, bvh")
    spec = INTERACTIONS[name]
    unknown = sorted(set(params) - set(spec.defaults))
    if unknown:
        raise ValueError(f"interaction {name!r}: unknown parameter(s) {', '.join(map(repr, unknown))}; "
                         f"valid: {', '.join(sorted(spec.defaults)) or 'none'}")
    if len(actors) != 2:
        raise ValueError(f"interaction {name!r} needs exactly 2 actors, got {len(actors)}")
    n_frames = int(n_frames)
    if n_frames < 2:
        raise ValueError(f"n_frames must be >= 2, got {n_frames}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    full = {**spec.defaults, **params}
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / float(fps)
    poses = spec.generate(actors, t, rng, full)
    theta = rng.uniform(-np.pi, np.pi)
    offset = rng.uniform(-0.3, 0.3, 2)
    poses = clamp_to_limits(_place(poses, theta, offset))
    poses, depth, dist = resolve_by_separation(actors, poses)
    return MotionClip(name, poses, float(fps), int(seed), full, depth * 1000.0, dist * 1000.0)
