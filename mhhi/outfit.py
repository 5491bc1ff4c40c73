"""What an actor wears, as stored with it: a garment, colours and a pattern per body part.

The description only; :mod:`mhhi.synth.actors.clothing` draws random outfits and paints them
into a texture atlas.

Patterns: the high-contrast ones of the random outfits ("solid", "stripes", "checks", "dots",
"camo", each with a scattering of printed marks), the body ones ("skin", "hair", "shoe") and the
everyday fabrics, low-contrast and without printed marks (:data:`EVERYDAY_PATTERNS`): "knit"
(``period`` = rib period), "denim" (``period`` = twill line spacing), "print" (``period`` =
spacing of the sparse motif), "plain" (a solid-colour woven fabric) and "sneaker" (the "shoe"
layout, sole band and laces, without printed marks).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from .skeleton import PARTS

PATTERNS = ("solid", "stripes", "checks", "dots", "camo", "skin", "hair", "shoe", "knit", "denim", "print", "plain",
            "sneaker")
EVERYDAY_PATTERNS = ("knit", "denim", "print", "plain", "sneaker")
TOPS = ("tshirt", "longsleeve")
BOTTOMS = ("trousers", "shorts")


@dataclass
class PartClothing:
    """What covers one body part. Colours are linear-ish sRGB triples in [0, 1]."""

    garment: str
    base: tuple[float, float, float]
    accent: tuple[float, float, float]
    pattern: str
    period: float = 0.08
    seed: int = 0

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise ValueError(f"PartClothing.pattern must be one of {PATTERNS}, got {self.pattern!r}")
        self.base = tuple(float(c) for c in self.base)
        self.accent = tuple(float(c) for c in self.accent)


@dataclass
class Clothing:
    """Per-part clothing, keyed by the part names of :data:`mhhi.skeleton.PARTS`."""

    parts: dict[str, PartClothing] = field(default_factory=dict)
    top: str = "tshirt"
    bottom: str = "trousers"

    def __post_init__(self) -> None:
        missing = set(PARTS) - set(self.parts)
        if missing:
            raise ValueError(f"Clothing needs an entry for every part; missing {sorted(missing)}")

    def to_dict(self) -> dict:
        return {"top": self.top, "bottom": self.bottom, "parts": {k: asdict(v) for k, v in self.parts.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> "Clothing":
        return cls({k: PartClothing(**v) for k, v in d["parts"].items()}, d.get("top", "tshirt"), d.get("bottom", "trousers"))
