"""The scan template: what a tracker is given instead of the mesh that was rendered.

In a studio (Liu et al., CVPR 2011, sec. 3) the tracker's template is a laser scan of the
person in their clothes at a rest pose, re-meshed and rigged. :func:`scan_actor` builds that
scan from the *performer* (the rendered person: a body plus, possibly, open garment shells as
extra connected components), in the steps of a scanner and its software:

1. **Solid of the union.** On a grid of spacing ``h = config.voxel`` (origin a multiple of
   ``h``) the signed distance of the union of all surfaces is evaluated exactly in a band of
   :data:`BAND` voxels round the surface (libigl AABB trees),

       s(x) = min( min_closed  sd_c(x),  min_open  (|x - S_o| - t) ),

   ``sd_c`` the (pseudonormal) signed distance of a closed component (negative inside), and an
   open shell thickened to a slab of half-thickness ``t = SHELL_HALF_THICKNESS * h`` (closed
   as a solid). Grid points off the band take the sign of their connected region of
   ``{s > 0} ∪ {off band}``: a region touching the grid border is outside, any other region
   (a cavity) is filled, i.e. set inside (flood fill from the outside).
2. **Scanner holes.** ``config.hole_views`` pinhole views on a horizontal ring round the
   performer (alternately at 10% and 110% of its height, all aimed at its centre) plus one
   from above z-buffer the performer's triangles (:func:`mhhi.raster.depth_map`). An outside
   grid point ``x`` within :data:`HOLE_RADIUS` of the surface is *seen* when in some view its
   camera depth is smaller than the depth map, bilinearly interpolated, at its projection (the
   ray reaches ``x`` before any surface); grid points less than half a voxel above the floor
   (the lowest performer vertex) count as seen (the scanner knows its platform). The seen free
   space is then opened by a ball of radius ``r =`` :data:`GAP_RADIUS` (a triangulation
   scanner resolves no gap narrower than ``2 r``): with ``d(x)`` the distance to the solid or
   to an unseen point (exact ``s`` in the band, Euclidean distance transform elsewhere), the
   core ``{d > r}`` is dilated back by ``r + h`` (the extra voxel keeps flat and convex
   surfaces intact on the grid). Every outside point off that opened set — armpits, crotch,
   the space between a garment and the body — is filled (set inside), as a scanner cannot
   tell it from the person.
3. **Surface.** The zero level set of that field (``skimage.measure.marching_cubes``), its
   largest connected component.
4. **Hole filling.** Vertices touching a filled grid point (trilinear interpolation of the
   fill mask > 0) are replaced by the membrane over the seen surface: the harmonic
   interpolation ``L_UU x_U = -L_US x_S`` with the uniform graph Laplacian ``L = D - A``
   (``U`` unseen, ``S`` seen vertices; a tiny ``eps I`` term keeps an unseen island without a
   seen neighbour in place).
5. **Scanner smoothing, re-meshing and noise.** ``config.smooth_iterations`` Taubin steps
   (Taubin 1995) ``x <- x + λ Δx`` then ``x <- x + μ Δx`` with ``λ = 0.5``, ``μ = -0.53`` and
   the uniform Laplacian ``Δx_i = mean_{j ~ i} x_j - x_i``, at the scanner's resolution (on the
   marching-cubes mesh); then decimation by quadric edge collapse (``fast_simplification``, then
   libigl's link-condition-safe ``qslim``; ``qslim`` alone where the former pinches a handle) to
   ``config.target_faces``, slivers repaired
   (:mod:`mhhi.synth.actors.remesh`), checked to be one closed, consistently wound two-manifold
   (:func:`mhhi.synth.actors.body_mesh.mesh_gates` less the face-count and Euler gates: a garment
   may leave handles) — another resolution, topology and vertex count than the performer; then
   every vertex moves along its unit normal by a seeded, spatially smooth Gaussian field of
   standard deviation ``config.noise_mm`` and squared-exponential correlation
   ``exp(-|x - y|^2 / (2 ℓ^2))``, ``ℓ = config.noise_length``, drawn as random Fourier
   features (Rahimi & Recht 2007)

       n(x) = σ sqrt(2 / K) Σ_k cos(ω_k · x + b_k),  ω_k ~ N(0, ℓ^-2 I),  b_k ~ U[0, 2π).

6. **Rig, UVs, texture, markers.** Bone-heat weights from the scan itself
   (:func:`mhhi.synth.actors.bone_heat.skinning_weights`, never the performer's), the atlas UVs
   of :func:`mhhi.synth.actors.uv.cylindrical_uv`, a square texture of the performer's atlas
   width in which every texel covered by a scan face takes the colour of the nearest performer
   surface point (its UV interpolated barycentrically, the performer's texture sampled
   bilinearly; uncovered texels copy the nearest covered one), and the 38 marker sites
   (:func:`mhhi.markers.place_markers`).

The seed drives the noise only; same (performer, seed, config) -> identical arrays.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.linalg import spsolve

from mhhi.actor import Actor
from mhhi.camera import Camera
from mhhi.geometry import connected_components, join_meshes, mesh_volume, vertex_normals
from mhhi.markers import place_markers
from mhhi.raster import depth_map, rasterize_2d
from mhhi.skeleton import JOINT_PART

SOURCE = "mhhi.scan"
#: Half-thickness of an open garment shell's slab, in voxels (>= sqrt(3)/2 keeps it closed on the grid).
SHELL_HALF_THICKNESS = 1.0
#: Width of the band of exact distances round the surface, voxels (Chebyshev).
BAND = 3
#: Outside grid points farther than this (metres) from every surface count as seen.
HOLE_RADIUS = 0.06
#: Free space narrower than twice this (metres) is not resolved by the scanner and is filled.
GAP_RADIUS = 0.008
#: Largest fraction of the level set's faces that may lie off its largest component (dropped).
MAX_DROPPED = 0.02
#: fast_simplification decimates to this multiple of the face budget, libigl's qslim the rest.
PRE_DECIMATE = 3
#: Decimation attempts (each 3% fewer faces) before a leftover sliver raises ScanError.
DECIMATE_ATTEMPTS = 3
#: Taubin's smoothing factors.
TAUBIN_LAMBDA, TAUBIN_MU = 0.5, -0.53
#: Random Fourier features of the noise field.
NOISE_FEATURES = 512
#: Pixel footprint of a scanner view at the performer's centre, in voxels.
VIEW_PIXEL = 0.5


class ScanError(ValueError):
    """A performer or configuration the scan cannot be built from (the message names it)."""


@dataclass(frozen=True)
class ScanConfig:
    """How the scan is taken (see the module docstring).

    voxel : occupancy grid spacing, metres (another resolution than the performer's).
    target_faces : decimated face budget.
    smooth_iterations : Taubin (λ, μ) steps; 0 = none.
    noise_mm : standard deviation of the smooth noise along the normals, millimetres; 0 = none.
    noise_length : correlation length of that noise, metres.
    hole_views : scanner views on the ring (one more looks from above); surface no view sees
        is a hole and is filled.
    """

    voxel: float = 0.006
    target_faces: int = 9000
    smooth_iterations: int = 5
    noise_mm: float = 2.0
    noise_length: float = 0.05
    hole_views: int = 16

    def __post_init__(self) -> None:
        def num(name, lo, hi, integer=False):
            x = getattr(self, name)
            ok = isinstance(x, (int, np.integer)) if integer else isinstance(x, (int, float, np.integer, np.floating))
            if isinstance(x, bool) or not ok or not (lo <= x <= hi):
                raise ScanError(f"ScanConfig.{name} must be {'an integer' if integer else 'a number'} in "
                                f"[{lo}, {hi}], got {x!r}")

        num("voxel", 0.002, 0.03)
        num("target_faces", 2000, 50000, integer=True)
        num("smooth_iterations", 0, 100, integer=True)
        num("noise_mm", 0.0, 20.0)
        num("noise_length", 0.005, 1.0)
        num("hole_views", 4, 64, integer=True)


# ----------------------------------------------------------------------------- mesh helpers


def _edges(faces: np.ndarray) -> np.ndarray:
    """(3F, 2) directed edges of the faces."""
    return np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])


def _is_closed(faces: np.ndarray, n_vertices: int) -> bool:
    """Every undirected edge in exactly two faces."""
    if len(faces) == 0:
        return False
    e = np.sort(_edges(faces), axis=1)
    _, cnt = np.unique(e[:, 0] * n_vertices + e[:, 1], return_counts=True)
    return bool(np.all(cnt == 2))


def _adjacency(faces: np.ndarray, n_vertices: int) -> sp.csr_matrix:
    """(V, V) 0/1 vertex adjacency of a mesh."""
    e = _edges(faces)
    A = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_vertices, n_vertices)).tocsr()
    A = ((A + A.T) > 0).astype(np.float64)
    return A.tocsr()


def _surface_samples(vertices: np.ndarray, faces: np.ndarray, spacing: float) -> np.ndarray:
    """Points on every triangle on a barycentric lattice whose step is at most ``spacing``
    along each edge (every surface point lies within ``spacing`` of a sample)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    longest = np.max(np.stack([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                               np.linalg.norm(a - c, axis=1)]), axis=0)
    m = np.maximum(1, np.ceil(longest / spacing)).astype(np.int64)
    out = [vertices]
    for mi in np.unique(m):
        sel = m == mi
        i, j = np.meshgrid(np.arange(mi + 1), np.arange(mi + 1), indexing="ij")
        keep = (i + j) <= mi
        wb, wc = i[keep] / mi, j[keep] / mi
        wa = 1.0 - wb - wc
        out.append((wa[None, :, None] * a[sel][:, None] + wb[None, :, None] * b[sel][:, None]
                    + wc[None, :, None] * c[sel][:, None]).reshape(-1, 3))
    return np.concatenate(out)


# ----------------------------------------------------------------------------- the solid


@dataclass
class _Grid:
    origin: np.ndarray  # (3,) world position of index (0, 0, 0)
    voxel: float
    shape: tuple[int, int, int]

    def points(self, idx: np.ndarray) -> np.ndarray:
        return self.origin + self.voxel * idx.astype(np.float64)


def _union_distance(points, comps, half_thickness):
    """Signed distance of the union (module docstring, step 1) at ``points (N, 3)``."""
    import igl

    s = np.full(len(points), np.inf)
    closed = [(v, f) for v, f, c in comps if c]
    opened = [(v, f) for v, f, c in comps if not c]
    if closed:
        V, F = join_meshes(closed)
        d, _, _, _ = igl.signed_distance(points, V, F, sign_type=igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
        s = np.minimum(s, d)
    if opened:
        V, F = join_meshes(opened)
        sq, _, _ = igl.point_mesh_squared_distance(points, V, F)
        s = np.minimum(s, np.sqrt(np.maximum(sq, 0.0)) - half_thickness)
    return s


def _components(performer: Actor):
    """Connected components of the performer as (vertices, faces, closed), closed ones wound
    outwards."""
    v = performer.vertices
    f = performer.faces
    n, lab = connected_components(f, len(v))
    flab = lab[f[:, 0]]
    comps = []
    for k in range(n):
        fk = f[flab == k]
        if len(fk) == 0:
            continue
        used, inv = np.unique(fk, return_inverse=True)
        vk, fk = np.ascontiguousarray(v[used]), inv.reshape(-1, 3).astype(np.int64)
        closed = _is_closed(fk, len(vk))
        if closed and mesh_volume(vk, fk) < 0:
            fk = fk[:, ::-1].copy()
        comps.append((vk, fk, closed))
    return comps


def _scanner_views(lo: np.ndarray, hi: np.ndarray, n_ring: int, voxel: float) -> list[Camera]:
    """``n_ring`` views on a ring round the box [lo, hi], alternately at 10% and 110% of its
    height, and one from above, all aimed at its centre; pixel about ``VIEW_PIXEL * voxel`` at
    the centre."""
    centre = 0.5 * (lo + hi)
    size = hi - lo
    radius = max(2.5, 1.5 * 0.5 * float(np.hypot(size[0], size[1])))
    eyes, ups = [], []
    for k in range(n_ring):
        a = 2.0 * np.pi * k / n_ring
        z = lo[2] + (0.1 if k % 2 == 0 else 1.1) * size[2]
        eyes.append(np.array([centre[0] + radius * np.sin(a), centre[1] + radius * np.cos(a), z]))
        ups.append((0.0, 0.0, 1.0))
    eyes.append(np.array([centre[0], centre[1], hi[2] + radius]))
    ups.append((0.0, 1.0, 0.0))
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    cams = []
    for k, (eye, up) in enumerate(zip(eyes, ups)):
        fx = float(np.linalg.norm(centre - eye)) / (VIEW_PIXEL * voxel)
        c0 = Camera.look_at(f"scanner{k}", eye, centre, up, width=1, height=1, fx=fx, cx=0.0, cy=0.0)
        uv = c0.project(corners)
        lo_uv = np.floor(uv.min(0)) - 4
        hi_uv = np.ceil(uv.max(0)) + 4
        w, h = (hi_uv - lo_uv + 1).astype(int)
        cams.append(Camera.look_at(f"scanner{k}", eye, centre, up, width=int(w), height=int(h), fx=fx,
                                   cx=float(-lo_uv[0]), cy=float(-lo_uv[1])))
    return cams


def _seen(points: np.ndarray, cams: list[Camera], depths: list[np.ndarray], floor: float) -> np.ndarray:
    """(N,) bool: some view's ray reaches the point before the performer's surface (bilinear
    depth at its projection; where a neighbouring pixel is background the nearest pixel decides),
    or the point lies below the floor."""
    seen = points[:, 2] < floor
    for cam, dm in zip(cams, depths):
        todo = np.flatnonzero(~seen)
        if len(todo) == 0:
            break
        p = points[todo]
        xc = p @ cam.R.T + cam.t
        z = xc[:, 2]
        u = cam.K[0, 0] * xc[:, 0] / z + cam.K[0, 2]
        v = cam.K[1, 1] * xc[:, 1] / z + cam.K[1, 2]
        H, W = dm.shape
        inside = (z > 0) & (u >= 0) & (v >= 0) & (u <= W - 1) & (v <= H - 1)
        u0 = np.clip(np.floor(u).astype(np.int64), 0, W - 2)
        v0 = np.clip(np.floor(v).astype(np.int64), 0, H - 2)
        fu, fv = u - u0, v - v0
        d00, d01 = dm[v0, u0], dm[v0, u0 + 1]
        d10, d11 = dm[v0 + 1, u0], dm[v0 + 1, u0 + 1]
        quad = np.stack([d00, d01, d10, d11])
        with np.errstate(invalid="ignore"):
            bil = ((1 - fv) * ((1 - fu) * d00 + fu * d01) + fv * ((1 - fu) * d10 + fu * d11))
        near = dm[np.clip(np.rint(v).astype(np.int64), 0, H - 1), np.clip(np.rint(u).astype(np.int64), 0, W - 1)]
        d = np.where(np.isfinite(quad).all(0), bil, near)
        seen[todo[inside & (z < d - 1e-5)]] = True
    return seen


def _scan_field(performer: Actor, config: ScanConfig):
    """The signed field of steps 1-2 on the grid: (field (nx, ny, nz) float32, fill mask
    (nx, ny, nz) bool, grid, info dict)."""
    h = config.voxel
    t = SHELL_HALF_THICKNESS * h
    comps = _components(performer)
    V = performer.vertices
    pad = (BAND + 2) * h + t
    origin = np.floor((V.min(0) - pad) / h) * h
    shape = tuple(int(n) for n in np.ceil((V.max(0) + pad - origin) / h).astype(int) + 1)
    grid = _Grid(origin, h, shape)
    # band of exact distances round the sampled surface
    surf = np.zeros(shape, dtype=bool)
    pts = _surface_samples(V, performer.faces, 0.5 * h)
    idx = np.rint((pts - origin) / h).astype(np.int64)
    surf[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    band = ndimage.binary_dilation(surf, structure=np.ones((3, 3, 3), bool), iterations=BAND)
    bidx = np.argwhere(band)
    s = _union_distance(grid.points(bidx), comps, t)
    # flood fill from the outside
    positive = ~band
    positive[band] = s > 0
    lab, _ = ndimage.label(positive)
    border = np.unique(np.concatenate([lab[[0, -1]].ravel(), lab[:, [0, -1]].ravel(), lab[:, :, [0, -1]].ravel()]))
    outside = np.isin(lab, border[border > 0])
    del lab, positive
    # scanner visibility near the surface
    near = _dilate_coarse(surf, int(np.ceil(HOLE_RADIUS / h)))
    cand = np.argwhere(near & outside)
    lo, hi = V.min(0), V.max(0)
    cams = _scanner_views(lo, hi, config.hole_views, h)
    depths = [depth_map(c, V, performer.faces) for c in cams]
    seen = _seen(grid.points(cand), cams, depths, float(lo[2]) + 0.5 * h)
    unseen = np.zeros(shape, dtype=bool)
    unseen[tuple(cand[~seen].T)] = True
    # opening of the seen free space: gaps narrower than 2 GAP_RADIUS are not resolved
    free = outside & ~unseen
    d_obst = ndimage.distance_transform_edt(free, sampling=h) - 0.5 * h  # to the solid or an unseen point
    d_obst[tuple(bidx.T)] = np.minimum(d_obst[tuple(bidx.T)], s)  # exact near the surface
    core = free & (d_obst > GAP_RADIUS)
    del d_obst
    opened = ndimage.distance_transform_edt(~core, sampling=h) <= GAP_RADIUS + h
    fill = outside & ~opened
    # the field
    far = np.float32((BAND + 1) * h)
    field = np.where(outside, far, -far).astype(np.float32)
    sb = np.where(outside[tuple(bidx.T)], s, -np.abs(s))
    field[tuple(bidx.T)] = sb.astype(np.float32)
    cav = band & ~outside
    cav_s = np.zeros(shape, dtype=bool)
    cav_s[tuple(bidx[s > 0].T)] = True
    fill |= cav & cav_s  # cavities in the band
    field[fill] = -np.abs(field[fill])
    info = {"n_band": int(len(bidx)), "n_candidates": int(len(cand)), "n_unseen": int(unseen.sum()), "n_filled": int(fill.sum()),
            "n_views": len(cams)}
    return field, fill, grid, info


def _dilate_coarse(mask: np.ndarray, radius: int, factor: int = 4) -> np.ndarray:
    """Boolean dilation of ``mask`` by at least ``radius`` voxels (Chebyshev), done on a grid
    ``factor`` times coarser (a superset of the exact dilation)."""
    nx, ny, nz = mask.shape
    px, py, pz = (-nx) % factor, (-ny) % factor, (-nz) % factor
    m = np.pad(mask, ((0, px), (0, py), (0, pz)))
    c = m.reshape(m.shape[0] // factor, factor, m.shape[1] // factor, factor, m.shape[2] // factor, factor).any((1, 3, 5))
    c = ndimage.binary_dilation(c, structure=np.ones((3, 3, 3), bool), iterations=int(np.ceil(radius / factor)))
    up = np.repeat(np.repeat(np.repeat(c, factor, 0), factor, 1), factor, 2)
    return up[:nx, :ny, :nz]


# ----------------------------------------------------------------------------- the surface


def _level_set(field: np.ndarray, grid: _Grid, name: str) -> tuple[np.ndarray, np.ndarray, int]:
    """The zero level set of the field (marching cubes), wound outwards, its largest component;
    also the number of components dropped. Raises :class:`ScanError` when the dropped ones hold
    more than ``MAX_DROPPED`` of the faces (a garment or body part the scan would lose)."""
    from skimage.measure import marching_cubes

    from mhhi.synth.actors.remesh import clean

    v, f, _, _ = marching_cubes(field, 0.0, spacing=(grid.voxel,) * 3, allow_degenerate=False)
    v = v.astype(np.float64) + grid.origin
    f = f.astype(np.int64)
    if mesh_volume(v, f) < 0:
        f = f[:, ::-1].copy()
    n, lab = connected_components(f, len(v))
    if n == 1:
        return v, f, 0
    flab = lab[f[:, 0]]
    sizes = np.bincount(flab, minlength=n)
    big = int(np.argmax(sizes))
    lost = 1.0 - sizes[big] / len(f)
    if lost > MAX_DROPPED:
        raise ScanError(f"scan_actor: the scan of performer {name!r} falls apart into {int((sizes > 0).sum())} pieces "
                        f"({100 * lost:.1f}% of the surface off the largest one): a component farther than the gap "
                        "the scanner fills from everything else (a floating garment?)")
    v, f = clean(v, f[flab == big])
    return v, f, int((sizes > 0).sum()) - 1


def _decimate(v: np.ndarray, f: np.ndarray, config: ScanConfig, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Decimation to the face budget, sliver repair and the gates (step 5): quadric edge
    collapse by ``fast_simplification`` to ``PRE_DECIMATE`` times the budget (skipped when that
    pinches a handle into non-manifold edges), then libigl's ``qslim`` (edge collapses under the
    link condition, so the manifold and its genus are kept)."""
    import fast_simplification
    import igl

    from mhhi.synth.actors.body_mesh import AGGRESSIVENESS, mesh_gates
    from mhhi.synth.actors.remesh import clean, repair_slivers

    for factor in (PRE_DECIMATE, 2 * PRE_DECIMATE, 4 * PRE_DECIMATE):
        pre = factor * config.target_faces
        if len(f) <= pre:
            break
        v1, f1 = clean(*fast_simplification.simplify(v, f, 1.0 - pre / len(f), agg=AGGRESSIVENESS))
        closed = mesh_gates(v1, f1)
        if "watertight" not in closed and "winding" not in closed:
            v, f = v1, f1
            break
        # else: quadric collapse pinched a small handle (non-manifold edges): a milder one, then qslim
    fail: dict[str, str] = {}
    for attempt in range(DECIMATE_ATTEMPTS):  # a sliver left over: retry 3% fewer faces
        target = int(round(config.target_faces * (1.0 - 0.03 * attempt)))
        vd, fd = v, f
        if len(fd) > target:
            vd, fd, _, _ = igl.qslim(np.asfortranarray(vd), np.asfortranarray(fd.astype(np.int32)), target)
            if len(fd) == 0:  # qslim gave up (it returns empty arrays)
                fail = {"qslim": f"libigl qslim returned no mesh for {len(f)} faces -> {target}"}
                continue
            vd, fd = clean(np.ascontiguousarray(vd), np.ascontiguousarray(fd))
        vd, fd = repair_slivers(vd, fd, 0.05 * config.voxel)
        fail = mesh_gates(vd, fd)
        fail.pop("face_count", None)
        fail.pop("euler", None)  # a closed scan may have handles (a garment touching the body)
        if not fail:
            return vd, fd
    raise ScanError(f"scan_actor: the scan of performer {name!r} is not one closed manifold after decimation "
                    f"({'; '.join(f'{k}: {r}' for k, r in fail.items())}); config={dataclasses.asdict(config)}")


def _trilinear(grid_values: np.ndarray, grid: _Grid, points: np.ndarray) -> np.ndarray:
    """Trilinear interpolation of grid values at ``points (N, 3)`` (clamped at the border)."""
    return ndimage.map_coordinates(grid_values, ((points - grid.origin) / grid.voxel).T, order=1, mode="nearest")


def _membrane(vertices: np.ndarray, faces: np.ndarray, unseen: np.ndarray) -> np.ndarray:
    """Harmonic interpolation of the unseen vertices from the seen ones (step 4)."""
    U = np.flatnonzero(unseen)
    if len(U) == 0:
        return vertices
    S = np.flatnonzero(~unseen)
    A = _adjacency(faces, len(vertices))
    deg = np.asarray(A.sum(1)).ravel()
    eps = 1e-6
    M = (sp.diags(deg[U] + eps) - A[U][:, U]).tocsc()
    rhs = A[U][:, S] @ vertices[S] + eps * vertices[U]
    out = vertices.copy()
    out[U] = np.column_stack([spsolve(M, rhs[:, k]) for k in range(3)])
    return out


def _taubin(vertices: np.ndarray, faces: np.ndarray, iterations: int) -> np.ndarray:
    """Taubin λ|μ smoothing with the uniform Laplacian (step 5)."""
    if iterations == 0:
        return vertices
    A = _adjacency(faces, len(vertices))
    P = sp.diags(1.0 / np.asarray(A.sum(1)).ravel()) @ A  # mean of the neighbours
    x = vertices.copy()
    for _ in range(iterations):
        x = x + TAUBIN_LAMBDA * (P @ x - x)
        x = x + TAUBIN_MU * (P @ x - x)
    return x


def smooth_noise(points: np.ndarray, rng: np.random.Generator, sigma: float, length: float,
                 n_features: int = NOISE_FEATURES) -> np.ndarray:
    """A sample of a zero-mean Gaussian field of standard deviation ``sigma`` and covariance
    ``sigma^2 exp(-|x - y|^2 / (2 length^2))`` at ``points (N, 3)`` (metres) -> (N,), by random
    Fourier features ``sigma sqrt(2/K) Σ_k cos(ω_k · x + b_k)``, ``ω_k ~ N(0, length^-2 I)``,
    ``b_k ~ U[0, 2π)`` (the draws come from ``rng``)."""
    omega = rng.normal(0.0, 1.0 / length, size=(n_features, 3))
    phase = rng.uniform(0.0, 2.0 * np.pi, size=n_features)
    return sigma * np.sqrt(2.0 / n_features) * np.cos(np.asarray(points) @ omega.T + phase).sum(1)


# ----------------------------------------------------------------------------- texture


def _barycentric(p, a, b, c):
    """(N, 3) barycentric weights of points ``p`` in triangles (a, b, c), each (N, 3)."""
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = np.maximum(d00 * d11 - d01 * d01, 1e-30)
    wb = (d11 * d20 - d01 * d21) / den
    wc = (d00 * d21 - d01 * d20) / den
    return np.stack([1.0 - wb - wc, wb, wc], 1)


def _sample_bilinear(img: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples (N, C) of ``img (H, W, C)`` at ``uv (N, 2)`` (uv (0, 0) the top-left
    corner of the image, texel centres at (x + 0.5) / W, clamped at the borders)."""
    H, W = img.shape[:2]
    x = np.clip(uv[:, 0] * W - 0.5, 0, W - 1)
    y = np.clip(uv[:, 1] * H - 0.5, 0, H - 1)
    x0 = np.minimum(np.floor(x).astype(np.int64), W - 2 if W > 1 else 0)
    y0 = np.minimum(np.floor(y).astype(np.int64), H - 2 if H > 1 else 0)
    x1, y1 = np.minimum(x0 + 1, W - 1), np.minimum(y0 + 1, H - 1)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    im = img.astype(np.float64)
    return ((1 - fy) * ((1 - fx) * im[y0, x0] + fx * im[y0, x1]) + fy * ((1 - fx) * im[y1, x0] + fx * im[y1, x1]))


def transfer_texture(vertices: np.ndarray, faces: np.ndarray, uv: np.ndarray, performer: Actor,
                     size: int) -> np.ndarray:
    """A (size, size, 3) uint8 atlas for the mesh ``(vertices, faces)`` with corner UVs ``uv
    (F, 3, 2)``: each covered texel takes the colour of the nearest performer surface point
    (module docstring, step 6); the rest copy their nearest covered texel."""
    import igl

    # texel (row y, column x) centre ((x + 0.5) / size, (y + 0.5) / size) -> covering face, weights
    face_id, bary = rasterize_2d(np.asarray(uv, dtype=np.float64) * size - 0.5, size, size)
    cov = face_id >= 0
    fid, w = face_id[cov], bary[cov]
    p = np.einsum("nk,nki->ni", w, vertices[faces[fid]])
    _, pf, cp = igl.point_mesh_squared_distance(p, performer.vertices, performer.faces)
    tri = performer.vertices[performer.faces[pf]]
    b = np.clip(_barycentric(cp, tri[:, 0], tri[:, 1], tri[:, 2]), 0.0, 1.0)
    b /= b.sum(1, keepdims=True)
    puv = np.einsum("nk,nki->ni", b, performer.uv[pf])
    out = np.zeros((size, size, 3), dtype=np.uint8)
    out[cov] = np.clip(np.rint(_sample_bilinear(performer.texture, puv)), 0, 255).astype(np.uint8)
    if not cov.all() and cov.any():
        _, (iy, ix) = ndimage.distance_transform_edt(~cov, return_indices=True)
        out = out[iy, ix]
    return out


# ----------------------------------------------------------------------------- the scan


def _check_performer(performer) -> None:
    if not isinstance(performer, Actor):
        raise ScanError(f"scan_actor: performer must be an mhhi.actor.Actor, got {type(performer).__name__}")
    v = performer.vertices
    if len(performer.faces) == 0 or not np.all(np.isfinite(v)):
        raise ScanError(f"scan_actor: performer {performer.name!r} has no faces or non-finite vertices")
    ext = v.max(0) - v.min(0)
    if not (0.3 <= ext.max() <= 4.0):
        raise ScanError(f"scan_actor: performer {performer.name!r} spans {ext.max():.3g} m; expected a person "
                        "in metres (0.3 .. 4 m)")


def scan_actor(performer: Actor, seed: int, config: ScanConfig = ScanConfig()) -> Actor:
    """The rigged, textured scan of ``performer`` that a tracker is given (module docstring).

    Parameters
    ----------
    performer : the rendered person at its rest pose (T-pose, soles on z = 0), possibly with
        open garment shells as extra connected components; ``uv``/``texture`` may be None.
    seed : seeds the scanner noise (``np.random.SeedSequence(seed)``).
    config : :class:`ScanConfig`.

    Returns
    -------
    A new :class:`mhhi.actor.Actor` with the performer's ``name``, ``skeleton`` and
    ``clothing``: one closed two-manifold rest mesh (metres), bone-heat weights (at most 4 per
    vertex), atlas UVs, a transferred texture (None if the performer has no texture or UVs), the
    38 marker sites, ``skinning="dqs"`` and ``meta`` = {"source": "mhhi.scan", "seed",
    "config", "performer_vertices", "hole_vertices" (scan vertices next to a filled hole),
    "euler_characteristic", "dropped_components" (tiny level-set pieces left out)}.
    """
    from mhhi.synth.actors.bone_heat import skinning_weights
    from mhhi.synth.actors.uv import cylindrical_uv, part_frames

    _check_performer(performer)
    if not isinstance(config, ScanConfig):
        raise ScanError(f"scan_actor: config must be a ScanConfig, got {type(config).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ScanError(f"scan_actor: seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))

    field, fill, grid, _ = _scan_field(performer, config)
    v, f, dropped = _level_set(field, grid, performer.name)
    fillf = fill.astype(np.float32)
    del field, fill
    v = _membrane(v, f, _trilinear(fillf, grid, v) > 1e-3)
    v = _taubin(v, f, config.smooth_iterations)
    v, f = _decimate(v, f, config, performer.name)
    unseen = _trilinear(fillf, grid, v) > 1e-3
    del fillf
    if config.noise_mm > 0:
        n = vertex_normals(v, f)
        v = v + smooth_noise(v, rng, config.noise_mm * 1e-3, config.noise_length)[:, None] * n

    skeleton = performer.skeleton
    w = skinning_weights(v, f, skeleton, max_influences=4)
    parts = np.asarray(JOINT_PART, dtype=np.int64)[w.argmax(1)]
    uv, _ = cylindrical_uv(v, f, parts, part_frames(skeleton, v, parts))
    texture = None
    if performer.texture is not None and performer.uv is not None:
        texture = transfer_texture(v, f, uv, performer, int(performer.texture.shape[1]))
    markers = place_markers(v, f, skeleton)
    n_edges = len(np.unique(np.sort(_edges(f), axis=1), axis=0))
    meta = {
        "source": SOURCE,
        "seed": int(seed),
        "config": {k: (int(x) if isinstance(x, (int, np.integer)) else float(x))
                   for k, x in dataclasses.asdict(config).items()},
        "performer_vertices": int(performer.n_vertices),
        "hole_vertices": int(unseen.sum()),
        "euler_characteristic": int(len(v) - n_edges + len(f)),
        "dropped_components": dropped,
    }
    return Actor(performer.name, skeleton, v, f, w, uv=uv, texture=texture, clothing=performer.clothing,
                 markers=markers, skinning="dqs", meta=meta)


__all__ = ["ScanConfig", "ScanError", "scan_actor", "smooth_noise", "transfer_texture"]
