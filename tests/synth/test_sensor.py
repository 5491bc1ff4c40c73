"""Tests of the camera sensor and optics model (mhhi.synth.sensor), each against its model."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mhhi.camera import Camera
from mhhi.synth.sensor import (
    BAYER_PATTERNS,
    CameraEffects,
    apply_camera,
    average_exposure,
    bayer_channels,
    camera_draws,
    develop,
    expose_raw,
    exposure_times,
    linear_to_srgb8,
    spp_split,
    vignetting_gain,
)

TOP12 = 4095.0  # 2^12 - 1


def srgb8_reference(x: np.ndarray) -> np.ndarray:
    """The plain encoding, written out again (as synth/render.py does it, in x's precision)."""
    x = np.clip(x, 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


def make_camera(width: int = 64, height: int = 48, f: float = 60.0) -> Camera:
    K = np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])
    return Camera("c0", K, np.zeros(5), np.eye(3), np.array([0.0, 0.0, 3.0]), width, height)


# --------------------------------------------------------------------------- CameraEffects


def test_defaults_are_off():
    e = CameraEffects()
    assert not e.enabled and not e.blurred and not e.sensor


@pytest.mark.parametrize("kw", [
    {"noise": True}, {"bayer": "GRBG"}, {"white_balance_sigma": 0.02}, {"exposure_sigma": 0.1},
    {"vignetting": 0.3}, {"exposure_ms": 5.0}, {"sync_jitter_ms": 1.0},
])
def test_each_effect_enables(kw):
    e = CameraEffects(**kw)
    assert e.enabled
    assert e.blurred == ("exposure_ms" in kw)


def test_parameters_alone_are_not_effects():
    assert not CameraEffects(full_well_e=5000, read_noise_e=3, adc_bits=10, subframes=8, seed=3).enabled


@pytest.mark.parametrize("field,value", [
    ("noise", 1), ("full_well_e", 0.0), ("full_well_e", -1.0), ("full_well_e", math.inf),
    ("read_noise_e", -0.1), ("read_noise_e", math.nan), ("adc_bits", 0), ("adc_bits", 17), ("adc_bits", 12.0),
    ("adc_bits", True), ("bayer", "RGBG"), ("bayer", "rggb"), ("white_balance_sigma", -0.01),
    ("exposure_sigma", math.inf), ("vignetting", 1.01), ("vignetting", -0.1), ("exposure_ms", -1.0),
    ("subframes", 0), ("subframes", 2.5), ("sync_jitter_ms", -2.0), ("seed", -1), ("seed", 1.5),
    ("full_well_e", "10000"),
])
def test_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        CameraEffects(**{field: value})


def test_dict_round_trip_json():
    e = CameraEffects(noise=True, full_well_e=8000, read_noise_e=np.float32(7.5), adc_bits=np.int64(10),
                      bayer="BGGR", white_balance_sigma=0.03, exposure_sigma=0.05, vignetting=0.4,
                      exposure_ms=8, subframes=6, sync_jitter_ms=0.5, seed=11)
    d = e.to_dict()
    assert set(d) == {"noise", "full_well_e", "read_noise_e", "adc_bits", "bayer", "white_balance_sigma",
                      "exposure_sigma", "vignetting", "exposure_ms", "subframes", "sync_jitter_ms", "seed"}
    back = CameraEffects.from_dict(json.loads(json.dumps(d)))
    assert back == e and back.to_dict() == d
    assert type(d["full_well_e"]) is float and type(d["adc_bits"]) is int
    assert CameraEffects.from_dict({}) == CameraEffects()
    assert CameraEffects.from_dict({"noise": True}) == CameraEffects(noise=True)


def test_from_dict_unknown_key_lists_valid():
    with pytest.raises(ValueError, match="valid:.*full_well_e"):
        CameraEffects.from_dict({"nosie": True})


# --------------------------------------------------------------------------- camera_draws


def test_draws_off_are_neutral():
    d = camera_draws(CameraEffects(noise=True, bayer="RGGB"), 5, 3)
    assert d["exposure"] == 1.0 and d["sync_offset_ms"] == 0.0
    assert np.array_equal(d["wb_error"], [1.0, 1.0, 1.0])


def test_draws_statistics_and_seeding():
    e = CameraEffects(white_balance_sigma=0.04, exposure_sigma=0.2, sync_jitter_ms=1.5)
    draws = [camera_draws(e, 123, c) for c in range(3000)]
    log_g = np.log([d["exposure"] for d in draws])
    wb = np.array([d["wb_error"] for d in draws])
    sync = np.array([d["sync_offset_ms"] for d in draws])
    # std of a sample std from n = 3000 normals is sigma / sqrt(2n) ~ 1.3 %: allow 5 %
    assert abs(log_g.std() / 0.2 - 1) < 0.05 and abs(log_g.mean()) < 0.02
    assert np.all(wb[:, 1] == 1.0)
    for ch in (0, 2):
        assert abs((wb[:, ch] - 1).std() / 0.04 - 1) < 0.05
    assert abs(sync.std() / 1.5 - 1) < 0.05
    # R and B errors independent
    assert abs(np.corrcoef(wb[:, 0], wb[:, 2])[0, 1]) < 0.06
    # seeded: same seed -> same, other seed / camera -> different; effects.seed overrides
    assert camera_draws(e, 123, 7)["exposure"] == draws[7]["exposure"]
    assert camera_draws(e, 124, 7)["exposure"] != draws[7]["exposure"]
    fixed = CameraEffects(exposure_sigma=0.2, seed=99)
    assert camera_draws(fixed, 1, 0)["exposure"] == camera_draws(fixed, 2, 0)["exposure"]
    assert camera_draws(fixed, None, 0)["exposure"] == camera_draws(e, 99, 0)["exposure"]
    # the documented stream
    z = np.random.default_rng(np.random.SeedSequence([123, 7001, 7])).standard_normal(4)
    assert draws[7]["exposure"] == math.exp(0.2 * z[0])
    assert draws[7]["sync_offset_ms"] == 1.5 * z[3]


def test_draws_need_a_seed():
    with pytest.raises(ValueError, match="seed"):
        camera_draws(CameraEffects(exposure_sigma=0.1), None, 0)


# --------------------------------------------------------------------------- vignetting


def test_vignetting_centre_and_corner():
    # principal point (640, 480), f = 1000: the corner pixel (0, 0) is 800 px off axis,
    # tan theta = 0.8, cos^2 theta = 1 / 1.64, cos^4 = 1 / 2.6896
    K = np.array([[1000.0, 0.0, 640.0], [0.0, 1000.0, 480.0], [0.0, 0.0, 1.0]])
    s = 0.5
    V = vignetting_gain(K, 1296, 972, s)
    assert V.shape == (972, 1296) and V.dtype == np.float32
    assert V[480, 640] == 1.0
    expected = 1 - s * (1 - 1 / 2.6896)  # 0.68590125...
    assert V[0, 0] == pytest.approx(expected, abs=1e-6)
    # the mirror pixel (1280, 960) is 800 px off axis too; (640, 0) is 480 px: tan 0.48
    assert V[960, 1280] == pytest.approx(expected, abs=1e-6)
    assert V[0, 640] == pytest.approx(1 - s * (1 - 1 / (1 + 0.48 ** 2) ** 2), abs=1e-6)
    assert V.max() == 1.0 and V.min() > 1 - s
    # anisotropic focal lengths: ray of pixel (u, v) is ((u - cx) / fx, (v - cy) / fy)
    K2 = np.array([[800.0, 0.0, 10.0], [0.0, 400.0, 5.0], [0.0, 0.0, 1.0]])
    V2 = vignetting_gain(K2, 20, 10, 1.0)
    tan2 = (0 - 10) ** 2 / 800 ** 2 + (0 - 5) ** 2 / 400 ** 2
    assert V2[0, 0] == pytest.approx(1 / (1 + tan2) ** 2, abs=1e-7)


def test_vignetting_zero_strength_and_validation():
    K = make_camera().K
    assert np.all(vignetting_gain(K, 64, 48, 0.0) == 1.0)
    with pytest.raises(ValueError, match="strength"):
        vignetting_gain(K, 64, 48, 1.5)
    with pytest.raises(ValueError, match="K"):
        vignetting_gain(np.eye(2), 64, 48, 0.5)


# --------------------------------------------------------------------------- exposure times


def test_exposure_times_blurred():
    e = CameraEffects(exposure_ms=12.0, subframes=5)
    fps = 44.0
    tau = exposure_times(e, fps, sync_offset_ms=3.0)
    ex, o = 12.0 * fps / 1000, 3.0 * fps / 1000
    assert tau.shape == (5,)
    assert tau.mean() == pytest.approx(o, abs=1e-12)
    assert tau.max() - tau.min() == pytest.approx(ex * 4 / 5, abs=1e-12)
    assert np.allclose(np.diff(tau), ex / 5)
    assert np.allclose(tau, o + ex * (np.arange(5) + 0.5) / 5 - ex / 2)


def test_exposure_times_not_blurred():
    e = CameraEffects(subframes=7)
    assert np.array_equal(exposure_times(e, 50.0), [0.0])
    assert exposure_times(e, 50.0, sync_offset_ms=4.0) == pytest.approx([0.2])
    with pytest.raises(ValueError, match="fps"):
        exposure_times(e, 0.0)


@pytest.mark.parametrize("spp,K", [(16, 4), (17, 4), (19, 4), (4, 4), (64, 7), (1, 1)])
def test_spp_split_sums(spp, K):
    parts = spp_split(spp, K)
    assert len(parts) == K and sum(parts) == spp and min(parts) >= 1 and max(parts) - min(parts) <= 1


def test_spp_split_small_budget():
    assert spp_split(2, 4) == [1, 1, 1, 1]
    with pytest.raises(ValueError, match="spp"):
        spp_split(0, 4)


# --------------------------------------------------------------------------- motion blur


def edge_render(x0: float, v: float, width: int = 24, height: int = 3):
    """render_at(tau): vertical step edge at x = x0 + v tau (pixels), 1 right of it, area-sampled
    (pixel u covers [u - 1/2, u + 1/2])."""
    u = np.arange(width, dtype=np.float64)

    def render_at(tau: float) -> np.ndarray:
        row = np.clip(u + 0.5 - (x0 + v * tau), 0.0, 1.0)
        return np.repeat(np.broadcast_to(row, (height, width))[..., None], 3, axis=2).astype(np.float32)

    return render_at


def test_motion_blur_staircase():
    # fps 50, 10 ms shutter -> e = 0.5 frame; K = 4: tau = (-3, -1, 1, 3) / 16;
    # v = 8 px/frame -> edges at 10 + (-1.5, -0.5, 0.5, 1.5) = 8.5, 9.5, 10.5, 11.5 (pixel
    # borders), so sub-frame k is 1 from pixel 9 + k on: the mean is a 4-step staircase
    e = CameraEffects(exposure_ms=10.0, subframes=4)
    tau = exposure_times(e, 50.0)
    assert np.array_equal(tau, np.array([-3, -1, 1, 3]) / 16)
    out = average_exposure(edge_render(10.0, 8.0), tau)
    expected = np.zeros(24)
    expected[9:] = [0.25, 0.5, 0.75] + [1.0] * 12
    assert out.shape == (3, 24, 3) and out.dtype == np.float32
    assert np.array_equal(out[1, :, 0], expected.astype(np.float32))
    assert np.array_equal(out[..., 0], out[..., 2])


def test_motion_blur_approaches_linear_ramp():
    # ramp of width w = v e = 4 px centred at x0: the exact box-filtered (pixel area * shutter)
    # edge is f(u) = [g(d + w/2) - g(d - w/2)] / w, d = u + 1/2 - x0, g(z) = int clip(t, 0, 1) dt
    x0, v, fps, T = 10.3, 8.0, 50.0, 10.0
    w = v * T * fps / 1000
    K = 256
    out = average_exposure(edge_render(x0, v), exposure_times(CameraEffects(exposure_ms=T, subframes=K), fps))
    u = np.arange(24.0)

    def g(z):
        return np.where(z < 0, 0.0, np.where(z <= 1, z * z / 2, z - 0.5))

    d = u + 0.5 - x0
    exact = (g(d + w / 2) - g(d - w / 2)) / w
    assert np.abs(out[0, :, 1] - exact).max() < 1.0 / K
    # pixels whose whole area lies on the ramp (or off it) see the linear ramp itself
    ramp = np.clip((u - x0) / w + 0.5, 0.0, 1.0)
    inside = (np.abs(u - x0) <= w / 2 - 0.5) | (np.abs(u - x0) >= w / 2 + 0.5)
    assert inside.sum() >= 20
    assert np.abs(out[0, inside, 1] - ramp[inside]).max() < 1.0 / K
    # and K = 1 (no blur) is the sharp edge
    sharp = average_exposure(edge_render(x0, v), exposure_times(CameraEffects(), fps))
    assert np.array_equal(sharp, edge_render(x0, v)(0.0))


def test_average_exposure_validation():
    with pytest.raises(ValueError, match="times"):
        average_exposure(edge_render(1.0, 1.0), [])


# --------------------------------------------------------------------------- noise and ADC


def test_noise_variance_matches_shot_plus_read():
    e = CameraEffects(noise=True, full_well_e=10000.0, read_noise_e=10.0, adc_bits=12)
    rng = np.random.default_rng(0)
    levels = np.array([0.02, 0.05, 0.15, 0.4, 0.8])
    n_e, var_e = [], []
    step_e = e.full_well_e / TOP12  # electrons per DN
    for lv in levels:
        flat = np.full((200, 200, 3), lv, np.float32)
        dn = expose_raw(flat, e, rng).astype(np.float64)
        electrons = dn * step_e
        n_e.append(lv * e.full_well_e)
        var_e.append(electrons.var())
        # the mean is unbiased (rounding is symmetric)
        assert electrons.mean() == pytest.approx(lv * e.full_well_e, rel=3e-3)
    n_e, var_e = np.array(n_e), np.array(var_e)
    model = n_e + e.read_noise_e ** 2 + step_e ** 2 / 12  # shot + read + ADC rounding
    # 120000 samples per level: std of a sample variance ~ 0.4 %
    assert np.all(np.abs(var_e / model - 1) < 0.03)
    slope, intercept = np.polyfit(n_e, var_e, 1)
    assert slope == pytest.approx(1.0, abs=0.03)
    assert intercept == pytest.approx(e.read_noise_e ** 2, rel=0.15)


def test_noise_off_is_adc_of_the_mean():
    e = CameraEffects(adc_bits=10)
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.2, 1.3, (17, 23, 3)).astype(np.float32)
    dn = expose_raw(x, e, None)
    expected = np.clip(np.round(np.maximum(x.astype(np.float64), 0) * 1023), 0, 1023)
    assert dn.dtype == np.float32 and np.array_equal(dn, expected)
    # gain and vignette multiply before the ADC
    V = rng.uniform(0.5, 1.0, (17, 23))
    dn2 = expose_raw(x, e, None, gain=0.7, vignette=V)
    expected2 = np.clip(np.round(np.maximum(0.7 * V[..., None] * x.astype(np.float64), 0) * 1023), 0, 1023)
    assert np.array_equal(dn2, expected2)
    with pytest.raises(ValueError, match="rng"):
        expose_raw(x, CameraEffects(noise=True), None)


def test_exposure_gain_scales_the_mean():
    e = CameraEffects(noise=True)
    flat = np.full((100, 100, 3), 0.2, np.float32)
    m1 = expose_raw(flat, e, np.random.default_rng(2)).mean()
    m2 = expose_raw(flat, e, np.random.default_rng(3), gain=1.8).mean()
    assert m1 == pytest.approx(0.2 * TOP12, rel=2e-3)
    assert m2 / m1 == pytest.approx(1.8, rel=3e-3)


def test_exposure_gain_in_the_chain():
    cam = make_camera()
    lin = np.random.default_rng(4).uniform(0, 0.5, (48, 64, 3)).astype(np.float32)
    e = CameraEffects(exposure_sigma=0.3)
    g = camera_draws(e, 8, 2)["exposure"]
    assert g != 1.0
    out = apply_camera(lin, cam, e, seed=8, cam_index=2, frame=0)
    assert np.array_equal(out, srgb8_reference((g * lin.astype(np.float64)).astype(np.float32)))


# --------------------------------------------------------------------------- Bayer


@pytest.mark.parametrize("pattern", BAYER_PATTERNS)
def test_mosaic_keeps_the_right_channel(pattern):
    e = CameraEffects(bayer=pattern)
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, (9, 12, 3)).astype(np.float32)
    raw = expose_raw(x, e, None)
    assert raw.shape == (9, 12)
    full = expose_raw(x, CameraEffects(), None)  # the same ADC, all channels
    index = {"R": 0, "G": 1, "B": 2}
    for dy in range(2):
        for dx in range(2):
            c = index[pattern[2 * dy + dx]]
            assert np.array_equal(raw[dy::2, dx::2], full[dy::2, dx::2, c]), (pattern, dy, dx)
    assert np.array_equal(bayer_channels(pattern, 2, 2).ravel(), [index[p] for p in pattern])


@pytest.mark.parametrize("pattern", BAYER_PATTERNS)
@pytest.mark.parametrize("shape", [(12, 16), (11, 13)])
def test_demosaic_constant_colour(pattern, shape):
    e = CameraEffects(bayer=pattern)
    colour = np.array([0.2, 0.5, 0.9], np.float32)
    x = np.broadcast_to(colour, shape + (3,))
    rgb = develop(expose_raw(x, e, None), e, wb_gains=(1.0, 1.0, 1.0))
    assert rgb.shape == shape + (3,) and rgb.dtype == np.float32
    expected = np.round(colour.astype(np.float64) * TOP12) / TOP12  # the ADC levels of the colour
    assert np.abs(rgb[2:-2, 2:-2] - expected).max() < 1e-6


def test_develop_without_bayer():
    e = CameraEffects(adc_bits=8)
    raw = np.array([[[0, 51, 255], [255, 255, 100]]], np.float32)
    y = develop(raw, e, wb_gains=(2.0, 1.0, 0.5))
    assert np.allclose(y, [[[0, 0.2, 0.5], [1.0, 1.0, 100 / 255 * 0.5]]], atol=1e-7)
    with pytest.raises(ValueError, match="wb_gains"):
        develop(raw, e, wb_gains=(1.0, 1.0))
    with pytest.raises(ValueError, match="raw_dn"):
        develop(raw[..., 0], e, wb_gains=(1, 1, 1))


# --------------------------------------------------------------------------- the chain


def test_all_off_is_plain_srgb():
    cam = make_camera()
    rng = np.random.default_rng(6)
    lin32 = rng.uniform(-0.1, 1.2, (48, 64, 3)).astype(np.float32)
    lin32[0, :8] = np.linspace(0, 0.004, 8 * 3).reshape(8, 3)  # the linear toe
    # float32 values whose encoding in float32 (as the renderer's encoder computes it) differs
    # by one level from the encoding in float64: the result must follow the float32 one
    hazard = np.array([0.45359331369400024, 0.9429904818534851, 0.3838728368282318, 0.613845705986023], np.float32)
    assert np.all(srgb8_reference(hazard) != srgb8_reference(hazard.astype(np.float64)))
    lin32[1, :4, 0] = hazard
    out = apply_camera(lin32, cam, CameraEffects(), seed=0, cam_index=0, frame=0)
    assert out.dtype == np.uint8 and out.shape == (48, 64, 3)
    assert np.array_equal(out, srgb8_reference(lin32))
    lin64 = lin32.astype(np.float64) * 0.93
    assert np.array_equal(apply_camera(lin64, cam, CameraEffects(), seed=0, cam_index=3, frame=9),
                          srgb8_reference(lin64))
    assert np.array_equal(linear_to_srgb8(lin32), srgb8_reference(lin32))


def test_noise_seeding():
    cam = make_camera()
    lin = np.full((48, 64, 3), 0.3, np.float32)
    e = CameraEffects(noise=True, bayer="RGGB", exposure_sigma=0.1, white_balance_sigma=0.02, vignetting=0.3)
    a = apply_camera(lin, cam, e, seed=5, cam_index=1, frame=3)
    b = apply_camera(lin, cam, e, seed=5, cam_index=1, frame=3)
    assert np.array_equal(a, b)
    c = apply_camera(lin, cam, e, seed=5, cam_index=1, frame=4)
    assert not np.array_equal(a, c)
    # a new frame redraws the noise but not the camera's exposure / white balance
    assert abs(a.astype(float).mean() - c.astype(float).mean()) < 0.5
    assert not np.array_equal(a, apply_camera(lin, cam, e, seed=6, cam_index=1, frame=3))
    fixed = CameraEffects(noise=True, seed=42)
    assert np.array_equal(apply_camera(lin, cam, fixed, seed=1, cam_index=0, frame=0),
                          apply_camera(lin, cam, fixed, seed=2, cam_index=0, frame=0))


@pytest.mark.parametrize("bayer", [None, "GBRG"])
def test_white_balance_grey_under_coloured_light(bayer):
    cam = make_camera()
    illum = np.array([1.0, 0.78, 0.52])  # a warm (about 3200 K) light, linear RGB
    lin = np.broadcast_to(0.45 * illum, (48, 64, 3)).astype(np.float32)  # a grey patch under it
    e = CameraEffects(bayer=bayer)
    out = apply_camera(lin, cam, e, seed=0, cam_index=0, frame=0, illuminant_rgb=illum).astype(int)
    inner = out[2:-2, 2:-2]
    assert np.ptp(inner, axis=-1).max() <= 1
    # grey at the illuminant's green level: 0.45 * 0.78
    assert abs(inner[..., 1].mean() - srgb8_reference(np.array(0.45 * 0.78))) <= 1
    # without white balance the patch stays coloured
    raw_look = apply_camera(lin, cam, e, seed=0, cam_index=0, frame=0).astype(int)
    assert raw_look[10, 10, 0] - raw_look[10, 10, 2] > 40


def test_white_balance_error_tints():
    cam = make_camera()
    lin = np.full((48, 64, 3), 0.3, np.float32)
    e = CameraEffects(white_balance_sigma=0.05)
    d = camera_draws(e, 3, 0)
    out = apply_camera(lin, cam, e, seed=3, cam_index=0, frame=0)
    expected = srgb8_reference((0.3 * d["wb_error"]).astype(np.float32))
    assert np.array_equal(out, np.broadcast_to(expected, (48, 64, 3)))


def test_vignetting_in_the_chain():
    cam = make_camera()
    lin = np.full((48, 64, 3), 0.6, np.float32)
    e = CameraEffects(vignetting=1.0)
    out = apply_camera(lin, cam, e, seed=0, cam_index=0, frame=0)
    V = vignetting_gain(cam.K, 64, 48, 1.0).astype(np.float64)
    assert np.array_equal(out, srgb8_reference((0.6 * V[..., None] * np.ones(3)).astype(np.float32)))
    assert out[0, 0, 0] < out[24, 32, 0]


def test_apply_camera_validation():
    cam = make_camera()
    lin = np.zeros((48, 64, 3), np.float32)
    with pytest.raises(ValueError, match="linear"):
        apply_camera(lin[:10], cam, CameraEffects(), seed=0, cam_index=0, frame=0)
    with pytest.raises(ValueError, match="illuminant_rgb"):
        apply_camera(lin, cam, CameraEffects(), seed=0, cam_index=0, frame=0, illuminant_rgb=(1, 0, 1))
    with pytest.raises(ValueError, match="seed"):
        apply_camera(lin, cam, CameraEffects(), seed=None, cam_index=0, frame=0)
    with pytest.raises(ValueError, match="frame"):
        apply_camera(lin, cam, CameraEffects(), seed=0, cam_index=0, frame=-1)
