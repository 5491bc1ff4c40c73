"""Choosing Mitsuba's variant: ``cuda_ad_rgb`` on a GPU, ``llvm_ad_rgb`` where Dr.Jit's LLVM
backend works, ``scalar_rgb`` otherwise.

Dr.Jit's LLVM backend needs libLLVM >= 16; with Debian 12's LLVM 15 it aborts the whole
process inside the first kernel ("LLVM ERROR: Cannot select ... fminimum"). So the
backends are probed in a *subprocess* that renders a tiny scene; a crash there costs
nothing here. The result is cached for the process. When falling back to ``scalar_rgb``
one clear line says why and how to fix it.
"""
from __future__ import annotations

import functools
import os
import subprocess
import sys

PREFERENCE = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")

_PROBE = r"""
import sys
import mitsuba as mi
mi.set_variant(sys.argv[1])
scene = mi.load_dict({"type": "scene", "i": {"type": "path"}, "s": {"type": "sphere"}, "e": {"type": "constant"}})
sensor = mi.load_dict({"type": "perspective", "film": {"type": "hdrfilm", "width": 4, "height": 4},
    "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0])})
img = mi.render(scene, sensor=sensor, spp=2)
import numpy as np
assert np.isfinite(np.array(img)).all()
print("ok")
"""


def probe_variant(variant: str, timeout: float = 120.0) -> tuple[bool, str]:
    """Render a 4x4 test image with ``variant`` in a subprocess. Returns (works, reason)."""
    try:
        r = subprocess.run([sys.executable, "-c", _PROBE, variant], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return False, f"probe of {variant} timed out after {timeout:.0f} s"
    if r.returncode == 0 and "ok" in r.stdout:
        return True, ""
    tail = (r.stderr or r.stdout).strip().splitlines()
    return False, tail[-1] if tail else f"exit code {r.returncode}"


@functools.lru_cache(maxsize=None)
def choose_variant(requested: str | None = None) -> str:
    """The variant to render with. ``requested`` (or env ``MHHI_MITSUBA_VARIANT``) forces one;
    otherwise the first working one of :data:`PREFERENCE` (CUDA only where a GPU driver is
    present)."""
    requested = requested or os.environ.get("MHHI_MITSUBA_VARIANT") or None
    if requested:
        if requested not in PREFERENCE:
            raise ValueError(f"Mitsuba variant must be one of {PREFERENCE}, got {requested!r}")
        ok, why = probe_variant(requested)
        if not ok:
            raise RuntimeError(f"Mitsuba variant {requested} does not work here: {why}")
        return requested
    reasons = []
    for v in PREFERENCE[:-1]:
        if v.startswith("cuda") and not os.path.exists("/dev/nvidiactl"):
            continue
        ok, why = probe_variant(v)
        if ok:
            return v
        reasons.append(f"{v}: {why}")
    print(
        "mhhi: Mitsuba falls back to the slow scalar_rgb variant ("
        + "; ".join(reasons)
        + "); install libLLVM >= 16 (Debian: apt-get install libllvm19) for llvm_ad_rgb",
        file=sys.stderr,
    )
    return "scalar_rgb"
