"""Decimated actor meshes (tracker/coarse_mesh.py): a subset of the actor's own vertices, so
skinning it is exact."""
import numpy as np

from mhhi.skeleton import N_DOFS, N_PARTS
from mhhi.tracker.coarse_mesh import coarse_mesh


def test_without_a_cell_the_mesh_is_the_actors(capsule_actor):
    m = coarse_mesh(capsule_actor, None)
    np.testing.assert_array_equal(m.vertex_ids, np.arange(capsule_actor.n_vertices))
    np.testing.assert_array_equal(m.faces, capsule_actor.faces)
    np.testing.assert_array_equal(m.face_parts, capsule_actor.face_parts)


def test_clustered_mesh_skins_exactly_like_the_full_mesh(capsule_actor):
    a = capsule_actor
    m = coarse_mesh(a, 0.02)
    assert 0 < len(m.vertex_ids) < a.n_vertices and 0 < len(m.faces) < len(a.faces)
    assert len(np.unique(m.vertex_ids)) == len(m.vertex_ids)
    assert m.faces.min() >= 0 and m.faces.max() < len(m.vertex_ids)
    f = m.faces
    assert ((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])).all()  # no collapsed face
    canon = np.sort(f, axis=1)
    assert len(np.unique(canon, axis=0)) == len(f)  # no face twice
    assert m.face_parts.min() >= 0 and m.face_parts.max() < N_PARTS
    pose = np.random.default_rng(1).normal(0.0, 0.2, N_DOFS)
    np.testing.assert_allclose(m.actor.skin(pose), a.skin(pose)[m.vertex_ids], atol=1e-12)


def test_coarse_meshes_are_cached_per_actor_and_cell(capsule_actor):
    assert coarse_mesh(capsule_actor, 0.02) is coarse_mesh(capsule_actor, 0.02)
    assert coarse_mesh(capsule_actor, 0.02) is not coarse_mesh(capsule_actor, 0.04)
    assert len(coarse_mesh(capsule_actor, 0.04).faces) < len(coarse_mesh(capsule_actor, 0.02).faces)
