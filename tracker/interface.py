"""The tracker contract: what every tracker of the suite implements.

A tracker is driven frame by frame by :func:`mhhi.tracker.driver.track_sequence`:

1. ``tracker.start(seq, first_frame, first_poses)`` once. ``seq`` is an open
   :class:`mhhi.sequence.Sequence` (images, silhouettes, calibration ``seq.rig``, actor models
   ``seq.actors``); ``first_poses (n_actors, 39)`` are the poses of the first tracked frame
   (the paper's evaluation initialises from them; the driver takes them from the ground
   truth or from a user's file).
2. ``tracker.step(frame) -> FrameEstimate`` for every tracked frame in increasing order,
   the first frame included. A tracker must only read what a real tracker could: images,
   silhouettes, calibration and actor models of frames <= ``frame``. Ground truth (``seq.gt``)
   is reserved for the classes that declare ``uses_ground_truth = True`` (``oracle``,
   ``noisy-oracle``, ``liu2011-seg*``); every other tracker gets
   ``seq.without_ground_truth()`` (:class:`mhhi.sequence.SequenceView`, no ``gt``) and runs
   under :class:`mhhi.ground_truth.GroundTruthGuard`, so reading ``gt/`` fails its run.

The driver times each ``step``, writes labels as they come and the run folder at the end
(:mod:`mhhi.run`). A tracker that reports its own stage timings returns them in
``FrameEstimate.timings``; the driver adds the unaccounted rest as stage ``other``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numbers

import numpy as np

__all__ = ["FrameEstimate", "Tracker", "TrackerError", "check_non_negative", "check_param_type"]


class TrackerError(ValueError):
    """A tracker cannot run on this input (the message says why and names the parameter/file)."""


@dataclass
class FrameEstimate:
    """One frame's estimate.

    poses : (n_actors, 39) pose vectors in the sequence's actor order.
    vertices : optional {actor name: (V, 3)} estimated surfaces (world metres); absent ->
        the actor model skinned with ``poses``.
    labels : optional {camera name: (H, W) uint8} person labels (0 background, i + 1 =
        actors[i]) for every camera; a segmenting tracker returns them on every frame.
    timings : optional {stage: seconds} of this frame.
    """

    poses: np.ndarray
    vertices: dict[str, np.ndarray] | None = None
    labels: dict[str, np.ndarray] | None = None
    timings: dict[str, float] = field(default_factory=dict)


class Tracker:
    """Base class of trackers. Subclasses set ``name``, ``defaults`` (parameter -> default
    value; the registry checks user parameters against it) and implement :meth:`start`
    and :meth:`step`. ``segments`` says whether ``step`` returns labels; ``uses_ground_truth``
    whether it reads the sequence's ground truth (only then is it given it)."""

    name: ClassVar[str] = "tracker"
    defaults: ClassVar[dict[str, Any]] = {}
    segments: ClassVar[bool] = False
    uses_ground_truth: ClassVar[bool] = False

    def __init__(self, **params: Any) -> None:
        """Check ``params`` against ``defaults`` and store ``self.params`` (defaults overlaid).

        Unknown names, and values of the wrong type for a parameter whose default is a bool,
        int or float, raise one :class:`TrackerError` naming the tracker and the parameter
        (:func:`check_param_type`); other defaults (str, None, lists) are the subclass's to check."""
        unknown = sorted(set(params) - set(self.defaults))
        if unknown:
            raise TrackerError(f"tracker {self.name!r}: unknown parameter(s) {unknown}; valid: {sorted(self.defaults) or 'none'}")
        checked = {k: check_param_type(self.name, k, v, self.defaults[k]) for k, v in params.items()}
        self.params = {**self.defaults, **checked}

    def start(self, seq, first_frame: int, first_poses: np.ndarray) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def step(self, frame: int) -> FrameEstimate:  # pragma: no cover - interface
        raise NotImplementedError


def check_non_negative(tracker: str, params: dict[str, Any], keys) -> None:
    """One :class:`TrackerError` naming the tracker and the parameter unless each of ``keys``
    in ``params`` is a finite number >= 0 (booleans are not numbers here)."""
    for k in keys:
        v = params[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
            raise TrackerError(f"tracker {tracker!r}: {k} must be a number >= 0, got {v!r}")


def check_param_type(tracker: str, key: str, value: Any, default: Any) -> Any:
    """``value`` of parameter ``key`` checked against the type of its ``default``; one
    :class:`TrackerError` naming the tracker and the parameter otherwise. NumPy scalars are
    returned as the Python value they hold; anything else is returned unchanged.

    - bool default: only ``True`` / ``False``.
    - int default (not bool): an integer, not a bool. A float is refused even when integral
      (``2.0``): an int parameter is a count, an index or a seed, and a float there usually
      means a mistyped value or a scale put in the wrong place (``seed=1.5`` used to run as
      seed 1), so the user writes the integer.
    - float default: an int or a float, not a bool.
    - other defaults (str, None, ...): not checked here.
    """
    is_bool = isinstance(value, (bool, np.bool_))
    if isinstance(default, (bool, np.bool_)):
        if not is_bool:
            raise TrackerError(f"tracker {tracker!r}: parameter {key} must be true or false, got {value!r}")
    elif isinstance(default, numbers.Integral):
        if is_bool or not isinstance(value, numbers.Integral):
            why = " (an integer parameter; write it without a decimal point)" if isinstance(value, float) and float(value).is_integer() else ""
            raise TrackerError(f"tracker {tracker!r}: parameter {key} must be an integer, got {value!r}{why}")
    elif isinstance(default, numbers.Real):
        if is_bool or not isinstance(value, numbers.Real):
            raise TrackerError(f"tracker {tracker!r}: parameter {key} must be a number, got {value!r}")
    else:
        return value
    return value.item() if isinstance(value, np.generic) else value
