"""Mesh-to-image correspondences for the local pose fit (Liu et al. 2011, section 5, after Gall
et al. CVPR 2009 [16]).

Two kinds of correspondences are established for *one* person at a time:

* **Silhouette-contour correspondences.** The rim vertices of the person's posed mesh
  (:func:`rim_vertices`) are projected into a view and each is paired with the nearest contour
  pixel *of the same person* (:func:`contour_matches`; the contour pixels come from
  :func:`mhhi.tracker.contour.label_contours` / :func:`mhhi.tracker.contour.contour_pixels`). Pairs farther
  than ``max_dist_px`` or whose 2D normals disagree are dropped.
* **Texture correspondences between consecutive frames.** SIFT features are detected inside the
  person's label mask (:func:`sift_features`), the features of the previous frame are lifted onto
  the visible previous mesh of that person (:func:`lift_to_mesh`, a face id and barycentric
  coordinates per feature) and matched to the current frame's features of the same person
  (:func:`match_features`, Lowe ratio test, mutual). A correspondence then says: the mesh point
  (face, bary) should project onto the matched current keypoint.
  :func:`sift_correspondences` chains the three steps.
* **Texture correspondences with the key frame** (an addition to the paper). The first frame's
  features are lifted once onto the mesh of its known pose (:func:`keyframe_features`); in a
  later frame each is predicted on the previous estimate, and matched near that prediction
  (:func:`keyframe_correspondences`). Their mesh points do not inherit the previous estimate's
  error, so they pull a drifted pose back.

Conventions: pixels are ``(u, v)`` = (column, row) as :meth:`mhhi.camera.Camera.project` returns
them, integer coordinates at pixel centres; depth maps are camera z in metres with ``inf`` where
nothing projects (the ``depth`` of :func:`mhhi.raster.rasterize`).
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial import cKDTree

from mhhi.geometry import face_normals, vertex_normals
from mhhi.raster import Raster, depth_crop, depth_map, rasterize

# ----------------------------------------------------------------------------- helpers


def _window_min_at(depth: np.ndarray, uv: np.ndarray, radius: int = 1) -> np.ndarray:
    """Minimum of ``depth`` (inf = empty) over the (2 r + 1)^2 window around the nearest pixel of
    each ``uv (N, 2)`` (inf outside the image); only the N windows are read."""
    H, W = depth.shape
    if len(uv) == 0:
        return np.zeros(0)
    if depth.size == 0:
        return np.full(len(uv), np.inf)
    ok = np.isfinite(uv).all(1)
    c = np.where(ok, np.rint(np.where(ok[:, None], uv, 0.0)[:, 0]), -10 * (radius + 1)).astype(np.int64)
    r = np.where(ok, np.rint(np.where(ok[:, None], uv, 0.0)[:, 1]), -10 * (radius + 1)).astype(np.int64)
    o = np.arange(-radius, radius + 1)
    cc = c[:, None, None] + o[None, None, :]
    rr = r[:, None, None] + o[None, :, None]
    inside = (cc >= 0) & (cc < W) & (rr >= 0) & (rr < H)
    vals = np.where(inside, np.asarray(depth)[rr.clip(0, H - 1), cc.clip(0, W - 1)], np.inf)
    return vals.reshape(len(uv), -1).min(1)


def _sample(img: np.ndarray, uv: np.ndarray, fill) -> np.ndarray:
    """Nearest-pixel lookup of ``img`` at ``uv (N, 2)``; ``fill`` outside the image."""
    H, W = img.shape[:2]
    c = np.rint(uv[:, 0]).astype(np.int64) if len(uv) else np.zeros(0, np.int64)
    r = np.rint(uv[:, 1]).astype(np.int64) if len(uv) else np.zeros(0, np.int64)
    ok = np.isfinite(uv).all(1) & (c >= 0) & (c < W) & (r >= 0) & (r < H)
    out = np.full((len(uv),) + img.shape[2:], fill, dtype=np.result_type(img.dtype, np.asarray(fill).dtype))
    out[ok] = img[r[ok], c[ok]]
    return out


def mask_boundary(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of ``mask`` with an 8-neighbour outside it (outside the image counts
    as outside the mask)."""
    m = np.asarray(mask, bool)
    pad = np.pad(m, 1, constant_values=False).astype(np.uint8)
    er = cv2.erode(pad, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0)[1:-1, 1:-1]
    return m & (er == 0)


def projection_jacobian(camera, points: np.ndarray) -> np.ndarray:
    """(N, 2, 3) Jacobian d pixel / d world point of :meth:`Camera.project` at ``points (N, 3)``,
    including the OpenCV distortion model (exact: chain rule through ``K``, the distortion
    polynomial and the perspective division)."""
    X = np.asarray(points, np.float64).reshape(-1, 3)
    xc = X @ camera.R.T + camera.t
    z = xc[:, 2]
    iz = 1.0 / z
    x, y = xc[:, 0] * iz, xc[:, 1] * iz
    # d(x, y) / d xc
    P = np.zeros((len(X), 2, 3))
    P[:, 0, 0] = iz
    P[:, 1, 1] = iz
    P[:, 0, 2] = -x * iz
    P[:, 1, 2] = -y * iz
    K = camera.K
    if np.any(camera.dist):
        k1, k2, p1, p2, k3 = np.asarray(camera.dist, np.float64).reshape(5)
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        g = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)
        a = radial + 2.0 * g * x * x + 2.0 * p1 * y + 6.0 * p2 * x
        b = 2.0 * g * x * y + 2.0 * p1 * x + 2.0 * p2 * y
        d = radial + 2.0 * g * y * y + 6.0 * p1 * y + 2.0 * p2 * x
        D = np.stack([np.stack([a, b], -1), np.stack([b, d], -1)], -2)  # (N, 2, 2)
        A = np.einsum("ij,njk->nik", K[:2, :2], D)
    else:
        A = np.broadcast_to(K[:2, :2], (len(X), 2, 2))
    return np.einsum("nij,njk,kl->nil", A, P, camera.R)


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
    """
    V = np.asarray(vertices, np.float64)
    if depth is None:
        depth, x0, y0 = depth_crop(camera, V, faces)
        org = np.array([x0, y0], np.float64)
    else:
        org = np.asarray(depth_origin, np.float64).reshape(2)
    depth = np.asarray(depth)
    mask = np.isfinite(depth)
    z = camera.depth(V)
    uv = camera.project(V)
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
        omin = _window_min_at(np.asarray(occluder_depth), uv[ids], occluder_radius)
        ids = ids[~(omin < z[ids] - occluder_tol)]
    # 2. on the boundary of the projected mask (outside the window is outside the mask)
    bnd = boundary_pixels(mask) + org
    if len(bnd) == 0 or len(ids) == 0:
        return ids[:0]
    d, _ = cKDTree(bnd).query(uv[ids], distance_upper_bound=rim_px + 1e-9)
    return ids[d <= rim_px]


# ----------------------------------------------------------------------------- contour matches


def contour_normals_from_mask(mask: np.ndarray, contour_px: np.ndarray, sigma: float = 1.5) -> np.ndarray:
    """(N, 2) unit *outward* normals of a person's contour at ``contour_px (N, 2)`` (u, v): minus
    the gradient of the Gaussian-smoothed person mask ``mask (H, W)`` (e.g. ``labels == k``)."""
    m = cv2.GaussianBlur(np.asarray(mask, np.float32), (0, 0), sigma)
    gx = cv2.Sobel(m, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(m, cv2.CV_32F, 0, 1, ksize=3)
    px = np.asarray(contour_px).astype(np.int64)
    g = -np.stack([gx[px[:, 1], px[:, 0]], gy[px[:, 1], px[:, 0]]], 1).astype(np.float64)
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
    """(N, 2) unit image-plane direction of the 3D ``normals`` at ``vertices`` (the projection
    Jacobian applied to the normal); outward for outward normals at the silhouette."""
    J = projection_jacobian(camera, vertices)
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


# ----------------------------------------------------------------------------- SIFT


_SIFT = None


def _sift():
    global _SIFT
    if _SIFT is None:
        _SIFT = cv2.SIFT_create()
    return _SIFT


def sift_features(image: np.ndarray, mask: np.ndarray | None, *, erode_px: int = 0,
                  scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """SIFT keypoints and descriptors of ``image`` (H, W[, 3]) uint8 (RGB or grey) restricted to
    ``mask`` (H, W) bool, e.g. ``labels == k`` for person k (``erode_px`` shrinks the mask first
    to keep features off the silhouette border).

    ``scale`` < 1 detects on the image resized by that factor (area averaging; the mask by
    nearest neighbour) and returns keypoints in the full image's pixels: at 1296x972, half
    size takes a quarter of the time (0.11 vs 0.44 s per view) and still gives ~150 features
    per view.

    Returns ``keypoints (K, 2)`` float (u, v) and ``descriptors (K, 128)`` float32."""
    if not 0.0 < scale <= 1.0:
        raise ValueError(f"sift_features: scale must be in (0, 1], got {scale}")
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_RGB2GRAY)
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    m = None
    if mask is not None:
        m = np.asarray(mask, bool).astype(np.uint8) * 255
        if erode_px > 0:
            m = cv2.erode(m, np.ones((2 * erode_px + 1,) * 2, np.uint8))
        if not m.any():
            return np.zeros((0, 2)), np.zeros((0, 128), np.float32)
    if scale < 1.0:
        size = (max(1, round(img.shape[1] * scale)), max(1, round(img.shape[0] * scale)))
        img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
        m = None if m is None else cv2.resize(m, size, interpolation=cv2.INTER_NEAREST)
    kps, desc = _sift().detectAndCompute(img, m)
    if desc is None or not kps:
        return np.zeros((0, 2)), np.zeros((0, 128), np.float32)
    kp = np.array([k.pt for k in kps], np.float64)
    if scale < 1.0:  # pixel centres: u_full + 0.5 = (u_small + 0.5) * W / w
        kp = (kp + 0.5) * (np.array([image.shape[1], image.shape[0]]) / np.array(size)) - 0.5
    return kp, np.asarray(desc, np.float32)


def select_features(features: tuple[np.ndarray, np.ndarray], mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The features ``(keypoints (K, 2), descriptors (K, 128))`` whose keypoint's nearest pixel
    lies in ``mask`` (H, W) bool: e.g. the features of one person, taken from features detected
    once on the whole foreground of a view (:func:`sift_features`)."""
    kp, desc = features
    if len(kp) == 0:
        return kp, desc
    m = np.asarray(mask, bool)
    iu = np.clip(np.rint(kp[:, 0]).astype(np.int64), 0, m.shape[1] - 1)
    iv = np.clip(np.rint(kp[:, 1]).astype(np.int64), 0, m.shape[0] - 1)
    on = m[iv, iu]
    return kp[on], desc[on]


def lift_to_mesh(
    camera,
    vertices: np.ndarray,
    faces: np.ndarray,
    keypoints: np.ndarray,
    raster: Raster | None = None,
    *,
    occluder_depth: np.ndarray | None = None,
    occluder_tol: float = 0.02,
    edge_px: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Mesh points under ``keypoints (K, 2)`` on the *visible* mesh of one person.

    The face is the z-buffer's front face at the keypoint's pixel (``raster`` of this mesh in
    this camera, computed if None); the barycentric coordinates are those of the exact sub-pixel
    keypoint in the face's projected triangle (screen space, clipped to the triangle).
    Keypoints are not lifted (face id -1) when their pixel shows no face of this mesh, when any
    pixel within ``edge_px`` is background (a depth discontinuity: unreliable), or when the
    other person's ``occluder_depth`` is in front there.

    Returns ``face_ids (K,)`` int (-1 = not lifted) and ``bary (K, 3)``.
    """
    V = np.asarray(vertices, np.float64)
    kp = np.asarray(keypoints, np.float64).reshape(-1, 2)
    if raster is None:
        raster = rasterize(camera, V, faces)
    fid = _sample(raster.face_id, kp, -1).astype(np.int64)
    if edge_px > 0:
        bg = (~raster.mask).astype(np.uint8)
        near_bg = cv2.dilate(bg, np.ones((2 * edge_px + 1,) * 2, np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=1)
        fid[_sample(near_bg, kp, 1) > 0] = -1
    if occluder_depth is not None:
        zk = _sample(raster.depth, kp, np.inf)
        oz = _sample(np.asarray(occluder_depth), kp, np.inf)
        fid[oz < zk - occluder_tol] = -1
    bary = np.zeros((len(kp), 3))
    ok = fid >= 0
    if ok.any():
        tri = camera.project(V[np.asarray(faces)[fid[ok]].reshape(-1)]).reshape(-1, 3, 2)
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        p = kp[ok]
        area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        area = np.where(np.abs(area) > 1e-12, area, 1e-12)
        w0 = ((b[:, 0] - p[:, 0]) * (c[:, 1] - p[:, 1]) - (b[:, 1] - p[:, 1]) * (c[:, 0] - p[:, 0])) / area
        w1 = ((c[:, 0] - p[:, 0]) * (a[:, 1] - p[:, 1]) - (c[:, 1] - p[:, 1]) * (a[:, 0] - p[:, 0])) / area
        w = np.clip(np.stack([w0, w1, 1.0 - w0 - w1], 1), 0.0, None)
        bary[ok] = w / np.maximum(w.sum(1, keepdims=True), 1e-12)
    return fid, bary


def match_features(
    desc_prev: np.ndarray,
    desc_curr: np.ndarray,
    ratio: float = 0.8,
    *,
    mutual: bool = True,
    kp_prev: np.ndarray | None = None,
    kp_curr: np.ndarray | None = None,
    max_px: float | None = None,
) -> np.ndarray:
    """Match SIFT descriptors of the previous and the current frame: (M, 2) int pairs
    ``(i_prev, j_curr)``.

    Lowe's ratio test (best distance < ``ratio`` x second best, over the current features) and,
    if ``mutual``, the previous feature must also be the best match of its current partner.
    With ``max_px`` (and both keypoint arrays) only candidates within that image distance are
    considered (for the ratio test too), which suits small inter-frame motion."""
    A = np.asarray(desc_prev, np.float32)
    B = np.asarray(desc_curr, np.float32)
    if len(A) == 0 or len(B) == 0:
        return np.zeros((0, 2), np.int64)
    D2 = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * (A @ B.T)
    D = np.sqrt(np.maximum(D2, 0.0)).astype(np.float64)
    if max_px is not None and kp_prev is not None and kp_curr is not None:
        g = np.asarray(kp_prev, np.float64)[:, None, :] - np.asarray(kp_curr, np.float64)[None, :, :]
        D[(g * g).sum(-1) > max_px * max_px] = np.inf
    i = np.arange(len(A))
    if len(B) >= 2:
        part = np.argpartition(D, 1, axis=1)[:, :2]
        d01 = np.take_along_axis(D, part, 1)
        o = np.argsort(d01, axis=1)
        best = np.take_along_axis(part, o[:, :1], 1)[:, 0]
        d1, d2 = np.take_along_axis(d01, o, 1).T
        ok = np.isfinite(d1) & ((d1 < ratio * d2) | ~np.isfinite(d2))
    else:
        best = np.zeros(len(A), np.int64)
        d1 = D[:, 0]
        ok = np.isfinite(d1)
    if mutual:
        ok &= np.argmin(D, axis=0)[best] == i
    return np.stack([i[ok], best[ok]], 1).astype(np.int64)


def sift_correspondences(
    camera,
    prev_vertices: np.ndarray,
    faces: np.ndarray,
    image_prev: np.ndarray,
    mask_prev: np.ndarray,
    image_curr: np.ndarray,
    mask_curr: np.ndarray,
    *,
    raster_prev: Raster | None = None,
    occluder_depth_prev: np.ndarray | None = None,
    ratio: float = 0.8,
    max_px: float | None = None,
    features_prev: tuple[np.ndarray, np.ndarray] | None = None,
    features_curr: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Texture correspondences of one person in one view between the previous and the current
    frame: ``(face_ids (M,), bary (M, 3), targets (M, 2))`` — the point (face, bary) of the
    mesh (in whatever pose the fit evaluates) should project onto ``targets``. Features are
    detected inside each frame's person mask, the previous ones lifted onto the previous mesh
    ``prev_vertices`` (:func:`lift_to_mesh`) and matched (:func:`match_features`).
    ``features_prev`` / ``features_curr`` are features already detected (and restricted to the
    person, :func:`select_features`); the image and mask of that frame are then not used."""
    kp0, d0 = sift_features(image_prev, mask_prev) if features_prev is None else features_prev
    kp1, d1 = sift_features(image_curr, mask_curr) if features_curr is None else features_curr
    fid, bary = lift_to_mesh(camera, prev_vertices, faces, kp0, raster_prev, occluder_depth=occluder_depth_prev)
    on = fid >= 0
    kp0, d0, fid, bary = kp0[on], d0[on], fid[on], bary[on]
    pairs = match_features(d0, d1, ratio, kp_prev=kp0, kp_curr=kp1, max_px=max_px)
    return fid[pairs[:, 0]], bary[pairs[:, 0]], kp1[pairs[:, 1]].copy()


def keyframe_features(camera, vertices: np.ndarray, faces: np.ndarray, features: tuple[np.ndarray, np.ndarray], *,
                      occluder_depth: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The key frame's features of one person in one view lifted onto its mesh there:
    ``(face_ids (K,), bary (K, 3), descriptors (K, 128), normals (K, 3))`` of the features
    that lift (:func:`lift_to_mesh`), with the unit normals of their faces in the key pose.
    The tracker takes the first frame, whose poses it is given."""
    kp, desc = features
    fid, bary = lift_to_mesh(camera, vertices, faces, kp, occluder_depth=occluder_depth)
    on = fid >= 0
    fid = fid[on]
    return fid, bary[on], np.asarray(desc)[on], face_normals(np.asarray(vertices, np.float64), np.asarray(faces)[fid])


def keyframe_correspondences(
    camera,
    key: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    prev_vertices: np.ndarray,
    faces: np.ndarray,
    features_curr: tuple[np.ndarray, np.ndarray],
    *,
    raster_prev: Raster | None = None,
    max_px: float,
    ratio: float = 0.8,
    visible_tol: float = 0.02,
    max_turn_deg: float = 30.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Texture correspondences of one person in one view against the key frame (an addition to
    the paper): ``(face_ids (M,), bary (M, 3), targets (M, 2))`` as
    :func:`sift_correspondences` returns them.

    Frame-to-frame correspondences only say "move as the texture moved since the previous
    frame": an error of the previous estimate is kept, and errors add up over the frames. The
    key frame's features (:func:`keyframe_features`) sit on mesh points (face, bary) of a known
    pose, so a match to one of them constrains the current pose absolutely. Each key point is
    predicted where it projects on the previous estimate ``prev_vertices``; a key point that is
    hidden there (its camera depth more than ``visible_tol`` metres behind the previous mesh's
    z-buffer, ``raster_prev``) is not used, and a match must lie within ``max_px`` of the
    prediction (:func:`match_features` with the predicted key points).

    SIFT descriptors are invariant to the image rotation and scale of a patch, not to its
    foreshortening: where the surface has turned since the key frame, the patch looks different
    and repetitive clothing texture yields wrong matches (100-frame dance: a raised upper arm's
    matches pulled its forearm off). A key point is used only where its face's normal on the
    previous estimate is within ``max_turn_deg`` of its normal in the key frame."""
    fid, bary, desc, n_key = key
    kp1, d1 = features_curr
    if len(fid) == 0 or len(kp1) == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 2))
    V = np.asarray(prev_vertices, np.float64)
    F = np.asarray(faces)[fid]
    same_facing = np.einsum("kd,kd->k", face_normals(V, F), n_key) >= np.cos(np.deg2rad(max_turn_deg))
    fid, bary, desc, F = fid[same_facing], bary[same_facing], desc[same_facing], F[same_facing]
    X = np.einsum("kj,kjd->kd", bary, V[F])
    uv = camera.project(X)
    z = camera.depth(X)
    if raster_prev is None:
        raster_prev = rasterize(camera, V, faces)
    zb = _sample(raster_prev.depth, uv, np.inf)
    vis = np.isfinite(zb) & (z <= zb + visible_tol)
    if not vis.any():
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 2))
    pairs = match_features(desc[vis], d1, ratio, kp_prev=uv[vis], kp_curr=kp1, max_px=max_px)
    return fid[vis][pairs[:, 0]], bary[vis][pairs[:, 0]], np.asarray(kp1)[pairs[:, 1]].copy()
