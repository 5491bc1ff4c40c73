"""mhhi.synth.pipeline: a tiny synthetic sequence end to end — validation, determinism, resume,
background subtraction against the exact silhouette, marker visibility, sensor and marker noise.

Actors are small (5000 faces, 256 px atlas); the motion is an explicit array of real poses
(mhhi.app.demo.wave_motion), so these tests do not depend on mhhi.synth.interactions.
"""
import numpy as np
import pytest

pytest.importorskip("mitsuba")

from mhhi.sequence import Sequence, SequenceError  # noqa: E402
from mhhi.sequence_validate import validate_sequence  # noqa: E402
from mhhi.sequence_writer import SequenceWriter  # noqa: E402
from mhhi.synth import pipeline  # noqa: E402
from mhhi.app.demo import wave_motion  # noqa: E402
from mhhi.synth.pipeline import SynthConfig, synthesize  # noqa: E402

CFG = dict(preset="tiny", n_frames=3, spp=4, seed=7, actor_faces=5000, texture_size=256, interaction="wave")


@pytest.fixture(scope="module")
def actors():
    return pipeline.generate_actors(SynthConfig(**CFG))


@pytest.fixture
def cached_actors(monkeypatch, actors):
    """Skip regenerating the (deterministic, tested elsewhere) actors in every run."""
    monkeypatch.setattr(pipeline, "generate_actors", lambda cfg: actors)


@pytest.fixture(scope="module")
def poses(actors):
    return wave_motion(actors, CFG["n_frames"])


@pytest.fixture(scope="module")
def clean(tmp_path_factory, poses):
    out = tmp_path_factory.mktemp("clean") / "seq"
    timings = {}
    synthesize(SynthConfig(**CFG), out, poses=poses, penetration_mm=np.zeros(3), workers=1, progress=False, timings=timings)
    assert timings["frames_rendered"] == 3 and timings["color_renders"] == 3 * 4
    return out


def _all_arrays(path):
    seq = Sequence.open(path)
    d = {}
    for f in range(seq.n_frames):
        for c in range(seq.n_cameras):
            d[f, c, "image"] = seq.image(c, f)
            d[f, c, "sil"] = seq.silhouette(c, f)
            d[f, c, "person"] = seq.gt.person_labels(c, f)
            d[f, c, "part"] = seq.gt.part_labels(c, f)
            d[f, c, "depth"] = seq.gt.depth_mm(c, f)
        for k, v in seq.gt.frame(f).to_dict().items():
            d[f, k] = v
    for c in range(seq.n_cameras):
        d["bg", c] = seq.background(c)
    return d


def _assert_same(a, b):
    """Everything bit-identical: images, plates, silhouettes, labels, depth and gt frames
    (the studio has a single area light so Mitsuba's emitter order, which varies between
    scene loads, cannot change the sampling; see mhhi.synth.render.studio_scene_dict)."""
    da, db = _all_arrays(a), _all_arrays(b)
    assert da.keys() == db.keys()
    for k in da:
        assert np.array_equal(da[k], db[k], equal_nan=da[k].dtype.kind == "f"), k


@pytest.mark.slow
def test_sequence_validates_and_saves_its_config(clean):
    rep = validate_sequence(clean, deep=True)
    assert rep.ok, rep.format()
    seq = Sequence.open(clean)
    assert seq.n_cameras == 4 and seq.n_frames == 3 and seq.fps == 44 and seq.actor_names == ("A", "B")
    gen = seq.meta.generator
    assert gen.seed == 7 and gen.config["spp"] == 4 and gen.config["motion"]["source"] == "given"
    fr = seq.gt.frame(1)
    assert fr.poses.shape == (2, 39) and fr.joints.shape == (2, 17, 3) and fr.markers.shape == (2, 38, 3)
    assert fr.marker_visible.shape == (4, 2, 38) and float(fr["penetration_mm"]) == 0.0
    person = seq.gt.person_labels(0, 0)
    assert set(np.unique(person)) == {0, 1, 2}
    assert np.array_equal(seq.gt.silhouette(0, 0), person > 0)
    assert seq.background(0).shape == (72, 96, 3)


@pytest.mark.slow
def test_same_config_gives_identical_sequence(clean, tmp_path, poses, cached_actors):
    synthesize(SynthConfig(**CFG), tmp_path / "again", poses=poses, penetration_mm=np.zeros(3), workers=1, progress=False)
    _assert_same(clean, tmp_path / "again")


@pytest.mark.slow
def test_other_seed_changes_images_not_labels(clean, tmp_path, poses, cached_actors):
    synthesize(SynthConfig(**{**CFG, "seed": 8}), tmp_path / "s8", poses=poses, penetration_mm=np.zeros(3), workers=1, progress=False)
    a, b = Sequence.open(clean), Sequence.open(tmp_path / "s8")
    assert np.array_equal(a.gt.person_labels(1, 1), b.gt.person_labels(1, 1))
    assert not np.array_equal(a.image(1, 1), b.image(1, 1))


def _count_color_renders(monkeypatch):
    from mhhi.synth import render

    calls = []
    orig = render.Renderer.render_colors

    def counting(self, spp=16, seed=0, cams=None):
        out = orig(self, spp=spp, seed=seed, cams=cams)
        calls.extend((c, seed) for c in (range(len(out)) if cams is None else cams))
        return out

    monkeypatch.setattr(render.Renderer, "render_colors", counting)
    return calls


@pytest.mark.slow
def test_resume_after_deleting_a_frame_renders_only_that_frame(clean, tmp_path, poses, cached_actors, monkeypatch):
    import shutil

    out = tmp_path / "resume"
    shutil.copytree(clean, out)
    (out / "images" / "cam02" / "000001.png").unlink()
    (out / "gt" / "frames" / "000001.npz").unlink()
    calls = _count_color_renders(monkeypatch)
    timings = {}
    synthesize(SynthConfig(**CFG), out, poses=poses, penetration_mm=np.zeros(3), workers=1, progress=False, timings=timings)
    assert timings["frames_rendered"] == 1 and len(calls) == 4  # one frame, four cameras, no plates
    assert sorted(calls) == [(c, pipeline.frame_seed(7, 1)) for c in range(4)]  # one batched render of frame 1
    _assert_same(clean, out)


@pytest.mark.slow
def test_interrupted_run_resumes_to_the_clean_result(clean, tmp_path, poses, cached_actors, monkeypatch):
    out = tmp_path / "interrupted"
    orig = SequenceWriter.write_gt_frame

    def crash_after_frame_1(self, frame, **kw):
        if frame >= 1:
            raise OSError("simulated disk failure")
        return orig(self, frame, **kw)

    monkeypatch.setattr(SequenceWriter, "write_gt_frame", crash_after_frame_1)
    with pytest.raises(RuntimeError, match="2 of 3 frames failed"):
        synthesize(SynthConfig(**CFG), out, poses=poses, penetration_mm=np.zeros(3), workers=1, progress=False)
    monkeypatch.setattr(SequenceWriter, "write_gt_frame", orig)
    assert SequenceWriter(out, Sequence.open(out, check=False).meta, Sequence.open(out, check=False).rig).missing_frames() == [1, 2]
    calls = _count_color_renders(monkeypatch)
    synthesize(SynthConfig(**CFG), out, poses=poses, penetration_mm=np.zeros(3), workers=1, progress=False)
    assert len(calls) == 2 * 4
    _assert_same(clean, out)


@pytest.mark.slow
def test_resume_with_other_poses_is_refused(clean, tmp_path, poses, cached_actors):
    import shutil

    out = tmp_path / "other"
    shutil.copytree(clean, out)
    with pytest.raises(SequenceError, match="generator"):
        synthesize(SynthConfig(**CFG), out, poses=poses + 0.01, penetration_mm=np.zeros(3), workers=1, progress=False)


@pytest.mark.slow
def test_dask_cluster_renders_the_same_sequence(clean, tmp_path, poses, cached_actors):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        synthesize(SynthConfig(**CFG), tmp_path / "dask", poses=poses, penetration_mm=np.zeros(3),
                   scheduler=cluster, progress=False)
    _assert_same(clean, tmp_path / "dask")


@pytest.mark.slow
def test_marker_visibility_is_consistent_with_labels(clean):
    seq = Sequence.open(clean)
    n_vis = n_on_own = 0
    for f in range(seq.n_frames):
        fr = seq.gt.frame(f)
        for c, cam in enumerate(seq.cameras):
            person = seq.gt.person_labels(c, f)
            for k in range(2):
                vis = fr.marker_visible[c, k]
                uv = np.rint(cam.project(fr.markers[k][vis])).astype(int)
                n_vis += len(uv)
                n_on_own += int(np.sum(person[uv[:, 1], uv[:, 0]] == k + 1))
    total = fr.marker_visible.size * seq.n_frames
    assert 0.2 * total < n_vis < 0.9 * total  # some seen, some hidden (the far side of the bodies)
    assert n_on_own >= 0.97 * n_vis, (n_on_own, n_vis)


@pytest.mark.slow
def test_background_subtraction_matches_the_exact_silhouette(tmp_path, actors, cached_actors):
    # 324x243 (the small rig, 2 cameras): at 96x72 a forearm is 2 pixels wide and the
    # anti-aliased boundary alone costs ~0.3 IoU
    cfg = SynthConfig(**{**CFG, "preset": "small", "n_cameras": 2, "n_frames": 1, "spp": 16, "plate_spp": 32})
    out = synthesize(cfg, tmp_path / "bg", poses=wave_motion(actors, 3)[2:], workers=1, progress=False)
    seq = Sequence.open(out)
    for c in range(2):
        g, s = seq.gt.silhouette(c, 0), seq.silhouette(c, 0)
        assert (g & s).sum() / (g | s).sum() > 0.88, c


def test_background_subtraction_function():
    plate = np.full((30, 30, 3), 100, np.uint8)
    img = plate.copy()
    img[5:15, 5:15] = (200, 90, 60)  # a person
    img[1, 1] = 255  # one noisy pixel: a region under min_area
    img[10, 10] = 100  # a pin hole: filled by the closing
    img[20:28, 3:18] = 60  # a cast shadow: 0.6 x the plate in every channel (difference 69 > 28)
    img[20:24, 23:26] = (40, 60, 30)  # dark but coloured clothing: ratios 0.4, 0.6, 0.3, kept
    m = pipeline.background_subtraction(img, plate, threshold=28, min_area=10)
    assert m[5:15, 5:15].all() and m[20:24, 23:26].all()
    assert m.sum() == 100 + 12
    # without the shadow test the shadow is foreground; without min_area the speck stays
    assert pipeline.background_subtraction(img, plate, 28, shadow_chroma=0, min_area=10)[20:28, 3:18].all()
    assert pipeline.background_subtraction(img, plate, 28, blur_sigma=0, min_area=0)[1, 1]
    # the threshold is on the Euclidean colour difference: 20 levels in each channel = 34.6
    img2 = plate.copy()
    img2[5:15, 5:15] = 120
    assert pipeline.background_subtraction(img2, plate, 34, blur_sigma=0, shadow_chroma=0).sum() == 100
    assert pipeline.background_subtraction(img2, plate, 35, blur_sigma=0, shadow_chroma=0).sum() == 0
    with pytest.raises(ValueError, match="plate"):
        pipeline.background_subtraction(img, plate[:, :20], 28)


# --------------------------------------------------------------------------- sensor and marker noise


@pytest.fixture(scope="module")
def noisy(tmp_path_factory, poses, actors):
    out = tmp_path_factory.mktemp("noisy") / "seq"
    mp = pytest.MonkeyPatch()
    mp.setattr(pipeline, "generate_actors", lambda cfg: actors)
    try:
        synthesize(SynthConfig(**CFG, sensor_noise_sigma=3.0, marker_noise_mm=2.0), out, poses=poses,
                   penetration_mm=np.zeros(3), workers=1, progress=False)
    finally:
        mp.undo()
    return out


@pytest.mark.slow
def test_noise_is_off_by_default_images_and_markers_exact(clean, actors, poses):
    from mhhi.synth.render import Renderer

    assert SynthConfig().sensor_noise_sigma == 0 and SynthConfig().marker_noise_mm == 0
    seq = Sequence.open(clean)
    for f in range(seq.n_frames):
        exact = np.stack([a.marker_positions(p, a.skin(p)) for a, p in zip(actors, poses[f])])
        assert np.array_equal(seq.gt.frame(f).markers, exact)
    # the written image is the render itself (no noise): re-render frame 1 with its seed
    r = Renderer(seq.rig, actors)
    r.set_poses([a.skin(p) for a, p in zip(actors, poses[1])])
    imgs = r.render_colors(spp=CFG["spp"], seed=pipeline.frame_seed(CFG["seed"], 1))
    for c in range(seq.n_cameras):
        assert np.array_equal(seq.image(c, 1), imgs[c]), c


@pytest.mark.slow
def test_sensor_noise_statistics_match_sigma(clean, noisy):
    a, b = Sequence.open(clean), Sequence.open(noisy)
    diffs = []
    for f in range(a.n_frames):
        for c in range(a.n_cameras):
            x, y = a.image(c, f).astype(np.int64), b.image(c, f).astype(np.int64)
            keep = (x >= 15) & (x <= 240)  # away from clipping at 0 and 255
            diffs.append((y - x)[keep])
            # labels and depth do not see the noise
            assert np.array_equal(a.gt.person_labels(c, f), b.gt.person_labels(c, f))
            assert np.array_equal(a.gt.depth_mm(c, f), b.gt.depth_mm(c, f))
    d = np.concatenate(diffs).astype(np.float64)
    assert len(d) > 50_000
    # rounding to integer levels adds 1/12 to the variance
    assert abs(d.mean()) < 0.05 and abs(d.std() - np.sqrt(3.0**2 + 1 / 12)) < 0.1, (d.mean(), d.std())
    for c in range(a.n_cameras):  # the plates are clean
        assert np.array_equal(a.background(c), b.background(c))
    # independent per camera: the noise of two cameras is uncorrelated
    n0 = b.image(0, 0).astype(np.float64) - a.image(0, 0)
    n1 = b.image(1, 0).astype(np.float64) - a.image(1, 0)
    assert abs(np.corrcoef(n0.ravel(), n1.ravel())[0, 1]) < 0.05


@pytest.mark.slow
def test_marker_noise_statistics_match_sigma(clean, noisy):
    a, b = Sequence.open(clean), Sequence.open(noisy)
    d = np.concatenate([(b.gt.frame(f).markers - a.gt.frame(f).markers).ravel() for f in range(a.n_frames)])
    assert len(d) == 3 * 2 * 38 * 3
    assert abs(d.mean()) < 0.0004 and 0.0018 < d.std() < 0.0022, (d.mean(), d.std())  # 2 mm
    for f in range(a.n_frames):  # visibility from the exact positions; poses and joints exact
        fa, fb = a.gt.frame(f), b.gt.frame(f)
        assert np.array_equal(fa.marker_visible, fb.marker_visible)
        assert np.array_equal(fa.joints, fb.joints) and np.array_equal(fa.poses, fb.poses)


@pytest.mark.slow
def test_noise_is_deterministic_per_seed(noisy, tmp_path, poses, cached_actors):
    cfg = dict(CFG, sensor_noise_sigma=3.0, marker_noise_mm=2.0)
    synthesize(SynthConfig(**cfg), tmp_path / "again", poses=poses, penetration_mm=np.zeros(3), workers=1, progress=False)
    _assert_same(noisy, tmp_path / "again")
    # another seed: other noise (and other path-tracing noise)
    synthesize(SynthConfig(**{**cfg, "seed": 8}), tmp_path / "s8", poses=poses, penetration_mm=np.zeros(3),
               workers=1, progress=False)
    m7, m8 = Sequence.open(noisy).gt.frame(0).markers, Sequence.open(tmp_path / "s8").gt.frame(0).markers
    assert not np.array_equal(m7, m8)


@pytest.mark.slow
def test_a_calibrated_rig_sequence_regenerates_from_its_meta(tmp_path):
    """``mhhi synth --rig Calib.toml`` embeds the rig; ``--config SEQ/meta.json`` regenerates the
    same bytes after the calibration file is gone; the sequence's calibration is that rig."""
    import json

    from mhhi.app.cli import main
    from mhhi.calibration_io import write_pose2sim
    from mhhi.camera import Camera
    from mhhi.rig import Rig

    cams = []
    for i, eye in enumerate([(4.0, -1.0, 1.6), (-1.0, 4.0, 1.2)]):  # portrait, fx != fy, distortion
        c = Camera.look_at(f"p{i}", eye, (0.0, 0.0, 1.0), width=48, height=64, fov_x_deg=50.0)
        K = c.K * [[1, 1, 1], [1, 1.04, 1], [1, 1, 1]]
        cams.append(Camera(c.name, K, [-0.12, 0.03, 0.0015, -0.001, 0.0], c.R, c.t, 48, 64))
    rig = Rig(cams)
    write_pose2sim(rig, tmp_path / "Calib.toml")
    (tmp_path / "c.json").write_text(json.dumps({"preset": "tiny", "interaction": "handshake", "n_frames": 2,
                                                  "spp": 2, "actor_faces": 5000, "texture_size": 256}))
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["synth", "--config", str(tmp_path / "c.json"), "--rig", str(tmp_path / "Calib.toml"),
                 "--out", str(a), "--workers", "1"]) == 0
    (tmp_path / "Calib.toml").unlink()
    assert main(["synth", "--config", str(a / "meta.json"), "--out", str(b), "--workers", "1"]) == 0
    seq = Sequence.open(a)
    assert seq.rig.allclose(rig, atol=1e-12) and list(seq.meta.cameras) == ["p0", "p1"] and seq.n_frames == 2
    assert seq.image(0, 0).shape[:2] == (64, 48)
    assert all(np.any(seq.gt.person_labels(c, f)) for c in range(2) for f in range(2))  # the actors are in view
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for f in files:
        if f.name == "meta.json":
            ma, mb = (json.loads((r / f).read_text()) for r in (a, b))
            ma.pop("created"), mb.pop("created")
            assert ma == mb
        else:
            assert (a / f).read_bytes() == (b / f).read_bytes(), f
    assert Rig.from_dict(seq.meta.generator.config["calibration"]).allclose(rig, atol=1e-14)  # Rodrigues round trip
