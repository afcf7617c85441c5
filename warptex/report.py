"""The HTML report of a run: one self-contained page (inline CSS, no external URLs) that shows the
images written beside it through relative links, so the folder can be zipped or served as is."""
from __future__ import annotations

import html
import math
import numbers
import os
import tempfile
import urllib.parse
from collections.abc import Mapping, Sequence

from PIL import Image

from .errors import WarptexError

__all__ = ["write_report", "VIEW_COLUMNS", "MAP_COLUMNS"]

# (key in a view / map entry, column heading), in display order.
VIEW_COLUMNS = (
    ("target", "Target"),
    ("warped", "Warped target"),
    ("before", "Render before"),
    ("after", "Render after"),
    ("uncertainty", "Uncertainty"),
    ("grid", "Deformation grid"),
)
MAP_COLUMNS = (("before", "Before"), ("after", "After"))

_CSS = """
:root { color-scheme: light; }
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0;
       background: #f4f4f6; color: #1d1d1f; }
main { max-width: 1400px; margin: 0 auto; padding: 16px 24px 48px; }
h1 { font-size: 22px; margin: 8px 0 4px; }
h2 { font-size: 17px; margin: 28px 0 10px; padding-bottom: 4px; border-bottom: 1px solid #d0d0d6; }
h3 { font-size: 14px; margin: 14px 0 6px; }
.notes { white-space: pre-wrap; background: #fff; border: 1px solid #ddd; padding: 8px 12px;
         border-radius: 6px; }
.row { display: grid; gap: 8px; align-items: start; }
.row.c6 { grid-template-columns: repeat(6, minmax(0, 1fr)); }
.row.c2 { grid-template-columns: repeat(2, minmax(0, 360px)); }
figure { margin: 0; background: #fff; border: 1px solid #ddd; border-radius: 6px; padding: 4px; }
figure img { display: block; width: 100%; height: auto; background: #2a2a2a; }
figcaption { font-size: 12px; color: #555; text-align: center; padding-top: 3px; }
.placeholder { aspect-ratio: 1 / 1; display: flex; align-items: center; justify-content: center;
               background: repeating-linear-gradient(45deg, #eee, #eee 8px, #e4e4e8 8px, #e4e4e8 16px);
               color: #888; font-size: 12px; }
img.plot { max-width: 900px; width: 100%; height: auto; background: #fff; border: 1px solid #ddd; }
table { border-collapse: collapse; background: #fff; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #d6d6dc; padding: 4px 10px; text-align: right; }
th { background: #ececf0; }
td.text, th.key { text-align: left; }
.empty { color: #888; font-style: italic; }
"""

# Lets a headless browser confirm every image decoded (data-loaded="N/M"); the page reads the same
# without it.
_SCRIPT = """
window.addEventListener("load", function () {
  var imgs = document.getElementsByTagName("img"), ok = 0;
  for (var i = 0; i < imgs.length; i++) { if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++; }
  document.body.setAttribute("data-loaded", ok + "/" + imgs.length);
});
"""


def _esc(text) -> str:
    return html.escape("" if text is None else str(text), quote=True)


class _Images:
    """Resolves image paths against out_dir, checks they exist, and turns them into relative URLs."""

    def __init__(self, out_dir: str):
        self.out_dir = os.path.abspath(out_dir)

    def resolve(self, path, what: str) -> tuple[str, tuple[int, int] | None]:
        """-> (relative URL, (width, height) or None when the header is unreadable)."""
        p = os.fspath(path)
        # Relative paths mean relative to out_dir (where the page lives); fall back to the working
        # directory so callers can pass either kind.
        candidates = [p] if os.path.isabs(p) else [os.path.join(self.out_dir, p), os.path.abspath(p)]
        found = next((c for c in candidates if os.path.isfile(c)), None)
        if found is None:
            raise WarptexError(f"image for {what} does not exist", p)
        try:
            rel = os.path.relpath(os.path.abspath(found), self.out_dir)
        except ValueError as exc:  # another drive on Windows: no relative path exists
            raise WarptexError(f"image for {what} is not reachable from {self.out_dir}", p) from exc
        try:
            with Image.open(found) as im:  # reads the header only
                size = (int(im.width), int(im.height))
        except Exception:  # noqa: BLE001 - an undecodable image still gets linked, just unsized
            size = None
        return urllib.parse.quote(rel.replace(os.sep, "/"), safe="/-_.~"), size


def _row(images: _Images, entry: Mapping, columns, name: str, css: str) -> str:
    resolved = [None if entry.get(key) is None
                else images.resolve(entry[key], f"{name}: {heading.lower()}")
                for key, heading in columns]
    # Placeholders take the shape of the row's real images so the grid stays aligned.
    size = next((r[1] for r in resolved if r and r[1]), None)
    style = f' style="aspect-ratio: {size[0]} / {size[1]}"' if size else ""
    cells = []
    for (key, heading), r in zip(columns, resolved):
        cap = f"<figcaption>{_esc(heading)}</figcaption>"
        if r is None:
            cells.append(f'<figure><div class="placeholder"{style}>not available</div>{cap}</figure>')
            continue
        src, sz = r
        # Explicit sizes let the browser lay the page out before the images decode.
        dims = f' width="{sz[0]}" height="{sz[1]}"' if sz else ""
        alt = _esc(f"{name}: {heading.lower()}")
        cells.append(f'<figure><img src="{_esc(src)}"{dims} alt="{alt}">{cap}</figure>')
    return f'<div class="row {css}">{"".join(cells)}</div>'


def _format_value(value) -> tuple[str, bool]:
    """-> (cell html, is_text)."""
    if value is None:
        return '<span class="empty">&mdash;</span>', True
    if isinstance(value, bool):
        return _esc(value), True
    if isinstance(value, numbers.Integral):
        return _esc(int(value)), False
    if isinstance(value, numbers.Real):
        v = float(value)
        return (_esc(f"{v:.4g}") if math.isfinite(v) else _esc(v)), False
    return _esc(value), True


def _metrics_table(metrics) -> str:
    if isinstance(metrics, Mapping):
        rows = []
        for key, value in metrics.items():
            cell, is_text = _format_value(value)
            rows.append(f'<tr><th class="key">{_esc(key)}</th>'
                        f'<td class="{"text" if is_text else "num"}">{cell}</td></tr>')
        return '<table><tr><th class="key">metric</th><th>value</th></tr>' + "".join(rows) + "</table>"
    if isinstance(metrics, Sequence) and not isinstance(metrics, (str, bytes)):
        columns: list = []
        for k, row in enumerate(metrics):
            if not isinstance(row, Mapping):
                raise WarptexError(f"metrics row {k} must be a dict, got {type(row).__name__}")
            columns += [c for c in row if c not in columns]
        head = "".join(f'<th class="key">{_esc(c)}</th>' for c in columns)
        body = []
        for row in metrics:
            cells = []
            for c in columns:
                cell, is_text = _format_value(row.get(c))
                cells.append(f'<td class="{"text" if is_text else "num"}">{cell}</td>')
            body.append("<tr>" + "".join(cells) + "</tr>")
        return f"<table><tr>{head}</tr>{''.join(body)}</table>"
    raise WarptexError(f"metrics must be a dict or a list of dicts, got {type(metrics).__name__}")


def write_report(
    out_dir,
    title: str,
    views: Sequence[Mapping] = (),
    maps: Sequence[Mapping] = (),
    convergence: str | None = None,
    metrics: Mapping | Sequence[Mapping] | None = None,
    notes: str = "",
) -> str:
    """Write out_dir/report.html and return its path.

    views: per view {"name", "target", "warped", "before", "after", "uncertainty", "grid"}, each an
        image path or None (missing keys count as None and show a placeholder).
    maps: per texture map {"name", "before", "after"}.
    convergence: path of the convergence plot, or None.
    metrics: {name: number} or a list of rows [{column: value}] shown as a table.
    Image paths are absolute or relative to out_dir (else to the working directory); the page links
    them relative to out_dir. A path that does not exist raises WarptexError naming it.
    """
    out_dir = os.fspath(out_dir)
    if not os.path.isdir(out_dir):
        raise WarptexError("report folder does not exist", out_dir)
    images = _Images(out_dir)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_esc(title)}</title><style>{_CSS}</style></head>",
        "<body><main>",
        f"<h1>{_esc(title)}</h1>",
    ]
    if notes:
        parts.append(f'<div class="notes">{_esc(notes)}</div>')

    parts.append("<h2>Convergence</h2>")
    if convergence is None:
        parts.append('<p class="empty">No convergence plot.</p>')
    else:
        src, size = images.resolve(convergence, "convergence plot")
        dims = f' width="{size[0]}" height="{size[1]}"' if size else ""
        parts.append(f'<img class="plot" src="{_esc(src)}"{dims} alt="convergence plot">')

    parts.append("<h2>Views</h2>")
    if not views:
        parts.append('<p class="empty">No views.</p>')
    for k, view in enumerate(views):
        name = view.get("name") or f"view {k}"
        parts.append(f"<h3>{_esc(name)}</h3>")
        parts.append(_row(images, view, VIEW_COLUMNS, name, "c6"))

    parts.append("<h2>Texture maps</h2>")
    if not maps:
        parts.append('<p class="empty">No texture maps.</p>')
    for k, tex in enumerate(maps):
        name = tex.get("name") or f"map {k}"
        parts.append(f"<h3>{_esc(name)}</h3>")
        parts.append(_row(images, tex, MAP_COLUMNS, name, "c2"))

    parts.append("<h2>Metrics</h2>")
    if metrics is None or len(metrics) == 0:
        parts.append('<p class="empty">No metrics.</p>')
    else:
        parts.append(_metrics_table(metrics))

    parts.append(f"</main><script>{_SCRIPT}</script></body></html>\n")
    text = "\n".join(parts)

    path = os.path.join(out_dir, "report.html")
    fd, tmp = tempfile.mkstemp(prefix=".tmp-report-", suffix=".html", dir=out_dir)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path
