"""Body deformation that the tracker's skinning cannot express: pose-dependent corrective
shapes and soft-tissue secondary motion, applied to the performer's body only.

The tracker skins its template with :func:`mhhi.skinning.skin_vertices` (DQS), i.e. every
vertex follows one rigid blend of its bones. A real person differs from that in two ways,
both synthesised here per frame over a whole motion clip (``poses (T, 39)``):

Correctives (:func:`corrective_offsets`)
----------------------------------------
For each joint ``j`` of ``CORRECTIVE_JOINTS`` (shoulders, elbows, hips, knees) with child
joint ``c`` and rest bone direction ``u0 = (J_c - J_j) / |J_c - J_j|``, the local rotation
``L_j(t) = R_parent(t)^T R_j(t)`` (from :func:`mhhi.kinematics.forward_kinematics`) swings the
child bone to ``u(t) = L_j(t) u0``. The flexion angle and the fold direction (rest space) are
the swing part of ``L_j`` (twist about the bone is ignored)::

    theta_j = atan2(|u x u0|, u . u0),     f_j = (u - (u . u0) u0) / |u - (u . u0) u0|

For rest vertex ``x_v`` with rest normal ``n_v``, axial coordinate ``a = (x_v - J_j) . u0``
and unit-ish radial direction ``g_v = perp / sqrt(|perp|^2 + eps^2)``
(``perp = x_v - J_j - a u0``, ``eps = 5 mm``)::

    d_v(t) = sum_j A_j s(theta_j) q_j(v) side_j(v, t) n_v
    s(theta) = smoothstep(theta / 120 deg)              (0 at rest, 1 from 120 degrees)
    side_j = ((1 + g_v . f_j) / 2)^2                    (1 on the flexor side, 0 opposite)
    q_j ∝ m_j(v) exp(-|x_v - J_j|^2 / (2 sigma_j^2)) (1 - 2 exp(-a^2 / (2 (0.35 sigma_j)^2)))

so the flexor side creases inwards at the joint line (``q < 0``) and bulges outwards on
both segments beside it (``q > 0``). ``m_j(v)`` is the sum of the vertex's skinning weights on
the bones of the joint's two adjacent parts (``JOINT_PART[j]``, ``JOINT_PART[parent j]``), a
smooth restriction to them. ``q_j`` is scaled so ``max_v |q_j| = 1``, then every joint's is
divided by ``max(1, sum_k |q_k(v)|)``, hence ``|d_v| <= max_j A_j <= corrective_mm``.
``A_j = corrective_mm * U(0.8, 1)`` and ``sigma_j = 0.22 |J_c - J_j| * U(0.9, 1.1)`` are drawn
per joint from the seed. ``d`` is a rest-space offset; :func:`deform_body` skins
``rest + d(t)`` with the actor's own skinning, which is pose-dependent shape that skinning
of the rest mesh cannot produce.

Soft tissue (:func:`soft_tissue_offsets`)
-----------------------------------------
Regions ``R`` of ``SOFT_REGIONS`` (belly, chest, buttocks, thighs, upper arms): an anchor
point ``P_R`` rigidly on bone ``b_R`` at a seeded fraction along it, a centre ``c_R`` (the
anchor itself, or for a one-sided region the surface vertex seen from ``P_R`` closest to the
region's side direction), a seeded extent ``rho_R`` and vertex weights
``w_R(v) ∝ m_R(v) exp(-|x_v - c_R|^2 / (2 rho_R^2))`` (peak 1, divided by
``max(1, sum_R w_R(v))``). Each region carries a 3-D isotropic damped spring, natural
frequency ``omega_R = 2 pi U(frequency_hz)``, damping ratio ``zeta_R = U(damping_ratio)``::

    x'' = -omega^2 x - 2 zeta omega x' - gain a_R(t),     x(0) = x'(0) = 0

with ``a_R`` the world acceleration of the anchor, central second differences of its
positions at ``fps`` (the clip's ends padded linearly, so ``a = 0`` at the first and last
frame). The input is held constant over each frame interval and the ODE integrated exactly
(zero-order hold, ``[x, x']_{k+1} = Phi [x, x']_k + Gamma u_k`` with
``Phi = expm(M h)``, ``Gamma = int_0^h expm(M s) ds B``). The world offset of vertex ``v`` is
``sum_R w_R(v) clamp(x_R)``, ``clamp(x) = L tanh(|x| / L) x / |x|`` with ``L = soft_tissue_mm``,
hence bounded by ``soft_tissue_mm``. A pose held still has zero acceleration and stays at 0.

Determinism: every random choice comes from ``np.random.SeedSequence(seed)``;
:func:`deform_body` spawns one child stream for the correctives and one for the soft tissue.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from mhhi.actor import Actor
from mhhi.geometry import vertex_normals
from mhhi.kinematics import Posed, forward_kinematics
from mhhi.skeleton import JOINT_PART, JOINTS, N_DOFS, PARENTS, PARTS
from mhhi.skinning import skin_vertices

__all__ = [
    "BodyDeformationConfig", "BodyDeformationError", "CORRECTIVE_JOINTS", "SOFT_REGIONS", "SoftTissueRegions",
    "corrective_offsets", "damped_spring_response", "deform_body", "soft_tissue_offsets", "soft_tissue_regions",
]


class BodyDeformationError(ValueError):
    """Bad input to the body deformation; the message names the parameter or actor."""


@dataclass(frozen=True)
class BodyDeformationConfig:
    """Amplitudes (millimetres) and spring ranges of the body deformation.

    corrective_mm : peak corrective displacement at full flexion (bound on it, every frame).
    soft_tissue_mm : bound on the soft-tissue offset (smooth tanh clamp).
    frequency_hz : (lo, hi) spring natural frequency range, drawn per region per actor.
    damping_ratio : (lo, hi) spring damping ratio range, drawn per region per actor.
    gain : how strongly the anchor's acceleration drives the spring (1 = pure inertia).
    """

    corrective_mm: float = 12.0
    soft_tissue_mm: float = 15.0
    frequency_hz: tuple = (2.0, 4.0)
    damping_ratio: tuple = (0.15, 0.35)
    gain: float = 1.0

    def __post_init__(self) -> None:
        for name in ("corrective_mm", "soft_tissue_mm", "gain"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating, np.integer)) and np.isfinite(v) and v >= 0):
                raise BodyDeformationError(f"BodyDeformationConfig.{name} must be a finite number >= 0, got {v!r}")
        for name, lo_ok in (("frequency_hz", lambda lo: lo > 0), ("damping_ratio", lambda lo: lo >= 0)):
            v = getattr(self, name)
            try:
                lo, hi = (float(x) for x in v)
            except (TypeError, ValueError):
                raise BodyDeformationError(f"BodyDeformationConfig.{name} must be a (lo, hi) pair, got {v!r}") from None
            if not (np.isfinite(lo) and np.isfinite(hi) and lo_ok(lo) and lo <= hi):
                raise BodyDeformationError(
                    f"BodyDeformationConfig.{name} must be finite with lo <= hi and lo "
                    f"{'> 0' if name == 'frequency_hz' else '>= 0'}, got {v!r}")


# --- shared helpers ---------------------------------------------------------------------------
_EPS_RADIAL = 0.005  # m, softening of the radial direction near a bone axis
_CUT = 1e-3  # region weights below this are set to 0 (continuously: max(0, w - c) / (1 - c))
_FULL_FLEXION = np.deg2rad(120.0)


def _child(j: int) -> int:
    return PARENTS.index(j)


def _rng(seed_or_rng, name: str) -> np.random.Generator:
    if isinstance(seed_or_rng, np.random.Generator):
        return seed_or_rng
    if isinstance(seed_or_rng, np.random.SeedSequence):
        return np.random.default_rng(seed_or_rng)
    if isinstance(seed_or_rng, (int, np.integer)) and not isinstance(seed_or_rng, bool) and seed_or_rng >= 0:
        return np.random.default_rng(np.random.SeedSequence(int(seed_or_rng)))
    raise BodyDeformationError(f"{name} must be a non-negative int, a SeedSequence or a Generator, got {seed_or_rng!r}")


def _check_inputs(actor: Actor, poses: np.ndarray, config) -> np.ndarray:
    if not isinstance(actor, Actor):
        raise BodyDeformationError(f"actor must be an mhhi.actor.Actor, got {type(actor).__name__}")
    if not isinstance(config, BodyDeformationConfig):
        raise BodyDeformationError(f"config must be a BodyDeformationConfig, got {type(config).__name__}")
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != N_DOFS or len(p) == 0:
        raise BodyDeformationError(f"actor {actor.name}: poses must have shape (T, {N_DOFS}) with T >= 1, got {p.shape}")
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
        raise BodyDeformationError(f"actor {actor.name}: poses has non-finite values at frame {bad}")
    return p


def _check_fps(fps) -> float:
    try:
        f = float(fps)
    except (TypeError, ValueError):
        raise BodyDeformationError(f"fps must be a positive number, got {fps!r}") from None
    if not (np.isfinite(f) and f > 0):
        raise BodyDeformationError(f"fps must be a positive number, got {fps!r}")
    return f


def _membership(actor: Actor, parts) -> np.ndarray:
    """(V,) sum of each vertex's skinning weights on the bones of the named parts."""
    idx = [PARTS.index(p) for p in parts]
    bones = [b for b in range(len(JOINTS)) if JOINT_PART[b] in idx]
    return actor.weights[:, bones].sum(1)


def _cut(w: np.ndarray) -> np.ndarray:
    return np.maximum(w - _CUT, 0.0) / (1.0 - _CUT)


# --- correctives ------------------------------------------------------------------------------
#: Joints that receive corrective shapes (each has one child joint along its bone).
CORRECTIVE_JOINTS: tuple[str, ...] = ("shoulder_l", "elbow_l", "shoulder_r", "elbow_r", "hip_l", "knee_l", "hip_r", "knee_r")


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _corrective_basis(actor: Actor, rng: np.random.Generator, config: BodyDeformationConfig):
    """Per-joint static fields: amplitude A (J,) m, q (J, V), radial directions g (J, V, 3), u0 (J, 3)."""
    x = actor.vertices
    rj = actor.skeleton.rest_joints
    draws = rng.random((len(CORRECTIVE_JOINTS), 2))
    A = config.corrective_mm * 1e-3 * (0.8 + 0.2 * draws[:, 0])
    q = np.zeros((len(CORRECTIVE_JOINTS), len(x)))
    g = np.zeros((len(CORRECTIVE_JOINTS), len(x), 3))
    u0 = np.zeros((len(CORRECTIVE_JOINTS), 3))
    for i, name in enumerate(CORRECTIVE_JOINTS):
        j = JOINTS.index(name)
        c = _child(j)
        bone = rj[c] - rj[j]
        length = float(np.linalg.norm(bone))
        if not length > 0:
            raise BodyDeformationError(f"actor {actor.name}: bone {name} has zero rest length")
        u0[i] = bone / length
        sigma = 0.22 * length * (0.9 + 0.2 * draws[i, 1])
        rel = x - rj[j]
        a = rel @ u0[i]
        perp = rel - a[:, None] * u0[i]
        g[i] = perp / np.sqrt((perp ** 2).sum(1) + _EPS_RADIAL ** 2)[:, None]
        m = _membership(actor, (PARTS[JOINT_PART[j]], PARTS[JOINT_PART[PARENTS[j]]]))
        r = m * np.exp(-(rel ** 2).sum(1) / (2 * sigma ** 2))
        prof = 1.0 - 2.0 * np.exp(-a ** 2 / (2 * (0.35 * sigma) ** 2))
        qi = r * prof
        peak = np.abs(qi).max()
        if not peak > 0:
            raise BodyDeformationError(f"actor {actor.name}: no vertices near joint {name} for its corrective")
        qi = qi / peak
        q[i] = np.sign(qi) * _cut(np.abs(qi))
    q /= np.maximum(1.0, np.abs(q).sum(0))
    return A, q, g, u0


def _swing(posed: Posed, u0: np.ndarray):
    """Flexion angle (T, J) and rest-space fold direction (T, J, 3) of CORRECTIVE_JOINTS."""
    ji = [JOINTS.index(n) for n in CORRECTIVE_JOINTS]
    pi = [PARENTS[j] for j in ji]
    R = posed.rotations
    L = np.einsum("tjki,tjkl->tjil", R[:, pi], R[:, ji])  # R_parent^T R_j
    u = np.einsum("tjil,jl->tji", L, u0)
    cos = np.einsum("tji,ji->tj", u, u0)
    sin = np.linalg.norm(np.cross(u, u0), axis=-1)  # exactly 0 when the bone has not swung
    w = u - cos[..., None] * u0
    f = w / np.maximum(np.linalg.norm(w, axis=-1, keepdims=True), 1e-12)
    return np.arctan2(sin, cos), f


def corrective_offsets(actor: Actor, poses: np.ndarray, rng_or_seed, config: BodyDeformationConfig = BodyDeformationConfig()) -> np.ndarray:
    """Pose-dependent corrective shapes in rest space (see the module docstring).

    Parameters
    ----------
    actor : the performer.
    poses : (T, 39) pose vectors.
    rng_or_seed : int >= 0, ``np.random.SeedSequence`` or ``np.random.Generator`` (per-joint
        amplitude and width).
    config : amplitudes; ``corrective_mm`` bounds every vertex offset.

    Returns
    -------
    (T, V, 3) float, metres, rest-space offsets ``d_v(t)`` along the rest normals; exactly 0
    at the rest pose, ``|d_v(t)| <= config.corrective_mm`` mm.
    """
    p = _check_inputs(actor, poses, config)
    rng = _rng(rng_or_seed, "rng_or_seed")
    A, q, g, u0 = _corrective_basis(actor, rng, config)
    theta, f = _swing(forward_kinematics(actor.skeleton, p), u0)
    n = vertex_normals(actor.vertices, actor.faces)
    s = _smoothstep(theta / _FULL_FLEXION) * A  # (T, J)
    mag = np.zeros((len(p), actor.n_vertices))
    for i in range(len(CORRECTIVE_JOINTS)):
        sup = np.flatnonzero(q[i])
        side = (0.5 * (1.0 + f[:, i] @ g[i, sup].T)) ** 2  # (T, S)
        mag[:, sup] += s[:, i, None] * q[i, sup] * side
    return mag[..., None] * n


# --- soft tissue ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Region:
    name: str
    joint: str  # the bone (owned by this joint) carrying the anchor
    toward: str  # the anchor lies at fraction alpha from `joint` towards this joint
    alpha: tuple  # (lo, hi) seeded
    side: tuple | None  # one-sided region: rest-space direction from the anchor to its centre
    extent: tuple  # (lo, hi) metres at 1.75 m stature, seeded
    parts: tuple  # parts whose skinning weights restrict the region


#: Soft-tissue regions (anchored on the bone ``joint``).
SOFT_REGIONS: tuple[_Region, ...] = (
    _Region("belly", "pelvis", "spine", (0.6, 1.0), (0.0, 1.0, 0.0), (0.08, 0.11), ("pelvis", "torso")),
    _Region("chest", "spine", "neck", (0.5, 0.7), (0.0, 1.0, 0.0), (0.08, 0.11), ("torso",)),
    _Region("buttock_l", "pelvis", "hip_l", (0.5, 0.8), (0.0, -1.0, 0.0), (0.07, 0.09), ("pelvis", "thigh_l")),
    _Region("buttock_r", "pelvis", "hip_r", (0.5, 0.8), (0.0, -1.0, 0.0), (0.07, 0.09), ("pelvis", "thigh_r")),
    _Region("thigh_l", "hip_l", "knee_l", (0.3, 0.5), None, (0.08, 0.11), ("thigh_l",)),
    _Region("thigh_r", "hip_r", "knee_r", (0.3, 0.5), None, (0.08, 0.11), ("thigh_r",)),
    _Region("upper_arm_l", "shoulder_l", "elbow_l", (0.4, 0.6), (0.0, 0.0, -1.0), (0.05, 0.07), ("upper_arm_l",)),
    _Region("upper_arm_r", "shoulder_r", "elbow_r", (0.4, 0.6), (0.0, 0.0, -1.0), (0.05, 0.07), ("upper_arm_r",)),
)


@dataclass(frozen=True)
class SoftTissueRegions:
    """The seeded soft-tissue regions of one actor.

    names : (R,) region names (``SOFT_REGIONS``).
    bones : (R,) int joint index of each region's bone.
    anchors : (R, 3) rest anchor points on the bones, metres.
    centres : (R, 3) rest region centres, metres.
    extent : (R,) Gaussian extent rho_R, metres.
    weights : (R, V) vertex weights w_R(v) in [0, 1], column sums <= 1.
    omega : (R,) natural angular frequency, rad/s.
    zeta : (R,) damping ratio.
    """

    names: tuple
    bones: np.ndarray
    anchors: np.ndarray
    centres: np.ndarray
    extent: np.ndarray
    weights: np.ndarray
    omega: np.ndarray
    zeta: np.ndarray


def soft_tissue_regions(actor: Actor, seed, config: BodyDeformationConfig = BodyDeformationConfig()) -> SoftTissueRegions:
    """Draw the soft-tissue regions of ``actor`` from ``seed`` (int, SeedSequence or Generator):
    per region the anchor fraction along its bone, the extent, the spring frequency and damping
    (four uniform draws per region, in ``SOFT_REGIONS`` order). See the module docstring."""
    if not isinstance(actor, Actor):
        raise BodyDeformationError(f"actor must be an mhhi.actor.Actor, got {type(actor).__name__}")
    if not isinstance(config, BodyDeformationConfig):
        raise BodyDeformationError(f"config must be a BodyDeformationConfig, got {type(config).__name__}")
    rng = _rng(seed, "seed")
    x = actor.vertices
    rj = actor.skeleton.rest_joints
    scale = actor.skeleton.stature() / 1.75
    u = rng.random((len(SOFT_REGIONS), 4))
    lerp = lambda rng_pair, t: rng_pair[0] + (rng_pair[1] - rng_pair[0]) * t  # noqa: E731
    bones, anchors, centres, extent, weights = [], [], [], [], []
    for k, reg in enumerate(SOFT_REGIONS):
        j, c = JOINTS.index(reg.joint), JOINTS.index(reg.toward)
        P = rj[j] + lerp(reg.alpha, u[k, 0]) * (rj[c] - rj[j])
        rho = lerp(reg.extent, u[k, 1]) * scale
        m = _membership(actor, reg.parts)
        if reg.side is None:
            centre = P
        else:
            cand = np.flatnonzero(m > 0.5)
            if len(cand) == 0:
                raise BodyDeformationError(f"actor {actor.name}: no vertices for soft-tissue region {reg.name}")
            d = x[cand] - P
            cosang = (d @ np.asarray(reg.side)) / np.maximum(np.linalg.norm(d, axis=1), 1e-12)
            centre = x[cand[np.argmax(cosang)]]
        w = m * np.exp(-((x - centre) ** 2).sum(1) / (2 * rho ** 2))
        if not w.max() > 0:
            raise BodyDeformationError(f"actor {actor.name}: soft-tissue region {reg.name} has no weight")
        bones.append(j)
        anchors.append(P)
        centres.append(centre)
        extent.append(rho)
        weights.append(_cut(w / w.max()))
    W = np.array(weights)
    W /= np.maximum(1.0, W.sum(0))
    omega = 2 * np.pi * lerp(config.frequency_hz, u[:, 2])
    zeta = lerp(config.damping_ratio, u[:, 3])
    return SoftTissueRegions(tuple(r.name for r in SOFT_REGIONS), np.array(bones), np.array(anchors), np.array(centres),
                             np.array(extent), W, omega, zeta)


def _discretise(omega: float, zeta: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of x'' = -w^2 x - 2 z w x' + u over a step h."""
    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 0] = -omega ** 2
    M[1, 1] = -2.0 * zeta * omega
    M[1, 2] = 1.0
    E = expm(M * h)
    return E[:2, :2], E[:2, 2]


def damped_spring_response(accel: np.ndarray, fps: float, omega: np.ndarray, zeta: np.ndarray, gain: float = 1.0) -> np.ndarray:
    """Displacement of damped springs driven by their anchors' accelerations.

    Integrates ``x'' = -omega^2 x - 2 zeta omega x' - gain a(t)`` from ``x = x' = 0`` at frame 0,
    exactly for an input held constant over each frame interval (zero-order hold):
    ``[x, x']_{k+1} = Phi [x, x']_k - gain Gamma a_k``, ``Phi = expm(M / fps)``,
    ``Gamma = int_0^{1/fps} expm(M s) ds [0, 1]^T``, ``M = [[0, 1], [-omega^2, -2 zeta omega]]``.

    Parameters
    ----------
    accel : (T, R, 3) anchor accelerations a_k, m/s^2, one per frame.
    fps : frame rate, Hz.
    omega : (R,) natural angular frequencies, rad/s (> 0).
    zeta : (R,) damping ratios (>= 0).
    gain : input gain.

    Returns
    -------
    (T, R, 3) float, metres: x at each frame (x[0] = 0; x[k] depends on a[0..k-1]).
    """
    a = np.asarray(accel, dtype=np.float64)
    h = 1.0 / _check_fps(fps)
    omega = np.atleast_1d(np.asarray(omega, np.float64))
    zeta = np.atleast_1d(np.asarray(zeta, np.float64))
    if a.ndim != 3 or a.shape[1:] != (len(omega), 3) or zeta.shape != omega.shape:
        raise BodyDeformationError(f"accel must be (T, R, 3) with R = len(omega) = len(zeta), got accel {a.shape}, "
                                   f"omega {omega.shape}, zeta {zeta.shape}")
    if not (np.all(omega > 0) and np.all(zeta >= 0) and np.all(np.isfinite(a))):
        raise BodyDeformationError("omega must be > 0, zeta >= 0 and accel finite")
    mats = [_discretise(w, z, h) for w, z in zip(omega, zeta)]
    Phi = np.array([m[0] for m in mats])  # (R, 2, 2)
    Gam = np.array([m[1] for m in mats])  # (R, 2)
    out = np.zeros_like(a)
    x = np.zeros(a.shape[1:])
    v = np.zeros(a.shape[1:])
    u = -float(gain) * a
    for k in range(len(a) - 1):
        x, v = (Phi[:, 0, 0, None] * x + Phi[:, 0, 1, None] * v + Gam[:, 0, None] * u[k],
                Phi[:, 1, 0, None] * x + Phi[:, 1, 1, None] * v + Gam[:, 1, None] * u[k])
        out[k + 1] = x
    return out


def _anchor_accelerations(actor: Actor, poses: np.ndarray, fps: float, regions: SoftTissueRegions) -> np.ndarray:
    """(T, R, 3) central second differences of the anchors' world positions (ends padded linearly)."""
    posed = forward_kinematics(actor.skeleton, poses)
    rj = actor.skeleton.rest_joints
    b = regions.bones
    pos = np.einsum("trij,rj->tri", posed.rotations[:, b], regions.anchors - rj[b]) + posed.positions[:, b]
    if len(pos) < 3:
        return np.zeros_like(pos)
    padded = np.concatenate([2 * pos[:1] - pos[1:2], pos, 2 * pos[-1:] - pos[-2:-1]])
    return (padded[2:] - 2 * padded[1:-1] + padded[:-2]) * fps ** 2


def _soft_clamp(x: np.ndarray, limit: float) -> np.ndarray:
    r = np.linalg.norm(x, axis=-1, keepdims=True)
    if limit == 0:
        return np.zeros_like(x)
    return np.where(r > 0, limit * np.tanh(r / limit) * x / np.maximum(r, 1e-300), 0.0)


def soft_tissue_offsets(actor: Actor, poses: np.ndarray, fps: float, seed,
                        config: BodyDeformationConfig = BodyDeformationConfig()) -> np.ndarray:
    """Soft-tissue secondary motion: world offsets of the vertices (see the module docstring).

    Parameters
    ----------
    actor : the performer.
    poses : (T, 39) pose vectors of consecutive frames.
    fps : frame rate, Hz.
    seed : int >= 0, SeedSequence or Generator (the regions, :func:`soft_tissue_regions`).
    config : spring ranges, gain and the bound ``soft_tissue_mm``.

    Returns
    -------
    (T, V, 3) float, metres, world offsets ``sum_R w_R(v) clamp(x_R(t))``; 0 at frame 0 and
    for a pose held still; ``|offset| <= config.soft_tissue_mm`` mm.
    """
    p = _check_inputs(actor, poses, config)
    f = _check_fps(fps)
    regions = soft_tissue_regions(actor, seed, config)
    acc = _anchor_accelerations(actor, p, f, regions)
    x = damped_spring_response(acc, f, regions.omega, regions.zeta, config.gain)
    xc = _soft_clamp(x, config.soft_tissue_mm * 1e-3)
    return np.einsum("rv,trc->tvc", regions.weights, xc)


# --- both -------------------------------------------------------------------------------------
def deform_body(actor: Actor, poses: np.ndarray, fps: float, seed: int,
                config: BodyDeformationConfig = BodyDeformationConfig()) -> np.ndarray:
    """The performer's deformed body over a clip.

    ``X_v(t) = skin_t(x_v + d_v(t)) + o_v(t)``: the rest mesh plus the corrective offsets
    ``d`` (:func:`corrective_offsets`) skinned with the actor's own skinning at pose ``t``,
    plus the soft-tissue world offsets ``o`` (:func:`soft_tissue_offsets`). The two draw
    from the children 0 and 1 of ``np.random.SeedSequence(seed)``.

    Parameters
    ----------
    actor : the performer.
    poses : (T, 39) pose vectors of consecutive frames.
    fps : frame rate, Hz.
    seed : int >= 0.
    config : amplitudes and spring ranges.

    Returns
    -------
    (T, V, 3) float, metres, world vertex positions. Equal to ``actor.skin(poses)`` at the
    rest pose held still.
    """
    p = _check_inputs(actor, poses, config)
    f = _check_fps(fps)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise BodyDeformationError(f"seed must be a non-negative int, got {seed!r}")
    s_corr, s_soft = np.random.SeedSequence(int(seed)).spawn(2)
    d = corrective_offsets(actor, p, s_corr, config)
    posed = forward_kinematics(actor.skeleton, p)
    out = np.empty_like(d)
    for t in range(len(p)):
        frame = Posed(posed.rotations[t], posed.positions[t], posed.dof_axes[t])
        out[t] = skin_vertices(actor.skeleton, actor.weights, actor.vertices + d[t], p[t],
                               method=actor.skinning, posed=frame)
    out += soft_tissue_offsets(actor, p, f, s_soft, config)
    return out
