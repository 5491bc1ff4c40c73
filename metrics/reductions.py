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

NaN marks a missing sample (a marker missing in a frame, a view in which a person is neither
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
