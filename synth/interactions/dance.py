"""``dance``: a two-hand hold with a side-to-side sway; B turns a full circle under the raised
joined hands while the other hands let go and rejoin.

Both sway sideways together (one cycle per two beats) with a knee bounce on the beat; B's arms
follow designed angle keyframes (the hold in front, the right arm raised overhead for the four
beats of the turn), A's hands follow B's by IK, A's hand on top (:func:`mhhi.synth.interactions.common.clasp`'s
convention: palm-down hands stacked).

Parameters: ``bpm`` (beats per minute before a seeded U(0.9, 1.1) factor; > 0), ``turn`` (B
turns), ``turn_start`` (s).
"""
from __future__ import annotations

import numpy as np

from mhhi.skeleton import clamp_to_limits

from .common import D, arm_length, facing, ground, smoothstep, window
from .ik import ARM, ik, lift_until_clear, wrist


def choreography(actors, t, rng, params):
    """(T, 2, 39) poses of the dance at times ``t`` (T,) s, in the local frame of
    :func:`~.common.facing` (see the module doc); ``params`` complete."""
    a, b = actors
    T = len(t)
    if not params["bpm"] > 0:
        raise ValueError(f"dance: bpm must be > 0, got {params['bpm']}")
    tempo = params["bpm"] / 60.0 * rng.uniform(0.9, 1.1)  # beats per second
    gap = 0.5 * (arm_length(a, "l") + arm_length(b, "r")) * rng.uniform(0.95, 1.05)
    pa, pb = facing(actors, T, gap)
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
    w_up = window(t, t_turn0, t_turn0 + turn_dur + 2 * ramp, ramp)
    turn = smoothstep((t - t_turn0 - ramp) / turn_dur)
    pb[:, D("pelvis_yaw")] += 2 * np.pi * turn * (1 if params["turn"] else 0)
    pa, pb = ground(a, pa), ground(b, pb)
    # B's arms follow designed angle keyframes (hold in front; right arm raised overhead
    # during the turn); A's hands follow B's by IK, A's hand on top.
    deg = np.deg2rad
    w_hold = 1 - window(t, t_turn0 - 0.15, t_turn0 + turn_dur + 2 * ramp + 0.15, ramp)
    if not params["turn"]:
        w_up, w_hold = np.zeros(T), np.ones(T)
    hold = np.array([-50.0, 45.0, 45.0, 0.0]) + rng.uniform(-4, 4, 4) * [1, 1, 1, 0]
    up = np.array([65.0, 25.0, 50.0, 0.0])
    dofs_r, dofs_l = ARM["r"], ARM["l"]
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
        p = ik(a, pa0, "l", wrist(b, pb, "r") + 0.045 * up_v + lv, ref=ref_l)
        da = wrist(a, p, "r")
        tgt = wrist(b, pb, "l") + 0.045 * up_v + lv
        return ik(a, p, "r", (1 - w_hold)[:, None] * da + w_hold[:, None] * tgt, ref=ref_r)

    pa = lift_until_clear(actors, pb, arms_a)
    return np.stack([pa, pb], 1)
