"""Multi-view segmentation of two interacting people, Liu et al. 2011 section 4 plus the contour
labelling that opens section 5: :class:`Segmenter`.

Per frame, given the previous frame's poses and this frame's images and foreground
silhouettes (background subtraction):

1. shape prior ``P(i in B_k^j)`` per view (:mod:`mhhi.tracker.shape_prior`): the 3D shape posterior
   of Eqs. (6)-(10) with intersection handling (section 4.2.2), or for the paper's comparison
   the 2D diffusion of the previous part maps with or without occlusion removal (Fig. 4b, c);
2. colour likelihood ``P(I_i | H_k^j)`` per foreground pixel from the per-part appearance
   models learned on the first frame (:mod:`mhhi.tracker.appearance`, Eq. 5), or whole-body models
   (Fig. 3c);
3. the MRF of Eq. (1) with the data term of Eq. (5), the contrast term of Eq. (2) and a Potts
   term on the 8-neighbourhood, minimised exactly by an s-t min cut over the foreground
   pixels of each view (:mod:`mhhi.tracker.mrf`, :mod:`mhhi.tracker.graphcut`);
4. contour labelling (section 5): boundary pixels between the two persons get the label of
   the person whose projected previous model is nearest to the camera around them
   (:mod:`mhhi.tracker.contour`). They are returned as a map of their own
   (:attr:`FrameSegmentation.contours`, the pose fit's contours), not written into the
   segmentation: on an occlusion boundary both sides belong to the front person's *contour*,
   but the pixels on the far side show the occluded person (writing them back lowers the
   segmentation's IoU).

:class:`SegmentationConfig` holds every switch of the paper's comparisons. The prior is
computed at about ``prior_width`` pixels wide and sampled bilinearly at the foreground
pixels only (never upsampled as a whole), the colour likelihood is looked up only at the
foreground pixels. Steps 2-4 work in the bounding box of each view's foreground (grown by a
few pixels): every pixel outside it is background, so the labels are those of the whole view.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numba
import numpy as np

from mhhi.raster import depth_map

from .appearance import AppearanceModel, model_part_codes
from .contour import label_contours
from .label_raster import scaled_cameras
from .mrf import SegmentParams, segment_view
from .shape_prior import ShapePriorConfig, diffused_prior, shape_prior
from .stage_timer import StageTimer
from .typed_config import check_config, param
from .windows import mask_box

__all__ = ["SegmentationConfig", "Segmenter", "FrameSegmentation", "PRIORS", "APPEARANCES", "MODES", "SWITCHES"]

PRIORS = ("posterior", "diffusion", "diffusion-occlusion")
APPEARANCES = ("parts", "whole-body")
MODES = ("full", "colour_only", "prior_only")


#: The paper's segmentation comparisons (section 4 and 6) as variant-name suffixes: the
#: :class:`SegmentationConfig` fields each one fixes, and what it changes. The trackers that
#: segment (``liu2011-seg``, ``liu2011``) register one variant per entry.
SWITCHES: dict[str, tuple[dict, str]] = {
    "whole-body": ({"appearance": "whole-body"}, "with one colour model per person instead of per part (Fig. 3c)"),
    "diffusion": ({"prior": "diffusion"}, "with a 2D diffusion of the previous part maps as the prior (Fig. 4b)"),
    "diffusion-occl": ({"prior": "diffusion-occlusion"},
                       "with the 2D diffusion prior and occlusion removal (Fig. 4c)"),
    "no-part-weight": ({"part_weighting": False},
                       "with lambda_j = 1 in Eq. (7): no part-size weighting (Fig. 5)"),
    "no-intersection": ({"intersection_handling": False}, "without the culled projection of section 4.2.2 (Fig. 6)"),
    "colour-only": ({"mode": "colour_only"}, "segmenting by the colour models alone (no shape prior)"),
    "prior-only": ({"mode": "prior_only"}, "segmenting by the shape prior alone (no colour models)"),
}

@dataclass(frozen=True)
class SegmentationConfig:
    """Switches and parameters of the segmentation step (typed and range-checked when built,
    :func:`mhhi.tracker.typed_config.check_config`: ValueError naming a bad one).

    prior : ``posterior`` (Eqs. 6-10), ``diffusion`` (2D diffusion of the previous part maps
        of each person rendered alone, Fig. 4b) or ``diffusion-occlusion`` (z-buffered together,
        so occluded parts are removed before diffusion, Fig. 4c)
    appearance : ``parts`` (H_k^j per body part, Fig. 3d) or ``whole-body`` (Fig. 3c)
    mode : data term: ``full`` (Eq. 5), ``colour_only`` or ``prior_only`` (section 6)
    part_weighting : lambda_j inversely proportional to part size in Eq. 7 (Fig. 5)
    intersection_handling : the culled second projection of section 4.2.2 (Fig. 6)
    n_samples, sigma_deg, sigma_mm, seed : the posterior's importance sampling
    prior_width : width in pixels at which the prior is computed (about, and at most half the
        image width; see :func:`prior_scale_for`): 324 = a quarter of the paper's 1296; ``small``
        (324x243) gets 160x120
    diffusion_sigma_px : blur of the 2D-diffusion priors, pixels at the prior resolution
    mu, gamma : weights of the contrast (Eq. 2) and Potts terms
    contour_radius : half-size of the depth window of contour labelling
    """

    prior: str = param("posterior", choices=PRIORS)
    appearance: str = param("parts", choices=APPEARANCES)
    mode: str = param("full", choices=MODES)
    part_weighting: bool = True
    intersection_handling: bool = True
    n_samples: int = param(300, ge=1)
    sigma_deg: float = param(3.0, ge=0)
    sigma_mm: float = param(15.0, ge=0)
    prior_width: int = param(324, ge=8)
    diffusion_sigma_px: float = param(2.0, ge=0)
    mu: float = param(2.0, ge=0)
    gamma: float = param(0.5, ge=0)
    contour_radius: int = param(2, ge=0)
    seed: int = param(0, ge=0)

    def __post_init__(self):
        check_config(self)

    def prior_config(self, width: int, height: int) -> ShapePriorConfig:
        """The prior at about ``prior_width`` pixels wide, at most half the image resolution."""
        target = min(self.prior_width, width // 2)
        return ShapePriorConfig(n_samples=self.n_samples, sigma_deg=self.sigma_deg, sigma_mm=self.sigma_mm,
                                scale=prior_scale_for(width, height, target), part_weighting=self.part_weighting,
                                intersection_handling=self.intersection_handling, seed=self.seed)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class FrameSegmentation:
    """labels : per view (H, W) uint8, 0 background, 1 = A, 2 = B: the MRF segmentation (the
        minimum of Eq. 1), which pixels show which person.
    contours : per view (H, W) uint8, 0 = not a contour pixel, else the person the contour
        belongs to (section 5). These are *not* written back into ``labels``: on an occlusion
        boundary both sides go to the front person, whose contour it is, while the pixels
        on the far side show the occluded person.
    prior : the :class:`mhhi.tracker.shape_prior.ShapePrior` used. timings : seconds per stage."""

    labels: list[np.ndarray]
    contours: list[np.ndarray]
    prior: object
    timings: dict = field(default_factory=dict)


def prior_scale_for(width: int, height: int, target_width: int) -> float:
    """The scale ``m / g`` (``g = gcd(width, height)``, so both scaled sizes are integers)
    whose scaled width is nearest ``target_width``, at most 1: 1296x972 -> 0.25 (324x243),
    324x243 and smaller -> 1, 1920x1080 -> 1/6 (320x180)."""
    from math import gcd

    g = gcd(int(width), int(height))
    m = max(1, round(target_width * g / width))
    return min(1.0, m / g)


@numba.njit(cache=True)
def _bilinear_kernel(grid, y0, x0, y1, x1, wy, wx, out):  # pragma: no cover - compiled
    one = np.float32(1.0)
    for i in range(out.shape[0]):
        a, b = wy[i], wx[i]
        ra, rb = one - a, one - b
        for c in range(out.shape[1]):
            top = rb * grid[y0[i], x0[i], c] + b * grid[y0[i], x1[i], c]
            bot = rb * grid[y1[i], x0[i], c] + b * grid[y1[i], x1[i], c]
            out[i, c] = ra * top + a * bot


def bilinear_at(grid: np.ndarray, ys: np.ndarray, xs: np.ndarray, scale: float) -> np.ndarray:
    """``grid (h, w, ...)`` float32 sampled bilinearly at full-resolution pixel centres (ys, xs):
    a pixel centre ``x`` maps to ``(x + 0.5) * scale - 0.5`` (as ``Camera.scaled``); in float32,
    ``(1 - wy) ((1 - wx) g00 + wx g01) + wy ((1 - wx) g10 + wx g11)``."""
    h, w = grid.shape[:2]
    fy = np.clip((ys + 0.5) * scale - 0.5, 0, h - 1)
    fx = np.clip((xs + 0.5) * scale - 0.5, 0, w - 1)
    y0, x0 = np.floor(fy).astype(np.int64), np.floor(fx).astype(np.int64)
    y1, x1 = np.minimum(y0 + 1, h - 1), np.minimum(x0 + 1, w - 1)
    wy, wx = (fy - y0).astype(np.float32), (fx - x0).astype(np.float32)
    g = np.ascontiguousarray(grid, np.float32).reshape(h, w, -1)
    out = np.empty((len(y0), g.shape[2]), np.float32)
    _bilinear_kernel(g, y0, x0, y1, x1, wy, wx, out)
    return out.reshape((len(y0),) + grid.shape[2:])


class Segmenter:
    """The segmentation step for one sequence's cameras and actors.

    ``learn(images, silhouettes, poses)`` builds the appearance models from the first frame
    (images and foreground masks per camera, the frame's poses (2, 39)); then
    ``segment(images, silhouettes, prev_poses, frame)`` per frame.
    """

    def __init__(self, cameras, actors, config: SegmentationConfig | None = None):
        if len(actors) != 2:
            raise ValueError(f"the segmentation separates exactly two persons, got {len(actors)} actors")
        self.cameras, self.actors = list(cameras), list(actors)
        self.config = config or SegmentationConfig()
        self.appearance: AppearanceModel | None = None
        self.params = SegmentParams(mode=self.config.mode, mu=self.config.mu, gamma=self.config.gamma)
        sizes = {(c.width, c.height) for c in self.cameras}
        if len(sizes) != 1:
            raise ValueError(f"all cameras must have the same image size for the shape prior, got {sorted(sizes)}")
        w, h = sizes.pop()
        self.prior_config = self.config.prior_config(w, h)

    def learn(self, images, silhouettes, poses) -> AppearanceModel:
        """Appearance models H_k^j from the first frame: each part learns from the pixels where
        its projection is visible (z-buffer over both persons) inside the foreground."""
        codes = [model_part_codes(cam, self.actors, poses)[0] for cam in self.cameras]
        self.appearance = AppearanceModel.learn(list(images), codes, list(silhouettes),
                                                whole_body=self.config.appearance == "whole-body")
        return self.appearance

    def prior(self, silhouettes, prev_poses, frame: int):
        cfg = self.config
        if cfg.prior == "posterior":
            return shape_prior(self.cameras, self.actors, prev_poses, list(silhouettes), self.prior_config, frame=frame)
        return diffused_prior(self.cameras, self.actors, prev_poses, self.prior_config,
                              occlusion_removal=cfg.prior == "diffusion-occlusion", sigma_px=cfg.diffusion_sigma_px)

    def model_depths(self, prev_poses) -> list[np.ndarray]:
        """Per view (2, h, w) camera depth of each person's previous model (inf = absent),
        rasterised at the prior resolution."""
        small = scaled_cameras(self.cameras, self.prior_config.scale)
        verts = [a.skin(p) for a, p in zip(self.actors, prev_poses)]
        return [np.stack([depth_map(sc, v, a.faces) for a, v in zip(self.actors, verts)]) for sc in small]

    def _contours(self, labels: np.ndarray, depth_small: np.ndarray) -> np.ndarray:
        """Contour labels of one view, computed on the bounding box of the foreground only,
        with the low-resolution model depth read at full resolution there (nearest, through
        index arrays: :func:`mhhi.tracker.contour.label_contours` ``rows``, ``cols``)."""
        out = np.zeros_like(labels)
        box = mask_box(labels, self.config.contour_radius + 2)
        if box is None:
            return out
        (y0, y1), (x0, x1) = (box[0].start, box[0].stop), (box[1].start, box[1].stop)
        scale = self.prior_config.scale
        h, w = depth_small.shape[1:]
        yy = np.clip(((np.arange(y0, y1) + 0.5) * scale).astype(int), 0, h - 1)
        xx = np.clip(((np.arange(x0, x1) + 0.5) * scale).astype(int), 0, w - 1)
        out[y0:y1, x0:x1] = label_contours(labels[y0:y1, x0:x1], depth_small, radius=self.config.contour_radius,
                                           rows=yy, cols=xx)
        return out

    def segment(self, images, silhouettes, prev_poses, frame: int) -> FrameSegmentation:
        """Segment every view of one frame (see the module docstring)."""
        if self.appearance is None and self.config.mode != "prior_only":
            raise RuntimeError("Segmenter.learn(first frame) must run before segment()")
        timer = StageTimer()
        with timer("prior"):
            sils = [np.asarray(s, bool) for s in silhouettes]
            pr = self.prior(sils, prev_poses, frame) if self.config.mode != "colour_only" else None
        timer.declare("appearance", "graphcut")
        labels = []
        for c, (img, fg) in enumerate(zip(images, sils)):
            lab = np.zeros(fg.shape, np.uint8)
            labels.append(lab)
            # the MRF's variables are the foreground pixels: the view is cut to their bounding
            # box (plus a pixel), outside of which every pixel is background (segment_view's
            # result, in the same pixel order, is the same as on the whole view)
            box = mask_box(fg, 1)
            if box is None:
                continue
            fgc, imgc = fg[box], img[box]
            with timer("appearance"):
                ys, xs = np.nonzero(fgc)
                lik = self.appearance.likelihood_at(imgc, fgc) if self.config.mode != "prior_only" else None
                prior_fg = None
                if pr is not None:
                    prior_fg = bilinear_at(pr.prob[c], ys + box[0].start, xs + box[1].start, pr.scale)
            with timer("graphcut"):
                lab[box] = segment_view(imgc, fgc, prior_fg, lik, self.params)
        with timer("contours"):
            depths = self.model_depths(prev_poses)
            contours = [self._contours(lab, d) for lab, d in zip(labels, depths)]
        return FrameSegmentation(labels, contours, pr, timer.seconds)
