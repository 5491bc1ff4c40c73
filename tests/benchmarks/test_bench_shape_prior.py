"""Benchmarks (``make bench``): the 3D shape prior of the tracker (paper section 4.2.1,
:func:`mhhi.tracker.shape_prior.shape_prior`) for one frame, 300 samples, two procedural actors
(15k faces each) standing close and shaking hands, stage by stage:

* ``sample_skin``: drawing 300 joint samples and skinning both render meshes (one vectorised
  ``Actor.skin`` call per person);
* ``raster``: label maps of 300 samples x 12 views with the intersection rule, and the Eq. 7
  distances (:func:`mhhi.tracker.label_raster.render_crops`);
* ``weighting``: Eq. 8 with the adaptive beta (:func:`mhhi.tracker.shape_prior.sample_weights`);
* ``accumulate``: Eq. 9, the weighted label sum (:func:`mhhi.tracker.label_raster.accumulate`);
* ``total``: the whole :func:`shape_prior` call (also downsampling the silhouettes and lambda).

Presets: ``studio`` = the paper's 12 cameras at 1296x972 with the prior at scale 0.25
(324x243); ``small`` = 12 cameras at 324x243 with the prior at scale 1/3 (108x81).
Silhouettes are label rasters of the poses at full camera resolution. Skipped in ``make test``
(``--benchmark-disable``). Timings on a shared machine are noisy: compare medians;
``--benchmark-timer=time.process_time`` gives CPU seconds of the process (all numba threads).
"""
import numpy as np
import pytest

from mhhi.skeleton import dof_index

PRESETS = {"studio": 0.25, "small": 1 / 3}


@pytest.fixture(scope="module", autouse=True)
def _only_timed(request):
    opt = request.config.getoption
    if opt("benchmark_disable", False) and not opt("benchmark_enable", False):
        pytest.skip("shape-prior benchmarks only run timed (make bench)")


@pytest.fixture(scope="module")
def actors():
    from mhhi.synth.actors.generator import generate_actor

    return [generate_actor("A", seed=1), generate_actor("B", seed=2)]


def handshake_poses(actors):
    """A at x = -0.33 m facing +X, B at +0.33 m facing -X, right hands forward and meeting."""
    poses = np.stack([a.rest_pose() for a in actors])
    for k, (x, yaw) in enumerate([(-0.33, -90.0), (0.33, 90.0)]):
        poses[k, 0] = x
        poses[k, 1] = 0.0
        poses[k, dof_index("pelvis_yaw")] = np.deg2rad(yaw)
        poses[k, dof_index("shoulder_l_raise")] = np.deg2rad(-75)
        poses[k, dof_index("shoulder_r_raise")] = np.deg2rad(-45)
        poses[k, dof_index("shoulder_r_swing")] = np.deg2rad(70)
        poses[k, dof_index("elbow_r_flex")] = np.deg2rad(30)
    return poses


@pytest.fixture(scope="module", params=list(PRESETS))
def setup(request, actors):
    from mhhi.rig import rig_preset
    from mhhi.tracker import label_raster as lr
    from mhhi.tracker.shape_prior import ShapePriorConfig

    cams = list(rig_preset(request.param))
    poses = handshake_poses(actors)
    faces = [a.faces for a in actors]
    codes = [lr.label_code(k, a.face_parts) for k, a in enumerate(actors)]
    verts = [a.skin(poses[k])[None] for k, a in enumerate(actors)]
    sils = list(lr.render_labels(cams, verts, faces, codes, intersection=False)[0] > 0)
    cfg = ShapePriorConfig(scale=PRESETS[request.param])
    return request.param, cams, poses, sils, cfg


def test_bench_shape_prior_total(benchmark, actors, setup):
    from mhhi.tracker.shape_prior import shape_prior

    name, cams, poses, sils, cfg = setup
    shape_prior(cams, actors, poses, sils, cfg, frame=1)  # compile
    out = benchmark.pedantic(lambda: shape_prior(cams, actors, poses, sils, cfg, frame=1), rounds=5, iterations=1)
    C, h, w = out.prob.shape[:3]
    assert C == 12 and abs(out.weights.sum() - 1) < 1e-9
    benchmark.extra_info.update(preset=name, prior_size=[h, w], n_samples=cfg.n_samples, ess=out.ess,
                                stages={k: round(v, 4) for k, v in out.timings.items()})


@pytest.fixture(scope="module")
def stages(actors, setup):
    from mhhi.tracker import label_raster as lr
    from mhhi.tracker.shape_prior import _meshes, downsample_silhouettes, part_lambdas, sample_poses, skin_samples

    name, cams, poses, sils, cfg = setup
    cams_s = lr.scaled_cameras(cams, cfg.scale)
    meshes, faces, codes = _meshes(actors, cfg)
    samples = sample_poses(poses, cfg, 1)
    verts = skin_samples(meshes, samples)
    sil = downsample_silhouettes(sils, cams_s[0].height, cams_s[0].width)
    lam = part_lambdas(cams_s, meshes, faces, codes, [v[0] for v in verts], True)
    return dict(cfg=cfg, poses=poses, cams=cams_s, meshes=meshes, faces=faces, codes=codes, verts=verts,
                sil=sil, lam=lam)


def test_bench_stage_sample_skin(benchmark, stages):
    from mhhi.tracker.shape_prior import sample_poses, skin_samples

    st = stages
    out = benchmark.pedantic(lambda: skin_samples(st["meshes"], sample_poses(st["poses"], st["cfg"], 1)),
                             rounds=5, iterations=1)
    benchmark.extra_info.update(n_vertices=[v.shape[1] for v in out])


def test_bench_stage_raster(benchmark, stages):
    from mhhi.tracker import label_raster as lr

    st = stages

    def run():
        return lr.render_crops(st["cams"], st["verts"], st["faces"], st["codes"], intersection=True,
                               silhouettes=st["sil"], lam=st["lam"])

    run()
    out = benchmark.pedantic(run, rounds=5, iterations=1)
    benchmark.extra_info.update(n_faces=[len(f) for f in st["faces"]], crop_mb=out.data.nbytes / 2**20)
    st["crops"] = out


def test_bench_stage_weighting(benchmark, stages):
    from mhhi.tracker.shape_prior import sample_weights

    st = stages
    d = np.random.default_rng(0).normal(2000, 300, st["cfg"].n_samples)
    benchmark.pedantic(lambda: sample_weights(d, None, st["cfg"].target_ess), rounds=20, iterations=1)


def test_bench_stage_accumulate(benchmark, stages):
    from mhhi.tracker import label_raster as lr
    from mhhi.tracker.shape_prior import sample_weights

    st = stages
    crops = st.get("crops") or lr.render_crops(st["cams"], st["verts"], st["faces"], st["codes"],
                                               silhouettes=st["sil"], lam=st["lam"])
    w, _ = sample_weights(crops.distances.sum(1), None, st["cfg"].target_ess)
    lr.accumulate(crops, w)
    benchmark.pedantic(lambda: lr.accumulate(crops, w), rounds=5, iterations=1)
