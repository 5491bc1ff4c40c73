"""Laplacian surface refinement towards silhouette contours (mhhi.tracker.surface)."""
import time

import numpy as np
import pytest

from mhhi.raster import rasterize
from mhhi.sequence import Sequence
from mhhi.skeleton import PARTS
from mhhi.tracker.contour import contour_pixels, label_contours
from mhhi.tracker.contour_matching import boundary_pixels
from mhhi.tracker.surface import SurfaceConfig, laplacian, refine_surface, unfold, vertex_normals


@pytest.fixture(scope="module")
def scene(small_sequence):
    seq = Sequence.open(small_sequence)
    A = seq.actors[0]
    cams = [c.scaled(4) for c in seq.cameras]  # 1296x972, the paper's resolution (~4 mm / pixel)
    pose = seq.gt.frame(1).poses[0]
    return A, cams, pose, A.skin(pose)


def _contours(cams, V, faces):
    return [boundary_pixels(rasterize(c, V, faces).mask) for c in cams]


@pytest.mark.slow
def test_boundary_pixels_match_contour_module(scene):
    A, cams, pose, V = scene
    m = rasterize(cams[0], V, A.faces).mask
    lab = m.astype(np.uint8)  # person A only
    ref = contour_pixels(label_contours(lab, np.full((2,) + lab.shape, np.inf)), 1)
    got = boundary_pixels(m)
    assert {tuple(p) for p in ref.astype(int)} == {tuple(p) for p in got.astype(int)}


def test_boundary_pixels_in_the_bounding_box_equal_the_whole_image():
    from mhhi.tracker.contour_matching import mask_boundary

    rng = np.random.default_rng(3)
    for _ in range(5):
        m = np.zeros((40, 50), bool)
        y, x = rng.integers(-5, 40, 2)
        m[max(y, 0):y + rng.integers(3, 30), max(x, 0):x + rng.integers(3, 30)] = True  # may touch the border
        m &= rng.random(m.shape) > 0.1  # with holes
        ys, xs = np.nonzero(mask_boundary(m))
        np.testing.assert_array_equal(boundary_pixels(m), np.stack([xs, ys], 1))
    assert boundary_pixels(np.zeros((4, 4), bool)).shape == (0, 2)


def test_laplacian_rows():
    rng = np.random.default_rng(0)
    v = rng.standard_normal((4, 3))
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
    for kind in ("cotangent", "uniform"):
        L = laplacian(v, f, kind)
        np.testing.assert_allclose(np.asarray(L.sum(1)).ravel(), 0, atol=1e-12)
        np.testing.assert_allclose(L.diagonal(), 1)


@pytest.mark.slow
def test_identity(scene):
    A, cams, pose, V = scene
    info = {}
    R = refine_surface(A, pose, cams, _contours(cams, V, A.faces), info=info)
    assert min(info["n_rim"]) > 500
    assert np.linalg.norm(R - V, axis=1).max() < 1e-3


@pytest.mark.slow
def test_inflated_torso(scene):
    A, cams, pose, V = scene
    vp = A.vertex_parts
    torso = vp == PARTS.index("torso")
    n = vertex_normals(V, A.faces)
    G = V.copy()
    G[torso] += 0.015 * n[torso]  # the 'true' surface: torso 15 mm thicker
    cont = _contours(cams, G, A.faces)
    t = time.perf_counter()
    R = refine_surface(A, pose, cams, cont)
    dt = time.perf_counter() - t

    def dist(X):  # point-to-plane distance to the inflated surface at the corresponding vertex
        return 1000 * np.abs(np.einsum("ij,ij->i", X[torso] - G[torso], n[torso])).mean()

    d = 1000 * np.linalg.norm(R - V, axis=1)
    E = A.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    el = lambda X: np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)  # noqa: E731
    edge = 1000 * np.abs(el(R) - el(V))
    L = laplacian(V, A.faces)
    D = R - V
    rough = np.linalg.norm(L @ D) / max(np.linalg.norm(D), 1e-12)
    feet = (vp == PARTS.index("foot_l")) | (vp == PARTS.index("foot_r"))
    head = vp == PARTS.index("head")
    print(f"torso distance {dist(V):.1f} -> {dist(R):.1f} mm; head mean {d[head].mean():.2f} mm, feet max "
          f"{d[feet].max():.2f} mm; edge change mean {edge.mean():.2f} max {edge.max():.2f} mm; "
          f"|L D|/|D| {rough:.3f}; {dt:.2f} s (4 views 1296x972, {A.n_vertices} vertices)")
    assert dist(R) < 0.5 * dist(V)
    assert d[head].mean() < 2.0 and d[feet].max() < 1.0
    assert edge.mean() < 1.0 and rough < 0.2
    assert d.max() <= SurfaceConfig().max_offset_mm + 1e-6


@pytest.mark.slow
def test_offset_is_limited(scene):
    A, cams, pose, V = scene
    G = V + np.array([0.0, 0.0, 0.2])  # contours 20 cm off: mostly unmatched, the rest clipped
    cfg = SurfaceConfig(max_offset_mm=10.0, max_match_px=100.0, n_iterations=1)
    R = refine_surface(A, pose, cams, _contours(cams, G, A.faces), cfg)
    assert np.linalg.norm(R - V, axis=1).max() <= 10.0 + 1e-6
    # no contour at all: nothing moves
    R0 = refine_surface(A, pose, cams, [np.zeros((0, 2))] * len(cams))
    np.testing.assert_allclose(R0, V, atol=1e-12)


def _turned_over(S, R, faces):
    F = np.asarray(faces)
    n = lambda V: np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])  # noqa: E731
    return int((np.einsum("ij,ij->i", n(R), n(S)) <= 0).sum())


def test_unfold_two_triangles():
    # a square of two triangles; moving vertex 2 across the diagonal turns triangle 0 over
    S = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3]])
    R = S.copy()
    R[2] = [-0.5, -0.5, 0.0]
    assert _turned_over(S, R, F) == 2
    out, n = unfold(S, R, F)
    assert _turned_over(S, out, F) == 0 and n == 4
    # the displacement is only shrunk (halved until no fold), never redirected
    d = out[2] - S[2]
    assert np.allclose(np.cross(d, R[2] - S[2]), 0) and 0 < np.linalg.norm(d) < np.linalg.norm(R[2] - S[2])
    same, n0 = unfold(S, S + 0.01, F)  # nothing turned over: unchanged
    assert n0 == 0 and np.allclose(same, S + 0.01)


@pytest.mark.slow
def test_refined_hand_does_not_fold(scene):
    """Contours of a hand 25 mm thinner than the model from some views and 25 mm thicker from
    the others pull its two sides through each other; the result has no turned-over triangle."""
    A, cams, pose, V = scene
    n = vertex_normals(V, A.faces)
    hand = np.isin(A.vertex_parts, [PARTS.index("hand_l"), PARTS.index("forearm_l")])
    thin, thick = V.copy(), V.copy()
    thin[hand] -= 0.025 * n[hand]
    thick[hand] += 0.025 * n[hand]
    conts = [boundary_pixels(rasterize(c, thin if i % 2 else thick, A.faces).mask) for i, c in enumerate(cams)]
    info = {}
    R = refine_surface(A, pose, cams, conts, SurfaceConfig(max_offset_mm=60.0), info=info)
    assert _turned_over(V, R, A.faces) == 0
    assert info["n_unfolded"] > 0  # the contradictory contours did fold it before the guard
    assert np.linalg.norm(R - V, axis=1)[hand].max() > 0.005  # it still moved the hand


@pytest.mark.slow
def test_an_occluders_outline_does_not_dent_the_surface(scene):
    """A's contours where another body stands in front of half of A: the visible mask's outline
    runs along the occluder's edge, inside A's own silhouette. Pulling A's rim towards it dents A
    (without ``occluders``); with the occluder given, those matches are dropped and A at its
    true pose stays where it is (as in test_identity)."""
    from mhhi.raster import depth_map

    A, cams, pose, V = scene
    cams = cams[:4]
    occ_v = V.copy()
    occ_v[:, 0] += 0.25  # a second body, shifted sideways and 0.5 m towards each camera below
    contours, occluders = [], []
    for c in cams:
        toward = c.center - V.mean(0)
        ov = occ_v + 0.5 * toward / np.linalg.norm(toward)
        dA = depth_map(c, V, A.faces)
        dO = depth_map(c, ov, A.faces)
        visible = np.isfinite(dA) & ~(dO < dA)
        contours.append(boundary_pixels(visible))
        occluders.append(ov)
    plain = refine_surface(A, pose, cams, contours)
    moved_plain = np.linalg.norm(plain - V, axis=1).max()
    # one occluder mesh per camera is not what refine_surface takes: give all four at once
    fixed = refine_surface(A, pose, cams, contours, occluders=[(ov, A.faces) for ov in occluders])
    assert moved_plain > 5e-3
    assert np.linalg.norm(fixed - V, axis=1).max() < 1e-3
