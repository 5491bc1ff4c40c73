"""The synthesizer pipeline: a :class:`SynthConfig` in, a validated sequence folder out.

``synthesize(config, out)`` does, in order (every file through
:class:`mhhi.sequence_writer.SequenceWriter`, so atomically):

1. generates the two actors (``mhhi.synth.actors.generator.generate_actor``, seeded) and, by
   the realism level (:mod:`mhhi.synth.realism`, :func:`build_cast`), fits their garments
   (:mod:`mhhi.synth.garments`), joins body and garments into the performer
   (:mod:`mhhi.synth.performer`) and scans it (:mod:`mhhi.synth.actors.scan`) for the template;
2. generates the motion with ``mhhi.synth.interactions.generate_interaction`` (or takes the
   ``poses`` given);
3. writes ``meta.json`` (the generator block holds the full config, the seed and, for given
   poses, a hash of them), the calibration, the templates (``actors/``), the performers
   (``gt/performers/``, unless the level is ``clean``: then they are the templates) and
   ``gt/markers.json``; then the performers' surfaces of every frame (``gt/surfaces/``: the
   body skinned or deformed, :mod:`mhhi.synth.body_deformation`, and the garments simulated,
   :mod:`mhhi.synth.cloth_sim`; missing ones only, so a resumed run reuses them), which every
   frame below is rendered from; with
   ``calibration_error`` ``calibration/`` gets the estimated rig
   (:mod:`mhhi.synth.calibration_error`) and ``gt/calibration/`` the true one, which every
   image, label and marker visibility below is rendered with;
4. renders one clean background plate per camera: the actors are moved 50 m below the floor
   (out of every view and below the floor, so they cast no shadow) and the studio is rendered
   at ``plate_spp`` (default 4 x spp);
5. renders every missing frame (frames are independent jobs on :func:`mhhi.executor.make_executor`):
   skin both actors, render colour (``spp``; through the camera model of :mod:`mhhi.synth.sensor`
   when the config or its level switches an effect on: sub-frames for motion blur and sync
   offsets, then noise, mosaic, white balance, exposure, vignetting; with ``denoise`` each render is
   denoised first, :mod:`mhhi.synth.denoise`), labels and depth of all cameras (batched), derive the
   foreground silhouette by background subtraction, and write images, silhouettes, gt labels,
   depth, gt silhouettes (person > 0) and the gt frame (poses, joints, markers, marker
   visibility, ``penetration_mm``);
6. validates the folder (``SequenceWriter.finalize``).

Background subtraction (``silhouettes/``)
------------------------------------------
Computed from the rendered frame ``I`` and the camera's plate ``B`` (both 8-bit sRGB, as
written), per pixel:

1. difference: ``d = | G_s * (I - B) |``, the Euclidean norm over the three channels of the
   signed difference smoothed by a Gaussian of ``bg_blur_sigma`` pixels (averages away part of
   the per-pixel path-tracing noise before thresholding); foreground where ``d > bg_threshold``;
2. shadows: a pixel is a cast shadow, and so background, when it is darker than the plate by
   the same factor in every channel: with ``r_c = (G_s * I_c + 1) / (G_s * B_c + 1)`` and
   ``l = mean_c r_c``, when ``0.35 < l < 0.95`` and ``max_c |r_c - l| < bg_shadow_chroma``
   (0 = no shadow test; grey clothing darker than the backdrop is lost with it, as in a real
   studio);
3. clean-up: a morphological close with a ``bg_morph_px`` square (fills pin holes and one-pixel
   gaps), then connected foreground regions (8-connected) smaller than ``bg_min_area`` pixels
   are dropped (noise specks).

Shadows that the test misses, noise and colours close to the backdrop's (dark hair, shaded
skin) make it imperfect on purpose, like real footage; ``gt/silhouettes`` holds the exact
mask.

Marker visibility
-----------------
Marker ``m`` of actor ``a`` is visible in camera ``c`` when it projects inside the image, lies
in front of the camera and its camera depth is within :data:`MARKER_DEPTH_TOL_M` (2 cm) of the
rendered depth (``gt/depth`` before millimetre rounding) at the nearest pixel centre.

Determinism and resuming
------------------------
Every random number comes from ``config.seed``: actor seeds are explicit, and the colour render
of frame ``f`` (all cameras in one batched Mitsuba call, so a camera's noise also depends on the
rig it is rendered with) uses the Mitsuba seed ``SeedSequence([seed, f])``, the plates
``SeedSequence([seed, PLATE])``; sensor and marker noise use their own streams.
So the same config gives identical labels and ground truth and bit-identical images, whichever
worker renders a frame. Rerunning on an existing output with the same config resumes:
only :meth:`SequenceWriter.missing_frames` are rendered.

Workers build their renderer once per process (Mitsuba objects do not pickle): a cache keyed by
the sequence path holds the actors (loaded from the sequence folder, so every process renders the
same meshes), the plates (read back from disk) and the :class:`mhhi.synth.render.Renderer`.
"""
from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from .config import PRESETS, ConfigError, SynthConfig
from .performer import performer_surfaces

GENERATOR_NAME = "mhhi.synth"
#: written to meta.json; bumped whenever the same config would render different files
#: (4: gt/surfaces/ and the realism levels; 5: the levels' cameras, lights and appearance;
#: at `clean` the images and labels are those of 3)
GENERATOR_VERSION = "5"
MARKER_DEPTH_TOL_M = 0.02
#: how far below the floor the actors are put for the background plates (metres)
PLATE_DROP_M = 50.0
_PLATE = 2**31 - 1  # SeedSequence entropy word of the plates (no frame has this index)
_SENSOR, _MARKER = 1, 2  # noise stream tags


# --------------------------------------------------------------------------- seeds and helpers


def frame_seed(seed: int, frame: int, cam: int | None = None) -> int:
    """Mitsuba seed (uint32) of the colour render of ``frame`` (all cameras are rendered in one
    batched call, :meth:`mhhi.synth.render.Renderer.render_colors`); with ``cam``, of one camera."""
    words = [int(seed), int(frame)] + ([] if cam is None else [int(cam)])
    return int(np.random.SeedSequence(words).generate_state(1)[0])


def _noise_rng(seed: int, tag: int, frame: int, cam: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), 1000 + tag, int(frame), int(cam)]))


def background_subtraction(image: np.ndarray, plate: np.ndarray, threshold: float, *, blur_sigma: float = 0.5,
                           shadow_chroma: float = 0.02, morph_px: int = 3, min_area: int = 15) -> np.ndarray:
    """(H, W) bool foreground of ``image`` (H, W, 3) against its background ``plate`` (same shape),
    both 8-bit: the smoothed colour difference above ``threshold``, less cast shadows, closed
    with a ``morph_px`` square, less regions under ``min_area`` pixels (the module doc has the
    equations)."""
    import cv2

    if image.shape != plate.shape or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"background_subtraction: image {image.shape} and plate {plate.shape} must both be (H, W, 3)")
    img, bg = image.astype(np.float32), plate.astype(np.float32)

    def smooth(x):
        return cv2.GaussianBlur(x, (0, 0), blur_sigma) if blur_sigma > 0 else x

    diff = smooth(img - bg)
    m = np.einsum("hwc,hwc->hw", diff, diff) > float(threshold) ** 2
    if shadow_chroma > 0:
        ratio = (smooth(img) + 1.0) / (smooth(bg) + 1.0)
        lum = ratio.mean(axis=2)
        m &= ~((lum > 0.35) & (lum < 0.95) & (np.abs(ratio - lum[..., None]).max(axis=2) < shadow_chroma))
    m = m.astype(np.uint8)
    if morph_px > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, np.ones((morph_px, morph_px), np.uint8))
    if min_area > 1:
        _, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        keep = stats[:, cv2.CC_STAT_AREA] >= min_area
        keep[0] = False
        return keep[lab]
    return m > 0


def marker_visibility(camera, markers: np.ndarray, depth: np.ndarray, tol: float = MARKER_DEPTH_TOL_M) -> np.ndarray:
    """(N,) bool: markers (N, 3) seen by ``camera`` given its rendered depth image (H, W)
    (camera z in metres, NaN = no surface); see the module doc."""
    pts = np.asarray(markers, dtype=np.float64).reshape(-1, 3)
    z = camera.depth(pts)
    uv = camera.project(pts)
    ok = (z > 0) & np.all(np.isfinite(uv), axis=1)
    iu = np.rint(np.where(ok, uv[:, 0], -1)).astype(np.int64)
    iv = np.rint(np.where(ok, uv[:, 1], -1)).astype(np.int64)
    ok &= (iu >= 0) & (iu < camera.width) & (iv >= 0) & (iv < camera.height)
    d = np.full(len(pts), np.nan)
    d[ok] = depth[iv[ok], iu[ok]]
    vis = np.zeros(len(pts), bool)
    vis[ok] = np.isfinite(d[ok]) & (np.abs(z[ok] - d[ok]) <= tol)
    return vis


# --------------------------------------------------------------------------- worker side

_WORKER: dict[str, dict] = {}


def _config_from_meta(meta) -> SynthConfig:
    d = dict(meta.generator.config)
    d.pop("motion", None)
    return SynthConfig.from_dict(d)


def _worker_state(path: str) -> dict:
    """Per process, per sequence: writer, config, actors, plates and renderer (built once).
    ``rig`` is the true calibration the images are rendered with (``gt/calibration/`` when
    ``calibration/`` holds an estimate)."""
    key = path + ":" + hashlib.sha256((Path(path) / "meta.json").read_bytes()).hexdigest()
    st = _WORKER.get(key)
    if st is None:
        from mhhi.actor import Actor
        from mhhi.sequence import Sequence
        from mhhi.sequence_writer import SequenceWriter

        from .render import Renderer

        seq = Sequence.open(path, check=False)
        config = _config_from_meta(seq.meta)
        # the performers are rendered (gt/performers/, or actors/ when they are the template)
        actors = [seq.gt.performer(a) for a in seq.meta.actors]
        gt_rig = seq.gt.calibration
        true_rig = seq.rig if gt_rig is None else gt_rig
        st = {
            "seq": seq,
            "rig": true_rig,
            "config": config,
            # the main writer of synthesize holds the folder's lock; workers never take it
            "writer": SequenceWriter(path, seq.meta, seq.rig, true_rig=gt_rig,
                                     jpeg_quality=config.jpeg_quality or 95, lock=False),
            "actors": actors,
            "renderer": Renderer(true_rig, actors, studio=_render_studio(config)),
            "effects": config.effective_camera_effects(),
            "plates": {},
        }
        _WORKER.clear()  # one sequence at a time per process: free the previous renderer
        _WORKER[key] = st
    return st


def _render_studio(config: SynthConfig) -> dict:
    """The renderer's scene options: the config's studio, with its integrator when not ``path``."""
    studio = config.effective_studio()
    if config.effective_integrator() != "path":
        studio["integrator"] = config.effective_integrator()
    return studio


def _denoise_kw(config: SynthConfig) -> dict:
    """The renderer's ``denoise`` keyword when the config denoises (none otherwise: the calls of before)."""
    return {} if config.denoise is None else {"denoise": config.denoise}


def _plate(st: dict, cam: int) -> np.ndarray:
    if cam not in st["plates"]:  # (a caller of render_frame_with may put plates in here)
        st["plates"][cam] = st["seq"].background(cam)
    return st["plates"][cam]


def render_plates(path: str, cams: list[int]) -> None:
    """Render and write the clean background plates of ``cams`` (actors dropped below the floor)."""
    st = _worker_state(path)
    cfg, r, w = st["config"], st["renderer"], st["writer"]
    drop = np.array([0.0, 0.0, -PLATE_DROP_M])
    r.set_poses([a.vertices + drop for a in st["actors"]])
    # always all cameras in one batch (a camera's noise depends on its batch), write the missing
    spp, seed = cfg.plate_spp or 4 * cfg.spp, frame_seed(cfg.seed, _PLATE)
    if _through_camera(st):
        linear = r.render_colors_linear(spp=spp, seed=seed, **_denoise_kw(cfg))
        imgs = [None] * len(linear)
        for c in cams:
            imgs[c] = _plate_through_camera(st, c, linear[c])
    else:
        imgs = r.render_colors(spp=spp, seed=seed, **_denoise_kw(cfg))
    for c in cams:
        w.write_background(c, imgs[c])
    st["plates"].clear()


#: empty frames a background plate averages (through the camera model: its noise is this much lower)
PLATE_FRAMES = 8


def _through_camera(st: dict) -> bool:
    """Whether the images go through the camera model (:mod:`mhhi.synth.sensor`): some effect is on,
    or the light is not white (a camera white-balances). Otherwise they are the renders, as before."""
    return st["effects"].enabled or not np.array_equal(st["renderer"].illuminant, np.ones(3))


def _develop(st: dict, c: int, linear: np.ndarray, frame: int) -> np.ndarray:
    from .sensor import apply_camera

    return apply_camera(linear, st["rig"][c], st["effects"], seed=st["config"].seed, cam_index=c, frame=frame,
                        illuminant_rgb=st["renderer"].illuminant)


def _plate_through_camera(st: dict, c: int, linear: np.ndarray) -> np.ndarray:
    """A clean plate as a studio makes one: the mean of :data:`PLATE_FRAMES` stored empty frames
    (each with its own sensor noise), rounded to 8 bits."""
    acc = np.zeros(linear.shape, np.float64)
    for i in range(PLATE_FRAMES):
        acc += _develop(st, c, linear, _PLATE - 1 - i)
    return np.clip(np.rint(acc / PLATE_FRAMES), 0, 255).astype(np.uint8)


def render_frame(job: tuple) -> dict:
    """One frame, every camera: render, derive, write. ``job = (path, frame, poses (2, 39),
    penetration_mm or None[, neighbours])``, ``neighbours`` the poses of the frames before and after
    (None at the clip's ends; for motion blur and sync offsets). Returns seconds per stage and the
    number of colour renders."""
    path, f, poses, penetration = job[:4]
    neighbours = job[4] if len(job) > 4 else (None, None)
    t0 = time.perf_counter()
    st = _worker_state(path)
    setup = time.perf_counter() - t0
    res = render_frame_with(st, f, poses, penetration, neighbours)
    res["seconds"]["setup"] = setup
    return res


def render_frame_with(st: dict, f: int, poses: np.ndarray, penetration: float | None = None,
                      neighbours: tuple = (None, None)) -> dict:
    """:func:`render_frame` with the worker state ``st`` given (``config``, ``renderer``,
    ``writer``, ``actors``, ``rig`` (the true one) or ``seq``, ``plates``: see :func:`_worker_state`).

    Through the camera model (:func:`_through_camera`) each camera's image is the mean of the
    linear renders at its exposure's sub-frame times (:func:`mhhi.synth.sensor.exposure_times`:
    a shutter of ``exposure_ms`` around the frame's time, shifted by the camera's sync offset),
    the performers' vertices interpolated linearly between the frame and its neighbours
    (:func:`_vertices_at`), the spp split over the sub-frames; then developed by
    :func:`mhhi.synth.sensor.apply_camera`. The labels are rendered at the camera's offset time
    (what it saw), the ground-truth poses and markers are those of the frame's time.

    Stages (seconds in the result): ``skin`` (skinning, joints, markers and the vertex update),
    ``color`` (all cameras in one batched render, :meth:`mhhi.synth.render.Renderer.render_colors`),
    ``labels`` (labels and depth of all cameras, batched), ``derive`` (sensor noise, background
    subtraction, marker visibility) and ``io`` (writing the files)."""
    t = {"skin": 0.0, "color": 0.0, "labels": 0.0, "derive": 0.0, "io": 0.0}
    cfg, r, w, actors = st["config"], st["renderer"], st["writer"], st["actors"]
    rig = st["rig"] if "rig" in st else st["seq"].rig
    t0 = time.perf_counter()
    poses = np.asarray(poses, dtype=np.float64)
    verts = _frame_vertices(st, f, poses)
    joints = np.stack([a.joints(p) for a, p in zip(actors, poses)])
    markers = np.stack([a.marker_positions(p, v) for a, p, v in zip(actors, poses, verts)])
    if "effects" in st and _through_camera(st):
        t1 = time.perf_counter()
        rgbs, labels, n_renders = _render_through_cameras(st, f, poses, verts, neighbours)
        t3 = t2 = time.perf_counter()
    else:
        r.set_poses(verts)
        t1 = time.perf_counter()
        rgbs = r.render_colors(spp=cfg.spp, seed=frame_seed(cfg.seed, f), **_denoise_kw(cfg))
        t2 = time.perf_counter()
        labels = r.render_all_labels()
        t3 = time.perf_counter()
        n_renders = len(rig)
    t["skin"], t["color"], t["labels"] = t1 - t0, t2 - t1, t3 - t2
    visible = np.zeros((len(rig), len(actors), markers.shape[1]), bool)
    for c, cam in enumerate(rig):
        t0 = time.perf_counter()
        rgb, lab = rgbs[c], labels[c]
        if cfg.sensor_noise_sigma > 0:
            noise = _noise_rng(cfg.seed, _SENSOR, f, c).normal(0.0, cfg.sensor_noise_sigma, rgb.shape)
            rgb = np.clip(np.rint(rgb + noise), 0, 255).astype(np.uint8)
        sil = background_subtraction(rgb, _plate(st, c), cfg.bg_threshold, blur_sigma=cfg.bg_blur_sigma,
                                      shadow_chroma=cfg.bg_shadow_chroma, morph_px=cfg.bg_morph_px,
                                      min_area=cfg.bg_min_area)
        for k in range(len(actors)):
            visible[c, k] = marker_visibility(cam, markers[k], lab["depth"])
        t1 = time.perf_counter()
        w.write_image(c, f, rgb)
        w.write_silhouette(c, f, sil)
        w.write_gt_labels(c, f, person=lab["person"], part=lab["part"], depth=lab["depth"], silhouette=lab["person"] > 0)
        t2 = time.perf_counter()
        t["derive"] += t1 - t0
        t["io"] += t2 - t1
    t0 = time.perf_counter()
    out_markers = markers
    if cfg.marker_noise_mm > 0:
        out_markers = markers + _noise_rng(cfg.seed, _MARKER, f).normal(0.0, cfg.marker_noise_mm / 1000.0, markers.shape)
    extra = {} if penetration is None else {"penetration_mm": np.float64(penetration)}
    # the gt frame last: a frame is complete only when all its files exist
    w.write_gt_frame(f, poses=poses, joints=joints, markers=out_markers, marker_visible=visible, **extra)
    t["io"] += time.perf_counter() - t0
    return {"frame": f, "seconds": t, "color_renders": n_renders}


def _frame_vertices(st: dict, f: int, poses: np.ndarray) -> list[np.ndarray]:
    """The performers' vertices at frame ``f``: skinned at ``clean`` (generator version 3's files),
    else the simulated surfaces of ``gt/surfaces/`` (written before any frame was rendered)."""
    if st["config"].realism == "clean":
        return [a.skin(p) for a, p in zip(st["actors"], poses)]
    return [_stored_surface(st, f, a.name) for a in st["actors"]]


def _vertices_at(at_frame, f: int, tau: float, n_frames: int) -> list[np.ndarray]:
    """The vertices at time ``f + tau`` (frames, ``|tau| <= 1``), linear between frame ``f`` and the
    neighbour on ``tau``'s side, ``V(f + tau) = V_f + tau (V_{f+1} - V_f)`` for ``tau >= 0`` and
    ``V_f + tau (V_f - V_{f-1})`` otherwise; at the clip's ends the other neighbour's velocity is
    used (linear extrapolation; a one-frame clip stands still). ``at_frame(g)`` gives frame ``g``'s."""
    tau = float(np.clip(tau, -1.0, 1.0))
    if tau == 0.0 or n_frames < 2:
        return at_frame(f)
    g = f + 1 if (tau > 0 and f + 1 < n_frames) or f == 0 else f - 1
    vf, vg = at_frame(f), at_frame(g)
    step = 1.0 if g > f else -1.0  # V_g - V_f spans `step` frames
    return [a + (tau / step) * (b - a) for a, b in zip(vf, vg)]


def _subframe_seed(seed: int, f: int, k: int, cam: int = -1) -> int:
    return int(np.random.SeedSequence([int(seed), int(f), 5000 + int(k), int(cam) + 1]).generate_state(1)[0])


def _render_through_cameras(st: dict, f: int, poses: np.ndarray, verts: list, neighbours: tuple):
    """(images, labels, number of renders) of frame ``f`` through the camera model
    (:func:`render_frame_with`'s docstring)."""
    from .sensor import camera_draws, exposure_times, spp_split

    cfg, r, eff = st["config"], st["renderer"], st["effects"]
    rig = st["rig"]
    n_frames = int(st["writer"].meta.n_frames)
    cache = {f: verts}

    def at_frame(g: int) -> list[np.ndarray]:
        if g not in cache:
            nb = neighbours[0] if g < f else neighbours[1]
            if nb is None and cfg.realism == "clean":  # skinned: the neighbour's poses are needed
                raise ValueError(f"frame {f}: the poses of frame {g} are needed for motion blur")
            cache[g] = _frame_vertices(st, g, None if nb is None else np.asarray(nb, np.float64))
        return cache[g]

    offsets = [camera_draws(eff, cfg.seed, c)["sync_offset_ms"] for c in range(len(rig))]
    times = [exposure_times(eff, cfg.fps, o) for o in offsets]
    split = spp_split(cfg.spp, len(times[0]))
    linear: list = [None] * len(rig)
    labels: list = [None] * len(rig)
    n = 0
    den = cfg.denoise

    def subframes(spp: int, seed: int, cams=None) -> list:
        # denoising: the views with their albedo and normal, denoised once from their mean
        if den is not None:
            return r.render_views(spp=spp, seed=seed, cams=cams, aux=True)
        return r.render_colors_linear(spp=spp, seed=seed, cams=cams)

    def mean(c: int, items: list):
        if den is None:
            return np.mean(items, axis=0)  # equal weight per sub-frame time
        view = {key: np.mean([v[key] for v in items], axis=0) for key in items[0]}
        return r.finish_view(c, view, denoise=den)

    if not any(offsets):  # synchronised: all cameras in one batch per sub-frame time
        imgs = []
        for k, (tau, spp) in enumerate(zip(times[0], split)):
            r.set_poses(_vertices_at(at_frame, f, tau, n_frames))
            imgs.append(subframes(spp, _subframe_seed(cfg.seed, f, k)))
            n += len(rig)
        for c in range(len(rig)):
            linear[c] = mean(c, [im[c] for im in imgs])
        r.set_poses(verts)
        labels = r.render_all_labels()
    else:  # each camera at its own times
        for c in range(len(rig)):
            imgs = []
            for k, (tau, spp) in enumerate(zip(times[c], split)):
                r.set_poses(_vertices_at(at_frame, f, tau, n_frames))
                imgs.append(subframes(spp, _subframe_seed(cfg.seed, f, k, c), cams=[c])[0])
                n += 1
            linear[c] = mean(c, imgs)
            r.set_poses(_vertices_at(at_frame, f, offsets[c] * cfg.fps / 1000.0, n_frames))
            labels[c] = r.render_all_labels(cams=[c])[0]
    rgbs = [_develop(st, c, linear[c], f) for c in range(len(rig))]
    return rgbs, labels, n


def _stored_surface(st: dict, f: int, actor: str) -> np.ndarray:
    from mhhi.sequence import Sequence

    seq = st.get("seq")
    if seq is None:
        seq = st["seq"] = Sequence.open(st["writer"].path, check=False)
    return seq.gt.surface(f, actor)


# --------------------------------------------------------------------------- main side


def generate_actors(config: SynthConfig) -> list:
    """The two body actors, dressed by the config's appearance (``outfit``; with ``same_colours``
    actor B repainted in actor A's colours, :func:`mhhi.synth.actors.clothing.same_colours`)."""
    from mhhi.synth.actors.generator import generate_actor
    from mhhi.synth.actors.proportions import ShapeParams

    look = config.effective_appearance()
    outfit = look["outfit"]
    extra = {} if outfit == "random" else {"outfit": outfit}
    bodies = [
        _cached(("body", n, sd, repr(s), config.actor_faces, config.texture_size) + ((outfit,) if extra else ()),
                lambda n=n, sd=sd, s=s: generate_actor(n, None if s is None else ShapeParams(**s), seed=sd,
                                                       target_faces=config.actor_faces,
                                                       texture_size=config.texture_size, **extra))
        for n, sd, s in zip(config.actor_names, config.actor_seeds, config.actor_shapes)
    ]
    if look["same_colours"]:
        from mhhi.synth.actors.clothing import same_colours
        from mhhi.synth.actors.generator import repaint

        a, b = bodies
        key = ("same-colours", config.actor_names, config.actor_seeds, repr(config.actor_shapes), config.actor_faces,
               config.texture_size, outfit)
        bodies = [a, _cached(key, lambda: repaint(b, same_colours(a.clothing, b.clothing)))]
    return bodies


_ACTOR_CACHE: dict[tuple, Any] = {}


def _cached(key: tuple, make):
    """Actors and scans are deterministic functions of their parameters and cost seconds each:
    keep the last few per process (a suite synthesizes many sequences of the same actors)."""
    if key not in _ACTOR_CACHE:
        if len(_ACTOR_CACHE) >= 8:
            _ACTOR_CACHE.pop(next(iter(_ACTOR_CACHE)))
        _ACTOR_CACHE[key] = make()
    return _ACTOR_CACHE[key]


def _actor_seed(config: SynthConfig, k: int, tag: int) -> int:
    return int(np.random.SeedSequence([config.seed, config.actor_seeds[k], tag]).generate_state(1)[0])


def wardrobes(config: SynthConfig) -> list[list[str]]:
    """Per actor the garment names it wears: ``config.wardrobe`` or drawn from the realism level's
    wardrobe (:func:`mhhi.synth.garments.draw_wardrobe`, seeded by the seed and the actor's seed)."""
    from .realism import realism_level

    level = realism_level(config.realism)
    if config.wardrobe is not None:
        return [list(w) for w in config.wardrobe]
    if level.wardrobe is None:
        return [[] for _ in config.actor_names]
    from .garments import draw_wardrobe

    return [list(draw_wardrobe(level.wardrobe, np.random.default_rng(_actor_seed(config, k, 11))))
            for k in range(len(config.actor_names))]


def build_cast(config: SynthConfig, bodies: list | None = None) -> dict:
    """The people of a sequence: ``bodies`` (the generated body actors), ``garments`` (per actor its
    fitted :class:`mhhi.synth.garments.Garment` s), ``performers`` (body plus garments,
    :func:`mhhi.synth.performer.assemble_performer`: what is rendered) and ``templates`` (what
    ``actors/`` holds: the performers at ``clean``, their scans
    (:func:`mhhi.synth.actors.scan.scan_actor`) otherwise)."""
    from .performer import assemble_performer
    from .realism import realism_level

    level = realism_level(config.realism)
    bodies = generate_actors(config) if bodies is None else bodies
    names = wardrobes(config)
    garments = []
    if any(names):
        from .garments import fit_garment

        for k, (body, ws) in enumerate(zip(bodies, names)):
            rng = np.random.default_rng(_actor_seed(config, k, 12))
            garments.append([fit_garment(g, body, rng) for g in ws])
    else:
        garments = [[] for _ in bodies]
    if config.effective_appearance()["same_colours"] and len(garments) == 2:
        import dataclasses

        fabric = {g.name: g for g in garments[0]}  # B's garments in A's fabric where both wear one
        garments[1] = [dataclasses.replace(g, texture=fabric[g.name].texture.copy(),
                                           fabric={**g.fabric, "pattern": fabric[g.name].fabric.get("pattern")})
                       if g.name in fabric else g for g in garments[1]]
    performers = [assemble_performer(b, g) for b, g in zip(bodies, garments)]
    if level.scan:
        from .actors.scan import scan_actor

        key = (config.actor_faces, config.texture_size, config.actor_shapes, repr(config.effective_appearance()))
        templates = [_cached(("scan", n, s, tuple(names[k]), key, config.seed),
                             lambda p=p, k=k: scan_actor(p, seed=_actor_seed(config, k, 13)))
                     for k, (p, n, s) in enumerate(zip(performers, config.actor_names, config.actor_seeds))]
    else:
        templates = performers
    return {"bodies": bodies, "garments": garments, "performers": performers, "templates": templates,
            "wardrobes": names, "level": level}


def generate_motion(config: SynthConfig, actors: list) -> tuple[np.ndarray, np.ndarray | None]:
    """(poses (T, 2, 39), penetration_mm (T,) or None) from ``mhhi.synth.interactions``."""
    try:
        from .interactions import generate_interaction
    except ImportError as exc:
        raise ImportError(
            f"mhhi.synth.interactions is not available ({exc}); pass poses=... to synthesize() explicitly"
        ) from None
    clip = generate_interaction(config.interaction, actors, config.n_frames, config.fps, config.seed,
                                **config.interaction_params)
    pen = getattr(clip, "penetration_mm", None)
    return np.asarray(clip.poses, dtype=np.float64), (None if pen is None else np.asarray(pen, dtype=np.float64))


def _rig_note(config: SynthConfig) -> str:
    if config.calibration is None:
        return f"{config.preset} preset"
    return f"calibration {config.calibration_source or 'given'}, {config.fps:g} fps of the {config.preset} preset"


def _render_note(config: SynthConfig) -> str:
    """How the images were rendered, for meta.json's notes: the Mitsuba variant chosen here
    (:func:`mhhi.synth.mitsuba_variant.choose_variant`; another variant renders other images for
    the same seed, so a resume there is refused), the spp, a non-default integrator, the denoiser."""
    from .mitsuba_variant import choose_variant

    note = f"rendered with Mitsuba {choose_variant()} at {config.spp} spp"
    if config.effective_integrator() != "path":
        note += f", {config.effective_integrator()} integrator"
    if config.denoise is not None:
        note += f", denoised with OIDN ({config.denoise})"
    return note


def _check_denoiser(config: SynthConfig) -> None:
    if config.denoise is not None:
        from .denoise import available

        if not available():
            raise ConfigError(f"denoise is {config.denoise!r} but Intel Open Image Denoise is not available here: "
                              f"pip install 'mhhi[denoise]' (the pyoidn package), or set denoise to null")


def _poses_digest(poses: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(poses, dtype=np.float64).tobytes()).hexdigest()


def synthesize(config: SynthConfig, out: str | os.PathLike, *, poses: np.ndarray | None = None,
               penetration_mm: np.ndarray | None = None, workers: int | None = None,
               scheduler: Any = None, progress: bool = True, timings: dict | None = None,
               overwrite: bool = False) -> Path:
    """Render the sequence of ``config`` into ``out`` (resuming an existing one) and validate it.

    poses : (n_frames, 2, 39) motion to use instead of ``mhhi.synth.interactions`` (its SHA-256 is
        saved in meta.json, so a resume with other poses is refused); ``penetration_mm``
        (n_frames,) goes with it (optional)
    workers, scheduler : see :func:`mhhi.executor.make_executor`; ``workers=1`` renders here
    overwrite : replace an existing sequence in ``out`` whose meta differs (else refused)
    timings : a dict filled with ``frames_rendered``, ``color_renders``, per-stage seconds
        summed over frames (``skin``, ``color``, ``labels``, ``derive``, ``io``, ``setup``),
        ``actors``, ``motion``, ``plates`` and ``total`` seconds
    The main writer holds ``out/.mhhi-writer.lock`` for the whole run (removed at the end, on errors
    and Ctrl-C too): a concurrent run with another config fails at once, one with the same waits
    for it and then resumes (:class:`mhhi.sequence_writer.SequenceWriter`, ``lock=True``).
    Returns the sequence folder. Raises :class:`mhhi.sequence.SequenceError` when ``out``
    holds a different sequence, another run writes another sequence into it, or the result does not validate, RuntimeError when frames
    failed (after the others were written).
    """
    from mhhi.executor import make_executor
    from mhhi.sequence import GeneratorInfo, SequenceMeta
    from mhhi.sequence_writer import SequenceWriter

    T0 = time.perf_counter()
    stats: dict[str, Any] = {} if timings is None else timings
    out = Path(out)
    rig = config.rig()
    _check_denoiser(config)
    t0 = time.perf_counter()
    cast = build_cast(config)
    actors = cast["bodies"]
    stats["actors"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    gen_config = config.to_dict()
    if poses is None:
        poses, pen = generate_motion(config, actors)
        gen_config["motion"] = {"source": f"mhhi.synth.interactions:{config.interaction}", "sha256": _poses_digest(poses)}
    else:
        poses = np.asarray(poses, dtype=np.float64)
        pen = None if penetration_mm is None else np.asarray(penetration_mm, dtype=np.float64)
        gen_config["motion"] = {"source": "given", "sha256": _poses_digest(poses)}
    stats["motion"] = time.perf_counter() - t0
    if poses.shape != (config.n_frames, len(actors), 39):
        raise ValueError(f"poses must be ({config.n_frames}, {len(actors)}, 39), got {poses.shape}")
    if pen is not None and pen.shape != (config.n_frames,):
        raise ValueError(f"penetration_mm must be ({config.n_frames},), got {pen.shape}")

    meta = SequenceMeta(
        name=config.sequence_name, fps=config.fps, n_frames=config.n_frames, cameras=rig.names,
        actors=list(config.actor_names), image_ext=config.image_ext, has_ground_truth=True,
        generator=GeneratorInfo(GENERATOR_NAME, GENERATOR_VERSION, gen_config, config.seed),
        notes=f"synthetic {config.interaction} ({_rig_note(config)}, realism {config.realism}), "
              f"{_render_note(config)}",
    )
    est_rig = config.estimated_rig(rig)  # what calibration/ holds; the images are rendered with rig
    w = SequenceWriter(out, meta, est_rig, overwrite=overwrite, true_rig=None if est_rig is rig else rig,
                       jpeg_quality=config.jpeg_quality or 95, lock=True)
    try:  # the lock (OUT/.mhhi-writer.lock) is held until the end, errors and Ctrl-C included
        for a in cast["templates"]:
            if not w.has_actor(a.name):
                w.write_actor(a)
        if cast["level"].name != "clean":
            for p in cast["performers"]:
                w.write_performer(p)
        if not (out / "gt" / "markers.json").is_file():
            w.write_markers_json([a.markers for a in cast["performers"]])
        t0 = time.perf_counter()
        todo_surfaces = [f for f in range(config.n_frames) if not w.has_gt_surfaces(f)]
        if todo_surfaces:
            surfaces, rep = performer_surfaces(cast["bodies"], cast["garments"], poses, config.fps, config.seed,
                                               deformation=cast["level"].deformation, progress=progress)
            stats["deformation"], stats["cloth"] = rep["deformation_s"], rep["cloth_s"]
            for f in todo_surfaces:
                w.write_gt_surfaces(f, {a: surfaces[k][f] for k, a in enumerate(config.actor_names)})
        stats["surfaces"] = time.perf_counter() - t0
        path = str(out.resolve())
        t0 = time.perf_counter()
        missing_plates = [c for c in range(len(rig)) if not (out / "backgrounds" / f"{rig.names[c]}.png").is_file()]
        if missing_plates:
            render_plates(path, missing_plates)
        stats["plates"] = time.perf_counter() - t0

        todo = w.missing_frames()
        T = config.n_frames
        jobs = [(path, f, poses[f], None if pen is None else float(pen[f]),
                 (poses[f - 1] if f > 0 else None, poses[f + 1] if f + 1 < T else None)) for f in todo]
        sums = {k: 0.0 for k in ("setup", "skin", "color", "labels", "derive", "io")}
        failures: list[tuple[int, BaseException]] = []
        n_color = 0
        bar = None
        if progress and jobs:
            from tqdm import tqdm

            bar = tqdm(total=len(jobs) * len(rig), unit="view", desc=f"synth {meta.name}")
        # with one job or one worker, render here (the plates' renderer is already built)
        ex = make_executor(1 if len(jobs) <= 1 and scheduler is None else workers, scheduler)
        try:
            for job, res in ex.map(render_frame, jobs):
                if isinstance(res, BaseException):
                    failures.append((job[1], res))
                else:
                    n_color += res["color_renders"]
                    for k, v in res["seconds"].items():
                        sums[k] = sums.get(k, 0.0) + v
                if bar is not None:
                    bar.update(len(rig))
        finally:
            ex.close()
            if bar is not None:
                bar.close()
        stats.update(sums)
        stats["frames_rendered"] = len(jobs) - len(failures)
        stats["color_renders"] = n_color
        if failures:
            f, exc = failures[0]
            raise RuntimeError(f"{len(failures)} of {len(jobs)} frames failed (first: frame {f}: {exc!r}); "
                               f"rerun with the same config to resume") from exc
        w.finalize()
    except KeyboardInterrupt:
        left = len(w.missing_frames())
        raise SynthInterrupted(out, config.n_frames - left, config.n_frames) from None
    finally:
        w.close()
    stats["total"] = time.perf_counter() - T0
    return out


class SynthInterrupted(KeyboardInterrupt):
    """Ctrl-C while :func:`synthesize` wrote ``out``: ``done`` of ``total`` frames are complete
    there (kept; every file is written atomically), and the same config resumes."""

    def __init__(self, out: Path, done: int, total: int) -> None:
        super().__init__(f"{out}: {done} of {total} frames are complete and kept; run the same command again to "
                         f"render only the {total - done} missing ones")
        self.out, self.done, self.total = out, done, total


# SynthConfig, ConfigError and PRESETS live in mhhi.synth.config; callers of synthesize import them here too
__all__ = ["SynthConfig", "ConfigError", "SynthInterrupted", "synthesize", "background_subtraction", "marker_visibility",
           "frame_seed", "render_frame", "render_plates", "generate_actors", "generate_motion", "PRESETS"]
