"""Trackers from outside the package (mhhi.tracker.registry): path/to/file.py:Class, module:Class,
entry points of the group mhhi.trackers (a fake installed distribution), their sources and
errors, and `mhhi track --list`."""
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import mhhi.tracker.registry as registry
from mhhi.app.track_cmd import list_trackers
from mhhi.tracker.interface import TrackerError
from mhhi.tracker.registry import (is_file_spec, make_tracker, register, resolve_file_spec, tracker_entry,
                                   tracker_names, tracker_sources)

TRACKER_SRC = '''
import numpy as np
from mhhi.tracker.interface import FrameEstimate, Tracker


class Mine(Tracker):
    """My tracker: the first poses held."""
    name = "mine"
    defaults = {"k": 1}

    def start(self, seq, first_frame, first_poses):
        self.p = np.array(first_poses)

    def step(self, frame):
        return FrameEstimate(self.p)


helper = 3
'''


@pytest.fixture(autouse=True)
def own_registry(monkeypatch):
    """Each test registers into copies of the registry's tables (the process's stay as they were)."""
    registry.tracker_names()  # the built-ins loaded into the tables copied
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    monkeypatch.setattr(registry, "_RESOLVED", dict(registry._RESOLVED))


def test_file_and_module_trackers_resolve_by_string(tmp_path, monkeypatch):
    (tmp_path / "mine.py").write_text(TRACKER_SRC)
    (tmp_path / "broken.py").write_text("raise RuntimeError('boom')\n")
    (tmp_path / "pkgs").mkdir()
    (tmp_path / "pkgs" / "my_trackers_mod.py").write_text(TRACKER_SRC)
    monkeypatch.syspath_prepend(str(tmp_path / "pkgs"))
    monkeypatch.chdir(tmp_path)
    absolute = f"{tmp_path.resolve() / 'mine.py'}:Mine"
    e = tracker_entry("mine.py:Mine")  # relative to the current directory
    assert (e.name, e.source, e.doc) == (absolute, f"file {tmp_path.resolve() / 'mine.py'}", "My tracker: the first poses held.")
    t = make_tracker("./mine.py:Mine", k=2)
    assert t.registry_name == absolute and t.params == {"k": 2}
    # one module per resolved path, whatever the current directory: the same class again
    monkeypatch.chdir(tmp_path / "pkgs")
    assert tracker_entry(absolute).cls is e.cls and tracker_entry("../mine.py:Mine").cls is e.cls
    assert sys.modules[e.cls.__module__].__file__ == str(tmp_path.resolve() / "mine.py")
    assert type(pickle.loads(pickle.dumps(t))) is e.cls  # importable by its module name
    m = tracker_entry("my_trackers_mod:Mine")
    assert (m.name, m.source) == ("my_trackers_mod:Mine", "module my_trackers_mod") and m.cls is not e.cls
    # one clear error naming what failed
    for spec, msg in [(f"{tmp_path}/nope.py:Mine", r"no such file .*nope\.py"),
                      (f"{tmp_path}/mine.py:Nope", r"mine\.py has no 'Nope'"),
                      (f"{tmp_path}/mine.py:helper", r"helper is 3, not a mhhi\.tracker\.interface\.Tracker subclass"),
                      (f"{tmp_path}/broken.py:X", r"importing .*broken\.py failed: RuntimeError: boom"),
                      ("no_such_module_xyz:Cls", r"cannot import module 'no_such_module_xyz'"),
                      ("my_trackers_mod:", "expected module:Class"),
                      ("nope", r"unknown tracker 'nope'; registered: .*oracle.*module:Class")]:
        with pytest.raises(TrackerError, match=msg):
            make_tracker(spec)
    assert not [m for m in sys.modules if m.startswith("mhhi_tracker_file_broken")]  # a failed import is not kept
    # a registered name cannot look like a spec
    with pytest.raises(ValueError, match="without ':'"):
        register("a:b", e.cls)


def test_file_specs_are_recognised_and_made_absolute():
    assert is_file_spec("x.py:C") and is_file_spec("a/b:C") and is_file_spec("/abs/t.py:C")
    assert not is_file_spec("pkg.mod:C") and not is_file_spec("oracle")
    assert resolve_file_spec("a/b.py:C", "/base") == f"{Path('/base/a/b.py').resolve()}:C"
    assert resolve_file_spec("/x/../y/t.py:C", "/base") == f"{Path('/y/t.py').resolve()}:C"
    assert resolve_file_spec("pkg.mod:C", "/base") == "pkg.mod:C" and resolve_file_spec("oracle", "/b") == "oracle"


def _fake_distribution(site: Path) -> Path:
    """An installed distribution ``fake-plugin 1.2`` on ``site`` with three mhhi.trackers entry
    points: a good tracker, one whose module fails to import, one that is no tracker; and one
    named like a built-in."""
    site.mkdir()
    (site / "ep_good_mod.py").write_text(TRACKER_SRC)
    (site / "ep_broken_mod.py").write_text("raise RuntimeError('boom')\n")
    info = site / "fake_plugin-1.2.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-plugin\nVersion: 1.2\n")
    (info / "entry_points.txt").write_text(textwrap.dedent("""\
        [mhhi.trackers]
        ep-good = ep_good_mod:Mine
        ep-broken = ep_broken_mod:Broken
        ep-helper = ep_good_mod:helper
        frozen = ep_good_mod:Mine
        """))
    return site


def test_entry_point_plugins_load_lazily_and_a_broken_one_breaks_only_itself(tmp_path, monkeypatch, capsys):
    site = _fake_distribution(tmp_path / "site")
    monkeypatch.syspath_prepend(str(site))
    names = tracker_names()
    assert {"ep-good", "ep-broken", "ep-helper", "oracle"} <= set(names)
    src = tracker_sources()
    assert src["ep-good"] == src["ep-broken"] == "entry point fake-plugin==1.2" and src["oracle"] == "built-in"
    assert src["frozen"] == "built-in" and tracker_entry("frozen").cls.__module__ == "mhhi.tracker.baselines"
    assert "ep_good_mod" not in sys.modules  # listed, not imported
    t = make_tracker("ep-good", k=5)
    assert t.registry_name == "ep-good" and t.params == {"k": 5}
    assert tracker_entry("ep-good").source == "entry point fake-plugin==1.2"
    with pytest.raises(TrackerError, match=r"tracker plugin 'ep-broken' \(entry point 'ep_broken_mod:Broken' of "
                                           r"fake-plugin==1\.2\) cannot be loaded: RuntimeError: boom"):
        make_tracker("ep-broken")
    with pytest.raises(TrackerError, match=r"tracker plugin 'ep-helper' .*not a mhhi\.tracker\.interface\.Tracker"):
        make_tracker("ep-helper")
    list_trackers()
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines()}
    assert "entry point fake-plugin==1.2" in lines["ep-good"] and "My tracker" in lines["ep-good"]
    assert "BROKEN: tracker plugin 'ep-broken'" in lines["ep-broken"] and "RuntimeError: boom" in lines["ep-broken"]
    assert "built-in" in lines["oracle"] and "[reads ground truth]" in lines["oracle"]
    assert "[reads ground truth]" not in lines["frozen"]


def test_mhhi_track_lists_and_accepts_plugins(tmp_path):
    from gt_peeking import fake_sequence

    site = _fake_distribution(tmp_path / "site")
    seq = fake_sequence(tmp_path / "seq", n_frames=2)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}

    def mhhi(*args):
        return subprocess.run([sys.executable, "-m", "mhhi", *args], capture_output=True, text=True, timeout=300, env=env)

    r = mhhi("track", "--list")
    assert r.returncode == 0, r.stderr
    lines = {ln.split()[0]: ln for ln in r.stdout.splitlines()}
    assert "entry point fake-plugin==1.2" in lines["ep-good"] and "BROKEN" in lines["ep-broken"]
    assert "built-in" in lines["liu2011"]
    r = mhhi("track", str(seq), "--tracker", "ep-good", "--out", str(tmp_path / "run"), "--overlays", "none")
    assert r.returncode == 0 and (tmp_path / "run" / "run.json").is_file(), r.stderr
    r = mhhi("track", str(seq), "--tracker", "ep-broken", "--out", str(tmp_path / "run2"))
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert last.startswith("mhhi track: tracker plugin 'ep-broken'") and "fake-plugin==1.2" in last


def test_the_guide_shows_the_example_as_it_is():
    """docs/adding-a-tracker.md quotes examples/hold-tracker's tracker and suite verbatim."""
    root = Path(__file__).resolve().parents[2]
    guide = (root / "docs" / "adding-a-tracker.md").read_text()
    code = (root / "examples" / "hold-tracker" / "hold_tracker" / "__init__.py").read_text()
    suite = (root / "examples" / "hold-tracker" / "suite.toml").read_text()
    assert f"```python\n{code}```" in guide
    assert "```toml\n" + suite[suite.index("\nname = ") + 1:] + "```" in guide
    pyproject = (root / "examples" / "hold-tracker" / "pyproject.toml").read_text()
    assert '[project.entry-points."mhhi.trackers"]\nhold = "hold_tracker:HoldTracker"' in pyproject
    assert 'license = "MIT"' in pyproject and (root / "examples" / "hold-tracker" / "LICENSE").read_text().startswith("MIT")
