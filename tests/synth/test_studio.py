"""Studio lights, clutter and floor (mhhi.synth.studio).

Colour: the Wyman-Sloan-Shirley CMF fit against CIE 1931 table values, the blackbody chromaticity
against the independent Planckian-locus cubic of Kim et al. 2002. Lights: panel geometry and
seeded temperatures; no panel point inside any camera image of the "studio" and "small" rigs;
the numeric irradiance against Lambert's exact polygon formula; Mitsuba's own irradiance meter
and radiance meter against the numbers (irradiance match with the old single light within 1 %,
each panel's texel colour); one emitter and bit-identical renders across two loads. Clutter:
no solid meets a camera-to-capture-volume segment (slab test checked against a convex
distance minimisation), the annulus, determinism. Floor: texture contents and its mapping
(Mitsuba albedo at texel centres).
"""
import math

import numpy as np
import pytest

from mhhi.calibration_compare import capture_volume_points
from mhhi.camera import Camera
from mhhi.rig import rig_preset
from mhhi.synth import studio as st

RIGS = ("studio", "small")


# --------------------------------------------------------------------------- colour


def test_cmf_fit_close_to_cie_1931_table():
    # CIE 1931 2-degree table (xbar, ybar, zbar)
    table = {450: (0.3362, 0.0380, 1.7721), 500: (0.0049, 0.3230, 0.2720),
             555: (0.5121, 1.0000, 0.0057), 600: (1.0622, 0.6310, 0.0008)}
    got = st.cie_cmf(list(table))
    assert np.abs(got - np.array(list(table.values()))).max() < 0.015


def _kim_xy(T):
    """Planckian locus, Kim et al. 2002 (US 7024034) cubic spline approximation."""
    if T <= 4000:
        x = -0.2661239e9 / T**3 - 0.2343589e6 / T**2 + 0.8776956e3 / T + 0.179910
    else:
        x = -3.0258469e9 / T**3 + 2.1070379e6 / T**2 + 0.2226347e3 / T + 0.240390
    if T <= 2222:
        y = -1.1063814 * x**3 - 1.34811020 * x**2 + 2.18555832 * x - 0.20219683
    elif T <= 4000:
        y = -0.9549476 * x**3 - 1.37418593 * x**2 + 2.09137015 * x - 0.16748867
    else:
        y = 3.0817580 * x**3 - 5.87338670 * x**2 + 3.75112997 * x - 0.37001483
    return np.array([x, y])


@pytest.mark.parametrize("T", [2000, 3200, 4000, 5600, 6500, 10000])
def test_blackbody_chromaticity_matches_kim(T):
    xyz = st.blackbody_xyz(T)
    assert xyz[1] == pytest.approx(1.0)
    assert np.abs(xyz[:2] / xyz.sum() - _kim_xy(T)).max() < 0.003
    # the same from the RGB (no clipping in this range): back through the inverse matrix
    rgb = st.blackbody_rgb(T)
    xyz2 = np.linalg.solve(st.XYZ_TO_SRGB, rgb)
    assert np.abs(xyz2[:2] / xyz2.sum() - _kim_xy(T)).max() < 0.003
    assert st.SRGB_LUMINANCE @ rgb == pytest.approx(1.0, abs=2e-3)


def test_blackbody_colours():
    r, g, b = st.blackbody_rgb(3200)
    assert r > g > b > 0  # warm
    r, g, b = st.blackbody_rgb(10000)
    assert b > g > r > 0  # cool
    w = st.blackbody_rgb(6500)
    assert w.max() / w.min() < 1.1  # near the D65 white of sRGB
    ratios = [st.blackbody_rgb(T)[2] / st.blackbody_rgb(T)[0] for T in range(2000, 15001, 500)]
    assert np.all(np.diff(ratios) > 0)
    # 1500 K lies outside the sRGB gamut (B < 0 before clipping): clipped at 0
    assert (st.XYZ_TO_SRGB @ st.blackbody_xyz(1500))[2] < 0
    assert st.blackbody_rgb(1500)[2] == 0.0 and np.all(st.blackbody_rgb(1500) >= 0)


@pytest.mark.parametrize("bad", [0, -5, float("nan"), 1e6, "hot", True])
def test_blackbody_bad_kelvin(bad):
    with pytest.raises(ValueError, match="kelvin"):
        st.blackbody_rgb(bad)


# --------------------------------------------------------------------------- panels


def test_studio_panels_geometry_and_seeded_temperatures():
    P = st.studio_panels(0)
    assert len(P) == 5
    top = P[0]
    np.testing.assert_allclose(top.centre, [0, 0, 4.0])
    np.testing.assert_allclose(top.normal, [0, 0, -1.0])
    assert top.size == (2.4, 2.4)
    for p in P[1:]:
        assert p.size == (1.2, 1.2)
        np.testing.assert_allclose(np.abs(p.centre), [1.8, 1.8, st.SOFTBOX_HEIGHT_M])
        aim = np.array([0, 0, 1.0]) - p.centre
        np.testing.assert_allclose(p.normal, aim / np.linalg.norm(aim), atol=1e-12)
        assert 30 < math.degrees(math.acos(-p.normal[2])) < 40  # ~35 degrees from the vertical
    for p in P:  # corners counter-clockwise around the normal
        c = p.corners()
        n = np.cross(c[1] - c[0], c[2] - c[0])
        np.testing.assert_allclose(n / np.linalg.norm(n), p.normal, atol=1e-12)
        np.testing.assert_allclose(c.mean(0), p.centre, atol=1e-12)
    t = lambda s, **k: [p.kelvin for p in st.studio_panels(s, **k)]  # noqa: E731
    assert t(7) == t(7) and t(7) != t(8)
    assert t(3, spread_kelvin=0.0) == [3200.0] * 5
    assert t(3, nominal_kelvin=5600.0, spread_kelvin=0.0) == [5600.0] * 5
    draws = np.array([t(s) for s in range(200)]).ravel() - 3200.0
    assert abs(draws.mean()) < 10 and 90 < draws.std() < 110


@pytest.mark.parametrize("rig_name", RIGS)
def test_panels_outside_every_camera_view(rig_name):
    rig = rig_preset(rig_name)
    for p in st.studio_panels(0):
        u, v = p.axes
        s = np.linspace(-0.5, 0.5, 11)
        grid = p.centre + (s[:, None, None] * p.size[0] * u + s[None, :, None] * p.size[1] * v).reshape(-1, 3)
        for pts in (np.vstack([p.corners(), p.centre]), grid):
            for cam in rig:
                front = cam.depth(pts) > 0
                uv = cam.project(pts[front])
                # outside the image even when it is grown by 2 % of its height on every side
                assert not cam.in_image(uv, margin=-0.02 * cam.height).any(), (cam.name, p.centre)


def _lambert_polygon(point, normal, corners):
    """Irradiance per unit radiance of a Lambertian polygon (Lambert's formula):
    E / L = 1/2 sum_i beta_i n . (r_i x r_i+1) / |r_i x r_i+1|, r_i = corner_i - point."""
    r = corners - point
    total = 0.0
    for i in range(len(r)):
        a, b = r[i], r[(i + 1) % len(r)]
        beta = math.acos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))
        g = np.cross(a, b)
        total += beta * (normal @ g) / np.linalg.norm(g)
    return abs(total) / 2


@pytest.mark.parametrize("point,normal", [((0, 0, 1), (0, 0, 1)), ((0.7, -0.4, 0.2), (0, 0, 1)),
                                          ((-0.5, 0.3, 1.6), (0.3, -0.2, 0.9))])
def test_irradiance_factors_match_lambert_formula(point, normal):
    point, normal = np.array(point, float), np.array(normal, float) / np.linalg.norm(normal)
    P = st.studio_panels(0) + [st.reference_light()]
    got = [st.panel_irradiance_factors([p], point, normal)[0] for p in P]
    want = [_lambert_polygon(point, normal, p.corners()) for p in P]
    np.testing.assert_allclose(got, want, rtol=1e-4)
    # a panel seen from behind gives nothing
    assert st.panel_irradiance_factors([P[0]], (0, 0, 5.0), (0, 0, -1.0))[0] == 0.0


def test_irradiance_matches_old_light_and_illuminant():
    P = st.studio_panels(0)
    L = st.panel_radiances(P, 4.4)
    np.testing.assert_allclose(L / L[:, 1:2], [p.rgb() / p.rgb()[1] for p in P])
    e_new = st.SRGB_LUMINANCE @ st.irradiance_rgb(P, L)
    e_old = 4.4 * _lambert_polygon(np.array([0, 0, 1.0]), np.array([0, 0, 1.0]), st.reference_light().corners())
    assert e_new == pytest.approx(e_old, rel=1e-3)
    # the overhead panel shadows part of each softbox from the centre
    g, g_free = st.panel_irradiance_factors(P), st.panel_irradiance_factors(P, occlusion=False)
    assert g[0] == g_free[0] and np.all(g[1:] < g_free[1:]) and np.all(g[1:] > 0.9 * g_free[1:])
    ill = st.illuminant_rgb(P)
    assert ill[1] == 1.0 and ill[0] > 1.5 and ill[2] < 0.5  # 3200 K: warm
    c = np.array([p.rgb() / p.rgb()[1] for p in P])
    assert np.all(ill >= c.min(0) - 1e-12) and np.all(ill <= c.max(0) + 1e-12)
    amb = st.ambient_radiance(P, 0.1)  # the ambient in the light's colour, luminance 0.1
    assert st.SRGB_LUMINANCE @ amb == pytest.approx(0.1) and np.allclose(amb / amb[1], ill)
    same = st.studio_panels(0, nominal_kelvin=5600.0, spread_kelvin=0.0)
    np.testing.assert_allclose(st.illuminant_rgb(same), st.blackbody_rgb(5600) / st.blackbody_rgb(5600)[1])


def test_lights_mesh_arrays():
    P = st.studio_panels(1)
    V, F, UV, img = st.lights_mesh_arrays(P)
    assert V.shape == (20, 3) and F.shape == (10, 3) and UV.shape == (20, 2) and img.shape == (1, 5, 3)
    for k, p in enumerate(P):
        for f in F[2 * k:2 * k + 2]:
            n = np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])
            np.testing.assert_allclose(n / np.linalg.norm(n), p.normal, atol=1e-12)
            assert set(f.tolist()) <= set(range(4 * k, 4 * k + 4))
        assert np.all(np.floor(UV[4 * k:4 * k + 4, 0] * 5) == k) and np.all((UV[4 * k:4 * k + 4, 1] > 0) & (UV[4 * k:4 * k + 4, 1] < 1))
        np.testing.assert_allclose(img[0, k], p.rgb())


@pytest.mark.parametrize("call,name", [
    (lambda: st.studio_panels(0, spread_kelvin=-1), "spread_kelvin"),
    (lambda: st.studio_panels(-1), "seed"),
    (lambda: st.studio_panels(0, nominal_kelvin=100), "nominal_kelvin"),
    (lambda: st.LightPanel((0, 0, 4), (0, 0, 0), (1, 1), 3200), "normal"),
    (lambda: st.LightPanel((0, 0, 4), (0, 0, -1), (1, -1), 3200), "size"),
    (lambda: st.radiance_scale(st.studio_panels(0), 0.0), "total_radiance"),
    (lambda: st.panel_irradiance_factors(st.studio_panels(0), samples=0), "samples"),
    (lambda: st.clutter_solids(rig_preset("tiny"), 0, n_props=-1), "n_props"),
    (lambda: st.clutter_solids(rig_preset("tiny"), 0, backdrop_radius=5.0), "backdrop_radius"),
    (lambda: st.floor_albedo_image(0, size=4), "size"),
    (lambda: st.floor_albedo_image(0, albedo=2.0), "albedo"),
])
def test_bad_parameters_name_themselves(call, name):
    with pytest.raises(ValueError, match=name):
        call()


# --------------------------------------------------------------------------- clutter


def _min_dist_segment_box(p0, p1, centre, axes, half, iters=80):
    """Independent check: min over t of the distance from p0 + t (p1 - p0) to the box, by
    golden-section search (the distance to a convex set is convex along a line)."""
    def dist(t):
        q = p0 + t[:, None] * (p1 - p0)
        a = (q - centre) @ axes
        return np.linalg.norm(np.maximum(np.abs(a) - half, 0.0), axis=1)

    lo, hi = np.zeros(len(p0)), np.ones(len(p0))
    gr = (math.sqrt(5) - 1) / 2
    for _ in range(iters):
        a, b = hi - gr * (hi - lo), lo + gr * (hi - lo)
        left = dist(a) < dist(b)
        hi, lo = np.where(left, b, hi), np.where(left, lo, a)
    return np.minimum.reduce([dist(lo), dist(np.zeros(len(p0))), dist(np.ones(len(p0)))])


def test_segments_hit_box_agrees_with_distance_minimisation():
    rng = np.random.default_rng(5)
    n_hit = 0
    for _ in range(20):
        c = rng.uniform(-1, 1, 3)
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        q *= np.sign(np.linalg.det(q))
        half = rng.uniform(0.05, 0.8, 3)
        p0, p1 = rng.uniform(-2, 2, (500, 3)), rng.uniform(-2, 2, (500, 3))
        p1[:50] = p0[:50] + rng.uniform(-0.01, 0.01, (50, 3))  # very short segments too
        got = st.segments_hit_box(p0, p1, c, q, half)
        d = _min_dist_segment_box(p0, p1, c, q, half)
        clear = (d < 1e-9) | (d > 1e-6)
        np.testing.assert_array_equal(got[clear], d[clear] < 1e-9)
        n_hit += got.sum()
    assert 500 < n_hit < 9500  # both outcomes well represented


@pytest.mark.parametrize("rig_name", RIGS)
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_clutter_never_blocks_the_capture_volume(rig_name, seed):
    rig = rig_preset(rig_name)
    p0, p1 = st.view_segments(rig)
    assert len(p0) == len(rig) * len(capture_volume_points())
    solids = st.clutter_solids(rig, seed)
    for s in solids:  # tripods and camera bodies of every camera included
        assert not st.segments_hit_box(p0, p1, s.centre, s.axes, s.half).any(), s.key
    ring = max(np.hypot(*c.center[:2]) for c in rig)
    props = [s for s in solids if s.key.startswith("clutter_")]
    assert {s.key.split("_")[1] for s in props} == {f"{k:02d}" for k in range(6)}
    assert {s.key.split("_")[2] for s in props} == set(st.PROP_KINDS)
    for s in props:  # on the floor of the annulus between the ring + 0.6 m and the backdrop - 0.5 m
        c = s.corners()
        r = np.hypot(c[:, 0], c[:, 1])
        assert r.min() >= ring + 0.6 - 1e-9 and r.max() <= 7.0 + 1e-9, s.key
        assert c[:, 2].min() >= -0.01  # on the floor (a tilted stand leg's box corners dip a few mm)
    tripods = [s for s in solids if s.key.startswith("tripod_")]
    assert len(tripods) == 3 * len(rig)
    for cam in rig:  # a camera's own tripod and body never enter its view
        for s in (x for x in tripods if x.key.startswith(f"tripod_{cam.name}_")):
            pts = s.corners()
            assert not cam.visible(pts).any(), s.key
        leg = next(x for x in tripods if x.key == f"tripod_{cam.name}_leg")
        assert leg.half[0] == 0.02 and leg.centre[2] - leg.half[2] == pytest.approx(0.0)
        assert leg.centre[2] + leg.half[2] == pytest.approx(cam.center[2] - 0.08)
        body = next(x for x in tripods if x.key == f"tripod_{cam.name}_body")
        np.testing.assert_allclose(np.sort(body.half * 2), [0.08, 0.08, 0.15])
        assert cam.depth(body.corners()).max() < 0 and cam.depth(body.centre) == pytest.approx(-0.08)


def test_clutter_is_seeded():
    rig = rig_preset("small")

    def flat(seed):
        return [(s.key, s.kind, s.centre.tolist(), s.axes.tolist(), s.half.tolist(), s.colour.tolist())
                for s in st.clutter_solids(rig, seed)]

    assert flat(4) == flat(4)
    assert flat(4) != flat(5)
    keys = [s.key for s in st.clutter_solids(rig, 0, n_props=10) if s.key.startswith("clutter_")]
    assert {k.split("_")[1] for k in keys} == {f"{k:02d}" for k in range(10)}
    assert not [s for s in st.clutter_solids(rig, 0, n_props=0) if s.key.startswith("clutter_")]


# --------------------------------------------------------------------------- floor


def test_floor_albedo_image():
    a = st.floor_albedo_image(0)
    assert a.shape == (1024, 1024, 3) and a.dtype == np.float32
    assert np.array_equal(a, st.floor_albedo_image(0)) and not np.array_equal(a, st.floor_albedo_image(1))
    assert np.array_equal(a[..., 0], a[..., 1]) and np.array_equal(a[..., 0], a[..., 2])
    g = a[..., 0]
    assert abs(np.median(g) - 0.5) < 0.01 and g.min() > 0.3 and g.max() < 0.56  # low contrast
    x = st.floor_texel_centres(1024)
    assert x[1] - x[0] == pytest.approx(20 / 1024)
    # the taped outline of the 3 m capture square is darker than the floor just inside it
    j_edge = int(np.argmin(np.abs(x - 1.5)))
    j_in = int(np.argmin(np.abs(x - 1.3)))
    rows = np.flatnonzero(np.abs(x) < 1.2)
    assert np.median(g[rows, j_edge]) < 0.85 * np.median(g[rows, j_in])
    assert np.median(g[j_edge, rows]) < 0.85 * np.median(g[j_in, rows])  # (rows are y)


# --------------------------------------------------------------------------- Mitsuba


@pytest.fixture(scope="module")
def mi():
    pytest.importorskip("mitsuba")
    return st._mitsuba()


def _film():
    return {"type": "hdrfilm", "width": 1, "height": 1, "rfilter": {"type": "box"}, "pixel_format": "rgb"}


def _old_light(mi):
    T = mi.ScalarTransform4f
    return {"type": "rectangle", "to_world": T().translate([0, 0, 4.0]) @ T().rotate([1, 0, 0], 180) @ T().scale([1.5, 1.5, 1]),
            "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [4.4] * 3}}}


def test_mitsuba_irradiance_and_panel_radiances(mi):
    P = st.studio_panels(0)
    L = st.panel_radiances(P, 4.4)

    def meter(light):
        patch = {"type": "disk", "to_world": mi.ScalarTransform4f().translate([0, 0, 1]).scale(0.001),
                 "sensor": {"type": "irradiancemeter", "film": _film()}}
        sc = mi.load_dict({"type": "scene", "integrator": {"type": "path", "max_depth": 1}, "patch": patch, "light": light})
        return np.array(mi.render(sc, sensor=sc.sensors()[0], spp=1 << 20, seed=1)).ravel()

    e_new, e_old = meter(st.lights_shape(P, 4.4)), meter(_old_light(mi))
    assert st.SRGB_LUMINANCE @ e_new == pytest.approx(st.SRGB_LUMINANCE @ e_old, rel=0.01)
    np.testing.assert_allclose(e_new, st.irradiance_rgb(P, L), rtol=0.01)  # occlusion included
    # each panel's texel: the radiance seen from the capture area is exactly its colour
    sc = mi.load_dict({"type": "scene", "integrator": {"type": "path", "max_depth": 1}, "light": st.lights_shape(P, 4.4)})
    assert len(sc.emitters()) == 1
    o = np.array([0.3, -0.2, 1.0])
    for k, p in enumerate(P):
        s = mi.load_dict({"type": "radiancemeter", "origin": o.tolist(), "direction": (p.centre - o).tolist(), "film": _film()})
        np.testing.assert_allclose(np.array(mi.render(sc, sensor=s, spp=4)).ravel(), L[k], rtol=1e-5)
    # one-sided: nothing from the back of the overhead panel
    s = mi.load_dict({"type": "radiancemeter", "origin": [0.1, 0.1, 4.5], "direction": [0, 0, -1], "film": _film()})
    assert np.array(mi.render(sc, sensor=s, spp=4)).max() == 0.0


def _studio_dict(mi, seed):
    T = mi.ScalarTransform4f
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": 3},
         "floor": {"type": "rectangle", "to_world": T().scale([10, 10, 1]),
                   "bsdf": {"type": "diffuse", "reflectance": st.studio_floor_texture(seed, 256)}},
         "ambient": {"type": "constant", "radiance": {"type": "rgb", "value": [0.1] * 3}},
         "light": st.lights_shape(st.studio_panels(seed), 4.4)}
    d.update(st.clutter_shapes(rig_preset("small"), seed))
    return d


def test_one_emitter_and_bit_identical_renders_across_loads(mi):
    from mhhi.synth.render import camera_to_sensor_dict

    cam = Camera.look_at("c", (5.0, 1.5, 2.0), (0.0, 0.0, 0.8), width=48, height=36, fov_x_deg=80)
    imgs = []
    for _ in range(2):  # two separate builds and loads
        scene = mi.load_dict(_studio_dict(mi, 2))
        assert len(scene.emitters()) == 2  # the panels' mesh and the constant ambient
        sensor = mi.load_dict(camera_to_sensor_dict(cam))
        imgs.append(np.array(mi.render(scene, sensor=sensor, spp=4, seed=9)))
    assert np.isfinite(imgs[0]).all() and imgs[0].mean() > 0.01
    assert np.array_equal(imgs[0], imgs[1])
    other = np.array(mi.render(scene, sensor=sensor, spp=4, seed=10))
    assert not np.array_equal(other, imgs[0])


def test_floor_texture_mapping_in_mitsuba(mi):
    size = 128
    img = st.floor_albedo_image(3, size)
    d = {"type": "scene", "floor": {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale([10, 10, 1]),
                                    "bsdf": {"type": "diffuse", "reflectance": st.studio_floor_texture(3, size)}}}
    sc = mi.load_dict(d)
    aov = mi.load_dict({"type": "aov", "aovs": "a:albedo"})
    x = st.floor_texel_centres(size)
    rng = np.random.default_rng(0)
    ij = list(zip(rng.integers(0, size, 5), rng.integers(0, size, 5)))
    ij.append(tuple(np.unravel_index(np.argmin(img[..., 0]), img.shape[:2])))  # the darkest texel
    for i, j in ij:
        s = mi.load_dict({"type": "radiancemeter", "origin": [x[j], x[i], 1.0], "direction": [0, 0, -1], "film": _film()})
        got = np.array(mi.render(sc, sensor=s, integrator=aov, spp=1)).ravel()[:3]
        np.testing.assert_allclose(got, img[i, j], rtol=1e-4)


def test_prop_rejection_is_what_keeps_views_clear(monkeypatch):
    # cameras inside the capture area (radius 0.3 m, 2.5 m up): here the annulus reaches into the
    # volume's view, so only the redraw keeps the props out of the segments
    from mhhi.rig import ring_rig

    rig = ring_rig(6, 96, 72, radius=0.3, heights=(2.5,))
    p0, p1 = st.view_segments(rig)
    hit_box = st.segments_hit_box

    def n_hits():
        return sum(bool(hit_box(p0, p1, s.centre, s.axes, s.half).any())
                   for seed in range(10) for s in st.clutter_solids(rig, seed, n_props=8) if s.key.startswith("clutter_"))

    assert n_hits() == 0
    monkeypatch.setattr(st, "segments_hit_box", lambda a, *_: np.zeros(len(a), bool))
    assert n_hits() > 0


def test_lights_shape_needs_one_colour_temperature():
    """The panels share the studio's measured temperature (one emitter of constant radiance);
    panels of different temperatures are refused rather than rendered with a textured emitter."""
    import dataclasses

    panels = st.studio_panels(3)
    assert len({p.kelvin for p in panels}) == 1
    mixed = [panels[0]] + [dataclasses.replace(p, kelvin=p.kelvin + 300.0) for p in panels[1:]]
    with pytest.raises(ValueError, match="one colour temperature"):
        st.lights_shape(mixed, 4.4)
