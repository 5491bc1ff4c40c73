"""The leaderboard as one self-contained static HTML page.

Same tables as the Markdown (built from :mod:`mhhi.leaderboards.tables`), inline CSS, plots
embedded as ``data:image/png;base64`` URIs; no external resources and no JavaScript.
"""
from __future__ import annotations

import base64
from html import escape

from .markdown import _groups, overall_interaction, page_facts
from .results import ResultsFolder
from .tables import (Table, actor_table, definitions, failures_table, interaction_table, overall_table, paired_table, part_table,
                     sequence_table)

__all__ = ["render_html", "html_table", "data_uri"]

_CSS = """
body { font-family: -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif;
       margin: 24px auto; max-width: 1400px; padding: 0 16px; color: #1b1f23; background: #ffffff; }
h1 { font-size: 28px; border-bottom: 2px solid #2f5d8a; padding-bottom: 6px; }
h2 { font-size: 21px; margin-top: 32px; color: #2f5d8a; }
p.summary { color: #444; max-width: 1000px; }
div.scroll { overflow-x: auto; margin: 10px 0 18px; }
table { border-collapse: collapse; font-size: 13px; }
th, td { border: 1px solid #c8d1dc; padding: 4px 8px; }
th { background: #2f5d8a; color: #ffffff; font-weight: 600; vertical-align: bottom; }
tr:nth-child(even) td { background: #f1f5f9; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.best { font-weight: 700; background: #d9f2dd !important; }
td.rank1 { background: #ffe9a8 !important; font-weight: 700; }
figure { margin: 8px 0 20px; }
figure img { max-width: 100%; border: 1px solid #d0d7de; }
figcaption { font-size: 12px; color: #555; }
dl dt { font-weight: 600; margin-top: 6px; }
dl dd { margin-left: 20px; color: #333; }
code { background: #eef1f4; padding: 0 3px; border-radius: 3px; }
.failed { color: #b42318; }
"""


def data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def html_table(table: Table, cls: str = "") -> str:
    out = ['<div class="scroll">', f'<table class="{escape(cls)}">' if cls else "<table>", "<thead><tr>"]
    out += [f"<th>{escape(h)}</th>" for h in table.headers]
    out.append("</tr></thead><tbody>")
    for row in table.rows:
        out.append("<tr>")
        for i, c in enumerate(row):
            classes = []
            if c.numeric:
                classes.append("num")
            if c.best:
                classes.append("best")
            if i == 0 and table.headers and table.headers[0] == "Rank" and c.text == "1":
                classes.append("rank1")
            if c.text.endswith("(failed)"):
                classes.append("failed")
            attr = f' class="{" ".join(classes)}"' if classes else ""
            out.append(f"<td{attr}>{escape(c.text)}</td>")
        out.append("</tr>")
    out.append("</tbody></table></div>")
    return "".join(out)


def render_html(
    folder: ResultsFolder,
    *,
    title: str | None = None,
    primary: str = "marker_mean_mm",
    plots: dict[str, dict[str, bytes]] | None = None,
    paired=None,
    claims=None,
) -> str:
    """HTML text of the leaderboard (``claims``: as :func:`mhhi.leaderboards.markdown.render_markdown`). ``plots``: sequence -> {caption: PNG bytes}; ``paired``:
    a :class:`mhhi.leaderboards.paired.PairedResult` for the paired-differences section."""
    page = page_facts(folder, title, primary)
    title, res, ranked, failed, seqs = page.title, folder.results, page.ranked, page.failed, page.sequences
    b = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(title)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{escape(title)}</h1>",
        f'<p class="summary">{page.counts}{escape(page.rule)}</p>',
        '<h2 id="overall">Overall</h2>',
        html_table(overall_table(res, primary), "overall") if not res.empty else "<p>No results.</p>",
    ]
    if folder.ground_truth_readers:
        from .markdown import GT_NOTE

        b.append(f"<p>{escape(GT_NOTE + ', '.join(folder.ground_truth_readers) + '.')}</p>")
    inter = overall_interaction(res, primary)
    if inter is not None:
        b += ['<h2 id="interaction">Interaction</h2>', html_table(inter, "interaction")]
        b += [f"<p>{escape(n)}</p>" for n in inter.notes]
    if claims:
        b += ['<h2 id="claims">The paper\'s claims</h2>', html_table(claims[0], "claims")]
        b += [f"<p>{escape(n)}</p>" for n in claims[0].notes]
        for t in claims[1:]:
            b += ['<h3 id="paper">Marker error beside the paper\'s</h3>', html_table(t, "paper")]
            b += [f"<p>{escape(n)}</p>" for n in t.notes]
    many = isinstance(paired, (list, tuple)) and len(paired) > 1
    for i, pr in enumerate([] if paired is None else paired if isinstance(paired, (list, tuple)) else [paired]):
        on = f" on {pr.metric}" if many else ""
        pt = paired_table(pr)
        b += [f'<h2 id="paired{"" if i == 0 else i}">Paired differences against {escape(pr.reference)}{escape(on)}</h2>',
              html_table(pt, "paired")]
        b += [f"<p>{escape(n)}</p>" for n in pt.notes]
        if pr.plot is not None:
            cap = f"paired differences against {pr.reference}{on}"
            b.append(f'<figure><img src="{data_uri(pr.plot[1])}" alt="{escape(cap)}"><figcaption>{escape(cap)}</figcaption></figure>')
    part = part_table(folder.per_part, _groups(folder))
    if part is not None:
        b += ['<h2 id="parts">Surface error per body part</h2>', html_table(part, "parts")]
        b += [f"<p>{escape(n)}</p>" for n in part.notes]
    for k, seq in enumerate(seqs):
        b.append(f'<h2 id="seq-{k}">Sequence: {escape(seq)}</h2>')
        b.append(html_table(sequence_table(ranked[ranked["sequence"] == seq], failed.get(seq)), "sequence"))
        at = actor_table(res, seq)
        if at is not None:
            b += ["<p>Per actor:</p>", html_table(at, "actors")]
        it = interaction_table(ranked[ranked["sequence"] == seq])
        if it is not None:
            b += ["<p>Interaction:</p>", html_table(it, "interaction")]
        for caption, png in (plots or {}).get(seq, {}).items():
            b.append(f'<figure><img src="{data_uri(png)}" alt="{escape(caption)}"><figcaption>{escape(caption)}</figcaption></figure>')
    b.append('<h2 id="failures">Failures</h2>')
    ft = failures_table(folder.failures)
    b.append(html_table(ft, "failures") if ft is not None else "<p>None.</p>")
    b.append('<h2 id="definitions">Definitions</h2><dl>')
    for label, name, text in definitions(primary):
        b.append(f"<dt>{escape(label)} (<code>{escape(name)}</code>)</dt><dd>{escape(text)}</dd>")
    b.append("</dl></body></html>")
    return "\n".join(b) + "\n"
