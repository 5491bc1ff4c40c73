"""The leaderboard as GitHub-flavoured Markdown.

Layout: title, overall table, the interaction table (contact, errors at contact, the pair,
identity over time, penetration beside the ground truth's; when the results have them), one
section per sequence (ranking table, per-actor table, interaction table, plots), failures,
metric definitions. Plots are referenced by relative path
(``plots/<name>.png`` next to ``leaderboard.md``), so the page reads well on GitHub.
"""
from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from .rank import overall, rank
from .results import ResultsFolder
from .tables import (INTERACTION_METRICS, RANKING_RULE, Table, actor_table, definitions, failures_table, interaction_table,
                     overall_table, paired_table, part_table, sequence_table)

__all__ = ["render_markdown", "markdown_table", "escape_md", "GT_NOTE", "overall_interaction"]

#: the line under the overall table naming the runs that were given the ground truth
GT_NOTE = "Given the ground truth (baselines and segmentation from the true previous poses, not trackers): "

_SPECIAL = str.maketrans({c: "\\" + c for c in "\\|*<>`[]"})


def escape_md(text: str) -> str:
    """Escape characters that would break a table cell or start inline markup."""
    return " ".join(str(text).split()).translate(_SPECIAL)


def markdown_table(table: Table) -> str:
    right = [bool(table.rows) and all(r[i].numeric for r in table.rows) for i in range(len(table.headers))]
    lines = [
        "| " + " | ".join(escape_md(h) for h in table.headers) + " |",
        "|" + "|".join("---:" if r else ":---" for r in right) + "|",
    ]
    for row in table.rows:
        cells = [f"**{escape_md(c.text)}**" if c.best else escape_md(c.text) for c in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def failures_by_sequence(failures: pd.DataFrame) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    if failures is not None and not failures.empty:
        for s, t, e in zip(failures["sequence"], failures["tracker"], failures["error"]):
            out.setdefault(str(s), {})[str(t)] = str(e)
    return out


def sequence_order(folder: ResultsFolder) -> list[str]:
    seqs = list(dict.fromkeys(folder.results["sequence"]))
    if folder.failures is not None and not folder.failures.empty:
        seqs += [s for s in dict.fromkeys(folder.failures["sequence"]) if s not in seqs]
    return seqs


@dataclass
class PageFacts:
    """What the Markdown and the HTML page both show at the top and per sequence."""

    title: str
    ranked: pd.DataFrame
    failed: dict[str, dict[str, str]]
    sequences: list[str]
    counts: str  # "N sequence(s), N tracker(s), N failed run(s). "
    rule: str    # the ranking rule, for this primary metric


def page_facts(folder: ResultsFolder, title: str | None, primary: str) -> PageFacts:
    res = folder.results
    failed = failures_by_sequence(folder.failures)
    seqs = sequence_order(folder)
    n_trackers = len(set(res["tracker"]) | {t for d in failed.values() for t in d})
    n_fail = 0 if folder.failures is None else len(folder.failures)
    return PageFacts(title or folder.suite.get("name") or "Leaderboard", rank(res, primary), failed, seqs,
                     f"{len(seqs)} sequence(s), {n_trackers} tracker(s), {n_fail} failed run(s). ",
                     RANKING_RULE.format(primary=primary))


def overall_interaction(results: pd.DataFrame, primary: str) -> Table | None:
    """The interaction table of the overall ranking (means over each tracker's sequences), or None."""
    if results.empty:
        return None
    return interaction_table(overall(results, primary, metrics=INTERACTION_METRICS), with_rank=True)


def render_markdown(
    folder: ResultsFolder,
    *,
    title: str | None = None,
    primary: str = "marker_mean_mm",
    plots: dict[str, dict[str, str]] | None = None,
    paired=None,
    claims=None,
) -> str:
    """Markdown text of the leaderboard. ``claims``: the tables (claims, paper) of the suite's
    claims (:mod:`mhhi.leaderboards.claims`), shown after the overall table. ``plots``: sequence -> {caption: relative path};
    ``paired``: a :class:`mhhi.leaderboards.paired.PairedResult` (or a list of them, one per
    metric) for the paired-differences sections."""
    page = page_facts(folder, title, primary)
    res, ranked, failed, seqs = folder.results, page.ranked, page.failed, page.sequences
    out = [f"# {escape_md(page.title)}", ""]
    out += [page.counts + escape_md(page.rule), ""]
    out += ["## Overall", ""]
    if res.empty:
        out += ["No results.", ""]
    else:
        out += [markdown_table(overall_table(res, primary)), ""]
    if folder.ground_truth_readers:
        out += [escape_md(GT_NOTE + ", ".join(folder.ground_truth_readers) + "."), ""]
    inter = overall_interaction(res, primary)
    if inter is not None:
        out += ["## Interaction", "", markdown_table(inter), ""] + [escape_md(n) for n in inter.notes] + [""]
    if claims:
        out += ["## The paper's claims", "", markdown_table(claims[0]), ""] + [escape_md(n) for n in claims[0].notes] + [""]
        for t in claims[1:]:
            out += ["### Marker error beside the paper's", "", markdown_table(t), ""] + [escape_md(n) for n in t.notes] + [""]
    many = isinstance(paired, (list, tuple)) and len(paired) > 1
    for pr in ([] if paired is None else paired if isinstance(paired, (list, tuple)) else [paired]):
        on = f" on {escape_md(pr.metric)}" if many else ""
        out += [f"## Paired differences against {escape_md(pr.reference)}{on}", ""]
        pt = paired_table(pr)
        out += [markdown_table(pt), ""] + [escape_md(n) for n in pt.notes] + [""]
        if pr.plot is not None:
            out += [f"![paired differences against {escape_md(pr.reference)}{on}]({pr.plot[0]})", ""]
    part = part_table(folder.per_part, _groups(folder))
    if part is not None:
        out += ["## Surface error per body part", "", markdown_table(part), ""] + [escape_md(n) for n in part.notes] + [""]
    for seq in seqs:
        out += [f"## Sequence: {escape_md(seq)}", ""]
        r = ranked[ranked["sequence"] == seq]
        out += [markdown_table(sequence_table(r, failed.get(seq))), ""]
        at = actor_table(res, seq)
        if at is not None:
            out += ["Per actor:", "", markdown_table(at), ""]
        it = interaction_table(r)
        if it is not None:
            out += ["Interaction:", "", markdown_table(it), ""]
        for caption, path in (plots or {}).get(seq, {}).items():
            out += [f"![{escape_md(caption)}]({path})", ""]
    ft = failures_table(folder.failures)
    out += ["## Failures", ""]
    out += [markdown_table(ft), ""] if ft is not None else ["None.", ""]
    out += ["## Definitions", ""]
    for label, name, text in definitions(primary):
        out.append(f"- **{escape_md(label)}** (`{name}`): {escape_md(text)}")
    out.append("")
    return "\n".join(out)


def _groups(folder) -> dict[str, str]:
    """Sequence -> its suite ``group`` (empty without groups)."""
    return {s["name"]: s["group"] for s in folder.suite.get("sequences", [])
            if isinstance(s, dict) and s.get("group") and "name" in s}
