"""Benchmarks (``make bench``): synthesizing one frame of the ``small`` (12 x 324x243) and
``paper`` (12 x 1296x972) presets at 16 spp, stage by stage, as :func:`mhhi.synth.pipeline.render_frame`
does it:

* ``set_poses``: skinning both actors (plus joints and markers) and the Mitsuba vertex update;
* ``color``: colour images of all 12 cameras (:meth:`mhhi.synth.render.Renderer.render_colors`);
* ``labels``: person / part labels and depth of all 12 cameras (``render_all_labels``);
* ``io``: writing the frame's files (images, silhouettes, gt labels, depth, gt frame);
* ``frame``: the whole frame (:func:`mhhi.synth.pipeline.render_frame_with`).

Actors as :class:`mhhi.synth.pipeline.SynthConfig`'s defaults (15k faces, 2048 px atlas). The
background plates are black (their cost is per sequence, not per frame). Every frame of a round
uses another pose, so the vertex update and the BVH rebuild are real.

The rendering options side by side (:data:`OPTIONS`: ``<integrator><spp>[+oidn[-quality]]``,
the config's ``spp``, ``integrator`` and ``denoise``): ``color_option`` times the colour stage
(render + denoise) and ``frame_option`` the whole frame with each; ``extra_info`` holds the
samples per second (cameras x W x H x spp / median s) and the Mitsuba variant. ``quality``
renders cameras :data:`QUALITY_CAMS` of the ``small`` preset with each option and stores PSNR and
SSIM (8-bit sRGB, as written) against a 256-spp render of the current renderer (``path16``) in
``extra_info`` (``--benchmark-json`` keeps them; scripts/synth_quality.py prints the full table).

In ``make test`` (``--benchmark-disable``) the ``small`` benchmarks run once, untimed, as smoke
tests and the ``paper`` ones are skipped (a paper frame takes a minute on two cores); the option
and quality comparisons run only timed. Timings on a shared machine are noisy: compare medians.
``--benchmark-timer=time.process_time`` measures CPU seconds of the process (all Dr.Jit threads),
less sensitive to other load. ``MHHI_MITSUBA_VARIANT=cuda_ad_rgb`` runs them on a GPU
(benchmark/gpu_check.sh runs cuda and llvm side by side).
"""
import dataclasses

import numpy as np
import pytest

pytest.importorskip("mitsuba")

N_POSES = 8
ROUNDS = {"small": 5, "paper": 2}


@pytest.fixture(scope="module")
def actors():
    from mhhi.synth import pipeline

    return pipeline.generate_actors(pipeline.SynthConfig(preset="small"))


@pytest.fixture(scope="module", params=["small", "paper"])
def synth_state(request, actors, tmp_path_factory):
    from mhhi.sequence import GeneratorInfo, SequenceMeta
    from mhhi.sequence_writer import SequenceWriter
    from mhhi.synth import pipeline
    from mhhi.app.demo import wave_motion
    from mhhi.synth.render import Renderer

    opt = request.config.getoption
    if opt("benchmark_disable", False) and not opt("benchmark_enable", False) and request.param == "paper":
        pytest.skip("paper-preset benchmarks only run timed (make bench)")
    cfg = pipeline.SynthConfig(preset=request.param, interaction="wave", n_frames=N_POSES, spp=16)
    rig = cfg.rig()
    out = tmp_path_factory.mktemp(f"bench-{request.param}") / "seq"
    meta = SequenceMeta(name=cfg.sequence_name, fps=cfg.fps, n_frames=cfg.n_frames, cameras=rig.names,
                        actors=list(cfg.actor_names), image_ext=cfg.image_ext, has_ground_truth=True,
                        generator=GeneratorInfo(pipeline.GENERATOR_NAME, pipeline.GENERATOR_VERSION, cfg.to_dict(), cfg.seed))
    writer = SequenceWriter(out, meta, rig)
    plates = {c: np.zeros((cam.height, cam.width, 3), np.uint8) for c, cam in enumerate(rig)}
    st = {"config": cfg, "renderer": Renderer(rig, actors), "writer": writer, "actors": actors, "rig": rig,
          "plates": plates}
    st["poses"] = wave_motion(actors, N_POSES)
    st["counter"] = [0]
    # warm up: first kernels compile (Dr.Jit caches them for all later frames)
    pipeline.render_frame_with(st, 0, st["poses"][0])
    return request.param, st


def _next_pose(st):
    st["counter"][0] += 1
    return st["counter"][0] % N_POSES, st["poses"][st["counter"][0] % N_POSES]


def _set_poses(st, poses):
    actors = st["actors"]
    verts = [a.skin(p) for a, p in zip(actors, poses)]
    np.stack([a.joints(p) for a, p in zip(actors, poses)])
    np.stack([a.marker_positions(p, v) for a, p, v in zip(actors, poses, verts)])
    st["renderer"].set_poses(verts)


def _run(benchmark, preset, fn, setup=None):
    return benchmark.pedantic(fn, setup=setup, rounds=ROUNDS[preset], iterations=1, warmup_rounds=0)


def test_bench_synth_set_poses(benchmark, synth_state):
    preset, st = synth_state
    _run(benchmark, preset, lambda: _set_poses(st, _next_pose(st)[1]))
    benchmark.extra_info.update(preset=preset, n_cameras=len(st["rig"]))


def test_bench_synth_color_all_cameras(benchmark, synth_state):
    preset, st = synth_state
    r = st["renderer"]
    _run(benchmark, preset, lambda: r.render_colors(spp=16, seed=st["counter"][0]),
         setup=lambda: _set_poses(st, _next_pose(st)[1]))
    benchmark.extra_info.update(preset=preset, n_cameras=len(st["rig"]), spp=16, **_rate(benchmark, st["rig"], 16))


def test_bench_synth_color_before_batching(benchmark, synth_state):
    """The colour stage as it was before batching: one ``mi.render`` per camera and
    ``max_depth`` 6 (for comparison; one round for paper)."""
    from mhhi.synth.render import Renderer

    preset, st = synth_state
    if benchmark.disabled:
        pytest.skip("comparison only")
    if "renderer6" not in st:
        st["renderer6"] = Renderer(st["rig"], st["actors"], studio={"max_depth": 6})
    r6 = st["renderer6"]

    def setup():
        verts = [a.skin(p) for a, p in zip(st["actors"], _next_pose(st)[1])]
        r6.set_poses(verts)

    setup()
    r6.render_color(0, spp=16, seed=0)  # compile
    benchmark.pedantic(lambda: [r6.render_color(c, spp=16, seed=c) for c in range(len(st["rig"]))], setup=setup,
                       rounds=min(ROUNDS[preset], 3) if preset == "small" else 1, iterations=1)
    benchmark.extra_info.update(preset=preset, n_cameras=len(st["rig"]), spp=16, max_depth=6)


def test_bench_synth_labels_before_batching(benchmark, synth_state):
    """Labels and depth camera by camera (before batching), for comparison."""
    preset, st = synth_state
    if benchmark.disabled:
        pytest.skip("comparison only")
    r = st["renderer"]
    _run(benchmark, preset, lambda: [r.render_labels(c) for c in range(len(st["rig"]))],
         setup=lambda: _set_poses(st, _next_pose(st)[1]))


def test_bench_synth_labels_all_cameras(benchmark, synth_state):
    preset, st = synth_state
    r = st["renderer"]
    out = _run(benchmark, preset, r.render_all_labels, setup=lambda: _set_poses(st, _next_pose(st)[1]))
    assert len(out) == len(st["rig"]) and out[0]["person"].max() > 0
    benchmark.extra_info.update(preset=preset, n_cameras=len(st["rig"]))


def test_bench_synth_write_frame_files(benchmark, synth_state):
    preset, st = synth_state
    r, w, rig = st["renderer"], st["writer"], st["rig"]
    f, poses = _next_pose(st)
    _set_poses(st, poses)
    rgbs, labels = r.render_colors(spp=1, seed=0), r.render_all_labels()
    joints = np.stack([a.joints(p) for a, p in zip(st["actors"], poses)])
    markers = np.stack([a.marker_positions(p, a.skin(p)) for a, p in zip(st["actors"], poses)])

    def write():
        for c in range(len(rig)):
            w.write_image(c, f, rgbs[c])
            w.write_silhouette(c, f, labels[c]["person"] > 0)
            lab = labels[c]
            w.write_gt_labels(c, f, person=lab["person"], part=lab["part"], depth=lab["depth"], silhouette=lab["person"] > 0)
        w.write_gt_frame(f, poses=poses, joints=joints, markers=markers,
                         marker_visible=np.zeros((len(rig), 2, markers.shape[1]), bool))

    _run(benchmark, preset, write)
    benchmark.extra_info.update(preset=preset, n_cameras=len(rig))


def test_bench_synth_whole_frame(benchmark, synth_state):
    from mhhi.synth import pipeline

    preset, st = synth_state
    res = _run(benchmark, preset, lambda: pipeline.render_frame_with(st, *_next_pose(st)))
    assert res["color_renders"] == len(st["rig"])
    benchmark.extra_info.update(preset=preset, n_cameras=len(st["rig"]), stages=res["seconds"], variant=_variant())


# --------------------------------------------------------------------------- the options side by side

#: option -> (integrator, spp, denoise): today's ``path16`` and the faster ones
OPTIONS = {
    "path16": ("path", 16, None),
    "path4+oidn": ("path", 4, "high"),
    "path2+oidn": ("path", 2, "high"),
    "path4+oidn-fast": ("path", 4, "fast"),
    "path2+oidn-fast": ("path", 2, "fast"),
    "direct16": ("direct", 16, None),
}
QUALITY_CAMS = ("cam00", "cam06")


def _variant() -> str:
    from mhhi.synth.render import _mitsuba

    return _mitsuba()[0].variant()


def _rate(benchmark, rig, spp) -> dict:
    """Samples per second of a colour render of ``rig`` at ``spp`` from the benchmark's median."""
    stats = getattr(benchmark, "stats", None)
    med = getattr(getattr(stats, "stats", None), "median", None)
    n = sum(c.width * c.height for c in rig) * spp
    out = {"samples": n, "variant": _variant()}
    if med:
        out["Msamples_per_s"] = round(n / med / 1e6, 3)
    return out


def _option_renderer(st, integrator):
    from mhhi.synth.render import Renderer

    key = f"renderer-{integrator}"
    if integrator == "path":
        return st["renderer"]
    if key not in st:
        st[key] = Renderer(st["rig"], st["actors"], studio={"integrator": integrator})
    return st[key]


def _needs(option):
    if OPTIONS[option][2] is not None:
        from mhhi.synth.denoise import available

        if not available():
            pytest.skip("pyoidn (mhhi[denoise]) is not installed")


@pytest.mark.parametrize("option", list(OPTIONS))
def test_bench_synth_color_option(benchmark, synth_state, option):
    """The colour stage of all cameras with ``option`` (render, and denoise where it has one)."""
    preset, st = synth_state
    if benchmark.disabled:
        pytest.skip("comparison only")
    _needs(option)
    integrator, spp, den = OPTIONS[option]
    r = _option_renderer(st, integrator)

    def setup():
        r.set_poses([a.skin(p) for a, p in zip(st["actors"], _next_pose(st)[1])])

    setup()
    r.render_colors(spp=spp, seed=0, denoise=den)  # compile, load the network
    _run(benchmark, preset, lambda: r.render_colors(spp=spp, seed=st["counter"][0], denoise=den), setup=setup)
    benchmark.extra_info.update(preset=preset, option=option, n_cameras=len(st["rig"]), spp=spp,
                                integrator=integrator, denoise=den, **_rate(benchmark, st["rig"], spp))


@pytest.mark.parametrize("option", list(OPTIONS))
def test_bench_synth_frame_option(benchmark, synth_state, option):
    """The whole frame (:func:`mhhi.synth.pipeline.render_frame_with`) with ``option`` in the config."""
    from mhhi.synth import pipeline

    preset, st = synth_state
    if benchmark.disabled:
        pytest.skip("comparison only")
    _needs(option)
    integrator, spp, den = OPTIONS[option]
    cfg = dataclasses.replace(st["config"], spp=spp, integrator=None if integrator == "path" else integrator,
                              denoise=den)
    sto = dict(st, config=cfg, renderer=_option_renderer(st, integrator))
    pipeline.render_frame_with(sto, *_next_pose(st))  # warm up
    res = _run(benchmark, preset, lambda: pipeline.render_frame_with(sto, *_next_pose(st)))
    benchmark.extra_info.update(preset=preset, option=option, stages=res["seconds"], variant=_variant())


@pytest.fixture(scope="module")
def quality_state(actors):
    """The small rig's :data:`QUALITY_CAMS`, one pose, and the 256-spp reference of ``path16``."""
    from mhhi.app.demo import wave_motion
    from mhhi.rig import rig_preset
    from mhhi.synth.render import Renderer

    rig = rig_preset("small").subset(list(QUALITY_CAMS))
    verts = [a.skin(p) for a, p in zip(actors, wave_motion(actors, N_POSES)[N_POSES // 2])]
    st = {"rig": rig, "actors": actors, "renderer": Renderer(rig, actors)}
    st["renderer"].set_poses(verts)
    st["verts"] = verts
    st["reference"] = [np.asarray(x) for x in st["renderer"].render_colors(spp=256, seed=10_000)]
    return st


@pytest.mark.parametrize("option", list(OPTIONS))
def test_bench_synth_quality(benchmark, quality_state, option):
    """PSNR (dB) and SSIM of ``option``'s 8-bit images against the 256-spp reference, in
    ``extra_info`` (the time is that of rendering the :data:`QUALITY_CAMS`)."""
    from skimage.metrics import structural_similarity

    if benchmark.disabled:
        pytest.skip("comparison only")
    _needs(option)
    st = quality_state
    integrator, spp, den = OPTIONS[option]
    r = _option_renderer(st, integrator)
    r.set_poses(st["verts"])
    imgs = benchmark.pedantic(lambda: r.render_colors(spp=spp, seed=7, denoise=den), rounds=1, iterations=1)
    X, R = np.stack(imgs).astype(np.float64), np.stack(st["reference"]).astype(np.float64)
    psnr = 10 * np.log10(255.0 ** 2 / np.mean((X - R) ** 2))
    ssim = np.mean([structural_similarity(x, y, channel_axis=2, gaussian_weights=True, sigma=1.5,
                                          use_sample_covariance=False, data_range=255)
                    for x, y in zip(imgs, st["reference"])])
    benchmark.extra_info.update(option=option, psnr_db=round(float(psnr), 2), ssim=round(float(ssim), 4),
                                cams=list(QUALITY_CAMS), reference_spp=256, variant=_variant())
