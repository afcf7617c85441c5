"""numpy references (float64) of kernels/sampling.py, kernels/shading.py, kernels/shaders/,
kernels/environment.py and kernels/post.py. Vectorized over N shading points; lights are [L,3]
arrays; `env` is None or `warptex.lights.Environment.tables()`."""
from __future__ import annotations

import numpy as np

from warptex.textures import MapLayout, MipLayout, mip_layout

MIN_ROUGHNESS = 0.045
DIELECTRIC_F0 = 0.04
TOON_BANDS, RIM_START, RIM_END, RIM_STRENGTH = 3.0, 0.6, 0.75, 0.5


# --- mips and sampling -------------------------------------------------------------------------

def build_mips(flat: np.ndarray, layout: MapLayout, dtype=np.float64) -> tuple[np.ndarray, MipLayout]:
    """Full mip chain [mip.size] of the flat map [layout.size] (2x2 box, child index clamped), in
    `dtype` (float32: the engine's chain bit for bit, the same sums in the same order)."""
    mip = mip_layout(layout)
    c = layout.channels
    chain = np.zeros(mip.size, dtype)
    chain[: layout.size] = flat
    for m in range(len(layout.offsets)):
        for lv in range(1, mip.levels[m]):
            pw, ph = mip.level_width[m, lv - 1], mip.level_height[m, lv - 1]
            w, h = mip.level_width[m, lv], mip.level_height[m, lv]
            po = mip.level_offset[m, lv - 1]
            parent = chain[po : po + pw * ph * c].reshape(ph, pw, c)
            x0 = 2 * np.arange(w)
            y0 = 2 * np.arange(h)
            x1 = np.minimum(x0 + 1, pw - 1)
            y1 = np.minimum(y0 + 1, ph - 1)
            child = dtype(0.25) * (parent[y0][:, x0] + parent[y0][:, x1] + parent[y1][:, x0] + parent[y1][:, x1])
            o = mip.level_offset[m, lv]
            chain[o : o + w * h * c] = child.reshape(-1)
    return chain, mip


def sample_bilinear(chain, mip: MipLayout, material, level, uv) -> np.ndarray:
    """[N,3] bilinear samples (1-channel maps replicated); 1.0 where material < 0 or has no map.
    material, level: [N] int; uv: [N,2]."""
    material = np.asarray(material)
    level = np.broadcast_to(np.asarray(level), material.shape)
    uv = np.asarray(uv, np.float64)
    out = np.ones((len(material), 3))
    c = mip.channels
    for i, (m, lv) in enumerate(zip(material, level)):
        if m < 0 or mip.levels[m] == 0:
            continue
        lv = int(np.clip(lv, 0, mip.levels[m] - 1))
        w, h, o = mip.level_width[m, lv], mip.level_height[m, lv], mip.level_offset[m, lv]
        img = chain[o : o + w * h * c].reshape(h, w, c)
        sx = (uv[i, 0] - np.floor(uv[i, 0])) * w - 0.5
        sy = (uv[i, 1] - np.floor(uv[i, 1])) * h - 0.5
        fx, fy = np.floor(sx), np.floor(sy)
        tx, ty = sx - fx, sy - fy
        x0, y0 = int(fx) % w, int(fy) % h
        x1, y1 = (x0 + 1) % w, (y0 + 1) % h
        top = img[y0, x0] * (1 - tx) + img[y0, x1] * tx
        bottom = img[y1, x0] * (1 - tx) + img[y1, x1] * tx
        out[i] = np.broadcast_to(top * (1 - ty) + bottom * ty, 3)
    return out


def mip_lambda(mip: MipLayout, material, uv_dx, uv_dy) -> np.ndarray:
    """[N] level of detail log2(longer footprint axis in level-0 texels), clamped to [0, levels-1]."""
    material = np.asarray(material)
    out = np.zeros(len(material))
    for i, m in enumerate(material):
        if m < 0 or mip.levels[m] == 0:
            continue
        size = np.array([mip.level_width[m, 0], mip.level_height[m, 0]], np.float64)
        rho2 = max(np.sum((uv_dx[i] * size) ** 2), np.sum((uv_dy[i] * size) ** 2))
        out[i] = np.clip(0.5 * np.log2(max(rho2, 1e-30)), 0.0, mip.levels[m] - 1)
    return out


def sample_trilinear(chain, mip: MipLayout, material, uv, uv_dx, uv_dy) -> np.ndarray:
    """[N,3] trilinear samples (see sample_bilinear)."""
    lam = mip_lambda(mip, material, np.asarray(uv_dx, np.float64), np.asarray(uv_dy, np.float64))
    l0 = np.floor(lam).astype(int)
    t = (lam - l0)[:, None]
    c0 = sample_bilinear(chain, mip, material, l0, uv)
    c1 = sample_bilinear(chain, mip, material, l0 + 1, uv)
    return np.where(t > 0, c0 + (c1 - c0) * t, c0)


# --- image-based lighting (kernels/environment.py) -------------------------------------------

SH_CONSTANTS = (0.282095, 0.488603, 1.092548, 0.315392, 0.546274)


def sh9_irradiance(env, n):
    """[N,3] irradiance / pi at unit normals n [N,3]."""
    x, y, z = n[:, 0], n[:, 1], n[:, 2]
    a, b, c, d, e = SH_CONSTANTS
    basis = np.stack([np.full_like(x, a), b * y, b * z, b * x, c * x * y, c * y * z, d * (3 * z * z - 1),
                      c * x * z, e * (x * x - y * y)], 1)
    return np.maximum(basis @ np.asarray(env["sh"], np.float64), 0.0)


def equirect_uv(d):
    return np.stack([0.5 + np.arctan2(d[:, 0], -d[:, 2]) / (2 * np.pi), np.arccos(np.clip(d[:, 1], -1, 1)) / np.pi], 1)


def sample_equirect(img, uv):
    """[N,3] bilinear samples of img [h,w,3]: u wraps, v clamps."""
    h, w = img.shape[:2]
    sx = (uv[:, 0] - np.floor(uv[:, 0])) * w - 0.5
    sy = np.clip(uv[:, 1] * h - 0.5, 0.0, h - 1)
    fx, fy = np.floor(sx), np.floor(sy)
    tx, ty = (sx - fx)[:, None], (sy - fy)[:, None]
    x0 = fx.astype(int) % w
    x1 = (x0 + 1) % w
    y0 = fy.astype(int)
    y1 = np.minimum(y0 + 1, h - 1)
    top = img[y0, x0] * (1 - tx) + img[y0, x1] * tx
    bottom = img[y1, x0] * (1 - tx) + img[y1, x1] * tx
    return top * (1 - ty) + bottom * ty


def prefiltered_radiance(env, d, perceptual_roughness):
    levels = env["levels"]
    lod = np.clip(perceptual_roughness, 0.0, 1.0) * (len(levels) - 1)
    l0 = np.floor(lod).astype(int)
    t = (lod - l0)[:, None]
    uv = equirect_uv(d)
    out = np.zeros((len(d), 3))
    for lv in range(len(levels)):
        here = l0 == lv
        if here.any():
            c0 = sample_equirect(np.asarray(levels[lv], np.float64), uv[here])
            c1 = sample_equirect(np.asarray(levels[min(lv + 1, len(levels) - 1)], np.float64), uv[here])
            out[here] = np.where(t[here] > 0, c0 + (c1 - c0) * t[here], c0)
    return out


def split_sum_brdf(env, nv, perceptual_roughness):
    """[N,2] (A, B) bilinear in the table (rows roughness, columns n.v)."""
    table = np.asarray(env["brdf"], np.float64)
    s = table.shape[0]
    fx = np.clip(nv, 0, 1) * (s - 1)
    fy = np.clip(perceptual_roughness, 0, 1) * (s - 1)
    x0 = np.minimum(fx.astype(int), s - 2)
    y0 = np.minimum(fy.astype(int), s - 2)
    tx, ty = (fx - x0)[:, None], (fy - y0)[:, None]
    top = table[y0, x0] * (1 - tx) + table[y0, x0 + 1] * tx
    bottom = table[y0 + 1, x0] * (1 - tx) + table[y0 + 1, x0 + 1] * tx
    return top * (1 - ty) + bottom * ty


def environment_lighting(env, n, v, diffuse, f0, perceptual_roughness):
    if env is None:
        return np.zeros_like(diffuse)
    nv_raw = _dot(n, v)
    nv = np.maximum(nv_raw, 1e-4)
    r = n * (2 * nv_raw)[:, None] - v
    r = r / np.linalg.norm(r, axis=1, keepdims=True)
    ab = split_sum_brdf(env, nv, perceptual_roughness)
    spec = prefiltered_radiance(env, r, perceptual_roughness)
    return diffuse * sh9_irradiance(env, n) + spec * (f0 * ab[:, :1] + ab[:, 1:])


def perturb_normal(n, tangent, texel):
    """[N,3] normal-mapped normals (kernels.shading.perturb_normal); tangent [N,4], texel [N,3]."""
    t = tangent[:, :3]
    b = np.cross(n, t) * tangent[:, 3:]
    m = t * (2 * texel[:, :1] - 1) + b * (2 * texel[:, 1:2] - 1) + n * (2 * texel[:, 2:] - 1)
    length = np.linalg.norm(m, axis=1, keepdims=True)
    keep = (tangent[:, 3:] == 0) | (length <= 1e-8)
    return np.where(keep, n, m / np.where(length > 1e-8, length, 1.0))


def apply_normal_map(material, tangent, uv, uv_dx, uv_dy, normal_map, normal):
    """[P,3] reference of kernels.gbuffer.apply_normal_map; normal_map: (chain, MipLayout)."""
    material = np.asarray(material)
    out = np.asarray(normal, np.float64).copy()
    chain, mip = normal_map
    has = np.nonzero((material >= 0) & (mip.levels[np.maximum(material, 0)] > 0))[0]
    if len(has):
        texel = sample_trilinear(chain, mip, material[has], uv[has], uv_dx[has], uv_dy[has])
        out[has] = perturb_normal(out[has], np.asarray(tangent, np.float64)[has], texel)
    return out


# --- shaders: n, v [N,3] unit; mat: dict of base_color [N,3], metallic, roughness [N],
# emissive [N,3], occlusion [N]; dirs, colors [L,3]; ambient [3] ------------------------------

def _dot(a, b):
    return np.sum(a * b, axis=-1)


def unlit(n, v, dirs, colors, ambient, mat, env=None):
    return mat["base_color"] + mat["emissive"]


def _indirect_irradiance(n, ambient, env, occlusion):
    irr = np.broadcast_to(np.asarray(ambient, np.float64), n.shape).copy()
    if env is not None:
        irr += sh9_irradiance(env, n)
    return irr * occlusion[:, None]


def lambert(n, v, dirs, colors, ambient, mat, env=None):
    irr = _indirect_irradiance(n, ambient, env, mat["occlusion"])
    for d, c in zip(dirs, colors):
        irr += np.maximum(n @ d, 0.0)[:, None] * c
    return mat["base_color"] * irr + mat["emissive"]


def toon(n, v, dirs, colors, ambient, mat, env=None):
    irr = _indirect_irradiance(n, ambient, env, mat["occlusion"])
    for d, c in zip(dirs, colors):
        irr += (np.ceil(np.maximum(n @ d, 0.0) * TOON_BANDS) / TOON_BANDS)[:, None] * c
    x = np.clip((1.0 - np.maximum(_dot(n, v), 0.0) - RIM_START) / (RIM_END - RIM_START), 0.0, 1.0)
    rim = RIM_STRENGTH * x * x * (3.0 - 2.0 * x)
    return mat["base_color"] * (irr + rim[:, None]) + mat["emissive"]


def pbr_lighting(n, v, dirs, colors, ambient, diffuse, f0, perceptual_roughness, reflectivity, occlusion, env=None):
    nv = np.maximum(_dot(n, v), 1e-4)
    pr = np.clip(perceptual_roughness, MIN_ROUGHNESS, 1.0)
    a2 = (pr * pr) ** 2
    out = np.zeros_like(diffuse)
    for d, c in zip(dirs, colors):
        nl = n @ d
        h = d + v
        h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-30)
        nh = np.maximum(_dot(n, h), 0.0)
        lh = np.maximum(h @ d, 0.0)
        dd = nh * nh * (a2 - 1.0) + 1.0
        ndf = a2 / (np.pi * dd * dd)
        nlc = np.maximum(nl, 1e-30)
        vis = 0.5 / (nlc * np.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nlc * nlc * (1 - a2) + a2))
        fres = f0 + (1.0 - f0) * ((1.0 - lh) ** 5)[:, None]
        term = c * (diffuse + fres * (np.pi * ndf * vis)[:, None]) * nl[:, None]
        out += np.where((nl > 0)[:, None], term, 0.0)
    grazing = np.clip(1.0 - pr + reflectivity, 0.0, 1.0)
    amb_spec = (f0 + (grazing[:, None] - f0) * ((1.0 - nv) ** 5)[:, None]) / (a2 + 1.0)[:, None]
    indirect = ambient * (diffuse + amb_spec) + environment_lighting(env, n, v, diffuse, f0, perceptual_roughness)
    return out + indirect * occlusion[:, None]


def standard(n, v, dirs, colors, ambient, mat, env=None):
    m = np.clip(mat["metallic"], 0.0, 1.0)[:, None]
    base = mat["base_color"]
    f0 = DIELECTRIC_F0 + (base - DIELECTRIC_F0) * m
    refl = DIELECTRIC_F0 + (1 - DIELECTRIC_F0) * m[:, 0]
    return pbr_lighting(n, v, dirs, colors, ambient, base * (1 - m), f0, mat["roughness"], refl,
                        mat["occlusion"], env) + mat["emissive"]


def specular(n, v, dirs, colors, ambient, mat, env=None):
    s = np.clip(mat["metallic"], 0.0, 1.0)
    f0 = np.repeat(s[:, None], 3, axis=1)
    return pbr_lighting(n, v, dirs, colors, ambient, mat["base_color"] * (1 - s[:, None]), f0,
                        mat["roughness"], s, mat["occlusion"], env) + mat["emissive"]


SHADERS = {"unlit": unlit, "lambert": lambert, "standard": standard, "specular": specular, "toon": toon}


# --- post-processing ---------------------------------------------------------------------------

def aces_filmic(c):
    x = np.maximum(c, 0.0)
    return np.clip((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


def srgb_encode(c):
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(np.maximum(c, 0.0031308), 1 / 2.4) - 0.055)


def srgb_decode(c):
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, np.power((np.maximum(c, 0.04045) + 0.055) / 1.055, 2.4))


def post_process(rgb, exposure, tonemap):
    rgb = rgb * 2.0 ** exposure
    return aces_filmic(rgb) if tonemap == 1 else rgb


def downsample_box(img, k):
    """[V, k*H, k*W, 4] -> [V, H, W, 4] mean of each k x k block (premultiplied rgb, mean alpha)."""
    v, kh, kw, c = img.shape
    return img.reshape(v, kh // k, k, kw // k, k, c).mean(axis=(2, 4))


# --- the whole shade kernel --------------------------------------------------------------------

def shade(material, position, normal, uv, uv_dx, uv_dy, camera_centers, height, width, maps,
          base_color_factor, metallic_factor, roughness_factor, emissive_factor, lights, exposure,
          tonemap, shader):
    """[P,4] reference of make_shade_kernel(shader): per-pixel arrays [P,...] as numpy;
    maps: dict name -> (chain, MipLayout) for base_color, roughness, metallic and optionally
    occlusion, emissive; lights: a warptex.lights.LightRig; shader: a function of SHADERS'
    signature (custom ones may omit `env`). `normal` is the G-buffer's, already normal-mapped."""
    material = np.asarray(material)
    out = np.zeros((len(material), 4))
    fg = np.nonzero(material >= 0)[0]
    if len(fg) == 0:
        return out
    m = material[fg]
    n = normal[fg].astype(np.float64)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    pos = position[fg].astype(np.float64)
    cam = camera_centers[fg // (height * width)].astype(np.float64)
    v = cam - pos
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    args = (m, uv[fg], uv_dx[fg], uv_dy[fg])

    def tri(name):
        if name not in maps:
            return np.ones((len(fg), 3))
        chain, mip = maps[name]
        return sample_trilinear(chain, mip, *args)

    mat = {
        "base_color": tri("base_color") * base_color_factor[m, :3],
        "alpha": base_color_factor[m, 3],
        "roughness": tri("roughness")[:, 0] * roughness_factor[m],
        "metallic": tri("metallic")[:, 0] * metallic_factor[m],
        "emissive": tri("emissive") * emissive_factor[m].astype(np.float64),
        "occlusion": tri("occlusion")[:, 0],
    }
    extra = {} if lights.environment is None else {"env": lights.environment.tables()}
    rgb = shader(n, v, lights.directions.astype(np.float64), lights.colors.astype(np.float64),
                 lights.ambient.astype(np.float64), mat, **extra)
    out[fg, :3] = post_process(rgb, exposure, tonemap)
    out[fg, 3] = 1.0
    return out
