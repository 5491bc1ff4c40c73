"""The documentation tables are generated from the code and must stay equal to it."""
from pathlib import Path

from mhhi.skeleton import dof_table_markdown, part_table_markdown

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_skeleton_tables_match_code():
    text = (DOCS / "skeleton.md").read_text()
    assert dof_table_markdown() in text, "docs/skeleton.md DOF table is stale: regenerate with dof_table_markdown()"
    assert part_table_markdown() in text, "docs/skeleton.md part table is stale: regenerate with part_table_markdown()"
