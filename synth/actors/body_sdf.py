"""A signed-distance description of a human body around its rest skeleton.

:func:`body_sdf` turns a rest :class:`~mhhi.skeleton.Skeleton` (T-pose facing +Y, +X is the
person's right, Z up, metres, soles on z = 0) and :class:`~mhhi.synth.actors.proportions.ShapeParams` into
a :class:`BodySDF`: about 85-90 primitives (round cones, ellipsoids, rounded boxes and one lofted
elliptical torso), each tagged with the joint (bone) index it belongs to.

Blending. Primitives belong to groups: the trunk (group 0), the head with the neck, and one
group per limb. Inside a group primitives are joined with a smooth minimum (each with its own
blend radius; a few carve with a smooth maximum, e.g. the eye sockets). Each non-trunk group is
then smoothly blended with the trunk only, and the results are joined with a hard minimum:

    f = min_g smin(trunk, group_g, k_g)

so the thighs never web together and the T-pose arms stay apart from the chest, while every
limb flows into the trunk. The legs are also cut a few millimetres short of the mid-plane x = 0
(touching thighs would open a tunnel under the crotch: genus 1), and the four fingers overlap
their neighbours by at least 3 mm along their whole length, so only grooves show (a marginal
contact lets the grid open tunnels between them). Finally the body is cut by the floor
(``max(f, -z)``): the soles are flat and lie on z = 0.

Stature. The skull's top is placed at the skeleton's ``head_top`` end site and the feet reach
below the floor before the cut, so the surface spans exactly z = 0 .. ``skeleton.stature()``.

Sampling. :func:`sample_grid` evaluates the field on a block-sparse grid: the full field at the
centres of blocks of 8^3 samples, then every sample of the blocks that may hold the surface,
each block with only the primitives that can change its values there. Kernels are numba
functions at module level (float64, cached).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from mhhi.synth.actors.proportions import ShapeParams
from mhhi.skeleton import JOINTS, Skeleton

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
    Quilez's estimate, which overshoots badly (slopes up to ~8 measured) near the axis of an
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


# ----------------------------------------------------------------------------- body description


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _frame(u, hint=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(3, 3) orthonormal rows: e1 along ``u``, e3 the part of ``hint`` normal to ``u``,
    e2 = e3 x e1 (a right-handed frame; local coordinates are ``rows @ (p - centre)``)."""
    e1 = _unit(u)
    h = np.asarray(hint, dtype=np.float64)
    e3 = h - e1 * (h @ e1)
    if np.linalg.norm(e3) < 1e-9:
        e3 = np.array([0.0, 1.0, 0.0]) - e1 * e1[1]
    e3 = _unit(e3)
    e2 = np.cross(e3, e1)
    return np.stack([e1, e2, e3])


def _rot_x(deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, s], [0, -s, c]])


class _Builder:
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


def body_sdf(skeleton: Skeleton, shape: ShapeParams, rng: np.random.Generator) -> BodySDF:
    """The signed-distance body of ``skeleton`` with girths from ``shape``.

    Parameters
    ----------
    skeleton : rest skeleton (e.g. ``proportions.skeleton_from_shape(shape)``); joint positions
        and end sites place every primitive.
    shape : ``build`` scales girths (0 slim .. 1 heavy); ``femininity`` moves the shoulder, waist
        and hip widths and adds breasts; ``height`` only through the skeleton.
    rng : explicit generator for small seeded variations (head, nose, ears, girths, belly...);
        left and right sides share them.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"body_sdf: rng must be a numpy.random.Generator, got {type(rng).__name__}")
    J = skeleton.rest_joints
    ends = skeleton.end_sites
    for key in ("head_top", "fingertip_l", "fingertip_r", "toe_l", "toe_r"):
        if key not in ends:
            raise ValueError(f"body_sdf: skeleton lacks end site {key!r}; build it with skeleton_from_shape")
    H = skeleton.stature()
    s = H / 1.75
    fem = float(shape.femininity)
    mas = 1.0 - fem
    build = float(shape.build)

    def var(sd=0.04, lim=2.0):
        return float(1.0 + sd * np.clip(rng.standard_normal(), -lim, lim))

    def lerp(a, b):  # male value a, female value b
        return a * mas + b * fem

    girth = (0.88 + 0.24 * build) * var(0.03)
    g_trunk = girth * var(0.03)
    g_arm = girth * var(0.04) * lerp(1.0, 0.9)
    g_leg = girth * var(0.04) * lerp(1.0, 1.04)
    v_shoulder = var(0.04)
    v_hip = var(0.04)
    v_waist = var(0.05)
    belly = max(0.0, (build - 0.35)) * lerp(0.07, 0.04) * var(0.25) * s
    v_chest = var(0.05)
    bust = fem * (0.75 + 0.5 * rng.uniform()) * (0.8 + 0.4 * build)
    v_butt = var(0.08)

    B = _Builder()
    j = lambda n: J[_J[n]].copy()  # noqa: E731
    X, Y, Z = np.eye(3)

    # ------------------------------------------------------------------ trunk (loft)
    hip_z = 0.5 * (J[_J["hip_l"], 2] + J[_J["hip_r"], 2])
    neck = j("neck")
    neck_z = neck[2]
    T = neck_z - hip_z
    zt = lambda t: hip_z + t * T  # noqa: E731
    crotch_z = hip_z - 0.070 * s
    wa = g_trunk * s
    ww = wa * v_waist * (1.0 + 0.15 * (build - 0.5))
    wh = wa * v_hip
    wc = wa * v_chest
    wsh = wa * v_shoulder
    profile = [
        # z, half width, depth front, depth back, y centre
        (zt(-0.13), lerp(0.125, 0.145) * wh, 0.080 * wh, 0.085 * wh, 0.000),
        (zt(0.00), lerp(0.146, 0.168) * wh, 0.090 * wh, 0.088 * wh, 0.005 * s),
        (zt(0.16), lerp(0.146, 0.150) * wh, 0.090 * wh + 0.4 * belly, 0.084 * wh, 0.010 * s),
        (zt(0.34), lerp(0.144, 0.124) * ww, lerp(0.092, 0.082) * ww + belly, 0.078 * ww, 0.012 * s),
        (zt(0.55), lerp(0.150, 0.124) * wc, lerp(0.100, 0.088) * wc + 0.6 * belly, 0.088 * wc, 0.010 * s),
        (zt(0.76), lerp(0.170, 0.136) * wc, lerp(0.108, 0.094) * wc, 0.098 * wc, 0.005 * s),
        (zt(0.92), lerp(0.174, 0.142) * wsh, lerp(0.095, 0.085) * wc, 0.095 * wc, 0.000),
        (zt(1.03), lerp(0.152, 0.128) * wsh, 0.070 * wc, 0.075 * wc, -0.008 * s),
        (zt(1.10), lerp(0.110, 0.095) * wsh, 0.052 * wc, 0.060 * wc, -0.012 * s),
    ]
    z_lo, z_hi = crotch_z, zt(1.10)
    B.loft("torso", z_lo, z_hi, 0.09 * wh, 0.06 * wc, J[_J["spine"], 2] - 0.06 * s, "pelvis", "spine", profile)

    # buttocks, belly, chest, breasts, shoulder yoke (trunk group)
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        hj = j("hip_" + side)
        c = np.array([sx * 0.062 * wh, -0.048 * wh * v_butt, hip_z - 0.010 * s])
        B.ell(f"buttock_{side}", c, np.array([0.070 * wh, 0.047 * v_butt * wh * lerp(1.0, 1.15), 0.078 * wh]),
              "pelvis", "trunk", 0.05, R=_rot_x(-10))
        chest_z = zt(0.78)
        B.ell(f"pectoral_{side}", np.array([sx * 0.070 * wc, lerp(0.070, 0.060) * wc, chest_z + 0.02 * s]),
              np.array([0.075, 0.045, 0.060]) * wc, "spine", "trunk", 0.04)
        if bust > 0.05:
            rb = 0.058 * s * bust ** (1 / 3) * wc / s
            B.ell(f"breast_{side}",
                  np.array([sx * 0.078 * wc, 0.080 * wc + 0.35 * rb, chest_z - 0.025 * s - 0.3 * rb]),
                  np.array([rb * 1.05, rb * 0.95, rb]), "spine", "trunk", 0.03)
        sh = j("shoulder_" + side)
        B.cone(f"trapezius_{side}", np.array([sx * 0.030 * s, -0.022 * s, neck_z + 0.040 * s]),
               np.array([sh[0] - sx * 0.035 * s, sh[1] - 0.008 * s, sh[2] + 0.012 * s]),
               0.042 * wsh, 0.040 * wsh, "clavicle_" + side, "trunk", 0.04)
        B.ell(f"scapula_{side}", np.array([sx * 0.080 * wc, -0.068 * wc, zt(0.84)]),
              np.array([0.060, 0.032, 0.080]) * wc, "spine", "trunk", 0.05)
    if belly > 0.004:
        B.ell("belly", np.array([0.0, 0.05 * ww + 0.7 * belly, zt(0.30)]),
              np.array([0.11 * ww, 0.04 * ww + 0.7 * belly, 0.10 * ww + belly]), "pelvis", "trunk", 0.05)

    # ------------------------------------------------------------------ neck and head
    top = ends["head_top"].copy()
    hs = (0.55 + 0.45 * s) * var(0.025) * lerp(1.0, 0.96)
    face = {k: var(sd) for k, sd in (("cranium_w", 0.03), ("cranium_l", 0.03), ("jaw_w", 0.05), ("chin", 0.12),
                                     ("brow", 0.15), ("nose_l", 0.10), ("nose_w", 0.10), ("lips", 0.10),
                                     ("cheeks", 0.10), ("ears", 0.08), ("eyes", 0.10), ("neck", 0.05))}
    yh = top[1] - 0.006 * s
    nw = lerp(0.056, 0.048) * g_trunk ** 0.5 * s * face["neck"]
    B.cone("neck", np.array([0.0, neck[1] - 0.008 * s, neck_z - 0.010 * s]),
           np.array([0.0, yh - 0.012 * hs, top[2] - 0.170 * hs]), nw * 1.08, nw * 0.92, "neck", "head", 0.02)
    rz = 0.104 * hs
    B.ell("cranium", np.array([0.0, yh - 0.008 * hs, top[2] - rz]),
          np.array([0.076 * hs * face["cranium_w"], 0.096 * hs * face["cranium_l"], rz]), "neck", "head", 0.0)
    jaw_w = lerp(1.0, 0.92) * face["jaw_w"]
    B.ell("jaw", np.array([0.0, yh + 0.030 * hs, top[2] - 0.168 * hs]),
          np.array([0.058 * jaw_w, 0.066, 0.062]) * hs, "neck", "head", 0.03, R=_rot_x(-28))
    B.ell("chin", np.array([0.0, yh + 0.074 * hs, top[2] - 0.212 * hs]),
          np.array([0.022 * jaw_w, 0.018 * face["chin"], 0.017]) * hs, "neck", "head", 0.015)
    B.ell("brow", np.array([0.0, yh + 0.078 * hs, top[2] - 0.098 * hs]),
          np.array([0.056, 0.016 * face["brow"], 0.014]) * hs, "neck", "head", 0.02)
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        B.ell(f"cheek_{side}", np.array([sx * 0.042 * hs, yh + 0.062 * hs, top[2] - 0.138 * hs]),
              np.array([0.024, 0.026, 0.020]) * hs * face["cheeks"], "neck", "head", 0.02)
        # ear: a flap whose front edge is sunk into the skull, blended with a radius of about
        # 3 voxels so its top and bottom tips merge robustly (a marginal contact would open a
        # tunnel behind the ear)
        ear = face["ears"]
        R_ear = _frame((0.0, 0.0, 1.0), (sx * 1.0, 0.55, 0.0))  # e1 up, e3 outwards-back (~29 deg)
        B.ell(f"ear_{side}", np.array([sx * (0.076 * face["cranium_w"] - 0.002) * hs, yh - 0.012 * hs,
                                       top[2] - 0.112 * hs]),
              np.array([0.030 * ear, 0.019 * ear, 0.011]) * hs, "neck", "head", 0.010 * hs, R=R_ear)
    # eye sockets are carved before the nose is added: carving after it hollowed the face behind
    # the nose bridge and turned the nose into a handle (genus 1 per eye)
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        B.ell(f"eye_{side}", np.array([sx * 0.032 * hs, yh + 0.092 * hs, top[2] - 0.118 * hs]),
              np.array([0.016, 0.011 * face["eyes"], 0.010]) * hs, "neck", "head", 0.008, sign=-1)
    nl = face["nose_l"]
    # the nose sits on a wedge sunk into the face: a bare cone from the bridge to the tip left a
    # hole behind it where the face recedes (a handle)
    B.cone("nose_base", np.array([0.0, yh + 0.072 * hs, top[2] - 0.112 * hs]),
           np.array([0.0, yh + 0.084 * hs, top[2] - 0.152 * hs]), 0.010 * hs, 0.013 * hs, "neck", "head", 0.01)
    B.cone("nose", np.array([0.0, yh + 0.088 * hs, top[2] - 0.110 * hs]),
           np.array([0.0, yh + (0.090 + 0.024 * nl) * hs, top[2] - 0.150 * hs]), 0.0075 * hs,
           0.0105 * hs * face["nose_w"], "neck", "head", 0.008)
    B.ell("nostrils", np.array([0.0, yh + 0.097 * hs, top[2] - 0.150 * hs]),
          np.array([0.016 * face["nose_w"], 0.012, 0.009]) * hs, "neck", "head", 0.008)
    # upper jaw between nostrils and lips: one solid muzzle, no gap for the grid to tunnel through
    B.ell("maxilla", np.array([0.0, yh + 0.088 * hs, top[2] - 0.165 * hs]), np.array([0.026, 0.017, 0.022]) * hs,
          "neck", "head", 0.012)
    B.ell("lips", np.array([0.0, yh + 0.093 * hs, top[2] - 0.177 * hs]),
          np.array([0.024, 0.012 * face["lips"], 0.013]) * hs, "neck", "head", 0.012)

    # ------------------------------------------------------------------ arms and hands
    hand_w = var(0.03)
    finger_len = var(0.03)
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        grp = "arm_" + side
        sh, el, wr = j("shoulder_" + side), j("elbow_" + side), j("wrist_" + side)
        tip = ends["fingertip_" + side]
        u = _unit(el - sh)
        ga = g_arm * s
        la = np.linalg.norm(el - sh)
        lf = np.linalg.norm(wr - el)
        Ra = _frame(u, (0, 0, 1))  # e1 along the arm, e2 ~ front/back, e3 up
        B.ell(f"deltoid_{side}", sh + u * 0.018 * s + Z * 0.006 * s, np.array([0.076, 0.057, 0.054]) * ga * v_shoulder,
              "shoulder_" + side, grp, 0.0, R=Ra)
        B.cone(f"upper_arm_{side}", sh + u * 0.02 * s, el, 0.049 * ga, 0.038 * ga, "shoulder_" + side, grp, 0.02)
        B.ell(f"biceps_{side}", sh + u * 0.55 * la + Y * 0.010 * s, np.array([0.48 * la, 0.038 * ga, 0.034 * ga]),
              "shoulder_" + side, grp, 0.02, R=Ra)
        B.ell(f"elbow_{side}", el - Y * 0.004 * s, np.array([0.035, 0.036, 0.034]) * ga, "elbow_" + side, grp, 0.02,
              R=Ra)
        B.cone(f"forearm_{side}", el, wr, 0.036 * ga, 0.025 * ga, "elbow_" + side, grp, 0.02)
        B.ell(f"forearm_muscle_{side}", el + u * 0.30 * lf, np.array([0.36 * lf, 0.041 * ga, 0.036 * ga]),
              "elbow_" + side, grp, 0.025, R=Ra)
        B.ell(f"wrist_{side}", wr - u * 0.012 * s, np.array([0.030 * s, 0.029 * ga, 0.019 * ga]), "elbow_" + side, grp,
              0.012, R=Ra)
        # hand in its own frame: e_u along the hand, e_v towards the thumb (+Y), e_w dorsal (+Z)
        lh = np.linalg.norm(tip - wr)
        hsz = lh / 0.19
        eu = _unit(tip - wr)
        ev = _unit(Y - eu * (Y @ eu))
        ew = np.cross(eu, ev) * (-sx)  # +Z for both hands
        if ew[2] < 0:
            ew = -ew
        Rh = np.stack([eu, ev, ew])

        def hp(uu, vv, ww):
            return wr + hsz * (uu * eu + vv * ev + ww * ew)

        hw = hsz * hand_w
        B.box(f"palm_{side}", hp(0.052, -0.001, 0.000), np.array([0.048 * hsz, 0.038 * hw, 0.0145 * hsz]),
              0.0135 * hsz, "wrist_" + side, grp, 0.012, R=Rh)
        B.ell(f"palm_round_{side}", hp(0.048, 0.0, -0.001), np.array([0.052 * hsz, 0.041 * hw, 0.0150 * hsz]),
              "wrist_" + side, grp, 0.01, R=Rh)
        B.ell(f"heel_of_hand_{side}", hp(0.030, -0.018, -0.006), np.array([0.028, 0.022, 0.012]) * hsz,
              "wrist_" + side, grp, 0.01, R=Rh)
        # four fingers fused side by side: neighbours overlap by at least 3 mm along their whole
        # length (a marginal contact would let the grid open tunnels between them), so only
        # grooves show; index, middle, ring, little
        f_len = np.array([0.072, 0.082, 0.077, 0.062]) * finger_len
        f_rad = np.array([0.0104, 0.0108, 0.0101, 0.0090])
        taper = 0.93
        f_v = np.zeros(4)
        for fi in range(1, 4):
            f_v[fi] = f_v[fi - 1] - (taper * (f_rad[fi - 1] + f_rad[fi]) - 0.0032)
        f_v -= 0.5 * (f_v[0] + f_v[3]) - 0.001
        for fi in range(4):
            a = hp(0.090, f_v[fi], 0.002)
            b = hp(0.090 + f_len[fi], f_v[fi], -0.004)
            B.cone(f"finger{fi + 1}_{side}", a, b, f_rad[fi] * hsz, f_rad[fi] * taper * hsz, "wrist_" + side, grp,
                   0.003)
        B.ell(f"thenar_{side}", hp(0.036, 0.024, -0.006), np.array([0.032, 0.020, 0.013]) * hsz, "wrist_" + side, grp,
              0.012, R=Rh)
        t0, t1, t2 = hp(0.030, 0.034, -0.006), hp(0.062, 0.058, -0.010), hp(0.094, 0.072, -0.012)
        B.cone(f"thumb1_{side}", t0, t1, 0.0125 * hsz, 0.0105 * hsz, "wrist_" + side, grp, 0.006)
        B.cone(f"thumb2_{side}", t1, t2, 0.0105 * hsz, 0.0090 * hsz, "wrist_" + side, grp, 0.004)

    # ------------------------------------------------------------------ legs and feet
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        grp = "leg_" + side
        hj, kn, an = j("hip_" + side), j("knee_" + side), j("ankle_" + side)
        gl = g_leg * s
        lt = np.linalg.norm(kn - hj)
        ls = np.linalg.norm(an - kn)
        # thigh: keep a gap between the inner thighs below the crotch
        top_t = hj + np.array([sx * 0.004 * s, 0.0, 0.005 * s])
        kn_t = kn + Z * 0.04 * s
        r_k = 0.054 * gl
        r_t = 0.080 * gl * lerp(1.0, 1.06)
        zc = crotch_z - 0.02 * s
        tt = (top_t[2] - zc) / (top_t[2] - kn_t[2])
        x_c = abs(top_t[0] + (kn_t[0] - top_t[0]) * tt)
        gap = 0.008 * s
        r_at = r_t + (r_k - r_t) * tt
        if x_c - r_at < gap:
            r_at = x_c - gap
            r_t = (r_at - r_k * tt) / (1.0 - tt)
        B.cone(f"thigh_{side}", top_t, kn_t, r_t, r_k, "hip_" + side, grp, 0.0)
        B.ell(f"quadriceps_{side}", hj + (kn - hj) * 0.45 + Y * 0.018 * s + X * sx * 0.012 * s,
              np.array([0.056 * gl, 0.060 * gl, 0.40 * lt]), "hip_" + side, grp, 0.04)
        gap_x = 0.008 * s
        add_r = np.array([0.045, 0.055, 0.16]) * gl
        add_c = hj + (kn - hj) * 0.28 + Y * 0.004 * s
        add_c[0] = sx * (gap_x + add_r[0] * 1.02)
        B.ell(f"adductor_{side}", add_c, add_r, "hip_" + side, grp, 0.04)
        B.ell(f"knee_{side}", kn + Y * 0.004 * s, np.array([0.046, 0.047, 0.055]) * gl, "knee_" + side, grp, 0.025)
        B.ell(f"kneecap_{side}", kn + Y * 0.036 * s + Z * 0.008 * s, np.array([0.028, 0.018, 0.032]) * gl,
              "knee_" + side, grp, 0.02)
        B.cone(f"shin_{side}", kn, an + Z * 0.035 * s, 0.047 * gl, 0.029 * gl, "knee_" + side, grp, 0.02)
        B.ell(f"calf_{side}", kn - Z * 0.30 * ls - Y * 0.022 * s + X * sx * 0.004 * s,
              np.array([0.046 * gl, 0.050 * gl, 0.30 * ls]), "knee_" + side, grp, 0.03)
        B.ell(f"ankle_{side}", an, np.array([0.034, 0.031, 0.032]) * s, "knee_" + side, grp, 0.02)
        # foot frame: e_u forward along the foot, e_v outwards, up = Z
        toe = ends["toe_" + side].copy()
        lfoot = 0.152 * H
        eu = _unit(np.array([toe[0] - an[0], toe[1] - (an[1] - 0.05 * s), 0.0]))
        ev = np.cross(eu, Z) * (-sx)
        if ev[0] * sx < 0:
            ev = -ev
        tip = np.array([toe[0], toe[1], 0.0]) + eu * 0.012 * s
        heel = tip - eu * lfoot
        fs = lfoot / 0.266
        Rf = np.stack([eu, ev, Z])

        def fp(uu, vv, zz):
            return heel + fs * (uu * eu + vv * ev) + zz * fs * Z

        B.ell(f"heel_{side}", fp(0.040, 0.0, 0.038), np.array([0.040, 0.033, 0.041]) * fs, "ankle_" + side, grp,
              0.02, R=Rf)
        B.ell(f"midfoot_{side}", fp(0.118, 0.008, 0.034), np.array([0.085, 0.040, 0.036]) * fs, "ankle_" + side, grp,
              0.02, R=Rf)
        B.ell(f"forefoot_{side}", fp(0.190, -0.002, 0.024), np.array([0.050, 0.050, 0.027]) * fs, "ankle_" + side,
              grp, 0.015, R=Rf)
        B.ell(f"toes_{side}", fp(0.236, -0.008, 0.017), np.array([0.030, 0.045, 0.018]) * fs, "ankle_" + side, grp,
              0.01, R=Rf)
        B.cone(f"instep_{side}", an + Z * 0.005 * s, fp(0.160, -0.004, 0.032), 0.034 * s, 0.020 * fs,
               "ankle_" + side, grp, 0.035)

    half_gap = 0.006 * s
    no_clip = (0.0, 0.0, 0.0, -1e3)
    return B.build(group_blend=[
        (0.0,) + no_clip,  # trunk
        (0.02 * s,) + no_clip,  # head and neck
        (0.022 * s,) + no_clip,  # arms
        (0.022 * s,) + no_clip,
        (0.045 * s, 1.0, 0.0, 0.0, half_gap),  # left leg: x <= -half_gap
        (0.045 * s, -1.0, 0.0, 0.0, half_gap),  # right leg: x >= half_gap
    ])
