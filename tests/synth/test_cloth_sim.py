"""MuJoCo cloth simulation: penetration against the real meshes, motion, determinism, failure."""
import igl
import numpy as np
import pytest

from mhhi.kinematics import forward_kinematics
from mhhi.synth.actors.generator import generate_actor
from mhhi.synth.cloth_sim import ClothConfig, fit_capsules, push_out, simulate_garments
from mhhi.synth.garments import GarmentError, fit_garment
from mhhi.synth.interactions import generate_interaction

FPS = 25.0


def _rng(seed):
    return np.random.default_rng(np.random.SeedSequence(seed))


@pytest.fixture(scope="module")
def actors():
    return [generate_actor("A", seed=0, target_faces=5000, texture_size=256),
            generate_actor("B", seed=1, target_faces=5000, texture_size=256)]


@pytest.fixture(scope="module")
def hug(actors):
    a, b = actors
    clip = generate_interaction("hug", [a, b], 12, FPS, 0)
    gs = [[fit_garment("skirt", a, _rng(1)), fit_garment("loose_shirt", a, _rng(2))],
          [fit_garment("loose_trousers", b, _rng(3)), fit_garment("loose_shirt", b, _rng(4))]]
    bv = [a.skin(clip.poses[:, 0]), b.skin(clip.poses[:, 1])]
    stats = {}
    out = simulate_garments([a, b], gs, bv, clip.poses, FPS, stats=stats)
    return clip.poses, gs, bv, out, stats


def test_push_out_hand_computed():
    """A unit-cube-like closed mesh (octahedron |x|+|y|+|z| <= 1): a point at the centre-ish goes
    to the nearest face plus the margin, an outside point far away stays."""
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    p = np.array([[0.2, 0.2, 0.2], [3.0, 3.0, 3.0]])
    q, moved = push_out(p, V, F, 0.01)
    assert moved.tolist() == [True, False]
    n = np.ones(3) / np.sqrt(3)
    assert np.allclose(q[0] @ n, 1 / np.sqrt(3) + 0.01)         # on the face plane + margin
    assert np.allclose(q[1], p[1])


def test_capsules_inside_rest_body(actors):
    a = actors[0]
    for b, p0, p1, r in fit_capsules(a):
        assert 0 < r < 0.25
        w = igl.winding_number(a.vertices, a.faces, np.stack([p0, 0.5 * (p0 + p1), p1]))
        assert np.all(w > 0.5), b                        # the capsule axis lies inside the body


@pytest.mark.slow
def test_hug_shapes_and_no_penetration(hug, actors):
    poses, gs, bv, out, stats = hug
    T = len(poses)
    for k in range(2):
        for g, x in zip(gs[k], out[k]):
            assert x.shape == (T, len(g.vertices), 3) and x.dtype == np.float64 and np.isfinite(x).all()
    # independent measure: exact winding number and signed distance on the real posed meshes
    for t in range(T):
        pts = np.concatenate([x[t] for k in range(2) for x in out[k]])
        for j in range(2):
            inside = igl.winding_number(bv[j][t], actors[j].faces, pts) > 0.5
            if inside.any():
                d, _, _, _ = igl.signed_distance(pts[inside], bv[j][t], actors[j].faces)
                assert np.abs(d).max() < 0.005, (t, j)
    assert stats["penetration_mm"].shape == (T, 2) and stats["penetration_mm"].max() < 5.0


@pytest.mark.slow
def test_pinned_follow_bone_and_skirt_hem_moves(hug, actors):
    poses, gs, bv, out, stats = hug
    a = actors[0]
    skirt, x = gs[0][0], out[0][0]
    R, t = forward_kinematics(a.skeleton, poses[:, 0]).skinning_transforms(a.skeleton)
    pin = skirt.pin_bone >= 0
    rigid = np.einsum("tij,vj->tvi", R[:, 0], skirt.vertices[pin]) + t[:, None, 0]
    # pinned vertices ride the pelvis (up to the real-mesh push-out, < 2 cm)
    assert np.abs(x[:, pin] - rigid).max() < 0.02
    local = np.einsum("tji,tvj->tvi", R[:, 0], x - t[:, None, 0])   # in the pelvis frame
    hem = skirt.vertices[:, 2] < skirt.vertices[:, 2].min() + 0.03
    assert np.linalg.norm(local[-1, hem] - local[0, hem], axis=1).max() > 0.01


@pytest.mark.slow
def test_deterministic(actors):
    a = actors[0]
    clip = generate_interaction("dance", actors, 4, FPS, 2)
    g = fit_garment("skirt", a, _rng(9))
    bv = [a.skin(clip.poses[:, 0])]
    cfg = ClothConfig(settle_seconds=0.2)
    r1 = simulate_garments([a], [[g]], bv, clip.poses[:, :1], FPS, cfg)[0][0]
    r2 = simulate_garments([a], [[g]], bv, clip.poses[:, :1], FPS, cfg)[0][0]
    assert r1.tobytes() == r2.tobytes()


def test_exploding_timestep_names_garment_and_frame(actors):
    a = actors[0]
    clip = generate_interaction("dance", actors, 3, FPS, 0)
    g = fit_garment("skirt", a, _rng(0))
    with pytest.raises(GarmentError, match=r"'skirt'.*actor A.*frame \d"):
        simulate_garments([a], [[g]], [a.skin(clip.poses[:, 0])], clip.poses[:, :1], FPS, ClothConfig(timestep=0.5))


def test_bad_shapes(actors):
    a = actors[0]
    g = fit_garment("skirt", a, _rng(0))
    poses = np.repeat(a.rest_pose()[None, None], 3, 0)
    with pytest.raises(ValueError, match="body_vertices"):
        simulate_garments([a], [[g]], [np.zeros((2, a.n_vertices, 3))], poses, FPS)
