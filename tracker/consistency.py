"""Occlusion-aware consistency error of a pose against the segmentation (Liu et al. 2011, Eq. 11).

For person ``k`` and view ``v`` let ``F_v^k`` be the segmented mask of the person (``labels ==
k + 1``), ``B_v^k`` the projection of person ``k``'s model *alone* in the candidate pose
(z-buffered part labels, :func:`mhhi.tracker.label_raster.render_crops`, no other person) and
``J_v^k`` the parts of person ``k`` visible in view ``v`` in the previous frame's estimate
(:func:`visible_parts`). Eq. (11)::

    E^v = 1/area(F_v^k)  sum_i g(F_i, B_i)             g = 1 where F fg and B bg
        + 1/area(J_v^k)  sum_i sum_{j in J} f_j(B_i, F_i)   f_j = 1 where B shows part j, F bg

Definitions used here (the paper leaves them open):

* ``area(F_v^k)`` is the number of pixels of ``F_v^k``;
* ``area(J_v^k)`` is the projected area of the visible parts *in the candidate pose*: the
  number of pixels of ``B_v^k`` that show a part of ``J_v^k``. Both terms are then fractions in
  ``[0, 1]`` (the share of the silhouette the model misses, the share of the model's visible
  parts that falls outside the silhouette), so ``E^v`` lies in ``[0, 2]``;
* ``F`` background in ``f_j``: by default (``other="ignore"``) a model pixel counts as outside
  only where the segmentation shows *background*; pixels of the other person weigh 0 (a visible
  part may be partly behind the other person). The literal reading ``other="background"``
  ("not labelled k") gives the ground-truth pose of a heavily occluded person an error of
  ~0.13 on the test sequence (vs 0.014), which no threshold could separate from wrong poses;
* a view where ``F_v^k`` is empty and no part is visible is skipped; with ``F`` empty the first
  term is 0, with no visible part projected the second is 0;
* the error of a pose is the **mean** of ``E^v`` over the counted views, so the threshold of
  :func:`needs_global` does not depend on the number of cameras.

Occlusions. Parts hidden in the previous frame (not in ``J``) are not penalised where they fall
outside the silhouette (they may be behind the other person); hidden parts still help to cover
``F`` through ``g``. This is the paper's measure; nothing else is masked.

Resolution. The candidates are rendered at a reduced resolution (``scale`` times the cameras'
size, ``Camera.scaled``; default :data:`DEFAULT_SCALE`); the segmentation is reduced to the
same grid by taking, per render pixel, the full-resolution pixel that contains its centre
(``sampling="nearest"``, exact for ``scale = 1/n``, n odd: 1/3 for 324x243, 1/9 for 1296x972).
``sampling="area"`` (``cv2.INTER_AREA`` coverage fractions, ``g = F_i [B_i bg]``,
``f_j = [B_i = j] (1 - F_i)``) is available but raises the floor (see below).
The model is a decimated mesh (:func:`mhhi.tracker.coarse_mesh.coarse_mesh`, ``cell_m``, default
:data:`DEFAULT_CELL_M`; skinning the subset is exact).

Threshold. :data:`DEFAULT_THRESHOLD` = 0.03 (mean over views; :func:`needs_global`). On the
``small`` test sequence (4 views 324x243, rendered at 108x81) the ground-truth pose scores
0.005 (A) and 0.014 (B, largely occluded) against the ground-truth labels; a limb DOF off by
20 degrees scores 0.038-0.23, the body shifted by 10 cm 0.3-0.6 (tests/tracker/test_pose_global.py).
The nearest-pixel reduction of the labels matters: with area-averaged labels the boundary
pixels alone give the ground truth ~0.08 (thin limbs at 108x81).

Floor. Against a real segmentation (background-subtracted silhouettes, MRF labels) a pose
that tracks well does not score near 0, because the silhouettes' own errors count in both
terms. A fixed threshold is then either below that floor (the global search runs on every
frame, at several times the tracker's cost, for no gain) or too high to see a lost limb. :func:`needs_global` therefore
compares the error with ``floor + threshold``, where the tracker's floor is the median of the
person's recent errors (:func:`error_floor`): stuck means clearly worse than this person's
usual fit on this sequence, by the margin a limb 20 degrees off adds on clean labels.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numba
import numpy as np

from mhhi.actor import Actor
from mhhi.skeleton import N_PARTS

from .coarse_mesh import CoarseMesh, coarse_mesh
from .label_raster import label_code, render_crops, render_labels, scaled_cameras

#: Render scale of the candidates relative to the cameras (324x243 -> 108x81).
DEFAULT_SCALE = 1.0 / 3.0
#: Vertex clustering cell of the decimated model (metres).
DEFAULT_CELL_M = 0.03
#: Mean-over-views Eq. 11 error above which the local optimisation is deemed stuck.
DEFAULT_THRESHOLD = 0.03
#: A part is visible in a view when the previous estimate shows at least this many of its pixels
#: (at the render resolution).
DEFAULT_MIN_PIXELS = 4
#: Meaning of "F background" in f_j (module docstring).
DEFAULT_OTHER = "ignore"


#: Number of recent frames whose errors give the floor (:func:`error_floor`).
DEFAULT_FLOOR_WINDOW = 50


def needs_global(error: float, threshold: float = DEFAULT_THRESHOLD, floor: float = 0.0) -> bool:
    """True when the consistency error (mean of Eq. 11 over views) exceeds ``floor +
    threshold``: the local optimisation is stuck and the global search
    (:mod:`mhhi.tracker.pose_global`) should run. ``floor`` is the error a good fit reaches on these
    labels (:func:`error_floor`; 0 for exact labels); a negative ``threshold`` below ``-floor``
    makes every error count as stuck."""
    return bool(error > floor + threshold)


def error_floor(history, window: int = DEFAULT_FLOOR_WINDOW) -> float:
    """The median of the last ``window`` errors of ``history`` (a person's accepted poses, the
    initial pose first), or 0.0 for an empty history.

    The median, not the mean or the minimum: one bad frame does not raise it, one lucky frame
    does not lower it. The window bounds how fast it follows a slow change of the
    silhouettes' quality (a person walking into a view's shadow)."""
    if window < 1:
        raise ValueError(f"error_floor: window must be >= 1, got {window}")
    h = list(history)[-window:]
    return float(np.median(h)) if h else 0.0


def _mesh_of(model, cell_m) -> CoarseMesh:
    if isinstance(model, CoarseMesh):
        return model
    if isinstance(model, Actor):
        return coarse_mesh(model, cell_m)
    raise TypeError("model must be an Actor or a CoarseMesh")


def _reduce(mask: np.ndarray, h: int, w: int, sampling: str = "nearest") -> np.ndarray:
    """A full-resolution mask on the ``(h, w)`` render grid: ``"nearest"`` takes the pixel that
    contains each render pixel's centre (``p = (p' + 0.5) / s - 0.5``, rounded; the exact centre
    for ``s = 1/n``, n odd), ``"area"`` the coverage fraction (``cv2.INTER_AREA``)."""
    m = np.asarray(mask, np.float32)
    H, W = m.shape
    if (H, W) == (h, w):
        return m
    if sampling == "area":
        return cv2.resize(m, (w, h), interpolation=cv2.INTER_AREA)
    ys = np.clip(np.rint((np.arange(h) + 0.5) * H / h - 0.5).astype(np.int64), 0, H - 1)
    xs = np.clip(np.rint((np.arange(w) + 0.5) * W / w - 0.5).astype(np.int64), 0, W - 1)
    return np.ascontiguousarray(m[ys][:, xs])


# ----------------------------------------------------------------------------- visibility

def visible_parts_from_codes(code_maps: np.ndarray, person: int, min_pixels: int = DEFAULT_MIN_PIXELS) -> np.ndarray:
    """``(C, 15)`` bool: parts of ``person`` (0 = A, 1 = B) with at least ``min_pixels`` pixels in
    z-buffered label-code maps ``(C, h, w)`` (codes ``k * 15 + part + 1``)."""
    maps = np.asarray(code_maps)
    out = np.zeros((maps.shape[0], N_PARTS), bool)
    for c in range(maps.shape[0]):
        cnt = np.bincount(maps[c].ravel(), minlength=2 * N_PARTS + 1)
        out[c] = cnt[person * N_PARTS + 1:(person + 1) * N_PARTS + 1] >= min_pixels
    return out


def visible_parts(actors, poses, cameras, *, scale: float = DEFAULT_SCALE, cell_m: float | None = DEFAULT_CELL_M,
                  min_pixels: int = DEFAULT_MIN_PIXELS) -> np.ndarray:
    """``(K, C, 15)`` bool: the sets ``J_v^k`` from a z-buffered render of all persons'
    (previous) estimates ``poses (K, 39)`` (nearest surface wins, no intersection rule) at
    ``scale``; a part is visible in a view when at least ``min_pixels`` of its pixels show."""
    meshes = [_mesh_of(a, cell_m) for a in actors]
    cams = scaled_cameras(cameras, scale)
    verts = [m.actor.skin(np.asarray(p, np.float64))[None] for m, p in zip(meshes, poses)]
    codes = [label_code(k, m.face_parts).astype(np.uint8) for k, m in enumerate(meshes)]
    maps = render_labels(cams, verts, [m.faces for m in meshes], codes, intersection=False)[0]
    return np.stack([visible_parts_from_codes(maps, k, min_pixels) for k in range(len(meshes))])


# ----------------------------------------------------------------------------- target

@dataclass
class ConsistencyTarget:
    """The segmentation of one person prepared for Eq. 11 at the render resolution.

    ``cameras`` scaled cameras; ``fg (C, h, w)`` float32 coverage of ``F_v^k``; ``nb (C, h, w)``
    float32 weight of a model pixel outside the silhouette in ``f_j`` (``1 - F``, or 0 also on the
    other person with ``other="ignore"``); ``area_f (C,)``; ``visible (C, 15)`` the sets ``J``."""

    cameras: list
    fg: np.ndarray
    nb: np.ndarray
    area_f: np.ndarray
    visible: np.ndarray
    person: int


def prepare_target(labels, person: int, cameras, visible, *, scale: float = DEFAULT_SCALE,
                   other: str = DEFAULT_OTHER, sampling: str = "nearest") -> ConsistencyTarget:
    """labels: per view ``(H, W)`` person labels (0 bg, 1 = A, 2 = B) at the cameras' size;
    person: 0 = A, 1 = B; visible: ``(C, 15)`` bool (``visible_parts(...)[person]``)."""
    if other not in ("background", "ignore"):
        raise ValueError("other must be 'background' or 'ignore'")
    cams = scaled_cameras(cameras, scale)
    h, w = cams[0].height, cams[0].width
    fg, nb = [], []
    for lab in labels:
        lab = np.asarray(lab)
        f = _reduce(lab == person + 1, h, w, sampling)
        fg.append(f)
        if other == "ignore":
            nb.append(_reduce(lab == 0, h, w, sampling))
        else:
            nb.append(1.0 - f)
    fg = np.ascontiguousarray(np.stack(fg), np.float32)
    nb = np.ascontiguousarray(np.stack(nb), np.float32)
    vis = np.asarray(visible, bool).reshape(len(cams), N_PARTS)
    return ConsistencyTarget(cams, fg, nb, fg.reshape(len(cams), -1).sum(1).astype(np.float64), vis, person)


@numba.njit(parallel=True, cache=True)
def _terms_kernel(data, offsets, bbox, fg, nb, jcode, out):  # pragma: no cover - compiled
    """out (S, C, 3): sum of F under model pixels, sum over visible-part model pixels of the
    outside weight, number of visible-part model pixels."""
    S, C = bbox.shape[0], bbox.shape[1]
    for i in numba.prange(S * C):
        s = i // C
        c = i % C
        x0, y0, x1, y1 = bbox[s, c, 0], bbox[s, c, 1], bbox[s, c, 2], bbox[s, c, 3]
        inside = 0.0
        fsum = 0.0
        aj = 0.0
        if x1 >= x0:
            o = offsets[i]
            bw = x1 - x0 + 1
            for y in range(y0, y1 + 1):
                row = o + (y - y0) * bw - x0
                for x in range(x0, x1 + 1):
                    lab = data[row + x]
                    if lab != 0:
                        inside += fg[c, y, x]
                        if jcode[c, lab]:
                            aj += 1.0
                            fsum += nb[c, y, x]
        out[s, c, 0] = inside
        out[s, c, 1] = fsum
        out[s, c, 2] = aj


def consistency_errors(model, poses_or_vertices, target: ConsistencyTarget, *, cell_m: float | None = DEFAULT_CELL_M,
                       per_view: bool = False) -> np.ndarray:
    """Eq. 11 for a batch: ``(S,)`` mean over views (``(S, C)`` per view with ``per_view``; views
    that are not counted are NaN there).

    model: an :class:`~mhhi.actor.Actor` (decimated with ``cell_m``) or a
    :class:`~mhhi.tracker.coarse_mesh.CoarseMesh`; poses_or_vertices: ``(S, 39)`` / ``(39,)`` poses or
    ``(S, V', 3)`` / ``(V', 3)`` vertices of that mesh."""
    mesh = _mesh_of(model, cell_m)
    x = np.asarray(poses_or_vertices, np.float64)
    if x.shape[-1] == 39 and x.ndim <= 2:
        verts = mesh.actor.skin(np.atleast_2d(x))
    else:
        verts = x[None] if x.ndim == 2 else x
    if verts.shape[1] != len(mesh.vertex_ids):
        raise ValueError(f"vertices must be (S, {len(mesh.vertex_ids)}, 3) for this mesh")
    S, C = verts.shape[0], len(target.cameras)
    codes = (mesh.face_parts + 1).astype(np.uint8)  # one person: code = part + 1
    crops = render_crops(target.cameras, [verts], [mesh.faces], [codes], intersection=False)
    jcode = np.zeros((C, N_PARTS + 1), np.bool_)
    jcode[:, 1:] = target.visible
    terms = np.empty((S, C, 3), np.float64)
    _terms_kernel(crops.data, crops.offsets, crops.bbox, target.fg, target.nb, jcode, terms)
    area_f = target.area_f[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        e1 = np.where(area_f > 0, (area_f - terms[..., 0]) / np.maximum(area_f, 1e-12), 0.0)
        e2 = np.where(terms[..., 2] > 0, terms[..., 1] / np.maximum(terms[..., 2], 1.0), 0.0)
    counted = (target.area_f > 0) | target.visible.any(1)
    ev = np.where(counted[None, :], e1 + e2, np.nan)
    if per_view:
        return ev
    if not counted.any():
        return np.zeros(S)
    return np.nanmean(ev[:, counted], axis=1)


#: A part is stuck when more than this share of its visible model pixels lies outside the
#: silhouette (:func:`stuck_parts`): above what the worst part (feet and hands, thin at the
#: render resolution) of a well-tracked person has, below what a limb left off its image has.
DEFAULT_STUCK_FRACTION = 0.4


def part_outside_fractions(model, pose: np.ndarray, target: ConsistencyTarget, *,
                           cell_m: float | None = DEFAULT_CELL_M) -> np.ndarray:
    """``(15,)`` per part ``j`` the share of its model pixels, over the views where it is
    visible (``j in J_v^k``), that fall outside the silhouette: Eq. 11's ``f_j`` term split by
    part, ``sum_v sum_i f_j(B_i, F_i) / sum_v #{i: B_i = j}``; NaN for a part with no counted
    pixel. One pose."""
    mesh = _mesh_of(model, cell_m)
    verts = mesh.actor.skin(np.asarray(pose, np.float64)[None])
    codes = (mesh.face_parts + 1).astype(np.uint8)
    crops = render_crops(target.cameras, [verts], [mesh.faces], [codes], intersection=False)
    out_sum = np.zeros(N_PARTS)
    count = np.zeros(N_PARTS)
    for c in range(len(target.cameras)):
        x0, y0, x1, y1 = crops.bbox[0, c]
        if x1 < x0:
            continue
        lab = crops.crop(0, c).astype(np.int64)
        nb = target.nb[c, y0:y1 + 1, x0:x1 + 1]
        keep = (lab > 0) & target.visible[c][np.maximum(lab - 1, 0)]
        part = lab[keep] - 1
        count += np.bincount(part, minlength=N_PARTS)
        out_sum += np.bincount(part, weights=nb[keep], minlength=N_PARTS)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, out_sum / np.maximum(count, 1), np.nan)


def stuck_parts(fractions: np.ndarray, threshold: float = DEFAULT_STUCK_FRACTION) -> tuple[int, ...]:
    """Indices of the parts whose outside share (:func:`part_outside_fractions`) exceeds
    ``threshold``: where the global search should look (a lost forearm, a kicked leg)."""
    f = np.asarray(fractions, np.float64)
    return tuple(int(j) for j in np.flatnonzero(np.nan_to_num(f, nan=0.0) > threshold))


def consistency_error(model, pose_or_vertices, cameras, labels, person: int, visible, *,
                      scale: float = DEFAULT_SCALE, cell_m: float | None = DEFAULT_CELL_M,
                      other: str = DEFAULT_OTHER) -> float:
    """Eq. 11 of one pose (``(39,)``) or posed mesh (``(V', 3)`` of the decimated mesh), mean over
    views. labels: per view person labels; person 0 = A, 1 = B; visible ``(C, 15)``."""
    target = prepare_target(labels, person, cameras, visible, scale=scale, other=other)
    return float(consistency_errors(model, pose_or_vertices, target, cell_m=cell_m)[0])


class ConsistencyEnergy:
    """Batched Eq. 11 as an energy ``(S, 39) -> (S,)`` for :func:`mhhi.tracker.pose_global.global_search`."""

    def __init__(self, actor: Actor, person: int, cameras, labels, visible, *, scale: float = DEFAULT_SCALE,
                 cell_m: float | None = DEFAULT_CELL_M, other: str = DEFAULT_OTHER):
        self.mesh = _mesh_of(actor, cell_m)
        self.target = prepare_target(labels, person, cameras, visible, scale=scale, other=other)
        self.n_calls = 0
        self.n_poses = 0

    def __call__(self, poses: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(np.asarray(poses, np.float64))
        self.n_calls += 1
        self.n_poses += len(p)
        return consistency_errors(self.mesh, p, self.target)
