"""Tests for mhhi.camera: projection model, look_at, scaling, rigs and presets."""
from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mhhi.camera import PAPER_FPS, Camera, apply_distortion, remove_distortion
from mhhi.rig import RIG_PRESETS, Rig, rig_preset, small, studio, tiny

MODERATE_DIST = np.array([-0.25, 0.08, 0.0015, -0.001, -0.01])


def random_camera(rng: np.random.Generator, dist=None, name="cam") -> Camera:
    R = Rotation.random(random_state=rng).as_matrix()
    t = rng.uniform(-3, 3, size=3)
    fx = rng.uniform(300, 1500)
    fy = fx * rng.uniform(0.95, 1.05)
    w, h = 1296, 972
    K = np.array([[fx, 0, rng.uniform(0.4, 0.6) * w], [0, fy, rng.uniform(0.4, 0.6) * h], [0, 0, 1]])
    return Camera(name, K, np.zeros(5) if dist is None else dist, R, t, w, h)


def points_in_front(cam: Camera, rng: np.random.Generator, n: int, spread: float = 0.6) -> np.ndarray:
    """World points with camera z in [0.5, 10] and |x/z|, |y/z| <= spread."""
    z = rng.uniform(0.5, 10.0, size=n)
    xy = rng.uniform(-spread, spread, size=(n, 2)) * z[:, None]
    return cam.camera_to_world(np.column_stack([xy, z]))


def identity_camera(dist=None) -> Camera:
    K = np.array([[100.0, 0, 50], [0, 100.0, 40], [0, 0, 1]])
    return Camera("id", K, np.zeros(5) if dist is None else dist, np.eye(3), np.zeros(3), 100, 80)


# --------------------------------------------------------------------------- projection


@pytest.mark.parametrize("dist", [np.zeros(5), MODERATE_DIST], ids=["no-dist", "dist"])
def test_project_matches_opencv(dist):
    rng = np.random.default_rng(1234)
    for i in range(20):
        cam = random_camera(rng, dist)
        X = points_in_front(cam, rng, 500)
        assert np.all(cam.in_front(X))
        rvec = cv2.Rodrigues(cam.R)[0]
        ref, _ = cv2.projectPoints(X.reshape(-1, 1, 3), rvec, cam.t.reshape(3, 1), cam.K, cam.dist)
        ours = cam.project(X)
        np.testing.assert_allclose(ours, ref.reshape(-1, 2), rtol=0, atol=1e-6, err_msg=f"camera {i}")


def test_hand_computed_projection():
    cam = identity_camera()
    np.testing.assert_allclose(cam.project([0.1, 0.2, 1.0]), [60.0, 60.0], atol=1e-12)
    # depth does not matter along a ray
    np.testing.assert_allclose(cam.project([0.3, 0.6, 3.0]), [60.0, 60.0], atol=1e-12)
    # k1 = 0.1 only: r^2 = 0.05, factor 1.005 -> (0.1005, 0.201)
    cam_d = identity_camera([0.1, 0, 0, 0, 0])
    np.testing.assert_allclose(cam_d.project([0.1, 0.2, 1.0]), [60.05, 60.1], atol=1e-12)
    # p1 = 0.01 only: x_d = x + 2 p1 x y = 0.1004, y_d = y + p1 (r^2 + 2 y^2) = 0.20130
    cam_p = identity_camera([0, 0, 0.01, 0, 0])
    np.testing.assert_allclose(cam_p.project([0.1, 0.2, 1.0]), [60.04, 60.13], atol=1e-12)


def test_project_batch_shapes_and_errors():
    cam = identity_camera()
    X = np.random.default_rng(0).normal(size=(4, 5, 3)) + [0, 0, 5]
    p = cam.project(X)
    assert p.shape == (4, 5, 2)
    np.testing.assert_allclose(p[2, 3], cam.project(X[2, 3]))
    assert cam.depth(X).shape == (4, 5)
    assert cam.in_front(X).shape == (4, 5)
    with pytest.raises(ValueError, match=r"points must have shape \(\.\.\., 3\).*\(4, 2\)"):
        cam.project(np.zeros((4, 2)))


def test_center_projection_matrix_depth():
    rng = np.random.default_rng(7)
    cam = random_camera(rng)
    C = cam.center
    np.testing.assert_allclose(C, -cam.R.T @ cam.t, atol=1e-12)
    np.testing.assert_allclose(cam.world_to_camera(C), 0.0, atol=1e-12)
    X = points_in_front(cam, rng, 100)
    Xh = np.column_stack([X, np.ones(len(X))])
    ph = Xh @ cam.projection_matrix.T
    assert cam.projection_matrix.shape == (3, 4)
    np.testing.assert_allclose(ph[:, :2] / ph[:, 2:], cam.project(X), atol=1e-8)
    np.testing.assert_allclose(ph[:, 2], cam.depth(X), atol=1e-9)
    behind = 2 * C - X  # reflected through the centre
    assert not np.any(cam.in_front(behind))
    np.testing.assert_allclose(cam.camera_to_world(cam.world_to_camera(X)), X, atol=1e-12)


@pytest.mark.parametrize("dist", [np.zeros(5), MODERATE_DIST], ids=["no-dist", "dist"])
def test_unproject_and_rays_invert_project(dist):
    rng = np.random.default_rng(99)
    cam = random_camera(rng, dist)
    X = points_in_front(cam, rng, 300, spread=0.5).reshape(30, 10, 3)
    px = cam.project(X)
    np.testing.assert_allclose(cam.unproject(px, cam.depth(X)), X, atol=1e-9)
    rays = cam.pixel_rays(px)
    assert rays.shape == (30, 10, 3)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=-1), 1.0, atol=1e-12)
    v = X - cam.center
    np.testing.assert_allclose(rays, v / np.linalg.norm(v, axis=-1, keepdims=True), atol=1e-9)


def test_distortion_inverse():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-0.6, 0.6, size=(7, 11, 2))
    xd = apply_distortion(xy, MODERATE_DIST)
    assert not np.allclose(xd, xy)
    np.testing.assert_allclose(remove_distortion(xd, MODERATE_DIST), xy, atol=1e-12)


# --------------------------------------------------------------------------- look_at, scaled


def test_look_at_target_at_principal_point_and_eye_is_center():
    eye, target = np.array([3.0, -2.0, 2.5]), np.array([0.2, 0.1, 1.0])
    cam = Camera.look_at("a", eye, target, width=640, height=480, fov_x_deg=70)
    np.testing.assert_allclose(cam.center, eye, atol=1e-12)
    np.testing.assert_allclose(cam.project(target), [319.5, 239.5], atol=1e-9)
    np.testing.assert_allclose(cam.R @ cam.R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(cam.R) == pytest.approx(1.0)
    # world up is image up (smaller v); the optical axis points at the target
    assert cam.project(target + [0, 0, 0.1])[1] < 239.5
    np.testing.assert_allclose(cam.R[2], (target - eye) / np.linalg.norm(target - eye), atol=1e-12)
    # the horizontal field of view spans the image edges u = -0.5 and u = w - 0.5
    assert cam.fov_deg[0] == pytest.approx(70.0)
    axis_cam = np.array([math.tan(math.radians(35.0)), 0.0, 1.0])
    np.testing.assert_allclose(cam.project(cam.camera_to_world(axis_cam)), [639.5, 239.5], atol=1e-9)


def test_look_at_errors():
    with pytest.raises(ValueError, match="up .* parallel"):
        Camera.look_at("a", (0, 0, 5), (0, 0, 0), width=10, height=10, fov_x_deg=60)
    with pytest.raises(ValueError, match="exactly one of fov_x_deg and fx"):
        Camera.look_at("a", (1, 0, 0), (0, 0, 0), width=10, height=10)
    with pytest.raises(ValueError, match="target must differ from eye"):
        Camera.look_at("a", (1, 0, 0), (1, 0, 0), width=10, height=10, fx=10)


@pytest.mark.parametrize("s", [0.25, 2.0, 96 / 1296, 1.5])
def test_scaled_keeps_projections_consistent(s):
    rng = np.random.default_rng(5)
    cam = random_camera(rng, MODERATE_DIST)
    X = points_in_front(cam, rng, 200)
    cs = cam.scaled(s)
    assert (cs.width, cs.height) == (round(1296 * s), round(972 * s))
    np.testing.assert_allclose(cs.project(X), (cam.project(X) + 0.5) * s - 0.5, atol=1e-8)
    np.testing.assert_allclose(cs.center, cam.center)


def test_scaled_rejects_non_integer_size():
    cam = identity_camera()
    with pytest.raises(ValueError, match=r"'id'.*non-integer image size"):
        cam.scaled(0.333)
    with pytest.raises(ValueError, match="must be positive"):
        cam.scaled(-1)


# --------------------------------------------------------------------------- validation


def _good():
    return dict(name="c1", K=np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), dist=np.zeros(5),
                R=np.eye(3), t=np.zeros(3), width=640, height=480)


@pytest.mark.parametrize(
    "field, value, pattern",
    [
        ("R", np.diag([1.0, 1.0, 1.01]), r"'c1'.*R must be a rotation.*max\|R R\^T - I\|"),
        ("R", np.diag([1.0, 1.0, -1.0]), r"'c1'.*R must be a rotation.*det = -1"),
        ("R", np.eye(2), r"'c1'.*R must have shape \(3, 3\), got shape \(2, 2\)"),
        ("K", np.eye(2), r"'c1'.*K must have shape \(3, 3\), got shape \(2, 2\)"),
        ("K", np.array([[500.0, 0, 320], [1, 500, 240], [0, 0, 1]]), r"'c1'.*K must be upper-triangular"),
        ("K", np.array([[-500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), r"'c1'.*focal lengths must be positive.*fx=-500"),
        ("dist", np.zeros(4), r"'c1'.*dist must have 5 coefficients.*\(4,\)"),
        ("t", np.zeros(2), r"'c1'.*t must have 3 elements"),
        ("t", [0, np.nan, 0], r"'c1'.*t must be finite"),
        ("width", 0, r"'c1'.*width must be a positive integer, got 0"),
        ("height", 480.5, r"'c1'.*height must be a positive integer, got 480.5"),
        ("name", "", r"camera name must be a non-empty string"),
    ],
)
def test_camera_validation(field, value, pattern):
    kw = _good()
    kw[field] = value
    with pytest.raises(ValueError, match=pattern):
        Camera(**kw)


def test_camera_converts_inputs():
    kw = _good()
    kw.update(K=kw["K"].astype(int).tolist(), dist=[[0, 0, 0, 0, 0]], t=[[1], [2], [3]], width=np.int64(640))
    cam = Camera(**kw)
    assert cam.K.dtype == np.float64 and cam.dist.shape == (5,) and cam.t.shape == (3,)
    assert isinstance(cam.width, int) and cam.width == 640
    kw["K"] = np.asarray(kw["K"], dtype=float)
    cam2 = Camera(**kw)
    cam2.K[0, 0] = 1.0  # copies: the caller's array is untouched
    assert kw["K"][0, 0] == 500.0


def test_camera_dict_roundtrip_through_json():
    cam = random_camera(np.random.default_rng(11), MODERATE_DIST, name="x")
    d = json.loads(json.dumps(cam.to_dict()))
    assert Camera.from_dict(d) == cam
    del d["R"]
    with pytest.raises(ValueError, match=r"missing \['R'\]"):
        Camera.from_dict(d)


# --------------------------------------------------------------------------- Rig


def test_rig_indexing_and_validation():
    rng = np.random.default_rng(2)
    cams = [random_camera(rng, name=f"c{i}") for i in range(3)]
    rig = Rig(cams)
    assert len(rig) == 3 and rig.names == ["c0", "c1", "c2"]
    assert rig[1] is cams[1] and rig["c2"] is cams[2] and rig[np.int64(0)] is cams[0]
    assert [c.name for c in rig] == rig.names
    assert "c1" in rig and "zz" not in rig
    with pytest.raises(KeyError, match=r"'zz'.*valid names: \['c0', 'c1', 'c2'\]"):
        rig["zz"]
    with pytest.raises(ValueError, match=r"unique.*\['c1'\]"):
        Rig([cams[0], cams[1], cams[1]])
    with pytest.raises(ValueError, match="at least one"):
        Rig([])
    assert rig.subset(["c2", "c0"]).names == ["c2", "c0"]


def test_rig_project_scaled_dict():
    rig = tiny()
    X = np.random.default_rng(4).uniform(-0.5, 0.5, size=(6, 2, 3)) + [0, 0, 1]
    p = rig.project(X)
    assert p.shape == (4, 6, 2, 2)
    for i, cam in enumerate(rig):
        np.testing.assert_array_equal(p[i], cam.project(X))
    assert rig.visible(X).shape == (4, 6, 2) and rig.visible(X).all()
    rs = rig.scaled(2)
    np.testing.assert_allclose(rs.project(X), (p + 0.5) * 2 - 0.5, atol=1e-9)
    assert Rig.from_dict(json.loads(json.dumps(rig.to_dict()))) == rig


# --------------------------------------------------------------------------- presets


def box_corners(half_x, half_y, z0, z1):
    g = np.array(np.meshgrid([-half_x, half_x], [-half_y, half_y], [z0, z1], indexing="ij"))
    return g.reshape(3, -1).T


def test_studio_preset():
    rig = studio()
    assert PAPER_FPS == 44.0
    assert len(rig) == 12
    assert rig.names == [f"cam{i:02d}" for i in range(12)]
    assert len(set(rig.names)) == 12
    assert all((c.width, c.height) == (1296, 972) for c in rig)
    assert all(not np.any(c.dist) for c in rig)
    centers = np.array([c.center for c in rig])
    np.testing.assert_allclose(np.linalg.norm(centers[:, :2], axis=1), 4.5)
    np.testing.assert_allclose(centers[:, 2], [1.2, 2.4] * 6)
    # all aim at the volume centre at 1 m; the upper ones look down
    for c in rig:
        np.testing.assert_allclose(c.project([0, 0, 1.0]), [647.5, 485.5], atol=1e-9)
    assert all(c.R[2, 2] < -0.2 for c in list(rig)[1::2])
    # a 1.9 m tall box near the centre is entirely visible in every camera
    corners = box_corners(0.3, 0.3, 0.0, 1.9)
    assert rig.visible(corners).all()
    # a 1.9 m person (radius 0.3 m) anywhere within 1 m of the centre: cylinder of radius
    # 1.3 m, projected with a margin of 5 % of the image height
    th = np.linspace(0, 2 * np.pi, 181)
    z = np.linspace(0, 1.9, 20)
    cyl = np.stack(np.broadcast_arrays(1.3 * np.cos(th)[:, None], 1.3 * np.sin(th)[:, None], z), -1)
    assert rig.visible(cyl, margin=0.05 * 972).all()
    # the person is not tiny either: at the centre it spans > 40 % of the image height
    p = rig.project(np.array([[0, 0, 0.0], [0, 0, 1.9]]))
    assert np.all(np.abs(p[:, 0, 1] - p[:, 1, 1]) > 0.4 * 972)


def test_small_and_tiny_presets():
    s = small()
    assert len(s) == 12 and all((c.width, c.height) == (324, 243) for c in s)
    assert s.allclose(studio().scaled(0.25), atol=1e-9)
    t = tiny()
    assert len(t) == 4 and all((c.width, c.height) == (96, 72) for c in t)
    assert t.visible(box_corners(0.3, 0.3, 0.0, 1.9)).all()


def test_rig_preset_registry():
    assert set(RIG_PRESETS) >= {"studio", "small", "tiny"}
    r = rig_preset("studio", n_cameras=8, distortion=tuple(MODERATE_DIST))
    assert len(r) == 8 and r.names[-1] == "cam07"
    assert all(np.array_equal(c.dist, MODERATE_DIST) for c in r)
    assert rig_preset("tiny") == tiny()
    assert rig_preset("small", n_cameras=3, heights=[2.0]).names == ["cam00", "cam01", "cam02"]
    with pytest.raises(ValueError, match=r"unknown rig preset 'nope'.*\['small', 'studio', 'tiny'\]"):
        rig_preset("nope")
    with pytest.raises(ValueError, match=r"unknown overrides \['foo'\]"):
        rig_preset("studio", foo=1)
    with pytest.raises(ValueError, match="distortion must be 5 coefficients"):
        rig_preset("tiny", distortion=(0.1, 0.2))


@pytest.mark.parametrize("dist", [None, (-0.2, 0.05, 0.003, -0.002, 0.01)])
def test_projection_jacobian_matches_finite_differences(dist):
    """Camera.projection_jacobian against central differences of Camera.project, with and
    without lens distortion (all five coefficients) and with skew."""
    cam = Camera.look_at("c", (3.0, -2.0, 1.5), (0.0, 0.0, 1.0), width=324, height=243, fov_x_deg=60.0, dist=dist)
    K = cam.K.copy()
    K[0, 1] = 2.0
    cam = Camera("c", K, cam.dist, cam.R, cam.t, cam.width, cam.height)
    X = np.random.default_rng(0).uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 2.0], (50, 3))
    J = cam.projection_jacobian(X)
    assert J.shape == (50, 2, 3)
    h = 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        fd = (cam.project(X + e) - cam.project(X - e)) / (2 * h)
        np.testing.assert_allclose(J[:, :, i], fd, rtol=1e-5, atol=1e-3)
    # a displacement along the viewing ray does not move the pixel
    ray = X - cam.center
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J, ray), 0.0, atol=1e-8)
