"""Fault injection: bad inputs, damaged files and kills, each through the command line.

Every case of :data:`CASES` is one row: the command, the damage done to a copy of a small
world first (a three-frame sequence of capsule actors, an oracle run of it, a finished bench
results folder), the exit status and the words the one-line message must hold. For every
case the test also checks that no Python traceback is printed and that nothing already on
disk changed (every file of the world but the command's own output ``new`` hashes the same
before and after). The kills (SIGINT and SIGKILL during ``mhhi synth`` and ``mhhi bench``) run
the command as a subprocess and compare the resumed result byte for byte with an
uninterrupted one. ``DEFECT`` marks the cases of issue 23's numbered defects (they failed
before their fixes).
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import write_capsule_sequence
from mhhi.app.cli import main
from mhhi.run import RunWriter

REPO = Path(__file__).resolve().parents[2]


# --------------------------------------------------------------------------- the world


@pytest.fixture(scope="module")
def world(tmp_path_factory, skeleton):
    """``seq`` (3 frames, 2 cameras, capsule actors), ``other`` (another sequence), ``run`` (an
    oracle run of ``seq``), ``results`` (a finished bench of ``seq``), made once; cases get copies."""
    root = tmp_path_factory.mktemp("faults")
    seq = write_capsule_sequence(root / "seq", skeleton, "hug-tiny")
    write_capsule_sequence(root / "other", skeleton, "dance-tiny", n_frames=4)
    w = RunWriter(root / "run", tracker="oracle", params={}, sequence=seq, frames=range(seq.n_frames))
    for cam in seq.camera_names:
        for f in range(seq.n_frames):
            w.write_labels(cam, f, seq.gt.person_labels(cam, f))
    w.finalize(seq.gt.poses(), vertices={a.name: a.skin(seq.gt.poses()[:, i]) for i, a in enumerate(seq.actors)},
               timings={"total": np.full(seq.n_frames, 0.5)})
    (root / "suite.toml").write_text(SUITE.format(seq=root / "seq"))
    assert main(["bench", str(root / "suite.toml"), "--out", str(root / "results"), "--workers", "1"]) == 0
    assert main(["leaderboard", "baseline", str(root / "results"), "--baseline", str(root / "baseline.json")]) == 0
    shutil.rmtree(root / "results" / "leaderboard", ignore_errors=True)
    return root


SUITE = """name = "faults"
[[sequences]]
name = "hug-tiny"
path = "{seq}"
[[trackers]]
name = "oracle"
[[trackers]]
name = "frozen"
"""


def _digest(root: Path, skip: str = "new") -> dict[str, str]:
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if rel.parts[0] == skip or not p.is_file() or "__pycache__" in rel.parts:
            continue
        out[str(rel)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


# --------------------------------------------------------------------------- damage helpers


def _json_edit(rel: str, fn: Callable[[dict], None]) -> Callable[[Path], None]:
    def damage(w: Path) -> None:
        p = w / rel
        d = json.loads(p.read_text())
        fn(d)
        p.write_text(json.dumps(d, indent=2))
    return damage


def _write(rel: str, data: bytes | str) -> Callable[[Path], None]:
    def damage(w: Path) -> None:
        p = w / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data.encode() if isinstance(data, str) else data)
    return damage


def _truncate(rel: str, keep: float = 0.5) -> Callable[[Path], None]:
    def damage(w: Path) -> None:
        p = w / rel
        b = p.read_bytes()
        p.write_bytes(b[: int(len(b) * keep)])
    return damage


def _delete(rel: str) -> Callable[[Path], None]:
    def damage(w: Path) -> None:
        p = w / rel
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    return damage


def _yml_replace(old: str, new: str) -> Callable[[Path], None]:
    def damage(w: Path) -> None:
        p = w / "seq" / "calibration" / "intri.yml"
        s = p.read_text()
        assert old in s, (old, s[:400])
        p.write_text(s.replace(old, new, 1))
    return damage


def _yml_first_number(value: str) -> Callable[[Path], None]:
    """intri.yml with the first entry of camera cam00's K (fx) replaced by ``value``."""
    def damage(w: Path) -> None:
        p = w / "seq" / "calibration" / "intri.yml"
        s = p.read_text()
        i = s.index("data: [", s.index("K_cam00")) + len("data: [")
        j = s.index(",", i)
        p.write_text(s[:i] + " " + value + s[j:])
    return damage


def _extri_rot_scaled(k: float) -> Callable[[Path], None]:
    """extri.yml with camera cam00's rotation (``Rot`` and its Rodrigues vector ``R``) scaled by ``k``."""
    def damage(w: Path) -> None:
        import cv2

        p = w / "seq" / "calibration" / "extri.yml"
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
        names = [fs.getNode("names").at(i).string() for i in range(fs.getNode("names").size())]
        mats = {f"{k_}_{n}": fs.getNode(f"{k_}_{n}").mat() for n in names for k_ in ("R", "Rot", "T")}
        fs.release()
        mats["Rot_cam00"] = mats["Rot_cam00"] * k
        out = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
        out.startWriteStruct("names", cv2.FILE_NODE_SEQ)
        for n in names:
            out.write("", n)
        out.endWriteStruct()
        for key, m in mats.items():
            out.write(key, m)
        out.release()
    return damage


def _png_header(width: int, height: int) -> bytes:
    """A PNG that claims ``width x height`` in its IHDR (valid chunks and CRCs, an empty image
    stream): what a decoder would allocate before finding out."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return len(body).to_bytes(4, "big") + kind + body + zlib.crc32(kind + body).to_bytes(4, "big")
    ihdr = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([8, 0, 0, 0, 0])
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")


def _npz_nan(rel: str) -> Callable[[Path], None]:
    def damage(w: Path) -> None:
        p = w / rel
        d = dict(np.load(p))
        d["poses"] = np.full_like(d["poses"], np.nan)
        with open(p, "wb") as fh:
            np.savez(fh, **d)
    return damage


def _then(*fns: Callable[[Path], None]) -> Callable[[Path], None]:
    def damage(w: Path) -> None:
        for f in fns:
            f(w)
    return damage


def _suite(text: str) -> Callable[[Path], None]:
    def damage(w: Path) -> None:
        (w / "bad.toml").write_text(text.format(seq=w / "seq"))
    return damage


def _synth_config(**cfg) -> Callable[[Path], None]:
    return _write("cfg.json", json.dumps(cfg))


# --------------------------------------------------------------------------- the table


@dataclass(frozen=True)
class Case:
    id: str
    argv: tuple[str, ...]  # "{w}" is the case's world copy
    damage: Callable[[Path], None] | None
    rc: int
    words: tuple[str, ...]
    defect: str = ""  # issue 23's numbered defect this case covers
    stdout: bool = False  # the words are on stdout (a report), not stderr
    keep: tuple[str, ...] = field(default=())  # extra world parts the command may change
    argparse: bool = False  # refused by argparse: its usage lines, then the error


S, R, O = "{w}/seq", "{w}/run", "{w}/other"
CASES = [
    # ---- sequences: meta.json
    Case("meta missing", ("inspect", S), _delete("seq/meta.json"), 1, ("meta.json",), stdout=True),
    Case("meta key misspelt", ("track", S, "--tracker", "oracle", "--out", "{w}/new"),
         _json_edit("seq/meta.json", lambda d: d.__setitem__("n_frame", d.pop("n_frames"))), 2, ("meta.json", "n_frame")),
    Case("meta key missing", ("track", S, "--tracker", "oracle", "--out", "{w}/new"),
         _json_edit("seq/meta.json", lambda d: d.pop("fps")), 2, ("meta.json", "fps")),
    Case("meta not JSON", ("score", S, R), _write("seq/meta.json", "{\"name\": "), 2, ("meta.json",)),
    Case("frame count mismatch", ("inspect", S), _json_edit("seq/meta.json", lambda d: d.__setitem__("n_frames", 5)),
         1, ("missing",), stdout=True),
    # ---- sequences: images and ground truth
    Case("corrupt png frame 0", ("inspect", S, "--deep"), _truncate("seq/images/cam00/000000.png"), 1,
         ("images/cam00/000000.png", "truncated PNG"), stdout=True),
    Case("corrupt png last frame", ("track", S, "--tracker", "frozen", "--out", "{w}/new", "--overlays", "all"),
         _truncate("seq/images/cam01/000002.png"), 2, ("images/cam01/000002.png", "truncated PNG")),
    Case("corrupt gt npz frame 0", ("score", S, R), _truncate("seq/gt/frames/000000.npz"), 2, ("gt/frames/000000.npz",)),
    Case("corrupt gt npz last frame", ("score", S, R), _truncate("seq/gt/frames/000002.npz"), 2,
         ("gt/frames/000002.npz",)),
    Case("NaN poses in gt", ("score", S, R), _npz_nan("seq/gt/frames/000001.npz"), 2, ("000001.npz", "finite")),
    Case("wrong image size", ("inspect", S, "--deep"), _write("seq/images/cam00/000001.png", _png_header(50, 40)), 1,
         ("000001.png", "50x40", "calibration"), stdout=True),
    Case("20000x20000 png header", ("track", S, "--tracker", "frozen", "--out", "{w}/new", "--overlays", "all"),
         _write("seq/images/cam00/000000.png", _png_header(20000, 20000)), 2,
         ("images/cam00/000000.png", "20000x20000", "not decoded"), defect="3"),
    # ---- sequences: calibration
    Case("NaN calibration", ("track", S, "--tracker", "oracle", "--out", "{w}/new"), _yml_first_number(".nan"), 2,
         ("calibration", "cam00", "finite")),
    Case("singular calibration (fx = 0)", ("track", S, "--tracker", "oracle", "--out", "{w}/new"),
         _yml_first_number("0."), 2, ("calibration", "cam00", "focal lengths must be positive")),
    Case("rotation not orthonormal", ("score", S, R), _extri_rot_scaled(2.0), 2, ("calibration", "cam00", "rotation")),
    Case("camera missing from calibration", ("track", S, "--tracker", "oracle", "--out", "{w}/new"),
         _json_edit("seq/meta.json", lambda d: d["cameras"].append("cam09")), 2, ("cam09",)),
    Case("huge calibration image size", ("track", S, "--tracker", "oracle", "--out", "{w}/new"),
         _then(_yml_replace("H_cam00: 72", "H_cam00: 3000000"), _yml_replace("W_cam00: 96", "W_cam00: 2000000")), 2,
         ("cam00", "2000000x3000000", "limit"), defect="3"),
    Case("../ in a camera name", ("inspect", S), _json_edit("seq/meta.json", lambda d: d["cameras"].__setitem__(0, "../x")),
         1, ("../x",), stdout=True),
    # ---- synth: options and configs (refused before any work)
    Case("synth 1e8 frames", ("synth", "--preset", "tiny", "--frames", "100000000", "--out", "{w}/new"), None, 2,
         ("n_frames", "999999"), defect="3"),
    Case("synth texture 60000", ("synth", "--config", "{w}/cfg.json", "--out", "{w}/new"),
         _synth_config(preset="tiny", texture_size=60000), 2, ("texture_size", "8192"), defect="3"),
    Case("synth unknown config key", ("synth", "--config", "{w}/cfg.json", "--out", "{w}/new"),
         _synth_config(preset="tiny", n_frame=3), 2, ("n_frame",)),
    Case("synth config not JSON", ("synth", "--config", "{w}/cfg.json", "--out", "{w}/new"), _write("cfg.json", "{"),
         2, ("cfg.json",)),
    Case("synth spp 0", ("synth", "--preset", "tiny", "--spp", "0", "--out", "{w}/new"), None, 2, ("spp",)),
    Case("synth into another sequence", ("synth", "--preset", "tiny", "--frames", "3", "--out", S), None, 2,
         ("name: 'hug-tiny' -> ", "nothing was written", "--overwrite"), defect="7"),
    Case("synth unknown preset", ("synth", "--preset", "huge", "--out", "{w}/new"), None, 2, ("huge", "invalid choice"),
         argparse=True),
    # ---- track: options and outputs
    Case("track unknown tracker", ("track", S, "--tracker", "nonesuch", "--out", "{w}/new"), None, 2,
         ("nonesuch", "invalid choice"), argparse=True),
    Case("track seed=1.5", ("track", S, "--tracker", "noisy-oracle", "--param", "seed=1.5", "--out", "{w}/new"), None, 2,
         ("seed", "1.5", "integer"), defect="6"),
    Case("track seed=true", ("track", S, "--tracker", "noisy-oracle", "--param", "seed=true", "--out", "{w}/new"), None,
         2, ("seed", "True", "integer"), defect="6"),
    Case("track param without =", ("track", S, "--tracker", "oracle", "--param", "seed", "--out", "{w}/new"), None, 2,
         ("KEY=VALUE",)),
    Case("track bad --init", ("track", S, "--tracker", "frozen", "--init", "{w}/init.npy", "--out", "{w}/new"),
         lambda w: np.save(w / "init.npy", np.zeros((3, 5))), 2, ("init.npy",)),
    Case("track unwritable --out", ("track", S, "--tracker", "oracle", "--out", "/sys/mhhi-faults/run"), None, 2,
         ("/sys/mhhi-faults",), defect="4"),
    Case("track --out is a file", ("track", S, "--tracker", "oracle", "--out", "{w}/new"), _write("new", "x"), 2,
         ("new", "not a folder"), keep=("new",)),
    Case("track not a sequence", ("track", "{w}/run", "--tracker", "oracle", "--out", "{w}/new"), None, 2,
         ("meta.json",)),
    Case("track over a finished run", ("track", S, "--tracker", "oracle", "--out", R), None, 2,
         ("finished run", "--overwrite")),
    # ---- damaged runs
    Case("zero-byte poses.npy", ("score", S, R), _write("run/poses.npy", b""), 2, ("poses.npy", "0 bytes"), defect="4"),
    Case("garbage timings.csv", ("score", S, R), _write("run/timings.csv", "x;y\n1;2\n"), 2, ("timings.csv", "header"),
         defect="4"),
    Case("truncated vertices", ("score", S, R), _truncate("run/vertices/A.npy", 0.6), 2, ("vertices/A.npy",),
         defect="4"),
    Case("run.json missing key", ("score", S, R), _json_edit("run/run.json", lambda d: d.pop("frames")), 2,
         ("run.json", "frames")),
    Case("run of another sequence", ("score", O, R), None, 2, ("hug-tiny", "dance-tiny"), defect="2"),
    Case("check-run of another sequence", ("check-run", R, "--sequence", O), None, 1, ("hug-tiny", "dance-tiny"),
         stdout=True, defect="2"),
    # ---- suites and benches
    Case("suite syntax error", ("bench", "{w}/bad.toml", "--out", "{w}/new"), _suite("name = \"x\n[[sequences]]"), 2,
         ("bad.toml",)),
    Case("suite unknown tracker", ("bench", "{w}/bad.toml", "--out", "{w}/new"),
         _suite(SUITE.replace('name = "frozen"', 'name = "nonesuch"')), 2, ("bad.toml", "nonesuch")),
    Case("suite unknown key", ("bench", "{w}/bad.toml", "--out", "{w}/new"), _suite(SUITE + "colour = 1\n"), 2,
         ("bad.toml", "colour")),
    Case("suite missing", ("bench", "{w}/nosuch.toml", "--out", "{w}/new"), None, 2, ("nosuch.toml",)),
    Case("gate on an empty baseline", ("leaderboard", "check", "{w}/results", "--baseline", "{w}/empty.json"),
         _json_edit("baseline.json", lambda d: d.__setitem__("entries", [])), 1, ("gates nothing",), defect="5",
         stdout=True),
    Case("gate on another suite's baseline", ("leaderboard", "check", "{w}/results", "--baseline", "{w}/baseline.json"),
         _json_edit("baseline.json", lambda d: [e.__setitem__("sequence", "elsewhere") for e in d["entries"]]), 1,
         ("none of",), defect="5", stdout=True),
    Case("leaderboard of a non-results folder", ("leaderboard", "build", S, "--out", "{w}/new"), None, 2,
         ("results.csv",)),
    # ---- export and import
    Case("export unknown format", ("export", R, "--format", "fbx", "--out", "{w}/new", "--sequence", S), None, 2,
         ("fbx",)),
    Case("import a missing calibration", ("import", "easymocap", "{w}/nothing", "--out", "{w}/new"), None, 2,
         ("nothing",)),
]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_fault(case: Case, world: Path, tmp_path: Path, capsys):
    w = tmp_path / "w"
    shutil.copytree(world, w, symlinks=True)
    if case.damage is not None:
        case.damage(w)
    if case.id == "gate on an empty baseline":
        shutil.move(w / "baseline.json", w / "empty.json")
    before = _digest(w)
    argv = [a.replace("{w}", str(w)) for a in case.argv]
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own refusals (exit 2, a usage line)
        rc = exc.code
    out = capsys.readouterr()
    text = out.out if case.stdout else out.err
    assert rc == case.rc, (rc, out.out[-2000:], out.err[-2000:])
    for word in case.words:
        assert word.replace("{w}", str(w)) in text, (word, text[-3000:])
    assert "Traceback" not in out.out + out.err and "internal error" not in out.err, out.err
    after = _digest(w)
    for k in case.keep:
        before = {p: h for p, h in before.items() if not p.startswith(k)}
        after = {p: h for p, h in after.items() if not p.startswith(k)}
    assert after == before, sorted(set(after.items()) ^ set(before.items()))
    if not case.stdout and not case.argparse:  # one clear message, not a cascade
        lines = [ln for ln in re.split(r"[\r\n]", out.err)
                 if ln.strip() and not ln.startswith("usage:") and not re.search(r"\d+%\|", ln)]  # progress bars
        assert 1 <= len(lines) <= 2, out.err


def test_the_table_covers_every_numbered_defect():
    assert {c.defect for c in CASES} - {""} == {"2", "3", "4", "5", "6", "7"}  # 1 (two writers): test_writer_lock.py
    assert len(CASES) >= 40


def test_debug_shows_the_traceback(world, tmp_path, capsys):
    """The same internal failure: one line without ``--debug``, the exception with it."""
    from mhhi.app import cli

    def boom(args):
        raise RuntimeError("a bug")

    p = cli.build_parser
    try:
        cli.build_parser = lambda: _with_func(p(), boom)
        assert main(["inspect", str(world / "seq")]) == 1
        err = capsys.readouterr().err
        assert err.startswith("mhhi inspect: internal error: RuntimeError: a bug") and "--debug" in err
        with pytest.raises(RuntimeError, match="a bug"):
            main(["inspect", str(world / "seq"), "--debug"])
    finally:
        cli.build_parser = p


def _with_func(parser, fn):
    parser._subparsers._group_actions[0].choices["inspect"].set_defaults(func=fn)
    return parser


# --------------------------------------------------------------------------- kills, as a user would


#: ``python -m mhhi`` as a terminal starts it: SIGINT unblocked and handled by Python, whatever the
#: test process's own mask and handlers are (a blocked or ignored SIGINT is inherited through exec)
_AS_FROM_A_TERMINAL = ("import runpy, signal, sys; signal.pthread_sigmask(signal.SIG_SETMASK, []); "
                       "signal.signal(signal.SIGINT, signal.default_int_handler); sys.argv[0] = 'mhhi'; "
                       "runpy.run_module('mhhi', run_name='__main__', alter_sys=True)")


def _mhhi(*args: str, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-c", _AS_FROM_A_TERMINAL, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True, **kw)


def _signal_state(pid: int) -> list[str]:
    """The process's signal masks (/proc), for a failure message."""
    return [ln for ln in Path(f"/proc/{pid}/status").read_text().splitlines() if ln.startswith("Sig")]


def _wait_for(pred: Callable[[], bool], proc: subprocess.Popen, timeout: float = 240.0) -> None:
    t0 = time.monotonic()
    while not pred():
        assert proc.poll() is None, ("finished before the kill", proc.communicate())
        assert time.monotonic() - t0 < timeout, "timed out waiting"
        time.sleep(0.05)


#: 8 frames: after the first finished one, seconds of work are left for the interrupt to land in,
#: even when the test's own polling is slowed down by a loaded machine
SYNTH = dict(preset="tiny", interaction="handshake", n_frames=8, spp=2, seed=5, actor_faces=5000, texture_size=64, n_cameras=2)


def _files(root: Path) -> dict[str, bytes]:
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            b = p.read_bytes()
            if p.name == "meta.json":
                d = json.loads(b)
                d.pop("created", None)
                b = json.dumps(d, sort_keys=True).encode()
            out[str(p.relative_to(root))] = b
    return out


@pytest.mark.slow
def test_synth_interrupted_then_killed_resumes_byte_identical(tmp_path):
    """Ctrl-C (SIGINT to the process group, two workers): exit 130, one message saying how many
    frames were kept and how to resume, no traceback from the command or its workers. Then
    SIGKILL of the resumed run, a stale temporary file planted: the third run finishes, removes
    the leftovers, and the sequence equals an uninterrupted one byte for byte (but meta.json's
    creation time)."""
    from mhhi.synth.pipeline import SynthConfig, synthesize

    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(SYNTH))
    ref = synthesize(SynthConfig(**SYNTH), tmp_path / "ref", workers=1, progress=False)
    out = tmp_path / "out"
    args = ("synth", "--config", str(cfg), "--out", str(out))

    def frame_done(k):
        return lambda: all((out / "gt" / "person_labels" / c / f"{k:06d}.png").is_file() for c in ("cam00", "cam01")) \
            and (out / "images" / "cam01" / f"{k:06d}.png").is_file()

    p = _mhhi(*args, "--workers", "2")
    # the first finished frame, whichever it is: frame 0 may go to the worker that starts last and
    # then finish last, when the run is already ending
    _wait_for(lambda: any(frame_done(k)() for k in range(SYNTH["n_frames"])), p)
    state = _signal_state(p.pid)
    os.killpg(p.pid, signal.SIGINT)
    so, se = p.communicate(timeout=120)
    assert p.returncode == 130, (state, so, se)
    assert "Traceback" not in so + se, se
    msg = [ln for ln in se.splitlines() if ln.startswith("mhhi synth: interrupted")]
    assert len(msg) == 1 and "frames are complete and kept" in msg[0] and "run the same command again" in msg[0], se

    p = _mhhi(*args, "--workers", "1")
    _wait_for(frame_done(2), p)
    os.killpg(p.pid, signal.SIGKILL)
    p.communicate(timeout=60)
    stale = out / "images" / "cam00" / ".000003.png.tmp-0123456789abcdef"
    stale.write_bytes(b"half")
    p = _mhhi(*args, "--workers", "1")
    so, se = p.communicate(timeout=600)
    assert p.returncode == 0, (so, se)
    assert not stale.exists() and "Traceback" not in se
    a, b = _files(ref), _files(out)
    assert sorted(a) == sorted(b)
    assert [k for k in a if a[k] != b[k]] == []


SLEEPY = '''
import time
import numpy as np
from mhhi.tracker.interface import FrameEstimate, Tracker


class Sleepy(Tracker):
    """The first poses held, a quarter second per frame: a job slow enough to kill."""
    name = "sleepy"

    def start(self, seq, first_frame, first_poses):
        self.p = np.array(first_poses, dtype=np.float64)

    def step(self, frame):
        time.sleep(0.25)
        return FrameEstimate(poses=self.p.copy())
'''


@pytest.mark.slow
def test_bench_killed_resumes_to_the_same_tables(world, tmp_path):
    """SIGKILL of ``mhhi bench`` after its first finished job: the rerun runs only the rest and
    its tables equal those of an uninterrupted bench (the rows but wall times)."""
    (tmp_path / "sleepy.py").write_text(SLEEPY)
    suite = SUITE.format(seq=world / "seq") + '[[trackers]]\nname = "sleepy"\ntracker = "sleepy.py:Sleepy"\n' \
        + '[[trackers]]\nname = "sleepy2"\ntracker = "sleepy.py:Sleepy"\n'
    (tmp_path / "s.toml").write_text(suite)
    assert main(["bench", str(tmp_path / "s.toml"), "--out", str(tmp_path / "ref"), "--workers", "1"]) == 0
    out = tmp_path / "out"
    p = _mhhi("bench", str(tmp_path / "s.toml"), "--out", str(out), "--workers", "1")
    _wait_for(lambda: len(list(out.glob("jobs/*/*/score.json"))) >= 1, p)
    os.killpg(p.pid, signal.SIGKILL)
    p.communicate(timeout=60)
    done = {q.parent.name for q in out.glob("jobs/*/*/score.json")}
    assert 1 <= len(done) < 4
    todo = sorted({"oracle", "frozen", "sleepy", "sleepy2"} - done)[0]  # a job the rerun runs
    stale = [out / ".results.csv.tmp-0123456789abcdef", out / "jobs" / "hug-tiny" / todo / "run" / ".poses.npy.tmp-0a"]
    for q in stale:
        q.parent.mkdir(parents=True, exist_ok=True)
        q.write_bytes(b"half")
    p = _mhhi("bench", str(tmp_path / "s.toml"), "--out", str(out), "--workers", "1")
    so, se = p.communicate(timeout=300)
    assert p.returncode == 0 and "Traceback" not in se, (so, se)
    assert not any(q.exists() for q in stale)
    import pandas as pd

    def table(root):
        t = pd.read_csv(root / "results.csv")
        return t[t.metric != "seconds_per_frame"].sort_values(list(t.columns)).reset_index(drop=True)

    pd.testing.assert_frame_equal(table(tmp_path / "ref"), table(out))
