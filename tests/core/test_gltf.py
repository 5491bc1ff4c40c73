"""glTF 2.0 skinned actors: round trip through the writer, and a Mixamo-named rig with
extra and missing joints mapped onto the 17-joint skeleton."""
import json
import struct

import numpy as np
import pytest

from mhhi.gltf import GltfError, load_gltf_actor, save_gltf_actor
from mhhi.skeleton import JOINTS, dof_index


def _rewrite_glb(src, dst, edit):
    data = src.read_bytes()
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    rest = data[20 + jlen:]
    edit(doc)
    js = json.dumps(doc).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    out = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + len(rest)) + struct.pack("<II", len(js), 0x4E4F534A) + js + rest
    dst.write_bytes(out)


def test_round_trip_keeps_mesh_skeleton_and_weights(tmp_path, capsule_actor):
    path = save_gltf_actor(capsule_actor, tmp_path / "a.glb")
    back = load_gltf_actor(path, "A", joint_map="mhhi")
    shift = capsule_actor.vertices[:, 2].min()  # the loader stands the model on z = 0
    np.testing.assert_allclose(back.vertices + [0, 0, shift], capsule_actor.vertices, atol=1e-6)
    np.testing.assert_allclose(back.skeleton.rest_joints + [0, 0, shift], capsule_actor.skeleton.rest_joints, atol=1e-6)
    np.testing.assert_array_equal(back.faces, capsule_actor.faces)
    np.testing.assert_allclose(back.weights, capsule_actor.weights, atol=1e-6)
    np.testing.assert_array_equal(back.vertex_parts, capsule_actor.vertex_parts)
    # posing both gives the same surface
    pose = capsule_actor.rest_pose()
    pose[dof_index("knee_l_flex")] = 1.0
    pose[dof_index("shoulder_r_raise")] = -1.2
    pose2 = pose.copy()
    pose2[2] -= shift
    np.testing.assert_allclose(back.skin(pose2) + [0, 0, shift], capsule_actor.skin(pose), atol=1e-6)


def test_gltf_frame_is_y_up_facing_plus_z(tmp_path, capsule_actor):
    path = save_gltf_actor(capsule_actor, tmp_path / "a.glb")
    data = path.read_bytes()
    doc = json.loads(data[20:20 + struct.unpack_from("<I", data, 12)[0]])
    mn, mx = np.array(doc["accessors"][0]["min"]), np.array(doc["accessors"][0]["max"])
    assert mx[1] - mn[1] > 1.5  # tallest along glTF +Y
    # our right hand (+X) is glTF -X
    nodes = {n["name"]: n for n in doc["nodes"]}
    assert nodes["shoulder_r"]["translation"][0] < 0


def test_mixamo_names_extra_and_missing_joints(tmp_path, capsule_actor):
    src = save_gltf_actor(capsule_actor, tmp_path / "a.glb")
    rename = {
        "pelvis": "mixamorig:Hips", "spine": "mixamorig:Spine", "neck": "mixamorig:Neck",
        "clavicle_l": "mixamorig:LeftShoulder", "shoulder_l": "mixamorig:LeftArm", "elbow_l": "mixamorig:LeftForeArm",
        "wrist_l": "mixamorig:LeftHand", "clavicle_r": "mixamorig:RightShoulder", "shoulder_r": "mixamorig:RightArm",
        "elbow_r": "mixamorig:RightForeArm", "wrist_r": "mixamorig:RightHand", "hip_l": "mixamorig:LeftUpLeg",
        "knee_l": "mixamorig:LeftLeg", "ankle_l": "mixamorig:LeftFoot", "hip_r": "mixamorig:RightUpLeg",
        "knee_r": "mixamorig:RightLeg", "ankle_r": "mixamorig:RightFoot",
    }

    def edit(doc):
        for n in doc["nodes"]:
            n["name"] = rename.get(n["name"], n["name"])
        # an extra unmapped finger joint below the left hand: joint index k in the skin
        hand = next(i for i, n in enumerate(doc["nodes"]) if n["name"] == "mixamorig:LeftHand")
        doc["nodes"].append({"name": "mixamorig:LeftHandIndex1", "translation": [0.05, 0, 0]})
        doc["nodes"][hand].setdefault("children", []).append(len(doc["nodes"]) - 1)

    dst = tmp_path / "mixamo.glb"
    _rewrite_glb(src, dst, edit)
    back = load_gltf_actor(dst, "M", joint_map="mixamo")
    np.testing.assert_allclose(back.weights, capsule_actor.weights, atol=1e-6)
    assert back.meta["unmapped_joints"] == []


def test_missing_clavicles_are_synthesised(tmp_path, capsule_actor):
    src = save_gltf_actor(capsule_actor, tmp_path / "a.glb")
    custom = {j: j for j in JOINTS if not j.startswith("clavicle")}
    back = load_gltf_actor(src, "C", joint_map=custom)
    c = back.skeleton.rest_joints[JOINTS.index("clavicle_l")]
    s = back.skeleton.rest_joints[JOINTS.index("shoulder_l")]
    assert s[0] < c[0] < 0 and c[2] < s[2]
    # clavicle vertices went to the clavicles' mapped ancestor (spine -> torso part)
    assert back.weights[:, JOINTS.index("clavicle_l")].sum() == 0
    np.testing.assert_array_equal(back.vertex_parts, capsule_actor.vertex_parts)


def test_errors_name_the_file(tmp_path, capsule_actor):
    with pytest.raises(GltfError, match="not found"):
        load_gltf_actor(tmp_path / "nope.glb")
    bad = tmp_path / "bad.gltf"
    bad.write_text("{not json")
    with pytest.raises(GltfError, match="bad.gltf"):
        load_gltf_actor(bad)
    src = save_gltf_actor(capsule_actor, tmp_path / "a.glb")
    with pytest.raises(GltfError, match=r"a\.glb.*without a glTF joint"):
        load_gltf_actor(src, joint_map={"pelvis": "pelvis"})
    with pytest.raises(GltfError, match="unknown joint map"):
        load_gltf_actor(src, joint_map="nonesuch")
