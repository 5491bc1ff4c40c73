"""Contact sheets of actors and cameras: pictures to look at, drawn with :mod:`mhhi.raster`.

``actor_sheet`` lays out one row per actor and one column per (pose, view, style) panel;
style "texture" shows the clothing atlas on the mesh, "parts" colours the 15 body parts.
"""
from __future__ import annotations

import cv2
import numpy as np

from mhhi.camera import Camera
from mhhi.raster import rasterize, shade
from mhhi.skeleton import N_PARTS

#: One distinct colour per body part (index order of skeleton.PARTS), RGB in [0, 1].
PART_COLORS = np.array(
    [[0.55, 0.35, 0.65], [0.95, 0.55, 0.15], [0.95, 0.85, 0.25], [0.20, 0.55, 0.90], [0.30, 0.75, 0.95],
     [0.60, 0.90, 1.00], [0.85, 0.20, 0.25], [0.95, 0.45, 0.45], [1.00, 0.75, 0.70], [0.15, 0.60, 0.30],
     [0.40, 0.80, 0.40], [0.70, 0.95, 0.60], [0.45, 0.30, 0.15], [0.65, 0.45, 0.25], [0.85, 0.70, 0.45]]
)
assert len(PART_COLORS) == N_PARTS

_VIEWS = {"front": (0.0, 1.0), "back": (0.0, -1.0), "right": (1.0, 0.0), "left": (-1.0, 0.0)}


def view_camera(view: str, centre: np.ndarray, extent: float, size: tuple[int, int]) -> Camera:
    """A long-lens camera looking at ``centre`` from the named side ("front" looks at the face)."""
    dx, dy = _VIEWS[view]
    dist = 8.0
    eye = np.asarray(centre, dtype=np.float64) + dist * np.array([dx, dy, 0.0])
    w, h = size
    fy = h / 2 / (extent / 2 / dist)
    return Camera.look_at(f"preview_{view}", eye, centre, width=w, height=h, fx=fy, fy=fy)


def render_actor(actor, vertices: np.ndarray, view: str, style: str = "texture", size=(240, 360)) -> np.ndarray:
    """One panel (H, W, 3) uint8 of an actor's (posed) ``vertices``."""
    lo, hi = vertices.min(0), vertices.max(0)
    centre = (lo + hi) / 2
    across = hi[0] - lo[0] if view in ("front", "back") else hi[1] - lo[1]  # width seen by this view
    extent = max(hi[2] - lo[2], across * size[1] / size[0]) * 1.08
    cam = view_camera(view, centre, extent, size)
    r = rasterize(cam, vertices, actor.faces)
    if style == "parts":
        return shade(r, vertices, actor.faces, cam, face_colors=PART_COLORS[actor.face_parts])
    return shade(r, vertices, actor.faces, cam, uv=actor.uv, texture=actor.texture)


def label(img: np.ndarray, text: str) -> np.ndarray:
    out = img.copy()
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1, cv2.LINE_AA)
    return out


def actor_sheet(actors, poses: dict[str, np.ndarray] | None = None, panels=None, size=(240, 360)) -> np.ndarray:
    """Contact sheet: a row per actor, a column per panel ``(pose name, view, style)``.

    ``poses`` maps a pose name to a function of the actor returning a pose vector, or to a
    fixed (39,) vector; "rest" is always available.
    """
    poses = dict(poses or {})
    panels = panels or [("rest", "front", "texture"), ("rest", "back", "texture"), ("rest", "front", "parts"), ("rest", "right", "parts")]
    rows = []
    for a in actors:
        cells = []
        cache = {}
        for pose_name, view, style in panels:
            if pose_name not in cache:
                p = a.rest_pose() if pose_name == "rest" else poses[pose_name]
                p = p(a) if callable(p) else np.asarray(p)
                cache[pose_name] = a.skin(p)
            cells.append(label(render_actor(a, cache[pose_name], view, style, size), f"{a.name} {pose_name} {view} {style}"))
        rows.append(np.concatenate(cells, 1))
    return np.concatenate(rows, 0)
