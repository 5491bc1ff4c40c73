"""Mitsuba 3 rendering of actors in a studio: label images (person, part, depth) and
path-traced colour images for the cameras of an :class:`mhhi.rig.Rig`.

This is the only module (besides :mod:`mhhi.synth.mitsuba_variant`) that imports Mitsuba / Dr.Jit.
The variant is chosen by :func:`mhhi.synth.mitsuba_variant.choose_variant` when the first
:class:`Renderer` is built.

Conventions
-----------
* OpenCV cameras: pixel centres at integer coordinates. Mitsuba's film puts pixel ``i`` over
  ``[i, i + 1]`` with its centre at ``i + 0.5``; :func:`camera_to_sensor_dict` shifts the
  principal point by that half pixel, so Mitsuba's pixel ``(i, j)`` is exactly OpenCV's pixel
  ``(u, v) = (i, j)``.
* Label images: ``person`` 0 = background, ``k + 1`` = actor ``k``; ``part`` 0 = background,
  ``p + 1`` = body part ``p`` (0..14) of the face hit at the pixel centre; ``depth`` camera-frame
  z in metres (NaN where no actor). Floor, backdrop and lights are background.
* Labels are rendered at 1 sample per pixel exactly at the pixel centre (a ``stratified`` sampler
  without jitter) with a box filter, so they are exact integers and agree with a z-buffer that
  samples pixel centres (:func:`mhhi.raster.rasterize`).
* Lens distortion (and fx != fy): the camera is rendered as an undistorted pinhole camera
  covering its whole image and resampled with :mod:`mhhi.synth.lens` (colour bilinear, labels and
  depth nearest pixel, so labels stay exact integers).
* All cameras of one image size are rendered together with a ``batch`` sensor
  (:meth:`Renderer.render_colors`, :meth:`Renderer.render_all_labels`).
* Texture coordinates: ``actor.uv`` has (0, 0) at the top-left of ``actor.texture``; Mitsuba's
  ``bitmap`` texture also looks up row 0 at v = 0, so UVs are passed through unchanged
  (checked by rendering a quad with a marked texture corner).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from mhhi.camera import Camera
from mhhi.rig import Rig

from .lens import LensWarp, lens_warp, needs_warp
from .mitsuba_variant import choose_variant

_mi = None
_dr = None


def _mitsuba():
    """Import Mitsuba / Dr.Jit and set the variant (once per process)."""
    global _mi, _dr
    if _mi is None:
        import drjit as dr
        import mitsuba as mi

        variant = choose_variant()
        if mi.variant() != variant:
            mi.set_variant(variant)
        _mi, _dr = mi, dr
    return _mi, _dr


# --------------------------------------------------------------------------- cameras


def _check_representable(camera: Camera) -> None:
    if np.any(camera.dist):
        raise NotImplementedError(
            f"camera {camera.name!r}: lens distortion {camera.dist.tolist()} cannot be represented by "
            "Mitsuba's perspective sensor (Renderer renders such a camera undistorted and warps it: mhhi.synth.lens)"
        )
    K = camera.K
    if K[0, 1] != 0:
        raise NotImplementedError(f"camera {camera.name!r}: skew K[0, 1] = {K[0, 1]} is not supported")
    if abs(K[0, 0] - K[1, 1]) > 1e-9 * K[0, 0]:
        raise NotImplementedError(
            f"camera {camera.name!r}: non-square pixels (fx={K[0, 0]}, fy={K[1, 1]}) are not supported "
            "by Mitsuba's perspective sensor"
        )


def _to_world(camera: Camera) -> np.ndarray:
    """Mitsuba's camera-to-world matrix: ``[R^T | C] diag(-1, -1, 1, 1)`` (Mitsuba's camera
    looks along +z with +x left and +y up; OpenCV's has +x right and +y down)."""
    M = np.eye(4)
    M[:3, :3] = camera.R.T
    M[:3, 3] = camera.center
    return M @ np.diag([-1.0, -1.0, 1.0, 1.0])


def camera_to_sensor_dict(camera: Camera, *, labels: bool = False) -> dict:
    """An OpenCV camera as a Mitsuba ``perspective`` sensor dict.

    ``fov = 2 atan(W / (2 fx))`` along x; ``principal_point_offset_x = (W/2 - 0.5 - cx) / W`` and
    ``principal_point_offset_y = (H/2 - 0.5 - cy) / H`` (the ``- 0.5`` moves OpenCV's pixel
    centres at integers to Mitsuba's at ``i + 0.5``); ``to_world`` from R, t (see
    :func:`_to_world`); an ``hdrfilm`` of the camera's size with a box filter. With ``labels``
    the sampler takes one sample exactly at each pixel centre (for exact integer AOVs);
    otherwise an independent sampler (jittered within the pixel: anti-aliased colour). The box
    filter also keeps colour renders bit-identical for the same seed: a Gaussian filter's
    splatting into neighbouring pixels is not (atomic float adds in varying order).

    Raises NotImplementedError (naming the camera) for lens distortion, skew or fx != fy
    (:class:`Renderer` handles distortion and fx != fy through :func:`mhhi.synth.lens.lens_warp`).
    """
    mi, _ = _mitsuba()
    _check_representable(camera)
    W, H = camera.width, camera.height
    fx, cx, cy = camera.K[0, 0], camera.K[0, 2], camera.K[1, 2]
    # box filter for both: integer AOVs must not blend, and a wider filter splats samples into
    # neighbouring pixels with atomic adds whose order (and so the float sum) varies run to run
    film: dict[str, Any] = {"type": "hdrfilm", "width": W, "height": H, "pixel_format": "rgb",
                            "rfilter": {"type": "box"}}
    if labels:
        sampler = {"type": "stratified", "sample_count": 1, "jitter": False}
    else:
        sampler = {"type": "independent", "sample_count": 16}
    return {
        "type": "perspective",
        "fov": math.degrees(2.0 * math.atan(W / (2.0 * fx))),
        "fov_axis": "x",
        "principal_point_offset_x": (W / 2.0 - 0.5 - cx) / W,
        "principal_point_offset_y": (H / 2.0 - 0.5 - cy) / H,
        "near_clip": NEAR_CLIP,
        "far_clip": 1000.0,
        "to_world": mi.ScalarTransform4f(_to_world(camera).tolist()),
        "film": film,
        "sampler": sampler,
    }


#: Near clip plane of the sensors (metres). Mitsuba starts camera rays on this plane, so the
#: ``depth`` AOV (ray distance) misses the stretch from the centre: z = t * cos + NEAR_CLIP.
NEAR_CLIP = 0.01


def _ray_z_factor(camera: Camera) -> np.ndarray:
    """(H, W) ``z / distance`` of the ray through each pixel centre: ``1 / |K^-1 [u, v, 1]|``."""
    K = camera.K
    u = np.arange(camera.width, dtype=np.float64)
    v = np.arange(camera.height, dtype=np.float64)
    x = (u[None, :] - K[0, 2]) / K[0, 0]
    y = (v[:, None] - K[1, 2]) / K[1, 1]
    return 1.0 / np.sqrt(x * x + y * y + 1.0)


# --------------------------------------------------------------------------- studio


def studio_scene_dict(
    *,
    floor_size: float = 20.0,
    floor_albedo: float = 0.5,
    backdrop_radius: float = 7.5,
    backdrop_height: float = 6.0,
    backdrop_albedo: float = 0.5,
    light_height: float = 4.0,
    light_size: float = 3.0,
    light_radiance: float = 4.4,
    ambient: float = 0.1,
    max_depth: int = 3,
    integrator: str = "path",
    light_sampling_weight: float = 30.0,
    lights: str = "single",
    kelvin: float = 3200.0,
    clutter: bool = False,
    seed: int = 0,
    rig: Rig | None = None,
) -> dict:
    """A plain-dict studio scene (without actors): a light-grey floor (square of side
    ``floor_size`` at z = 0), a grey cylindrical backdrop (open, radius ``backdrop_radius``,
    well outside the 4.5 m camera ring), one square area light of side ``light_size`` facing
    down at ``light_height`` above the centre (soft shadows), a dim constant environment
    ``ambient`` and a ``path`` integrator (``max_depth`` 3: direct light and one diffuse
    bounce; deeper paths cost time for a barely different image; ``integrator="direct"``:
    direct light only, :func:`_integrator_dict`). All lengths in metres. At
    the default height of 4 m the light stays out of the studio cameras' views (the 1.2 m
    cameras see up to about 3.3 m at the far side of the capture area).

    One light, not several: Mitsuba orders a scene's shapes (and so its emitters) differently
    from one load to the next, and with several emitters the same seed then samples different
    lights, so two renderers of the same scene would render different images. With one area
    emitter and the environment the order cannot change and the same seed gives bit-identical
    images across renderers.

    ``light_sampling_weight``: how much more often the path tracer's emitter sampling picks the
    area light than the dim environment (Mitsuba's ``sampling_weight``; uniform = 1). The light
    gives nearly all the illumination, so sampling it 30x as often roughly halves the noise at
    the same spp, for the same time and the same mean image.

    A real studio (the realism levels ``studio`` and ``hard``, :mod:`mhhi.synth.studio`):
    ``lights="panels"`` replaces the white light by five panels (an overhead one and four tilted
    softboxes) of a blackbody colour around ``kelvin``, still *one* emitter (one mesh whose
    radiance texture gives each panel its colour), with the same irradiance at the capture
    area's centre; ``clutter=True`` adds a textured floor, a tripod and a camera body under
    every camera of ``rig`` and seeded props behind the camera ring (none blocks a camera's
    view of the capture volume). ``seed`` draws the panels' temperatures and the props."""
    mi, _ = _mitsuba()
    T = mi.ScalarTransform4f
    grey = lambda a: {"type": "diffuse", "reflectance": {"type": "rgb", "value": [a, a, a]}}  # noqa: E731
    d: dict[str, Any] = {
        "type": "scene",
        "integrator": _integrator_dict(integrator, max_depth),
        "floor": {
            "type": "rectangle",
            "to_world": T().scale([floor_size / 2, floor_size / 2, 1.0]),
            "bsdf": grey(floor_albedo),
        },
        "backdrop": {
            "type": "cylinder",
            "p0": [0.0, 0.0, -0.01],
            "p1": [0.0, 0.0, backdrop_height],
            "radius": backdrop_radius,
            "bsdf": {"type": "twosided", "bsdf": grey(backdrop_albedo)},
        },
        "ambient": {"type": "constant", "radiance": {"type": "rgb", "value": [ambient] * 3}},
    }
    if clutter:
        d.update(_clutter(rig, seed))
        d["floor"]["bsdf"] = {"type": "diffuse", "reflectance": d.pop("floor_texture")}
    if lights == "panels":
        from .studio import ambient_radiance, lights_shape, studio_panels

        panels = studio_panels(seed, nominal_kelvin=kelvin)
        d["light"] = lights_shape(panels, light_radiance, sampling_weight=light_sampling_weight)
        # the dim environment in the light's colour (a white one turns blue once white-balanced)
        d["ambient"]["radiance"]["value"] = [float(x) for x in ambient_radiance(panels, ambient)]
        return d
    d["light"] = {
        "type": "rectangle",
        # the rectangle faces +z; turn it over so it shines down
        "to_world": T().translate([0.0, 0.0, light_height]) @ T().rotate([1, 0, 0], 180) @ T().scale(
            [light_size / 2, light_size / 2, 1.0]
        ),
        "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [light_radiance] * 3},
                    "sampling_weight": float(light_sampling_weight)},
    }
    return d


#: the integrators a config may choose (``SynthConfig.integrator``)
INTEGRATORS = ("path", "direct")


def _integrator_dict(name: str, max_depth: int) -> dict:
    """``path``: unidirectional path tracing to ``max_depth`` (3: direct light and one diffuse
    bounce); ``direct``: direct light only (one emitter sample and one BSDF sample per camera-ray
    hit, combined by multiple importance sampling; no indirect light)."""
    if name == "path":
        return {"type": "path", "max_depth": int(max_depth)}
    if name == "direct":
        return {"type": "direct"}
    raise ValueError(f"integrator must be one of {INTEGRATORS}, got {name!r}")


def _clutter(rig: Rig | None, seed: int) -> dict:
    from .studio import clutter_shapes, studio_floor_texture

    if rig is None:
        raise ValueError("studio clutter needs the rig (the tripods stand under its cameras)")
    out = dict(clutter_shapes(rig, seed))
    out["floor_texture"] = studio_floor_texture(seed)
    return out


#: the options of :func:`studio_scene_dict` a config may set (``SynthConfig.studio``)
STUDIO_OPTIONS = {"lights": ("single", "panels"), "kelvin": (1500.0, 15000.0), "clutter": (False, True), "seed": None}


def check_studio_options(d: Any) -> dict:
    """Validate ``{"lights": "single" | "panels", "kelvin": K, "clutter": bool, "seed": int}``
    (every key optional); ValueError naming the key."""
    if not isinstance(d, dict):
        raise ValueError(f"must be an object with some of {sorted(STUDIO_OPTIONS)}, got {d!r}")
    bad = set(d) - set(STUDIO_OPTIONS)
    if bad:
        raise ValueError(f"unknown keys {sorted(bad)} (valid: {', '.join(STUDIO_OPTIONS)})")
    out = dict(d)
    if "lights" in d and d["lights"] not in STUDIO_OPTIONS["lights"]:
        raise ValueError(f"lights must be 'single' or 'panels', got {d['lights']!r}")
    if "kelvin" in d:
        k = d["kelvin"]
        lo, hi = STUDIO_OPTIONS["kelvin"]
        if isinstance(k, bool) or not isinstance(k, (int, float)) or not lo <= k <= hi:
            raise ValueError(f"kelvin must be a colour temperature in [{lo:g}, {hi:g}] K, got {k!r}")
        out["kelvin"] = float(k)
    if "clutter" in d and not isinstance(d["clutter"], bool):
        raise ValueError(f"clutter must be true or false, got {d['clutter']!r}")
    if "seed" in d and (isinstance(d["seed"], bool) or not isinstance(d["seed"], int) or d["seed"] < 0):
        raise ValueError(f"seed must be a non-negative integer, got {d['seed']!r}")
    return out


# --------------------------------------------------------------------------- renderer

#: samples per pixel of the denoiser's guides (albedo, normal), jittered: anti-aliased like the
#: colour (one sample at the pixel centre would alias them; docs/performance.md)
GUIDE_SPP = 4


def _linear_to_srgb8(img: np.ndarray) -> np.ndarray:
    x = np.clip(np.nan_to_num(img, nan=0.0), 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


class Renderer:
    """Render actors in the studio with Mitsuba.

    Parameters
    ----------
    rig : the cameras. Cameras with lens distortion or ``fx != fy`` are rendered as a
        slightly larger undistorted pinhole camera and warped (:mod:`mhhi.synth.lens`); skew is
        not supported.
    actors : the :class:`mhhi.actor.Actor` s; actor ``k`` gets person label ``k + 1``.
    studio : keyword overrides for :func:`studio_scene_dict`.

    The actors start in their rest poses; :meth:`set_poses` moves them.

    Many cameras at once: :meth:`render_colors` and :meth:`render_all_labels` render all
    cameras of the same (virtual) image size with one ``batch`` sensor (film width
    ``N * W``, tile ``k`` is camera ``k``) in one ``mi.render`` call: one kernel for the whole
    rig instead of one per camera. The kernels do not depend on the vertex positions, so
    Dr.Jit's kernel cache serves every frame after the first (no recompilation).
    """

    def __init__(self, rig: Rig, actors: Sequence[Any], studio: dict | None = None):
        mi, dr = _mitsuba()
        self.rig = rig if isinstance(rig, Rig) else Rig(list(rig))
        self.actors = list(actors)
        if not self.actors:
            raise ValueError("Renderer needs at least one actor")
        for cam in self.rig:
            if cam.K[0, 1] != 0:
                raise NotImplementedError(f"camera {cam.name!r}: skew K[0, 1] = {cam.K[0, 1]} is not supported")
        #: per camera the lens warp (None for an ideal pinhole camera) and the camera rendered
        self.warps: list[LensWarp | None] = [lens_warp(c) if needs_warp(c) else None for c in self.rig]
        self._virtual = [c if w is None else w.virtual for c, w in zip(self.rig, self.warps)]
        self._label_sensors = [mi.load_dict(camera_to_sensor_dict(c, labels=True)) for c in self._virtual]
        self._color_sensors = [mi.load_dict(camera_to_sensor_dict(c, labels=False)) for c in self._virtual]
        self._z_factor = [_ray_z_factor(c) for c in self._virtual]
        self._aov = mi.load_dict({"type": "aov", "aovs": "dd:depth,pi:prim_index,si:shape_index"})
        self._batches: dict[tuple, Any] = {}

        studio = dict(studio or {})
        if studio.get("clutter"):
            studio.setdefault("rig", self.rig)
        scene = studio_scene_dict(**studio)
        #: the denoiser's guides: albedo and shading normal (channels R, G, B, x, y, z) of the
        #: camera rays' first hits, a pass apart from the colour (one ray per sample; nesting the
        #: path tracer in the AOV integrator is slower: docs/performance.md)
        self._guides = mi.load_dict({"type": "aov", "aovs": "al:albedo,nn:sh_normal"})
        #: the light's colour at the capture area's centre, linear RGB with G = 1 (what a
        #: camera's white balance divides by): white for the single light
        self.illuminant = np.ones(3)
        if studio.get("lights") == "panels":
            from .studio import illuminant_rgb, studio_panels

            self.illuminant = np.asarray(illuminant_rgb(studio_panels(studio.get("seed", 0),
                                                                      nominal_kelvin=studio.get("kelvin", 3200.0))))
        self._vertex_index, self._part_lut, self._keys = [], [], []
        for k, actor in enumerate(self.actors):
            vi, uv, faces = actor.render_arrays()
            key = f"actor{k}"
            props = mi.Properties()
            if actor.texture is not None:
                refl = {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(actor.texture, dtype=np.uint8)),
                        "wrap_mode": "clamp"}
            else:
                refl = {"type": "rgb", "value": [0.6, 0.6, 0.6]}
            props["bsdf"] = mi.load_dict({"type": "diffuse", "reflectance": refl})
            mesh = mi.Mesh(key, len(vi), len(faces), props, has_vertex_normals=True, has_vertex_texcoords=True)
            p = mi.traverse(mesh)
            p["vertex_positions"] = mi.Float(actor.vertices[vi].astype(np.float32).ravel())
            p["vertex_texcoords"] = mi.Float(np.asarray(uv, dtype=np.float32).ravel())
            p["faces"] = mi.UInt32(np.asarray(faces, dtype=np.uint32).ravel())
            p.update()
            scene[key] = mesh
            self._vertex_index.append(np.asarray(vi, dtype=np.int64))
            # part label of each face (render faces are in the order of actor.faces)
            self._part_lut.append((np.asarray(actor.face_parts, dtype=np.int64) + 1).astype(np.uint8))
            self._keys.append(key)
        self.scene = mi.load_dict(scene)
        self._params = mi.traverse(self.scene)
        by_id = {s.id(): s for s in self.scene.shapes()}
        self._shape_ids = np.array(
            [int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(by_id[k]))[0]) for k in self._keys], dtype=np.int64
        )
        other = [int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(s))[0]) for i, s in by_id.items() if i not in self._keys]
        if len(set(self._shape_ids.tolist()) | set(other)) != len(by_id) or 0 in self._shape_ids:
            raise RuntimeError("Mitsuba shape identifiers are not unique; cannot map shape_index to actors")

    # ------------------------------------------------------------------ poses

    def set_poses(self, vertices_per_actor: Sequence[np.ndarray]) -> None:
        """Move every actor to posed vertices ``(V_k, 3)`` (world metres; e.g. ``actor.skin(pose)``).
        Updates the meshes in place (BVH and normals are rebuilt by Mitsuba)."""
        mi, _ = _mitsuba()
        if len(vertices_per_actor) != len(self.actors):
            raise ValueError(f"set_poses needs {len(self.actors)} vertex arrays, got {len(vertices_per_actor)}")
        for k, (verts, actor) in enumerate(zip(vertices_per_actor, self.actors)):
            v = np.asarray(verts, dtype=np.float64)
            if v.shape != (actor.n_vertices, 3):
                raise ValueError(f"actor {actor.name}: vertices must be ({actor.n_vertices}, 3), got {v.shape}")
            self._params[f"{self._keys[k]}.vertex_positions"] = mi.Float(
                v[self._vertex_index[k]].astype(np.float32).ravel()
            )
        self._params.update()

    # ------------------------------------------------------------------ batching

    def _groups(self, cams: Sequence[int] | None) -> list[list[int]]:
        """Camera indices grouped by rendered (virtual) image size, in first-seen order."""
        cams = list(range(len(self.rig))) if cams is None else [int(c) for c in cams]
        groups: dict[tuple[int, int], list[int]] = {}
        for c in cams:
            v = self._virtual[c]
            groups.setdefault((v.width, v.height), []).append(c)
        return list(groups.values())

    def _batch_sensor(self, cams: list[int], labels: bool):
        """A ``batch`` sensor over ``cams`` (all of one size), built once and cached."""
        key = (tuple(cams), labels)
        if key not in self._batches:
            mi, _ = _mitsuba()
            d: dict[str, Any] = {"type": "batch"}
            for i, c in enumerate(cams):
                sd = camera_to_sensor_dict(self._virtual[c], labels=labels)
                film, sampler = sd.pop("film"), sd.pop("sampler")
                d[f"s{i:03d}"] = sd
            film["width"] = film["width"] * len(cams)
            d["film"], d["sampler"] = film, sampler
            self._batches[key] = mi.load_dict(d)
        return self._batches[key]

    @staticmethod
    def _tiles(img: np.ndarray, n: int) -> list[np.ndarray]:
        w = img.shape[1] // n
        return [img[:, k * w:(k + 1) * w] for k in range(n)]

    # ------------------------------------------------------------------ rendering

    def _labels_from_aov(self, c: int, a: np.ndarray) -> dict[str, np.ndarray]:
        dist, prim = a[..., 0], np.rint(a[..., 1]).astype(np.int64)
        sid = np.rint(a[..., 2]).astype(np.int64)
        person = np.zeros(sid.shape, np.uint8)
        part = np.zeros(sid.shape, np.uint8)
        for k, s in enumerate(self._shape_ids):  # loop over actors, not pixels
            m = sid == s
            person[m] = k + 1
            lut = self._part_lut[k]
            part[m] = lut[np.clip(prim[m], 0, len(lut) - 1)]
        # the ray starts on the near plane (z = NEAR_CLIP): camera z = t * (z / distance) + NEAR_CLIP
        z = dist.astype(np.float64) * self._z_factor[c] + NEAR_CLIP
        depth = np.where(person > 0, z, np.nan).astype(np.float32)
        w = self.warps[c]
        if w is not None:
            person, part, depth = w.nearest(person), w.nearest(part), w.nearest(depth)
        return {"person": person, "part": part, "depth": depth}

    def render_labels(self, cam_index: int) -> dict[str, np.ndarray]:
        """Label images of camera ``cam_index``: ``person (H, W) uint8``, ``part (H, W) uint8``,
        ``depth (H, W) float32`` camera z in metres (NaN where no actor). For a distorted
        camera the labels are rendered undistorted and resampled (nearest pixel)."""
        mi, _ = _mitsuba()
        img = mi.render(self.scene, sensor=self._label_sensors[cam_index], integrator=self._aov, spp=1, seed=0)
        return self._labels_from_aov(cam_index, np.array(img))  # one evaluation of the whole render

    def render_all_labels(self, cams: Sequence[int] | None = None) -> list[dict[str, np.ndarray]]:
        """:meth:`render_labels` of ``cams`` (default all), one batched render per image size;
        the same labels as camera-by-camera rendering."""
        mi, _ = _mitsuba()
        out: dict[int, dict] = {}
        for group in self._groups(cams):
            if len(group) == 1:
                out[group[0]] = self.render_labels(group[0])
                continue
            img = np.array(mi.render(self.scene, sensor=self._batch_sensor(group, True), integrator=self._aov,
                                     spp=1, seed=0))
            for c, tile in zip(group, self._tiles(img, len(group))):
                out[c] = self._labels_from_aov(c, tile)
        return [out[c] for c in (range(len(self.rig)) if cams is None else cams)]

    def _finish_linear(self, c: int, linear: np.ndarray) -> np.ndarray:
        rgb = np.ascontiguousarray(linear[..., :3], dtype=np.float32)
        w = self.warps[c]
        if w is not None:
            rgb = w.color(rgb)  # bilinear, in linear light
        return rgb

    def _finish_color(self, c: int, linear: np.ndarray) -> np.ndarray:
        return _linear_to_srgb8(self._finish_linear(c, linear))

    def render_colors_linear(self, spp: int = 16, seed: int = 0, cams: Sequence[int] | None = None,
                             denoise: str | None = None) -> list[np.ndarray]:
        """:meth:`render_colors` before the sRGB encoding: ``(H, W, 3) float32`` linear RGB
        (lens-warped like them), for a camera model (:mod:`mhhi.synth.sensor`) to develop;
        ``_linear_to_srgb8`` of these is :meth:`render_colors`. With ``denoise`` (an OIDN
        quality, :mod:`mhhi.synth.denoise`) each view is rendered with its albedo and normal
        (:meth:`render_views`) and denoised before the lens warp (:meth:`finish_view`)."""
        if denoise is not None:
            views = self.render_views(spp=spp, seed=seed, cams=cams, aux=True)
            order = range(len(self.rig)) if cams is None else cams
            return [self.finish_view(c, v, denoise=denoise) for c, v in zip(order, views)]
        mi, _ = _mitsuba()
        out: dict[int, np.ndarray] = {}
        for g, group in enumerate(self._groups(cams)):
            s = (int(seed) + g * 0x9E3779B9) & 0xFFFFFFFF
            if len(group) == 1:
                img = mi.render(self.scene, sensor=self._color_sensors[group[0]], spp=int(spp), seed=s)
                out[group[0]] = self._finish_linear(group[0], np.array(img))
                continue
            img = np.array(mi.render(self.scene, sensor=self._batch_sensor(group, False), spp=int(spp), seed=s))
            for c, tile in zip(group, self._tiles(img, len(group))):
                out[c] = self._finish_linear(c, tile)
        return [out[c] for c in (range(len(self.rig)) if cams is None else cams)]

    def render_views(self, spp: int = 16, seed: int = 0, cams: Sequence[int] | None = None,
                     aux: bool = True) -> list[dict[str, np.ndarray]]:
        """The renders of ``cams`` (default all) as rendered, before any lens warp: per camera
        ``{"color": (h, w, 3) float32 linear}``, bit-identical to :meth:`render_colors_linear`'s
        before the warp (batched and seeded alike), and with ``aux`` the denoiser's guides
        ``"albedo"`` and ``"normal"`` (world-space shading normal): the means over
        :data:`GUIDE_SPP` jittered samples per pixel of a separate pass (seed ``seed`` xor
        ``0x5BD1E995``; anti-aliased like the colour). :meth:`finish_view` denoises and warps one."""
        mi, _ = _mitsuba()
        out: dict[int, dict] = {}
        for g, group in enumerate(self._groups(cams)):
            s = (int(seed) + g * 0x9E3779B9) & 0xFFFFFFFF
            sensor = self._color_sensors[group[0]] if len(group) == 1 else self._batch_sensor(group, False)
            img = np.array(mi.render(self.scene, sensor=sensor, spp=int(spp), seed=s))
            tiles = self._tiles(img, len(group))
            if aux:
                gimg = np.array(mi.render(self.scene, sensor=sensor, integrator=self._guides, spp=GUIDE_SPP,
                                          seed=s ^ 0x5BD1E995))
                guides = self._tiles(gimg, len(group))
            for k, (c, tile) in enumerate(zip(group, tiles)):
                v = {"color": np.ascontiguousarray(tile[..., :3], dtype=np.float32)}
                if aux:
                    v["albedo"] = np.ascontiguousarray(guides[k][..., 0:3], dtype=np.float32)
                    v["normal"] = np.ascontiguousarray(guides[k][..., 3:6], dtype=np.float32)
                out[c] = v
        return [out[c] for c in (range(len(self.rig)) if cams is None else cams)]

    def finish_view(self, c: int, view: dict[str, np.ndarray], denoise: str | None = None) -> np.ndarray:
        """(H, W, 3) float32 linear image of camera ``c`` from its :meth:`render_views` entry:
        denoised with OIDN at quality ``denoise`` (guided by the view's albedo and normal, when
        present), then lens-warped (bilinear)."""
        rgb = view["color"]
        if denoise is not None:
            from .denoise import denoise as oidn

            rgb = oidn(rgb, view.get("albedo"), view.get("normal"), quality=denoise)
        return self._finish_linear(c, rgb)

    def render_color(self, cam_index: int, spp: int = 16, seed: int = 0) -> np.ndarray:
        """Path-traced colour image ``(H, W, 3) uint8`` sRGB of camera ``cam_index``; the same
        ``seed`` gives a bit-identical image."""
        mi, _ = _mitsuba()
        img = mi.render(self.scene, sensor=self._color_sensors[cam_index], spp=int(spp), seed=int(seed) & 0xFFFFFFFF)
        return self._finish_color(cam_index, np.array(img))

    def render_colors(self, spp: int = 16, seed: int = 0, cams: Sequence[int] | None = None,
                      denoise: str | None = None) -> list[np.ndarray]:
        """Colour images of ``cams`` (default all), rendered together: one batched
        ``mi.render`` per image size (group ``g`` of the sizes, in camera order, uses seed
        ``seed + g * 0x9E3779B9`` mod 2^32). The same ``seed`` and ``cams`` give bit-identical
        images; the noise of a camera depends on which cameras are rendered with it (its
        tile's place in the batch), so these are not the images of :meth:`render_color`.
        ``denoise``: as :meth:`render_colors_linear`."""
        if denoise is not None:
            return [_linear_to_srgb8(x) for x in self.render_colors_linear(spp, seed, cams, denoise=denoise)]
        mi, _ = _mitsuba()
        out: dict[int, np.ndarray] = {}
        for g, group in enumerate(self._groups(cams)):
            s = (int(seed) + g * 0x9E3779B9) & 0xFFFFFFFF
            if len(group) == 1:
                out[group[0]] = self.render_color(group[0], spp=spp, seed=s)
                continue
            img = np.array(mi.render(self.scene, sensor=self._batch_sensor(group, False), spp=int(spp), seed=s))
            for c, tile in zip(group, self._tiles(img, len(group))):
                out[c] = self._finish_color(c, tile)
        return [out[c] for c in (range(len(self.rig)) if cams is None else cams)]


# --------------------------------------------------------------------------- pictures

#: Outline colours (RGB) of persons 1, 2, ...
OUTLINE_COLORS = ((230, 30, 30), (40, 90, 255), (30, 200, 60), (240, 200, 20))


def label_outlines(image: np.ndarray, person: np.ndarray) -> np.ndarray:
    """``image`` with the boundary pixels of each person's mask painted (red, blue, ...)."""
    import cv2

    out = image.copy()
    kernel = np.ones((3, 3), np.uint8)
    for k in range(1, int(person.max(initial=0)) + 1):
        m = (person == k).astype(np.uint8)
        edge = (m > 0) & (cv2.erode(m, kernel) == 0)
        out[edge] = OUTLINE_COLORS[(k - 1) % len(OUTLINE_COLORS)]
    return out


def contact_sheet(renderer: Renderer, cam_indices: Sequence[int], spp: int = 16, seed: int = 0,
                  columns: int = 2) -> np.ndarray:
    """(H, W, 3) uint8: colour views of ``cam_indices`` with person outlines overlaid, in a grid."""
    import cv2

    tiles = []
    for c in cam_indices:
        img = label_outlines(renderer.render_color(c, spp=spp, seed=seed), renderer.render_labels(c)["person"])
        cv2.putText(img, renderer.rig[c].name, (5, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(img)
    while len(tiles) % columns:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.concatenate(tiles[i:i + columns], 1) for i in range(0, len(tiles), columns)]
    return np.concatenate(rows, 0)
