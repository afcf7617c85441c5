"""The HTML report of a run: one self-contained page (inline CSS and script, no external URLs) that
shows the images written beside it through relative links, so the folder can be zipped or served
as is. It says what ran, explains every panel once, and stays usable at dozens of views
(lazy-loaded thumbnails that enlarge on click)."""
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

__all__ = ["write_report", "PANELS", "METRICS", "MAP_COLUMNS"]

# Panel kind -> (heading, the one sentence that explains it).
PANELS = {
    "target": ("Target", "The image the textures should reproduce, as given (it may be misaligned and "
                         "contain hallucinated content), over the report's gray backdrop outside its mask."),
    "reference": ("Clean reference", "The asset rendered with its true textures: what a perfect result "
                                     "looks like (known only for synthetic targets such as the demo's)."),
    "before": ("Before", "The engine's render with the starting textures."),
    "before_difference": ("|before − target|", "Where the starting render differs from the target."),
    "warped": ("Warped target", "The target resampled through this run's deformation grid, i.e. aligned "
                                "to the render: what the loss compares the render with."),
    "after": ("After", "The engine's render with this run's optimized textures."),
    "difference": ("|after − target|", "Where the optimized render still differs from the target: large "
                                       "on hallucinated content that a robust run should not copy."),
    "reference_difference": ("|after − reference|", "The remaining error against the truth: small is good."),
    "uncertainty": ("Uncertainty", "Per-pixel σ the robust loss learned: bright pixels are distrusted and "
                                   "count little."),
    "grid": ("Deformation grid", "The learned offsets drawn over the warped target: yellow rows and cyan "
                                 "columns of nodes; gray lines are the undeformed grid."),
}
MAP_COLUMNS = (("before", "Before"), ("after", "After"))

# Metric key -> (label, unit, "high" / "low" = which is better, or None).
METRICS = {
    "train_psnr_masked": ("Training views vs clean reference: PSNR, object", "dB", "high"),
    "train_ssim_masked": ("Training views vs clean reference: SSIM, object", "0–1", "high"),
    "train_flip_masked": ("Training views vs clean reference: FLIP, object", "0–1", "low"),
    "train_psnr_full": ("Training views vs clean reference: PSNR, full frame", "dB", "high"),
    "train_ssim_full": ("Training views vs clean reference: SSIM, full frame", "0–1", "high"),
    "train_flip_full": ("Training views vs clean reference: FLIP, full frame", "0–1", "low"),
    "heldout_psnr_masked": ("Held-out views vs clean reference: PSNR, object", "dB", "high"),
    "heldout_ssim_masked": ("Held-out views vs clean reference: SSIM, object", "0–1", "high"),
    "heldout_flip_masked": ("Held-out views vs clean reference: FLIP, object", "0–1", "low"),
    "heldout_psnr_full": ("Held-out views vs clean reference: PSNR, full frame", "dB", "high"),
    "heldout_ssim_full": ("Held-out views vs clean reference: SSIM, full frame", "0–1", "high"),
    "heldout_flip_full": ("Held-out views vs clean reference: FLIP, full frame", "0–1", "low"),
    "texture_psnr": ("Base color map vs the true map: PSNR, inside the UV islands", "dB", "high"),
    "target_psnr_masked": ("Training views vs the targets: PSNR, object", "dB", None),
    "target_ssim_masked": ("Training views vs the targets: SSIM, object", "0–1", None),
    "wall_s": ("Optimization time", "s", "low"),
    "steps_per_s": ("Steps per second", "1/s", "high"),
    "peak_gpu_bytes": ("Peak GPU memory", "bytes", "low"),
}

_CSS = """
:root { color-scheme: light; }
* { box-sizing: border-box; }
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0;
       background: #f4f4f6; color: #1d1d1f; }
main { max-width: 1240px; margin: 0 auto; padding: 16px 20px 48px; }
h1 { font-size: 22px; margin: 8px 0 4px; }
h2 { font-size: 17px; margin: 28px 0 10px; padding-bottom: 4px; border-bottom: 1px solid #d0d0d6; }
h3 { font-size: 14px; margin: 18px 0 4px; }
p { max-width: 900px; }
code { font-size: 12px; background: #e8e8ee; padding: 1px 4px; border-radius: 3px; overflow-wrap: anywhere; }
.notes { white-space: pre-wrap; background: #fff3cd; border: 1px solid #e0c46c; padding: 8px 12px;
         border-radius: 6px; }
dl.run { display: grid; grid-template-columns: 150px minmax(0, 1fr); gap: 2px 12px; background: #fff;
         border: 1px solid #ddd; border-radius: 6px; padding: 8px 12px; margin: 0; }
dl.run dt { font-weight: 600; color: #444; }
dl.run dd { margin: 0; overflow-wrap: anywhere; }
.legend { display: grid; grid-template-columns: 260px minmax(0, 1fr); gap: 4px 16px; margin: 6px 0 12px; }
.legend dt { font-weight: 600; }
.legend dd { margin: 0; color: #333; }
.bar { height: 14px; border: 1px solid #999; border-radius: 2px; }
.ticks { position: relative; height: 16px; font-size: 11px; color: #444; }
.ticks span { position: absolute; transform: translateX(-50%); white-space: nowrap; }
.ticks span:first-child { transform: none; }
.ticks span:last-child { transform: translateX(-100%); }
.colorbar { max-width: 420px; margin: 4px 0 10px; }
.colorbar .title { font-weight: 600; font-size: 13px; }
.colorbar p { font-size: 12px; color: #444; margin: 2px 0 0; }
.bars { display: grid; grid-template-columns: repeat(auto-fit, minmax(300px, 1fr)); gap: 8px 32px; }
.view { background: #fff; border: 1px solid #ddd; border-radius: 6px; padding: 6px 10px 10px; margin: 10px 0; }
.view h3 { margin: 2px 0; }
.view .caption { font-size: 12px; color: #555; margin: 0 0 6px; }
.prow { display: grid; grid-template-columns: 96px repeat(6, minmax(0, 1fr)); gap: 6px; align-items: start;
        margin-top: 4px; }
.prow .label { font-weight: 600; font-size: 12px; padding-top: 4px; overflow-wrap: anywhere; }
figure { margin: 0; min-width: 0; }
figure img { display: block; width: 100%; height: auto; cursor: zoom-in; background: #2e2e2e;
             image-rendering: auto; border-radius: 3px; }
figcaption { font-size: 11px; color: #555; text-align: center; padding-top: 2px; }
.placeholder { aspect-ratio: 1 / 1; display: flex; align-items: center; justify-content: center;
               text-align: center; padding: 6px; background: #ececf0; color: #777; font-size: 11px;
               border-radius: 3px; }
.maps { display: grid; grid-template-columns: repeat(auto-fill, minmax(200px, 260px)); gap: 10px; }
.maps figure { background: #fff; border: 1px solid #ddd; border-radius: 6px; padding: 4px; }
img.plot { max-width: 900px; width: 100%; height: auto; background: #fff; border: 1px solid #ddd; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; background: #fff; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #d6d6dc; padding: 4px 10px; text-align: right; }
th { background: #ececf0; }
td.text, th.key { text-align: left; }
td.best { font-weight: 700; }
.empty { color: #888; font-style: italic; }
nav.index { font-size: 12px; line-height: 1.9; }
nav.index a { margin-right: 6px; }
#lightbox { position: fixed; inset: 0; background: rgba(0, 0, 0, 0.88); display: none; z-index: 10;
            align-items: center; justify-content: center; flex-direction: column; cursor: zoom-out; }
#lightbox.open { display: flex; }
#lightbox img { max-width: 96vw; max-height: 88vh; image-rendering: pixelated; min-width: min(60vw, 60vh); }
#lightbox div { color: #eee; margin-top: 8px; font-size: 13px; }
"""

# Thumbnails enlarge on click (arrow keys step through the page's images, Escape closes).
# Opened as report.html#selftest it checks itself for a headless browser: every image decodes
# (loaded through fresh Image objects, since thumbnails load lazily), nothing overflows the
# window sideways, and a click opens the enlarged view; the result lands in <body data-*>.
_SCRIPT = """
(function () {
  var box = document.getElementById("lightbox"), big = box.querySelector("img"),
      text = box.querySelector("div"), thumbs = [], current = -1;
  function show(k) {
    if (k < 0 || k >= thumbs.length) return;
    current = k; big.src = thumbs[k].src; text.textContent = thumbs[k].alt;
    box.classList.add("open");
  }
  function hide() { box.classList.remove("open"); current = -1; }
  window.addEventListener("DOMContentLoaded", function () {
    var imgs = document.querySelectorAll("main img");
    for (var i = 0; i < imgs.length; i++) {
      (function (k) { thumbs.push(imgs[k]); imgs[k].addEventListener("click", function () { show(k); }); })(i);
    }
    box.addEventListener("click", hide);
    document.addEventListener("keydown", function (e) {
      if (current < 0) return;
      if (e.key === "Escape") hide();
      if (e.key === "ArrowRight") show(current + 1);
      if (e.key === "ArrowLeft") show(current - 1);
    });
    if (location.hash !== "#selftest") return;
    var body = document.body, ok = 0, bad = [], done = 0;
    function finish() {
      body.setAttribute("data-loaded", ok + "/" + thumbs.length);
      body.setAttribute("data-broken", bad.join(" "));
      var width = document.documentElement.scrollWidth;
      body.setAttribute("data-overflow", width > window.innerWidth ? String(width) : "none");
      if (thumbs.length) { thumbs[0].click(); }
      body.setAttribute("data-lightbox", thumbs.length && box.classList.contains("open") &&
                        big.src === thumbs[0].src ? "opens" : "broken");
      hide();
    }
    if (!thumbs.length) { finish(); return; }
    thumbs.forEach(function (t) {
      var probe = new Image();
      probe.onload = function () { if (probe.naturalWidth > 0) ok++; else bad.push(t.getAttribute("src"));
                                   if (++done === thumbs.length) finish(); };
      probe.onerror = function () { bad.push(t.getAttribute("src")); if (++done === thumbs.length) finish(); };
      probe.src = t.src;
    });
  });
})();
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

    def img(self, path, what: str, css: str = "", lazy: bool = True) -> str:
        src, size = self.resolve(path, what)
        # Explicit sizes let the browser lay the page out before the (lazy) images decode.
        dims = f' width="{size[0]}" height="{size[1]}"' if size else ""
        cls = f' class="{css}"' if css else ""
        load = ' loading="lazy" decoding="async"' if lazy else ""
        return f'<img src="{_esc(src)}"{dims}{cls}{load} alt="{_esc(what)}">'


def _figure(images: _Images, panel: Mapping, name: str, row_label: str) -> str:
    kind = panel.get("kind", "")
    heading, sentence = PANELS.get(kind, (kind, ""))
    cap = f'<figcaption title="{_esc(sentence)}">{_esc(heading)}</figcaption>'
    if panel.get("src") is None:
        note = panel.get("note") or "not available"
        return f'<figure><div class="placeholder">{_esc(note)}</div>{cap}</figure>'
    what = f"{name}, {row_label}: {heading}"
    return f"<figure>{images.img(panel['src'], what)}{cap}</figure>"


def _view(images: _Images, view: Mapping, k: int) -> str:
    name = view.get("name") or f"view {k}"
    parts = [f'<section class="view" id="view-{k}"><h3>{_esc(name)}</h3>']
    if view.get("caption"):
        parts.append(f'<p class="caption">{_esc(view["caption"])}</p>')
    for row in view.get("rows", ()):
        label = row.get("label", "")
        cells = "".join(_figure(images, p, name, label) for p in row.get("panels", ()))
        parts.append(f'<div class="prow"><div class="label">{_esc(label)}</div>{cells}</div>')
    parts.append("</section>")
    return "".join(parts)


def _colorbar(legend: Mapping) -> str:
    import matplotlib

    cmap = matplotlib.colormaps[legend.get("cmap", "viridis")]
    stops = ", ".join(
        "#{:02x}{:02x}{:02x} {:.0f}%".format(*(int(round(255 * c)) for c in cmap(t / 10)[:3]), 10 * t)
        for t in range(11))
    lo, hi = float(legend["lo"]), float(legend["hi"])
    span = hi - lo if hi > lo else 1.0
    ticks = "".join(f'<span style="left: {100 * (value - lo) / span:.1f}%">{_esc(text)}</span>'
                    for value, text in legend.get("ticks", ()))
    return (f'<div class="colorbar"><div class="title">{_esc(legend.get("title", ""))}</div>'
            f'<div class="bar" style="background: linear-gradient(to right, {stops})"></div>'
            f'<div class="ticks">{ticks}</div><p>{_esc(legend.get("text", ""))}</p></div>')


def _format_value(value, unit: str = "") -> tuple[str, bool]:
    """-> (cell html, is_text)."""
    if value is None:
        return '<span class="empty">&mdash;</span>', True
    if isinstance(value, bool):
        return _esc(value), True
    if isinstance(value, numbers.Integral):
        if unit == "bytes":
            return _esc(f"{int(value) / 2**30:.2f} GiB"), False
        return _esc(f"{int(value):,}"), False
    if isinstance(value, numbers.Real):
        v = float(value)
        if not math.isfinite(v):
            return _esc(v), False
        return _esc(f"{v:.2f}" if unit == "dB" else f"{v:.4g}"), False
    return _esc(value), True


def _metric_label(key: str) -> tuple[str, str, str | None]:
    if key in METRICS:
        return METRICS[key]
    return key.replace("_", " "), "", None


def _metrics_table(metrics) -> str:
    """Rows of {"method": name, metric: value}: shown transposed (a metric per row, a method per
    column) so the table stays narrow however many metrics there are; best value in bold."""
    if isinstance(metrics, Mapping):
        metrics = [{"method": "value", **metrics}]
    if not isinstance(metrics, Sequence) or isinstance(metrics, (str, bytes)):
        raise WarptexError(f"metrics must be a dict or a list of dicts, got {type(metrics).__name__}")
    keys: list = []
    for k, row in enumerate(metrics):
        if not isinstance(row, Mapping):
            raise WarptexError(f"metrics row {k} must be a dict, got {type(row).__name__}")
        keys += [c for c in row if c not in keys and c != "method"]
    # Known metrics in their documented order, then the rest as given.
    keys = [k for k in METRICS if k in keys] + [k for k in keys if k not in METRICS]
    methods = [str(row.get("method", f"run {k}")) for k, row in enumerate(metrics)]
    head = '<th class="key">metric</th><th class="key">unit</th>' + "".join(f"<th>{_esc(m)}</th>" for m in methods)
    body = []
    for key in keys:
        label, unit, better = _metric_label(key)
        values = [row.get(key) for row in metrics]
        numeric = [float(v) for v in values if isinstance(v, numbers.Real) and not isinstance(v, bool)
                   and math.isfinite(float(v))]
        best = (max(numeric) if better == "high" else min(numeric)) if better and len(numeric) > 1 else None
        cells = []
        for v in values:
            cell, is_text = _format_value(v, unit)
            is_best = best is not None and isinstance(v, numbers.Real) and not isinstance(v, bool) and float(v) == best
            css = "text" if is_text else ("num best" if is_best else "num")
            cells.append(f'<td class="{css}">{cell}</td>')
        shown_unit = "GiB" if unit == "bytes" else unit
        body.append(f'<tr><th class="key" title="{_esc(key)}">{_esc(label)}</th><td class="text">{_esc(shown_unit)}</td>'
                    + "".join(cells) + "</tr>")
    return f'<div class="scroll"><table><tr>{head}</tr>{"".join(body)}</table></div>'


def write_report(
    out_dir,
    title: str,
    views: Sequence[Mapping] = (),
    maps: Sequence[Mapping] = (),
    convergence: str | None = None,
    metrics: Mapping | Sequence[Mapping] | None = None,
    notes: str = "",
    run: Sequence[tuple[str, str]] = (),
    legends: Sequence[Mapping] = (),
    intro: str = "",
) -> str:
    """Write out_dir/report.html and return its path.

    views: per view {"name", "caption", "rows": [{"label", "panels": [{"kind", "src"} or
        {"kind", "note"}]}]}: a row of inputs, then a row per run; `kind` is a key of PANELS (the
        page explains each kind once), `src` an image path, `note` the text of a placeholder.
    maps: per texture map {"name", "before", "after"} (image paths or None).
    convergence: path of the convergence plot, or None.
    metrics: [{"method": name, metric: value}] (or one {metric: value}), shown with the readable
        names and units of METRICS.
    run: ("label", "value") rows saying what ran (asset, command, settings, device, duration).
    legends: colour bars {"title", "cmap", "lo", "hi", "ticks": [(value, text)], "text"}.
    intro: a paragraph under the title; notes: a highlighted remark (e.g. an interrupted run).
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
        '<meta name="generator" content="warptex">',
        f"<title>{_esc(title)}</title><style>{_CSS}</style></head>",
        "<body><main>",
        f"<h1>{_esc(title)}</h1>",
    ]
    if intro:
        parts.append(f"<p>{_esc(intro)}</p>")
    if notes:
        parts.append(f'<div class="notes">{_esc(notes)}</div>')
    if run:
        parts.append("<h2>Run</h2>")
        parts.append('<dl class="run">' + "".join(f"<dt>{_esc(k)}</dt><dd>{_esc(v)}</dd>" for k, v in run) + "</dl>")

    parts.append("<h2>Metrics</h2>")
    if metrics is None or len(metrics) == 0:
        parts.append('<p class="empty">No metrics.</p>')
    else:
        parts.append("<p>PSNR and SSIM are computed on sRGB values over object pixels unless the row says "
                     "full frame; against the clean reference they measure quality, against the targets "
                     "only how closely the renders copy them (hallucinations included). Bold: the best "
                     "value of a row. Hover a row's name for its key in history / results files.</p>")
        parts.append(_metrics_table(metrics))

    parts.append("<h2>Convergence</h2>")
    if convergence is None:
        parts.append('<p class="empty">No convergence plot.</p>')
    else:
        parts.append("<p>Loss (mean squared RGB error against the warped targets, log scale) per step; the "
                     "shaded bands are the phases of the multi-phase schedule.</p>")
        parts.append(images.img(convergence, "convergence plot", css="plot", lazy=False))

    parts.append("<h2>Views</h2>")
    if not views:
        parts.append('<p class="empty">No views.</p>')
    else:
        kinds = []
        for view in views:
            for row in view.get("rows", ()):
                kinds += [p.get("kind") for p in row.get("panels", ()) if p.get("kind") not in kinds]
        parts.append("<p>Each view shows its inputs, then one row per run. Click any image to enlarge it "
                     "(← → step through, Esc closes). Targets and renders sit on the same gray backdrop.</p>")
        parts.append('<dl class="legend">' + "".join(
            f"<dt>{_esc(PANELS[k][0])}</dt><dd>{_esc(PANELS[k][1])}</dd>" for k in kinds if k in PANELS) + "</dl>")
        if legends:
            parts.append('<div class="bars">' + "".join(_colorbar(leg) for leg in legends) + "</div>")
        if len(views) > 8:
            parts.append('<nav class="index">Jump to: ' + "".join(
                f'<a href="#view-{k}">{_esc(v.get("name") or f"view {k}")}</a>' for k, v in enumerate(views))
                + "</nav>")
        for k, view in enumerate(views):
            parts.append(_view(images, view, k))

    parts.append("<h2>Texture maps</h2>")
    if not maps:
        parts.append('<p class="empty">No texture maps.</p>')
    else:
        parts.append("<p>The maps as written (after) next to the starting maps; roughness and metallic are "
                     "shown as values, not colours. Coverage shows how many views see each texel; texels "
                     "no view sees keep their starting value unless --fill-unseen.</p>")
        cells = []
        for k, tex in enumerate(maps):
            name = tex.get("name") or f"map {k}"
            for key, heading in MAP_COLUMNS:
                if tex.get(key) is not None:
                    cells.append(f"<figure>{images.img(tex[key], f'{name}: {heading.lower()}')}"
                                 f"<figcaption>{_esc(name)}: {_esc(heading.lower())}</figcaption></figure>")
        parts.append(f'<div class="maps">{"".join(cells)}</div>')

    parts.append('</main><div id="lightbox" role="dialog" aria-label="enlarged image"><img alt=""><div></div></div>')
    parts.append(f"<script>{_SCRIPT}</script></body></html>\n")
    text = "\n".join(parts)

    path = os.path.join(out_dir, "report.html")
    fd, tmp = tempfile.mkstemp(prefix=".tmp-report-", suffix=".html", dir=out_dir)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; the page gets the user's umask
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def _umask() -> int:
    # read, not set and restored, where the system allows: another thread's files keep their mode
    from .run_folder import current_umask

    return current_umask()
