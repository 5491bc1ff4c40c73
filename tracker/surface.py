"""Surface estimation after the pose (Liu et al. 2011, end of section 5, following Gall et al. [16]):
the skinned mesh is deformed towards the person's labelled silhouette contours by a Laplacian
(detail-preserving) deformation, which captures non-articulated deformations (clothing, wrong
body shape) while keeping the mesh's details.

Per frame and person (:func:`refine_surface`):

1. skin the mesh with the pose (``V``, world metres) and compute area-weighted vertex normals;
2. per view, rasterise the person's mesh alone (:func:`mhhi.raster.depth_crop`, the cameras'
   resolution) and take its silhouette *boundary pixels* (foreground pixels with a background
   8-neighbour, the same discretisation as :func:`mhhi.tracker.contour.boundary_masks`);
3. rim vertices of a view: in the image, visible (camera depth within ``visible_tol_m`` of the
   z-buffer minimum in a 3x3 window), the normal nearly perpendicular to the viewing ray
   (``|n . d| < rim_cos``) and projecting within ``rim_px`` pixels of a model boundary pixel;
4. match: ``c_m`` = the model boundary pixel nearest to the vertex's projection ``p``, ``c_t`` =
   the contour pixel (the input ``contours[v]``) nearest to ``c_m``; pairs farther apart than
   ``max_match_px`` are dropped (e.g. where the person is occluded and has no contour). With
   the other persons' meshes given (``occluders``), a pair is also dropped when another person
   is nearer than the vertex within ``occlusion_px`` of ``p`` or of ``c_t``: there the outline
   is the other person's, and pulling this person's rim towards it dents the surface
   (docs/experiments.md, "The surface step at the realism levels"). The 2D
   offset ``o = c_t - c_m`` compares pixels of the same discretisation (a contour of the exact
   mesh gives ``o = 0``); with ``normal_only`` it is projected on the vertex's projected normal
   (tangential offsets along a contour carry no information), then shrunk by ``deadzone_px``
   (soft threshold against pixel noise);
5. 3D target: the pixel ``p + o`` back-projected at the vertex's camera depth, i.e. the vertex
   moves within the plane perpendicular to the optical axis through it (close to the plane
   perpendicular to its viewing ray); displacements are clipped to ``max_offset_mm``. A vertex
   that is a rim vertex in several views gets one constraint per view (least squares);
6. solve for the displacement ``D = V' - V``::

       min ||L D||^2 + w_contour sum_{rim} ||D_i - (t_i - V_i)||^2 + w_anchor sum_all ||D_i||^2

   i.e. ``||L V' - L V||^2`` (the Laplacian coordinates of the skinned mesh are preserved) with
   soft positional constraints and a weak anchor of every vertex at its skinned position.
   ``L`` is the row-normalised Laplacian (``L_ii = 1``, ``L_ij = -w_ij / sum_j w_ij``) of the
   *skinned* mesh with cotangent weights (clamped at 0; ``laplacian="uniform"``: w_ij = 1),
   dimensionless, so the weights do not depend on the mesh's scale. The normal equations
   ``(L^T L + W) D = W (T - V)`` (W diagonal) are sparse symmetric positive definite and their
   diagonal changes with the rim set, so they are factorised per solve with
   ``scipy.sparse.linalg.splu`` (one factorisation, three right-hand sides; ~0.1 s for 4.4k
   vertices). ``n_iterations > 1`` re-detects rims on the deformed mesh and solves again
   (constraints accumulate against the same skinned ``V``);
7. no folds (:func:`unfold`): rim constraints from different views on the two sides of a thin
   part (a hand, a forearm, a foot) can pull its surface through itself, turning triangles
   over; such a fold is not a deformation of the body, and it breaks inside/outside tests such
   as the interpenetration metric. The displacement of every vertex of a turned-over triangle
   (whose normal points against the skinned one's, ``n' . n <= 0``) and of its one-ring is
   halved, repeatedly (8 times at most), and what is still turned over after that is reset to
   the skinned surface.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree

from mhhi.geometry import face_normals, join_meshes, vertex_normals

from .contour_matching import _window_min_at, boundary_pixels
from .windows import DepthWindow


@dataclass
class SurfaceConfig:
    w_contour: float = 1.0
    w_anchor: float = 1e-3
    laplacian: str = "cotangent"
    max_offset_mm: float = 40.0
    max_match_px: float = 10.0
    deadzone_px: float = 0.5
    normal_only: bool = True
    rim_cos: float = 0.35
    rim_px: float = 1.5
    visible_tol_m: float = 0.02
    n_iterations: int = 2
    occlusion_px: int = 2


# ----------------------------------------------------------------------------- geometry

def laplacian(vertices: np.ndarray, faces: np.ndarray, kind: str = "cotangent") -> sp.csr_matrix:
    """Row-normalised mesh Laplacian ``(V, V)``: ``L_ii = 1``, ``L_ij = -w_ij / sum_k w_ik`` with
    cotangent weights ``(cot a + cot b) / 2`` clamped at a small positive value, or ``w_ij = 1``
    (``kind="uniform"``)."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    n = len(v)
    I, J, W = [], [], []
    for k in range(3):
        a, b, c = f[:, k], f[:, (k + 1) % 3], f[:, (k + 2) % 3]
        if kind == "cotangent":
            u, w = v[b] - v[a], v[c] - v[a]  # angle at a, opposite edge (b, c)
            cot = np.einsum("ij,ij->i", u, w) / np.maximum(np.linalg.norm(np.cross(u, w), axis=1), 1e-12)
            wt = 0.5 * cot
        elif kind == "uniform":
            wt = np.ones(len(f))
        else:
            raise ValueError("kind must be 'cotangent' or 'uniform'")
        I += [b, c]
        J += [c, b]
        W += [wt, wt]
    A = sp.coo_matrix((np.concatenate(W), (np.concatenate(I), np.concatenate(J))), shape=(n, n)).tocsr()
    if kind == "uniform":
        A.data[:] = 1.0  # duplicates summed: an edge shared by two faces counts once
    else:
        A.data = np.maximum(A.data, 1e-3 * max(np.median(np.abs(A.data)), 1e-12))
    deg = np.asarray(A.sum(1)).ravel()
    Dinv = sp.diags(1.0 / np.maximum(deg, 1e-12))
    return (sp.eye(n) - Dinv @ A).tocsr()


def _window_min(depth: np.ndarray) -> np.ndarray:
    d = np.where(np.isfinite(depth), depth, 1e9).astype(np.float32)
    return cv2.erode(d, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE)


def rim_targets(camera, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, contour: np.ndarray,
                config: SurfaceConfig, occluder_depth: np.ndarray | None = None,
                depth: DepthWindow | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rim vertices of one view and their 3D targets: ``ids (M,)``, ``targets (M, 3)``
    (module docstring, steps 2-5). ``occluder_depth (H, W)`` (or a
    :class:`mhhi.tracker.windows.DepthWindow`): the camera depth of the other persons (inf
    where none); a rim vertex, or its matched contour pixel, within ``occlusion_px`` of a pixel
    where another person is nearer than the vertex is dropped (step 4). ``depth``: the mesh's
    own :class:`~mhhi.tracker.windows.DepthWindow` in this view if computed already."""
    cfg = config
    empty = (np.zeros(0, np.int64), np.zeros((0, 3)))
    contour = np.asarray(contour, np.float64).reshape(-1, 2)
    if len(contour) == 0:
        return empty
    uv = camera.project(vertices)  # once for the z-buffer and the rim test
    z = camera.depth(vertices)
    dw = DepthWindow.of_projected(uv, z, faces, camera.height, camera.width) if depth is None else depth
    depth, x0, y0 = dw.crop, dw.x0, dw.y0
    bnd = boundary_pixels(np.isfinite(depth)) + [x0, y0]
    if len(bnd) == 0:
        return empty
    h, w = depth.shape
    ui, vi = np.rint(uv[:, 0]).astype(np.int64) - x0, np.rint(uv[:, 1]).astype(np.int64) - y0
    inside = (z > 0) & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
    zmin = _window_min(depth)  # the 3x3 minimum; the crop's edges replicate, as the map is inf beyond them
    vis = np.zeros(len(vertices), bool)
    vis[inside] = z[inside] <= zmin[vi[inside], ui[inside]] + cfg.visible_tol_m
    ray = vertices - camera.center
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    grazing = np.abs(np.einsum("ij,ij->i", ray, normals)) < cfg.rim_cos
    cand = np.nonzero(vis & grazing)[0]
    if len(cand) == 0:
        return empty
    dm, im = cKDTree(bnd).query(uv[cand])
    ok = dm <= cfg.rim_px
    cand, cm = cand[ok], bnd[im[ok]]
    dt, it = cKDTree(contour).query(cm)
    ok = dt <= cfg.max_match_px
    cand, cm, ct = cand[ok], cm[ok], contour[it[ok]]
    if occluder_depth is not None and cfg.occlusion_px > 0 and len(cand):
        r = int(cfg.occlusion_px)
        ok = ~((_window_min_at(occluder_depth, uv[cand], r) < z[cand]) | (_window_min_at(occluder_depth, ct, r) < z[cand]))
        cand, cm, ct = cand[ok], cm[ok], ct[ok]
    if len(cand) == 0:
        return empty
    off = ct - cm
    if cfg.normal_only:
        # projected normal: image motion of the vertex moved along its normal
        eps = 1e-3
        n2 = camera.project(vertices[cand] + eps * normals[cand]) - uv[cand]
        n2 /= np.maximum(np.linalg.norm(n2, axis=1, keepdims=True), 1e-12)
        s = np.einsum("ij,ij->i", off, n2)
        s = np.sign(s) * np.maximum(np.abs(s) - cfg.deadzone_px, 0.0)
        off = s[:, None] * n2
    else:
        L = np.linalg.norm(off, axis=1, keepdims=True)
        off = off * (np.maximum(L - cfg.deadzone_px, 0.0) / np.maximum(L, 1e-12))
    tgt = camera.unproject(uv[cand] + off, z[cand])
    d = tgt - vertices[cand]
    dn = np.linalg.norm(d, axis=1, keepdims=True)
    lim = cfg.max_offset_mm * 1e-3
    d = d * np.minimum(1.0, lim / np.maximum(dn, 1e-12))
    return cand, vertices[cand] + d


def laplacian_solve(L: sp.csr_matrix, V: np.ndarray, ids: np.ndarray, targets: np.ndarray, w_contour: float,
                    w_anchor: float, LtL: sp.csr_matrix | None = None) -> np.ndarray:
    """``V'`` minimising ``||L (V' - V)||^2 + w_contour sum ||V'_i - t_i||^2 + w_anchor ||V' - V||^2``
    (one constraint per row of ``ids``/``targets``; repeated ids add up). ``LtL``: ``L.T @ L``
    if computed already (the solves of one surface share it)."""
    n = len(V)
    w = np.full(n, float(w_anchor))
    rhs = np.zeros((n, 3))
    if len(ids):
        np.add.at(w, ids, w_contour)
        np.add.at(rhs, ids, w_contour * (targets - V[ids]))
    A = ((L.T @ L if LtL is None else LtL) + sp.diags(w)).tocsc()
    # A is symmetric positive definite: a symmetric fill-reducing ordering and no pivoting
    # (1.5x faster than the default COLAMD on a 7460-vertex body, same solution to 1e-12)
    D = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}).solve(rhs)
    return V + D


def unfold(skinned: np.ndarray, refined: np.ndarray, faces: np.ndarray, rounds: int = 8) -> tuple[np.ndarray, int]:
    """``refined`` (V, 3) with its folds undone (step 7 of the module doc) and the number of
    vertices whose displacement was reduced. A triangle is turned over when its normal and the
    skinned triangle's have a non-positive dot product."""
    F = np.asarray(faces)
    S = np.asarray(skinned, np.float64)
    n0 = face_normals(S, F, normalize=False)
    ok0 = np.einsum("ij,ij->i", n0, n0) > 0  # degenerate skinned triangles have no orientation
    D = np.asarray(refined, np.float64) - S
    touched = np.zeros(len(S), bool)
    for r in range(rounds + 1):
        bad = ok0 & (np.einsum("ij,ij->i", face_normals(S + D, F, normalize=False), n0) <= 0)
        if not bad.any():
            break
        ring = np.zeros(len(S), bool)
        ring[F[bad].ravel()] = True
        ring[F[ring[F].any(axis=1)].ravel()] = True  # and the one-ring of those vertices
        touched |= ring
        D[ring] *= 0.5 if r < rounds else 0.0
    return S + D, int(touched.sum())


def refine_surface(actor, pose: np.ndarray, cameras, contours, config: SurfaceConfig | None = None,
                   *, vertices: np.ndarray | None = None, info: dict | None = None,
                   occluders: list | None = None, occluder_depths: list | None = None,
                   depths: list | None = None) -> np.ndarray:
    """Refined vertices ``(V, 3)`` of ``actor`` in ``pose`` (or of given skinned ``vertices``).

    contours: per view ``(N, 2)`` pixel coordinates (u, v) of this person's contour at the
    cameras' resolution (:func:`mhhi.tracker.contour.contour_pixels`, ``order="xy"``); an empty array
    for a view without contour. ``info`` (a dict) receives ``n_rim`` per iteration and
    ``n_unfolded``, the vertices whose displacement :func:`unfold` reduced. ``occluders``: the
    other persons' meshes ``[(vertices (V', 3), faces (F', 3)), ...]``, whose projections hide
    this person's outline (:func:`rim_targets`); ``occluder_depths``: instead, their depth per
    view (full maps or :class:`mhhi.tracker.windows.DepthWindow`). ``depths``: per view the
    :class:`~mhhi.tracker.windows.DepthWindow` of ``vertices`` if computed already (the first
    pass's z-buffers)."""
    cfg = config or SurfaceConfig()
    occ_depth = [None] * len(cameras)
    if cfg.occlusion_px > 0 and occluder_depths is not None:
        occ_depth = list(occluder_depths)
    elif occluders and cfg.occlusion_px > 0:  # the same for every iteration: once per view
        ov, of = join_meshes(occluders)
        occ_depth = [DepthWindow.of_mesh(cam, ov, of) for cam in cameras]
    V = np.asarray(actor.skin(np.asarray(pose, np.float64)) if vertices is None else vertices, np.float64)
    faces = actor.faces
    L = laplacian(V, faces, cfg.laplacian)
    LtL = L.T @ L
    cur = V
    ids_all, tg_all = [], []
    n_rim = []
    for it in range(max(1, cfg.n_iterations)):
        normals = vertex_normals(cur, faces)
        ids_it, tg_it = [], []
        own = depths if (it == 0 and depths is not None and vertices is not None) else [None] * len(cameras)
        for cam, cont, occ, dw in zip(cameras, contours, occ_depth, own):
            ids, tg = rim_targets(cam, cur, faces, normals, cont, cfg, occ, dw)
            ids_it.append(ids)
            tg_it.append(tg)
        ids = np.concatenate(ids_it) if ids_it else np.zeros(0, np.int64)
        tg = np.concatenate(tg_it) if tg_it else np.zeros((0, 3))
        n_rim.append(len(ids))
        # a vertex re-detected in a later pass replaces its earlier constraints
        if ids_all:
            keep = ~np.isin(ids_all[-1], ids)
            ids_all, tg_all = [np.concatenate([ids_all[-1][keep], ids])], [np.concatenate([tg_all[-1][keep], tg])]
        else:
            ids_all, tg_all = [ids], [tg]
        cur = laplacian_solve(L, V, ids_all[0], tg_all[0], cfg.w_contour, cfg.w_anchor, LtL)
    cur, n_unfolded = unfold(V, cur, faces)
    if info is not None:
        info["n_rim"] = n_rim
        info["n_unfolded"] = n_unfolded
    return cur
