"""Per-part colour models (mhhi.tracker.appearance) and segmentation of the test sequence."""
import cv2
import numpy as np
import pytest

from mhhi.tracker.appearance import AppearanceModel, model_part_codes, part_code
from mhhi.tracker.mrf import SegmentParams, segment_view

COLOURS = {  # (person, part) -> RGB
    (0, 0): (200, 30, 30), (0, 1): (30, 170, 40), (0, 2): (200, 40, 200),
    (1, 0): (30, 40, 200), (1, 1): (220, 200, 30), (1, 2): (240, 140, 40),
}


def _synthetic(rng, shading=True):
    """Six 20x20 part blocks with distinct colours, Gaussian noise and a shading ramp."""
    H, W = 40, 60
    img = np.zeros((H, W, 3), np.float64)
    codes = np.zeros((H, W), np.uint8)
    for i, ((k, j), col) in enumerate(COLOURS.items()):
        r, c = divmod(i, 3)
        img[r * 20:(r + 1) * 20, c * 20:(c + 1) * 20] = col
        codes[r * 20:(r + 1) * 20, c * 20:(c + 1) * 20] = part_code(k, j)
    if shading:
        img *= np.linspace(0.75, 1.1, W)[None, :, None]
    img += rng.normal(0, 6, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8), codes


def test_likelihood_ranks_the_right_part_highest():
    rng = np.random.default_rng(0)
    img, codes = _synthetic(rng)
    am = AppearanceModel.learn([img], [codes], [codes > 0])
    assert am.learnt[0, :3].all() and am.learnt[1, :3].all() and not am.learnt[:, 3:].any()
    test_img, _ = _synthetic(np.random.default_rng(1))  # fresh noise
    lik = am.likelihood(test_img)
    assert lik.shape == codes.shape + (2, 15) and lik.dtype == np.float32
    assert np.all(lik > 0)  # uniform floor: nothing impossible
    sub = lik[..., :3].reshape(codes.shape + (6,))  # the six learnt parts
    flat_code = np.array([part_code(k, j) for k in range(2) for j in range(3)])
    best = flat_code[np.argmax(sub, axis=-1)]
    assert (best == codes).mean() > 0.97
    # the fast foreground-only path gives the same numbers
    m = rng.random(codes.shape) < 0.5
    assert np.array_equal(am.likelihood_at(test_img, m), lik[m])
    assert np.array_equal(am.likelihood(test_img, mask=m)[m], lik[m])


def test_occluded_part_does_not_learn_the_occluder_colour():
    rng = np.random.default_rng(2)
    H, W = 40, 40
    img = np.zeros((H, W, 3), np.float64)
    img[:, :20] = COLOURS[(0, 2)]   # visible half of A's part 2 (magenta)
    img[:, 20:] = COLOURS[(1, 0)]   # B's part 0 (blue) in front of the other half of A's part 2
    img = np.clip(img + rng.normal(0, 5, img.shape), 0, 255).astype(np.uint8)
    zbuf = np.zeros((H, W), np.uint8)
    zbuf[:, :20] = part_code(0, 2)
    zbuf[:, 20:] = part_code(1, 0)
    naive = np.full((H, W), part_code(0, 2), np.uint8)  # no z-buffer: A's part everywhere
    blue = np.array(COLOURS[(1, 0)], np.uint8).reshape(1, 1, 3)
    magenta = np.array(COLOURS[(0, 2)], np.uint8).reshape(1, 1, 3)
    good = AppearanceModel.learn([img], [zbuf], [np.ones((H, W), bool)])
    bad = AppearanceModel.learn([img], [naive], [np.ones((H, W), bool)])
    lb, lm = good.likelihood(blue)[0, 0], good.likelihood(magenta)[0, 0]
    assert lb[0, 2] < 0.02 * lm[0, 2]           # A's part 2 did not learn blue
    assert lb[1, 0] > 50 * lb[0, 2]             # blue is B's part 0
    assert bad.likelihood(blue)[0, 0, 0, 2] > 50 * lb[0, 2]  # (what a non-z-buffered map would learn)
    # a part that is hidden everywhere falls back to its person's whole-body model
    hidden = np.where(zbuf == part_code(0, 2), part_code(0, 1), zbuf).astype(np.uint8)
    fb = AppearanceModel.learn([img], [hidden], [np.ones((H, W), bool)])
    assert not fb.learnt[0, 2] and fb.learnt[0, 1]
    assert np.array_equal(fb.hist[0, 2], fb.hist[0, 5])


def test_whole_body_model_and_erosion():
    rng = np.random.default_rng(3)
    img, codes = _synthetic(rng)
    wb = AppearanceModel.learn([img], [codes], [codes > 0], whole_body=True)
    for k in range(2):
        assert all(np.array_equal(wb.hist[k, 0], wb.hist[k, j]) for j in range(15))
    assert not np.array_equal(wb.hist[0, 0], wb.hist[1, 0])
    # a one-pixel boundary band of a foreign colour is removed by the erosion
    img2 = img.copy()
    m = codes == part_code(0, 0)
    edge = m & ~cv2.erode(m.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    img2[edge] = COLOURS[(1, 1)]
    am = AppearanceModel.learn([img2], [codes], [codes > 0], min_pixels=5)
    y = np.array(COLOURS[(1, 1)], np.uint8).reshape(1, 1, 3)
    assert am.likelihood(y)[0, 0, 0, 0] < 0.05 * am.likelihood(y)[0, 0, 1, 1]


# --------------------------------------------------------------------------------- sequence
def _prior_from_projection(codes, sigma=2.0):
    """Stand-in shape prior: the GT part projection blurred per part."""
    pr = np.zeros(codes.shape + (2, 15), np.float32)
    for code in range(1, 31):
        m = (codes == code).astype(np.float32)
        if m.any():
            pr[..., (code - 1) // 15, (code - 1) % 15] = cv2.GaussianBlur(m, (0, 0), sigma)
    return pr


def _iou(pred, gt, valid):
    return float(np.mean([((pred == k) & (gt == k) & valid).sum() / max((((pred == k) | (gt == k)) & valid).sum(), 1)
                          for k in (1, 2)]))


@pytest.fixture(scope="module")
def seq_models(small_sequence):
    from mhhi.sequence import Sequence

    seq = Sequence.open(small_sequence)
    P0 = seq.gt.frame(0).poses
    codes0, depths0 = zip(*(model_part_codes(cam, seq.actors, P0) for cam in seq.cameras))
    return seq, list(codes0), list(depths0)


@pytest.mark.slow
def test_model_part_codes_match_ground_truth(seq_models):
    seq, codes0, depths0 = seq_models
    for c in range(seq.n_cameras):
        codes, depth = codes0[c], depths0[c]
        assert codes.dtype == np.uint8 and codes.max() <= 30
        assert depth.shape == (2,) + codes.shape
        person = np.where(codes > 0, (codes.astype(int) - 1) // 15 + 1, 0)
        gt = seq.gt.person_labels(c, 0)
        both = (person > 0) | (gt > 0)
        assert (person == gt)[both].mean() > 0.97
        # the z-buffer picks the nearer person
        k = person[person > 0] - 1
        d = depth[:, person > 0]
        assert np.all(d[k, np.arange(len(k))] <= d[1 - k, np.arange(len(k))] + 1e-9)


@pytest.mark.slow
def test_segmentation_of_the_sequence(seq_models):
    seq, codes0, _ = seq_models
    imgs = [seq.image(c, 0) for c in range(seq.n_cameras)]
    masks = [seq.silhouette(c, 0) for c in range(seq.n_cameras)]
    am = AppearanceModel.learn(imgs, codes0, masks)
    assert am.learnt.sum() >= 20
    P1 = seq.gt.frame(1).poses
    iou_col, iou_full, iou_full_gtfg = [], [], []
    for c, cam in enumerate(seq.cameras):
        img, fg = seq.image(c, 1), seq.silhouette(c, 1)
        gt, gt_fg = seq.gt.person_labels(c, 1), seq.gt.silhouette(c, 1)
        prior = _prior_from_projection(model_part_codes(cam, seq.actors, P1)[0])
        lik = am.likelihood_at(img, fg)
        # colour only (appearance of frame 0 applied to frame 1); IoU on the pixels that are
        # foreground both in the background subtraction and in the ground truth
        lab = segment_view(img, fg, None, lik, SegmentParams(mode="colour_only"))
        iou_col.append(_iou(lab, gt, fg & gt_fg))
        lab = segment_view(img, fg, prior, lik, SegmentParams(mode="full"))
        iou_full.append(_iou(lab, gt, fg & gt_fg))
        # with the true silhouette as foreground, IoU over the whole image
        lab = segment_view(img, gt_fg, prior, am.likelihood_at(img, gt_fg), SegmentParams(mode="full"))
        iou_full_gtfg.append(_iou(lab, gt, np.ones_like(fg)))
    assert np.mean(iou_col) > 0.8 and min(iou_col) > 0.7, iou_col
    assert np.mean(iou_full) >= 0.95 and min(iou_full) >= 0.9, iou_full
    assert min(iou_full_gtfg) >= 0.9, iou_full_gtfg
