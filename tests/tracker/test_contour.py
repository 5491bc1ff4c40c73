"""Contour labelling (mhhi.tracker.contour)."""
import numpy as np
import pytest

from mhhi.tracker.contour import boundary_masks, contour_pixels, label_contours

INF = np.inf


def _scene(front):
    """A (label 1) occupies columns 2..9, B (label 2) columns 10..16 of rows 2..11.
    A's model spans columns 2..11 (it reaches behind/over B's region), B's 8..16."""
    H, W = 14, 20
    lab = np.zeros((H, W), np.uint8)
    lab[2:12, 2:10] = 1
    lab[2:12, 10:17] = 2
    dep = np.full((2, H, W), INF)
    dA, dB = (2.0, 3.0) if front == "A" else (3.0, 2.0)
    dep[0, 2:12, 2:12] = dA
    dep[1, 2:12, 8:17] = dB
    return lab, dep


@pytest.mark.parametrize("front", ["A", "B"])
def test_overlap_boundary_goes_to_the_front_person(front):
    lab, dep = _scene(front)
    out = label_contours(lab, dep, radius=2)
    win = 1 if front == "A" else 2
    # both sides of the A/B boundary (columns 9 and 10, interior rows) go to the front person
    assert np.all(out[3:11, 9] == win) and np.all(out[3:11, 10] == win)
    # contour pixels towards the background keep their own label
    assert np.all(out[2, 3:9] == 1) and np.all(out[11, 3:9] == 1)
    assert np.all(out[2, 11:16] == 2) and np.all(out[:, 16][2:12] == 2)
    assert np.all(out[3:11, 2] == 1)
    # interior pixels are not contour pixels; background stays 0
    assert out[6, 5] == 0 and out[6, 13] == 0 and out[0, 0] == 0
    assert set(np.unique(out)) <= {0, 1, 2}
    front_px = contour_pixels(out, win)
    assert {(10, 6), (9, 6)} <= {tuple(p) for p in front_px.tolist()}  # (x, y)
    back = 2 if win == 1 else 1
    assert not any(x in (9, 10) and 3 <= y <= 10 for x, y in contour_pixels(out, back).tolist())


def test_inf_depth_is_ignored_and_missing_models_keep_labels():
    lab, dep = _scene("A")
    # B's model absent entirely: A (the only model present near the boundary) wins
    dep2 = dep.copy()
    dep2[1] = INF
    out = label_contours(lab, dep2)
    assert np.all(out[3:11, 10] == 1)
    # no model at all: every boundary pixel keeps its own label
    out = label_contours(lab, np.full(dep.shape, INF))
    assert np.all(out[3:11, 9] == 1) and np.all(out[3:11, 10] == 2)
    # a mostly-inf window still averages only the finite values: A is nearer where present
    dep3 = dep.copy()
    dep3[0, 2:12, 9:12] = INF
    dep3[0, 2:12, 9] = 1.0
    out = label_contours(lab, dep3, radius=1)
    assert np.all(out[3:11, 10] == 1)


def test_boundary_definition_and_image_border():
    lab = np.zeros((6, 6), np.uint8)
    lab[:, :3] = 1      # touches the image border on three sides
    lab[:, 3:] = 2
    to_bg, to_other = boundary_masks(lab)
    assert to_bg[0, 1] and to_bg[3, 0]            # image border counts as background
    assert not to_bg[3, 1] and to_other[3, 2] and to_other[3, 3] and not to_other[3, 1]
    # diagonal contact counts (8-neighbourhood)
    d = np.zeros((5, 5), np.uint8)
    d[1, 1] = 1
    d[2, 2] = 2
    _, o = boundary_masks(d)
    assert o[1, 1] and o[2, 2]


def test_contour_pixels_orders_and_errors():
    out = np.zeros((4, 5), np.uint8)
    out[1, 3] = 2
    assert contour_pixels(out, 2).tolist() == [[3, 1]]
    assert contour_pixels(out, 2, order="rc").tolist() == [[1, 3]]
    assert contour_pixels(out, 1).shape == (0, 2)
    with pytest.raises(ValueError):
        contour_pixels(out, 0)
    with pytest.raises(ValueError):
        label_contours(out, np.zeros((2, 3, 3)))
