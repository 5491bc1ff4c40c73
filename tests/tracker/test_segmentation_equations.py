"""Each equation of the paper's segmentation on a small hand-made case (answers by hand).

Eq. (2) on two pixels, Eq. (8) on three samples, and the culled-projection swap of section
4.2.2 on two nested boxes; the larger tests of each module check them on rendered people."""
import numpy as np
import pytest
import trimesh

from mhhi.rig import rig_preset
from mhhi.tracker import label_raster as lr
from mhhi.tracker.mrf import neighbour_pairs, pairwise_weights
from mhhi.tracker.shape_prior import sample_weights


def test_eq2_contrast_term_on_two_pixels():
    """mu / S(i, j) * exp(-|I_i - I_j|^2 / (2 sigma^2)) (+ the Potts gamma) for a horizontal and
    a diagonal pair: colours (0, 0, 0) and (30, 40, 0), |I_i - I_j|^2 = 2500."""
    img = np.zeros((2, 2, 3), np.uint8)
    img[0, 1] = [30, 40, 0]
    img[1, 0] = [30, 40, 0]
    fg = np.ones((2, 2), bool)
    ys, xs, edges, dist = neighbour_pairs(fg)
    w, s2 = pairwise_weights(img, ys, xs, edges, dist, mu=2.0, gamma=0.5, sigma2=2500.0)
    assert s2 == 2500.0
    lin = ys * 2 + xs
    got = {(int(lin[a]), int(lin[b])): float(x) for (a, b), x in zip(edges, w)}
    # pixel ids: 0 = (0,0) black, 1 = (0,1) coloured, 2 = (1,0) coloured, 3 = (1,1) black
    assert got[(0, 1)] == pytest.approx(2.0 * np.exp(-0.5) + 0.5)            # S = 1, colours differ
    assert got[(0, 3)] == pytest.approx(2.0 / np.sqrt(2.0) * 1.0 + 0.5)       # S = sqrt 2, same colour
    assert got[(1, 2)] == pytest.approx(2.0 / np.sqrt(2.0) * 1.0 + 0.5)       # anti-diagonal, same colour
    assert len(got) == 6  # 2 horizontal + 2 vertical + 2 diagonal pairs, each once


def test_eq8_sample_weights_by_hand():
    """w_n = exp(-beta d_n) / sum_m exp(-beta d_m): d = (0, 1, 3), beta = 1."""
    w, b = sample_weights(np.array([0.0, 1.0, 3.0]), beta=1.0, target_ess=0.2)
    z = 1 + np.exp(-1) + np.exp(-3)
    np.testing.assert_allclose(w, [1 / z, np.exp(-1) / z, np.exp(-3) / z])
    assert b == 1.0
    # invariant to a common offset of the distances (only differences matter)
    np.testing.assert_allclose(sample_weights(np.array([100.0, 101.0, 103.0]), 1.0, 0.2)[0], w)


def _box(center, size):
    m = trimesh.creation.box(extents=[size] * 3)
    return np.asarray(m.vertices) + center, np.asarray(m.faces)


def test_section_422_culled_projection_swap():
    """Person B's small box sits inside person A's big box (a hand inside a chest). The normal
    projection shows A's front everywhere; the culled one (inverted normals) shows B's back
    faces, nearer than A's, where B is. With intersection handling the label becomes B only
    there (different persons); elsewhere B and B~ are both A and the label stays A."""
    cam = rig_preset("small")[0]
    target = cam.center + 3.0 * cam.R[2]  # 3 m in front of the camera along its optical axis
    va, fa = _box(target, 0.8)
    vb, fb = _box(target, 0.2)
    ca = np.full(len(fa), lr.label_code(0, 1), np.uint8)  # person A, torso
    cb = np.full(len(fb), lr.label_code(1, 5), np.uint8)  # person B, hand
    args = ([cam], [va[None], vb[None]], [fa, fb], [ca, cb])
    normal = lr.render_labels(*args, layer="normal")[0, 0]
    culled = lr.render_labels(*args, layer="culled")[0, 0]
    on = lr.render_labels(*args, intersection=True)[0, 0]
    off = lr.render_labels(*args, intersection=False)[0, 0]
    a, b = lr.label_code(0, 1), lr.label_code(1, 5)
    assert set(np.unique(normal)) == {0, a}              # A's front hides B completely
    inner = culled == b
    assert inner.sum() > 20 and (normal[inner] == a).all()
    np.testing.assert_array_equal(on[inner], b)           # different persons: swapped to B~
    assert (on[(normal == a) & ~inner] == a).all()        # same person: unchanged
    np.testing.assert_array_equal(off, normal)            # switch off: the normal projection
