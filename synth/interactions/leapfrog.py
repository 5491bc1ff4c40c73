"""``leapfrog``: B crouches, hands on the knees; A runs up, puts both hands on B's back, vaults
with the legs astride and lands in front of B.

A is grounded only before take-off and after landing; in between the pelvis follows a parabola
whose apex is raised until A's body, arms aside, passes above B's with ``clearance``
(:func:`_over_clearance`). From just before take-off into the flight A bends far forward
(``plant_lean_deg``) with the palms flat on B's back (``palm_deg``), lifted where the fingers
would sink into it, then swings the arms out to the sides.

Parameters: ``flight`` (s), ``height`` (m, the first apex above the take-off-to-landing line),
``clearance`` (m), ``takeoff`` (m behind B's rearmost torso point), ``landing`` (m in front of
B's foremost one), ``cadence`` (run-up gait cycles per second), ``straddle_deg`` /
``straddle_flex`` (hip abduction / flexion in flight), ``lean_deg`` (pelvis pitch in flight),
``plant_lean_deg``, ``release`` (fraction of the flight when the hands leave the back),
``hands_apart`` (m), ``hands_at`` (quantile of B's torso x where the hands go), ``palm_deg``
(wrist flexion).
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d
from scipy.spatial import cKDTree

from mhhi.skeleton import JOINTS, PARTS, clamp_to_limits

from ..contact import PENETRATION_TOLERANCE, interpenetration
from .common import D, arm_length, base_pose, breathe, ground, smoothstep, window
from .ik import ARM, ik, wrist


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
    out = np.full(len(va), -np.inf)
    for f in range(len(va)):
        tree = cKDTree(vb[f, :, :2])
        near = tree.query_ball_point(va[f, :, :2], radius)
        top = np.array([vb[f, n, 2].max() if n else -np.inf for n in near])
        ok = np.isfinite(top)
        if ok.any():
            out[f] = np.max(top[ok] - va[f, ok, 2])
    return out


def choreography(actors, t, rng, params):
    """(T, 2, 39) poses of the vault at times ``t`` (T,) s, in the local frame of
    :func:`~.common.facing` (see the module doc); ``params`` complete."""
    a, b = actors
    T = len(t)
    deg = np.deg2rad
    dur = t[-1] + (t[1] - t[0])
    face_x = -np.pi / 2  # both face +X: B crouched at the origin, A runs up from behind (-X)
    pb = base_pose(b, T)
    pb[:, 0], pb[:, 1], pb[:, D("pelvis_yaw")] = 0.0, 0.0, face_x
    pb = _crouch(breathe(pb, t, rng, 1.0), deg)
    pb = ground(b, pb)
    kn = {s_: b.joints(pb)[:, JOINTS.index(f"knee_{s_}")] for s_ in "lr"}
    for s_ in "lr":  # hands on the knees
        pb = ik(b, pb, s_, kn[s_] + np.array([0.06, 0.0, 0.07]), ref=np.repeat(deg([[-70.0, 40.0, 20.0, 0.0]]), T, 0))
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
    pa = base_pose(a, T)
    pa[:, 0], pa[:, 1], pa[:, D("pelvis_yaw")] = x, rng.uniform(-0.02, 0.02), face_x
    breathe(pa, t, rng, 1.0)
    # legs: running gait fading out before take-off -> straddle (hip abduction, thighs
    # forward, knees bent) in flight -> landing on bent knees -> standing
    cad = params["cadence"] * rng.uniform(0.9, 1.1)
    g = 2 * np.pi * cad * (t - t_to) + np.pi / 2
    w_run = 1 - smoothstep((t - (t_to - 0.3)) / 0.25)
    w_air = window(t, t_to - 0.05, t_land + 0.05, 0.4)
    w_land = window(t, t_land - 0.15, t_land + 0.6, 0.25)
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
    w_plant = smoothstep((t - (t_to - 0.35)) / 0.3) * (1 - smoothstep((t - (t_rel - 0.5)) / 0.5))
    pa[:, D("pelvis_pitch")] += deg(0.6 * params["plant_lean_deg"]) * w_plant
    pa[:, D("spine_flex")] += deg(0.4 * params["plant_lean_deg"]) * w_plant
    pa = clamp_to_limits(pa)
    z_ground = ground(a, pa)[:, D("pelvis_tz")]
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
    w_hand = smoothstep((t - (t_to - 0.6)) / 0.45) * (1 - smoothstep((t - (t_rel - 0.45)) / 0.45))
    # after the push the arms swing out to the sides (clear of B's back) until the landing
    w_out = smoothstep((t - (t_rel - 0.45)) / 0.5) * (1 - smoothstep((t - t_land) / 0.3))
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
            rest = wrist(a, p, s_)
            tgt = rest + w_hand[:, None] * (target - rest)
            # within reach (stretching for an out-of-reach target flips the arm's IK branch)
            sh = a.joints(p)[:, JOINTS.index(f"shoulder_{s_}")]
            r = np.linalg.norm(tgt - sh, axis=1, keepdims=True)
            tgt = sh + (tgt - sh) * np.minimum(1.0, 0.93 * arm_length(a, s_) / r)
            ref = p[:, ARM[s_]] + w_hand[:, None] * (deg(np.array([-93.0, 50.0, 10.0, 0.0])) - p[:, ARM[s_]])
            p = ik(a, p, s_, tgt, ref=ref)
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
