"""Border matting of the input silhouettes (tracker/silhouette_refine.py)."""
import cv2
import numpy as np
import pytest

from mhhi.tracker.silhouette_refine import background_noise_sigma, complete_silhouette, refine_silhouette

H, W = 60, 80
CENTRE, RADIUS = (39.3, 29.6), 14.2  # (x, y), px: off the pixel grid
FG = np.array([200.0, 60.0, 40.0])


def _scene(noise=2.0, fg=FG, seed=0, gradient=True):
    """A disc of colour ``fg`` over a plate with a horizontal gradient, rendered with 8x8
    supersamples per pixel (so a border pixel is the coverage-weighted mix), plus seeded
    Gaussian noise; and the true mask: pixel centres inside the disc."""
    rng = np.random.default_rng(seed)
    plate = np.empty((H, W, 3))
    g = float(gradient)
    plate[..., 0] = 80 + 0.3 * g * np.arange(W)[None, :]
    plate[..., 1] = 100.0
    plate[..., 2] = 120 - 0.2 * g * np.arange(W)[None, :]
    s = (np.arange(8) + 0.5) / 8 - 0.5
    ys, xs = np.mgrid[0:H, 0:W].astype(float)
    cover = np.zeros((H, W))
    for dy in s:
        for dx in s:
            cover += ((xs + dx - CENTRE[0]) ** 2 + (ys + dy - CENTRE[1]) ** 2 <= RADIUS ** 2)
    cover /= 64
    image = cover[..., None] * fg + (1 - cover[..., None]) * plate
    image = np.clip(image + rng.normal(0, noise, image.shape), 0, 255).astype(np.uint8)
    plate_noisy = np.clip(plate + rng.normal(0, noise / 4, plate.shape), 0, 255).astype(np.uint8)
    truth = (xs - CENTRE[0]) ** 2 + (ys - CENTRE[1]) ** 2 <= RADIUS ** 2
    return image, plate_noisy, truth, cover


def _grow(mask, px):
    k = np.ones((2 * abs(px) + 1,) * 2, np.uint8)
    op = cv2.dilate if px > 0 else cv2.erode
    return op(mask.astype(np.uint8), k) > 0


@pytest.mark.parametrize("shift", [1, -1])
def test_a_biased_border_is_moved_back_to_the_coverage_edge(shift):
    """Input one pixel too fat (a high-contrast threshold) or too thin: the refined border
    lies where the coverage crosses the threshold, within the pixels of mixed coverage."""
    image, plate, truth, cover = _scene()
    sil = _grow(truth, shift)
    out = refine_silhouette(image, plate, sil, threshold=0.5, grow=True)
    err_in, err_out = (sil ^ truth).sum(), (out ^ truth).sum()
    assert err_out < 0.25 * err_in, (err_in, err_out)
    wrong = out ^ (cover > 0.5)
    assert not wrong[(cover < 0.2) | (cover > 0.8)].any()  # only mixed pixels can be wrong


def test_threshold_is_the_coverage_at_which_a_pixel_turns_foreground():
    image, plate, truth, cover = _scene(noise=0.5)
    sil = _grow(truth, 1)
    for th in (0.3, 0.7):
        out = refine_silhouette(image, plate, sil, threshold=th, grow=True)
        decided = np.abs(cover - th) > 0.1
        band = _grow(sil, 2) & ~_grow(sil, -1)
        assert np.array_equal(out[decided & band], (cover > th)[decided & band])


def test_only_the_border_band_changes():
    image, plate, truth, _ = _scene()
    sil = _grow(truth, 1)
    out = refine_silhouette(image, plate, sil, radius=2, grow=True)
    inner = _grow(sil, -1)
    assert out[inner].all()                    # the 3x3-eroded interior stays foreground
    assert not out[~_grow(sil, 2)].any()       # nothing beyond the radius turns foreground


def test_without_grow_the_border_only_shrinks():
    image, plate, truth, _ = _scene()
    fat, thin = _grow(truth, 1), _grow(truth, -1)
    out = refine_silhouette(image, plate, fat)
    assert not (out & ~fat).any()
    assert (out ^ truth).sum() < 0.25 * (fat ^ truth).sum()  # the extra rim is removed
    assert np.array_equal(refine_silhouette(image, plate, thin) | thin, thin)  # nothing added


def test_low_contrast_keeps_the_input():
    """Where the foreground differs from the backdrop by less than min_contrast * sigma, alpha
    would be noise: the input label stays; above it, the border is matted."""
    image, plate, truth, _ = _scene(noise=0.0, fg=np.array([81.0, 101.0, 121.0]), gradient=False)
    sil = _grow(truth, 1)
    assert np.array_equal(refine_silhouette(image, plate, sil, sigma=1.0), sil)  # |F - B| = 1.7 < 3
    assert not np.array_equal(refine_silhouette(image, plate, sil, sigma=0.5), sil)  # 1.7 > 1.5
    assert np.array_equal(refine_silhouette(image, plate, sil, sigma=1.0, grow=True), sil)


def test_noise_sigma_is_measured_away_from_the_person():
    image, plate, truth, _ = _scene(noise=4.0)
    sigma = background_noise_sigma(image, plate, truth)
    # image noise 4 plus plate noise 1, rounded to 8 bits
    assert sigma == pytest.approx(np.hypot(4.0, 1.0), rel=0.2)


def test_bad_shapes_and_empty_silhouettes():
    image, plate, truth, _ = _scene()
    with pytest.raises(ValueError, match="refine_silhouette"):
        refine_silhouette(image, plate[:-1], truth)
    empty = np.zeros_like(truth)
    assert not refine_silhouette(image, plate, empty).any()


def _lost_shoe(noise=2.0, gradient=True):
    """The disc scene with its lower third removed from the silhouette (as a shadow test removes
    a grey shoe): (image, plate, silhouette, truth, lost)."""
    image, plate, truth, _ = _scene(noise=noise, gradient=gradient)
    ys = np.mgrid[0:H, 0:W][0]
    lost = truth & (ys > CENTRE[1] + RADIUS / 3)
    return image, plate, truth & ~lost, truth, lost


def test_completion_restores_what_differs_from_the_plate_inside_the_model():
    image, plate, sil, truth, lost = _lost_shoe()
    sigma = background_noise_sigma(image, plate, truth)
    model = _grow(truth, 3)  # a model 3 px too fat: its rim shows the plate
    out = complete_silhouette(image, plate, sil, model, sigma=sigma)
    assert out[lost].all()                      # the lost third is back
    assert not (out & ~_grow(truth, 1)).any()   # the plate inside the fat model stays background
    assert (out & sil).sum() == sil.sum()       # nothing is removed


def test_completion_adds_nothing_outside_the_model_or_the_eroded_model():
    image, plate, sil, truth, lost = _lost_shoe()
    sigma = background_noise_sigma(image, plate, truth)
    nothing = complete_silhouette(image, plate, sil, np.zeros_like(sil), sigma=sigma)
    assert np.array_equal(nothing, sil)
    half = np.zeros_like(sil)
    half[:, : W // 2] = True
    out = complete_silhouette(image, plate, sil, half, sigma=sigma)
    assert out[lost & half].all() and not out[lost & ~half].any()
    eroded = complete_silhouette(image, plate, sil, truth, sigma=sigma, erode_px=2)
    assert not (eroded & ~_grow(truth, -2) & ~sil).any()   # only the 2-px-eroded model is completed
    assert eroded[lost & _grow(truth, -2)].all()


def test_completion_contrast_threshold():
    """A pixel is added iff its (smoothed) distance to the plate exceeds min_contrast * sqrt(3)
    * sigma: with a noise-free, uniform scene, just below and just above the disc's |F - B|."""
    image, plate, sil, truth, lost = _lost_shoe(noise=0.0, gradient=False)
    core = lost & _grow(lost, -2)  # away from the border, where the smoothing mixes in the plate
    fb = np.linalg.norm(image[core].astype(float) - plate[core].astype(float), axis=1)
    assert np.ptp(fb) == 0
    c = fb[0] / np.sqrt(3.0)
    assert complete_silhouette(image, plate, sil, truth, sigma=1.0, min_contrast=c - 0.5)[core].all()
    assert not complete_silhouette(image, plate, sil, truth, sigma=1.0, min_contrast=c + 0.5)[core].any()


def test_completion_ignores_the_plate_noise():
    """Inside a model that covers only the plate, noise of sigma per channel adds nothing: the
    threshold is min_contrast (3) times the noise's expected norm over three channels."""
    image, plate, truth, _ = _scene(noise=4.0)
    sigma = background_noise_sigma(image, plate, truth)
    ring = _grow(truth, 12) & ~_grow(truth, 2)
    out = complete_silhouette(image, plate, np.zeros_like(truth), ring, sigma=sigma)
    assert out.sum() <= 0.001 * ring.sum()


def test_completion_refuses_bad_input():
    image, plate, sil, truth, _ = _lost_shoe()
    with pytest.raises(ValueError, match="complete_silhouette"):
        complete_silhouette(image, plate, sil, truth[:-1], sigma=1.0)
    with pytest.raises(ValueError, match="sigma"):
        complete_silhouette(image, plate, sil, truth, sigma=0.0)
    with pytest.raises(ValueError, match="erode_px"):
        complete_silhouette(image, plate, sil, truth, sigma=1.0, erode_px=-1)


def test_completion_equals_the_rule_on_the_whole_image():
    """The completion blurs only the candidates' bounding box: the result equals the module's
    rule evaluated with a whole-image blur, wherever the model lies (image borders included)."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        img = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
        plate = np.clip(img + rng.normal(0, 8, img.shape), 0, 255).astype(np.uint8)
        sil = rng.random((H, W)) < 0.3
        model = np.zeros((H, W), bool)
        y, x = rng.integers(0, 50), rng.integers(0, 70)
        model[y:y + rng.integers(1, 20), x:x + rng.integers(1, 30)] = True
        d = cv2.GaussianBlur(img.astype(np.float32) - plate.astype(np.float32), (0, 0), 0.5)
        rule = sil | (model & (np.einsum("hwc,hwc->hw", d, d) > 3 * (3 * 2.0) ** 2))
        assert np.array_equal(complete_silhouette(img, plate, sil, model, sigma=2.0), rule)
