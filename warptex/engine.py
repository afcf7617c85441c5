"""The engine: a Warp tile rasterizer plus black-box shading, behind `render` and `uv_map`.

This is one engine the optimizer can drive; it never sees inside. The G-buffer of a static mesh
and a camera batch is rasterized once and cached, like a real-time engine's visibility pass.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import warp as wp

from .device import resolve_device
from .kernels import elementwise
from .kernels import gbuffer as gbuffer_kernels
from .kernels import post as post_kernels
from .kernels.sampling import sampler_lod
from .kernels.shading import DEFAULT_LAUNCH_BOUNDS, make_shade_kernel, shader_by_name
from .lights import LightRig, default_light_rig
from .rasterizer import TileRasterizer, gbuffer
from .texture_set import TextureSetBuffer
from .textures import FIXED_MAP_NAMES, MAP_NAMES, Textures

TONEMAPS = {"none": 0, "aces": 1}
# The one supersampling default of every warptex command (render, optimize, the report's renders,
# demo, bench): a report's "before" is then exactly what `warptex render` wrote for that texture.
# 1 because the optimizer renders twice per step and 2 x 2 samples cost about 4x the shading.
DEFAULT_SUPERSAMPLE = 1


@dataclass
class UVMap:
    """The screen-to-UV mapping M of Algorithm 1: flat [V*H*W] device arrays at output resolution."""

    material: wp.array  # int32, -1 = background or a part without UVs (never optimized)
    uv: wp.array  # vec2, glTF convention
    uv_dx: wp.array  # vec2, d uv / d pixel x (the texel footprint)
    uv_dy: wp.array  # vec2, d uv / d pixel y
    coverage: wp.array  # float32 in [0, 1] (supersampled alpha)
    views: int
    height: int
    width: int
    # Map name -> float32 [V*H*W]: the level of detail the engine's sampler used for that map at
    # each pixel (0 where the material has no such map). The scatter reads it instead of
    # re-deriving it from uv_dx / uv_dy (kernels/scatter.py, docs/engines.md).
    lod: dict = field(default_factory=dict)


class Renderer:
    """Renders a Scene from a batch of Cameras with an engine-like shader.

    scene:       warptex.Scene
    shader:      "unlit" | "lambert" | "standard" | "specular" | "toon", or a @wp.func with the
                 shader signature (kernels/shading.py)
    lights:      LightRig (default: `default_light_rig()`, a 3-light rig lit by the bundled studio
                 environment; `default_light_rig(environment=...)` for an .exr / .hdr or "none")
    supersample: anti-aliasing factor k (k x k samples per pixel, box-resolved)
    exposure:    EV stops;  tonemap: "none" | "aces"
    ldr:         clamp the frame to [0, 1] like an 8-bit framebuffer (to match LDR targets such
                 as PNGs; off = linear HDR values, highlights may exceed 1)
    device:      Warp device string; None = CUDA when present, else CPU
    """

    def __init__(self, scene, shader="standard", lights: LightRig | None = None, supersample: int = DEFAULT_SUPERSAMPLE,
                 device: str | None = None, exposure: float = 0.0, tonemap: str = "none",
                 cull_backfaces: bool = False, ldr: bool = False):
        from .errors import WarptexError

        if supersample < 1:
            raise WarptexError(f"supersample must be >= 1, got {supersample}")
        if tonemap not in TONEMAPS:
            raise WarptexError(f"unknown tonemap {tonemap!r}; choose {', '.join(TONEMAPS)}")
        self.scene = scene
        self.device = resolve_device(device)
        self.supersample = int(supersample)
        self.exposure = float(exposure)
        self.tonemap = TONEMAPS[tonemap]
        self.cull_backfaces = cull_backfaces
        self.ldr = bool(ldr)
        self.lights = lights if lights is not None else default_light_rig()  # an empty rig is falsy (len 0)
        self._lights = self.lights.to_warp(self.device)
        try:
            func = shader_by_name(shader) if isinstance(shader, str) else shader
        except ValueError as exc:
            raise WarptexError(str(exc)) from None
        self.shader_name = shader if isinstance(shader, str) else getattr(shader, "key", "custom")
        self._shade = make_shade_kernel(func, launch_bounds=DEFAULT_LAUNCH_BOUNDS)
        self.shade_block_dim = DEFAULT_LAUNCH_BOUNDS[0]  # threads per block: at most the launch bound
        self._raster = TileRasterizer(self.device)

        d = self.device
        T = len(scene.triangles)
        self._positions = wp.array(np.asarray(scene.positions, np.float32), dtype=wp.vec3, device=d)
        self._triangles = wp.array(np.asarray(scene.triangles, np.int32), dtype=wp.vec3i, device=d)
        self._uvs = wp.array(np.asarray(scene.uvs, np.float32).reshape(3 * T, 2), dtype=wp.vec2, device=d)
        self._normals = wp.array(np.asarray(scene.normals, np.float32).reshape(3 * T, 3), dtype=wp.vec3, device=d)
        self._material_ids = wp.array(np.asarray(scene.material_ids, np.int32), dtype=wp.int32, device=d)
        self._has_uv = wp.array(np.asarray(scene.has_uv, np.int32), dtype=wp.int32, device=d)
        # Where every triangle has uvs, the uv map's material is the G-buffer's, value for value
        # (elementwise.uv_map_material), and the two can share one array.
        self._all_uv = bool(np.all(np.asarray(scene.has_uv) != 0))
        mats = scene.materials
        self._base_color_factor = wp.array(np.array([m.base_color_factor for m in mats], np.float32).reshape(-1, 4),
                                           dtype=wp.vec4, device=d)
        self._metallic_factor = wp.array(np.array([m.metallic_factor for m in mats], np.float32), dtype=float, device=d)
        self._roughness_factor = wp.array(np.array([m.roughness_factor for m in mats], np.float32), dtype=float, device=d)
        self._emissive_factor = wp.array(np.array([m.emissive_factor for m in mats], np.float32).reshape(-1, 3),
                                         dtype=wp.vec3, device=d)
        # Normal and occlusion maps are fixed: uploaded once, never part of `textures`.
        fixed = Textures.from_scene(scene, FIXED_MAP_NAMES)
        self._fixed_maps = {n: TextureSetBuffer(fixed.layouts[n], d) for n in FIXED_MAP_NAMES}
        for n in FIXED_MAP_NAMES:
            self._fixed_maps[n].upload(fixed[n])
        # Tangent frames only where a normal map needs them: no normal map, no tangent work.
        tangents = scene.ensure_tangents()
        self._tangents = None
        if tangents is not None and fixed.layouts["normal"].size > 0:
            self._tangents = wp.array(np.asarray(tangents, np.float32).reshape(3 * T, 4), dtype=wp.vec4, device=d)

        self.textures = Textures.from_scene(scene)
        """The asset's own maps (the optimizer's starting point, part of the engine protocol)."""
        self._maps = {n: TextureSetBuffer(self.textures.layouts[n], d) for n in MAP_NAMES}
        self._loaded = {}
        self._versions = {n: 0 for n in MAP_NAMES}  # +1 per upload: what a sample cache was built from
        for n in MAP_NAMES:
            self._load(n, None)
        self._no_cache = wp.zeros(1, dtype=wp.vec2, device=d)
        self.cache_samples = True  # False: sample every map on every render (for comparisons)
        from .engines.batch_cache import BatchCache  # here: warptex.engines imports this module

        self._batches = BatchCache()  # per camera batch: its G-buffer ("gb") and uv map ("uvm")

    # -- texture maps -------------------------------------------------------------------------
    def _load(self, name, flat) -> None:
        """Put a map into the sampler's mip chain. Passed maps are always uploaded (the optimizer
        changes its arrays in place); the asset's own map is re-uploaded only when replaced."""
        if flat is None:
            if self._loaded.get(name) == "asset":
                return
            self._maps[name].upload(self.textures[name])
            self._loaded[name] = "asset"
        else:
            self._maps[name].upload(flat)
            self._loaded[name] = "override"
        self._versions[name] += 1

    def _cache_mode(self, gb) -> int:
        """Roughness / metallic samples of a G-buffer are cached once the same map versions were
        rendered twice in a row through it (an optimizer changing only base colour renders the
        same camera batch hundreds of times), and read back while those versions last: 0 = no
        cache, 1 = fill it, 2 = read it. Results are the same bit for bit either way."""
        if not self.cache_samples:
            return 0
        versions = (self._versions["roughness"], self._versions["metallic"])
        if gb.cache_versions == versions:
            return 2
        mode = 1 if gb.last_versions == versions else 0
        gb.last_versions = versions
        if mode == 1:
            if gb.sample_cache is None:
                gb.sample_cache = wp.empty(gb.views * gb.height * gb.width, dtype=wp.vec2, device=self.device)
            gb.cache_versions = versions
        return mode

    # -- geometry passes ----------------------------------------------------------------------
    @staticmethod
    def _key(cameras, k):
        return (np.asarray(cameras.camera_to_world).tobytes(), cameras.intrinsics().tobytes(),
                cameras.width, cameras.height, float(cameras.near), float(cameras.far), k)

    def _gbuffer(self, cameras, k, slot):
        """The G-buffer of `cameras` at k x k supersampling, built into `slot` (the batch's cache
        slot, `BatchCache.slot`) unless it holds one."""
        gb = slot.get("gb")
        if gb is None:
            cams = cameras.scaled(k) if k > 1 else cameras
            w2c, K = cams.world_to_camera(), cams.intrinsics()
            vis = self._raster.rasterize(self._positions, self._triangles, w2c, K, cams.width, cams.height,
                                         cams.near, cams.far, cull_backfaces=self.cull_backfaces)
            centers = wp.array(cams.centers().astype(np.float32), dtype=wp.vec3, device=self.device)
            gb = gbuffer(vis, self._positions, self._triangles, self._uvs, self._normals, self._material_ids,
                         self._has_uv, centers, w2c, K, corner_tangents=self._tangents)
            if gb.tangent is not None:
                wp.launch(gbuffer_kernels.apply_normal_map, dim=gb.views * gb.height * gb.width, device=self.device,
                          inputs=[gb.material, gb.tangent, gb.uv, gb.uv_dx, gb.uv_dy, self._fixed_maps["normal"].struct],
                          outputs=[gb.normal])
                gb.tangent = None  # only the mapping needs it (16 B per pixel: 600 MB at 36 x 1024^2)
            # Shading reads neither the depth nor (past the uv map) the triangle, nor the
            # rasterizer's coverage count: 12 B a pixel (450 MB at 36 x 1024^2) that the
            # optimizer's peak had held. Only the uv map, built at k = 1, reads the triangle.
            gb.depth = None
            if k > 1:
                gb.triangle = None
            self._raster.coverage_count = None
            gb.camera_centers = centers
            slot["gb"] = gb
        return gb

    def release_caches(self) -> None:
        """Drop the cached G-buffers, uv maps and rasterizer buffers (device memory); they are
        rebuilt on the next render of a camera batch."""
        self._batches.clear()
        self._raster = TileRasterizer(self.device)

    # -- the engine protocol --------------------------------------------------------------------
    def render(self, cameras, textures=None) -> wp.array:
        """Shade every view of `cameras`: wp.array [V,H,W] of vec4 on the device (numpy view
        [V,H,W,4]), linear rgb premultiplied by coverage, coverage in the 4th channel.

        textures: mapping map name -> flat [layout.size] float32 (numpy or wp.array) in
        `self.textures.layouts`; maps not given are the asset's own.
        """
        textures = textures if textures is not None else {}
        for n in MAP_NAMES:
            flat = textures[n] if n in textures else None
            if flat is not None and self.textures.layouts[n].size == 0:
                continue
            self._load(n, flat)
        k = self.supersample
        gb = self._gbuffer(cameras, k, self._batches.slot(self._key(cameras, k)))
        n_samples = gb.views * gb.height * gb.width
        mode = self._cache_mode(gb)
        shaded = wp.empty(n_samples, dtype=wp.vec4, device=self.device)
        wp.launch(self._shade, dim=n_samples, device=self.device, block_dim=self.shade_block_dim,
                  inputs=[gb.material, gb.position, gb.normal, gb.uv, gb.uv_dx, gb.uv_dy,
                          gb.camera_centers, gb.height, gb.width, self._maps["base_color"].struct,
                          self._maps["roughness"].struct, self._maps["metallic"].struct,
                          self._fixed_maps["occlusion"].struct,
                          self._maps["emissive"].struct, self._base_color_factor, self._metallic_factor,
                          self._roughness_factor, self._emissive_factor, self._lights, self.exposure,
                          self.tonemap, gb.sample_cache if mode else self._no_cache, mode, shaded])
        if self.ldr:  # per sample, before the resolve, as an LDR render target would
            wp.launch(elementwise.clamp_rgb, dim=n_samples, device=self.device, inputs=[shaded])
        shape = (len(cameras), cameras.height, cameras.width)
        if k == 1:
            return shaded.reshape(shape)
        out = wp.empty(shape[0] * shape[1] * shape[2], dtype=wp.vec4, device=self.device)
        wp.launch(post_kernels.downsample_box, dim=out.shape[0], device=self.device,
                  inputs=[shaded, k, cameras.height, cameras.width, out])
        return out.reshape(shape)

    def render_numpy(self, cameras, textures=None) -> np.ndarray:
        """`render` as numpy [V,H,W,4] float32."""
        return self.render(cameras, textures).numpy()

    def uv_map(self, cameras) -> UVMap:
        """Per pixel material id, uv, uv footprint and coverage at output resolution (cached)."""
        slot = self._batches.slot(self._key(cameras, 1))
        if "uvm" in slot:
            return slot["uvm"]
        gb = self._gbuffer(cameras, 1, slot)
        n = gb.views * gb.height * gb.width
        # Shared with the G-buffer where every part has uvs (the kernel then writes each value
        # back unchanged): 4 B a pixel less.
        material = gb.material if self._all_uv else wp.empty(n, dtype=wp.int32, device=self.device)
        coverage = wp.empty(n, dtype=float, device=self.device)
        wp.launch(elementwise.uv_map_material, dim=n, device=self.device,
                  inputs=[gb.material, gb.triangle, self._has_uv], outputs=[material, coverage])
        gb.triangle = None  # the uv map is kept in the slot with the G-buffer: nothing reads it again
        if self.supersample > 1:
            # Coverage is the supersampled alpha, which the shaded image carries in w.
            wp.launch(elementwise.alpha_channel, dim=n, device=self.device,
                      inputs=[self.render(cameras).flatten()], outputs=[coverage])
        uvm = UVMap(material, gb.uv, gb.uv_dx, gb.uv_dy, coverage, len(cameras), cameras.height, cameras.width)
        chains = {}  # maps with the same level-0 sizes (glTF: usually all three) share one lod array
        for name, maps in self._maps.items():  # the sampler's own level of detail, per map
            if maps.layout.size == 0:
                continue
            chain = (maps.layout.widths.tobytes(), maps.layout.heights.tobytes())  # 0 = no such map
            if chain not in chains:
                chains[chain] = wp.empty(n, dtype=float, device=self.device)
                wp.launch(sampler_lod, dim=n, device=self.device, inputs=[maps.struct, material, gb.uv_dx, gb.uv_dy],
                          outputs=[chains[chain]])
            uvm.lod[name] = chains[chain]
        slot["uvm"] = uvm
        return uvm
