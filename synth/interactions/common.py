"""What every interaction shares: the clip type, the local two-person frame, the per-person
grounding, the seeded breathing, and :func:`staged`, which turns a choreography into a clip.

A choreography ``(actors, t (T,), rng, params) -> (T, 2, 39)`` poses the pair in a local frame:
A at (-gap/2, 0) facing +X, B at (+gap/2, 0) facing -X (:func:`facing`). :func:`staged` then
rotates the pair about Z by a seeded facing angle, shifts it by a seeded offset, clamps to the
joint limits and resolves interpenetration (:func:`mhhi.synth.contact.resolve_by_separation`).
Hands cannot pronate in this skeleton, so two people "holding hands" stack their palm-down
hands, palms overlapping, A's on top (:func:`clasp`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from mhhi.skeleton import JOINTS, clamp_to_limits, dof_index

from ..contact import resolve_by_separation

D = dof_index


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


def smoothstep(x):
    """``3 x^2 - 2 x^3`` of ``x`` clipped to [0, 1]: a ramp from 0 to 1 with zero slope at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def window(t, t0, t1, ramp):
    """Smooth 0 -> 1 (from t0 over ``ramp`` s) -> 0 (ending at t1)."""
    return smoothstep((t - t0) / ramp) * (1 - smoothstep((t - (t1 - ramp)) / ramp))


def base_pose(actor, T):
    """(T, 39) standing pose, arms hanging slightly forward, elbows a little bent."""
    p = np.repeat(actor.rest_pose()[None], T, 0)
    for s in "lr":
        p[:, D(f"shoulder_{s}_raise")] = np.deg2rad(-78)
        p[:, D(f"shoulder_{s}_swing")] = np.deg2rad(8)
        p[:, D(f"elbow_{s}_flex")] = np.deg2rad(15)
    return p


def ground(actor, poses):
    """Set pelvis z per frame so the lowest skinned vertex is at z = 0."""
    out = clamp_to_limits(poses)
    v = actor.skin(out)
    out[:, D("pelvis_tz")] -= v[..., 2].min(axis=-1)
    return out


def place(poses, theta, offset):
    """Rotate the pair (T, 2, 39) about the world Z axis through the origin by ``theta`` and shift."""
    out = poses.copy()
    c, s = np.cos(theta), np.sin(theta)
    x, y = poses[..., 0], poses[..., 1]
    out[..., 0] = c * x - s * y + offset[0]
    out[..., 1] = s * x + c * y + offset[1]
    out[..., D("pelvis_yaw")] += theta
    return out


def facing(actors, T, gap):
    """Local frame: A at (-gap/2, 0) facing +X, B at (+gap/2, 0) facing -X."""
    pa, pb = base_pose(actors[0], T), base_pose(actors[1], T)
    pa[:, 0], pa[:, 1], pa[:, D("pelvis_yaw")] = -gap / 2, 0.0, -np.pi / 2
    pb[:, 0], pb[:, 1], pb[:, D("pelvis_yaw")] = gap / 2, 0.0, np.pi / 2
    return pa, pb


def arm_length(actor, side):
    """Shoulder-to-wrist distance (m) of ``actor``'s ``side`` ("l" / "r") arm at rest."""
    j = actor.skeleton.rest_joints
    return float(np.linalg.norm(j[JOINTS.index(f"wrist_{side}")] - j[JOINTS.index(f"shoulder_{side}")]))


def clasp(point, forward_a):
    """Wrist targets of two palm-down hands held palms overlapping at ``point (T, 3)``: A's
    (pointing along ``forward_a``) on top. Returns (target_a, target_b)."""
    f = np.asarray(forward_a, dtype=np.float64)
    up = np.array([0.0, 0.0, 1.0])
    return point - 0.075 * f + 0.02 * up, point + 0.075 * f - 0.02 * up


def breathe(P, t, rng, amp_deg=2.0):
    """Small seeded spine / neck motion so nobody stands frozen."""
    ph = rng.uniform(0, 2 * np.pi, 3)
    P[:, D("spine_flex")] += np.deg2rad(amp_deg) * np.sin(2 * np.pi * 0.3 * t + ph[0])
    P[:, D("spine_twist")] += np.deg2rad(amp_deg) * np.sin(2 * np.pi * 0.23 * t + ph[1])
    P[:, D("neck_flex")] += np.deg2rad(amp_deg) * np.sin(2 * np.pi * 0.27 * t + ph[2])
    return P


def heading(poses):
    """Facing (forward) and right unit vectors (T, 3) of poses (T, 39) (rest faces +Y, right +X)."""
    yaw = poses[:, D("pelvis_yaw")]
    z = np.zeros(len(poses))
    return np.stack([-np.sin(yaw), np.cos(yaw), z], 1), np.stack([np.cos(yaw), np.sin(yaw), z], 1)


def staged(name: str, choreography: Callable) -> Callable:
    """The clip generator ``(actors, n_frames, fps, seed, params) -> MotionClip`` of a
    choreography: one ``np.random.default_rng(seed)`` drives the choreography, then the facing
    angle ``theta ~ U(-pi, pi)`` and the offset ``~ U(-0.3, 0.3)^2`` m of the pair; the placed
    poses are clamped to the limits and their interpenetration resolved and measured."""

    def generate(actors, n_frames: int, fps: float, seed: int, params: dict) -> MotionClip:
        """The clip of the choreography (see :func:`staged`)."""
        rng = np.random.default_rng(seed)
        t = np.arange(n_frames) / float(fps)
        poses = choreography(actors, t, rng, params)
        theta = rng.uniform(-np.pi, np.pi)
        offset = rng.uniform(-0.3, 0.3, 2)
        poses = clamp_to_limits(place(poses, theta, offset))
        poses, depth, dist = resolve_by_separation(actors, poses)
        return MotionClip(name, poses, float(fps), int(seed), params, depth * 1000.0, dist * 1000.0)

    return generate
