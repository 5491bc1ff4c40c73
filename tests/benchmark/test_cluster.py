"""Runs on a Dask cluster as a user starts one: a scheduler and two worker processes started by
hand (``dask scheduler`` / ``dask worker``), ``mhhi bench --scheduler ADDR`` giving the numbers
of a local run; and without Dask installed, ``--scheduler`` is one clear error naming the
``mhhi[distributed]`` extra."""
import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from mhhi.app.cli import main
from mhhi.executor import DASK_HINT, DaskMissingError, make_executor

PY = sys.executable  # the repository's venv python, the one running the tests
SUITE = """name = "cluster"
[[sequences]]
name = "tiny3"
synth = { preset = "tiny", interaction = "handshake", seed = 1, n_frames = 3, actor_faces = 8000, texture_size = 512 }
[[trackers]]
name = "oracle"
[[trackers]]
name = "frozen"
"""


def _no_dask(monkeypatch):
    """Make ``import dask.distributed`` fail here as it does where Dask is not installed."""
    monkeypatch.setitem(sys.modules, "dask.distributed", None)


def _mhhi_lines(err: str) -> list[str]:
    """The ``mhhi CMD: ...`` messages in ``err`` (one may follow a progress bar on its line)."""
    return re.findall(r"mhhi [a-z-]+: [^\r\n]*", err)


def test_missing_dask_is_an_import_and_value_error_naming_the_extra(monkeypatch):
    _no_dask(monkeypatch)
    with pytest.raises(DaskMissingError) as e:
        make_executor(scheduler="tcp://10.0.0.5:8786")
    assert isinstance(e.value, ImportError) and isinstance(e.value, ValueError)
    assert 'pip install "mhhi[distributed]"' == DASK_HINT and DASK_HINT in str(e.value)
    assert "tcp://10.0.0.5:8786" in str(e.value)
    # without a scheduler nothing needs Dask
    assert make_executor(workers=1).kind == "inline"


def test_bench_with_a_scheduler_but_no_dask_is_one_clear_error(monkeypatch, tmp_path, capsys):
    _no_dask(monkeypatch)
    seq = tmp_path / "not-a-sequence"
    seq.mkdir()
    suite = tmp_path / "s.toml"
    suite.write_text(f'name = "x"\n[[sequences]]\nname = "a"\npath = "{seq.as_posix()}"\n[[trackers]]\nname = "oracle"\n')
    rc = main(["bench", str(suite), "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:1"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "Traceback" not in err
    lines = _mhhi_lines(err)
    assert len(lines) == 1 and lines[0].startswith("mhhi bench: ") and DASK_HINT in lines[0], err


# Slow only because `synthesize` builds the actors, motion and plates (and starts its progress
# bar) before it asks for the executor, so the error comes after those local stages.
@pytest.mark.slow
def test_synth_with_a_scheduler_but_no_dask_is_one_clear_error(monkeypatch, tmp_path, capsys):
    _no_dask(monkeypatch)
    rc = main(["synth", "--preset", "tiny", "--frames", "2", "--out", str(tmp_path / "seq"),
               "--scheduler", "tcp://127.0.0.1:1"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "Traceback" not in err
    lines = _mhhi_lines(err)
    assert len(lines) == 1 and lines[0].startswith("mhhi synth: ") and DASK_HINT in lines[0], err


def _group_pids(procs) -> set[int]:
    """Every live process of the process groups of ``procs`` (each started in its own session)."""
    import psutil

    pids = set()
    for p in psutil.process_iter(["pid"]):
        try:
            if os.getpgid(p.pid) in {q.pid for q in procs}:
                pids.add(p.pid)
        except (ProcessLookupError, PermissionError, psutil.Error):
            pass
    return pids


def _alive(pids: set[int]) -> set[int]:
    import psutil

    return {p for p in pids if psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE}


@contextlib.contextmanager
def _hand_started_cluster(tmp: Path, n_workers: int = 2, timeout: float = 60.0):
    """A ``dask scheduler`` and ``n_workers`` ``dask worker`` processes (one process, one thread
    each) on 127.0.0.1, as a user starts them; yields ``(address, client, procs)``. Torn down
    on exit: a cluster shutdown through the client, then SIGTERM and finally SIGKILL to each
    process group; the caller checks that nothing is left."""
    from distributed import Client

    sched_file = tmp / "scheduler.json"
    logs = tmp / "logs"
    logs.mkdir()
    procs: list[subprocess.Popen] = []
    client = None

    def start(name, args):
        with open(logs / f"{name}.log", "wb") as log:
            p = subprocess.Popen([PY, "-m", *args], stdout=log, stderr=subprocess.STDOUT, cwd=tmp,
                                 start_new_session=True)  # own process group: the nanny's worker goes with it
        procs.append(p)
        return p

    def log_tail():
        return "\n".join(f"--- {f.name}\n" + f.read_text(errors="replace")[-2000:] for f in sorted(logs.glob("*.log")))

    try:
        sched = start("scheduler", ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                                    "--no-dashboard", "--scheduler-file", str(sched_file)])
        t0 = time.monotonic()
        while not sched_file.is_file() or not sched_file.read_text().strip():
            assert sched.poll() is None and time.monotonic() - t0 < timeout, f"no scheduler file\n{log_tail()}"
            time.sleep(0.2)
        for k in range(n_workers):
            start(f"worker{k}", ["distributed.cli.dask_worker", "--scheduler-file", str(sched_file),
                                 "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                                 "--local-directory", str(tmp / "worker-space")])
        client = Client(scheduler_file=str(sched_file), timeout=timeout)
        try:
            client.wait_for_workers(n_workers, timeout=timeout)
        except Exception as exc:
            pytest.fail(f"{n_workers} workers did not register: {exc}\n{log_tail()}")
        address = json.loads(sched_file.read_text())["address"]
        yield address, client, procs
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.shutdown()  # asks the scheduler to close the workers and itself
            with contextlib.suppress(Exception):
                client.close()
        for sig, wait in ((None, 20.0), (signal.SIGTERM, 10.0), (signal.SIGKILL, 5.0)):
            if not _alive(_group_pids(procs)) and all(p.poll() is not None for p in procs):
                break
            if sig is not None:
                for p in procs:
                    with contextlib.suppress(ProcessLookupError, PermissionError):
                        os.killpg(p.pid, sig)
            t0 = time.monotonic()
            while time.monotonic() - t0 < wait and (any(p.poll() is None for p in procs) or _alive(_group_pids(procs))):
                time.sleep(0.2)
        for p in procs:
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=1)


@pytest.mark.slow
def test_bench_on_a_hand_started_scheduler_and_two_workers_matches_a_local_run(tmp_path):
    pytest.importorskip("distributed")
    suite = tmp_path / "cluster.toml"
    suite.write_text(SUITE)
    bench = [PY, "-m", "mhhi", "bench", str(suite)]
    with _hand_started_cluster(tmp_path) as (address, client, procs):
        assert address.startswith("tcp://127.0.0.1:")
        pids = _group_pids(procs)  # scheduler, both nannies and their worker processes
        assert len(pids) >= 5
        run = subprocess.run([*bench, "--out", str(tmp_path / "cluster"), "--scheduler", address],
                             capture_output=True, text=True, timeout=180)
        assert run.returncode == 0, run.stdout + run.stderr
        executed = client.run(lambda dask_worker: dask_worker.state.executed_count)
        pids |= _group_pids(procs)
    # the 3 frames of the sequence and the 2 (sequence, tracker) jobs all ran on the two workers
    assert len(executed) == 2 and sum(executed.values()) == 3 + 2, executed
    # and nothing of the cluster is left
    assert all(p.poll() is not None for p in procs)
    assert not _alive(pids), f"stray cluster processes: {sorted(_alive(pids))}"

    local = subprocess.run([*bench, "--out", str(tmp_path / "local"), "--workers", "1"],
                           capture_output=True, text=True, timeout=180)
    assert local.returncode == 0, local.stdout + local.stderr
    on_cluster = pd.read_csv(tmp_path / "cluster" / "results.csv")
    here = pd.read_csv(tmp_path / "local" / "results.csv")
    assert set(on_cluster.tracker) == {"oracle", "frozen"} and set(on_cluster.sequence) == {"tiny3"}
    assert pd.read_csv(tmp_path / "cluster" / "failures.csv").empty
    keep = on_cluster.metric != "seconds_per_frame"  # the wall time is the one number that differs
    assert keep.sum() > 0 and (~keep).sum() > 0
    pd.testing.assert_frame_equal(on_cluster[keep].reset_index(drop=True), here[here.metric != "seconds_per_frame"].reset_index(drop=True))
    # the oracle is the ground truth: a real score, not an empty table
    v = on_cluster[(on_cluster.actor == "all") & (on_cluster.metric == "marker_mean_mm")].set_index("tracker").value
    assert v["oracle"] == pytest.approx(0.0, abs=1e-3) and v["frozen"] > 0.1
