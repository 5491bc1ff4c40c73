"""Binary graph cut (mhhi.tracker.graphcut) and the two-person MRF (mhhi.tracker.mrf)."""
import itertools

import numpy as np
import pytest

from mhhi.tracker.graphcut import binary_min_cut, energy, pymaxflow_available
from mhhi.tracker.mrf import (SegmentParams, data_term, fix_persistent, neighbour_pairs, pairwise_weights,
                         segment_view, solve_labels, view_energy)


def _brute(U, E, W):
    n = len(U)
    return min(energy(U, E, W, np.array(b)) for b in itertools.product([0, 1], repeat=n))


def _random_problem(rng, n, integer):
    m = int(rng.integers(0, 3 * n + 1))
    E = rng.integers(0, n, (m, 2))
    E = E[E[:, 0] != E[:, 1]]
    if integer:
        U = rng.integers(-10, 20, (n, 2)).astype(float)
        W = rng.integers(0, 10, len(E)).astype(float)
    else:
        U = rng.normal(0, 3, (n, 2))
        W = rng.exponential(1.5, len(E))
    return U, E, W


def test_min_cut_matches_brute_force_integer():
    rng = np.random.default_rng(0)
    for _ in range(150):
        n = int(rng.integers(1, 13))
        U, E, W = _random_problem(rng, n, True)
        x = binary_min_cut(U, E, W, scale=None)
        assert x.shape == (n,) and x.dtype == bool
        assert energy(U, E, W, x) == _brute(U, E, W)


def test_min_cut_matches_brute_force_float():
    # float costs are rounded at 1/1000; the result is optimal within the rounding error
    rng = np.random.default_rng(1)
    for _ in range(100):
        n = int(rng.integers(2, 13))
        U, E, W = _random_problem(rng, n, False)
        x = binary_min_cut(U, E, W)
        tol = 0.5e-3 * (n + len(W)) * 2
        assert energy(U, E, W, x) <= _brute(U, E, W) + tol


def test_min_cut_edge_cases():
    assert binary_min_cut(np.zeros((0, 2)), np.zeros((0, 2), int), np.zeros(0)).shape == (0,)
    # no edges: per-variable argmin
    U = np.array([[0.0, 1.0], [2.0, 1.0], [5.0, 5.0]])
    x = binary_min_cut(U, np.zeros((0, 2), int), np.zeros(0))
    assert list(x[:2]) == [False, True]
    # all prefer label 0: no s->i arcs at all
    assert not binary_min_cut(np.array([[0.0, 3.0]] * 4), [[0, 1], [1, 2], [2, 3]], [1.0, 1.0, 1.0]).any()
    with pytest.raises(ValueError):
        binary_min_cut(U, [[0, 1]], [-1.0])
    with pytest.raises(ValueError):
        binary_min_cut(U, [[0, 1]], [1.0], backend="nope")


def test_capacity_scale_is_reduced_for_huge_costs():
    # a total capacity far beyond int32 x 1000 still gives the obvious answer
    U = np.array([[0.0, 1e9], [1e9, 0.0], [0.0, 1e9]])
    x = binary_min_cut(U, [[0, 1], [1, 2]], [1.0, 1.0])
    assert list(x) == [False, True, False]


def _grid_edges(H, W):
    idx = np.arange(H * W).reshape(H, W)
    return np.concatenate([
        np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1),
        np.stack([idx[:-1].ravel(), idx[1:].ravel()], 1),
        np.stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel()], 1),
        np.stack([idx[:-1, 1:].ravel(), idx[1:, :-1].ravel()], 1)])


def test_large_grid_denoising_sanity():
    rng = np.random.default_rng(2)
    H, W = 160, 200
    yy, xx = np.mgrid[:H, :W]
    truth = ((yy - 80) ** 2 + (xx - 100) ** 2 < 50 ** 2)
    # noisy unaries: 30% of the pixels vote for the wrong label
    vote = truth ^ (rng.random((H, W)) < 0.3)
    U = np.stack([vote.ravel() * 1.0, (~vote).ravel() * 1.0], 1)  # cost 1 for disagreeing with the vote
    E = _grid_edges(H, W)
    Wt = np.full(len(E), 0.6)
    x = binary_min_cut(U, E, Wt)
    assert (x == truth.ravel()).mean() > 0.98
    e_opt = energy(U, E, Wt, x)
    assert e_opt <= energy(U, E, Wt, truth.ravel()) + 1e-6
    assert e_opt <= energy(U, E, Wt, vote.ravel()) + 1e-6
    # no single flip improves it (local optimality, a necessary condition)
    xi = x.astype(int)
    d_un = U[np.arange(len(xi)), 1 - xi] - U[np.arange(len(xi)), xi]
    same = xi[E[:, 0]] == xi[E[:, 1]]
    dpair = np.zeros(len(xi))
    np.add.at(dpair, E[:, 0], np.where(same, Wt, -Wt))
    np.add.at(dpair, E[:, 1], np.where(same, Wt, -Wt))
    assert (d_un + dpair).min() >= -1e-3 * 10


@pytest.mark.skipif(not pymaxflow_available(), reason="PyMaxflow (optional GPL extra) not installed")
def test_pymaxflow_backend_agrees():  # pragma: no cover - optional
    rng = np.random.default_rng(3)
    U, E, W = _random_problem(rng, 12, True)
    a = binary_min_cut(U, E, W, scale=None, backend="pymaxflow")
    assert energy(U, E, W, a) == _brute(U, E, W)


# ---------------------------------------------------------------------------------------------
def test_neighbour_pairs_8_connected():
    fg = np.zeros((4, 5), bool)
    fg[1:3, 1:4] = True  # 2x3 block: 7 4-pairs (4 horizontal, 3 vertical) + 4 diagonal pairs
    ys, xs, e, s = neighbour_pairs(fg)
    assert len(ys) == 6 and len(e) == 11
    assert np.isclose(s, 1.0).sum() == 7 and np.isclose(s, np.sqrt(2)).sum() == 4
    assert len({tuple(sorted(p)) for p in e.tolist()}) == 11


def test_data_term_modes():
    rng = np.random.default_rng(4)
    lik = rng.random((5, 2, 15)).astype(np.float32)
    pr = rng.random((5, 2, 15)).astype(np.float32) / 30
    full = data_term(pr, lik, "full", 1e-3)
    assert np.allclose(full, -np.log((lik * pr).sum(-1) + 1e-3), atol=1e-5)
    assert np.allclose(data_term(None, lik, "colour_only", 1e-3), -np.log(lik.mean(-1) + 1e-3), atol=1e-5)
    assert np.allclose(data_term(pr, None, "prior_only", 1e-3), -np.log(pr.sum(-1) + 1e-3), atol=1e-5)
    with pytest.raises(ValueError):
        data_term(pr, lik, "bogus")


def test_persistency_is_exact():
    rng = np.random.default_rng(5)
    for _ in range(60):
        n = int(rng.integers(2, 12))
        U, E, W = _random_problem(rng, n, False)
        U[:, 1] += rng.normal(0, 6, n)  # some strongly decided variables
        fixed = fix_persistent(U, E, W)
        best = _brute(U, E, W)
        x = solve_labels(U, E, W, fixed, scale=1e3).astype(int)
        assert energy(U, E, W, x) <= best + 1e-2
        # every minimiser agrees with the fixed labels
        for b in itertools.product([0, 1], repeat=n):
            b = np.array(b)
            if energy(U, E, W, b) <= best + 1e-9:
                assert np.all((fixed < 0) | (fixed == b))


def _random_view(rng, H=90, W=110):
    """A random but image-like two-person problem: smooth log-odds field + noise."""
    from scipy.ndimage import gaussian_filter

    fg = gaussian_filter(rng.random((H, W)), 6) > 0.48
    fg[:3] = fg[-3:] = False
    logit = gaussian_filter(rng.normal(0, 1, (H, W)), 8)
    logit = 30 * logit / np.abs(logit).max() + rng.normal(0, 1.0, (H, W))
    pA = 1 / (1 + np.exp(-logit))
    prior = np.zeros((H, W, 2, 15), np.float32)
    prior[..., 0, 3] = pA * 0.7
    prior[..., 0, 4] = pA * 0.3
    prior[..., 1, 7] = 1 - pA
    lik = np.ones((H, W, 2, 15), np.float32)
    img = (rng.random((H, W, 3)) * 40 + np.where(logit > 0, 100, 160)[..., None]).astype(np.uint8)
    return img, fg, prior, lik


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_band_restriction_matches_full_graph(seed):
    rng = np.random.default_rng(seed)
    img, fg, prior, lik = _random_view(rng)
    for mu, gamma in [(2.0, 0.5), (6.0, 1.5)]:
        ref, info_ref = segment_view(img, fg, prior, lik, SegmentParams(mu=mu, gamma=gamma, band=None), return_info=True)
        assert info_ref["n_band"] == fg.sum()
        for band in ("margin", "exact"):
            p = SegmentParams(mu=mu, gamma=gamma, band=band)
            lab, info = segment_view(img, fg, prior, lik, p, return_info=True)
            assert np.array_equal(lab, ref), (band, mu, (lab != ref).sum())
            assert view_energy(img, fg, prior, lik, lab, p) == pytest.approx(view_energy(img, fg, prior, lik, ref, p))
        # the margin band really is a restriction
        _, info = segment_view(img, fg, prior, lik, SegmentParams(mu=mu, gamma=gamma, band="margin"), return_info=True)
        assert info["n_band"] < 0.8 * fg.sum()


def test_segment_view_is_the_exact_minimiser_on_a_tiny_view():
    rng = np.random.default_rng(7)
    H, W = 3, 4
    fg = np.ones((H, W), bool)
    fg[0, 0] = False
    img = rng.integers(0, 255, (H, W, 3)).astype(np.uint8)
    prior = rng.random((H, W, 2, 15)).astype(np.float32) / 15
    lik = rng.random((H, W, 2, 15)).astype(np.float32) * 3
    p = SegmentParams(mu=3.0, gamma=0.7, band=None)
    lab = segment_view(img, fg, prior, lik, p)
    assert lab[0, 0] == 0 and set(np.unique(lab[fg])) <= {1, 2}
    ys, xs = np.nonzero(fg)
    best = min(
        view_energy(img, fg, prior, lik, _fill(fg, np.array(b) + 1), p)
        for b in itertools.product([0, 1], repeat=len(ys)))
    assert view_energy(img, fg, prior, lik, lab, p) <= best + 1e-2


def _fill(fg, vals):
    out = np.zeros(fg.shape, np.uint8)
    out[fg] = vals
    return out


def test_contrast_term_cuts_along_colour_edge():
    rng = np.random.default_rng(8)
    H, W = 60, 80
    img = np.zeros((H, W, 3), np.uint8)
    img[:, :40] = (200, 40, 40)
    img[:, 40:] = (40, 40, 200)
    img = np.clip(img.astype(int) + rng.integers(-6, 7, img.shape), 0, 255).astype(np.uint8)
    fg = np.zeros((H, W), bool)
    fg[5:55, 5:75] = True
    # noisy data term whose (weak) boundary is 8 px right of the colour edge
    xx = np.broadcast_to(np.arange(W), (H, W))
    pA = np.clip(np.where(xx < 48, 0.6, 0.4) + rng.normal(0, 0.25, (H, W)), 0.02, 0.98)
    prior = np.zeros((H, W, 2, 15), np.float32)
    prior[..., 0, 0] = pA
    prior[..., 1, 0] = 1 - pA
    colour_edge = np.where(xx < 40, 1, 2)
    ys, xs, e, s = neighbour_pairs(fg)
    w, _ = pairwise_weights(img, ys, xs, e, s, mu=5.0, gamma=0.0)
    across = (xs[e[:, 0]] < 40) != (xs[e[:, 1]] < 40)
    assert w[across].max() < 0.05 * w[~across].min()  # contrast lowers the cut cost at the edge
    with_c = segment_view(img, fg, prior, None, SegmentParams(mode="prior_only", mu=5.0, gamma=0.2))
    no_c = segment_view(img, fg, prior, None, SegmentParams(mode="prior_only", mu=0.0, gamma=0.8))
    acc_c = (with_c[fg] == colour_edge[fg]).mean()
    acc_n = (no_c[fg] == colour_edge[fg]).mean()
    assert acc_c > 0.99
    assert acc_n < 0.95  # without contrast the cut follows the shifted data boundary
    assert (no_c[fg] == np.where(xx < 48, 1, 2)[fg]).mean() > 0.95


def test_segment_view_accepts_foreground_only_arrays_and_empty():
    rng = np.random.default_rng(9)
    img, fg, prior, lik = _random_view(rng, 40, 50)
    a = segment_view(img, fg, prior, lik)
    b = segment_view(img, fg, prior[fg], lik[fg])
    assert np.array_equal(a, b)
    assert set(np.unique(a[~fg])) == {0}
    empty = segment_view(img, np.zeros(fg.shape, bool), prior, lik)
    assert not empty.any()
