"""Benchmarks (``make bench``): forward kinematics + skinning of 300 sampled poses for two
actors, the shape-prior workload of the tracker (paper section 4.2.1). In ``make test``
these run once, untimed, as smoke tests."""
import numpy as np
import pytest

from mhhi.kinematics import forward_kinematics
from mhhi.proportions import ShapeParams, skeleton_from_shape
from mhhi.skeleton import N_JOINTS, PARENTS
from mhhi.skinning import skin_vertices, skinning_jacobian

N_VERTICES = 8000  # a 15k-face body has about 7.5k vertices
N_SAMPLES = 300


def _actor(seed):
    rng = np.random.default_rng(seed)
    sk = skeleton_from_shape(ShapeParams.random(rng))
    bone = rng.integers(1, N_JOINTS, N_VERTICES)
    x = sk.rest_joints[bone] + rng.normal(size=(N_VERTICES, 3)) * 0.04
    W = np.zeros((N_VERTICES, N_JOINTS))
    W[np.arange(N_VERTICES), bone] = rng.uniform(0.5, 1.0, N_VERTICES)
    W[np.arange(N_VERTICES), np.asarray(PARENTS)[bone]] += 1 - W[np.arange(N_VERTICES), bone]
    poses = sk.rest_pose() + rng.normal(size=(N_SAMPLES, 39)) * 0.1
    return sk, W, x, poses


@pytest.fixture(scope="module")
def two_actors():
    return [_actor(1), _actor(2)]


@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_bench_fk_and_skinning_300_poses_x2_actors(benchmark, two_actors, method):
    def run():
        return [skin_vertices(sk, W, x, poses, method=method) for sk, W, x, poses in two_actors]

    out = benchmark(run)
    assert out[0].shape == (N_SAMPLES, N_VERTICES, 3)
    benchmark.extra_info.update(n_vertices=N_VERTICES, n_samples=N_SAMPLES, n_actors=2)


def test_bench_fk_only_300_poses_x2_actors(benchmark, two_actors):
    out = benchmark(lambda: [forward_kinematics(sk, poses) for sk, _, _, poses in two_actors])
    assert out[0].positions.shape == (N_SAMPLES, 17, 3)


def test_bench_jacobian_one_pose(benchmark, two_actors):
    sk, W, x, poses = two_actors[0]
    out = benchmark(lambda: skinning_jacobian(sk, W, x, poses[0]))
    assert out.shape == (N_VERTICES, 39, 3)
