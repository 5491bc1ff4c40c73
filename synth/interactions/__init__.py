"""Two-person interactions by name: ``generate_interaction(name, actors, n_frames, ...)``.

Each procedural interaction is a smooth function of time built from a few keyframe windows
(smoothstep ramps) and sinusoids; seeded random variation (tempo, amplitudes, phases, facing
direction, a small offset of the pair) comes from one ``np.random.default_rng(seed)``. Hands
are placed with a damped least-squares inverse kinematics on the arm, all frames at once
(:mod:`.ik`).

Per clip: body and leg motion in a local frame (A at -X facing +X, B at +X facing -X) -> each
person grounded per frame (pelvis z set so the lowest skinned vertex touches z = 0) -> arms by
IK towards hand targets -> the whole pair rotated about Z by a random facing angle and shifted
-> joint limits clamped -> interpenetration resolved (:func:`mhhi.synth.contact.resolve_by_separation`,
tolerance :data:`mhhi.synth.contact.PENETRATION_TOLERANCE`) -> depth and minimum surface
distance measured on the final poses (``MotionClip.penetration_mm``, ``MotionClip.contact_mm``).

One module per interaction (:mod:`.dance`, :mod:`.martial_arts`, :mod:`.hug`,
:mod:`.handshake`, :mod:`.leapfrog`, :mod:`.walk_around`; recorded motion: :mod:`.bvh`), the
shared pose helpers in :mod:`.common` and :mod:`.ik`, the entries in :mod:`.registry`.
"""
from ..contact import PENETRATION_TOLERANCE
from .common import MotionClip
from .registry import (
    INTERACTIONS,
    Interaction,
    generate_interaction,
    get_interaction,
    interaction_description,
    interaction_names,
)

__all__ = ["MotionClip", "Interaction", "INTERACTIONS", "generate_interaction", "get_interaction",
           "interaction_description", "interaction_names", "PENETRATION_TOLERANCE"]
