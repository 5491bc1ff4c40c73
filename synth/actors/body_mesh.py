"""Rest-pose body meshes: signed-distance body -> marching cubes -> decimation -> topology gates.

:func:`build_body_mesh` samples :func:`mhhi.synth.actors.body_sdf.body_sdf` on a 4 mm block-sparse grid,
extracts the zero level set with ``skimage.measure.marching_cubes`` (tiny floating fragments,
if any, are dropped), decimates it with ``fast_simplification`` (aggressiveness 3: the default 7
left slivers and non-manifold edges here) to about 2/3 of the target, then splits long edges
near the bending joints (midpoints projected back onto the surface) with Delaunay edge flips,
so that elbows and knees keep rings of vertices (plain quadric decimation leaves 5-13 cm
triangles along the limbs), and repairs needle and cap slivers. Every result passes the gates
of :func:`mesh_gates`: closed two-manifold with consistent outward winding, positive volume,
Euler characteristic 2 (genus 0: at 8 mm touching fingers gave genus 1 while still
"watertight"), one connected component, no degenerate faces, face count 5k..20k, top at the
skeleton's stature, soles on z = 0 and every joint centre inside. A failed gate is retried
(another decimation target, then a grid shifted by a fraction of a voxel) and finally raised
as a :class:`BodyMeshError` naming the gate and the shape.

:func:`build_body` adds bone-heat skinning weights (:mod:`mhhi.synth.actors.bone_heat`) in the same call.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import fast_simplification
import numpy as np
from numba import njit
from skimage.measure import marching_cubes

from mhhi.synth.actors.body_sdf import BodySDF, body_sdf, sample_grid
from mhhi.geometry import connected_components, mesh_volume, winding_numbers
from mhhi.synth.actors.proportions import ShapeParams
from mhhi.skeleton import Skeleton

MIN_FACES, MAX_FACES = 5000, 20000
#: Decimation keeps this fraction of the target faces; splitting edges longer than MAX_EDGE
#: (metres, for a 1.75 m body) adds the rest, so limbs keep rings of vertices at the joints.
DECIMATE_FRACTION = 0.66
MAX_EDGE = 0.02
#: ... within BEND_RADIUS of a bending joint; elsewhere edges may reach MAX_EDGE_FAR.
BEND_RADIUS = 0.09
MAX_EDGE_FAR = 0.045
#: Smallest interior face angle, degrees, below which a face counts as degenerate.
MIN_ANGLE = 0.1
#: Decimation aggressiveness of ``fast_simplification`` (7 left slivers / non-manifold edges).
AGGRESSIVENESS = 3


class BodyMeshError(RuntimeError):
    """A generated body failed a topology or geometry gate after all retries."""


@dataclass
class BuildInfo:
    """What :func:`build_body_mesh` did (``return_info=True``).

    attempts : number of decimation/meshing attempts (1 = no retry).
    failures : the gate failures of the attempts that were retried, in order.
    n_samples : exact field evaluations; mc_faces : faces before decimation.
    dropped_fragments : tiny marching-cubes components removed before decimation.
    timings : seconds per stage of the last attempt ('sdf', 'grid', 'mc', 'decimate', 'gates').
    sdf : the signed-distance body the mesh was built from.
    tags : (V,) int64, joint tag of the primitive nearest to each final vertex (the bone its
        flesh belongs to); pass as ``bone_hint`` to :func:`mhhi.synth.actors.bone_heat.skinning_weights`.
    """

    attempts: int = 0
    failures: list[str] = field(default_factory=list)
    n_samples: int = 0
    mc_faces: int = 0
    dropped_fragments: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    sdf: BodySDF | None = None
    tags: np.ndarray | None = None


# ----------------------------------------------------------------------------- mesh utilities


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Volume enclosed by a closed triangle mesh, m^3 (positive for outward winding)."""
    return float(mesh_volume(vertices, faces))


def mesh_gates(vertices: np.ndarray, faces: np.ndarray, skeleton: Skeleton | None = None) -> dict[str, str]:
    """Check the topology (and, given a skeleton, geometry) gates of a body mesh.

    Returns
    -------
    dict gate name -> reason, for the failed gates only (empty when all pass). Gates:
    ``degenerate`` (repeated indices, zero area or an angle below ``MIN_ANGLE`` degrees), ``watertight`` (every edge in exactly
    two faces), ``winding`` (every directed edge once), ``volume`` (positive), ``euler``
    (V - E + F = 2), ``components`` (one), ``face_count`` (5k..20k), and with a skeleton
    ``stature`` (top within 1%), ``floor`` (min z within 2 mm of 0), ``joints_inside``.
    """
    fail: dict[str, str] = {}
    V, F = len(vertices), len(faces)
    if F == 0:
        return {"face_count": "no faces"}
    rep = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n_deg = int((rep | (area2 <= 1e-12) | (face_angles(vertices, faces).min(1) < MIN_ANGLE)).sum())
    if n_deg:
        fail["degenerate"] = f"{n_deg} degenerate faces (repeated corner, zero area or an angle < {MIN_ANGLE} deg)"
    d = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    und = np.sort(d, axis=1)
    _, cnt = np.unique(und[:, 0] * V + und[:, 1], return_counts=True)
    if np.any(cnt != 2):
        fail["watertight"] = f"{int((cnt == 1).sum())} boundary edges, {int((cnt > 2).sum())} non-manifold edges"
    _, dcnt = np.unique(d[:, 0] * V + d[:, 1], return_counts=True)
    if np.any(dcnt != 1):
        fail["winding"] = f"{int((dcnt != 1).sum())} directed edges repeated (inconsistent winding)"
    vol = signed_volume(vertices, faces)
    if not vol > 0:
        fail["volume"] = f"signed volume {vol:.4g} m^3 is not positive"
    used = np.unique(faces)
    chi = len(used) - len(cnt) + F
    if chi != 2:
        fail["euler"] = f"Euler characteristic {chi} (genus {(2 - chi) / 2:g} if closed), expected 2"
    n_comp, lab = connected_components(faces, V)
    n_comp = len(np.unique(lab[used]))
    if n_comp != 1:
        fail["components"] = f"{n_comp} connected components"
    if not (MIN_FACES <= F <= MAX_FACES):
        fail["face_count"] = f"{F} faces, expected {MIN_FACES}..{MAX_FACES}"
    if skeleton is not None:
        h = skeleton.stature()
        top = float(vertices[:, 2].max())
        if abs(top - h) > 0.01 * h:
            fail["stature"] = f"top z {top:.4f} m vs stature {h:.4f} m (more than 1% off)"
        lo = float(vertices[:, 2].min())
        if abs(lo) > 0.002:
            fail["floor"] = f"lowest z {lo * 1000:.1f} mm, expected within 2 mm of 0"
        if "watertight" not in fail and "winding" not in fail:
            w = winding_numbers(vertices, faces, skeleton.rest_joints)
            out = np.flatnonzero(w < 0.5)
            if len(out):
                from mhhi.skeleton import JOINTS

                fail["joints_inside"] = "joints outside the body: " + ", ".join(JOINTS[i] for i in out)
    return fail


def _clean(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop faces with repeated indices and unreferenced vertices."""
    faces = np.asarray(faces, dtype=np.int64)
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])
    faces = faces[keep]
    used, inv = np.unique(faces, return_inverse=True)
    return np.asarray(vertices, dtype=np.float64)[used], inv.reshape(-1, 3).astype(np.int64)


def _collapse_short_edges(vertices, faces, min_length):
    """Merge the end points of edges shorter than ``min_length`` (needle slivers left by the
    decimation) where the link condition keeps the surface a closed manifold."""
    v = vertices.copy()
    f = faces.copy()
    for _ in range(3):
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        length = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
        short = np.unique(np.sort(e[length < min_length], axis=1), axis=0)
        if len(short) == 0:
            break
        nbr: dict[int, set] = {}
        involved = set(short.ravel().tolist())
        for a_, b_, c_ in f[np.isin(f, list(involved)).any(1)].tolist():
            for x, y in ((a_, b_), (b_, c_), (c_, a_)):
                nbr.setdefault(x, set()).add(y)
                nbr.setdefault(y, set()).add(x)
        remap = np.arange(len(v))
        touched: set[int] = set()
        for i, j in short.tolist():
            if i in touched or j in touched:
                continue
            common = nbr.get(i, set()) & nbr.get(j, set())
            if len(common) != 2:
                continue  # collapsing would pinch the surface
            remap[j] = i
            v[i] = 0.5 * (v[i] + v[j])
            touched |= {i, j} | nbr[i] | nbr[j]
        f = remap[f]
        v, f = _clean(v, f)
    return v, f


def face_angles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) interior angles of each face at its three corners, degrees."""
    out = np.empty((len(faces), 3))
    for k in range(3):
        p = vertices[faces[:, k]]
        u = vertices[faces[:, (k + 1) % 3]] - p
        w = vertices[faces[:, (k + 2) % 3]] - p
        c = np.einsum("ij,ij->i", u, w) / np.maximum(np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1), 1e-30)
        out[:, k] = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
    return out


def _repair_slivers(vertices, faces, min_length, rounds=4):
    """Alternate short-edge collapses (needles) and longest-edge flips (caps) until no face has
    an angle below ``MIN_ANGLE`` (or ``rounds`` is reached)."""
    v, f = vertices, faces
    for _ in range(rounds):
        v, f = _collapse_short_edges(v, f, min_length)
        f = _delaunay_flips(v, f, rounds=3, min_cos_dihedral=1.0)  # caps only
        if face_angles(v, f).min() >= MIN_ANGLE:
            break
    return v, f


def project_to_surface(sdf: BodySDF, points: np.ndarray, iterations: int = 3, h: float = 2e-4) -> np.ndarray:
    """Move ``points (N, 3)`` onto the zero level set of ``sdf`` (Newton steps along the
    central-difference gradient)."""
    p = np.asarray(points, dtype=np.float64).copy()
    offs = np.concatenate([np.eye(3), -np.eye(3)]) * h
    for _ in range(iterations):
        vals = sdf.evaluate(np.concatenate([p] + [p + o for o in offs])).reshape(7, -1)
        d = vals[0]
        g = (vals[1:4] - vals[4:7]).T / (2 * h)
        g2 = np.maximum((g * g).sum(1), 1e-12)
        p -= (d / g2)[:, None] * g
    return p


def _split_long_edges(sdf, vertices, faces, max_length, max_faces, centres=None, radius=0.0, far_length=np.inf,
                      max_rounds=12):
    """Split edges longer than ``max_length`` at their midpoints projected onto the surface,
    longest first, with Delaunay flips after each batch, until none is left or the mesh has
    ``max_faces`` faces. Decimation leaves long thin triangles along the limbs; joints need
    rings of vertices to bend smoothly. With ``centres (K, 3)``, edges farther than ``radius``
    from every centre only need to be shorter than ``far_length``."""
    v, f = vertices, faces
    for _ in range(max_rounds):
        if len(f) >= max_faces - 1:
            break
        d = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        owner = np.tile(np.arange(len(f)), 3)
        length = np.linalg.norm(v[d[:, 0]] - v[d[:, 1]], axis=1)
        limit = np.full(len(d), max_length)
        if centres is not None:
            mid = 0.5 * (v[d[:, 0]] + v[d[:, 1]])
            near = np.zeros(len(d), dtype=bool)
            for c in centres:
                near |= ((mid - c) ** 2).sum(1) < radius**2
            limit[~near] = far_length
        cand = np.flatnonzero((length > limit) & (d[:, 0] < d[:, 1]))
        if len(cand) == 0:
            break
        cand = cand[np.argsort(-length[cand])]
        V = len(v)
        code = d[:, 0] * V + d[:, 1]
        order = np.argsort(code)
        twin_pos = np.searchsorted(code[order], d[cand, 1] * V + d[cand, 0])
        twin = order[np.minimum(twin_pos, len(order) - 1)]
        ok = code[twin] == d[cand, 1] * V + d[cand, 0]
        cand, twin = cand[ok], twin[ok]
        used = np.zeros(len(f), dtype=bool)
        chosen = []
        budget = (max_faces - len(f)) // 2
        for c_, t_ in zip(cand.tolist(), twin.tolist()):
            f1, f2 = owner[c_], owner[t_]
            if used[f1] or used[f2]:
                continue
            used[f1] = used[f2] = True
            chosen.append((c_, t_))
            if len(chosen) >= budget:
                break
        if not chosen:
            break
        ch = np.array(chosen)
        i, j = d[ch[:, 0], 0], d[ch[:, 0], 1]
        f1, f2 = owner[ch[:, 0]], owner[ch[:, 1]]
        # third corners: face f1 holds i->j, face f2 holds j->i
        k1 = ch[:, 0] // len(f)  # which edge slot of f1 (0: (0,1), 1: (1,2), 2: (2,0))
        k2 = ch[:, 1] // len(f)
        a = f[f1, (k1 + 2) % 3]
        b = f[f2, (k2 + 2) % 3]
        m = V + np.arange(len(ch))
        mid = project_to_surface(sdf, 0.5 * (v[i] + v[j]))
        v = np.concatenate([v, mid])
        f = f.copy()
        f[f1] = np.stack([i, m, a], 1)
        f[f2] = np.stack([j, m, b], 1)
        f = np.concatenate([f, np.stack([m, j, a], 1), np.stack([m, i, b], 1)])
        f = _delaunay_flips(v, f, rounds=2)
    return v, f


@njit(cache=True)
def _corner_angle(v, p, q, r):
    ux = v[q, 0] - v[p, 0]
    uy = v[q, 1] - v[p, 1]
    uz = v[q, 2] - v[p, 2]
    wx = v[r, 0] - v[p, 0]
    wy = v[r, 1] - v[p, 1]
    wz = v[r, 2] - v[p, 2]
    nu = np.sqrt(ux * ux + uy * uy + uz * uz)
    nw = np.sqrt(wx * wx + wy * wy + wz * wz)
    c = (ux * wx + uy * wy + uz * wz) / max(nu * nw, 1e-30)
    return np.arccos(min(max(c, -1.0), 1.0))


@njit(cache=True)
def _tri_normal(v, p, q, r):
    ux = v[q, 0] - v[p, 0]
    uy = v[q, 1] - v[p, 1]
    uz = v[q, 2] - v[p, 2]
    wx = v[r, 0] - v[p, 0]
    wy = v[r, 1] - v[p, 1]
    wz = v[r, 2] - v[p, 2]
    nx = uy * wz - uz * wy
    ny = uz * wx - ux * wz
    nz = ux * wy - uy * wx
    n = max(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-30)
    return nx / n, ny / n, nz / n


@njit(cache=True)
def _max_angle(v, p, q, r):
    return max(_corner_angle(v, p, q, r), max(_corner_angle(v, q, r, p), _corner_angle(v, r, p, q)))


@njit(cache=True)
def _flip_kernel(v, f, twin, out, passes, min_cos, cap_angle):
    """Edge flips on a closed manifold half-edge mesh (half-edge h = 3 face + slot, from
    f[face, slot] to f[face, slot + 1]); in place. Flips an edge when its two opposite angles sum
    above pi and the faces are nearly coplanar (cos dihedral > min_cos), or when an opposite
    angle exceeds cap_angle and the flip lowers the largest angle. Returns the flip count."""
    F = f.shape[0]
    total = 0
    for _ in range(passes):
        n_flip = 0
        for h in range(3 * F):
            t = twin[h]
            if t < h:
                continue
            f1 = h // 3
            k1 = h % 3
            f2 = t // 3
            k2 = t % 3
            i = f[f1, k1]
            j = f[f1, (k1 + 1) % 3]
            a = f[f1, (k1 + 2) % 3]
            b = f[f2, (k2 + 2) % 3]
            if a == b:
                continue
            alpha = _corner_angle(v, a, i, j)
            beta = _corner_angle(v, b, j, i)
            n1 = _tri_normal(v, i, j, a)
            n2 = _tri_normal(v, j, i, b)
            cosd = n1[0] * n2[0] + n1[1] * n2[1] + n1[2] * n2[2]
            do = alpha + beta > np.pi + 1e-6 and cosd > min_cos
            if not do and max(alpha, beta) > cap_angle:
                old = max(_max_angle(v, i, j, a), _max_angle(v, j, i, b))
                new = max(_max_angle(v, a, i, b), _max_angle(v, b, j, a))
                do = new < old
            if not do:
                continue
            # does edge a-b exist already? walk the outgoing half-edges of a
            h0 = out[a]
            hh = h0
            exists = False
            for _guard in range(1000):
                if f[hh // 3, (hh % 3 + 1) % 3] == b:
                    exists = True
                    break
                prev = 3 * (hh // 3) + (hh % 3 + 2) % 3
                hh = twin[prev]
                if hh == h0:
                    break
            if exists:
                continue
            t_ja = twin[3 * f1 + (k1 + 1) % 3]
            t_ai = twin[3 * f1 + (k1 + 2) % 3]
            t_ib = twin[3 * f2 + (k2 + 1) % 3]
            t_bj = twin[3 * f2 + (k2 + 2) % 3]
            f[f1, 0] = a
            f[f1, 1] = i
            f[f1, 2] = b
            f[f2, 0] = b
            f[f2, 1] = j
            f[f2, 2] = a
            twin[3 * f1 + 0] = t_ai
            twin[t_ai] = 3 * f1 + 0
            twin[3 * f1 + 1] = t_ib
            twin[t_ib] = 3 * f1 + 1
            twin[3 * f1 + 2] = 3 * f2 + 2
            twin[3 * f2 + 2] = 3 * f1 + 2
            twin[3 * f2 + 0] = t_bj
            twin[t_bj] = 3 * f2 + 0
            twin[3 * f2 + 1] = t_ja
            twin[t_ja] = 3 * f2 + 1
            out[a] = 3 * f1 + 0
            out[i] = 3 * f1 + 1
            out[b] = 3 * f2 + 0
            out[j] = 3 * f2 + 1
            n_flip += 1
        total += n_flip
        if n_flip == 0:
            break
    return total


def _half_edges(f: np.ndarray, n_vertices: int):
    """Twin (3F,) and one outgoing half-edge per vertex (V,) of a closed manifold mesh;
    None if some half-edge has no twin."""
    F = len(f)
    src = f.reshape(-1)
    dst = f[:, [1, 2, 0]].reshape(-1)
    code = src * n_vertices + dst
    order = np.argsort(code)
    pos = np.searchsorted(code[order], dst * n_vertices + src)
    twin = order[np.minimum(pos, 3 * F - 1)]
    if np.any(code[twin] != dst * n_vertices + src):
        return None
    out = np.zeros(n_vertices, dtype=np.int64)
    out[src] = np.arange(3 * F)
    return twin.astype(np.int64), out


def _delaunay_flips(vertices, faces, rounds=6, min_cos_dihedral=0.95, cap_angle=np.radians(170.0)):
    """Flip edges whose two opposite angles sum above 180 degrees (Delaunay test) where the two
    faces are nearly coplanar, and the longest edge of 'cap' slivers; never creating an edge
    that exists already. Returns the new faces (the input if the mesh is not closed)."""
    f = np.ascontiguousarray(faces, dtype=np.int64).copy()
    he = _half_edges(f, len(vertices))
    if he is None:
        return faces
    twin, out = he
    _flip_kernel(np.ascontiguousarray(vertices, dtype=np.float64), f, twin, out, rounds, min_cos_dihedral, cap_angle)
    return f


_BEND_JOINTS = ("neck", "shoulder_l", "elbow_l", "wrist_l", "shoulder_r", "elbow_r", "wrist_r",
                "hip_l", "knee_l", "ankle_l", "hip_r", "knee_r", "ankle_r")


def _bend_centres(skeleton: Skeleton) -> np.ndarray:
    """Centres of the joints where limbs and neck bend sharply, (13, 3)."""
    from mhhi.skeleton import JOINTS

    return skeleton.rest_joints[[JOINTS.index(n) for n in _BEND_JOINTS]]


def _drop_fragments(vertices, faces, min_fraction=0.005):
    """Remove marching-cubes components holding less than ``min_fraction`` of the faces."""
    n, lab = connected_components(faces, len(vertices))
    if n <= 1:
        return vertices, faces, 0
    flab = lab[faces[:, 0]]
    sizes = np.bincount(flab, minlength=n)
    keep = sizes[flab] >= min_fraction * len(faces)
    dropped = int((sizes[sizes > 0] < min_fraction * len(faces)).sum())
    v, f = _clean(vertices, faces[keep])
    return v, f, dropped


def _marching_cubes(sdf: BodySDF, voxel: float, shift: np.ndarray, info: BuildInfo, timings: dict):
    t0 = time.perf_counter()
    grid = sample_grid(sdf, voxel, shift=shift)
    t1 = time.perf_counter()
    v, f, _, _ = marching_cubes(grid.volume, 0.0, spacing=(voxel,) * 3, mask=grid.refined,
                                allow_degenerate=False)
    v = v.astype(np.float64) + grid.origin
    f = f.astype(np.int64)
    if signed_volume(v, f) < 0:
        f = f[:, ::-1].copy()
    v, f, dropped = _drop_fragments(v, f)
    timings["grid"] = t1 - t0
    timings["mc"] = time.perf_counter() - t1
    info.n_samples = grid.n_samples
    info.mc_faces = len(f)
    info.dropped_fragments += dropped
    return v, f


def build_body_mesh(
    skeleton: Skeleton,
    shape: ShapeParams,
    rng: np.random.Generator,
    *,
    voxel: float = 0.004,
    target_faces: int = 15000,
    max_attempts: int = 6,
    return_info: bool = False,
):
    """A watertight, genus-0 rest-pose body mesh of ``skeleton`` with girths from ``shape``.

    Parameters
    ----------
    skeleton : rest skeleton (T-pose, soles on z = 0), e.g. ``skeleton_from_shape(shape)``.
    shape : body shape parameters (``build``, ``femininity`` shape the flesh).
    rng : explicit generator for the seeded small variations of :func:`body_sdf`.
    voxel : grid spacing of the signed-distance samples, metres (hands need about 4 mm).
    target_faces : approximate face count, within 5000..20000 (the result lies within about
        +-10%: decimation to 2/3 of it, then splitting of long edges near the joints).
    max_attempts : meshing attempts before :class:`BodyMeshError` is raised.
    return_info : also return a :class:`BuildInfo`.

    Returns
    -------
    vertices : (V, 3) float64, metres, rest pose.
    faces : (F, 3) int64, counter-clockwise seen from outside.
    info : :class:`BuildInfo`, only with ``return_info=True``.
    """
    if not (MIN_FACES <= target_faces <= MAX_FACES):
        raise ValueError(f"build_body_mesh: target_faces must lie in [{MIN_FACES}, {MAX_FACES}], got {target_faces}")
    if max_attempts < 1:
        raise ValueError(f"build_body_mesh: max_attempts must be >= 1, got {max_attempts}")
    info = BuildInfo()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    sdf = body_sdf(skeleton, shape, rng)
    info.sdf = sdf
    timings["sdf"] = time.perf_counter() - t0
    shifts = [np.zeros(3), np.array([0.5, 0.5, 0.0]), np.array([0.25, 0.75, 0.0]), np.array([0.75, 0.25, 0.0])]
    mc = None
    n_shift = 0
    target = target_faces
    fail: dict[str, str] = {}
    for attempt in range(max_attempts):
        info.attempts = attempt + 1
        if mc is None:
            mc = _marching_cubes(sdf, voxel, shifts[n_shift % len(shifts)] * voxel, info, timings)
        v0, f0 = mc
        t1 = time.perf_counter()
        reduction = 1.0 - max(DECIMATE_FRACTION * target, MIN_FACES + 100) / len(f0)
        if reduction > 0:
            v, f = fast_simplification.simplify(v0, f0, reduction, agg=AGGRESSIVENESS)
        else:
            v, f = v0, f0
        v, f = _clean(v, f)
        scale = skeleton.stature() / 1.75
        v, f = _split_long_edges(sdf, v, f, MAX_EDGE * scale, min(int(1.1 * target), MAX_FACES),
                                 centres=_bend_centres(skeleton),
                                 radius=BEND_RADIUS * scale, far_length=MAX_EDGE_FAR * scale)
        f = _delaunay_flips(v, f)
        v, f = _repair_slivers(v, f, 0.05 * voxel)
        t2 = time.perf_counter()
        fail = mesh_gates(v, f, skeleton)
        timings["decimate"] = t2 - t1
        timings["gates"] = time.perf_counter() - t2
        if not fail:
            info.timings = timings
            if return_info:
                info.tags = sdf.nearest_tags(v)
            return (v, f, info) if return_info else (v, f)
        info.failures.append("; ".join(f"{k}: {r}" for k, r in fail.items()))
        mc_fail = mesh_gates(v0, f0)
        mc_fail.pop("face_count", None)
        if mc_fail or attempt % 2 == 1:
            # the level set itself is bad (touching parts) or decimation keeps failing: new grid
            n_shift += 1
            mc = None
            target = target_faces
        else:
            target = int(np.clip(round(target_faces * (1.0 - 0.04 * (attempt + 1))), MIN_FACES, MAX_FACES))
    gates = ", ".join(fail)
    raise BodyMeshError(
        f"build_body_mesh: the body failed the gate(s) {gates} after {max_attempts} attempts "
        f"({info.failures[-1]}); shape={shape.to_dict()}, voxel={voxel}, target_faces={target_faces}. "
        "Try another rng seed or a finer voxel."
    )


@dataclass
class Body:
    """A rest-pose body mesh with its skinning weights (see :func:`build_body`).

    vertices : (V, 3) float64, metres; faces : (F, 3) int64, outward winding.
    weights : (V, 17) float64 bone-heat weights (rows sum to 1, at most 4 non-zero).
    parts : (V,) int64 body part of each vertex, ``JOINT_PART[argmax weight]``.
    info : the :class:`BuildInfo` of the mesh.
    """

    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    parts: np.ndarray
    info: BuildInfo


def build_body(
    skeleton: Skeleton,
    shape: ShapeParams,
    rng: np.random.Generator,
    *,
    voxel: float = 0.004,
    target_faces: int = 15000,
    max_influences: int = 4,
) -> Body:
    """:func:`build_body_mesh` plus bone-heat weights seeded by the primitive tags (the bone each
    vertex's flesh belongs to), in one call."""
    from mhhi.synth.actors.bone_heat import skinning_weights
    from mhhi.skeleton import JOINT_PART

    v, f, info = build_body_mesh(skeleton, shape, rng, voxel=voxel, target_faces=target_faces, return_info=True)
    w = skinning_weights(v, f, skeleton, max_influences=max_influences, bone_hint=info.tags)
    return Body(v, f, w, np.asarray(JOINT_PART, dtype=np.int64)[w.argmax(1)], info)
