"""Exact binary s-t min cut for submodular pairwise energies.

Energy over ``n`` binary variables ``x_i in {0, 1}``::

    E(x) = sum_i unary[i, x_i] + sum_e weights[e] * [x_{edges[e,0]} != x_{edges[e,1]}]

with ``weights >= 0`` (Potts / contrast terms: submodular), so one s-t min cut gives a global
minimum (Boykov & Jolly 2001; Kolmogorov & Zabih 2004).

Graph construction (nodes ``0..n-1`` variables, ``n`` source, ``n+1`` sink; a node on the
source side gets label 0, on the sink side label 1):

* unaries are shifted per node so that ``min(unary[i]) = 0`` (a constant); the remaining cost
  ``d_i = unary[i,1] - unary[i,0]`` becomes ``s -> i`` with capacity ``d_i`` if ``d_i > 0`` (cut
  when ``i`` takes label 1) or ``i -> t`` with capacity ``-d_i`` otherwise (cut when ``i`` takes 0);
* each pairwise edge becomes two arcs ``i -> j`` and ``j -> i`` of capacity ``w``.

Capacities must be integers for :func:`scipy.sparse.csgraph.maximum_flow` (Dinic / Edmonds-Karp,
exact). Float costs are multiplied by ``scale`` (default 1000, i.e. a resolution of 0.001 energy
units per term) and rounded; the minimum found is then exact for the *rounded* energy, and its
true energy is within ``0.5 / scale`` per rounded term (unaries count once, edges once) of the
true minimum. If the total capacity out of the source (the largest possible flow) would not fit
in int32 the scale is reduced automatically (see :func:`int_capacities`). Pass ``scale=None`` to
feed costs that are already integers unchanged.

The cut is read off the residual graph: the source side is the set of nodes reachable from the
source through arcs with ``capacity - flow > 0`` (BFS with
:func:`scipy.sparse.csgraph.breadth_first_order`).

``backend="pymaxflow"`` uses PyMaxflow (GPL-3.0, optional extra, never required) when importable.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, maximum_flow

INT32_MAX = np.iinfo(np.int32).max
DEFAULT_SCALE = 1000.0


def energy(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, labels: np.ndarray) -> float:
    """E(labels) of the energy defined in the module docstring (float64)."""
    unary = np.asarray(unary, dtype=np.float64)
    x = np.asarray(labels).astype(np.int64)
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    u = unary[np.arange(len(x)), x].sum()
    return float(u + w[x[e[:, 0]] != x[e[:, 1]]].sum())


def int_capacities(tcap: np.ndarray, w: np.ndarray, scale: float | None) -> tuple[np.ndarray, np.ndarray, float]:
    """Round non-negative terminal capacities ``tcap`` and edge weights ``w`` to int64 after
    multiplying by ``scale``. The scale is lowered so that the sum of all terminal capacities
    (an upper bound of the max flow and hence of every flow value) and every single arc fit in
    int32. Returns ``(tcap_int, w_int, scale_used)``."""
    if scale is None:
        return np.rint(tcap).astype(np.int64), np.rint(w).astype(np.int64), 1.0
    bound = float(tcap.sum()) + (float(w.max()) if len(w) else 0.0) * 2.0 + 1.0
    s = float(scale)
    if bound * s > INT32_MAX * 0.5:
        s = INT32_MAX * 0.5 / bound
    return np.rint(tcap * s).astype(np.int64), np.rint(w * s).astype(np.int64), s


def _scipy_cut(n: int, src_cap: np.ndarray, snk_cap: np.ndarray, ei: np.ndarray, ej: np.ndarray,
               w: np.ndarray, method: str = "dinic") -> np.ndarray:
    s, t = n, n + 1
    ids = np.arange(n, dtype=np.int64)
    ms = src_cap > 0
    mt = snk_cap > 0
    keep = w > 0
    ei, ej, w = ei[keep], ej[keep], w[keep]
    rows = np.concatenate([np.full(ms.sum(), s), ids[mt], ei, ej])
    cols = np.concatenate([ids[ms], np.full(mt.sum(), t), ej, ei])
    caps = np.concatenate([src_cap[ms], snk_cap[mt], w, w]).astype(np.int32)
    # COO -> CSR sums duplicate arcs (e.g. an edge listed twice), which is what we want.
    g = sp.csr_matrix((caps, (rows.astype(np.int32), cols.astype(np.int32))), shape=(n + 2, n + 2))
    g.sum_duplicates()
    if not ms.any() or not mt.any():
        # No augmenting path can exist: source side = every node reachable from s.
        reach = breadth_first_order(g, s, directed=True, return_predecessors=False)
    else:
        flow = maximum_flow(g, s, t, method=method).flow
        resid = (g - flow).tocsr()  # includes reverse residual arcs (flow is antisymmetric)
        resid.data[resid.data < 0] = 0  # cannot happen, defensive
        resid.eliminate_zeros()
        reach = breadth_first_order(resid, s, directed=True, return_predecessors=False)
    lab = np.ones(n + 2, dtype=bool)
    lab[reach] = False
    return lab[:n]


def _pymaxflow_cut(n, src_cap, snk_cap, ei, ej, w):  # pragma: no cover - optional extra
    import maxflow  # GPL-3.0: optional, never required

    g = maxflow.Graph[int](n, len(ei))
    nodes = g.add_nodes(n)
    for a, b, c in zip(ei.tolist(), ej.tolist(), w.tolist()):
        if c > 0:
            g.add_edge(nodes[a], nodes[b], c, c)
    g.add_grid_tedges(nodes, src_cap, snk_cap)
    g.maxflow()
    return g.get_grid_segments(nodes).astype(bool)  # True = sink side = label 1


def binary_min_cut(unary: np.ndarray, edges: np.ndarray, weights: np.ndarray, *, scale: float | None = DEFAULT_SCALE,
                   backend: str = "scipy", method: str = "dinic") -> np.ndarray:
    """Globally minimise the binary energy of the module docstring.

    Parameters
    ----------
    unary : (n, 2) float, cost of label 0 / label 1 per variable.
    edges : (m, 2) int, variable index pairs (each unordered pair once; duplicates add up).
    weights : (m,) float >= 0, cost paid when the two ends take different labels.
    scale : float multiplier before rounding to integer capacities (None: costs already integral).
    backend : "scipy" (default, BSD) or "pymaxflow" (optional GPL extra, if importable).

    Returns
    -------
    (n,) bool, True = label 1.
    """
    unary = np.asarray(unary, dtype=np.float64)
    n = unary.shape[0]
    if unary.ndim != 2 or unary.shape[1] != 2:
        raise ValueError(f"unary must be (n, 2), got {unary.shape}")
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(w) != len(e):
        raise ValueError("edges and weights differ in length")
    if len(w) and w.min() < 0:
        raise ValueError("pairwise weights must be >= 0 (submodular)")
    if not np.all(np.isfinite(unary)) or not np.all(np.isfinite(w)):
        raise ValueError("costs must be finite")
    if n == 0:
        return np.zeros(0, dtype=bool)
    d = unary[:, 1] - unary[:, 0]
    tcap = np.abs(d)
    tcap_i, w_i, _ = int_capacities(tcap, w, scale)
    src = np.where(d > 0, tcap_i, 0)
    snk = np.where(d < 0, tcap_i, 0)
    if backend == "pymaxflow":
        return _pymaxflow_cut(n, src, snk, e[:, 0], e[:, 1], w_i)
    if backend != "scipy":
        raise ValueError(f"unknown backend {backend!r}")
    return _scipy_cut(n, src, snk, e[:, 0], e[:, 1], w_i, method=method)


def pymaxflow_available() -> bool:
    try:
        import maxflow  # noqa: F401
    except Exception:
        return False
    return True
