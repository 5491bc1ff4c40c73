"""Denoising (mhhi.synth.denoise, OIDN through pyoidn) and its config and pipeline options.

The denoiser's job is checked against known answers: a smooth image plus Gaussian noise comes
back much closer to the clean image; a seeded low-sample render comes back closer to a
high-sample render of the same view than the raw render and than four times the samples.
Everything rendered is seeded (Mitsuba's same seed gives bit-identical images, OIDN the same
output for the same input), so the quality floors are deterministic."""
import sys

import numpy as np
import pytest

from mhhi.synth import denoise as D
from mhhi.synth.config import ConfigError, SynthConfig

needs_oidn = pytest.mark.skipif(not D.available(), reason="pyoidn (mhhi[denoise]) is not installed")


def _psnr(a, b):
    mse = np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2)
    return 10 * np.log10(255.0 ** 2 / mse)


# --------------------------------------------------------------------------- config


def test_config_options_and_their_defaults():
    c = SynthConfig()
    assert c.denoise is None and c.integrator is None and c.effective_integrator() == "path"
    d = c.to_dict()
    assert "denoise" not in d and "integrator" not in d  # configs saved before the keys existed
    assert SynthConfig(denoise=True).denoise == "high"
    assert SynthConfig(denoise=False).denoise is None
    assert SynthConfig(denoise="fast").to_dict()["denoise"] == "fast"
    assert SynthConfig(integrator="path").integrator is None  # the default, saved as absent
    c = SynthConfig(integrator="direct", denoise="balanced")
    assert SynthConfig.from_dict(c.to_dict()) == c


@pytest.mark.parametrize("key,value", [("denoise", "best"), ("denoise", 1), ("integrator", "bdpt"),
                                       ("integrator", 3)])
def test_bad_render_options_are_refused_naming_the_key(key, value):
    with pytest.raises(ConfigError, match=key):
        SynthConfig(**{key: value})


def test_without_pyoidn_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyoidn", None)  # import fails
    assert not D.available()
    with pytest.raises(D.DenoiserUnavailable, match=r"pip install 'mhhi\[denoise\]'"):
        D.denoise(np.zeros((4, 4, 3), np.float32))


def test_synthesize_refuses_denoise_without_the_denoiser_before_writing(monkeypatch, tmp_path):
    from mhhi.synth import pipeline

    monkeypatch.setattr(D, "available", lambda: False)
    out = tmp_path / "seq"
    with pytest.raises(ConfigError, match="pyoidn"):
        pipeline.synthesize(SynthConfig(preset="tiny", n_frames=1, denoise=True), out, progress=False)
    assert not out.exists()


# --------------------------------------------------------------------------- the denoiser


@needs_oidn
def test_input_checks():
    x = np.zeros((8, 8, 3), np.float32)
    with pytest.raises(ValueError, match="color must be"):
        D.denoise(np.zeros((8, 8), np.float32))
    with pytest.raises(ValueError, match="albedo must be"):
        D.denoise(x, np.zeros((8, 9, 3)))
    with pytest.raises(ValueError, match="needs an albedo"):
        D.denoise(x, None, x)
    with pytest.raises(ValueError, match="quality"):
        D.denoise(x, quality="best")


@needs_oidn
@pytest.mark.parametrize("quality", D.QUALITIES)
def test_noisy_smooth_image_comes_back_close_to_the_clean_one(quality):
    """A smooth image with a sharp edge, plus Gaussian noise (std 0.05 at a mean of ~0.3): the
    denoised image's error is a fraction of the noise, the edge stays where it was, and the same
    input gives the same output."""
    H, W = 96, 128
    y, x = np.mgrid[0:H, 0:W].astype(np.float32)
    clean = np.stack([0.2 + 0.2 * x / W, 0.3 + 0.1 * y / H, np.full_like(x, 0.25)], -1)
    clean[:, W // 2:] *= 2.0  # a vertical edge
    albedo = np.where(x[..., None] < W // 2, 0.4, 0.8).astype(np.float32) * np.ones(3, np.float32)
    noisy = clean + np.random.default_rng(0).normal(0, 0.05, clean.shape).astype(np.float32)
    out = D.denoise(noisy, albedo, quality=quality)
    assert out.shape == clean.shape and out.dtype == np.float32
    rms_in = np.sqrt(np.mean((noisy - clean) ** 2))
    rms_out = np.sqrt(np.mean((out - clean) ** 2))
    assert rms_out < 0.35 * rms_in
    step = out[:, W // 2].mean() - out[:, W // 2 - 1].mean()  # the edge: a jump of about 2x
    assert step > 0.8 * (clean[:, W // 2].mean() - clean[:, W // 2 - 1].mean())
    assert np.array_equal(out, D.denoise(noisy, albedo, quality=quality))


# --------------------------------------------------------------------------- renders


@pytest.fixture(scope="module")
def small_view():
    pytest.importorskip("mitsuba")
    from mhhi.app.demo import facing_pair
    from mhhi.rig import rig_preset
    from mhhi.synth import pipeline
    from mhhi.synth.render import Renderer

    actors = pipeline.generate_actors(SynthConfig(actor_faces=5000, texture_size=256))
    rig = rig_preset("small").subset(["cam00", "cam06"])
    r = Renderer(rig, actors)
    r.set_poses([a.skin(p) for a, p in zip(actors, facing_pair(*actors))])
    return r


@pytest.mark.slow
def test_views_render_the_same_colour_with_their_guides(small_view):
    r = small_view
    views = r.render_views(spp=2, seed=5)
    plain = r.render_colors_linear(spp=2, seed=5)
    for v, p in zip(views, plain):
        assert np.array_equal(v["color"], p)  # the AOV pass leaves the colour's samples alone
        assert v["albedo"].min() >= 0 and v["albedo"].max() <= 1
        n = np.linalg.norm(v["normal"], axis=-1)
        assert np.median(n) > 0.99  # unit normals (mean over the pixel's samples)
    assert np.allclose(views[0]["normal"][-1, 0], [0, 0, 1], atol=1e-3)  # the floor, bottom-left


@pytest.mark.slow
@needs_oidn
def test_denoised_4_spp_beats_16_spp_against_a_256_spp_render(small_view):
    """Seeded, so deterministic: PSNR of the 8-bit images against a 256-spp render of another
    seed; 4 spp denoised must beat the raw 4 spp by 6 dB and the raw 16 spp by 1 dB (generous
    floors: docs/performance.md has the margins)."""
    from mhhi.synth.render import _linear_to_srgb8

    r = small_view
    ref = np.stack(r.render_colors(spp=256, seed=900))
    raw4 = np.stack(r.render_colors(spp=4, seed=1))
    raw16 = np.stack(r.render_colors(spp=16, seed=2))
    den4 = np.stack([_linear_to_srgb8(x) for x in r.render_colors_linear(spp=4, seed=1, denoise="high")])
    p4, p16, pd = _psnr(raw4, ref), _psnr(raw16, ref), _psnr(den4, ref)
    assert pd > p4 + 6.0 and pd > p16 + 1.0, (p4, p16, pd)
    assert np.array_equal(den4, np.stack(r.render_colors(spp=4, seed=1, denoise="high")))


@pytest.mark.slow
@needs_oidn
def test_a_denoised_sequence_is_deterministic_and_validates(tmp_path):
    from mhhi.app.demo import wave_motion
    from mhhi.sequence import Sequence
    from mhhi.synth import pipeline

    cfg = SynthConfig(preset="tiny", n_frames=2, spp=2, seed=3, actor_faces=5000, texture_size=256,
                      interaction="wave", denoise="fast")
    actors = pipeline.generate_actors(cfg)
    poses = wave_motion(actors, 2)
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        pipeline.synthesize(cfg, out, poses=poses, workers=1, progress=False)
    sa, sb = Sequence.open(a), Sequence.open(b)
    assert "denoised with OIDN (fast)" in sa.meta.notes and sa.meta.generator.config["denoise"] == "fast"
    for f in range(2):
        for c in range(sa.n_cameras):
            assert np.array_equal(sa.image(c, f), sb.image(c, f))
    assert all(np.array_equal(sa.background(c), sb.background(c)) for c in range(sa.n_cameras))
