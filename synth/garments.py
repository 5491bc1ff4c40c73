"""Loose garments fitted to an actor's rest body, and the seeded wardrobe registry.

Two constructions, both from the actor's rest mesh (T-pose, facing +Y, Z up, metres):

* **Skirt** (parametric): a flared tube around the vertical axis through the pelvis joint.
  Ring ``i`` at height ``z_i`` (waist ``z_w`` down to the hem ``z_h``) and angle ``θ_j`` has radius

      r_ij = max(b(z_i, θ_j), b_top(θ_j)) + ease + flare · (z_w - z_i)

  where ``b(z, θ)`` is the largest radial distance of body vertices (pelvis/thigh/torso parts)
  within ±1.5 cm of ``z`` in the angular sector of ``θ_j``, made monotone downwards so the tube
  never narrows below a wider ring (no self-intersection).

* **Loose shirt / loose trousers** (offset surface): the 0-level set of

      f(x) = (G_σ * s)(x) - ease,

  ``s`` the signed distance to the body mesh (negative inside, igl), ``G_σ`` a Gaussian blur
  (fills concavities, gives drape), extracted with marching cubes on a ``voxel`` grid and clipped
  to the garment's region (shirt: hips to collar, sleeves to ``sleeve`` metres past the shoulder;
  trousers: waist to ankles); the largest connected piece is kept. A level set cannot self-
  intersect, and the leg/sleeve branching comes out of the topology for free.

Every garment is checked at rest: no vertex inside the body (fast winding number > 0.5) and
a clearance of at least ``MIN_CLEARANCE`` (unsigned distance), else :class:`GarmentError`.
Pinned vertices (``pin_bone >= 0``) follow one bone rigidly; the rest are simulated by
:mod:`mhhi.synth.cloth_sim`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import igl
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from mhhi.actor import Actor
from mhhi.geometry import connected_components, face_normals
from mhhi.skeleton import JOINTS

#: Smallest allowed distance, metres, from any garment vertex to the rest body.
MIN_CLEARANCE = 0.005

_J = {n: i for i, n in enumerate(JOINTS)}


class GarmentError(ValueError):
    """A garment that cannot be fitted or simulated; the message names the garment (and the
    actor and frame for a simulation failure)."""


@dataclass
class Garment:
    """A garment mesh fitted around an actor at its rest pose.

    Attributes
    ----------
    name : registry name ("skirt", ...).
    vertices : (G, 3) float64 rest positions, world metres.
    faces : (Fg, 3) int64, counter-clockwise seen from outside.
    uv : (Fg, 3, 2) float64 in [0, 1]^2 into ``texture`` (box projection, one scale for all axes).
    texture : (Ht, Wt, 3) uint8 fabric image.
    pin_bone : (G,) int64 joint index the vertex is rigidly attached to, -1 = simulated.
    weights : (G, 17) float64 skinning weights of the nearest rest body vertex.
    fabric : fabric defaults of the garment's spec (density kg/m^2, friction, ...).
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    texture: np.ndarray
    pin_bone: np.ndarray
    weights: np.ndarray
    fabric: dict = field(default_factory=dict)

    @property
    def free(self) -> np.ndarray:
        """(G,) bool, True for simulated vertices."""
        return self.pin_bone < 0


@dataclass(frozen=True)
class GarmentSpec:
    """A registry entry: ``fit(actor, rng, **params) -> (vertices, faces, pin_bone)`` and the
    fabric defaults (``density`` kg/m^2, ``friction``, ``pattern`` choices)."""

    fit: Callable
    fabric: dict
    kind: str  # "top" | "bottom" | "full"


# ---------------------------------------------------------------------------------------------
# helpers


def _body_parts_mask(actor: Actor, parts: tuple[str, ...]) -> np.ndarray:
    from mhhi.skeleton import PARTS
    ids = [PARTS.index(p) for p in parts]
    return np.isin(actor.vertex_parts, ids)


def _nearest_pin(actor: Actor, points: np.ndarray, allowed: dict[int, int]) -> np.ndarray:
    """Bone of the nearest body vertex (argmax weight), mapped through ``allowed`` (bone -> bone)."""
    _, idx = cKDTree(actor.vertices).query(points)
    bone = np.argmax(actor.weights[idx], axis=1)
    return np.array([allowed.get(int(b), -1) for b in bone], dtype=np.int64)


def _orient_outward(vertices, faces, centre_fn) -> np.ndarray:
    """Flip all faces if most normals point towards the inside (``centre_fn(points)`` gives the
    nearest axis point of each face centroid)."""
    n = face_normals(vertices, faces)
    c = vertices[faces].mean(1)
    out = np.einsum("ij,ij->i", n, c - centre_fn(c))
    return faces if np.mean(out > 0) >= 0.5 else faces[:, ::-1].copy()


# ---------------------------------------------------------------------------------------------
# skirt (parametric tube)


def _fit_skirt(actor: Actor, rng: np.random.Generator, *, length: float | None = None, ease: float | None = None,
               flare: float | None = None, edge: float = 0.025) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sk = actor.skeleton.rest_joints
    z_top = sk[_J["pelvis"], 2] + 0.35 * (sk[_J["spine"], 2] - sk[_J["pelvis"], 2])
    knee = sk[_J["knee_l"], 2]
    hip = sk[_J["hip_l"], 2]
    frac = rng.uniform(0.35, 0.85) if length is None else float(length)  # 0 = hip, 1 = knee
    z_hem = hip - frac * (hip - knee)
    ease = rng.uniform(0.012, 0.025) if ease is None else float(ease)
    flare = rng.uniform(0.15, 0.35) if flare is None else float(flare)
    cx, cy = 0.0, float(np.mean(actor.vertices[_body_parts_mask(actor, ("pelvis",)), 1]))
    mask = _body_parts_mask(actor, ("pelvis", "thigh_l", "thigh_r", "torso", "shin_l", "shin_r"))
    bv = actor.vertices[mask]
    rel = bv[:, :2] - (cx, cy)
    br, bth = np.hypot(rel[:, 0], rel[:, 1]), np.arctan2(rel[:, 1], rel[:, 0])
    # ring count from the circumference at the widest point
    r_est = np.percentile(br[(bv[:, 2] < z_top) & (bv[:, 2] > z_hem)], 99) + ease
    n_ang = int(np.ceil(2 * np.pi * (r_est + flare * (z_top - z_hem)) / edge))
    n_ang += n_ang % 2
    n_ring = int(np.ceil((z_top - z_hem) / edge)) + 1
    th = np.linspace(-np.pi, np.pi, n_ang, endpoint=False)
    zs = np.linspace(z_top, z_hem, n_ring)
    sector = 2 * np.pi / n_ang * 1.5
    b = np.zeros((n_ring, n_ang))
    for i, z in enumerate(zs):
        near = np.abs(bv[:, 2] - z) < 0.015
        if not near.any():
            continue
        d = np.abs((bth[near][None, :] - th[:, None] + np.pi) % (2 * np.pi) - np.pi)
        r = np.where(d < sector, br[near][None, :], 0.0)
        b[i] = r.max(1)
    b = np.maximum.accumulate(b, axis=0)  # never narrower below
    # smooth around the ring (circular) then keep monotone again
    b = ndimage.uniform_filter1d(np.maximum(b, ndimage.maximum_filter1d(b, 3, axis=1, mode="wrap")), 3, axis=1,
                                 mode="wrap")
    b = np.maximum.accumulate(b, axis=0)
    r = b + ease + flare * (z_top - zs)[:, None]

    def points(r):
        return np.stack([cx + r * np.cos(th), cy + r * np.sin(th), np.broadcast_to(zs[:, None], r.shape)],
                        -1).reshape(-1, 3)

    # vertex samples under-estimate the surface between them: grow the rings that come too close
    for _ in range(20):
        P = points(r)
        w = igl.fast_winding_number(actor.vertices, actor.faces, P)
        d, _, _, _ = igl.signed_distance(P, actor.vertices, actor.faces,
                                         sign_type=igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_UNSIGNED)
        short = np.where(w > 0.5, np.abs(d) + ease, np.maximum(ease - np.abs(d), 0.0)).reshape(r.shape)
        if not np.any(short > 1e-4):
            break
        grow = ndimage.maximum_filter1d(short, 3, axis=1, mode="wrap")
        r = np.maximum.accumulate(r + grow, axis=0)
    F = []
    for i in range(n_ring - 1):
        a = i * n_ang + np.arange(n_ang)
        bb = i * n_ang + (np.arange(n_ang) + 1) % n_ang
        c, d = a + n_ang, bb + n_ang
        F.append(np.stack([a, bb, c], 1))
        F.append(np.stack([bb, d, c], 1))
    F = np.concatenate(F).astype(np.int64)
    F = _orient_outward(P, F, lambda c: np.stack([np.full(len(c), cx), np.full(len(c), cy), c[:, 2]], 1))
    pin = np.full(len(P), -1, dtype=np.int64)
    pin[: 2 * n_ang] = _J["pelvis"]
    return P, F, pin


# ---------------------------------------------------------------------------------------------
# offset-surface garments


def _offset_surface(actor: Actor, lo: np.ndarray, hi: np.ndarray, ease: float, sigma: float, voxel: float,
                    keep: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Marching-cubes 0-level set of ``G_sigma * s - ease`` in the box [lo, hi], faces whose three
    corners satisfy ``keep`` retained, largest connected piece returned (outward CCW faces)."""
    from skimage.measure import marching_cubes
    pad = ease + 3 * sigma + 2 * voxel
    lo, hi = np.asarray(lo, float) - pad, np.asarray(hi, float) + pad
    n = np.ceil((hi - lo) / voxel).astype(int) + 1
    axes = [lo[k] + voxel * np.arange(n[k]) for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    s, _, _, _ = igl.signed_distance(grid, actor.vertices, actor.faces,
                                     sign_type=igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_FAST_WINDING_NUMBER)
    field_ = ndimage.gaussian_filter(s.reshape(n), sigma / voxel, mode="nearest") - ease
    verts, faces, _, _ = marching_cubes(field_, 0.0, spacing=(voxel,) * 3)
    verts = verts.astype(np.float64) + lo
    faces = faces.astype(np.int64)
    ok = keep(verts)
    faces = faces[ok[faces].all(1)]
    k, lab = connected_components(faces, len(verts))
    flab = lab[faces[:, 0]]
    big = np.bincount(flab).argmax()
    faces = faces[flab == big]
    used, inv = np.unique(faces, return_inverse=True)
    verts, faces = verts[used], inv.reshape(-1, 3)
    verts = _relax(verts, faces, 6)
    # outward: normals along +grad f; check against the body signed distance gradient proxy
    s_v, _, c_v, _ = igl.signed_distance(verts, actor.vertices, actor.faces)
    n = face_normals(verts, faces)
    outward = (verts - c_v)[faces].mean(1)
    if np.mean(np.einsum("ij,ij->i", n, outward) > 0) < 0.5:
        faces = faces[:, ::-1].copy()
    return verts, faces


def _relax(vertices: np.ndarray, faces: np.ndarray, iterations: int) -> np.ndarray:
    """Tangential Laplacian relaxation: ``v += 0.5 (I - n nᵀ)(mean(neighbours) - v)`` for
    interior vertices (boundary vertices fixed); evens out marching-cubes slivers while staying
    on the surface to first order."""
    from mhhi.geometry import vertex_normals
    import scipy.sparse as sp
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    und, cnt = np.unique(np.sort(e, 1), axis=0, return_counts=True)
    boundary = np.zeros(len(vertices), bool)
    boundary[und[cnt == 1].ravel()] = True
    n = len(vertices)
    A = sp.coo_matrix((np.ones(2 * len(und)), (np.r_[und[:, 0], und[:, 1]], np.r_[und[:, 1], und[:, 0]])),
                      shape=(n, n)).tocsr()
    deg = np.asarray(A.sum(1)).ravel()
    v = vertices.copy()
    for _ in range(iterations):
        nrm = vertex_normals(v, faces)
        d = A @ v / deg[:, None] - v
        d -= np.einsum("ij,ij->i", d, nrm)[:, None] * nrm
        d[boundary] = 0.0
        v = v + 0.5 * d
    return v


def _fit_loose_shirt(actor: Actor, rng: np.random.Generator, *, ease: float | None = None, sleeve: float | None = None,
                     length: float | None = None, voxel: float = 0.025) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sk = actor.skeleton.rest_joints
    ease = rng.uniform(0.015, 0.03) if ease is None else float(ease)
    sleeve = rng.uniform(0.10, 0.20) if sleeve is None else float(sleeve)
    length = rng.uniform(0.0, 0.06) if length is None else float(length)
    z_hem = sk[_J["pelvis"], 2] - length
    z_neck = sk[_J["neck"], 2] - 0.02
    x_sl = abs(sk[_J["shoulder_l"], 0]) + sleeve
    x_sh = abs(sk[_J["shoulder_l"], 0])
    lo = np.array([-x_sl, actor.vertices[:, 1].min(), z_hem])
    hi = np.array([x_sl, actor.vertices[:, 1].max(), sk[_J["neck"], 2] + 0.1])

    neck_xy = sk[_J["neck"], :2]
    r_neck = 0.6 * x_sh

    def keep(p):
        collar = (p[:, 2] > z_neck - 0.06) & (np.hypot(*(p[:, :2] - neck_xy).T) < r_neck)
        return (p[:, 2] > z_hem) & (p[:, 2] < z_neck + 0.1) & (np.abs(p[:, 0]) < x_sl) & ~collar

    P, F = _offset_surface(actor, lo, hi, ease, 0.02, voxel, keep)
    z_sh = sk[_J["shoulder_l"], 2]
    top = (P[:, 2] > z_sh - 0.02) & (np.abs(P[:, 0]) < x_sh - 0.03)
    allowed = {_J["spine"]: _J["spine"], _J["neck"]: _J["spine"], _J["clavicle_l"]: _J["clavicle_l"],
               _J["clavicle_r"]: _J["clavicle_r"], _J["shoulder_l"]: _J["clavicle_l"],
               _J["shoulder_r"]: _J["clavicle_r"], _J["pelvis"]: _J["spine"]}
    pin = np.full(len(P), -1, dtype=np.int64)
    pin[top] = _nearest_pin(actor, P[top], allowed)
    pin[top & (pin < 0)] = _J["spine"]
    return P, F, pin


def _fit_loose_trousers(actor: Actor, rng: np.random.Generator, *, ease: float | None = None,
                        voxel: float = 0.025) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sk = actor.skeleton.rest_joints
    ease = rng.uniform(0.012, 0.025) if ease is None else float(ease)
    z_top = sk[_J["pelvis"], 2] + 0.35 * (sk[_J["spine"], 2] - sk[_J["pelvis"], 2])
    z_ank = sk[_J["ankle_l"], 2] + 0.05
    xs = np.abs(sk[_J["shoulder_l"], 0])
    lo = np.array([-xs, actor.vertices[:, 1].min(), z_ank])
    hi = np.array([xs, actor.vertices[:, 1].max(), z_top])

    def keep(p):
        return (p[:, 2] > z_ank) & (p[:, 2] < z_top) & (np.abs(p[:, 0]) < xs)

    P, F = _offset_surface(actor, lo, hi, ease, 0.012, voxel, keep)
    pin = np.full(len(P), -1, dtype=np.int64)
    pin[P[:, 2] > z_top - 0.05] = _J["pelvis"]
    return P, F, pin


# ---------------------------------------------------------------------------------------------
# fabric textures


_EVERYDAY = np.array([
    [40, 50, 90], [30, 30, 35], [200, 200, 195], [120, 30, 40], [60, 90, 60], [150, 120, 80],
    [90, 110, 150], [180, 150, 110], [70, 70, 75], [220, 210, 180], [110, 60, 90], [40, 80, 110],
], dtype=np.float64)


def fabric_texture(rng: np.random.Generator, size: int = 256, pattern: str | None = None) -> np.ndarray:
    """(size, size, 3) uint8 fabric image: "solid", "stripes", "plaid" or "denim" (seeded colours,
    periods and phases; the image tiles: every pattern is periodic in the image size)."""
    patterns = ("solid", "stripes", "plaid", "denim")
    pattern = patterns[int(rng.integers(len(patterns)))] if pattern is None else pattern
    if pattern not in patterns:
        raise ValueError(f"fabric pattern {pattern!r} is not one of {patterns}")
    c = _EVERYDAY[rng.choice(len(_EVERYDAY), 3, replace=False)]
    c = np.clip(c * rng.uniform(0.85, 1.15, (3, 1)), 0, 255)
    y, x = np.mgrid[0:size, 0:size] / size
    img = np.broadcast_to(c[0], (size, size, 3)).copy()
    if pattern == "stripes":
        k = int(rng.integers(4, 16))
        band = (np.floor((y if rng.random() < 0.5 else x) * k * 2) % 2) == 1
        img[band] = c[1]
    elif pattern == "plaid":
        k = int(rng.integers(3, 9))
        a = (np.sin(2 * np.pi * k * x) > 0.4).astype(float)
        b = (np.sin(2 * np.pi * k * y) > 0.4).astype(float)
        img = c[0] * (1 - 0.5 * (a + b))[..., None] + c[1] * (0.5 * (a + b))[..., None]
        thin = (np.abs(np.sin(2 * np.pi * 2 * k * x)) < 0.08) | (np.abs(np.sin(2 * np.pi * 2 * k * y)) < 0.08)
        img[thin] = c[2]
    elif pattern == "denim":
        base = np.array([45, 70, 115]) * rng.uniform(0.8, 1.2)
        noise = rng.normal(0.0, 1.0, (size, size))
        twill = np.sin(2 * np.pi * (x + y) * size / 4)
        img = base * (1 + 0.12 * ndimage.gaussian_filter(noise, 0.7, mode="wrap"))[..., None] \
            + 12 * twill[..., None]
    return np.clip(img, 0, 255).astype(np.uint8)


def box_uv(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3, 2) box-projection UVs: each face projects onto the coordinate plane most
    orthogonal to its normal (X faces use (y, z), Y faces (x, z), Z faces (x, y)); coordinates
    are ``(p - min) / L`` with ``L`` the largest bounding-box extent, so all in [0, 1]."""
    lo = vertices.min(0)
    L = float(np.ptp(vertices, axis=0).max()) or 1.0
    q = (vertices - lo) / L
    axis = np.argmax(np.abs(face_normals(vertices, faces)), axis=1)
    planes = np.array([[1, 2], [0, 2], [0, 1]])[axis]  # (F, 2)
    corners = q[faces]  # (F, 3, 3)
    uv = np.take_along_axis(corners, np.broadcast_to(planes[:, None, :], (len(faces), 3, 2)), axis=2)
    return np.clip(uv, 0.0, 1.0)


# ---------------------------------------------------------------------------------------------
# registry


GARMENTS: dict[str, GarmentSpec] = {
    "skirt": GarmentSpec(_fit_skirt, {"density": 0.15, "friction": 0.5, "patterns": ("solid", "stripes", "plaid")},
                         "bottom"),
    "loose_shirt": GarmentSpec(_fit_loose_shirt, {"density": 0.13, "friction": 0.5,
                                                  "patterns": ("solid", "stripes", "plaid")}, "top"),
    "loose_trousers": GarmentSpec(_fit_loose_trousers, {"density": 0.25, "friction": 0.6,
                                                        "patterns": ("solid", "denim", "plaid")}, "bottom"),
}


def garment_names() -> tuple[str, ...]:
    return tuple(GARMENTS)


def check_clearance(name: str, actor: Actor, vertices: np.ndarray, min_clearance: float = MIN_CLEARANCE) -> float:
    """Smallest distance (m) of ``vertices`` to the actor's rest body; raises GarmentError if any
    vertex is inside the body (fast winding number > 0.5) or closer than ``min_clearance``."""
    w = igl.fast_winding_number(actor.vertices, actor.faces, np.ascontiguousarray(vertices))
    if np.any(w > 0.5):
        raise GarmentError(f"garment {name!r} intersects the body of actor {actor.name} at rest "
                           f"({int(np.sum(w > 0.5))} vertices inside)")
    d, _, _, _ = igl.signed_distance(np.ascontiguousarray(vertices), actor.vertices, actor.faces,
                                     sign_type=igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_UNSIGNED)
    dmin = float(np.min(np.abs(d)))
    if dmin < min_clearance:
        raise GarmentError(f"garment {name!r} comes within {dmin * 1e3:.1f} mm of the body of actor {actor.name} "
                           f"at rest (needs {min_clearance * 1e3:.1f} mm)")
    return dmin


def fit_garment(name: str, actor: Actor, rng: np.random.Generator, **params) -> Garment:
    """Fit garment ``name`` around ``actor`` at its rest pose (see module docstring).

    ``params`` go to the garment's fit function (e.g. ``ease``, ``length``, ``flare`` for the
    skirt; ``ease``, ``sleeve``, ``length`` for the shirt) plus ``pattern`` and ``texture_size``
    for the fabric. Raises GarmentError naming the garment for an unknown name or a garment that
    intersects (or comes within MIN_CLEARANCE of) the body.
    """
    if name not in GARMENTS:
        raise GarmentError(f"garment {name!r} is unknown; known: {garment_names()}")
    spec = GARMENTS[name]
    pattern = params.pop("pattern", None)
    size = int(params.pop("texture_size", 256))
    try:
        P, F, pin = spec.fit(actor, rng, **params)
    except TypeError as e:
        raise GarmentError(f"garment {name!r}: bad parameters {sorted(params)}: {e}") from None
    check_clearance(name, actor, P)
    _, idx = cKDTree(actor.vertices).query(P)
    pats = spec.fabric["patterns"]
    pattern = pats[int(rng.integers(len(pats)))] if pattern is None else pattern
    tex = fabric_texture(rng, size, pattern)
    fabric = {k: v for k, v in spec.fabric.items() if k != "patterns"} | {"pattern": pattern}
    return Garment(name, P.astype(np.float64), F.astype(np.int64), box_uv(P, F), tex, pin.astype(np.int64),
                   actor.weights[idx].copy(), fabric)


#: Outfits by level: lists of (probability, garments).
_WARDROBE = {
    "studio": ((0.35, ["loose_shirt", "loose_trousers"]), (0.25, ["skirt", "loose_shirt"]), (0.15, ["loose_shirt"]),
               (0.1, ["loose_trousers"]), (0.15, [])),
    "hard": ((0.6, ["skirt", "loose_shirt"]), (0.4, ["loose_shirt", "skirt"])),
}


def draw_wardrobe(level: str, rng: np.random.Generator) -> list[str]:
    """Garment names of one seeded outfit. "studio": an everyday outfit (shirt + trousers,
    skirt + shirt, one loose piece, or nothing loose); "hard": a skirt AND a loose top."""
    if level not in _WARDROBE:
        raise ValueError(f"wardrobe level {level!r} is not one of {tuple(_WARDROBE)}")
    opts = _WARDROBE[level]
    k = rng.choice(len(opts), p=[p for p, _ in opts])
    return sorted(opts[k][1])
