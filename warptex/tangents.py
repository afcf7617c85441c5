"""Per-corner tangent frames for tangent-space normal maps, computed from the UVs the way
MikkTSpace does (the convention glTF and Blender bake normal maps in), and the glTF TANGENT
attribute carried through trimesh, which does not read or write it itself.

There is no maintained MikkTSpace binding on PyPI (pymikktspace: one 2021 sdist that does not
build here), so this is a vectorized numpy port of its essentials: per-triangle tangent and
bitangent from the UV gradient with v up, projected into each corner's normal plane, summed with
corner-angle weights over corners that share position, normal, uv and handedness, normalized;
w = +1 where cross(N, T) points along the UV bitangent (glTF: B = cross(N, T) * w).

Measured against the reference mikktspace.c (genTangSpaceDefault): within 0.03 degrees and the
same signs on every corner of a UV sphere, the bundled rounded box and Suzanne; on Spot 10 of
17568 corners differ by 10-90 degrees, all at vertices where mirrored and unmirrored UV fans
meet, which MikkTSpace splits by edge connectivity and this port merges by value
(tests/test_ibl.py holds it to a stored MikkTSpace result).
"""
from __future__ import annotations

import json
import struct

import numpy as np


def _unit_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(a, axis=-1, keepdims=True)
    return a / np.where(length > 1e-20, length, 1.0), length[..., 0]


def _any_orthogonal(n: np.ndarray) -> np.ndarray:
    """A unit vector orthogonal to each unit n [..., 3] (for triangles without a UV gradient)."""
    helper = np.where(np.abs(n[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    return _unit_rows(np.cross(n, helper))[0]


def compute_tangents(positions, triangles, uvs, normals, mask=None) -> np.ndarray:
    """[T, 3, 4] float32 per-corner tangents (xyz unit, orthogonal to the corner normal; w = +-1).

    positions [N, 3], triangles [T, 3], uvs [T, 3, 2] glTF convention (v down), normals [T, 3, 3]
    unit corner normals; mask [T] bool: triangles to compute (the others get all zeros, w = 0,
    which the shading kernel reads as "no tangent frame").
    """
    positions = np.asarray(positions, np.float64)
    triangles = np.asarray(triangles, np.int64)
    uvs = np.asarray(uvs, np.float64)
    normals = np.asarray(normals, np.float64)
    count = len(triangles)
    out = np.zeros((count, 3, 4), np.float32)
    mask = np.ones(count, bool) if mask is None else np.asarray(mask, bool)
    idx = np.nonzero(mask)[0]
    if len(idx) == 0:
        return out
    p = positions[triangles[idx]]  # [t, 3, 3]
    st = uvs[idx].copy()
    st[..., 1] = -st[..., 1]  # MikkTSpace's t runs up the image (OpenGL v); glTF's v runs down
    n = normals[idx]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = st[:, 1] - st[:, 0], st[:, 2] - st[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    good = np.abs(det) > 1e-20
    safe = np.where(good, det, 1.0)[:, None]
    face_t = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) / safe
    face_b = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) / safe

    corner_t = np.empty((len(idx), 3, 3))
    weight = np.empty((len(idx), 3))
    sign = np.empty((len(idx), 3))
    for k in range(3):
        nk = n[:, k]
        # the corner's angle between its edges projected into the normal's plane, as MikkTSpace weighs
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        a = _unit_rows(a - nk * np.sum(nk * a, axis=1, keepdims=True))[0]
        b = _unit_rows(b - nk * np.sum(nk * b, axis=1, keepdims=True))[0]
        weight[:, k] = np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0))
        t = face_t - nk * np.sum(nk * face_t, axis=1, keepdims=True)
        t, length = _unit_rows(t)
        fallback = ~good | (length < 1e-12)
        t = np.where(fallback[:, None], _any_orthogonal(nk), t)
        corner_t[:, k] = t
        handed = np.sum(np.cross(nk, t) * face_b, axis=1)
        sign[:, k] = np.where(handed < 0.0, -1.0, 1.0)

    # sum over corners that are one vertex for MikkTSpace: same position, normal, uv, handedness
    keys = np.concatenate([
        np.round(p.reshape(-1, 3), 6), np.round(n.reshape(-1, 3), 5), np.round(uvs[idx].reshape(-1, 2), 6),
        sign.reshape(-1, 1)], axis=1)
    _, group = np.unique(keys, axis=0, return_inverse=True)
    group = group.reshape(-1)
    sums = np.zeros((group.max() + 1, 3))
    np.add.at(sums, group, corner_t.reshape(-1, 3) * weight.reshape(-1, 1))
    t = sums[group]
    nn = n.reshape(-1, 3)
    t = t - nn * np.sum(nn * t, axis=1, keepdims=True)
    t, length = _unit_rows(t)
    t = np.where((length < 1e-12)[:, None], corner_t.reshape(-1, 3), t)
    out[idx, :, :3] = t.reshape(-1, 3, 3)
    out[idx, :, 3] = sign
    return out


# --- the glTF TANGENT attribute through trimesh ------------------------------------------------
# trimesh keeps vertex attributes whose names start with "_" and drops TANGENT, so the loader
# hands it a copy of the file with TANGENT renamed to _TANGENT, and the exporter renames it back.

LOADED_NAME = "_TANGENT"
GLB_MAGIC = b"glTF"


def _split_glb(data: bytes) -> tuple[dict, bytes | None]:
    if len(data) < 20 or data[:4] != GLB_MAGIC:
        raise ValueError("not a GLB file")
    json_len, json_type = struct.unpack_from("<II", data, 12)
    if json_type != 0x4E4F534A:
        raise ValueError("GLB does not start with a JSON chunk")
    header = json.loads(data[20 : 20 + json_len].decode("utf-8"))
    rest = 20 + json_len
    binary = None
    if rest + 8 <= len(data):
        bin_len, _ = struct.unpack_from("<II", data, rest)
        binary = data[rest + 8 : rest + 8 + bin_len]
    return header, binary


def _join_glb(header: dict, binary: bytes | None) -> bytes:
    text = json.dumps(header, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if binary is not None:
        binary = binary + b"\0" * (-len(binary) % 4)
        chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
    return GLB_MAGIC + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def _rename(header: dict, old: str, new: str) -> bool:
    """Rename a primitive attribute in a glTF JSON in place; True when one was renamed."""
    found = False
    for mesh in header.get("meshes", []) if isinstance(header, dict) else []:
        for prim in mesh.get("primitives", []) if isinstance(mesh, dict) else []:
            attrs = prim.get("attributes") if isinstance(prim, dict) else None
            if isinstance(attrs, dict) and old in attrs:
                attrs[new] = attrs.pop(old)
                found = True
    return found


def with_loadable_tangents(data: bytes, binary_container: bool) -> bytes | None:
    """The file's bytes with TANGENT renamed for trimesh, or None when no primitive has TANGENT
    (or the file is not parseable: trimesh then reports the real problem)."""
    try:
        if binary_container:
            header, binary = _split_glb(data)
        else:
            header, binary = json.loads(data.decode("utf-8")), None
    except (ValueError, UnicodeDecodeError, struct.error):
        return None
    if not _rename(header, "TANGENT", LOADED_NAME):
        return None
    return _join_glb(header, binary) if binary_container else json.dumps(header).encode("utf-8")


def restore_tangent_name(glb: bytes) -> bytes:
    """An exported GLB with trimesh's _TANGENT attribute renamed back to glTF's TANGENT."""
    header, binary = _split_glb(glb)
    if not _rename(header, LOADED_NAME, "TANGENT"):
        return glb
    return _join_glb(header, binary)
