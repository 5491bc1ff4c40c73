"""The interactions by name: each entry holds its one-line description, its clip generator, its
default parameters and what the tests may expect of it; :func:`generate_interaction` validates
the call and hands it to the entry's generator.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from . import bvh, dance, handshake, hug, leapfrog, martial_arts, walk_around
from .common import MotionClip, staged


@dataclass(frozen=True)
class Interaction:
    """One registered interaction.

    name : the name :func:`generate_interaction` (and ``mhhi synth --interaction``) takes.
    description : one line for help texts.
    generate : ``(actors, n_frames, fps, seed, params) -> MotionClip``; ``params`` complete
        (the defaults overridden by the caller's).
    defaults : every parameter the generator takes, with its default.
    contact : the generator brings the two bodies into contact on some frames.
    required : parameters a caller must give (their default, None, is not usable).
    min_frames : the shortest clip the generator makes.
    """

    name: str
    description: str
    generate: Callable[..., MotionClip]
    defaults: dict = field(default_factory=dict)
    contact: bool = True
    required: tuple[str, ...] = ()
    min_frames: int = 2


def _staged(name: str, description: str, choreography: Callable, defaults: dict, contact: bool = True) -> Interaction:
    """An entry whose clip is a choreography placed and resolved by :func:`~.common.staged`."""
    return Interaction(name, description, staged(name, choreography), defaults, contact)


#: name -> entry, in the order of the command line's help.
INTERACTIONS: dict[str, Interaction] = {e.name: e for e in (
    _staged("dance", "two-hand hold with sway; B turns under the raised joined hands",
            dance.choreography, {"bpm": 100.0, "turn": True, "turn_start": 0.35}),
    _staged("martial-arts", "alternating punches (blocked with a raised forearm) and front kicks (partner steps back)",
            martial_arts.choreography,
            {"gap": None, "period": 1.1, "kick_deg": 75.0, "step_back": 0.22, "standoff": 0.03}),
    _staged("hug", "walk in, arms round the partner's back (the taller over the shoulders, the other round the waist), "
            "sway, release", hug.choreography, {"approach": 0.35, "sway_hz": 0.5, "sway_deg": 6.0, "spread": 0.06}),
    _staged("handshake", "right hands clasped and shaken; A pats B's right shoulder",
            handshake.choreography, {"gap": None, "shake_hz": 2.2, "pat": True}),
    _staged("leapfrog", "B crouches; A runs up, hands on B's back, vaults over legs astride, lands in front",
            leapfrog.choreography,
            {"flight": 1.1, "height": 0.25, "clearance": 0.05, "takeoff": 0.5, "landing": 0.35,
             "cadence": 1.6, "straddle_deg": 55.0, "straddle_flex": 25.0, "lean_deg": 30.0, "plant_lean_deg": 50.0,
             "release": 0.6, "hands_apart": 0.30, "hands_at": 0.3, "palm_deg": -55.0}),
    _staged("walk-around", "both walk a circle around their common centre",
            walk_around.choreography, {"radius": 0.7, "speed": 0.8}, contact=False),
    Interaction("bvh", "two recorded people from two BVH files (files=[A.bvh, B.bvh]), their relation kept",
                bvh.generate, {"files": None, "start": 1}, contact=False, required=("files",), min_frames=1),
)}


def interaction_names() -> list[str]:
    """The registered names, in the order of the command line's help."""
    return list(INTERACTIONS)


def get_interaction(name: str) -> Interaction:
    """The entry of ``name``; ValueError listing the valid names when there is none."""
    try:
        return INTERACTIONS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown interaction {name!r}; valid names: {', '.join(INTERACTIONS)}") from None


def interaction_description(name: str) -> str:
    """The one-line description of interaction ``name``."""
    return get_interaction(name).description


def generate_interaction(name: str, actors, n_frames: int, fps: float = 44.0, seed: int = 0, **params) -> MotionClip:
    """Generate a two-person clip of interaction ``name`` (see :data:`INTERACTIONS`).

    actors : two :class:`mhhi.actor.Actor`; poses[:, k] belong to actors[k].
    params : interaction-specific overrides of ``INTERACTIONS[name].defaults``.
    Raises ValueError for an unknown name (listing the valid ones) or parameter (naming it), a
    missing required parameter, a wrong number of actors, frames or fps, and RuntimeError if
    interpenetration cannot be resolved.
    """
    spec = get_interaction(name)
    unknown = sorted(set(params) - set(spec.defaults))
    if unknown:
        raise ValueError(f"interaction {name!r}: unknown parameter(s) {', '.join(map(repr, unknown))}; "
                         f"valid: {', '.join(sorted(spec.defaults)) or 'none'}")
    full = {**spec.defaults, **params}
    missing = [k for k in spec.required if full[k] is None]
    if missing:
        raise ValueError(f"interaction {name!r} needs parameter(s) {', '.join(map(repr, missing))} "
                         f"({spec.description})")
    if len(actors) != 2:
        raise ValueError(f"interaction {name!r} needs exactly 2 actors, got {len(actors)}")
    n_frames = int(n_frames)
    if n_frames < spec.min_frames:
        raise ValueError(f"n_frames must be >= {spec.min_frames}, got {n_frames}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    return spec.generate(actors, n_frames, fps, seed, full)
