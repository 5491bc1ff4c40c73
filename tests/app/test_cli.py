"""The ``mhhi`` command line as a user runs it (a subprocess: ``python -m mhhi``)."""
import subprocess
import sys

import numpy as np
import pytest

from mhhi.rig import rig_preset
from mhhi.sequence import SequenceMeta
from mhhi.sequence_writer import SequenceWriter

SUBCOMMANDS = ["inspect", "actor", "demo", "synth", "track", "segment", "score", "bench", "leaderboard"]


def mhhi(*args):
    return subprocess.run([sys.executable, "-m", "mhhi", *args], capture_output=True, text=True, timeout=300)


def test_top_level_help_lists_every_subcommand():
    r = mhhi("--help")
    assert r.returncode == 0
    for s in SUBCOMMANDS:
        assert s in r.stdout


@pytest.mark.parametrize("sub", SUBCOMMANDS)
def test_each_subcommand_has_help(sub):
    r = mhhi(sub, "--help")
    assert r.returncode == 0 and "usage: mhhi " + sub in r.stdout


@pytest.mark.parametrize("args, names", [
    (["track", "/nonexistent/seq", "--tracker", "oracle", "--out", "/tmp/never"], "/nonexistent/seq"),
    (["score", "/nonexistent/seq", "/nonexistent/run"], "/nonexistent/seq"),
    (["bench", "/nonexistent/suite.toml", "--out", "/tmp/never"], "/nonexistent/suite.toml"),
    (["track", "/nonexistent/seq", "--tracker", "no-such-tracker", "--out", "/tmp/never"], "no-such-tracker"),
])
def test_bad_input_gets_one_clear_error_naming_it(args, names):
    r = mhhi(*args)
    assert r.returncode == 2 and names in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("args, registry", [
    (["synth", "--interaction", "tango", "--out", "{tmp}/s"], "interactions"),
    (["synth", "--preset", "huge", "--out", "{tmp}/s"], "presets"),
    (["segment", "{tmp}/seq", "--variant", "liu2011-seg-nope", "--out", "{tmp}/r"], "variants"),
    (["track", "{tmp}/seq", "--tracker", "nope", "--out", "{tmp}/r"], "trackers"),
])
def test_choices_come_from_the_registries(tmp_path, args, registry):
    """An unknown choice is refused (exit 2, no traceback, nothing written) with the list of
    what the registry holds, so a newly registered entry needs no edit of the command line."""
    from mhhi.synth.interactions import interaction_names
    from mhhi.synth.pipeline import PRESETS
    from mhhi.tracker.registry import tracker_names
    from mhhi.tracker.segment_tracker import VARIANTS

    names = {"interactions": interaction_names(), "presets": list(PRESETS), "variants": list(VARIANTS),
             "trackers": tracker_names()}[registry]
    if registry == "trackers":  # the subprocess knows only the registered ones, not those a test added here
        out = subprocess.run([sys.executable, "-c", "from mhhi.tracker.registry import tracker_names; "
                              "print('\\n'.join(tracker_names()))"], capture_output=True, text=True, timeout=120)
        names = out.stdout.split()
    r = mhhi(*[a.format(tmp=tmp_path) for a in args])
    assert r.returncode == 2 and "invalid choice" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert all(repr(n) in r.stderr for n in names)
    assert list(tmp_path.iterdir()) == []


def test_synth_help_lists_the_registered_interactions():
    from mhhi.synth.interactions import interaction_names

    r = mhhi("synth", "--help")
    assert r.returncode == 0 and all(n in "".join(r.stdout.split()) for n in interaction_names())


def test_synth_realism_choices_come_from_the_registry(tmp_path):
    from mhhi.synth.realism import realism_names

    r = mhhi("synth", "--help")
    assert all(n in r.stdout for n in realism_names())
    r = mhhi("synth", "--realism", "photo", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "photo" in r.stderr and "studio" in r.stderr and "Traceback" not in r.stderr
    cfg = tmp_path / "c.json"
    cfg.write_text('{"realism": "studio", "wardrobe": [["cape"], []]}')
    r = mhhi("synth", "--config", str(cfg), "--out", str(tmp_path / "y"))
    assert r.returncode != 0 and "unknown garment 'cape'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "y").exists()


def test_track_list_names_the_baselines():
    r = mhhi("track", "--list")
    assert r.returncode == 0
    for n in ("oracle", "frozen", "noisy-oracle"):
        assert n in r.stdout


@pytest.fixture
def sequence(tmp_path):
    rig = rig_preset("tiny", n_cameras=2)
    meta = SequenceMeta(name="cli", fps=44, n_frames=2, cameras=rig.names, actors=[])
    w = SequenceWriter(tmp_path / "seq", meta, rig)
    for f in range(2):
        for c, cam in enumerate(rig):
            w.write_image(c, f, np.full((cam.height, cam.width, 3), 40 * (f + c + 1), np.uint8))
    w.finalize()
    return tmp_path / "seq"


def test_inspect_valid_sequence(sequence):
    r = mhhi("inspect", str(sequence), "--deep")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "cli" in r.stdout and "cam00" in r.stdout


def test_inspect_broken_sequence_fails_naming_the_file(sequence):
    bad = sequence / "images" / "cam01" / "000001.png"
    bad.write_bytes(b"\x89PNG truncated")
    r = mhhi("inspect", str(sequence), "--deep")
    assert r.returncode == 1
    assert "000001.png" in r.stdout + r.stderr


def test_inspect_missing_folder():
    r = mhhi("inspect", "/nonexistent/seq")
    assert r.returncode != 0 and "/nonexistent/seq" in r.stdout + r.stderr


def test_actor_command_writes_loadable_actors_and_never_overwrites(tmp_path):
    from mhhi.actor import Actor

    out = tmp_path / "actors"
    r = mhhi("actor", "--out", str(out), "--names", "A", "--seeds", "3", "--faces", "8000")
    assert r.returncode == 0, r.stderr
    a = Actor.load(out / "A")
    assert 7000 <= len(a.faces) <= 9000 and a.markers is not None and a.texture is not None
    assert (out / "actors_preview.png").stat().st_size > 10_000
    before = (out / "A" / "actor.json").read_bytes()
    r = mhhi("actor", "--out", str(out), "--names", "A", "--seeds", "4")
    assert r.returncode == 2 and "already holds an actor" in r.stderr
    assert (out / "A" / "actor.json").read_bytes() == before


@pytest.mark.slow
def test_track_overlays_all_writes_a_picture_per_frame(tiny_sequence, tmp_path):
    r = mhhi("track", str(tiny_sequence), "--tracker", "oracle", "--frames", "2", "--overlays", "all",
             "--out", str(tmp_path / "run"))
    assert r.returncode == 0, r.stderr
    ov = tmp_path / "run" / "overlays"
    assert sorted(p.name for p in (ov / "frames").iterdir()) == ["000000.png", "000001.png"]
    assert (ov / "last_frame.png").is_file()
    r = mhhi("track", str(tiny_sequence), "--tracker", "oracle", "--overlays", "some", "--out", str(tmp_path / "r2"))
    assert r.returncode == 2 and "--overlays" in r.stderr
