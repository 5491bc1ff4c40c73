"""The renderer's options (mhhi.synth.render): the integrator choice and the views with the
denoiser's guides.

``direct`` light only must miss exactly the indirect light: per pixel the path tracer's image
(direct + one bounce, all contributions non-negative) is brighter on average, by the floor's and
backdrop's bounce, and the two agree where only direct light matters in expectation (the mean of
the whole image differs by more than the noise)."""
import numpy as np
import pytest

pytest.importorskip("mitsuba")

from mhhi.synth import render  # noqa: E402


def test_integrator_dicts():
    assert render._integrator_dict("path", 3) == {"type": "path", "max_depth": 3}
    assert render._integrator_dict("direct", 3) == {"type": "direct"}
    assert render.studio_scene_dict(integrator="direct")["integrator"] == {"type": "direct"}
    assert render.studio_scene_dict()["integrator"] == {"type": "path", "max_depth": 3}
    with pytest.raises(ValueError, match="integrator must be one of"):
        render.studio_scene_dict(integrator="bdpt")


@pytest.fixture(scope="module")
def empty_studio():
    """The studio without actors seen by the tiny rig's first camera (an actor far below the floor)."""
    from mhhi.rig import rig_preset
    from mhhi.synth import pipeline

    actors = pipeline.generate_actors(pipeline.SynthConfig(actor_faces=5000, texture_size=256))
    rig = rig_preset("tiny").subset(["cam00"])
    out = {}
    for integ in ("path", "direct"):
        r = render.Renderer(rig, actors, studio={"integrator": integ})
        r.set_poses([a.vertices + np.array([0.0, 0.0, -50.0]) for a in actors])
        out[integ] = r.render_colors_linear(spp=256, seed=3)[0].astype(np.float64)
    return out


@pytest.mark.slow
def test_direct_light_lacks_only_the_bounce(empty_studio):
    p, d = empty_studio["path"], empty_studio["direct"]
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(d))
    # the path tracer adds the floor's and backdrop's bounce: clearly brighter on average
    assert p.mean() > 1.1 * d.mean()
    # and nowhere darker than the direct image beyond the noise of 256 samples
    blur = lambda x: x.reshape(9, 8, 12, 8, 3).mean(axis=(1, 3))  # noqa: E731 (8x8 px blocks of 72x96)
    assert np.all(blur(p) > blur(d) - 0.02)
