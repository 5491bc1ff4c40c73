"""The Mitsuba variant: ``cuda_ad_rgb`` where a CUDA GPU works, else ``llvm_ad_rgb`` (else
``scalar_rgb``), ``MHHI_MITSUBA_VARIANT`` overriding, all in
:func:`mhhi.synth.mitsuba_variant.choose_variant`; the variant recorded in a sequence's notes.

Which variants work is monkeypatched (the probe and the GPU driver's device node), so the choice
is tested on a machine without a GPU; the GPU test renders on the GPU and skips without one."""
import os
import subprocess
import sys

import numpy as np
import pytest

from mhhi.synth import mitsuba_variant as mv


@pytest.fixture
def variants(monkeypatch):
    """``set_working(*names, gpu=True)``: only those variants pass the probe, the GPU driver's node
    exists iff ``gpu``; returns the list of probed variants (in probe order)."""
    probed: list[str] = []
    real_exists = os.path.exists

    def set_working(*names, gpu=True):
        def probe(v, timeout=120.0):
            probed.append(v)
            return (v in names), ("" if v in names else f"{v} does not work (monkeypatched)")

        monkeypatch.setattr(mv, "probe_variant", probe)
        monkeypatch.setattr(mv.os.path, "exists", lambda p: gpu if p == "/dev/nvidiactl" else real_exists(p))
        mv.choose_variant.cache_clear()
        return probed

    monkeypatch.delenv("MHHI_MITSUBA_VARIANT", raising=False)
    yield set_working
    mv.choose_variant.cache_clear()


def test_cuda_is_chosen_when_a_gpu_works(variants):
    probed = variants("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb", gpu=True)
    assert mv.choose_variant() == "cuda_ad_rgb"
    assert probed == ["cuda_ad_rgb"]


def test_llvm_without_a_gpu_and_cuda_is_not_even_probed(variants):
    probed = variants("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb", gpu=False)
    assert mv.choose_variant() == "llvm_ad_rgb"
    assert probed == ["llvm_ad_rgb"]


def test_llvm_when_the_gpu_driver_is_there_but_cuda_fails(variants):
    probed = variants("llvm_ad_rgb", "scalar_rgb", gpu=True)
    assert mv.choose_variant() == "llvm_ad_rgb"
    assert probed == ["cuda_ad_rgb", "llvm_ad_rgb"]


def test_scalar_with_one_line_when_nothing_else_works(variants, capsys):
    variants("scalar_rgb", gpu=True)
    assert mv.choose_variant() == "scalar_rgb"
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cuda_ad_rgb" in err[0] and "llvm_ad_rgb" in err[0]


def test_environment_overrides_the_choice(variants, monkeypatch):
    variants("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb", gpu=True)
    monkeypatch.setenv("MHHI_MITSUBA_VARIANT", "llvm_ad_rgb")
    assert mv.choose_variant() == "llvm_ad_rgb"
    mv.choose_variant.cache_clear()
    monkeypatch.setenv("MHHI_MITSUBA_VARIANT", "scalar_rgb")
    assert mv.choose_variant() == "scalar_rgb"


def test_overriding_with_a_variant_that_does_not_work_is_an_error(variants, monkeypatch):
    variants("llvm_ad_rgb", "scalar_rgb", gpu=False)
    monkeypatch.setenv("MHHI_MITSUBA_VARIANT", "cuda_ad_rgb")
    with pytest.raises(RuntimeError, match="cuda_ad_rgb does not work here"):
        mv.choose_variant()


def test_the_sequence_notes_name_the_variant(variants):
    from mhhi.synth import pipeline

    variants("cuda_ad_rgb", "llvm_ad_rgb", gpu=True)
    note = pipeline._render_note(pipeline.SynthConfig(spp=4, denoise=True, integrator="direct"))
    assert note == "rendered with Mitsuba cuda_ad_rgb at 4 spp, direct integrator, denoised with OIDN (high)"
    mv.choose_variant.cache_clear()
    variants("llvm_ad_rgb", gpu=False)
    assert pipeline._render_note(pipeline.SynthConfig()) == "rendered with Mitsuba llvm_ad_rgb at 16 spp"


# --------------------------------------------------------------------------- on a GPU

_RENDER = r"""
import sys, numpy as np
from mhhi.rig import rig_preset
from mhhi.synth import pipeline
from mhhi.synth.render import Renderer, _mitsuba
mi, _ = _mitsuba()
assert mi.variant() == sys.argv[1], mi.variant()
cfg = pipeline.SynthConfig(preset="tiny")
actors = pipeline.generate_actors(pipeline.SynthConfig(preset="tiny", actor_faces=5000, texture_size=256))
r = Renderer(cfg.rig(), actors)
img = np.stack(r.render_colors_linear(spp=64, seed=3))
lab = np.stack([x["person"] for x in r.render_all_labels()])
np.savez(sys.argv[2], img=img, lab=lab)
"""


def _cuda_works() -> bool:
    if not os.path.exists("/dev/nvidiactl"):
        return False
    return mv.probe_variant("cuda_ad_rgb", timeout=300)[0]


@pytest.mark.slow
@pytest.mark.skipif(not _cuda_works(), reason="no CUDA GPU here (cuda_ad_rgb does not render)")
def test_cuda_renders_the_same_scene_as_llvm(tmp_path):
    """The same scene on the GPU and the CPU: the same labels (up to a few edge pixels) and the
    same mean colour (path-tracing noise apart: another random-number stream)."""
    out = {}
    for v in ("cuda_ad_rgb", "llvm_ad_rgb"):
        f = tmp_path / f"{v}.npz"
        env = dict(os.environ, MHHI_MITSUBA_VARIANT=v)
        r = subprocess.run([sys.executable, "-c", _RENDER, v, str(f)], env=env, capture_output=True, text=True,
                           timeout=900)
        assert r.returncode == 0, r.stderr[-2000:]
        out[v] = np.load(f)
    a, b = out["cuda_ad_rgb"], out["llvm_ad_rgb"]
    assert np.mean(a["lab"] != b["lab"]) < 1e-3
    assert abs(a["img"].mean() - b["img"].mean()) < 0.01 * b["img"].mean()
