"""The building blocks of a self-contained report page, shared by the run, grid and population pages: the page
around a body (inline CSS and the one script), figures embedded as ``data:`` URIs, tables of escaped cells, the
heading, a failures section, the link to a run folder's own report."""

from __future__ import annotations

import base64
import json
import re
from collections.abc import Callable
from html import escape
from pathlib import Path
from typing import Any
from urllib.parse import quote

REPORT_NAME = "report.html"

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 2rem auto; max-width: 70rem;
       padding: 0 1rem; color: #222; line-height: 1.4; }
h1 { margin-bottom: 0.2rem; } h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2rem; margin-top: 2rem; }
.description { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.5rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.6rem; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } tr:nth-child(even) td { background: #fafafa; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
pre { background: #f6f8fa; border: 1px solid #e1e4e8; padding: 0.6rem; overflow-x: auto; font-size: 0.85rem; }
pre.error { background: #fff5f5; border-color: #f3c2c2; white-space: pre-wrap; }
.figures { display: flex; flex-wrap: wrap; gap: 1rem; }
figure { margin: 0; flex: 1 1 32rem; max-width: 52rem; }
figure img { width: 100%; border: 1px solid #eee; }
figure img.recording, figure video { width: auto; max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.85rem; color: #555; max-width: 50rem; }
.status-finished { color: #1a7f37; } .status-failed { color: #cf222e; } .status-interrupted { color: #9a6700; }
.status-pending { color: #666; } .status-diverged, .status-environment-error { color: #cf222e; }
.note { color: #666; font-size: 0.9rem; }
"""

SCRIPT = """
window.addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.getElementsByTagName("img"));
  var loaded = images.filter(function (img) { return img.complete && img.naturalWidth > 0; }).length;
  document.body.dataset.images = loaded + "/" + images.length;
});
"""




def page(title: str, body: str) -> str:
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n{body}\n"
            f"<script>{SCRIPT}</script>\n</body>\n</html>\n")


def data_uri(path: Path, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def figure(png: Path, caption: str) -> str:
    return (f'<figure><img alt="{escape(caption)}" src="{data_uri(png, "image/png")}">'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def cell(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return f"<td>{escape(json.dumps(value))}</td>"
    if isinstance(value, int | float):
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        return f'<td class="num">{escape(text)}</td>'
    if isinstance(value, dict | list):
        return f"<td>{escape(json.dumps(value))}</td>"
    return f"<td>{escape(str(value))}</td>"


def table(header: list[str], rows: list[list[str]]) -> str:
    """An HTML table of already-escaped ``<td>`` cells (see ``cell``)."""
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "\n".join(f"<tr>{''.join(r)}</tr>" for r in rows)
    return f"<table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>"


def read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def status_cell(status: str) -> str:
    return f'<td class="status-{slug(status)}">{escape(status)}</td>'


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-")


def heading(name: str, description: str, note: str) -> list[str]:
    """The page's title, its description and a line of notes (already HTML)."""
    parts = [f"<h1>{escape(name)}</h1>"]
    if description:
        parts.append(f'<p class="description">{escape(description)}</p>')
    parts.append(f'<p class="note">{note}</p>')
    return parts


def tally(statuses: list[str]) -> str:
    counts: dict[str, int] = {}
    for st in statuses:
        counts[st] = counts.get(st, 0) + 1
    return ", ".join(f"{n} {st}" for st, n in counts.items()) or "none"


def failures(failed: list[tuple[str, str, str | None]]) -> list[str]:
    """A section of (status, what, error) entries, each error in full; nothing when there are none."""
    if not failed:
        return []
    parts = ["<h2>Failures</h2>"]
    for status, what, error in failed:
        parts.append(f'<h3><span class="status-{slug(status)}">{escape(status)}</span>: {escape(what)}</h3>')
        parts.append(f'<pre class="error">{escape(str(error or "(no error message)"))}</pre>')
    return parts


def report_link(parent: Path, rel: str | None, write: Callable[[Path], Any] | None = None) -> str:
    """The ``<td>`` linking the run folder ``parent/rel``'s own report (``write(run_dir)`` writes it first, where
    given); empty where it has none."""
    if not rel:
        return "<td></td>"
    run_dir = parent / str(rel)
    if write is not None and (run_dir / "config.yaml").exists():
        write(run_dir)
    if not (run_dir / REPORT_NAME).exists():
        return "<td></td>"
    href = quote(f"{str(rel).rstrip('/')}/{REPORT_NAME}")
    return f'<td><a href="{escape(href)}">report</a></td>'


def text_cell(text: str) -> str:
    try:
        float(text)
    except ValueError:
        return f"<td>{escape(text)}</td>"
    return f'<td class="num">{escape(text)}</td>'


__all__ = ["REPORT_NAME", "CSS", "SCRIPT", "page", "data_uri", "figure", "cell", "table", "text_cell", "read_json",
           "status_cell", "slug", "heading", "tally", "failures", "report_link"]
