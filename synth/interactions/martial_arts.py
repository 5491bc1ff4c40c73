"""``martial-arts``: seeded exchanges, the attacker alternating: a straight punch by IK at the
partner's face, blocked by the partner's forearm raised across the punch line, or a front kick
(hip flexion with a knee chamber and extension towards the midsection) while the partner steps
back.

Both stand in a guard (fighting stance, left foot forward, knees bent); the first exchange is a
punch, later ones punch or kick with probability 1/2 each; the supporting foot stays grounded.

Parameters: ``gap`` (pelvis distance, m; None: the mean right-arm length + U(0.33, 0.38)),
``period`` (s between exchanges before the tempo factor), ``kick_deg`` (hip flexion of a kick),
``step_back`` (m the defender steps back from a kick), ``standoff`` (m between the fist and the
front of the face at full extension).
"""
from __future__ import annotations

import numpy as np

from mhhi.skeleton import JOINTS, clamp_to_limits

from .common import D, arm_length, breathe, facing, ground, heading, window
from .ik import ARM, ik, wrist


def choreography(actors, t, rng, params):
    """(T, 2, 39) poses of the exchanges at times ``t`` (T,) s, in the local frame of
    :func:`~.common.facing` (see the module doc); ``params`` complete."""
    T = len(t)
    deg = np.deg2rad
    tempo = rng.uniform(0.9, 1.1)
    reach = 0.5 * (arm_length(actors[0], "r") + arm_length(actors[1], "r"))
    gap = params["gap"] if params["gap"] is not None else reach + rng.uniform(0.33, 0.38)
    P = list(facing(actors, T, gap))
    guard = np.array([-45.0, 65.0, 115.0, 0.0])
    for k, p in enumerate(P):
        breathe(p, t, rng, 1.5)
        for side, sgn in (("r", 1.0), ("l", -1.0)):
            p[:, ARM[side]] = deg(guard + rng.uniform(-4, 4, 4) * [1, 1, 1, 0])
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
            w = window(t, t0, t0 + dk, 0.45 * dk)
            w_ext = window(t, t0 + 0.2 * dk, t0 + 0.8 * dk, 0.25 * dk)
            pa = P[att]
            pa[:, D("hip_r_flex")] += deg(params["kick_deg"]) * w
            pa[:, D("knee_r_flex")] += deg(60) * w - deg(50) * w_ext
            pa[:, D("ankle_r_flex")] -= deg(30) * w
            pa[:, D("spine_flex")] -= deg(10) * w  # counter-lean
            pd = P[dfd]
            w_d = window(t, t0 - 0.05, t0 + dk + 0.15, 0.35 * dk)
            pd[:, 0] += sgn_dir[att] * params["step_back"] * w_d
            pd[:, D("spine_flex")] += deg(12) * w_d  # folds the midsection away
            pd[:, D("pelvis_pitch")] -= deg(4) * w_d
        else:
            dp = 0.55 / tempo
            w = window(t, t0, t0 + dp, 0.4 * dp)
            pa = P[att]
            pa[:, 0] += sgn_dir[att] * 0.06 * w  # lunge
            pa[:, D("spine_twist")] += (1 if side == "r" else -1) * deg(18) * w  # punching shoulder forward
            strikes.append((att, side, w, t0, dp))
    P = [ground(actors[k], P[k]) for k in range(2)]
    # arms: punches by IK straight at the partner's face, blocks with the forearm raised
    # across the punch line in front of the face
    J = [actors[k].joints(P[k]) for k in range(2)]
    tgt = {(k, s_): wrist(actors[k], P[k], s_) for k in range(2) for s_ in "lr"}
    ref = {(k, s_): np.repeat(P[k][:1, ARM[s_]], T, 0) * 0 + P[k][:, ARM[s_]] for k in range(2) for s_ in "lr"}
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
        wb = window(t, t0 - 0.08, t0 + dp + 0.1, 0.4 * dp)
        _, right_d = heading(P[dfd])
        block = face - 0.12 * dvec + right_d * 0.10 + np.array([0.0, 0.0, 0.02])
        keyb = (dfd, "l")
        tgt[keyb] = tgt[keyb] + wb[:, None] * (block - tgt[keyb])
        ref[keyb] = ref[keyb] + wb[:, None] * (deg(np.array([0.0, 75.0, 105.0, 20.0])) - ref[keyb])
        used.add(keyb)
    for (k, s_) in sorted(used):
        P[k] = ik(actors[k], P[k], s_, tgt[(k, s_)], ref=ref[(k, s_)])
    return np.stack([clamp_to_limits(P[0]), clamp_to_limits(P[1])], 1)
