"""The 3-D pipeline on the ``gpu`` board: vertex and fragment stages as SIMT kernels on the SMs,
set-up and binning on the board's controller (numpy), in the notes' (OpenGL's) order.

1. **vertex stage** (``vertex.asm``, one thread per vertex): positions by the model-view-projection
   matrix (clip coordinates) and the model-view (eye coordinates), normals by the normal matrix,
   lighting at the vertex as two RGB factors D (times the object colour) and S (added); flat
   shading launches the same kernel once more on each face's centroid and normal;
2. **primitive assembly** (controller): triangles of the vertex stage's outputs, back faces culled
   by the notes' test on the SM's eye coordinates, each corner's colour min(Od D + S, 1) with
   its face's colour Od, clipping against the view volume (``pipeline3d.clip``), the viewport;
3. **set-up** (controller, ``pipeline3d.raster.setup``): vertices snapped to 1/16 pixel, edge
   functions, the top-left rule; per triangle a 16-word record (64 for Phong): the edge functions in pixel
   units with the pixel centre and the top-left rule folded into the constant (covered: every
   w_i >= 0), the depth plane in 1/64 depth units anchored at the triangle's bounding box
   (``depth_planes``), 1/W of the corners (perspective-correct interpolation) and their
   colour and alpha, 8 bits each;
4. **binning** (controller): each triangle's 2x2 quads with a sample inside its three edges
   (the rasteriser's quad test; the kernel's lanes test their samples again); a quad a triangle shares
   with an earlier triangle goes to a later launch (the k-th triangle touching a quad goes to
   launch k), so no launch holds a quad twice -- no two lanes of a launch touch one pixel, and
   at every pixel the triangles arrive in submission order (OpenGL's ordering rule) without
   atomics, which the SM does not have;
5. **fragment stage** (``fragment.asm``, one thread per sample, 2x2 quads packed eight to a
   warp): scissor, coverage, depth from the plane, the early depth test against the Z-buffer in
   DRAM, colour interpolated from the edge weights, the late tests in OpenGL's order (alpha,
   stencil, depth) when the alpha or stencil test is on, blend, the frame buffer in DRAM.

The SM's integers are 32 bits: the guard band of the clipping (``guard_band``) keeps every
edge function at every pixel of the buffer inside them, so coverage is exact, and the depth
plane's integers are what numpy computes (``SMFrame.plane_depth``).  Colour is float32 on the
SM (float64 on the controller): within a stated tolerance (tests/firmware/test_sm_pipeline3d.py).

Phong shading interpolates the eye position and normal and lights every fragment (the vertex
stage's formula, in ``fragment.asm``).  Warnock's method is not a SIMT kernel:
``firmware.interpreter.three_d`` renders it on the controller.  Painter's and back-face-only
orders run here (``order``, depth function ALWAYS) -- see ``render``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from firmware.pipeline3d.clip import clip_triangles, view_volume_planes
from firmware.pipeline3d.lighting import Lighting
from firmware.pipeline3d.pipeline import Mesh, apply_screen, back_faces, notes_normals
from firmware.pipeline3d.raster import Setup, setup
from firmware.pipeline3d.transform import DEPTH_MAX, SUBPIXEL, is_perspective, normal_matrix, viewport
from firmware.sm.renderer import load_kernel

BLOCK_THREADS = 128
RECORD_WORDS = 16                  # one triangle's set-up record: 15 words used (64 bytes) ...
PHONG_RECORD_WORDS = 64            # ... 34 with Phong's eye positions and normals (256 bytes)
MAX_CHUNK_TRIANGLES = (1 << 12) - 1    # a quad word holds its triangle in 12 bits (x, y in 10 each),
                                       # and the chunk's null triangle (the padding quads') follows it
NULL_C = 0xFFFFFFFF                    # the null triangle: every C = -1, a = b = 0: w = -1, no fragment
DEPTH_FRACTION_BITS = 6            # the depth plane's integers are 1/64 of a depth unit
MAX_LIGHTS = 16
LIGHT_WORDS = 16
VERTEX_INPUTS, VERTEX_OUTPUTS = 6, 16
LIGHT_TABLE_BYTES = MAX_LIGHTS * LIGHT_WORDS * 4     # at the start of the scratch area
# OpenGL's comparison functions: the low three bits of GL_NEVER (0x0200) .. GL_ALWAYS (0x0207)
FUNCS = {"never": 0, "less": 1, "equal": 2, "lequal": 3, "greater": 4, "notequal": 5, "gequal": 6,
         "always": 7}
STENCIL_OPS = ("keep", "zero", "replace", "incr", "decr", "invert")
FORMATS = ("332", "rgba")
EARLY, ALPHA_TEST, STENCIL_TEST, BLEND, DEPTH_WRITE = 1, 2, 4, 8, 16
EDGE_LIMIT = 1 << 22               # (W + 2G)(H + 2G) below this keeps 2 * 16^2 * it inside 2^31


def guard_band(width: int, height: int) -> int:
    """The guard band (pixels each side) whose vertices keep every edge function at every pixel
    of a ``width`` x ``height`` buffer inside 32 bits: |w| <= 2 (16 (W + 2G)) (16 (H + 2G))."""
    lim = 0.9 * EDGE_LIMIT
    if width * height >= lim or max(width, height) > 1900:
        raise ValueError(f"a {width} x {height} buffer is too large for 32-bit edge functions")
    s = width + height
    g = (-s + np.sqrt(s * s - 4 * (width * height - lim))) / 4
    # and edges below 2^15 sub-pixels (16-bit coefficients): W + 2G, H + 2G under 2,000 pixels
    g = min(g, (2000 - max(width, height)) / 2)
    return int(max(0, np.floor(g)))


@dataclass
class StencilTest:
    func: str = "always"
    ref: int = 0
    mask: int = 0xFF
    write_mask: int = 0xFF
    fail: str = "keep"
    depth_fail: str = "keep"
    depth_pass: str = "keep"


@dataclass
class FragmentOps:
    """The per-fragment operations' state (OpenGL's): scissor (x, y, w, h) in buffer pixels or
    None, alpha test (function, reference) or None, stencil test or None, depth function and
    write, blending (source alpha, one minus source alpha) on or off."""
    scissor: tuple | None = None
    alpha_test: tuple | None = None
    stencil: StencilTest | None = None
    depth_func: str = "less"
    depth_write: bool = True
    blend: bool = False

    def check(self) -> None:
        for name, f in (("depth", self.depth_func), ("alpha", self.alpha_test and self.alpha_test[0]),
                        ("stencil", self.stencil and self.stencil.func)):
            if f and f not in FUNCS:
                raise ValueError(f"unknown {name} function {f!r}: one of {tuple(FUNCS)}")
        if self.stencil is not None:
            for op in (self.stencil.fail, self.stencil.depth_fail, self.stencil.depth_pass):
                if op not in STENCIL_OPS:
                    raise ValueError(f"unknown stencil operation {op!r}: one of {STENCIL_OPS}")


@dataclass
class ColourTarget:
    """Where the fragments go: pixel (0, 0)'s byte address in DRAM, bytes per row, format."""
    base: int
    stride: int
    format: str = "332"

    def __post_init__(self):
        if self.format not in FORMATS:
            raise ValueError(f"colour format {self.format!r}: one of {FORMATS}")


@dataclass
class SMFrame:
    setup: Setup
    setup_faces: np.ndarray          # mesh face of each set-up triangle
    records: np.ndarray              # (T, 16 or 64) uint32 set-up records, as written into DRAM
    corner_colours: np.ndarray       # (T, 3, 3) RGB of each set-up corner
    corner_w: np.ndarray             # (T, 3) clip w of each corner
    clip: np.ndarray                 # (V, 4) the vertex stage's clip coordinates (float32 -> 64)
    eye: np.ndarray                  # (V, 3) its eye coordinates
    lit: np.ndarray                  # (V, 6) its D and S
    normals: np.ndarray              # (V, 3) its unit eye normals
    counters: dict = field(default_factory=dict)
    depth_base: int = 0
    stencil_base: int | None = None
    width: int = 0
    height: int = 0

    @property
    def cycles(self) -> int:
        return int(self.counters.get("vertex_cycles", 0) + self.counters.get("fragment_cycles", 0))

    def plane_depth(self, tri: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """The depth the fragment kernel computes for triangle ``tri`` at pixel (px, py) (int64)."""
        r = self.records[tri].astype(np.int64)
        za, zb, zc = (np.where(r[:, k] >= 1 << 31, r[:, k] - (1 << 32), r[:, k]) for k in (6, 7, 8))
        z = (zc + za * px + zb * py) & 0xFFFFFFFF
        z = np.where(z >= 1 << 31, z - (1 << 32), z) >> DEPTH_FRACTION_BITS
        return np.clip(z, 0, DEPTH_MAX)


def depth_planes(s: Setup) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each triangle's depth plane z = (zC + zA px + zB py) / 64 over pixel coordinates (int64),
    from the edge functions: Z = sum w_i Z_i / area2, so dZ/dx = sum a_i Z_i / area2 per sub-pixel.
    Anchored at the bounding box's first pixel, so the rounding of the slopes costs at most half
    a unit per pixel of distance from there (and zC, integer, is exact modulo 2^32 on the SM)."""
    z = s.z.astype(np.float64)
    area = s.area2.astype(np.float64)
    scale = float(1 << DEPTH_FRACTION_BITS)
    za = np.rint(scale * SUBPIXEL * np.sum(s.a * z, axis=1) / area).astype(np.int64)
    zb = np.rint(scale * SUBPIXEL * np.sum(s.b * z, axis=1) / area).astype(np.int64)
    bx, by = s.x0, s.y0
    w = s.weights(np.arange(len(s)), bx, by).astype(np.float64)
    zq = np.rint(scale * np.sum(w * z, axis=1) / area).astype(np.int64)
    return za, zb, zq - za * bx - zb * by


def _u32(a) -> np.ndarray:
    return (np.asarray(a, dtype=np.int64) & 0xFFFFFFFF).astype(np.uint32)


def _f32_bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32).view(np.uint32)


class SMPipeline3D:
    """Drive ``vertex.asm`` and ``fragment.asm`` on ``gpu`` with DRAM bytes ``base .. base + size``
    as the 3-D work area (the Z-buffer first, then the stencil buffer when used, then the
    vertex arrays, set-up records and quads of one launch at a time)."""

    def __init__(self, gpu, base: int, size: int):
        if base % 128 or base < 0 or base + size > gpu.dram.size:
            raise ValueError("the 3-D work area is whole DRAM lines inside the DRAM")
        self.gpu = gpu
        self.base = int(base)
        self.size = int(size)
        self.vertex_kernel = load_kernel("vertex")
        self.fragment_kernel = load_kernel("fragment")
        self.last: SMFrame | None = None
        self.last_result = None          # the last launch's devices.sm.gpu.LaunchResult

    # ------------------------------------------------------------------ helpers
    def _launch(self, kernel, threads: int, params, counters: dict, stage: str) -> None:
        grid = -(-threads // BLOCK_THREADS)
        r = self.gpu.launch_kernel(kernel, grid, BLOCK_THREADS, params)
        self.last_result = r
        counters[f"{stage}_launches"] = counters.get(f"{stage}_launches", 0) + 1
        counters[f"{stage}_cycles"] = counters.get(f"{stage}_cycles", 0) + int(r.cycles)
        for k in ("issued", "thread_instructions", "dram_bytes"):
            counters[f"{stage}_{k}"] = counters.get(f"{stage}_{k}", 0) + int(r.counters.get(k, 0))

    def _write(self, addr: int, words: np.ndarray) -> None:
        w = np.ascontiguousarray(words, dtype=np.uint32).reshape(-1)
        if addr % 4 or addr + 4 * w.size > self.base + self.size:
            raise ValueError("3-D work data outside the work area")
        self.gpu.dram.words[addr // 4:addr // 4 + w.size] = w

    def _read(self, addr: int, n: int) -> np.ndarray:
        return self.gpu.dram.words[addr // 4:addr // 4 + n].copy()

    # ------------------------------------------------------------------ 1. vertex stage
    def vertex_stage(self, positions, normals, mv, mvp, lighting: Lighting, view, material, parallel: bool,
                     scratch: int, scratch_size: int, counters: dict) -> np.ndarray:
        """(N, 16) float64: clip xyzw, eye xyz, D rgb, S rgb, unit eye normal from ``vertex.asm``."""
        table, whole, frac = self.light_table(lighting, view, material)
        light_addr = scratch
        self._write(light_addr, table)
        area = scratch + LIGHT_TABLE_BYTES
        room = scratch + scratch_size - area
        per = 4 * (VERTEX_INPUTS + VERTEX_OUTPUTS)
        chunk = (room // per) // 32 * 32
        if chunk < 32:
            raise ValueError("no room in DRAM for the vertex stage")
        n = len(positions)
        out = np.zeros((n, VERTEX_OUTPUTS))
        ambient = material.ka * np.asarray(lighting.ambient, float)
        consts = np.zeros(49, dtype=np.uint32)
        consts[4] = int(parallel)
        consts[5] = len(lighting.lights)
        consts[6] = whole
        consts[7] = frac
        consts[8:24] = _f32_bits(mvp.reshape(-1))
        consts[24:36] = _f32_bits(mv[:3].reshape(-1))
        consts[36:45] = _f32_bits(normal_matrix(mv).reshape(-1))
        consts[45:48] = _f32_bits(ambient)
        consts[48] = light_addr
        for start in range(0, n, chunk):
            m = min(chunk, n - start)
            stride = -(-4 * m // 128) * 128
            inp, outp = area, area + VERTEX_INPUTS * stride
            data = np.zeros((VERTEX_INPUTS, stride // 4), dtype=np.uint32)
            data[0:3, :m] = _f32_bits(positions[start:start + m].T)
            data[3:6, :m] = _f32_bits(normals[start:start + m].T)
            self._write(inp, data)
            consts[0], consts[1], consts[2], consts[3] = m, inp, outp, stride
            self._launch(self.vertex_kernel, m, consts, counters, "vertex")
            res = self._read(outp, VERTEX_OUTPUTS * stride // 4).reshape(VERTEX_OUTPUTS, stride // 4)
            out[start:start + m] = res[:, :m].view(np.float32).T
        return out

    @staticmethod
    def light_table(lighting: Lighting, view, material):
        """(the lights' 16-word records, n's integer part, n's 8 fractional bits) for the kernels."""
        lights = lighting.eye_space(view)
        if len(lights) > MAX_LIGHTS:
            raise ValueError(f"at most {MAX_LIGHTS} lights")
        table = np.zeros((max(len(lights), 1), LIGHT_WORDS), dtype=np.uint32)
        spec = np.asarray(material.specular_colour, float)
        for i, (kind, vec, ip, att) in enumerate(lights):
            table[i, 0] = 0 if kind == "point" else 1
            table[i, 1:4] = _f32_bits(vec)
            table[i, 4:7] = _f32_bits(ip * material.kd)
            table[i, 7:10] = _f32_bits(ip * material.ks * spec)
            table[i, 10:13] = _f32_bits(att if att is not None else (1.0, 0.0, 0.0))
        n_exp = max(float(material.shininess), 0.0)
        whole = int(np.floor(n_exp))
        frac = int(np.rint((n_exp - whole) * 256))
        if frac == 256:
            whole, frac = whole + 1, 0
        return table, whole, frac

    # ------------------------------------------------------------------ the frame
    def render(self, mesh: Mesh, view, projection, width: int, height: int, lighting: Lighting | None = None,
               shading: str = "gouraud", target: ColourTarget | None = None, ops: FragmentOps | None = None,
               order: str = "submission", model=None, alpha=None, clear_depth: bool = True,
               clear_stencil: int | None = 0, cull: bool = True) -> SMFrame:
        """Render ``mesh`` into ``target`` (``width`` x ``height`` pixels), returning an ``SMFrame``.

        ``shading``: "flat", "gouraud" or "phong".  ``order``: "submission" (as given) or "painter" (the
        controller sorts the set-up triangles farthest first, the notes' depth sort; use it with
        depth function "always").  ``alpha``: per-face alpha (F,) or one value (default: the mesh's).
        ``cull``: the notes' back-face test (False: both sides drawn, as ``pipeline3d.render``'s).
        """
        if shading not in ("flat", "gouraud", "phong"):
            raise ValueError(f"the SM shades 'flat', 'gouraud' or 'phong', not {shading!r}")
        if order not in ("submission", "painter"):
            raise ValueError(f"unknown order {order!r}")
        ops = ops or FragmentOps()
        ops.check()
        if target is None:
            raise ValueError("no colour target")
        lighting = lighting if lighting is not None else Lighting()
        counters: dict = {}
        W, H = int(width), int(height)
        model = np.eye(4) if model is None else np.asarray(model, dtype=np.float64)
        view = np.asarray(view, dtype=np.float64)
        projection = np.asarray(projection, dtype=np.float64)
        mv = view @ model
        mvp = projection @ mv
        persp = is_perspective(projection)

        # DRAM: Z-buffer, stencil buffer, then scratch
        zbytes = -(-W * H * 4 // 128) * 128
        depth_base = self.base
        stencil_base = self.base + zbytes if ops.stencil is not None else None
        scratch = self.base + zbytes * (2 if ops.stencil is not None else 1)
        scratch_size = self.base + self.size - scratch
        if scratch_size < 64 * 1024:
            raise ValueError(f"the 3-D work area of {self.size} bytes is too small for a {W} x {H} frame")
        if clear_depth:
            self.gpu.dram.words[depth_base // 4:depth_base // 4 + W * H] = DEPTH_MAX
        if stencil_base is not None and clear_stencil is not None:
            self.gpu.dram.words[stencil_base // 4:stencil_base // 4 + W * H] = int(clear_stencil) & 0xFF

        # 1. the vertex stage on the SMs
        mat = mesh.material
        vs = self.vertex_stage(mesh.vertices, mesh.normals, mv, mvp, lighting, view, mat, not persp,
                               scratch, scratch_size, counters)
        clip, eye, lit, nrm = vs[:, 0:4], vs[:, 4:7], vs[:, 7:13], vs[:, 13:16]
        clip = apply_screen(clip, mesh.screen)          # a 2-D segment transformation, after projection
        counters["vertices_transformed"] = len(vs)

        # 2. primitive assembly and back-face culling on the controller
        f = mesh.faces
        counters["faces"] = len(f)
        back = back_faces(eye[f], persp) if cull else np.zeros(len(f), dtype=bool)
        counters["back_faces_culled"] = int(back.sum())
        face_ids = np.flatnonzero(~back)
        od = mesh.colours[face_ids]
        if shading == "gouraud":
            corner = lit[f[face_ids]]                                   # (T, 3, 6)
            colours = np.clip(od[:, None] * corner[..., 0:3] + corner[..., 3:6], 0.0, 1.0)
        elif shading == "phong":                                        # lit at each fragment
            colours = np.repeat(od[:, None], 3, axis=1)
        else:
            tri = mesh.vertices[f[face_ids]]
            centroid = tri.mean(axis=1)
            fn = -notes_normals(tri[:, 0], tri[:, 1], tri[:, 2])
            fl = self.vertex_stage(centroid, fn, mv, mvp, lighting, view, mat, not persp, scratch, scratch_size,
                                   counters)[:, 7:13] if len(face_ids) else np.zeros((0, 6))
            colours = np.repeat(np.clip(od * fl[:, 0:3] + fl[:, 3:6], 0.0, 1.0)[:, None], 3, axis=1)
        a = np.broadcast_to(np.asarray(mesh.alpha if alpha is None else alpha, float), (len(f),))[face_ids]
        attrs = np.concatenate([clip[f[face_ids]], colours, np.repeat(a[:, None, None], 3, axis=1),
                                eye[f[face_ids]], nrm[f[face_ids]]], axis=2)

        # clipping against the view volume (guard band: 32-bit edge functions), the viewport
        g = guard_band(W, H)
        planes = view_volume_planes(1.0 + 2.0 * g / W, 1.0 + 2.0 * g / H)
        attrs, tri_face = clip_triangles(attrs, face_ids, planes, counters)
        window = viewport(attrs[..., :4], W, H) if len(attrs) else np.zeros((0, 3, 3))

        # 3. set-up
        s, corder, kept = setup(window, W, H)
        attrs = attrs[kept[:, None], corder]
        tri_face = tri_face[kept]
        if order == "painter" and len(s):
            far, near = s.z.max(axis=1), s.z.min(axis=1)
            o = np.lexsort((np.arange(len(s)), -near, -far))
            s = _reorder(s, o)
            attrs, tri_face = attrs[o], tri_face[o]
            counters["depth_sort_keys"] = len(o)
        counters["triangles_set_up"] = len(s)
        records = self.records(s, attrs, phong=shading == "phong")
        frame = SMFrame(s, tri_face, records, attrs[..., 4:7], attrs[..., 3], clip, eye, lit, nrm, counters,
                        depth_base, stencil_base, W, H)

        # 4. binning and 5. the fragment stage
        consts = self.fragment_constants(target, W, H, ops, depth_base, stencil_base)
        if shading == "phong":
            table, whole, frac = self.light_table(lighting, view, mat)
            self._write(scratch, table)
            consts[26], consts[27], consts[28], consts[29], consts[30] = 1, scratch, len(lighting.lights), whole, frac
            consts[31:34] = _f32_bits(mat.ka * np.asarray(lighting.ambient, float)).astype(np.int64)
            consts[34] = int(not persp)
            consts[35] = 8
            consts[25] = 0                             # Phong's lighting comes after the fast path's branch
        self.fragment_stage(s, records, consts, scratch + LIGHT_TABLE_BYTES, scratch_size - LIGHT_TABLE_BYTES,
                            counters)
        self.last = frame
        return frame

    def records(self, s: Setup, attrs: np.ndarray, phong: bool = False) -> np.ndarray:
        """(T, 16) uint32 set-up records of ``fragment.asm`` ((T, 64) with Phong's attributes)."""
        T = len(s)
        rec = np.zeros((T, PHONG_RECORD_WORDS if phong else RECORD_WORDS), dtype=np.uint32)
        if T == 0:
            return rec
        tl = s.top_left.astype(np.int64)
        half = SUBPIXEL // 2
        if max(np.abs(s.a).max(), np.abs(s.b).max()) >= 1 << 15:
            raise ValueError("an edge longer than the 16-bit edge coefficients (outside the guard band)")
        C = s.c + half * s.a + half * s.b + tl - 1
        for i in range(3):
            rec[:, 2 * i] = _u32((s.a[:, i] & 0xFFFF) | (s.b[:, i] << 16))
            rec[:, 2 * i + 1] = _u32(C[:, i])
        za, zb, zc = depth_planes(s)
        rec[:, 6], rec[:, 7], rec[:, 8] = _u32(za), _u32(zb), _u32(zc)
        rec[:, 9:12] = _f32_bits(1.0 / attrs[..., 3])
        c8 = np.rint(np.clip(attrs[..., 4:8], 0.0, 1.0) * 255).astype(np.uint32)       # (T, 3, 4) RGBA
        rec[:, 12:15] = c8[..., 0] | c8[..., 1] << 8 | c8[..., 2] << 16 | c8[..., 3] << 24
        if phong:
            rec[:, 16:25] = _f32_bits(attrs[..., 8:11].reshape(T, 9))                 # eye positions
            rec[:, 25:34] = _f32_bits(attrs[..., 11:14].reshape(T, 9))                # eye normals
        return rec

    @staticmethod
    def edge_functions(records: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) int64 (T, 3) of the records: w_i = A_i px + B_i py + C_i over pixel coordinates."""
        r = records.astype(np.int64)
        packed = r[:, 0:6:2]
        a = ((packed & 0xFFFF) ^ 0x8000) - 0x8000
        b = ((packed >> 16) ^ 0x8000) - 0x8000
        c = r[:, 1:6:2]
        return SUBPIXEL * a, SUBPIXEL * b, np.where(c >= 1 << 31, c - (1 << 32), c)

    def fragment_constants(self, target: ColourTarget, W: int, H: int, ops: FragmentOps, depth_base: int,
                           stencil_base) -> np.ndarray:
        c = np.zeros(36, dtype=np.int64)
        c[35] = 6                                      # log2 of a record's bytes (Phong: 8)
        c[3], c[4], c[5] = target.base, target.stride, FORMATS.index(target.format)
        c[6], c[7] = depth_base, 4 * W
        x0, y0, x1, y1 = 0, 0, W, H
        if ops.scissor is not None:
            sx, sy, sw, sh = (int(v) for v in ops.scissor)
            x0, y0, x1, y1 = max(0, sx), max(0, sy), min(W, sx + max(sw, 0)), min(H, sy + max(sh, 0))
        c[8], c[9], c[10], c[11] = x0, x1 - 1, y0, y1 - 1          # first and last column and row
        flags = DEPTH_WRITE if ops.depth_write else 0
        if ops.alpha_test is not None:
            flags |= ALPHA_TEST
            c[14] = FUNCS[ops.alpha_test[0]]
            c[15] = int(_f32_bits(np.float32(ops.alpha_test[1])))
        if ops.stencil is not None:
            st = ops.stencil
            flags |= STENCIL_TEST
            c[16], c[17], c[18], c[19] = FUNCS[st.func], st.ref & 0xFF, st.mask & 0xFF, st.write_mask & 0xFF
            c[20], c[21], c[22] = (STENCIL_OPS.index(o) for o in (st.fail, st.depth_fail, st.depth_pass))
            c[23], c[24] = stencil_base, 4 * W
        if ops.alpha_test is None and ops.stencil is None:
            flags |= EARLY
        if ops.blend:
            flags |= BLEND
        c[12], c[13] = flags, FUNCS[ops.depth_func]
        c[25] = int(flags & (EARLY | BLEND) == EARLY and target.format == "332")
        return c

    def fragment_stage(self, s: Setup, records: np.ndarray, consts: np.ndarray, scratch: int, scratch_size: int,
                       counters: dict) -> None:
        T = len(s)
        if T == 0:
            return
        # triangles in chunks whose records fit in half the scratch area and whose candidate
        # quads stay bounded; chunks go in submission order, each one's launches before the next's
        qx0, qx1 = s.x0 // 2, s.x1 // 2
        qy0, qy1 = s.y0 // 2, s.y1 // 2
        cand = np.maximum(qx1 - qx0 + 1, 0) * np.maximum(qy1 - qy0 + 1, 0)
        max_tris = max(1, min(MAX_CHUNK_TRIANGLES, (scratch_size // 2) // (4 * records.shape[1]) - 1))
        rec_base = scratch
        quad_base = -(-(scratch + scratch_size // 2) // 128) * 128
        quad_room = (scratch + scratch_size - quad_base) // 4 // 32 * 32 - 32
        ends = np.cumsum(cand)
        start = 0
        while start < T:
            base = ends[start - 1] if start else 0
            stop = int(np.searchsorted(ends, base + (1 << 20), side="right"))
            stop = min(max(stop, start + 1), start + max_tris, T)
            self._chunk(s, records, consts, start, stop, rec_base, quad_base, quad_room, counters)
            start = stop

    def _chunk(self, s, records, consts, start, stop, rec_base, quad_base, quad_room, counters) -> None:
        tris = np.arange(start, stop)
        qx0, qy0 = s.x0[tris] // 2, s.y0[tris] // 2
        nqx = np.maximum(s.x1[tris] // 2 - qx0 + 1, 0)
        nqy = np.maximum(s.y1[tris] // 2 - qy0 + 1, 0)
        cnt = nqx * nqy
        n = int(cnt.sum())
        if n == 0:
            return
        local = np.repeat(np.arange(len(tris)), cnt)
        off = np.arange(n) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        qx = qx0[local] + off % nqx[local]
        qy = qy0[local] + off // nqx[local]
        # the rasteriser's quad test: a quad goes to the SMs when one of its four samples is
        # inside all three edges (the kernel tests each sample again: its lanes' coverage)
        EA, EB, EC = self.edge_functions(records[start:stop])
        keep = np.zeros(n, dtype=bool)
        for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):
            px, py = 2 * qx + dx, 2 * qy + dy
            inside = np.ones(n, dtype=bool)
            for i in range(3):
                inside &= EA[local, i] * px + EB[local, i] * py + EC[local, i] >= 0
            keep |= inside
        local, qx, qy = local[keep], qx[keep], qy[keep]
        counters["quads_tested"] = counters.get("quads_tested", 0) + n
        counters["quads"] = counters.get("quads", 0) + len(local)
        if not len(local):
            return
        # the k-th triangle touching a quad goes to launch k
        key = qy * (1 << 16) + qx
        o = np.argsort(key, kind="stable")
        ks = key[o]
        head = np.ones(len(ks), dtype=bool)
        head[1:] = ks[1:] != ks[:-1]
        first = np.maximum.accumulate(np.where(head, np.arange(len(ks)), 0))
        rank = np.empty(len(ks), dtype=np.int64)
        rank[o] = np.arange(len(ks)) - first
        by = np.lexsort((np.arange(len(rank)), rank))
        rank, local, qx, qy = rank[by], local[by], qx[by], qy[by]
        null_record = np.zeros((1, records.shape[1]), dtype=np.uint32)
        null_record[0, 1:6:2] = NULL_C
        self._write(rec_base, np.concatenate([records[start:stop], null_record]))
        null = stop - start
        consts = consts.copy()
        consts[1], consts[2] = quad_base, rec_base
        bounds = np.flatnonzero(np.diff(rank)) + 1
        for a, b in zip(np.concatenate([[0], bounds]), np.concatenate([bounds, [len(rank)]])):
            for c0 in range(int(a), int(b), quad_room):
                c1 = min(int(b), c0 + quad_room)
                q = (local[c0:c1] << 20) | (qy[c0:c1] << 10) | qx[c0:c1]
                # whole blocks: the rest of the last one are quads of the null triangle
                pad = -len(q) % (BLOCK_THREADS // 4)
                q = np.concatenate([q, np.full(pad, null << 20, dtype=np.int64)])
                self._write(quad_base, q)
                consts[0] = 4 * len(q)
                self._launch(self.fragment_kernel, 4 * len(q), consts, counters, "fragment")
        counters["lanes"] = counters.get("lanes", 0) + 4 * len(rank)

    # ------------------------------------------------------------------ read-back (tests, tools)
    def depth(self, frame: SMFrame) -> np.ndarray:
        return self._read(frame.depth_base, frame.width * frame.height).astype(np.int64).reshape(
            frame.height, frame.width)

    def stencil(self, frame: SMFrame) -> np.ndarray:
        return (self._read(frame.stencil_base, frame.width * frame.height) & 0xFF).astype(np.int64).reshape(
            frame.height, frame.width)


def _reorder(s: Setup, o: np.ndarray) -> Setup:
    return Setup(s.x[o], s.y[o], s.z[o], s.area2[o], s.a[o], s.b[o], s.c[o], s.top_left[o], s.x0[o], s.x1[o],
                 s.y0[o], s.y1[o], s.width, s.height)
