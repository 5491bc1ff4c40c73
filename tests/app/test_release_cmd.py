"""``mhhi release`` end to end (through ``mhhi.app.cli.main``): a tiny suite of one synthesized
sequence (preset tiny, 3 frames) and one ``path`` sequence is released, verified, benchmarked,
tampered with (verify and bench name the file), and split with ``--hidden``: a run made on the
public part scores with ``--gt-from`` exactly as the same tracker's run on the full sequence."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import make_capsule_actor
from mhhi.app.cli import main
from mhhi.rig import rig_preset
from mhhi.sequence_meta import SequenceMeta
from mhhi.sequence_writer import SequenceWriter

pytestmark = pytest.mark.slow  # the module's release synthesizes a sequence (~15 s)


def _capsule_sequence(path: Path, skeleton) -> Path:
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name="capsules", fps=25, n_frames=3, cameras=rig.names, actors=("A", "B"), has_ground_truth=True,
                        streams=["images", "gt/person_labels", "gt/frames"])
    w = SequenceWriter(path, meta, rig)
    actors = [make_capsule_actor(skeleton, a) for a in ("A", "B")]
    for a in actors:
        w.write_actor(a)
    rng = np.random.default_rng(4)
    for f in range(3):
        for cam in rig:
            w.write_image(cam.name, f, rng.integers(0, 256, (cam.height, cam.width, 3), dtype=np.uint8))
            lab = np.zeros((cam.height, cam.width), np.uint8)
            lab[:, :12], lab[:, -12:] = 1, 2
            w.write_gt_labels(cam.name, f, person=lab)
        p = np.stack([skeleton.rest_pose(), skeleton.rest_pose()])
        p[0, 0], p[1, 0] = -0.5, 0.5 + 0.02 * f
        w.write_gt_frame(f, poses=p, joints=np.stack([a.joints(x) for a, x in zip(actors, p)]))
    w.finalize()
    return path


@pytest.fixture(scope="module")
def released(tmp_path_factory, skeleton):
    """(suite file, full release, hidden release); the hidden one reuses the synthesized sequence."""
    root = tmp_path_factory.mktemp("release_cmd")
    _capsule_sequence(root / "capsules", skeleton)
    (root / "suite.toml").write_text(
        'name = "tiny-rel"\n'
        '[[sequences]]\nname = "tiny-hs"\n'
        'synth = { preset = "tiny", interaction = "handshake", seed = 1, n_frames = 3, actor_faces = 8000, texture_size = 512 }\n'
        '[[sequences]]\nname = "caps"\npath = "capsules"\n'
        '[[trackers]]\nname = "frozen"\n[[trackers]]\nname = "oracle"\n')
    assert main(["release", str(root / "suite.toml"), "--out", str(root / "rel"), "--version", "v1", "--workers", "1"]) == 0
    assert main(["release", str(root / "suite.toml"), "--out", str(root / "hrel"), "--hidden",
                 "--sequences", str(root / "rel" / "sequences")]) == 0
    return root / "suite.toml", root / "rel", root / "hrel"


def test_release_verifies_and_its_suite_benchmarks(released, tmp_path, capsys):
    _, rel, _ = released
    capsys.readouterr()
    assert main(["release", "--verify", str(rel)]) == 0
    out = capsys.readouterr().out
    assert f"{rel}: verified: release 'v1' of suite 'tiny-rel' (full): 2 sequence(s)" in out
    assert main(["bench", str(rel / "suite.json"), "--out", str(tmp_path / "res"), "--workers", "1"]) == 0
    df = pd.read_csv(tmp_path / "res" / "results.csv")
    assert set(df.sequence) == {"tiny-hs", "caps"} and set(df.tracker) == {"frozen", "oracle"}
    v = df[(df.actor == "all") & (df.metric == "mpjpe_mm")].set_index(["sequence", "tracker"]).value
    assert v[("tiny-hs", "oracle")] == pytest.approx(0.0, abs=1e-9) and v[("tiny-hs", "frozen")] > 0
    assert main(["release", "--verify", str(rel)]) == 0  # benchmarking wrote nothing into the release


def test_tampering_fails_verify_and_bench_naming_the_file(released, tmp_path, capsys):
    copy = tmp_path / "rel"
    shutil.copytree(released[1], copy)
    img = copy / "sequences" / "tiny-hs" / "images" / "cam02" / "000001.png"
    data = bytearray(img.read_bytes())
    data[-20] ^= 0xFF
    img.write_bytes(bytes(data))
    capsys.readouterr()
    assert main(["release", "--verify", str(copy)]) == 1
    out = capsys.readouterr().out
    assert f"error: {img}: changed: its SHA-256 differs" in out and "does NOT verify: 1 problem(s)" in out
    res = tmp_path / "res"
    assert main(["bench", str(copy / "suite.json"), "--out", str(res), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]  # after the verification's progress bar
    assert last.startswith("mhhi bench: release ") and "tiny-hs/images/cam02/000001.png: changed" in last
    assert "Traceback" not in err and not (res / "jobs").exists()
    removed = copy / "sequences" / "caps" / "gt" / "frames" / "000002.npz"
    removed.unlink()
    assert main(["release", "--verify", str(copy)]) == 1
    assert f"error: {removed}: missing (listed in {copy / 'manifest.json'})" in capsys.readouterr().out
    # --release names a release for a suite that lies elsewhere
    assert main(["bench", str(released[0]), "--out", str(res), "--release", str(copy)]) == 2
    assert "does not verify" in capsys.readouterr().err and not (res / "jobs").exists()
    # a folder that holds a release is not written into
    assert main(["release", str(released[0]), "--out", str(copy)]) == 2
    assert "already holds release 'v1' of suite 'tiny-rel'" in capsys.readouterr().err


def _summary(path: Path) -> dict:
    d = json.loads(path.read_text())
    rows = {}
    for table in ("summary", "per_frame", "per_marker", "per_view", "per_part"):
        for r in d[table]:
            if r["metric"] != "seconds_per_frame":  # wall time: the one thing that may differ
                key = tuple(v for k, v in r.items() if k != "value")
                rows[(table, *key)] = r["value"]
    return rows


def test_hidden_release_scores_a_public_run_with_gt_from_as_on_the_full_sequence(released, tmp_path, capsys):
    _, rel, hrel = released
    pub, hid = hrel / "public", hrel / "hidden"
    assert not any((pub / "sequences" / n / "gt").exists() for n in ("tiny-hs", "caps"))
    assert main(["inspect", str(pub / "sequences" / "tiny-hs")]) == 0
    assert "ground truth  stored apart (gt-apart.json: release 1, suite tiny-rel, sequence tiny-hs)" in capsys.readouterr().out
    for name in ("tiny-hs", "caps"):
        seq_pub, seq_full = pub / "sequences" / name, rel / "sequences" / name
        run_pub, run_full = tmp_path / f"{name}-pub", tmp_path / f"{name}-full"
        assert main(["track", str(seq_pub), "--tracker", "frozen", "--init", str(pub / "first_poses" / f"{name}.npy"),
                     "--out", str(run_pub), "--overlays", "none"]) == 0
        assert main(["track", str(seq_full), "--tracker", "frozen", "--out", str(run_full), "--overlays", "none"]) == 0
        capsys.readouterr()
        # without --gt-from: the ground truth is missing, and the message says how to give it
        assert main(["score", str(seq_pub), str(run_pub)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"mhhi score: {seq_pub / 'gt-apart.json'}: the ground truth of this sequence is stored apart")
        assert "--gt-from HIDDEN_DIR" in err and "Traceback" not in err
        assert main(["score", str(seq_pub), str(run_pub), "--gt-from", str(hid), "--json", "--details"]) == 0
        (tmp_path / "pub.json").write_text(capsys.readouterr().out)
        assert main(["score", str(seq_full), str(run_full), "--json", "--details"]) == 0
        (tmp_path / "full.json").write_text(capsys.readouterr().out)
        a, b = _summary(tmp_path / "pub.json"), _summary(tmp_path / "full.json")
        assert a == b and len(a) > 20
        assert ("summary", {"tiny-hs": "tiny-hs", "caps": "capsules"}[name], "frozen", "all", "mpjpe_mm", "mm") in a
    # the gt of another sequence is refused, naming the fingerprints
    assert main(["score", str(pub / "sequences" / "caps"), str(tmp_path / "caps-pub"), "--gt-from",
                 str(hid / "sequences" / "tiny-hs")]) == 2
    assert f"the ground truth of another sequence of {hid}" in capsys.readouterr().err
