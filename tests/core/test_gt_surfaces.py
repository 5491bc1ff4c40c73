"""gt/performers and gt/surfaces (docs/format.md): what SequenceWriter writes is what seq.gt reads,
the skinned fallback of frames (and sequences) without stored surfaces, the shape checks, and a
run's optional faces (mhhi.run)."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from conftest import make_capsule_actor
from mhhi.actor import Actor
from mhhi.ground_truth import GT_SURFACES_DIR, check_gt_surfaces
from mhhi.rig import rig_preset
from mhhi.run import Run, RunError, RunWriter
from mhhi.sequence import Sequence
from mhhi.sequence_meta import SequenceError, SequenceMeta
from mhhi.sequence_writer import SequenceWriter
from mhhi.sequence_validate import validate_sequence
from mhhi.skeleton import N_DOFS

N_FRAMES = 3
ACTORS = ("A", "B")


def subdivided(actor: Actor) -> Actor:
    """The same surface in another topology (every triangle split in four): a performer whose
    surface equals the actor's, vertex for vertex on it."""
    v, f, attr = trimesh.remesh.subdivide(actor.vertices, actor.faces, vertex_attributes={"w": actor.weights})
    return Actor(actor.name, actor.skeleton, v, f, attr["w"])


def poses(frame: int, skeleton) -> np.ndarray:
    p = np.stack([skeleton.rest_pose(), skeleton.rest_pose()])
    p[0, 0], p[1, 0] = -0.5 + 0.01 * frame, 0.5
    p[1, 3] = np.pi
    return p


def write_sequence(path, skeleton, *, performers: bool, surface_frames=()):
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name="s", fps=25, n_frames=N_FRAMES, cameras=rig.names, actors=ACTORS, has_ground_truth=True,
                        streams=["images", "gt/frames"])
    w = SequenceWriter(path, meta, rig)
    actors = [make_capsule_actor(skeleton, a) for a in ACTORS]
    perf = [subdivided(a) for a in actors]
    for a, q in zip(actors, perf):
        w.write_actor(a)
        if performers:
            w.write_performer(q)
    for f in range(N_FRAMES):
        for cam in rig:
            w.write_image(cam.name, f, np.zeros((cam.height, cam.width, 3), np.uint8))
        p = poses(f, skeleton)
        w.write_gt_frame(f, poses=p, joints=np.stack([a.joints(x) for a, x in zip(actors, p)]))
        if f in surface_frames:
            # a stored surface differs from the skinned one (a garment 5 mm out), so reads show which was taken
            src = perf if performers else actors
            w.write_gt_surfaces(f, {a.name: a.skin(x) + [0, 0, 0.005] for a, x in zip(src, p)})
    return w, actors, perf


@pytest.fixture(scope="module")
def seqs(tmp_path_factory, skeleton):
    root = tmp_path_factory.mktemp("gts")
    out = {}
    out["perf"] = write_sequence(root / "perf", skeleton, performers=True, surface_frames=(0, 2))
    out["old"] = write_sequence(root / "old", skeleton, performers=False)
    return out


def test_stored_surfaces_read_back_and_other_frames_fall_back_to_the_skinned_performer(seqs, skeleton):
    w, actors, perf = seqs["perf"]
    gt = Sequence.open(w.path).gt
    assert gt.has_performers and gt.surface_frames() == [0, 2]
    assert [w.has_gt_surfaces(f) for f in range(N_FRAMES)] == [True, False, True]
    for i, name in enumerate(ACTORS):
        p = gt.performer(name)
        assert gt.performer(name) is p  # cached
        assert p.n_vertices == perf[i].n_vertices != actors[i].n_vertices
        assert np.array_equal(gt.performer_faces(name), perf[i].faces)
        s = gt.surfaces(None, name)
        assert s.shape == (N_FRAMES, p.n_vertices, 3) and s.dtype == np.float64
        for f in range(N_FRAMES):
            skinned = perf[i].skin(poses(f, skeleton)[i])
            want = skinned + [0, 0, 0.005] if f in (0, 2) else skinned
            np.testing.assert_allclose(s[f], want, atol=1e-6)  # float32 storage: < 1 um
            np.testing.assert_array_equal(gt.surface(f, name), s[f])
        np.testing.assert_array_equal(gt.surfaces([2, 1], i), s[[2, 1]])
    with np.load(w.path / GT_SURFACES_DIR / "000000.npz") as z:
        assert sorted(z.files) == list(ACTORS) and all(z[a].dtype == np.float32 for a in ACTORS)
    rep = validate_sequence(w.path, deep=True)
    assert rep.ok and not rep.warnings, rep.problems  # older validators ignore the new folders


def test_an_old_sequence_has_the_actor_as_performer_and_skins_it_exactly(seqs, skeleton):
    w, actors, _ = seqs["old"]
    seq = Sequence.open(w.path)
    gt = seq.gt
    assert not gt.has_performers and gt.surface_frames() == []
    for i, a in enumerate(seq.actors):
        assert gt.performer(i) is a
        np.testing.assert_array_equal(gt.surfaces(None, a.name), a.skin(np.stack([poses(f, skeleton)[i] for f in range(N_FRAMES)])))


def test_the_writer_checks_actors_shapes_and_values(seqs):
    w, actors, perf = seqs["perf"]
    good = {a: np.zeros((q.n_vertices, 3)) for a, q in zip(ACTORS, perf)}
    with pytest.raises(SequenceError, match=r"surface of actor 'A' must have shape \(\d+, 3\) \(the performer's"):
        w.write_gt_surfaces(1, {**good, "A": np.zeros((actors[0].n_vertices, 3))})  # the actor's topology, not the performer's
    with pytest.raises(SequenceError, match=r"one array per actor \['A', 'B'\], got \['A'\]"):
        w.write_gt_surfaces(1, {"A": good["A"]})
    bad = good["B"].copy()
    bad[3, 1] = np.nan
    with pytest.raises(SequenceError, match="actor 'B' contains NaN"):
        w.write_gt_surfaces(1, {**good, "B": bad})
    with pytest.raises(IndexError, match="frame 7 out of range"):
        w.write_gt_surfaces(7, good)
    assert not w.has_gt_surfaces(1)  # nothing was written
    with pytest.raises(ValueError, match="performer name 'C' is not one of meta.actors"):
        w.write_performer(Actor("C", perf[0].skeleton, perf[0].vertices, perf[0].faces, perf[0].weights))


def test_check_gt_surfaces_is_the_validators_shape_check():
    arrays = {"A": np.zeros((4, 3), np.float32), "B": np.zeros((5, 3), np.float32)}
    check_gt_surfaces(arrays, ACTORS, {"A": 4, "B": None}, "where")
    with pytest.raises(SequenceError, match=r"^where: surface of actor 'B' must have shape \(6, 3\)"):
        check_gt_surfaces(arrays, ACTORS, {"A": 4, "B": 6}, "where")
    with pytest.raises(SequenceError, match="dtype int64, expected float"):
        check_gt_surfaces({**arrays, "A": np.zeros((4, 3), np.int64)}, ACTORS, {}, "where")


def test_a_run_stores_faces_for_a_surface_of_another_topology(seqs, tmp_path):
    w, actors, perf = seqs["perf"]
    seq = Sequence.open(w.path)
    p = seq.gt.poses()
    verts = {a: seq.gt.surfaces(None, a) for a in ACTORS}
    faces = {a: seq.gt.performer_faces(a) for a in ACTORS}
    run = RunWriter(tmp_path / "r1", tracker="t", params={}, sequence=seq, frames=range(N_FRAMES)).finalize(
        p, vertices=verts, faces=faces)
    assert run.meta.format_version == 2
    for i, a in enumerate(ACTORS):
        f = run.faces(a)
        assert f.dtype == np.int64 and np.array_equal(f, perf[i].faces)
        assert np.load(run.path / "vertices" / f"{a}.faces.npy").dtype == np.int32
        v, f2 = run.mesh(a, seq.actor(a))
        assert np.array_equal(f2, f) and np.allclose(v, verts[a], atol=1e-6)
    # vertices of the actor's topology need no faces; without vertices the mesh is the skinned actor
    run2 = RunWriter(tmp_path / "r2", tracker="t", params={}, sequence=seq, frames=range(N_FRAMES)).finalize(p)
    assert run2.faces("A") is None
    v, f = run2.mesh("A", seq.actor("A"))
    assert np.array_equal(f, actors[0].faces) and np.allclose(v, actors[0].skin(p[:, 0]))
    # another topology without faces is refused, naming the run and the actor
    with pytest.raises(RunError, match=r"r3: vertices of B have \d+ vertices per frame, the sequence's actors/B has \d+"):
        RunWriter(tmp_path / "r3", tracker="t", params={}, sequence=seq, frames=range(N_FRAMES)).finalize(
            p, vertices={"B": verts["B"]})
    with pytest.raises(RunError, match="faces of A must be"):
        RunWriter(tmp_path / "r4", tracker="t", params={}, sequence=seq, frames=range(N_FRAMES)).finalize(
            p, vertices={"A": verts["A"]}, faces={"A": faces["A"] + 10**6})
    with pytest.raises(RunError, match="faces for actor 'B' without its vertices"):
        RunWriter(tmp_path / "r5", tracker="t", params={}, sequence=seq, frames=range(N_FRAMES)).finalize(
            p, vertices={"A": verts["A"]}, faces={"A": faces["A"], "B": faces["B"]})


def test_a_version_1_run_still_opens(seqs, tmp_path):
    import json

    w, _, _ = seqs["old"]
    seq = Sequence.open(w.path)
    run = RunWriter(tmp_path / "r", tracker="t", params={}, sequence=seq, frames=[0]).finalize(np.zeros((1, 2, N_DOFS)))
    j = run.path / "run.json"
    d = json.loads(j.read_text())
    j.write_text(json.dumps({**d, "format_version": 1}))
    assert Run.open(run.path).meta.format_version == 1
    j.write_text(json.dumps({**d, "format_version": 3}))
    with pytest.raises(RunError, match="unsupported format_version 3"):
        Run.open(run.path)

