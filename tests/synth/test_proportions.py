"""Body proportions (mhhi.synth.actors.proportions): ShapeParams -> rest skeleton."""
import pytest

from mhhi.synth.actors.proportions import ShapeParams, skeleton_from_shape


def test_stature_matches_height():
    for h in (1.55, 1.75, 1.95):
        sk = skeleton_from_shape(ShapeParams(height=h, femininity=0.7, leg_scale=1.1))
        assert sk.stature() == pytest.approx(h, abs=1e-9)


def test_shape_params_validate():
    with pytest.raises(ValueError, match="ShapeParams.height"):
        ShapeParams(height=3.0)
