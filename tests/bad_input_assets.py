"""Small valid assets for the bad-input and fuzz suites, written from scratch (no /work/shared):
a textured box as glTF (external .bin and PNG, data: URIs, or embedded as GLB) and as OBJ+MTL+PNG,
and hand-made image bytes (a truncated PNG, a decompression bomb's header)."""
import base64
import io
import json
import struct
import zlib

import numpy as np
from PIL import Image

# A unit box: 8 corners, 12 triangles wound outwards (counter-clockwise seen from outside).
BOX_POSITIONS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], np.float32)
BOX_TRIANGLES = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                          [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.uint16)
BOX_UVS = np.stack([0.1 + 0.8 * (BOX_POSITIONS[:, 0] + 0.5), 0.1 + 0.4 * (BOX_POSITIONS[:, 1] + 0.5)
                    + 0.4 * (BOX_POSITIONS[:, 2] + 0.5)], axis=1).astype(np.float32)


def texture_png(size: int = 16, seed: int = 0) -> bytes:
    rng = np.random.default_rng(seed)
    buf = io.BytesIO()
    Image.fromarray(rng.integers(0, 256, (size, size, 3), dtype=np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def png_with_header(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height over a few bytes of data: a decompression bomb's
    shape (what must be refused is the size, read before any pixel is decoded)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * 64))
            + chunk(b"IEND", b""))


def truncated(data: bytes) -> bytes:
    return data[: len(data) // 2]


def _box_buffer() -> tuple[bytes, list, list]:
    """(buffer bytes, bufferViews, accessors) of the box: positions, uvs, indices."""
    parts = [BOX_POSITIONS.tobytes(), BOX_UVS.tobytes(), BOX_TRIANGLES.reshape(-1).tobytes()]
    views, offset = [], 0
    for data in parts:
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data)})
        offset += (len(data) + 3) & ~3
    blob = b"".join(d + b"\x00" * (((len(d) + 3) & ~3) - len(d)) for d in parts)
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
         "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]},
        {"bufferView": 1, "componentType": 5126, "count": 8, "type": "VEC2"},
        {"bufferView": 2, "componentType": 5123, "count": 36, "type": "SCALAR"},
    ]
    return blob, views, accessors


def gltf_json(images: list, buffers: list, views: list, accessors: list) -> dict:
    return {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"name": "box", "primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                                    "indices": 2, "material": 0}]}],
        "materials": [{"name": "painted", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                                   "metallicFactor": 0.0}}],
        "textures": [{"source": 0}], "images": images,
        "buffers": buffers, "bufferViews": views, "accessors": accessors,
    }


def write_gltf(folder, image: bytes | None = None, image_mode: str = "file", name: str = "box"):
    """box.gltf + box.bin (+ texture.png unless image_mode is 'data'); returns the .gltf path."""
    image = texture_png() if image is None else image
    blob, views, accessors = _box_buffer()
    (folder / f"{name}.bin").write_bytes(blob)
    if image_mode == "data":
        images = [{"uri": "data:image/png;base64," + base64.b64encode(image).decode()}]
    else:
        (folder / "texture.png").write_bytes(image)
        images = [{"uri": "texture.png"}]
    meta = gltf_json(images, [{"uri": f"{name}.bin", "byteLength": len(blob)}], views, accessors)
    path = folder / f"{name}.gltf"
    path.write_text(json.dumps(meta))
    return path


def glb_bytes(image: bytes | None = None) -> bytes:
    """The box as a GLB with its texture embedded in a bufferView."""
    image = texture_png() if image is None else image
    blob, views, accessors = _box_buffer()
    views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(image)})
    blob += image + b"\x00" * (((len(image) + 3) & ~3) - len(image))
    meta = gltf_json([{"bufferView": 3, "mimeType": "image/png"}], [{"byteLength": len(blob)}], views, accessors)
    text = json.dumps(meta).encode()
    text += b" " * (((len(text) + 3) & ~3) - len(text))
    body = struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(blob), b"BIN\x00") + blob
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


def write_glb(folder, image: bytes | None = None, name: str = "box.glb"):
    path = folder / name
    path.write_bytes(glb_bytes(image))
    return path


def obj_text(scale: float = 1.0, mtllib: str = "box.mtl") -> str:
    lines = [f"mtllib {mtllib}"]
    lines += [f"v {x * scale:.9g} {y * scale:.9g} {z * scale:.9g}" for x, y, z in BOX_POSITIONS]
    lines += [f"vt {u:.6f} {1 - v:.6f}" for u, v in BOX_UVS]  # OBJ texture coordinates are v-up
    lines.append("usemtl painted")
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}" for i in tri) for tri in BOX_TRIANGLES]
    return "\n".join(lines) + "\n"


def write_obj(folder, image: bytes | None = None, texture_name: str = "texture.png", scale: float = 1.0):
    """box.obj + box.mtl + the texture; returns the .obj path."""
    (folder / "box.obj").write_text(obj_text(scale))
    (folder / "box.mtl").write_text(f"newmtl painted\nKd 1 1 1\nmap_Kd {texture_name}\n")
    (folder / texture_name).write_bytes(texture_png() if image is None else image)
    return folder / "box.obj"
