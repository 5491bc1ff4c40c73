"""Cloth simulation of fitted garments on two (or more) moving actors with MuJoCo flex.

Model (one MuJoCo model for the whole scene, so one actor's garments are pressed by the other):

* every bone ``b`` of every actor is a kinematic rigid body: a free joint whose state is
  overwritten before each step with the bone frame ``(R_b(t), x_b(t))`` of
  :func:`mhhi.kinematics.forward_kinematics` (poses linearly interpolated between frames) and
  the velocities ``v = (x(t+h) - x(t)) / h``, ``ω = log(R(t)ᵀ R(t+h)) / h`` (body frame); it
  carries collision capsules fitted to the rest mesh (median distance of the bone's vertices
  to the bone segment; torso and pelvis as horizontal capsules in slices);
* a garment is a 2-D flex: a free vertex is a point body with three slide joints and lumped
  mass ``m_i = ρ Σ_{f∋i} A_f / 3``; a pinned vertex is a joint-less child of a (geom-less)
  kinematic pin body of its bone, so it moves rigidly with the bone;
* inextensibility is MuJoCo's flex edge equality constraint (each edge keeps its rest length,
  soft with ``solref``), with edge damping; contacts flex-vs-capsule only (no self or
  cloth-cloth contact), integrator ``implicitfast``;
* start: blend from the rest pose (root x, y and yaw already those of frame 0, a rigid move)
  to frame 0 with a smoothstep over ``blend`` of ``settle_seconds``, then hold frame 0;
* after each output frame, every garment vertex inside (or within ``margin`` of) either REAL
  body mesh ``body_vertices[k][t]`` is moved to its closest surface point plus ``margin``
  along the outward direction (libigl signed distance, fast-winding-number sign) and its
  velocity zeroed; the penetration left afterwards, ``max(0, -s)``, is reported per frame.

Failure (NaN, MuJoCo's bad-acceleration reset, or a vertex farther than ``runaway`` metres
from its actor's nearest body vertex) raises :class:`~mhhi.synth.garments.GarmentError`
naming garment, actor and frame. MuJoCo runs single-threaded: identical inputs give
byte-identical outputs.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import igl
import mujoco
import numpy as np
from scipy.spatial import cKDTree

from mhhi.actor import Actor
from mhhi.kinematics import end_site_positions, forward_kinematics
from mhhi.rotation import matrix_to_quaternion
from mhhi.skeleton import JOINTS, N_JOINTS, PARENTS, check_pose_shape

from .garments import Garment, GarmentError

_J = {n: i for i, n in enumerate(JOINTS)}
_LEAF_END = {"neck": "head_top", "wrist_l": "fingertip_l", "wrist_r": "fingertip_r", "ankle_l": "toe_l",
             "ankle_r": "toe_r"}
_WIDE = ("pelvis", "spine")
_FWN = igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_FAST_WINDING_NUMBER


@dataclass(frozen=True)
class ClothConfig:
    """Solver settings.

    substeps : MuJoCo steps per output frame (timestep = 1 / (fps * substeps)) unless
        ``timestep`` (s) is given.
    stretch_solref : (timeconst s, dampratio) of the edge equality constraints (stretch stiffness).
    edge_damping : flex edge damping (N s/m).
    density : kg/m^2 override of the garments' fabric density (None = garment default).
    friction : sliding friction cloth/body (None = garment default, the largest of the garments).
    margin : m, contact margin in MuJoCo and the clearance the real-mesh push-out restores.
    radius : m, flex collision radius (cloth half thickness).
    settle_seconds : s from rest pose to frame 0; ``blend`` of it is the pose blend, the rest a hold.
    capsule_scale : multiplies the fitted capsule radii (< 1 under-approximates the body).
    runaway : m, largest allowed distance of a vertex from its actor's nearest body vertex.
    iterations : constraint solver iterations per step.
    """

    substeps: int = 8
    timestep: float | None = None
    stretch_solref: tuple[float, float] = (0.02, 1.0)
    edge_damping: float = 0.002
    density: float | None = None
    friction: float | None = None
    margin: float = 0.004
    radius: float = 0.002
    settle_seconds: float = 0.6
    blend: float = 0.6
    capsule_scale: float = 0.95
    runaway: float = 1.0
    iterations: int = 30


# ---------------------------------------------------------------------------------------------
# capsules


def fit_capsules(actor: Actor, scale: float = 1.0) -> list[tuple[int, np.ndarray, np.ndarray, float]]:
    """Collision capsules ``(bone, a, b, r)`` (rest world coordinates, metres) fitted to the rest
    mesh: for a limb bone the segment joint -> child joint (or end site) with ``r`` the median
    distance of the bone's vertices (argmax weight) to it; pelvis and spine bones get
    horizontal (x) capsules in three z slices spanning the slice's x extent, ``r`` = half the
    slice's y extent (20-80 % percentiles), kept only where the capsule axis lies inside the mesh."""
    V = actor.vertices
    bone_of = np.argmax(actor.weights, axis=1)
    rest = actor.skeleton.rest_joints
    ends = end_site_positions(actor.skeleton, forward_kinematics(actor.skeleton, actor.rest_pose()))
    out = []
    for b, name in enumerate(JOINTS):
        pts = V[bone_of == b]
        if len(pts) < 8:
            continue
        if name in _WIDE:
            lo, hi = np.percentile(pts[:, 2], [5, 95])
            for z0, z1 in zip(np.linspace(lo, hi, 4)[:-1], np.linspace(lo, hi, 4)[1:]):
                s = pts[(pts[:, 2] >= z0) & (pts[:, 2] <= z1)]
                if len(s) < 6:
                    continue
                y0, y1 = np.percentile(s[:, 1], [20, 80])
                x0, x1 = np.percentile(s[:, 0], [5, 95])
                r = 0.5 * (y1 - y0) * scale
                zc, yc = 0.5 * (z0 + z1), 0.5 * (y0 + y1)
                xa, xb = min(x0 + r, -1e-3), max(x1 - r, 1e-3)
                pa, pb = np.array([xa, yc, zc]), np.array([xb, yc, zc])
                axis_pts = pa + np.linspace(0, 1, 5)[:, None] * (pb - pa)
                if r > 0.01 and np.all(igl.fast_winding_number(V, actor.faces, axis_pts) > 0.5):
                    out.append((b, pa, pb, float(r)))  # slices whose axis leaves the body (crotch) dropped
            continue
        a = rest[b]
        kids = [j for j in range(N_JOINTS) if PARENTS[j] == b]
        e = ends[_LEAF_END[name]] if name in _LEAF_END else rest[kids[0]]
        ab = e - a
        t = np.clip((pts - a) @ ab / (ab @ ab), 0.0, 1.0)
        d = np.linalg.norm(pts - (a + t[:, None] * ab), axis=1)
        r = float(np.median(d)) * scale
        # keep the capsule inside the segment's span (caps add r at both ends)
        L = np.linalg.norm(ab)
        u = ab / L
        sh = min(r, 0.45 * L)
        out.append((b, a + sh * u, e - sh * u, r))
    return out


# ---------------------------------------------------------------------------------------------
# model


def _f(v) -> str:
    return " ".join(f"{x:.9g}" for x in np.ravel(v))


def _vertex_masses(g: Garment, density: float) -> np.ndarray:
    v, f = g.vertices, g.faces
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    m = np.zeros(len(v))
    np.add.at(m, f.ravel(), np.repeat(area / 3.0, 3))
    return np.maximum(m * density, 1e-6)


def _build_xml(actors, garments, config: ClothConfig, timestep: float) -> str:
    fr = config.friction
    if fr is None:
        fr = max([g.fabric.get("friction", 0.5) for gs in garments for g in gs] or [0.5])
    parts = [f'<mujoco model="cloth"><compiler angle="radian" autolimits="true"/>'
             f'<option timestep="{timestep:.9g}" integrator="implicitfast" solver="CG" '
             f'iterations="{config.iterations}" gravity="0 0 -9.81"/>'
             f'<size memory="512M"/><worldbody>']
    for k, actor in enumerate(actors):
        rest = actor.skeleton.rest_joints
        caps = fit_capsules(actor, config.capsule_scale)
        pins = {int(b) for g in garments[k] for b in np.unique(g.pin_bone) if b >= 0}
        for b in range(N_JOINTS):
            geoms = "".join(
                f'<geom type="capsule" fromto="{_f(a - rest[b])} {_f(e - rest[b])}" size="{r:.6g}" contype="2" '
                f'conaffinity="0" friction="{fr:.4g} 0.005 0.0001" margin="{config.margin:.6g}" mass="0"/>'
                for bb, a, e, r in caps if bb == b)
            parts.append(f'<body name="a{k}b{b}" pos="{_f(rest[b])}" gravcomp="1"><freejoint/>'
                         f'<inertial pos="0 0 0" mass="100" diaginertia="1 1 1"/>{geoms}</body>')
        for b in sorted(pins):
            kids = []
            for gi, g in enumerate(garments[k]):
                for i in np.flatnonzero(g.pin_bone == b):
                    kids.append(f'<body name="a{k}g{gi}v{i}" pos="{_f(g.vertices[i] - rest[b])}"/>')
            parts.append(f'<body name="a{k}p{b}" pos="{_f(rest[b])}" gravcomp="1"><freejoint/>'
                         f'<inertial pos="0 0 0" mass="100" diaginertia="1 1 1"/>{"".join(kids)}</body>')
        for gi, g in enumerate(garments[k]):
            rho = config.density if config.density is not None else g.fabric.get("density", 0.15)
            m = _vertex_masses(g, rho)
            for i in np.flatnonzero(g.pin_bone < 0):
                parts.append(f'<body name="a{k}g{gi}v{i}" pos="{_f(g.vertices[i])}">'
                             f'<joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/>'
                             f'<joint type="slide" axis="0 0 1"/>'
                             f'<inertial pos="0 0 0" mass="{m[i]:.6g}" diaginertia="1e-9 1e-9 1e-9"/></body>')
    parts.append("</worldbody><deformable>")
    eq = []
    for k in range(len(actors)):
        for gi, g in enumerate(garments[k]):
            name = f"a{k}g{gi}"
            bodies = " ".join(f"{name}v{i}" for i in range(len(g.vertices)))
            parts.append(f'<flex name="{name}" dim="2" radius="{config.radius:.6g}" body="{bodies}" '
                         f'vertex="{" ".join(["0 0 0"] * len(g.vertices))}" element="{_f(g.faces)}">'
                         f'<contact contype="0" conaffinity="2" selfcollide="none" condim="3" '
                         f'margin="{config.margin:.6g}" friction="{fr:.4g}"/>'
                         f'<edge damping="{config.edge_damping:.6g}"/></flex>')
            eq.append(f'<flex flex="{name}" solref="{_f(config.stretch_solref)}"/>')
    parts.append("</deformable><equality>" + "".join(eq) + "</equality></mujoco>")
    return "".join(parts)


# ---------------------------------------------------------------------------------------------
# kinematic driving


def _rot_log(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3) (angle < π)."""
    c = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    th = np.arccos(c)
    w = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    s = np.where(th < 1e-8, 0.5, th / (2 * np.sin(np.maximum(th, 1e-8))))
    return w * s[..., None]


def _start_pose(actor: Actor, pose0: np.ndarray) -> np.ndarray:
    p = actor.rest_pose().copy()
    p[[0, 1, 3]] = pose0[[0, 1, 3]]
    return p


def _smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3 - 2 * s)


# ---------------------------------------------------------------------------------------------
# honest push-out against the real meshes


def push_out(points: np.ndarray, body_vertices: np.ndarray, body_faces: np.ndarray, margin: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Move points inside or within ``margin`` of a closed mesh to ``c + margin · u``, ``c`` the
    closest surface point and ``u`` the unit outward direction (``(p - c)/|p - c|`` outside,
    its negation inside). Returns the new points (N, 3) and a (N,) bool mask of moved points."""
    s, _, c, _ = igl.signed_distance(np.ascontiguousarray(points), body_vertices, body_faces, sign_type=_FWN)
    moved = s < margin
    if not moved.any():
        return points, moved
    d = points[moved] - c[moved]
    n = np.linalg.norm(d, axis=1, keepdims=True)
    u = np.where(n > 1e-12, d / np.maximum(n, 1e-12), 0.0) * np.sign(s[moved])[:, None]
    # on the surface exactly: no direction; fall back on the face normal
    bad = n[:, 0] <= 1e-12
    if bad.any():
        fn = np.cross(body_vertices[body_faces[:, 1]] - body_vertices[body_faces[:, 0]],
                      body_vertices[body_faces[:, 2]] - body_vertices[body_faces[:, 0]])
        _, fi, _, _ = igl.signed_distance(np.ascontiguousarray(points[moved][bad]), body_vertices, body_faces,
                                          sign_type=_FWN)
        u[bad] = fn[fi] / np.linalg.norm(fn[fi], axis=1, keepdims=True)
    out = points.copy()
    out[moved] = c[moved] + margin * u
    return out, moved


def penetration_mm(points: np.ndarray, body_vertices: np.ndarray, body_faces: np.ndarray) -> float:
    """Largest depth (mm) of ``points`` (N, 3) inside the closed mesh, ``max(0, -s)`` with ``s``
    the signed distance (negative inside, fast winding number sign); 0 when none is inside."""
    s, _, _, _ = igl.signed_distance(np.ascontiguousarray(points), body_vertices, body_faces, sign_type=_FWN)
    return float(max(0.0, -s.min()) * 1e3) if len(s) else 0.0


# ---------------------------------------------------------------------------------------------
# the simulation


def simulate_garments(actors: list[Actor], garments: list[list[Garment]], body_vertices: list[np.ndarray],
                      poses: np.ndarray, fps: float, config: ClothConfig = ClothConfig(), *, progress: bool = False,
                      stats: dict | None = None) -> list[list[np.ndarray]]:
    """Simulate every actor's garments over the clip (see module docstring).

    Parameters
    ----------
    actors : K actors (their rest meshes gave the garments and the capsules).
    garments : per actor, a list of garments fitted to that actor.
    body_vertices : per actor, (T, V_k, 3) posed body per frame (metres); the push-out target.
    poses : (T, K, 39) pose vectors.
    fps : frames per second of ``poses``.
    stats : optional dict, filled with ``penetration_mm`` (T, K) — the largest depth of any
        garment vertex inside body k after the push-out —, ``pushed`` (T,) vertex counts moved,
        ``seconds_per_frame`` and ``n_vertices``.

    Returns
    -------
    per actor, per garment: (T, G, 3) float64 world positions.
    """
    poses = check_pose_shape(np.asarray(poses, dtype=np.float64))
    K = len(actors)
    if poses.ndim != 3 or poses.shape[1] != K:
        raise ValueError(f"poses must be (T, {K}, 39), got {poses.shape}")
    if len(garments) != K or len(body_vertices) != K:
        raise ValueError(f"garments and body_vertices need one entry per actor ({K})")
    T = poses.shape[0]
    for k in range(K):
        if body_vertices[k].shape != (T, actors[k].n_vertices, 3):
            raise ValueError(f"body_vertices[{k}] must be ({T}, {actors[k].n_vertices}, 3), "
                             f"got {body_vertices[k].shape}")
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    h = config.timestep if config.timestep is not None else 1.0 / (fps * config.substeps)
    n_sub = max(1, int(round(1.0 / (fps * h))))
    model = mujoco.MjModel.from_xml_string(_build_xml(actors, garments, config, h))
    data = mujoco.MjData(model)

    # addresses
    bone_q = np.zeros((K, 2, N_JOINTS), dtype=np.int64) - 1  # [k, 0=capsule body / 1=pin body, b] -> qposadr
    bone_v = bone_q.copy()
    for k in range(K):
        for kind, tag in ((0, "b"), (1, "p")):
            for b in range(N_JOINTS):
                bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"a{k}{tag}{b}")
                if bid >= 0:
                    j = model.body_jntadr[bid]
                    bone_q[k, kind, b], bone_v[k, kind, b] = model.jnt_qposadr[j], model.jnt_dofadr[j]
    # free vertex slide dofs (x, y, z consecutive) and flex vertex ranges
    gdata = []
    for k in range(K):
        for gi, g in enumerate(garments[k]):
            fid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_FLEX, f"a{k}g{gi}")
            adr = model.flex_vertadr[fid]
            free = np.flatnonzero(g.pin_bone < 0)
            qadr = np.array([model.jnt_qposadr[model.body_jntadr[
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"a{k}g{gi}v{i}")]] for i in free], np.int64)
            dadr = np.array([model.jnt_dofadr[model.body_jntadr[
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"a{k}g{gi}v{i}")]] for i in free], np.int64)
            gdata.append((k, gi, g, slice(adr, adr + len(g.vertices)), free, qadr, dadr))
    dof_owner = np.full(model.nv, -1, dtype=np.int64)
    for n, (_, _, _, _, _, _, dadr) in enumerate(gdata):
        for c in range(3):
            dof_owner[dadr + c] = n

    def set_bones(pk: np.ndarray, pk_next: np.ndarray) -> None:
        """pk, pk_next: (K, 39) poses now and one step later."""
        for k in range(K):
            fk0 = forward_kinematics(actors[k].skeleton, np.stack([pk[k], pk_next[k]]))
            R, x = fk0.rotations, fk0.positions
            q = matrix_to_quaternion(R[0])
            v = (x[1] - x[0]) / h
            w = _rot_log(np.einsum("bji,bjk->bik", R[0], R[1])) / h
            for kind in (0, 1):
                for b in range(N_JOINTS):
                    qa, va = bone_q[k, kind, b], bone_v[k, kind, b]
                    if qa < 0:
                        continue
                    data.qpos[qa:qa + 3] = x[0, b]
                    data.qpos[qa + 3:qa + 7] = q[b]
                    data.qvel[va:va + 3] = v[b]
                    data.qvel[va + 3:va + 6] = w[b]

    def fail(frame: int, what: str, n: int | None = None):
        if n is None:
            n = 0
        k, g = gdata[n][0], gdata[n][2]
        raise GarmentError(f"garment {g.name!r} of actor {actors[k].name} {what} at frame {frame}")

    def step(pk, pk_next, frame):
        set_bones(pk, pk_next)
        before = data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        mujoco.mj_step(model, data)
        if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number != before:
            dof = int(data.warning[mujoco.mjtWarning.mjWARN_BADQACC].lastinfo)
            fail(frame, "became unstable (non-finite acceleration)", max(int(dof_owner[dof]), 0)
                 if 0 <= dof < model.nv else 0)

    # initial placement: the rigid root move of the start pose
    start = np.stack([_start_pose(actors[k], poses[0, k]) for k in range(K)])
    mujoco.mj_forward(model, data)
    for k, gi, g, sl, free, qadr, dadr in gdata:
        fk = forward_kinematics(actors[k].skeleton, start[k])
        Rr, tr = fk.skinning_transforms(actors[k].skeleton)
        p = g.vertices[free] @ Rr[0].T + tr[0]
        for c in range(3):
            data.qpos[qadr + c] = p[:, c] - g.vertices[free, c]

    # settle: blend start -> frame 0, then hold
    n_settle = int(round(config.settle_seconds / h))
    n_blend = max(1, int(round(config.blend * n_settle)))
    for i in range(n_settle):
        a0, a1 = _smoothstep(i / n_blend), _smoothstep((i + 1) / n_blend)
        step(start + a0 * (poses[0] - start), start + a1 * (poses[0] - start), 0)

    trees = None
    out = [[np.empty((T, len(g.vertices), 3)) for g in garments[k]] for k in range(K)]
    pen = np.zeros((T, K))
    pushed = np.zeros(T, dtype=np.int64)
    t0 = time.perf_counter()
    for t in range(T):
        if t > 0:
            for s in range(n_sub):
                a0, a1 = s / n_sub, (s + 1) / n_sub
                step(poses[t - 1] + a0 * (poses[t] - poses[t - 1]), poses[t - 1] + a1 * (poses[t] - poses[t - 1]), t)
        mujoco.mj_kinematics(model, data)
        xyz = data.flexvert_xpos
        trees = [cKDTree(body_vertices[k][t]) for k in range(K)]
        for n, (k, gi, g, sl, free, qadr, dadr) in enumerate(gdata):
            p = xyz[sl].copy()
            if not np.all(np.isfinite(p)):
                fail(t, "has non-finite vertices", n)
            dist, _ = trees[k].query(p)
            if dist.max() > config.runaway:
                fail(t, f"ran away ({dist.max():.2f} m from the body)", n)
            for j in range(K):
                p, moved = push_out(p, body_vertices[j][t], actors[j].faces, config.margin)
                mv = moved[free]
                if mv.any():
                    pushed[t] += int(mv.sum())
                    for c in range(3):
                        data.qpos[qadr[mv] + c] = p[free[mv], c] - g.vertices[free[mv], c]
                        data.qvel[dadr[mv] + c] = 0.0
            out[k][gi][t] = p
        for j in range(K):
            allp = np.concatenate([out[k][gi][t] for k in range(K) for gi in range(len(garments[k]))] or
                                  [np.zeros((0, 3))])
            pen[t, j] = penetration_mm(allp, body_vertices[j][t], actors[j].faces)
        if progress:
            print(f"cloth frame {t + 1}/{T}: max penetration {pen[t].max():.2f} mm, pushed {pushed[t]}", flush=True)
    if stats is not None:
        stats.update(penetration_mm=pen, pushed=pushed, seconds_per_frame=(time.perf_counter() - t0) / max(T - 1, 1),
                     n_vertices=int(sum(len(g.vertices) for gs in garments for g in gs)), substeps=n_sub, timestep=h)
    return out
