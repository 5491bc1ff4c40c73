"""SequenceWriter's refusal of an existing sequence made with other settings names the keys that
differ (nested keys dotted) and the flag that replaces it; nothing is rendered here."""
from __future__ import annotations

import re

import pytest

from mhhi.rig import rig_preset
from mhhi.sequence_meta import GeneratorInfo, SequenceError, SequenceMeta
from mhhi.sequence_writer import SequenceWriter


def _rig():
    return rig_preset("tiny", n_cameras=2)


def _meta(rig, seed=0, noise=0.01, **kw):
    config = {"preset": "tiny", "seed": seed, "camera_effects": {"noise": noise, "blur": 0.0}, "frames": [0, 1]}
    d = dict(name="unit", fps=44.0, n_frames=2, cameras=rig.names, actors=("A", "B"), has_ground_truth=True,
             generator=GeneratorInfo("tests", "1", config, seed))
    d.update(kw)
    return SequenceMeta(**d)


def _refusal(path, meta, rig) -> str:
    with pytest.raises(SequenceError) as e:
        SequenceWriter(path, meta, rig)
    return str(e.value)


def test_the_refusal_names_only_the_keys_that_differ_with_old_and_new_values(tmp_path):
    rig = _rig()
    SequenceWriter(tmp_path / "s", _meta(rig), rig)
    msg = _refusal(tmp_path / "s", _meta(rig, seed=1, noise=0.02), rig)
    assert msg.startswith(f"{tmp_path / 's'}: already holds a sequence")
    assert "generator.seed: 0 -> 1" in msg
    assert "generator.config.seed: 0 -> 1" in msg
    assert "generator.config.camera_effects.noise: 0.01 -> 0.02" in msg
    # keys that agree are not dumped: no full configuration in the message
    assert "preset" not in msg and "blur" not in msg and "fps" not in msg and "created" not in msg
    assert len(re.findall(r" -> ", msg)) == 3


def test_the_refusal_says_which_flag_replaces_the_sequence(tmp_path):
    rig = _rig()
    SequenceWriter(tmp_path / "s", _meta(rig), rig)
    msg = _refusal(tmp_path / "s", _meta(rig, fps=25.0), rig)
    assert "fps: 44.0 -> 25.0" in msg
    assert "rerun with --overwrite to replace it" in msg.lower() and "overwrite=True in Python" in msg
    assert "Pass overwrite=True" not in msg


def test_added_and_removed_keys_read_absent_and_long_values_are_shortened(tmp_path):
    rig = _rig()
    old = _meta(rig)
    SequenceWriter(tmp_path / "s", old, rig)
    cfg = {k: v for k, v in old.generator.config.items() if k != "frames"}
    cfg["extra"] = "x" * 200
    new = _meta(rig, generator=GeneratorInfo("tests", "1", cfg, 0))
    msg = _refusal(tmp_path / "s", new, rig)
    assert "generator.config.frames: [0, 1] -> (absent)" in msg
    line = next(p for p in msg.split("; ") if "generator.config.extra" in p)
    assert line.startswith("generator.config.extra: (absent) -> 'xxx") and "..." in line and len(line) < 120


def test_the_refusal_touches_nothing_and_overwrite_replaces(tmp_path):
    rig = _rig()
    SequenceWriter(tmp_path / "s", _meta(rig), rig)
    before = (tmp_path / "s" / "meta.json").read_bytes()
    _refusal(tmp_path / "s", _meta(rig, seed=3), rig)
    assert (tmp_path / "s" / "meta.json").read_bytes() == before
    w = SequenceWriter(tmp_path / "s", _meta(rig, seed=3), rig, overwrite=True)
    assert not w.resumed and SequenceMeta.load(tmp_path / "s").generator.seed == 3
    # the same settings resume without complaint
    assert SequenceWriter(tmp_path / "s", _meta(rig, seed=3), rig).resumed


def _mhhi(*args):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    return subprocess.run([sys.executable, "-m", "mhhi", *args], capture_output=True, text=True, timeout=600, cwd=root)


def _cheap_config(tmp_path):
    """A `mhhi synth --config` of the cheapest sequence: two frames, two cameras, small actors."""
    import json

    p = tmp_path / "cfg.json"
    p.write_text(json.dumps(dict(preset="tiny", n_frames=2, spp=1, n_cameras=2, actor_faces=5000, texture_size=64)))
    return str(p)


def test_mhhi_synth_refuses_another_sequence_in_out_naming_the_flag(tmp_path):
    rig = _rig()
    SequenceWriter(tmp_path / "s", _meta(rig), rig)
    before = (tmp_path / "s" / "meta.json").read_bytes()
    r = _mhhi("synth", "--config", _cheap_config(tmp_path), "--workers", "1", "--out", str(tmp_path / "s"))
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.startswith(f"mhhi synth: {tmp_path / 's'}: already holds a sequence")
    assert "Rerun with --overwrite to replace it" in r.stderr and "generator.name: 'tests' -> 'mhhi.synth'" in r.stderr
    assert "Traceback" not in r.stderr and (tmp_path / "s" / "meta.json").read_bytes() == before


@pytest.mark.slow
def test_mhhi_synth_overwrite_replaces_a_sequence_made_with_another_seed(tmp_path):
    out = str(tmp_path / "s")
    common = ("synth", "--config", _cheap_config(tmp_path), "--workers", "1", "--out", out)
    assert _mhhi(*common).returncode == 0
    r = _mhhi(*common, "--seed", "1")
    assert r.returncode == 2 and "generator.seed: 0 -> 1" in r.stderr and "--overwrite" in r.stderr
    r = _mhhi(*common, "--seed", "1", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert SequenceMeta.load(tmp_path / "s").generator.seed == 1
