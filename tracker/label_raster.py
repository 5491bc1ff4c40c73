"""Fast z-buffered body-part label maps of many pose samples (numba), for the shape prior.

Label codes (shared with the segmentation modules)::

    code = k * N_PARTS + j + 1      person k (0 = A, 1 = B), body part j (0..14)
    code = 0                        background

For every (sample, view) pair one pass over the triangles of both persons fills two
z-buffers (paper section 4.2.2):

* ``B``  - the normal projection: the nearest surface wins. Only front-facing triangles are
  drawn into it (back-face culling): along any ray a closed mesh is entered through a front
  face first, so this equals the nearest surface of :func:`mhhi.raster.rasterize` (tested on
  >= 99 % of pixels) while each triangle goes into exactly one of the two buffers;
* ``B~`` - the projection with inverted normals, i.e. front-face culling: only triangles whose
  projection is *back facing* are drawn, the nearest of those wins. For the combined labels it
  is drawn only where two persons can project - inside the intersection of the persons' screen
  bounding boxes and in 8x8-pixel tiles touched by front faces of both persons (elsewhere only
  one person projects, so the rule below cannot change a label; this is exact for closed
  meshes) - in a second pass over the back faces; ``layer="culled"`` draws it everywhere.

With ``intersection=True`` the label of a pixel is changed from ``B`` to ``B~`` only if both
are foreground and belong to different persons (a hand pushed inside the other person's chest
is seen through the chest: its back faces are nearer than the chest's back faces); otherwise
(and with ``intersection=False``) the label is ``B``.

Facing. Actor faces are counter-clockwise seen from outside. In pixel coordinates (u right,
v down) a triangle that is counter-clockwise *as seen by the camera* has a negative signed area
``(b - a) x (c - a)``, so **front facing <=> area < 0** and back facing <=> area > 0 (checked
in ``tests/tracker/test_shape_prior.py`` with a sphere whose faces are labelled by their true facing).

Rasterisation rules as :mod:`mhhi.raster`: pixel centres at integer coordinates, a pixel is
covered when all barycentric coordinates are >= 0, depth interpolated linearly in screen
space, lens distortion (OpenCV 5 coefficients) applied to the vertices only. Triangles with a
corner at depth <= 1 mm are skipped.

Output layout. The core routine :func:`render_crops` writes, for every (sample, view), only
the bounding box of the projected vertices (clipped to the image) into one flat ``uint8``
buffer; :func:`render_labels` expands it to full ``(S, C, h, w)`` maps. Vertices are projected
once per (sample, view), for chunks of samples (``PROJ_CHUNK_BYTES``); the per-(sample, view)
work is spread over numba threads (``prange`` over thread blocks, one set of z-buffers each).
:func:`accumulate` sums weighted label indicators per view (Eq. 9), ``prange`` over views.

The meshes rendered are usually decimated (:func:`mhhi.tracker.coarse_mesh.coarse_mesh`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from mhhi.skeleton import N_PARTS

#: Number of persons the label code covers.
N_PERSONS = 2
#: Background code.
BACKGROUND = 0
#: Number of foreground codes (2 persons x 15 parts).
N_CODES = N_PERSONS * N_PARTS
#: Near plane (camera z, metres): triangles with a corner closer are skipped.
NEAR_M = 1e-3
#: memory for the projected vertices of one chunk of samples (render_crops)
PROJ_CHUNK_BYTES = 16 * 2**20


def label_code(person: int, part) -> np.ndarray | int:
    """``person * 15 + part + 1`` (part may be an array)."""
    return person * N_PARTS + np.asarray(part) + 1 if np.ndim(part) else person * N_PARTS + int(part) + 1


def code_person(code) -> np.ndarray:
    """Person index of codes (-1 for background)."""
    c = np.asarray(code).astype(np.int64)
    return np.where(c > 0, (c - 1) // N_PARTS, -1)


def code_part(code) -> np.ndarray:
    """Part index of codes (-1 for background)."""
    c = np.asarray(code).astype(np.int64)
    return np.where(c > 0, (c - 1) % N_PARTS, -1)


#: person of each code 0..30 (-1 = background), used by the kernels.
CODE_PERSON = np.concatenate([[-1], np.repeat(np.arange(N_PERSONS), N_PARTS)]).astype(np.int8)

#: kernel modes
MODE_COMBINED, MODE_NORMAL, MODE_CULLED = 0, 1, 2
_LAYERS = {"combined": MODE_COMBINED, "normal": MODE_NORMAL, "culled": MODE_CULLED}


# ----------------------------------------------------------------------------- cameras

def pack_cameras(cameras) -> np.ndarray:
    """(C, 22) float64: fx, fy, cx, cy, skew, R (9, row major), t (3), dist (5)."""
    rows = []
    for cam in cameras:
        K = np.asarray(cam.K, dtype=np.float64)
        dist = np.zeros(5)
        d = np.asarray(cam.dist, dtype=np.float64).ravel()
        if d.size > 5 and np.any(d[5:]):
            raise ValueError(f"camera {cam.name!r}: only the 5-coefficient distortion model is supported")
        dist[: min(5, d.size)] = d[:5]
        rows.append(np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2], K[0, 1]],
                                    np.asarray(cam.R, dtype=np.float64).ravel(),
                                    np.asarray(cam.t, dtype=np.float64).ravel(), dist]))
    return np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(-1, 22))


def scaled_cameras(cameras, scale: float) -> list:
    """Each camera at ``scale`` times its resolution (``Camera.scaled``: pixel centres kept)."""
    return [cam if scale == 1 else cam.scaled(scale) for cam in cameras]


@numba.njit(cache=True, fastmath=True, inline="always")
def _project_one(X, cam, uvz):  # pragma: no cover - compiled
    """uvz (V, 4) float32: u, v, camera z, unused."""
    fx, fy, cx, cy, sk = cam[0], cam[1], cam[2], cam[3], cam[4]
    k1, k2, p1, p2, k3 = cam[17], cam[18], cam[19], cam[20], cam[21]
    distort = k1 != 0.0 or k2 != 0.0 or p1 != 0.0 or p2 != 0.0 or k3 != 0.0
    for v in range(X.shape[0]):
        x0, x1, x2 = X[v, 0], X[v, 1], X[v, 2]
        xc = cam[5] * x0 + cam[6] * x1 + cam[7] * x2 + cam[14]
        yc = cam[8] * x0 + cam[9] * x1 + cam[10] * x2 + cam[15]
        zc = cam[11] * x0 + cam[12] * x1 + cam[13] * x2 + cam[16]
        uvz[v, 2] = zc
        if zc <= NEAR_M:
            uvz[v, 0] = 0.0
            uvz[v, 1] = 0.0
            continue
        x = xc / zc
        y = yc / zc
        if distort:
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
            yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
            x, y = xd, yd
        uvz[v, 0] = fx * x + sk * y + cx
        uvz[v, 1] = fy * y + cy


@numba.njit(parallel=True, cache=True, fastmath=True)
def _project_kernel(verts, cams, h, w, out, proj, vstart, overlap, nt):  # pragma: no cover - compiled
    """Project every (sample, view): ``proj (S*C, V, 4)``, the clipped bbox ``out (S, C, 4)`` and
    ``overlap (S, C, 4)``, the (unclipped-to-pixels float) intersection of the bboxes of the
    persons (vertex ranges ``vstart``) - the only region where the B~ layer can matter."""
    S, V = verts.shape[0], verts.shape[1]
    C = cams.shape[0]
    for t in numba.prange(nt):
        for i in range(t, S * C, nt):
            s = i // C
            c = i % C
            uvz = proj[i]
            _project_one(verts[s], cams[c], uvz)
            umin, vmin, umax, vmax = np.inf, np.inf, -np.inf, -np.inf
            ox0, oy0, ox1, oy1 = -np.inf, -np.inf, np.inf, np.inf
            for k in range(vstart.shape[0] - 1):
                pu0, pv0, pu1, pv1 = np.inf, np.inf, -np.inf, -np.inf
                for v in range(vstart[k], vstart[k + 1]):
                    if uvz[v, 2] > NEAR_M:
                        pu0 = min(pu0, uvz[v, 0])
                        pu1 = max(pu1, uvz[v, 0])
                        pv0 = min(pv0, uvz[v, 1])
                        pv1 = max(pv1, uvz[v, 1])
                umin, umax = min(umin, pu0), max(umax, pu1)
                vmin, vmax = min(vmin, pv0), max(vmax, pv1)
                if k > 0 and pu1 >= pu0:  # overlap of the persons' boxes
                    ox0, ox1 = max(ox0, pu0), min(ox1, pu1)
                    oy0, oy1 = max(oy0, pv0), min(oy1, pv1)
                elif k == 0:
                    ox0, oy0, ox1, oy1 = pu0, pv0, pu1, pv1
            if vstart.shape[0] < 3:
                ox0, oy0, ox1, oy1 = 1.0, 1.0, 0.0, 0.0
            overlap[s, c, 0], overlap[s, c, 1], overlap[s, c, 2], overlap[s, c, 3] = ox0, oy0, ox1, oy1
            if umax < umin:
                out[s, c, 0], out[s, c, 1], out[s, c, 2], out[s, c, 3] = 0, 0, -1, -1
                continue
            x0 = max(int(np.ceil(umin)), 0)
            y0 = max(int(np.ceil(vmin)), 0)
            x1 = min(int(np.floor(umax)), w - 1)
            y1 = min(int(np.floor(vmax)), h - 1)
            if x1 < x0 or y1 < y0:
                x0, y0, x1, y1 = 0, 0, -1, -1
            out[s, c, 0], out[s, c, 1], out[s, c, 2], out[s, c, 3] = x0, y0, x1, y1


@numba.njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _draw(uvz, a, b, cc, x0, x1, y0, y1, area, code, zbuf, lbuf, layer):  # pragma: no cover - compiled
    """Z-buffer one triangle into ``layer`` over the pixel range ``[x0, x1] x [y0, y1]``."""
    za, zb_, zc = uvz[a, 2], uvz[b, 2], uvz[cc, 2]
    if za <= NEAR_M or zb_ <= NEAR_M or zc <= NEAR_M:
        return
    ax, bxx, cx = uvz[a, 0], uvz[b, 0], uvz[cc, 0]
    ay, byy, cy = uvz[a, 1], uvz[b, 1], uvz[cc, 1]
    inv = np.float32(1.0) / area
    # barycentric weights at the first pixel centre and their steps
    fx0 = np.float32(x0)
    fy0 = np.float32(y0)
    e0 = ((bxx - fx0) * (cy - fy0) - (byy - fy0) * (cx - fx0)) * inv
    e1 = ((cx - fx0) * (ay - fy0) - (cy - fy0) * (ax - fx0)) * inv
    d0x = (byy - cy) * inv
    d0y = (cx - bxx) * inv
    d1x = (cy - ay) * inv
    d1y = (ax - cx) * inv
    for py in range(y0, y1 + 1):
        w0 = e0 + (py - y0) * d0y
        w1 = e1 + (py - y0) * d1y
        for px in range(x0, x1 + 1):
            w2 = np.float32(1.0) - w0 - w1
            if (w0 >= 0.0) & (w1 >= 0.0) & (w2 >= 0.0):
                d = w0 * za + w1 * zb_ + w2 * zc
                if d < zbuf[layer, py, px]:
                    zbuf[layer, py, px] = d
                    lbuf[layer, py, px] = code
            w0 += d0x
            w1 += d1x


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _render_one(i, proj, faces, codes, code_person, C, bbox, overlap, offsets, out, mode, sil, sil_area, lam,
                dist_out, want_dist, zbuf, lbuf, tiles, backs):  # pragma: no cover - compiled
    """Render (sample, view) ``i`` (a plain function: LLVM optimises it better than the body of a
    prange loop)."""
    F = faces.shape[0]
    skip_front = mode == MODE_CULLED
    skip_back = mode == MODE_NORMAL
    s = i // C
    c = i % C
    bx0, by0, bx1, by1 = bbox[s, c, 0], bbox[s, c, 1], bbox[s, c, 2], bbox[s, c, 3]
    if bx1 < bx0:
        if want_dist:
            dist_out[s, c] = sil_area[c]
        return
    uvz = proj[i]
    for y in range(by0, by1 + 1):
        for x in range(bx0, bx1 + 1):
            zbuf[0, y, x] = np.inf
            lbuf[0, y, x] = 0
    fbx0 = np.float32(bx0)
    fbx1 = np.float32(bx1)
    fby0 = np.float32(by0)
    fby1 = np.float32(by1)
    # Back faces only matter where two persons project (the combined rule needs B and
    # B~ of different persons): inside the overlap of the persons' boxes and in 8x8
    # tiles touched by front faces of two persons (a superset of both footprints).
    if mode == MODE_COMBINED:
        gx0 = max(fbx0, overlap[s, c, 0])
        gy0 = max(fby0, overlap[s, c, 1])
        gx1 = min(fbx1, overlap[s, c, 2])
        gy1 = min(fby1, overlap[s, c, 3])
    else:
        gx0, gy0, gx1, gy1 = fbx0, fby0, fbx1, fby1
    no_back = skip_back or gx1 < gx0 or gy1 < gy0
    # B~ is drawn (and read) only in the pixels of that box: cleared there alone
    lx0, lx1, ly0, ly1 = 0, -1, 0, -1
    if not no_back:
        lx0, lx1 = int(np.ceil(gx0)), int(np.floor(gx1))
        ly0, ly1 = int(np.ceil(gy0)), int(np.floor(gy1))
        for y in range(ly0, ly1 + 1):
            for x in range(lx0, lx1 + 1):
                zbuf[1, y, x] = np.inf
                lbuf[1, y, x] = 0
    for ty in range(by0 >> 3, (by1 >> 3) + 1):
        for tx in range(bx0 >> 3, (bx1 >> 3) + 1):
            tiles[ty, tx] = 0
    nb = 0
    # pass 1: front faces into B (and tile footprints); collect back faces
    for f in range(F):
        a, b, cc = faces[f, 0], faces[f, 1], faces[f, 2]
        ax, bxx, cx = uvz[a, 0], uvz[b, 0], uvz[cc, 0]
        ay, byy, cy = uvz[a, 1], uvz[b, 1], uvz[cc, 1]
        area = (bxx - ax) * (cy - ay) - (byy - ay) * (cx - ax)
        # front facing <=> area < 0 (module docstring)
        if area >= 0.0:
            if area > 0.0 and not no_back:
                backs[nb] = f
                nb += 1
            continue
        if skip_front:
            continue
        x0f = np.ceil(max(min(ax, bxx, cx), fbx0))
        x1f = np.floor(min(max(ax, bxx, cx), fbx1))
        if x1f < x0f:
            continue
        y0f = np.ceil(max(min(ay, byy, cy), fby0))
        y1f = np.floor(min(max(ay, byy, cy), fby1))
        if y1f < y0f:
            continue
        x0, x1, y0, y1 = int(x0f), int(x1f), int(y0f), int(y1f)
        if mode == MODE_COMBINED:
            bit = np.uint8(1) << np.uint8(code_person[codes[f]])
            for ty in range(y0 >> 3, (y1 >> 3) + 1):
                for tx in range(x0 >> 3, (x1 >> 3) + 1):
                    tiles[ty, tx] |= bit
        _draw(uvz, a, b, cc, x0, x1, y0, y1, area, codes[f], zbuf, lbuf, 0)
    # pass 2: back faces into B~ where it can matter
    for n in range(nb):
        f = backs[n]
        a, b, cc = faces[f, 0], faces[f, 1], faces[f, 2]
        ax, bxx, cx = uvz[a, 0], uvz[b, 0], uvz[cc, 0]
        ay, byy, cy = uvz[a, 1], uvz[b, 1], uvz[cc, 1]
        x0f = np.ceil(max(min(ax, bxx, cx), gx0))
        x1f = np.floor(min(max(ax, bxx, cx), gx1))
        y0f = np.ceil(max(min(ay, byy, cy), gy0))
        y1f = np.floor(min(max(ay, byy, cy), gy1))
        if x1f < x0f or y1f < y0f:
            continue
        x0, x1, y0, y1 = int(x0f), int(x1f), int(y0f), int(y1f)
        if mode == MODE_COMBINED:
            both = False
            for ty in range(y0 >> 3, (y1 >> 3) + 1):
                for tx in range(x0 >> 3, (x1 >> 3) + 1):
                    tv = tiles[ty, tx]
                    if tv & (tv - np.uint8(1)):
                        both = True
            if not both:
                continue
        area = (bxx - ax) * (cy - ay) - (byy - ay) * (cx - ax)
        _draw(uvz, a, b, cc, x0, x1, y0, y1, area, codes[f], zbuf, lbuf, 1)
    # combine, write the crop, measure the silhouette distance
    o = offsets[i]
    bw = bx1 - bx0 + 1
    inside = 0
    extra = 0.0
    for y in range(by0, by1 + 1):
        row = o + (y - by0) * bw - bx0
        for x in range(bx0, bx1 + 1):
            if mode == MODE_CULLED:
                lab = lbuf[1, y, x] if lx0 <= x <= lx1 and ly0 <= y <= ly1 else np.uint8(0)
            else:
                lab = lbuf[0, y, x]
                if mode == MODE_COMBINED and lab != 0 and lx0 <= x <= lx1 and ly0 <= y <= ly1:
                    l2 = lbuf[1, y, x]
                    if l2 != 0 and code_person[l2] != code_person[lab]:
                        lab = l2
            out[row + x] = lab
            if want_dist and lab != 0:
                if sil[c, y, x]:
                    inside += 1
                else:
                    extra += lam[lab]
    if want_dist:
        dist_out[s, c] = (sil_area[c] - inside) + extra



@numba.njit(parallel=True, cache=True, fastmath=True)
def _render_kernel(proj, faces, codes, code_person, C, h, w, bbox, overlap, offsets, out, mode,
                   sil, sil_area, lam, dist_out, want_dist, nt):  # pragma: no cover - compiled
    S = bbox.shape[0]
    F = faces.shape[0]
    for t in numba.prange(nt):
        zbuf = np.empty((2, h, w), np.float32)  # layer 0: B (front faces), 1: B~ (back faces)
        lbuf = np.empty((2, h, w), np.uint8)
        tiles = np.empty(((h + 7) >> 3, (w + 7) >> 3), np.uint8)
        backs = np.empty(F, np.int64)
        for i in range(t, S * C, nt):
            _render_one(i, proj, faces, codes, code_person, C, bbox, overlap, offsets, out, mode, sil, sil_area,
                        lam, dist_out, want_dist, zbuf, lbuf, tiles, backs)


@dataclass
class LabelCrops:
    """Label maps of ``S`` samples x ``C`` views stored as bounding-box crops.

    ``bbox (S, C, 4)`` int32 ``x0, y0, x1, y1`` inclusive (empty when ``x1 < x0``),
    ``offsets (S*C + 1,)`` int64 into ``data`` (flat uint8); ``(h, w)`` the map size.
    ``distances (S, C)`` the Eq. 7 distance per sample and view when silhouettes were given.
    """

    data: np.ndarray
    bbox: np.ndarray
    offsets: np.ndarray
    h: int
    w: int
    distances: np.ndarray | None = None

    def crop(self, s: int, c: int) -> np.ndarray:
        C = self.bbox.shape[1]
        x0, y0, x1, y1 = self.bbox[s, c]
        i = s * C + c
        return self.data[self.offsets[i]:self.offsets[i + 1]].reshape(max(y1 - y0 + 1, 0), max(x1 - x0 + 1, 0))

    def full(self) -> np.ndarray:
        """(S, C, h, w) uint8 label maps."""
        S, C = self.bbox.shape[:2]
        out = np.zeros((S, C, self.h, self.w), np.uint8)
        for s in range(S):
            for c in range(C):
                x0, y0, x1, y1 = self.bbox[s, c]
                if x1 >= x0:
                    out[s, c, y0:y1 + 1, x0:x1 + 1] = self.crop(s, c)
        return out


def _stack_meshes(vertices, faces, face_codes):
    verts = [np.asarray(v, dtype=np.float64) for v in vertices]
    S = verts[0].shape[0] if verts[0].ndim == 3 else None
    if S is None:
        verts = [v[None] for v in verts]
        S = 1
    if any(v.shape[0] != S for v in verts):
        raise ValueError("render: every person needs the same number of samples")
    allv = np.ascontiguousarray(np.concatenate(verts, axis=1))
    off = np.cumsum([0] + [v.shape[1] for v in verts])[:-1]
    allf = np.ascontiguousarray(np.concatenate([np.asarray(f, np.int64) + o for f, o in zip(faces, off)]).astype(np.int32))
    allc = np.ascontiguousarray(np.concatenate([np.asarray(c) for c in face_codes]).astype(np.uint8))
    if len(allc) != len(allf):
        raise ValueError("render: face_codes must match faces")
    return allv, allf, allc


def render_crops(cameras, vertices, faces, face_codes, *, intersection: bool = True, layer: str | None = None,
                 silhouettes: np.ndarray | None = None, lam: np.ndarray | None = None) -> LabelCrops:
    """Render label maps of ``S`` samples into every camera, stored as crops.

    cameras : cameras at the output resolution (e.g. :func:`scaled_cameras`).
    vertices : per person ``(S, V_k, 3)`` (or ``(V_k, 3)`` for one sample), world metres.
    faces : per person ``(F_k, 3)`` indices into that person's vertices.
    face_codes : per person ``(F_k,)`` label codes (``label_code(k, face_parts)``).
    intersection : apply the section 4.2.2 rule (``False``: the normal projection ``B``).
    layer : ``"normal"`` (``B``) or ``"culled"`` (``B~``) returns that raw layer instead.
    silhouettes : optional ``(C, h, w)`` bool foreground; with it ``distances (S, C)`` holds
        ``d(F_v, B_v) = #(F & ~B) + sum_i lam[B_i] [B_i fg & F_i bg]`` (Eq. 7).
    lam : ``(31,)`` weight per code (index 0 unused); default all ones.
    """
    cams = pack_cameras(cameras)
    C = len(cameras)
    h, w = cameras[0].height, cameras[0].width
    if any((c.height, c.width) != (h, w) for c in cameras):
        raise ValueError("render: all cameras must share one image size")
    mode = MODE_COMBINED if intersection else MODE_NORMAL
    if layer is not None:
        mode = _LAYERS[layer]
    V, Fc, codes = _stack_meshes(vertices, faces, face_codes)
    S = V.shape[0]
    V = V.astype(np.float32)
    want = silhouettes is not None
    if want:
        sil = np.ascontiguousarray(np.asarray(silhouettes, dtype=bool).reshape(C, h, w)).view(np.uint8)
        sil_area = sil.reshape(C, -1).sum(1).astype(np.float64)
    else:
        sil = np.zeros((1, 1, 1), np.uint8)
        sil_area = np.zeros(C)
    lam_arr = np.ones(N_CODES + 1, np.float64) if lam is None else np.asarray(lam, np.float64).reshape(N_CODES + 1)
    nt = numba.get_num_threads()
    # projections are kept for a chunk of samples only (bounded memory, one projection each)
    chunk = max(1, min(S, int(PROJ_CHUNK_BYTES // max(1, C * V.shape[1] * 16))))
    parts = []
    proj = np.empty((chunk * C, V.shape[1], 4), np.float32)
    vstart = np.cumsum([0] + [np.shape(v)[-2] for v in vertices]).astype(np.int64)
    for a in range(0, S, chunk):
        Vc = V[a:a + chunk]
        n = Vc.shape[0]
        bbox = np.empty((n, C, 4), np.int32)
        overlap = np.empty((n, C, 4), np.float32)
        _project_kernel(Vc, cams, h, w, bbox, proj, vstart, overlap, nt)
        areas = (np.maximum(bbox[..., 2] - bbox[..., 0] + 1, 0).astype(np.int64)
                 * np.maximum(bbox[..., 3] - bbox[..., 1] + 1, 0))
        offsets = np.zeros(n * C + 1, np.int64)
        np.cumsum(areas.ravel(), out=offsets[1:])
        data = np.empty(int(offsets[-1]), np.uint8)
        dist = np.zeros((n, C), np.float64)
        _render_kernel(proj, Fc, codes, CODE_PERSON, C, h, w, bbox, overlap, offsets, data, mode, sil, sil_area, lam_arr,
                       dist, want, nt)
        parts.append((data, bbox, offsets, dist))
    if len(parts) == 1:
        data, bbox, offsets, dist = parts[0]
    else:
        data = np.concatenate([p[0] for p in parts])
        bbox = np.concatenate([p[1] for p in parts])
        base = np.cumsum([0] + [p[2][-1] for p in parts])
        offsets = np.concatenate([p[2][:-1] + o for p, o in zip(parts, base[:-1])] + [base[-1:]])
        dist = np.concatenate([p[3] for p in parts])
    return LabelCrops(data, bbox, offsets, h, w, dist if want else None)


def render_labels(cameras, vertices, faces, face_codes, intersection: bool = True, layer: str | None = None) -> np.ndarray:
    """``(S, C, h, w)`` uint8 label maps (codes as in the module docstring); arguments as
    :func:`render_crops`."""
    return render_crops(cameras, vertices, faces, face_codes, intersection=intersection, layer=layer).full()


@numba.njit(parallel=True, cache=True)
def _accumulate_kernel(data, offsets, bbox, weights, acc):  # pragma: no cover - compiled
    S, C = bbox.shape[0], bbox.shape[1]
    for c in numba.prange(C):
        for s in range(S):
            wt = weights[s]
            if wt == 0.0:
                continue
            x0, y0, x1, y1 = bbox[s, c, 0], bbox[s, c, 1], bbox[s, c, 2], bbox[s, c, 3]
            if x1 < x0:
                continue
            o = offsets[s * C + c]
            bw = x1 - x0 + 1
            for y in range(y0, y1 + 1):
                row = o + (y - y0) * bw
                for x in range(x0, x1 + 1):
                    lab = data[row + x - x0]
                    if lab != 0:
                        acc[c, y, x, lab - 1] += wt


def accumulate(crops: LabelCrops, weights: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``sum_n w_n [B_n = code]`` per view, pixel and code: ``(C, h, w, 30)`` float32 (Eq. 9)."""
    S, C = crops.bbox.shape[:2]
    if out is None:
        out = np.zeros((C, crops.h, crops.w, N_CODES), np.float32)
    _accumulate_kernel(crops.data, crops.offsets, crops.bbox, np.asarray(weights, np.float32), out)
    return out
