"""Calibration error (``SynthConfig.calibration_error``): the perturbation model reaches its
reprojection-RMS target, is seeded, is off by default, round-trips through the writer and reader
(estimate in calibration/, truth in gt/calibration/), and ``mhhi inspect`` reports it."""
from __future__ import annotations

import io
import json
import subprocess
import sys

import numpy as np
import pytest

from mhhi.calibration_compare import capture_volume_points, reprojection_rms
from mhhi.markers import N_MARKERS
from mhhi.rig import rig_preset
from mhhi.sequence import Sequence
from mhhi.sequence_meta import SequenceMeta
from mhhi.sequence_validate import inspect_sequence, validate_sequence
from mhhi.sequence_writer import SequenceWriter
from mhhi.skeleton import N_DOFS, N_JOINTS
from mhhi.synth.calibration_error import PAPER_WIDTH_PX, error_shape, perturb_rig
from mhhi.synth.config import ConfigError, SynthConfig
from mhhi.synth import rig_config


@pytest.mark.parametrize("preset", ["studio", "small"])  # 1296 px and 324 px wide
@pytest.mark.parametrize("rms_px", [0.1, 0.3, 1.0])
def test_each_camera_reaches_the_target_rms_scaled_with_its_width(preset, rms_px):
    rig = rig_preset(preset)
    est = perturb_rig(rig, rms_px, seed=3)
    rms = reprojection_rms(rig, est)
    target = rms_px * rig[0].width / PAPER_WIDTH_PX
    assert np.all(np.abs(rms - target) <= 0.01 * target), (rms, target)


def test_every_parameter_group_is_perturbed():
    rig = rig_preset("small", n_cameras=2)
    est = perturb_rig(rig, 0.3, seed=0)
    for c, e in zip(rig, est):
        assert e.K[0, 0] != c.K[0, 0] and e.K[1, 1] != c.K[1, 1] and e.K[0, 0] / c.K[0, 0] != e.K[1, 1] / c.K[1, 1]
        assert np.all(e.K[:2, 2] != c.K[:2, 2])
        assert np.all(e.dist[:2] != c.dist[:2]) and np.all(e.dist[2:] == c.dist[2:])
        assert not np.allclose(e.R, c.R, atol=1e-12) and np.allclose(e.R @ e.R.T, np.eye(3))
        assert 0 < np.linalg.norm(e.center - c.center) < 0.05  # metres: a calibration's error, not a new camera
        assert (e.name, e.width, e.height) == (c.name, c.width, c.height)


def test_seeded_same_seed_same_files_other_seed_other_perturbation(tmp_path):
    from mhhi.calibration_io import write_easymocap

    rig = rig_preset("tiny")
    for name, seed in (("a", 4), ("b", 4), ("c", 5)):
        write_easymocap(perturb_rig(rig, 0.3, seed), tmp_path / name)
    for f in ("intri.yml", "extri.yml"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
    assert (tmp_path / "a" / "extri.yml").read_bytes() != (tmp_path / "c" / "extri.yml").read_bytes()
    # cameras of one rig get different draws (the camera index seeds them too)
    assert not np.allclose(error_shape(4, 0)["focal"], error_shape(4, 1)["focal"])


def test_capture_volume_names_still_work_from_rig_config():
    assert rig_config.capture_volume_points is capture_volume_points
    assert capture_volume_points().shape == (7 * 7 * 5, 3)


# --------------------------------------------------------------------------- config


def test_off_by_default_saves_the_config_as_before():
    cfg = SynthConfig(preset="tiny")
    assert cfg.calibration_error is None and "calibration_error" not in cfg.to_dict()
    rig = cfg.rig()
    assert cfg.estimated_rig(rig) is rig


def test_config_round_trips_and_uses_its_seed(tmp_path):
    cfg = SynthConfig(preset="tiny", seed=9, calibration_error={"rms_px": 0.5})
    assert cfg.to_dict()["calibration_error"] == {"rms_px": 0.5}
    back = SynthConfig.load(cfg.save(tmp_path / "c.json"))
    assert back == cfg
    rig = cfg.rig()
    assert cfg.estimated_rig(rig) == perturb_rig(rig, 0.5, 9)
    own = SynthConfig(preset="tiny", seed=9, calibration_error={"rms_px": 0.5, "seed": 2})
    assert own.estimated_rig(rig) == perturb_rig(rig, 0.5, 2)


@pytest.mark.parametrize("value, names", [
    ({"rms_px": float("nan")}, "calibration_error.rms_px"), ({"rms_px": -1.0}, "calibration_error.rms_px"),
    ({"rms_px": True}, "calibration_error.rms_px"), ({}, "calibration_error"), (0.3, "calibration_error"),
    ({"rms_px": 0.3, "sigma": 1}, "calibration_error"), ({"rms_px": 0.3, "seed": 1.5}, "calibration_error.seed"),
])
def test_bad_calibration_error_names_the_key(value, names):
    # ({"rms_px": 0} is valid: the exact calibration at any level, test_camera_pipeline.py)
    with pytest.raises(ConfigError, match=names.replace(".", r"\.")):
        SynthConfig(calibration_error=value)


# --------------------------------------------------------------------------- writer / reader / inspect


def _write(path, rig, true_rig=None):
    meta = SequenceMeta(name="ce", fps=44, n_frames=1, cameras=rig.names, actors=[], has_ground_truth=True,
                        streams=["images", "gt/frames"])
    w = SequenceWriter(path, meta, rig, true_rig=true_rig)
    for c, cam in enumerate(rig):
        w.write_image(c, 0, np.zeros((cam.height, cam.width, 3), np.uint8))
    w.write_gt_frame(0, poses=np.zeros((0, N_DOFS)), joints=np.zeros((0, N_JOINTS, 3)),
                     markers=np.zeros((0, N_MARKERS, 3)), marker_visible=np.zeros((len(rig), 0, N_MARKERS), bool))
    w.write_markers_json([])
    w.finalize(deep=True)
    return path


def test_writer_and_reader_round_trip_estimate_and_truth(tmp_path):
    rig = rig_preset("tiny", n_cameras=2)
    est = perturb_rig(rig, 0.3, 1)
    seq = Sequence.open(_write(tmp_path / "s", est, true_rig=rig))
    assert seq.gt.calibration == rig
    assert seq.rig == est
    assert validate_sequence(seq.path, deep=True).ok
    out = io.StringIO()
    assert inspect_sequence(seq.path, deep=True, file=out) == 0
    line = [ln for ln in out.getvalue().splitlines() if ln.startswith("calibration ")]
    rms = reprojection_rms(rig, est)
    assert line == [f"calibration   estimate: reprojection RMS to gt/calibration over the capture volume "
                    f"{rms.mean():.3g} px mean, {rms.max():.3g} px worst ({rig.names[int(np.argmax(rms))]})"]


def test_exact_calibration_writes_no_truth_and_no_inspect_line(tmp_path):
    rig = rig_preset("tiny", n_cameras=2)
    seq = Sequence.open(_write(tmp_path / "s", rig))
    assert not (seq.path / "gt" / "calibration").exists() and seq.gt.calibration is None
    out = io.StringIO()
    inspect_sequence(seq.path, file=out)
    assert "calibration   " not in out.getvalue()


def test_validator_names_a_truth_that_disagrees(tmp_path):
    from mhhi.calibration_io import write_easymocap

    rig = rig_preset("tiny", n_cameras=2)
    path = _write(tmp_path / "s", perturb_rig(rig, 0.3, 1), true_rig=rig)
    write_easymocap(rig.scaled(2.0), path / "gt" / "calibration")  # other image sizes
    rep = validate_sequence(path)
    assert not rep.ok and "gt/calibration/intri.yml" in rep.format() and "192x144" in rep.format()
    (path / "gt" / "calibration" / "extri.yml").unlink()
    rep = validate_sequence(path)
    assert not rep.ok and "gt/calibration/extri.yml" in rep.format()


def test_writer_refuses_truth_without_ground_truth(tmp_path):
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name="ce", fps=44, n_frames=1, cameras=rig.names, actors=[])
    with pytest.raises(ValueError, match="has_ground_truth"):
        SequenceWriter(tmp_path / "s", meta, rig, true_rig=rig)


# --------------------------------------------------------------------------- end to end


@pytest.mark.slow
def test_mhhi_synth_with_calibration_error_renders_with_the_true_cameras(tmp_path):
    base = {"preset": "tiny", "n_frames": 2, "spp": 2, "actor_faces": 5000, "texture_size": 256}
    runs = {}
    for name, extra in (("est", {"calibration_error": {"rms_px": 0.3}}), ("exact", {})):
        (tmp_path / f"{name}.json").write_text(json.dumps({**base, **extra}))
        r = subprocess.run([sys.executable, "-m", "mhhi", "synth", "--config", str(tmp_path / f"{name}.json"),
                            "--out", str(tmp_path / name), "--workers", "1"], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout + r.stderr
        runs[name] = tmp_path / name
    r = subprocess.run([sys.executable, "-m", "mhhi", "inspect", str(runs["est"]), "--deep"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "reprojection RMS to gt/calibration over the capture volume 0.0222 px mean" in r.stdout
    est, exact = Sequence.open(runs["est"]), Sequence.open(runs["exact"])
    assert est.gt.calibration == exact.rig and est.rig != exact.rig and exact.gt.calibration is None
    assert est.rig == perturb_rig(exact.rig, 0.3, 0)
    # the images and every ground-truth file are those of the exact calibration's sequence
    files = sorted(p.relative_to(runs["exact"]) for p in runs["exact"].rglob("*")
                   if p.is_file() and p.parts[len(runs["exact"].parts)] in ("images", "silhouettes", "gt", "backgrounds"))
    assert files and all((runs["est"] / f).read_bytes() == (runs["exact"] / f).read_bytes() for f in files)
