"""Shared fixtures: seeded generators and a default skeleton."""
import numpy as np
import pytest

from mhhi.proportions import ShapeParams, skeleton_from_shape


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def skeleton():
    return skeleton_from_shape(ShapeParams())
