"""Per-sequence reductions: how a metric's samples become its one summary number.

A metric's compute function returns an array of samples ``x``, frame first: per frame
``(T,)``, per frame and marker ``(T, M)``, per frame and view ``(T, C)``, per frame and
joint / limb. Its registry entry (:mod:`mhhi.metrics.registry`) names one reduction of
:data:`REDUCTIONS`, which maps ``x`` to the summary value, a Python float:

``mean``                ``(1/n) sum_k x_k`` over all ``n`` entries; a NaN entry makes it NaN
``sum``                 ``sum_k x_k`` (e.g. the count of flagged frames)
``median``, ``max``     over all entries (a NaN entry makes them NaN)
``nanmean``             mean over the non-NaN entries
``nanstd``              population standard deviation (ddof = 0) over the non-NaN entries
``nanmedian``           median over the non-NaN entries
``nanp90``              90th percentile over the non-NaN entries, linear interpolation
                        between order statistics (``np.percentile(x, 90)``)
``nanmax``              largest non-NaN entry
``max_of_frame_means``  ``max_t m_t`` over the frames with a value, ``m_t`` the mean of the
                        non-NaN entries of frame ``t`` (``x[t]``)
``pooled_precision``    counts ``x (T, 3)`` per frame ``(TP, FP, FN)``, summed over the frames
                        (rows with a NaN skipped): ``TP / (TP + FP)``
``pooled_recall``       the same counts: ``TP / (TP + FN)``
``pooled_f1``           the same counts: ``2 TP / (2 TP + FP + FN)`` (= 2 P R / (P + R))
``mean_of_pooled_ratios``  ``x (T, K, 2)`` per frame and threshold ``k`` a numerator and a
                        denominator: ``mean_k (sum_t x[t, k, 0]) / max(1, sum_t x[t, k, 1])``
                        (HOTA's AssA over its alpha thresholds; 0 at a ``k`` whose
                        denominators sum to 0, as TrackEval)

The pooled counts are NaN where their denominator is 0 (nothing to count: no contact
anywhere, for instance), and with no frames. NaN marks a missing sample (a marker missing in a frame, a view in which a person is neither
seen nor predicted): the ``nan``-reductions skip it, and give NaN when nothing is left. An
infinite sample is invalid input to them (ValueError), never a value. :func:`breakdown`
gives the same mean restricted to one frame, marker or view (the detail tables).
"""
from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np

__all__ = ["REDUCTIONS", "reduce", "breakdown", "quiet"]


def quiet():
    """Silence numpy's 'mean of empty slice' warnings (NaN is the documented answer)."""
    return warnings.catch_warnings(action="ignore", category=RuntimeWarning)


def _present(x: np.ndarray, name: str) -> np.ndarray:
    """The non-NaN entries of ``x``, flattened; ValueError on an infinite entry."""
    if np.isinf(x).any():
        raise ValueError(f"{name}: the samples contain infinite values (NaN marks a missing sample)")
    return x[~np.isnan(x)]


def _skipping_nan(name: str, fn: Callable[[np.ndarray], float]) -> Callable[[np.ndarray], float]:
    """The reduction ``fn`` over the non-NaN entries (:func:`_present`), NaN when none is left."""
    def reduction(x: np.ndarray) -> float:
        v = _present(x, name)
        return float(fn(v)) if v.size else float("nan")
    return reduction


def _max_of_frame_means(x: np.ndarray) -> float:
    _present(x, "max_of_frame_means")
    if x.ndim < 2:
        raise ValueError(f"max_of_frame_means: the samples must be (T, ...) with entries per frame, got shape {x.shape}")
    return float(np.nanmax(np.nanmean(x, axis=tuple(range(1, x.ndim))))) if x.shape[0] else float("nan")


def _counts(x: np.ndarray, name: str) -> tuple[float, float, float]:
    """Summed ``(TP, FP, FN)`` of per-frame counts (T, 3), rows with a NaN skipped."""
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"{name}: the samples must be per-frame counts (T, 3) = (TP, FP, FN), got shape {x.shape}")
    _present(x, name)
    x = x[~np.isnan(x).any(axis=1)]
    tp, fp, fn = x.sum(axis=0) if len(x) else (0.0, 0.0, 0.0)
    return float(tp), float(fp), float(fn)


def _ratio(num: float, den: float) -> float:
    return num / den if den > 0 else float("nan")


def _pooled_precision(x: np.ndarray) -> float:
    tp, fp, _ = _counts(x, "pooled_precision")
    return _ratio(tp, tp + fp)


def _pooled_recall(x: np.ndarray) -> float:
    tp, _, fn = _counts(x, "pooled_recall")
    return _ratio(tp, tp + fn)


def _pooled_f1(x: np.ndarray) -> float:
    tp, fp, fn = _counts(x, "pooled_f1")
    return _ratio(2.0 * tp, 2.0 * tp + fp + fn)


def _mean_of_pooled_ratios(x: np.ndarray) -> float:
    if x.ndim != 3 or x.shape[2] != 2:
        raise ValueError(f"mean_of_pooled_ratios: the samples must be (T, K, 2) numerators and denominators, got shape {x.shape}")
    _present(x, "mean_of_pooled_ratios")
    if x.shape[0] == 0 or x.shape[1] == 0:
        return float("nan")
    s = np.nansum(x, axis=0)                                   # (K, 2)
    return float(np.mean(s[:, 0] / np.maximum(1.0, s[:, 1])))


#: Reduction name -> function of the samples (module docstring).
REDUCTIONS: dict[str, Callable[[np.ndarray], float]] = {
    "mean": lambda x: float(np.mean(x)),
    "sum": lambda x: float(np.sum(x)),
    "median": lambda x: float(np.median(x)),
    "max": lambda x: float(np.max(x)),
    "nanmean": _skipping_nan("nanmean", np.mean),
    "nanstd": _skipping_nan("nanstd", np.std),  # population std, ddof = 0
    "nanmedian": _skipping_nan("nanmedian", np.median),
    "nanp90": _skipping_nan("nanp90", lambda v: np.percentile(v, 90)),
    "nanmax": _skipping_nan("nanmax", np.max),
    "max_of_frame_means": _max_of_frame_means,
    "pooled_precision": _pooled_precision,
    "pooled_recall": _pooled_recall,
    "pooled_f1": _pooled_f1,
    "mean_of_pooled_ratios": _mean_of_pooled_ratios,
}


def reduce(name: str, samples) -> float:
    """``REDUCTIONS[name](samples)``, without numpy's empty-slice warnings; ValueError naming
    the valid reductions for an unknown name."""
    try:
        fn = REDUCTIONS[name]
    except KeyError:
        raise ValueError(f"unknown reduction {name!r}; valid: {', '.join(REDUCTIONS)}") from None
    with np.errstate(all="ignore"), quiet():
        return fn(np.asarray(samples))


def breakdown(samples, axis: int) -> list[float]:
    """Mean of the non-NaN samples at each index along ``axis``: ``[nanmean(x[..., k, ...])
    for k]`` (axis 0: per frame; axis 1: per marker or per view), NaN where none is left."""
    x = np.asarray(samples)
    if not 0 <= axis < x.ndim:
        raise ValueError(f"breakdown: axis {axis} does not exist in samples of shape {x.shape}")
    lead = (slice(None),) * axis
    with np.errstate(all="ignore"), quiet():
        return [float(np.nanmean(x[lead + (k,)])) for k in range(x.shape[axis])]
