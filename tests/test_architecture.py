"""Import rules of docs/architecture.md: no package imports a package downstream of it."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ALLOWED = {
    "mhhi": set(),
    "synth": {"mhhi"},
    "tracker": {"mhhi"},
    "metrics": {"mhhi"},
    "benchmark": {"mhhi", "synth", "tracker", "metrics"},
    "leaderboards": {"mhhi", "metrics", "benchmark"},
}
FRONT_END = {ROOT / "mhhi" / "cli.py", ROOT / "mhhi" / "__main__.py"}


def _imports(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module.split(".")[0]


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_no_downstream_imports(package):
    bad = []
    for f in (ROOT / package).rglob("*.py"):
        if f in FRONT_END:
            continue
        for mod in _imports(f):
            if mod in ALLOWED and mod != package and mod not in ALLOWED[package]:
                bad.append(f"{f.relative_to(ROOT)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_only_synth_imports_mitsuba():
    bad = [
        str(f.relative_to(ROOT))
        for pkg in ALLOWED if pkg != "synth"
        for f in (ROOT / pkg).rglob("*.py")
        if {"mitsuba", "drjit"} & set(_imports(f))
    ]
    assert not bad, bad


def test_import_mhhi_loads_no_downstream_package():
    import subprocess
    import sys

    code = "import sys, mhhi, mhhi.cli; print(sorted(m for m in {'synth','tracker','metrics','benchmark','leaderboards','mitsuba'} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"
