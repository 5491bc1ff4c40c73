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
           skinning (:mod:`mhhi.synth.body_deformation`: corrective shapes and soft tissue). The
           clothes painted on the body are everyday ones (knit, denim, printed cotton:
           :func:`mhhi.synth.actors.clothing.everyday_clothing`); the studio is lit by five panels
           of 3200 K (:mod:`mhhi.synth.studio`) with tripods and props around it; the calibration
           is an estimate (0.3 px RMS, :mod:`mhhi.synth.calibration_error`); the cameras have a
           sensor (shot and read noise, Bayer mosaic, white balance and exposure per camera,
           vignetting) and a 10 ms shutter (motion blur; :mod:`mhhi.synth.sensor`)
hard       as ``studio``, with loose garments on both actors (a skirt and a loose top), both
           actors in the same colours, and cameras that are not synchronised (2 ms std offsets)
=========  ==========================================================================================

A config key given explicitly (``camera_effects``, ``studio``, ``appearance``,
``calibration_error``) replaces the level's value for it.

The performer (body plus garments) is ground truth (``gt/performers/``, ``gt/surfaces/``); the
scan goes to ``actors/``.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class RealismLevel:
    """name; ``scan``: trackers get a scan instead of the performer's mesh; ``wardrobe``: the
    :func:`mhhi.synth.garments.draw_wardrobe` level (None = no simulated garments);
    ``deformation``: the body deforms beyond skinning; ``appearance``: the painted outfit
    (``outfit`` ``random`` = the high-contrast outfits of before, ``everyday``; ``same_colours``:
    actor B dressed in A's colours); ``studio``: keyword options of
    :func:`mhhi.synth.render.studio_scene_dict` (lights, clutter); ``calibration_rms_px``: the
    estimated calibration's error (0 = exact); ``camera_effects``: the fields of
    :class:`mhhi.synth.sensor.CameraEffects` that are switched on."""

    name: str
    scan: bool
    wardrobe: str | None
    deformation: bool
    description: str
    appearance: dict = field(default_factory=lambda: {"outfit": "random", "same_colours": False})
    studio: dict = field(default_factory=dict)
    calibration_rms_px: float = 0.0
    camera_effects: dict = field(default_factory=dict)


#: the sensor and optics of a studio camera (:class:`mhhi.synth.sensor.CameraEffects`): shot and
#: read noise of a 10 ke- CCD, an RGGB mosaic, 3 % white-balance and 10 % exposure spread between
#: cameras, 30 % of natural vignetting, a 10 ms shutter sampled by 4 sub-frames (the paper's
#: cameras run at 44 fps: 23 ms per frame)
STUDIO_CAMERA = {"noise": True, "bayer": "RGGB", "white_balance_sigma": 0.03, "exposure_sigma": 0.1,
                 "vignetting": 0.3, "exposure_ms": 10.0, "subframes": 4}
#: the studio: five light panels of 3200 K (:func:`mhhi.synth.studio.studio_panels`), tripods
#: under the cameras and props around the capture area
STUDIO_SCENE = {"lights": "panels", "kelvin": 3200.0, "clutter": True}


REALISM: dict[str, RealismLevel] = {
    "clean": RealismLevel("clean", False, None, False, "the template is the rendered mesh (no model error)"),
    "studio": RealismLevel("studio", True, "studio", True,
                           "scanned template, everyday simulated garments and colours, body deformation, "
                           "studio lights, calibration error, sensor noise and motion blur",
                           appearance={"outfit": "everyday", "same_colours": False}, studio=dict(STUDIO_SCENE),
                           calibration_rms_px=0.3, camera_effects=dict(STUDIO_CAMERA)),
    "hard": RealismLevel("hard", True, "hard", True,
                         "as studio, with a skirt and a loose top on both actors, both in the same colours, "
                         "and unsynchronised cameras",
                         appearance={"outfit": "everyday", "same_colours": True}, studio=dict(STUDIO_SCENE),
                         calibration_rms_px=0.3, camera_effects={**STUDIO_CAMERA, "sync_jitter_ms": 2.0}),
}


def realism_names() -> tuple[str, ...]:
    return tuple(REALISM)


def realism_level(name: str) -> RealismLevel:
    """The level called ``name``; ValueError naming it and the known levels otherwise."""
    try:
        return REALISM[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown realism level {name!r} (known: {', '.join(REALISM)})") from None


__all__ = ["RealismLevel", "REALISM", "STUDIO_CAMERA", "STUDIO_SCENE", "realism_names", "realism_level"]
