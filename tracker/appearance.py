"""Per-body-part colour models H_k^j (Liu et al. 2011, Eq. 5).

Colour space and binning
------------------------
Pixels are converted to CIE Lab (OpenCV 8-bit: L, a, b in 0..255, a = b = 128 grey) and binned
into a 3-D histogram of ``bins = (nL, na, nb)`` cells, default ``(6, 32, 32)``:

* L (lightness) is binned coarsely over 0..255 so that shading on a garment moves a colour by at
  most one or two L bins;
* a and b (chroma) are binned finely over ``ab_range = (32, 224)`` (the 8-bit sRGB gamut is about
  a in 42..226, b in 20..223; values outside are clipped into the end bins), 6 units per bin,
  which separates hue even for dark clothes. (A narrower range clipped saturated magenta and
  blue into the same corner cells.)

Each histogram is smoothed with a Gaussian of ``smooth = (1.0, 1.0, 1.0)`` bins (separable,
'nearest' edges), normalised to a probability over the cells, then mixed with a uniform
distribution: ``p = (1 - floor) * h + floor / n_cells`` with ``floor = 0.01``, so unseen colours
are unlikely but never impossible. :meth:`AppearanceModel.likelihood` returns ``p * n_cells``, the
ratio to a uniform colour distribution (1 = uninformative, ``floor`` = 0.01 for a never-seen
colour) -- a density up to a constant common
to all models, which is all Eq. (5) needs.

Learning masks
--------------
``part_codes`` (label code ``k * 15 + j + 1``, 0 = none) is the z-buffered projection of the
model, so a pixel belongs to the part that is *visible* there and an occluded part never learns
its occluder's colour. Each part's region is intersected with the foreground mask and eroded by
``erode`` pixels (3x3 square kernel, ``erode`` iterations, default 1) to drop boundary pixels, where
the projected model and the image disagree most. A part with fewer than ``min_pixels`` eroded
pixels over all views is learnt from its un-eroded pixels; a part with still fewer than
``min_pixels`` (never seen) uses its person's whole-body model. The whole-body model of person
``k`` is the histogram of all its (eroded) part pixels; ``whole_body=True`` uses it for all parts
of the person (the Fig. 3(c) baseline).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.ndimage import gaussian_filter

from mhhi.raster import depth_map, rasterize

N_PERSONS = 2
N_PARTS = 15
N_CODES = N_PERSONS * N_PARTS


def part_code(person: int, part: int) -> int:
    """Label code of (person k, part j): ``k * 15 + j + 1`` (0 = background)."""
    return person * N_PARTS + part + 1


def _lab(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image must be (H, W, 3), got {img.shape}")
    if img.dtype != np.uint8:
        img = np.clip(np.rint(img.astype(np.float64) * (255.0 if img.max() <= 1.0 else 1.0)), 0, 255).astype(np.uint8)
    return cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2LAB)


@dataclass
class AppearanceModel:
    """Colour histograms ``hist (2, 15, nL, na, nb)`` (already smoothed, floored, scaled so that
    uniform = 1) for person k, part j. ``learnt (2, 15)`` tells which parts were learnt from their
    own pixels (False: whole-body fallback)."""

    hist: np.ndarray
    bins: tuple[int, int, int] = (6, 32, 32)
    ab_range: tuple[float, float] = (32.0, 224.0)
    learnt: np.ndarray = field(default_factory=lambda: np.ones((N_PERSONS, N_PARTS), dtype=bool))
    whole_body: bool = False

    # -- binning ------------------------------------------------------------------------------
    @staticmethod
    def bin_index(image: np.ndarray, bins=(6, 32, 32), ab_range=(32.0, 224.0), mask: np.ndarray | None = None) -> np.ndarray:
        """(H, W) int32 flat histogram cell of each pixel (``(n,)`` for the pixels ``mask`` only)."""
        lab = _lab(image)
        if mask is not None:
            lab = lab[np.asarray(mask, bool)]
        nL, na, nb = (int(b) for b in bins)
        L = (lab[..., 0].astype(np.int32) * nL) >> 8
        lo, hi = float(ab_range[0]), float(ab_range[1])
        ab = lab[..., 1:].astype(np.float32)
        a = np.clip(((ab[..., 0] - lo) * (na / (hi - lo))).astype(np.int32), 0, na - 1)
        b = np.clip(((ab[..., 1] - lo) * (nb / (hi - lo))).astype(np.int32), 0, nb - 1)
        return (L * na + a) * nb + b

    # -- learning -----------------------------------------------------------------------------
    @classmethod
    def learn(cls, images, part_codes, masks=None, bins=(6, 32, 32), *, whole_body: bool = False,
              ab_range=(32.0, 224.0), smooth=(1.0, 1.0, 1.0), floor: float = 0.01, erode: int = 1,
              min_pixels: int = 20) -> "AppearanceModel":
        """Learn H_k^j from views of the first frame.

        images : list of (H, W, 3) uint8 RGB; part_codes : list of (H, W) uint8 codes
        ``k * 15 + j + 1`` of the z-buffered model projection; masks : list of (H, W) bool
        foreground (None: all pixels).
        """
        bins = tuple(int(b) for b in bins)
        n_cells = int(np.prod(bins))
        if len(images) != len(part_codes) or (masks is not None and len(masks) != len(images)):
            raise ValueError("images, part_codes and masks must have one entry per view")
        counts = np.zeros((N_CODES + 1, n_cells), dtype=np.float64)      # eroded
        counts_raw = np.zeros((N_CODES + 1, n_cells), dtype=np.float64)  # not eroded
        kernel = np.ones((3, 3), np.uint8)
        for v, (img, codes) in enumerate(zip(images, part_codes)):
            codes = np.asarray(codes)
            fg = np.ones(codes.shape, bool) if masks is None else np.asarray(masks[v], dtype=bool)
            if codes.shape != fg.shape or np.asarray(img).shape[:2] != codes.shape:
                raise ValueError(f"view {v}: image, codes and mask sizes differ")
            cell = cls.bin_index(img, bins, ab_range)
            valid = fg & (codes > 0) & (codes <= N_CODES)
            c = codes[valid].astype(np.int64)
            counts_raw += np.bincount(c * n_cells + cell[valid], minlength=(N_CODES + 1) * n_cells).reshape(N_CODES + 1, n_cells)
            # per-code erosion: a pixel survives if its 3x3 (iterated) neighbourhood has the same code
            # and is foreground
            present = np.unique(c)
            eroded_code = np.zeros(codes.shape, dtype=np.int64)
            for code in present:
                m = (valid & (codes == code)).astype(np.uint8)
                if erode > 0:
                    m = cv2.erode(m, kernel, iterations=int(erode), borderType=cv2.BORDER_CONSTANT, borderValue=0)
                eroded_code[m.astype(bool)] = code
            sel = eroded_code > 0
            counts += np.bincount(eroded_code[sel] * n_cells + cell[sel], minlength=(N_CODES + 1) * n_cells).reshape(N_CODES + 1, n_cells)
        counts = counts[1:].reshape(N_PERSONS, N_PARTS, n_cells)
        counts_raw = counts_raw[1:].reshape(N_PERSONS, N_PARTS, n_cells)
        n_er = counts.sum(-1)
        use = np.where((n_er >= min_pixels)[..., None], counts, counts_raw)
        learnt = use.sum(-1) >= min_pixels
        person_counts = counts.sum(1)
        for k in range(N_PERSONS):
            if person_counts[k].sum() < min_pixels:
                person_counts[k] = counts_raw[k].sum(0)

        def finish(h):
            h = gaussian_filter(h.reshape(bins), sigma=smooth, mode="nearest")
            tot = h.sum()
            h = h / tot if tot > 0 else np.full(bins, 1.0 / n_cells)
            return ((1.0 - floor) * h + floor / n_cells) * n_cells

        body = np.stack([finish(person_counts[k]) for k in range(N_PERSONS)])
        hist = np.empty((N_PERSONS, N_PARTS) + bins, dtype=np.float32)
        for k in range(N_PERSONS):
            for j in range(N_PARTS):
                hist[k, j] = body[k] if (whole_body or not learnt[k, j]) else finish(use[k, j])
        return cls(hist=hist, bins=bins, ab_range=tuple(ab_range), learnt=learnt & (not whole_body), whole_body=whole_body)

    # -- evaluation ---------------------------------------------------------------------------
    def likelihood(self, image: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 2, 15) float32 P(I_i | H_k^j) (ratio to a uniform colour distribution).
        With ``mask`` (H, W) bool only those pixels are evaluated (others are 0). At 1296x972 the
        full array is 151 MB and takes ~0.5 s; :meth:`likelihood_at` (foreground only, which
        :func:`mhhi.tracker.mrf.segment_view` accepts directly) is ~10x cheaper."""
        cell = self.bin_index(image, self.bins, self.ab_range)
        table = self.hist.reshape(N_CODES, -1).T  # (n_cells, 30)
        H, W = cell.shape
        if mask is None:
            return table[cell.ravel()].reshape(H, W, N_PERSONS, N_PARTS)
        out = np.zeros((H, W, N_PERSONS, N_PARTS), dtype=np.float32)
        m = np.asarray(mask, bool)
        out[m] = table[cell[m]].reshape(-1, N_PERSONS, N_PARTS)
        return out

    def likelihood_at(self, image: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(n, 2, 15) float32 likelihoods of the pixels ``image[mask]`` only (cheaper)."""
        cell = self.bin_index(image, self.bins, self.ab_range, mask=mask)
        return self.hist.reshape(N_CODES, -1).T[cell].reshape(-1, N_PERSONS, N_PARTS)


def model_part_codes(camera, actors, poses) -> tuple[np.ndarray, np.ndarray]:
    """Z-buffered body-part projection of both actors.

    Returns ``codes (H, W) uint8`` (``k * 15 + j + 1`` of the nearest surface, 0 = none) from one
    rasterisation of both meshes combined (nearest wins), and ``depth_per_person (2, H, W)``
    float64 camera depth of each person rendered alone (inf where absent).
    """
    poses = np.asarray(poses, dtype=np.float64)
    if len(actors) != N_PERSONS or poses.shape[0] != N_PERSONS:
        raise ValueError("need two actors and two poses")
    verts, faces, codes_lut, depths = [], [], [], []
    off = 0
    for k, (actor, pose) in enumerate(zip(actors, poses)):
        v = actor.skin(pose)
        f = np.asarray(actor.faces, dtype=np.int64)
        depths.append(depth_map(camera, v, f))
        verts.append(v)
        faces.append(f + off)
        codes_lut.append(k * N_PARTS + np.asarray(actor.face_parts, dtype=np.int64) + 1)
        off += len(v)
    r = rasterize(camera, np.concatenate(verts), np.concatenate(faces))
    lut = np.concatenate(codes_lut).astype(np.uint8)
    codes = np.zeros(r.face_id.shape, dtype=np.uint8)
    m = r.face_id >= 0
    codes[m] = lut[r.face_id[m]]
    return codes, np.stack(depths)
