"""The OpenGL engine: the same Scene rendered by GLSL shaders through a headless EGL context
(moderngl), with the hardware's own mipmaps, trilinear (optionally anisotropic) filtering, MSAA
and level of detail. The worked example of docs/engines.md.

On a machine without a GPU, EGL runs on Mesa's llvmpipe; on an NVIDIA machine on its EGL driver
(`GLCONTEXT_DEVICE_INDEX` picks the EGL device).
"""
from __future__ import annotations

from importlib import resources

import numpy as np
import warp as wp

from ...device import resolve_device
from ...engine import TONEMAPS, UVMap
from ...errors import WarptexError
from ...lights import LightRig, default_light_rig
from ...textures import FIXED_MAP_NAMES, MAP_NAMES, Textures
from ..batch_cache import BatchCache
from .context import gl_context
from .environment import GLEnvironment

SHADERS = {"unlit": 0, "lambert": 1, "standard": 2}
MAX_LIGHTS = 8  # the GLSL uniform arrays' size
MAX_TARGET_SIZE = 8192  # the side of the tiled framebuffer one pass renders into
MAX_VIEWS = 64  # views per pass: the size of the shaders' per-view uniform arrays (scene.vert)
MAX_CACHED_BYTES = 4 << 30
"""GL memory the framebuffers kept between calls may hold (`_target`), the least recently used
released first, the last used always kept: the paper workload's render and uv passes of its 36
training and 8 held-out views of 1024^2 take 3.6 GB."""
READ_THROUGH_PBO = False
"""Read the tiles back through a pixel buffer object (`_read_back`). On llvmpipe the buffer is
plain memory and the read one more copy (slower, gl_host.txt); on NVIDIA's driver a read into a
buffer object is usually the fast path (a DMA into driver memory, then one copy out), where
glReadPixels into pageable memory measured ~1.2 GB/s: left off until timed there."""
GL_CLIP_DISTANCE0 = 0x3000
UPLOAD_COMPARE_CHUNK = 1 << 18  # floats per step of `_equal`: an L2-sized slice of the maps
SAMPLED_MAPS = MAP_NAMES + FIXED_MAP_NAMES
"""Every map the GLSL shaders sample, texture unit = index: the optimizable ones (base colour,
roughness, metallic, emissive; `textures`) and the fixed normal and occlusion maps, as the Warp
engine's."""


def _source(name: str) -> str:
    return resources.files(__package__).joinpath("shaders", name).read_text()


def _power_of_two(n: int) -> bool:
    return n > 0 and n & (n - 1) == 0


def box_mip_chain(image: np.ndarray) -> list[np.ndarray]:
    """Levels 0.. of the 2x2 box chain of an [h, w, C] image, down to 1 x 1: sizes halve rounding
    down (odd sizes drop their last row / column), a 1-wide axis is kept (kernels/sampling's
    kernels/sampling.build_mip_levels, what the scatter transposes)."""
    levels = [np.asarray(image, np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        a = levels[-1].astype(np.float64)
        h, w = a.shape[:2]
        nh, nw = max(h // 2, 1), max(w // 2, 1)
        y0, x0 = 2 * np.arange(nh), 2 * np.arange(nw)
        y1, x1 = np.minimum(y0 + 1, h - 1), np.minimum(x0 + 1, w - 1)
        mean = 0.25 * (a[y0][:, x0] + a[y0][:, x1] + a[y1][:, x0] + a[y1][:, x1])
        levels.append(mean.astype(np.float32))
    return levels


def _padded(a: np.ndarray) -> np.ndarray:
    """Per-view rows padded to the shaders' MAX_VIEWS entries (uniform arrays are written whole)."""
    out = np.zeros((MAX_VIEWS,) + a.shape[1:], np.float32)
    out[:len(a)] = a
    return out


def _write(program, name, array: np.ndarray) -> None:
    if name in program:
        program[name].write(np.ascontiguousarray(array, np.float32).tobytes())


def _set(program, name, value) -> None:
    """Set a uniform the GLSL compiler kept (unused ones are optimized away)."""
    if name in program:
        program[name].value = value


def _equal(a: np.ndarray, b: np.ndarray) -> bool:
    """np.array_equal(a, b) of two flat float32 arrays, a chunk at a time: a changed map (an
    optimizer step moves most texels) is told apart at its first differing chunk, and an
    unchanged one is compared without a map-sized temporary."""
    if a.shape != b.shape:
        return False
    step = UPLOAD_COMPARE_CHUNK
    return all(np.array_equal(a[i:i + step], b[i:i + step]) for i in range(0, a.size, step))


def _zeroed(columns: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """`np.where(textured, columns, 0)` bit for bit, in one pass over a strided column: `columns`
    is an unsigned-integer view of the floats, `keep` all ones where textured and zero
    elsewhere (zero bits are +0.0)."""
    return np.bitwise_and(columns, keep)


class _Target:
    """A pass's framebuffer (`draw`), the one its frames are read from (`read`: the resolved
    copy when multisampled, else `draw`) and every GL object of both, to release them."""

    def __init__(self, ctx, size, samples, attachments):
        color = [ctx.renderbuffer(size, 4, samples=samples, dtype="f4") for _ in range(attachments)]
        depth = ctx.depth_renderbuffer(size, samples=samples)
        self.draw = ctx.framebuffer(color, depth)
        self.objects = [self.draw, *color, depth]
        self.read = self.draw
        self.nbytes = size[0] * size[1] * max(samples, 1) * (16 * attachments + 4)
        if samples:
            resolved = [ctx.renderbuffer(size, 4, dtype="f4") for _ in range(attachments)]
            self.read = ctx.framebuffer(resolved)
            self.objects += [self.read, *resolved]
            self.nbytes += size[0] * size[1] * 16 * attachments

    def release(self) -> None:
        for obj in self.objects:  # the framebuffers first, then what they were attached to
            obj.release()
        self.objects = []


class OpenGLEngine:
    """Renders a Scene from a batch of Cameras in OpenGL, behind `render` and `uv_map`.

    scene, shader ("unlit" | "lambert" | "standard"), lights, supersample, exposure, tonemap,
    cull_backfaces, ldr: as `warptex.Renderer` (the same light rig, camera conventions and
    linear-in, linear-out colour handling, default lighting: the studio environment), with the
    same normal, occlusion and emissive maps and image-based lighting (SH9 irradiance,
    prefiltered radiance, split-sum table: the Warp engine's own tables, shade.frag).
    msaa:        hardware multisampling, samples per pixel (0 = off); resolved by the driver.
    anisotropy:  the sampler's maximum anisotropy (1 = isotropic trilinear, what the scatter
                 transposes exactly; docs/engines.md).
    device:      the Warp device the uv map's arrays are put on (the optimizer's), None = CUDA
                 when present. Frames come back as numpy [V,H,W,4].
    """

    def __init__(self, scene, shader="standard", lights: LightRig | None = None, supersample: int = 1,
                 device: str | None = None, exposure: float = 0.0, tonemap: str = "none",
                 cull_backfaces: bool = False, ldr: bool = False, msaa: int = 0, anisotropy: float = 1.0):
        if not isinstance(shader, str) or shader not in SHADERS:
            raise WarptexError(f"the OpenGL engine has the shaders {', '.join(SHADERS)}, not {shader!r}")
        if supersample < 1:
            raise WarptexError(f"supersample must be >= 1, got {supersample}")
        if tonemap not in TONEMAPS:
            raise WarptexError(f"unknown tonemap {tonemap!r}; choose {', '.join(TONEMAPS)}")
        self.ctx = gl_context()
        if msaa and msaa > self.ctx.max_samples:
            raise WarptexError(f"msaa {msaa} exceeds this OpenGL driver's {self.ctx.max_samples} samples")
        self.scene = scene
        self.device = resolve_device(device)
        self.shader_name = shader
        self.supersample = int(supersample)
        self.exposure = float(exposure)
        self.tonemap = TONEMAPS[tonemap]
        self.cull_backfaces = bool(cull_backfaces)
        self.ldr = bool(ldr)
        self.msaa = int(msaa)
        self.anisotropy = float(anisotropy)
        self.lights = lights if lights is not None else default_light_rig()  # the Warp engine's default
        if len(self.lights) > MAX_LIGHTS:
            raise WarptexError(f"the OpenGL engine takes at most {MAX_LIGHTS} lights, got {len(self.lights)}")
        self.textures = Textures.from_scene(scene)
        """The asset's own maps (the optimizer's starting point, part of the engine protocol)."""
        fixed = Textures.from_scene(scene, FIXED_MAP_NAMES)  # normal, occlusion: uploaded once
        self._layouts = {**self.textures.layouts, **fixed.layouts}

        vert = _source("scene.vert")
        self._shade = self.ctx.program(vertex_shader=vert, fragment_shader=_source("shade.frag"))
        self._uvmap = self.ctx.program(vertex_shader=vert, fragment_shader=_source("uvmap.frag"))
        self._geometry(scene)
        for program in (self._shade, self._uvmap):
            for unit, name in enumerate(SAMPLED_MAPS):
                _set(program, f"{name}_map", unit)
        self._environment = GLEnvironment(self.ctx, self.lights.environment)
        self._lighting()
        # A material without a map samples white: 1 * factor (emissive: the factor; occlusion: 1),
        # the Warp sampler's fallback; a missing normal map is a uniform flag instead.
        self._white = self.ctx.texture((1, 1), 4, np.ones(4, np.float32).tobytes(), dtype="f4")
        # Per map and material its GL texture; the floats last uploaded, to upload only changes.
        self._gl_maps = {n: [None] * len(scene.materials) for n in SAMPLED_MAPS}
        self._uploaded = {n: [None] * len(scene.materials) for n in SAMPLED_MAPS}
        for n in MAP_NAMES:
            self._upload(n, self.textures[n])
        for n in FIXED_MAP_NAMES:
            self._upload(n, fixed[n])
        self._asset_loaded = {n: True for n in MAP_NAMES}  # the GL textures hold the asset's map
        self._uvmaps = BatchCache()  # a reframing's candidates are kept one at a time (batch_cache)
        self._targets = {}  # (size, samples, attachments) -> _Target, least recently used first
        self._pbo = None  # READ_THROUGH_PBO's buffer, grown to the largest pass read

    # -- set-up ---------------------------------------------------------------------------------
    def _geometry(self, scene) -> None:
        """One unindexed vertex buffer, triangles grouped by material (one draw per material)."""
        tri = np.asarray(scene.triangles, np.int64)
        order = np.argsort(np.asarray(scene.material_ids), kind="stable")
        pos = np.asarray(scene.positions, np.float32)[tri[order]]  # [T,3,3]
        nrm = np.asarray(scene.normals, np.float32)[order]
        uv = np.asarray(scene.uvs, np.float32)[order]
        has = np.repeat(np.asarray(scene.has_uv, np.float32)[order][:, None, None], 3, axis=1)
        # The Warp engine's corner tangents (the file's TANGENT, else warptex.tangents'
        # MikkTSpace port); w = 0 (no frame) where no normal map needs one.
        tangents = scene.ensure_tangents()
        tan = (np.zeros(pos.shape[:2] + (4,), np.float32) if tangents is None
               else np.asarray(tangents, np.float32)[order])
        data = np.concatenate([pos, nrm, uv, has, tan], axis=2).astype(np.float32)
        self._vbo = self.ctx.buffer(np.ascontiguousarray(data).tobytes())
        self._vao = {id(p): self.ctx.vertex_array(p, [self._layout(p)]) for p in (self._shade, self._uvmap)}
        counts = np.bincount(np.asarray(scene.material_ids), minlength=len(scene.materials))
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self._ranges = [(m, int(3 * s), int(3 * c)) for m, (s, c) in enumerate(zip(starts, counts)) if c > 0]

    def _layout(self, program):
        """The vertex buffer's format for `program`, padding over attributes its GLSL dropped."""
        fields = (("in_position", "3f", 12), ("in_normal", "3f", 12), ("in_uv", "2f", 8), ("in_has_uv", "1f", 4),
                  ("in_tangent", "4f", 16))
        used = [name for name, _, _ in fields if name in program]
        fmt = " ".join(f if name in program else f"{nbytes}x" for name, f, nbytes in fields)
        return (self._vbo, fmt, *used)

    def _lighting(self) -> None:
        rig = self.lights
        n = len(rig)
        dirs = np.zeros((MAX_LIGHTS, 3), np.float32)
        cols = np.zeros((MAX_LIGHTS, 3), np.float32)
        dirs[:n], cols[:n] = rig.directions, rig.colors
        p = self._shade
        _set(p, "light_count", n)
        if "light_directions" in p:
            p["light_directions"].write(dirs.tobytes())
            p["light_colors"].write(cols.tobytes())
        _set(p, "ambient", tuple(float(x) for x in rig.ambient))
        _set(p, "shader", SHADERS[self.shader_name])
        _set(p, "exposure", self.exposure)
        _set(p, "tonemap", self.tonemap)
        _set(p, "ldr", int(self.ldr))
        self._environment.set_uniforms(p, _set, _write)

    # -- texture maps ---------------------------------------------------------------------------
    def _upload(self, name, flat) -> None:
        """Upload the materials' slices of a flat map that differ from what the GL texture holds,
        and let the driver rebuild their mipmaps (glGenerateMipmap)."""
        layout = self._layouts[name]
        if layout.size == 0:
            return
        # One read-back of a device array (a CPU one is viewed); numpy is taken as it is.
        flat = flat.numpy() if isinstance(flat, wp.array) else np.asarray(flat, np.float32)
        flat = flat.reshape(-1)
        if flat.size != layout.size:
            raise WarptexError(f"map {name!r}: expected {layout.size} floats, got {flat.size}")
        C = layout.channels
        for m in range(len(layout.offsets)):
            o = int(layout.offsets[m])
            if o < 0:
                continue
            w, h = int(layout.widths[m]), int(layout.heights[m])
            data = flat[o:o + w * h * C]
            last = self._uploaded[name][m]
            if last is not None and _equal(last, data):
                continue
            tex = self._gl_maps[name][m]
            if tex is None:
                tex = self.ctx.texture((w, h), C, dtype="f4")
                tex.repeat_x = tex.repeat_y = True  # wrap addressing
                self._gl_maps[name][m] = tex
            # Row 0 of the map (v = 0, glTF's top) is the GL texture's first row, t = 0. A float32
            # slice is written as it is (moderngl reads the buffer; no bytes copy of the map).
            tex.write(np.ascontiguousarray(data, np.float32))
            tex.build_mipmaps(0, 1000)  # allocates the chain; the driver's filter for 2^n sizes
            if not (_power_of_two(w) and _power_of_two(h)):
                # Drivers filter odd sizes their own way (Mesa: a linear blit, measured cosine 0.81
                # between the scatter and the engine's Jacobian on a 9 x 7 map); the scatter
                # transposes the 2x2 box chain, so the levels are overwritten with it.
                for level, image in enumerate(box_mip_chain(data.reshape(h, w, C))[1:], start=1):
                    tex.write(np.ascontiguousarray(image, np.float32), level=level)
            tex.filter = (self.ctx.LINEAR_MIPMAP_LINEAR, self.ctx.LINEAR)
            tex.anisotropy = self.anisotropy
            # Kept to compare the next map with (the caller's array may change in place), in the
            # same buffer each time: a fresh map-sized copy per upload costs its page faults.
            if last is None or last.shape != data.shape or last.dtype != data.dtype:
                self._uploaded[name][m] = data.copy()
            else:
                np.copyto(last, data)

    def _bind_material(self, program, m) -> None:
        mat = self.scene.materials[m]
        for unit, name in enumerate(SAMPLED_MAPS):
            (self._gl_maps[name][m] or self._white).use(location=unit)
        if program is self._shade:
            _set(program, "has_normal_map", int(self._gl_maps["normal"][m] is not None))
            _set(program, "base_color_factor", tuple(float(x) for x in mat.base_color_factor))
            _set(program, "metallic_factor", float(mat.metallic_factor))
            _set(program, "roughness_factor", float(mat.roughness_factor))
            _set(program, "emissive_factor", tuple(float(x) for x in mat.emissive_factor))
        else:
            _set(program, "material", m)

    # -- drawing --------------------------------------------------------------------------------
    def _passes(self, views, width, height):
        """Chunks of at most MAX_VIEWS views and the tile grid (columns, rows) of one framebuffer
        per chunk."""
        cols_max = max(1, MAX_TARGET_SIZE // width)
        rows_max = max(1, MAX_TARGET_SIZE // height)
        per_pass = min(cols_max * rows_max, MAX_VIEWS)
        for start in range(0, views, per_pass):
            n = min(per_pass, views - start)
            cols = min(cols_max, n)
            yield start, n, cols, -(-n // cols)

    def _draw(self, program, cameras, attachments, samples):
        """Draw every view of `cameras` into tiles of one framebuffer per pass, one instanced draw
        per material; returns the attachments read back as [V,H,W,4] float32 each."""
        ctx = self.ctx
        V, W, H = len(cameras), cameras.width, cameras.height
        w2c = cameras.world_to_camera().astype(np.float32)
        proj = cameras.projection_matrices().astype(np.float32)
        proj[:, 1, :] *= -1.0  # window y = image row (y down), so read-back rows need no flip
        centers = cameras.centers().astype(np.float32)
        out = [np.empty((V, H, W, 4), np.float32) for _ in range(attachments)]
        vao = self._vao[id(program)]
        for start, n, cols, rows in self._passes(V, W, H):
            size = (cols * W, rows * H)
            target = self._target(size, samples, attachments)
            fbo = target.draw
            fbo.use()
            ctx.enable(ctx.DEPTH_TEST)
            for plane in range(4):
                ctx.enable_direct(GL_CLIP_DISTANCE0 + plane)
            if self.cull_backfaces:
                ctx.enable(ctx.CULL_FACE)
                ctx.front_face = "cw"  # the y flip mirrors glTF's counter-clockwise front faces
            else:
                ctx.disable(ctx.CULL_FACE)
            fbo.viewport = (0, 0) + size
            # The uv pass's background is material -1 (its other attachments are masked later).
            fbo.clear(0.0, 0.0, -1.0 if program is self._uvmap else 0.0, 0.0, depth=1.0)
            # View i's tile: column i % cols, row i // cols (window y = image row), which is where
            # `_read_back` reads it from.
            i = np.arange(n)
            tiles = np.zeros((MAX_VIEWS, 4), np.float32)
            tiles[:n, 0], tiles[:n, 1] = W / size[0], H / size[1]
            tiles[:n, 2] = (2.0 * (i % cols) * W + W) / size[0] - 1.0
            tiles[:n, 3] = (2.0 * (i // cols) * H + H) / size[1] - 1.0
            _write(program, "tile", tiles)
            # GL matrices are column-major: the transposes.
            _write(program, "world_to_camera", _padded(w2c[start:start + n].transpose(0, 2, 1)))
            _write(program, "projection", _padded(proj[start:start + n].transpose(0, 2, 1)))
            _write(program, "camera_centers", _padded(centers[start:start + n]))
            if program is self._shade:
                self._environment.bind()
            for m, first, count in self._ranges:
                self._bind_material(program, m)
                vao.render(ctx.TRIANGLES, vertices=count, first=first, instances=n)
            if samples:
                ctx.copy_framebuffer(target.read, fbo)
            for a in range(attachments):
                self._read_back(target.read, a, out[a][start:start + n], cols, W, H)
        return out

    def _target(self, size, samples, attachments) -> _Target:
        """The framebuffers of a pass, kept between calls by (size, samples, attachments): made per
        pass they cost more than the draw on llvmpipe (~0.1 s per 200 MB attachment, cleared as
        they are allocated); every pass clears what it draws into, so a kept one renders the
        same frames. The most recently used are kept, up to MAX_CACHED_BYTES."""
        key = (size, samples, attachments)
        target = self._targets.pop(key, None)
        if target is None:
            target = _Target(self.ctx, size, samples, attachments)
        self._targets[key] = target  # a dict keeps insertion order: the most recent last
        while len(self._targets) > 1 and sum(t.nbytes for t in self._targets.values()) > MAX_CACHED_BYTES:
            self._targets.pop(next(iter(self._targets))).release()
        return target

    def _read_back(self, fbo, attachment, views, cols, W, H) -> None:
        """Read a pass's tiles of one attachment into `views` ([n,H,W,4] float32, contiguous):
        view i's tile straight into views[i] (a sub-rectangle of glReadPixels is packed row after
        row, i.e. as [H,W,4]), so there is neither a bytes object nor a transpose of the tile
        grid; a single column of tiles (cols == 1) is one read. The tile grid itself is left as
        it is: a view's frame depends on where its tile lies (clip-space placement: rounding,
        and which edge pixels a triangle covers; one column instead of the grid moved pixels by
        up to 0.0014 on llvmpipe and 0.4 at a few edge pixels on NVIDIA, gl_host.txt), and these
        frames are the engine's numbers."""
        n = len(views)
        tile = H * W * 4 * 4  # bytes of one view
        if cols == 1:
            reads = [((0, 0, W, n * H), slice(0, n))]
        else:
            reads = [(((i % cols) * W, (i // cols) * H, W, H), slice(i, i + 1)) for i in range(n)]
        if READ_THROUGH_PBO:
            if self._pbo is None or self._pbo.size < n * tile:
                if self._pbo is not None:
                    self._pbo.release()
                self._pbo = self.ctx.buffer(reserve=n * tile)
            for rect, views_in in reads:
                fbo.read_into(self._pbo, rect, components=4, attachment=attachment, dtype="f4",
                              write_offset=views_in.start * tile)
            self._pbo.read_into(views, size=n * tile)
            return
        for rect, views_in in reads:
            fbo.read_into(views[views_in], rect, components=4, attachment=attachment, dtype="f4")

    # -- the engine protocol --------------------------------------------------------------------
    def render(self, cameras, textures=None) -> np.ndarray:
        """Shade every view of `cameras`: numpy [V,H,W,4] float32, linear rgb premultiplied by
        coverage, coverage in the 4th channel (the Warp engine's frame, `Renderer.render`).

        textures: mapping map name -> flat [layout.size] float32 (numpy or wp.array) in
        `self.textures.layouts`; maps not given are the asset's own. Only the materials' maps
        whose values changed since the last upload are uploaded.
        """
        textures = textures if textures is not None else {}
        for n in MAP_NAMES:
            if n in textures:
                self._upload(n, textures[n])
                self._asset_loaded[n] = False
            elif not self._asset_loaded[n]:  # back to the asset's own map (compared, not re-read)
                self._upload(n, self.textures[n])
                self._asset_loaded[n] = True
        k = self.supersample
        cams = cameras.scaled(k) if k > 1 else cameras
        (frame,) = self._draw(self._shade, cams, 1, self.msaa)
        if k > 1:  # box resolve of k x k samples, as the Warp engine's
            V, H, W = len(cameras), cameras.height, cameras.width
            frame = frame.reshape(V, H, k, W, k, 4).mean(axis=(2, 4), dtype=np.float64).astype(np.float32)
        return frame

    def render_numpy(self, cameras, textures=None) -> np.ndarray:
        """`render` (already numpy [V,H,W,4])."""
        return self.render(cameras, textures)

    def uv_map(self, cameras) -> UVMap:
        """The engine's own footprint pass: per pixel material id, uv, uv derivatives, the level
        of detail the sampler picks for each map (textureQueryLod) and coverage (cached)."""
        key = (np.asarray(cameras.camera_to_world).tobytes(), cameras.intrinsics().tobytes(), cameras.width,
               cameras.height, float(cameras.near), float(cameras.far))
        slot = self._uvmaps.slot(key)
        if "uvm" in slot:
            return slot["uvm"]
        uv, deriv, lod = self._draw(self._uvmap, cameras, 3, 0)
        # Each attachment as [V*H*W, 4], its columns viewed as unsigned integers, a float pair as
        # one uint64: every array below is one pass over strided memory into a contiguous one.
        uv, deriv, lod = (a.reshape(-1, 4) for a in (uv, deriv, lod))
        material = np.rint(uv[:, 2]).astype(np.int32)
        coverage = uv[:, 3].copy()
        if self.supersample > 1 or self.msaa:  # the anti-aliased alpha, as the frame carries it
            coverage = self.render(cameras)[..., 3].reshape(-1).copy()
        d = self.device

        textured = material >= 0  # uv, derivatives and lods are 0 elsewhere
        keep64 = np.negative(textured.astype(np.uint64))  # all ones where textured
        keep32 = np.negative(textured.astype(np.uint32))

        def vec2(pairs, column):
            a = _zeroed(pairs.view(np.uint64)[:, column], keep64).view(np.float32).reshape(-1, 2)
            return wp.array(a, dtype=wp.vec2, device=d, copy=False)  # a CPU device aliases `a`

        lod = {name: wp.array(_zeroed(lod.view(np.uint32)[:, i], keep32).view(np.float32), dtype=float, device=d,
                              copy=False) for i, name in enumerate(MAP_NAMES)}
        uvm = UVMap(wp.array(material, dtype=wp.int32, device=d, copy=False), vec2(uv, 0), vec2(deriv, 0),
                    vec2(deriv, 1), wp.array(coverage, dtype=float, device=d, copy=False), len(cameras),
                    cameras.height, cameras.width, lod)
        slot["uvm"] = uvm
        return uvm

    def release_caches(self) -> None:
        """Drop the cached uv maps and release the kept framebuffers (and read-back buffer)."""
        self._uvmaps.clear()
        for target in self._targets.values():
            target.release()
        self._targets.clear()
        if self._pbo is not None:
            self._pbo.release()
            self._pbo = None
