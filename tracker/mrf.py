"""Two-person MRF segmentation of the foreground of one view (Liu et al. 2011, Eqs. 1-5).

Energy (Eq. 1) over the foreground pixels ``i`` with labels ``l_i in {A, B}``::

    Psi(L) = sum_i phi(D | l_i) + sum_{(i,j) in N} [l_i != l_j] * (mu / S(i,j) * exp(-|I_i - I_j|^2 / (2 sigma^2)) + gamma)

* Data term (Eqs. 3-5): ``phi(D | l_i = k) = -log(P(D | l_i = k) + eps)`` with
  ``P(D | l_i = k) = sum_j P(I_i | H_k^j) P(i in B_k^j)`` (``mode="full"``);
  ``mode="colour_only"`` replaces the shape prior by a uniform part prior ``1/15`` per person
  (``P = mean_j P(I_i | H_k^j)``); ``mode="prior_only"`` uses ``P = sum_j P(i in B_k^j)``.
* Contrast term (Eq. 2) on the 8-neighbourhood, ``S = 1`` (4-neighbours) or ``sqrt 2`` (diagonals),
  ``I`` the RGB values 0..255 and ``sigma^2`` the mean of ``|I_i - I_j|^2`` over all foreground
  neighbour pairs of the view (Boykov-Jolly / GrabCut). Plus the Potts term ``psi = gamma``.
* ``N`` holds every unordered neighbour pair once (Eq. 1 as written counts each pair from both
  ends, i.e. doubles mu and gamma; the defaults below are for the once-per-pair convention).
* Only foreground pixels are variables; pairs with a background pixel are dropped.

Minimisation: two labels and non-negative pairwise costs -> exactly by one s-t min cut
(:func:`mhhi.tracker.graphcut.binary_min_cut`, scipy ``maximum_flow`` by default; integer
capacities = costs x ``scale`` (1000) rounded, i.e. 0.001 resolution per term).

Uncertain band (``band=``)
--------------------------
The graph is restricted to the uncertain pixels; the others are fixed to a label and their
pairwise terms to a band pixel ``i`` become unary costs of ``i`` (a fixed neighbour with label
``L`` adds ``w_ij`` to ``phi(i, other label than L)``; pairs between two fixed pixels are
constants). For the fixed labels this reduced problem has exactly the same energy, up to a
constant, as the full problem, so its min cut is the exact optimum of the full energy *subject to
the fixed pixels*. Which pixels are fixed (``d_i = phi_B(i) - phi_A(i)``):

* ``band="margin"`` (default): pixel ``i`` is fixed to A if ``d_i > margin`` (default 3.0, i.e.
  P(D|A) / P(D|B) > e^3 = 20) and every foreground pixel within ``band_dist`` (default 3,
  chessboard distance) also has ``d > margin``; likewise B with ``-d > margin``. A confident
  pixel next to the other person's plausible region thus stays in the band. This is a heuristic:
  it is not guaranteed to reproduce the full optimum (a long chain of strongly smoothed uncertain
  pixels could in principle pull a confident pixel over), but on every view of the test sequence
  (3 frames x 4 views x 3 modes x 2 (mu, gamma)) and on the synthetic timing cases it gave the
  same labels as the full graph.
* ``band="exact"``: persistency. With ``W_i`` the sum of the weights of ``i``'s pairs to
  not-yet-fixed pixels, a pixel with ``d_i > W_i`` takes A in every minimiser (flipping it to A
  lowers the unary by ``d_i`` and raises the pairwise cost by at most ``W_i``), likewise
  ``-d_i > W_i`` -> B. Fixed pixels are folded into their neighbours' unaries and the test is
  repeated (``band_rounds``, default 8, or until nothing changes). Provably the same optimum as
  the full graph, but it fixes little once ``8 gamma + 6.8 mu`` exceeds the data-term contrast
  (``|d| <= log(P/eps)``, about 7-10 here), so it is mostly a reference.
* ``band=None``: the full graph.

``sigma^2`` is estimated from every k-th foreground pixel (at most 20000 pixels, each with its
forward 8-neighbour pairs), a near-exact estimate of the mean that costs ~1 ms; pass
``sigma2=`` to fix it.

Defaults ``mu = 2``, ``gamma = 0.5``, ``eps = 1e-3`` were picked on the 324x243 test sequence
(GT-projection prior, colour models from frame 0): colour-only person IoU rises from 0.68
(mu = gamma = 0) to 0.96, full mode stays at 0.99; stronger smoothing (mu = 8) starts to hurt.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from .graphcut import DEFAULT_SCALE, binary_min_cut

N_PARTS = 15
MODES = ("full", "colour_only", "prior_only")
_OFFSETS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, np.sqrt(2.0)), (1, -1, np.sqrt(2.0)))


@dataclass
class SegmentParams:
    mode: str = "full"
    mu: float = 2.0          # contrast weight (Eq. 2)
    gamma: float = 0.5       # Potts weight
    eps: float = 1e-3        # data term floor: phi = -log(P + eps)
    sigma2: float | None = None  # None: mean squared colour difference of the view's fg pairs
    band: str | None = "margin"  # "margin" | "exact" | None
    band_rounds: int = 8
    margin: float = 3.0      # band="margin": |phi_A - phi_B| threshold
    band_dist: int = 3       # band="margin": distance to the other person's plausible pixels
    scale: float = DEFAULT_SCALE
    backend: str = "scipy"


def data_term(prior: np.ndarray | None, likelihood: np.ndarray | None, mode: str = "full", eps: float = 1e-3) -> np.ndarray:
    """``phi (..., 2)`` = -log(P(D | l = k) + eps) from per-pixel ``prior`` and ``likelihood``
    arrays ``(..., 2, 15)`` (either may be None where ``mode`` does not use it)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if mode == "full":
        p = np.einsum("...kj,...kj->...k", np.asarray(likelihood, np.float32), np.asarray(prior, np.float32))
    elif mode == "colour_only":
        p = np.asarray(likelihood, np.float32).mean(axis=-1)
    else:
        p = np.asarray(prior, np.float32).sum(axis=-1)
    return -np.log(p.astype(np.float64) + eps)


def neighbour_pairs(foreground: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Foreground pixels and their 8-neighbour pairs.

    Returns ``ys, xs (n,)`` of the foreground pixels (row-major order), ``edges (m, 2)`` indices
    into them (each unordered pair once) and ``dist (m,)`` = S(i, j) (1 or sqrt 2)."""
    fg = np.asarray(foreground, bool)
    H, W = fg.shape
    ys, xs = np.nonzero(fg)
    n = len(ys)
    idx = np.full((H, W), -1, dtype=np.int64)
    idx[ys, xs] = np.arange(n)
    e, s = [], []
    for dy, dx, dist in _OFFSETS:
        y2, x2 = ys + dy, xs + dx
        ok = (y2 < H) & (x2 >= 0) & (x2 < W)
        j = np.full(n, -1, dtype=np.int64)
        j[ok] = idx[y2[ok], x2[ok]]
        sel = j >= 0
        e.append(np.stack([np.nonzero(sel)[0], j[sel]], axis=1))
        s.append(np.full(sel.sum(), dist))
    return ys, xs, np.concatenate(e), np.concatenate(s)


def pairwise_weights(image: np.ndarray, ys, xs, edges, dist, mu: float, gamma: float,
                     sigma2: float | None = None) -> tuple[np.ndarray, float]:
    """Weights ``mu / S * exp(-|I_i - I_j|^2 / (2 sigma^2)) + gamma`` of the pairs and sigma^2."""
    col = np.asarray(image)[ys, xs].astype(np.float32)
    diff = col[edges[:, 0]] - col[edges[:, 1]]
    d2 = np.einsum("ij,ij->i", diff, diff).astype(np.float64)
    if sigma2 is None:
        sigma2 = float(d2.mean()) if len(d2) else 1.0
    sigma2 = max(float(sigma2), 1e-6)
    w = mu / dist * np.exp(-d2 / (2.0 * sigma2)) + gamma
    return w, sigma2


def energy(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, labels01: np.ndarray) -> float:
    """Energy of a 0/1 labelling (0 = A, 1 = B) of the foreground variables."""
    x = np.asarray(labels01).astype(np.int64)
    return float(unary[np.arange(len(x)), x].sum() + weights[x[edges[:, 0]] != x[edges[:, 1]]].sum())


def fix_persistent(unary: np.ndarray, edges: np.ndarray, w: np.ndarray, fixed: np.ndarray | None = None,
                   rounds: int = 8) -> np.ndarray:
    """Persistency labels: ``(n,) int8`` -1 = undecided, 0 = A in every minimiser, 1 = B.

    ``fixed`` (optional int8 array, same coding) are labels imposed beforehand; they are folded
    into the unaries of their neighbours as well (the result is then "in every minimiser subject
    to ``fixed``")."""
    n = len(unary)
    lab = np.full(n, -1, np.int8) if fixed is None else np.asarray(fixed, np.int8).copy()
    d = (unary[:, 1] - unary[:, 0]).astype(np.float64)
    a, b = edges[:, 0], edges[:, 1]
    w = np.asarray(w, np.float64)
    # d_i changes by +w when a neighbour is fixed to A (label B now pays w), by -w for B.
    sign = np.array([1.0, -1.0])
    live = np.ones(len(w), bool)  # edges not yet folded / dropped
    for _ in range(max(int(rounds), 1)):
        ea, eb, ew = a[live], b[live], w[live]
        la, lb = lab[ea], lab[eb]
        fa = (la >= 0) & (lb < 0)
        fb = (lb >= 0) & (la < 0)
        if fa.any():
            d += np.bincount(eb[fa], ew[fa] * sign[la[fa]], minlength=n)
        if fb.any():
            d += np.bincount(ea[fb], ew[fb] * sign[lb[fb]], minlength=n)
        free_e = (la < 0) & (lb < 0)
        idx = np.nonzero(live)[0]
        live[idx[~free_e]] = False
        ea, eb, ew = ea[free_e], eb[free_e], ew[free_e]
        wsum = np.bincount(ea, ew, minlength=n) + np.bincount(eb, ew, minlength=n)
        free = lab < 0
        newA = free & (d > wsum)
        newB = free & (-d > wsum)
        if not (newA.any() or newB.any()):
            break
        lab[newA] = 0
        lab[newB] = 1
    return lab


def _margin_fix(phi: np.ndarray, ys, xs, shape, margin: float, dist: int) -> np.ndarray:
    d = phi[:, 1] - phi[:, 0]
    lab = np.full(len(d), -1, np.int8)
    H, W = shape
    k = np.ones((2 * dist + 1, 2 * dist + 1), np.uint8)
    for val, conf in ((0, d > margin), (1, -d > margin)):
        other = np.zeros((H, W), np.uint8)
        other[ys[~conf], xs[~conf]] = 1
        near = cv2.dilate(other, k) if dist > 0 else other
        ok = conf & (near[ys, xs] == 0)
        lab[ok] = val
    return lab


def solve_labels(unary: np.ndarray, edges: np.ndarray, w: np.ndarray, fixed: np.ndarray | None = None, *,
                 scale: float = DEFAULT_SCALE, backend: str = "scipy") -> np.ndarray:
    """Exact minimiser (0/1 int8 per variable) of the energy with the variables ``fixed >= 0``
    clamped: the graph holds only the free variables, fixed neighbours are folded into unaries
    (a fixed neighbour with label L adds w to the free pixel's cost of label 1 - L)."""
    n = len(unary)
    if fixed is None or not np.any(fixed >= 0):
        return binary_min_cut(unary, edges, w, scale=scale, backend=backend).astype(np.int8)
    lab = np.asarray(fixed, np.int8).copy()
    free = lab < 0
    if not free.any():
        return lab
    u = unary.astype(np.float64).copy()
    a, b = edges[:, 0], edges[:, 1]
    w = np.asarray(w, np.float64)
    for i, j in ((a, b), (b, a)):  # j fixed, i free
        m = (lab[j] >= 0) & free[i]
        lj = lab[j[m]]
        u[:, 1] += np.bincount(i[m][lj == 0], w[m][lj == 0], minlength=n)
        u[:, 0] += np.bincount(i[m][lj == 1], w[m][lj == 1], minlength=n)
    sub = np.full(n, -1, np.int64)
    fidx = np.nonzero(free)[0]
    sub[fidx] = np.arange(len(fidx))
    ee = free[a] & free[b]
    x = binary_min_cut(u[fidx], np.stack([sub[a[ee]], sub[b[ee]]], 1), w[ee], scale=scale, backend=backend)
    lab[fidx] = x.astype(np.int8)
    return lab


def estimate_sigma2(image: np.ndarray, foreground: np.ndarray, max_pixels: int = 20000) -> float:
    """Mean ``|I_i - I_j|^2`` over foreground 8-neighbour pairs, from every k-th foreground pixel
    (row-major; k chosen so that at most ``max_pixels`` pixels are used; exact when
    ``n_fg <= max_pixels``). Each used pixel contributes its pairs with its 4 forward
    neighbours (right, down, down-right, down-left) that are foreground."""
    fg = np.asarray(foreground, bool)
    H, W = fg.shape
    ys, xs = np.nonzero(fg)
    step = max(1, int(np.ceil(len(ys) / max_pixels)))
    ys, xs = ys[::step], xs[::step]
    img = np.asarray(image)
    c0 = img[ys, xs].astype(np.float32)
    tot, cnt = 0.0, 0
    for dy, dx, _ in _OFFSETS:
        y2, x2 = ys + dy, xs + dx
        ok = (y2 < H) & (x2 >= 0) & (x2 < W)
        ok[ok] = fg[y2[ok], x2[ok]]
        diff = c0[ok] - img[y2[ok], x2[ok]].astype(np.float32)
        tot += float(np.einsum("ij,ij->", diff, diff))
        cnt += int(ok.sum())
    return tot / cnt if cnt else 1.0


def _take_fg(arr, ys, xs, flat, n):
    if arr is None:
        return None
    arr = np.asarray(arr)
    if arr.ndim == 3 and arr.shape[0] == n:
        return arr
    H, W = arr.shape[:2]
    return arr.reshape(H * W, *arr.shape[2:])[flat]


def segment_view(image: np.ndarray, foreground: np.ndarray, prior: np.ndarray | None, appearance_lik: np.ndarray | None,
                 params: SegmentParams | None = None, *, return_info: bool = False):
    """Segment the foreground of one view into the two persons.

    image (H, W, 3) uint8 RGB; foreground (H, W) bool; prior (H, W, 2, 15) P(i in B_k^j)
    (Eq. 9; None allowed for ``mode="colour_only"``); appearance_lik (H, W, 2, 15)
    P(I_i | H_k^j) (None allowed for ``mode="prior_only"``). Either array may also be given
    already restricted to the foreground pixels, as ``(n, 2, 15)`` in row-major order
    (``image[foreground]`` order), which saves the gather.

    Returns labels (H, W) uint8: 0 background, 1 = A, 2 = B; with ``return_info`` also a dict
    (``n_fg``, ``n_band`` graph nodes, ``n_edges`` graph pairs, ``sigma2``, ``t_total``,
    ``t_cut`` seconds).
    """
    p = params or SegmentParams()
    t0 = time.perf_counter()
    fg = np.asarray(foreground, bool)
    H, W = fg.shape
    ys, xs = np.nonzero(fg)
    n = len(ys)
    labels = np.zeros((H, W), np.uint8)
    info = {"n_fg": n, "n_band": 0, "n_edges": 0, "sigma2": None, "t_cut": 0.0}
    if n == 0:
        info["t_total"] = time.perf_counter() - t0
        return (labels, info) if return_info else labels
    flat = ys * W + xs
    phi = data_term(_take_fg(prior, ys, xs, flat, n), _take_fg(appearance_lik, ys, xs, flat, n), p.mode, p.eps)
    sigma2 = p.sigma2
    if p.band == "margin":
        fixed = _margin_fix(phi, ys, xs, (H, W), p.margin, p.band_dist)
        free = fixed < 0
        # graph: the free pixels and their fixed neighbours (whose pairs become unaries)
        near = np.zeros((H, W), np.uint8)
        near[ys[free], xs[free]] = 1
        near = cv2.dilate(near, np.ones((3, 3), np.uint8)).astype(bool) & fg
        sub_ids = np.nonzero(near[ys, xs])[0]          # indices into the fg pixels
        sys_, sxs, e_sub, dist = neighbour_pairs(near)   # same row-major order as sub_ids
        keep = free[sub_ids[e_sub[:, 0]]] | free[sub_ids[e_sub[:, 1]]]
        edges, dist = sub_ids[e_sub[keep]], dist[keep]
        if sigma2 is None:
            sigma2 = estimate_sigma2(image, fg)
    elif p.band in ("exact", None, "none", False):
        _, _, edges, dist = neighbour_pairs(fg)
        fixed = None
        if sigma2 is None:
            sigma2 = estimate_sigma2(image, fg)
    else:
        raise ValueError(f"band must be 'exact', 'margin' or None, got {p.band!r}")
    w, sigma2 = pairwise_weights(image, ys, xs, edges, dist, p.mu, p.gamma, sigma2)
    if p.band == "exact":
        fixed = fix_persistent(phi, edges, w, rounds=p.band_rounds)
    t1 = time.perf_counter()
    x = solve_labels(phi, edges, w, fixed, scale=p.scale, backend=p.backend)
    info["t_cut"] = time.perf_counter() - t1
    labels[ys, xs] = (x + 1).astype(np.uint8)
    info["n_band"] = int(n if fixed is None else (fixed < 0).sum())
    info["n_edges"] = int(len(edges))
    info["sigma2"] = sigma2
    info["t_total"] = time.perf_counter() - t0
    return (labels, info) if return_info else labels


def view_energy(image, foreground, prior, appearance_lik, labels, params: SegmentParams | None = None) -> float:
    """Energy Psi (Eq. 1) of a label map (1 = A, 2 = B on the foreground) under ``params``."""
    p = params or SegmentParams()
    fg = np.asarray(foreground, bool)
    ys, xs, edges, dist = neighbour_pairs(fg)
    n, W = len(ys), fg.shape[1]
    flat = ys * W + xs
    phi = data_term(_take_fg(prior, ys, xs, flat, n), _take_fg(appearance_lik, ys, xs, flat, n), p.mode, p.eps)
    sigma2 = p.sigma2 if p.sigma2 is not None else estimate_sigma2(image, fg)
    w, _ = pairwise_weights(image, ys, xs, edges, dist, p.mu, p.gamma, sigma2)
    return energy(phi, edges, w, np.asarray(labels)[ys, xs].astype(np.int64) - 1)
