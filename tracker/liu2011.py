"""The reference tracker ``liu2011``: Liu, Stoll, Gall, Seidel, Theobalt, CVPR 2011, sections 4-5.

Initialised with the first frame's poses (as the paper's evaluation), it learns the per-part
appearance models on that frame; then for every frame ``t``:

0. **silhouette refinement** (an addition to the paper, :mod:`mhhi.tracker.silhouette_refine`):
   where the sequence has background plates, the border pixels of each input silhouette are
   relabelled by their matted coverage ``alpha`` of ``I = alpha F + (1 - alpha) B``
   (``refine_silhouettes``, on by default; ``liu2011-no-silhouette-refinement`` tracks the
   input silhouettes as the paper does). Before that (``complete_silhouettes``, on by default;
   off: ``liu2011-no-silhouette-completion``) the silhouette is *completed* inside the previous
   estimate's projection where the image differs from the plate (what a shadow test removed
   with the shadows: grey shoes). Everything below then uses the refined silhouettes;
1. **segmentation** (section 4, :class:`mhhi.tracker.segmentation.Segmenter`): the foreground of
   every view is split into the two persons with the MAP-MRF of Eq. (1), its data term from
   the 3D shape posterior of the previous frame's poses (Eqs. 6-10, intersection handling of
   4.2.2) and the per-part colour models (Eq. 5);
2. **contour labelling** (start of section 5): boundary pixels between the persons go to the
   person in front (depth of the projected previous models); these label the *contours* the
   pose fit matches, while the person masks (SIFT features, Eq. 11, contour normals) are the
   segmentation's labels;
3. **local pose optimisation per person** (section 5, after Gall et al. 2009 [16],
   :func:`mhhi.tracker.pose_local.fit_pose`): rim vertices of the projected model are matched to the
   contour pixels labelled for *that* person only, SIFT features of the previous frame lifted
   onto the previous mesh are matched to the current frame's features with the same person
   label (:mod:`mhhi.tracker.contour_matching`, :mod:`mhhi.tracker.sift_matching`), and also (an addition to the paper:
   ``sift_keyframe``, variant ``liu2011-no-sift-keyframe``) to the first frame's features
   lifted onto its known pose, which hold the pose absolutely where the frame-to-frame matches
   let errors add up (:func:`mhhi.tracker.sift_matching.keyframe_correspondences`); a robust
   Levenberg-Marquardt fit over the 39 pose parameters (skinning Jacobian, joint limits) is
   iterated with re-established correspondences;
4. **global optimisation** where the local one got stuck: the occlusion-aware consistency
   error of Eq. (11) (:mod:`mhhi.tracker.consistency`) more than ``global_margin`` above the
   person's floor (the median error of its last ``global_window`` accepted poses, the initial
   pose's first; :func:`mhhi.tracker.consistency.error_floor`), or a part with more than
   ``stuck_fraction`` of its visible pixels outside the silhouette
   (:func:`mhhi.tracker.consistency.stuck_parts`; the search then spreads on that limb's DOFs),
   triggers an
   interacting-simulated-annealing search over that person's pose
   (:func:`mhhi.tracker.pose_global.global_search`), followed by local refinement. The stage
   ``consistency`` times the check, ``pose_global`` the search (0 on frames without one);
5. **colour search over the head's twist** (an addition to the paper,
   :mod:`mhhi.tracker.texture_search`): the silhouettes do not constrain the rotation of a head
   about its own axis, which drifts; a grid search over it minimises the difference between
   the image colours and the per-vertex colours learned on the first frame (parameters
   ``texture_search``, ``texture_dofs``; variant ``liu2011-no-texture-search``);
6. **surface estimation** (:func:`mhhi.tracker.surface.refine_surface`): the skinned mesh is refined
   towards that person's labelled contours with a Laplacian (detail-preserving) deformation.

Variants (the paper's comparisons): ``liu2011-no-segmentation`` (both persons fitted to the
unlabelled silhouette contours and SIFT features of the whole foreground, Fig. 7b),
``liu2011-no-sift``, ``liu2011-no-global``, ``liu2011-no-surface``, and the segmentation
switches of section 4 (``liu2011-whole-body``, ``-diffusion``, ``-diffusion-occl``,
``-no-part-weight``, ``-no-intersection``, ``-colour-only``, ``-prior-only``).

Pixel-valued parameters of the pose fit are given for 324-pixel-wide images and scaled with
the image width. The two persons are optimised one after the other (independently: each sees
only its own correspondences and the other's previous surface as occluder). The parameters are
:class:`mhhi.tracker.liu2011_config.Liu2011Config`, checked when the tracker is built.

Each step above is a method of :class:`Liu2011Tracker`, timed
(:class:`mhhi.tracker.stage_timer.StageTimer`) as a stage of the run's ``timings.csv``:
``silhouettes`` (0), ``seg_prior``, ``seg_appearance``, ``seg_graphcut``, ``seg_contours`` (1, 2),
``sift`` (feature detection, in the silhouette's bounding box, and matching), ``depth`` (the
previous estimate's z-buffers, on which the previous frame's features are lifted too),
``contours`` (the contour inputs of 3), ``pose_local`` (3), ``consistency`` and ``pose_global``
(4), ``texture`` (5), ``surface`` (6). Depth maps and z-buffers are kept as the window where a
person projects (:mod:`mhhi.tracker.windows`); docs/performance.md has the stages' seconds.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mhhi.raster import depth_crop
from mhhi.skeleton import PARTS

from .consistency import ConsistencyEnergy, error_floor, needs_global, part_outside_fractions, stuck_parts, visible_parts
from .contour import contour_pixels
from .contour_matching import contour_normals_from_mask, mask_boundary
from .interface import FrameEstimate, Tracker, TrackerError
from .liu2011_config import TRACK_DEFAULTS, Liu2011Config
from .pose_global import GlobalSearchConfig, global_search, initial_sigma, limb_parts
from .pose_local import LocalFitConfig, fit_pose
from .registry import register
from .segmentation import SWITCHES, Segmenter
from .sift_matching import keyframe_correspondences, keyframe_features, select_features, sift_correspondences, sift_features
from .silhouette_refine import background_noise_sigma, complete_silhouette, refine_silhouette
from .stage_timer import StageTimer
from .surface import SurfaceConfig, refine_surface
from .texture_search import learn_vertex_colours, search_rotation
from .windows import DepthWindow, RasterWindow

__all__ = ["Liu2011Tracker", "Liu2011Config", "PersonInputs", "TRACK_DEFAULTS", "VARIANTS"]


@dataclass
class _Observation:
    """What one frame's images give, before any pose is fitted: per view the image, the
    (completed and refined) silhouette, the segmentation's labels and contour labels, and the
    SIFT features of the foreground (None without SIFT)."""

    frame: int
    images: list
    sils: list
    labels: list
    contours: list
    features: list | None


@dataclass
class _Previous:
    """Per view and person the previous estimate's depth (:class:`DepthWindow`) and, with
    SIFT, its z-buffer (:class:`RasterWindow`, else None)."""

    depths: list
    rasters: list | None


@dataclass
class PersonInputs:
    """The image evidence one person's pose fit matches in one frame, per view:

    masks : (H, W) bool, the person's pixels (its label, or without the segmentation the
        unlabelled silhouette);
    contours : the person's contour pixels ``(pixels (N, 2) float (u, v), outward normals
        (N, 2))``, or an empty (0, 2) array;
    sift : ``(face_ids (M,), bary (M, 3), targets (M, 2))`` SIFT correspondences (to the
        previous frame's features, then to the key frame's), or None (no SIFT, or no previous
        frame yet).
    """

    masks: list
    contours: list
    sift: list


class Liu2011Tracker(Tracker):
    """Liu et al. 2011: multi-view segmentation, then per-person pose and surface tracking.

    The parameters are checked when the tracker is built (:class:`Liu2011Config`,
    ``self.config``): one :class:`TrackerError` names a bad one. After :meth:`start`,
    ``poses`` (n_actors, 39) is the current estimate, ``errors`` per person the Eq. 11 errors
    of its accepted poses, ``n_global`` the number of global searches run and ``keyframe`` the
    first frame's lifted SIFT features (None without ``sift_keyframe``)."""

    name = "liu2011"
    #: the segmentation's parameters, then the tracker's (:data:`TRACK_DEFAULTS`)
    defaults = Liu2011Config().to_dict()
    segments = True

    def __init__(self, **params):
        super().__init__(**params)
        try:
            self.config = Liu2011Config.from_params(self.params)
        except ValueError as e:
            raise TrackerError(f"tracker {self.name!r}: {e}") from None

    # ------------------------------------------------------------------ setup
    def start(self, seq, first_frame, first_poses):
        if seq.n_actors != 2:
            raise TrackerError(f"{self.name}: tracks exactly two persons, {seq.path} has {seq.n_actors}")
        if not seq.has_stream("silhouettes"):
            raise TrackerError(f"{seq.path}: the tracker needs the 'silhouettes' stream (foreground masks)")
        cfg = self.config
        self.seq, self.first = seq, first_frame
        self.cams, self.actors, self.names = seq.cameras, seq.actors, list(seq.camera_names)
        self.poses = np.asarray(first_poses, dtype=np.float64).copy()
        self.verts = [a.skin(p) for a, p in zip(self.actors, self.poses)]
        px = self.cams[0].width / 324.0
        self.fit_config = replace(LocalFitConfig(), outer_iterations=cfg.outer_iterations,
                                  lm_iterations=cfg.lm_iterations, use_sift=cfg.use_sift,
                                  huber_px=2.0 * px, max_dist_px=15.0 * px, max_dist_final_px=8.0 * px,
                                  prior_weight=100.0 * px * px, neutral_weight=cfg.neck_twist_prior * px * px)
        self.segmenter = Segmenter(self.cams, self.actors, cfg.seg)
        self.images_prev = [seq.image(c, first_frame) for c in self.names]
        self.plates = [seq.background(c) for c in self.names] \
            if (cfg.refine_silhouettes or cfg.complete_silhouettes) and seq.has_backgrounds else None
        self.noise_sigma = None
        sils = self._silhouettes(first_frame, self.images_prev)
        self.segmenter.learn(self.images_prev, sils, self.poses)
        self.labels_prev = None
        self.keyframe = None
        self.n_global = 0
        self.texture_dofs = cfg.texture_dof_names
        self.colours = []
        # per view the persons' depths at the first frame (its colours and key frame need them;
        # released after the first frame)
        self.depths_first = self._depths(self.verts) if self.texture_dofs or (cfg.use_sift and cfg.sift_keyframe) else None
        if self.texture_dofs:
            depths0 = self.depths_first
            self.colours = [learn_vertex_colours(v, a.faces, self.cams, self.images_prev, [d[1 - k] for d in depths0])
                            for k, (a, v) in enumerate(zip(self.actors, self.verts))]
        self.errors = [[] for _ in self.actors]

    def reset_estimate(self, poses) -> None:
        """Replace the current estimate, which the next :meth:`step` starts from, by ``poses``
        (n_actors, 39), with their skinned meshes as the surfaces (e.g. a re-initialisation of
        a lost track)."""
        p = np.asarray(poses, dtype=np.float64)
        if p.shape != self.poses.shape:
            raise TrackerError(f"tracker {self.name!r}: poses must have shape {self.poses.shape}, got {p.shape}")
        self.poses = p.copy()
        self.verts = [a.skin(q) for a, q in zip(self.actors, self.poses)]

    def frame_inputs(self, frame: int) -> list[PersonInputs]:
        """Per person the image evidence its pose fit at ``frame`` would match
        (:class:`PersonInputs`), from the current estimate, without changing the tracker:
        the frame's silhouettes, segmentation and features as :meth:`step` computes them."""
        timer = StageTimer()
        obs = self._observe(frame, timer)
        prev = self._previous()
        return [self._person_inputs(k, obs, prev, timer) for k in range(len(self.actors))]

    # ------------------------------------------------------------------ helpers
    def _depths(self, verts) -> list[list[DepthWindow]]:
        """Per view the depth of each person's mesh (inf = absent), as the window where it
        projects (:class:`mhhi.tracker.windows.DepthWindow`)."""
        return [[DepthWindow.of_mesh(cam, v, a.faces) for a, v in zip(self.actors, verts)] for cam in self.cams]

    def _previous(self) -> "_Previous":
        """The previous estimate's z-buffers: with SIFT per view each person's
        :class:`mhhi.tracker.windows.RasterWindow` (face ids for lifting the previous frame's
        features) and its depth from it, else the depths alone."""
        if not self.config.use_sift:
            return _Previous(self._depths(self.verts), None)
        rasters = [[RasterWindow.of_mesh(cam, v, a.faces) for a, v in zip(self.actors, self.verts)] for cam in self.cams]
        return _Previous([[r.depth_window() for r in rv] for rv in rasters], rasters)

    def _model_masks(self) -> list[np.ndarray]:
        """Per view the (H, W) union of the persons' projections at the current estimate
        ``self.verts``, without the faces that reach lower than ``complete_clearance`` above the
        floor (the masks :func:`complete_silhouette` may add pixels in)."""
        low = self.config.floor_height + self.config.complete_clearance
        faces = [a.faces[v[a.faces][:, :, 2].min(axis=1) > low] for a, v in zip(self.actors, self.verts)]
        masks = []
        for cam in self.cams:
            m = np.zeros((cam.height, cam.width), bool)
            for v, f in zip(self.verts, faces):
                d, x0, y0 = depth_crop(cam, v, f)
                m[y0:y0 + d.shape[0], x0:x0 + d.shape[1]] |= np.isfinite(d)
            masks.append(m)
        return masks

    def _person_mask(self, k: int, labels, sils, c: int) -> np.ndarray:
        """Person k's pixels in view c: its label, or without the segmentation (Fig. 7b) the
        unlabelled silhouette."""
        return labels[c] == k + 1 if self.config.segmentation else sils[c]

    def _own_labels(self, labels, sils, k: int):
        """The labels person k's Eq. 11 error is measured against: the segmentation, or without
        it (Fig. 7b) the unlabelled silhouette as person k's."""
        return labels if self.config.segmentation else [np.where(s, k + 1, 0) for s in sils]

    def _search_sigma(self, parts) -> np.ndarray:
        """Initial spread of the global search: wide (40 degrees) on the DOFs that move the
        limbs of the stuck parts (:func:`mhhi.tracker.consistency.stuck_parts`,
        :func:`mhhi.tracker.pose_global.limb_parts`); when no part sticks out of the silhouette (the
        model misses silhouette instead) or the trunk does, a moderate spread on every part and
        on the whole body's placement."""
        parts = limb_parts(parts)
        if parts and not {PARTS.index("pelvis"), PARTS.index("torso")} & set(parts):
            return initial_sigma(stuck_parts=parts, stuck_rot_deg=40.0)
        return initial_sigma(stuck_parts=range(15), stuck_rot_deg=15.0, stuck_global=True, stuck_trans_m=0.05)

    # ------------------------------------------------------------------ stages
    def _silhouettes(self, frame: int, images) -> list[np.ndarray]:
        """Stage 0: the frame's input silhouettes; where the sequence has plates, completed
        inside the current estimate's projection (``complete_silhouettes``; for the current
        frame the estimate is the previous frame's) and then refined by border matting
        (``refine_silhouettes``); the image noise of each camera is measured on the first frame."""
        cfg = self.config
        sils = [self.seq.silhouette(c, frame) for c in self.names]
        if self.plates is None:
            return sils
        if self.noise_sigma is None:
            self.noise_sigma = [background_noise_sigma(i, p, s) for i, p, s in zip(images, self.plates, sils)]
        if cfg.complete_silhouettes:
            er = int(round(cfg.complete_erode_px * self.cams[0].width / 324.0))
            sils = [complete_silhouette(i, p, s, m, sigma=g, erode_px=er)
                    for i, p, s, m, g in zip(images, self.plates, sils, self._model_masks(), self.noise_sigma)]
        if cfg.refine_silhouettes:
            sils = [refine_silhouette(i, p, s, sigma=g) for i, p, s, g in zip(images, self.plates, sils, self.noise_sigma)]
        return sils

    def _features(self, images, sils):
        """Per view the SIFT features of the whole foreground, detected once per image: a frame's
        features serve its own fit and, as the previous frame's, the next one's; each person
        takes those under its label (:func:`select_features`). Images wider than
        ``sift_max_width`` are searched at that width (keypoints in full-size pixels)."""
        scale = min(1.0, self.config.sift_max_width / images[0].shape[1])
        return [sift_features(img, sil, scale=scale) for img, sil in zip(images, sils)]

    def _observe(self, frame: int, timer: StageTimer) -> _Observation:
        """Stages 0-2 and the feature detection: silhouettes (``silhouettes``), segmentation and
        contour labels (section 4, ``seg_*``), SIFT features (``sift``)."""
        images = [self.seq.image(c, frame) for c in self.names]
        with timer("silhouettes"):
            sils = self._silhouettes(frame, images)
        seg = self._segment(images, sils, frame, timer)
        timer.declare("sift")
        features = None
        if self.config.use_sift:
            with timer("sift"):
                features = self._features(images, sils)
        return _Observation(frame, images, sils, seg.labels, seg.contours, features)

    def _segment(self, images, sils, frame: int, timer: StageTimer):
        """Stages 1-2 (section 4 and the contour labelling): the MRF labels and the contour
        labels from the previous estimate's poses (the segmenter's own timings as ``seg_*``)."""
        seg = self.segmenter.segment(images, sils, self.poses, frame)
        for stage, seconds in seg.timings.items():
            timer.add(f"seg_{stage}", seconds)
        return seg

    def _person_inputs(self, k: int, obs: _Observation, prev: _Previous, timer: StageTimer) -> PersonInputs:
        """Stage 3's inputs for person k in every view (``contours``, the SIFT matching in it
        ``sift``): its labelled contour (with outward normals) and its SIFT correspondences to
        the previous frame and the key frame."""
        cfg = self.config
        masks, contours, sift = [], [], []
        with timer("contours"):
            for c, cam in enumerate(self.cams):
                mask = self._person_mask(k, obs.labels, obs.sils, c)
                masks.append(mask)
                if cfg.segmentation:
                    px = contour_pixels(obs.contours[c], k + 1)
                else:
                    px = contour_pixels(mask_boundary(obs.sils[c]).astype(np.uint8), 1)
                if len(px) == 0:
                    contours.append(np.zeros((0, 2)))
                else:
                    contours.append((px.astype(np.float64), contour_normals_from_mask(mask, px)))
                if not (cfg.use_sift and self.labels_prev is not None):
                    sift.append(None)
                    continue
                with timer("sift"):
                    sift.append(self._sift_matches(k, c, cam, mask, obs, prev))
        return PersonInputs(masks, contours, sift)

    def _sift_matches(self, k: int, c: int, cam, mask, obs: _Observation, prev: _Previous):
        """Person k's SIFT correspondences in view c: the previous frame's features lifted onto
        the previous estimate (its z-buffer ``prev``) and matched (within 40 px at 324 px wide),
        then the key frame's (within ``sift_keyframe_px``)."""
        prev_mask = self._person_mask(k, self.labels_prev, self.sils_prev, c)
        faces = self.actors[k].faces
        raster = prev.rasters[c][k]
        curr = select_features(obs.features[c], mask)
        max_px = 40.0 * cam.width / 324.0
        corr = sift_correspondences(cam, self.verts[k], faces, self.images_prev[c], prev_mask, obs.images[c], mask,
                                    raster_prev=raster, occluder_depth_prev=prev.depths[c][1 - k], max_px=max_px,
                                    features_prev=select_features(self.features_prev[c], prev_mask),
                                    features_curr=curr)
        if self.keyframe is not None:
            key = keyframe_correspondences(cam, self.keyframe[k][c], self.verts[k], faces, curr, raster_prev=raster,
                                           max_px=self.config.sift_keyframe_px * cam.width / 324.0)
            corr = tuple(np.concatenate([a, b]) for a, b in zip(corr, key))
        return corr

    def _local_fit(self, k: int, pose0, inputs: PersonInputs, occ) -> np.ndarray:
        """Stage 3 for person k: the robust LM fit of its pose to its contours and SIFT
        correspondences from ``pose0``, the other person's depth ``occ`` as occluder."""
        pose, _ = fit_pose(self.actors[k], pose0, self.cams, inputs.contours, inputs.sift, self.fit_config,
                           occluder_depths=occ)
        return pose

    def _global_fit(self, k: int, pose, inputs: PersonInputs, occ, obs: _Observation, visible,
                    timer: StageTimer) -> np.ndarray:
        """Stage 4 for person k: its Eq. 11 error and stuck parts (``consistency``); where stuck,
        the ISA search and a local refinement of its result (``pose_global``). Records the
        accepted pose's error (the floor of the trigger)."""
        cfg, actor = self.config, self.actors[k]
        with timer("consistency"):
            energy = ConsistencyEnergy(actor, k, self.cams, self._own_labels(obs.labels, obs.sils, k), visible)
            err = float(energy(pose[None])[0])
            floor = error_floor(self.errors[k], cfg.global_window)
            parts = stuck_parts(part_outside_fractions(actor, pose, energy.target), cfg.stuck_fraction)
        if parts or needs_global(err, cfg.global_margin, floor):
            with timer("pose_global"):
                self.n_global += 1
                search = GlobalSearchConfig(n_particles=cfg.global_particles, n_iterations=cfg.global_iterations,
                                            initial_sigma=self._search_sigma(parts),
                                            seed=cfg.seg.seed * 100003 + obs.frame * 2 + k)
                cand, info = global_search(actor, pose, energy, search)
                if info["energy"] < err:
                    pose = self._local_fit(k, cand, inputs, occ)
                    err = float(energy(pose[None])[0])
                    if err > info["energy"]:
                        pose, err = cand, info["energy"]  # the refinement must not undo the global search
        self.errors[k].append(err)
        return pose

    def _texture_fit(self, k: int, pose, images, occ) -> np.ndarray:
        """Stage 5 for person k: the colour search over each of ``texture_dofs``."""
        for d in self.texture_dofs:
            pose, _ = search_rotation(self.actors[k], pose, d, self.colours[k], self.cams, images, occ)
        return pose

    def _surfaces(self, poses, contours) -> list[np.ndarray]:
        """Stage 6: per person the surface refined towards its contours (``use_surface``), else
        the skinned pose."""
        cfg = self.config
        scfg = SurfaceConfig(w_contour=cfg.surface_w_contour, max_offset_mm=cfg.surface_max_offset_mm,
                             max_match_px=cfg.surface_max_match_px, n_iterations=cfg.surface_iterations,
                             occlusion_px=cfg.surface_occlusion_px)
        skinned = [a.skin(p) for a, p in zip(self.actors, poses)] if cfg.use_surface else []
        # each skinned mesh's z-buffers: the person's own first rim pass and the other's occluder
        depths = [[DepthWindow.of_mesh(cam, v, a.faces) for cam in self.cams] for a, v in zip(self.actors, skinned)]
        verts = []
        for k, actor in enumerate(self.actors):
            if cfg.use_surface:
                verts.append(refine_surface(actor, poses[k], self.cams,
                                            [c[0] if isinstance(c, tuple) else c for c in contours[k]], scfg,
                                            vertices=skinned[k], occluder_depths=depths[1 - k], depths=depths[k]))
            else:
                verts.append(actor.skin(poses[k]))
        return verts

    def _first_frame(self, obs: _Observation, timer: StageTimer) -> FrameEstimate:
        """The first frame keeps its given poses: it seeds each person's Eq. 11 error floor
        (``consistency``) and lifts the key frame's SIFT features onto them."""
        cfg = self.config
        if cfg.use_global:
            with timer("consistency"):
                vis = visible_parts(self.actors, self.poses, self.cams)
                for k, actor in enumerate(self.actors):
                    energy = ConsistencyEnergy(actor, k, self.cams, self._own_labels(obs.labels, obs.sils, k), vis[k])
                    self.errors[k].append(float(energy(self.poses[k][None])[0]))
        if obs.features is not None and cfg.sift_keyframe:
            depths0 = self.depths_first
            self.keyframe = [[keyframe_features(cam, self.verts[k], a.faces,
                                                select_features(obs.features[c], self._person_mask(k, obs.labels, obs.sils, c)),
                                                occluder_depth=depths0[c][1 - k])
                              for c, cam in enumerate(self.cams)] for k, a in enumerate(self.actors)]
        self.depths_first = None  # 2 full-size maps per view: not kept for the whole run
        self.labels_prev, self.sils_prev, self.features_prev = obs.labels, obs.sils, obs.features
        return FrameEstimate(self.poses.copy(), {a.name: v for a, v in zip(self.actors, self.verts)},
                             dict(zip(self.names, obs.labels)), timer.seconds)

    # ------------------------------------------------------------------ one frame
    def step(self, frame):
        """One frame: the observations (stages 0-2), then per person its correspondences, the
        local fit, the global search where stuck and the colour search (3-5), then the surfaces
        (6); the first frame keeps its given poses (:meth:`_first_frame`)."""
        cfg = self.config
        timer = StageTimer()
        obs = self._observe(frame, timer)
        if frame == self.first:
            return self._first_frame(obs, timer)
        with timer("depth"):
            prev = self._previous()
        depths_prev = prev.depths
        timer.declare("contours", "pose_local", "pose_global", "consistency", "texture")
        new_poses = self.poses.copy()
        contours = []
        # the sets J_v^k of Eq. 11: visible parts of both persons in the previous estimate
        vis_all = visible_parts(self.actors, self.poses, self.cams) if cfg.use_global else None
        for k in range(len(self.actors)):
            inputs = self._person_inputs(k, obs, prev, timer)
            contours.append(inputs.contours)
            occ = [d[1 - k] for d in depths_prev]
            with timer("pose_local"):
                pose = self._local_fit(k, self.poses[k], inputs, occ)
            if cfg.use_global:
                pose = self._global_fit(k, pose, inputs, occ, obs, vis_all[k], timer)
            if self.texture_dofs:
                with timer("texture"):
                    pose = self._texture_fit(k, pose, obs.images, occ)
            new_poses[k] = pose
        with timer("surface"):
            verts = self._surfaces(new_poses, contours)
        self.poses, self.verts = new_poses, verts
        self.images_prev, self.labels_prev, self.sils_prev, self.features_prev = obs.images, obs.labels, obs.sils, obs.features
        if cfg.segmentation:
            out_labels = obs.labels
        else:  # report the projection of the estimates, as the baselines do
            from .baselines import projected_labels

            out_labels = [v for v in projected_labels(self.seq, frame, verts, use_silhouette=True).values()]
        return FrameEstimate(new_poses.copy(), {a.name: v for a, v in zip(self.actors, verts)},
                             dict(zip(self.names, out_labels)), timer.seconds)


VARIANTS = {
    "liu2011": {},
    "liu2011-no-segmentation": {"segmentation": False},
    "liu2011-no-sift": {"use_sift": False},
    "liu2011-no-sift-keyframe": {"sift_keyframe": False},
    "liu2011-no-global": {"use_global": False},
    "liu2011-no-surface": {"use_surface": False},
    "liu2011-no-texture-search": {"texture_search": False},
    "liu2011-no-silhouette-refinement": {"refine_silhouettes": False, "complete_silhouettes": False},
    "liu2011-no-silhouette-completion": {"complete_silhouettes": False},
    **{f"liu2011-{k}": fixed for k, (fixed, _) in SWITCHES.items()},  # the segmentation's
}
# what each variant changes, for ``mhhi track --list`` and the leaderboards' readers
VARIANT_DOCS = {
    "liu2011": "Liu et al. 2011: multi-view segmentation, then per-person pose and surface tracking",
    "liu2011-no-segmentation": "liu2011 fitting both persons to the unlabelled silhouettes (Fig. 7b)",
    "liu2011-no-sift": "liu2011 without the SIFT texture correspondences",
    "liu2011-no-sift-keyframe": "liu2011 without the SIFT matches to the first frame (frame to frame only)",
    "liu2011-no-global": "liu2011 without the global search on an Eq. (11) failure",
    "liu2011-no-surface": "liu2011 without the Laplacian surface estimation (skinned mesh only)",
    "liu2011-no-texture-search": "liu2011 without the colour search over the neck twist",
    "liu2011-no-silhouette-refinement": "liu2011 on the raw input silhouettes (no completion, no matting)",
    "liu2011-no-silhouette-completion": "liu2011 without completing the silhouettes inside the projected persons",
    **{f"liu2011-{k}": f"liu2011 {doc}" for k, (_, doc) in SWITCHES.items()},
}
assert set(VARIANT_DOCS) == set(VARIANTS)
for _name, _fixed in VARIANTS.items():
    register(_name, Liu2011Tracker, VARIANT_DOCS[_name], **_fixed)
