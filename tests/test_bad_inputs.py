"""Table-driven bad inputs against the command line: assets, cameras, targets, options and output
folders. Each row breaks one thing and names the file the one error line must name and the words
of the problem; every row also checks that the run wrote nothing. Then the behaviours that are not
errors: warnings for suspicious inputs, limits, staged output folders, --force, the umask."""
import json
import os
import shutil
import stat
import time
from pathlib import Path

import numpy as np
import OpenEXR
import pytest
from PIL import Image

import bad_input_assets as assets
from warptex import run_folder
from warptex.cli import main
from warptex.limits import MAX_IMAGE_PIXELS, MAX_VIEW_PIXELS

VIEWS, SIZE = 2, 16


def render_argv(asset, out, *extra):
    return ["render", str(asset), "--views", "1", "--resolution", str(SIZE), "--device", "cpu",
            "--out", str(out), *extra]


def optimize_argv(asset, cameras, out, *extra):
    return ["optimize", str(asset), "--cameras", str(cameras), "--out", str(out), "--steps", "1",
            "--device", "cpu", "--quiet", *extra]


def error_line(code, capsys, *names):
    """Exit code 2 and exactly one `warptex: error: ` line on stderr, naming each of `names`."""
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.startswith("warptex: error: ")]
    assert len(lines) == 1, err
    for name in names:
        assert str(name) in lines[0], lines[0]
    return lines[0]


def warning_lines(capsys):
    return [line for line in capsys.readouterr().err.splitlines() if line.startswith("warptex: warning: ")]


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """The GLB box rendered from 2 views of 16 px, PNG and EXR: the targets of the optimize rows."""
    root = tmp_path_factory.mktemp("rendered")
    asset = assets.write_glb(root)
    assert main(["render", str(asset), "--views", str(VIEWS), "--resolution", str(SIZE), "--exr",
                 "--device", "cpu", "--out", str(root / "data")]) == 0
    return root


@pytest.fixture
def world(rendered, tmp_path):
    """A private copy: tmp/box.glb, tmp/data/{transforms.json, view_*.png|exr}, and tmp/out (absent)."""
    shutil.copy(rendered / "box.glb", tmp_path / "box.glb")
    shutil.copytree(rendered / "data", tmp_path / "data")
    (tmp_path / "data" / run_folder.MANIFEST).unlink()  # the data is the user's now
    return tmp_path


def edit_json(path, edit):
    meta = json.loads(path.read_text())
    edit(meta)
    path.write_text(json.dumps(meta))


def write_exr(path, pixels):
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGBA": np.ascontiguousarray(pixels, np.float32)}) as f:
        f.write(str(path))


# ----------------------------------------------------------------------------------------------
# the table: each row (w = the world folder) breaks one input and returns
# (argv, names the error line must contain, words of the problem)


def _asset_row(write, broken_name, problem, command="render"):
    def row(w):
        folder = w / "asset"
        folder.mkdir()
        asset = write(folder)
        if command == "render":
            return render_argv(asset, w / "out"), [broken_name], problem
        return optimize_argv(asset, w / "data" / "transforms.json", w / "out"), [broken_name], problem
    return row


def _gltf_with(mutate):
    def write(folder):
        path = assets.write_gltf(folder)
        mutate(folder, path)
        return path
    return write


def _obj_with(mutate):
    def write(folder):
        path = assets.write_obj(folder)
        mutate(folder, path)
        return path
    return write


def _random_bin(folder, path):
    data = (folder / "box.bin").read_bytes()
    (folder / "box.bin").write_bytes(np.random.default_rng(3).integers(0, 256, len(data), np.uint8).tobytes())


def _huge_index_bin(folder, path):
    blob = bytearray((folder / "box.bin").read_bytes())
    blob[-12:-10] = struct_u16(9999)  # the first index of the box
    (folder / "box.bin").write_bytes(bytes(blob))


def struct_u16(value):
    return np.uint16(value).tobytes()


def _texture(data):
    return lambda folder, path: (folder / "texture.png").write_bytes(data)


def _data_uri_image(data):
    def write(folder):
        return assets.write_gltf(folder, image=data, image_mode="data")
    return write


def _bad_base64(folder):
    path = assets.write_gltf(folder, image_mode="data")
    edit_json(path, lambda m: m["images"][0].update(uri="data:image/png;base64,@@@not base64@@@"))
    return path


def _file(name, data):
    def write(folder):
        (folder / name).write_bytes(data)
        return folder / name
    return write


def _glb_with_image(data):
    return lambda folder: assets.write_glb(folder, image=data)


def _control_characters(w):
    name = "view\x1b[31m\n.png"
    edit_json(w / "data" / "transforms.json", lambda m: m["frames"][0].update(file_path=name))
    return optimize_argv(w / "box.glb", w / "data" / "transforms.json", w / "out"), ["\\x1b[31m\\n.png"], "not found"


def _camera_row(edit, problem, names=("transforms.json",)):
    def row(w):
        edit_json(w / "data" / "transforms.json", edit)
        return optimize_argv(w / "box.glb", w / "data" / "transforms.json", w / "out"), list(names), problem
    return row


def _camera_text(text, problem):
    def row(w):
        target = w / "data" / "transforms.json"
        target.write_bytes(text) if isinstance(text, bytes) else target.write_text(text)
        return optimize_argv(w / "box.glb", w / "data" / "transforms.json", w / "out"), ["transforms.json"], problem
    return row


def _target_row(write, problem):
    def row(w):
        write(w / "data" / "view_001.png")
        return optimize_argv(w / "box.glb", w / "data" / "transforms.json", w / "out"), ["view_001.png"], problem
    return row


def _exr_target(value):
    def row(w):
        pixels = np.zeros((SIZE, SIZE, 4), np.float32)
        pixels[..., 3] = 1.0
        pixels[4, 5, :3] = value
        write_exr(w / "data" / "big.exr", pixels)
        edit_json(w / "data" / "transforms.json", lambda m: m["frames"][0].update(file_path="big.exr"))
        return optimize_argv(w / "box.glb", w / "data" / "transforms.json", w / "out"), ["big.exr"], "limit is 65504"
    return row


def _option_row(argv_of, names, problem):
    return lambda w: (argv_of(w), names, problem)


def _input_inside_out(w):
    # the cameras file of a render, optimized into the render's own folder: the run would replace it
    return optimize_argv(w / "box.glb", w / "data" / "transforms.json", w / "data", "--force"), \
        ["transforms.json"], "inside the output folder"


def _asset_inside_out(w):
    (w / "out").mkdir()
    shutil.copy(w / "box.glb", w / "out" / "box.glb")
    return render_argv(w / "out" / "box.glb", w / "out"), ["box.glb"], "inside the output folder"


def _user_file_in_the_way(w):
    (w / "out" / "views").mkdir(parents=True)
    (w / "out" / "views" / "after_000.png").write_bytes(b"the user's own file")
    return optimize_argv(w / "box.glb", w / "data" / "transforms.json", w / "out", "--force"), \
        ["views/after_000.png"], "never overwrites"


def _out_is_a_file(w):
    (w / "out").write_text("mine")
    return render_argv(w / "box.glb", w / "out"), ["out"], "not a folder"


ROWS = {
    # assets
    "gltf empty": (_asset_row(_gltf_with(lambda f, p: p.write_bytes(b"")), "box.gltf", "empty")),
    "gltf not json": (_asset_row(_gltf_with(lambda f, p: p.write_text("{not json")), "box.gltf", "not valid JSON")),
    "gltf nested": (_asset_row(_gltf_with(lambda f, p: p.write_text("[" * 100000 + "]" * 100000)), "box.gltf",
                               "nested too deeply")),
    "gltf random bin": (_asset_row(_gltf_with(_random_bin), "box.bin", "corrupt")),
    "gltf truncated bin": (_asset_row(_gltf_with(lambda f, p: (f / "box.bin").write_bytes(b"\x00" * 40)),
                                      "box.bin", "declares buffer 0 as")),
    "gltf index past vertices": (_asset_row(_gltf_with(_huge_index_bin), "box.bin", "points past the 8 vertices")),
    "gltf missing bin": (_asset_row(_gltf_with(lambda f, p: (f / "box.bin").unlink()), "box.gltf", "does not exist")),
    "texture 0 bytes": (_asset_row(_gltf_with(_texture(b"")), "texture.png", "empty (0 bytes)")),
    "texture not png": (_asset_row(_gltf_with(_texture(b"GIF? no: plain text")), "texture.png", "not a readable")),
    "texture truncated": (_asset_row(_gltf_with(_texture(assets.truncated(assets.texture_png(64)))),
                                     "texture.png", "truncated")),
    "texture bomb": (_asset_row(_gltf_with(_texture(assets.png_with_header(20000, 20000))), "texture.png",
                                f"limit is {MAX_IMAGE_PIXELS:,}")),
    "texture side": (_asset_row(_gltf_with(_texture(assets.png_with_header(9000, 8))), "texture.png",
                                "texture size limit is 8192")),
    "data uri image": (_asset_row(_data_uri_image(b"\x89PNG garbage"), "image 0 (data: URI)", "not a readable")),
    "data uri base64": (_asset_row(_bad_base64, "box.gltf", "not valid base64")),
    "glb embedded image": (_asset_row(_glb_with_image(assets.truncated(assets.texture_png(64))),
                                      "image 0 (embedded)", "truncated")),
    "glb truncated": (_asset_row(_file("b.glb", assets.glb_bytes()[:300]), "b.glb", "truncated")),
    "obj random bytes": (_asset_row(_file("r.obj", np.random.default_rng(5).integers(0, 256, 3000, np.uint8).tobytes()),
                                    "r.obj", "not a text OBJ")),
    "obj missing mtl": (_asset_row(_obj_with(lambda f, p: (f / "box.mtl").unlink()), "box.mtl", "not found")),
    "obj missing texture": (_asset_row(_obj_with(lambda f, p: (f / "texture.png").unlink()), "texture.png",
                                       "not found")),
    "obj truncated texture": (_asset_row(_obj_with(_texture(assets.truncated(assets.texture_png(64)))),
                                         "texture.png", "truncated")),
    "obj tiny scale": (_asset_row(lambda f: assets.write_obj(f, scale=1e-25), "box.obj", "rescale it")),
    "obj huge scale": (_asset_row(lambda f: assets.write_obj(f, scale=1e20), "box.obj", "rescale it")),
    "obj missing texture (optimize)": (_asset_row(_obj_with(lambda f, p: (f / "texture.png").unlink()),
                                                  "texture.png", "not found", command="optimize")),
    # cameras
    "camera_angle_x 0": (_camera_row(lambda m: [m.update(camera_angle_x=0.0), m.pop("fl_x"), m.pop("fl_y")],
                                     "camera_angle_x must be in (0, pi)")),
    "camera_angle_x pi": (_camera_row(lambda m: [m.update(camera_angle_x=3.2), m.pop("fl_x"), m.pop("fl_y")],
                                      "camera_angle_x must be in (0, pi)")),
    "w h 100000": (_camera_row(lambda m: m.update(w=100000, h=100000), "the limit is 16384")),
    "too many views x pixels": (_camera_row(lambda m: [m.update(w=12000, h=12000), m.update(frames=m["frames"] * 2)],
                                            f"the limit is {MAX_VIEW_PIXELS:,}")),
    "cameras nested": (_camera_text("[" * 100000 + "]" * 100000, "nested too deeply")),
    "cameras huge integer": (_camera_text('{"frames": [], "w": ' + "9" * 5000 + "}", "not valid JSON")),
    "cameras not utf-8": (_camera_text(b"\xff\xfe{}", "not UTF-8")),
    "cameras no frames": (_camera_text("{}", "no frames")),
    "control characters": _control_characters,
    # targets
    "target truncated": (_target_row(lambda p: p.write_bytes(assets.truncated(p.read_bytes())), "not a readable")),
    "target 0 bytes": (_target_row(lambda p: p.write_bytes(b""), "empty")),
    "target bomb": (_target_row(lambda p: p.write_bytes(assets.png_with_header(30000, 30000)),
                                f"limit is {MAX_IMAGE_PIXELS:,}")),
    "target exr 1e30": _exr_target(1e30),
    # options
    "--resolution 100000": _option_row(lambda w: ["render", "default", "--views", "2", "--resolution", "100000",
                                                  "--out", str(w / "out")], ["--views x --resolution"], "limit is"),
    "--supersample 1000": _option_row(lambda w: ["render", "default", "--views", "2", "--resolution", "64",
                                                 "--supersample", "1000", "--out", str(w / "out")],
                                      ["--views x --resolution"], "the limit is 16384"),
    "--views 100000000": _option_row(lambda w: ["render", "default", "--views", "100000000", "--resolution", "8",
                                                "--out", str(w / "out")], ["--views x --resolution"],
                                     f"the limit is {MAX_VIEW_PIXELS:,}"),
    "--out empty": _option_row(lambda w: ["render", "default", "--views", "1", "--resolution", "8", "--out", ""],
                               ["--out ''"], "empty path"),
    "bench --out folder": _option_row(lambda w: (w / "out").mkdir() or ["bench", "--out", str(w / "out")],
                                      ["out"], "is a folder"),
    "bench quality suite --engine opengl": _option_row(
        lambda w: ["bench", "--suite", "clean", "--engine", "opengl", "--device", "cpu", "--out", str(w / "r.json")],
        ["--engine opengl"], "run on the Warp engine only"),
    "bench --colour-init outside the quality suites": _option_row(
        lambda w: ["bench", "--suite", "table1", "--colour-init", "overlap", "--device", "cpu", "--out", str(w / "r.json")],
        ["--colour-init"], "for the quality suites"),
    # output folders
    "cameras inside OUT": _input_inside_out,
    "asset inside OUT": _asset_inside_out,
    "user file in the way": _user_file_in_the_way,
    "out is a file": _out_is_a_file,
}


@pytest.mark.parametrize("row", list(ROWS), ids=list(ROWS))
def test_bad_input_is_one_line_naming_the_file(world, capsys, row):
    argv, names, problem = ROWS[row](world)
    before = {p: p.stat().st_mtime_ns for p in world.rglob("*") if p.is_file()}
    t0 = time.perf_counter()
    line = error_line(main(argv), capsys, *names)
    assert problem in line, line
    assert time.perf_counter() - t0 < 10, "a bad input must be refused before the work"
    # nothing written, nothing changed: no new file, no staging folder, no manifest
    after = {p: p.stat().st_mtime_ns for p in world.rglob("*") if p.is_file()}
    assert after == before
    assert not [p for p in world.rglob(run_folder.STAGING_PREFIX + "*")]


# ----------------------------------------------------------------------------------------------
# accepted, with a warning


def test_suspicious_cameras_and_targets_are_warned(world, capsys):
    cameras = world / "data" / "transforms.json"

    def mirror_and_shear(meta):
        m = np.asarray(meta["frames"][0]["transform_matrix"])
        m[:3, 0] *= -1  # mirrored
        meta["frames"][0]["transform_matrix"] = m.tolist()
        m = np.asarray(meta["frames"][1]["transform_matrix"])
        m[:3, 1] += 0.3 * m[:3, 0]  # sheared
        meta["frames"][1]["transform_matrix"] = m.tolist()

    edit_json(cameras, mirror_and_shear)
    assert main(optimize_argv(world / "box.glb", cameras, world / "out1")) == 0
    lines = warning_lines(capsys)
    assert any("frame(s) 0 have a mirrored rotation" in line for line in lines), lines
    assert any("frame(s) 1 have a sheared" in line for line in lines), lines

    shutil.rmtree(world / "data")
    (world / "data").mkdir()
    for v in range(VIEWS):  # RGB targets without alpha, all frames naming one file
        Image.new("RGB", (SIZE, SIZE), (90, 120, 150)).save(world / "data" / f"rgb_{v}.png")
    return_code = main(["render", str(world / "box.glb"), "--views", str(VIEWS), "--resolution", str(SIZE),
                        "--device", "cpu", "--out", str(world / "r")])
    assert return_code == 0
    capsys.readouterr()
    meta = json.loads((world / "r" / "transforms.json").read_text())
    for frame in meta["frames"]:
        frame["file_path"] = str(world / "data" / "rgb_0.png")
    (world / "data" / "transforms.json").write_text(json.dumps(meta))
    assert main(optimize_argv(world / "box.glb", world / "data" / "transforms.json", world / "out2")) == 0
    lines = warning_lines(capsys)
    assert any("same file_path" in line and "rgb_0.png" in line for line in lines), lines
    assert any("no alpha channel and no mask_path" in line for line in lines), lines


def test_map_kd_with_spaces_loads_without_a_warning(tmp_path, capsys):
    asset = assets.write_obj(tmp_path, texture_name="my texture.png")
    assert main(render_argv(asset, tmp_path / "out")) == 0
    assert warning_lines(capsys) == []
    from warptex.scene import load_scene

    assert load_scene(asset).materials[0].base_color.shape == (16, 16, 3)


def test_a_huge_target_for_a_small_camera_is_quick(world, capsys):
    """A 4096^2 target for a 16^2 camera is box-reduced while 8-bit, then resized (with a warning)."""
    rgba = np.asarray(Image.open(world / "data" / "view_000.png"))
    Image.fromarray(rgba).resize((4096, 4096), Image.NEAREST).save(world / "data" / "view_000.png")
    t0 = time.perf_counter()
    assert main(optimize_argv(world / "box.glb", world / "data" / "transforms.json", world / "out")) == 0
    assert time.perf_counter() - t0 < 8
    lines = warning_lines(capsys)
    assert any("resized from 4096x4096 to the camera's 16x16" in line for line in lines), lines


# ----------------------------------------------------------------------------------------------
# output folders: staged, committed whole, the umask


def files_under(folder):
    return sorted(p.relative_to(folder).as_posix() for p in Path(folder).rglob("*") if p.is_file())


def test_force_replaces_the_previous_run_whole_and_keeps_the_users_files(world, capsys):
    out = world / "out"
    assert main(optimize_argv(world / "box.glb", world / "data" / "transforms.json", out)) == 0
    assert (out / "views" / "after_001.png").is_file()
    (out / "notes.txt").write_text("mine")
    (out / "views" / "mine.txt").write_text("mine too")  # not an output name: kept
    # a second run with one view: without --force refused, with it nothing of the 2-view run is left
    edit_json(world / "data" / "transforms.json", lambda m: m.update(frames=m["frames"][:1]))
    error_line(main(optimize_argv(world / "box.glb", world / "data" / "transforms.json", out)), capsys, out)
    assert main(optimize_argv(world / "box.glb", world / "data" / "transforms.json", out, "--force")) == 0
    written = files_under(out)
    assert "views/after_000.png" in written and "views/after_001.png" not in written
    assert "uncertainty/uncertainty_001.png" not in written
    assert (out / "notes.txt").read_text() == "mine" and (out / "views" / "mine.txt").read_text() == "mine too"
    manifest = json.loads((out / run_folder.MANIFEST).read_text())
    assert manifest["complete"] is True
    assert sorted(manifest["files"]) == sorted(set(written) - {"notes.txt", "views/mine.txt", run_folder.MANIFEST})


def test_a_rendered_view_the_user_replaced_is_never_overwritten(world, capsys):
    out = world / "views"
    assert main(render_argv(world / "box.glb", out)) == 0
    Image.new("RGBA", (SIZE, SIZE), (1, 2, 3, 255)).save(out / "view_000.png")  # the user's target now
    mine = (out / "view_000.png").read_bytes()
    error_line(main(render_argv(world / "box.glb", out)), capsys, "view_000.png")
    assert (out / "view_000.png").read_bytes() == mine


def _interrupt_writing(monkeypatch, after_files):
    """Make the next run die like a SIGKILL after `after_files` files are written: no cleanup runs."""
    from warptex import imageio

    real, count = imageio.atomic_write, [0]

    def dying_write(path, write):
        if count[0] >= after_files:
            raise SystemExit(137)
        count[0] += 1
        real(path, write)

    monkeypatch.setattr(imageio, "atomic_write", dying_write)
    monkeypatch.setattr(run_folder.RunFolder, "abort", lambda self: None)


@pytest.mark.parametrize("where", ["writing", "committing"])
def test_a_killed_run_is_recognized_as_incomplete_and_replaced(world, capsys, monkeypatch, where):
    out = world / "out"
    argv = optimize_argv(world / "box.glb", world / "data" / "transforms.json", out)
    if where == "writing":
        _interrupt_writing(monkeypatch, after_files=5)
    else:
        real_replace, moved = os.replace, [0]

        def dying_replace(src, dst):
            if ".warptex-staging-" in str(src) and moved[0] >= 7:
                raise SystemExit(137)
            moved[0] += 1
            real_replace(src, dst)

        monkeypatch.setattr(run_folder.os, "replace", dying_replace)
        monkeypatch.setattr(run_folder.RunFolder, "abort", lambda self: None)
    with pytest.raises(SystemExit):
        main(argv)
    monkeypatch.undo()
    # what a kill leaves is not a complete run: a staging folder, or a manifest marked incomplete
    manifest = out / run_folder.MANIFEST
    assert (manifest.exists() and json.loads(manifest.read_text())["complete"] is False) or \
        list(out.glob(run_folder.STAGING_PREFIX + "*"))
    capsys.readouterr()
    assert main(argv) == 0  # no --force needed: everything there is warptex's
    assert any("incomplete warptex run" in line for line in warning_lines(capsys))
    assert json.loads(manifest.read_text())["complete"] is True
    assert not list(out.glob(run_folder.STAGING_PREFIX + "*"))
    assert not [p for p in out.rglob("*.tmp")]
    assert (out / "report.html").is_file() and (out / "views" / "after_001.png").is_file()


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_outputs_follow_the_umask(world, umask, mode):
    old = os.umask(umask)
    try:
        out = world / "out"
        assert main(optimize_argv(world / "box.glb", world / "data" / "transforms.json", out)) == 0
        assert main(render_argv(world / "box.glb", world / "views")) == 0
    finally:
        os.umask(old)
    files = [p for p in [*out.rglob("*"), *(world / "views").rglob("*")] if p.is_file()]
    names = {p.name for p in files}
    assert {"report.html", "convergence.png", "after_000.png", "warped_000.png", "uncertainty_000.png",
            "transforms.json", "view_000.png", run_folder.MANIFEST} <= names
    for p in files:
        assert stat.S_IMODE(p.stat().st_mode) == mode, (p, oct(p.stat().st_mode))
    for p in [out, *[d for d in out.rglob("*") if d.is_dir()]]:
        assert stat.S_IMODE(p.stat().st_mode) == 0o777 & ~umask, p
