"""Marker-to-vertex error of Liu et al., CVPR 2011, section 6.

Definition (paper, sec. 6, "Quantitative Evaluation"): "After tracking and surface
reconstruction, 38 vertices on the mesh surface are associated with the 38 tracked markers
(pairing is done in the first reconstructed frame)"; the paper reports "the average distance
between the markers and their corresponding vertices across all 500 frames" and its standard
deviation. Here, for markers ``m`` and frames ``t`` (arguments always ``(gt, estimate)``:
ground-truth markers first, estimated mesh vertices second):

* :func:`pair_markers` -- ``pairing[m] = argmin_v ||markers0[m] - vertices0[v]||`` on the
  first frame (ties broken by the KD-tree, i.e. arbitrarily among equidistant vertices);
* :func:`marker_errors` -- ``e[t, m] = ||markers[t, m] - vertices[t, pairing[m]]||``, metres
  (:func:`marker_errors_mm`: the same in millimetres, the samples of the ``marker_*`` metrics);
* :func:`error_summary` -- mean / std / median / p90 / max of all finite entries of ``e``
  (usually passed in millimetres, ``1000 * e``; the summary keeps the unit of its input), the
  reductions of :mod:`mhhi.metrics.reductions`. The paper's figures are the mean and std.

The pairing is fixed after the first frame: a mesh that slides under a marker is charged
for it. Missing markers are NaN coordinates: their errors are NaN and the summary ignores
them. All inputs are metres.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .reductions import reduce

__all__ = ["pair_markers", "marker_errors", "marker_errors_mm", "error_summary"]


def _points(a, name: str, fn: str, want: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != want.count(",") + 1 or a.shape[-1] != 3:
        raise ValueError(f"{fn}: {name} must have shape {want}, got {a.shape}")
    return a


def pair_markers(markers0: np.ndarray, vertices0: np.ndarray) -> np.ndarray:
    """Nearest mesh vertex of each marker in one (the first) frame.

    markers0 : (M, 3) marker positions, metres; a row with a non-finite coordinate is a
        missing marker.
    vertices0 : (V, 3) mesh vertex positions, metres, V >= 1, all finite.
    Returns ``pairing`` (M,) int64 with ``pairing[m] = argmin_v ||markers0[m] - vertices0[v]||``
    (scipy ``cKDTree``, exact Euclidean nearest neighbour), or ``-1`` for a missing marker
    (its errors in :func:`marker_errors` are then NaN in every frame).
    """
    m = _points(markers0, "markers0", "pair_markers", "(M, 3)")
    v = _points(vertices0, "vertices0", "pair_markers", "(V, 3)")
    if len(v) == 0:
        raise ValueError("pair_markers: vertices0 is empty (need at least one vertex)")
    if not np.isfinite(v).all():
        raise ValueError("pair_markers: vertices0 contains non-finite coordinates")
    pairing = np.full(len(m), -1, dtype=np.int64)
    ok = np.isfinite(m).all(axis=1)
    if ok.any():
        _, idx = cKDTree(v).query(m[ok], k=1)
        pairing[ok] = idx
    return pairing


def marker_errors(markers: np.ndarray, vertices: np.ndarray, *, pairing: np.ndarray | None = None) -> np.ndarray:
    """Per-frame distance of each marker to its paired vertex.

    markers : (T, M, 3) marker positions, metres (NaN = marker missing in that frame).
    vertices : (T, V, 3) reconstructed mesh vertices, metres, same T.
    pairing : (M,) int vertex index per marker (``-1`` = unpaired); None pairs each marker
        with its nearest vertex in frame 0 (:func:`pair_markers` on ``markers[0]``,
        ``vertices[0]``), the paper's protocol.
    Returns ``e`` (T, M) float64, ``e[t, m] = ||markers[t, m] - vertices[t, pairing[m]]||``
    in metres; NaN where the marker is missing or unpaired.
    """
    mk = _points(markers, "markers", "marker_errors", "(T, M, 3)")
    vt = _points(vertices, "vertices", "marker_errors", "(T, V, 3)")
    if mk.shape[0] != vt.shape[0]:
        raise ValueError(f"marker_errors: markers and vertices must have the same number of frames, got {mk.shape[0]} and {vt.shape[0]}")
    T, M = mk.shape[:2]
    if pairing is None:
        if T == 0:
            return np.zeros((0, M))
        pairing = pair_markers(mk[0], vt[0])
    pairing = np.asarray(pairing)
    if pairing.shape != (M,) or not np.issubdtype(pairing.dtype, np.integer):
        raise ValueError(f"marker_errors: pairing must be an (M,) = ({M},) integer array, got shape {pairing.shape} dtype {pairing.dtype}")
    if pairing.size and (pairing.max() >= vt.shape[1] or pairing.min() < -1):
        raise ValueError(f"marker_errors: pairing indices must lie in [-1, {vt.shape[1] - 1}] (V = {vt.shape[1]}), got [{pairing.min()}, {pairing.max()}]")
    ok = pairing >= 0
    e = np.full((T, M), np.nan)
    e[:, ok] = np.linalg.norm(mk[:, ok] - vt[:, pairing[ok]], axis=-1)
    return e


def marker_errors_mm(markers: np.ndarray, vertices: np.ndarray, *, pairing: np.ndarray | None = None) -> np.ndarray:
    """:func:`marker_errors` in millimetres, ``1000 e[t, m]``, (T, M): the samples of the
    ``marker_*`` metrics (their statistics are taken in mm)."""
    return marker_errors(markers, vertices, pairing=pairing) * 1000.0


#: error_summary key -> reduction of mhhi.metrics.reductions
_SUMMARY = {"mean": "nanmean", "std": "nanstd", "median": "nanmedian", "p90": "nanp90", "max": "nanmax"}


def error_summary(errors_mm: np.ndarray) -> dict[str, float]:
    """Summary statistics of marker errors (any shape, e.g. (T, M); unit kept, usually mm).

    Over the finite entries ``x`` of ``errors_mm`` (NaN = missing marker, ignored):
    ``mean``; ``std`` population standard deviation (ddof = 0); ``median``; ``p90`` the 90th
    percentile with numpy's default linear interpolation (``np.percentile(x, 90)``);
    ``max``. With no finite entry every value is NaN; an infinite entry is a ValueError.
    Returns plain Python floats.
    """
    x = np.asarray(errors_mm, dtype=np.float64).ravel()
    if np.isinf(x).any():
        raise ValueError("error_summary: errors_mm contains infinite values")
    return {k: reduce(r, x) for k, r in _SUMMARY.items()}
