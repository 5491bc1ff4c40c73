"""The scan template (mhhi.synth.actors.scan): coverage of the performer, another topology,
determinism, noise, rig, texture transfer and a garment shell."""
import numpy as np
import pytest

from mhhi.actor import Actor
from mhhi.geometry import vertex_normals, winding_numbers
from mhhi.skeleton import DOF_NAMES, JOINTS, N_JOINTS
from mhhi.surface_distance import point_to_surface
from mhhi.synth.actors.body_mesh import mesh_gates
from mhhi.synth.actors.generator import generate_actor
from mhhi.synth.actors.scan import SHELL_HALF_THICKNESS, ScanConfig, ScanError, scan_actor, smooth_noise

MM = 1000.0


@pytest.fixture(scope="module")
def performer():
    return generate_actor("A", seed=0, target_faces=5000, texture_size=256)


@pytest.fixture(scope="module")
def scan(performer):
    return scan_actor(performer, seed=0)


def _stats(d):
    return np.percentile(d, 95) * MM, d.max() * MM, d.mean() * MM


def test_scan_covers_the_performer_with_another_closed_mesh(performer, scan):
    d = point_to_surface(performer.vertices, scan.vertices, scan.faces)
    p95, mx, _ = _stats(d)
    assert p95 < 6.0 and mx < 40.0, (p95, mx)
    # the only large misses are scanner holes on the mid-plane, crotch and cleavage: wedges narrower
    # than 2 GAP_RADIUS at their apex, filled by the membrane
    pelvis = performer.skeleton.rest_joints[JOINTS.index("pelvis")]
    far = performer.vertices[d > 8e-3]
    assert len(far) < 0.005 * performer.n_vertices and np.all(np.abs(far[:, 0] - pelvis[0]) < 0.04), far
    p95, mx, _ = _stats(point_to_surface(scan.vertices, performer.vertices, performer.faces))
    assert p95 < 6.0 and mx < 20.0, (p95, mx)
    assert scan.n_vertices != performer.n_vertices and len(scan.faces) != len(performer.faces)
    fail = mesh_gates(scan.vertices, scan.faces)
    fail.pop("face_count", None)
    assert fail == {}  # one closed, consistently wound, genus-0 manifold without slivers
    assert abs(len(scan.faces) - 9000) <= 100
    assert scan.name == performer.name and scan.skeleton is performer.skeleton and scan.skinning == "dqs"
    assert scan.meta["source"] == "mhhi.scan" and scan.meta["seed"] == 0
    assert scan.meta["performer_vertices"] == performer.n_vertices
    assert scan.meta["config"] == {"voxel": 0.006, "target_faces": 9000, "smooth_iterations": 5, "noise_mm": 2.0,
                                   "noise_length": 0.05, "hole_views": 16}
    # every joint lies inside the scan (the rig's bones are in the flesh)
    assert np.all(winding_numbers(scan.vertices, scan.faces, performer.skeleton.rest_joints) > 0.5)


def test_weights_are_valid_and_follow_the_performer_when_posed(performer, scan):
    w = scan.weights
    assert w.shape == (scan.n_vertices, N_JOINTS) and w.min() >= 0.0
    np.testing.assert_allclose(w.sum(1), 1.0, atol=1e-12)
    assert (w > 0).sum(1).max() <= 4
    assert len(np.unique(scan.vertex_parts)) == 15
    pose = performer.rest_pose().copy()
    pose[DOF_NAMES.index("elbow_l_flex")] = np.pi / 2
    pose[DOF_NAMES.index("elbow_r_flex")] = np.pi / 2
    pose[DOF_NAMES.index("knee_l_flex")] = np.pi / 3
    ps, pp = scan.skin(pose), performer.skin(pose)
    d = point_to_surface(ps, pp, performer.faces)
    p95, mx, _ = _stats(d)
    assert p95 < 6.0 and mx < 20.0, (p95, mx)
    # near the bent elbows in particular
    elbows = performer.joints(pose)[[JOINTS.index("elbow_l"), JOINTS.index("elbow_r")]]
    near = np.min(np.linalg.norm(ps[:, None] - elbows[None], axis=2), axis=1) < 0.1
    assert near.sum() > 50
    p95, mx, _ = _stats(d[near])
    assert p95 < 10.0 and mx < 15.0, (p95, mx)  # different weights bend the crease differently


def test_texture_is_transferred_from_the_performer(performer, scan):
    from mhhi.synth.actors.scan import _sample_bilinear

    assert scan.texture.shape == (256, 256, 3) and scan.texture.dtype == np.uint8
    assert scan.uv.shape == (len(scan.faces), 3, 2) and scan.uv.min() >= 0 and scan.uv.max() <= 1
    # colour at each scan face centre vs the colour of the performer at the nearest point
    import igl

    centre = scan.vertices[scan.faces].mean(1)
    mine = _sample_bilinear(scan.texture, scan.uv.mean(1))
    _, pf, cp = igl.point_mesh_squared_distance(centre, performer.vertices, performer.faces)
    tri = performer.vertices[performer.faces[pf]]
    # barycentric coordinates by area ratios (independent of the module's helper)
    area = lambda a, b, c: np.linalg.norm(np.cross(b - a, c - a), axis=1)  # noqa: E731
    bary = np.stack([area(cp, tri[:, 1], tri[:, 2]), area(tri[:, 0], cp, tri[:, 2]), area(tri[:, 0], tri[:, 1], cp)], 1)
    bary /= bary.sum(1, keepdims=True)
    theirs = _sample_bilinear(performer.texture, np.einsum("nk,nki->ni", bary, performer.uv[pf]))
    diff = np.abs(mine - theirs).max(1)
    assert np.median(diff) < 8.0 and np.mean(diff < 40) > 0.9, (np.median(diff), np.mean(diff < 40))


def test_save_and_load_keep_the_scan(scan, tmp_path):
    back = Actor.load(scan.save(tmp_path / "scan"))
    np.testing.assert_array_equal(back.vertices, scan.vertices)
    np.testing.assert_array_equal(back.faces, scan.faces)
    np.testing.assert_allclose(back.weights, scan.weights)
    np.testing.assert_array_equal(back.texture, scan.texture)
    assert back.meta == scan.meta


@pytest.mark.slow
def test_same_seed_same_scan_other_seed_other_noise(performer, scan):
    again = scan_actor(performer, seed=0)
    for key in ("vertices", "faces", "weights", "uv", "texture"):
        np.testing.assert_array_equal(getattr(again, key), getattr(scan, key), err_msg=key)
    np.testing.assert_array_equal(again.markers.vertex_ids, scan.markers.vertex_ids)
    other = scan_actor(performer, seed=1)
    # the seed drives the noise only: same mesh, vertices moved along the normals
    np.testing.assert_array_equal(other.faces, scan.faces)
    d = other.vertices - scan.vertices
    n = vertex_normals(scan.vertices, scan.faces)
    along = np.einsum("ij,ij->i", d, n)
    across = np.linalg.norm(d - along[:, None] * n, axis=1)
    # difference of two independent N(0, 2 mm) fields: standard deviation 2 sqrt(2) mm
    assert 1.8 < along.std() * MM < 4.2, along.std() * MM
    assert np.percentile(across, 95) < 0.25 * np.percentile(np.abs(along), 95)


def test_without_noise_and_smoothing_the_scan_is_closer(performer, scan):
    clean = scan_actor(performer, seed=0, config=ScanConfig(noise_mm=0.0, smooth_iterations=0))
    P = performer
    pairs = {"performer -> scan": (point_to_surface(P.vertices, clean.vertices, clean.faces),
                                   point_to_surface(P.vertices, scan.vertices, scan.faces)),
             "scan -> performer": (point_to_surface(clean.vertices, P.vertices, P.faces),
                                   point_to_surface(scan.vertices, P.vertices, P.faces))}
    for what, (d_clean, d_default) in pairs.items():
        assert d_clean.mean() < 0.5 * d_default.mean(), (what, d_clean.mean(), d_default.mean())
        assert np.percentile(d_clean, 95) < 2e-3, (what, np.percentile(d_clean, 95))


def _tube_performer(performer, gap=0.03, half_height=0.12, n_around=72, n_rings=13):
    """The performer plus an open cylinder round the hips, ``gap`` outside the widest hip point."""
    pel = performer.skeleton.rest_joints[JOINTS.index("pelvis")]
    V = performer.vertices
    band = np.abs(V[:, 2] - pel[2]) < half_height
    c = np.array([pel[0], 0.5 * (V[band, 1].min() + V[band, 1].max())])
    r = np.linalg.norm(V[band, :2] - c, axis=1).max() + gap
    th = 2 * np.pi * np.arange(n_around) / n_around
    zs = np.linspace(pel[2] - half_height, pel[2] + half_height, n_rings)
    P = np.array([[c[0] + r * np.cos(t), c[1] + r * np.sin(t), z] for z in zs for t in th])
    F = []
    for i in range(n_rings - 1):
        for j in range(n_around):
            a0, a1 = i * n_around + j, i * n_around + (j + 1) % n_around
            F += [[a0, a1, a1 + n_around], [a0, a1 + n_around, a0 + n_around]]
    n = performer.n_vertices
    w = np.vstack([performer.weights, np.tile(np.eye(N_JOINTS)[0], (len(P), 1))])
    tube = Actor("A", performer.skeleton, np.vstack([V, P]), np.vstack([performer.faces, np.array(F) + n]), w)
    return tube, P, c, r


def test_an_open_garment_shell_is_covered_from_outside(performer):
    dressed, P, c, r = _tube_performer(performer)
    scan = scan_actor(dressed, seed=0)
    assert scan.texture is None and scan.uv is not None  # the dressed performer has no texture
    fail = mesh_gates(scan.vertices, scan.faces)
    for gate in ("face_count", "euler"):
        fail.pop(gate, None)
    assert fail == {}
    # the tube lies inside the scan, whose surface runs just outside it (slab of half-thickness 1 voxel)
    assert np.all(winding_numbers(scan.vertices, scan.faces, P) > 0.5)
    d = point_to_surface(P, scan.vertices, scan.faces)
    t = SHELL_HALF_THICKNESS * 0.006
    assert np.percentile(d, 95) < t + 4e-3 and d.max() < t + 8e-3, (np.percentile(d, 95), d.max())
    out = P.copy()
    out[:, :2] = c + (P[:, :2] - c) * (r + t) / r  # the slab's outside
    d = point_to_surface(out, scan.vertices, scan.faces)
    assert np.percentile(d, 95) < 5e-3 and d.max() < 8e-3, (np.percentile(d, 95), d.max())
    # the space between tube and body is a hole the scanner filled
    assert scan.meta["hole_vertices"] > 100


def test_smooth_noise_has_the_stated_covariance():
    sigma, length = 2e-3, 0.05
    x = np.zeros((1, 3))
    y = np.array([[length, 0.0, 0.0]])
    draws = []
    for k in range(3000):
        rng = np.random.default_rng(np.random.SeedSequence([7, k]))
        draws.append(smooth_noise(np.vstack([x, y]), rng, sigma, length, n_features=64))
    draws = np.array(draws)
    assert abs(draws[:, 0].std() / sigma - 1.0) < 0.06
    # exp(-|x - y|^2 / (2 l^2)) at |x - y| = l
    assert abs(np.corrcoef(draws.T)[0, 1] - np.exp(-0.5)) < 0.05


def test_bad_input_is_refused(performer):
    for bad in (dict(voxel=0.0), dict(target_faces=10), dict(noise_mm=-1.0), dict(hole_views=2),
                dict(smooth_iterations=1.5)):
        with pytest.raises(ScanError, match=next(iter(bad))):
            ScanConfig(**bad)
    assert issubclass(ScanError, ValueError)
    with pytest.raises(ScanError, match="performer"):
        scan_actor("A", seed=0)
    with pytest.raises(ScanError, match="seed"):
        scan_actor(performer, seed=-1)
    with pytest.raises(ScanError, match="config"):
        scan_actor(performer, seed=0, config={"voxel": 0.006})


@pytest.mark.slow
def test_a_dressed_performer_scans_to_one_closed_manifold(performer):
    from mhhi.synth.garments import fit_garment
    from mhhi.synth.performer import assemble_performer

    rng = np.random.default_rng(np.random.SeedSequence(5))
    dressed = assemble_performer(performer, [fit_garment(g, performer, rng) for g in ("skirt", "loose_shirt")])
    scan = scan_actor(dressed, seed=3)
    fail = mesh_gates(scan.vertices, scan.faces)
    for gate in ("face_count", "euler"):
        fail.pop(gate, None)
    assert fail == {}
    garment = dressed.vertices[performer.n_vertices:]
    assert np.mean(winding_numbers(scan.vertices, scan.faces, garment) > 0.5) > 0.99
    assert scan.texture is not None and scan.texture.shape == (dressed.texture.shape[1],) * 2 + (3,)
    assert scan.meta["hole_vertices"] > 100  # under the skirt, between the garments and the body
