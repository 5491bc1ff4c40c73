"""The synthesizer's configuration (mhhi.synth.config): validation naming the key, the JSON
round trip through a file, and the command line becoming a config."""
import json

import pytest

from mhhi.synth.config import ConfigError, SynthConfig


def test_config_round_trip_json_file_and_unknown_key(tmp_path):
    cfg = SynthConfig(preset="tiny", interaction="hug", interaction_params={"strength": 0.5}, seed=3,
                      actor_shapes=({"height": 1.7}, None), sensor_noise_sigma=2.0)
    assert SynthConfig.from_dict(cfg.to_dict()) == cfg
    p = tmp_path / "c.json"
    cfg.save(p)
    assert SynthConfig.load(p) == cfg
    assert SynthConfig.load(p, seed=9, spp=None).seed == 9
    with pytest.raises(ConfigError, match="'frames'"):
        SynthConfig.from_dict({"preset": "tiny", "frames": 3})
    p.write_text(json.dumps({"colour": 1}))
    with pytest.raises(ConfigError, match="c.json.*'colour'"):
        SynthConfig.load(p)
    with pytest.raises(ConfigError, match="preset"):
        SynthConfig(preset="huge")
    assert SynthConfig(preset="paper").rig()[0].width == 1296 and SynthConfig(preset="small").fps == 44


def test_cli_arguments_become_a_config(tmp_path):
    from mhhi.app.cli import build_parser
    from mhhi.app.synth_cmd import config_from_args

    p = tmp_path / "c.json"
    SynthConfig(preset="tiny", spp=2, seed=1).save(p)
    args = build_parser().parse_args(["synth", "--out", "x", "--config", str(p), "--seed", "5", "--frames", "4",
                                      "--bvh", "a.bvh", "b.bvh"])
    cfg = config_from_args(args)
    assert (cfg.preset, cfg.spp, cfg.seed, cfg.n_frames, cfg.interaction) == ("tiny", 2, 5, 4, "bvh")
    assert cfg.interaction_params["files"] == ["a.bvh", "b.bvh"]


@pytest.mark.parametrize("key, value", [
    ("n_frames", 0), ("spp", 0), ("seed", 1.5), ("actor_faces", True), ("n_cameras", 0), ("plate_spp", 0),
    ("sensor_noise_sigma", -1.0), ("bg_threshold", float("nan")), ("image_ext", "tif"), ("distortion", [0.1, 0.2]),
    ("interaction", ""), ("interaction_params", [1]), ("actor_seeds", (1, 2, 3)),
])
def test_bad_value_is_refused_naming_its_key(key, value):
    with pytest.raises(ConfigError) as e:
        SynthConfig(**{key: value})
    assert key in str(e.value), str(e.value)


def test_n_cameras_beyond_the_preset_is_refused():
    with pytest.raises(ConfigError, match="n_cameras=5.*4 cameras"):
        SynthConfig(preset="tiny", n_cameras=5).rig()
