"""Per-stage timings of one tracker frame (``FrameEstimate.timings``, the run's ``timings.csv``)."""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from time import perf_counter

__all__ = ["StageTimer"]


class StageTimer:
    """Seconds per stage of one frame: ``with timer("sift"): ...`` adds the block's wall time
    to stage ``sift`` (a stage timed several times accumulates).

    Nested blocks are exclusive: while an inner stage runs the outer stage's clock stops, so
    every second is counted in one stage only (the per-person ``contours`` stage of
    :mod:`mhhi.tracker.liu2011` holds the SIFT matching it calls as stage ``sift``). Stages
    keep the order in which they are first timed, declared (:meth:`declare`, 0 seconds until
    timed) or added (:meth:`add`); :attr:`seconds` is the ``{stage: seconds}`` dict."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self._stack: list[str] = []
        self._since = 0.0

    def declare(self, *stages: str) -> None:
        """Stages reported (with 0 seconds) even where this frame does not run them."""
        for s in stages:
            self.seconds.setdefault(s, 0.0)

    def add(self, stage: str, seconds: float) -> None:
        """``seconds`` measured elsewhere (e.g. a sub-step's own timings) added to ``stage``."""
        self.seconds[stage] = self.seconds.get(stage, 0.0) + seconds

    @contextmanager
    def __call__(self, stage: str) -> Iterator[None]:
        now = perf_counter()
        if self._stack:
            self.add(self._stack[-1], now - self._since)
        self.declare(stage)
        self._stack.append(stage)
        self._since = now
        try:
            yield
        finally:
            now = perf_counter()
            self.add(self._stack.pop(), now - self._since)
            self._since = now
