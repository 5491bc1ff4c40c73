"""Shared fixtures: seeded generators and a default skeleton."""
import numpy as np
import pytest

from mhhi.synth.actors.proportions import ShapeParams, skeleton_from_shape


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def skeleton():
    return skeleton_from_shape(ShapeParams())


def make_capsule_actor(skeleton, name="T"):
    """A simple rigged actor for format tests: one capsule per bone, each vertex fully
    weighted to its bone (not watertight as a whole; that is the generator's job)."""
    import trimesh

    from mhhi.actor import Actor
    from mhhi.skeleton import END_SITES, JOINTS, N_JOINTS, PARENTS

    verts, faces, weights = [], [], []
    children = {j: [c for c in range(N_JOINTS) if PARENTS[c] == j] for j in range(N_JOINTS)}
    ends = {JOINTS.index(p): skeleton.end_sites[s] for s, p in END_SITES.items() if s in skeleton.end_sites}
    for j in range(N_JOINTS):
        a = skeleton.rest_joints[j]
        b = skeleton.rest_joints[children[j][0]] if children[j] else ends.get(j, a + [0, 0, 0.1])
        if j == 0:
            b = skeleton.rest_joints[1]
        seg = b - a
        length = max(np.linalg.norm(seg), 1e-3)
        cap = trimesh.creation.capsule(height=length, radius=0.03, count=[8, 8])
        # capsule along +Z centred at the origin: align with the bone
        T = trimesh.geometry.align_vectors([0, 0, 1], seg / length)
        T[:3, 3] = (a + b) / 2
        cap.apply_transform(T)
        faces.append(cap.faces + sum(len(v) for v in verts))
        verts.append(cap.vertices)
        w = np.zeros((len(cap.vertices), N_JOINTS))
        w[:, j] = 1
        weights.append(w)
    return Actor(name, skeleton, np.concatenate(verts), np.concatenate(faces), np.concatenate(weights))


def write_capsule_sequence(path, skeleton, name, n_frames=3):
    """A sequence of two capsule actors standing apart, written without rendering: tiny preset cut to
    2 cameras, black images, person labels (left and right image edges), ground-truth poses."""
    import numpy as np

    from mhhi.rig import rig_preset
    from mhhi.sequence import Sequence
    from mhhi.sequence_meta import SequenceMeta
    from mhhi.sequence_writer import SequenceWriter

    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name=name, fps=25, n_frames=n_frames, cameras=rig.names, actors=("A", "B"),
                        has_ground_truth=True, streams=["images", "gt/person_labels", "gt/frames"])
    w = SequenceWriter(path, meta, rig)
    actors = [make_capsule_actor(skeleton, a) for a in ("A", "B")]
    for a in actors:
        w.write_actor(a)
    for f in range(n_frames):
        for cam in rig:
            w.write_image(cam.name, f, np.zeros((cam.height, cam.width, 3), np.uint8))
            lab = np.zeros((cam.height, cam.width), np.uint8)
            lab[:, :10], lab[:, -10:] = 1, 2
            w.write_gt_labels(cam.name, f, person=lab)
        p = np.stack([skeleton.rest_pose(), skeleton.rest_pose()])
        p[0, 0], p[1, 0] = -0.5, 0.5
        w.write_gt_frame(f, poses=p, joints=np.stack([a.joints(x) for a, x in zip(actors, p)]))
    return Sequence.open(path)


@pytest.fixture
def capsule_actor(skeleton):
    return make_capsule_actor(skeleton)


#: The CI suite (benchmark/suites/ci.toml): its sequences are also the test sequences of the
#: tracker, score, bench and leaderboard tests, so they are synthesized once per session.
CI_SUITE = __import__("pathlib").Path(__file__).resolve().parents[1] / "benchmark" / "suites" / "ci.toml"


def _once_per_run(tmp_path_factory, name: str, build):
    """``build(folder)`` once per test run, even with ``pytest -n N`` (pytest-xdist, as ``make
    test`` runs): the first worker to get here builds ``folder`` under the temporary root all
    workers share, holding a lock; the others wait and reuse it. Returns the folder."""
    import fcntl
    import os

    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base  # xdist: one basetemp per worker
    folder, done = root / f"shared-{name}", root / f"shared-{name}.done"
    with open(root / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not done.is_file():
                if folder.exists():
                    import shutil

                    shutil.rmtree(folder)  # a failed build of another worker
                folder.mkdir()
                build(folder)
                done.write_text("ok")
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return folder


@pytest.fixture(scope="session")
def ci_bench(tmp_path_factory):
    """The CI suite run once per test run (local process pool): its results folder. Tests read
    it and never change it (those that change results work on a copy).

    For a quicker edit-test loop, ``MHHI_TEST_CI_BENCH=DIR`` starts from a copy of a results
    folder made earlier by ``mhhi bench benchmark/suites/ci.toml --out DIR`` (the runner then
    skips every finished job); CI never sets it."""
    import os
    import shutil

    from mhhi.benchmark.runner import run_suite

    def build(out):
        cached = os.environ.get("MHHI_TEST_CI_BENCH")
        if cached:
            shutil.copytree(cached, out, dirs_exist_ok=True)
        res = run_suite(CI_SUITE, out, progress=False)
        assert res.ok, res.failures

    return _once_per_run(tmp_path_factory, "ci_bench", build)


@pytest.fixture(scope="session")
def tiny_sequence(ci_bench):
    """Path of the CI suite's tiny handshake sequence (ground truth, 4 cameras, 12 frames)."""
    return ci_bench / "sequences" / "tiny-handshake"


@pytest.fixture(scope="session")
def small_sequence(tmp_path_factory):
    """A `small`-preset sequence cut to 4 cameras (324x243) and 4 frames of a handshake
    (close contact, hands overlapping in several views), for the segmentation tests."""
    from mhhi.synth.pipeline import SynthConfig, synthesize

    cfg = SynthConfig(preset="small", interaction="handshake", seed=3, n_frames=4, n_cameras=4, spp=8,
                      actor_faces=8000, texture_size=512, name="small-handshake")
    folder = _once_per_run(tmp_path_factory, "small_sequence",
                           lambda d: synthesize(cfg, d / "seq", workers=1, progress=False))
    return folder / "seq"


def shared_fixture(relpath: str):
    """A file of the project's shared fixtures (``../shared/fixtures`` beside the repository,
    or ``$MHHI_SHARED/fixtures``); the test is skipped with the searched paths if it is absent."""
    import os
    from pathlib import Path

    roots = [Path(os.environ["MHHI_SHARED"])] if os.environ.get("MHHI_SHARED") else []
    roots.append(Path(__file__).resolve().parents[2] / "shared")
    for r in roots:
        p = r / "fixtures" / relpath
        if p.is_file():
            return p
    pytest.skip(f"shared fixture {relpath} not found under {', '.join(str(r / 'fixtures') for r in roots)} (set MHHI_SHARED)")
