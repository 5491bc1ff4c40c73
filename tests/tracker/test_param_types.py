"""Tracker parameters are type-checked against their defaults' types (Tracker.__init__)."""
import numpy as np
import pytest

from mhhi.tracker.interface import Tracker, TrackerError, check_param_type
from mhhi.tracker.registry import make_tracker, tracker_entry, tracker_names


class _Toy(Tracker):
    name = "toy"
    defaults = {"count": 3, "scale": 0.5, "flag": False, "mode": "a", "opt": None}


@pytest.mark.parametrize("value", [1.5, 2.0, True, False, "1", None, [1], np.float64(3.0), np.bool_(True)])
def test_an_int_parameter_rejects_non_integers_naming_tracker_and_parameter(value):
    with pytest.raises(TrackerError, match=r"tracker 'toy': parameter count must be an integer"):
        _Toy(count=value)


def test_an_integral_float_for_an_int_parameter_says_to_write_the_integer():
    with pytest.raises(TrackerError, match="without a decimal point"):
        _Toy(count=2.0)


@pytest.mark.parametrize("value", [0, -4, 7, np.int64(5)])
def test_an_int_parameter_accepts_integers_and_stores_python_ints(value):
    t = _Toy(count=value)
    assert t.params["count"] == int(value) and type(t.params["count"]) is int


@pytest.mark.parametrize("value,stored", [(2, 2), (0.25, 0.25), (np.float32(0.5), 0.5)])
def test_a_float_parameter_accepts_ints_and_floats(value, stored):
    t = _Toy(scale=value)
    assert t.params["scale"] == stored and type(t.params["scale"]) in (int, float)


@pytest.mark.parametrize("value", [True, "0.5", None])
def test_a_float_parameter_rejects_bools_and_strings(value):
    with pytest.raises(TrackerError, match=r"tracker 'toy': parameter scale must be a number"):
        _Toy(scale=value)


@pytest.mark.parametrize("value", [0, 1, 1.0, "true", None])
def test_a_bool_parameter_accepts_only_bools(value):
    with pytest.raises(TrackerError, match=r"tracker 'toy': parameter flag must be true or false"):
        _Toy(flag=value)
    assert _Toy(flag=True).params["flag"] is True
    assert _Toy(flag=np.bool_(True)).params["flag"] is True


def test_other_defaults_are_left_to_the_tracker_and_defaults_fill_the_rest():
    t = _Toy(mode=5, opt=[1, 2])
    assert t.params == {"count": 3, "scale": 0.5, "flag": False, "mode": 5, "opt": [1, 2]}
    assert check_param_type("toy", "mode", 1.5, "a") == 1.5


@pytest.mark.parametrize("value", [1.5, True, "1"])
def test_noisy_oracle_seed_must_be_an_integer(value):
    """The issue: `--param seed=1.5` / `seed=true` used to run as seed 1."""
    with pytest.raises(TrackerError, match=r"tracker 'noisy-oracle': parameter seed must be an integer"):
        make_tracker("noisy-oracle", seed=value)
    assert make_tracker("noisy-oracle", seed=1).params["seed"] == 1
    assert make_tracker("noisy-oracle", sigma_deg=2).params["sigma_deg"] == 2


def test_every_builtin_tracker_constructs_with_its_defaults_and_fixed_params():
    for name in tracker_names():
        entry = tracker_entry(name)
        t = make_tracker(name)
        for k, v in entry.fixed.items():
            assert t.params[k] == v, (name, k)
        # every default passes its own check (the defaults are their own types)
        for k, v in entry.defaults.items():
            check_param_type(name, k, v, entry.cls.defaults[k])


def test_liu2011_int_parameter_fails_in_the_base_check_with_one_tracker_error():
    entry = tracker_entry("liu2011")
    key = next(k for k, v in entry.cls.defaults.items() if isinstance(v, int) and not isinstance(v, bool))
    with pytest.raises(TrackerError, match=rf"tracker 'liu2011': parameter {key} must be an integer"):
        make_tracker("liu2011", **{key: 1.5})
