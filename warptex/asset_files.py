"""Checks of the files an asset consists of, before trimesh reads them.

trimesh loads what it can and drops the rest without a word (a texture it cannot decode, a data:
URI that is not base64), or fails with a message that names neither the file nor the problem (a
random .obj: "No module named 'charset_normalizer'"). Each check here names the one file at
fault: the .gltf / .glb, its .bin, the texture image, the .mtl.
"""
from __future__ import annotations

import base64
import binascii
import json
import re
import struct
from pathlib import Path
from urllib.parse import unquote

import numpy as np

from .errors import WarptexError

_GLB_MAGIC = b"glTF"
_COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# MTL texture statements and the options that take arguments before the file name (with their counts).
_MTL_OPTIONS = {"-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
                "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-type": 1}


def check_asset_files(path: Path) -> None:
    """Raise a WarptexError naming the file at fault for a .gltf / .glb / .obj whose own bytes, buffers
    or texture images are broken; other formats are left to trimesh."""
    suffix = path.suffix.lower()
    data = _read(path)
    if not data:
        raise WarptexError("is empty (0 bytes), not a mesh file", path)
    if suffix == ".gltf":
        _check_gltf(path, _parse_json(data, path, "glTF"), None)
    elif suffix == ".glb":
        header, binary = _split_glb(data, path)
        _check_gltf(path, header, binary)
    elif suffix == ".obj":
        _check_obj(path, data)


def _read(path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise WarptexError(f"cannot read: {exc.strerror or exc}", path) from None


def _parse_json(data: bytes, path, what: str):
    try:
        meta = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise WarptexError(f"not a {what} file: not UTF-8 JSON ({exc.reason} at byte {exc.start})", path) from None
    except RecursionError:
        raise WarptexError(f"not a {what} file: its JSON is nested too deeply", path) from None
    except ValueError as exc:
        raise WarptexError(f"not a {what} file: not valid JSON ({exc})", path) from None
    if not isinstance(meta, dict):
        raise WarptexError(f"not a {what} file: its JSON is not an object", path)
    return meta


def _split_glb(data: bytes, path) -> tuple[dict, bytes | None]:
    """(JSON chunk, BIN chunk or None) of a GLB; a bad header or chunk is an error naming the file."""
    if len(data) < 20 or data[:4] != _GLB_MAGIC:
        raise WarptexError("not a GLB file (no binary glTF header)", path)
    version, length = struct.unpack("<II", data[4:12])
    if version != 2:
        raise WarptexError(f"GLB version {version}; only glTF 2.0 is supported", path)
    if length > len(data):
        raise WarptexError(f"truncated: the GLB header says {length} bytes, the file has {len(data)}", path)
    chunk_length, chunk_type = struct.unpack("<I4s", data[12:20])
    if chunk_type != b"JSON" or 20 + chunk_length > length:
        raise WarptexError("corrupt GLB: the first chunk is not a complete JSON chunk", path)
    header = _parse_json(data[20:20 + chunk_length], path, "GLB")
    pos = 20 + ((chunk_length + 3) & ~3)
    binary = None
    if pos + 8 <= length:
        bin_length, bin_type = struct.unpack("<I4s", data[pos:pos + 8])
        if bin_type == b"BIN\x00":
            if pos + 8 + bin_length > length:
                raise WarptexError("truncated: the GLB's binary chunk runs past the end of the file", path)
            binary = data[pos + 8:pos + 8 + bin_length]
    return header, binary


def _data_uri(uri: str, where: str, path) -> bytes:
    try:
        head, payload = uri.split(",", 1)
    except ValueError:
        raise WarptexError(f"{where}: malformed data: URI (no ',')", path) from None
    if not head.endswith(";base64"):
        raise WarptexError(f"{where}: data: URI is not base64", path)
    try:
        return base64.b64decode(payload, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise WarptexError(f"{where}: data: URI is not valid base64 ({exc})", path) from None


def _list(meta: dict, key: str, path) -> list:
    value = meta.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise WarptexError(f"corrupt glTF: '{key}' is not a list of objects", path)
    return value


def _count(value) -> bool:
    """A byte count, offset or element count as glTF allows: a non-negative integer (not a bool),
    below 2^40 so that offset arithmetic stays exact."""
    return isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 1 << 40


def _index(obj: dict, key: str, size: int, where: str, path) -> int | None:
    value = obj.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < size:
        raise WarptexError(f"corrupt glTF: {where} '{key}' is {value!r}, not an index below {size}", path)
    return value


def _check_gltf(path: Path, meta: dict, binary: bytes | None) -> None:
    from .imageio import verify_image

    buffers, buffer_files = [], []
    for i, buf in enumerate(_list(meta, "buffers", path)):
        uri = buf.get("uri")
        declared = buf.get("byteLength")
        if isinstance(uri, str) and uri.startswith("data:"):
            data, owner = _data_uri(uri, f"buffer {i}", path), path
        elif isinstance(uri, str):
            owner = path.parent / unquote(uri)
            if not owner.is_file():
                raise WarptexError(f"references buffer file {uri!r}, which does not exist", path)
            data = _read(owner)
        elif i == 0 and binary is not None:
            data, owner = binary, path
        else:
            raise WarptexError(f"buffer {i} has no uri and the file has no binary chunk", path)
        if _count(declared) and len(data) < declared:
            raise WarptexError(f"is {len(data)} bytes but {path.name} declares buffer {i} as {declared} bytes "
                               "(truncated or the wrong file)", owner)
        buffers.append(data)
        buffer_files.append(owner)

    views = _list(meta, "bufferViews", path)
    for i, view in enumerate(views):
        b = _index(view, "buffer", len(buffers), f"bufferView {i}", path)
        if b is None:
            raise WarptexError(f"corrupt glTF: bufferView {i} names no buffer", path)
        start, length = view.get("byteOffset", 0), view.get("byteLength")
        if not (_count(start) and _count(length)):
            raise WarptexError(f"corrupt glTF: bufferView {i} has no valid byteOffset / byteLength", path)
        if start + length > len(buffers[b]):
            raise WarptexError(f"is {len(buffers[b])} bytes, too short for bufferView {i} "
                               f"(bytes {start}..{start + length})", buffer_files[b])

    def view_bytes(i: int) -> tuple[bytes, Path]:
        view = views[i]
        b = view["buffer"]
        start = view.get("byteOffset", 0)
        return buffers[b][start:start + view["byteLength"]], buffer_files[b]

    accessors = _list(meta, "accessors", path)
    decoded: dict[int, np.ndarray] = {}

    def accessor(i: int, where: str) -> np.ndarray | None:
        """The accessor's elements [count, size] (None when it has no bufferView), bounds-checked."""
        if i in decoded:
            return decoded[i]
        acc = accessors[i]
        v = _index(acc, "bufferView", len(views), f"accessor {i}", path)
        kind, shape = acc.get("componentType"), acc.get("type")
        dtype = _COMPONENTS.get(kind) if isinstance(kind, int) else None
        size = _TYPE_SIZES.get(shape) if isinstance(shape, str) else None
        count = acc.get("count")
        if dtype is None or size is None or not _count(count):
            raise WarptexError(f"corrupt glTF: accessor {i} has an unknown componentType, type or count", path)
        if v is None:
            return None
        data, owner = view_bytes(v)
        item = np.dtype(dtype).itemsize * size
        stride = views[v].get("byteStride") or item
        offset = acc.get("byteOffset", 0)
        if not _count(offset) or not _count(stride) or stride < item:
            raise WarptexError(f"corrupt glTF: accessor {i} has a bad byteOffset or byteStride", path)
        if count and offset + (count - 1) * stride + item > len(data):
            raise WarptexError(f"too short for accessor {i} ({where}: {count} elements in bufferView {v})", owner)
        raw = np.frombuffer(data, np.uint8, count=len(data))
        rows = raw[offset + np.arange(count, dtype=np.int64)[:, None] * stride + np.arange(item)]
        values = np.ascontiguousarray(rows).view(dtype).reshape(count, size)
        if values.dtype.kind == "f" and not np.isfinite(values).all():
            raise WarptexError(f"accessor {i} ({where}) holds NaN or infinite values: corrupt data", owner)
        decoded[i] = values
        return values

    for m, mesh in enumerate(_list(meta, "meshes", path)):
        name = mesh.get("name", m)
        primitives = mesh.get("primitives", [])
        if not isinstance(primitives, list):
            raise WarptexError(f"corrupt glTF: mesh {name!r} has no primitives list", path)
        for prim in primitives:
            attributes = prim.get("attributes", {}) if isinstance(prim, dict) else None
            if not isinstance(attributes, dict):
                raise WarptexError(f"corrupt glTF: a primitive of mesh {name!r} has no attributes", path)
            if isinstance(prim.get("extensions"), dict) and prim["extensions"]:
                continue  # compressed (Draco, meshopt): the data is not plain accessors
            vertices = None
            for key in ("POSITION", "TEXCOORD_0", "NORMAL"):
                a = _index(attributes, key, len(accessors), f"mesh {name!r}", path)
                if a is not None and "sparse" not in accessors[a]:
                    values = accessor(a, f"{key} of mesh {name!r}")
                    if key == "POSITION" and values is not None:
                        vertices = len(values)
            a = _index(prim, "indices", len(accessors), f"mesh {name!r}", path)
            if a is not None and vertices is not None and "sparse" not in accessors[a]:
                indices = accessor(a, f"indices of mesh {name!r}")
                if indices is not None and len(indices) and int(indices.max()) >= vertices:
                    raise WarptexError(f"accessor {a} (indices of mesh {name!r}) points past the {vertices} "
                                       f"vertices (index {int(indices.max())}): corrupt data", view_bytes(
                                           accessors[a]["bufferView"])[1])

    for i, img in enumerate(_list(meta, "images", path)):
        uri = img.get("uri")
        label = f"image {i}" + (f" ({img['name']!r})" if isinstance(img.get("name"), str) else "")
        if isinstance(uri, str) and uri.startswith("data:"):
            verify_image(_data_uri(uri, label, path), f"{path}: {label} (data: URI)", "texture")
        elif isinstance(uri, str):
            file = path.parent / unquote(uri)
            if not file.is_file():
                raise WarptexError(f"references texture image {uri!r}, which does not exist", path)
            verify_image(_read(file), file, "texture")
        else:
            v = _index(img, "bufferView", len(views), label, path)
            if v is None:
                raise WarptexError(f"{label} has neither a uri nor a bufferView", path)
            verify_image(view_bytes(v)[0], f"{path}: {label} (embedded)", "texture")


def _check_obj(path: Path, data: bytes) -> None:
    """An OBJ must be UTF-8 text; every mtllib it names must exist, and every texture its MTLs name
    must exist and decode."""
    from .imageio import verify_image

    if b"\x00" in data:
        raise WarptexError(f"not a text OBJ file (a NUL byte at offset {data.index(bytes(1))})", path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise WarptexError(f"not a text OBJ file: not UTF-8 ({exc.reason} at byte {exc.start})", path) from None
    for line in text.splitlines():
        if not line.startswith("mtllib"):
            continue
        lib = line[len("mtllib"):].strip()
        if not lib:
            continue
        mtl = path.parent / lib
        if not mtl.is_file():
            raise WarptexError(f"material library {lib!r} named in {path.name} not found", mtl)
        mtl_text = _read(mtl).decode("utf-8", errors="replace")
        for number, statement in enumerate(mtl_text.splitlines(), 1):
            name = texture_file_name(statement)
            if name is None:
                continue
            file = _find_texture(path.parent, mtl.parent, name)
            if file is None:
                raise WarptexError(f"texture {name!r} named on line {number} of {mtl.name} not found", mtl)
            verify_image(_read(file), file, "texture")


def texture_file_name(statement: str) -> str | None:
    """The file a `map_Kd [options] file name.png` MTL statement names (spaces allowed), else None."""
    tokens = list(re.finditer(r"\S+", statement))
    if not tokens:
        return None
    keyword = tokens[0].group().lower()
    if not (keyword.startswith("map_") or keyword in ("bump", "disp", "decal", "refl")):
        return None
    k = 1
    while k < len(tokens) and tokens[k].group().lower() in _MTL_OPTIONS:
        k += 1 + _MTL_OPTIONS[tokens[k].group().lower()]
    if k >= len(tokens):
        return None
    # the name is the rest of the statement as written (inner spaces kept)
    return statement[tokens[k].start():].rstrip().replace("\\", "/")


def _find_texture(obj_folder: Path, mtl_folder: Path, name: str) -> Path | None:
    for folder in (mtl_folder, obj_folder):
        for candidate in (folder / name, folder / Path(name).name):
            if candidate.is_file():
                return candidate
    return None
