"""The camera model in the synthesizer (mhhi.synth.pipeline with mhhi.synth.sensor): each switch of
``camera_effects`` acts where its model says and nowhere else; sub-frame vertices interpolate
linearly; the realism levels' defaults; a sequence regenerates byte-identically from its meta.

Tiny sequences (4 cameras at 96x72, 5000-face actors, 3 frames of real poses)."""
import json

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from mhhi.app.demo import wave_motion  # noqa: E402
from mhhi.sequence import Sequence  # noqa: E402
from mhhi.synth import pipeline  # noqa: E402
from mhhi.synth.config import ConfigError, SynthConfig  # noqa: E402
from mhhi.synth.realism import STUDIO_CAMERA  # noqa: E402
from mhhi.synth.sensor import CameraEffects  # noqa: E402

CFG = dict(preset="tiny", n_frames=3, spp=4, seed=7, actor_faces=5000, texture_size=256, interaction="wave")


@pytest.fixture(scope="module")
def actors():
    return pipeline.generate_actors(SynthConfig(**CFG))


@pytest.fixture(scope="module")
def poses(actors):
    p = wave_motion(actors, CFG["n_frames"]).copy()
    p[:, 0, :3] += np.linspace(0.0, 0.3, CFG["n_frames"])[:, None] * [1.0, 0.0, 0.0]  # A walks 15 cm per frame
    return p


def _synth(tmp_path_factory, actors, poses, name, **over):
    out = tmp_path_factory.mktemp(name) / "seq"
    mp = pytest.MonkeyPatch()
    mp.setattr(pipeline, "generate_actors", lambda cfg: actors)
    try:
        pipeline.synthesize(SynthConfig(**{**CFG, **over}), out, poses=poses, workers=1, progress=False)
    finally:
        mp.undo()
    return Sequence.open(out)


@pytest.fixture(scope="module")
def plain(tmp_path_factory, actors, poses):
    return _synth(tmp_path_factory, actors, poses, "plain")


@pytest.fixture(scope="module")
def sharp32(tmp_path_factory, actors, poses):
    return _synth(tmp_path_factory, actors, poses, "sharp", spp=32, camera_effects={"exposure_ms": 0.0})


@pytest.fixture(scope="module")
def blurred(tmp_path_factory, actors, poses):
    return _synth(tmp_path_factory, actors, poses, "blur", spp=32, camera_effects={"exposure_ms": 20.0, "subframes": 4})


@pytest.fixture(scope="module")
def jittered(tmp_path_factory, actors, poses):
    return _synth(tmp_path_factory, actors, poses, "jitter", camera_effects={"sync_jitter_ms": 5.0})


@pytest.fixture(scope="module")
def sensor(tmp_path_factory, actors, poses):
    return _synth(tmp_path_factory, actors, poses, "sensor", camera_effects={"noise": True, "bayer": "RGGB"})


def test_vertices_between_frames_are_linear():
    frames = {g: [np.full((2, 3), 10.0 * g)] for g in range(3)}
    at = frames.__getitem__
    assert np.allclose(pipeline._vertices_at(at, 1, 0.25, 3)[0], 12.5)
    assert np.allclose(pipeline._vertices_at(at, 1, -0.5, 3)[0], 5.0)
    assert np.allclose(pipeline._vertices_at(at, 0, -0.5, 3)[0], -5.0)  # extrapolated at the start
    assert np.allclose(pipeline._vertices_at(at, 2, 0.5, 3)[0], 25.0)   # and at the end
    assert pipeline._vertices_at(at, 1, 0.0, 3) is frames[1]
    assert np.allclose(pipeline._vertices_at(at, 0, 0.7, 1)[0], 0.0)   # a one-frame clip stands still


def test_level_defaults_and_explicit_keys():
    assert SynthConfig(**CFG).effective_camera_effects() == CameraEffects()
    studio = SynthConfig(**{**CFG, "realism": "studio"})
    assert studio.effective_camera_effects() == CameraEffects.from_dict(STUDIO_CAMERA)
    assert studio.effective_calibration_error() == {"rms_px": 0.3}
    assert studio.effective_appearance() == {"outfit": "everyday", "same_colours": False}
    hard = SynthConfig(**{**CFG, "realism": "hard"})
    assert hard.effective_camera_effects().sync_jitter_ms == 2.0 and hard.effective_appearance()["same_colours"]
    # an explicit key replaces the level's value
    exact = SynthConfig(**{**CFG, "realism": "studio", "camera_effects": {}, "calibration_error": {"rms_px": 0}})
    assert exact.effective_camera_effects() == CameraEffects() and exact.effective_calibration_error() is None
    rig = exact.rig()
    assert exact.estimated_rig(rig) is rig
    # the config saves only what was given (the level names the rest)
    assert "camera_effects" not in SynthConfig(**CFG).to_dict()
    assert SynthConfig(**{**CFG, "camera_effects": {"noise": True, "bayer": None}}).to_dict()["camera_effects"] == {"noise": True}


def test_bad_camera_keys_name_the_key():
    with pytest.raises(ConfigError, match="camera_effects"):
        SynthConfig(**{**CFG, "camera_effects": {"bayer": "RGBG"}})
    with pytest.raises(ConfigError, match="camera_effects"):
        SynthConfig(**{**CFG, "camera_effects": {"shutter": 3}})
    with pytest.raises(ConfigError, match="jpeg_quality"):
        SynthConfig(**{**CFG, "jpeg_quality": 90})  # png images
    with pytest.raises(ConfigError, match="jpeg_quality"):
        SynthConfig(**{**CFG, "image_ext": "jpg", "jpeg_quality": 0})
    with pytest.raises(ConfigError, match="studio"):
        SynthConfig(**{**CFG, "studio": {"lights": "neon"}})
    with pytest.raises(ConfigError, match="appearance"):
        SynthConfig(**{**CFG, "appearance": {"outfit": "formal"}})


def _moving_edges(seq, c, f):
    """Pixels on actor A's silhouette boundary (where blur acts)."""
    import cv2

    a = (seq.gt.person_labels(c, f) == 1).astype(np.uint8)
    k = np.ones((5, 5), np.uint8)
    return (cv2.dilate(a, k) > 0) & (cv2.erode(a, k) == 0)


@pytest.mark.slow
def test_motion_blur_changes_only_where_things_move(sharp32, blurred):
    """The blurred image differs from the sharp one around the moving actor's outline, the labels
    (rendered at the frame's time) and ground truth do not change, and the static background
    agrees up to path-tracing noise (32 spp, compared after a 3x3 box filter)."""
    import cv2

    plain = sharp32
    diffs_edge, diffs_far = [], []
    for c in range(plain.n_cameras):
        for f in range(plain.n_frames):
            assert np.array_equal(plain.gt.person_labels(c, f), blurred.gt.person_labels(c, f))
            a = cv2.blur(plain.image(c, f).astype(np.float32), (3, 3))
            b = cv2.blur(blurred.image(c, f).astype(np.float32), (3, 3))
            d = np.abs(a - b).mean(axis=2)
            edge = _moving_edges(plain, c, f)
            far = (plain.gt.person_labels(c, f) == 0) & (blurred.gt.person_labels(c, f) == 0)
            far &= cv2.dilate((plain.gt.person_labels(c, f) > 0).astype(np.uint8), np.ones((15, 15), np.uint8)) == 0
            if edge.any():
                diffs_edge.append(d[edge].mean())
            diffs_far.append(d[far].mean())
    assert np.mean(diffs_edge) > 3 * np.mean(diffs_far)
    np.testing.assert_array_equal(plain.gt.frame(1).poses, blurred.gt.frame(1).poses)


@pytest.mark.slow
def test_sync_jitter_moves_each_cameras_labels_by_its_offset(plain, jittered):
    """Each camera sees the walking actor at its own time: its labels are those of the
    interpolated position, so they differ from the synchronised ones by a shift that grows with
    the offset; the ground-truth poses stay those of the frame's time."""
    from mhhi.synth.sensor import camera_draws

    eff = CameraEffects(sync_jitter_ms=5.0)
    offsets = [camera_draws(eff, CFG["seed"], c)["sync_offset_ms"] for c in range(plain.n_cameras)]
    assert all(o != 0 for o in offsets)
    changed = [np.mean(plain.gt.person_labels(c, 1) != jittered.gt.person_labels(c, 1)) for c in range(plain.n_cameras)]
    big, small = int(np.argmax(np.abs(offsets))), int(np.argmin(np.abs(offsets)))
    assert changed[big] > 0 and changed[big] >= changed[small]
    np.testing.assert_array_equal(plain.gt.frame(1).poses, jittered.gt.frame(1).poses)


@pytest.mark.slow
def test_sensor_noise_is_in_the_images_not_the_labels(plain, sensor):
    for c in range(plain.n_cameras):
        assert np.array_equal(plain.gt.part_labels(c, 0), sensor.gt.part_labels(c, 0))
    a, b = plain.image(0, 0).astype(float), sensor.image(0, 0).astype(float)
    bg = plain.gt.person_labels(0, 0) == 0
    # the difference on the static background: shot and read noise of the model, not a shift
    d = (b - a)[bg]
    assert 0.5 < d.std() < 20 and abs(d.mean()) < 3
    # the plate averages PLATE_FRAMES empty frames: less noisy than a frame
    p = sensor.background(0).astype(float)[bg] - b[bg]
    assert np.std(sensor.background(0).astype(float) - plain.background(0).astype(float)) < d.std()
    assert p.std() > 0


@pytest.mark.slow
def test_a_camera_model_sequence_regenerates_from_its_meta(tmp_path, actors, poses):
    """Every effect on, JPEG images: a second run from the saved config gives identical files."""
    over = dict(camera_effects={"noise": True, "bayer": "GRBG", "white_balance_sigma": 0.05, "exposure_sigma": 0.1,
                                "vignetting": 0.4, "exposure_ms": 10.0, "subframes": 2, "sync_jitter_ms": 2.0},
                image_ext="jpg", jpeg_quality=80, interaction="walk-around")
    cfg = SynthConfig(**{k: v for k, v in {**CFG, **over}.items()})
    a = pipeline.synthesize(cfg, tmp_path / "a", workers=1, progress=False)
    again = SynthConfig.load(a / "meta.json")
    assert again == cfg
    b = pipeline.synthesize(again, tmp_path / "b", workers=1, progress=False)
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file() and p.name != "meta.json")
    assert files and any(str(p).endswith(".jpg") for p in files)
    for p in files:
        assert (a / p).read_bytes() == (b / p).read_bytes(), p
    meta = json.loads((a / "meta.json").read_text())
    assert meta["generator"]["config"]["camera_effects"]["bayer"] == "GRBG"
    assert meta["image_ext"] == "jpg"
