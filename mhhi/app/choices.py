"""Command-line choices read from the registries, loaded only when argparse looks at them.

``mhhi inspect`` should not import the trackers to build its parser, so each list of choices
is a sequence that asks its registry on first use: when an option is checked against it, or
when ``--help`` prints it.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence


class RegistryChoices(Sequence):
    """The names a registry holds, fetched by ``load()`` on first use and then kept."""

    def __init__(self, load: Callable[[], Sequence[str]]):
        self._load = load
        self._names: list[str] | None = None

    def _get(self) -> list[str]:
        if self._names is None:
            self._names = list(self._load())
        return self._names

    def __getitem__(self, i):
        return self._get()[i]

    def __len__(self) -> int:
        return len(self._get())

    def __contains__(self, name: object) -> bool:
        return name in self._get()

    def __repr__(self) -> str:
        return f"RegistryChoices({self._get()!r})"


def synth_presets() -> list[str]:
    """The synthesizer's presets (:data:`mhhi.synth.pipeline.PRESETS`)."""
    from mhhi.synth.pipeline import PRESETS

    return list(PRESETS)


def interactions() -> list[str]:
    """The registered two-person interactions (:mod:`mhhi.synth.interactions`)."""
    from mhhi.synth.interactions import interaction_names

    return interaction_names()


def trackers() -> list[str]:
    """The registered trackers (:func:`mhhi.tracker.registry.tracker_names`)."""
    from mhhi.tracker.registry import tracker_names

    return tracker_names()


def segmentation_variants() -> list[str]:
    """``liu2011-seg`` and its ablations (:data:`mhhi.tracker.segment_tracker.VARIANTS`)."""
    from mhhi.tracker.segment_tracker import VARIANTS

    return list(VARIANTS)


def realism_levels() -> list[str]:
    """The synthesizer's realism levels (:data:`mhhi.synth.realism.REALISM`)."""
    from mhhi.synth.realism import realism_names

    return list(realism_names())
