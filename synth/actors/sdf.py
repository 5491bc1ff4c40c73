"""Signed-distance fields of tagged primitives: the primitive kinds, their blend into one field,
its evaluation (numba kernels, float64, cached) and its block-sparse sampling on a grid.

A :class:`BodySDF` holds primitives (round cones, ellipsoids, rounded boxes and one lofted
elliptical trunk), each tagged with the joint (bone) index it belongs to; :class:`PrimitiveBuilder`
collects them. The anatomy that places them is :mod:`mhhi.synth.actors.body_sdf`.

Blending. Primitives belong to groups (:data:`GROUPS`): the trunk (group 0), the head with the
neck, and one group per limb. Inside a group primitives are joined with the polynomial smooth
minimum ``smin(a, b, k) = min(a, b) - k h^2 / 4``, ``h = max(k - |a - b|, 0) / k`` (each with
its own blend radius ``k``; a few carve with a smooth maximum, e.g. the eye sockets). Each
non-trunk group is cut by its clip plane, then smoothly blended with the trunk only, and the
results are joined with a hard minimum:

    f = min_g smin(trunk, group_g, k_g)

so that limbs do not web together while every limb flows into the trunk. Finally the field is
cut by the floor (``max(f, -z)``): the soles are flat and lie on z = 0.

Sampling. :func:`sample_grid` evaluates the field on a block-sparse grid: the full field at the
centres of blocks of 8^3 samples, then every sample of the blocks that may hold the surface,
each block with only the primitives that can change its values there.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from mhhi.skeleton import JOINTS

#: Primitive kinds.
ROUND_CONE, ELLIPSOID, ROUND_BOX, LOFT = 0, 1, 2, 3
KIND_NAMES = ("round_cone", "ellipsoid", "round_box", "loft")
#: Groups (blended with the trunk only, then joined with a hard minimum).
GROUPS = ("trunk", "head", "arm_l", "arm_r", "leg_l", "leg_r")
N_PARAMS = 16
BLOCK = 8  # samples per block edge

_J = {name: i for i, name in enumerate(JOINTS)}


@dataclass
class BodySDF:
    """Primitives of one body, sorted by group (trunk first).

    Attributes
    ----------
    kinds : (P,) int64, one of ``ROUND_CONE, ELLIPSOID, ROUND_BOX, LOFT``.
    params : (P, 16) float64, kind-specific parameters (see ``_prim_dist``), metres.
    tags : (P,) int64, joint (bone) index 0..16 of each primitive. The loft carries two:
        ``tags`` below ``params[i, 5]`` and ``params[i, 6]`` (as a float) above.
    groups : (P,) int64, index into :data:`GROUPS`, non-decreasing.
    signs : (P,) int64, +1 union, -1 carve (smooth subtraction from its group so far).
    blend : (P,) float64, smooth-min radius of each primitive with its group so far, metres.
    group_blend : (G, 5) float64 per group: smooth-min radius with the trunk (metres), then a
        clip plane ``(nx, ny, nz, d)``: the group is cut to ``n . p + d <= 0`` (hard maximum)
        before the blend; the legs are cut a few millimetres short of the mid-plane x = 0 so
        they can never touch each other.
    spheres : (P, 4) float64, bounding sphere (centre, radius) of each primitive.
    boxes : (P, 6) float64, axis-aligned bounding box (lo, hi) of each primitive.
    loft : (K, 5) float64, torso profile rows ``(z, half_width, depth_front, depth_back, y_centre)``.
    names : primitive names, for debugging.
    """

    kinds: np.ndarray
    params: np.ndarray
    tags: np.ndarray
    groups: np.ndarray
    signs: np.ndarray
    blend: np.ndarray
    group_blend: np.ndarray
    spheres: np.ndarray
    boxes: np.ndarray
    loft: np.ndarray
    names: list[str]

    @property
    def n_primitives(self) -> int:
        return len(self.kinds)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box ``(lo (3,), hi (3,))`` holding every union primitive, metres."""
        u = self.signs > 0
        lo, hi = self.boxes[u, :3].min(0), self.boxes[u, 3:].max(0)
        lo[2] = max(lo[2], -0.01)
        return lo, hi

    def _args(self):
        return (self.kinds, self.params, self.tags, self.groups, self.signs, self.blend,
                self.group_blend, self.loft)

    def evaluate(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (negative inside) at ``points (N, 3)`` metres -> (N,) float64."""
        p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        return _eval_points(p, *self._args())

    def nearest_tags(self, points: np.ndarray) -> np.ndarray:
        """(N,) int64 joint tag of the union primitive nearest to each point (the one whose
        own distance is smallest); for surface points, the bone the flesh belongs to."""
        p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        return _nearest_tags(p, *self._args())


# ----------------------------------------------------------------------------- numba kernels


@njit(cache=True)
def _smin(a, b, k):
    if k <= 0.0:
        return min(a, b)
    h = max(k - abs(a - b), 0.0) / k
    return min(a, b) - h * h * k * 0.25


@njit(cache=True)
def _ellipse_exact(px, py, a, b):
    """Exact signed distance to the ellipse x^2/a^2 + y^2/b^2 = 1 (Quilez's closed form)."""
    px = abs(px)
    py = abs(py)
    if abs(a - b) < 1e-7:
        return np.sqrt(px * px + py * py) - a
    if px > py:
        px, py = py, px
        a, b = b, a
    l = b * b - a * a
    m = a * px / l
    m2 = m * m
    n = b * py / l
    n2 = n * n
    c = (m2 + n2 - 1.0) / 3.0
    c3 = c * c * c
    q = c3 + m2 * n2 * 2.0
    d = c3 + m2 * n2
    g = m + m * n2
    if d < 0.0:
        h = np.arccos(min(max(q / c3, -1.0), 1.0)) / 3.0
        s = np.cos(h)
        t = np.sin(h) * np.sqrt(3.0)
        rx = np.sqrt(max(-c * (s + t + 2.0) + m2, 0.0))
        ry = np.sqrt(max(-c * (s - t + 2.0) + m2, 0.0))
        sl = 1.0 if l > 0.0 else -1.0
        co = (ry + sl * rx + abs(g) / max(rx * ry, 1e-300) - m) / 2.0
    else:
        h = 2.0 * m * n * np.sqrt(d)
        qa = q + h
        qb = q - h
        s = np.cbrt(qa)
        u = np.cbrt(qb)
        rx = -s - u - c * 4.0 + 2.0 * m2
        ry = (s - u) * np.sqrt(3.0)
        rm = np.sqrt(rx * rx + ry * ry)
        co = (ry / np.sqrt(max(rm - rx, 1e-300)) + 2.0 * g / max(rm, 1e-300) - m) / 2.0
    co = min(max(co, 0.0), 1.0)
    rx = a * co
    ry = b * np.sqrt(1.0 - co * co)
    dx = rx - px
    dy = ry - py
    dist = np.sqrt(dx * dx + dy * dy)
    return dist if py > ry else -dist


@njit(cache=True)
def _ellipse2(x, y, a, bf, bb):
    """Distance to an egg of two half-ellipses: half-width a, half-depth bf for y > 0, bb else."""
    b = bf if y > 0.0 else bb
    return _ellipse_exact(x, y, a, b)


@njit(cache=True)
def _loft_profile(loft, z):
    """Cubic Hermite (Catmull-Rom tangents) interpolation of the loft rows at height z."""
    n = loft.shape[0]
    if z <= loft[0, 0]:
        return loft[0, 1], loft[0, 2], loft[0, 3], loft[0, 4]
    if z >= loft[n - 1, 0]:
        return loft[n - 1, 1], loft[n - 1, 2], loft[n - 1, 3], loft[n - 1, 4]
    i = 0
    while loft[i + 1, 0] < z:
        i += 1
    z0 = loft[i, 0]
    z1 = loft[i + 1, 0]
    h = z1 - z0
    t = (z - z0) / h
    t2 = t * t
    t3 = t2 * t
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + t
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    out0 = 0.0
    out1 = 0.0
    out2 = 0.0
    out3 = 0.0
    for c in range(1, 5):
        p0 = loft[i, c]
        p1 = loft[i + 1, c]
        if i > 0:
            m0 = (loft[i + 1, c] - loft[i - 1, c]) / (loft[i + 1, 0] - loft[i - 1, 0]) * h
        else:
            m0 = p1 - p0
        if i + 2 < n:
            m1 = (loft[i + 2, c] - loft[i, c]) / (loft[i + 2, 0] - loft[i, 0]) * h
        else:
            m1 = p1 - p0
        v = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
        if c == 1:
            out0 = v
        elif c == 2:
            out1 = v
        elif c == 3:
            out2 = v
        else:
            out3 = v
    return out0, out1, out2, out3


@njit(cache=True)
def _prim_dist(kind, p, loft, x, y, z, safe=False):
    """Signed distance of one primitive.

    ROUND_CONE: p[0:3] a, p[3:6] b, p[6] ra, p[7] rb (exact, Quilez).
    ELLIPSOID: p[0:3] centre, p[3:12] rows of the local frame, p[12:15] radii (Quilez bound).
    ROUND_BOX: p[0:3] centre, p[3:12] local frame rows, p[12:15] half extents, p[15] rounding.
    LOFT: p[0] z bottom, p[1] z top, p[2] bottom and p[3] top rim blend radius; profile in loft.

    ``safe``: inside an ellipsoid return the 1-Lipschitz bound ``(|q/r| - 1) min(r)`` instead of
    Quilez's estimate, which overshoots badly (slopes far above 1) near the axis of an
    elongated ellipsoid; the block pass needs a field that never overstates the distance.
    """
    if kind == 0:
        bax = p[3] - p[0]
        bay = p[4] - p[1]
        baz = p[5] - p[2]
        l2 = bax * bax + bay * bay + baz * baz
        rr = p[6] - p[7]
        a2 = l2 - rr * rr
        il2 = 1.0 / l2
        pax = x - p[0]
        pay = y - p[1]
        paz = z - p[2]
        yy = pax * bax + pay * bay + paz * baz
        zz = yy - l2
        qx = pax * l2 - bax * yy
        qy = pay * l2 - bay * yy
        qz = paz * l2 - baz * yy
        x2 = qx * qx + qy * qy + qz * qz
        y2 = yy * yy * l2
        z2 = zz * zz * l2
        k = rr * rr * x2
        if rr < 0.0:
            k = -k
        sz = 1.0 if zz > 0.0 else (-1.0 if zz < 0.0 else 0.0)
        sy = 1.0 if yy > 0.0 else (-1.0 if yy < 0.0 else 0.0)
        if sz * a2 * z2 > k:
            return np.sqrt(x2 + z2) * il2 - p[7]
        if sy * a2 * y2 < k:
            return np.sqrt(x2 + y2) * il2 - p[6]
        return (np.sqrt(x2 * a2 * il2) + yy * rr) * il2 - p[6]
    if kind == 1 or kind == 2:
        dx = x - p[0]
        dy = y - p[1]
        dz = z - p[2]
        lx = p[3] * dx + p[4] * dy + p[5] * dz
        ly = p[6] * dx + p[7] * dy + p[8] * dz
        lz = p[9] * dx + p[10] * dy + p[11] * dz
        if kind == 1:
            ax = lx / p[12]
            ay = ly / p[13]
            az = lz / p[14]
            k0 = np.sqrt(ax * ax + ay * ay + az * az)
            if safe and k0 < 1.0:
                return (k0 - 1.0) * min(p[12], min(p[13], p[14]))
            bx = ax / p[12]
            by = ay / p[13]
            bz = az / p[14]
            k1 = np.sqrt(bx * bx + by * by + bz * bz)
            if k1 < 1e-12:
                return -min(p[12], min(p[13], p[14]))
            return k0 * (k0 - 1.0) / k1
        r = p[15]
        qx = abs(lx) - p[12] + r
        qy = abs(ly) - p[13] + r
        qz = abs(lz) - p[14] + r
        ox = max(qx, 0.0)
        oy = max(qy, 0.0)
        oz = max(qz, 0.0)
        return np.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0) - r
    # loft: the profile's cross-section at (clamped) z, cut by the bottom and top planes with
    # smooth maxima (rounded rims of about p[2], p[3])
    zc = min(max(z, p[0]), p[1])
    a, bf, bb, yc = _loft_profile(loft, zc)
    d = _ellipse2(x, y - yc, a, bf, bb)
    d = -_smin(-d, z - p[0], p[2])  # smooth max with the plane distance p[0] - z
    return -_smin(-d, p[1] - z, p[3])  # smooth max with z - p[1]


@njit(cache=True)
def _clip(value, group_blend, g, x, y, z):
    return max(value, group_blend[g, 1] * x + group_blend[g, 2] * y + group_blend[g, 3] * z + group_blend[g, 4])


@njit(cache=True)
def _eval_one(x, y, z, idx, n_idx, kinds, params, groups, signs, blend, group_blend, loft, safe=False):
    """Field value at one point using primitives ``idx[:n_idx]`` (ascending, so grouped)."""
    big = 1e3
    trunk = big
    res = big
    cur = big
    cur_g = -1
    for m in range(n_idx):
        i = idx[m]
        g = groups[i]
        if g != cur_g:
            if cur_g == 0:
                trunk = cur
                res = min(res, trunk)
            elif cur_g > 0:
                res = min(res, _smin(trunk, _clip(cur, group_blend, cur_g, x, y, z), group_blend[cur_g, 0]))
            cur = big
            cur_g = g
        d = _prim_dist(kinds[i], params[i], loft, x, y, z, safe)
        if signs[i] > 0:
            cur = _smin(cur, d, blend[i])
        else:
            cur = -_smin(-cur, d, blend[i])
    if cur_g == 0:
        res = min(res, cur)
    elif cur_g > 0:
        res = min(res, _smin(trunk, _clip(cur, group_blend, cur_g, x, y, z), group_blend[cur_g, 0]))
    return max(res, -z)


@njit(cache=True, parallel=True)
def _eval_points(pts, kinds, params, tags, groups, signs, blend, group_blend, loft):
    n = pts.shape[0]
    out = np.empty(n)
    idx = np.arange(kinds.shape[0])
    for j in prange(n):
        out[j] = _eval_one(pts[j, 0], pts[j, 1], pts[j, 2], idx, idx.shape[0], kinds, params,
                           groups, signs, blend, group_blend, loft)
    return out


@njit(cache=True, parallel=True)
def _nearest_tags(pts, kinds, params, tags, groups, signs, blend, group_blend, loft):
    n = pts.shape[0]
    out = np.empty(n, dtype=np.int64)
    for j in prange(n):
        best = 1e9
        bt = -1
        x = pts[j, 0]
        y = pts[j, 1]
        z = pts[j, 2]
        for i in range(kinds.shape[0]):
            if signs[i] < 0:
                continue
            d = _prim_dist(kinds[i], params[i], loft, x, y, z, True)
            if d < best:
                best = d
                bt = tags[i]
                if kinds[i] == 3 and z >= params[i, 5]:
                    bt = int(params[i, 6])
        out[j] = bt
    return out


@njit(cache=True, parallel=True)
def _block_pass(origin, voxel, nb, kinds, params, groups, signs, blend, group_blend, loft, spheres,
                margin, max_k):
    """Field at block centres, and per block the primitive subset (CSR) for refined blocks."""
    nbx, nby, nbz = nb[0], nb[1], nb[2]
    n_blocks = nbx * nby * nbz
    P = kinds.shape[0]
    fc = np.empty(n_blocks)
    active = np.zeros(n_blocks, dtype=np.bool_)
    counts = np.zeros(n_blocks, dtype=np.int64)
    idx_all = np.arange(P)
    half = 0.5 * (BLOCK - 1) * voxel
    hdiag = half * np.sqrt(3.0)
    for b in prange(n_blocks):
        bx = b // (nby * nbz)
        by = (b // nbz) % nby
        bz = b % nbz
        cx = origin[0] + (bx * BLOCK) * voxel + half
        cy = origin[1] + (by * BLOCK) * voxel + half
        cz = origin[2] + (bz * BLOCK) * voxel + half
        f = _eval_one(cx, cy, cz, idx_all, P, kinds, params, groups, signs, blend, group_blend, loft, True)
        fc[b] = f
        if abs(f) < hdiag + margin:
            active[b] = True
            thr = abs(f) + 2.0 * hdiag + 2.0 * max_k + margin
            c = 0
            for i in range(P):
                dx = cx - spheres[i, 0]
                dy = cy - spheres[i, 1]
                dz = cz - spheres[i, 2]
                lb = np.sqrt(dx * dx + dy * dy + dz * dz) - spheres[i, 3]
                if lb <= thr:
                    c += 1
            counts[b] = c
    return fc, active, counts


@njit(cache=True, parallel=True)
def _block_subsets(origin, voxel, nb, fc, blocks, offsets, spheres, margin, max_k):
    nby, nbz = nb[1], nb[2]
    P = spheres.shape[0]
    out = np.empty(offsets[-1], dtype=np.int64)
    half = 0.5 * (BLOCK - 1) * voxel
    hdiag = half * np.sqrt(3.0)
    for m in prange(blocks.shape[0]):
        b = blocks[m]
        bx = b // (nby * nbz)
        by = (b // nbz) % nby
        bz = b % nbz
        cx = origin[0] + (bx * BLOCK) * voxel + half
        cy = origin[1] + (by * BLOCK) * voxel + half
        cz = origin[2] + (bz * BLOCK) * voxel + half
        thr = abs(fc[b]) + 2.0 * hdiag + 2.0 * max_k + margin
        c = offsets[m]
        for i in range(P):
            dx = cx - spheres[i, 0]
            dy = cy - spheres[i, 1]
            dz = cz - spheres[i, 2]
            lb = np.sqrt(dx * dx + dy * dy + dz * dz) - spheres[i, 3]
            if lb <= thr:
                out[c] = i
                c += 1
    return out


@njit(cache=True, parallel=True)
def _fill_blocks(vol, origin, voxel, nb, blocks, offsets, subset, kinds, params, groups, signs, blend,
                 group_blend, loft):
    nby, nbz = nb[1], nb[2]
    for m in prange(blocks.shape[0]):
        b = blocks[m]
        bx = b // (nby * nbz)
        by = (b // nbz) % nby
        bz = b % nbz
        idx = subset[offsets[m]:offsets[m + 1]]
        n_idx = idx.shape[0]
        for i in range(BLOCK):
            ix = bx * BLOCK + i
            x = origin[0] + ix * voxel
            for j in range(BLOCK):
                iy = by * BLOCK + j
                y = origin[1] + iy * voxel
                for k in range(BLOCK):
                    iz = bz * BLOCK + k
                    z = origin[2] + iz * voxel
                    vol[ix, iy, iz] = _eval_one(x, y, z, idx, n_idx, kinds, params, groups, signs, blend,
                                                group_blend, loft)


@dataclass
class GridSample:
    """A block-sparse sample of the field on a regular grid.

    volume : (nx, ny, nz) float32, field values; exact in refined blocks, the block-centre value
        elsewhere (correct sign, no surface there).
    origin : (3,) float64, world position of sample (0, 0, 0), metres; z lies half a voxel off
        the grid so the floor z = 0 falls between samples.
    voxel : float, sample spacing, metres.
    refined : (nx, ny, nz) bool, samples that were evaluated exactly.
    n_samples : int, exact evaluations done.
    """

    volume: np.ndarray
    origin: np.ndarray
    voxel: float
    refined: np.ndarray
    n_samples: int


def sample_grid(sdf: BodySDF, voxel: float = 0.004, *, shift=(0.0, 0.0, 0.0), margin: float | None = None) -> GridSample:
    """Sample ``sdf`` on a block-sparse grid of spacing ``voxel`` metres (see module docstring).

    ``shift`` (3,) metres moves the lattice in x and y (z stays half a voxel off the floor);
    ``margin`` widens the band of refined blocks (default ``2 voxel + 6 mm``).
    """
    if not (0.001 <= voxel <= 0.05):
        raise ValueError(f"sample_grid: voxel must lie in [0.001, 0.05] m, got {voxel}")
    if margin is None:
        margin = 2.0 * voxel + 0.006
    lo, hi = sdf.bounds()
    pad = 3 * voxel
    lo = lo - pad
    hi = hi + pad
    origin = np.floor(lo / voxel) * voxel + np.asarray(shift, dtype=np.float64)
    origin[2] = (np.floor(lo[2] / voxel) + 0.5) * voxel
    n = np.ceil((hi - origin) / voxel).astype(np.int64) + 1
    nb = (n + BLOCK - 1) // BLOCK
    n = nb * BLOCK
    max_k = float(max(sdf.blend.max(), sdf.group_blend[:, 0].max()))
    args = (sdf.kinds, sdf.params, sdf.groups, sdf.signs, sdf.blend, sdf.group_blend, sdf.loft)
    fc, active, counts = _block_pass(origin, voxel, nb, *args, sdf.spheres, margin, max_k)
    blocks = np.flatnonzero(active)
    offsets = np.zeros(len(blocks) + 1, dtype=np.int64)
    np.cumsum(counts[blocks], out=offsets[1:])
    subset = _block_subsets(origin, voxel, nb, fc, blocks, offsets, sdf.spheres, margin, max_k)
    coarse = np.clip(fc, -1.0, 1.0).reshape(tuple(nb))
    vol = np.empty(tuple(n), dtype=np.float32)
    vol.reshape(nb[0], BLOCK, nb[1], BLOCK, nb[2], BLOCK)[...] = coarse[:, None, :, None, :, None]
    _fill_blocks(vol, origin, voxel, nb, blocks, offsets, subset, *args)
    rb = np.zeros(tuple(nb), dtype=bool)
    rb.reshape(-1)[blocks] = True
    refined = np.empty(tuple(n), dtype=bool)
    refined.reshape(nb[0], BLOCK, nb[1], BLOCK, nb[2], BLOCK)[...] = rb[:, None, :, None, :, None]
    return GridSample(vol, origin, float(voxel), refined, int(len(blocks) * BLOCK**3))


class PrimitiveBuilder:
    """Collects primitives in the parameter layout the kernels read (``_prim_dist``) and builds
    the :class:`BodySDF`, sorted by group (trunk first), each group in the order added."""

    def __init__(self):
        self.rows: list[tuple] = []

    def _add(self, name, kind, prm, tag, group, k, sign, sphere, box):
        p = np.zeros(N_PARAMS)
        p[: len(prm)] = prm
        self.rows.append((name, kind, p, _J[tag] if isinstance(tag, str) else int(tag), GROUPS.index(group),
                          float(k), sign, np.asarray(sphere, dtype=np.float64), np.asarray(box, dtype=np.float64)))

    def cone(self, name, a, b, ra, rb, tag, group, k=0.0):
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        if abs(ra - rb) >= np.linalg.norm(b - a) * 0.98:
            raise ValueError(f"body_sdf: round cone {name!r} has one end sphere inside the other")
        c = 0.5 * (a + b)
        self._add(name, ROUND_CONE, np.r_[a, b, ra, rb], tag, group, k, 1,
                  np.r_[c, 0.5 * np.linalg.norm(b - a) + max(ra, rb)],
                  np.r_[np.minimum(a - ra, b - rb), np.maximum(a + ra, b + rb)])

    def ell(self, name, c, radii, tag, group, k=0.0, R=None, sign=1):
        R = np.eye(3) if R is None else np.asarray(R, float)
        c = np.asarray(c, float)
        radii = np.asarray(radii, float)
        ext = np.sqrt(((R * radii[:, None]) ** 2).sum(0))
        self._add(name, ELLIPSOID, np.r_[c, R.reshape(-1), radii], tag, group, k, sign, np.r_[c, radii.max()],
                  np.r_[c - ext, c + ext])

    def box(self, name, c, half, r, tag, group, k=0.0, R=None):
        R = np.eye(3) if R is None else np.asarray(R, float)
        c = np.asarray(c, float)
        half = np.asarray(half, float)
        ext = (np.abs(R) * half[:, None]).sum(0)
        self._add(name, ROUND_BOX, np.r_[c, R.reshape(-1), half, r], tag, group, k, 1,
                  np.r_[c, np.linalg.norm(half)], np.r_[c - ext, c + ext])

    def loft(self, name, zb, zt, rb, rt, z_split, tag_lo, tag_hi, profile, k=0.0):
        prof = np.asarray(profile, float)
        ext = np.sqrt((prof[:, 1] ** 2 + np.maximum(prof[:, 2], prof[:, 3]) ** 2).max()) + np.abs(prof[:, 4]).max()
        c = np.array([0.0, 0.0, 0.5 * (zb + zt)])
        amax = prof[:, 1].max() * 1.05
        box = np.r_[-amax, (prof[:, 4] - prof[:, 3]).min() * 1.05, zb, amax, (prof[:, 4] + prof[:, 2]).max() * 1.05, zt]
        self._add(name, LOFT, np.r_[zb, zt, rb, rt, 0.0, z_split, _J[tag_hi]], tag_lo, "trunk", k, 1,
                  np.r_[c, np.hypot(ext, 0.5 * (zt - zb))], box)
        self.profile = prof

    def build(self, group_blend) -> BodySDF:
        order = sorted(range(len(self.rows)), key=lambda i: (self.rows[i][4], i))
        rows = [self.rows[i] for i in order]
        return BodySDF(
            kinds=np.array([r[1] for r in rows], dtype=np.int64),
            params=np.stack([r[2] for r in rows]),
            tags=np.array([r[3] for r in rows], dtype=np.int64),
            groups=np.array([r[4] for r in rows], dtype=np.int64),
            signs=np.array([r[6] for r in rows], dtype=np.int64),
            blend=np.array([r[5] for r in rows], dtype=np.float64),
            group_blend=np.asarray(group_blend, dtype=np.float64),
            spheres=np.stack([r[7] for r in rows]),
            boxes=np.stack([r[8] for r in rows]),
            loft=np.ascontiguousarray(self.profile),
            names=[r[0] for r in rows],
        )
