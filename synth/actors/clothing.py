"""Clothing of an actor: a colour and pattern per body part, painted into the UV atlas.

An outfit is a top (t-shirt or long sleeves), a bottom (trousers or shorts), shoes, skin
and hair. Each part gets a :class:`PartClothing` (garment, base and accent colour,
pattern, pattern period in metres, seed). :func:`texture_atlas` paints it into the
atlas of :mod:`mhhi.synth.actors.uv`, at physical scale (the period is converted with each part's
circumference and length, and every pattern is periodic around the limb so the UV seam
is invisible). Garment patterns carry high-contrast detail — stripes, checks, dots,
camouflage blobs and a scattering of printed marks — so that SIFT finds features on
them (the paper's texture correspondences); skin gets faint mottling only.
"""
from __future__ import annotations

import colorsys

import numpy as np

from mhhi.outfit import BOTTOMS, PATTERNS, TOPS, Clothing, PartClothing  # noqa: F401 (re-exported)
from mhhi.skeleton import PARTS
from mhhi.synth.actors.uv import GRID, PartFrame, tile_coordinates

_SKIN_TONES = [(0.96, 0.80, 0.69), (0.90, 0.70, 0.55), (0.78, 0.57, 0.44), (0.55, 0.38, 0.26), (0.36, 0.24, 0.16)]
_HAIR = [(0.08, 0.06, 0.05), (0.25, 0.16, 0.09), (0.55, 0.38, 0.20), (0.80, 0.65, 0.40), (0.45, 0.12, 0.05)]

_DARK, _LIGHT, _ANY = (0.2, 0.45), (0.55, 0.95), (0.25, 0.95)


def _colour(rng: np.random.Generator, value: tuple[float, float] = _ANY) -> tuple[float, float, float]:
    """A saturated garment colour: random hue, saturation 0.45-0.9, brightness in ``value``."""
    return colorsys.hsv_to_rgb(rng.uniform(0, 1), rng.uniform(0.45, 0.9), rng.uniform(*value))


def random_clothing(rng: np.random.Generator) -> Clothing:
    """A random outfit; different generator states give visibly different outfits."""
    top = TOPS[int(rng.integers(len(TOPS)))]
    bottom = BOTTOMS[int(rng.integers(len(BOTTOMS)))]
    skin = _SKIN_TONES[int(rng.integers(len(_SKIN_TONES)))]
    hair = _HAIR[int(rng.integers(len(_HAIR)))]
    top_base, top_acc = _colour(rng), _colour(rng)
    bot_base, bot_acc = _colour(rng, _DARK), _colour(rng, _LIGHT)
    shoe_base = _colour(rng, _DARK)
    top_pat = str(rng.choice(["stripes", "checks", "dots", "camo"]))
    bot_pat = str(rng.choice(["checks", "camo", "dots", "stripes"]))
    top_period = float(rng.uniform(0.05, 0.12))
    bot_period = float(rng.uniform(0.06, 0.14))
    seed = lambda: int(rng.integers(2**31))  # noqa: E731
    parts: dict[str, PartClothing] = {}
    for p in PARTS:
        if p == "head":
            parts[p] = PartClothing("skin", skin, hair, "hair", 0.05, seed())
        elif p.startswith("hand") or (p.startswith("forearm") and top == "tshirt") or (p.startswith("shin") and bottom == "shorts"):
            parts[p] = PartClothing("skin", skin, skin, "skin", 0.05, seed())
        elif p in ("torso",) or p.startswith("upper_arm") or p.startswith("forearm"):
            parts[p] = PartClothing(top, top_base, top_acc, top_pat, top_period, seed())
        elif p.startswith("foot"):
            parts[p] = PartClothing("shoe", shoe_base, (0.9, 0.9, 0.9), "shoe", 0.04, seed())
        else:
            parts[p] = PartClothing(bottom, bot_base, bot_acc, bot_pat, bot_period, seed())
    return Clothing(parts, top, bottom)


def _periodic_noise(phi: np.ndarray, y: np.ndarray, rng: np.random.Generator, n_around: float, scale: float, k: int = 24) -> np.ndarray:
    """Smooth noise periodic in φ: a sum of ``k`` random plane waves with integer φ-frequency
    and wavelength about ``scale`` metres. Returns values of zero mean, unit-ish variance."""
    out = np.zeros_like(phi)
    for _ in range(k):
        ang = rng.uniform(0, 2 * np.pi)
        wl = scale * rng.uniform(0.6, 1.6)
        fu = np.round(np.cos(ang) * n_around * scale / wl)  # cycles around the limb (integer)
        fy = np.sin(ang) / wl  # cycles per metre along it
        out += np.cos(2 * np.pi * (fu * phi + fy * y) + rng.uniform(0, 2 * np.pi))
    return out / np.sqrt(k / 2)


def _paint_tile(pc: PartClothing, frame: PartFrame, size: int) -> np.ndarray:
    rng = np.random.default_rng(pc.seed)
    phi, s = tile_coordinates(size)
    circ, length = max(frame.circumference, 0.05), max(frame.length, 0.05)
    y = s * length  # metres along the part
    n_around = max(1.0, np.round(circ / pc.period))  # pattern repeats around the limb
    base = np.asarray(pc.base)
    acc = np.asarray(pc.accent)
    m = np.zeros_like(phi)  # accent mask in [0, 1]
    if pc.pattern == "stripes":
        m = (np.sin(2 * np.pi * y / pc.period) > 0.3).astype(float)
    elif pc.pattern == "checks":
        m = ((np.floor(phi * n_around) + np.floor(y / pc.period)) % 2).astype(float)
    elif pc.pattern == "dots":
        cu = (phi * n_around) % 1.0 - 0.5
        cy = (y / pc.period) % 1.0 - 0.5
        m = (cu**2 + cy**2 < 0.09).astype(float)
    elif pc.pattern == "camo":
        m = (_periodic_noise(phi, y, rng, circ / pc.period, pc.period) > 0.3).astype(float)
    elif pc.pattern == "hair":
        # hair over the top and the back of the head; the face (φ = 1/2) stays skin.
        # s runs from the neck (0) to the top of the head (1).
        front = np.cos(2 * np.pi * (phi - 0.5))  # 1 at the face, -1 at the back
        hairline = 0.45 + 0.35 * (front + 1) / 2
        m = (s > hairline).astype(float)
    elif pc.pattern == "shoe":
        # φ = 1/2 is the top of the foot, φ = 0 the sole: a light sole band and laces on top
        sole = np.abs(phi % 1.0 - 0.5) > 0.36
        laces = (np.abs(phi - 0.5) < 0.06) & (s > 0.25) & (s < 0.65) & (np.sin(2 * np.pi * y / 0.012) > 0.2)
        m = (sole | laces).astype(float)
    img = base[None, None, :] * (1 - m[..., None]) + acc[None, None, :] * m[..., None]
    if pc.pattern not in ("skin", "hair"):
        # printed marks: a scattering of dark and light blobs, periodic around the limb
        n_marks = int(np.clip(circ * length / (pc.period**2) * 0.15, 4, 120))
        for _ in range(n_marks):
            cp, cyy = rng.uniform(0, 1), rng.uniform(0, length)
            rr = rng.uniform(0.15, 0.35) * pc.period
            dphi = ((phi - cp + 0.5) % 1.0 - 0.5) * circ
            blob = (dphi / rr) ** 2 + ((y - cyy) / (rr * rng.uniform(0.5, 1.5))) ** 2 < 1.0
            col = np.array([0.05, 0.05, 0.05]) if rng.uniform() < 0.5 else np.array([0.97, 0.97, 0.92])
            img[blob] = col
    # fine fabric / skin grain
    grain = 0.04 if pc.pattern not in ("skin", "hair") else 0.02
    img = img * (1.0 + grain * rng.standard_normal(phi.shape)[..., None])
    if pc.pattern in ("skin", "hair"):
        img = img * (1.0 + 0.05 * _periodic_noise(phi, y, rng, circ / 0.03, 0.03, 12)[..., None])
    if pc.pattern == "hair":
        # eyes, brows and mouth on the face
        dphi = ((phi - 0.5 + 0.5) % 1.0 - 0.5) * circ
        for ex in (-0.032, 0.032):
            eye = (dphi - ex) ** 2 / 0.012**2 + (s - 0.62) ** 2 / 0.025**2 < 1
            img[eye] = (0.12, 0.1, 0.1)
        mouth = dphi**2 / 0.022**2 + (s - 0.42) ** 2 / 0.015**2 < 1
        img[mouth] = np.asarray(pc.base) * np.array([0.75, 0.45, 0.45])
    return np.clip(img, 0, 1)


def texture_atlas(clothing: Clothing, frames: list[PartFrame], size: int = 2048) -> np.ndarray:
    """Paint the UV atlas: (size, size, 3) uint8 sRGB, rows top to bottom (see mhhi.synth.actors.uv)."""
    if size % GRID:
        raise ValueError(f"texture_atlas: size must be a multiple of {GRID}, got {size}")
    tile = size // GRID
    atlas = np.full((size, size, 3), 0.5)
    for k, part in enumerate(PARTS):
        r, c = divmod(k, GRID)
        atlas[r * tile:(r + 1) * tile, c * tile:(c + 1) * tile] = _paint_tile(clothing.parts[part], frames[k], tile)
    return (atlas * 255 + 0.5).astype(np.uint8)
