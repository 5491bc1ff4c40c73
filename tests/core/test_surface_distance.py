"""mhhi.surface_distance: hand-computed point-triangle distances, agreement with a brute-force
numpy implementation, and the analytic answer of a sphere against a shifted sphere."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from mhhi.surface_distance import SurfaceDistanceError, point_to_surface, sample_surface, surface_to_surface

TRI_V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
TRI_F = np.array([[0, 1, 2]])


@pytest.mark.parametrize("point, want", [
    ((0.25, 0.25, 0.5), 0.5),                     # above the face interior: the height
    ((0.25, 0.25, -2.0), 2.0),                    # below (winding does not matter)
    ((0.5, -1.0, 0.0), 1.0),                      # beside edge 0-1, in the plane
    ((0.5, -3.0, 4.0), 5.0),                      # beside and above edge 0-1: 3-4-5
    ((1.0, 1.0, 0.0), np.sqrt(0.5)),              # beyond the hypotenuse, to (0.5, 0.5, 0)
    ((-3.0, -4.0, 0.0), 5.0),                     # beyond corner 0
    ((2.0, 0.0, 1.0), np.sqrt(2.0)),              # beyond corner 1, above: to (1, 0, 0)
    ((0.0, 0.0, 0.0), 0.0),                       # on a corner
])
def test_a_point_above_a_face_an_edge_or_a_corner_has_the_hand_computed_distance(point, want):
    d = point_to_surface(np.array([point]), TRI_V, TRI_F)
    assert d.shape == (1,) and d.dtype == np.float64
    assert d[0] == pytest.approx(want, abs=1e-12)


def _closest_on_triangle(p, a, b, c):
    """Ericson, Real-Time Collision Detection 5.1.5: the point of triangle abc nearest p."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0 and d2 <= 0:
        return a
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return a + d1 / (d1 - d3) * ab
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return a + d2 / (d2 - d6) * ac
    va = d3 * d6 - d5 * d4
    if va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b)
    denom = 1.0 / (va + vb + vc)
    return a + ab * (vb * denom) + ac * (vc * denom)


def test_agrees_with_a_brute_force_point_triangle_distance_on_a_random_mesh():
    rng = np.random.default_rng(np.random.SeedSequence(11))
    v = rng.normal(size=(30, 3))
    f = np.array([rng.choice(30, 3, replace=False) for _ in range(40)])
    pts = rng.normal(scale=1.5, size=(200, 3))
    want = np.array([min(np.linalg.norm(p - _closest_on_triangle(p, *v[t])) for t in f) for p in pts])
    got = point_to_surface(pts, v, f)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10)


@pytest.fixture(scope="module")
def sphere():
    s = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    return np.asarray(s.vertices), np.asarray(s.faces)


def test_a_unit_sphere_against_one_shifted_by_1_cm_gives_the_analytic_distances(sphere):
    """Point at polar angle t on sphere A, B's centre at (0, 0, d): d(p, B) = |sqrt(1 + d^2 -
    2 d cos t) - 1| in [0, d]; uniform on the sphere (u = cos t uniform on [-1, 1]),
    mean = (1 / 2d) int_{1-d}^{1+d} |s - 1| s ds = d / 2, and to first order d |u|, so the
    90th percentile is 0.9 d. Symmetric: d_ab and d_ba have the same distribution."""
    v, f = sphere
    d = 0.01
    vb = v + [0.0, 0.0, d]
    d_ab, d_ba = surface_to_surface(v, f, vb, f)
    sag = 2e-4  # the mesh lies up to ~0.15 mm inside the true sphere at subdivision 5
    for x in (d_ab, d_ba):
        assert x.shape == (len(v),)
        assert x.min() >= 0 and x.max() <= d + sag
        assert x.mean() == pytest.approx(d / 2, abs=sag)
        assert np.percentile(x, 90) == pytest.approx(0.9 * d, abs=3 * sag)
    assert 0.5 * (d_ab.mean() + d_ba.mean()) == pytest.approx(d / 2, abs=sag)
    # area-uniform sample points give the same mean
    s_ab, s_ba = surface_to_surface(v, f, vb, f, samples_per_m2=2000.0, seed=3)
    n = int(np.ceil(4 * np.pi * 2000 * 0.999))
    assert abs(len(s_ab) - n) < 0.01 * n and len(s_ab) == len(s_ba)
    assert 0.5 * (s_ab.mean() + s_ba.mean()) == pytest.approx(d / 2, abs=sag)


def test_identical_surfaces_are_at_distance_zero(sphere):
    v, f = sphere
    d_ab, d_ba = surface_to_surface(v, f, v.copy(), f)
    assert d_ab.max() < 1e-12 and d_ba.max() < 1e-12


def test_sampling_is_seeded_uniform_and_on_the_surface():
    v = np.array([[0.0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]])  # a 2 x 1 rectangle, two triangles
    f = np.array([[0, 1, 2], [0, 2, 3]])
    a = sample_surface(v, f, 5000.0, seed=[4, 2])
    assert np.array_equal(a, sample_surface(v, f, 5000.0, seed=[4, 2]))
    assert not np.array_equal(a, sample_surface(v, f, 5000.0, seed=[4, 3]))
    assert len(a) == 10000 and np.all(a[:, 2] == 0)
    assert a[:, 0].min() >= 0 and a[:, 0].max() <= 2 and a[:, 1].min() >= 0 and a[:, 1].max() <= 1
    # uniform: a quarter of the area holds a quarter of the points (binomial sd 0.4 %)
    assert np.mean((a[:, 0] < 1) & (a[:, 1] < 0.5)) == pytest.approx(0.25, abs=0.02)


def test_bad_input_names_the_parameter():
    with pytest.raises(SurfaceDistanceError, match="points must be"):
        point_to_surface(np.zeros((3, 2)), TRI_V, TRI_F)
    with pytest.raises(SurfaceDistanceError, match="faces must index"):
        point_to_surface(np.zeros((1, 3)), TRI_V, np.array([[0, 1, 3]]))
    with pytest.raises(SurfaceDistanceError, match="vertices contains NaN"):
        point_to_surface(np.zeros((1, 3)), TRI_V * np.nan, TRI_F)
    with pytest.raises(SurfaceDistanceError, match="fb is empty"):
        surface_to_surface(TRI_V, TRI_F, TRI_V, np.zeros((0, 3), int))
    with pytest.raises(SurfaceDistanceError, match="samples_per_m2"):
        surface_to_surface(TRI_V, TRI_F, TRI_V, TRI_F, samples_per_m2=-1.0)
    assert issubclass(SurfaceDistanceError, ValueError)
