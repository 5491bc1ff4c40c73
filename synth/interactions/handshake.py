"""``handshake``: right hands clasped and shaken while A pats B's right shoulder with the left hand.

Both stand facing at a seeded gap, leaning slightly in; the right hands reach in (smoothstep over
0.6 s / tempo) to a clasp in the middle and shake vertically at ``shake_hz`` x tempo; A's left
hand pats B's right shoulder at 2.5 x tempo Hz from early in the clip (a clip under 3 s ends
mid-pat). A's hand targets are raised where the bodies would interpenetrate
(:func:`mhhi.synth.interactions.ik.lift_until_clear`).

Parameters: ``gap`` (pelvis distance, m; None: 0.55 x the sum of the right arms' lengths x U(1.05, 1.2)),
``shake_hz`` (shake frequency before the tempo factor), ``pat`` (A pats B's shoulder).
"""
from __future__ import annotations

import numpy as np

from mhhi.skeleton import JOINTS

from .common import D, arm_length, breathe, clasp, facing, ground, smoothstep, window
from .ik import ik, lift_until_clear, wrist


def choreography(actors, t, rng, params):
    """(T, 2, 39) poses of the handshake at times ``t`` (T,) s, in the local frame of
    :func:`~.common.facing` (see the module doc); ``params`` complete."""
    a, b = actors
    T = len(t)
    tempo = rng.uniform(0.85, 1.15)
    reach = 0.55 * (arm_length(a, "r") + arm_length(b, "r"))
    gap = params["gap"] if params["gap"] is not None else reach * rng.uniform(1.05, 1.2)
    pa, pb = facing(actors, T, gap)
    pa, pb = breathe(pa, t, rng), breathe(pb, t, rng)
    for p in (pa, pb):  # slight lean towards the partner
        p[:, D("spine_flex")] += np.deg2rad(rng.uniform(3, 8))
    pa, pb = ground(a, pa), ground(b, pb)
    # right hands: reach in, shake, hold
    sh = [a.skeleton.rest_joints[JOINTS.index("shoulder_r"), 2], b.skeleton.rest_joints[JOINTS.index("shoulder_r"), 2]]
    h = min(sh) - 0.38 + rng.uniform(-0.03, 0.03)
    w = smoothstep((t - 0.05) / (0.6 / tempo))
    f = params["shake_hz"] * tempo
    amp = rng.uniform(0.025, 0.045)
    shake = amp * np.sin(2 * np.pi * f * (t - 0.3) + rng.uniform(-0.3, 0.3)) * smoothstep((t - 0.3) / 0.3)
    mid = np.stack([np.full(T, rng.uniform(-0.03, 0.03)), np.full(T, rng.uniform(-0.03, 0.03)), h + shake], 1)
    ta, tb = clasp(mid, [1.0, 0.0, 0.0])
    da, db = wrist(a, pa, "r"), wrist(b, pb, "r")
    pb = ik(b, pb, "r", (1 - w)[:, None] * db + w[:, None] * tb)
    pa0 = pa
    up = np.array([0.0, 0.0, 1.0])
    if params["pat"]:
        # A's left hand pats B's right shoulder: window from early in the clip
        dur = t[-1] + (t[1] - t[0])
        t0 = min(0.3, 0.2 * dur)
        t1 = max(dur, t0 + 2.0 / tempo) if dur < 3.0 else t0 + 2.0 / tempo  # short clips end mid-pat
        wp = window(t, t0, t1, 0.6 / tempo)
        shoulder = b.joints(pb)[:, JOINTS.index("shoulder_r")]
        pats = 0.035 * (0.5 - 0.5 * np.cos(2 * np.pi * 2.5 * tempo * (t - t0)))
        target = shoulder + np.array([-0.03, 0.0, 0.0]) + np.stack([np.zeros(T), np.zeros(T), 0.085 + pats], 1)
        dl = wrist(a, pa0, "l")

    def arms_a(lift):
        p = ik(a, pa0, "r", (1 - w)[:, None] * da + w[:, None] * (ta + lift[:, None] * up))
        if params["pat"]:
            p = ik(a, p, "l", (1 - wp)[:, None] * dl + wp[:, None] * (target + lift[:, None] * up), init=(-60.0, 60.0, 40.0, 0.0))
        return p

    pa = lift_until_clear(actors, pb, arms_a)
    return np.stack([pa, pb], 1)
