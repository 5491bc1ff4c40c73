"""Surface remeshing of closed triangle meshes: cleaning, needle and cap sliver repair, splitting
of long edges at midpoints projected onto a signed-distance surface, and Delaunay edge flips.

The operations are meant for closed two-manifolds and keep them so: an edge is collapsed only
where the link condition holds (its two end points share exactly two neighbours), a split edge
becomes four faces round its new midpoint, and a flip never creates an edge that exists already.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from mhhi.synth.actors.sdf import BodySDF

#: Smallest interior face angle, degrees, below which a face counts as degenerate.
MIN_ANGLE = 0.1


def clean(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
        v, f = clean(v, f)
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


def repair_slivers(vertices, faces, min_length, rounds=4):
    """Alternate short-edge collapses (needles) and longest-edge flips (caps) until no face has
    an angle below ``MIN_ANGLE`` (or ``rounds`` is reached)."""
    v, f = vertices, faces
    for _ in range(rounds):
        v, f = _collapse_short_edges(v, f, min_length)
        f = delaunay_flips(v, f, rounds=3, min_cos_dihedral=1.0)  # caps only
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


def split_long_edges(sdf, vertices, faces, max_length, max_faces, centres=None, radius=0.0, far_length=np.inf,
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
        f = delaunay_flips(v, f, rounds=2)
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


def delaunay_flips(vertices, faces, rounds=6, min_cos_dihedral=0.95, cap_angle=np.radians(170.0)):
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
