"""Results out: a run's (or a sequence's ground-truth) motion as BVH, glTF, C3D or CSV files.

:class:`Motion` is what every writer takes: the actors (rest skeleton, mesh, weights, markers),
their pose vectors ``(T, n_actors, 39)``, the sequence frame indices of the rows and the frame
rate, with optional stored joints and markers (the ground truth's). :func:`motion_from_run` and
:func:`motion_from_ground_truth` build one; :func:`export_motion` writes one format into a folder:

=========  =============================  =====================================================
format     files                          content
=========  =============================  =====================================================
``bvh``    ``<actor>.bvh`` per actor      skeleton and motion (:func:`bvh_text`), centimetres
                                          (or metres), Y up
``gltf``   ``motion.glb``                 both actors skinned, one animation (:func:`gltf_bytes`)
``c3d``    ``markers.c3d``                the 38 markers per actor, millimetres, Z up
                                          (:func:`write_c3d`, needs ``ezc3d``)
``csv``    ``joints.csv``, ``poses.csv``  tidy tables (:func:`joints_table`, :func:`poses_table`)
=========  =============================  =====================================================

Every file is written atomically (:mod:`mhhi.atomic`); an existing file is refused unless
``overwrite``. Problems raise :class:`ExportError` naming the file or parameter.
"""
from __future__ import annotations

import csv
import io
import json
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .atomic import atomic_path, atomic_write_bytes, atomic_write_text
from .gltf import GLTF_TO_SUITE
from .kinematics import forward_kinematics
from .markers import MARKER_NAMES
from .rotation import matrix_to_quaternion
from .skeleton import DOF_NAMES, DOFS, END_SITES, JOINTS, N_DOFS, N_JOINTS, PARENTS, Skeleton

if TYPE_CHECKING:  # pragma: no cover
    from .actor import Actor
    from .run import Run
    from .sequence import Sequence

__all__ = [
    "ExportError", "Motion", "FORMATS", "BVH_UNITS", "SUITE_TO_BVH", "SUITE_TO_GLTF",
    "motion_from_run", "motion_from_ground_truth", "export_files", "export_motion",
    "bvh_channels", "bvh_text", "write_bvh", "gltf_bytes", "write_gltf", "write_c3d",
    "joints_table", "poses_table", "write_csv",
]

#: The formats of :func:`export_motion`.
FORMATS: tuple[str, ...] = ("bvh", "gltf", "c3d", "csv")
#: BVH length units: file units per metre.
BVH_UNITS: dict[str, float] = {"cm": 100.0, "m": 1.0}
#: Suite (Z up, facing +Y) -> BVH axes (Y up, facing -Z): ``bvh = SUITE_TO_BVH @ suite``, the
#: inverse of :data:`mhhi.synth.retarget.Y_UP_TO_Z_UP`, ``(x, y, z) -> (x, z, -y)``.
SUITE_TO_BVH = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: Suite -> glTF axes (Y up, facing +Z), the inverse of :data:`mhhi.gltf.GLTF_TO_SUITE`.
SUITE_TO_GLTF = GLTF_TO_SUITE.T.copy()
_AXIS_CHANNEL = ("Xrotation", "Yrotation", "Zrotation")
#: Base colours of the actors' glTF materials, in actor order (cycled).
_COLOURS = ((0.80, 0.32, 0.22, 1.0), (0.20, 0.45, 0.80, 1.0), (0.30, 0.70, 0.35, 1.0), (0.75, 0.65, 0.20, 1.0))


class ExportError(ValueError):
    """An export that cannot be made: the message names the file or parameter."""


@dataclass
class Motion:
    """Posed actors over frames: what every exporter writes.

    name : label of the source (the run's tracker on its sequence, or the sequence's name).
    actors : the rigged actors, in the order of the pose rows. poses : (T, n_actors, 39).
    frames : (T,) sequence frame indices of the rows. fps : frames per second.
    joints : optional (T, n_actors, 17, 3) metres: stored joint positions (the ground truth's);
        None: forward kinematics of ``poses``. markers : optional (T, n_actors, M, 3) metres
        (NaN: missing) named ``marker_names``; None: no markers (``marker_note`` says why).
    """

    name: str
    actors: list["Actor"]
    poses: np.ndarray
    frames: list[int]
    fps: float
    joints: np.ndarray | None = None
    markers: np.ndarray | None = None
    marker_names: tuple[str, ...] = MARKER_NAMES
    marker_note: str = "no markers were computed"
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.poses = np.asarray(self.poses, dtype=np.float64)
        self.frames = [int(f) for f in self.frames]
        n = len(self.actors)
        if self.poses.shape != (len(self.frames), n, N_DOFS) or not self.frames:
            raise ExportError(f"{self.name}: poses must be (T={len(self.frames)} >= 1, n_actors={n}, {N_DOFS}), "
                              f"got {self.poses.shape}")
        if not np.all(np.isfinite(self.poses)):
            raise ExportError(f"{self.name}: poses contain NaN or inf")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ExportError(f"{self.name}: fps must be a positive number, got {self.fps!r}")
        if self.joints is not None:
            self.joints = np.asarray(self.joints, dtype=np.float64)
            if self.joints.shape != (len(self.frames), n, N_JOINTS, 3):
                raise ExportError(f"{self.name}: joints must be {(len(self.frames), n, N_JOINTS, 3)}, got {self.joints.shape}")
        if self.markers is not None:
            self.markers = np.asarray(self.markers, dtype=np.float64)
            self.marker_names = tuple(self.marker_names)
            if self.markers.shape != (len(self.frames), n, len(self.marker_names), 3):
                raise ExportError(f"{self.name}: markers must be {(len(self.frames), n, len(self.marker_names), 3)}, "
                                  f"got {self.markers.shape}")

    @property
    def n_frames(self) -> int:
        return len(self.frames)

    @property
    def actor_names(self) -> list[str]:
        return [a.name for a in self.actors]

    def joint_positions(self) -> np.ndarray:
        """(T, n_actors, 17, 3) metres: the stored joints, else forward kinematics of the poses."""
        if self.joints is not None:
            return self.joints
        return np.stack([forward_kinematics(a.skeleton, self.poses[:, i]).positions for i, a in enumerate(self.actors)], 1)


# ----------------------------------------------------------------------------- sources


def motion_from_run(run: "Run | str | os.PathLike", sequence: "Sequence | str | os.PathLike | None" = None, *,
                    markers: bool = True) -> Motion:
    """The motion of a finished run: its poses on the sequence's actors (``actors/``), at the
    sequence's frame rate. ``sequence`` defaults to the folder recorded in ``run.json``.

    With ``markers``, each actor's 38 marker sites (``Actor.markers``) on the run's surface:
    the run's own vertices when they are in the actor's topology (``vertices/<actor>.npy``
    without a faces file), else the actor skinned at the run's poses (``Actor.skin``)."""
    from .run import Run, RunError
    from .sequence import Sequence
    from .sequence_meta import SequenceError

    if not isinstance(run, Run):
        p = Path(run)
        try:
            run = Run.open(p)
        except RunError as exc:
            if (p / "meta.json").is_file():
                raise ExportError(f"{p}: is a sequence folder, not a run; export its ground truth instead "
                                  "(--ground-truth, motion_from_ground_truth)") from None
            raise ExportError(str(exc)) from None
    if sequence is None:
        sequence = run.meta.sequence
        where = f"the sequence recorded in {run.path / 'run.json'}"
    else:
        where = "the sequence"
    if not isinstance(sequence, Sequence):
        try:
            sequence = Sequence.open(sequence, check=False)
        except SequenceError as exc:
            raise ExportError(f"{where} cannot be opened ({exc}); name it with --sequence (sequence=...)") from None
    seq = sequence
    if list(seq.actor_names) != list(run.meta.actors):
        raise ExportError(f"{run.path}: run actors {run.meta.actors} differ from the actors {list(seq.actor_names)} of "
                          f"{seq.path}; is it the run's sequence?")
    if run.meta.frames[-1] >= seq.n_frames:
        raise ExportError(f"{run.path}: run frames go to {run.meta.frames[-1]}, {seq.path} has {seq.n_frames} frames")
    try:
        actors = seq.actors
    except SequenceError as exc:
        raise ExportError(str(exc)) from None
    mk, note = None, "markers were not asked for"
    if markers:
        missing = [a.name for a in actors if a.markers is None]
        if missing:
            note = f"the actors {missing} of {seq.path / 'actors'} have no marker sites"
        else:
            out = []
            for i, a in enumerate(actors):
                v = run.vertices(a.name)
                if v is None or run.faces(a.name) is not None or v.shape[1] != a.n_vertices:
                    v = a.skin(run.poses[:, i])
                out.append(a.markers.positions(v, a.faces))
            mk, note = np.stack(out, 1), "the actors' marker sites on the run's surface"
    return Motion(name=f"{run.tracker} on {seq.name}", actors=actors, poses=run.poses, frames=run.frames,
                  fps=float(seq.fps), markers=mk, marker_note=note,
                  extra={"source": "run", "run": str(run.path), "tracker": run.tracker, "sequence": str(seq.path)})


def motion_from_ground_truth(sequence: "Sequence | str | os.PathLike") -> Motion:
    """The ground truth of a sequence: ``gt/frames`` poses on the sequence's actors, the stored
    joints, and the stored markers (named by ``gt/markers.json``) where the frames have them."""
    from .sequence import Sequence
    from .sequence_meta import SequenceError

    if not isinstance(sequence, Sequence) and (Path(sequence) / "run.json").is_file():
        raise ExportError(f"{sequence}: is a run folder, not a sequence; export it without --ground-truth "
                          "(motion_from_run)")
    try:
        seq = sequence if isinstance(sequence, Sequence) else Sequence.open(sequence, check=False)
    except SequenceError as exc:
        raise ExportError(str(exc)) from None
    if not seq.meta.has_ground_truth or not seq.has_stream("gt/frames"):
        raise ExportError(f"{seq.path}: the sequence has no ground truth (meta.json has_ground_truth is false or "
                          "gt/frames is not a stream); export a tracker's run of it instead")
    try:
        poses, joints, actors = seq.gt.poses(), seq.gt.joints(), seq.actors
        first = seq.gt.frame_arrays(0)
        mk, names, note = None, MARKER_NAMES, f"{seq.gt.frame_path(0)} holds no markers"
        if "markers" in first:
            mk, names, note = seq.gt.markers(), seq.gt.marker_names, "the ground-truth markers"
    except SequenceError as exc:
        raise ExportError(str(exc)) from None
    return Motion(name=seq.name, actors=actors, poses=poses, frames=list(range(seq.n_frames)), fps=float(seq.fps),
                  joints=joints, markers=mk, marker_names=names, marker_note=note,
                  extra={"source": "ground truth", "sequence": str(seq.path)})


# ----------------------------------------------------------------------------- BVH


def bvh_channels(joint: str) -> tuple[tuple[str, str], ...]:
    """The three rotation channels of ``joint`` in BVH axes: ``(channel, DOF name or "")`` in
    file order. The joint's DOFs come first, in pose-vector order (so the file's intrinsic
    product equals the suite's), each on the BVH axis of its suite axis; unused axes follow
    with an empty DOF name (always 0)."""
    out, used = [], set()
    for d in DOFS:
        if d.joint == joint and d.kind == "r":
            axis = SUITE_TO_BVH @ np.asarray(d.axis)
            k = int(np.argmax(np.abs(axis)))
            if k in used:  # pragma: no cover - no joint of the skeleton has two DOFs on one axis
                raise ExportError(f"joint {joint}: two DOFs about one axis cannot be written as BVH channels")
            used.add(k)
            out.append((_AXIS_CHANNEL[k], d.name))
    out += [(_AXIS_CHANNEL[k], "") for k in range(3) if k not in used]
    return tuple(out)


def _bvh_sign(dof: str) -> float:
    return float(np.sum(SUITE_TO_BVH @ np.asarray(DOFS[DOF_NAMES.index(dof)].axis)))


def _end_offset(skeleton: Skeleton, j: int) -> np.ndarray:
    for site, parent in END_SITES.items():
        if parent == JOINTS[j] and site in skeleton.end_sites:
            return skeleton.end_sites[site] - skeleton.rest_joints[j]
    p = PARENTS[j]  # no end site stored: 10 cm on along the bone into the joint
    d = skeleton.rest_joints[j] - skeleton.rest_joints[p]
    return 0.1 * d / max(np.linalg.norm(d), 1e-9)


def bvh_text(skeleton: Skeleton, poses: np.ndarray, fps: float, *, units: str = "cm") -> str:
    """A BVH file of one actor: the suite's 17 joints by name and hierarchy (root ``pelvis``),
    rest offsets from ``skeleton`` in ``units`` ("cm" or "m"), axes Y up with the person facing
    -Z at rest (:data:`SUITE_TO_BVH`), End Sites at the head top, fingertips and toes. The root
    has OFFSET 0 and six channels (its world position, then rotations); every other joint three
    rotation channels (:func:`bvh_channels`: each DOF angle in degrees on its own channel, so
    the file reproduces the suite's forward kinematics exactly). Frame Time is ``1 / fps``."""
    if units not in BVH_UNITS:
        raise ExportError(f"BVH units must be one of {list(BVH_UNITS)}, got {units!r}")
    if not (np.isfinite(fps) and fps > 0):
        raise ExportError(f"fps must be a positive number, got {fps!r}")
    scale = BVH_UNITS[units]
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, N_DOFS)
    off = skeleton.offsets @ SUITE_TO_BVH.T * scale
    children = {j: [c for c in range(N_JOINTS) if PARENTS[c] == j] for j in range(N_JOINTS)}
    lines = ["HIERARCHY"]
    columns = []  # per motion column: (kind, index, sign)
    nd = 6 if units == "cm" else 8  # lengths to 0.01 um either way

    def fmt(v) -> str:
        return " ".join(f"{round(float(x), nd) + 0.0:.{nd}f}" for x in v)  # + 0.0: no "-0.000000"

    def emit(j: int, depth: int) -> None:
        ind = "\t" * depth
        chans = bvh_channels(JOINTS[j])
        lines.append(f"{ind}{'ROOT' if PARENTS[j] < 0 else 'JOINT'} {JOINTS[j]}")
        lines.append(f"{ind}{{")
        names = [c for c, _ in chans]
        if PARENTS[j] < 0:
            lines.append(f"{ind}\tOFFSET {fmt([0.0, 0.0, 0.0])}")
            lines.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition " + " ".join(names))
            columns.extend(("pos", k, 1.0) for k in range(3))
        else:
            lines.append(f"{ind}\tOFFSET {fmt(off[j])}")
            lines.append(f"{ind}\tCHANNELS 3 " + " ".join(names))
        for _, dof in chans:
            columns.append(("dof", DOF_NAMES.index(dof), _bvh_sign(dof)) if dof else ("zero", 0, 0.0))
        for c in children[j]:
            emit(c, depth + 1)
        if not children[j]:
            e = SUITE_TO_BVH @ _end_offset(skeleton, j) * scale
            lines.extend([f"{ind}\tEnd Site", f"{ind}\t{{", f"{ind}\t\tOFFSET {fmt(e)}", f"{ind}\t}}"])
        lines.append(f"{ind}}}")

    emit(0, 0)
    root = poses[:, :3] @ SUITE_TO_BVH.T * scale
    motion = np.empty((len(poses), len(columns)))
    for c, (kind, k, sign) in enumerate(columns):
        motion[:, c] = root[:, k] if kind == "pos" else np.degrees(sign * poses[:, k]) if kind == "dof" else 0.0
    lines += ["MOTION", f"Frames: {len(poses)}", f"Frame Time: {1.0 / fps:.10f}"]
    digits = [nd if kind == "pos" else 6 for kind, _, _ in columns]
    for c, d in enumerate(digits):
        motion[:, c] = np.round(motion[:, c], d) + 0.0  # + 0.0: no "-0.000000"
    lines += [" ".join(f"{v:.{d}f}" for v, d in zip(row, digits)) for row in motion]
    return "\n".join(lines) + "\n"


def write_bvh(path: str | os.PathLike, skeleton: Skeleton, poses: np.ndarray, fps: float, *, units: str = "cm") -> Path:
    """Write :func:`bvh_text` to ``path`` atomically."""
    return atomic_write_text(path, bvh_text(skeleton, poses, fps, units=units))


# ----------------------------------------------------------------------------- glTF


def _pad4(b: bytes, fill: bytes = b"\0") -> bytes:
    return b + fill * ((4 - len(b) % 4) % 4)


def gltf_bytes(motion: Motion) -> bytes:
    """A binary glTF 2.0 (.glb) of every actor of ``motion``, skinned and animated.

    Axes and units are glTF's: metres, Y up, the people facing +Z at rest
    (:data:`SUITE_TO_GLTF`). Per actor: a root node named by the actor, holding a mesh node
    ``<actor>:body`` (the actor's rest mesh with NORMAL, JOINTS_0 / WEIGHTS_0 = its four largest
    skinning weights, renormalised, and one material colour per actor) and the joint nodes
    ``<actor>:<joint>`` (the suite's hierarchy; rest translation = the bone offset, rest rotation
    identity, i.e. the T-pose of the bind); a skin with those 17 joints (in ``JOINTS`` order) and
    inverse bind matrices (translations by minus the rest joint positions). One animation,
    named by ``motion.name``: per frame ``k`` at time ``k / fps`` s (LINEAR), every joint's
    local rotation and the pelvis's translation. ``asset.extras`` gives the sequence frames
    and fps.

    Viewers (and Blender) skin linearly (LBS), the suite by dual quaternions by default, so
    at bent joints the surface differs slightly; the joint transforms are exact (float32).
    Blender's importer (File > Import > glTF 2.0, not tested here) turns Y up into its Z up,
    makes one armature per skin with bones named ``<actor>:<joint>`` and the animation an
    action; it turns key times into frames at the scene's frame rate, so set the scene to
    ``fps`` (a new Blender scene has 24). The run's own refined surface (``vertices/``) is not
    exported.
    """
    from .geometry import vertex_normals

    T = motion.n_frames
    G = SUITE_TO_GLTF
    blobs: list[bytes] = []
    views: list[dict] = []
    accessors: list[dict] = []
    offset = 0

    def add(arr: np.ndarray, ctype: int, typ: str, count: int, *, minmax: bool = False, target: int | None = None) -> int:
        nonlocal offset
        b = np.ascontiguousarray(arr).tobytes()
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(b)}
        if target is not None:
            view["target"] = target
        views.append(view)
        blobs.append(_pad4(b))
        offset += len(blobs[-1])
        acc = {"bufferView": len(views) - 1, "componentType": ctype, "count": count, "type": typ}
        if minmax:
            a = np.asarray(arr, dtype=np.float64).reshape(count, -1)
            acc["min"], acc["max"] = a.min(0).tolist(), a.max(0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    times = add((np.arange(T) / motion.fps).astype(np.float32), 5126, "SCALAR", T, minmax=True)
    nodes: list[dict] = []
    meshes, skins, materials, samplers, channels, roots = [], [], [], [], [], []
    for i, actor in enumerate(motion.actors):
        sk = actor.skeleton
        posed = forward_kinematics(sk, motion.poses[:, i])
        # mesh
        pos = (actor.vertices @ G.T).astype(np.float32)
        nrm = vertex_normals(actor.vertices, actor.faces)
        nrm[np.linalg.norm(nrm, axis=1) < 0.5] = (0.0, 0.0, 1.0)  # unreferenced vertices: any unit normal
        nrm = (nrm @ G.T).astype(np.float32)
        k = min(4, N_JOINTS)
        idx = np.argsort(-actor.weights, 1, kind="stable")[:, :k]
        w = np.take_along_axis(actor.weights, idx, 1)
        w = (w / w.sum(1, keepdims=True)).astype(np.float32)
        idx = np.where(w > 0, idx, 0).astype(np.uint8)
        prim = {"attributes": {"POSITION": add(pos, 5126, "VEC3", len(pos), minmax=True, target=34962),
                               "NORMAL": add(nrm, 5126, "VEC3", len(nrm), target=34962),
                               "JOINTS_0": add(idx, 5121, "VEC4", len(idx), target=34962),
                               "WEIGHTS_0": add(w, 5126, "VEC4", len(w), target=34962)},
                "indices": add(actor.faces.astype(np.uint32).reshape(-1), 5125, "SCALAR", actor.faces.size, target=34963),
                "material": i}
        meshes.append({"name": f"{actor.name}:body", "primitives": [prim]})
        materials.append({"name": f"{actor.name}", "doubleSided": False,
                          "pbrMetallicRoughness": {"baseColorFactor": list(_COLOURS[i % len(_COLOURS)]),
                                                   "metallicFactor": 0.0, "roughnessFactor": 0.8}})
        ibm = np.tile(np.eye(4), (N_JOINTS, 1, 1))
        ibm[:, :3, 3] = -(sk.rest_joints @ G.T)
        ibm_acc = add(ibm.transpose(0, 2, 1).astype(np.float32), 5126, "MAT4", N_JOINTS)  # column-major
        # nodes: actor root, mesh node, joints
        root = len(nodes)
        first_joint = root + 2
        nodes.append({"name": actor.name, "children": [root + 1, first_joint]})
        nodes.append({"name": f"{actor.name}:body", "mesh": i, "skin": i})
        rest_off = sk.offsets @ G.T
        for j, jn in enumerate(JOINTS):
            n = {"name": f"{actor.name}:{jn}", "translation": rest_off[j].tolist()}
            kids = [first_joint + c for c in range(N_JOINTS) if PARENTS[c] == j]
            if kids:
                n["children"] = kids
            nodes.append(n)
        skins.append({"name": actor.name, "joints": list(range(first_joint, first_joint + N_JOINTS)),
                      "inverseBindMatrices": ibm_acc, "skeleton": first_joint})
        roots.append(root)
        # animation: local rotations R_parent^T R_joint, in glTF axes, as (x, y, z, w)
        R = posed.rotations
        par = np.array([max(p, 0) for p in PARENTS])
        local = np.where(np.array(PARENTS)[None, :, None, None] < 0, R, np.swapaxes(R[:, par], -1, -2) @ R)
        q = matrix_to_quaternion(G @ local @ G.T)  # (T, 17, 4) w, x, y, z
        for t in range(1, T):  # the shorter way between keys
            q[t] *= np.where(np.sum(q[t] * q[t - 1], -1, keepdims=True) < 0, -1.0, 1.0)
        q = q[..., [1, 2, 3, 0]].astype(np.float32)
        for j in range(N_JOINTS):
            samplers.append({"input": times, "output": add(q[:, j], 5126, "VEC4", T), "interpolation": "LINEAR"})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": first_joint + j, "path": "rotation"}})
        trans = (posed.positions[:, 0] @ G.T).astype(np.float32)
        samplers.append({"input": times, "output": add(trans, 5126, "VEC3", T), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": first_joint, "path": "translation"}})
    binary = b"".join(blobs)
    doc = {
        "asset": {"version": "2.0", "generator": "mhhi.export",
                  "extras": {"source": motion.name, "fps": motion.fps, "frames": motion.frames,
                             "actors": motion.actor_names, "axes": "glTF: metres, Y up, people facing +Z at rest"}},
        "scene": 0,
        "scenes": [{"name": motion.name, "nodes": roots}],
        "nodes": nodes, "meshes": meshes, "materials": materials, "skins": skins,
        "animations": [{"name": motion.name, "samplers": samplers, "channels": channels}],
        "accessors": accessors, "bufferViews": views, "buffers": [{"byteLength": len(binary)}],
    }
    js = _pad4(json.dumps(doc, separators=(",", ":")).encode("utf-8"), b" ")
    head = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(binary))
    return head + struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(binary), 0x004E4942) + binary


def write_gltf(path: str | os.PathLike, motion: Motion) -> Path:
    """Write :func:`gltf_bytes` to ``path`` atomically."""
    return atomic_write_bytes(path, gltf_bytes(motion))


# ----------------------------------------------------------------------------- C3D


def write_c3d(path: str | os.PathLike, motion: Motion) -> Path:
    """Write the markers of ``motion`` as a C3D file (with ``ezc3d``), atomically.

    Points ``<actor>:<marker>`` (actor-major, marker order of ``motion.marker_names``) in
    millimetres, the suite's world axes (Z up), float storage (POINT:SCALE -1), POINT:RATE =
    fps, the header's first frame = the first sequence frame; a missing marker (NaN) has
    residual -1. SUBJECTS:NAMES / LABEL_PREFIXES name the actors (Vicon's convention)."""
    if motion.markers is None:
        raise ExportError(f"{motion.name}: no markers to write as C3D ({motion.marker_note})")
    try:
        import ezc3d
    except ImportError:  # pragma: no cover - a dependency of the suite
        raise ExportError("C3D export needs the ezc3d package (pip install ezc3d)") from None
    T, N, M = motion.markers.shape[:3]
    labels = [f"{a}:{m}" for a in motion.actor_names for m in motion.marker_names]
    xyz = motion.markers.reshape(T, N * M, 3).transpose(2, 1, 0) * 1000.0  # (3, P, T) mm
    missing = ~np.all(np.isfinite(xyz), axis=0)
    pts = np.ones((4, N * M, T))
    pts[:3] = xyz
    pts[:3, missing] = np.nan
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(motion.fps)]
    c["parameters"]["POINT"]["LABELS"]["value"] = labels
    c["parameters"]["POINT"]["DESCRIPTIONS"]["value"] = [motion.marker_note[:64]] * len(labels)
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c.add_parameter("SUBJECTS", "NAMES", list(motion.actor_names))
    c.add_parameter("SUBJECTS", "LABEL_PREFIXES", [f"{a}:" for a in motion.actor_names])
    c.add_parameter("SUBJECTS", "USES_PREFIXES", [1])
    c["data"]["points"] = pts
    c["data"]["meta_points"] = {"residuals": np.where(missing, -1.0, 0.0)[None],
                                "camera_masks": np.zeros((7, N * M, T), dtype=bool)}
    c["header"]["points"]["first_frame"] = int(motion.frames[0])
    target = Path(path)
    with atomic_path(target) as tmp:
        named = tmp.with_name(tmp.name + ".c3d")  # ezc3d appends .c3d to other names
        try:
            c.write(str(named))
            os.replace(named, tmp)
        finally:
            if named.exists():
                named.unlink()
    return target


# ----------------------------------------------------------------------------- CSV


def joints_table(motion: Motion) -> str:
    """CSV ``frame,actor,joint,x_mm,y_mm,z_mm``: world joint positions (suite axes, Z up) in
    millimetres, 4 decimals, one row per frame, actor and joint (``JOINTS`` order)."""
    J = motion.joint_positions() * 1000.0
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "actor", "joint", "x_mm", "y_mm", "z_mm"])
    for t, f in enumerate(motion.frames):
        for i, a in enumerate(motion.actor_names):
            for j, jn in enumerate(JOINTS):
                w.writerow([f, a, jn, *(f"{v:.4f}" for v in J[t, i, j])])
    return buf.getvalue()


def poses_table(motion: Motion) -> str:
    """CSV ``frame,actor,dof,value,unit``: the pose vectors, one row per frame, actor and DOF
    (``DOFS`` order); ``value`` as stored (metres for the pelvis position, radians otherwise,
    ``unit`` says which), 12 significant digits."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "actor", "dof", "value", "unit"])
    units = ["m" if d.kind == "t" else "rad" for d in DOFS]
    for t, f in enumerate(motion.frames):
        for i, a in enumerate(motion.actor_names):
            for k, d in enumerate(DOFS):
                w.writerow([f, a, d.name, f"{motion.poses[t, i, k]:.12g}", units[k]])
    return buf.getvalue()


def write_csv(folder: str | os.PathLike, motion: Motion) -> list[Path]:
    """Write ``joints.csv`` (:func:`joints_table`) and ``poses.csv`` (:func:`poses_table`)."""
    folder = Path(folder)
    return [atomic_write_text(folder / "joints.csv", joints_table(motion)),
            atomic_write_text(folder / "poses.csv", poses_table(motion))]


# ----------------------------------------------------------------------------- folder


def export_files(motion: Motion, fmt: str) -> list[str]:
    """Names of the files :func:`export_motion` writes for ``fmt``."""
    if fmt not in FORMATS:
        raise ExportError(f"unknown export format {fmt!r}; choose one of {', '.join(FORMATS)}")
    return {"bvh": [f"{a}.bvh" for a in motion.actor_names], "gltf": ["motion.glb"], "c3d": ["markers.c3d"],
            "csv": ["joints.csv", "poses.csv"]}[fmt]


def export_motion(motion: Motion, fmt: str, out: str | os.PathLike, *, overwrite: bool = False,
                  bvh_units: str = "cm") -> list[Path]:
    """Write ``motion`` in format ``fmt`` (:data:`FORMATS`) into folder ``out`` (created);
    returns the files written. Refuses files that exist unless ``overwrite``; checks
    everything (format, units, markers, existing files) before writing anything."""
    names = export_files(motion, fmt)
    if bvh_units not in BVH_UNITS:
        raise ExportError(f"BVH units must be one of {list(BVH_UNITS)}, got {bvh_units!r}")
    if fmt == "c3d" and motion.markers is None:
        raise ExportError(f"{motion.name}: no markers to write as C3D ({motion.marker_note})")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExportError(f"{out}: exists and is not a folder")
    if not overwrite:
        there = [str(out / n) for n in names if (out / n).exists()]
        if there:
            raise ExportError(f"{there[0]}: already exists; pass --overwrite (overwrite=True) to replace it")
    out.mkdir(parents=True, exist_ok=True)
    if fmt == "bvh":
        return [write_bvh(out / n, a.skeleton, motion.poses[:, i], motion.fps, units=bvh_units)
                for i, (a, n) in enumerate(zip(motion.actors, names))]
    if fmt == "gltf":
        return [write_gltf(out / names[0], motion)]
    if fmt == "c3d":
        return [write_c3d(out / names[0], motion)]
    return write_csv(out, motion)
