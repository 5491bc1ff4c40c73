"""The parameters of the ``liu2011`` tracker (:mod:`mhhi.tracker.liu2011`): :class:`Liu2011Config`.

The tracker takes its parameters as one flat ``{name: value}`` dict (registry variants,
``mhhi track --param KEY=VALUE``, a suite's TOML ``params``): the segmentation's
(:class:`mhhi.tracker.segmentation.SegmentationConfig`) and the tracker's own
(:data:`TRACK_DEFAULTS`, the defaults of :class:`Liu2011Config`'s fields).
:meth:`Liu2011Config.from_params` builds the typed, range-checked config from that dict when
the tracker is built, before any sequence is read.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from mhhi.skeleton import dof_index

from .consistency import DEFAULT_FLOOR_WINDOW, DEFAULT_STUCK_FRACTION, DEFAULT_THRESHOLD
from .segmentation import SegmentationConfig
from .typed_config import check_config, param

__all__ = ["Liu2011Config", "TRACK_DEFAULTS", "SEGMENTATION_KEYS"]

#: The segmentation's parameter names (the fields of :class:`SegmentationConfig`).
SEGMENTATION_KEYS = tuple(f.name for f in fields(SegmentationConfig))


@dataclass(frozen=True)
class Liu2011Config:
    """The tracker's parameters besides the segmentation's (``seg``). Pixel values are for
    324-pixel-wide images; the tracker scales them with the image width.

    segmentation : person masks from the MRF labels (section 4); False: both persons are
        fitted to the unlabelled silhouettes (Fig. 7b)
    use_sift : SIFT texture correspondences in the local fit (section 5)
    sift_max_width : images wider than this are searched for SIFT features at this width
    sift_keyframe : also match the first frame's features lifted onto its known pose (an
        addition to the paper: they hold the pose absolutely where frame-to-frame matches let
        errors add up), within ``sift_keyframe_px`` of where the previous estimate puts them
    use_global, global_margin, global_window, stuck_fraction : the global search (section 5)
        runs where the Eq. 11 error exceeds the median of the person's last ``global_window``
        errors by ``global_margin``, or a part has more than ``stuck_fraction`` of its visible
        pixels outside the silhouette (:mod:`mhhi.tracker.consistency`)
    global_particles, global_iterations : the ISA search's size
        (:mod:`mhhi.tracker.pose_global`); a bigger search finds Eq. 11 minima that are not the
        pose more often
    use_surface : the Laplacian surface refinement after the pose (section 5)
    surface_iterations, surface_w_contour, surface_max_offset_mm, surface_max_match_px : its
        rim re-detections, contour weight, largest displacement and contour match distance
        (:class:`mhhi.tracker.surface.SurfaceConfig` ``n_iterations``, ``w_contour``,
        ``max_offset_mm``, ``max_match_px``)
    surface_occlusion_px : rim matches within this many pixels of where the other person is in
        front are dropped (``occlusion_px``; 0 = the surface step before the fix, which pulls a
        person's rim towards the other person's outline)
    neck_twist_prior : weight (px^2 per rad^2) pulling the head's twist towards the rest pose,
        which the silhouettes barely constrain; 0 = off, as it biases heads that are turned
    texture_search, texture_dofs : the colour search (an addition to the paper,
        :mod:`mhhi.tracker.texture_search`) over these comma-separated DOFs after the pose
        estimation; off with ``texture_search=False`` or ``texture_dofs=""``
    outer_iterations, lm_iterations : of the local fit (:class:`mhhi.tracker.pose_local.LocalFitConfig`)
    refine_silhouettes : matting of the silhouettes' border pixels against the background
        plates (an addition to the paper; the border only shrinks); needs plates
    complete_silhouettes, complete_clearance, complete_erode_px, floor_height : completion of
        the silhouettes inside the previous estimate's projection (eroded by
        ``complete_erode_px``) where the image differs from the plate (an addition to the paper:
        a shadow test removes grey clothing with the shadows); faces lower than
        ``complete_clearance`` metres above the floor plane ``z = floor_height`` do not count, so
        a contact shadow is not added; needs plates
    """

    segmentation: bool = True
    use_sift: bool = True
    sift_max_width: int = param(648, ge=1)
    sift_keyframe: bool = True
    sift_keyframe_px: float = param(8.0, gt=0)
    use_global: bool = True
    use_surface: bool = True
    surface_iterations: int = param(2, ge=1)
    surface_w_contour: float = param(1.0, gt=0)
    surface_max_offset_mm: float = param(40.0, gt=0)
    surface_max_match_px: float = param(10.0, gt=0)
    surface_occlusion_px: int = param(2, ge=0)
    global_margin: float = DEFAULT_THRESHOLD
    global_window: int = param(DEFAULT_FLOOR_WINDOW, ge=1)
    stuck_fraction: float = param(DEFAULT_STUCK_FRACTION, ge=0, le=1)
    global_particles: int = param(100, ge=1)
    global_iterations: int = param(10, ge=1)
    neck_twist_prior: float = param(0.0, ge=0)
    texture_search: bool = True
    texture_dofs: str = "neck_twist"
    outer_iterations: int = param(4, ge=1)
    lm_iterations: int = param(8, ge=1)
    refine_silhouettes: bool = True
    complete_silhouettes: bool = True
    complete_clearance: float = 0.03
    complete_erode_px: int = param(1, ge=0)
    floor_height: float = 0.0
    seg: SegmentationConfig = field(default_factory=SegmentationConfig)

    def __post_init__(self):
        check_config(self)
        if not isinstance(self.seg, SegmentationConfig):
            raise ValueError(f"seg must be a SegmentationConfig, got {self.seg!r}")
        for d in self.texture_dof_names:
            try:
                dof_index(d)
            except (KeyError, ValueError):
                raise ValueError(f"texture_dofs: unknown DOF {d!r}") from None

    @property
    def texture_dof_names(self) -> list[str]:
        """The DOFs the colour search runs over (none with ``texture_search`` off)."""
        if not self.texture_search:
            return []
        return [d.strip() for d in self.texture_dofs.split(",") if d.strip()]

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> "Liu2011Config":
        """The config of the flat parameter dict ``params`` (segmentation keys and the keys of
        :data:`TRACK_DEFAULTS`; missing keys take their defaults). ValueError naming an unknown
        key or the first bad value."""
        unknown = sorted(set(params) - set(SEGMENTATION_KEYS) - set(TRACK_DEFAULTS))
        if unknown:
            raise ValueError(f"unknown parameter(s) {unknown}")
        seg = SegmentationConfig(**{k: params[k] for k in SEGMENTATION_KEYS if k in params})
        return cls(**{k: params[k] for k in TRACK_DEFAULTS if k in params}, seg=seg)

    def to_dict(self) -> dict[str, Any]:
        """The flat parameter dict: the segmentation's parameters, then the tracker's."""
        return {**self.seg.to_dict(), **{k: getattr(self, k) for k in TRACK_DEFAULTS}}


#: The tracker's own parameters and their defaults (the fields of :class:`Liu2011Config`).
TRACK_DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(Liu2011Config) if f.name != "seg"}
