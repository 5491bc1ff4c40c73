"""Benchmarks (``make bench``): forward kinematics + skinning of 300 sampled poses for two
actors, the shape-prior workload of the tracker (paper section 4.2.1). In ``make test``
these run once, untimed, as smoke tests."""
import numpy as np
import pytest

from mhhi.kinematics import forward_kinematics
from mhhi.skinning import skin_vertices, skinning_jacobian

N_SAMPLES = 300


@pytest.fixture(scope="module")
def two_actors():
    """Two procedural actors (15k faces, about 7.5k vertices each) and 300 sampled poses each."""
    from mhhi.synth.actors.generator import generate_actor

    out = []
    for seed in (1, 2):
        a = generate_actor("AB"[seed - 1], seed=seed)
        rng = np.random.default_rng(seed)
        poses = a.rest_pose() + rng.normal(size=(N_SAMPLES, 39)) * 0.1
        out.append((a.skeleton, a.weights, a.vertices, poses))
    return out


@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_bench_fk_and_skinning_300_poses_x2_actors(benchmark, two_actors, method):
    def run():
        return [skin_vertices(sk, W, x, poses, method=method) for sk, W, x, poses in two_actors]

    out = benchmark(run)
    assert out[0].shape == (N_SAMPLES, len(two_actors[0][2]), 3)
    benchmark.extra_info.update(n_vertices=[len(x) for _, _, x, _ in two_actors], n_samples=N_SAMPLES, n_actors=2)


def test_bench_fk_only_300_poses_x2_actors(benchmark, two_actors):
    out = benchmark(lambda: [forward_kinematics(sk, poses) for sk, _, _, poses in two_actors])
    assert out[0].positions.shape == (N_SAMPLES, 17, 3)


def test_bench_jacobian_one_pose(benchmark, two_actors):
    sk, W, x, poses = two_actors[0]
    out = benchmark(lambda: skinning_jacobian(sk, W, x, poses[0]))
    assert out.shape == (len(x), 39, 3)
