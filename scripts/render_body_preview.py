"""Contact sheet of generated bodies: front and side views, coloured by body part.

Usage: ``.venv/bin/python scripts/render_body_preview.py [--out out/body_preview.png]
[--posed out/body_posed.png] [--closeups out/body_closeups.png]``

Builds four bodies with different shape parameters and seeds (``mhhi.body_mesh.build_body``: mesh
and bone-heat skinning weights), colours each vertex by the body part of its largest weight and renders orthographic
views with a small numpy/numba z-buffer (Lambert shading plus a little ambient light). A second
sheet shows the bodies posed with dual-quaternion skinning (arms down, one elbow and one knee
bent 90 degrees); a third shows close-ups of the head, hand and foot of the first body.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mhhi.body_mesh import build_body  # noqa: E402
from mhhi.proportions import ShapeParams, skeleton_from_shape  # noqa: E402
from mhhi.skeleton import PARTS, dof_index  # noqa: E402
from mhhi.skinning import skin_vertices  # noqa: E402

PART_COLOURS = np.array([
    (0.85, 0.75, 0.55),  # pelvis
    (0.80, 0.80, 0.80),  # torso
    (0.95, 0.80, 0.70),  # head
    (0.90, 0.35, 0.30), (0.95, 0.60, 0.25), (0.95, 0.85, 0.30),  # left arm
    (0.35, 0.55, 0.90), (0.35, 0.80, 0.90), (0.55, 0.90, 0.75),  # right arm
    (0.70, 0.35, 0.75), (0.85, 0.55, 0.85), (0.55, 0.40, 0.60),  # left leg
    (0.30, 0.65, 0.35), (0.60, 0.80, 0.40), (0.35, 0.50, 0.30),  # right leg
])
assert len(PART_COLOURS) == len(PARTS)


@njit(cache=True)
def _raster(px, py, pz, faces, W, H):
    """Z-buffer: nearest face id and barycentrics per pixel (larger pz is nearer)."""
    zbuf = np.full((H, W), -1e30)
    fid = np.full((H, W), -1, dtype=np.int64)
    bary = np.zeros((H, W, 3))
    for f in range(faces.shape[0]):
        i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
        x0, y0, x1, y1, x2, y2 = px[i0], py[i0], px[i1], py[i1], px[i2], py[i2]
        den = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
        if abs(den) < 1e-12:
            continue
        xmin = max(int(np.floor(min(x0, min(x1, x2)))), 0)
        xmax = min(int(np.ceil(max(x0, max(x1, x2)))), W - 1)
        ymin = max(int(np.floor(min(y0, min(y1, y2)))), 0)
        ymax = min(int(np.ceil(max(y0, max(y1, y2)))), H - 1)
        for y in range(ymin, ymax + 1):
            for x in range(xmin, xmax + 1):
                cx = x + 0.5
                cy = y + 0.5
                l0 = ((y1 - y2) * (cx - x2) + (x2 - x1) * (cy - y2)) / den
                l1 = ((y2 - y0) * (cx - x2) + (x0 - x2) * (cy - y2)) / den
                l2 = 1.0 - l0 - l1
                if l0 < 0 or l1 < 0 or l2 < 0:
                    continue
                z = l0 * pz[i0] + l1 * pz[i1] + l2 * pz[i2]
                if z > zbuf[y, x]:
                    zbuf[y, x] = z
                    fid[y, x] = f
                    bary[y, x, 0] = l0
                    bary[y, x, 1] = l1
                    bary[y, x, 2] = l2
    return fid, bary


def vertex_normals(v, f):
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


#: view name -> (screen-right axis, screen-up axis, towards-viewer axis) in world coordinates
VIEWS = {
    "front": ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    "side": ((0, 1, 0), (0, 0, 1), (1, 0, 0)),  # seen from the person's right, facing right
    "left": ((0, -1, 0), (0, 0, 1), (-1, 0, 0)),  # seen from the person's left, facing left
    "back": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "top": ((-1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "below": ((-1, 0, 0), (0, -1, 0), (0, 0, -1)),
}


def render(v, f, colours, view, centre, extent, size, radius=None):
    """(size[1], size[0], 3) uint8 image of the mesh; ``extent`` metres across the height.
    With ``radius``, only faces within that distance of ``centre`` are drawn (close-ups)."""
    W, H = size
    if radius is not None:
        keep = np.linalg.norm(v[f].mean(1) - np.asarray(centre, float), axis=1) < radius
        f = f[keep]
    r, u, t = (np.asarray(a, float) for a in VIEWS[view])
    d = v - np.asarray(centre, float)
    scale = H / extent
    px = W / 2 + (d @ r) * scale
    py = H / 2 - (d @ u) * scale
    pz = d @ t
    fid, bary = _raster(px, py, pz, f.astype(np.int64), W, H)
    n = vertex_normals(v, f)
    light = np.array(t) * 0.8 + np.array(u) * 0.5 + np.array(r) * 0.3
    light /= np.linalg.norm(light)
    img = np.full((H, W, 3), 1.0)
    m = fid >= 0
    ff = f[fid[m]]
    b = bary[m]
    nn = (n[ff] * b[..., None]).sum(1)
    nn /= np.maximum(np.linalg.norm(nn, axis=1, keepdims=True), 1e-12)
    lam = np.clip(nn @ light, 0, 1)
    col = colours[ff[np.arange(len(ff)), b.argmax(1)]]  # colour of the nearest corner
    img[m] = col * (0.25 + 0.75 * lam[:, None])
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


BODIES = [
    ("male, default, seed 0", ShapeParams(), 0),
    ("female, random, seed 1", None, 1),
    ("tall heavy male, seed 2", ShapeParams(height=1.92, build=0.9, arm_scale=1.04, leg_scale=0.96), 2),
    ("short slim female, seed 3", ShapeParams(height=1.55, build=0.1, femininity=1.0, leg_scale=1.05), 3),
]


def build_all():
    out = []
    for label, shape, seed in BODIES:
        rng = np.random.default_rng(seed)
        if shape is None:
            shape = ShapeParams.random(rng, femininity=1.0)
        sk = skeleton_from_shape(shape)
        t0 = time.perf_counter()
        body = build_body(sk, shape, rng)
        t1 = time.perf_counter()
        print(f"{label}: {len(body.faces)} faces, mesh and weights {t1 - t0:.2f} s ({body.info.attempts} attempt(s))")
        out.append((label, shape, sk, body.vertices, body.faces, body.weights, PART_COLOURS[body.parts]))
    return out


def sheet(tiles, labels, cols):
    """Tiles in rows of ``cols``, each tile keeping its own width."""
    rows = [list(range(i, min(i + cols, len(tiles)))) for i in range(0, len(tiles), cols)]
    h = max(t.shape[0] for t in tiles)
    width = max(sum(tiles[i].shape[1] for i in r) for r in rows)
    canvas = Image.new("RGB", (width, len(rows) * (h + 18)), "white")
    draw = ImageDraw.Draw(canvas)
    for ri, r in enumerate(rows):
        x = 0
        for i in r:
            y = ri * (h + 18)
            canvas.paste(Image.fromarray(tiles[i]), (x, y + 18))
            draw.text((x + 4, y + 3), labels[i], fill=(0, 0, 0))
            x += tiles[i].shape[1]
    return canvas


def posed_pose(sk):
    pose = sk.rest_pose()
    pose[dof_index("shoulder_l_raise")] = np.deg2rad(-80)
    pose[dof_index("shoulder_r_raise")] = np.deg2rad(-80)
    pose[dof_index("shoulder_r_swing")] = np.deg2rad(20)
    pose[dof_index("elbow_l_flex")] = np.pi / 2
    pose[dof_index("hip_r_flex")] = np.deg2rad(45)
    pose[dof_index("knee_r_flex")] = np.pi / 2
    pose[dof_index("neck_twist")] = np.deg2rad(20)
    return pose


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "body_preview.png"))
    ap.add_argument("--posed", default=str(ROOT / "out" / "body_posed.png"))
    ap.add_argument("--closeups", default=str(ROOT / "out" / "body_closeups.png"))
    ap.add_argument("--size", type=int, default=420, help="tile height in pixels")
    args = ap.parse_args(argv)
    bodies = build_all()
    S = args.size
    tiles, labels = [], []
    for label, shape, sk, v, f, w, col in bodies:
        c = np.array([0.0, 0.0, 1.0])
        tiles.append(render(v, f, col, "front", c, 2.1, (S, S)))
        labels.append(f"{label} front")
        tiles.append(render(v, f, col, "side", c, 2.1, (S * 2 // 5, S)))
        labels.append(f"h={shape.height:.2f} b={shape.build:.2f} f={shape.femininity:.0f} side")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    sheet(tiles, labels, 4).save(args.out)
    print("wrote", args.out)

    tiles, labels = [], []
    for label, shape, sk, v, f, w, col in bodies:
        pv = skin_vertices(sk, w, v, posed_pose(sk), method="dqs")
        c = np.array([0.0, 0.0, 1.0])
        tiles.append(render(pv, f, col, "front", c, 2.0, (S * 3 // 5, S)))
        labels.append(f"{label} DQS")
        tiles.append(render(pv, f, col, "side", c, 2.0, (S * 3 // 5, S)))
        labels.append("side")
    sheet(tiles, labels, 4).save(args.posed)
    print("wrote", args.posed)

    tiles, labels = [], []
    C = 300
    for label, shape, sk, v, f, w, col in bodies[:2]:
        top = sk.end_sites["head_top"]
        hc = top - np.array([0, 0, 0.12 * shape.height / 1.75])
        tiles.append(render(v, f, col, "front", hc, 0.32, (C, C)))
        labels.append(f"{label}: head front")
        tiles.append(render(v, f, col, "side", hc, 0.32, (C, C)))
        labels.append("head side")
        wr = sk.rest_joints[6]
        tip = sk.end_sites["fingertip_l"]
        hand_c = 0.5 * (wr + tip)
        tiles.append(render(v, f, col, "top", hand_c, 0.25, (C, C), radius=0.16))
        labels.append("left hand from above")
        tiles.append(render(v, f, col, "below", hand_c, 0.25, (C, C), radius=0.16))
        labels.append("left hand from below (palm)")
        an = sk.rest_joints[16]
        fc = an * np.array([1, 1, 0]) + np.array([0, 0.05, 0.07])
        tiles.append(render(v, f, col, "side", fc, 0.32, (C, C), radius=0.2))
        labels.append("right foot from the right")
        tiles.append(render(v, f, col, "below", fc, 0.32, (C, C), radius=0.2))
        labels.append("right foot sole")
    sheet(tiles, labels, 6).save(args.closeups)
    print("wrote", args.closeups)


if __name__ == "__main__":
    main()
