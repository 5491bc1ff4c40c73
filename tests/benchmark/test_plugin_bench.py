"""Plugin trackers in suites and on workers, and ground truth kept from them: a tracker string
(file.py:Class relative to the suite file, a name a user's module registers, an installed
entry point) resolved again by every process-pool and Dask worker; jobs of trackers that read
ground truth they did not declare fail with the reason in failures.csv."""
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

import mhhi.tracker.registry as registry
from mhhi.benchmark.runner import run_suite
from mhhi.benchmark.suite import load_suite

ROOT = Path(__file__).resolve().parents[2]
PEEKING = ROOT / "tests" / "tracker" / "gt_peeking.py"
EXAMPLE = ROOT / "examples" / "hold-tracker"


def _load_peeking():
    """tests/tracker/gt_peeking.py as the registry loads it (its fake_sequence, its classes)."""
    return sys.modules[registry.tracker_entry(f"{PEEKING}:Shift").cls.__module__]


@pytest.fixture(scope="module")
def seq_path(tmp_path_factory):
    return _load_peeking().fake_sequence(tmp_path_factory.mktemp("bench_seq") / "fake")


@pytest.fixture
def own_registry(monkeypatch):
    registry.tracker_names()
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))


def _suite(folder: Path, seq: Path, extra: str = "") -> Path:
    """A suite file in ``folder`` naming the test trackers by a path relative to it."""
    folder.mkdir(parents=True, exist_ok=True)
    rel = os.path.relpath(PEEKING, folder)
    p = folder / "suite.toml"
    p.write_text(textwrap.dedent(f"""\
        name = "withheld"
        [[sequences]]
        name = "fake"
        path = "{seq}"
        [[trackers]]
        name = "oracle"
        [[trackers]]
        name = "shift"
        tracker = "{rel}:Shift"
        params = {{ dx = 0.02 }}
        [[trackers]]
        name = "reads-gt"
        tracker = "{rel}:ReadsGt"
        [[trackers]]
        name = "opens-gt"
        tracker = "{rel}:OpensGtFile"
        """) + extra)
    return p


def test_a_suite_resolves_a_file_tracker_against_the_suite_file(tmp_path, monkeypatch):
    p = _suite(tmp_path / "suites" / "deep", tmp_path / "seq")
    monkeypatch.chdir(tmp_path)
    suite = load_suite(os.path.relpath(p, tmp_path))
    trackers = {t.name: t.tracker for t in suite.trackers}
    assert trackers["shift"] == f"{PEEKING}:Shift" and trackers["oracle"] == "oracle"
    assert {t["tracker"] for t in suite.to_dict()["trackers"]} >= {f"{PEEKING}:ReadsGt", f"{PEEKING}:OpensGtFile"}


def _check(res, out: Path, seq_path: Path):
    fails = {t: e for _, t, e in res.failures}
    assert set(fails) == {"reads-gt", "opens-gt"}, res.failures
    assert "ground truth is withheld from tracker" in fails["reads-gt"] and "declare uses_ground_truth" in fails["reads-gt"]
    assert f"opened {os.path.realpath(seq_path)}/gt/frames/000000.npz, a ground-truth file" in fails["opens-gt"]
    table = pd.read_csv(out / "failures.csv")
    assert dict(zip(table.tracker, table.error)) == fails
    df = pd.read_csv(out / "results.csv")
    assert set(df.tracker) >= {"oracle", "shift"} and not {"reads-gt", "opens-gt"} & set(df.tracker)
    v = df[(df.actor == "all") & (df.metric == "mpjpe_mm")].set_index("tracker").value
    assert v["oracle"] == pytest.approx(0.0, abs=1e-6) and v["shift"] > 1.0


def test_run_suite_on_a_process_pool_fails_only_the_peeking_jobs(seq_path, tmp_path, monkeypatch, own_registry):
    # a name registered by a user's module: spawned workers import that module again
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "my_registering_mod.py").write_text(textwrap.dedent(f"""\
        from mhhi.tracker.registry import register, tracker_entry
        register("my-shift", tracker_entry({str(PEEKING)!r} + ":Shift").cls, dx=0.05)
        """))
    monkeypatch.syspath_prepend(str(tmp_path / "mods"))
    __import__("my_registering_mod")
    p = _suite(tmp_path, seq_path, '[[trackers]]\nname = "my-shift"\n')
    res = run_suite(p, tmp_path / "out", workers=2, progress=False)
    _check(res, tmp_path / "out", seq_path)
    df = pd.read_csv(tmp_path / "out" / "results.csv")
    assert "my-shift" in set(df.tracker)


@pytest.mark.slow
def test_run_suite_on_a_dask_process_cluster_fails_only_the_peeking_jobs(seq_path, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    p = _suite(tmp_path, seq_path)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        res = run_suite(p, tmp_path / "out", scheduler=cluster, progress=False)
    _check(res, tmp_path / "out", seq_path)


@pytest.mark.slow
def test_the_example_plugin_installs_and_runs_in_mhhi_bench(tmp_path):
    """examples/hold-tracker installed offline into a folder, found through its entry point by
    `mhhi track --list` and by both workers of `mhhi bench --workers 2`; its suite parses."""
    # both persons walk 4 cm a frame along x, seen by 4 cameras around them
    seq_path = _load_peeking().fake_sequence(tmp_path / "walk", n_frames=4, n_cameras=4, walk=(0.04, 0.04))
    src = tmp_path / "src"
    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index", "-q",
                    "--target", str(target), str(src)], check=True, capture_output=True, timeout=300)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(target), os.environ.get("PYTHONPATH", "")])}

    def mhhi(*args):
        return subprocess.run([sys.executable, "-m", "mhhi", *args], capture_output=True, text=True, timeout=600,
                              env=env, cwd=tmp_path)

    r = mhhi("track", "--list")
    assert r.returncode == 0, r.stderr
    hold = [ln for ln in r.stdout.splitlines() if ln.split()[0] == "hold"]
    assert len(hold) == 1 and "entry point mhhi-hold-tracker==0.1.0" in hold[0], r.stdout
    (tmp_path / "two.toml").write_text(textwrap.dedent(f"""\
        name = "two"
        [[sequences]]
        name = "fake"
        path = "{seq_path}"
        [[trackers]]
        name = "hold"
        [[trackers]]
        name = "frozen"
        """))
    r = mhhi("bench", "two.toml", "--out", "out", "--workers", "2")
    assert r.returncode == 0, r.stdout + r.stderr
    df = pd.read_csv(tmp_path / "out" / "results.csv")
    assert set(df.tracker) == {"hold", "frozen"} and pd.read_csv(tmp_path / "out" / "failures.csv").empty
    v = df[(df.actor == "all") & (df.metric == "mpjpe_mm")].set_index("tracker").value
    # following the silhouettes beats holding still
    assert v["hold"] < 0.5 * v["frozen"]
    code = f"from mhhi.benchmark.suite import load_suite; print([t.tracker for t in load_suite({str(EXAMPLE / 'suite.toml')!r}).trackers])"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0 and "'hold'" in r.stdout and "'liu2011'" in r.stdout, r.stderr
