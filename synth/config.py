"""The synthesizer's configuration: :class:`SynthConfig`, a typed, validated dataclass that
determines a synthetic sequence, with its JSON round trip (``to_dict`` / ``from_dict``,
``load`` / ``save``); bad values raise :class:`ConfigError` naming the key (and the file).

:func:`mhhi.synth.pipeline.synthesize` renders a sequence from it.
"""
from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

#: preset -> (rig preset of :func:`mhhi.rig.rig_preset`, frames per second)
PRESETS: dict[str, tuple[str, float]] = {"paper": ("studio", 44.0), "small": ("small", 44.0), "tiny": ("tiny", 44.0)}


class ConfigError(ValueError):
    """A synthesizer configuration that cannot be used; the message names the key."""


@dataclass
class SynthConfig:
    """Everything that determines a synthetic sequence.

    preset : ``paper`` (12 cameras 1296x972), ``small`` (12 x 324x243), ``tiny`` (4 x 96x72); 44 fps
    interaction : motion generator name (``mhhi.synth.interactions``: dance, martial-arts, hug,
        handshake, leapfrog, walk-around, bvh)
    interaction_params : keyword arguments of the generator
    seed : seeds the motion, the colour renders and the noise
    n_frames : number of frames
    spp : samples per pixel of the colour images (labels are always 1 exact sample)
    n_cameras : use only the first ``n_cameras`` of the preset (None = all)
    name : sequence name (default ``<interaction>-<preset>-s<seed>``, ``<interaction>-rig-s<seed>`` with a calibration)
    actor_names, actor_seeds : the two actors and their generator seeds
    actor_shapes : per actor a :class:`mhhi.synth.actors.proportions.ShapeParams` dict or None (random from the seed)
    actor_faces, texture_size : triangle budget and clothing-atlas size of the actors
    sensor_noise_sigma : std of Gaussian sensor noise added to the colour images, 8-bit levels (0 = off)
    marker_noise_mm : std of Gaussian noise on the written marker positions, mm (0 = off;
        visibility is computed from the exact positions)
    plate_spp : samples per pixel of the background plates (None = 4 x spp: a clean plate is
        normally an average of many empty frames, so it is less noisy than one frame)
    bg_threshold : background subtraction threshold on the smoothed colour difference, 8-bit
        levels (Euclidean over the channels; see :mod:`mhhi.synth.pipeline`)
    bg_blur_sigma : Gaussian smoothing of the difference before the threshold, pixels (0 = none)
    bg_shadow_chroma : largest per-channel deviation of the frame / plate ratio from its mean for
        a darker pixel to count as a cast shadow (0 = no shadow test)
    bg_morph_px : side of the square of the morphological close (0 or 1 = none)
    bg_min_area : foreground regions smaller than this many pixels are dropped (0 = keep all)
    image_ext : ``png`` or ``jpg``
    distortion : OpenCV lens distortion ``(k1, k2, p1, p2, k3)`` given to every camera of the
        preset (None = ideal pinhole cameras). Rendered undistorted and warped
        (:mod:`mhhi.synth.lens`); saved with the config and in the calibration.
    calibration : the rig to render with instead of the preset's, embedded as the suite's camera
        dict ``{"cameras": [Camera.to_dict(), ...]}``; a path (str) to any calibration that
        :func:`mhhi.calibration_io.read_rig` reads is read and embedded (relative to the config
        file in :meth:`load`). With a calibration the preset only gives the frame rate;
        ``n_cameras`` and ``distortion`` must be left unset (the file's cameras carry their own).
    calibration_source : the file the calibration came from (informative; set when read from a path)
    world_transform : ``{"up": "y", "floor": 0.3}``: the calibration's world has that up axis and
        its floor at that height; converted to the suite's (Z up, floor z = 0) with the 4x4
        transform of :mod:`mhhi.synth.rig_config` (None = already the suite's frame)

    calibration_error : ``{"rms_px": 0.3, "seed": 7}``: write an *estimated* calibration to
        ``calibration/`` (:mod:`mhhi.synth.calibration_error`: the true rig perturbed as a
        checkerboard calibration is, to a reprojection RMS of ``rms_px`` px at the paper's
        1296-px width, scaled with the camera width; ``seed`` defaults to ``seed``) and the true
        one, which renders the images, to ``gt/calibration/``. None = the exact calibration.

    realism : how the filmed person differs from the tracker's template
        (:mod:`mhhi.synth.realism`): ``clean`` (none: the sequences of before), ``studio``
        (scanned template, everyday simulated garments, body deformation), ``hard`` (a skirt
        or dress and a loose top on both actors)
    wardrobe : per actor the garment names to wear (:func:`mhhi.synth.garments.garment_names`)
        instead of the level's seeded draw, e.g. ``[["skirt", "loose_shirt"], []]`` (None = drawn)
    camera_effects : the cameras' sensor and optics, the fields of
        :class:`mhhi.synth.sensor.CameraEffects` (shot and read noise, Bayer mosaic, white
        balance and exposure per camera, vignetting, motion blur, sync jitter; each a named,
        seeded switch, off when absent), e.g. ``{"noise": true, "exposure_ms": 10}``
        (None = the realism level's)
    studio : the studio's lights and props, keyword options of
        :func:`mhhi.synth.render.studio_scene_dict` (``lights`` ``single`` or ``panels``,
        ``kelvin``, ``clutter``; None = the level's)
    appearance : ``{"outfit": "random" | "everyday", "same_colours": bool}``: the clothes painted
        on the bodies (high-contrast random ones, or everyday knit, denim and print) and whether
        actor B wears actor A's colours (None = the level's)
    jpeg_quality : quality (1-100) of ``images/`` when ``image_ext`` is ``jpg`` (None = 95)
    integrator : ``path`` (None: path tracing, ``max_depth`` 3: direct light and one bounce) or
        ``direct`` (direct light only: no indirect light, so darker shadows and a darker image;
        :func:`mhhi.synth.render.studio_scene_dict`)
    denoise : denoise the colour renders (frames and plates) with Intel Open Image Denoise before
        the camera model (:mod:`mhhi.synth.denoise`, the optional extra ``mhhi[denoise]``):
        ``true`` (= ``"high"``), ``"high"``, ``"balanced"`` or ``"fast"`` (OIDN's networks);
        None or false = off. Meant with a low ``spp`` (e.g. 4)

    With ``calibration_error`` unset the level's error is used (0.3 px at ``studio`` and
    ``hard``); ``{"rms_px": 0}`` asks for the exact calibration at any level.

    The calibration keys are left out of :meth:`to_dict` while unset, so a preset config
    saves as it did before they existed.
    """

    preset: str = "small"
    interaction: str = "handshake"
    interaction_params: dict = field(default_factory=dict)
    seed: int = 0
    n_frames: int = 44
    spp: int = 16
    n_cameras: int | None = None
    name: str | None = None
    actor_names: tuple[str, str] = ("A", "B")
    actor_seeds: tuple[int, int] = (1, 2)
    actor_shapes: tuple[dict | None, dict | None] = (None, None)
    actor_faces: int = 15000
    texture_size: int = 2048
    sensor_noise_sigma: float = 0.0
    marker_noise_mm: float = 0.0
    plate_spp: int | None = None
    bg_threshold: float = 28.0
    bg_blur_sigma: float = 0.5
    bg_shadow_chroma: float = 0.02
    bg_morph_px: int = 3
    bg_min_area: int = 15
    image_ext: str = "png"
    distortion: list[float] | None = None
    calibration: dict | None = None
    calibration_source: str | None = None
    world_transform: dict | None = None
    calibration_error: dict | None = None
    realism: str = "clean"
    wardrobe: list | None = None
    camera_effects: dict | None = None
    studio: dict | None = None
    appearance: dict | None = None
    jpeg_quality: int | None = None
    integrator: str | None = None
    denoise: str | bool | None = None

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise ConfigError(f"preset must be one of {sorted(PRESETS)}, got {self.preset!r}")
        if not isinstance(self.interaction, str) or not self.interaction:
            raise ConfigError(f"interaction must be a generator name, got {self.interaction!r}")
        if not isinstance(self.interaction_params, dict):
            raise ConfigError(f"interaction_params must be a dict, got {self.interaction_params!r}")
        for key in ("seed", "n_frames", "spp", "actor_faces", "texture_size", "bg_morph_px", "bg_min_area"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ConfigError(f"{key} must be an integer, got {v!r}")
            setattr(self, key, int(v))
        if self.n_frames < 1 or self.spp < 1:
            raise ConfigError(f"n_frames and spp must be >= 1, got n_frames={self.n_frames}, spp={self.spp}")
        from mhhi.limits import MAX_CAMERAS, MAX_FRAMES, MAX_SPP, MAX_TEXTURE_SIZE

        # checked before any motion, mesh or texture is made (mhhi.limits)
        for key, most in (("n_frames", MAX_FRAMES), ("spp", MAX_SPP), ("texture_size", MAX_TEXTURE_SIZE)):
            if getattr(self, key) > most:
                raise ConfigError(f"{key} must be at most {most} (mhhi.limits), got {getattr(self, key)}")
        if self.texture_size < 16 or self.texture_size % 4:
            raise ConfigError(f"texture_size must be a multiple of 4 of at least 16 px, got {self.texture_size}")
        if not 5000 <= self.actor_faces <= 20000:
            raise ConfigError(f"actor_faces must lie in 5000..20000, got {self.actor_faces}")
        if self.plate_spp is not None:
            if isinstance(self.plate_spp, bool) or int(self.plate_spp) < 1:
                raise ConfigError(f"plate_spp must be a positive integer or null, got {self.plate_spp!r}")
            self.plate_spp = int(self.plate_spp)
        if self.n_cameras is not None and (isinstance(self.n_cameras, bool) or int(self.n_cameras) < 1
                                           or int(self.n_cameras) > MAX_CAMERAS):
            raise ConfigError(f"n_cameras must be null or an integer in 1..{MAX_CAMERAS}, got {self.n_cameras!r}")
        self.actor_names = tuple(self.actor_names)
        self.actor_seeds = tuple(int(s) for s in self.actor_seeds)
        self.actor_shapes = tuple(None if s is None else dict(s) for s in self.actor_shapes)
        if not (len(self.actor_names) == len(self.actor_seeds) == len(self.actor_shapes) == 2):
            raise ConfigError("actor_names, actor_seeds and actor_shapes need one entry per actor (2)")
        for key in ("sensor_noise_sigma", "marker_noise_mm", "bg_threshold", "bg_blur_sigma", "bg_shadow_chroma"):
            v = float(getattr(self, key))
            if not (np.isfinite(v) and v >= 0):
                raise ConfigError(f"{key} must be a non-negative number, got {getattr(self, key)!r}")
            setattr(self, key, v)
        if self.image_ext not in ("png", "jpg"):
            raise ConfigError(f"image_ext must be 'png' or 'jpg', got {self.image_ext!r}")
        if self.distortion is not None:
            try:
                d = [float(x) for x in self.distortion]
            except (TypeError, ValueError):
                d = []
            if len(d) != 5 or not all(np.isfinite(d)) or any(isinstance(x, bool) for x in self.distortion):
                raise ConfigError(f"distortion must be null or 5 numbers (k1, k2, p1, p2, k3), got {self.distortion!r}")
            self.distortion = d
        self._check_calibration()
        self._check_calibration_error()
        self._check_realism()
        self._check_looks()

    def _check_looks(self) -> None:
        if self.camera_effects is not None:
            from .sensor import CameraEffects

            if not isinstance(self.camera_effects, dict):
                raise ConfigError(f"camera_effects must be null or an object of CameraEffects fields, "
                                  f"got {self.camera_effects!r}")
            try:
                full, off = CameraEffects.from_dict(self.camera_effects).to_dict(), CameraEffects().to_dict()
                # the switches given, validated (fields at their defaults dropped: the same effects)
                self.camera_effects = {k: v for k, v in full.items() if v != off[k]}
            except ValueError as exc:
                raise ConfigError(f"camera_effects: {exc}") from None
        if self.studio is not None:
            from .render import check_studio_options

            try:
                self.studio = check_studio_options(self.studio)
            except ValueError as exc:
                raise ConfigError(f"studio: {exc}") from None
        if self.appearance is not None:
            a = self.appearance
            if (not isinstance(a, dict) or set(a) - {"outfit", "same_colours"}
                    or a.get("outfit", "random") not in ("random", "everyday")
                    or not isinstance(a.get("same_colours", False), bool)):
                raise ConfigError(f"appearance must be null or {{'outfit': 'random' | 'everyday', 'same_colours': "
                                  f"true | false}}, got {a!r}")
            self.appearance = {"outfit": a.get("outfit", "random"), "same_colours": a.get("same_colours", False)}
        if self.jpeg_quality is not None:
            q = self.jpeg_quality
            if isinstance(q, bool) or not isinstance(q, (int, np.integer)) or not 1 <= q <= 100:
                raise ConfigError(f"jpeg_quality must be null or an integer in [1, 100], got {q!r}")
            if self.image_ext != "jpg":
                raise ConfigError(f"jpeg_quality is given but image_ext is {self.image_ext!r}; set image_ext to 'jpg'")
            self.jpeg_quality = int(q)
        self._check_render_options()

    def _check_render_options(self) -> None:
        from .denoise import QUALITIES

        if self.integrator is not None:
            from .render import INTEGRATORS

            if self.integrator not in INTEGRATORS:
                raise ConfigError(f"integrator must be null or one of {', '.join(INTEGRATORS)}, got {self.integrator!r}")
            if self.integrator == "path":  # the default: saved as absent
                self.integrator = None
        d = self.denoise
        if d is False:
            self.denoise = None
        elif d is True:
            self.denoise = "high"
        elif d is not None and d not in QUALITIES:
            raise ConfigError(f"denoise must be null, true, false or one of {', '.join(QUALITIES)}, got {d!r}")

    def effective_integrator(self) -> str:
        """The colour integrator: ``integrator`` or ``path``."""
        return self.integrator or "path"

    # ------------------------------------------------------------------ the level's defaults

    def effective_camera_effects(self):
        """The :class:`mhhi.synth.sensor.CameraEffects` the images are made with: ``camera_effects``
        or the realism level's."""
        from .realism import realism_level
        from .sensor import CameraEffects

        d = self.camera_effects if self.camera_effects is not None else realism_level(self.realism).camera_effects
        return CameraEffects.from_dict(d)

    def effective_studio(self) -> dict:
        """Keyword options of :func:`mhhi.synth.render.studio_scene_dict`: ``studio`` or the level's."""
        from .realism import realism_level

        return dict(self.studio if self.studio is not None else realism_level(self.realism).studio)

    def effective_appearance(self) -> dict:
        """``{"outfit", "same_colours"}``: ``appearance`` or the level's."""
        from .realism import realism_level

        return dict(self.appearance if self.appearance is not None else realism_level(self.realism).appearance)

    def effective_calibration_error(self) -> dict | None:
        """``calibration_error``, or the level's (None = the exact calibration)."""
        from .realism import realism_level

        ce = self.calibration_error
        if ce is None:
            rms = realism_level(self.realism).calibration_rms_px
            ce = {"rms_px": rms} if rms > 0 else None
        return None if ce is None or ce["rms_px"] == 0 else ce

    def _check_realism(self) -> None:
        from .realism import realism_level

        try:
            realism_level(self.realism)
        except ValueError as exc:
            raise ConfigError(f"realism: {exc}") from None
        if self.wardrobe is None:
            return
        w = self.wardrobe
        if (not isinstance(w, (list, tuple)) or len(w) != len(self.actor_names)
                or not all(isinstance(x, (list, tuple)) and all(isinstance(g, str) for g in x) for x in w)):
            raise ConfigError(f"wardrobe must be null or one list of garment names per actor "
                              f"({len(self.actor_names)}), got {w!r}")
        if self.realism == "clean" and any(w):
            raise ConfigError("wardrobe is given with realism 'clean', which has no simulated garments; "
                              "use realism 'studio' or 'hard'")
        from .garments import garment_names

        known = garment_names()
        for k, x in enumerate(w):
            for g in x:
                if g not in known:
                    raise ConfigError(f"wardrobe: unknown garment {g!r} for actor {self.actor_names[k]} "
                                      f"(known: {', '.join(known)})")
            if len(set(x)) != len(x):
                raise ConfigError(f"wardrobe: actor {self.actor_names[k]} wears a garment twice: {list(x)}")
        self.wardrobe = [list(x) for x in w]

    def _check_calibration_error(self) -> None:
        ce = self.calibration_error
        if ce is None:
            return
        if not isinstance(ce, dict) or "rms_px" not in ce or set(ce) - {"rms_px", "seed"}:
            raise ConfigError(f"calibration_error must be null or an object {{'rms_px': px >= 0, 'seed': int "
                              f"(optional)}}, got {ce!r}")
        rms = ce["rms_px"]
        if isinstance(rms, bool) or not isinstance(rms, (int, float)) or not (np.isfinite(rms) and rms >= 0):
            raise ConfigError(f"calibration_error.rms_px must be a non-negative number of pixels (0 = exact), got {rms!r}")
        out = {"rms_px": float(rms)}
        if "seed" in ce:
            seed = ce["seed"]
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ConfigError(f"calibration_error.seed must be a non-negative integer, got {seed!r}")
            out["seed"] = int(seed)
        self.calibration_error = out

    def estimated_rig(self, rig):
        """The calibration written to ``calibration/``: ``rig`` itself, or with ``calibration_error``
        the estimate of :func:`mhhi.synth.calibration_error.perturb_rig`."""
        ce = self.effective_calibration_error()
        if ce is None:
            return rig
        from .calibration_error import perturb_rig

        try:
            return perturb_rig(rig, ce["rms_px"], ce.get("seed", self.seed))
        except ValueError as exc:
            raise ConfigError(f"calibration_error: {exc}") from None

    def _check_calibration(self) -> None:
        from mhhi.rig import Rig

        from .rig_config import parse_world_transform

        if isinstance(self.calibration, (str, os.PathLike)):
            from mhhi.calibration_io import CalibrationError, read_rig

            try:
                rig = read_rig(self.calibration)
            except CalibrationError as exc:
                raise ConfigError(f"calibration: {exc}") from None
            self.calibration_source = str(self.calibration)
            self.calibration = rig.to_dict()
        if self.calibration is None:
            for key in ("calibration_source", "world_transform"):
                if getattr(self, key) is not None:
                    raise ConfigError(f"{key} is given but calibration is not (it describes a calibration)")
            return
        if not isinstance(self.calibration, dict):
            raise ConfigError(f"calibration must be null, a calibration file path or a dict "
                              f"{{'cameras': [...]}}, got {type(self.calibration).__name__}")
        try:
            self.calibration = Rig.from_dict(self.calibration, where="calibration").to_dict()
            self.world_transform = parse_world_transform(self.world_transform)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        if self.calibration_source is not None and not isinstance(self.calibration_source, str):
            raise ConfigError(f"calibration_source must be null or a file name, got {self.calibration_source!r}")
        for key in ("n_cameras", "distortion"):
            if getattr(self, key) is not None:
                raise ConfigError(f"{key} is given with a calibration; leave it null (the calibration's cameras "
                                  f"are used as they are)")

    # ------------------------------------------------------------------ derived

    @property
    def sequence_name(self) -> str:
        return self.name or f"{self.interaction}-{'rig' if self.calibration is not None else self.preset}-s{self.seed}"

    @property
    def fps(self) -> float:
        return PRESETS[self.preset][1]

    def rig(self):
        """The cameras: the calibration (in the suite's world, checked to see the capture volume) or the preset's."""
        if self.calibration is not None:
            return self._calibration_rig()
        from mhhi.rig import rig_preset

        rig = rig_preset(PRESETS[self.preset][0], distortion=self.distortion)
        if self.n_cameras is not None:
            if self.n_cameras > len(rig):
                raise ConfigError(f"n_cameras={self.n_cameras} but preset {self.preset!r} has {len(rig)} cameras")
            rig = rig.subset(rig.names[: self.n_cameras])
        return rig

    def _calibration_rig(self):
        from mhhi.rig import Rig

        from .rig_config import CAPTURE_VOLUME_M, blind_cameras, to_suite_world

        wt = self.world_transform or {}
        rig = to_suite_world(Rig.from_dict(self.calibration), wt.get("up", "z"), wt.get("floor", 0.0))
        blind = blind_cameras(rig)
        if blind:
            src = f" (from {self.calibration_source})" if self.calibration_source else ""
            sx, sy, sz = CAPTURE_VOLUME_M
            raise ConfigError(
                f"calibration{src}: cameras {blind} see none of the capture volume (a {sx:g} m x {sy:g} m x "
                f"{sz:g} m box centred at the origin on the floor z = 0, Z up, metres) or stand below the floor; check that the file is "
                f"in metres and set world_transform (up axis, floor height) if its world is not Z up"
            )
        return rig

    # ------------------------------------------------------------------ dict / JSON

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        if d["distortion"] is None:  # absent = pinhole, as in configs saved before the key existed
            del d["distortion"]
        for key in ("calibration", "calibration_source", "world_transform", "calibration_error", "wardrobe",
                    "camera_effects", "studio", "appearance", "jpeg_quality", "integrator", "denoise"):
            if d[key] is None:  # absent = the preset's rig, as in configs saved before the keys existed
                del d[key]
        return json.loads(json.dumps(d, allow_nan=False))  # tuples -> lists, JSON-able

    @classmethod
    def from_dict(cls, d: Any, source: str | None = None) -> "SynthConfig":
        pre = f"{source}: " if source else ""
        if not isinstance(d, dict):
            raise ConfigError(f"{pre}config must be a JSON object, got {type(d).__name__}")
        known = [f.name for f in fields(cls)]
        for k in d:
            if k not in known:
                raise ConfigError(f"{pre}unknown key {k!r} in synth config (valid keys: {', '.join(known)})")
        try:
            return cls(**d)
        except ConfigError as exc:
            raise ConfigError(f"{pre}{exc}") from None

    @classmethod
    def load(cls, path: str | os.PathLike, **overrides: Any) -> "SynthConfig":
        """Read a JSON config file, or a synthetic sequence's ``meta.json`` (its saved
        ``generator.config``, so the sequence is regenerated); ``overrides`` (non-None values)
        replace its keys. A ``calibration`` path in the file is relative to the file's folder."""
        p = Path(path)
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise ConfigError(f"{p}: cannot read synth config: {exc}") from None
        if isinstance(d, dict) and d.get("format") == "mhhi-sequence":
            d = cls._config_of_meta(d, p)
        if isinstance(d, dict):
            if isinstance(d.get("calibration"), str):
                d["calibration"] = str(p.parent / d["calibration"])
            d.update({k: v for k, v in overrides.items() if v is not None})
        return cls.from_dict(d, source=str(p))

    @staticmethod
    def _config_of_meta(meta: dict, p: Path) -> dict:
        gen = meta.get("generator")
        if not isinstance(gen, dict) or not isinstance(gen.get("config"), dict):
            raise ConfigError(f"{p}: sequence meta without a generator config (not a synthesized sequence)")
        d = dict(gen["config"])
        motion = d.pop("motion", None)
        if isinstance(motion, dict) and motion.get("source") == "given":
            raise ConfigError(f"{p}: this sequence was rendered from poses given to synthesize(), which its "
                              f"config does not hold; it cannot be regenerated from the config")
        return d

    def save(self, path: str | os.PathLike) -> Path:
        from mhhi.atomic import write_json_atomic

        return write_json_atomic(Path(path), self.to_dict())


__all__ = ["SynthConfig", "ConfigError", "PRESETS"]
