"""Colour search over rotations the silhouettes do not constrain (an addition to the paper).

The head's twist about its own axis changes the head's silhouette in no view (a head is
nearly a solid of revolution about that axis), and the frame-to-frame SIFT matches of
section 5 are too few on a head 8-30 pixels wide to hold it: the twist drifts to its joint
limit over 100 frames (tests/tracker/test_pose_local.py).
The colours do constrain it: hair behind, face in front.

* :func:`learn_vertex_colours` learns, on the first frame (whose poses the tracker is given),
  the colour ``c_i`` of every vertex ``i``: the mean over the views where the vertex is
  visible (not hidden by its own mesh or by the other person's, z-buffer test) of the image
  colour at its projection.
* :func:`colour_cost` scores a pose by the truncated L1 colour difference, averaged over the
  visible (view, vertex) samples of the vertices the searched DOF moves::

      s(θ) = 1/|S(θ)| Σ_{(v,i) ∈ S(θ)} min( |I_v(π_v(x_i(θ))) - c_i|_1 , τ )

  where ``S(θ)`` holds the pairs whose vertex faces camera ``v`` and lies in front of the
  rest of the scene there (the person's other parts and the other person, whose depth maps
  do not depend on the searched DOF and are computed once).
* :func:`search_rotation` evaluates ``s`` on a grid of offsets of one DOF around the fitted
  pose (within the joint limits), takes the best and refines it with a parabola through its
  neighbours. The tracker (:mod:`mhhi.tracker.liu2011`, parameter ``texture_search``) runs it after
  the local and global pose estimation; the variant ``liu2011-no-texture-search`` leaves it out.

On a rendered sequence ``s`` is smallest at the true twist and rises on both sides
(tests/tracker/test_texture_search.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mhhi.geometry import vertex_normals
from mhhi.raster import depth_map
from mhhi.skinning import skin_vertices
from mhhi.skeleton import LOWER, UPPER, dof_index

from .windows import DepthWindow

__all__ = ["VertexColours", "learn_vertex_colours", "moved_vertices", "colour_cost", "search_rotation"]

#: colour differences are truncated at this (sum over RGB of 0-255 values): occluders the depth
#: test misses and specular highlights do not dominate the mean
DEFAULT_TRUNCATION = 150.0
#: a vertex is in front of the scene if within this of the depth buffer (metres)
VISIBLE_TOL_M = 0.01


@dataclass
class VertexColours:
    """Per-vertex colour model of one person: ``colours (V, 3)`` float RGB and ``known (V,)``
    bool (seen in at least one view of the learning frame)."""

    colours: np.ndarray
    known: np.ndarray


def _pixels(cam, points):
    uv = cam.project(points)
    iu = np.rint(uv[..., 0]).astype(np.int64)
    iv = np.rint(uv[..., 1]).astype(np.int64)
    inside = (iu >= 0) & (iv >= 0) & (iu < cam.width) & (iv < cam.height)
    return np.clip(iu, 0, cam.width - 1), np.clip(iv, 0, cam.height - 1), inside


def _facing(cam, points, normals):
    """Normals pointing towards the camera centre (not back-facing)."""
    return ((cam.center - points) * normals).sum(-1) > 0.0


def learn_vertex_colours(vertices: np.ndarray, faces: np.ndarray, cameras, images, occluder_depths=None) -> VertexColours:
    """Mean image colour of each vertex over the views where it is visible.

    ``vertices (V, 3)`` of the person, ``images`` per view (H, W, 3) uint8, ``occluder_depths``
    per view (H, W) depth of everything else (the other person; inf = nothing; or a
    :class:`mhhi.tracker.windows.DepthWindow`) or None. A
    vertex is visible in a view when it projects into the image, faces the camera and is
    within :data:`VISIBLE_TOL_M` of the depth buffer of its own mesh and the occluders."""
    V = np.asarray(vertices, np.float64)
    normals = vertex_normals(V, faces)
    acc = np.zeros((len(V), 3))
    cnt = np.zeros(len(V))
    for v, cam in enumerate(cameras):
        d = depth_map(cam, V, faces)
        if occluder_depths is not None and occluder_depths[v] is not None:
            o = occluder_depths[v]
            d = np.minimum(d, o.full() if isinstance(o, DepthWindow) else o)
        iu, iv, ok = _pixels(cam, V)
        z = cam.depth(V)
        ok &= _facing(cam, V, normals) & (z <= d[iv, iu] + VISIBLE_TOL_M)
        acc[ok] += np.asarray(images[v])[iv[ok], iu[ok], :3]  # index first: no full-size float copy
        cnt[ok] += 1
    return VertexColours(acc / np.maximum(cnt, 1.0)[:, None], cnt > 0)


def moved_vertices(actor, pose: np.ndarray, dof: str, *, delta: float = 0.05, skinned: np.ndarray | None = None) -> np.ndarray:
    """(V,) bool: the vertices that a small change of ``dof`` moves (its joint's subtree, with
    the blend region of the skinning weights). ``skinned``: ``actor.skin(pose)`` if already
    computed."""
    p = np.asarray(pose, np.float64).copy()
    a = actor.skin(p) if skinned is None else skinned
    p[dof_index(dof)] += delta
    return np.linalg.norm(actor.skin(p) - a, axis=1) > 1e-7


def colour_cost(vertex_batch: np.ndarray, normal_batch: np.ndarray, ids: np.ndarray, model: VertexColours, cameras,
                images, scene_depths, *, truncation: float = DEFAULT_TRUNCATION) -> tuple[np.ndarray, np.ndarray]:
    """The colour cost ``s`` (module docstring) of N poses of one person.

    ``vertex_batch (N, M, 3)`` / ``normal_batch (N, M, 3)``: positions and normals of the
    scored vertices ``ids (M,)`` in each pose; ``scene_depths`` per view (H, W) depth of the
    rest of the scene (or an object whose ``at(rows, cols)`` gives it at integer pixels).
    Vertices the model has not seen are not scored.

    Returns ``cost (N,)`` (inf where no sample is visible) and ``count (N,)`` samples."""
    X = np.asarray(vertex_batch, np.float64)
    Nn = np.asarray(normal_batch, np.float64)
    known = model.known[ids]
    target = model.colours[ids]
    total = np.zeros(len(X))
    count = np.zeros(len(X))
    for v, cam in enumerate(cameras):
        iu, iv, ok = _pixels(cam, X)
        z = cam.depth(X.reshape(-1, 3)).reshape(X.shape[:2])
        sd = scene_depths[v]
        zs = sd[iv, iu] if isinstance(sd, np.ndarray) else sd.at(iv, iu)
        ok &= known[None, :] & _facing(cam, X, Nn) & (z <= zs + VISIBLE_TOL_M)
        seen = np.asarray(images[v])[iv, iu, :3].astype(np.float64)  # index first: no full-size float copy
        e = np.minimum(np.abs(seen - target[None]).sum(-1), truncation)
        total += np.where(ok, e, 0.0).sum(1)
        count += ok.sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cost = np.where(count > 0, total / np.maximum(count, 1), np.inf)
    return cost, count


class _SceneDepth:
    """The depth of the rest of the scene in one view (the person's static faces and the
    occluder, the nearer), at the pixels the scored vertices of any candidate pose can reach:
    the static faces are rasterised in the box of those pixels only (the values of the full
    map there), the occluder (a full map or a :class:`mhhi.tracker.windows.DepthWindow`) read
    where asked."""

    def __init__(self, cam, vertices, static_faces, points, occluder):
        iu, iv, _ = _pixels(cam, points)
        box = (iu.min(), iv.min(), iu.max(), iv.max()) if iu.size else (0, 0, -1, -1)
        self.static = DepthWindow.of_mesh_in(cam, vertices, static_faces, box)
        self.occluder = occluder

    def at(self, rows, cols) -> np.ndarray:
        d = self.static.at(rows, cols)
        if self.occluder is not None:
            o = self.occluder
            d = np.minimum(d, o[rows, cols] if isinstance(o, np.ndarray) else o.at(rows, cols))
        return d


def search_rotation(actor, pose: np.ndarray, dof: str, model: VertexColours, cameras, images, occluder_depths, *,
                    half_range_deg: float = 45.0, step_deg: float = 5.0, min_samples: int = 30,
                    truncation: float = DEFAULT_TRUNCATION) -> tuple[np.ndarray, dict]:
    """The pose with ``dof`` set to the colour cost's minimum over offsets in
    ``[-half_range_deg, half_range_deg]`` (``step_deg`` apart, clipped to the joint limits)
    around its value in ``pose``, refined by a parabola through the best offset and its two
    neighbours. Keeps ``pose`` when fewer than ``min_samples`` (view, vertex) samples are
    visible at it (a hidden head tells nothing).

    ``occluder_depths`` per view (H, W): the other person's depth. Returns the pose (a copy)
    and an info dict: ``offsets_deg``, ``costs``, ``samples`` (at the input pose),
    ``chosen_deg`` (0 when kept)."""
    pose = np.asarray(pose, np.float64)
    j = dof_index(dof)
    base = actor.skin(pose)
    moved = moved_vertices(actor, pose, dof, skinned=base)
    ids = np.where(moved)[0]
    static_faces = actor.faces[~moved[actor.faces].any(1)]
    offs = np.arange(-half_range_deg, half_range_deg + 1e-9, step_deg)
    vals = np.clip(pose[j] + np.deg2rad(offs), LOWER[j], UPPER[j])
    vals = np.unique(np.concatenate([[pose[j]], vals]))
    P = np.repeat(pose[None], len(vals), 0)
    P[:, j] = vals
    # only the moved vertices and their one-ring are skinned (per-vertex skinning, so the same
    # values); their normals sum the same faces in the same order as over the whole mesh
    ring_faces = actor.faces[moved[actor.faces].any(1)]
    used = np.unique(ring_faces)
    local = np.full(actor.n_vertices, -1, np.int64)
    local[used] = np.arange(len(used))
    Vb = skin_vertices(actor.skeleton, actor.weights[used], actor.vertices[used], P, method=actor.skinning)
    Nb = vertex_normals(Vb, local[ring_faces])[:, local[ids]]
    Xb = Vb[:, local[ids]]
    scene = [_SceneDepth(cam, base, static_faces, Xb, None if occluder_depths is None else occluder_depths[v])
             for v, cam in enumerate(cameras)]
    cost, count = colour_cost(Xb, Nb, ids, model, cameras, images, scene, truncation=truncation)
    i0 = int(np.argmin(np.abs(vals - pose[j])))
    info = {"offsets_deg": np.rad2deg(vals - pose[j]), "costs": cost, "samples": int(count[i0]), "chosen_deg": 0.0}
    if count[i0] < min_samples or not np.isfinite(cost).any():
        return pose.copy(), info
    b = int(np.argmin(cost))
    best = vals[b]
    if 0 < b < len(vals) - 1 and np.all(np.isfinite(cost[b - 1:b + 2])):
        x0, x1, x2 = vals[b - 1:b + 2]
        y0, y1, y2 = cost[b - 1:b + 2]
        den = (x0 - x1) * (x0 - x2) * (x1 - x2)
        a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
        bb = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den
        if a > 0:
            best = float(np.clip(-bb / (2 * a), x0, x2))
    out = pose.copy()
    out[j] = best
    info["chosen_deg"] = float(np.rad2deg(best - pose[j]))
    return out, info
