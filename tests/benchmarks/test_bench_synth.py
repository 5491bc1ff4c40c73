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

In ``make test`` (``--benchmark-disable``) the ``small`` benchmarks run once, untimed, as smoke
tests and the ``paper`` ones are skipped (a paper frame takes a minute on two cores). Timings
on a shared machine are noisy: compare medians. ``--benchmark-timer=time.process_time``
measures CPU seconds of the process (all Dr.Jit threads), less sensitive to other load.
"""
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
    benchmark.extra_info.update(preset=preset, n_cameras=len(st["rig"]), spp=16)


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
    benchmark.extra_info.update(preset=preset, n_cameras=len(st["rig"]), stages=res["seconds"])
