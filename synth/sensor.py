"""Camera sensor and optics: from a rendered *linear* RGB image to the 8-bit sRGB image a
studio camera stores.

Input: ``L`` float (H, W, 3), linear sRGB primaries, ``L = 1`` saturates the sensor at
exposure gain 1. The chain (:func:`apply_camera`), one equation per line:

* motion blur    ``L = (1/K) sum_k L(tau_k)``, ``tau_k = o + e ((k + 1/2)/K - 1/2)`` frames,
  ``e = T fps``, ``o = dt fps`` (:func:`exposure_times`, :func:`average_exposure`)
* vignetting     ``V = 1 - s (1 - cos^4 theta)``, ``tan theta = |(d_x, d_y)|``,
  ``d = K^-1 (u, v, 1)^T`` (:func:`vignetting_gain`)
* exposure       ``x = max(g V L, 0)``, ``g = exp(N(0, sigma_g^2))`` per camera (:func:`camera_draws`)
* colour filter  ``x_raw(v, u) = x_c(v, u)``, ``c = pattern[2 (v mod 2) + (u mod 2)]`` (:func:`bayer_channels`)
* electrons      ``N = x Q``, ``Q`` the full-well capacity (electrons at saturation)
* noise          ``N' = Poisson(N) + N(0, r^2)``, so ``Var[N'] = N + r^2`` electrons
* ADC            ``DN = clip(round(N' / Q (2^b - 1)), 0, 2^b - 1)`` (:func:`expose_raw`)
* demosaic       OpenCV's edge-aware demosaicing of the mosaic (:func:`develop`)
* white balance  ``y = clip(DN / (2^b - 1) w, 0, 1)``, ``w = (1 + e_R, 1, 1 + e_B) / (I / I_G)``,
  ``e ~ N(0, sigma_wb^2)``, ``I`` the illuminant's linear RGB
* encoding       ``s = 12.92 y`` if ``y <= 0.0031308`` else ``1.055 y^(1/2.4) - 0.055``; stored
  ``round(255 s)`` (:func:`linear_to_srgb8`)

The sensor stages (electrons, noise, ADC, mosaic) run only with ``noise`` or ``bayer`` on
(:attr:`CameraEffects.sensor`): without them the camera is an ideal sensor of unlimited bit
depth, so ``CameraEffects()`` leaves the plain sRGB encoding of ``clip(L, 0, 1)`` unchanged.
Motion blur and sync jitter act on *when* the renderer renders: the pipeline renders
the scene at the times of :func:`exposure_times` (fractional frames; sync offset from
:func:`camera_draws`), averages the renders with :func:`average_exposure`, then calls
:func:`apply_camera` on the mean.

Randomness: the per-camera draws come from ``SeedSequence([seed, 7001, cam_index])``, the
per-frame sensor noise from ``SeedSequence([seed, 7002, frame, cam_index])``, ``seed`` being
:attr:`CameraEffects.seed` when set, else the sequence seed given at call time.
"""
from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

#: Colour filter mosaics: the 2x2 pattern read row by row from the image's top-left pixel.
BAYER_PATTERNS: tuple[str, ...] = ("RGGB", "BGGR", "GRBG", "GBRG")

#: OpenCV's code for each pattern. OpenCV's legacy Bayer names give the two pixels of the
#: *second* row at the second and third column, e.g. top-left ``R G / G B`` is ``BayerBG``
#: (verified with constant-colour mosaics; OpenCV >= 5 also spells it ``BayerRGGB``).
_CV_BAYER_CODE_NAMES: dict[str, str] = {
    "RGGB": "COLOR_BayerBG2RGB_EA",
    "BGGR": "COLOR_BayerRG2RGB_EA",
    "GRBG": "COLOR_BayerGB2RGB_EA",
    "GBRG": "COLOR_BayerGR2RGB_EA",
}

_CHANNEL = {"R": 0, "G": 1, "B": 2}

#: Largest ADC depth: the mosaic goes to OpenCV as uint16.
MAX_ADC_BITS = 16


# --------------------------------------------------------------------------- validation helpers


def _real(value: Any, name: str, *, lo: float = 0.0, hi: float = math.inf, lo_open: bool = False) -> float:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    value = float(value)
    if value < lo or (lo_open and value == lo) or value > hi:
        lo_s = f"> {lo:g}" if lo_open else f">= {lo:g}"
        hi_s = "" if hi == math.inf else f" and <= {hi:g}"
        raise ValueError(f"{name} must be {lo_s}{hi_s}, got {value!r}")
    return value


def _int(value: Any, name: str, *, lo: int = 1, hi: int | None = None) -> int:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be {rng}, got {value!r}")
    return value


# --------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class CameraEffects:
    """What the camera adds to the ideal render. Every effect is off by default, and
    ``CameraEffects()`` changes nothing (see the module doc).

    Attributes
    ----------
    noise : photon shot noise and read noise (``Var = N + r^2`` electrons)
    full_well_e : ``Q``, electrons at saturation (a 2010 machine-vision CCD, as the
        paper's 1296x972 cameras)
    read_noise_e : ``r``, std of the read noise, electrons
    adc_bits : ``b``, ADC depth (1 to 16)
    bayer : None or a pattern of :data:`BAYER_PATTERNS` (colour filter mosaic, demosaiced
        with OpenCV)
    white_balance_sigma : ``sigma_wb``, relative std of the R and B gains of the camera's
        estimated white balance
    exposure_sigma : ``sigma_g``, std of the log exposure gain between cameras
    vignetting : ``s`` in [0, 1], strength of natural cos^4 vignetting
    exposure_ms : shutter time ``T``; > 0 means motion blur by averaging sub-frame renders
    subframes : ``K``, sub-frame renders per exposure when ``exposure_ms > 0``
    sync_jitter_ms : std of the per-camera frame-sync offsets (0 = synchronised)
    seed : seeds the per-camera draws and the noise; None = the sequence seed given at
        call time

    Numbers are stored as Python ``float`` / ``int``; ValueError names the bad field.
    """

    noise: bool = False
    full_well_e: float = 10000.0
    read_noise_e: float = 10.0
    adc_bits: int = 12
    bayer: str | None = None
    white_balance_sigma: float = 0.0
    exposure_sigma: float = 0.0
    vignetting: float = 0.0
    exposure_ms: float = 0.0
    subframes: int = 4
    sync_jitter_ms: float = 0.0
    seed: int | None = None

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        noise = self.noise.item() if isinstance(self.noise, np.bool_) else self.noise
        if not isinstance(noise, bool):
            raise ValueError(f"noise must be a bool, got {self.noise!r}")
        put("noise", noise)
        put("full_well_e", _real(self.full_well_e, "full_well_e", lo_open=True))
        put("read_noise_e", _real(self.read_noise_e, "read_noise_e"))
        put("adc_bits", _int(self.adc_bits, "adc_bits", lo=1, hi=MAX_ADC_BITS))
        if self.bayer is not None and self.bayer not in BAYER_PATTERNS:
            raise ValueError(f"bayer must be None or one of {', '.join(BAYER_PATTERNS)}, got {self.bayer!r}")
        for name in ("white_balance_sigma", "exposure_sigma", "exposure_ms", "sync_jitter_ms"):
            put(name, _real(getattr(self, name), name))
        put("vignetting", _real(self.vignetting, "vignetting", hi=1.0))
        put("subframes", _int(self.subframes, "subframes", lo=1))
        if self.seed is not None:
            put("seed", _int(self.seed, "seed", lo=0))

    # ----------------------------------------------------------------------- properties

    @property
    def sensor(self) -> bool:
        """Whether the raw sensor stages run (electrons, ADC, mosaic): ``noise`` or ``bayer``."""
        return self.noise or self.bayer is not None

    @property
    def blurred(self) -> bool:
        """Motion blur: ``exposure_ms > 0``."""
        return self.exposure_ms > 0.0

    @property
    def enabled(self) -> bool:
        """Whether any effect is on (parameters such as ``full_well_e`` alone are not effects)."""
        return (self.sensor or self.blurred or self.white_balance_sigma > 0.0 or self.exposure_sigma > 0.0
                or self.vignetting > 0.0 or self.sync_jitter_ms > 0.0)

    # ----------------------------------------------------------------------- (de)serialisation

    def to_dict(self) -> dict[str, Any]:
        """All fields, JSON-able (bool, float, int, str or None)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "CameraEffects":
        """The inverse of :meth:`to_dict`; missing keys take their defaults, an unknown key
        raises ValueError listing the valid ones."""
        if not isinstance(d, Mapping):
            raise ValueError(f"camera effects must be a mapping, got {type(d).__name__}")
        valid = [f.name for f in fields(cls)]
        unknown = sorted(str(k) for k in d if k not in valid)
        if unknown:
            raise ValueError(f"unknown camera effects key(s) {', '.join(unknown)} (valid: {', '.join(valid)})")
        return cls(**dict(d))


def _resolve_seed(effects: CameraEffects, seed: Any) -> int:
    if effects.seed is not None:
        return effects.seed
    if seed is None:
        raise ValueError("seed must be given when effects.seed is None")
    return _int(seed, "seed", lo=0)


# --------------------------------------------------------------------------- per-camera draws


def camera_draws(effects: CameraEffects, seed: int | None, cam_index: int) -> dict[str, Any]:
    """The per-camera random quantities, constant over a sequence.

    ``exposure = exp(sigma_g z_0)``, ``wb_error = (1 + sigma_wb z_1, 1, 1 + sigma_wb z_2)``,
    ``sync_offset_ms = sigma_sync z_3``, ``z ~ N(0, I_4)`` from
    ``default_rng(SeedSequence([seed, 7001, cam_index]))`` (``seed`` replaced by
    ``effects.seed`` when set). All four normals are always drawn, so switching one effect
    leaves the others' draws unchanged; an effect that is off gives exactly its neutral value.

    Returns
    -------
    dict with ``exposure`` (float), ``wb_error`` ((3,) float64), ``sync_offset_ms`` (float)
    """
    s = _resolve_seed(effects, seed)
    cam_index = _int(cam_index, "cam_index", lo=0)
    z = np.random.default_rng(np.random.SeedSequence([s, 7001, cam_index])).standard_normal(4)
    exposure = math.exp(effects.exposure_sigma * z[0]) if effects.exposure_sigma > 0.0 else 1.0
    if effects.white_balance_sigma > 0.0:
        wb = np.array([1.0 + effects.white_balance_sigma * z[1], 1.0, 1.0 + effects.white_balance_sigma * z[2]])
    else:
        wb = np.ones(3)
    sync = float(effects.sync_jitter_ms * z[3]) if effects.sync_jitter_ms > 0.0 else 0.0
    return {"exposure": float(exposure), "wb_error": wb, "sync_offset_ms": sync}


# --------------------------------------------------------------------------- optics


def vignetting_gain(K: np.ndarray, width: int, height: int, strength: float) -> np.ndarray:
    """Natural vignetting ``V = 1 - s (1 - cos^4 theta)`` of every pixel.

    ``theta`` is the angle between pixel ``(u, v)``'s ray and the optical axis:
    ``d = K^-1 (u, v, 1)^T``, ``tan^2 theta = (d_x^2 + d_y^2) / d_z^2``,
    ``cos^4 theta = 1 / (1 + tan^2 theta)^2``; pixel centres at integer ``(u, v)`` (OpenCV).

    Parameters
    ----------
    K : (3, 3) intrinsics (skew allowed)
    width, height : image size in pixels
    strength : ``s`` in [0, 1] (0 = no vignetting, 1 = the full cos^4 law)

    Returns
    -------
    (height, width) float32, 1 on the optical axis
    """
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise ValueError(f"K must be a finite (3, 3) matrix, got shape {K.shape}")
    width = _int(width, "width")
    height = _int(height, "height")
    s = _real(strength, "strength", hi=1.0)
    try:
        Kinv = np.linalg.inv(K)
    except np.linalg.LinAlgError:
        raise ValueError("K must be invertible") from None
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    d = np.stack([u, v, np.ones_like(u)], axis=-1) @ Kinv.T
    tan2 = (d[..., 0] ** 2 + d[..., 1] ** 2) / d[..., 2] ** 2
    cos4 = 1.0 / (1.0 + tan2) ** 2
    return (1.0 - s * (1.0 - cos4)).astype(np.float32)


# --------------------------------------------------------------------------- motion blur / sync


def exposure_times(effects: CameraEffects, fps: float, sync_offset_ms: float = 0.0) -> np.ndarray:
    """Sub-frame sample times, in frames relative to the frame's nominal time.

    ``tau_k = o + e ((k + 1/2) / K - 1/2)``, ``k = 0..K-1``, ``e = exposure_ms fps / 1000``,
    ``o = sync_offset_ms fps / 1000``; ``K = subframes`` when blurred, else ``tau = [o]``.
    (Midpoint samples of the open shutter ``[o - e/2, o + e/2]``: mean ``o``, span
    ``e (K - 1) / K``.)

    Returns
    -------
    (K,) float64
    """
    fps = _real(fps, "fps", lo_open=True)
    sync = float(sync_offset_ms)
    if not math.isfinite(sync):
        raise ValueError(f"sync_offset_ms must be finite, got {sync_offset_ms!r}")
    o = sync * fps / 1000.0
    if not effects.blurred:
        return np.array([o])
    K = effects.subframes
    e = effects.exposure_ms * fps / 1000.0
    return o + e * ((np.arange(K) + 0.5) / K - 0.5)


def spp_split(spp: int, K: int) -> list[int]:
    """Split a budget of ``spp`` samples per pixel over ``K`` sub-frames: ``spp // K`` each,
    one more for the first ``spp mod K``; each gets at least 1 (so the sum is ``spp`` when
    ``spp >= K``, and ``K`` otherwise)."""
    spp = _int(spp, "spp")
    K = _int(K, "K")
    base, extra = divmod(spp, K)
    return [max(1, base + (1 if k < extra else 0)) for k in range(K)]


def average_exposure(render_at: Callable[[float], np.ndarray], times: Sequence[float] | np.ndarray) -> np.ndarray:
    """Motion blur: ``L = (1/K) sum_k render_at(tau_k)``, the mean of the linear renders at the
    sample times (:func:`exposure_times`), accumulated in float64.

    Returns
    -------
    float32 array of the renders' shape
    """
    t = np.asarray(times, dtype=np.float64)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)):
        raise ValueError(f"times must be a non-empty 1-D array of finite numbers, got shape {t.shape}")
    acc: np.ndarray | None = None
    for tau in t:
        img = np.asarray(render_at(float(tau)), dtype=np.float64)
        if acc is None:
            acc = img.copy()
        elif img.shape != acc.shape:
            raise ValueError(f"render_at returned shape {img.shape} at tau={tau}, expected {acc.shape}")
        else:
            acc += img
    assert acc is not None
    return (acc / t.size).astype(np.float32)


# --------------------------------------------------------------------------- sensor


def bayer_channels(pattern: str, height: int, width: int) -> np.ndarray:
    """(height, width) int8: the colour (0 R, 1 G, 2 B) each pixel of the mosaic keeps;
    pixel ``(v, u)`` gets ``pattern[2 (v mod 2) + (u mod 2)]``."""
    if pattern not in BAYER_PATTERNS:
        raise ValueError(f"pattern must be one of {', '.join(BAYER_PATTERNS)}, got {pattern!r}")
    cell = np.array([[_CHANNEL[pattern[0]], _CHANNEL[pattern[1]]],
                     [_CHANNEL[pattern[2]], _CHANNEL[pattern[3]]]], dtype=np.int8)
    reps = (-(-_int(height, "height") // 2), -(-_int(width, "width") // 2))
    return np.tile(cell, reps)[:height, :width]


def _as_linear(linear: Any) -> np.ndarray:
    x = np.asarray(linear)
    if x.ndim != 3 or x.shape[2] != 3 or x.shape[0] < 1 or x.shape[1] < 1:
        raise ValueError(f"linear must have shape (H, W, 3), got {x.shape}")
    if not np.issubdtype(x.dtype, np.floating):
        raise ValueError(f"linear must be a float array, got dtype {x.dtype}")
    return x


def _exposed(linear: np.ndarray, gain: float, vignette: np.ndarray | None) -> np.ndarray:
    """``x = max(g V L, 0)`` in float64 (NaN -> 0)."""
    H, W, _ = linear.shape
    x = np.asarray(linear, dtype=np.float64)
    if gain != 1.0:
        x = x * gain
    if vignette is not None:
        V = np.asarray(vignette, dtype=np.float64)
        if V.shape != (H, W):
            raise ValueError(f"vignette must have shape {(H, W)}, got {V.shape}")
        x = x * V[..., None]
    return np.maximum(np.nan_to_num(x, nan=0.0), 0.0)


def expose_raw(linear: np.ndarray, effects: CameraEffects, rng: np.random.Generator | None, *,
               gain: float = 1.0, vignette: np.ndarray | None = None) -> np.ndarray:
    """The raw image the ADC reads out, in digital numbers (DN).

    ``x = max(g V L, 0)``; with ``bayer``, ``x(v, u) = x_{c(v, u)}(v, u)`` (:func:`bayer_channels`);
    ``N = x Q`` electrons; with ``noise``, ``N' = Poisson(N) + Normal(0, r^2)`` (``Var = N + r^2``),
    else ``N' = N``; ``DN = clip(round(N' / Q (2^b - 1)), 0, 2^b - 1)``.

    Parameters
    ----------
    linear : (H, W, 3) float, linear RGB, 1 = saturation at gain 1
    effects : ``full_well_e``, ``read_noise_e``, ``adc_bits``, ``noise``, ``bayer`` are used
    rng : the noise generator (needed only with ``noise``)
    gain : exposure gain ``g`` >= 0
    vignette : (H, W) gain ``V`` or None (= 1)

    Returns
    -------
    float32, (H, W) with ``bayer`` else (H, W, 3): integer DN in ``[0, 2^b - 1]``
    """
    linear = _as_linear(linear)
    gain = _real(gain, "gain")
    x = _exposed(linear, gain, vignette)
    if effects.bayer is not None:
        H, W, _ = x.shape
        ch = bayer_channels(effects.bayer, H, W)
        x = np.take_along_axis(x, ch[..., None].astype(np.intp), axis=2)[..., 0]
    Q = effects.full_well_e
    n = x * Q
    if effects.noise:
        if not isinstance(rng, np.random.Generator):
            raise ValueError("rng must be a numpy Generator when effects.noise is on")
        n = rng.poisson(n).astype(np.float64) + rng.normal(0.0, effects.read_noise_e, size=n.shape)
    top = float(2 ** effects.adc_bits - 1)
    return np.clip(np.round(n / Q * top), 0.0, top).astype(np.float32)


def develop(raw_dn: np.ndarray, effects: CameraEffects, *, wb_gains: Sequence[float] | np.ndarray) -> np.ndarray:
    """Raw DN -> linear RGB: demosaic, normalise, white-balance.

    With ``bayer``, the (H, W) mosaic is demosaiced by ``cv2.cvtColor`` (uint16, edge-aware
    ``COLOR_Bayer**2RGB_EA`` for the pattern; H, W >= 3); then
    ``y = clip(DN / (2^b - 1) * w, 0, 1)``.

    Parameters
    ----------
    raw_dn : (H, W) with ``bayer`` else (H, W, 3), DN from :func:`expose_raw`
    effects : ``adc_bits`` and ``bayer`` are used
    wb_gains : (3,) white-balance gains ``w`` (finite, >= 0)

    Returns
    -------
    (H, W, 3) float32 in [0, 1]
    """
    w = np.asarray(wb_gains, dtype=np.float64)
    if w.shape != (3,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"wb_gains must be 3 finite non-negative gains, got {wb_gains!r}")
    raw = np.asarray(raw_dn)
    top = float(2 ** effects.adc_bits - 1)
    if effects.bayer is not None:
        import cv2

        if raw.ndim != 2 or raw.shape[0] < 3 or raw.shape[1] < 3:
            raise ValueError(f"raw_dn must be an (H, W) mosaic with H, W >= 3, got shape {raw.shape}")
        mosaic = np.clip(np.round(np.nan_to_num(raw.astype(np.float64))), 0.0, top).astype(np.uint16)
        rgb = cv2.cvtColor(mosaic, getattr(cv2, _CV_BAYER_CODE_NAMES[effects.bayer])).astype(np.float64)
    else:
        if raw.ndim != 3 or raw.shape[2] != 3:
            raise ValueError(f"raw_dn must have shape (H, W, 3) without bayer, got {raw.shape}")
        rgb = raw.astype(np.float64)
    return np.clip(rgb / top * w, 0.0, 1.0).astype(np.float32)


# --------------------------------------------------------------------------- encoding / chain


def linear_to_srgb8(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function and 8-bit quantisation: ``y = clip(L, 0, 1)`` (NaN -> 0),
    ``s = 12.92 y`` if ``y <= 0.0031308`` else ``1.055 y^(1/2.4) - 0.055``, stored
    ``round(255 s)`` as uint8. Computed in the input's float precision (float32 stays
    float32, as the renderer's own encoder does, so the bytes agree with it)."""
    x = np.asarray(linear)
    x = x.astype(np.result_type(x.dtype, np.float32), copy=False)
    y = np.clip(np.nan_to_num(x, nan=0.0), 0.0, 1.0)
    s = np.where(y <= 0.0031308, 12.92 * y, 1.055 * np.power(y, 1.0 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


def apply_camera(linear: np.ndarray, camera: Any, effects: CameraEffects, *, seed: int | None, cam_index: int,
                 frame: int, illuminant_rgb: Sequence[float] | np.ndarray = (1.0, 1.0, 1.0)) -> np.ndarray:
    """The whole chain of the module doc: linear render -> the 8-bit sRGB image the camera stores.

    ``draws = camera_draws(effects, seed, cam_index)``; ``V`` from ``camera.K`` when
    ``vignetting > 0``; white balance ``w = wb_error / (I / I_G)`` (the camera's estimate of
    the illuminant ``I``, with its error); with :attr:`CameraEffects.sensor`,
    ``y = develop(expose_raw(L, g = exposure, V), w)`` with the noise generator
    ``default_rng(SeedSequence([seed, 7002, frame, cam_index]))``, otherwise (ideal sensor)
    ``y = clip(max(g V L, 0) w, 0, 1)``; then :func:`linear_to_srgb8`.

    With ``CameraEffects()`` and ``illuminant_rgb = (1, 1, 1)`` the result equals
    ``linear_to_srgb8(clip(L, 0, 1))`` exactly (computed in ``L``'s precision, float32 for
    the renderer's images). Motion blur and sync jitter are not applied
    here: ``linear`` is already the average of the sub-frame renders.

    Parameters
    ----------
    linear : (H, W, 3) float linear render of ``camera`` (H = camera.height, W = camera.width)
    camera : :class:`mhhi.camera.Camera` (``K``, ``width``, ``height`` are used)
    effects : the camera effects
    seed : the sequence seed (ignored when ``effects.seed`` is set)
    cam_index, frame : non-negative ints, for the random streams
    illuminant_rgb : (3,) linear RGB of the light (positive G)

    Returns
    -------
    (H, W, 3) uint8 sRGB
    """
    linear = _as_linear(linear)
    H, W = int(camera.height), int(camera.width)
    if linear.shape[:2] != (H, W):
        raise ValueError(f"linear has shape {linear.shape}, camera {getattr(camera, 'name', '?')!r} is {W}x{H}")
    s = _resolve_seed(effects, seed)
    frame = _int(frame, "frame", lo=0)
    illum = np.asarray(illuminant_rgb, dtype=np.float64)
    if illum.shape != (3,) or not np.all(np.isfinite(illum)) or np.any(illum <= 0):
        raise ValueError(f"illuminant_rgb must be 3 finite positive numbers, got {illuminant_rgb!r}")
    draws = camera_draws(effects, s, cam_index)
    vignette = vignetting_gain(camera.K, W, H, effects.vignetting) if effects.vignetting > 0.0 else None
    wb_gains = draws["wb_error"] / (illum / illum[1])
    wb_gains = np.maximum(wb_gains, 0.0)  # a gain error beyond -100 % cannot flip the sign
    if effects.sensor:
        rng = np.random.default_rng(np.random.SeedSequence([s, 7002, frame, int(cam_index)]))
        raw = expose_raw(linear, effects, rng, gain=draws["exposure"], vignette=vignette)
        y = develop(raw, effects, wb_gains=wb_gains)
    else:
        # ideal sensor, in the input's precision (exact when every gain is 1)
        y = np.clip(_exposed(linear, draws["exposure"], vignette) * wb_gains, 0.0, 1.0)
        y = y.astype(np.result_type(linear.dtype, np.float32))
    return linear_to_srgb8(y)


__all__ = [
    "BAYER_PATTERNS",
    "CameraEffects",
    "camera_draws",
    "vignetting_gain",
    "exposure_times",
    "spp_split",
    "average_exposure",
    "bayer_channels",
    "expose_raw",
    "develop",
    "linear_to_srgb8",
    "apply_camera",
]
