"""Import rules of docs/architecture.md, and the one installed namespace ``mhhi``.

Layers, bottom to top: the core (``mhhi/`` less ``mhhi/app/``); synth, tracker and metrics on
the core; benchmark over those three; leaderboards over metrics and benchmark; the app
(``mhhi/app/``: command line, demo, handlers, and ``mhhi/__main__.py``, which is the program
``python -m mhhi`` and not a module anything imports) over everything. No exemptions.
"""
import ast
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = {"core": ROOT / "mhhi", "synth": ROOT / "synth", "tracker": ROOT / "tracker", "metrics": ROOT / "metrics",
           "benchmark": ROOT / "benchmark", "leaderboards": ROOT / "leaderboards", "app": ROOT / "mhhi" / "app"}
ALLOWED = {
    "core": set(),
    "synth": {"core"},
    "tracker": {"core"},
    "metrics": {"core"},
    "benchmark": {"core", "synth", "tracker", "metrics"},
    "leaderboards": {"core", "metrics", "benchmark"},
    "app": {"core", "synth", "tracker", "metrics", "benchmark", "leaderboards"},
}
UPPER = ("synth", "tracker", "metrics", "benchmark", "leaderboards", "app")


def _layer_of_file(path: Path) -> str:
    if FOLDERS["app"] in path.parents or path == ROOT / "mhhi" / "__main__.py":
        return "app"
    for name, folder in FOLDERS.items():
        if folder in path.parents:
            return name
    raise AssertionError(path)


def _module_of_file(path: Path) -> list[str]:
    """Dotted installed name of a source file as a list (mhhi/app/cli.py -> [mhhi, app, cli])."""
    rel = path.relative_to(ROOT).with_suffix("").parts
    parts = list(rel) if rel[0] == "mhhi" else ["mhhi", *rel]
    return parts[:-1] if parts[-1] == "__init__" else parts


def _imports(path: Path):
    """Absolute dotted names of every module a file imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    pkg = _module_of_file(path)
    if path.name != "__init__.py":
        pkg = pkg[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[:len(pkg) - node.level + 1]
                yield ".".join(base + ([node.module] if node.module else []))
            elif node.module:
                yield node.module


def _layer_of_module(name: str) -> str | None:
    parts = name.split(".")
    if parts[0] != "mhhi":
        return None
    if len(parts) > 1 and parts[1] in UPPER:
        return parts[1]
    return "core"


def _sources(layer: str):
    files = FOLDERS[layer].rglob("*.py")
    return [f for f in files if _layer_of_file(f) == layer]


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_no_downstream_imports(layer):
    bad = []
    for f in _sources(layer):
        for mod in _imports(f):
            target = _layer_of_module(mod)
            if target is not None and target != layer and target not in ALLOWED[layer]:
                bad.append(f"{f.relative_to(ROOT)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_nothing_imports_the_folders_as_top_level_names():
    """``synth``, ``tracker``, ... exist only as ``mhhi.synth``, ``mhhi.tracker``, ...: no file of
    the repository (tests and scripts included) imports them by their folder names."""
    bad = []
    for f in ROOT.rglob("*.py"):
        if {".venv", ".git", "build"} & set(f.relative_to(ROOT).parts):
            continue
        for mod in _imports(f):
            if mod.split(".")[0] in UPPER[:-1]:
                bad.append(f"{f.relative_to(ROOT)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_only_synth_imports_mitsuba():
    bad = [str(f.relative_to(ROOT)) for layer in ALLOWED if layer not in ("synth", "app") for f in _sources(layer)
           if {"mitsuba", "drjit"} & {m.split(".")[0] for m in _imports(f)}]
    assert not bad, bad


def test_import_mhhi_loads_no_upper_package():
    code = ("import sys, mhhi, mhhi.app.cli; print(sorted(m for m in sys.modules if m.split('.')[0] == 'mitsuba' "
            "or m.startswith(('mhhi.synth', 'mhhi.tracker', 'mhhi.metrics', 'mhhi.benchmark', 'mhhi.leaderboards'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"


def test_installed_package_exposes_only_mhhi(tmp_path):
    """From outside the checkout the installed suite is ``mhhi`` and nothing else."""
    code = ("import importlib.util as u, mhhi.synth.pipeline, mhhi.tracker.registry, mhhi.metrics.score, "
            "mhhi.benchmark.runner, mhhi.leaderboards.build, mhhi.app.cli; "
            "print([n for n in ('synth', 'tracker', 'metrics', 'benchmark', 'leaderboards') if u.find_spec(n)])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert out.stdout.strip() == "[]"


@pytest.mark.slow
def test_wheel_holds_only_mhhi_and_every_source_file(tmp_path):
    """A wheel built from the checkout: one top-level name, ``mhhi``, and every module and suite
    file of the package folders in it (the package list in pyproject.toml is explicit)."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    for folder in ("mhhi", "synth", "tracker", "metrics", "benchmark", "leaderboards"):
        shutil.copytree(ROOT / folder, src / folder, ignore=shutil.ignore_patterns("__pycache__", "*.png", "*.html"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path / "dist"), str(src)], check=True, capture_output=True)
    (wheel,) = (tmp_path / "dist").glob("*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {n.split("/")[0] for n in names if ".dist-info/" not in n} == {"mhhi"}
    expected = set()
    for folder in ("mhhi", "synth", "tracker", "metrics", "benchmark", "leaderboards"):
        for f in (ROOT / folder).rglob("*"):
            if f.suffix == ".py" or (f.suffix == ".toml" and f.parent.name == "suites"):
                rel = f.relative_to(ROOT).as_posix()
                expected.add(rel if folder == "mhhi" else f"mhhi/{rel}")
    missing = sorted(expected - set(names))
    assert not missing, f"not in the wheel (add the package to pyproject.toml): {missing}"
