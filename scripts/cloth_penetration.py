"""How deep the stored cloth lies inside the bodies: for every frame of each sequence, the
garment vertices of either actor's performer (``gt/surfaces``, the performer's vertices after its
body's) against both bodies, by exact winding numbers (libigl); depth = distance to the body's
surface. A winding number near 2 means inside where a body overlaps itself (an arm pressed into
the torso); those are reported apart.

    python scripts/cloth_penetration.py SEQ [SEQ ...]
"""
from __future__ import annotations

import argparse

import igl
import numpy as np

from mhhi.sequence import Sequence


def cloth_depths(path: str) -> tuple[float, float]:
    """(deepest mm inside one layer of a body, deepest mm inside a self-overlap) over all frames."""
    seq = Sequence.open(path)
    names = seq.meta.actors
    perf = {a: seq.gt.performer(a) for a in names}
    nb = {a: perf[a].meta.get("body_vertices", perf[a].n_vertices) for a in names}
    body_faces = {a: perf[a].faces[(perf[a].faces < nb[a]).all(1)] for a in names}
    one = overlap = 0.0
    for f in range(seq.meta.n_frames):
        surf = {a: seq.gt.surface(f, a) for a in names}
        for a in names:
            cloth = surf[a][nb[a]:]
            if not len(cloth):
                continue
            for b in names:
                body = surf[b][:nb[b]]
                w = igl.winding_number(body, body_faces[b], cloth)
                inside = w > 0.5
                if not inside.any():
                    continue
                d = 1000.0 * np.sqrt(igl.point_mesh_squared_distance(cloth[inside], body, body_faces[b])[0])
                single = w[inside] < 1.5
                if single.any():
                    one = max(one, float(d[single].max()))
                if (~single).any():
                    overlap = max(overlap, float(d[~single].max()))
    return one, overlap


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequences", nargs="+")
    a = ap.parse_args(argv)
    for p in a.sequences:
        one, overlap = cloth_depths(p)
        print(f"{p}: inside one layer max {one:.1f} mm; inside a self-overlap max {overlap:.1f} mm", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
