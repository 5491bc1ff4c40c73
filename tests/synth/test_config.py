"""The synthesizer's configuration (mhhi.synth.config): validation naming the key, the JSON
round trip through a file, and the command line becoming a config."""
import json

import numpy as np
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


# --------------------------------------------------------------------------- a calibrated rig instead of the preset


def _portrait_rig():
    """Two portrait cameras (48x64, fx != fy, radial and tangential distortion) looking at the volume."""
    from mhhi.camera import Camera
    from mhhi.rig import Rig

    cams = []
    for i, eye in enumerate([(4.0, -1.0, 1.6), (-1.0, 4.0, 1.2)]):
        c = Camera.look_at(f"p{i}", eye, (0.0, 0.0, 1.0), width=48, height=64, fov_x_deg=50.0)
        K = c.K.copy()
        K[1, 1] *= 1.04
        K[0, 2] += 0.7
        cams.append(Camera(c.name, K, [-0.12, 0.03, 0.0015, -0.001, 0.0], c.R, c.t, 48, 64))
    return Rig(cams)


def test_a_calibration_file_is_embedded_and_round_trips(tmp_path):
    from mhhi.calibration_io import write_pose2sim

    rig = _portrait_rig()
    write_pose2sim(rig, tmp_path / "Calib.toml")
    cfg = SynthConfig(preset="tiny", calibration=str(tmp_path / "Calib.toml"))
    assert cfg.rig().allclose(rig, atol=1e-14) and cfg.fps == 44.0
    assert cfg.calibration_source == str(tmp_path / "Calib.toml") and cfg.sequence_name == "handshake-rig-s0"
    d = cfg.to_dict()
    assert d["calibration"] == cfg.rig().to_dict() and "world_transform" not in d
    (tmp_path / "Calib.toml").unlink()  # the saved config no longer needs the file
    cfg.save(tmp_path / "c.json")
    assert SynthConfig.load(tmp_path / "c.json") == cfg
    # a relative path in a config file is read relative to that file
    write_pose2sim(rig, tmp_path / "Calib.toml")
    (tmp_path / "rel.json").write_text(json.dumps({"preset": "tiny", "calibration": "Calib.toml"}))
    assert SynthConfig.load(tmp_path / "rel.json").rig().allclose(rig, atol=1e-14)


def test_preset_configs_save_without_the_calibration_keys():
    d = SynthConfig(preset="tiny").to_dict()
    assert not {"calibration", "calibration_source", "world_transform", "calibration_error", "wardrobe"} & set(d)
    # the keys of before, then the realism level (always saved: it says which files are which)
    assert list(d)[-2:] == ["image_ext", "realism"] and d["realism"] == "clean"


@pytest.mark.parametrize("kw, match", [
    (dict(n_cameras=1), "n_cameras is given with a calibration"),
    (dict(distortion=[0.1, 0, 0, 0, 0]), "distortion is given with a calibration"),
    (dict(world_transform={"up": "w"}), "world_transform.up"),
    (dict(world_transform={"floor": "high"}), "world_transform.floor"),
    (dict(world_transform={"tilt": 1}), "unknown keys"),
    (dict(calibration={"cameras": [{"name": "x"}]}), "calibration: cameras"),
    (dict(calibration=[1]), "calibration must be"),
])
def test_bad_calibration_keys_are_refused(kw, match):
    base = {"calibration": _portrait_rig().to_dict()}
    with pytest.raises(ConfigError, match=match):
        SynthConfig(preset="tiny", **{**base, **kw})


def test_world_transform_is_the_stated_4x4():
    import numpy as np

    from mhhi.synth.rig_config import UP_AXES, world_transform_matrix

    for up, A in UP_AXES.items():
        assert np.allclose(A @ A.T, np.eye(3)) and np.isclose(np.linalg.det(A), 1.0)
        axis = np.zeros(3)
        axis["xyz".index(up[-1])] = -1.0 if up.startswith("-") else 1.0
        assert np.allclose(A @ axis, [0, 0, 1]), up
    rig = _portrait_rig()
    # the same studio written in a Y-up world with its floor at y = 0.3
    T = world_transform_matrix("y", 0.3)
    Tinv = np.linalg.inv(T)
    from mhhi.camera import Camera
    from mhhi.rig import Rig

    # x_cam = R (T X_file) + t: the file's camera is R T[:3, :3], R T[:3, 3] + t
    yup = Rig([Camera(c.name, c.K, c.dist, c.R @ T[:3, :3], c.R @ T[:3, 3] + c.t, c.width, c.height) for c in rig])
    cfg = SynthConfig(preset="tiny", calibration=yup.to_dict(), world_transform={"up": "y", "floor": 0.3})
    assert cfg.rig().allclose(rig, atol=1e-12)
    X = np.array([[0.2, -0.1, 1.0], [0.0, 0.0, 0.0]])  # suite frame
    X_file = (Tinv @ np.c_[X, np.ones(2)].T).T[:, :3]
    assert np.allclose(X_file[1], [0.0, 0.3, 0.0])  # the origin of the floor is at y = 0.3 in the file
    assert np.allclose(cfg.rig().project(X), yup.project(X_file))


def test_a_camera_looking_away_is_named():
    from mhhi.camera import Camera
    from mhhi.rig import Rig

    rig = _portrait_rig()
    away = Camera.look_at("away", (5.0, 5.0, 1.5), (10.0, 10.0, 1.5), width=48, height=64, fov_x_deg=50.0)
    cfg = SynthConfig(preset="tiny", calibration=Rig([*rig, away]).to_dict(), calibration_source="studio.toml")
    with pytest.raises(ConfigError, match=r"studio.toml.*\['away'\] see none of the capture volume"):
        cfg.rig()
    # a camera beside the volume looking along the floor outwards, and one below the floor looking down
    side = Camera.look_at("side", (0.0, -1.8, 1.0), (0.0, -8.0, 1.0), width=48, height=64, fov_x_deg=50.0)
    under = Camera.look_at("under", (0.0, 0.0, -1.0), (0.3, 0.0, -5.0), width=48, height=64, fov_x_deg=50.0)
    with pytest.raises(ConfigError, match=r"\['side', 'under'\]"):
        SynthConfig(preset="tiny", calibration=Rig([side, *rig, under]).to_dict()).rig()
    # one below the floor looking up at the volume would film it through the floor: a sign error
    below = Camera.look_at("below", (0.0, -4.0, -1.0), (0.0, 0.0, 1.0), width=48, height=64, fov_x_deg=50.0)
    assert np.any(below.visible(np.array([[0.0, 0.0, 1.0]])))
    with pytest.raises(ConfigError, match=r"\['below'\] see none of the capture volume .* or stand below the floor"):
        SynthConfig(preset="tiny", calibration=Rig([*rig, below]).to_dict()).rig()


def test_rig_option_and_a_sequence_meta_become_a_config(tmp_path):
    from mhhi.app.cli import build_parser
    from mhhi.app.synth_cmd import config_from_args
    from mhhi.calibration_io import write_easymocap

    write_easymocap(_portrait_rig(), tmp_path / "calib")
    args = build_parser().parse_args(["synth", "--out", "x", "--preset", "tiny", "--rig", str(tmp_path / "calib")])
    cfg = config_from_args(args)
    assert cfg.rig().allclose(_portrait_rig(), atol=1e-12) and cfg.calibration_source == str(tmp_path / "calib")
    meta = {"format": "mhhi-sequence", "generator": {"name": "mhhi.synth", "config": {
        **cfg.to_dict(), "motion": {"source": "mhhi.synth.interactions:handshake", "sha256": "0"}}}}
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    assert SynthConfig.load(tmp_path / "meta.json") == cfg
    meta["generator"]["config"]["motion"]["source"] = "given"
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ConfigError, match="cannot be regenerated"):
        SynthConfig.load(tmp_path / "meta.json")
