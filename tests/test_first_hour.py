"""What a newcomer meets first: the README's two commands are the ones CI runs and install what
they need, every option says what it does, `--version`, one supersampling default (the report's
"before" is what `warptex render` wrote), `--texture-size`, short reprs."""
import argparse
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from warptex.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]


def _readme_commands() -> list[str]:
    """The commands of the README's first code block, without their comments."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```bash\n(.*?)```", text, re.S).group(1)
    return [line.split("  #")[0].strip() for line in block.splitlines() if line.strip()]


def test_ci_runs_exactly_the_readme_commands():
    commands = _readme_commands()
    assert len(commands) == 2
    install, test = commands
    assert ".[test]" in install and "warptex demo" in install and test == "python3 -m pytest -q"
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    for command in commands:
        assert command in ci, f".ci/run does not run the README's {command!r}"
    # the extra the README installs holds the test runner
    extra = re.search(r"^test\s*=\s*\[(.*?)\]", (ROOT / "pyproject.toml").read_text(), re.M | re.S).group(1)
    assert re.search(r"[\"']pytest\b", extra)  # (tomllib is Python 3.11+; the project supports 3.10)


def _subparsers(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices
    return {}


def test_the_source_folder_runs_without_an_install():
    """`python -m warptex` inside the repository imports the source folder, not an install (it
    shadows one); the kernels live beside it in kernels/ and are found there. The install's
    finders are taken away first, so this is the checkout alone."""
    code = ("import sys; sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f).lower()]; "
            "[sys.modules.pop(m) for m in list(sys.modules) if m.startswith('warptex')]; "
            f"sys.path.insert(0, {str(ROOT)!r}); "
            "import warptex, warptex.kernels.raster as r, warptex.kernels.shaders; "
            "print(warptex.__file__); print(r.__file__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    package, kernel = out.stdout.split()[-2:]
    assert Path(package).resolve() == ROOT / "warptex" / "__init__.py"
    assert Path(kernel).resolve() == ROOT / "kernels" / "raster.py"


def test_every_option_has_help_text():
    parser = build_parser()
    missing = []
    for name, sub in {"": parser, **_subparsers(parser)}.items():
        for action in sub._actions:
            if isinstance(action, argparse._SubParsersAction):
                continue
            if not action.help or action.help == argparse.SUPPRESS:
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
    assert not missing, f"options without help: {missing}"


def test_version(capsys):
    import warptex

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"warptex {warptex.__version__}"
    done = subprocess.run([sys.executable, "-m", "warptex", "--version"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == f"warptex {warptex.__version__}"


def test_one_supersampling_default_everywhere():
    from warptex.bench import SIZES, make
    from warptex.engine import DEFAULT_SUPERSAMPLE, Renderer
    from warptex.procedural import default_scene

    subs = _subparsers(build_parser())
    for command in ("render", "optimize"):
        assert subs[command].get_default("supersample") == DEFAULT_SUPERSAMPLE, command
    assert Renderer(default_scene(texture_size=48), device="cpu").supersample == DEFAULT_SUPERSAMPLE
    from dataclasses import replace

    renderer, _ = make(replace(SIZES["quick"], views=1, heldout=1, resolution=16, texture=48), "cpu")
    assert renderer.supersample == DEFAULT_SUPERSAMPLE  # bench and demo


def test_short_reprs():
    from warptex.procedural import default_scene
    from warptex.textures import Textures

    scene = default_scene(texture_size=64)
    text = repr(scene)
    assert len(text) < 300 and "array" not in text
    assert f"{len(scene.positions)} vertices" in text and f"{len(scene.triangles)} triangles" in text
    assert "base_color 64x64" in text and "'stand', factors only" in text
    tex = repr(Textures.from_scene(scene))
    assert tex.startswith("Textures(base_color 64x64, roughness 64x64, metallic 64x64;") and len(tex) < 120


def test_resample_scene_maps_keeps_the_asset_and_changes_the_size():
    from warptex.procedural import default_scene
    from warptex.resample import resample_scene_maps, resampled_shape

    assert resampled_shape(512, 256, 128) == (128, 64) and resampled_shape(3, 5, 4) == (2, 4)
    scene = default_scene(texture_size=64)
    small = resample_scene_maps(scene, 32)
    big = resample_scene_maps(scene, 96)
    mat, orig = small.materials[0], scene.materials[0]
    assert mat.base_color.shape == (32, 32, 3) and mat.roughness.shape == mat.metallic.shape == (32, 32)
    assert big.materials[0].base_color.shape == (96, 96, 3)
    # a box filter halving the size averages 2 x 2 texels
    expected = orig.base_color.reshape(32, 2, 32, 2, 3).mean(axis=(1, 3))
    np.testing.assert_allclose(mat.base_color, expected, atol=1e-5)
    assert orig.base_color.shape == (64, 64, 3)  # the input is left alone
    assert small.materials[1].base_color is None  # factor-only materials stay so
    assert small.positions is scene.positions  # geometry shared, not copied


@pytest.fixture(scope="module")
def round_trip(tmp_path_factory):
    """`warptex render` with its defaults, then `warptex optimize` of the same asset on those
    renders (so the start is the truth), once plain and once at --texture-size 32."""
    root = tmp_path_factory.mktemp("first_hour")
    assert main(["render", "default", "--views", "2", "--resolution", "40", "--device", "cpu",
                 "--out", str(root / "views")]) == 0
    runs = {}
    for name, extra in (("same", []), ("resized", ["--texture-size", "32"])):
        out = root / name
        argv = ["optimize", "default", "--cameras", str(root / "views" / "transforms.json"), "--out", str(out),
                "--steps", "2", "--device", "cpu", "--quiet", *extra]
        assert main(argv) == 0
        runs[name] = (out, argv)
    return root, runs


def test_report_before_is_what_render_wrote(round_trip):
    """The report's "before" (start = the asset's true maps) and its target (the render) are the
    same image: render and optimize share one engine setting."""
    _, runs = round_trip
    out, _ = runs["same"]
    for v in range(2):
        before = np.asarray(Image.open(out / "views" / f"before_{v:03d}.png"), np.float32)
        target = np.asarray(Image.open(out / "views" / f"target_{v:03d}.png"), np.float32)
        assert before.shape == target.shape == (40, 40, 3)
        assert np.abs(before - target).max() <= 2.0  # 8-bit PNG round trip of the render


def test_texture_size_optimizes_at_that_size(round_trip):
    _, runs = round_trip
    out, _ = runs["resized"]
    for name in ("base_color_0", "roughness_0", "metallic_0", "base_color_0_before"):
        assert Image.open(out / "textures" / f"{name}.png").size == (32, 32), name
    import trimesh

    glb = trimesh.load(out / "optimized.glb")
    material = next(iter(glb.geometry.values())).visual.material
    assert material.baseColorTexture.size == (32, 32)
    assert material.metallicRoughnessTexture.size == (32, 32)


def test_report_of_a_users_run_says_what_ran(round_trip):
    _, runs = round_trip
    out, argv = runs["resized"]
    text = (out / "report.html").read_text(encoding="utf-8")
    assert "No metrics." not in text
    assert "Training views vs the targets: PSNR, object" in text
    run = text[text.index("<h2>Run</h2>"):text.index("<h2>Metrics</h2>")]
    assert "<dt>Command</dt><dd>" + shlex.join(["warptex", *argv]).replace('"', "&quot;").replace("'", "&#x27;") in run
    for label in ("Asset", "Device", "Duration", "Texture size", "Engine", "Colour maps"):
        assert f"<dt>{label}</dt>" in run, label
    assert "steps/s" in run and "base_color 32x32" in run and "supersample 1" in run
