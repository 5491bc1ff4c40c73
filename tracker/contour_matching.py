"""Silhouette-contour correspondences for the local pose fit (Liu et al. 2011, section 5, after
Gall et al. CVPR 2009 [16]), for *one* person at a time.

The rim vertices of the person's posed mesh (:func:`rim_vertices`) are projected into a view and
each is paired with the nearest contour pixel *of the same person* (:func:`contour_matches`;
the contour pixels come from :func:`mhhi.tracker.contour.label_contours` /
:func:`mhhi.tracker.contour.contour_pixels`). Pairs farther than ``max_dist_px`` or whose 2D
normals disagree are dropped. The texture (SIFT) correspondences are in
:mod:`mhhi.tracker.sift_matching`.

Conventions: pixels are ``(u, v)`` = (column, row) as :meth:`mhhi.camera.Camera.project` returns
them, integer coordinates at pixel centres; depth maps are camera z in metres with ``inf`` where
nothing projects (the ``depth`` of :func:`mhhi.raster.rasterize`).
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial import cKDTree

from mhhi.geometry import vertex_normals
from mhhi.raster import depth_crop

from .windows import mask_box, window_min_at

__all__ = ["mask_boundary", "boundary_pixels", "rim_vertices", "contour_normals_from_mask", "contour_normals_pca",
           "projected_normals", "contour_matches"]

# ----------------------------------------------------------------------------- helpers


def _window_min_at(depth, uv: np.ndarray, radius: int = 1) -> np.ndarray:
    """Minimum of ``depth`` (inf = empty; a full map or a :class:`mhhi.tracker.windows.DepthWindow`)
    over the (2 r + 1)^2 window around the nearest pixel of each ``uv (N, 2)`` (inf outside the
    image); only the N windows are read (:func:`mhhi.tracker.windows.window_min_at`)."""
    return window_min_at(depth, uv, radius)


def mask_boundary(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of ``mask`` with an 8-neighbour outside it (outside the image counts
    as outside the mask)."""
    m = np.asarray(mask, bool)
    pad = np.pad(m, 1, constant_values=False).astype(np.uint8)
    er = cv2.erode(pad, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0)[1:-1, 1:-1]
    return m & (er == 0)


def boundary_pixels(mask: np.ndarray) -> np.ndarray:
    """(N, 2) pixel coordinates (u, v), row by row, of the pixels of :func:`mask_boundary`;
    computed in the mask's bounding box (exactly the same pixels, a fraction of the time
    for a person in a 1296x972 view)."""
    m = np.asarray(mask, bool)
    rows, cols = np.flatnonzero(m.any(1)), np.flatnonzero(m.any(0))
    if len(rows) == 0:
        return np.zeros((0, 2))
    y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    ys, xs = np.nonzero(mask_boundary(m[y0:y1, x0:x1]))
    return np.stack([xs + x0, ys + y0], 1).astype(np.float64)


# ----------------------------------------------------------------------------- rim vertices


def rim_vertices(
    camera,
    vertices: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray | None = None,
    depth: np.ndarray | None = None,
    *,
    occluder_depth: np.ndarray | None = None,
    rim_px: float = 1.5,
    max_cos: float = 0.5,
    depth_tol: float = 0.03,
    occluder_tol: float = 0.02,
    occluder_radius: int = 2,
    depth_origin: tuple[int, int] = (0, 0),
    uv: np.ndarray | None = None,
    z: np.ndarray | None = None,
) -> np.ndarray:
    """Ids of the vertices of one person's posed mesh that lie on its projected silhouette
    contour in ``camera`` (sorted int array).

    Rule: a vertex is a rim vertex when all of

    1. it is in front of the camera and projects inside the image;
    2. it lies on the *boundary of the person's projected mask*: its projection is within
       ``rim_px`` pixels of a boundary pixel (a mask pixel with a non-mask 8-neighbour) of the
       mask ``isfinite(depth)``; interior occluding contours (an arm in front of the torso) are
       therefore not rim vertices, since the image contour only has the outer silhouette;
    3. it is visible in the person's own z-buffer ``depth`` (H, W): its camera depth is at most
       ``depth_tol`` metres behind the minimum z-buffer depth in the 3x3 window around its
       pixel (the window because a silhouette vertex sits on the mask edge, where its own pixel
       may be background or grazing);
    4. its normal is nearly perpendicular to the viewing ray: ``|n . ray| <= max_cos`` (a loose
       guard against front-facing vertices that are close to the boundary at low resolution);
    5. optionally, it is not hidden behind the *other* person: if ``occluder_depth`` (H, W) is
       given, the vertex is dropped when the other person's depth anywhere in the
       ``(2 occluder_radius + 1)^2`` window is more than ``occluder_tol`` in front of it (the
       margin also drops vertices just beside an overlap, whose contour went to the front person) (at such overlaps the labelled contour belongs
       to the front person, see :mod:`mhhi.tracker.contour`).

    ``normals`` (V, 3) defaults to :func:`mhhi.geometry.vertex_normals`; ``depth`` defaults to a
    fresh :func:`mhhi.raster.depth_crop` of the mesh. ``depth`` may be a window of the image's
    map whose top-left pixel is ``depth_origin`` (x0, y0) (the map being inf outside it, as
    :func:`mhhi.raster.depth_crop` returns it): the result is the same as with the whole map.
    ``occluder_depth`` may be a :class:`mhhi.tracker.windows.DepthWindow`; ``uv``, ``z``:
    ``camera.project(vertices)`` and ``camera.depth(vertices)`` if computed already.
    """
    V = np.asarray(vertices, np.float64)
    if depth is None:
        depth, x0, y0 = depth_crop(camera, V, faces)
        org = np.array([x0, y0], np.float64)
    else:
        org = np.asarray(depth_origin, np.float64).reshape(2)
    depth = np.asarray(depth)
    mask = np.isfinite(depth)
    z = camera.depth(V) if z is None else z
    uv = camera.project(V) if uv is None else uv
    H, W = camera.height, camera.width
    cand = (z > 1e-6) & np.isfinite(uv).all(1)
    cand &= (uv[:, 0] > -rim_px) & (uv[:, 0] < W - 1 + rim_px) & (uv[:, 1] > -rim_px) & (uv[:, 1] < H - 1 + rim_px)
    if max_cos < 1.0:
        n = vertex_normals(V, faces) if normals is None else np.asarray(normals, np.float64)
        ray = V - camera.center
        ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-12)
        cand &= np.abs(np.einsum("ij,ij->i", n, ray)) <= max_cos
    ids = np.nonzero(cand)[0]
    if len(ids) == 0:
        return ids
    # 3. own visibility (outside the window the map is inf, as _window_min_at reads outside it)
    zmin = _window_min_at(depth, uv[ids] - org, 1)
    ids = ids[z[ids] <= zmin + depth_tol]
    # 5. other person in front
    if occluder_depth is not None and len(ids):
        omin = _window_min_at(occluder_depth, uv[ids], occluder_radius)
        ids = ids[~(omin < z[ids] - occluder_tol)]
    # 2. on the boundary of the projected mask (outside the window is outside the mask)
    bnd = boundary_pixels(mask) + org
    if len(bnd) == 0 or len(ids) == 0:
        return ids[:0]
    d, _ = cKDTree(bnd).query(uv[ids], distance_upper_bound=rim_px + 1e-9)
    return ids[d <= rim_px]


# ----------------------------------------------------------------------------- contour matches


def _simd_columns(x0: int, x1: int, W: int, lanes: int = 64) -> tuple[int, int]:
    """Columns ``[x0, x1)`` widened so that OpenCV's row-vectorised filters compute every column
    of the box as on the whole ``W``-wide image: the vector loops leave the last ``width mod
    lanes`` columns of a row to scalar code, whose rounding differs. A box that ends ``lanes``
    or more columns before the image's right edge gets a width that is a multiple of
    ``lanes`` (no scalar columns); one that ends nearer is extended to the edge with a width
    congruent to ``W`` (the same scalar columns as the image)."""
    if x1 < W - lanes:
        x1 = x0 + -(-(x1 - x0) // lanes) * lanes
    if x1 >= W - lanes:
        x1 = W
        w = x1 - x0
        x0 = max(x1 - (w + (W - w) % lanes), 0)
    return x0, x1


def contour_normals_from_mask(mask: np.ndarray, contour_px: np.ndarray, sigma: float = 1.5) -> np.ndarray:
    """(N, 2) unit *outward* normals of a person's contour at ``contour_px (N, 2)`` (u, v): minus
    the gradient of the Gaussian-smoothed person mask ``mask (H, W)`` (e.g. ``labels == k``).

    Computed in the bounding box of the mask and the pixels, grown by the reach of the blur and
    the 3x3 Sobel (clipped to the image): the values at the pixels are those of the whole image."""
    mask = np.asarray(mask)
    px = np.asarray(contour_px).astype(np.int64).reshape(-1, 2)
    H, W = mask.shape
    x0, y0, x1, y1 = 0, 0, W, H
    if len(px):
        reach = int(np.ceil(sigma * 4.0)) + 3  # OpenCV's float kernel radius is round(4 sigma); + Sobel + 1
        box = mask_box(mask, reach)
        xs0, ys0 = px.min(0) - reach
        xs1, ys1 = px.max(0) + reach + 1
        if box is not None:
            xs0, ys0 = min(xs0, box[1].start), min(ys0, box[0].start)
            xs1, ys1 = max(xs1, box[1].stop), max(ys1, box[0].stop)
        x0, y0, x1, y1 = max(int(xs0), 0), max(int(ys0), 0), min(int(xs1), W), min(int(ys1), H)
        x0, x1 = _simd_columns(x0, x1, W)
    m = cv2.GaussianBlur(np.asarray(mask[y0:y1, x0:x1], np.float32), (0, 0), sigma)
    gx = cv2.Sobel(m, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(m, cv2.CV_32F, 0, 1, ksize=3)
    r, c = px[:, 1] - y0, px[:, 0] - x0
    g = -np.stack([gx[r, c], gy[r, c]], 1).astype(np.float64)
    n = np.linalg.norm(g, axis=1, keepdims=True)
    return np.where(n > 1e-9, g / np.maximum(n, 1e-12), 0.0)


def contour_normals_pca(contour_px: np.ndarray, k: int = 9) -> np.ndarray:
    """(N, 2) unit normals of a contour from its pixels alone (local PCA over the ``k`` nearest
    contour pixels). The sign is arbitrary (unsigned normals)."""
    P = np.asarray(contour_px, np.float64)
    N = len(P)
    if N < 3:
        return np.zeros((N, 2))
    k = min(k, N)
    _, nb = cKDTree(P).query(P, k=k)
    Q = P[nb] - P[nb].mean(1, keepdims=True)  # (N, k, 2)
    C = np.einsum("nki,nkj->nij", Q, Q)
    # smallest eigenvector of a symmetric 2x2 [[a, b], [b, c]]
    a, b, c = C[:, 0, 0], C[:, 0, 1], C[:, 1, 1]
    lam = 0.5 * (a + c) - np.sqrt(0.25 * (a - c) ** 2 + b * b)
    v = np.stack([b, lam - a], 1)
    alt = np.stack([lam - c, b], 1)
    use_alt = np.linalg.norm(alt, axis=1) > np.linalg.norm(v, axis=1)
    v = np.where(use_alt[:, None], alt, v)
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(n > 1e-12, v / np.maximum(n, 1e-12), np.array([1.0, 0.0]))


def projected_normals(camera, vertices: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(N, 2) unit image-plane direction of the 3D ``normals`` at ``vertices``: the projection
    Jacobian applied to the normal, ``J n / |J n|`` (:meth:`mhhi.camera.Camera.projection_jacobian`);
    outward for outward normals at the silhouette."""
    J = camera.projection_jacobian(vertices)
    n2 = np.einsum("nij,nj->ni", J, np.asarray(normals, np.float64))
    ln = np.linalg.norm(n2, axis=1, keepdims=True)
    return np.where(ln > 1e-12, n2 / np.maximum(ln, 1e-12), 0.0)


def contour_matches(
    camera,
    vertices: np.ndarray,
    rim_ids: np.ndarray,
    contour_px: np.ndarray,
    max_dist_px: float,
    *,
    normals: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    contour_normals: np.ndarray | None = None,
    signed: bool | None = None,
    max_angle_deg: float = 60.0,
    tree: cKDTree | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pair each rim vertex with the nearest contour pixel of the same person.

    Parameters
    ----------
    camera, vertices (V, 3) : the view and the person's posed mesh.
    rim_ids : rim vertex ids (:func:`rim_vertices`).
    contour_px : (N, 2) contour pixels (u, v) of this person in this view.
    max_dist_px : matches farther than this are dropped.
    normals : (V, 3) vertex normals (or give ``faces`` to compute them) for the normal test;
        without either the normal test is skipped and the contour normals are returned.
    contour_normals : (N, 2) normals of the contour pixels. ``signed`` says whether they are
        outward (as from :func:`contour_normals_from_mask`); default: signed when given, else
        they are estimated by :func:`contour_normals_pca` (unsigned).
    max_angle_deg : a match is dropped when the angle between the model's projected normal
        (:func:`projected_normals`) and the contour normal exceeds this (for unsigned normals the
        angle between the lines), as in [16].
    tree : a prebuilt ``cKDTree(contour_px)`` to save time across iterations.

    Returns
    -------
    ids (M,) vertex ids, targets (M, 2) the matched contour pixels, normals2d (M, 2) unit contour
    normals at the targets (outward when signed; for a point-to-line residual
    ``n . (project(X) - target)`` the sign is irrelevant).
    """
    V = np.asarray(vertices, np.float64)
    rim_ids = np.asarray(rim_ids, np.int64)
    C = np.asarray(contour_px, np.float64)
    empty = (np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2)))
    if len(rim_ids) == 0 or len(C) == 0:
        return empty
    if contour_normals is None:
        cn = contour_normals_pca(C)
        signed = False
    else:
        cn = np.asarray(contour_normals, np.float64)
        signed = True if signed is None else bool(signed)
    uv = camera.project(V[rim_ids])
    tree = cKDTree(C) if tree is None else tree
    d, j = tree.query(uv, distance_upper_bound=max_dist_px)
    ok = np.isfinite(d) & (j < len(C))
    ids, j = rim_ids[ok], j[ok]
    nc = cn[j]
    if normals is None and faces is not None:
        normals = vertex_normals(V, faces)
    if normals is not None and len(ids):
        nm = projected_normals(camera, V[ids], np.asarray(normals)[ids])
        cos = np.einsum("ij,ij->i", nm, nc)
        if not signed:
            cos = np.abs(cos)
        keep = cos >= np.cos(np.deg2rad(max_angle_deg))
        ids, j, nc = ids[keep], j[keep], nc[keep]
    return ids, C[j].copy(), nc.copy()
