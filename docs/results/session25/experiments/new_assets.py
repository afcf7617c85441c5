"""Two assets the code was never tuned on (session 25), written as OBJ + MTL + PNG into OUTDIR:
  torus/torus.obj  a torus (radii 1 / 0.4), UVs the two angles, scikit-image's `chelsea` photo (CC0)
  vase/vase.obj    a surface of revolution (a vase profile), UVs angle / height, `coffee` photo (CC0)
Both photographs ship with scikit-image (skimage.data; CC0 per its documentation).
usage: new_assets.py OUTDIR"""
import os, sys
import numpy as np
from skimage import data, transform, io


def grid_mesh(pos_fn, nu, nv):
    """Vertices on a (nu+1) x (nv+1) parameter grid (the seams duplicated so the UVs are continuous)."""
    u, v = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1), indexing="ij")
    pos = pos_fn(u, v).reshape(-1, 3)
    uv = np.stack([u, v], -1).reshape(-1, 2)
    idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return pos, uv, faces


def torus(u, v, R=1.0, r=0.4):
    p, t = 2 * np.pi * u, 2 * np.pi * v
    return np.stack([(R + r * np.cos(t)) * np.cos(p), r * np.sin(t), (R + r * np.cos(t)) * np.sin(p)], -1)


def vase(u, v):
    p = 2 * np.pi * u
    h = v * 2.0 - 1.0
    rad = 0.35 + 0.25 * np.sin(np.pi * (v * 1.3 + 0.1)) + 0.08 * np.cos(6 * np.pi * v)
    return np.stack([rad * np.cos(p), h, rad * np.sin(p)], -1)


def write(folder, name, pos, uv, faces, image):
    os.makedirs(folder, exist_ok=True)
    io.imsave(os.path.join(folder, f"{name}.png"), image, check_contrast=False)
    with open(os.path.join(folder, f"{name}.mtl"), "w") as f:
        f.write(f"newmtl m\nKd 1 1 1\nmap_Kd {name}.png\n")
    with open(os.path.join(folder, f"{name}.obj"), "w") as f:
        f.write(f"mtllib {name}.mtl\nusemtl m\n")
        f.writelines(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in pos)
        f.writelines(f"vt {s:.6f} {t:.6f}\n" for s, t in uv)
        f.writelines(f"f {a+1}/{a+1} {b+1}/{b+1} {c+1}/{c+1}\n" for a, b, c in faces)


def square(img, side=512):
    return (transform.resize(img, (side, side), anti_aliasing=True) * 255).round().astype(np.uint8)


if __name__ == "__main__":
    out = sys.argv[1]
    write(os.path.join(out, "torus"), "torus", *grid_mesh(torus, 96, 48), square(data.chelsea()))
    write(os.path.join(out, "vase"), "vase", *grid_mesh(vase, 96, 64), square(data.coffee()))
