"""Procedural body meshes (mhhi.synth.actors.sdf, .body_sdf, .remesh, .body_mesh) and bone-heat
weights (mhhi.synth.actors.bone_heat).

Each mesh is built once per module (a default male and a random female with another seed);
checks cover topology, stature, joints inside, seed variation, weights and a DQS elbow.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from mhhi.geometry import winding_numbers
from mhhi.kinematics import forward_kinematics
from mhhi.skeleton import DOFS, JOINT_PART, JOINTS, N_JOINTS, N_PARTS, PARTS, dof_index
from mhhi.skinning import skin_vertices
from mhhi.synth.actors.body_mesh import BodyMeshError, build_body, build_body_mesh, mesh_gates, signed_volume
from mhhi.synth.actors.body_sdf import body_sdf
from mhhi.synth.actors.bone_heat import bone_segments, skinning_weights
from mhhi.synth.actors.proportions import ShapeParams, skeleton_from_shape
from mhhi.synth.actors.remesh import MIN_ANGLE, face_angles

J = {n: i for i, n in enumerate(JOINTS)}


def _build(shape, seed):
    sk = skeleton_from_shape(shape)
    body = build_body(sk, shape, np.random.default_rng(seed))
    return {"shape": shape, "skeleton": sk, "v": body.vertices, "f": body.faces, "info": body.info,
            "w": body.weights, "parts": body.parts}


@pytest.fixture(scope="module")
def male():
    return _build(ShapeParams(), 0)


@pytest.fixture(scope="module")
def female():
    shape = ShapeParams.random(np.random.default_rng(7), femininity=1.0)
    return _build(shape, 7)


@pytest.fixture(scope="module", params=["male", "female"])
def body(request, male, female):
    return {"male": male, "female": female}[request.param]


def _edges(f):
    return np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)


# ----------------------------------------------------------------------------- topology


def test_mesh_is_closed_genus_zero_single_component(body):
    v, f = body["v"], body["f"]
    assert v.dtype == np.float64 and f.dtype == np.int64 and v.shape[1] == 3 and f.shape[1] == 3
    assert mesh_gates(v, f, body["skeleton"]) == {}
    e = _edges(f)
    # every undirected edge in exactly two faces, every directed edge once (consistent winding)
    d = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    assert len(d) == 2 * len(e)
    assert len(np.unique(d, axis=0)) == len(d)
    assert len(v) - len(e) + len(f) == 2
    n, _ = connected_components(sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(v),) * 2),
                                directed=False)
    assert n == 1
    assert signed_volume(v, f) > 0.03  # m^3; a person is about 0.06-0.1
    assert 5000 <= len(f) <= 20000


def test_no_degenerate_faces(body):
    v, f = body["v"], body["f"]
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    assert area.min() > 1e-12
    assert face_angles(v, f).min() >= MIN_ANGLE


def test_stature_and_floor(body):
    v, sk = body["v"], body["skeleton"]
    assert abs(v[:, 2].max() - sk.stature()) <= 0.01 * sk.stature()
    assert abs(v[:, 2].min()) <= 0.002
    assert abs(sk.stature() - body["shape"].height) < 1e-9


def test_joints_inside(body):
    w = winding_numbers(body["v"], body["f"], body["skeleton"].rest_joints)
    assert np.all(w > 0.99), dict(zip(JOINTS, np.round(w, 3)))
    # and the bone segments' midpoints too
    _, a, b = bone_segments(body["skeleton"])
    assert np.all(winding_numbers(body["v"], body["f"], 0.5 * (a + b)) > 0.99)


def test_vertices_lie_on_the_signed_distance_surface(body):
    d = body["info"].sdf.evaluate(body["v"])
    assert np.abs(d).max() < 0.002  # metres; decimation moves vertices off by about 0.1 mm


def test_build_body_mesh_alone_matches_build_body(male):
    v, f = build_body_mesh(male["skeleton"], male["shape"], np.random.default_rng(0))
    assert np.array_equal(v, male["v"]) and np.array_equal(f, male["f"])
    assert np.array_equal(male["parts"], np.asarray(JOINT_PART)[male["w"].argmax(1)])


def test_winding_numbers_outside_is_zero(male):
    pts = np.array([[0.0, 0.5, 1.0], [0.0, 0.0, 2.5], [0.5, 0.0, 0.5]])
    assert np.allclose(winding_numbers(male["v"], male["f"], pts), 0.0, atol=1e-6)


def test_seeds_and_shapes_give_different_bodies(male):
    sk = male["skeleton"]
    v2, f2 = build_body_mesh(sk, male["shape"], np.random.default_rng(1))
    vol1, vol2 = signed_volume(male["v"], male["f"]), signed_volume(v2, f2)
    hausdorff = max(cKDTree(v2).query(male["v"])[0].max(), cKDTree(male["v"]).query(v2)[0].max())
    assert abs(vol1 - vol2) / vol1 > 0.005 or hausdorff > 0.008, (vol1, vol2, hausdorff)
    # same seed, same body: deterministic
    sdf_a = body_sdf(sk, male["shape"], np.random.default_rng(0))
    sdf_b = body_sdf(sk, male["shape"], np.random.default_rng(0))
    assert np.array_equal(sdf_a.params, sdf_b.params)


def test_female_differs_from_male(male, female):
    assert signed_volume(male["v"], male["f"]) != pytest.approx(signed_volume(female["v"], female["f"]), rel=0.02)


def test_sdf_sign_at_known_points(male):
    sdf = male["info"].sdf
    sk = male["skeleton"]
    inside = sdf.evaluate(sk.rest_joints)
    assert np.all(inside < 0)
    outside = sdf.evaluate(np.array([[0.0, 0.6, 1.0], [0.0, 0.0, sk.stature() + 0.05], [0.0, 0.0, -0.01]]))
    assert np.all(outside > 0)
    tags = sdf.nearest_tags(male["v"])
    assert tags.min() >= 0 and tags.max() < N_JOINTS


def test_bad_arguments_raise_clear_errors(male):
    with pytest.raises(ValueError, match="target_faces"):
        build_body_mesh(male["skeleton"], male["shape"], np.random.default_rng(0), target_faces=100)
    with pytest.raises(TypeError, match="rng"):
        body_sdf(male["skeleton"], male["shape"], 0)
    with pytest.raises(ValueError, match="bone_hint"):
        skinning_weights(male["v"], male["f"], male["skeleton"], bone_hint=np.zeros(3, dtype=int))
    assert issubclass(BodyMeshError, RuntimeError)


# ----------------------------------------------------------------------------- weights


def test_weights_are_a_partition_of_unity(body):
    w = body["w"]
    assert w.shape == (len(body["v"]), N_JOINTS)
    assert np.all(w >= 0)
    assert np.allclose(w.sum(1), 1.0)
    assert (w > 0).sum(1).max() <= 4


def test_default_mode_weights_also_valid(male):
    w = skinning_weights(male["v"], male["f"], male["skeleton"], max_influences=3)
    assert np.all(w >= 0) and np.allclose(w.sum(1), 1.0) and (w > 0).sum(1).max() <= 3
    _check_parts_connected(male["v"], male["f"], w)


def _check_parts_connected(v, f, w):
    part = np.asarray(JOINT_PART)[w.argmax(1)]
    e = _edges(f)
    for p in range(N_PARTS):
        idx = np.flatnonzero(part == p)
        assert len(idx) > 20, f"part {PARTS[p]} has only {len(idx)} vertices"
        m = (part[e[:, 0]] == p) & (part[e[:, 1]] == p)
        g = sp.coo_matrix((np.ones(m.sum()), (e[m, 0], e[m, 1])), shape=(len(v),) * 2)
        _, lab = connected_components(g, directed=False)
        frac = np.bincount(lab[idx]).max() / len(idx)
        assert frac >= 0.95, f"part {PARTS[p]}: largest connected piece holds {frac:.1%} of its vertices"


def test_parts_are_connected_regions(body):
    _check_parts_connected(body["v"], body["f"], body["w"])


def test_limb_vertices_belong_to_limb_parts(body):
    v, w, sk = body["v"], body["w"], body["skeleton"]
    part = np.asarray(JOINT_PART)[w.argmax(1)]
    R = sk.rest_joints
    tree = cKDTree(v)
    bones = {
        "shoulder_l": R[J["elbow_l"]], "elbow_l": R[J["wrist_l"]], "wrist_l": sk.end_sites["fingertip_l"],
        "shoulder_r": R[J["elbow_r"]], "elbow_r": R[J["wrist_r"]], "wrist_r": sk.end_sites["fingertip_r"],
        "hip_l": R[J["knee_l"]], "knee_l": R[J["ankle_l"]], "ankle_l": sk.end_sites["toe_l"],
        "hip_r": R[J["knee_r"]], "knee_r": R[J["ankle_r"]], "ankle_r": sk.end_sites["toe_r"],
    }
    for bone, end in bones.items():
        mid = 0.5 * (R[J[bone]] + end)
        _, i = tree.query(mid)
        assert part[i] == JOINT_PART[J[bone]], f"vertex nearest the middle of bone {bone} is {PARTS[part[i]]}"
    arm_parts = {PARTS.index(p) for p in ("upper_arm_l", "forearm_l", "hand_l", "upper_arm_r", "forearm_r", "hand_r")}
    far_out = np.abs(v[:, 0]) > abs(R[J["shoulder_l"], 0]) + 0.09
    assert set(np.unique(part[far_out])) <= arm_parts
    leg_parts = {PARTS.index(p) for p in ("thigh_l", "shin_l", "foot_l", "thigh_r", "shin_r", "foot_r")}
    low = v[:, 2] < R[J["hip_l"], 2] - 0.15
    assert set(np.unique(part[low])) <= leg_parts
    left = low & (v[:, 0] < 0)
    assert set(np.unique(part[left])) <= {PARTS.index(p) for p in ("thigh_l", "shin_l", "foot_l")}


def test_no_leak_across_trunk(body):
    v, w, sk = body["v"], body["w"], body["skeleton"]
    R = sk.rest_joints
    legs = [J[n] for n in ("hip_l", "knee_l", "ankle_l", "hip_r", "knee_r", "ankle_r")]
    arms = [J[n] for n in ("shoulder_l", "elbow_l", "wrist_l", "shoulder_r", "elbow_r", "wrist_r")]
    # some thigh weight may reach the lower belly just above the spine joint (the spine joint
    # sits at the waist), none the chest
    belly = v[:, 2] > R[J["spine"], 2]
    assert w[belly][:, legs].max() < 0.25
    chest = v[:, 2] > R[J["spine"], 2] + 0.1
    assert w[chest][:, legs].max() == 0.0
    below_hips = v[:, 2] < R[J["hip_l"], 2] - 0.1
    assert w[below_hips][:, arms + [J["spine"], J["neck"]]].max() == 0.0
    # left leg weights never on the right leg, nor on the right groin (3 cm past the mid-plane)
    right_side = (v[:, 2] < R[J["hip_l"], 2] + 0.05) & (v[:, 0] > 0.03)
    assert w[right_side][:, legs[:3]].max() == 0.0
    left_side = (v[:, 2] < R[J["hip_l"], 2] + 0.05) & (v[:, 0] < -0.03)
    assert w[left_side][:, legs[3:]].max() == 0.0


def test_weights_are_smooth(body):
    w, f = body["w"], body["f"]
    e = _edges(f)
    dom = w.argmax(1)
    border = e[dom[e[:, 0]] != dom[e[:, 1]]]
    dw = np.abs(w[border[:, 0]] - w[border[:, 1]]).max(1)
    assert np.median(dw) < 0.5, np.median(dw)


def _elbow_rings(v, w, sk, method):
    """Radii kept by a 90-degree left elbow flexion: (joint ring, joint ring in the bending
    plane, forearm ring 2-4 cm past the joint), each posed/rest. Joint ring: vertices within
    1 cm of the plane through the elbow normal to the forearm, distance to the elbow centre
    (where the two bone axes meet); forearm ring: distance to the posed forearm axis."""
    R = sk.rest_joints
    pose = sk.rest_pose()
    pose[dof_index("elbow_l_flex")] = np.pi / 2
    posed = forward_kinematics(sk, pose)
    P = posed.positions
    e, wr = R[J["elbow_l"]], R[J["wrist_l"]]
    u = (wr - e) / np.linalg.norm(wr - e)
    t = (v - e) @ u
    radial_vec = (v - e) - t[:, None] * u
    radial = np.linalg.norm(radial_vec, axis=1)
    flex_axis = np.asarray(DOFS[dof_index("elbow_l_flex")].axis)  # joint frame = world at rest
    in_plane = np.abs(radial_vec @ flex_axis) < 0.5 * radial
    pv = skin_vertices(sk, w, v, pose, method=method)
    ring = (np.abs(t) < 0.01) & (radial < 0.08)
    assert ring.sum() >= 12 and (ring & in_plane).sum() >= 6
    d0 = np.linalg.norm(v - e, axis=1)
    d1 = np.linalg.norm(pv - P[J["elbow_l"]], axis=1)
    joint = d1[ring].mean() / d0[ring].mean()
    plane = d1[ring & in_plane].mean() / d0[ring & in_plane].mean()
    fore = (t > 0.02) & (t < 0.04) & (radial < 0.08)
    uf = (P[J["wrist_l"]] - P[J["elbow_l"]]) / np.linalg.norm(P[J["wrist_l"]] - P[J["elbow_l"]])
    x = pv[fore] - P[J["elbow_l"]]
    r1 = np.linalg.norm(x - (x @ uf)[:, None] * uf, axis=1).mean()
    return joint, plane, r1 / radial[fore].mean()


def test_elbow_flexion_keeps_forearm_volume_with_dqs(body):
    v, w, sk = body["v"], body["w"], body["skeleton"]
    dqs = _elbow_rings(v, w, sk, "dqs")
    lbs = _elbow_rings(v, w, sk, "lbs")
    print("elbow at 90 deg, radius kept (joint ring, in bending plane, forearm ring): "
          f"DQS {np.round(dqs, 3)}, LBS {np.round(lbs, 3)}")
    assert min(dqs) >= 0.9, dqs
    # linear blend skinning collapses the elbow in the bending plane
    assert lbs[1] < 0.85 and lbs[1] < dqs[1] - 0.1, (lbs, dqs)
