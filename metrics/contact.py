"""Contact and interpenetration of the two bodies.

Interpenetration (:func:`penetration_depth_mm`)
-----------------------------------------------
A thin wrapper around :func:`mhhi.contact.interpenetration` (read its module docstring for
the method): per frame, the largest distance by which a vertex of one mesh lies inside the
other (both directions), 0 when the meshes do not interpenetrate. The inside test is the
normal test confirmed by the generalised winding number of the other (closed) mesh
(:func:`mhhi.geometry.winding_numbers`, inside when >= 0.5). Accuracy: the distance of
a vertex to the other surface is measured to the other mesh's nearest vertex or face
centroid, an over-estimate by at most about half an edge length (a few mm on 7.5k-vertex
bodies; within 3 mm on two radius-0.1 m icospheres of subdivision 3 overlapping by 5 cm).
The same function scores the estimated meshes (``penetration_*_mm``) and the ground-truth
surfaces (``gt_penetration_*_mm``: the performers' surfaces ``seq.gt.surfaces`` with their
faces), so the two stand side by side.

Region contacts (:class:`BodyPair`, Hi4D / BUDDI style)
--------------------------------------------------------
The regions are the 15 body parts (:data:`mhhi.skeleton.PARTS`); a vertex's region is its
body part (``vertex_parts``: its largest skinning weight). Region ``p`` of body A and region
``q`` of body B are *in contact* in frame ``t`` when some vertex of A in ``p`` and some
vertex of B in ``q`` are within the contact distance ``tau`` (default :data:`CONTACT_DISTANCE`
= 0.02 m, Euclidean, ``<=``):

    C_t = {(p, q) : min_{a in A_p, b in B_q} ||a - b|| <= tau}     (ordered: A's part, B's part)

measured between vertices (a vertex sample of the surfaces: two surfaces touching between
their vertices are seen as up to about half an edge apart, ~7 mm on 7.5k-vertex bodies). The
*contact point* of a region pair is the midpoint ``(a* + b*) / 2`` of its closest vertex pair
``(a*, b*) = argmin_{a in A_p, b in B_q} ||a - b||`` (defined whether or not the pair is in
contact). All pairs within ``tau`` come from one ``scipy.spatial.cKDTree.sparse_distance_matrix``
per frame between the vertices of A and B near each other's bounding box.

Scores (:func:`contact_counts`, :func:`contact_point_distances`), with ``G_t`` the ground
truth's contacts and ``E_t`` the estimate's:

* ``TP = sum_t |G_t & E_t|``, ``FP = sum_t |E_t - G_t|``, ``FN = sum_t |G_t - E_t|``, pooled over
  the frames (a frame with no contact on either side adds nothing); precision ``TP / (TP + FP)``,
  recall ``TP / (TP + FN)``, F1 ``2 TP / (2 TP + FP + FN)``; each NaN where its denominator is 0
  (precision: the estimate has no contact anywhere; F1: no contact anywhere on either side).
  Such a run still gets its summary row, with the value NaN (shown as a dash).
* contact distance: for every true contact ``(t, p, q)``, ``(p, q)`` in ``G_t``, the distance
  between the estimate's and the ground truth's contact point of ``(p, q)`` in frame ``t``;
  ``contact_distance_mm`` is 1000 x their mean (NaN when the ground truth has no contact).
* contact frames (:func:`contact_frames`): the frames with ``G_t`` non-empty; the
  ``<metric>@contact`` entries of the registry average a metric over those frames only.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from scipy.spatial import cKDTree

from mhhi.contact import interpenetration
from mhhi.skeleton import N_PARTS

__all__ = ["penetration_depth_mm", "CONTACT_DISTANCE", "BodyPair", "RegionContacts", "contact_counts",
           "contact_point_distances", "contact_frames"]

#: Default contact distance (metres): two regions touch when vertices of them are this close.
CONTACT_DISTANCE = 0.02


def _mesh(faces, verts, fname: str, vname: str) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(faces)
    v = np.asarray(verts, dtype=np.float64)
    fn = "penetration_depth_mm"
    if v.ndim != 3 or v.shape[-1] != 3 or v.shape[1] == 0:
        raise ValueError(f"{fn}: {vname} must have shape (T, V, 3) with V >= 1, got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0 or not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"{fn}: {fname} must be an (F, 3) integer triangle array, got shape {f.shape} dtype {f.dtype}")
    if f.min() < 0 or f.max() >= v.shape[1]:
        raise ValueError(f"{fn}: {fname} indices must lie in [0, {v.shape[1] - 1}] ({vname} has V = {v.shape[1]}), got [{f.min()}, {f.max()}]")
    return f, v


def penetration_depth_mm(verts_a: np.ndarray, verts_b: np.ndarray, *, faces_a: np.ndarray, faces_b: np.ndarray) -> np.ndarray:
    """Per-frame interpenetration depth of two meshes, millimetres.

    verts_a, verts_b : (T, Va, 3) / (T, Vb, 3) posed vertices, metres, same T (the two
        estimated meshes, or the two ground-truth surfaces: the measure compares no pair of
        estimate and ground truth);
    faces_a, faces_b : (F, 3) int triangles (consistently oriented, outward normals -- the
        inside test uses the normals).
    ``depth[t] = 1000 * max over vertices p of either mesh lying inside the other mesh of the
    distance from p to the other surface`` (0 when no vertex is inside), computed by
    :func:`mhhi.contact.interpenetration`. Returns (T,) float64, >= 0.
    """
    fa, va = _mesh(faces_a, verts_a, "faces_a", "verts_a")
    fb, vb = _mesh(faces_b, verts_b, "faces_b", "verts_b")
    if va.shape[0] != vb.shape[0]:
        raise ValueError(f"penetration_depth_mm: verts_a and verts_b must have the same number of frames, got {va.shape[0]} and {vb.shape[0]}")
    if va.shape[0] == 0:
        return np.zeros(0)
    depth, _ = interpenetration(SimpleNamespace(faces=fa), va, SimpleNamespace(faces=fb), vb)
    return 1000.0 * depth


@dataclass(frozen=True)
class RegionContacts:
    """Region contacts of a :class:`BodyPair` at one contact distance (module docstring).

    pairs : (T, P, P) bool, ``pairs[t, p, q]``: region p of A touches region q of B (P = 15);
    points : (T, P, P, 3) float64 metres, the contact point of each touching pair (NaN elsewhere);
    vertices_a, vertices_b : per frame the indices of A's (B's) vertices within the contact
        distance of the other body (the contact vertices).
    """

    pairs: np.ndarray
    points: np.ndarray
    vertices_a: list
    vertices_b: list

    @property
    def frames(self) -> np.ndarray:
        """(T,) bool: frames with at least one touching region pair."""
        return self.pairs.any(axis=(1, 2))


@dataclass(eq=False)
class BodyPair:
    """Two bodies over frames, as vertex samples with a body part per vertex.

    verts_a, verts_b : (T, Va, 3) / (T, Vb, 3) float64 metres, same T;
    parts_a, parts_b : (Va,) / (Vb,) int body part 0..14 of each vertex, or None when the
        vertices have no parts (then every contact score of the pair is NaN).
    Contacts are computed once per contact distance and cached on the object.
    """

    verts_a: np.ndarray
    parts_a: np.ndarray | None
    verts_b: np.ndarray
    parts_b: np.ndarray | None
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.verts_a = np.asarray(self.verts_a, dtype=np.float64)
        self.verts_b = np.asarray(self.verts_b, dtype=np.float64)
        for v, name in ((self.verts_a, "verts_a"), (self.verts_b, "verts_b")):
            if v.ndim != 3 or v.shape[2] != 3:
                raise ValueError(f"BodyPair: {name} must be (T, V, 3), got {v.shape}")
        if len(self.verts_a) != len(self.verts_b):
            raise ValueError(f"BodyPair: verts_a has {len(self.verts_a)} frames, verts_b {len(self.verts_b)}")
        for k, v in (("parts_a", self.verts_a), ("parts_b", self.verts_b)):
            parts = getattr(self, k)
            if parts is None:
                continue
            parts = np.asarray(parts, dtype=np.int64)
            if parts.shape != (v.shape[1],) or (parts.size and (parts.min() < 0 or parts.max() >= N_PARTS)):
                raise ValueError(f"BodyPair: {k} must be ({v.shape[1]},) body parts in 0..{N_PARTS - 1}, got shape {parts.shape}")
            setattr(self, k, parts)

    @property
    def n_frames(self) -> int:
        return len(self.verts_a)

    @property
    def has_parts(self) -> bool:
        return self.parts_a is not None and self.parts_b is not None

    def contacts(self, distance: float = CONTACT_DISTANCE) -> RegionContacts:
        """The region contacts at ``distance`` metres (module docstring), cached."""
        distance = _distance(distance)
        hit = self._cache.get(distance)
        if hit is None:
            hit = self._cache[distance] = self._contacts(distance)
        return hit

    def _contacts(self, tau: float) -> RegionContacts:
        T, P = self.n_frames, N_PARTS
        pairs = np.zeros((T, P, P), dtype=bool)
        points = np.full((T, P, P, 3), np.nan)
        va_idx, vb_idx = [], []
        none = np.zeros(0, dtype=np.int64)
        for t in range(T):
            i, j, d = _close_pairs(self.verts_a[t], self.verts_b[t], tau)
            va_idx.append(np.unique(i) if i.size else none)
            vb_idx.append(np.unique(j) if j.size else none)
            if not i.size or not self.has_parts:
                continue
            ids = self.parts_a[i] * P + self.parts_b[j]
            order = np.lexsort((d, ids))                       # by region pair, nearest first
            first = order[np.r_[True, ids[order][1:] != ids[order][:-1]]]
            p, q = np.divmod(ids[first], P)
            pairs[t, p, q] = True
            points[t, p, q] = 0.5 * (self.verts_a[t, i[first]] + self.verts_b[t, j[first]])
        return RegionContacts(pairs, points, va_idx, vb_idx)

    def contact_points(self, t: int, regions: np.ndarray, distance: float = CONTACT_DISTANCE) -> np.ndarray:
        """(K, 3) contact points of the region pairs ``regions`` (K, 2) = (part of A, part of B)
        in frame ``t``: the midpoint of each pair's closest vertex pair, touching or not (NaN
        for a region without vertices)."""
        c = self.contacts(distance)
        out = np.full((len(regions), 3), np.nan)
        trees: dict[int, cKDTree] = {}
        for k, (p, q) in enumerate(np.asarray(regions, dtype=np.int64).reshape(-1, 2)):
            if c.pairs[t, p, q]:          # touching: its closest pair is among the pairs within tau
                out[k] = c.points[t, p, q]
                continue
            a = self.verts_a[t, self.parts_a == p]
            b_sel = self.parts_b == q
            if not len(a) or not b_sel.any():
                continue
            if q not in trees:
                trees[q] = cKDTree(self.verts_b[t, b_sel])
            d, j = trees[q].query(a, k=1)
            m = int(np.argmin(d))
            out[k] = 0.5 * (a[m] + self.verts_b[t, b_sel][j[m]])
        return out


def _distance(distance) -> float:
    tau = float(distance)
    if not (np.isfinite(tau) and tau >= 0):
        raise ValueError(f"contact distance must be finite and >= 0 metres, got {distance!r}")
    return tau


def _close_pairs(a: np.ndarray, b: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All vertex pairs ``(i, j)`` with ``||a[i] - b[j]|| <= tau`` and their distances. Only the
    vertices inside the other body's bounding box grown by ``tau`` can be such pairs, so the
    KD-trees hold those only."""
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    if not len(a) or not len(b):
        return empty
    sa = np.flatnonzero(np.all((a >= b.min(0) - tau) & (a <= b.max(0) + tau), axis=1))
    sb = np.flatnonzero(np.all((b >= a.min(0) - tau) & (b <= a.max(0) + tau), axis=1))
    if not sa.size or not sb.size:
        return empty
    r = cKDTree(a[sa]).sparse_distance_matrix(cKDTree(b[sb]), tau, output_type="ndarray")
    return sa[r["i"]], sb[r["j"]], r["v"].astype(np.float64)


def _check_pairs(gt: BodyPair, estimate: BodyPair, fn: str) -> None:
    if not isinstance(gt, BodyPair) or not isinstance(estimate, BodyPair):
        raise ValueError(f"{fn}: gt and estimate must be BodyPair objects, got {type(gt).__name__}, {type(estimate).__name__}")
    if gt.n_frames != estimate.n_frames:
        raise ValueError(f"{fn}: the ground truth has {gt.n_frames} frames, the estimate {estimate.n_frames}")


def contact_counts(gt: BodyPair, estimate: BodyPair, *, distance: float = CONTACT_DISTANCE) -> np.ndarray:
    """(T, 3) float64 per frame ``(TP, FP, FN)`` of the estimate's region contacts against the
    ground truth's: ``|G_t & E_t|, |E_t - G_t|, |G_t - E_t|`` (module docstring). Their pooled
    sums give precision, recall and F1 (reductions ``pooled_precision``, ``pooled_recall``,
    ``pooled_f1``). Rows are NaN when either pair has no vertex parts."""
    _check_pairs(gt, estimate, "contact_counts")
    T = gt.n_frames
    if not (gt.has_parts and estimate.has_parts):
        return np.full((T, 3), np.nan)
    g, e = gt.contacts(distance).pairs, estimate.contacts(distance).pairs
    tp = (g & e).sum(axis=(1, 2))
    fp = (e & ~g).sum(axis=(1, 2))
    fn = (g & ~e).sum(axis=(1, 2))
    return np.stack([tp, fp, fn], axis=1).astype(np.float64)


def contact_point_distances(gt: BodyPair, estimate: BodyPair, *, distance: float = CONTACT_DISTANCE) -> np.ndarray:
    """(T, 225) float64 metres: for each frame and region pair ``(p, q)`` (index ``15 p + q``)
    in contact in the ground truth, the distance between the estimate's contact point of
    ``(p, q)`` (its closest vertex pair's midpoint, touching or not) and the ground truth's;
    NaN for the pairs not in contact in the ground truth (and everywhere without parts)."""
    _check_pairs(gt, estimate, "contact_point_distances")
    T, P = gt.n_frames, N_PARTS
    out = np.full((T, P * P), np.nan)
    if not (gt.has_parts and estimate.has_parts):
        return out
    c = gt.contacts(distance)
    for t in range(T):
        p, q = np.nonzero(c.pairs[t])
        if not p.size:
            continue
        est = estimate.contact_points(t, np.stack([p, q], axis=1), distance)
        out[t, p * P + q] = np.linalg.norm(est - c.points[t, p, q], axis=1)
    return out


def contact_frames(gt: BodyPair, *, distance: float = CONTACT_DISTANCE) -> np.ndarray:
    """(T,) bool: the frames in which the ground truth has a region-pair contact (with parts)
    or, without vertex parts, any pair of vertices within ``distance``."""
    if not isinstance(gt, BodyPair):
        raise ValueError(f"contact_frames: gt must be a BodyPair, got {type(gt).__name__}")
    c = gt.contacts(distance)
    if gt.has_parts:
        return c.frames
    return np.array([len(v) > 0 for v in c.vertices_a], dtype=bool)
