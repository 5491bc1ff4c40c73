"""Clothing of an actor: a colour and pattern per body part, painted into the UV atlas.

An outfit is a top (t-shirt or long sleeves), a bottom (trousers or shorts), shoes, skin
and hair. Each part gets a :class:`PartClothing` (garment, base and accent colour,
pattern, pattern period in metres, seed). :func:`texture_atlas` paints it into the
atlas of :mod:`mhhi.synth.actors.uv`, at physical scale (the period is converted with each part's
circumference and length, and every pattern is periodic around the limb so the UV seam
is invisible). Garment patterns carry high-contrast detail — stripes, checks, dots,
camouflage blobs and a scattering of printed marks — so that SIFT finds features on
them (the paper's texture correspondences); skin gets faint mottling only.

:func:`everyday_clothing` draws the other appearance: what people wear in a studio, muted
colours (:data:`EVERYDAY_PALETTE`) and fabrics of little texture — knit ribs, denim twill, a
sparse small print or plain cloth, no printed marks (:data:`mhhi.outfit.EVERYDAY_PATTERNS`).
:func:`same_colours` dresses one actor in another's outfit (a hard case for colour models).
"""
from __future__ import annotations

import colorsys

import numpy as np

from mhhi.outfit import BOTTOMS, EVERYDAY_PATTERNS, PATTERNS, TOPS, Clothing, PartClothing  # noqa: F401 (re-exported)
from mhhi.skeleton import PARTS
from mhhi.synth.actors.uv import GRID, MARGIN, WRAP, PartFrame, tile_coordinates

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
    return _dress(rng, top, bottom, skin, hair, (top_base, top_acc, top_pat, top_period),
                  (bot_base, bot_acc, bot_pat, bot_period), (shoe_base, (0.9, 0.9, 0.9), "shoe"))


def _dress(rng: np.random.Generator, top: str, bottom: str, skin, hair, top_look: tuple, bottom_look: tuple,
           shoe_look: tuple) -> Clothing:
    """The outfit's parts: hair on the head, skin on the hands (and the forearms under a t-shirt,
    the shins under shorts), ``top_look`` / ``bottom_look`` ``(base, accent, pattern, period)`` on
    the top's and bottom's parts, ``shoe_look`` ``(base, accent, pattern)`` on the feet; one seed
    per part drawn from ``rng`` in :data:`mhhi.skeleton.PARTS` order."""
    seed = lambda: int(rng.integers(2**31))  # noqa: E731
    parts: dict[str, PartClothing] = {}
    for p in PARTS:
        if p == "head":
            parts[p] = PartClothing("skin", skin, hair, "hair", 0.05, seed())
        elif p.startswith("hand") or (p.startswith("forearm") and top == "tshirt") or (p.startswith("shin") and bottom == "shorts"):
            parts[p] = PartClothing("skin", skin, skin, "skin", 0.05, seed())
        elif p in ("torso",) or p.startswith("upper_arm") or p.startswith("forearm"):
            parts[p] = PartClothing(top, *top_look, seed())
        elif p.startswith("foot"):
            parts[p] = PartClothing("shoe", *shoe_look, 0.04, seed())
        else:
            parts[p] = PartClothing(bottom, *bottom_look, seed())
    return Clothing(parts, top, bottom)


# Everyday garment colours (sRGB in [0, 1], the same scale as the random outfits').
EVERYDAY_PALETTE: dict[str, tuple[float, float, float]] = {
    "navy": (0.11, 0.14, 0.27),
    "charcoal": (0.23, 0.23, 0.25),
    "black": (0.07, 0.07, 0.08),
    "white": (0.90, 0.90, 0.88),
    "heather_grey": (0.60, 0.60, 0.60),
    "beige": (0.78, 0.70, 0.56),
    "olive": (0.37, 0.38, 0.22),
    "burgundy": (0.43, 0.11, 0.16),
    "mid_denim": (0.24, 0.34, 0.52),
    "light_denim": (0.47, 0.57, 0.71),
    "brown": (0.38, 0.26, 0.17),
    "dark_green": (0.13, 0.27, 0.19),
}
EVERYDAY_JITTER = 0.05  # each channel of a drawn colour is the palette's times 1 + U(-j, j)

# Which palette entries each everyday garment is drawn from.
_TOP_COLOURS = {
    "knit": ("navy", "charcoal", "black", "white", "heather_grey", "beige", "olive", "burgundy", "brown", "dark_green"),
    "print": ("navy", "white", "beige", "olive", "burgundy", "light_denim", "dark_green"),
    "plain": ("navy", "charcoal", "black", "white", "heather_grey", "beige", "olive", "burgundy", "mid_denim", "dark_green"),
}
_BOTTOM_COLOURS = {
    "denim": ("mid_denim", "light_denim", "navy", "black", "charcoal"),
    "knit": ("heather_grey", "charcoal", "black", "navy"),
    "plain": ("beige", "olive", "brown", "black", "navy", "charcoal"),
}
_PRINT_ACCENTS = ("white", "beige", "navy", "burgundy", "heather_grey", "olive")
_FADE = np.array([0.80, 0.84, 0.90])  # worn denim fades toward this
_LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 luminance weights


def _everyday_colour(rng: np.random.Generator, names: tuple[str, ...]) -> tuple[str, np.ndarray]:
    """A palette entry out of ``names`` with seeded jitter: ``c · (1 + U(-j, j))`` per channel."""
    name = names[int(rng.integers(len(names)))]
    c = np.asarray(EVERYDAY_PALETTE[name]) * (1.0 + rng.uniform(-EVERYDAY_JITTER, EVERYDAY_JITTER, 3))
    return name, np.clip(c, 0.0, 1.0)


def _skin_tone(rng: np.random.Generator) -> np.ndarray:
    """A skin colour on the piecewise-linear path through ``_SKIN_TONES``: t ~ U(0, n-1),
    tone = (1 - f)·T[⌊t⌋] + f·T[⌊t⌋+1], f = t - ⌊t⌋."""
    t = rng.uniform(0, len(_SKIN_TONES) - 1)
    i = min(int(t), len(_SKIN_TONES) - 2)
    f = t - i
    return (1 - f) * np.asarray(_SKIN_TONES[i]) + f * np.asarray(_SKIN_TONES[i + 1])


def everyday_clothing(rng: np.random.Generator) -> Clothing:
    """An everyday outfit: a top (t-shirt or long sleeves; knit, print or plain) and a bottom
    (trousers or shorts; denim, knit or plain) in muted palette colours, dark or white
    sneakers (pattern "sneaker": the shoe without printed marks), a skin tone between the
    random outfits' tones and their hair colours.

    Periods: knit ribs U(4, 6) mm, denim twill lines U(2.5, 3.5) mm, print motif spacing
    U(17, 24) mm (motifs of 6-12 mm covering 10-20 % of the cloth, in an accent whose
    luminance differs from the base by 0.08-0.18 where the palette allows). The same
    generator state gives the same outfit.
    """
    top = TOPS[int(rng.integers(len(TOPS)))]
    bottom = BOTTOMS[int(rng.integers(len(BOTTOMS)))]
    skin = _skin_tone(rng)
    hair = _HAIR[int(rng.integers(len(_HAIR)))]

    def fabric(pattern: str, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, float]:
        name, base = _everyday_colour(rng, names)
        if pattern == "knit":
            return base, base, float(rng.uniform(0.004, 0.006))
        if pattern == "denim":
            return base, base + 0.25 * (_FADE - base), float(rng.uniform(0.0025, 0.0035))
        if pattern == "print":  # accent toward another palette colour, luminance step U(0.08, 0.18)
            _, other = _everyday_colour(rng, tuple(n for n in _PRINT_ACCENTS if n != name))
            step = abs(float((other - base) @ _LUMA))
            w = min(1.0, rng.uniform(0.08, 0.18) / max(step, 1e-6))
            return base, base + w * (other - base), float(rng.uniform(0.017, 0.024))
        return base, base, 0.05  # plain

    top_pat = ("knit", "print", "plain")[int(rng.integers(3))]
    top_base, top_acc, top_period = fabric(top_pat, _TOP_COLOURS[top_pat])
    bot_pat = ("denim", "knit", "plain")[int(rng.integers(3))]
    bot_base, bot_acc, bot_period = fabric(bot_pat, _BOTTOM_COLOURS[bot_pat])
    if rng.uniform() < 0.5:  # dark sneakers with a white sole and laces
        _, shoe_base = _everyday_colour(rng, ("black", "charcoal", "navy", "brown"))
        shoe_acc = np.array([0.88, 0.88, 0.86])
    else:  # white sneakers with a light grey sole
        _, shoe_base = _everyday_colour(rng, ("white",))
        shoe_acc = np.array([0.70, 0.70, 0.70])
    return _dress(rng, top, bottom, skin, hair, (top_base, top_acc, top_pat, top_period),
                  (bot_base, bot_acc, bot_pat, bot_period), (shoe_base, shoe_acc, "sneaker"))


def same_colours(source: Clothing, target: Clothing) -> Clothing:
    """``target`` dressed in ``source``'s outfit: every part that ``source`` clothes (garment
    other than "skin": top, bottom, shoes) takes its garment, colours, pattern and period, with
    ``target``'s per-part seed (same colours, different pattern phase); every part ``source``
    leaves bare shows ``target``'s skin, and the head keeps ``target``'s skin and hair. The
    top and bottom types are ``source``'s. Neither input is modified.
    """
    if not isinstance(source, Clothing):
        raise ValueError(f"same_colours: source must be a Clothing, got {type(source).__name__}")
    if not isinstance(target, Clothing):
        raise ValueError(f"same_colours: target must be a Clothing, got {type(target).__name__}")
    bare = [pc for pc in target.parts.values() if pc.pattern == "skin"]
    skin_like = bare[0] if bare else target.parts["head"]  # the target's skin colour and period
    parts: dict[str, PartClothing] = {}
    for p in PARTS:
        src, tgt = source.parts[p], target.parts[p]
        if src.garment != "skin":
            parts[p] = PartClothing(src.garment, src.base, src.accent, src.pattern, src.period, tgt.seed)
        elif tgt.garment == "skin":
            parts[p] = PartClothing(tgt.garment, tgt.base, tgt.accent, tgt.pattern, tgt.period, tgt.seed)
        else:  # bare in the source, clothed in the target: the target's skin
            parts[p] = PartClothing("skin", skin_like.base, skin_like.base, "skin", skin_like.period, tgt.seed)
    return Clothing(parts, source.top, source.bottom)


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


def _box_gain(cycles_per_pixel_u: float, cycles_per_pixel_y: float) -> float:
    """Amplitude left of a plane wave after averaging over one pixel (the box filter):
    sinc(f_u·Δu)·sinc(f_y·Δy), sinc(x) = sin(πx)/(πx); 0 at or above half a cycle per pixel
    in either direction (a wave the tile cannot hold is left out instead of aliased)."""
    a, b = abs(cycles_per_pixel_u), abs(cycles_per_pixel_y)
    if a >= 0.5 or b >= 0.5:
        return 0.0
    return float(np.sinc(a) * np.sinc(b))


def _paint_everyday(pc: PartClothing, frame: PartFrame, size: int) -> np.ndarray:
    """An everyday fabric tile (see :func:`_paint_tile`); x = φ·C around (C the circumference),
    y = s·L along, Δx, Δy the pixel size in metres; brightness factors multiply the base colour.

    knit : 1 + 0.05·g·cos(2π n φ + θ), n = round(C / period) ribs around, g the box gain,
           times 1 + 0.02·(yarn noise, white) and 1 + 0.015·(smooth noise, 3 cm);
    denim : twill 1 + 0.06·g·cos(2π(n φ + y sin β / period) + θ), n = round(C cos β / period),
           β = 27° (lines 63° from the limb's circumference); indigo streaks along the warp
           (fine in φ, long in y), ±4 % brightness, stronger in blue than red; worn areas:
           base → accent (a quarter of the way to faded indigo) with weight
           0.25·(1 + tanh(0.7 N)), N smooth noise of 15 cm;
    print : a jittered grid of motifs (dots or five-petal flowers) in the accent colour, one per
           cell of period × period (n = round(C / period) cells around), area fraction
           c ~ U(0.10, 0.20) of the cloth, motif radius R per cell ×U(0.9, 1.1);
    plain : 1 + 0.015·(white noise) and 1 + 0.02·(smooth noise, 4 cm);
    sneaker : the "shoe" layout (accent sole band |φ - 1/2| > 0.36 and laces on top) with
           1 + 0.015·(white noise), no printed marks.
    """
    rng = np.random.default_rng(pc.seed)
    phi, s = tile_coordinates(size)
    circ, length = max(frame.circumference, 0.05), max(frame.length, 0.05)
    y = s * length
    inner = (1.0 - 2 * MARGIN) * size  # pixels over φ ∈ [0, 1 + WRAP] and over s ∈ [0, 1]
    dx, dy = circ * (1.0 + WRAP) / inner, length / inner  # metres per pixel around, along
    base = np.asarray(pc.base)
    acc = np.asarray(pc.accent)
    if pc.pattern == "knit":
        n = max(1.0, np.round(circ / pc.period))
        rib = 0.05 * _box_gain(n / circ * dx, 0.0) * np.cos(2 * np.pi * n * phi + rng.uniform(0, 2 * np.pi))
        yarn = 0.02 * rng.standard_normal(phi.shape)
        melange = 0.015 * _periodic_noise(phi, y, rng, circ / 0.03, 0.03, 12)
        img = base * ((1 + rib) * (1 + yarn) * (1 + melange))[..., None]
    elif pc.pattern == "denim":
        beta = np.deg2rad(27.0)
        n = max(1.0, np.round(circ * np.cos(beta) / pc.period))
        fy = np.sin(beta) / pc.period
        twill = 0.06 * _box_gain(n / circ * dx, fy * dy) * np.cos(2 * np.pi * (n * phi + fy * y) + rng.uniform(0, 2 * np.pi))
        streak = np.zeros_like(phi)  # warp yarns of uneven indigo: fine around, long along
        k = 16
        for _ in range(k):
            nu = max(1.0, np.round(circ / rng.uniform(0.0015, 0.006)))
            fyy = rng.uniform(-1, 1) / rng.uniform(0.05, 0.3)
            g = _box_gain(nu / circ * dx, fyy * dy)
            streak += g * np.cos(2 * np.pi * (nu * phi + fyy * y) + rng.uniform(0, 2 * np.pi))
        streak *= 0.04 / np.sqrt(k / 2)
        worn = 0.25 * (1 + np.tanh(0.7 * _periodic_noise(phi, y, rng, circ / 0.15, 0.15, 16)))
        cloth = base * (1 - worn[..., None]) + acc * worn[..., None]
        yarn = 0.015 * rng.standard_normal(phi.shape)
        img = cloth * ((1 + twill) * (1 + yarn))[..., None] * (1 + streak[..., None] * np.array([0.6, 0.8, 1.0]))
    elif pc.pattern == "print":
        cover = rng.uniform(0.10, 0.20)
        nu = int(max(1.0, np.round(circ / pc.period)))  # cells around (periodic)
        cw = circ / nu  # cell width, metres
        nv = int(np.ceil(length / pc.period)) + 1
        flower = rng.uniform() < 0.5
        shape_area = (0.8**2 + 0.2**2 / 2) if flower else 1.0  # area of r(θ) = R(0.8 + 0.2 cos 5θ) over πR²
        r0 = np.sqrt(cover * cw * pc.period / (np.pi * shape_area))
        scale = rng.uniform(0.9, 1.1, (nv, nu))
        r_cell = r0 * scale
        slack = np.maximum(0.5 * min(cw, pc.period) - r_cell, 0.0)  # keep each motif inside its cell
        jx = rng.uniform(-1, 1, (nv, nu)) * slack
        jy = rng.uniform(-1, 1, (nv, nu)) * slack
        turn = rng.uniform(0, 2 * np.pi, (nv, nu))
        x = phi * nu  # cell units around
        iu = np.floor(x).astype(int) % nu
        iv = np.clip(np.floor(y / pc.period).astype(int), 0, nv - 1)
        ddx = ((x % 1.0) - 0.5) * cw - jx[iv, iu]
        ddy = ((y / pc.period) % 1.0 - 0.5) * pc.period - jy[iv, iu]
        rad = np.hypot(ddx, ddy)
        if flower:
            limit = r_cell[iv, iu] * (0.8 + 0.2 * np.cos(5 * np.arctan2(ddy, ddx) + turn[iv, iu]))
        else:
            limit = r_cell[iv, iu]
        m = (rad < limit).astype(float)
        img = base * (1 - m[..., None]) + acc * m[..., None]
        img = img * (1 + 0.015 * rng.standard_normal(phi.shape))[..., None]
    elif pc.pattern == "sneaker":
        sole = np.abs(phi % 1.0 - 0.5) > 0.36
        laces = (np.abs(phi - 0.5) < 0.06) & (s > 0.25) & (s < 0.65) & (np.sin(2 * np.pi * y / 0.012) > 0.2)
        m = (sole | laces).astype(float)
        img = base * (1 - m[..., None]) + acc * m[..., None]
        img = img * (1 + 0.015 * rng.standard_normal(phi.shape))[..., None]
    else:  # plain
        yarn = 0.015 * rng.standard_normal(phi.shape)
        img = base * ((1 + yarn) * (1 + 0.02 * _periodic_noise(phi, y, rng, circ / 0.04, 0.04, 12)))[..., None]
    return np.clip(img, 0, 1)


def _paint_tile(pc: PartClothing, frame: PartFrame, size: int) -> np.ndarray:
    """One part's tile, (size, size, 3) floats in [0, 1]. The random outfits' patterns are
    painted below (their random draws are fixed: the same seed gives the same tile); the
    everyday fabrics in :func:`_paint_everyday`."""
    if pc.pattern in EVERYDAY_PATTERNS:
        return _paint_everyday(pc, frame, size)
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
