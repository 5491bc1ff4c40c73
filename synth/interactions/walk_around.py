"""``walk-around``: both walk a circle around their common centre, on opposite sides, facing
along the walk.

A sinusoidal gait (hip, knee and ankle flexion, counter-swinging arms, pelvis roll and spine
twist) at a cadence of speed / 0.65 m gait cycles per second; each now and then looks at the
partner (neck twist). The bodies stay apart.

Parameters: ``radius`` (m, x U(0.9, 1.1)), ``speed`` (m/s along the circle, x U(0.85, 1.15)).
"""
from __future__ import annotations

import numpy as np

from mhhi.skeleton import clamp_to_limits

from .common import D, base_pose, ground


def choreography(actors, t, rng, params):
    """(T, 2, 39) poses of the walk around at times ``t`` (T,) s, in the local frame of
    :func:`~.common.facing` (see the module doc); ``params`` complete."""
    T = len(t)
    R = params["radius"] * rng.uniform(0.9, 1.1)
    speed = params["speed"] * rng.uniform(0.85, 1.15)
    omega = speed / R * (1 if rng.uniform() < 0.5 else -1)
    phi0 = rng.uniform(0, 2 * np.pi)
    cadence = speed / 0.65 * rng.uniform(0.9, 1.1)  # gait cycles per second (stride ~1.3 m)
    out = []
    for k, actor in enumerate(actors):
        p = base_pose(actor, T)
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
        out.append(ground(actor, clamp_to_limits(p)))
    return np.stack(out, 1)
