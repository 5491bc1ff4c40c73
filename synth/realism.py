"""Realism levels of the synthesizer: how the person filmed differs from the template a
tracker is given (the registry ``mhhi synth --realism`` reads its choices from).

=========  ==========================================================================================
level      what differs
=========  ==========================================================================================
clean      nothing: the tracker's template in ``actors/`` is the rendered mesh, skinned as it was
           rendered, in painted-on tight clothes (the sequences of generator version 3; old results
           stay comparable)
studio     the template is a *scan* of the performer (:mod:`mhhi.synth.actors.scan`: re-meshed,
           smoothed, noisy, holes filled, rigged by bone heat); the performer wears an everyday
           outfit drawn from the wardrobe (:func:`mhhi.synth.garments.draw_wardrobe`, level
           ``studio``) simulated as cloth (:mod:`mhhi.synth.cloth_sim`), and its body deforms beyond
           skinning (:mod:`mhhi.synth.body_deformation`: corrective shapes and soft tissue)
hard       as ``studio``, with loose garments on both actors: a skirt or dress and a loose top
=========  ==========================================================================================

The performer (body plus garments) is ground truth (``gt/performers/``, ``gt/surfaces/``); the
scan goes to ``actors/``.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RealismLevel:
    """name; ``scan``: trackers get a scan instead of the performer's mesh; ``wardrobe``: the
    :func:`mhhi.synth.garments.draw_wardrobe` level (None = no simulated garments);
    ``deformation``: the body deforms beyond skinning."""

    name: str
    scan: bool
    wardrobe: str | None
    deformation: bool
    description: str


REALISM: dict[str, RealismLevel] = {
    "clean": RealismLevel("clean", False, None, False, "the template is the rendered mesh (no model error)"),
    "studio": RealismLevel("studio", True, "studio", True,
                           "scanned template, everyday simulated garments, body deformation"),
    "hard": RealismLevel("hard", True, "hard", True,
                         "as studio, with a skirt or dress and a loose top on both actors"),
}


def realism_names() -> tuple[str, ...]:
    return tuple(REALISM)


def realism_level(name: str) -> RealismLevel:
    """The level called ``name``; ValueError naming it and the known levels otherwise."""
    try:
        return REALISM[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown realism level {name!r} (known: {', '.join(REALISM)})") from None


__all__ = ["RealismLevel", "REALISM", "realism_names", "realism_level"]
