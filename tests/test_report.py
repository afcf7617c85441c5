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
from warptex.plots import convergence_plot, deformation_grid_image, save_preview, uncertainty_heatmap
from warptex.report import write_report


class _Imgs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs = []
        self.hrefs = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.srcs.append(attrs.get("src"))
        if "href" in attrs:
            self.hrefs.append(attrs["href"])


def _build(out: Path, title="run <1> & \"friends\""):
    """A small report with real generated images; two views (one with gaps), two maps."""
    rng = np.random.default_rng(0)
    h, w = 48, 64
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
    views = []
    for v in range(2):
        d = {"name": f"view {v} <b>"}
        for key in ("target", "warped", "before", "after"):
            p = out / "views" / f"{key}_{v}.png"
            save_preview(rng.random((h, w, 3)).astype(np.float32), p)
            d[key] = str(p) if v == 0 else f"views/{key}_{v}.png"  # absolute and relative
        uncertainty_heatmap(rng.normal(size=(h, w)).astype(np.float32), out / "views" / f"u_{v}.png")
        d["uncertainty"] = str(out / "views" / f"u_{v}.png")
        if v == 0:
            deformation_grid_image(rng.normal(size=(8, 8, 2)).astype(np.float32), h, w,
                                   out / "views" / "grid_0.png")
            d["grid"] = str(out / "views" / "grid_0.png")
        else:
            d["warped"] = None  # placeholder cell
        views.append(d)
    maps = []
    for name in ("base_color", "roughness"):
        entry = {"name": name}
        for key in ("before", "after"):
            p = out / "maps dir" / f"{name}_{key}.png"
            save_preview(rng.random((32, 32, 3)).astype(np.float32), p, srgb=name == "base_color")
            entry[key] = str(p)
        maps.append(entry)
    metrics = [
        {"view": "view 0", "psnr": 31.234567, "ssim": 0.95, "lpips": None},
        {"view": "view 1", "psnr": 29.5, "ssim": 0.93, "flip": float("nan")},
    ]
    path = write_report(out, title, views, maps, str(out / "convergence.png"), metrics,
                        notes="seed=0 <script>alert(1)</script>")
    return path


def test_report_links_are_relative_and_exist(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    path = _build(out)
    assert path == os.path.join(str(out), "report.html")
    text = Path(path).read_text(encoding="utf-8")
    parser = _Imgs()
    parser.feed(text)
    # 1 plot + 2 views x 6 cells - 2 placeholders (view 1 lacks warped and grid) + 4 maps
    assert len(parser.srcs) == 1 + 12 - 2 + 4
    for src in parser.srcs:
        assert not src.startswith(("/", "file:", "http")), src
        assert (out / unquote(src)).is_file(), src
    assert any("maps%20dir/" in s for s in parser.srcs)
    assert parser.hrefs == []  # no external stylesheets or links
    assert not re.search(r"https?://", text)
    # text is escaped
    assert "<script>alert(1)" not in text and "&lt;script&gt;alert(1)" in text
    assert "run &lt;1&gt; &amp; &quot;friends&quot;" in text
    assert "view 0 &lt;b&gt;" in text
    for section in ("Convergence", "Views", "Texture maps", "Metrics"):
        assert f"<h2>{section}</h2>" in text
    assert "31.23" in text and "not available" in text
    assert not list(out.glob(".tmp-*"))


def test_report_missing_image_names_it(tmp_path):
    views = [{"name": "v", "target": str(tmp_path / "nope.png")}]
    with pytest.raises(WarptexError, match="nope.png"):
        write_report(tmp_path, "t", views, [], None, None)
    assert not (tmp_path / "report.html").exists()
    with pytest.raises(WarptexError, match="missing_plot.png"):
        write_report(tmp_path, "t", [], [], "missing_plot.png", None)


def test_report_minimal_and_dict_metrics(tmp_path):
    path = write_report(tmp_path, "empty", [], [], None, {"psnr": 30.0, "steps": 400, "note": "ok"})
    text = Path(path).read_text(encoding="utf-8")
    assert "No views." in text and "No convergence plot." in text
    assert "<td class=\"num\">400</td>" in text and "<td class=\"num\">30</td>" in text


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
        return subprocess.run(cmd, capture_output=True, text=True, timeout=60)


def test_report_renders_in_headless_chromium(tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("chromium is not installed (CI: apt-get install -y chromium)")
    out = tmp_path / "out"
    out.mkdir()
    url = Path(_build(out)).resolve().as_uri()

    shot = tmp_path / "shot.png"
    result = _run_chromium(exe, f"--screenshot={shot}", "--window-size=1200,2000",
                           "--virtual-time-budget=5000", url)
    assert shot.is_file(), result.stderr[-2000:]
    with Image.open(shot) as im:
        pixels = np.asarray(im.convert("RGB"), dtype=np.float32)
    assert pixels.shape[:2] == (2000, 1200)
    assert pixels.std() > 15, "screenshot looks blank"

    dom = _run_chromium(exe, "--dump-dom", "--virtual-time-budget=5000", url)
    match = re.search(r'data-loaded="(\d+)/(\d+)"', dom.stdout)
    assert match, f"load script did not run: {dom.stdout[:500]} {dom.stderr[-2000:]}"
    loaded, total = int(match.group(1)), int(match.group(2))
    assert total == 1 + 12 - 2 + 4
    assert loaded == total
