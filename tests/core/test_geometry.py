"""Mesh helpers of mhhi.geometry."""
import numpy as np

from mhhi.geometry import join_meshes


def test_join_meshes_shifts_each_meshs_faces_by_the_vertices_before_it():
    a = (np.zeros((3, 3)), np.array([[0, 1, 2]]))
    b = (np.ones((4, 3)), np.array([[0, 1, 2], [1, 2, 3]]))
    V, F = join_meshes([a, b])
    assert V.shape == (7, 3) and V.dtype == np.float64 and F.dtype == np.int64
    assert F.tolist() == [[0, 1, 2], [3, 4, 5], [4, 5, 6]]
    V0, F0 = join_meshes([])
    assert V0.shape == (0, 3) and F0.shape == (0, 3)
