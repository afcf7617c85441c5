"""Seeded, bounded fuzzing of the command line on the CPU: mutations of a valid GLB, an OBJ+MTL with
its texture, a transforms.json and its PNG / EXR targets. Every case must end in exit 2 with one
error line naming the mutated file (or, for the cameras file, a file it names) and nothing written,
or in exit 0 with a complete, readable result; never a traceback, never a hang (30 s per case)."""
import contextlib
import io
import json
import shutil
import signal

import numpy as np
import pytest

import bad_input_assets as assets
from warptex import run_folder
from warptex.cli import main

SEED = 20261216
CASES = {"glb": 40, "obj": 16, "mtl": 10, "texture": 10, "cameras": 36, "png": 20, "exr": 14}
CASE_SECONDS = 30
SIZE = 16


# ----------------------------------------------------------------------------------------------
# mutators: each takes (rng, bytes) and returns new bytes


def flip_bytes(rng, data):
    out = bytearray(data)
    for _ in range(int(rng.integers(1, 9))):
        if out:
            out[int(rng.integers(len(out)))] = int(rng.integers(256))
    return bytes(out)


def truncate(rng, data):
    return data[: int(rng.integers(0, max(len(data), 1)))]


def insert_junk(rng, data):
    at = int(rng.integers(0, len(data) + 1))
    return data[:at] + rng.integers(0, 256, int(rng.integers(1, 64)), np.uint8).tobytes() + data[at:]


def zero_range(rng, data):
    at = int(rng.integers(0, max(len(data), 1)))
    n = int(rng.integers(1, 256))
    return data[:at] + bytes(min(n, len(data) - at)) + data[at + n:]


def duplicate_range(rng, data):
    at = int(rng.integers(0, max(len(data), 1)))
    return data[:at] + data[at: at + int(rng.integers(1, 128))] + data[at:]


BINARY = (flip_bytes, truncate, insert_junk, zero_range, duplicate_range)

ODD_VALUES = (None, -1, 0, 1, 1e308, -1e-30, 3.5, "", "x\x1b[2J\n", [], {}, [[[[]]]], True,
              [0.0] * 3, [[1, 0, 0, 0]] * 4, "../../etc/passwd", 10**30, float("nan"))


def mutate_json(rng, data):
    """Replace, delete or duplicate one value somewhere in the JSON tree (or fall back to bytes)."""
    try:
        meta = json.loads(data)
    except ValueError:
        return flip_bytes(rng, data)
    slots = []

    def walk(node):
        items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for key, value in items:
            slots.append((node, key))
            walk(value)

    walk(meta)
    if not slots:
        return flip_bytes(rng, data)
    node, key = slots[int(rng.integers(len(slots)))]
    action = rng.integers(4)
    if action == 0 and isinstance(node, dict):
        del node[key]
    elif action == 1 and isinstance(node, list):
        node.append(node[key])
    else:
        node[key] = ODD_VALUES[int(rng.integers(len(ODD_VALUES)))]
    return json.dumps(meta).encode()


def mutate_lines(rng, data):
    """OBJ / MTL: replace, delete or duplicate a line, or give it odd numbers."""
    lines = data.decode("utf-8", errors="replace").splitlines()
    if not lines:
        return b"v 1 2"
    i = int(rng.integers(len(lines)))
    choice = rng.integers(4)
    if choice == 0:
        del lines[i]
    elif choice == 1:
        lines.insert(i, lines[i])
    elif choice == 2:
        parts = lines[i].split()
        lines[i] = " ".join(parts[:1] + [str(ODD_VALUES[int(rng.integers(len(ODD_VALUES)))]) for _ in parts[1:]])
    else:
        lines[i] = lines[i] + " " + "9" * int(rng.integers(1, 40))
    return ("\n".join(lines) + "\n").encode()


# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """The valid inputs: box.glb, box.obj + box.mtl + texture.png, and data/ (2 views, PNG + EXR)."""
    root = tmp_path_factory.mktemp("fuzz-base")
    assets.write_glb(root)
    (root / "objdir").mkdir()
    assets.write_obj(root / "objdir")
    assert main(["render", str(root / "box.glb"), "--views", "2", "--resolution", str(SIZE), "--exr",
                 "--device", "cpu", "--out", str(root / "data")]) == 0
    (root / "data" / run_folder.MANIFEST).unlink()
    meta = json.loads((root / "data" / "transforms.json").read_text())
    meta["frames"][1]["file_path"] = "view_001.exr"  # one PNG and one EXR target
    (root / "data" / "transforms.json").write_text(json.dumps(meta))
    return root


def cases():
    rng = np.random.default_rng(SEED)
    out = []
    for kind, count in CASES.items():
        for k in range(count):
            out.append((kind, k, int(rng.integers(2**31))))
    return out


TARGETS = {"glb": "box.glb", "obj": "objdir/box.obj", "mtl": "objdir/box.mtl", "texture": "objdir/texture.png",
           "cameras": "data/transforms.json", "png": "data/view_000.png", "exr": "data/view_001.exr"}


def mutate(kind, rng, data):
    if kind == "cameras" and rng.random() < 0.75:
        return mutate_json(rng, data)
    if kind in ("obj", "mtl") and rng.random() < 0.6:
        return mutate_lines(rng, data)
    if kind == "glb" and rng.random() < 0.4:
        # the GLB's JSON chunk, mutated as JSON and re-packed with its (possibly wrong) length
        length = int.from_bytes(data[12:16], "little")
        text = mutate_json(rng, data[20:20 + length])
        text += b" " * (-len(text) % 4)
        rest = data[20 + length:]
        body = len(text).to_bytes(4, "little") + b"JSON" + text + rest
        return b"glTF" + (2).to_bytes(4, "little") + (12 + len(body)).to_bytes(4, "little") + body
    return BINARY[int(rng.integers(len(BINARY)))](rng, data)


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang()


def run_case(argv):
    err = io.StringIO()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_SECONDS)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    return code, err.getvalue()


def check_result(kind, out):
    """Exit 0: the result is complete and reads back."""
    from warptex.cameras import load_cameras
    from warptex.imageio import read_image
    from warptex.scene import load_scene

    manifest = json.loads((out / run_folder.MANIFEST).read_text())
    assert manifest["complete"] is True
    assert not list(out.glob(run_folder.STAGING_PREFIX + "*"))
    for rel in manifest["files"]:
        assert (out / rel).is_file(), rel
    if kind in ("glb", "obj", "mtl", "texture"):
        cameras, frames = load_cameras(out / "transforms.json")
        for frame in frames:
            assert read_image(frame["image_path"]).shape == (cameras.height, cameras.width, 4)
    else:
        assert (out / "report.html").is_file()
        load_scene(out / "optimized.glb")
        losses = json.loads((out / "history.json").read_text())["loss"]
        assert losses and all(isinstance(v, float) and np.isfinite(v) for v in losses)


def test_fuzz_inputs(base, tmp_path):
    outcomes = {0: 0, 2: 0}
    for kind, k, seed in cases():
        rng = np.random.default_rng(seed)
        case = tmp_path / f"{kind}-{k}"
        shutil.copytree(base, case)
        target = case / TARGETS[kind]
        target.write_bytes(mutate(kind, rng, target.read_bytes()))
        out = case / "out"
        if kind in ("glb", "obj", "mtl", "texture"):
            asset = case / ("box.glb" if kind == "glb" else "objdir/box.obj")
            argv = ["render", str(asset), "--views", "1", "--resolution", str(SIZE), "--device", "cpu",
                    "--out", str(out)]
        else:
            argv = ["optimize", str(case / "box.glb"), "--cameras", str(case / "data" / "transforms.json"),
                    "--out", str(out), "--steps", "1", "--device", "cpu", "--quiet"]
        label = f"case {kind}-{k} (seed {seed})"
        try:
            code, err = run_case(argv)
        except Hang:
            pytest.fail(f"{label}: no result after {CASE_SECONDS} s")
        except BaseException as exc:  # a traceback is a failure of the promise, whatever it is
            pytest.fail(f"{label}: {type(exc).__name__}: {exc}")
        assert code in (0, 2), f"{label}: exit {code}\n{err}"
        assert "Traceback" not in err, f"{label}\n{err}"
        outcomes[code] += 1
        if code == 2:
            lines = [line for line in err.splitlines() if line.startswith("warptex: error: ")]
            assert len(lines) == 1, f"{label}\n{err}"
            named = {target.name} | ({p.name for p in (case / "data").iterdir()} if kind == "cameras" else set())
            assert any(name in lines[0] for name in named), f"{label}: the error names another file\n{lines[0]}"
            assert not out.exists(), f"{label}: a refused run wrote {out}"
        else:
            check_result(kind, out)
        shutil.rmtree(case)
    # the mutations are not all harmless, nor all fatal: both outcomes are exercised
    assert outcomes[0] > 0 and outcomes[2] > 0, outcomes
