"""Hands placed by inverse kinematics on the arm, all frames at once, and the re-solves that
move hand targets until the two bodies are clear of each other.

:func:`ik` is a damped least-squares (Gauss-Newton) solve over shoulder raise, swing, twist and
elbow flexion with a finite-difference Jacobian, every step clipped to the joint limits, pulled
weakly towards a designed arm trajectory so that consecutive frames stay on one branch.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d

from mhhi.skeleton import JOINTS, LOWER, UPPER

from ..contact import PENETRATION_TOLERANCE, measure
from .common import D

#: The arm DOFs the IK moves, per side: shoulder raise, swing, elbow flexion, shoulder twist.
ARM = {s: [D(f"shoulder_{s}_raise"), D(f"shoulder_{s}_swing"), D(f"elbow_{s}_flex"), D(f"shoulder_{s}_twist")] for s in "lr"}
#: IK pull of each arm DOF towards its reference trajectory (raise, swing, elbow, twist).
IK_PRIOR = np.array([2e-3, 2e-3, 2e-3, 2e-2])  # m^2 / rad^2


def wrist(actor, poses, side):
    """(..., 3) wrist positions of ``actor`` at ``poses`` (..., 39)."""
    return actor.joints(poses)[..., JOINTS.index(f"wrist_{side}"), :]


def ik(actor, poses, side, targets, iterations=30, init=(-45.0, 40.0, 50.0, 0.0), ref=None):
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
    dofs = ARM[side]
    k = len(dofs)
    lo, hi = LOWER[dofs], UPPER[dofs]
    eps = 1e-5
    if ref is None:
        ref = np.repeat(np.deg2rad(np.asarray(init, dtype=np.float64))[None], T, 0)
    ref = np.clip(ref, lo, hi)
    mu = np.diag(IK_PRIOR)
    P[:, dofs] = ref
    for _ in range(iterations):
        x = wrist(actor, P, side)
        r = targets - x
        Q = np.repeat(P[:, None], k, 1)
        Q[:, np.arange(k), dofs] += eps
        J = np.swapaxes((wrist(actor, Q, side) - x[:, None]) / eps, 1, 2)  # (T, 3, k)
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
            x = wrist(actor, q, side)
            r = targets[f:f + 1] - x
            Q = np.repeat(q[:, None], k, 1)
            Q[:, np.arange(k), dofs] += eps
            J = np.swapaxes((wrist(actor, Q, side) - x[:, None]) / eps, 1, 2)[0]
            dev = q[0, dofs] - P[f - 1, dofs]  # pull towards the previous frame this time
            step = np.linalg.solve(J.T @ J + mu, J.T @ r[0] - mu @ dev)
            q[0, dofs] = np.clip(q[0, dofs] + np.clip(step, -0.2, 0.2), lo, hi)
            if np.max(np.abs(step)) < 1e-6:
                break
        if np.max(np.abs(q[0, dofs] - P[f - 1, dofs])) < np.max(np.abs(P[f, dofs] - P[f - 1, dofs])):
            P[f, dofs] = q[0, dofs]
    return P


def lift_until_clear(actors, pb, arms_a, rounds=3):
    """Solve A's arms with ``arms_a(lift)`` -> (T, 39) (``lift`` (T,) metres added to the
    height of A's hand targets), raising the hands where the bodies interpenetrate by more
    than 60% of the tolerance; a smoothed lift keeps the motion smooth."""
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


def clear_pair(actors, solve, rounds=3):
    """:func:`lift_until_clear` for both people: ``solve(push)`` -> (pa, pb), ``push`` (T,)
    metres moving the hand targets away from the partner's body, grown (smoothed in time)
    where the bodies interpenetrate by more than 60% of the tolerance."""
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
