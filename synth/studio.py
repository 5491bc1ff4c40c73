"""A real studio for the renderer: measured-colour lights (five blackbody panels in ONE emitter),
tripods under the cameras, props behind the camera ring and a scuffed, taped floor.

Everything returned is a plain Mitsuba 3 scene-dict entry (or, for the lights, a ready
``mi.Mesh``) for :func:`mhhi.synth.render.studio_scene_dict` to merge into its scene. Z up,
metres; every random choice comes from the ``seed`` given (``numpy.random.default_rng``), and the
same seed gives identical entries.

Colour
------
:func:`blackbody_rgb`: Planck's law ``B(l, T) = 2 h c^2 l^-5 / (exp(h c / (l k T)) - 1)``
integrated against the CIE 1931 2-degree colour matching functions over 380-780 nm (1 nm
trapezoid rule), ``X = sum B xbar dl`` etc., with the CMFs from the multi-lobe analytic fit of
C. Wyman, P.-P. Sloan and P. Shirley, "Simple Analytic Approximations to the CIE XYZ Color
Matching Functions", Journal of Computer Graphics Techniques 2(2), 2013 (:func:`cie_cmf`);
scaled to luminance ``Y = 1`` and turned into linear sRGB with the IEC 61966-2-1 matrix
:data:`XYZ_TO_SRGB`.

Lights
------
:func:`studio_panels`: an overhead 2.4 m square panel at 4.0 m and four 1.2 m softboxes above
(+-1.8, +-1.8), each aimed at the capture area's centre (0, 0, 1) m. The softboxes hang at
:data:`SOFTBOX_HEIGHT_M` = 4.7 m, not 3.9 m: at 3.9 m a softbox is inside the image of the 1.2 m
cameras on the far side of the ring (its lower, outer edge reaches about 9 % of the image height
into the picture); at 4.7 m the nearest panel point stays about 4 % of the image height above the
top edge of every camera of ``rig_preset("studio")`` and ``rig_preset("small")``, and aiming at
(0, 0, 1) tilts it 34.5 degrees from the vertical. :func:`lights_shape` builds ONE mesh of
all panels with ONE area emitter whose radiance texture holds one texel per panel (Mitsuba orders
a scene's emitters differently from one load to the next; with one emitter the same seed gives
the same image). The radiance is scaled so that the luminance irradiance on an upward-facing
patch at (0, 0, 1) equals that of the old single light (3 m square, radiance 4.4, 4 m up):
``E = sum_k L_k G_k`` with ``G_k = int_{A_k} V cos(th_s) cos(th_r) / d^2 dA``
(:func:`panel_irradiance_factors`, midpoint rule, ``V`` the visibility past the other panels).

Clutter
-------
:func:`clutter_solids` / :func:`clutter_shapes`: per camera a tripod (a vertical 2 cm-radius
cylinder from the floor to 8 cm below the camera centre, a small head on top of it) and a camera
body box of 8 x 8 x 15 cm behind the camera centre along its optical axis; and seeded props
(flight cases, a table, stools, a light stand) in muted colours on the floor of the annulus
between the camera ring radius + 0.6 m and the backdrop radius - 0.5 m. A prop whose bounding box
meets a segment from a camera centre to a point of the capture volume grid
(:func:`mhhi.calibration_compare.capture_volume_points`) is redrawn.

Floor
-----
:func:`floor_albedo_image` / :func:`studio_floor_texture`: a grey floor with faint mottling,
darker seams, scuffs and tape (the 3 m x 3 m capture square, a centre cross, spike marks),
mapped on the floor rectangle of side 20 m: texel ``(row i, column j)`` of a ``size``-texel
image covers ``x in -F/2 + F [j, j + 1] / size``, ``y in -F/2 + F [i, i + 1] / size`` (Mitsuba's
rectangle has ``uv = ((x' + 1) / 2, (y' + 1) / 2)`` and its bitmap row 0 is at ``v = 0``); at
the default 1024 texels over 20 m a texel is 19.5 mm.
"""
from __future__ import annotations

import colorsys
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mhhi.calibration_compare import capture_volume_points
from mhhi.camera import Camera
from mhhi.rig import Rig

from .mitsuba_variant import choose_variant

_mi = None


def _mitsuba():
    """Import Mitsuba and set the variant chosen by :func:`choose_variant` (once per process)."""
    global _mi
    if _mi is None:
        import mitsuba as mi

        variant = choose_variant()
        if mi.variant() != variant:
            mi.set_variant(variant)
        _mi = mi
    return _mi


def _finite(value: Any, name: str) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _vec3(value: Any, name: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64).reshape(3)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be 3 numbers, got {value!r}") from exc
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return a


def _rng(seed: Any) -> np.random.Generator:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer, np.random.SeedSequence)):
        raise ValueError(f"seed must be a non-negative integer or a numpy SeedSequence, got {seed!r}")
    if isinstance(seed, (int, np.integer)) and seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.default_rng(seed)


# =========================================================================== colour

#: IEC 61966-2-1 (sRGB) matrix from CIE XYZ to linear sRGB (D65 white).
XYZ_TO_SRGB = np.array([[3.2406, -1.5372, -0.4986],
                        [-0.9689, 1.8758, 0.0415],
                        [0.0557, -0.2040, 1.0570]])
#: Luminance of linear sRGB, ``Y = 0.2126 R + 0.7152 G + 0.0722 B`` (the Y row of sRGB -> XYZ).
SRGB_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
#: Second radiation constant ``c2 = h c / k`` (m K), CODATA exact.
PLANCK_C2 = 6.62607015e-34 * 299792458.0 / 1.380649e-23
#: Valid colour temperatures of :func:`blackbody_rgb`, kelvin.
KELVIN_RANGE = (1000.0, 40000.0)

# Wyman, Sloan, Shirley 2013, eq. 2 (multi-lobe fit): per CMF (amplitude, mu, sigma_left, sigma_right)
_WYMAN = {
    "x": ((1.056, 599.8, 37.9, 31.0), (0.362, 442.0, 16.0, 26.7), (-0.065, 501.1, 20.4, 26.2)),
    "y": ((0.821, 568.8, 46.9, 40.5), (0.286, 530.9, 16.3, 31.1)),
    "z": ((1.217, 437.0, 11.8, 36.0), (0.681, 459.0, 26.0, 13.8)),
}


def cie_cmf(wavelength_nm: Any) -> np.ndarray:
    """CIE 1931 2-degree colour matching functions by the multi-lobe fit of Wyman, Sloan and
    Shirley (JCGT 2(2), 2013): ``xbar = sum_i a_i g(l; mu_i, s1_i, s2_i)`` (likewise ybar, zbar)
    with the piecewise Gaussian ``g = exp(-(l - mu)^2 / (2 s^2))``, ``s = s1`` for ``l < mu``,
    ``s2`` otherwise.

    wavelength_nm : (...) float, nanometres -> (..., 3) float, (xbar, ybar, zbar)
    """
    lam = np.asarray(wavelength_nm, dtype=np.float64)
    out = []
    for key in "xyz":
        acc = np.zeros_like(lam)
        for a, mu, s1, s2 in _WYMAN[key]:
            s = np.where(lam < mu, s1, s2)
            acc = acc + a * np.exp(-0.5 * ((lam - mu) / s) ** 2)
        out.append(acc)
    return np.stack(out, axis=-1)


_LAMBDA_NM = np.arange(380.0, 781.0, 1.0)
_CMF = cie_cmf(_LAMBDA_NM)
_TRAPZ_W = np.full(_LAMBDA_NM.shape, 1.0)
_TRAPZ_W[[0, -1]] = 0.5


def _check_kelvin(kelvin: Any, name: str = "kelvin") -> float:
    t = _finite(kelvin, name)
    lo, hi = KELVIN_RANGE
    if not lo <= t <= hi:
        raise ValueError(f"{name} must be a colour temperature in [{lo:g}, {hi:g}] K, got {kelvin!r}")
    return t


def blackbody_xyz(kelvin: float) -> np.ndarray:
    """CIE XYZ of a blackbody at ``kelvin``, scaled to ``Y = 1``: ``X ~ int B(l, T) xbar(l) dl``
    over 380-780 nm (1 nm trapezoid rule) with Planck's ``B ~ l^-5 / (exp(c2 / (l T)) - 1)`` and
    the CMFs of :func:`cie_cmf`. ``kelvin`` in :data:`KELVIN_RANGE`. Returns (3,) float."""
    t = _check_kelvin(kelvin)
    lam_m = _LAMBDA_NM * 1e-9
    # relative spectral radiance; the constant 2 h c^2 cancels in the normalisation
    b = 1.0 / (lam_m ** 5 * np.expm1(PLANCK_C2 / (lam_m * t)))
    b = b / b.max()
    xyz = (_TRAPZ_W * b) @ _CMF
    return xyz / xyz[1]


def blackbody_rgb(kelvin: float) -> np.ndarray:
    """Linear sRGB colour of a blackbody at ``kelvin``, luminance ``Y = 1``:
    ``rgb = max(XYZ_TO_SRGB @ XYZ, 0)`` with ``XYZ`` from :func:`blackbody_xyz`. Above about
    1908 K no component is negative and ``0.2126 R + 0.7152 G + 0.0722 B = 1``; below it the
    locus leaves the sRGB gamut (B < 0, clipped: at 1500 K B would be -0.066 and the clipped
    colour has luminance 1.005). Returns (3,) float."""
    return np.maximum(XYZ_TO_SRGB @ blackbody_xyz(kelvin), 0.0)


# =========================================================================== lights

#: Overhead panel: side (m) and height of its centre (m).
OVERHEAD_SIZE_M = 2.4
OVERHEAD_HEIGHT_M = 4.0
#: Softboxes: side (m), their centres' (+-x, +-y) (m) and height (m; see the module docstring).
SOFTBOX_SIZE_M = 1.2
SOFTBOX_XY_M = 1.8
SOFTBOX_HEIGHT_M = 4.7
#: Where the softboxes are aimed and where the irradiance is matched: the capture area's centre.
AIM_POINT_M = (0.0, 0.0, 1.0)


@dataclass(eq=False)
class LightPanel:
    """A rectangular Lambertian light panel.

    centre : (3,) metres; normal : (3,) the direction it shines into (normalised here);
    size : (w, h) metres along its axes ``u`` (horizontal, ``u = normalize(z x n)``; ``x`` for a
    horizontal panel) and ``v = n x u``; kelvin : colour temperature.
    """

    centre: np.ndarray
    normal: np.ndarray
    size: tuple[float, float]
    kelvin: float

    def __post_init__(self) -> None:
        self.centre = _vec3(self.centre, "centre")
        n = _vec3(self.normal, "normal")
        nn = float(np.linalg.norm(n))
        if not nn > 0:
            raise ValueError(f"normal must be a non-zero vector, got {n.tolist()}")
        self.normal = n / nn
        try:
            w, h = (float(s) for s in self.size)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"size must be (width, height) in metres, got {self.size!r}") from exc
        if not (w > 0 and h > 0 and math.isfinite(w) and math.isfinite(h)):
            raise ValueError(f"size must be two positive lengths in metres, got {self.size!r}")
        self.size = (w, h)
        self.kelvin = _check_kelvin(self.kelvin)

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The panel's unit axes ``(u, v)`` with ``u x v = normal``."""
        n = self.normal
        u = np.cross([0.0, 0.0, 1.0], n)
        if np.linalg.norm(u) < 1e-9:
            u = np.array([1.0, 0.0, 0.0])
        u = u / np.linalg.norm(u)
        return u, np.cross(n, u)

    @property
    def area(self) -> float:
        return self.size[0] * self.size[1]

    def corners(self) -> np.ndarray:
        """(4, 3) corners ``c + (+-w/2) u + (+-h/2) v``, counter-clockwise seen from the side the
        normal points to (``(p1 - p0) x (p2 - p0)`` is along the normal)."""
        u, v = self.axes
        a, b = self.size[0] / 2, self.size[1] / 2
        return np.array([self.centre - a * u - b * v, self.centre + a * u - b * v,
                         self.centre + a * u + b * v, self.centre - a * u + b * v])

    def rgb(self) -> np.ndarray:
        """:func:`blackbody_rgb` of the panel's temperature (luminance 1)."""
        return blackbody_rgb(self.kelvin)


def studio_panels(seed: Any, nominal_kelvin: float = 3200.0, spread_kelvin: float = 100.0) -> list[LightPanel]:
    """The studio's five light panels: an overhead :data:`OVERHEAD_SIZE_M` square at
    :data:`OVERHEAD_HEIGHT_M` facing down, and four :data:`SOFTBOX_SIZE_M` softboxes at
    ``(+-SOFTBOX_XY_M, +-SOFTBOX_XY_M, SOFTBOX_HEIGHT_M)`` facing :data:`AIM_POINT_M` (tilted
    34.5 degrees from the vertical). The studio's measured temperature ``nominal + spread * z``,
    ``z ~ N(0, 1)`` from ``default_rng(seed)``, is every panel's (lamps of one type and age; one
    colour lets :func:`lights_shape` use a constant radiance, which Mitsuba samples well: a
    bitmap radiance on a mesh emitter is sampled far worse: docs/experiments.md, the ladder).
    Panel order: overhead, then softboxes at (+,+), (-,+), (-,-), (+,-)."""
    rng = _rng(seed)
    nominal = _check_kelvin(nominal_kelvin, "nominal_kelvin")
    spread = _finite(spread_kelvin, "spread_kelvin")
    if spread < 0:
        raise ValueError(f"spread_kelvin must be >= 0, got {spread_kelvin!r}")
    temps = np.full(5, nominal + spread * rng.standard_normal())
    lo, hi = KELVIN_RANGE
    if np.any(temps < lo) or np.any(temps > hi):
        raise ValueError(f"nominal_kelvin {nominal:g} with spread_kelvin {spread:g} draws temperatures "
                         f"outside [{lo:g}, {hi:g}] K: {np.round(temps).tolist()}")
    aim = np.asarray(AIM_POINT_M, dtype=np.float64)
    panels = [LightPanel((0.0, 0.0, OVERHEAD_HEIGHT_M), (0.0, 0.0, -1.0), (OVERHEAD_SIZE_M,) * 2, temps[0])]
    for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        c = np.array([sx * SOFTBOX_XY_M, sy * SOFTBOX_XY_M, SOFTBOX_HEIGHT_M])
        panels.append(LightPanel(c, aim - c, (SOFTBOX_SIZE_M,) * 2, temps[k + 1]))
    return panels


def _check_panels(panels: Any) -> list[LightPanel]:
    panels = list(panels)
    if not panels or not all(isinstance(p, LightPanel) for p in panels):
        raise ValueError(f"panels must be a non-empty sequence of LightPanel, got {panels!r}")
    return panels


def panel_irradiance_factors(panels: Sequence[LightPanel], point: Any = AIM_POINT_M, normal: Any = (0.0, 0.0, 1.0),
                             *, samples: int = 128, occlusion: bool = True) -> np.ndarray:
    """Per panel ``k`` the irradiance at ``point`` on a patch facing ``normal`` per unit radiance:
    ``G_k = int_{A_k} V cos(th_s) cos(th_r) / d^2 dA`` (``th_s`` from the panel normal, ``th_r``
    from the patch normal, each clamped at 0: a panel emits from its front only), by the
    midpoint rule on ``samples x samples`` cells. With ``occlusion`` ``V`` is 0 where the segment
    to ``point`` crosses another panel (the panels are one opaque mesh), else 1.
    Returns (P,) float, in sr (irradiance = radiance * G)."""
    panels = _check_panels(panels)
    p = _vec3(point, "point")
    nr = _vec3(normal, "normal")
    if not np.linalg.norm(nr) > 0:
        raise ValueError(f"normal must be a non-zero vector, got {nr.tolist()}")
    nr = nr / np.linalg.norm(nr)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples must be a positive integer, got {samples!r}")
    s = (np.arange(samples) + 0.5) / samples - 0.5  # cell midpoints in [-1/2, 1/2]
    out = np.zeros(len(panels))
    for k, pan in enumerate(panels):  # loop over panels, not samples
        u, v = pan.axes
        w, h = pan.size
        a, b = np.meshgrid(s * w, s * h, indexing="ij")
        q = pan.centre + a.reshape(-1, 1) * u + b.reshape(-1, 1) * v  # (S, 3) sample points
        d = p - q
        d2 = np.einsum("ij,ij->i", d, d)
        cos_s = np.maximum(d @ pan.normal, 0.0) / np.sqrt(d2)
        cos_r = np.maximum(-(d @ nr), 0.0) / np.sqrt(d2)
        f = cos_s * cos_r / d2
        if occlusion:
            for j, other in enumerate(panels):
                if j != k:
                    f = np.where(_segments_cross_panel(q, p, other), 0.0, f)
        out[k] = f.sum() * (w * h) / (samples * samples)
    return out


def _segments_cross_panel(q: np.ndarray, p: np.ndarray, panel: LightPanel) -> np.ndarray:
    """(S,) bool: whether the open segments from ``q[i]`` to ``p`` cross ``panel``'s rectangle:
    ``t = n.(c - q) / n.(p - q)`` in (0, 1) and the crossing within the half sizes along u, v."""
    n, c = panel.normal, panel.centre
    u, v = panel.axes
    d = p - q
    den = d @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((c - q) @ n) / den
    x = q + t[:, None] * d - c
    hit = (np.abs(den) > 1e-12) & (t > 1e-9) & (t < 1 - 1e-9)
    return hit & (np.abs(x @ u) <= panel.size[0] / 2) & (np.abs(x @ v) <= panel.size[1] / 2)


def reference_light(size: float = 3.0, height: float = 4.0) -> LightPanel:
    """The old single light of :func:`mhhi.synth.render.studio_scene_dict`: a ``size`` square at
    ``height`` above the origin facing down (its kelvin, 6500, plays no part: it was white)."""
    return LightPanel((0.0, 0.0, _finite(height, "height")), (0.0, 0.0, -1.0), (size, size), 6500.0)


def radiance_scale(panels: Sequence[LightPanel], total_radiance: float = 4.4, *, reference_size: float = 3.0,
                   reference_height: float = 4.0, point: Any = AIM_POINT_M) -> float:
    """The common radiance scale ``s`` of the panels (panel ``k`` emits ``s * blackbody_rgb_k``)
    that gives an upward patch at ``point`` the luminance irradiance of the reference light of
    radiance ``total_radiance``: ``s sum_k Y_k G_k = total_radiance G_ref`` (``Y_k`` the
    luminance of panel ``k``'s colour, 1; ``G`` from :func:`panel_irradiance_factors`)."""
    panels = _check_panels(panels)
    L = _finite(total_radiance, "total_radiance")
    if not L > 0:
        raise ValueError(f"total_radiance must be positive, got {total_radiance!r}")
    g_ref = panel_irradiance_factors([reference_light(reference_size, reference_height)], point)[0]
    g = panel_irradiance_factors(panels, point)
    y = np.array([SRGB_LUMINANCE @ p.rgb() for p in panels])
    den = float(y @ g)
    if not den > 0:
        raise ValueError(f"no panel lights point {np.asarray(point).tolist()}")
    return L * g_ref / den


def panel_radiances(panels: Sequence[LightPanel], total_radiance: float = 4.4, **kwargs: Any) -> np.ndarray:
    """(P, 3) linear RGB radiance of each panel: ``radiance_scale(...) * blackbody_rgb(kelvin_k)``."""
    panels = _check_panels(panels)
    s = radiance_scale(panels, total_radiance, **kwargs)
    return s * np.stack([p.rgb() for p in panels])


def irradiance_rgb(panels: Sequence[LightPanel], radiances: Any, point: Any = AIM_POINT_M,
                   normal: Any = (0.0, 0.0, 1.0)) -> np.ndarray:
    """(3,) irradiance ``E = sum_k L_k G_k`` at ``point`` (patch facing ``normal``) of panels of
    (P, 3) (or (P,)) radiances ``L_k``."""
    panels = _check_panels(panels)
    L = np.asarray(radiances, dtype=np.float64)
    if L.shape[0] != len(panels):
        raise ValueError(f"radiances must have one row per panel ({len(panels)}), got shape {L.shape}")
    return np.tensordot(panel_irradiance_factors(panels, point, normal), L, axes=(0, 0))


def illuminant_rgb(panels: Sequence[LightPanel], point: Any = AIM_POINT_M, normal: Any = (0.0, 0.0, 1.0)) -> np.ndarray:
    """The colour of the light at ``point``: the irradiance-weighted mean panel colour
    ``c = sum_k G_k rgb_k / sum_k G_k`` (:func:`panel_irradiance_factors`), divided by its green
    ``c / c_G``: what a camera's white balance must divide by. Returns (3,) float, G = 1."""
    panels = _check_panels(panels)
    g = panel_irradiance_factors(panels, point, normal)
    if not g.sum() > 0:
        raise ValueError(f"no panel lights point {np.asarray(point).tolist()}")
    c = g @ np.stack([p.rgb() for p in panels])
    return c / c[1]


def ambient_radiance(panels: Sequence[LightPanel], ambient: float = 0.1, point: Any = AIM_POINT_M) -> np.ndarray:
    """(3,) RGB radiance for the dim constant environment in the colour of the panels' light:
    ``ambient * c / (0.2126 c_R + 0.7152 c_G + 0.0722 c_B)`` with ``c = illuminant_rgb(panels,
    point)`` (luminance ``ambient``). A white ambient under 3200 K panels turns blue once a
    camera white-balances by :func:`illuminant_rgb` (it adds about 10 % of the floor's light)."""
    a = _finite(ambient, "ambient")
    if a < 0:
        raise ValueError(f"ambient must be >= 0, got {ambient!r}")
    c = illuminant_rgb(panels, point)
    return a * c / float(SRGB_LUMINANCE @ c)


def lights_mesh_arrays(panels: Sequence[LightPanel]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arrays of :func:`lights_shape`: ``vertices (4P, 3)`` (panel ``k``'s corners
    ``4k..4k+3``, :meth:`LightPanel.corners`), ``faces (2P, 3)`` (two triangles per panel, front
    along its normal), ``texcoords (4P, 2)`` (panel ``k``'s corners at ``u = (k + 1/2 +- 1/4) / P``,
    ``v = 1/2 +- 1/4``, inside texel ``k`` of a ``1 x P`` image) and the ``(1, P, 3)`` radiance
    image of unit scale (``blackbody_rgb`` of each panel)."""
    panels = _check_panels(panels)
    P = len(panels)
    verts = np.concatenate([p.corners() for p in panels])
    faces = np.concatenate([np.array([[0, 1, 2], [0, 2, 3]]) + 4 * k for k in range(P)])
    corner_uv = np.array([[-0.25, -0.25], [0.25, -0.25], [0.25, 0.25], [-0.25, 0.25]])
    uv = np.concatenate([np.array([(k + 0.5) / P, 0.5]) + corner_uv * [1.0 / P, 1.0] for k in range(P)])
    img = np.stack([p.rgb() for p in panels])[None]
    return verts, faces, uv, img


def lights_shape(panels: Sequence[LightPanel], total_radiance: float = 4.4, *, reference_size: float = 3.0,
                 reference_height: float = 4.0, sampling_weight: float = 30.0, housing_albedo: float = 0.1,
                 name: str = "studio_lights"):
    """ONE ``mi.Mesh`` of all panels (:func:`lights_mesh_arrays`) with ONE ``area`` emitter of
    constant radiance ``radiance_scale * blackbody_rgb`` (the panels share one temperature,
    :func:`studio_panels`; ValueError otherwise): the same luminance irradiance at (0, 0, 1)
    as a single ``reference_size`` square light of radiance ``total_radiance`` at
    ``reference_height`` (:func:`radiance_scale`). One emitter, so Mitsuba's emitter order (and
    with it the image for a seed) cannot change between loads. ``sampling_weight`` as the old
    light's (emitter sampling 30x as often as the dim ambient); the mesh's BSDF is a dark
    diffuse ``housing_albedo`` (the panels' backs). Put it in a scene dict as is."""
    mi = _mitsuba()
    panels = _check_panels(panels)
    w = _finite(sampling_weight, "sampling_weight")
    if not w > 0:
        raise ValueError(f"sampling_weight must be positive, got {sampling_weight!r}")
    a = _finite(housing_albedo, "housing_albedo")
    if not 0 <= a <= 1:
        raise ValueError(f"housing_albedo must be in [0, 1], got {housing_albedo!r}")
    scale = radiance_scale(panels, total_radiance, reference_size=reference_size, reference_height=reference_height)
    verts, faces, uv, img = lights_mesh_arrays(panels)
    props = mi.Properties()
    colours = img[0] * scale
    if not np.allclose(colours, colours[0], rtol=1e-6, atol=0.0):
        raise ValueError("lights_shape: the panels must share one colour temperature (one emitter of constant "
                         "radiance; a textured one samples badly)")
    props["emitter"] = mi.load_dict({
        "type": "area",
        "radiance": {"type": "rgb", "value": [float(x) for x in colours[0]]},
        "sampling_weight": w,
    })
    props["bsdf"] = mi.load_dict({"type": "diffuse", "reflectance": {"type": "rgb", "value": [a, a, a]}})
    mesh = mi.Mesh(name, len(verts), len(faces), props, has_vertex_normals=False, has_vertex_texcoords=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(verts.astype(np.float32).ravel())
    params["vertex_texcoords"] = mi.Float(uv.astype(np.float32).ravel())
    params["faces"] = mi.UInt32(faces.astype(np.uint32).ravel())
    params.update()
    return mesh


# =========================================================================== clutter

#: Props stand at least this far (m) outside the camera ring and inside the backdrop.
RING_CLEARANCE_M = 0.6
BACKDROP_CLEARANCE_M = 0.5
#: Tripod: leg radius (m), gap from its top to the camera centre (m); camera body (w, h, length) m.
TRIPOD_RADIUS_M = 0.02
TRIPOD_TOP_BELOW_M = 0.08
BODY_SIZE_M = (0.08, 0.08, 0.15)
#: Clearance (m) between two props' footprints.
PROP_GAP_M = 0.2
PROP_KINDS = ("case", "table", "stool", "stand")


@dataclass(eq=False)
class Solid:
    """One primitive of the clutter: ``kind`` "box" (Mitsuba ``cube``), "cylinder" (open, along
    its local z) or "disk" (facing local +z); ``centre (3,)``, ``axes (3, 3)`` a rotation whose
    columns are the local x, y, z; ``half (3,)`` half extents along them (a cylinder's
    ``(r, r, length / 2)``, a disk's ``(r, r, 0)``), so ``centre + axes @ (half * [-1, 1]^3)`` is a
    bounding box of the solid; ``colour (3,)`` linear diffuse reflectance."""

    key: str
    kind: str
    centre: np.ndarray
    axes: np.ndarray
    half: np.ndarray
    colour: np.ndarray = field(default_factory=lambda: np.full(3, 0.3))

    def corners(self) -> np.ndarray:
        """(8, 3) corners of the bounding box."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
        return self.centre + (signs * self.half) @ self.axes.T


def _yaw(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _frame_z(direction: np.ndarray) -> np.ndarray:
    """A rotation whose third column is ``direction`` (normalised)."""
    z = direction / np.linalg.norm(direction)
    x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def segments_hit_box(p0: np.ndarray, p1: np.ndarray, centre: np.ndarray, axes: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Whether the closed segments ``p0[i] -> p1[i]`` meet the oriented box ``centre + axes @ h``,
    ``|h| <= half``: in the box frame ``a = axes^T (p0 - c)``, ``d = axes^T (p1 - p0)``, slab
    method: ``max_j min(t0_j, t1_j) <= min_j max(t0_j, t1_j)`` with
    ``t0/1_j = (-+half_j - a_j) / d_j``, clipped to [0, 1].

    p0, p1 : (N, 3) -> (N,) bool
    """
    p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 3)
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 3)
    a = (p0 - centre) @ axes
    d = (p1 - p0) @ axes
    half = np.asarray(half, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (-half - a) / d
        t1 = (half - a) / d
    lo = np.minimum(t0, t1)
    hi = np.maximum(t0, t1)
    par = np.abs(d) < 1e-15  # parallel to a slab: inside it for all t, or never
    inside = np.abs(a) <= half
    lo = np.where(par, np.where(inside, -np.inf, np.inf), lo)
    hi = np.where(par, np.where(inside, np.inf, -np.inf), hi)
    tmin = np.maximum(lo.max(axis=1), 0.0)
    tmax = np.minimum(hi.min(axis=1), 1.0)
    return tmin <= tmax


def view_segments(rig: Rig | Sequence[Camera], points: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(p0, p1), each (C * N, 3): every camera centre to every point of the capture volume grid
    (default :func:`mhhi.calibration_compare.capture_volume_points`)."""
    cams = list(rig)
    X = capture_volume_points() if points is None else np.asarray(points, dtype=np.float64).reshape(-1, 3)
    C = np.stack([c.center for c in cams])
    p0 = np.repeat(C, len(X), axis=0)
    p1 = np.tile(X, (len(C), 1))
    return p0, p1


def _muted(rng: np.random.Generator, v_lo: float, v_hi: float, s_hi: float = 0.3) -> np.ndarray:
    """A muted linear reflectance: HSV with hue ~ U(0, 1), saturation ~ U(0.03, s_hi), value ~ U(v_lo, v_hi)."""
    h, s, v = rng.uniform(), rng.uniform(0.03, s_hi), rng.uniform(v_lo, v_hi)
    return np.array(colorsys.hsv_to_rgb(h, s, v))


def _prop_parts(kind: str, rng: np.random.Generator) -> tuple[tuple[float, float, float], list[tuple]]:
    """A prop in its own frame (origin on the floor at its footprint's centre): the footprint
    half sizes and height ``(hx, hy, H)`` and its parts ``(name, kind, centre, axes, half, colour)``."""
    I = np.eye(3)
    if kind == "case":  # a flight case, sometimes a smaller one stacked on it
        w, d, h = rng.uniform(0.5, 1.2), rng.uniform(0.35, 0.7), rng.uniform(0.35, 0.9)
        col = _muted(rng, 0.025, 0.12, 0.25)
        parts = [("body", "box", np.array([0, 0, h / 2]), I, np.array([w / 2, d / 2, h / 2]), col)]
        H = h
        if rng.uniform() < 0.4:
            w2, d2, h2 = w * rng.uniform(0.5, 0.9), d * rng.uniform(0.6, 1.0), rng.uniform(0.2, 0.45)
            off = rng.uniform(-1, 1) * (w - w2) / 2
            parts.append(("top", "box", np.array([off, 0, h + h2 / 2]), I, np.array([w2 / 2, d2 / 2, h2 / 2]),
                          _muted(rng, 0.025, 0.15, 0.25)))
            H = h + h2
        return (w / 2, d / 2, H), parts
    if kind == "table":
        L, W, H, th, leg = rng.uniform(1.2, 1.8), rng.uniform(0.6, 0.8), rng.uniform(0.72, 0.76), 0.03, 0.02
        top, legs = _muted(rng, 0.2, 0.45, 0.2), _muted(rng, 0.03, 0.08, 0.1)
        parts = [("top", "box", np.array([0, 0, H - th / 2]), I, np.array([L / 2, W / 2, th / 2]), top)]
        for i, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
            parts.append((f"leg{i}", "box", np.array([sx * (L / 2 - 0.06), sy * (W / 2 - 0.06), (H - th) / 2]), I,
                          np.array([leg, leg, (H - th) / 2]), legs))
        return (L / 2, W / 2, H), parts
    if kind == "stool":
        r, H = rng.uniform(0.15, 0.19), rng.uniform(0.45, 0.75)
        seat, metal = _muted(rng, 0.02, 0.2, 0.3), _muted(rng, 0.03, 0.08, 0.1)
        parts = [
            ("seat", "cylinder", np.array([0, 0, H - 0.02]), I, np.array([r, r, 0.02]), seat),
            ("cushion", "disk", np.array([0, 0, H]), I, np.array([r, r, 0.0]), seat),
            ("pole", "cylinder", np.array([0, 0, (H - 0.04) / 2]), I, np.array([0.022, 0.022, (H - 0.04) / 2]), metal),
            ("base", "cylinder", np.array([0, 0, 0.01]), I, np.array([0.2, 0.2, 0.01]), metal),
            ("basetop", "disk", np.array([0, 0, 0.02]), I, np.array([0.2, 0.2, 0.0]), metal),
        ]
        return (0.2, 0.2, H), parts
    if kind == "stand":  # an unlit light stand: three legs, a pole and a lamp head
        H, spread, knee = rng.uniform(1.6, 2.4), 0.45, 0.55
        metal, head = _muted(rng, 0.02, 0.06, 0.1), _muted(rng, 0.02, 0.1, 0.2)
        parts = [("pole", "cylinder", np.array([0, 0, H / 2]), I, np.array([0.016, 0.016, H / 2]), metal)]
        for i in range(3):
            a = 2 * math.pi * i / 3
            # the foot's end circle just touches the floor: its centre r sin(tilt) up
            lift = 0.012 * spread / math.hypot(spread, knee)
            foot, top = np.array([spread * math.cos(a), spread * math.sin(a), lift]), np.array([0, 0, knee])
            ax = top - foot
            parts.append((f"leg{i}", "cylinder", (foot + top) / 2, _frame_z(ax),
                          np.array([0.012, 0.012, np.linalg.norm(ax) / 2]), metal))
        hw, hd, hh = 0.14, 0.1, 0.11
        parts.append(("head", "box", np.array([0, 0, H + hh]), _yaw(0.0) @ _frame_z(np.array([0.0, -0.5, 1.0])),
                      np.array([hw, hd, hh]), head))
        return (spread, spread, H + 2 * hh + 0.05), parts
    raise ValueError(f"prop kind must be one of {PROP_KINDS}, got {kind!r}")


def _rect_gap(c1: np.ndarray, R1: np.ndarray, h1: np.ndarray, c2: np.ndarray, R2: np.ndarray, h2: np.ndarray,
              gap: float) -> bool:
    """Whether two oriented rectangles (centre (2,), axes (2, 2) columns, half sizes (2,)) grown
    by ``gap / 2`` each overlap (separating axis theorem over the four edge normals)."""
    d = c2 - c1
    for axis in (*R1.T, *R2.T):
        r1 = np.abs(R1.T @ axis) @ h1 + gap / 2
        r2 = np.abs(R2.T @ axis) @ h2 + gap / 2
        if abs(d @ axis) > r1 + r2:
            return False
    return True


def camera_solids(rig: Rig | Sequence[Camera]) -> list[Solid]:
    """Per camera ``c`` (name ``n``): ``tripod_<n>_leg``, a vertical cylinder of radius
    :data:`TRIPOD_RADIUS_M` from the floor to :data:`TRIPOD_TOP_BELOW_M` below the camera
    centre (none for a camera lower than that + 0.1 m); ``tripod_<n>_head``, a 17 x 5 x 3.5 cm
    plate on top of it (from 2 cm in front of the leg's axis to 15 cm behind it along the
    camera's heading, up to 4.5 cm below the centre, under the body); ``tripod_<n>_body``, a :data:`BODY_SIZE_M` box
    aligned with the camera's axes whose front face is 5 mm behind the centre:
    ``centre = C - (0.005 + length / 2) z_cam``. All dark grey; the body is behind the camera
    (camera z <= -5 mm), so it never enters its own view."""
    out = []
    leg_col, body_col = np.full(3, 0.05), np.full(3, 0.025)
    for cam in rig:
        C = cam.center
        yaw = math.atan2(cam.R[2, 1], cam.R[2, 0])  # heading of the optical axis
        top = C[2] - TRIPOD_TOP_BELOW_M
        if top > 0.1:
            out.append(Solid(f"tripod_{cam.name}_leg", "cylinder", np.array([C[0], C[1], top / 2]), np.eye(3),
                             np.array([TRIPOD_RADIUS_M, TRIPOD_RADIUS_M, top / 2]), leg_col))
            heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
            # the head plate: from 2 cm in front of the leg's axis to 15 cm behind it, under the body
            out.append(Solid(f"tripod_{cam.name}_head", "box", np.array([C[0], C[1], top + 0.0175]) - 0.065 * heading,
                             _yaw(yaw), np.array([0.085, 0.025, 0.0175]), leg_col))
        w, h, length = BODY_SIZE_M
        out.append(Solid(f"tripod_{cam.name}_body", "box", C - (0.005 + length / 2) * cam.R[2], cam.R.T.copy(),
                         np.array([w / 2, h / 2, length / 2]), body_col))
    return out


def clutter_solids(rig: Rig | Sequence[Camera], seed: Any, n_props: int = 6, *, backdrop_radius: float = 7.5,
                   max_tries: int = 2000) -> list[Solid]:
    """The clutter as primitives: :func:`camera_solids` and ``n_props`` seeded props.

    Prop kinds: the first ``min(n_props, 4)`` a seeded permutation of :data:`PROP_KINDS` (so
    six props hold every kind), the rest drawn uniformly. Each is placed at radius
    ``r = sqrt(U(r_in^2, r_out^2))`` (uniform over the annulus' area) and a uniform azimuth, with
    ``r_in = max_c |C_c,xy| + 0.6`` and ``r_out = backdrop_radius - 0.5``; cases and tables face
    the centre (yaw jitter ~ N(0, 0.3 rad)), others any way. A draw is rejected and redrawn when
    its footprint leaves the annulus (nearest point < r_in or farthest corner > r_out), comes
    within :data:`PROP_GAP_M` of another prop, or its bounding box meets a camera-to-capture-
    volume segment (:func:`view_segments`, :func:`segments_hit_box`). RuntimeError after
    ``max_tries`` draws for one prop."""
    rng = _rng(seed)
    cams = list(rig)
    if not cams or not all(isinstance(c, Camera) for c in cams):
        raise ValueError(f"rig must be a Rig or a non-empty sequence of Camera, got {rig!r}")
    if isinstance(n_props, bool) or not isinstance(n_props, (int, np.integer)) or n_props < 0:
        raise ValueError(f"n_props must be a non-negative integer, got {n_props!r}")
    R_b = _finite(backdrop_radius, "backdrop_radius")
    r_in = max(float(np.hypot(*c.center[:2])) for c in cams) + RING_CLEARANCE_M
    r_out = R_b - BACKDROP_CLEARANCE_M
    if not r_out > r_in + 0.5:
        raise ValueError(f"backdrop_radius {R_b:g} m leaves no room for props between the camera ring + "
                         f"{RING_CLEARANCE_M} m ({r_in:.2f} m) and the backdrop - {BACKDROP_CLEARANCE_M} m")
    solids = camera_solids(cams)
    p0, p1 = view_segments(cams)
    kinds = list(rng.permutation(PROP_KINDS))[:n_props]
    kinds += [PROP_KINDS[i] for i in rng.integers(0, len(PROP_KINDS), max(0, n_props - len(PROP_KINDS)))]
    placed: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # footprints: centre, axes, half
    for k, kind in enumerate(kinds):
        (hx, hy, H), parts = _prop_parts(kind, rng)
        half_fp = np.array([hx, hy])
        for _ in range(max_tries):
            r = math.sqrt(rng.uniform(r_in ** 2, r_out ** 2))
            phi = rng.uniform(0, 2 * math.pi)
            yaw = phi + math.pi / 2 + rng.normal(0, 0.3) if kind in ("case", "table") else rng.uniform(0, 2 * math.pi)
            c2 = np.array([r * math.cos(phi), r * math.sin(phi)])
            R2 = _yaw(yaw)[:2, :2]
            # footprint inside the annulus: nearest point to the origin and farthest corner
            local = R2.T @ -c2
            nearest = float(np.linalg.norm(local - np.clip(local, -half_fp, half_fp)))
            far = max(float(np.linalg.norm(c2 + R2 @ (half_fp * s))) for s in ((1, 1), (1, -1), (-1, 1), (-1, -1)))
            if nearest < r_in or far > r_out:
                continue
            if any(_rect_gap(c2, R2, half_fp, c, A, h, PROP_GAP_M) for c, A, h in placed):
                continue
            Rz = _yaw(yaw)
            box_c = np.array([c2[0], c2[1], H / 2])
            if segments_hit_box(p0, p1, box_c, Rz, np.array([hx, hy, H / 2])).any():
                continue
            break
        else:
            raise RuntimeError(f"could not place prop {k} ({kind}) in {max_tries} draws: n_props={n_props} too many "
                               f"for the annulus {r_in:.2f}-{r_out:.2f} m?")
        placed.append((c2, R2, half_fp))
        origin = np.array([c2[0], c2[1], 0.0])
        for name, pk, pc, pa, ph, col in parts:
            solids.append(Solid(f"clutter_{k:02d}_{kind}_{name}", pk, origin + Rz @ pc, Rz @ pa, ph, col))
    return solids


def solid_to_dict(s: Solid) -> dict:
    """A :class:`Solid` as a Mitsuba scene-dict entry (``cube`` with ``to_world = [axes diag(half)
    | centre]``; ``cylinder`` from ``centre -+ half_z axes_z`` with radius ``half_x``; ``disk`` with
    ``to_world = [axes diag(r, r, 1) | centre]``), with a two-sided diffuse BSDF of its colour."""
    mi = _mitsuba()
    bsdf = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": s.colour.tolist()}}}
    if s.kind == "cylinder":
        ax = s.axes[:, 2] * s.half[2]
        return {"type": "cylinder", "p0": (s.centre - ax).tolist(), "p1": (s.centre + ax).tolist(),
                "radius": float(s.half[0]), "bsdf": bsdf}
    M = np.eye(4)
    if s.kind == "box":
        M[:3, :3] = s.axes * s.half
        typ = "cube"
    elif s.kind == "disk":
        M[:3, :3] = s.axes * np.array([s.half[0], s.half[1], 1.0])
        typ = "disk"
    else:
        raise ValueError(f"solid kind must be box, cylinder or disk, got {s.kind!r}")
    M[:3, 3] = s.centre
    return {"type": typ, "to_world": mi.ScalarTransform4f(M.tolist()), "bsdf": bsdf}


def clutter_shapes(rig: Rig | Sequence[Camera], seed: Any, n_props: int = 6, *, backdrop_radius: float = 7.5) -> dict[str, dict]:
    """Scene-dict entries of :func:`clutter_solids` (:func:`solid_to_dict`), keyed by the solids'
    keys: ``tripod_<camera>_{leg,head,body}`` and ``clutter_<k>_<kind>_<part>``."""
    return {s.key: solid_to_dict(s) for s in clutter_solids(rig, seed, n_props, backdrop_radius=backdrop_radius)}


# =========================================================================== floor / backdrop

#: Floor tape: width (m) and reflectance factor; capture square side (m).
TAPE_WIDTH_M = 0.05
TAPE_FACTOR = 0.8
CAPTURE_SQUARE_M = 3.0


def floor_texel_centres(size: int, floor_size: float = 20.0) -> np.ndarray:
    """(size,) world coordinate of texel centres along x (columns) and y (rows) alike:
    ``-F/2 + F (i + 1/2) / size``."""
    return -floor_size / 2 + floor_size * (np.arange(size) + 0.5) / size


def _coverage_1d(size: int, floor_size: float, lo: float, hi: float) -> np.ndarray:
    """(size,) fraction of each texel's extent inside [lo, hi]."""
    e = -floor_size / 2 + floor_size * np.arange(size + 1) / size
    return np.clip(np.minimum(e[1:], hi) - np.maximum(e[:-1], lo), 0.0, None) * size / floor_size


def floor_albedo_image(seed: Any, size: int = 1024, *, floor_size: float = 20.0, albedo: float = 0.5) -> np.ndarray:
    """(size, size, 3) float32 linear reflectance of the studio floor (texel mapping: module
    docstring): ``albedo`` times a product of factors, each near 1 (low contrast):
    mottling ``1 + 0.02 n`` (``n`` Gaussian-smoothed unit noise, sigma 0.3 m); seams between
    2 m wide sheets along x, 1 cm wide at 0.9; about 40 scuffs ``1 - a exp(-d^2 / (2 w^2))``
    (``d`` the distance to a short stroke, ``a ~ U(0.04, 0.12)``, ``w ~ U(1, 3) cm``); tape at
    :data:`TAPE_FACTOR` (area-weighted per texel, so edges are anti-aliased): the outline of the
    :data:`CAPTURE_SQUARE_M` square, a 40 cm cross at the centre and a few seeded spike marks."""
    from scipy.ndimage import gaussian_filter

    rng = _rng(seed)
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 16 <= size <= 8192:
        raise ValueError(f"size must be an integer in [16, 8192] texels, got {size!r}")
    F = _finite(floor_size, "floor_size")
    if not F > CAPTURE_SQUARE_M:
        raise ValueError(f"floor_size must exceed the capture square ({CAPTURE_SQUARE_M} m), got {floor_size!r}")
    a0 = _finite(albedo, "albedo")
    if not 0 < a0 <= 1:
        raise ValueError(f"albedo must be in (0, 1], got {albedo!r}")
    texel = F / size
    x = floor_texel_centres(size, F)
    img = np.ones((size, size))  # rows = y, columns = x
    n = gaussian_filter(rng.standard_normal((size, size)), sigma=max(0.3 / texel, 0.5), mode="wrap")
    img *= 1.0 + 0.02 * n / max(n.std(), 1e-12)
    # seams between sheets laid along x (lines of constant y), 2 m apart at a seeded offset
    y0 = rng.uniform(0, 2.0)
    for ys in np.arange(-F / 2 + y0, F / 2, 2.0):
        img *= 1.0 - 0.1 * _coverage_1d(size, F, ys - 0.005, ys + 0.005)[:, None]
    # scuffs: soft dark strokes, mostly inside and around the capture area
    for _ in range(40):
        c = rng.normal(0.0, 2.0, 2)
        ang, length = rng.uniform(0, math.pi), rng.uniform(0.05, 0.5)
        a, w = rng.uniform(0.04, 0.12), rng.uniform(0.01, 0.03)
        e = np.array([math.cos(ang), math.sin(ang)]) * length / 2
        pad = length / 2 + 4 * w
        i0, i1 = np.searchsorted(x, [c[1] - pad, c[1] + pad])
        j0, j1 = np.searchsorted(x, [c[0] - pad, c[0] + pad])
        if i1 <= i0 or j1 <= j0:
            continue
        X, Y = np.meshgrid(x[j0:j1] - c[0], x[i0:i1] - c[1])
        t = np.clip((X * e[0] + Y * e[1]) / (e @ e), -1.0, 1.0)
        d2 = (X - t * e[0]) ** 2 + (Y - t * e[1]) ** 2
        img[i0:i1, j0:j1] *= 1.0 - a * np.exp(-d2 / (2 * w * w))
    # tape: union of axis-aligned strips, coverage per texel = overlap_x * overlap_y
    tape = np.zeros((size, size))
    s, tw = CAPTURE_SQUARE_M / 2, TAPE_WIDTH_M
    rects = [(-s - tw / 2, s + tw / 2, -s - tw / 2, -s + tw / 2), (-s - tw / 2, s + tw / 2, s - tw / 2, s + tw / 2),
             (-s - tw / 2, -s + tw / 2, -s - tw / 2, s + tw / 2), (s - tw / 2, s + tw / 2, -s - tw / 2, s + tw / 2),
             (-0.2, 0.2, -tw / 2, tw / 2), (-tw / 2, tw / 2, -0.2, 0.2)]
    for _ in range(int(rng.integers(4, 9))):  # spike marks: short tape pieces around the area
        c = rng.uniform(-s - 0.8, s + 0.8, 2)
        ln = rng.uniform(0.1, 0.2)
        hx, hy = (ln / 2, tw / 2) if rng.uniform() < 0.5 else (tw / 2, ln / 2)
        rects.append((c[0] - hx, c[0] + hx, c[1] - hy, c[1] + hy))
    for x0, x1, y0_, y1 in rects:
        cov = np.outer(_coverage_1d(size, F, y0_, y1), _coverage_1d(size, F, x0, x1))
        tape = np.maximum(tape, cov)
    img *= 1.0 - (1.0 - TAPE_FACTOR) * tape
    out = np.clip(a0 * img, 0.0, 1.0).astype(np.float32)
    return np.repeat(out[..., None], 3, axis=-1)


def studio_floor_texture(seed: Any, size: int = 1024, *, floor_size: float = 20.0, albedo: float = 0.5) -> dict:
    """:func:`floor_albedo_image` as a Mitsuba bitmap texture dict (``{"type": "bitmap",
    "bitmap": mi.Bitmap(float32 image), "raw": True, "filter_type": "bilinear", "wrap_mode":
    "clamp"}``) for the floor rectangle's diffuse ``reflectance``; texel ``floor_size / size``
    (19.5 mm at the defaults)."""
    mi = _mitsuba()
    img = floor_albedo_image(seed, size, floor_size=floor_size, albedo=albedo)
    return {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(img)), "raw": True,
            "filter_type": "bilinear", "wrap_mode": "clamp"}


def backdrop_albedo_image(seed: Any, width: int = 1024, height: int = 128, *, albedo: float = 0.5) -> np.ndarray:
    """(height, width, 3) float32 linear reflectance of the backdrop cloth for Mitsuba's
    ``cylinder`` (``u`` = azimuth / 2 pi along columns, ``v`` = height fraction along rows, row 0
    at the bottom): ``albedo (1 + 0.03 sum_i sin(2 pi f_i u + p_i) / sqrt(6)) (1 - 0.08 exp(-v /
    0.03))``, six folds of seeded integer frequencies ``f_i`` in [20, 80] and phases ``p_i``
    (periodic in u), and a faint dusty band at the floor."""
    rng = _rng(seed)
    for nm, val in (("width", width), ("height", height)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or not 2 <= val <= 8192:
            raise ValueError(f"{nm} must be an integer in [2, 8192] texels, got {val!r}")
    a0 = _finite(albedo, "albedo")
    if not 0 < a0 <= 1:
        raise ValueError(f"albedo must be in (0, 1], got {albedo!r}")
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    f = rng.integers(20, 81, 6)
    p = rng.uniform(0, 2 * math.pi, 6)
    folds = 1.0 + 0.03 * np.sin(2 * math.pi * f[:, None] * u[None] + p[:, None]).sum(0) / math.sqrt(6)
    img = a0 * folds[None, :] * (1.0 - 0.08 * np.exp(-v / 0.03))[:, None]
    img = np.clip(img, 0.0, 1.0).astype(np.float32)
    return np.repeat(img[..., None], 3, axis=-1)


def studio_backdrop_texture(seed: Any, width: int = 1024, height: int = 128, *, albedo: float = 0.5) -> dict:
    """:func:`backdrop_albedo_image` as a Mitsuba bitmap texture dict (raw, bilinear, repeat)."""
    mi = _mitsuba()
    img = backdrop_albedo_image(seed, width, height, albedo=albedo)
    return {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(img)), "raw": True,
            "filter_type": "bilinear", "wrap_mode": "repeat"}


__all__ = [
    "XYZ_TO_SRGB", "SRGB_LUMINANCE", "KELVIN_RANGE", "cie_cmf", "blackbody_xyz", "blackbody_rgb",
    "LightPanel", "studio_panels", "panel_irradiance_factors", "reference_light", "radiance_scale",
    "panel_radiances", "irradiance_rgb", "illuminant_rgb", "ambient_radiance", "lights_mesh_arrays", "lights_shape",
    "Solid", "camera_solids", "clutter_solids", "clutter_shapes", "solid_to_dict", "segments_hit_box",
    "view_segments", "floor_texel_centres", "floor_albedo_image", "studio_floor_texture",
    "backdrop_albedo_image", "studio_backdrop_texture",
]
