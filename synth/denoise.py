"""Denoising path-traced renders with Intel Open Image Denoise (OIDN, Apache-2.0) through
``pyoidn`` (MIT; the optional extra ``mhhi[denoise]``): a convolutional network that maps a
noisy linear HDR image, guided by its albedo and shading normal (the first hits' auxiliary images,
rendered in a pass of their own with a few jittered samples per pixel,
:meth:`mhhi.synth.render.Renderer.render_views`: nearly noise-free and anti-aliased like the
colour), to an estimate of the converged image. The trained weights are inside the OIDN library: nothing is fetched at run
time.

The denoiser works on the *render* (path-tracing noise), before a camera model
(:mod:`mhhi.synth.sensor`) adds its own sensor noise, mosaic and quantisation.

Determinism: the same inputs give the same output on the same machine. OIDN's automatic exposure
(a parallel reduction) may vary in its last bits from call to call, so the input scale is
computed here (:func:`input_scale`, float64, fixed order). Mitsuba's renders of the same seed can
differ from run to run in the last bit of a few pixels (docs/performance.md), which 8-bit rounding
hides in a plain render but a network spreads over a neighbourhood: so the inputs are rounded to
float16 (11 significant bits, far finer than an 8-bit sRGB step) before denoising.
"""
from __future__ import annotations

import os
import threading

import numpy as np

#: OIDN's quality presets (``high`` the reference network; ``balanced`` and ``fast`` smaller and
#: faster ones where the device has them)
QUALITIES = ("high", "balanced", "fast")

_STATE: dict = {}
_LOCK = threading.Lock()


class DenoiserUnavailable(RuntimeError):
    """pyoidn is not installed (or OIDN has no CPU device here)."""


def _pyoidn():
    try:
        import pyoidn
    except ImportError as exc:
        raise DenoiserUnavailable(
            f"denoising needs the optional package pyoidn (Intel Open Image Denoise): "
            f"pip install 'mhhi[denoise]' ({exc})") from None
    return pyoidn


def available() -> bool:
    """Whether :func:`denoise` can run here (pyoidn importable and OIDN's CPU device supported)."""
    try:
        return bool(_pyoidn().Device.is_cpu_available())
    except DenoiserUnavailable:
        return False


def _device(threads: int):
    po = _pyoidn()
    key = ("device", threads)
    if key not in _STATE:
        dev = po.Device(po.OIDN_DEVICE_TYPE_CPU)
        if threads > 0:
            dev.set_int("numThreads", threads)
        dev.commit()
        err = dev.get_error()
        if err:
            raise DenoiserUnavailable(f"OIDN CPU device: {err}")
        _STATE[key] = dev
    return _STATE[key]


def _threads() -> int:
    """OIDN threads: ``MHHI_DENOISE_THREADS``, else the CPUs this process may use."""
    env = os.environ.get("MHHI_DENOISE_THREADS")
    if env:
        return max(1, int(env))
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def input_scale(color: np.ndarray, block: int = 16, key: float = 0.18) -> float:
    """The HDR input scale ``key / exp(mean log L_b)``: ``L_b`` the mean luminance
    (``0.2126 R + 0.7152 G + 0.0722 B``) of each ``block`` x ``block`` pixel block with ``L_b > 1e-8``
    (the geometric mean of the blocks, as OIDN's autoexposure); 1 for a black image."""
    c = np.asarray(color, np.float64)
    lum = c[..., 0] * 0.2126 + c[..., 1] * 0.7152 + c[..., 2] * 0.0722
    H, W = lum.shape
    hb, wb = -(-H // block), -(-W // block)
    pad = np.zeros((hb * block, wb * block))
    cnt = np.zeros_like(pad)
    pad[:H, :W], cnt[:H, :W] = lum, 1.0
    sums = pad.reshape(hb, block, wb, block).sum(axis=(1, 3))
    means = sums / cnt.reshape(hb, block, wb, block).sum(axis=(1, 3))
    lit = means[means > 1e-8]
    return 1.0 if lit.size == 0 else float(key / np.exp(np.mean(np.log(lit))))


def _f32(a, name: str, shape) -> np.ndarray:
    x = np.ascontiguousarray(a, dtype=np.float32)
    if x.shape != shape:
        raise ValueError(f"denoise: {name} must be {shape}, got {x.shape}")
    return x


def denoise(color: np.ndarray, albedo: np.ndarray | None = None, normal: np.ndarray | None = None, *,
            quality: str = "high", clean_aux: bool = False) -> np.ndarray:
    """(H, W, 3) float32: OIDN's ``RT`` filter on the linear HDR ``color`` (H, W, 3), guided by
    ``albedo`` (H, W, 3, in [0, 1]) and ``normal`` (H, W, 3, in [-1, 1]; any fixed frame),
    both optional (a normal needs an albedo). ``quality`` one of :data:`QUALITIES`; ``clean_aux``:
    the guides are noise-free, so OIDN does not prefilter them (keeps finer texture; leaves more
    noise where they are not).
    Raises :class:`DenoiserUnavailable` without pyoidn."""
    po = _pyoidn()
    if quality not in QUALITIES:
        raise ValueError(f"denoise quality must be one of {QUALITIES}, got {quality!r}")
    c = np.asarray(color)
    if c.ndim != 3 or c.shape[2] != 3 or min(c.shape[:2]) == 0:
        raise ValueError(f"denoise: color must be (H, W, 3), got {c.shape}")
    if normal is not None and albedo is None:
        raise ValueError("denoise: a normal image needs an albedo image too (OIDN)")
    shape = c.shape
    f16 = lambda x: np.ascontiguousarray(x, dtype=np.float16)  # noqa: E731 (see the module doc)
    images = {"color": f16(np.clip(np.nan_to_num(_f32(c, "color", shape), nan=0.0, posinf=0.0), 0.0, 65000.0))}
    if albedo is not None:
        images["albedo"] = f16(np.clip(np.nan_to_num(_f32(albedo, "albedo", shape), nan=0.0), 0.0, 1.0))
    if normal is not None:
        images["normal"] = f16(np.clip(np.nan_to_num(_f32(normal, "normal", shape), nan=0.0), -1.0, 1.0))
    out = np.empty(shape, np.float32)
    q = {"high": po.OIDN_QUALITY_HIGH, "balanced": po.OIDN_QUALITY_BALANCED, "fast": po.OIDN_QUALITY_FAST}[quality]
    with _LOCK:  # one filter per image size, quality and inputs, kept for the next call
        dev = _device(_threads())
        key = ("filter", shape, quality, bool(clean_aux), tuple(images))
        flt = _STATE.get(key)
        if flt is None:
            flt = _STATE[key] = po.Filter(dev, po.OIDN_FILTER_TYPE_RT)
            flt.set_bool("hdr", True)
            flt.set_bool("cleanAux", bool(clean_aux))
            flt.set_quality(q)
        for name, img in images.items():
            flt.set_image(name, img, po.OIDN_FORMAT_HALF3)
        flt.set_image("output", out, po.OIDN_FORMAT_FLOAT3)
        flt.set_float("inputScale", input_scale(images["color"]))
        flt.commit()
        flt.execute()
        err = dev.get_error()
        if err:
            _STATE.pop(key, None)
            flt.release()
    if err:
        raise RuntimeError(f"OIDN denoising failed: {err}")
    return out


__all__ = ["denoise", "available", "DenoiserUnavailable", "QUALITIES"]
