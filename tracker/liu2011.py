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
   label (:mod:`mhhi.tracker.correspondences`), and also (an addition to the paper:
   ``sift_keyframe``, variant ``liu2011-no-sift-keyframe``) to the first frame's features
   lifted onto its known pose, which hold the pose absolutely where the frame-to-frame matches
   let errors add up (:func:`mhhi.tracker.correspondences.keyframe_correspondences`); a robust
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
only its own correspondences and the other's previous surface as occluder).
"""
from __future__ import annotations

import time
from dataclasses import fields, replace

import numpy as np

from mhhi.raster import depth_crop, depth_map, rasterize
from mhhi.skeleton import PARTS, dof_index

from .consistency import (DEFAULT_FLOOR_WINDOW, DEFAULT_STUCK_FRACTION, DEFAULT_THRESHOLD, ConsistencyEnergy,
                          error_floor, needs_global, part_outside_fractions, stuck_parts, visible_parts)
from .contour import contour_pixels
from .correspondences import (contour_normals_from_mask, keyframe_correspondences, keyframe_features, mask_boundary,
                              select_features, sift_correspondences, sift_features)
from .interface import FrameEstimate, Tracker, TrackerError
from .pose_global import GlobalSearchConfig, global_search, initial_sigma, limb_parts
from .pose_local import LocalFitConfig, fit_pose
from .registry import register
from .segmentation import SWITCHES, SegmentationConfig, Segmenter
from .silhouette_refine import background_noise_sigma, complete_silhouette, refine_silhouette
from .surface import refine_surface
from .texture_search import learn_vertex_colours, search_rotation

__all__ = ["Liu2011Tracker", "VARIANTS"]

_SEG_KEYS = [f.name for f in fields(SegmentationConfig)]
#: Tracker-level parameters (besides the segmentation's).
TRACK_DEFAULTS = {
    "segmentation": True,
    "use_sift": True,
    "sift_max_width": 648,
    # SIFT matches against the first frame's features as well (tracker/correspondences.py's
    # keyframe_correspondences, an addition to the paper): they hold the pose absolutely where
    # the frame-to-frame matches let errors add up; a match must lie within sift_keyframe_px (at
    # 324 px wide) of where the previous estimate puts its key point. 100 frames of every
    # interaction (small), marker mean without -> with: leapfrog 15.9 -> 14.2 mm, walk-around
    # 10.13 -> 10.05, handshake 11.7 -> 10.8, hug 12.7 -> 12.3, martial-arts 13.9 -> 12.5, dance
    # 13.3 -> 12.2 (leaderboards/tracking100)
    "sift_keyframe": True,
    "sift_keyframe_px": 8.0,
    "use_global": True,
    "use_surface": True,
    "global_margin": DEFAULT_THRESHOLD,
    "global_window": DEFAULT_FLOOR_WINDOW,
    "stuck_fraction": DEFAULT_STUCK_FRACTION,
    # ISA particles and iterations (tracker/pose_global.py). A bigger search is not better over
    # 100 frames: 200 x 20 recovers the left arm of tests/test_liu2011.py (50 degrees off at the
    # shoulder) for each of six seeds (wrist error 17-34 mm, against 20-314 mm at 100 x 10), but
    # on the 100-frame dance (small) it fired on 60 frames instead of 5 and lost B (marker mean
    # 32.5 mm, against 13.4): it finds Eq. 11 minima that are not the pose. Elsewhere 200 x 20
    # vs 100 x 10: leapfrog 15.6 vs 15.9, hug 12.7 vs 12.7, walk-around 10.1 vs 10.2 mm (all
    # measured before sift_keyframe)
    "global_particles": 100,
    "global_iterations": 10,
    # prior (px^2 per rad^2 at 324 px wide) pulling the head's twist towards the rest pose: the
    # silhouettes barely constrain it (tests/test_pose_local.py); off by default because it
    # biases heads that really are turned (100-frame hug at 300: 18.3 -> 16.9 mm, A better, B worse)
    "neck_twist_prior": 0.0,
    # colour search (tracker/texture_search.py, an addition to the paper) over these DOFs
    # (comma-separated names) after the pose estimation; "" or texture_search=False: off
    "texture_search": True,
    "texture_dofs": "neck_twist",
    "outer_iterations": 4,
    "lm_iterations": 8,
    # matting of the silhouettes' border pixels against the background plates
    # (tracker/silhouette_refine.py, an addition to the paper; a sequence without plates: no-op).
    # The border only shrinks (silhouette_refine's grow=False). 100 frames of every interaction
    # (small, before sift_keyframe and the completion), marker mean without -> with: walk-around
    # 10.4 -> 11.2 mm, handshake 13.5 -> 12.0, hug 13.2 -> 12.6, martial-arts 15.8 -> 14.2,
    # dance 31.5 -> 13.2, leapfrog 19.9 -> 17.3 (mean 17.4 -> 13.4)
    "refine_silhouettes": True,
    # completion of the input silhouettes inside the previous estimate's projection, where the
    # image differs from the plate (tracker/silhouette_refine.py, an addition to the paper: a
    # background subtraction's shadow test removes grey clothing with the shadows); faces lower
    # than complete_clearance metres above the floor (the plane z = floor_height) do not count,
    # so a person's contact shadow cannot be added; the projection is eroded by
    # complete_erode_px (at 324 px wide); needs plates, like the refinement. On by default
    # (off: variant liu2011-no-silhouette-completion); its 100-frame numbers, with and without
    # the erosion, are in tracker/silhouette_refine.py's docstring
    "complete_silhouettes": True,
    "complete_clearance": 0.03,
    "complete_erode_px": 1,
    "floor_height": 0.0,
}


class Liu2011Tracker(Tracker):
    """Liu et al. 2011: multi-view segmentation, then per-person pose and surface tracking."""

    name = "liu2011"
    defaults = {**SegmentationConfig().to_dict(), **TRACK_DEFAULTS}
    segments = True

    def __init__(self, **params):
        super().__init__(**params)
        try:
            self.seg_config = SegmentationConfig(**{k: self.params[k] for k in _SEG_KEYS})
        except (TypeError, ValueError) as e:
            raise TrackerError(f"tracker {self.name!r}: {e}") from None

    # ------------------------------------------------------------------ setup
    def start(self, seq, first_frame, first_poses):
        if seq.n_actors != 2:
            raise TrackerError(f"{self.name}: tracks exactly two persons, {seq.path} has {seq.n_actors}")
        if not seq.has_stream("silhouettes"):
            raise TrackerError(f"{seq.path}: the tracker needs the 'silhouettes' stream (foreground masks)")
        self.seq, self.first = seq, first_frame
        self.cams, self.actors, self.names = seq.cameras, seq.actors, list(seq.camera_names)
        self.poses = np.asarray(first_poses, dtype=np.float64).copy()
        self.verts = [a.skin(p) for a, p in zip(self.actors, self.poses)]
        px = self.cams[0].width / 324.0
        p = self.params
        self.fit_config = replace(LocalFitConfig(), outer_iterations=int(p["outer_iterations"]),
                                  lm_iterations=int(p["lm_iterations"]), use_sift=bool(p["use_sift"]),
                                  huber_px=2.0 * px, max_dist_px=15.0 * px, max_dist_final_px=8.0 * px,
                                  prior_weight=100.0 * px * px,
                                  neutral_weight=float(p["neck_twist_prior"]) * px * px)
        self.segmenter = Segmenter(self.cams, self.actors, self.seg_config)
        self.images_prev = [seq.image(c, first_frame) for c in self.names]
        self.plates = [seq.background(c) for c in self.names] \
            if (p["refine_silhouettes"] or p["complete_silhouettes"]) and seq.has_backgrounds else None
        self.noise_sigma = None
        for key in ("complete_clearance", "floor_height"):
            if not np.isfinite(float(p[key])):
                raise TrackerError(f"tracker {self.name!r}: {key} must be finite, got {p[key]}")
        if not float(p["sift_keyframe_px"]) > 0:
            raise TrackerError(f"tracker {self.name!r}: sift_keyframe_px must be > 0, got {p['sift_keyframe_px']}")
        if int(p["complete_erode_px"]) < 0:
            raise TrackerError(f"tracker {self.name!r}: complete_erode_px must be >= 0, got {p['complete_erode_px']}")
        sils = self._silhouettes(first_frame, self.images_prev)
        self.segmenter.learn(self.images_prev, sils, self.poses)
        self.labels_prev = None
        #: per person and view the first frame's lifted SIFT features (sift_keyframe), or None
        self.keyframe = None
        self.n_global = 0
        self.texture_dofs = [d.strip() for d in str(p["texture_dofs"]).split(",") if d.strip()] \
            if p["texture_search"] else []
        for d in self.texture_dofs:
            try:
                dof_index(d)
            except (KeyError, ValueError):
                raise TrackerError(f"tracker {self.name!r}: texture_dofs: unknown DOF {d!r}") from None
        self.colours = []
        #: per view the persons' depths at the first frame (its colours and key frame need them;
        #: released after the first frame)
        self.depths_first = self._depths(self.verts) \
            if self.texture_dofs or (p["use_sift"] and p["sift_keyframe"]) else None
        if self.texture_dofs:
            depths0 = self.depths_first
            self.colours = [learn_vertex_colours(v, a.faces, self.cams, self.images_prev, [d[1 - k] for d in depths0])
                            for k, (a, v) in enumerate(zip(self.actors, self.verts))]
        if int(p["global_window"]) < 1:
            raise TrackerError(f"tracker {self.name!r}: global_window must be >= 1, got {p['global_window']}")
        #: per person the Eq. 11 errors of its accepted poses (the floor of the global trigger)
        self.errors = [[] for _ in self.actors]

    # ------------------------------------------------------------------ helpers
    def _depths(self, verts) -> list[np.ndarray]:
        """Per view (2, H, W) depth of each person's mesh (inf = absent)."""
        return [np.stack([depth_map(cam, v, a.faces) for a, v in zip(self.actors, verts)]) for cam in self.cams]

    def _model_masks(self) -> list[np.ndarray]:
        """Per view the (H, W) union of the persons' projections at the current estimate
        ``self.verts``, without the faces that reach lower than ``complete_clearance`` above the
        floor (the masks :func:`complete_silhouette` may add pixels in)."""
        low = float(self.params["floor_height"]) + float(self.params["complete_clearance"])
        faces = [a.faces[v[a.faces][:, :, 2].min(axis=1) > low] for a, v in zip(self.actors, self.verts)]
        masks = []
        for cam in self.cams:
            m = np.zeros((cam.height, cam.width), bool)
            for v, f in zip(self.verts, faces):
                d, x0, y0 = depth_crop(cam, v, f)
                m[y0:y0 + d.shape[0], x0:x0 + d.shape[1]] |= np.isfinite(d)
            masks.append(m)
        return masks

    def _silhouettes(self, frame: int, images) -> list[np.ndarray]:
        """The frame's input silhouettes; where the sequence has plates, completed inside the
        current estimate's projection (``complete_silhouettes``; for the current frame the
        estimate is the previous frame's) and then refined by border matting
        (``refine_silhouettes``); the image noise of each camera is measured on the first frame."""
        sils = [self.seq.silhouette(c, frame) for c in self.names]
        if self.plates is None:
            return sils
        if self.noise_sigma is None:
            self.noise_sigma = [background_noise_sigma(i, p, s) for i, p, s in zip(images, self.plates, sils)]
        if self.params["complete_silhouettes"]:
            er = int(round(int(self.params["complete_erode_px"]) * self.cams[0].width / 324.0))
            sils = [complete_silhouette(i, p, s, m, sigma=g, erode_px=er)
                    for i, p, s, m, g in zip(images, self.plates, sils, self._model_masks(), self.noise_sigma)]
        if self.params["refine_silhouettes"]:
            sils = [refine_silhouette(i, p, s, sigma=g) for i, p, s, g in zip(images, self.plates, sils, self.noise_sigma)]
        return sils

    def _features(self, images, sils):
        """Per view the SIFT features of the whole foreground, detected once per image: a frame's
        features serve its own fit and, as the previous frame's, the next one's; each person
        takes those under its label (:func:`select_features`). Images wider than
        ``sift_max_width`` are searched at that width (keypoints in full-size pixels)."""
        if not self.params["use_sift"]:
            return None
        scale = min(1.0, float(self.params["sift_max_width"]) / images[0].shape[1])
        return [sift_features(img, sil, scale=scale) for img, sil in zip(images, sils)]

    def _person_inputs(self, k: int, labels, contours_map, depths_prev, images, sils, features):
        """Contours (with outward normals) and SIFT correspondences of person k in every view, and
        the seconds spent on SIFT."""
        contours, sift = [], []
        t_sift = 0.0
        for c in range(len(self.cams)):
            mask = self._person_mask(k, labels, sils, c)
            if self.params["segmentation"]:
                px = contour_pixels(contours_map[c], k + 1)
            else:
                px = contour_pixels(mask_boundary(sils[c]).astype(np.uint8), 1)
            if len(px) == 0:
                contours.append(np.zeros((0, 2)))
            else:
                contours.append((px.astype(np.float64), contour_normals_from_mask(mask, px)))
            if self.params["use_sift"] and self.labels_prev is not None:
                ts = time.perf_counter()
                prev_mask = self._person_mask(k, self.labels_prev, self.sils_prev, c)
                occ = depths_prev[c][1 - k]
                cam, faces = self.cams[c], self.actors[k].faces
                raster = rasterize(cam, self.verts[k], faces)
                curr = select_features(features[c], mask)
                max_px = 40.0 * cam.width / 324.0
                corr = sift_correspondences(cam, self.verts[k], faces, self.images_prev[c], prev_mask, images[c], mask,
                                            raster_prev=raster, occluder_depth_prev=occ, max_px=max_px,
                                            features_prev=select_features(self.features_prev[c], prev_mask),
                                            features_curr=curr)
                if self.keyframe is not None:
                    key = keyframe_correspondences(cam, self.keyframe[k][c], self.verts[k], faces, curr,
                                                   raster_prev=raster,
                                                   max_px=float(self.params["sift_keyframe_px"]) * cam.width / 324.0)
                    corr = tuple(np.concatenate([a, b]) for a, b in zip(corr, key))
                sift.append(corr)
                t_sift += time.perf_counter() - ts
            else:
                sift.append(None)
        return contours, sift, t_sift

    def _person_mask(self, k: int, labels, sils, c: int) -> np.ndarray:
        """Person k's pixels in view c: its label, or without the segmentation (Fig. 7b) the
        unlabelled silhouette."""
        return labels[c] == k + 1 if self.params["segmentation"] else sils[c]

    def _own_labels(self, labels, sils, k: int):
        """The labels person k's Eq. 11 error is measured against: the segmentation, or without
        it (Fig. 7b) the unlabelled silhouette as person k's."""
        return labels if self.params["segmentation"] else [np.where(s, k + 1, 0) for s in sils]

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

    # ------------------------------------------------------------------ one frame
    def step(self, frame):
        seq = self.seq
        t = {}
        images = [seq.image(c, frame) for c in self.names]
        t0 = time.perf_counter()
        sils = self._silhouettes(frame, images)
        t["silhouettes"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        seg = self.segmenter.segment(images, sils, self.poses, frame)
        for k2, v in seg.timings.items():
            t[f"seg_{k2}"] = v
        labels = seg.labels
        ts = time.perf_counter()
        features = self._features(images, sils)
        t["sift"] = time.perf_counter() - ts if features is not None else 0.0
        if frame == self.first:
            if self.params["use_global"]:
                tc = time.perf_counter()
                vis = visible_parts(self.actors, self.poses, self.cams)
                for k, actor in enumerate(self.actors):
                    energy = ConsistencyEnergy(actor, k, self.cams, self._own_labels(labels, sils, k), vis[k])
                    self.errors[k].append(float(energy(self.poses[k][None])[0]))
                t["consistency"] = time.perf_counter() - tc
            if features is not None and self.params["sift_keyframe"]:
                depths0 = self.depths_first
                self.keyframe = [[keyframe_features(cam, self.verts[k], a.faces,
                                                    select_features(features[c], self._person_mask(k, labels, sils, c)),
                                                    occluder_depth=depths0[c][1 - k])
                                  for c, cam in enumerate(self.cams)] for k, a in enumerate(self.actors)]
            self.depths_first = None  # 2 full-size maps per view: not kept for the whole run
            self.labels_prev, self.sils_prev, self.features_prev = labels, sils, features
            return FrameEstimate(self.poses.copy(), {a.name: v for a, v in zip(self.actors, self.verts)},
                                 dict(zip(self.names, labels)), t)
        t1 = time.perf_counter()
        depths_prev = self._depths(self.verts)
        t["depth"] = time.perf_counter() - t1
        new_poses = self.poses.copy()
        t["contours"] = t["pose_local"] = t["pose_global"] = t["consistency"] = t["texture"] = 0.0
        inputs = []
        # the sets J_v^k of Eq. 11: visible parts of both persons in the previous estimate
        vis_all = visible_parts(self.actors, self.poses, self.cams) if self.params["use_global"] else None
        for k, actor in enumerate(self.actors):
            ts = time.perf_counter()
            contours, sift, t_sift = self._person_inputs(k, labels, seg.contours, depths_prev, images, sils, features)
            t["sift"] += t_sift
            t["contours"] += time.perf_counter() - ts - t_sift
            inputs.append(contours)
            occ = [d[1 - k] for d in depths_prev]
            tl = time.perf_counter()
            pose, _ = fit_pose(actor, self.poses[k], self.cams, contours, sift, self.fit_config, occluder_depths=occ)
            t["pose_local"] += time.perf_counter() - tl
            if self.params["use_global"]:
                tc = time.perf_counter()
                energy = ConsistencyEnergy(actor, k, self.cams, self._own_labels(labels, sils, k), vis_all[k])
                err = float(energy(pose[None])[0])
                floor = error_floor(self.errors[k], int(self.params["global_window"]))
                parts = stuck_parts(part_outside_fractions(actor, pose, energy.target),
                                    float(self.params["stuck_fraction"]))
                t["consistency"] += time.perf_counter() - tc
                if parts or needs_global(err, float(self.params["global_margin"]), floor):
                    tg = time.perf_counter()
                    self.n_global += 1
                    cfg = GlobalSearchConfig(n_particles=int(self.params["global_particles"]),
                                             n_iterations=int(self.params["global_iterations"]),
                                             initial_sigma=self._search_sigma(parts),
                                             seed=int(self.params["seed"]) * 100003 + frame * 2 + k)
                    cand, info = global_search(actor, pose, energy, cfg)
                    if info["energy"] < err:
                        pose, _ = fit_pose(actor, cand, self.cams, contours, sift, self.fit_config, occluder_depths=occ)
                        err = float(energy(pose[None])[0])
                        if err > info["energy"]:
                            pose, err = cand, info["energy"]  # the refinement must not undo the global search
                    t["pose_global"] += time.perf_counter() - tg
                self.errors[k].append(err)
            if self.texture_dofs:
                tt = time.perf_counter()
                for d in self.texture_dofs:
                    pose, _ = search_rotation(actor, pose, d, self.colours[k], self.cams, images, occ)
                t["texture"] += time.perf_counter() - tt
            new_poses[k] = pose
        t2 = time.perf_counter()
        verts = []
        for k, actor in enumerate(self.actors):
            if self.params["use_surface"]:
                verts.append(refine_surface(actor, new_poses[k], self.cams, [c[0] if isinstance(c, tuple) else c
                                                                            for c in inputs[k]]))
            else:
                verts.append(actor.skin(new_poses[k]))
        t["surface"] = time.perf_counter() - t2
        self.poses, self.verts = new_poses, verts
        self.images_prev, self.labels_prev, self.sils_prev, self.features_prev = images, labels, sils, features
        if self.params["segmentation"]:
            out_labels = labels
        else:  # report the projection of the estimates, as the baselines do
            from .baselines import projected_labels

            out_labels = [v for v in projected_labels(seq, frame, verts, use_silhouette=True).values()]
        return FrameEstimate(new_poses.copy(), {a.name: v for a, v in zip(self.actors, verts)},
                             dict(zip(self.names, out_labels)), t)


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
