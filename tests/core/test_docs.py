"""The documentation tables are generated from the code and must stay equal to it; the
core modules and names the format reference cites must exist."""
import importlib
import re
from pathlib import Path

import pytest

from mhhi.skeleton import dof_table_markdown, part_table_markdown

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
#: installed packages above the core: their references are checked by their own tests
UPPER = ("app", "synth", "tracker", "metrics", "benchmark", "leaderboards")


def test_skeleton_tables_match_code():
    text = (DOCS / "skeleton.md").read_text()
    assert dof_table_markdown() in text, "docs/skeleton.md DOF table is stale: regenerate with dof_table_markdown()"
    assert part_table_markdown() in text, "docs/skeleton.md part table is stale: regenerate with part_table_markdown()"


def _core_references(text: str) -> list[str]:
    """Dotted ``mhhi.<module>[.<name>...]`` references in backticks, less any call arguments."""
    refs = {m.split("(")[0] for m in re.findall(r"`(mhhi\.[A-Za-z_][\w.]*(?:\([^`]*\))?)`", text)}
    return sorted(r for r in refs if r.split(".")[1] not in UPPER)


def _resolve(ref: str) -> object:
    """The object a dotted reference names: the longest importable module prefix, then attributes."""
    parts = ref.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for name in parts[i:]:
            obj = getattr(obj, name)
        return obj
    raise ModuleNotFoundError(ref)


@pytest.mark.parametrize("ref", _core_references((DOCS / "format.md").read_text()))
def test_format_reference_names_exist(ref):
    _resolve(ref)


def test_format_reference_files_exist():
    text = (DOCS / "format.md").read_text()
    files = sorted(set(re.findall(r"`(mhhi/[\w/]+\.py)`", text)))
    assert files, "docs/format.md cites no core module file"
    assert [f for f in files if not (ROOT / f).is_file()] == []


def test_format_python_api_imports_run():
    text = (DOCS / "format.md").read_text()
    block = text.split("## Python API (summary)", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    imports = [line for line in block.splitlines() if line.startswith(("from mhhi", "import mhhi"))]
    assert len(imports) >= 3
    exec("\n".join(imports), {})
