"""Garments fitted to a rest body: clearance, mesh sanity, seeding, errors."""
import igl
import numpy as np
import pytest

from mhhi.synth.actors.generator import generate_actor
from mhhi.synth.garments import (GARMENTS, Garment, GarmentError, draw_wardrobe, fit_garment, garment_names)


def _rng(seed):
    return np.random.default_rng(np.random.SeedSequence(seed))


@pytest.fixture(scope="module")
def actor():
    return generate_actor("A", seed=0, target_faces=5000, texture_size=256)


@pytest.fixture(scope="module")
def fitted(actor):
    return {n: fit_garment(n, actor, _rng(3)) for n in garment_names()}


def test_registry_names():
    assert {"skirt", "loose_shirt", "loose_trousers"} <= set(garment_names()) == set(GARMENTS)


@pytest.mark.parametrize("name", ["skirt", "loose_shirt", "loose_trousers"])
def test_garment_arrays_and_clearance(fitted, actor, name):
    g = fitted[name]
    assert isinstance(g, Garment) and g.name == name
    G = len(g.vertices)
    assert 500 <= G <= 3000
    assert g.faces.shape[1] == 3 and g.faces.min() >= 0 and g.faces.max() < G
    assert g.uv.shape == (len(g.faces), 3, 2) and g.uv.min() >= 0 and g.uv.max() <= 1
    assert g.texture.dtype == np.uint8 and g.texture.ndim == 3
    assert g.weights.shape == (G, 17) and np.allclose(g.weights.sum(1), 1)
    assert 0 < np.sum(g.pin_bone >= 0) < G / 3          # some pinned, mostly free
    # exact (not fast) winding number: nothing inside the body; unsigned distance >= 5 mm
    w = igl.winding_number(actor.vertices, actor.faces, g.vertices)
    assert np.all(w < 0.5)
    d, _, _, _ = igl.signed_distance(g.vertices, actor.vertices, actor.faces)
    assert np.abs(d).min() >= 0.005
    # a manifold surface with boundary: every edge in one or two faces, consistent orientation
    e = np.concatenate([g.faces[:, [0, 1]], g.faces[:, [1, 2]], g.faces[:, [2, 0]]])
    _, cnt = np.unique(np.sort(e, 1), axis=0, return_counts=True)
    assert cnt.max() <= 2
    _, dcnt = np.unique(e, axis=0, return_counts=True)   # a directed edge used twice = flipped face
    assert dcnt.max() == 1
    # edges near the 2-3 cm target
    L = np.linalg.norm(g.vertices[e[:, 0]] - g.vertices[e[:, 1]], axis=1)
    assert 0.015 < np.median(L) < 0.035


def test_garment_outward_orientation(fitted, actor):
    """Signed volume of the garment closed by the body centre is positive: faces are CCW from outside,
    i.e. normals point away from the nearest body point."""
    for g in fitted.values():
        v, f = g.vertices, g.faces
        n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        c = v[f].mean(1)
        _, _, cp, _ = igl.signed_distance(c, actor.vertices, actor.faces)
        assert np.mean(np.einsum("ij,ij->i", n, c - cp) > 0) > 0.9, g.name


def test_skirt_pinned_ring_is_waist(fitted, actor):
    g = fitted["skirt"]
    assert set(np.unique(g.pin_bone[g.pin_bone >= 0])) == {0}
    assert g.vertices[g.pin_bone >= 0, 2].min() > g.vertices[g.pin_bone < 0, 2].min() + 0.2


def test_same_seed_same_garment_different_seed_differs(actor):
    a, b = fit_garment("skirt", actor, _rng(5)), fit_garment("skirt", actor, _rng(5))
    for f in ("vertices", "faces", "uv", "texture", "pin_bone", "weights"):
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes()
    c = fit_garment("skirt", actor, _rng(6))
    assert c.vertices.shape != a.vertices.shape or not np.array_equal(c.vertices, a.vertices)
    assert not np.array_equal(c.texture, a.texture)


def test_unknown_garment_names_it(actor):
    with pytest.raises(GarmentError, match="'cape'"):
        fit_garment("cape", actor, _rng(0))


@pytest.mark.parametrize("name", ["skirt", "loose_shirt"])
def test_intersecting_fit_errors(actor, name):
    with pytest.raises(GarmentError, match=repr(name)):
        fit_garment(name, actor, _rng(0), ease=-0.05)


def test_wardrobe():
    outfits = [tuple(draw_wardrobe("studio", _rng(s))) for s in range(40)]
    assert outfits == [tuple(draw_wardrobe("studio", _rng(s))) for s in range(40)]
    assert len(set(outfits)) >= 3 and () in outfits
    for s in range(20):
        hard = draw_wardrobe("hard", _rng(s))
        assert "skirt" in hard and "loose_shirt" in hard
        assert set(hard) <= set(garment_names())
    with pytest.raises(ValueError, match="'extreme'"):
        draw_wardrobe("extreme", _rng(0))
