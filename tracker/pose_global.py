"""Global pose search by interacting simulated annealing (ISA), after Gall et al. [16].

Used when the local optimisation got stuck (:func:`mhhi.tracker.consistency.needs_global`): a set
of ``N`` particles (poses of one person) is annealed towards low energy, typically the batched
Eq. 11 consistency error (:class:`mhhi.tracker.consistency.ConsistencyEnergy`).

Algorithm (one person, 39 DOFs)::

    x_0^i = clamp(pose0 + N(0, diag(sigma0^2)))          (particle 0 = pose0 itself)
    for t = 0 .. T-1:
        E_i = energy(x^i)
        w_i = exp(-beta_t (E_i - min E))     beta_t: adaptive (ESS = survival_rate N, never
                                             decreasing) or beta0 (t + 1)^power
        selection (ISA kernel, eps_t = 1 / max w = 1):
            particle i is kept with probability w_i, otherwise replaced by particle j drawn
            with probability w_j / sum w      (the best particle always survives)
        mutation: x^i += N(0, diag(sigma_t^2)),
            sigma_t = clip(mutation_scale * std_i(x^i), min_sigma, sigma0)   per DOF
        clamp to the joint limits
    return the best particle ever evaluated

``sigma0`` is per DOF: DOFs with ``sigma0 = 0`` are not searched (kept at ``pose0``). The
default (:func:`initial_sigma`) is small for all DOFs and large for the DOFs that move the
*stuck* parts (``GlobalSearchConfig.stuck_parts``; e.g. the parts whose Eq. 11 terms are
large). The covariance shrinks with the particle set's spread, as in [16] (the mutation is
proportional to the sample standard deviation), so the search goes from global to local as
``beta_t`` grows. Everything random comes from ``numpy.random.default_rng(seed)``: the search
is deterministic per seed (given a deterministic energy).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mhhi.skeleton import DOF_JOINT, DOFS, JOINT_PART, N_DOFS, PARENTS, PARTS, clamp_to_limits

_IS_T = np.array([d.kind == "t" for d in DOFS])


def dofs_of_parts(parts) -> np.ndarray:
    """DOF indices that move the given body parts (names or indices) relative to the torso: the
    DOFs of the joints whose bone is in the part and of their parent joints (the pelvis' global
    DOFs excluded)."""
    idx = {PARTS.index(p) if isinstance(p, str) else int(p) for p in parts}
    joints = {j for j, part in enumerate(JOINT_PART) if part in idx}
    joints |= {PARENTS[j] for j in joints if PARENTS[j] > 0}
    joints.discard(0)
    return np.array(sorted(i for i in range(N_DOFS) if DOF_JOINT[i] in joints), np.int64)


#: The limbs as chains of parts from the torso outwards.
LIMBS: tuple[tuple[str, ...], ...] = (
    ("upper_arm_l", "forearm_l", "hand_l"), ("upper_arm_r", "forearm_r", "hand_r"),
    ("thigh_l", "shin_l", "foot_l"), ("thigh_r", "shin_r", "foot_r"),
)


def limb_parts(parts) -> tuple[int, ...]:
    """The parts (indices) of every limb that contains one of ``parts`` (names or indices), plus
    ``parts`` themselves: a hand outside the silhouette may be lost at the shoulder, so the
    search must be free to move the whole arm."""
    idx = {PARTS.index(p) if isinstance(p, str) else int(p) for p in parts}
    out = set(idx)
    for limb in LIMBS:
        li = {PARTS.index(p) for p in limb}
        if li & idx:
            out |= li
    return tuple(sorted(out))


def initial_sigma(stuck_parts=(), *, rot_deg: float = 0.5, trans_m: float = 0.003, stuck_rot_deg: float = 40.0,
                  stuck_trans_m: float = 0.15, stuck_global: bool = False) -> np.ndarray:
    """(39,) initial standard deviations: ``rot_deg`` / ``trans_m`` everywhere, ``stuck_rot_deg``
    on :func:`dofs_of_parts` of ``stuck_parts``; ``stuck_global`` widens the pelvis (whole-body
    position ``stuck_trans_m``, orientation ``stuck_rot_deg / 2``)."""
    s = np.where(_IS_T, trans_m, np.deg2rad(rot_deg))
    d = dofs_of_parts(stuck_parts)
    if len(d):
        s[d] = np.deg2rad(stuck_rot_deg)
    if stuck_global:
        s[:3] = stuck_trans_m
        s[3:6] = np.deg2rad(stuck_rot_deg / 2)
    return s


@dataclass
class GlobalSearchConfig:
    """ISA settings (module docstring). ``initial_sigma`` (39,) overrides the default built from
    ``stuck_parts`` / ``stuck_global`` with :func:`initial_sigma`."""

    n_particles: int = 200
    n_iterations: int = 30
    initial_sigma: np.ndarray | None = None
    stuck_parts: tuple = ()
    stuck_global: bool = False
    #: annealing schedule: "adaptive" picks beta_t so that the effective sample size of the
    #: weights is survival_rate * N (independent of the energy's scale); "polynomial" uses
    #: beta_t = beta0 (t + 1)^power (1 / energy units). Either way beta_t never decreases.
    schedule: str = "adaptive"
    survival_rate: float = 0.25
    beta0: float = 40.0
    beta_power: float = 0.7
    #: mutation std = mutation_scale * particle std per DOF, clipped to [min_sigma, sigma0]
    mutation_scale: float = 0.5
    min_sigma_rot_deg: float = 0.1
    min_sigma_trans_m: float = 0.001
    seed: int = 0
    extra: dict = field(default_factory=dict)

    def sigma0(self) -> np.ndarray:
        if self.initial_sigma is not None:
            s = np.asarray(self.initial_sigma, np.float64).reshape(N_DOFS)
            return s
        return initial_sigma(self.stuck_parts, stuck_global=self.stuck_global)

    def beta(self, t: int, energies: np.ndarray | None = None, previous: float = 0.0) -> float:
        if self.schedule == "polynomial":
            return float(self.beta0 * (t + 1) ** self.beta_power)
        if self.schedule != "adaptive":
            raise ValueError("schedule must be 'adaptive' or 'polynomial'")
        return max(previous, adaptive_beta(energies, self.survival_rate))


def adaptive_beta(energies: np.ndarray, survival_rate: float) -> float:
    """The ``beta`` whose weights ``exp(-beta (E - min E))`` have an effective sample size
    ``(sum w)^2 / sum w^2`` of ``survival_rate * N`` (bisection on ``log beta``; the ESS falls
    monotonically with beta)."""
    e = np.asarray(energies, np.float64)
    e = e[np.isfinite(e)]
    d = e - e.min()
    if len(e) < 2 or not np.any(d > 0):
        return 0.0
    target = survival_rate * len(e)

    def ess(b):
        w = np.exp(-b * d)
        return w.sum() ** 2 / (w * w).sum()

    lo, hi = -10.0, 15.0  # log beta
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if ess(np.exp(mid)) > target:
            lo = mid
        else:
            hi = mid
    return float(np.exp(0.5 * (lo + hi)))


def isa_select(energies: np.ndarray, beta: float, rng: np.random.Generator) -> np.ndarray:
    """Indices after the ISA selection kernel with ``eps = 1 / max w``: particle ``i`` stays with
    probability ``w_i / max w``, else it is replaced by a draw from the normalised weights."""
    e = np.asarray(energies, np.float64)
    e = np.where(np.isfinite(e), e, np.inf)
    w = np.exp(-beta * (e - e.min()))  # max w = 1
    p = w / w.sum()
    keep = rng.random(len(e)) < w
    idx = np.arange(len(e))
    n_new = int((~keep).sum())
    if n_new:
        idx[~keep] = rng.choice(len(e), size=n_new, p=p)
    return idx


def global_search(actor, pose0: np.ndarray, energy_fn: Callable[[np.ndarray], np.ndarray],
                  config: GlobalSearchConfig | None = None) -> tuple[np.ndarray, dict]:
    """ISA search around ``pose0`` (39,) minimising ``energy_fn (S, 39) -> (S,)``.

    ``actor`` is accepted for symmetry with the local optimiser (the energy closes over the
    model); it is not used. Returns the best pose and ``info`` with ``energy`` (best),
    ``energy0`` (of ``pose0``), ``history`` (best energy after each iteration), ``n_evaluations``
    and ``seconds``."""
    cfg = config or GlobalSearchConfig()
    t0 = time.perf_counter()
    rng = np.random.default_rng(cfg.seed)
    pose0 = clamp_to_limits(np.asarray(pose0, np.float64).reshape(N_DOFS))
    sig0 = cfg.sigma0()
    active = sig0 > 0
    min_sig = np.where(_IS_T, cfg.min_sigma_trans_m, np.deg2rad(cfg.min_sigma_rot_deg))
    N = int(cfg.n_particles)
    x = np.repeat(pose0[None], N, 0)
    x[1:] += rng.standard_normal((N - 1, N_DOFS)) * sig0
    x = clamp_to_limits(x)
    best_pose, best_e = pose0.copy(), np.inf
    energy0 = None
    history = []
    n_eval = 0
    beta, betas = 0.0, []
    for t in range(cfg.n_iterations):
        e = np.asarray(energy_fn(x), np.float64).reshape(N)
        n_eval += N
        if energy0 is None:
            energy0 = float(e[0])
        i = int(np.nanargmin(np.where(np.isfinite(e), e, np.inf)))
        if e[i] < best_e:
            best_e, best_pose = float(e[i]), x[i].copy()
        history.append(best_e)
        if t == cfg.n_iterations - 1:
            break
        beta = cfg.beta(t, e, beta)
        betas.append(beta)
        x = x[isa_select(e, beta, rng)]
        spread = x.std(axis=0)
        sig = np.clip(cfg.mutation_scale * spread, min_sig, np.maximum(sig0, min_sig))
        sig = np.where(active, sig, 0.0)
        x = clamp_to_limits(x + rng.standard_normal(x.shape) * sig)
    info = dict(energy=best_e, energy0=energy0, history=np.array(history), betas=np.array(betas), n_evaluations=n_eval,
                seconds=time.perf_counter() - t0)
    return best_pose, info
