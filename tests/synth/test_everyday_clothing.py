"""Actor appearance: the random high-contrast outfits unchanged (pinned), the everyday outfits
(muted palette, knit / denim / print / plain fabrics at physical scale, no printed marks),
dressing one actor in another's colours, and the generator's ``outfit`` / ``clothing`` / repaint."""
import copy
import hashlib

import numpy as np
import pytest
from scipy.ndimage import uniform_filter

from mhhi.outfit import EVERYDAY_PATTERNS, Clothing, PartClothing
from mhhi.skeleton import PARTS
from mhhi.synth.actors.clothing import (
    _HAIR, _SKIN_TONES, EVERYDAY_JITTER, EVERYDAY_PALETTE, everyday_clothing, random_clothing, same_colours,
    texture_atlas,
)
from mhhi.synth.actors.generator import generate_actor, repaint
from mhhi.synth.actors.uv import GRID, MARGIN, WRAP, PartFrame

# (radius, length) in metres of each part of a typical adult: fixed frames, so the pinned
# atlases do not depend on the mesh generator.
_DIMS = {"pelvis": (0.15, 0.20), "torso": (0.15, 0.45), "head": (0.09, 0.25), "upper_arm": (0.045, 0.30),
         "forearm": (0.04, 0.27), "hand": (0.03, 0.18), "thigh": (0.08, 0.42), "shin": (0.055, 0.42), "foot": (0.04, 0.25)}
_LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709
_TOP_PARTS = ("torso", "upper_arm_l", "upper_arm_r", "forearm_l", "forearm_r")
_BOTTOM_PARTS = ("pelvis", "thigh_l", "thigh_r", "shin_l", "shin_r")


def _frames() -> list[PartFrame]:
    out = []
    for p in PARTS:
        r, length = _DIMS[p[:-2] if p.endswith(("_l", "_r")) else p]
        out.append(PartFrame(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]), 0.0, length, r))
    return out


def _tile(atlas: np.ndarray, part: str) -> np.ndarray:
    t = atlas.shape[0] // GRID
    r, c = divmod(PARTS.index(part), GRID)
    return atlas[r * t:(r + 1) * t, c * t:(c + 1) * t]


# -------------------------------------------------------------------------- old outfits pinned

# sha256 of texture_atlas(random_clothing(default_rng(seed)), _frames(), size).tobytes(), recorded
# with the code before the everyday appearance existed.
_PINNED = {
    (5, 256): "5cbab39e53cc4251c7b2c0eecd6f7d24fd68b65ac36ade5eb5569ed1a9a726dd",
    (5, 512): "429222747fdb27e0766b55fb0218447b619661858a5e01f45d9f5f1670c107bb",
    (0, 256): "7d57f3c24ca32c638ff40d7769156cb590c77be69aedcd9cf2259f3393538ed7",
    (1, 256): "19e75a69886119e82929285b64ad69ea6f888c0bb7742addea827d0dfcfe4f93",
}


@pytest.mark.parametrize("seed,size", sorted(_PINNED))
def test_random_outfits_are_byte_identical_to_before(seed, size):
    atlas = texture_atlas(random_clothing(np.random.default_rng(seed)), _frames(), size)
    assert hashlib.sha256(atlas.tobytes()).hexdigest() == _PINNED[(seed, size)]


# -------------------------------------------------------------------------- everyday outfits


def _on_skin_path(c) -> bool:
    """Whether colour c lies on the piecewise-linear path through the skin tones."""
    T = np.asarray(_SKIN_TONES)
    for a, b in zip(T[:-1], T[1:]):
        f = np.clip((c - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        if np.abs(a + f * (b - a) - c).max() < 1e-9:
            return True
    return False


def _in_palette(c) -> bool:
    c = np.asarray(c)
    return any(np.all(np.abs(c - np.asarray(p)) <= EVERYDAY_JITTER * np.asarray(p) + 1e-12) for p in EVERYDAY_PALETTE.values())


def test_everyday_outfits_use_only_the_everyday_patterns_and_palette():
    tops, bottoms, top_pats, bottom_pats = set(), set(), set(), set()
    for seed in range(30):
        c = everyday_clothing(np.random.default_rng(seed))
        assert c.to_dict() == everyday_clothing(np.random.default_rng(seed)).to_dict()  # seeded
        tops.add(c.top)
        bottoms.add(c.bottom)
        skin = np.asarray(c.parts["hand_l"].base)
        assert _on_skin_path(skin)
        assert c.parts["head"].pattern == "hair" and c.parts["head"].base == c.parts["hand_l"].base
        assert c.parts["head"].accent in [tuple(map(float, h)) for h in _HAIR]
        for p, pc in c.parts.items():
            if pc.garment == "skin":
                assert pc.pattern in ("skin", "hair") and pc.base == tuple(skin)
                continue
            assert pc.pattern in EVERYDAY_PATTERNS
            assert _in_palette(pc.base), (seed, p, pc.base)
            if p in _TOP_PARTS:
                assert pc.garment == c.top and pc.pattern in ("knit", "print", "plain")
                top_pats.add(pc.pattern)
            elif p in _BOTTOM_PARTS:
                assert pc.garment == c.bottom and pc.pattern in ("denim", "knit", "plain")
                bottom_pats.add(pc.pattern)
            else:
                assert p.startswith("foot") and pc.pattern == "sneaker"
            if pc.pattern == "print":  # moderate contrast of the motif
                assert abs((np.asarray(pc.accent) - np.asarray(pc.base)) @ _LUMA) <= 0.18 + 1e-9
                assert 0.006 <= pc.period * np.sqrt(4 * 0.1 / np.pi) and pc.period * np.sqrt(4 * 0.2 / np.pi) <= 0.0125
            if pc.pattern == "knit":
                assert 0.004 <= pc.period <= 0.006
            if pc.pattern == "denim":
                assert 0.0025 <= pc.period <= 0.0035
        # forearms are bare exactly under a t-shirt, shins exactly under shorts
        assert (c.parts["forearm_l"].garment == "skin") == (c.top == "tshirt")
        assert (c.parts["shin_l"].garment == "skin") == (c.bottom == "shorts")
    assert tops == {"tshirt", "longsleeve"} and bottoms == {"trousers", "shorts"}
    assert top_pats == {"knit", "print", "plain"} and bottom_pats == {"denim", "knit", "plain"}


def _local_contrast(clothing: Clothing, size: int = 256) -> np.ndarray:
    """Local standard deviation of luminance in 9 x 9 windows, at every pixel of the tile
    interiors of the clothed parts (garment other than skin)."""
    a = texture_atlas(clothing, _frames(), size) / 255.0
    Y = a @ _LUMA
    mean = uniform_filter(Y, 9)
    sd = np.sqrt(np.maximum(uniform_filter(Y * Y, 9) - mean**2, 0))
    t = size // GRID
    lo = int(np.ceil(MARGIN * t)) + 4
    return np.concatenate([_tile(sd, p)[lo:t - lo, lo:t - lo].ravel() for p in PARTS if clothing.parts[p].garment != "skin"])


def test_everyday_textures_have_much_lower_local_contrast():
    # measure: median, over the clothed pixels of six outfits, of the 9 x 9 local std of luminance
    seeds = range(6)
    old = np.median(np.concatenate([_local_contrast(random_clothing(np.random.default_rng(s))) for s in seeds]))
    new = np.median(np.concatenate([_local_contrast(everyday_clothing(np.random.default_rng(s))) for s in seeds]))
    assert old > 3 * new, (old, new)


def _uniform(pattern: str, period: float, base=(0.55, 0.55, 0.55), accent=(0.55, 0.55, 0.55)) -> Clothing:
    return Clothing({p: PartClothing("longsleeve", base, accent, pattern, period, 100 + k) for k, p in enumerate(PARTS)},
                    "longsleeve", "trousers")


@pytest.mark.parametrize("period", [0.0045, 0.0055])
def test_knit_rib_period_matches_the_stated_period(period):
    size = 1024
    atlas = texture_atlas(_uniform("knit", period), _frames(), size)
    t = size // GRID
    cols = np.arange(t)
    tt = ((cols + 0.5) / t - MARGIN) / (1 - 2 * MARGIN)
    inside = (tt > 0) & (tt < 1)  # pixels not clamped into the margin
    dphi = (1 + WRAP) / ((1 - 2 * MARGIN) * t)  # φ per pixel
    for part in ("upper_arm_l", "forearm_r", "shin_l"):
        circ = 2 * np.pi * _DIMS[part.rsplit("_", 1)[0]][0]
        row = (_tile(atlas, part)[t // 2, inside] / 255.0) @ _LUMA
        x = (row - row.mean()) * np.hanning(len(row))
        nfft = 1 << 16
        f = np.fft.rfftfreq(nfft)  # cycles per pixel
        spec = np.abs(np.fft.rfft(x, nfft))
        spec[f < 0.05] = 0  # leave out the smooth melange noise
        measured = circ * dphi / f[np.argmax(spec)]  # metres per rib
        assert measured == pytest.approx(circ / np.round(circ / period), rel=0.01)
        assert measured == pytest.approx(period, rel=0.03)


def test_print_covers_ten_to_twenty_percent():
    base, accent = np.array([0.45, 0.12, 0.16]), np.array([0.60, 0.30, 0.33])
    atlas = texture_atlas(_uniform("print", 0.02, base, accent), _frames(), 1024) / 255.0
    t = 1024 // GRID
    lo = int(np.ceil(MARGIN * t)) + 1
    for part in ("torso", "thigh_l", "upper_arm_r"):
        tile = _tile(atlas, part)[lo:t - lo, lo:t - lo]
        on = np.linalg.norm(tile - accent, axis=-1) < np.linalg.norm(tile - base, axis=-1)
        assert 0.08 <= on.mean() <= 0.22, (part, on.mean())


# -------------------------------------------------------------------------- same colours


def test_same_colours_copies_the_clothes_and_keeps_skin_and_hair():
    for src_seed, tgt_seed, src_make, tgt_make in [(1, 2, everyday_clothing, random_clothing),
                                                   (3, 4, random_clothing, everyday_clothing),
                                                   (5, 6, everyday_clothing, everyday_clothing)]:
        src, tgt = src_make(np.random.default_rng(src_seed)), tgt_make(np.random.default_rng(tgt_seed))
        src0, tgt0 = copy.deepcopy(src.to_dict()), copy.deepcopy(tgt.to_dict())
        out = same_colours(src, tgt)
        assert src.to_dict() == src0 and tgt.to_dict() == tgt0  # inputs untouched
        assert (out.top, out.bottom) == (src.top, src.bottom)
        skin = tgt.parts["hand_l"].base
        for p in PARTS:
            o, s, g = out.parts[p], src.parts[p], tgt.parts[p]
            assert o.seed == g.seed
            if s.garment != "skin":
                assert (o.garment, o.base, o.accent, o.pattern, o.period) == (s.garment, s.base, s.accent, s.pattern, s.period)
            else:
                assert o.garment == "skin" and o.base == skin
        assert out.parts["head"] == tgt.parts["head"]  # skin and hair
        assert out.parts["hand_r"] == tgt.parts["hand_r"]
    with pytest.raises(ValueError, match="source"):
        same_colours({}, tgt)


# -------------------------------------------------------------------------- generator


@pytest.fixture(scope="module")
def pair():
    kw = dict(seed=3, target_faces=5000, texture_size=256)
    return generate_actor("A", **kw), generate_actor("A", outfit="everyday", **kw)


def test_everyday_actor_differs_only_in_clothing(pair):
    old, new = pair
    for f in ("vertices", "faces", "weights", "uv"):
        np.testing.assert_array_equal(getattr(old, f), getattr(new, f))
    np.testing.assert_array_equal(old.skeleton.rest_joints, new.skeleton.rest_joints)
    np.testing.assert_array_equal(old.markers.vertex_ids, new.markers.vertex_ids)
    np.testing.assert_array_equal(old.markers.offsets, new.markers.offsets)
    assert "outfit" not in old.meta and new.meta["outfit"] == "everyday"
    assert {k: v for k, v in new.meta.items() if k != "outfit"} == old.meta
    assert not np.array_equal(old.texture, new.texture)
    # the everyday outfit comes from the clothing stream of the seed
    cloth_rng = np.random.default_rng(np.random.SeedSequence(3).spawn(3)[2])
    assert new.clothing.to_dict() == everyday_clothing(cloth_rng).to_dict()
    assert all(pc.pattern in EVERYDAY_PATTERNS + ("skin", "hair") for pc in new.clothing.parts.values())


def test_everyday_actor_is_deterministic_and_given_clothing_is_painted(pair):
    old, new = pair
    given = same_colours(new.clothing, old.clothing)
    again = generate_actor("A", seed=3, target_faces=5000, texture_size=256, outfit="everyday", clothing=given)
    np.testing.assert_array_equal(again.vertices, new.vertices)
    assert again.clothing.to_dict() == given.to_dict() and again.meta == new.meta
    # painting the given outfit at generation = repainting afterwards (the same frames)
    np.testing.assert_array_equal(again.texture, repaint(new, given).texture)
    # deterministic: the everyday texture is a function of the seed alone
    cloth_rng = np.random.default_rng(np.random.SeedSequence(3).spawn(3)[2])
    np.testing.assert_array_equal(repaint(old, everyday_clothing(cloth_rng)).texture, new.texture)


def test_repaint_does_not_mutate_its_input(pair):
    old, new = pair
    before = (old.texture.copy(), copy.deepcopy(old.clothing.to_dict()), copy.deepcopy(old.meta), old.vertices.copy())
    out = repaint(old, new.clothing, texture_size=128)
    np.testing.assert_array_equal(old.texture, before[0])
    assert old.clothing.to_dict() == before[1] and old.meta == before[2]
    np.testing.assert_array_equal(old.vertices, before[3])
    assert out is not old and out.texture.shape == (128, 128, 3) and out.clothing.to_dict() == new.clothing.to_dict()
    assert out.meta["options"]["texture_size"] == 128 and out.meta["repainted"] is True
    assert repaint(old, old.clothing).texture.shape == old.texture.shape  # default size: the current one
    np.testing.assert_array_equal(repaint(old, old.clothing).texture, old.texture)
    with pytest.raises(ValueError, match="texture_size"):
        repaint(old, old.clothing, texture_size=90)


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="outfit"):
        generate_actor("A", seed=0, target_faces=5000, outfit="fancy")
    with pytest.raises(ValueError, match="clothing"):
        generate_actor("A", seed=0, target_faces=5000, clothing="jeans")
