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
(:func:`synth.contact.resolve_by_separation`, tolerance
:data:`synth.contact.PENETRATION_TOLERANCE`) -> depth and minimum surface distance measured
on the final poses (``MotionClip.penetration_mm``, ``MotionClip.contact_mm``).

Implemented so far: ``handshake`` (right hands clasped and shaken, A pats B's right shoulder with
the left hand), ``dance`` (two-hand hold with a side-to-side sway; B turns a full circle
under the raised joined hands while the other hands let go and rejoin), ``walk-around``
(both walk a circle around their common centre, facing along the walk). Not yet:
``hug``, ``martial-arts``, ``leapfrog``, ``bvh`` (not in :data:`INTERACTIONS`). Hands cannot
pronate in this skeleton, so "holding hands" stacks the two palm-down hands, palms
overlapping, A's on top.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mhhi.skeleton import JOINTS, LOWER, UPPER, clamp_to_limits, dof_index

from .contact import PENETRATION_TOLERANCE, measure, resolve_by_separation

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


INTERACTIONS: dict[str, Interaction] = {
    "handshake": Interaction("handshake", _handshake, {"gap": None, "shake_hz": 2.2, "pat": True}, True,
                             "right hands clasped and shaken; A pats B's right shoulder"),
    "dance": Interaction("dance", _dance, {"bpm": 100.0, "turn": True, "turn_start": 0.35}, True,
                         "two-hand hold with sway; B turns under the raised joined hands"),
    "walk-around": Interaction("walk-around", _walk_around, {"radius": 0.7, "speed": 0.8}, False,
                               "both walk a circle around their common centre"),
}


BVH_DEFAULTS = {"files": None, "start": 1}


def _from_bvh(actors, n_frames: int, fps: float, seed: int, params: dict) -> MotionClip:
    """Two recorded people, one BVH file each (``params["files"] = [a, b]``), retargeted with
    one shared world transform (:func:`synth.bvh.retarget`), so their recorded relation is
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
