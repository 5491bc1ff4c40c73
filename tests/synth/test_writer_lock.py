"""The writer lock of a sequence folder (mhhi.sequence_writer, LOCK_FILE): one writer at a time.

A subprocess holds the lock (a real other pid); the writer under test is SequenceWriter itself with a
tiny meta, no rendering (except the slow end-to-end test of two `mhhi synth` runs).
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mhhi.rig import rig_preset
from mhhi.sequence_meta import GeneratorInfo, SequenceError, SequenceMeta
from mhhi.sequence_writer import LOCK_FILE, SequenceWriter, WriterLockWarning, meta_digest

ROOT = Path(__file__).resolve().parents[2]

# builds the same tiny meta as make_meta(seed), takes the lock, says so, holds it until stdin says "go"
HOLDER = r"""
import sys
from mhhi.rig import rig_preset
from mhhi.sequence_meta import GeneratorInfo, SequenceMeta
from mhhi.sequence_writer import SequenceWriter
rig = rig_preset("tiny", n_cameras=2)
seed = int(sys.argv[2])
meta = SequenceMeta(name="lock", fps=44.0, n_frames=2, cameras=rig.names, actors=["A"], has_ground_truth=False,
                    generator=GeneratorInfo("tests", "1", {"seed": seed, "rig": "tiny"}, seed))
w = SequenceWriter(sys.argv[1], meta, rig, lock=True)
print("locked", flush=True)
sys.stdin.readline()
w.close()
print("released", flush=True)
"""


def make_rig():
    return rig_preset("tiny", n_cameras=2)


def make_meta(seed: int) -> SequenceMeta:
    rig = make_rig()
    return SequenceMeta(name="lock", fps=44.0, n_frames=2, cameras=rig.names, actors=["A"], has_ground_truth=False,
                        generator=GeneratorInfo("tests", "1", {"seed": seed, "rig": "tiny"}, seed))


class Holder:
    """A subprocess holding the lock of ``path`` with the meta of ``seed``."""

    def __init__(self, path: Path, seed: int) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(path), str(seed)], cwd=ROOT,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        assert line.strip() == "locked", line

    def release(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.write("go\n")
            self.proc.stdin.flush()
            assert self.proc.stdout.readline().strip() == "released"
            self.proc.wait(timeout=20)

    def __enter__(self) -> "Holder":
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.release()
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()


def lock_record(path: Path) -> dict:
    return json.loads((path / LOCK_FILE).read_text())


def test_lock_records_the_writer_and_goes_away_on_close(tmp_path):
    seq = tmp_path / "seq"
    meta = make_meta(1)
    w = SequenceWriter(seq, meta, make_rig(), lock=True)
    rec = lock_record(seq)
    assert rec["pid"] == os.getpid() and rec["host"] == socket.gethostname()
    assert rec["meta_sha256"] == meta_digest(meta) and w.locked
    assert (seq / "meta.json").is_file()
    w.close()
    assert not (seq / LOCK_FILE).exists() and not w.locked
    w.close()  # idempotent
    # the digest ignores 'created' only
    assert meta_digest(SequenceMeta.from_dict({**meta.to_dict(), "created": ""})) == meta_digest(meta)
    assert meta_digest(make_meta(2)) != meta_digest(meta)


def test_lock_is_gone_after_an_exception_and_after_a_refused_open(tmp_path):
    seq = tmp_path / "seq"
    with pytest.raises(KeyboardInterrupt):
        with SequenceWriter(seq, make_meta(1), make_rig(), lock=True):
            assert (seq / LOCK_FILE).is_file()
            raise KeyboardInterrupt
    assert not (seq / LOCK_FILE).exists()
    # a folder holding another sequence is refused; the lock taken for the check is released
    with pytest.raises(SequenceError, match="meta differs"):
        SequenceWriter(seq, make_meta(2), make_rig(), lock=True)
    assert not (seq / LOCK_FILE).exists()
    assert SequenceMeta.load(seq).generator.seed == 1
    # a refused open into a folder it created leaves no folder behind
    bad = tmp_path / "new"
    with pytest.raises(ValueError):
        SequenceWriter(bad, make_meta(1), rig_preset("tiny", n_cameras=3), lock=True)
    assert not bad.exists()


def test_second_writer_with_another_meta_fails_at_once_naming_both(tmp_path):
    seq = tmp_path / "seq"
    with Holder(seq, seed=1) as h:
        before = (seq / "meta.json").read_bytes()
        t0 = time.monotonic()
        with pytest.raises(SequenceError) as ei:
            SequenceWriter(seq, make_meta(2), make_rig(), lock=True, lock_timeout=60)
        assert time.monotonic() - t0 < 5  # at once, not after the timeout
        msg = str(ei.value)
        assert str(seq) in msg and f"pid {h.proc.pid}" in msg and socket.gethostname() in msg
        assert "(differing keys: generator.config.seed, generator.seed)" in msg
        assert (seq / "meta.json").read_bytes() == before  # untouched
        assert lock_record(seq)["pid"] == h.proc.pid  # still the first writer's
    assert not (seq / LOCK_FILE).exists()


def test_second_writer_with_the_same_meta_waits_then_resumes(tmp_path):
    seq = tmp_path / "seq"
    with Holder(seq, seed=1) as h:
        timer = threading.Timer(1.0, h.release)
        timer.start()
        t0 = time.monotonic()
        with pytest.warns(WriterLockWarning, match=f"pid {h.proc.pid}.*waiting"):
            w = SequenceWriter(seq, make_meta(1), make_rig(), lock=True, lock_timeout=30, lock_poll=0.05)
        waited = time.monotonic() - t0
        timer.join()
        assert waited >= 0.9 and h.proc.poll() is not None  # it waited for the first to end
        assert w.resumed and w.locked and lock_record(seq)["pid"] == os.getpid()
        w.close()
    assert not (seq / LOCK_FILE).exists()


def test_waiting_times_out_with_a_clear_error(tmp_path):
    seq = tmp_path / "seq"
    with Holder(seq, seed=1) as h:
        with pytest.warns(WriterLockWarning):
            with pytest.raises(SequenceError, match=f"timed out after 0.3 s .*pid {h.proc.pid}"):
                SequenceWriter(seq, make_meta(1), make_rig(), lock=True, lock_timeout=0.3, lock_poll=0.05)
        assert lock_record(seq)["pid"] == h.proc.pid


def test_workers_open_without_the_lock_while_it_is_held(tmp_path):
    seq = tmp_path / "seq"
    with Holder(seq, seed=1) as h:
        w = SequenceWriter(seq, make_meta(1), make_rig())  # lock=False: what render workers do
        assert w.resumed and not w.locked
        w.close()  # never removes another writer's lock
        assert lock_record(seq)["pid"] == h.proc.pid


def test_stale_lock_of_a_dead_process_is_taken_over(tmp_path):
    seq = tmp_path / "seq"
    seq.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = {"pid": dead.pid, "host": socket.gethostname(), "meta_sha256": meta_digest(make_meta(7)),
             "token": "0" * 16, "meta": make_meta(7).to_dict()}
    (seq / LOCK_FILE).write_text(json.dumps(stale))
    with pytest.warns(WriterLockWarning, match=f"pid {dead.pid}.*no longer running"):
        w = SequenceWriter(seq, make_meta(1), make_rig(), lock=True)
    assert lock_record(seq)["pid"] == os.getpid() and not w.resumed
    w.close()
    assert not (seq / LOCK_FILE).exists()


@pytest.mark.slow
def test_two_synth_runs_into_one_folder_one_wins(tmp_path):
    from mhhi.sequence_validate import validate_sequence

    out = tmp_path / "seq"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmds = [[sys.executable, "-m", "mhhi", "synth", "--preset", "tiny", "--frames", "2", "--seed", str(s),
             "--workers", "1", "--out", str(out)] for s in (1, 2)]
    procs = [subprocess.Popen(c, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for c in cmds]
    res = [(p.wait(timeout=600), p.stderr.read()) for p in procs]
    codes = sorted(r for r, _ in res)
    assert codes == [0, 2], res
    winner = [k for k, (r, _) in enumerate(res) if r == 0][0]
    loser_err = res[1 - winner][1]
    assert "mhhi synth:" in loser_err and "another writer" in loser_err and "generator.config.seed" in loser_err
    assert validate_sequence(out).ok
    assert SequenceMeta.load(out).generator.seed == winner + 1
    assert not (out / LOCK_FILE).exists()
