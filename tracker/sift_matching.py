"""Texture (SIFT) correspondences for the local pose fit (Liu et al. 2011, section 5, after Gall
et al. CVPR 2009 [16]), for *one* person at a time.

* **Between consecutive frames** (the paper's). SIFT features are detected inside the person's
  label mask (:func:`sift_features`), the features of the previous frame are lifted onto the
  visible previous mesh of that person (:func:`lift_to_mesh`, a face id and barycentric
  coordinates per feature) and matched to the current frame's features of the same person
  (:func:`match_features`, Lowe ratio test, mutual). A correspondence then says: the mesh point
  (face, bary) should project onto the matched current keypoint. :func:`sift_correspondences`
  chains the three steps.
* **With the key frame** (an addition to the paper). The first frame's features are lifted once
  onto the mesh of its known pose (:func:`keyframe_features`); in a later frame each is
  predicted on the previous estimate, and matched near that prediction
  (:func:`keyframe_correspondences`). Their mesh points do not inherit the previous estimate's
  error, so they pull a drifted pose back.

The silhouette-contour correspondences are in :mod:`mhhi.tracker.contour_matching`; conventions
(pixels ``(u, v)`` at integer pixel centres, depth maps in metres with ``inf`` where empty) as
there.
"""
from __future__ import annotations

import cv2
import numpy as np

from mhhi.geometry import face_normals
from mhhi.raster import Raster

from .windows import DepthWindow, RasterWindow, mask_box, sample

__all__ = ["sift_features", "select_features", "lift_to_mesh", "match_features", "sift_correspondences",
           "keyframe_features", "keyframe_correspondences"]


def _sample(img, uv: np.ndarray, fill) -> np.ndarray:
    """Nearest-pixel lookup of ``img`` at ``uv (N, 2)``; ``fill`` outside the image. ``img`` is a
    full map, or a :class:`mhhi.tracker.windows.DepthWindow` (its depth, ``inf`` outside)."""
    if isinstance(img, DepthWindow):
        return img.sample(uv)
    return sample(img, uv, fill)


_SIFT = None


def _sift():
    global _SIFT
    if _SIFT is None:
        _SIFT = cv2.SIFT_create()
    return _SIFT


#: the crop of :func:`sift_features` starts at a multiple of this many pixels (of the searched
#: image): SIFT's octaves take every 2nd pixel of the one before, so a crop aligned to 2^6
#: samples its first seven octaves at the pixels the whole image's do
SIFT_ALIGN = 64


def sift_features(image: np.ndarray, mask: np.ndarray | None, *, erode_px: int = 0,
                  scale: float = 1.0, box_margin: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """SIFT keypoints and descriptors of ``image`` (H, W[, 3]) uint8 (RGB or grey) restricted to
    ``mask`` (H, W) bool, e.g. ``labels == k`` for person k (``erode_px`` shrinks the mask first
    to keep features off the silhouette border).

    ``scale`` < 1 detects on the image resized by that factor (area averaging; the mask by
    nearest neighbour) and returns keypoints in the full image's pixels: at 1296x972, half
    size takes about a quarter of the time and still gives enough features per view.

    ``box_margin`` (pixels of the full image): search only the bounding box of the mask grown
    by that margin (its corner aligned to :data:`SIFT_ALIGN` pixels of the searched image), not
    the whole image. The features inside the mask are those of the whole image but for the
    few whose scale-space neighbourhood reaches the box's edge, and the coarsest octave(s),
    which a smaller image does not have.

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
    off = (0, 0)
    if box_margin is not None and m is not None:
        r = int(np.ceil(box_margin * scale))
        box = mask_box(m, r)
        y0, x0 = (box[0].start // SIFT_ALIGN) * SIFT_ALIGN, (box[1].start // SIFT_ALIGN) * SIFT_ALIGN
        img, m = img[y0:box[0].stop, x0:box[1].stop], m[y0:box[0].stop, x0:box[1].stop]
        off = (x0, y0)
    kps, desc = _sift().detectAndCompute(np.ascontiguousarray(img), None if m is None else np.ascontiguousarray(m))
    if desc is None or not kps:
        return np.zeros((0, 2)), np.zeros((0, 128), np.float32)
    kp = np.array([k.pt for k in kps], np.float64) + np.array(off, np.float64)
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
    raster: Raster | RasterWindow | None = None,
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
        raster = RasterWindow.of_mesh(camera, V, faces)
    # a RasterWindow holds the mesh's box alone: outside it no face (-1), depth inf, background
    win = dict(origin=raster.origin, shape=raster.shape) if isinstance(raster, RasterWindow) else {}
    fid = sample(raster.face_id, kp, -1, **win).astype(np.int64)
    if edge_px > 0 and raster.face_id.size:
        bg = (raster.face_id < 0).astype(np.uint8)
        near_bg = cv2.dilate(bg, np.ones((2 * edge_px + 1,) * 2, np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=1)
        fid[sample(near_bg, kp, 1, **win) > 0] = -1
    if occluder_depth is not None:
        zk = sample(raster.depth, kp, np.inf, **win)
        oz = _sample(occluder_depth, kp, np.inf)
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
    # einsum, not BLAS: the threaded BLAS product of these small matrices costs more than it
    # computes where its threads compete with others (as in the pose fit's normal equations)
    D2 = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * np.einsum("ik,jk->ij", A, B)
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
    raster_prev: Raster | RasterWindow | None = None,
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
    raster_prev: Raster | RasterWindow | None = None,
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
        raster_prev = RasterWindow.of_mesh(camera, V, faces)
    win = dict(origin=raster_prev.origin, shape=raster_prev.shape) if isinstance(raster_prev, RasterWindow) else {}
    zb = sample(raster_prev.depth, uv, np.inf, **win)
    vis = np.isfinite(zb) & (z <= zb + visible_tol)
    if not vis.any():
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 2))
    pairs = match_features(desc[vis], d1, ratio, kp_prev=uv[vis], kp_curr=kp1, max_px=max_px)
    return fid[vis][pairs[:, 0]], bary[vis][pairs[:, 0]], np.asarray(kp1)[pairs[:, 1]].copy()
