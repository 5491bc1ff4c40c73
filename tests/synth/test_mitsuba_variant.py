"""Variant choice: the LLVM probe runs in a subprocess, so a broken libLLVM cannot crash us."""
import pytest

from mhhi.synth.mitsuba_variant import choose_variant, probe_variant


def test_scalar_always_works():
    ok, why = probe_variant("scalar_rgb")
    assert ok, why


def test_broken_llvm_falls_back_to_scalar_with_one_clear_line(monkeypatch, capsys, tmp_path):
    fake = tmp_path / "libLLVM-99.so"
    fake.write_bytes(b"not a library")
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(fake))
    monkeypatch.delenv("MHHI_MITSUBA_VARIANT", raising=False)
    choose_variant.cache_clear()
    try:
        assert choose_variant() == "scalar_rgb"
    finally:
        choose_variant.cache_clear()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scalar_rgb" in err[0] and "libllvm19" in err[0]


def test_unknown_variant_is_an_error():
    with pytest.raises(ValueError, match="Mitsuba variant must be one of"):
        choose_variant("gpu_rgb")


def _llvm_installed():
    import re
    import subprocess

    try:
        out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    except OSError:
        return False
    return any(int(v) >= 16 for v in re.findall(r"libLLVM(?:-|\.so\.)(\d+)", out))


@pytest.mark.skipif(not _llvm_installed(), reason="no libLLVM >= 16 on this machine (make install adds it as root on Debian)")
def test_llvm_variant_chosen_when_libllvm_is_installed(monkeypatch):
    monkeypatch.delenv("MHHI_MITSUBA_VARIANT", raising=False)
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    choose_variant.cache_clear()
    try:
        assert choose_variant() in ("llvm_ad_rgb", "cuda_ad_rgb")
    finally:
        choose_variant.cache_clear()
