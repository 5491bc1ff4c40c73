"""Benchmark (``make bench``): the whole segmentation step of one frame (paper section 4 and
the contour labelling of section 5: :meth:`mhhi.tracker.segmentation.Segmenter.segment`) on the
``paper`` preset (12 cameras at 1296x972) and on ``small`` (12 x 324x243), split by stage:

* ``prior``: the 3D shape posterior, 300 samples x 2 persons x 12 views x 2 projections;
* ``appearance``: the per-part colour likelihood at the foreground pixels, all views;
* ``graphcut``: building and cutting the MRF graph of every view (uncertain band);
* ``contours``: rendering the previous models' depth and labelling the contour pixels.

The input is a synthesized 2-frame handshake (4 spp is enough: the timing does not depend on
the image noise; the silhouettes come from background subtraction as in every sequence).
Frame 1 is segmented with the ground-truth poses of frame 0. Each round re-runs the whole
step; the stage split is printed and kept in ``benchmark.extra_info``.
"""
import time

import numpy as np
import pytest

PRESETS = ("paper", "small")


@pytest.fixture(scope="module", autouse=True)
def _only_timed(request):
    opt = request.config.getoption
    if opt("benchmark_disable", False) and not opt("benchmark_enable", False):
        pytest.skip("segmentation benchmarks only run timed (make bench)")


@pytest.fixture(scope="module", params=PRESETS)
def inputs(request, tmp_path_factory):
    from mhhi.sequence import Sequence
    from mhhi.synth.pipeline import SynthConfig, synthesize
    from mhhi.tracker.segmentation import SegmentationConfig, Segmenter

    cfg = SynthConfig(preset=request.param, interaction="handshake", seed=4, n_frames=2, spp=4, plate_spp=4,
                      name=f"bench-seg-{request.param}")
    path = synthesize(cfg, tmp_path_factory.mktemp("seg") / "seq", progress=False)
    seq = Sequence.open(path)
    seg = Segmenter(seq.cameras, seq.actors, SegmentationConfig())
    seg.learn([seq.image(c, 0) for c in seq.camera_names], [seq.silhouette(c, 0) for c in seq.camera_names],
              seq.gt.frame(0).poses)
    images = [seq.image(c, 1) for c in seq.camera_names]
    sils = [seq.silhouette(c, 1) for c in seq.camera_names]
    seg.segment(images, sils, seq.gt.frame(0).poses, 1)  # warm up the compiled kernels
    return request.param, seq, seg, images, sils


def test_segmentation_step(benchmark, inputs):
    preset, seq, seg, images, sils = inputs
    stages = []

    def step():
        t0 = time.perf_counter()
        r = seg.segment(images, sils, seq.gt.frame(0).poses, 1)
        stages.append({**r.timings, "total": time.perf_counter() - t0})
        return r

    benchmark.pedantic(step, rounds=3 if preset == "paper" else 5, iterations=1)
    med = {k: float(np.median([s[k] for s in stages])) for k in stages[0]}
    benchmark.extra_info.update({f"median_{k}_s": v for k, v in med.items()})
    print(f"\nsegmentation {preset} ({len(images)} x {images[0].shape[1]}x{images[0].shape[0]}): "
          + ", ".join(f"{k} {v:.3f} s" for k, v in med.items()))
