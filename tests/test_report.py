"""The HTML report: relative links that exist, escaped text, readable metrics, and (in headless
Chromium) a page at 1280 px with 36 views whose images all decode, that never overflows sideways
and whose thumbnails enlarge on click."""
import os
import re
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest
from PIL import Image

from warptex.errors import WarptexError
from warptex.plots import convergence_plot, deformation_grid_image, difference_image, save_preview, uncertainty_heatmap
from warptex.report import PANELS, write_report


class _Imgs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs = []
        self.hrefs = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img" and attrs.get("src"):
            self.srcs.append(attrs["src"])
        if "href" in attrs:
            self.hrefs.append(attrs["href"])


def _build(out: Path, title="run <1> & \"friends\"", views=2, size=(48, 64)):
    """A report with real generated images: `views` views (an inputs row, a 'plain' row with
    placeholders, a 'multiphase' row), two maps, a colour bar, metrics rows and run info.
    Returns (path, number of images on the page)."""
    rng = np.random.default_rng(0)
    h, w = size
    (out / "views").mkdir(parents=True)
    (out / "maps dir").mkdir()  # a space, to exercise URL quoting
    n = 40
    history = {
        "step": list(range(n)),
        "loss": list(np.exp(-np.linspace(0, 3, n))),
        "phase": ["warm-up"] * 10 + ["alignment"] * 15 + ["refinement"] * 15,
        "psnr": [20 + k / 3 if k % 5 == 0 else None for k in range(n)],
    }
    convergence_plot(history, out / "convergence.png", title="multi-phase")
    images = 1
    # The images of every view are the same files: the page, not the pixels, is under test.
    for key in ("target", "reference", "before", "warped", "after"):
        save_preview(rng.random((h, w, 4)).astype(np.float32), out / "views" / f"{key}.png")
    difference_image(rng.random((h, w, 3)), rng.random((h, w, 3)), out / "views" / "diff.png")
    uncertainty_heatmap(rng.normal(size=(h, w)).astype(np.float32), out / "views" / "u.png")
    deformation_grid_image(rng.normal(size=(8, 8, 2)).astype(np.float32), h, w, out / "views" / "grid.png")
    all_views = []
    for v in range(views):
        inputs = [{"kind": k, "src": str(out / "views" / f"{k}.png") if v == 0 else f"views/{k}.png"}
                  for k in ("target", "reference", "before")]
        plain = [{"kind": "warped", "note": "plain learns no deformation grids"},
                 {"kind": "after", "src": "views/after.png"}, {"kind": "difference", "src": "views/diff.png"},
                 {"kind": "uncertainty", "note": "plain learns no uncertainty maps"},
                 {"kind": "grid", "note": "plain learns no deformation grids"}]
        multi = [{"kind": "warped", "src": "views/warped.png"}, {"kind": "after", "src": "views/after.png"},
                 {"kind": "difference", "src": "views/diff.png"}, {"kind": "uncertainty", "src": "views/u.png"},
                 {"kind": "grid", "src": "views/grid.png"}]
        all_views.append({"name": f"view {v} <b>", "caption": "PSNR against the target: before 20.00 dB",
                          "rows": [{"label": "inputs", "panels": inputs}, {"label": "plain", "panels": plain},
                                   {"label": "multiphase", "panels": multi}]})
        images += 3 + 2 + 5
    maps = []
    for name in ("base_color", "roughness"):
        entry = {"name": name}
        for key in ("before", "after"):
            p = out / "maps dir" / f"{name}_{key}.png"
            save_preview(rng.random((32, 32, 3)).astype(np.float32), p, srgb=name == "base_color")
            entry[key] = str(p)
            images += 1
        maps.append(entry)
    metrics = [
        {"method": "start", "train_psnr_masked": 19.6, "train_ssim_masked": 0.55, "custom_thing": None},
        {"method": "plain", "train_psnr_masked": 22.07, "train_ssim_masked": 0.83, "wall_s": 12.8},
        {"method": "multiphase", "train_psnr_masked": 25.904, "train_ssim_masked": 0.88, "wall_s": 14.1,
         "train_flip_masked": float("nan")},
    ]
    legends = [{"title": "uncertainty s", "cmap": "magma", "lo": -3.0, "hi": 1.0,
                "ticks": [(-3.0, "s=-3"), (1.0, "s=1")], "text": "bright = distrusted"}]
    run = [("Asset", "spot <model>.glb"), ("Command", "warptex optimize spot.glb --steps 400"),
           ("Device", "CPU, 2 cores"), ("Duration", "multiphase 14.1 s, 21.3 steps/s")]
    path = write_report(out, title, all_views, maps, str(out / "convergence.png"), metrics,
                        notes="seed=0 <script>alert(1)</script>", run=run, legends=legends,
                        intro="What this page shows.")
    return path, images


def test_report_links_are_relative_and_exist(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    path, count = _build(out)
    assert path == os.path.join(str(out), "report.html")
    text = Path(path).read_text(encoding="utf-8")
    parser = _Imgs()
    parser.feed(text)
    assert len(parser.srcs) == count == 1 + 2 * 10 + 4
    for src in parser.srcs:
        assert not src.startswith(("/", "file:", "http")), src
        assert (out / unquote(src)).is_file(), src
    assert any("maps%20dir/" in s for s in parser.srcs)
    assert parser.hrefs == []  # 2 views: no index of links, no external stylesheets
    assert not re.search(r"https?://", text)
    # text is escaped
    assert "<script>alert(1)" not in text and "&lt;script&gt;alert(1)" in text
    assert "run &lt;1&gt; &amp; &quot;friends&quot;" in text
    assert "view 0 &lt;b&gt;" in text and "spot &lt;model&gt;.glb" in text
    for section in ("Run", "Metrics", "Convergence", "Views", "Texture maps"):
        assert f"<h2>{section}</h2>" in text
    # every panel kind on the page is explained once, with its heading
    for kind in ("target", "reference", "before", "warped", "after", "difference", "uncertainty", "grid"):
        heading, sentence = PANELS[kind]
        assert text.count(f"<dd>{_esc(sentence)}</dd>") == 1, kind
    assert "plain learns no uncertainty maps" in text
    assert "linear-gradient(to right, #000004" in text  # the magma colour bar starts at black
    assert not list(out.glob(".tmp-*"))
    assert (os.stat(path).st_mode & 0o777) == 0o666 & ~_umask()


def _esc(text):
    import html

    return html.escape(text, quote=True)


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_metrics_are_readable_with_units_and_best_in_bold(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    text = Path(_build(out)[0]).read_text(encoding="utf-8")
    table = text[text.index("<h2>Metrics</h2>"):text.index("<h2>Convergence</h2>")]
    # raw keys only in the hover title, never as the shown name
    assert ">train_psnr_masked<" not in table and 'title="train_psnr_masked"' in table
    row = re.search(r'<tr><th class="key" title="train_psnr_masked">([^<]+)</th><td class="text">([^<]*)</td>(.*?)</tr>',
                    table)
    assert row.group(1) == "Training views vs clean reference: PSNR, object" and row.group(2) == "dB"
    assert '<td class="num best">25.90</td>' in row.group(3) and ">22.07<" in row.group(3)
    # lower is better for time
    time_row = re.search(r'title="wall_s">Optimization time</th><td class="text">s</td>(.*?)</tr>', table)
    assert '<td class="num best">12.8</td>' in time_row.group(1)
    assert "custom thing" in table  # unknown keys are shown without underscores
    # one column per method, whatever the number of metrics
    assert table.count("<th>") == 3


def test_report_missing_image_names_it(tmp_path):
    views = [{"name": "v", "rows": [{"label": "inputs", "panels": [{"kind": "target", "src": str(tmp_path / "nope.png")}]}]}]
    with pytest.raises(WarptexError, match="nope.png"):
        write_report(tmp_path, "t", views, [], None, None)
    assert not (tmp_path / "report.html").exists()
    with pytest.raises(WarptexError, match="missing_plot.png"):
        write_report(tmp_path, "t", [], [], "missing_plot.png", None)


def test_report_minimal_and_dict_metrics(tmp_path):
    path = write_report(tmp_path, "empty", [], [], None, {"texture_psnr": 30.0, "wall_s": 400, "note": "ok"})
    text = Path(path).read_text(encoding="utf-8")
    assert "No views." in text and "No convergence plot." in text
    assert ">Base color map vs the true map: PSNR, inside the UV islands<" in text
    assert '<td class="num">400</td>' in text and '<td class="num">30.00</td>' in text


def _chromium():
    for candidate in (shutil.which("chromium"), shutil.which("chromium-browser"), "/usr/bin/chromium"):
        if candidate and os.path.exists(candidate):
            return candidate
    return None


def _run_chromium(exe, *args):
    # A fresh profile per run, and no background networking: on a closed network chromium otherwise
    # waits on its update and sync services and never exits.
    with tempfile.TemporaryDirectory() as profile:
        cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               "--disable-dev-shm-usage", "--hide-scrollbars", f"--user-data-dir={profile}", *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=90)


def _selftest(exe, page: Path) -> dict:
    """The page's own #selftest at a 1280 px window: its <body data-*> attributes."""
    dom = _run_chromium(exe, "--dump-dom", "--window-size=1280,900", "--virtual-time-budget=10000",
                        page.resolve().as_uri() + "#selftest")
    body = re.search(r"<body([^>]*)>", dom.stdout)
    assert body and "data-loaded" in body.group(1), f"self-test did not run: {dom.stdout[:300]} {dom.stderr[-1500:]}"
    return dict(re.findall(r'data-([a-z]+)="([^"]*)"', body.group(1)))


def test_report_renders_in_headless_chromium(tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("chromium is not installed (CI: apt-get install -y chromium)")
    out = tmp_path / "out"
    out.mkdir()
    # 36 views (the paper's count) of 128 x 96 (wider than tall)
    page, count = _build(out, views=36, size=(96, 128))
    page = Path(page)
    assert page.read_text().count('loading="lazy"') == count - 1  # all but the convergence plot

    shot = tmp_path / "shot.png"
    result = _run_chromium(exe, f"--screenshot={shot}", "--window-size=1280,2400", "--virtual-time-budget=5000",
                           page.resolve().as_uri())
    assert shot.is_file(), result.stderr[-2000:]
    with Image.open(shot) as im:
        pixels = np.asarray(im.convert("RGB"), dtype=np.float32)
    assert pixels.shape[:2] == (2400, 1280)
    assert pixels.std() > 15, "screenshot looks blank"
    # no horizontal overflow: the right-most 20 px column is page background only
    assert np.abs(pixels[:, -20:] - pixels[0, -1]).max() < 1, "something reaches the right edge"

    checks = _selftest(exe, page)
    assert checks == {"loaded": f"{count}/{count}", "broken": "", "overflow": "none", "lightbox": "opens"}

    # The checks can fail: a missing image and a too-wide element are reported.
    os.remove(out / "views" / "grid.png")
    text = page.read_text().replace("</main>", '<div style="width: 2000px">wide</div></main>')
    page.write_text(text)
    checks = _selftest(exe, page)
    assert checks["loaded"] == f"{count - 36}/{count}" and "views/grid.png" in checks["broken"]
    assert checks["overflow"] != "none"


def test_colour_maps_row_names_the_corrected_and_the_clipped_views():
    """The report's "Colour maps" row counts the views whose map left the identity and names
    those fitted without their clipped pixels; without colour maps there is no row."""
    from types import SimpleNamespace

    from warptex.config import preset
    from warptex.report_views import _colour_maps_row

    maps = np.repeat(np.eye(3, 4, dtype=np.float32)[None], 6, 0)
    maps[1, 0, 0], maps[4, 2, 1] = 1.3, 0.01  # one correction, one too small to count
    clipped = np.zeros(6, bool)
    clipped[[1, 3]] = True
    row = _colour_maps_row(SimpleNamespace(colour_transforms=maps, colour_clipped_views=clipped), preset("multiphase"))
    assert row.startswith("1 of 6 views corrected by more than 0.02 (largest 0.30)"), row
    assert row.endswith("views 1, 3"), row
    assert "clipped" not in _colour_maps_row(SimpleNamespace(colour_transforms=maps, colour_clipped_views=None),
                                             preset("multiphase"))
    assert _colour_maps_row(SimpleNamespace(colour_transforms=maps), preset("plain")) is None
