"""Body deformation beyond skinning: correctives and soft-tissue springs (synth/body_deformation.py)."""
import numpy as np
import pytest

from mhhi.geometry import face_normals, vertex_normals
from mhhi.skeleton import JOINTS, LOWER, UPPER, dof_index
from mhhi.synth.body_deformation import (
    BodyDeformationConfig,
    BodyDeformationError,
    corrective_offsets,
    damped_spring_response,
    deform_body,
    soft_tissue_offsets,
    soft_tissue_regions,
)

CFG = BodyDeformationConfig()


@pytest.fixture(scope="module")
def actor():
    from mhhi.synth.actors.generator import generate_actor

    return generate_actor("A", seed=0, target_faces=5000, texture_size=256)


def _held(actor, n=8, **angles_deg):
    p = actor.rest_pose()
    for name, deg in angles_deg.items():
        p[dof_index(name)] = np.deg2rad(deg)
    return np.repeat(p[None], n, 0)


def _norm_mm(x):
    return np.linalg.norm(x, axis=-1) * 1e3


def _step(s, omega, zeta):
    """Hand-derived unit-step response of x'' + 2 zeta omega x' + omega^2 x = 1 (x = x' = 0 at s = 0)."""
    s = np.maximum(s, 0.0)
    if zeta < 1:
        wd = omega * np.sqrt(1 - zeta ** 2)
        return (1 - np.exp(-zeta * omega * s) * (np.cos(wd * s) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * s))) / omega ** 2
    assert zeta == 1
    return (1 - np.exp(-omega * s) * (1 + omega * s)) / omega ** 2


def test_rest_pose_gives_the_skinned_body(actor):
    poses = _held(actor)
    assert np.array_equal(corrective_offsets(actor, poses, 0), np.zeros((len(poses), actor.n_vertices, 3)))
    assert np.array_equal(soft_tissue_offsets(actor, poses, 25.0, 0), np.zeros((len(poses), actor.n_vertices, 3)))
    np.testing.assert_allclose(deform_body(actor, poses, 25.0, 3), actor.skin(poses), atol=1e-12)


def test_static_bent_pose_has_no_soft_tissue_and_constant_correctives(actor):
    poses = _held(actor, 10, elbow_l_flex=110, knee_r_flex=90, shoulder_r_raise=-70, hip_l_flex=60)
    assert np.array_equal(soft_tissue_offsets(actor, poses, 30.0, 1), np.zeros((10, actor.n_vertices, 3)))
    d = corrective_offsets(actor, poses, 1)
    assert _norm_mm(d).max() > 5.0
    assert np.array_equal(d, np.repeat(d[:1], 10, 0))
    # deform_body = skin of (rest + corrective), nothing else, for a pose held still
    out = deform_body(actor, poses, 30.0, 1)
    d_child = corrective_offsets(actor, poses, np.random.SeedSequence(1).spawn(2)[0])  # deform_body's stream
    np.testing.assert_allclose(_norm_mm(out - actor.skin(poses)), _norm_mm(d_child), atol=1e-9)  # DQS: rigid per vertex


def test_correctives_crease_and_bulge_at_a_bent_elbow_and_knee(actor):
    n = vertex_normals(actor.vertices, actor.faces)
    rj = actor.skeleton.rest_joints
    for dof, joint, flexor_dir in (("elbow_l_flex", "elbow_l", (0, 1, 0)), ("knee_r_flex", "knee_r", (0, -1, 0))):
        d = corrective_offsets(actor, _held(actor, 1, **{dof: 120}), 5)[0]
        along = np.einsum("vi,vi->v", d, n) * 1e3  # signed, mm along the rest normal
        np.testing.assert_allclose(np.abs(along), _norm_mm(d), atol=1e-9)  # offsets lie on the normals
        assert 8.0 < -along.min() <= CFG.corrective_mm + 1e-9  # inward crease of nearly the full amplitude
        assert 3.0 < along.max() <= CFG.corrective_mm + 1e-9  # outward bulge
        J = rj[JOINTS.index(joint)]
        for v in (np.argmin(along), np.argmax(along)):
            rel = actor.vertices[v] - J
            assert np.linalg.norm(rel) < 0.12  # near the joint
            assert rel @ np.asarray(flexor_dir) > 0.0  # on the flexor side (front of elbow, back of knee)
        dist = np.linalg.norm(actor.vertices - J, axis=1)
        assert np.all(dist[_norm_mm(d) > 1.0] < 0.25) and np.all(dist[_norm_mm(d) > 0] < 0.45)  # local
        # the ramp: 0 at rest, grows with flexion, saturates from 120 degrees
        peaks = [_norm_mm(corrective_offsets(actor, _held(actor, 1, **{dof: a}), 5)).max() for a in (0, 40, 80, 120, 150)]
        assert peaks[0] == 0.0 and peaks[1] < peaks[2] < peaks[3] and peaks[3] == pytest.approx(peaks[4], rel=1e-12)


def test_correctives_bounded_for_random_poses(actor):
    rng = np.random.default_rng(np.random.SeedSequence(11))
    lo, hi = np.where(np.isfinite(LOWER), LOWER, -np.pi), np.where(np.isfinite(UPPER), UPPER, np.pi)
    poses = lo + (hi - lo) * rng.random((40, len(LOWER)))
    poses[:, :3] = actor.rest_pose()[:3]
    cfg = BodyDeformationConfig(corrective_mm=7.0)
    m = _norm_mm(corrective_offsets(actor, poses, 2, cfg))
    assert m.max() <= 7.0 + 1e-9 and m.max() > 3.0


def test_spring_matches_the_analytic_step_response():
    fps, T, k0 = 50.0, 200, 7
    omega = 2 * np.pi * np.array([3.0, 2.5, 1.5])
    zeta = np.array([0.25, 0.0, 1.0])
    a = np.zeros((T, 3, 3))
    a[k0:, :, 0] = 1.5  # a step of the anchor's acceleration along x at frame k0
    a[k0:, :, 2] = -0.5
    x = damped_spring_response(a, fps, omega, zeta, gain=2.0)
    t = np.arange(T) / fps
    for r in range(3):
        s = _step(t - k0 / fps, omega[r], zeta[r])
        np.testing.assert_allclose(x[:, r, 0], -2.0 * 1.5 * s, rtol=0, atol=1e-12)
        np.testing.assert_allclose(x[:, r, 2], -2.0 * -0.5 * s, rtol=0, atol=1e-12)
        assert np.all(x[:, r, 1] == 0)
    # hand value: undamped 2.5 Hz spring, half a period (10 frames) after the step: x = -g a (1 - cos pi) / omega^2
    assert x[k0 + 10, 1, 0] == pytest.approx(-2.0 * 1.5 * 2.0 / (5 * np.pi) ** 2, abs=1e-12)


def test_soft_tissue_follows_the_spring_for_a_translating_body(actor):
    """The whole body starts to accelerate along +x at frame k0: every anchor has the same
    finite-difference acceleration (a0 / 2 at k0, a0 after), each region responds as its spring."""
    fps, T, k0, a0 = 25.0, 40, 5, 2.0
    poses = _held(actor, T)
    k = np.arange(T)
    poses[:, 0] += np.where(k >= k0, 0.5 * a0 * ((k - k0) / fps) ** 2, 0.0)
    cfg = BodyDeformationConfig(gain=1.3)
    reg = soft_tissue_regions(actor, 9, cfg)
    t = k / fps
    x = np.stack([-1.3 * a0 * 0.5 * (_step(t - k0 / fps, w, z) + _step(t - (k0 + 1) / fps, w, z))
                  for w, z in zip(reg.omega, reg.zeta)], 1)  # (T, R) along x
    L = cfg.soft_tissue_mm * 1e-3
    expect = np.einsum("rv,tr->tv", reg.weights, L * np.tanh(x / L))  # clamp of a signed 1-D offset
    got = soft_tissue_offsets(actor, poses, fps, 9, cfg)
    np.testing.assert_allclose(got[..., 0], expect, rtol=0, atol=1e-12)
    assert np.all(got[..., 1:] == 0) and np.all(got[: k0 + 1] == 0)
    assert _norm_mm(got).max() > 1.0


def test_soft_tissue_decays_after_motion_stops_and_stays_bounded(actor):
    fps = 25.0
    t = np.arange(150) / fps
    poses = _held(actor, len(t))
    moving = t < 1.5
    poses[:, 0] += np.where(moving, 0.08 * np.sin(2 * np.pi * 2.0 * t), 0.0)  # shake for 1.5 s (3 cycles), then hold
    poses[:, dof_index("pelvis_yaw")] = np.where(moving, 0.3 * np.sin(2 * np.pi * 1.0 * t), 0.0)
    cfg = BodyDeformationConfig(soft_tissue_mm=6.0, frequency_hz=(2.0, 2.5), damping_ratio=(0.15, 0.2))
    m = _norm_mm(soft_tissue_offsets(actor, poses, fps, 4, cfg))
    assert m.max() <= 6.0 + 1e-9 and m.max() > 3.0  # the clamp is active, and bounds it
    # free decay envelope exp(-zeta omega t) with zeta omega >= 0.15 * 2 pi * 2 = 1.88/s: >4 s -> < 1e-3
    assert m[-1].max() < 1e-2 * m.max()


def test_deterministic_and_seed_dependent(actor):
    poses = _held(actor, 12, elbow_r_flex=70)
    poses[:, 2] += 0.05 * np.sin(np.arange(12) / 2.0)
    a = deform_body(actor, poses, 25.0, 17)
    assert a.tobytes() == deform_body(actor, poses, 25.0, 17).tobytes()
    assert not np.array_equal(a, deform_body(actor, poses, 25.0, 18))
    r1, r2 = soft_tissue_regions(actor, 1), soft_tissue_regions(actor, 2)
    for f in ("omega", "zeta", "extent", "anchors"):
        assert not np.allclose(getattr(r1, f), getattr(r2, f)), f
    assert np.all((r1.omega >= 2 * np.pi * 2.0) & (r1.omega <= 2 * np.pi * 4.0))
    assert np.all((r1.zeta >= 0.15) & (r1.zeta <= 0.35))
    assert r1.weights.min() >= 0 and r1.weights.sum(0).max() <= 1 + 1e-12
    assert not np.array_equal(corrective_offsets(actor, poses, 1), corrective_offsets(actor, poses, 2))


def test_bad_input_names_the_parameter(actor):
    poses = _held(actor, 3)
    with pytest.raises(BodyDeformationError, match="poses"):
        deform_body(actor, poses[:, :30], 25.0, 0)
    with pytest.raises(BodyDeformationError, match="fps"):
        deform_body(actor, poses, 0.0, 0)
    with pytest.raises(BodyDeformationError, match="seed"):
        deform_body(actor, poses, 25.0, -1)
    with pytest.raises(BodyDeformationError, match="frequency_hz"):
        BodyDeformationConfig(frequency_hz=(4.0, 2.0))
    with pytest.raises(BodyDeformationError, match="soft_tissue_mm"):
        BodyDeformationConfig(soft_tissue_mm=-1.0)
    bad = poses.copy()
    bad[2, 5] = np.nan
    with pytest.raises(BodyDeformationError, match="frame 2"):
        soft_tissue_offsets(actor, bad, 25.0, 0)
    assert issubclass(BodyDeformationError, ValueError)


@pytest.mark.slow
def test_dance_clip_differs_measurably_and_stays_bounded(actor):
    from mhhi.synth.actors.generator import generate_actor
    from mhhi.synth.interactions import generate_interaction

    other = generate_actor("B", seed=1, target_faces=5000, texture_size=256)
    poses = generate_interaction("dance", [actor, other], 50, 25.0, 0).poses[:, 0]
    out = deform_body(actor, poses, 25.0, 0)
    skinned = actor.skin(poses)
    diff = _norm_mm(out - skinned)
    mean, p90 = diff.mean(), np.percentile(diff, 90)
    print(f"dance 50 frames @ 25 fps, actor A: |deformed - skinned| mean {mean:.2f} mm, p90 {p90:.2f} mm, max {diff.max():.2f} mm")
    assert mean > 0.5 and p90 > 1.0
    assert diff.max() <= CFG.corrective_mm + CFG.soft_tissue_mm + 1e-6
    assert _norm_mm(corrective_offsets(actor, poses, 0)).max() <= CFG.corrective_mm + 1e-9
    assert _norm_mm(soft_tissue_offsets(actor, poses, 25.0, 0)).max() <= CFG.soft_tissue_mm + 1e-9
    # no local fold-over: faces keep their orientation relative to the skinned body, except a few
    # where skinning itself has already collapsed the surface (e.g. above a raised shoulder)
    fn_skin = face_normals(skinned, actor.faces, normalize=False)
    cos = np.einsum("tfi,tfi->tf", face_normals(out, actor.faces), fn_skin / np.linalg.norm(fn_skin, axis=-1, keepdims=True))
    area_ratio = np.linalg.norm(fn_skin, axis=-1) / np.linalg.norm(face_normals(actor.vertices, actor.faces, normalize=False), axis=-1)
    assert cos[area_ratio > 0.5].min() > 0.5
    assert np.mean(cos < 0.5) < 1e-4
