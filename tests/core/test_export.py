"""mhhi.export: every format read back by an independent reader (the suite's BVH parser, a glb
parsed here by hand and by trimesh, ezc3d, pandas) equals the motion it was written from."""
from __future__ import annotations

import json
import struct

import numpy as np
import pandas as pd
import pytest

from conftest import make_capsule_actor
from mhhi.export import (BVH_UNITS, SUITE_TO_BVH, ExportError, Motion, bvh_channels, export_motion,
                         motion_from_ground_truth, motion_from_run)
from mhhi.gltf import GLTF_TO_SUITE
from mhhi.kinematics import end_site_positions, forward_kinematics
from mhhi.markers import MARKER_NAMES, MarkerSet
from mhhi.rig import rig_preset
from mhhi.rotation import quaternion_to_matrix
from mhhi.run import RunWriter
from mhhi.sequence import Sequence
from mhhi.sequence_meta import SequenceMeta
from mhhi.sequence_writer import SequenceWriter
from mhhi.skeleton import DOF_NAMES, END_SITES, JOINTS, LOWER, PARENTS, UPPER, dof_index
from mhhi.synth.bvh_io import read_bvh
from mhhi.synth.retarget import Y_UP_TO_Z_UP

ACTORS = ("A", "B")
N_FRAMES = 4
FPS = 30.0


def random_poses(rng, shape):
    """Pose vectors spread over the joint limits (unlimited angles over +-pi), pelvis within 1 m."""
    lo = np.where(np.isfinite(LOWER), LOWER, -np.pi)
    hi = np.where(np.isfinite(UPPER), UPPER, np.pi)
    p = rng.uniform(lo, hi, shape + (len(DOF_NAMES),))
    p[..., :3] = rng.uniform(-1.0, 1.0, shape + (3,)) + [0.0, 0.0, 1.0]
    return p


def marked_actor(skeleton, name, shift):
    a = make_capsule_actor(skeleton, name)
    a.markers = MarkerSet((np.arange(38) * 11 + shift) % a.n_vertices, np.full(38, 0.008))  # markers 8 mm off the skin
    return a


@pytest.fixture(scope="module")
def world(tmp_path_factory, skeleton):
    """A sequence with ground truth (stored joints 1 mm above the skeleton's, markers with noise)
    and a run of it (other poses; actor A with its own surface 5 mm above the skinned one)."""
    root = tmp_path_factory.mktemp("export")
    rng = np.random.default_rng(7)
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name="s", fps=FPS, n_frames=N_FRAMES, cameras=rig.names, actors=ACTORS, has_ground_truth=True,
                        streams=["images", "gt/frames"])
    w = SequenceWriter(root / "seq", meta, rig)
    actors = [marked_actor(skeleton, a, k) for k, a in enumerate(ACTORS)]
    for a in actors:
        w.write_actor(a)
    gt = random_poses(rng, (N_FRAMES, 2))
    gt_joints = np.stack([a.joints(gt[:, i]) for i, a in enumerate(actors)], 1) + [0.0, 0.0, 0.001]
    gt_markers = np.stack([a.marker_positions(gt[:, i]) for i, a in enumerate(actors)], 1)
    gt_markers += rng.normal(0.0, 0.002, gt_markers.shape)
    gt_markers[1, 0, 5] = np.nan  # one marker lost in one frame
    for f in range(N_FRAMES):
        for cam in rig:
            w.write_image(cam.name, f, np.zeros((cam.height, cam.width, 3), np.uint8))
        w.write_gt_frame(f, poses=gt[f], joints=gt_joints[f], markers=gt_markers[f])
    w.write_markers_json({a.name: a.markers for a in actors})
    w.finalize()
    seq = Sequence.open(root / "seq")
    est = random_poses(rng, (3, 2))
    rw = RunWriter(root / "run", tracker="test", params={}, sequence=seq, frames=range(1, 4))
    surf_a = actors[0].skin(est[:, 0]) + [0.0, 0.0, 0.005]
    rw.finalize(est, vertices={"A": surf_a})
    return {"root": root, "seq": root / "seq", "run": root / "run", "actors": actors, "gt": gt, "gt_joints": gt_joints,
            "gt_markers": gt_markers, "est": est, "surf_a": surf_a}


@pytest.fixture(scope="module")
def run_motion(world):
    return motion_from_run(world["run"])


# ----------------------------------------------------------------------------- sources


def test_a_run_motion_has_the_run_poses_frames_and_the_sequence_fps_and_actors(world, run_motion):
    m = run_motion
    assert m.actor_names == list(ACTORS) and m.frames == [1, 2, 3] and m.fps == FPS
    np.testing.assert_array_equal(m.poses, world["est"])
    # markers: A on the run's own surface (5 mm up), B on the actor skinned at the run's poses
    a, b = world["actors"]
    np.testing.assert_allclose(m.markers[:, 0], a.markers.positions(world["surf_a"], a.faces), atol=1e-6)
    np.testing.assert_allclose(m.markers[:, 1], b.marker_positions(world["est"][:, 1]), atol=1e-12)
    assert not np.allclose(m.markers[:, 0], a.marker_positions(world["est"][:, 0]), atol=1e-3)


def test_a_ground_truth_motion_has_the_stored_poses_joints_and_markers(world):
    m = motion_from_ground_truth(world["seq"])
    assert m.frames == list(range(N_FRAMES)) and m.marker_names == MARKER_NAMES
    np.testing.assert_array_equal(m.poses, world["gt"])
    np.testing.assert_array_equal(m.joint_positions(), world["gt_joints"])  # stored, not recomputed
    np.testing.assert_array_equal(m.markers, world["gt_markers"])


# ----------------------------------------------------------------------------- BVH


def test_bvh_channels_put_each_dof_on_its_axis_and_fill_the_rest():
    # hand-derived: suite (x, y, z) -> BVH (x, z, -y)
    assert bvh_channels("pelvis") == (("Yrotation", "pelvis_yaw"), ("Xrotation", "pelvis_pitch"), ("Zrotation", "pelvis_roll"))
    assert bvh_channels("elbow_l") == (("Yrotation", "elbow_l_flex"), ("Xrotation", ""), ("Zrotation", ""))
    assert bvh_channels("shoulder_r") == (("Zrotation", "shoulder_r_raise"), ("Yrotation", "shoulder_r_swing"),
                                          ("Xrotation", "shoulder_r_twist"))


@pytest.mark.parametrize("units", sorted(BVH_UNITS))
def test_bvh_reads_back_with_the_suite_reader_as_the_forward_kinematics(world, run_motion, tmp_path, units):
    files = export_motion(run_motion, "bvh", tmp_path, bvh_units=units)
    assert [f.name for f in files] == ["A.bvh", "B.bvh"]
    for i, (a, f) in enumerate(zip(world["actors"], files)):
        bvh = read_bvh(f)
        assert bvh.names == list(JOINTS) and bvh.parents == list(PARENTS)
        assert bvh.n_frames == 3 and bvh.frame_time == pytest.approx(1 / FPS, abs=1e-10)
        scale = 1.0 / BVH_UNITS[units]
        posed = forward_kinematics(a.skeleton, run_motion.poses[:, i])
        got = bvh.global_positions(scale) @ Y_UP_TO_Z_UP.T
        assert np.abs(got - posed.positions).max() < 1e-7  # 0.1 um (six decimals of cm, eight of m)
        np.testing.assert_allclose(bvh.offsets[1:] * scale, a.skeleton.offsets[1:] @ SUITE_TO_BVH.T, atol=1e-8)
        ends = end_site_positions(a.skeleton, posed)
        got_ends = bvh.global_end_sites(scale) @ Y_UP_TO_Z_UP.T
        for (name, j, _), g in zip(bvh.end_sites, np.moveaxis(got_ends, 1, 0)):
            site = next(s for s, p in END_SITES.items() if p == JOINTS[j])
            assert name == f"{JOINTS[j]}_End"
            np.testing.assert_allclose(g, ends[site], atol=1e-7)


def test_bvh_channel_values_are_the_dof_angles_in_degrees(skeleton, tmp_path):
    a = make_capsule_actor(skeleton, "A")
    pose = skeleton.rest_pose()
    pose[:3] = [0.1, 0.2, 0.9]
    pose[dof_index("elbow_l_flex")] = np.pi / 2
    pose[dof_index("pelvis_roll")] = np.radians(10)
    m = Motion("one", [a], pose[None, None], [0], 25.0)
    (f,) = export_motion(m, "bvh", tmp_path)
    bvh = read_bvh(f)
    # elbow flexion about suite -Z = BVH -Y: -90; roll about suite +Y = BVH -Z: -10 degrees
    assert bvh.channel("elbow_l", "Yrotation")[0] == pytest.approx(-90.0)
    assert bvh.channel("pelvis", "Zrotation")[0] == pytest.approx(-10.0)
    # root position in cm on BVH axes (x, z, -y)
    assert [bvh.channel("pelvis", c)[0] for c in ("Xposition", "Yposition", "Zposition")] == pytest.approx([10, 90, -20])
    assert bvh.frame_time == pytest.approx(0.04)
    assert "-0.000000" not in f.read_text()


# ----------------------------------------------------------------------------- glTF


def parse_glb(path):
    """(json document, accessor reader) of a .glb, parsed here without the suite's glTF code."""
    data = path.read_bytes()
    magic, version, length = struct.unpack_from("<III", data, 0)
    assert (magic, version, length) == (0x46546C67, 2, len(data))
    jlen, jtype = struct.unpack_from("<II", data, 12)
    assert jtype == 0x4E4F534A
    doc = json.loads(data[20:20 + jlen])
    blen, btype = struct.unpack_from("<II", data, 20 + jlen)
    assert btype == 0x004E4942 and blen == doc["buffers"][0]["byteLength"]
    binary = data[28 + jlen:28 + jlen + blen]
    dtypes = {5121: np.uint8, 5125: np.uint32, 5126: np.float32}
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}

    def read(i):
        acc = doc["accessors"][i]
        view = doc["bufferViews"][acc["bufferView"]]
        assert "byteStride" not in view
        n = acc["count"] * width[acc["type"]]
        a = np.frombuffer(binary, dtypes[acc["componentType"]], n, view["byteOffset"] + acc.get("byteOffset", 0))
        return a.reshape(acc["count"], width[acc["type"]]).squeeze(-1) if acc["type"] == "SCALAR" else \
            a.reshape(acc["count"], width[acc["type"]])

    return doc, read


def trs(t=(0, 0, 0), q=(0, 0, 0, 1)):
    m = np.eye(4)
    x, y, z, w = q
    m[:3, :3] = quaternion_to_matrix(np.array([w, x, y, z], dtype=np.float64))
    m[:3, 3] = t
    return m


def test_gltf_node_transforms_at_every_frame_are_the_joint_transforms(world, run_motion, tmp_path):
    (f,) = export_motion(run_motion, "gltf", tmp_path)
    doc, read = parse_glb(f)
    names = [n["name"] for n in doc["nodes"]]
    (anim,) = doc["animations"]
    times = read(anim["samplers"][0]["input"])
    np.testing.assert_allclose(times, np.arange(3) / FPS, atol=1e-7)
    assert doc["asset"]["extras"]["frames"] == [1, 2, 3] and doc["asset"]["extras"]["fps"] == FPS
    keyed = {(c["target"]["node"], c["target"]["path"]): read(anim["samplers"][c["sampler"]]["output"])
             for c in anim["channels"]}
    parent = {c: i for i, n in enumerate(doc["nodes"]) for c in n.get("children", [])}
    M = GLTF_TO_SUITE
    for i, (a, skin) in enumerate(zip(world["actors"], doc["skins"])):
        assert [names[j] for j in skin["joints"]] == [f"{a.name}:{j}" for j in JOINTS]
        assert doc["scenes"][0]["nodes"][i] == parent[skin["joints"][0]]  # the actor's root holds its skeleton
        posed = forward_kinematics(a.skeleton, run_motion.poses[:, i])
        for t in range(3):
            def world_of(n):
                node = doc["nodes"][n]
                local = trs(keyed.get((n, "translation"), [node.get("translation", (0, 0, 0))] * 3)[t],
                            keyed.get((n, "rotation"), [node.get("rotation", (0, 0, 0, 1))] * 3)[t])
                return world_of(parent[n]) @ local if n in parent else local
            for j, n in enumerate(skin["joints"]):
                g = world_of(n)
                np.testing.assert_allclose(M @ g[:3, :3] @ M.T, posed.rotations[t, j], atol=2e-6)
                np.testing.assert_allclose(M @ g[:3, 3], posed.positions[t, j], atol=1e-5)  # 0.01 mm (float32)


def test_gltf_skinning_with_its_own_arrays_gives_the_posed_mesh(world, run_motion, tmp_path):
    """glTF's skinning (joint matrix x inverse bind matrix, blended by JOINTS_0 / WEIGHTS_0) of the
    file's rest mesh equals the actor skinned by the suite (one bone per capsule: LBS = DQS)."""
    (f,) = export_motion(run_motion, "gltf", tmp_path)
    doc, read = parse_glb(f)
    M = GLTF_TO_SUITE
    for i, a in enumerate(world["actors"]):
        node = next(n for n in doc["nodes"] if n.get("name") == f"{a.name}:body")
        prim = doc["meshes"][node["mesh"]]["primitives"][0]
        skin = doc["skins"][node["skin"]]
        pos = read(prim["attributes"]["POSITION"]).astype(np.float64)
        np.testing.assert_allclose(pos @ M.T, a.vertices, atol=1e-6)
        np.testing.assert_array_equal(read(prim["indices"]).reshape(-1, 3), a.faces)
        nrm = read(prim["attributes"]["NORMAL"])
        np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-5)
        ji, wi = read(prim["attributes"]["JOINTS_0"]), read(prim["attributes"]["WEIGHTS_0"])
        np.testing.assert_allclose(wi.sum(1), 1.0, atol=1e-6)
        ibm = read(skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major
        posed = forward_kinematics(a.skeleton, run_motion.poses[:, i])
        for t in range(3):
            jm = np.tile(np.eye(4), (len(JOINTS), 1, 1))
            jm[:, :3, :3] = M.T @ posed.rotations[t] @ M
            jm[:, :3, 3] = posed.positions[t] @ M  # M.T @ x per row
            mats = jm @ ibm
            skinned = np.einsum("vk,vkij,vj->vi", wi, mats[ji], np.c_[pos, np.ones(len(pos))])[:, :3]
            np.testing.assert_allclose(skinned @ M.T, a.skin(run_motion.poses[t, i]), atol=1e-5)


def test_trimesh_loads_the_glb_meshes_and_its_rest_scene_graph(world, run_motion, tmp_path):
    import trimesh

    (f,) = export_motion(run_motion, "gltf", tmp_path)
    scene = trimesh.load(f)
    assert isinstance(scene, trimesh.Scene)
    assert sorted(scene.geometry) == ["A:body", "B:body"]
    for a in world["actors"]:
        g = scene.geometry[f"{a.name}:body"]
        assert len(g.vertices) == a.n_vertices and len(g.faces) == len(a.faces)
        for j, name in enumerate(JOINTS):
            world_tf, _ = scene.graph.get(f"{a.name}:{name}")
            np.testing.assert_allclose(GLTF_TO_SUITE @ world_tf[:3, 3], a.skeleton.rest_joints[j], atol=1e-6)


# ----------------------------------------------------------------------------- C3D


@pytest.mark.parametrize("source", ["run", "gt"])
def test_c3d_reads_back_with_ezc3d_in_millimetres(world, run_motion, tmp_path, source):
    import ezc3d  # a dependency of the suite (pyproject.toml)

    m = run_motion if source == "run" else motion_from_ground_truth(world["seq"])
    (f,) = export_motion(m, "c3d", tmp_path)
    c = ezc3d.c3d(str(f))
    p = c["parameters"]
    assert p["POINT"]["LABELS"]["value"] == [f"{a}:{n}" for a in ACTORS for n in MARKER_NAMES]
    assert p["POINT"]["UNITS"]["value"] == ["mm"] and p["POINT"]["RATE"]["value"][0] == FPS
    assert p["SUBJECTS"]["NAMES"]["value"] == list(ACTORS)
    assert c["header"]["points"]["first_frame"] == m.frames[0]
    pts = c["data"]["points"]  # (4, 76, T)
    got = pts[:3].transpose(2, 1, 0).reshape(m.markers.shape) / 1000.0
    lost = ~np.isfinite(m.markers).all(-1)
    assert np.array_equal(~np.isfinite(got).all(-1), lost) and lost.any() == (source == "gt")
    assert np.abs(got[~lost] - m.markers[~lost]).max() < 0.01e-3  # < 0.01 mm
    res = c["data"]["meta_points"]["residuals"][0].T.reshape(lost.shape)
    assert np.array_equal(res < 0, lost)


# ----------------------------------------------------------------------------- CSV


def test_csv_tables_hold_the_joints_in_mm_and_the_pose_vectors(world, run_motion, tmp_path):
    export_motion(run_motion, "csv", tmp_path)
    j = pd.read_csv(tmp_path / "joints.csv")
    assert list(j.columns) == ["frame", "actor", "joint", "x_mm", "y_mm", "z_mm"] and len(j) == 3 * 2 * len(JOINTS)
    want = run_motion.joint_positions() * 1000.0
    got = j[["x_mm", "y_mm", "z_mm"]].to_numpy().reshape(want.shape)
    assert np.abs(got - want).max() <= 5e-5
    assert list(j["frame"].unique()) == [1, 2, 3] and list(j["joint"][:len(JOINTS)]) == list(JOINTS)
    p = pd.read_csv(tmp_path / "poses.csv")
    assert list(p.columns) == ["frame", "actor", "dof", "value", "unit"] and len(p) == 3 * 2 * 39
    np.testing.assert_allclose(p["value"].to_numpy().reshape(3, 2, 39), world["est"], rtol=1e-11, atol=1e-12)
    assert set(p[p["dof"] == "pelvis_tx"]["unit"]) == {"m"} and set(p[p["dof"] == "knee_l_flex"]["unit"]) == {"rad"}


def test_ground_truth_csv_joints_are_the_stored_ones(world, tmp_path):
    export_motion(motion_from_ground_truth(world["seq"]), "csv", tmp_path)
    j = pd.read_csv(tmp_path / "joints.csv")
    got = j[["x_mm", "y_mm", "z_mm"]].to_numpy().reshape(world["gt_joints"].shape) / 1000.0
    np.testing.assert_allclose(got, world["gt_joints"], atol=1e-7)


# ----------------------------------------------------------------------------- folder and errors


def test_existing_files_are_refused_without_overwrite_and_nothing_is_left_half_written(run_motion, tmp_path):
    export_motion(run_motion, "csv", tmp_path)
    before = (tmp_path / "joints.csv").read_bytes()
    (tmp_path / "poses.csv").unlink()
    with pytest.raises(ExportError, match=r"joints\.csv: already exists; pass --overwrite"):
        export_motion(run_motion, "csv", tmp_path)
    assert not (tmp_path / "poses.csv").exists()  # checked before anything is written
    export_motion(run_motion, "bvh", tmp_path)  # other files of the same folder are fine
    export_motion(run_motion, "csv", tmp_path, overwrite=True)
    assert (tmp_path / "joints.csv").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["A.bvh", "B.bvh", "joints.csv", "poses.csv"]  # no temporaries


def test_bad_inputs_get_one_error_naming_them(world, run_motion, tmp_path, skeleton):
    with pytest.raises(ExportError, match="unknown export format 'fbx'; choose one of bvh, gltf, c3d, csv"):
        export_motion(run_motion, "fbx", tmp_path)
    with pytest.raises(ExportError, match="BVH units"):
        export_motion(run_motion, "bvh", tmp_path, bvh_units="inch")
    with pytest.raises(ExportError, match="no such run folder"):
        motion_from_run(tmp_path / "nothing")
    with pytest.raises(ExportError, match="is a sequence folder, not a run; export its ground truth"):
        motion_from_run(world["seq"])
    with pytest.raises(ExportError, match="name it with --sequence"):
        motion_from_run(world["run"], tmp_path / "moved")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ExportError, match="exists and is not a folder"):
        export_motion(run_motion, "csv", tmp_path / "file")
    no_markers = Motion("bare", [make_capsule_actor(skeleton, "A")], skeleton.rest_pose()[None, None], [0], 25.0)
    with pytest.raises(ExportError, match="no markers to write as C3D"):
        export_motion(no_markers, "c3d", tmp_path)
    with pytest.raises(ExportError, match=r"poses must be \(T=2"):
        Motion("bad", [make_capsule_actor(skeleton, "A")], np.zeros((1, 1, 39)), [0, 1], 25.0)


def test_a_sequence_without_ground_truth_is_refused(tmp_path):
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name="real", fps=25, n_frames=1, cameras=rig.names, actors=ACTORS, has_ground_truth=False,
                        streams=["images"])
    w = SequenceWriter(tmp_path / "real", meta, rig)
    for cam in rig:
        w.write_image(cam.name, 0, np.zeros((cam.height, cam.width, 3), np.uint8))
    w.finalize()
    with pytest.raises(ExportError, match="the sequence has no ground truth"):
        motion_from_ground_truth(tmp_path / "real")
