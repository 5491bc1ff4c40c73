"""Rest-pose body meshes: signed-distance body -> marching cubes -> decimation -> topology gates.

:func:`build_body_mesh` samples :func:`mhhi.synth.actors.body_sdf.body_sdf` on a 4 mm block-sparse grid,
extracts the zero level set with ``skimage.measure.marching_cubes`` (tiny floating fragments,
if any, are dropped), decimates it with ``fast_simplification`` (aggressiveness 3: the default 7
left slivers and non-manifold edges here) to about 2/3 of the target, then splits long edges
near the bending joints (midpoints projected back onto the surface) with Delaunay edge flips,
so that elbows and knees keep rings of vertices (plain quadric decimation leaves 5-13 cm
triangles along the limbs), and repairs needle and cap slivers (the remeshing operations are
:mod:`mhhi.synth.actors.remesh`). Every result passes the gates of :func:`mesh_gates`: closed
two-manifold with consistent outward winding, positive volume, Euler characteristic 2 (genus
0: on a coarser grid touching fingers close a handle while the mesh is still "watertight"),
one connected component, no degenerate faces, face count 5k..20k, top at the skeleton's
stature, soles on z = 0 and every joint centre inside. A failed gate is retried (another
decimation target, then a grid shifted by a fraction of a voxel) and finally raised as a
:class:`BodyMeshError` naming the gate and the shape.

:func:`build_body` adds bone-heat skinning weights (:mod:`mhhi.synth.actors.bone_heat`) in the same call.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import fast_simplification
import numpy as np
from skimage.measure import marching_cubes

from mhhi.geometry import connected_components, mesh_volume, winding_numbers
from mhhi.skeleton import Skeleton
from mhhi.synth.actors.body_sdf import body_sdf
from mhhi.synth.actors.proportions import ShapeParams
from mhhi.synth.actors.remesh import MIN_ANGLE, clean, delaunay_flips, face_angles, repair_slivers, split_long_edges
from mhhi.synth.actors.sdf import BodySDF, sample_grid

MIN_FACES, MAX_FACES = 5000, 20000
#: Decimation keeps this fraction of the target faces; splitting edges longer than MAX_EDGE
#: (metres, for a 1.75 m body) adds the rest, so limbs keep rings of vertices at the joints.
DECIMATE_FRACTION = 0.66
MAX_EDGE = 0.02
#: ... within BEND_RADIUS of a bending joint; elsewhere edges may reach MAX_EDGE_FAR.
BEND_RADIUS = 0.09
MAX_EDGE_FAR = 0.045
#: Decimation aggressiveness of ``fast_simplification`` (7 left slivers / non-manifold edges).
AGGRESSIVENESS = 3


class BodyMeshError(RuntimeError):
    """A generated body failed a topology or geometry gate after all retries."""


@dataclass
class BuildInfo:
    """What :func:`build_body_mesh` did (``return_info=True``).

    attempts : number of decimation/meshing attempts (1 = no retry).
    failures : the gate failures of the attempts that were retried, in order.
    n_samples : exact field evaluations; mc_faces : faces before decimation.
    dropped_fragments : tiny marching-cubes components removed before decimation.
    timings : seconds per stage of the last attempt ('sdf', 'grid', 'mc', 'decimate', 'gates').
    sdf : the signed-distance body the mesh was built from.
    tags : (V,) int64, joint tag of the primitive nearest to each final vertex (the bone its
        flesh belongs to); pass as ``bone_hint`` to :func:`mhhi.synth.actors.bone_heat.skinning_weights`.
    """

    attempts: int = 0
    failures: list[str] = field(default_factory=list)
    n_samples: int = 0
    mc_faces: int = 0
    dropped_fragments: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    sdf: BodySDF | None = None
    tags: np.ndarray | None = None


# ----------------------------------------------------------------------------- gates


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Volume enclosed by a closed triangle mesh, m^3 (positive for outward winding)."""
    return float(mesh_volume(vertices, faces))


def mesh_gates(vertices: np.ndarray, faces: np.ndarray, skeleton: Skeleton | None = None) -> dict[str, str]:
    """Check the topology (and, given a skeleton, geometry) gates of a body mesh.

    Returns
    -------
    dict gate name -> reason, for the failed gates only (empty when all pass). Gates:
    ``degenerate`` (repeated indices, zero area or an angle below ``MIN_ANGLE`` degrees), ``watertight`` (every edge in exactly
    two faces), ``winding`` (every directed edge once), ``volume`` (positive), ``euler``
    (V - E + F = 2), ``components`` (one), ``face_count`` (5k..20k), and with a skeleton
    ``stature`` (top within 1%), ``floor`` (min z within 2 mm of 0), ``joints_inside``.
    """
    fail: dict[str, str] = {}
    V, F = len(vertices), len(faces)
    if F == 0:
        return {"face_count": "no faces"}
    rep = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n_deg = int((rep | (area2 <= 1e-12) | (face_angles(vertices, faces).min(1) < MIN_ANGLE)).sum())
    if n_deg:
        fail["degenerate"] = f"{n_deg} degenerate faces (repeated corner, zero area or an angle < {MIN_ANGLE} deg)"
    d = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    und = np.sort(d, axis=1)
    _, cnt = np.unique(und[:, 0] * V + und[:, 1], return_counts=True)
    if np.any(cnt != 2):
        fail["watertight"] = f"{int((cnt == 1).sum())} boundary edges, {int((cnt > 2).sum())} non-manifold edges"
    _, dcnt = np.unique(d[:, 0] * V + d[:, 1], return_counts=True)
    if np.any(dcnt != 1):
        fail["winding"] = f"{int((dcnt != 1).sum())} directed edges repeated (inconsistent winding)"
    vol = signed_volume(vertices, faces)
    if not vol > 0:
        fail["volume"] = f"signed volume {vol:.4g} m^3 is not positive"
    used = np.unique(faces)
    chi = len(used) - len(cnt) + F
    if chi != 2:
        fail["euler"] = f"Euler characteristic {chi} (genus {(2 - chi) / 2:g} if closed), expected 2"
    n_comp, lab = connected_components(faces, V)
    n_comp = len(np.unique(lab[used]))
    if n_comp != 1:
        fail["components"] = f"{n_comp} connected components"
    if not (MIN_FACES <= F <= MAX_FACES):
        fail["face_count"] = f"{F} faces, expected {MIN_FACES}..{MAX_FACES}"
    if skeleton is not None:
        h = skeleton.stature()
        top = float(vertices[:, 2].max())
        if abs(top - h) > 0.01 * h:
            fail["stature"] = f"top z {top:.4f} m vs stature {h:.4f} m (more than 1% off)"
        lo = float(vertices[:, 2].min())
        if abs(lo) > 0.002:
            fail["floor"] = f"lowest z {lo * 1000:.1f} mm, expected within 2 mm of 0"
        if "watertight" not in fail and "winding" not in fail:
            w = winding_numbers(vertices, faces, skeleton.rest_joints)
            out = np.flatnonzero(w < 0.5)
            if len(out):
                from mhhi.skeleton import JOINTS

                fail["joints_inside"] = "joints outside the body: " + ", ".join(JOINTS[i] for i in out)
    return fail


_BEND_JOINTS = ("neck", "shoulder_l", "elbow_l", "wrist_l", "shoulder_r", "elbow_r", "wrist_r",
                "hip_l", "knee_l", "ankle_l", "hip_r", "knee_r", "ankle_r")


def _bend_centres(skeleton: Skeleton) -> np.ndarray:
    """Centres of the joints where limbs and neck bend sharply, (13, 3)."""
    from mhhi.skeleton import JOINTS

    return skeleton.rest_joints[[JOINTS.index(n) for n in _BEND_JOINTS]]


def _drop_fragments(vertices, faces, min_fraction=0.005):
    """Remove marching-cubes components holding less than ``min_fraction`` of the faces."""
    n, lab = connected_components(faces, len(vertices))
    if n <= 1:
        return vertices, faces, 0
    flab = lab[faces[:, 0]]
    sizes = np.bincount(flab, minlength=n)
    keep = sizes[flab] >= min_fraction * len(faces)
    dropped = int((sizes[sizes > 0] < min_fraction * len(faces)).sum())
    v, f = clean(vertices, faces[keep])
    return v, f, dropped


def _marching_cubes(sdf: BodySDF, voxel: float, shift: np.ndarray, info: BuildInfo, timings: dict):
    t0 = time.perf_counter()
    grid = sample_grid(sdf, voxel, shift=shift)
    t1 = time.perf_counter()
    v, f, _, _ = marching_cubes(grid.volume, 0.0, spacing=(voxel,) * 3, mask=grid.refined,
                                allow_degenerate=False)
    v = v.astype(np.float64) + grid.origin
    f = f.astype(np.int64)
    if signed_volume(v, f) < 0:
        f = f[:, ::-1].copy()
    v, f, dropped = _drop_fragments(v, f)
    timings["grid"] = t1 - t0
    timings["mc"] = time.perf_counter() - t1
    info.n_samples = grid.n_samples
    info.mc_faces = len(f)
    info.dropped_fragments += dropped
    return v, f


def build_body_mesh(
    skeleton: Skeleton,
    shape: ShapeParams,
    rng: np.random.Generator,
    *,
    voxel: float = 0.004,
    target_faces: int = 15000,
    max_attempts: int = 6,
    return_info: bool = False,
):
    """A watertight, genus-0 rest-pose body mesh of ``skeleton`` with girths from ``shape``.

    Parameters
    ----------
    skeleton : rest skeleton (T-pose, soles on z = 0), e.g. ``skeleton_from_shape(shape)``.
    shape : body shape parameters (``build``, ``femininity`` shape the flesh).
    rng : explicit generator for the seeded small variations of :func:`body_sdf`.
    voxel : grid spacing of the signed-distance samples, metres (hands need about 4 mm).
    target_faces : approximate face count, within 5000..20000 (the result lies within about
        +-10%: decimation to 2/3 of it, then splitting of long edges near the joints).
    max_attempts : meshing attempts before :class:`BodyMeshError` is raised.
    return_info : also return a :class:`BuildInfo`.

    Returns
    -------
    vertices : (V, 3) float64, metres, rest pose.
    faces : (F, 3) int64, counter-clockwise seen from outside.
    info : :class:`BuildInfo`, only with ``return_info=True``.
    """
    if not (MIN_FACES <= target_faces <= MAX_FACES):
        raise ValueError(f"build_body_mesh: target_faces must lie in [{MIN_FACES}, {MAX_FACES}], got {target_faces}")
    if max_attempts < 1:
        raise ValueError(f"build_body_mesh: max_attempts must be >= 1, got {max_attempts}")
    info = BuildInfo()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    sdf = body_sdf(skeleton, shape, rng)
    info.sdf = sdf
    timings["sdf"] = time.perf_counter() - t0
    shifts = [np.zeros(3), np.array([0.5, 0.5, 0.0]), np.array([0.25, 0.75, 0.0]), np.array([0.75, 0.25, 0.0])]
    mc = None
    n_shift = 0
    target = target_faces
    fail: dict[str, str] = {}
    for attempt in range(max_attempts):
        info.attempts = attempt + 1
        if mc is None:
            mc = _marching_cubes(sdf, voxel, shifts[n_shift % len(shifts)] * voxel, info, timings)
        v0, f0 = mc
        t1 = time.perf_counter()
        reduction = 1.0 - max(DECIMATE_FRACTION * target, MIN_FACES + 100) / len(f0)
        if reduction > 0:
            v, f = fast_simplification.simplify(v0, f0, reduction, agg=AGGRESSIVENESS)
        else:
            v, f = v0, f0
        v, f = clean(v, f)
        scale = skeleton.stature() / 1.75
        v, f = split_long_edges(sdf, v, f, MAX_EDGE * scale, min(int(1.1 * target), MAX_FACES),
                                 centres=_bend_centres(skeleton),
                                 radius=BEND_RADIUS * scale, far_length=MAX_EDGE_FAR * scale)
        f = delaunay_flips(v, f)
        v, f = repair_slivers(v, f, 0.05 * voxel)
        t2 = time.perf_counter()
        fail = mesh_gates(v, f, skeleton)
        timings["decimate"] = t2 - t1
        timings["gates"] = time.perf_counter() - t2
        if not fail:
            info.timings = timings
            if return_info:
                info.tags = sdf.nearest_tags(v)
            return (v, f, info) if return_info else (v, f)
        info.failures.append("; ".join(f"{k}: {r}" for k, r in fail.items()))
        mc_fail = mesh_gates(v0, f0)
        mc_fail.pop("face_count", None)
        if mc_fail or attempt % 2 == 1:
            # the level set itself is bad (touching parts) or decimation keeps failing: new grid
            n_shift += 1
            mc = None
            target = target_faces
        else:
            target = int(np.clip(round(target_faces * (1.0 - 0.04 * (attempt + 1))), MIN_FACES, MAX_FACES))
    gates = ", ".join(fail)
    raise BodyMeshError(
        f"build_body_mesh: the body failed the gate(s) {gates} after {max_attempts} attempts "
        f"({info.failures[-1]}); shape={shape.to_dict()}, voxel={voxel}, target_faces={target_faces}. "
        "Try another rng seed or a finer voxel."
    )


@dataclass
class Body:
    """A rest-pose body mesh with its skinning weights (see :func:`build_body`).

    vertices : (V, 3) float64, metres; faces : (F, 3) int64, outward winding.
    weights : (V, 17) float64 bone-heat weights (rows sum to 1, at most 4 non-zero).
    parts : (V,) int64 body part of each vertex, ``JOINT_PART[argmax weight]``.
    info : the :class:`BuildInfo` of the mesh.
    """

    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    parts: np.ndarray
    info: BuildInfo


def build_body(
    skeleton: Skeleton,
    shape: ShapeParams,
    rng: np.random.Generator,
    *,
    voxel: float = 0.004,
    target_faces: int = 15000,
    max_influences: int = 4,
) -> Body:
    """:func:`build_body_mesh` plus bone-heat weights seeded by the primitive tags (the bone each
    vertex's flesh belongs to), in one call."""
    from mhhi.synth.actors.bone_heat import skinning_weights
    from mhhi.skeleton import JOINT_PART

    v, f, info = build_body_mesh(skeleton, shape, rng, voxel=voxel, target_faces=target_faces, return_info=True)
    w = skinning_weights(v, f, skeleton, max_influences=max_influences, bone_hint=info.tags)
    return Body(v, f, w, np.asarray(JOINT_PART, dtype=np.int64)[w.argmax(1)], info)
