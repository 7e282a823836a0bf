"""The report's HTML: a small Markdown subset (headings, tables, lists, paragraphs), figures inlined as base64.

One self-contained file that works offline (``bistiff.paper.report`` writes it beside report.md).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

__all__ = ["markdown_to_html"]

STYLE = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;line-height:1.4}"
         "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 8px}"
         "th{background:#eee}img{max-width:100%}code{background:#f4f4f4}"
         "figure.motion{display:inline-block;margin:0 1em 1em 0;vertical-align:top}")


def _inline(t: str) -> str:
    t = html.escape(t)
    parts = t.split("`")
    t = "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))
    parts = t.split("**")
    return "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))


def _figure(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    gif = path.suffix == ".gif"  # the motions side by side
    mime = "image/gif" if gif else "image/png"
    return (f'<figure{" class=motion" if gif else ""}><img alt="{path.stem}" src="data:{mime};base64,{data}">'
            f"<figcaption>{path.parent.name}/{path.stem}</figcaption></figure>")


def markdown_to_html(md: str, out: Path, figures) -> str:
    """The report's Markdown as one HTML page; ``figures`` (folder, file) under ``out`` are inlined."""
    body: list[str] = []
    open_block = ""  # "table" or "ul" while one is open
    imgs = {f"![{Path(f).stem}]({d}/{f})": (out / d / f) for d, f in figures}

    def close(keep: str = "") -> None:
        nonlocal open_block
        if open_block and open_block != keep:
            body.append(f"</{open_block}>")
            open_block = ""

    for line in md.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-"):
                continue
            close("table")
            tag = "td" if open_block else "th"
            if not open_block:
                body.append("<table>")
                open_block = "table"
            body.append("<tr>" + "".join(f"<{tag}>{_inline(c)}</{tag}>" for c in cells) + "</tr>")
            continue
        if line.startswith("- ") or (open_block == "ul" and line.startswith("  ")):
            close("ul")
            if not open_block:
                body.append("<ul>")
                open_block = "ul"
            body.append(f"<li>{_inline(line[2:])}" if line.startswith("- ") else _inline(line.strip()))
            continue
        close()
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            body.append(f"<h{level}>{_inline(line[level:].strip())}</h{level}>")
        elif line in imgs:
            body.append(_figure(imgs[line]))
        elif line.strip():
            body.append(f"<p>{_inline(line)}</p>")
    close()
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>bistiff report</title>"
            f"<style>{STYLE}</style></head><body>" + "\n".join(body) + "</body></html>\n")
