"""The performer: the person who is filmed (body plus garments), as opposed to the template a
tracker is given (``actors/``, a scan of the performer at the ``studio`` and ``hard`` realism
levels, :mod:`mhhi.synth.realism`).

* :func:`assemble_performer` joins a body actor and its fitted garments
  (:class:`mhhi.synth.garments.Garment`) into one :class:`mhhi.actor.Actor`: the body's vertices
  and faces first (so the body's marker vertex ids and face order stay valid), then each
  garment's; one texture atlas with the body's atlas on top and each garment's fabric in a band
  below it (UVs remapped); garment vertices carry the weights of their nearest body vertex (used
  for part labels and for the rest-pose plates, never to pose them).
* :func:`performer_surfaces` gives the performer's world vertices in every frame of a motion:
  the body skinned (``clean``) or deformed (:func:`mhhi.synth.body_deformation.deform_body`), and
  the garments simulated as cloth against both bodies
  (:func:`mhhi.synth.cloth_sim.simulate_garments`). The synthesizer writes them to
  ``gt/surfaces/`` before any frame is rendered and renders from them.
"""
from __future__ import annotations

import numpy as np

from mhhi.actor import Actor

#: height of each garment's band in the performer's texture atlas, as a fraction of its width
GARMENT_BAND = 0.5


def _resize(img: np.ndarray, w: int, h: int) -> np.ndarray:
    import cv2

    if img.shape[1] == w and img.shape[0] == h:
        return img
    return cv2.resize(np.ascontiguousarray(img), (w, h), interpolation=cv2.INTER_AREA)


def assemble_performer(body: Actor, garments: list) -> Actor:
    """One actor of ``body`` and ``garments`` (the module doc says how the arrays are joined).
    Without garments the body itself is returned."""
    if not garments:
        return body
    V = body.n_vertices
    verts, faces, weights = [body.vertices], [body.faces], [body.weights]
    S = body.texture.shape[1] if body.texture is not None else 1024
    band = max(4, int(round(GARMENT_BAND * S)))
    H = (body.texture.shape[0] if body.texture is not None else S) + band * len(garments)
    tex = np.zeros((H, S, 3), np.uint8)
    top = 0
    if body.texture is not None:
        tex[: body.texture.shape[0]] = body.texture
        top = body.texture.shape[0]
    else:
        tex[:S] = 153
        top = S
    uvs = []
    if body.uv is not None:
        uv = body.uv.copy()
        uv[..., 1] = uv[..., 1] * (top / H)
        uvs.append(uv)
    else:
        uvs.append(np.full((len(body.faces), 3, 2), 0.5 * top / H))
    offset = V
    for g in garments:
        verts.append(np.asarray(g.vertices, np.float64))
        faces.append(np.asarray(g.faces, np.int64) + offset)
        weights.append(np.asarray(g.weights, np.float64))
        tex[top: top + band] = _resize(np.asarray(g.texture, np.uint8), S, band)
        uv = np.asarray(g.uv, np.float64).copy()
        # keep half a texel away from the band's edges so bilinear lookups stay inside it
        uv[..., 1] = (top + 0.5 + np.clip(uv[..., 1], 0.0, 1.0) * (band - 1.0)) / H
        uvs.append(uv)
        top += band
        offset += len(g.vertices)
    meta = dict(body.meta)
    meta["garments"] = [{"name": g.name, "n_vertices": int(len(g.vertices)), "n_faces": int(len(g.faces))}
                        for g in garments]
    meta["body_vertices"] = int(V)
    return Actor(body.name, body.skeleton, np.concatenate(verts), np.concatenate(faces),
                 np.concatenate(weights), uv=np.concatenate(uvs), texture=tex, clothing=body.clothing,
                 markers=body.markers, skinning=body.skinning, meta=meta)


def performer_surfaces(bodies: list[Actor], garments: list[list], poses: np.ndarray, fps: float, seed: int,
                       *, deformation: bool, progress: bool = False) -> tuple[list[np.ndarray], dict]:
    """Per actor the performer's world vertices in every frame, ``(T, V_k, 3)`` float32 (body then
    garments, the order of :func:`assemble_performer`), and a report: seconds of the body
    deformation and of the cloth (``deformation_s``, ``cloth_s``) and, with garments, the
    simulation's per-frame deepest cloth vertex in each body (``penetration_mm`` (T, n_actors)).

    bodies : the body actors; garments : per actor its fitted garments (may be empty);
    poses : (T, n_actors, 39); deformation : deform the bodies beyond skinning (else skin them).
    """
    import time

    poses = np.asarray(poses, dtype=np.float64)
    t0 = time.perf_counter()
    if deformation:
        from .body_deformation import deform_body

        body_verts = [np.asarray(deform_body(b, poses[:, k], fps, int(np.random.SeedSequence([seed, 77, k]).generate_state(1)[0])),
                                 np.float64) for k, b in enumerate(bodies)]
    else:
        body_verts = [b.skin(poses[:, k]) for k, b in enumerate(bodies)]
    report: dict = {"deformation_s": time.perf_counter() - t0, "cloth_s": 0.0}
    cloth = [[] for _ in bodies]
    if any(garments):
        from .cloth_sim import simulate_garments

        t0 = time.perf_counter()
        sim: dict = {}
        cloth = simulate_garments(bodies, garments, body_verts, poses, fps, progress=progress, stats=sim)
        report["cloth_s"] = time.perf_counter() - t0
        report["penetration_mm"] = sim.get("penetration_mm")
    surfaces = [np.concatenate([bv] + [np.asarray(c, np.float64) for c in cloth[k]], axis=1).astype(np.float32)
                for k, bv in enumerate(body_verts)]
    return surfaces, report


__all__ = ["assemble_performer", "performer_surfaces", "GARMENT_BAND"]
