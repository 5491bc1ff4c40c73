"""mhhi.contact.interpenetration on spheres whose answer is known in closed form.

Two icospheres (radii r1, r2) with B's centre at distance d along the direction ``u`` of one
of A's vertices: an icosphere is centrally symmetric, so B has a vertex at ``(d - r2) u``
and A one at ``r1 u``, both on the centre line. Apart, the nearest vertex pair is that one
and the gap is exactly ``d - r1 - r2`` (every other point of the balls is farther).
Overlapping, the deepest vertex is that one too, ``r1 + r2 - d`` inside the other sphere;
the estimate measures to the nearest vertex or face centroid (centroids lie just inside
a sphere), so it is exact to about a millimetre on these meshes.
"""
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from mhhi.contact import interpenetration

UNIT = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
U = UNIT.vertices[np.argmax(UNIT.vertices[:, 0])]  # a vertex direction, unit length
MESH = SimpleNamespace(faces=UNIT.faces)


def spheres(r1: float, r2: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    return UNIT.vertices * r1, UNIT.vertices * r2 + d * U


@pytest.mark.parametrize("r1, r2, d", [(0.1, 0.1, 0.201), (0.1, 0.1, 0.22), (0.1, 0.2, 0.35), (0.1, 0.2, 0.8)])
def test_apart_the_gap_is_the_centre_distance_less_both_radii(r1, r2, d):
    va, vb = spheres(r1, r2, d)
    depth, dist = interpenetration(MESH, va, MESH, vb)
    assert depth.tolist() == [0.0]
    assert dist[0] == pytest.approx(d - r1 - r2, abs=1e-9)  # 0.8: beyond the 0.1 m query bound


@pytest.mark.parametrize("r1, r2, d", [(0.1, 0.1, 0.15), (0.1, 0.2, 0.25), (0.3, 0.3, 0.4)])
def test_overlapping_the_depth_is_the_overlap_and_distance_its_negative(r1, r2, d):
    va, vb = spheres(r1, r2, d)
    depth, dist = interpenetration(MESH, va, MESH, vb)
    assert depth[0] == pytest.approx(r1 + r2 - d, abs=0.002)  # 0.3: deeper than the query bound
    assert dist[0] == -depth[0]


def test_the_two_bodies_play_symmetric_roles():
    va, vb = spheres(0.1, 0.2, 0.27)
    np.testing.assert_array_equal(interpenetration(MESH, va, MESH, vb), interpenetration(MESH, vb, MESH, va))


def test_frames_batched_equal_frames_one_by_one():
    pairs = [spheres(0.1, 0.2, d) for d in (0.25, 0.3, 0.5)]
    va = np.stack([a for a, _ in pairs])
    vb = np.stack([b for _, b in pairs])
    depth, dist = interpenetration(MESH, va, MESH, vb)
    assert depth.shape == dist.shape == (3,)
    for t, (a, b) in enumerate(pairs):
        d1, m1 = interpenetration(MESH, a, MESH, b)
        assert (depth[t], dist[t]) == (d1[0], m1[0])


def test_mismatched_frame_counts_are_refused_naming_the_function():
    va, vb = spheres(0.1, 0.1, 0.3)
    with pytest.raises(ValueError, match=r"interpenetration: verts must be \(V, 3\) or \(T, V, 3\) with equal T"):
        interpenetration(MESH, np.stack([va, va]), MESH, vb[None])
