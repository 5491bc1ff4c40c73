"""Benchmark (``make bench``): one frame of the full reference tracker ``liu2011`` (paper
sections 4-5) on the ``paper`` preset (12 cameras at 1296x972) and on ``small`` (12 x
324x243), split by stage (the tracker's own timings: ``silhouettes`` (reading, completion and refinement),
``seg_*`` segmentation stages, ``depth``, ``contours``, ``sift``, ``pose_local``, ``pose_global``,
``consistency``, ``texture``, ``surface``), with ``segmentation``, the sum of the ``seg_*``
stages (all of section 4 and the contour labelling), and ``total``, the whole ``step`` (reading
the frame's images included). The stages and the profile are in docs/performance.md.

Input: a synthesized 2-frame handshake (4 spp; the timing does not depend on image noise).
Each round starts the tracker on frame 0 (learning the appearance) and times ``step(1)``.
``test_liu2011_frame_before_and_after_windows`` times the same step with the full-image code of
before issue 25 and with today's, interleaved, and reports their ratio (the same poses).
"""
import time

import numpy as np
import pytest

PRESETS = ("paper", "small")


@pytest.fixture(scope="module", autouse=True)
def _only_timed(request):
    opt = request.config.getoption
    if opt("benchmark_disable", False) and not opt("benchmark_enable", False):
        pytest.skip("tracker benchmarks only run timed (make bench)")


@pytest.fixture(scope="module", params=PRESETS)
def sequence(request, tmp_path_factory):
    from mhhi.sequence import Sequence
    from mhhi.synth.pipeline import SynthConfig, synthesize

    cfg = SynthConfig(preset=request.param, interaction="handshake", seed=4, n_frames=2, spp=4, plate_spp=4,
                      name=f"bench-track-{request.param}")
    return request.param, Sequence.open(synthesize(cfg, tmp_path_factory.mktemp("trk") / "seq", progress=False))


def _after_frame0(seq):
    """A fresh ``liu2011`` started on frame 0 with the true poses and stepped once (the
    appearance learnt), ready for the timed ``step(1)``."""
    from mhhi.tracker.registry import make_tracker

    trk = make_tracker("liu2011")
    trk.start(seq, 0, seq.gt.frame(0).poses)
    trk.step(0)
    return trk


def test_liu2011_frame(benchmark, sequence):
    preset, seq = sequence
    stages = []

    def setup():
        return (_after_frame0(seq),), {}

    def step(trk):
        t0 = time.perf_counter()
        est = trk.step(1)
        total = time.perf_counter() - t0
        seg = sum(v for k, v in est.timings.items() if k.startswith("seg_"))
        stages.append({**est.timings, "segmentation": seg, "total": total})

    benchmark.pedantic(step, setup=setup, rounds=2 if preset == "paper" else 3, iterations=1)
    med = {k: float(np.median([s.get(k, 0.0) for s in stages])) for k in stages[0]}
    benchmark.extra_info.update({f"median_{k}_s": v for k, v in med.items()})
    print(f"\nliu2011 {preset} ({seq.n_cameras} x {seq.cameras[0].width}x{seq.cameras[0].height}): "
          + ", ".join(f"{k} {v:.2f} s" for k, v in med.items()))


def _full_image_reference():
    """tests/tracker/full_image_reference.py (the tracker's full-image code before issue 25's
    windows, verbatim), loaded by path: this package's tests cannot import the tracker tests'
    folder by name."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tracker" / "full_image_reference.py"
    spec = importlib.util.spec_from_file_location("_mhhi_full_image_reference", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_liu2011_frame_before_and_after_windows(benchmark, sequence):
    """``liu2011``'s ``step(1)`` with the full-image code it had before issue 25 ("before",
    :func:`full_image_reference.install`) and with today's windows ("after"), interleaved
    (after, before, before, after, ...: the same load for both), medians and their ratio; the
    two give the same poses bit for bit (asserted), so the ratio is the speed-up alone."""
    preset, seq = sequence
    ref = _full_image_reference()
    rounds = 2 if preset == "paper" else 3
    seconds = {"before": [], "after": []}
    poses = {}

    def one(kind):
        with pytest.MonkeyPatch.context() as m:
            if kind == "before":
                ref.install(m)
            trk = _after_frame0(seq)
            t0 = time.perf_counter()
            est = trk.step(1)
            seconds[kind].append(time.perf_counter() - t0)
        poses.setdefault(kind, est.poses)
        np.testing.assert_array_equal(est.poses, poses[kind])

    def interleaved():
        for r in range(rounds):
            for kind in (("after", "before") if r % 2 == 0 else ("before", "after")):
                one(kind)

    benchmark.pedantic(interleaved, rounds=1, iterations=1)
    np.testing.assert_array_equal(poses["after"], poses["before"])
    med = {k: float(np.median(v)) for k, v in seconds.items()}
    ratio = float(np.median(np.array(seconds["after"]) / np.array(seconds["before"])))
    benchmark.extra_info.update({"median_before_s": med["before"], "median_after_s": med["after"],
                                 "median_after_over_before": ratio})
    print(f"\nliu2011 {preset} step(1): before (full images) {med['before']:.2f} s, after (windows) "
          f"{med['after']:.2f} s, after / before {ratio:.2f} (median of {rounds} paired rounds)")
