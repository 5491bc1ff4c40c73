"""Decimated skinnable actor meshes for rendering many pose samples (the shape prior's label maps,
Eq. 11's candidates): :func:`coarse_mesh`.

Vertex clustering per body part on the rest mesh; the representatives are *actual* actor
vertices, so skinning the subset is exact (the same positions as skinning the full mesh).
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from mhhi.actor import Actor

__all__ = ["CoarseMesh", "coarse_mesh", "PART_CELL_FACTOR"]


@dataclass
class CoarseMesh:
    """A decimated mesh of an actor: ``vertex_ids (V',)`` into the actor's vertices,
    ``faces (F', 3)`` into ``vertex_ids``, ``face_parts (F',)``; ``actor`` skins only the subset."""

    vertex_ids: np.ndarray
    faces: np.ndarray
    face_parts: np.ndarray
    actor: Actor


_COARSE_CACHE: dict = {}

#: Relative clustering cell per body part (PARTS order): small parts (hands, feet) keep more
#: detail, the torso, pelvis and thighs are clustered coarsest.
PART_CELL_FACTOR = np.array([
    1.0, 1.0, 0.75,      # pelvis, torso, head
    0.75, 0.75, 0.5,     # upper_arm_l, forearm_l, hand_l
    0.75, 0.75, 0.5,     # upper_arm_r, forearm_r, hand_r
    1.0, 0.75, 0.5,      # thigh_l, shin_l, foot_l
    1.0, 0.75, 0.5,      # thigh_r, shin_r, foot_r
])


def coarse_mesh(actor: Actor, cell_m: float | None) -> CoarseMesh:
    """Vertex clustering of the rest mesh on a grid of ``cell_m * PART_CELL_FACTOR[part]``
    metres, per body part.

    Each cluster is represented by its actor vertex nearest to the cluster mean, faces are
    remapped to representatives (keeping their winding), and faces that collapse or repeat are
    dropped. Faces spanning two parts connect the clusters of both, so the surface stays
    closed across part borders. ``cell_m=None`` returns the full mesh. Cached per actor.
    """
    key = (id(actor), cell_m)
    hit = _COARSE_CACHE.get(key)
    if hit is not None and hit[0]() is actor:
        return hit[1]
    fparts = actor.face_parts
    if cell_m is None:
        res = CoarseMesh(np.arange(actor.n_vertices), actor.faces.copy(), fparts, actor)
    else:
        x = actor.vertices
        vp = actor.vertex_parts
        cell = cell_m * PART_CELL_FACTOR[vp][:, None]
        cellidx = np.floor((x - x.min(0)) / cell).astype(np.int64)
        keys = np.concatenate([vp[:, None], cellidx], 1)
        _, cluster = np.unique(keys, axis=0, return_inverse=True)
        cluster = cluster.ravel()
        n = cluster.max() + 1
        counts = np.bincount(cluster, minlength=n).astype(np.float64)
        mean = np.stack([np.bincount(cluster, x[:, d], minlength=n) for d in range(3)], 1) / counts[:, None]
        dist = np.linalg.norm(x - mean[cluster], axis=1)
        order = np.lexsort((dist, cluster))
        first = np.ones(len(order), bool)
        first[1:] = cluster[order][1:] != cluster[order][:-1]
        rep = order[first]  # rep[c] = representative vertex of cluster c
        f = cluster[actor.faces]
        keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
        f, fp = f[keep], fparts[keep]
        # drop duplicate faces (same corner set and winding)
        rot = np.argmin(f, axis=1)
        canon = np.stack([f[np.arange(len(f)), (rot + i) % 3] for i in range(3)], 1)
        _, uniq = np.unique(canon, axis=0, return_index=True)
        uniq = np.sort(uniq)
        f, fp = f[uniq], fp[uniq]
        used = np.unique(f)
        remap = np.full(n, -1, np.int64)
        remap[used] = np.arange(len(used))
        vids = rep[used]
        sub = Actor(actor.name, actor.skeleton, actor.vertices[vids], remap[f], actor.weights[vids],
                    skinning=actor.skinning)
        res = CoarseMesh(vids, remap[f], fp, sub)
    _COARSE_CACHE[key] = (weakref.ref(actor), res)
    return res
