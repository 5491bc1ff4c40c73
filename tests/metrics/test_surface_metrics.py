"""Surface metrics (mhhi.metrics.surface and their registry entries): hand answers on spheres, and
score_run on a small fake sequence whose performers have another topology than its actors, whose
person labels are the z-buffered performers in the true calibration, and whose calibration/ is
an estimate (so a silhouette IoU of 1 shows the true cameras were used)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from conftest import make_capsule_actor
from mhhi.metrics.registry import METRICS, PAIR
from mhhi.metrics.score import score_run
from mhhi.metrics.surface import Surface, part_surface_distance, project_labels, surface_distances, symmetric_surface_distance
from mhhi.actor import Actor
from mhhi.rig import Rig, rig_preset
from mhhi.run import RunWriter
from mhhi.sequence import Sequence
from mhhi.sequence_meta import SequenceMeta
from mhhi.sequence_writer import SequenceWriter

N_FRAMES, ACTORS = 3, ("A", "B")


@pytest.fixture(scope="module")
def sphere():
    s = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    return np.asarray(s.vertices), np.asarray(s.faces)


def test_identical_surfaces_score_0_and_a_1_cm_shifted_sphere_the_analytic_values(sphere):
    """Unit spheres 1 cm apart: the distances are d |cos t| to first order (u = cos t uniform on
    the sphere), mean d / 2 = 5 mm, 90th percentile 0.9 d = 9 mm (tests/core/test_surface_distance.py)."""
    v, f = sphere
    gt = Surface(np.stack([v, v]), f)
    same = Surface(np.stack([v, v]), f)
    assert METRICS["surface_mean_mm"].value(METRICS["surface_mean_mm"].samples(gt, same)) < 1e-9
    assert METRICS["surface_p90_mm"].value(METRICS["surface_p90_mm"].samples(gt, same)) < 1e-9
    shifted = Surface(np.stack([v + [0, 0, 0.01], v + [0, 0, 0.01]]), f)
    mean = symmetric_surface_distance(gt, shifted)
    assert mean.shape == (2,) and np.allclose(mean, 0.005, atol=2e-4)
    d = surface_distances(gt, shifted)
    assert d.shape == (2, 2 * len(v)) and d.min() >= 0 and d.max() <= 0.0102
    assert METRICS["surface_mean_mm"].value(mean) == pytest.approx(5.0, abs=0.2)
    assert METRICS["surface_p90_mm"].value(d) == pytest.approx(9.0, abs=0.6)
    # per part (upper / lower hemisphere): by symmetry each is d / 2 too; absent parts are NaN
    parts = (v[:, 2] > 0).astype(int)
    per = part_surface_distance(Surface(gt.vertices, f, parts), Surface(shifted.vertices, f, parts))
    assert per.shape == (2, 15) and np.allclose(per[:, :2], 0.005, atol=3e-4) and np.isnan(per[:, 2:]).all()


def test_project_labels_lets_the_nearer_person_hide_the_farther(sphere):
    v, f = sphere
    cam = rig_preset("tiny", n_cameras=1)[0]
    centre = -cam.R.T @ cam.t  # the camera centre; put two spheres on its optical axis
    axis = cam.R[2]
    near, far = centre + 3.0 * axis, centre + 4.0 * axis
    lab = project_labels(cam, [(0.3 * v + far, f), (0.3 * v + near, f)])
    assert lab.dtype == np.uint8 and lab.shape == (cam.height, cam.width)
    assert lab[int(cam.K[1, 2]), int(cam.K[0, 2])] == 2
    # the far sphere looks smaller and lies wholly behind the near one: it is hidden everywhere
    alone = project_labels(cam, [(0.3 * v + far, f)])
    assert np.count_nonzero(alone == 1) > 0 and np.all(lab[alone == 1] == 2)
    assert set(np.unique(lab)) == {0, 2}
    # swapped order, same picture with the labels swapped
    assert np.array_equal(project_labels(cam, [(0.3 * v + near, f), (0.3 * v + far, f)]), np.where(lab == 2, 1, 0))


def subdivided(actor: Actor) -> Actor:
    v, f, attr = trimesh.remesh.subdivide(actor.vertices, actor.faces, vertex_attributes={"w": actor.weights})
    return Actor(actor.name, actor.skeleton, v, f, attr["w"])


def gt_poses(skeleton, frame: int) -> np.ndarray:
    p = np.stack([skeleton.rest_pose(), skeleton.rest_pose()])
    p[0, 0], p[1, 0] = -0.45 + 0.02 * frame, 0.45
    p[1, 3] = np.pi
    return p


@pytest.fixture(scope="module")
def fake(tmp_path_factory, skeleton):
    """(sequence, actors, performers): 3 cameras at 96x72, 3 frames, performers = the actors
    subdivided (same surface, 4x the faces), stored gt surfaces, gt person labels rendered from
    the performers with the true rig; calibration/ holds cameras moved 10 cm (an estimate)."""
    true_rig = rig_preset("tiny", n_cameras=3)
    est_rig = Rig([dataclasses.replace(c, t=c.t + [0.1, 0.0, 0.0]) for c in true_rig])
    meta = SequenceMeta(name="fake", fps=25, n_frames=N_FRAMES, cameras=true_rig.names, actors=ACTORS,
                        has_ground_truth=True, streams=["images", "gt/person_labels", "gt/frames"])
    w = SequenceWriter(tmp_path_factory.mktemp("fake") / "seq", meta, est_rig, true_rig=true_rig)
    actors = [make_capsule_actor(skeleton, a) for a in ACTORS]
    perf = [subdivided(a) for a in actors]
    for a, q in zip(actors, perf):
        w.write_actor(a)
        w.write_performer(q)
    for f in range(N_FRAMES):
        p = gt_poses(skeleton, f)
        surf = {q.name: q.skin(x) for q, x in zip(perf, p)}
        w.write_gt_frame(f, poses=p, joints=np.stack([a.joints(x) for a, x in zip(actors, p)]))
        w.write_gt_surfaces(f, surf)
        for cam in true_rig:
            w.write_image(cam.name, f, np.zeros((cam.height, cam.width, 3), np.uint8))
            lab = project_labels(cam, [(surf[q.name].astype(np.float32).astype(np.float64), q.faces) for q in perf])
            assert {1, 2} <= set(np.unique(lab))
            w.write_gt_labels(cam.name, f, person=lab)
    return Sequence.open(w.path), actors, perf


def _run(seq, path, poses, **kw):
    return RunWriter(path, tracker="t", params={}, sequence=seq, frames=range(N_FRAMES)).finalize(poses, **kw)


def test_the_true_surface_with_the_performers_faces_scores_0_and_iou_1(fake, tmp_path):
    seq, _, perf = fake
    verts = {a: seq.gt.surfaces(None, a) for a in ACTORS}
    run = _run(seq, tmp_path / "r", seq.gt.poses(), vertices=verts, faces={a: seq.gt.performer_faces(a) for a in ACTORS})
    s = score_run(seq, run, penetration=False)
    for actor in (*ACTORS, PAIR):
        assert s.value("surface_mean_mm", actor) == 0.0 and s.value("surface_p90_mm", actor) == 0.0
        assert s.value("silhouette_iou", actor) == 1.0  # the true cameras, not calibration/
    pf = s.per_frame[s.per_frame.metric == "surface_mm"]
    assert sorted(set(pf.actor)) == sorted(ACTORS) and len(pf) == 2 * N_FRAMES and (pf.value == 0).all()
    pv = s.per_view[s.per_view.metric == "silhouette_iou"]
    assert len(pv) == 2 * 3 and (pv.value == 1.0).all()


def test_the_oracle_writes_the_performers_surfaces_and_faces(fake, tmp_path):
    from mhhi.tracker.baselines import OracleTracker

    seq, _, perf = fake
    trk = OracleTracker()
    trk.start(seq, 0, seq.gt.frame(0).poses)
    est = [trk.step(f) for f in range(N_FRAMES)]
    assert all(np.array_equal(trk.surface_faces[a], q.faces) for a, q in zip(ACTORS, perf))
    verts = {a: np.stack([e.vertices[a] for e in est]) for a in ACTORS}
    run = _run(seq, tmp_path / "o", np.stack([e.poses for e in est]), vertices=verts, faces=trk.surface_faces)
    s = score_run(seq, run, penetration=False)
    assert s.value("surface_mean_mm") == 0.0 and s.value("silhouette_iou") == 1.0


def test_a_poses_only_run_is_scored_through_the_skinned_actor(fake, tmp_path):
    seq, actors, _ = fake
    p = seq.gt.poses()
    s = score_run(seq, _run(seq, tmp_path / "gt", p), penetration=False)
    # the actors' surfaces equal the performers' (another topology): zero up to float32 storage
    assert s.value("surface_mean_mm") < 1e-3 and s.value("surface_p90_mm") < 1e-3
    assert s.value("silhouette_iou") > 0.97
    # a 10 mm translation of both: every distance is at most 10 mm, and some are
    q = p.copy()
    q[:, :, 0] += 0.010
    s = score_run(seq, _run(seq, tmp_path / "t10", q), penetration=False)
    for actor in (*ACTORS, PAIR):
        assert 0.5 < s.value("surface_mean_mm", actor) <= 10.0 + 1e-3
        assert s.value("surface_mean_mm", actor) < s.value("surface_p90_mm", actor) <= 10.0 + 1e-3
    # 15 cm off: the projected silhouettes miss the true ones
    q[:, :, 0] += 0.14
    s = score_run(seq, _run(seq, tmp_path / "t150", q), penetration=False)
    assert s.value("silhouette_iou") < 0.8 and s.value("surface_mean_mm") > 20.0


def test_a_camera_stride_scores_every_other_view_only(fake, tmp_path):
    seq, _, _ = fake
    q = seq.gt.poses()
    q[:, :, 0] += 0.05
    run = _run(seq, tmp_path / "t", q)
    full, half = score_run(seq, run, penetration=False), score_run(seq, run, penetration=False, silhouette_camera_stride=2)
    f, h = (x.per_view[(x.per_view.metric == "silhouette_iou") & (x.per_view.actor == "A")] for x in (full, half))
    assert np.isnan(h[h.view == "cam01"].value).all()
    np.testing.assert_allclose(h[h.view != "cam01"].value, f[f.view != "cam01"].value)
    with pytest.raises(ValueError, match="silhouette_camera_stride"):
        score_run(seq, run, silhouette_camera_stride=0)
