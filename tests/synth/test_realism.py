"""Realism levels end to end (mhhi.synth.realism, mhhi.synth.performer, the pipeline): the config's
checks, and a tiny `studio` sequence synthesized twice: identical files for one seed, the
performer kept as ground truth apart from a scanned template of another topology, stored
surfaces that are what was rendered, and a model error that `mhhi inspect` reports."""
from __future__ import annotations

import json

import numpy as np
import pytest

from mhhi.sequence import Sequence
from mhhi.sequence_validate import model_error, validate_sequence
from mhhi.synth.config import ConfigError, SynthConfig
from mhhi.synth.realism import REALISM, realism_level, realism_names

TINY = dict(preset="tiny", interaction="hug", seed=3, n_frames=2, spp=4, actor_faces=5000, texture_size=256)


def test_levels_and_their_registry():
    assert realism_names() == ("clean", "studio", "hard")
    assert not REALISM["clean"].scan and REALISM["clean"].wardrobe is None and not REALISM["clean"].deformation
    assert REALISM["studio"].scan and REALISM["hard"].wardrobe == "hard"
    with pytest.raises(ValueError, match="unknown realism level 'photo'"):
        realism_level("photo")


def test_config_checks_the_level_and_the_wardrobe():
    assert SynthConfig(**TINY).to_dict()["realism"] == "clean"
    with pytest.raises(ConfigError, match="realism: unknown realism level 'photo'"):
        SynthConfig(**TINY, realism="photo")
    with pytest.raises(ConfigError, match="unknown garment 'cape' for actor A"):
        SynthConfig(**TINY, realism="studio", wardrobe=[["cape"], []])
    with pytest.raises(ConfigError, match="one list of garment names per actor"):
        SynthConfig(**TINY, realism="studio", wardrobe=[["skirt"]])
    with pytest.raises(ConfigError, match="realism 'clean'"):
        SynthConfig(**TINY, wardrobe=[["skirt"], []])
    cfg = SynthConfig(**TINY, realism="hard", wardrobe=[["skirt"], ["loose_trousers"]])
    assert SynthConfig.from_dict(cfg.to_dict()).wardrobe == [["skirt"], ["loose_trousers"]]


def test_assemble_performer_keeps_the_body_first(capsule_actor):
    """The body's vertices, faces and marker ids come first; a garment's UVs land in its own band
    of the atlas, below the body's."""
    from mhhi.synth.garments import Garment
    from mhhi.synth.performer import assemble_performer

    body = capsule_actor
    body.texture = np.full((64, 64, 3), 10, np.uint8)
    body.uv = np.full((len(body.faces), 3, 2), 0.5)
    gv = body.vertices[:30] * 1.1
    gf = np.array([[0, 1, 2], [2, 3, 4]])
    g = Garment("skirt", gv, gf, np.full((2, 3, 2), 0.25), np.full((8, 8, 3), 200, np.uint8),
                np.full(30, -1), body.weights[:30], None)
    p = assemble_performer(body, [g])
    V = body.n_vertices
    assert np.array_equal(p.vertices[:V], body.vertices) and np.array_equal(p.faces[: len(body.faces)], body.faces)
    assert np.array_equal(p.faces[len(body.faces):], gf + V)
    assert p.texture.shape == (64 + 32, 64, 3) and (p.texture[64:] == 200).all() and (p.texture[:64] == 10).all()
    assert np.allclose(p.uv[: len(body.faces), :, 1], 0.5 * 64 / 96)
    rows = p.uv[len(body.faces):, :, 1] * 96
    assert (rows > 64).all() and (rows < 96).all()
    assert p.meta["garments"][0]["name"] == "skirt" and p.meta["body_vertices"] == V
    assert assemble_performer(body, []) is body


@pytest.fixture(scope="module")
def studio_pair(tmp_path_factory):
    from mhhi.synth import pipeline
    from mhhi.synth.pipeline import synthesize

    cfg = SynthConfig(**TINY, realism="studio", wardrobe=[["skirt", "loose_shirt"], ["loose_trousers"]])
    a = synthesize(cfg, tmp_path_factory.mktemp("studio") / "a", workers=1, progress=False)
    pipeline._ACTOR_CACHE.clear()  # the second run builds its actors and scans again
    b = synthesize(cfg, tmp_path_factory.mktemp("studio") / "b", workers=1, progress=False)
    return a, b


@pytest.mark.slow
def test_the_same_seed_gives_identical_files(studio_pair):
    a, b = studio_pair
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for rel in files:
        if rel.name == "meta.json":
            ma, mb = (json.loads((x / rel).read_text()) for x in (a, b))
            ma.pop("created"), mb.pop("created")
            assert ma == mb
        else:
            assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


@pytest.mark.slow
def test_the_performer_is_ground_truth_and_the_template_a_scan(studio_pair):
    seq = Sequence.open(studio_pair[0])
    assert validate_sequence(seq.path, deep=True).ok
    assert seq.meta.generator.config["realism"] == "studio"
    for k, name in enumerate(seq.meta.actors):
        perf, tmpl = seq.gt.performer(name), seq.actor(name)
        assert tmpl.meta["source"] == "mhhi.scan" and tmpl.n_vertices != perf.n_vertices
        names = [g["name"] for g in perf.meta["garments"]]
        assert names == [["skirt", "loose_shirt"], ["loose_trousers"]][k]
        s = seq.gt.surface(0, name)
        assert s.shape == (perf.n_vertices, 3) and np.isfinite(s).all()
        # the body part of the stored surface is the deformed body: close to, not equal to, skinning
        body = perf.meta["body_vertices"]
        d = np.linalg.norm(s[:body] - perf.skin(seq.gt.poses([0])[0, k])[:body], axis=1)
        assert 0 < d.max() < 0.05
    err = model_error(seq)
    for name in seq.meta.actors:
        assert err[name]["mean_mm"] > 2.0 and err[name]["p90_mm"] > err[name]["mean_mm"]


@pytest.mark.slow
def test_the_oracle_scores_zero_and_the_true_pose_template_does_not(studio_pair, tmp_path):
    from mhhi.metrics.score import score_run
    from mhhi.run import Run
    from mhhi.tracker.driver import track_sequence

    seq_path = studio_pair[0]
    r0 = track_sequence(seq_path, "oracle", tmp_path / "oracle", progress=False)
    r1 = track_sequence(seq_path, "noisy-oracle", tmp_path / "nz", params={"sigma_deg": 0.0, "sigma_mm": 0.0},
                        progress=False)
    s0 = score_run(Sequence.open(seq_path), Run.open(r0.path))
    s1 = score_run(Sequence.open(seq_path), Run.open(r1.path))
    assert s0.value("surface_mean_mm") == pytest.approx(0.0, abs=1e-3)
    assert s0.value("silhouette_iou") > 0.99
    assert s1.value("surface_mean_mm") > 2.0
