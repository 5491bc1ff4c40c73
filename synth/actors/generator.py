"""Procedural actors: shape parameters + seed -> a complete rigged, clothed :class:`Actor`.

Pipeline (each step its own module):

1. :func:`mhhi.synth.actors.proportions.skeleton_from_shape` — rest skeleton with the requested stature;
2. :func:`mhhi.synth.actors.body_mesh.build_body` — implicit surface of blended primitives around the
   bones, meshed (marching cubes), decimated and gated on topology, then bone-heat skinning
   weights (:mod:`mhhi.synth.actors.bone_heat`, at most 4 per vertex);
3. :func:`mhhi.synth.actors.uv.cylindrical_uv` and :func:`mhhi.synth.actors.clothing.texture_atlas` — UV atlas and
   clothing texture (``outfit="random"``: the high-contrast outfits of
   :func:`~mhhi.synth.actors.clothing.random_clothing`; ``"everyday"``:
   :func:`~mhhi.synth.actors.clothing.everyday_clothing`; or a given :class:`~mhhi.outfit.Clothing`);
4. :func:`mhhi.markers.place_markers` — the 38 marker sites.

The same (shape, seed, options) always gives the same actor: every random choice comes
from ``np.random.SeedSequence(seed)``, spawned into one independent stream per step
(shape, body details, clothing). :func:`repaint` dresses an existing actor anew.
"""
from __future__ import annotations

import copy

import numpy as np

from mhhi.actor import Actor
from mhhi.outfit import Clothing
from mhhi.synth.actors.clothing import everyday_clothing, random_clothing, texture_atlas
from mhhi.markers import place_markers
from mhhi.synth.actors.proportions import ShapeParams, skeleton_from_shape
from mhhi.synth.actors.uv import GRID, cylindrical_uv, part_frames

GENERATOR_NAME = "mhhi.procedural"
GENERATOR_VERSION = 1
OUTFITS = ("random", "everyday")


def generate_actor(
    name: str,
    shape: ShapeParams | None = None,
    seed: int = 0,
    *,
    target_faces: int = 15000,
    voxel: float = 0.004,
    texture_size: int = 2048,
    marker_offset: float = 0.0,
    skinning: str = "dqs",
    outfit: str = "random",
    clothing: Clothing | None = None,
) -> Actor:
    """Build a procedural actor.

    Parameters
    ----------
    name : actor name (e.g. "A").
    shape : body shape; ``None`` draws a random plausible one from ``seed``.
    seed : seeds every random choice (body details, clothing).
    target_faces : triangle budget of the decimated mesh (5k .. 20k).
    voxel : grid spacing of the implicit surface, metres (4 mm keeps the fingers).
    texture_size : side of the square clothing atlas, pixels (multiple of 4).
    marker_offset : marker centre above the skin along the normal, metres.
    skinning : "dqs" (default) or "lbs".
    """
    from mhhi.synth.actors.body_mesh import build_body

    if not (5000 <= target_faces <= 20000):
        raise ValueError(f"generate_actor: target_faces must lie in [5000, 20000], got {target_faces}")
    if outfit not in OUTFITS:
        raise ValueError(f"generate_actor: outfit must be one of {OUTFITS}, got {outfit!r}")
    if clothing is not None and not isinstance(clothing, Clothing):
        raise ValueError(f"generate_actor: clothing must be a Clothing or None, got {type(clothing).__name__}")
    shape_rng, body_rng, cloth_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    if shape is None:
        shape = ShapeParams.random(shape_rng)
    skeleton = skeleton_from_shape(shape)
    body = build_body(skeleton, shape, body_rng, voxel=voxel, target_faces=target_faces, max_influences=4)
    vertices, faces = body.vertices, body.faces
    actor = Actor(name, skeleton, vertices, faces, body.weights, skinning=skinning)
    frames = part_frames(skeleton, vertices, actor.vertex_parts)
    actor.uv, _ = cylindrical_uv(vertices, faces, actor.vertex_parts, frames)
    if clothing is not None:
        actor.clothing = copy.deepcopy(clothing)
    elif outfit == "everyday":
        actor.clothing = everyday_clothing(cloth_rng)
    else:
        actor.clothing = random_clothing(cloth_rng)
    actor.texture = texture_atlas(actor.clothing, frames, texture_size)
    actor.markers = place_markers(vertices, faces, skeleton, offset=marker_offset)
    actor.meta = {
        "source": GENERATOR_NAME,
        "generator_version": GENERATOR_VERSION,
        "shape": shape.to_dict(),
        "seed": int(seed),
        "options": {"target_faces": target_faces, "voxel": voxel, "texture_size": texture_size, "marker_offset": marker_offset},
    }
    if outfit != "random":
        actor.meta["outfit"] = outfit
    return actor


def repaint(actor: Actor, clothing: Clothing, texture_size: int | None = None) -> Actor:
    """A copy of ``actor`` wearing ``clothing``: the atlas repainted on the actor's own UV
    frames (:func:`~mhhi.synth.actors.uv.part_frames` of its rest mesh), at ``texture_size``
    (default: the side of its current texture, else 2048). Mesh, weights, UVs and markers are
    shared with the input, which is not modified; ``meta`` is a new dict with
    ``options.texture_size`` updated and ``repainted: True``.
    """
    if not isinstance(clothing, Clothing):
        raise ValueError(f"repaint: clothing must be a Clothing, got {type(clothing).__name__}")
    if texture_size is None:
        texture_size = 2048 if actor.texture is None else int(actor.texture.shape[0])
    if int(texture_size) != texture_size or texture_size <= 0 or texture_size % GRID:
        raise ValueError(f"repaint: texture_size must be a positive multiple of {GRID}, got {texture_size}")
    frames = part_frames(actor.skeleton, actor.vertices, actor.vertex_parts)
    texture = texture_atlas(clothing, frames, int(texture_size))
    out = copy.copy(actor)
    out.clothing = copy.deepcopy(clothing)
    out.texture = texture
    out.meta = copy.deepcopy(actor.meta)
    if isinstance(out.meta.get("options"), dict) and "texture_size" in out.meta["options"]:
        out.meta["options"]["texture_size"] = int(texture_size)
    out.meta["repainted"] = True
    return out
