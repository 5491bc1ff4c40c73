"""Externally rigged actors: read (and write) glTF 2.0 skinned meshes.

Reading maps a glTF skin onto the suite's 17-joint / 15-part skeleton:

* the mesh is the first primitive of the first skinned mesh node (POSITION, indices,
  JOINTS_n / WEIGHTS_n, optional TEXCOORD_0 and base-colour texture);
* each glTF joint is renamed through a joint-name map (:data:`JOINT_NAME_MAPS`, or your
  own ``{gltf name: suite joint}`` dict). A glTF joint missing from the map hands its
  weights to its nearest mapped ancestor (fingers -> wrist, extra spine joints -> spine,
  "Head" -> neck, toes -> ankle);
* the rest skeleton is the bind pose: joint ``j`` sits at the translation of
  ``inverse(inverseBindMatrices[j])``. The suite's joint frames are world-aligned at rest,
  so only bind positions matter; a T-pose bind pose makes the DOF angles mean what
  docs/skeleton.md says (an A-pose shifts the shoulder angles by the arm's tilt);
* glTF is Y-up, metres, the character facing +Z; the suite is Z-up facing +Y, so points
  map by ``(x, y, z) -> (-x, z, y)`` (a proper rotation), then the model is shifted to
  stand on z = 0 with the pelvis above the origin;
* the clavicles may be missing (many rigs have none): each is then placed 15% of the way
  from the chest's centre line to the shoulder, 2 cm below it, with no weight of its own;
  the spine joint, if missing, halfway between pelvis and neck.

End sites (head top, fingertips, toes) come from the mesh: the farthest vertex of the
part along its bone direction.
"""
from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np

from .actor import Actor, ActorError
from .skeleton import JOINT_PART, JOINTS, N_JOINTS, PARENTS, PARTS, Skeleton

#: glTF -> suite axes: ours = GLTF_TO_SUITE @ gltf.
GLTF_TO_SUITE = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])

_MIXAMO = {
    "Hips": "pelvis", "Spine": "spine", "Neck": "neck",
    "LeftShoulder": "clavicle_l", "LeftArm": "shoulder_l", "LeftForeArm": "elbow_l", "LeftHand": "wrist_l",
    "RightShoulder": "clavicle_r", "RightArm": "shoulder_r", "RightForeArm": "elbow_r", "RightHand": "wrist_r",
    "LeftUpLeg": "hip_l", "LeftLeg": "knee_l", "LeftFoot": "ankle_l",
    "RightUpLeg": "hip_r", "RightLeg": "knee_r", "RightFoot": "ankle_r",
}
_SMPL = {
    "pelvis": "pelvis", "spine1": "spine", "neck": "neck",
    "left_collar": "clavicle_l", "left_shoulder": "shoulder_l", "left_elbow": "elbow_l", "left_wrist": "wrist_l",
    "right_collar": "clavicle_r", "right_shoulder": "shoulder_r", "right_elbow": "elbow_r", "right_wrist": "wrist_r",
    "left_hip": "hip_l", "left_knee": "knee_l", "left_ankle": "ankle_l",
    "right_hip": "hip_r", "right_knee": "knee_r", "right_ankle": "ankle_r",
}
#: Documented joint-name maps, by name. "mixamo" also accepts the "mixamorig:" prefix.
JOINT_NAME_MAPS: dict[str, dict[str, str]] = {
    "mhhi": {j: j for j in JOINTS},
    "mixamo": {**_MIXAMO, **{"mixamorig:" + k: v for k, v in _MIXAMO.items()}},
    "smpl": _SMPL,
}

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class GltfError(ActorError):
    """A glTF file that cannot be read as a skinned actor; the message names the file."""


def _load_document(path: Path) -> tuple[dict, list[bytes]]:
    data = path.read_bytes()
    if data[:4] == b"glTF":
        _, _, length = struct.unpack_from("<III", data, 0)
        off, doc, bins = 12, None, []
        while off < min(length, len(data)):
            clen, ctype = struct.unpack_from("<II", data, off)
            chunk = data[off + 8: off + 8 + clen]
            if ctype == 0x4E4F534A:
                doc = json.loads(chunk.decode("utf-8"))
            elif ctype == 0x004E4942:
                bins.append(chunk)
            off += 8 + clen
        if doc is None:
            raise GltfError(f"{path}: GLB without a JSON chunk")
    else:
        try:
            doc = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise GltfError(f"{path}: neither GLB nor glTF JSON ({e})") from None
        bins = []
    buffers = []
    for i, b in enumerate(doc.get("buffers", [])):
        uri = b.get("uri")
        if uri is None:
            if not bins:
                raise GltfError(f"{path}: buffer {i} has no uri and the file has no BIN chunk")
            buffers.append(bins[0])
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            f = path.parent / uri
            if not f.is_file():
                raise GltfError(f"{path}: buffer file {f} not found")
            buffers.append(f.read_bytes())
    return doc, buffers


def _accessor(doc: dict, buffers: list[bytes], index: int, path: Path) -> np.ndarray:
    acc = doc["accessors"][index]
    if "sparse" in acc:
        raise GltfError(f"{path}: accessor {index} is sparse, which this reader does not support")
    dtype = np.dtype(_COMPONENT[acc["componentType"]])
    n = _NCOMP[acc["type"]]
    count = acc["count"]
    view = doc["bufferViews"][acc["bufferView"]]
    buf = buffers[view["buffer"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    stride = view.get("byteStride", n * dtype.itemsize)
    need = start + (count - 1) * stride + n * dtype.itemsize
    if need > len(buf):
        raise GltfError(f"{path}: accessor {index} reads past the end of buffer {view['buffer']}")
    raw = np.lib.stride_tricks.as_strided(
        np.frombuffer(buf, dtype=np.uint8, count=len(buf) - start, offset=start),
        shape=(count, n * dtype.itemsize), strides=(stride, 1),
    )
    out = np.ascontiguousarray(raw).view(dtype).reshape(count, n)
    if acc.get("normalized") and dtype.kind in "iu":
        out = out.astype(np.float64) / np.iinfo(dtype).max
    return out[:, 0] if n == 1 else out.reshape(count, 4, 4).transpose(0, 2, 1) if n == 16 else out


def _texture(doc: dict, buffers: list[bytes], prim: dict, path: Path) -> np.ndarray | None:
    import cv2

    try:
        mat = doc["materials"][prim["material"]]
        tex = doc["textures"][mat["pbrMetallicRoughness"]["baseColorTexture"]["index"]]
        img = doc["images"][tex["source"]]
    except (KeyError, IndexError, TypeError):
        return None
    if "bufferView" in img:
        v = doc["bufferViews"][img["bufferView"]]
        data = buffers[v["buffer"]][v.get("byteOffset", 0): v.get("byteOffset", 0) + v["byteLength"]]
    elif img.get("uri", "").startswith("data:"):
        data = base64.b64decode(img["uri"].split(",", 1)[1])
    else:
        f = path.parent / img.get("uri", "")
        data = f.read_bytes() if f.is_file() else b""
    arr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR) if data else None
    if arr is None:
        raise GltfError(f"{path}: base-colour texture image cannot be decoded")
    return arr[..., ::-1].copy()


def load_gltf_actor(
    path: str | Path, name: str = "A", *, joint_map: str | dict[str, str] = "mixamo", skinning: str = "dqs"
) -> Actor:
    """Read a skinned glTF 2.0 file (.gltf or .glb) as an :class:`Actor` (see module doc).

    ``joint_map`` is the name of a map in :data:`JOINT_NAME_MAPS` or a dict from glTF joint
    names to suite joint names. Raises :class:`GltfError` naming the file and what is
    missing.
    """
    path = Path(path)
    if not path.is_file():
        raise GltfError(f"glTF file not found: {path}")
    if isinstance(joint_map, str):
        if joint_map not in JOINT_NAME_MAPS:
            raise GltfError(f"unknown joint map {joint_map!r}; choose one of {list(JOINT_NAME_MAPS)} or pass a dict")
        joint_map = JOINT_NAME_MAPS[joint_map]
    bad = set(joint_map.values()) - set(JOINTS)
    if bad:
        raise GltfError(f"joint map targets {sorted(bad)} are not suite joints {list(JOINTS)}")
    doc, buffers = _load_document(path)
    nodes = doc.get("nodes", [])
    skinned = [i for i, n in enumerate(nodes) if "skin" in n and "mesh" in n]
    if not skinned:
        raise GltfError(f"{path}: no node with both a mesh and a skin")
    node = nodes[skinned[0]]
    skin = doc["skins"][node["skin"]]
    prim = doc["meshes"][node["mesh"]]["primitives"][0]
    attrs = prim["attributes"]
    for key in ("POSITION", "JOINTS_0", "WEIGHTS_0"):
        if key not in attrs:
            raise GltfError(f"{path}: mesh primitive lacks the {key} attribute")
    if "inverseBindMatrices" not in skin:
        raise GltfError(f"{path}: skin has no inverseBindMatrices")
    pos = _accessor(doc, buffers, attrs["POSITION"], path).astype(np.float64)
    V = len(pos)
    faces = (_accessor(doc, buffers, prim["indices"], path) if "indices" in prim else np.arange(V)).reshape(-1, 3).astype(np.int64)
    ibm = _accessor(doc, buffers, skin["inverseBindMatrices"], path).astype(np.float64)
    gl_joints = skin["joints"]
    names = [nodes[j].get("name", f"node{j}") for j in gl_joints]
    parent_of = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}

    # suite joint of every glTF joint: its own mapping, else its nearest mapped ancestor
    node_to_suite: dict[int, int] = {}
    for k, j in enumerate(gl_joints):
        cur = j
        while cur is not None and nodes[cur].get("name") not in joint_map:
            cur = parent_of.get(cur)
        if cur is not None:
            node_to_suite[k] = JOINTS.index(joint_map[nodes[cur]["name"]])
    unmapped = [names[k] for k in range(len(gl_joints)) if k not in node_to_suite]
    # rest joint positions (mesh space) from the bind matrices of directly mapped joints
    bind_pos = np.linalg.inv(ibm)[:, :3, 3]
    rest = np.full((N_JOINTS, 3), np.nan)
    for k, nm in enumerate(names):
        if nm in joint_map:
            rest[JOINTS.index(joint_map[nm])] = bind_pos[k]
    # weights
    W = np.zeros((V, N_JOINTS))
    s = 0
    while f"JOINTS_{s}" in attrs and f"WEIGHTS_{s}" in attrs:
        ji = _accessor(doc, buffers, attrs[f"JOINTS_{s}"], path).astype(np.int64)
        wi = _accessor(doc, buffers, attrs[f"WEIGHTS_{s}"], path).astype(np.float64)
        for c in range(ji.shape[1]):
            target = np.array([node_to_suite.get(int(k), -1) for k in range(len(gl_joints))])[ji[:, c]]
            ok = (target >= 0) & (wi[:, c] > 0)
            if np.any((target < 0) & (wi[:, c] > 0)):
                raise GltfError(f"{path}: vertices are weighted to joints with no mapped ancestor: {unmapped}")
            np.add.at(W, (np.nonzero(ok)[0], target[ok]), wi[ok, c])
        s += 1
    # convert to the suite frame
    pos = pos @ GLTF_TO_SUITE.T
    rest = rest @ GLTF_TO_SUITE.T
    _fill_missing_joints(rest, path)
    shift = np.array([rest[0, 0], rest[0, 1], pos[:, 2].min()])
    pos -= shift
    rest -= shift
    empty = W.sum(1) <= 0
    if np.any(empty):
        raise GltfError(f"{path}: {int(empty.sum())} vertices have no skinning weight")
    W /= W.sum(1, keepdims=True)
    uv = None
    if "TEXCOORD_0" in attrs:
        uv = _accessor(doc, buffers, attrs["TEXCOORD_0"], path).astype(np.float64)[faces]
    skeleton = Skeleton(rest, _end_sites(rest, pos, W))
    actor = Actor(name, skeleton, pos, faces, W, uv=uv, texture=_texture(doc, buffers, prim, path), skinning=skinning)
    actor.meta = {"source": f"gltf:{path.name}", "unmapped_joints": unmapped}
    return actor


def _fill_missing_joints(rest: np.ndarray, path: Path) -> None:
    J = {n: i for i, n in enumerate(JOINTS)}
    if np.isnan(rest[J["spine"]]).any() and not np.isnan(rest[[J["pelvis"], J["neck"]]]).any():
        rest[J["spine"]] = 0.5 * (rest[J["pelvis"]] + rest[J["neck"]])
    for s in ("l", "r"):
        c, sh, nk = J[f"clavicle_{s}"], J[f"shoulder_{s}"], J["neck"]
        if np.isnan(rest[c]).any() and not np.isnan(rest[[sh, nk]]).any():
            mid = np.array([rest[nk, 0], rest[nk, 1], rest[sh, 2]])
            rest[c] = mid + 0.15 * (rest[sh] - mid) - np.array([0.0, 0.0, 0.02])
    missing = [JOINTS[i] for i in range(N_JOINTS) if np.isnan(rest[i]).any()]
    if missing:
        raise GltfError(f"{path}: the joint map leaves suite joints {missing} without a glTF joint")


def _end_sites(rest: np.ndarray, pos: np.ndarray, W: np.ndarray) -> dict[str, np.ndarray]:
    parts = np.asarray(JOINT_PART)[np.argmax(W, 1)]
    J = {n: i for i, n in enumerate(JOINTS)}
    out = {}
    for site, joint, part, base in (
        ("head_top", "neck", "head", None),
        ("fingertip_l", "wrist_l", "hand_l", "elbow_l"),
        ("fingertip_r", "wrist_r", "hand_r", "elbow_r"),
        ("toe_l", "ankle_l", "foot_l", None),
        ("toe_r", "ankle_r", "foot_r", None),
    ):
        sel = pos[parts == PARTS.index(part)]
        if len(sel) == 0:
            continue
        j = rest[J[joint]]
        d = (j - rest[J[base]]) if base else (np.array([0, 0, 1.0]) if site == "head_top" else np.array([0, 1.0, 0]))
        d = d / np.linalg.norm(d)
        far = sel[np.argmax((sel - j) @ d)]
        out[site] = j + ((far - j) @ d) * d
    return out


def save_gltf_actor(actor: Actor, path: str | Path) -> Path:
    """Write ``actor`` as a binary glTF (.glb) with suite joint names (map "mhhi"), in the
    glTF frame (Y-up, facing +Z), for viewing in other tools or round trips."""
    from .atomic import atomic_write_bytes

    path = Path(path)
    to_gl = GLTF_TO_SUITE.T  # inverse rotation
    pos = (actor.vertices @ to_gl.T).astype(np.float32)
    rest = actor.skeleton.rest_joints @ to_gl.T
    k = 4
    idx = np.argsort(-actor.weights, 1)[:, :k]
    val = np.take_along_axis(actor.weights, idx, 1)
    val = (val / val.sum(1, keepdims=True)).astype(np.float32)
    ibm = np.tile(np.eye(4), (N_JOINTS, 1, 1))
    ibm[:, :3, 3] = -rest
    blobs = [pos.tobytes(), actor.faces.astype(np.uint32).tobytes(), idx.astype(np.uint8).tobytes(), val.tobytes(),
             ibm.transpose(0, 2, 1).astype(np.float32).tobytes()]
    views, offset = [], 0
    for b in blobs:
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(b)})
        offset += (len(b) + 3) // 4 * 4
    binary = b"".join(b + b"\0" * ((4 - len(b) % 4) % 4) for b in blobs)
    V, F = len(pos), len(actor.faces)
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": V, "type": "VEC3", "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
        {"bufferView": 1, "componentType": 5125, "count": 3 * F, "type": "SCALAR"},
        {"bufferView": 2, "componentType": 5121, "count": V, "type": "VEC4"},
        {"bufferView": 3, "componentType": 5126, "count": V, "type": "VEC4"},
        {"bufferView": 4, "componentType": 5126, "count": N_JOINTS, "type": "MAT4"},
    ]
    nodes = [{"name": "body", "mesh": 0, "skin": 0}]
    for j, name in enumerate(JOINTS):
        p = PARENTS[j]
        t = rest[j] - (rest[p] if p >= 0 else 0.0)
        nodes.append({"name": name, "translation": t.tolist(), "children": [1 + c for c in range(N_JOINTS) if PARENTS[c] == j]})
    for n in nodes:
        if "children" in n and not n["children"]:
            del n["children"]
    doc = {
        "asset": {"version": "2.0", "generator": "mhhi"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 2, "WEIGHTS_0": 3}, "indices": 1}]}],
        "skins": [{"joints": list(range(1, N_JOINTS + 1)), "inverseBindMatrices": 4, "skeleton": 1}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(binary)}],
    }
    js = json.dumps(doc).encode("utf-8")
    js += b" " * ((4 - len(js) % 4) % 4)
    glb = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(binary))
    glb += struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(binary), 0x004E4942) + binary
    atomic_write_bytes(path, glb)
    return path
