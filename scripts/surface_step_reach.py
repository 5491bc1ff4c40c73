"""How far liu2011's surface step (mhhi.tracker.surface.refine_surface) can go with perfect
inputs: the template of ``actors/`` at the TRUE pose, refined towards the TRUE person-mask
contours (gt/person_labels, the true calibration), against the performer's true surface.

    python scripts/surface_step_reach.py SEQ [SEQ ...] [--frames 2 5 8] [--no-occluders]

Per sequence: the symmetric mean point-to-surface distance to the performer (mm) and the
projection IoU against the true person labels, before and after the step, for the default
settings and a few others (a perfect skeleton tracker's template; what is left after the step
is what the step cannot recover even from exact contours).
"""
from __future__ import annotations

import argparse

import numpy as np

from mhhi.metrics.surface import project_labels
from mhhi.sequence import Sequence
from mhhi.surface_distance import surface_to_surface
from mhhi.tracker.contour import contour_pixels
from mhhi.tracker.contour_matching import mask_boundary
from mhhi.tracker.surface import SurfaceConfig, refine_surface

CONFIGS = {"default": SurfaceConfig(), "it4": SurfaceConfig(n_iterations=4), "80mm": SurfaceConfig(max_offset_mm=80),
           "it4-80mm": SurfaceConfig(n_iterations=4, max_offset_mm=80)}


def reach(path: str, frames: list[int], occluders: bool = True) -> dict[str, tuple[float, float]]:
    seq = Sequence.open(path)
    rig = seq.gt.calibration or seq.rig
    actors = seq.actors
    out: dict[str, list] = {k: [] for k in ["before", *CONFIGS]}
    for f in frames:
        gt = seq.gt.frame(f).poses
        labs = [seq.gt.person_labels(c, f) for c in range(seq.n_cameras)]
        v0 = [a.skin(gt[k]) for k, a in enumerate(actors)]
        results = {"before": v0}
        for name, cfg in CONFIGS.items():
            vs = []
            for k, a in enumerate(actors):
                conts = [contour_pixels(mask_boundary(l == k + 1).astype(np.uint8), 1).astype(np.float64) for l in labs]
                others = [(v0[j], actors[j].faces) for j in range(len(actors)) if j != k] if occluders else None
                vs.append(refine_surface(a, gt[k], list(rig), conts, cfg, occluders=others))
            results[name] = vs
        for name, vs in results.items():
            surf = []
            for k, a in enumerate(actors):
                d1, d2 = surface_to_surface(vs[k], a.faces, seq.gt.surface(f, a.name), seq.gt.performer_faces(a.name))
                surf.append(500.0 * (d1.mean() + d2.mean()))
            ious = []
            for c, cam in enumerate(rig):
                p = project_labels(cam, [(v, a.faces) for v, a in zip(vs, actors)])
                for k in range(len(actors)):
                    g = labs[c] == k + 1
                    ious.append(((p == k + 1) & g).sum() / max(((p == k + 1) | g).sum(), 1))
            out[name].append((np.mean(surf), np.mean(ious)))
    return {k: tuple(np.mean(v, axis=0)) for k, v in out.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequences", nargs="+")
    ap.add_argument("--frames", type=int, nargs="+", default=[2, 5, 8])
    ap.add_argument("--no-occluders", action="store_true", help="the surface step without the other person as occluder")
    a = ap.parse_args(argv)
    for p in a.sequences:
        r = reach(p, a.frames, occluders=not a.no_occluders)
        print(p, "  ".join(f"{k}: {s:.2f} mm, IoU {i:.4f}" for k, (s, i) in r.items()), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
