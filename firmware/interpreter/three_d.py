"""The interpreter's 3-D functions (issue 13): the workstation's 3-D state and the meshes of its segments.

The host sends the 3-D state of one workstation (SET VIEW MATRIX, SET PROJECTION, SET LIGHT,
SET MATERIAL, SET SHADING, SET HIDDEN SURFACE METHOD) and MESH, an output primitive that goes
into the open segment (or the unsegmented area), like a polyline.  What a mesh becomes depends
on the display hardware:

* a **raster-family** board (its firmware a ``RasterWorkstation``: raster, shadow-mask, gpu)
  keeps the mesh here, by segment, and renders the meshes of every visible segment with
  ``firmware.pipeline3d`` into the frame buffer each time the picture is regenerated, after the
  2-D pass and before the swap (``RasterWorkstation.scene3d``).  The 3-D state in force at the
  regeneration applies (as a GKS-3D view representation: changing it regenerates the picture).
  The picture goes on the workstation viewport's square of pixels; only pixels a mesh covers
  are written.  On an 8-bit frame buffer the pixels are 3-3-2 colour indices
  (``Frame.colour_index``) and, while any mesh is shown, the colour table holds the 3-3-2
  palette (``palette_332``); when the last mesh goes the table gets the 2-D colours back;
* a **vector** board (random-scan, beam-penetration, storage tube, and a bare store) has no
  pixels: the mesh becomes its visible edges (``pipeline3d.hidden_line``: back faces culled,
  edges clipped against nearer faces) as MOVE_ABS/LINE_ABS words in the segment, with the view
  and projection in force when the MESH arrives, in the polyline colour and the intensity.

On the **gpu** board (its renderer an ``SMRenderer``) the meshes go through ``firmware.sm.pipeline3d``:
the vertex and fragment stages run as SIMT kernels on the board's SMs, straight into the draw
buffer in their DRAM (the Z-buffer after the 2-D work items), set-up and binning on the
controller, for flat, Gouraud and Phong shading with the Z-buffer, back-face removal alone (depth
test off, submission order) or painter's (the controller's depth sort, depth test off).
Warnock's method has no kernel: its frames are the controller's, as on ``raster``.
``sm_frame3d`` is the last SM frame (its cycles and counters), ``last_frame3d`` stays None then.

Either way delete, rename and visibility of the segment apply as for any segment: the raster's
meshes follow the segment store's events; the vector's are the segment's own words.  A segment
transformation (2-D) moves a raster's meshes as it moves the segment's 2-D output: its matrix on
the picture's projected NDC (``screen_matrix``) is applied to the clip coordinates after
projection (``pipeline3d.apply_screen``); MESH's own matrix (``Mesh.placement``, from COPY and
INSERT SEGMENT) first.  SET SCISSOR .. SET DEPTH TEST (the per-fragment operations) are the gpu
board's fragment kernel's: elsewhere, and under Warnock's method, anything but their defaults is
error 904 and nothing changes.  The 3-3-2 palette goes when the last mesh does, each entry back
as the host last set it (``_restore_palette``).
"""
from __future__ import annotations

import numpy as np

from firmware import protocol as P
from firmware.displaycode import DisplayCode
from firmware.gks_errors import GKSError
from firmware.interpreter.primitives import _Registers
from firmware.pipeline3d import DistantLight, Lighting, Material, Mesh, PointLight, frustum, ortho, render
from firmware.pipeline3d.hidden_line import hidden_lines
from firmware.pipeline3d.pipeline import palette_332
from firmware.protocol.functions import (
    COMPARISON_NAMES, HIDDEN_SURFACE_NAMES, LIGHT_AMBIENT, LIGHT_DISTANT, LIGHT_OFF, LIGHT_POINT, PERSPECTIVE,
    SHADING_NAMES, STENCIL_OP_NAMES,
)
from firmware.scan_convert.primitives import SCREEN_UNITS
from firmware.scan_convert.renderer import RasterWorkstation
from firmware.segments import UNSEGMENTED

F = P.FunctionId
DEFAULT_COLOUR = (0.8, 0.8, 0.8)          # pipeline3d.Mesh's default object colour
NO_FRAGMENT_OPS = 904                     # Afterglow: this 3-D pipeline has no such per-fragment operation


def decode_mesh(vertices: bytes, faces, colours: bytes, normals: bytes) -> Mesh:
    """MESH's arguments (checked by the table's rules) -> a ``pipeline3d.Mesh``: colours RGB (3
    bytes each) or RGBA (4), one for the mesh or one per face."""
    v = np.frombuffer(bytes(vertices), dtype="<f4").reshape(-1, 3).astype(np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    width = 4 if len(colours) in (4, 4 * len(f)) else 3
    c = np.frombuffer(bytes(colours), dtype=np.uint8).reshape(-1, width).astype(np.float64) / 255.0
    n = np.frombuffer(bytes(normals), dtype="<f4").reshape(-1, 3).astype(np.float64) if normals else None
    rgb = DEFAULT_COLOUR if len(c) == 0 else (c[0, :3] if len(c) == 1 else c[:, :3])
    alpha = 1.0 if width == 3 else (c[0, 3] if len(c) == 1 else c[:, 3])
    return Mesh(v, f, normals=n, colours=rgb, alpha=alpha)


def join_meshes(meshes: list[Mesh], screens: list | None = None) -> Mesh:
    """Several meshes as one (their faces in order), so one hidden-surface pass sees them all;
    ``screens``: each mesh's 2 x 3 matrix (projected NDC) or None (its segment is not moved)."""
    screens = screens or [None] * len(meshes)
    if len(meshes) == 1 and screens[0] is None:
        return meshes[0]
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    screen = None
    if any(sc is not None for sc in screens):
        screen = np.concatenate([np.broadcast_to(IDENTITY_SCREEN if sc is None else sc, (len(m.vertices), 2, 3))
                                 for m, sc in zip(meshes, screens)])
    return Mesh(np.concatenate([m.vertices for m in meshes]),
                np.concatenate([m.faces + o for m, o in zip(meshes, offsets)]),
                normals=np.concatenate([m.normals for m in meshes]),
                colours=np.concatenate([m.colours for m in meshes]),
                alpha=np.concatenate([m.alpha for m in meshes]), screen=screen)


IDENTITY_SCREEN = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
HALF_SCREEN = SCREEN_UNITS / 2.0     # the 3-D picture's NDC -1..1 spans the screen's 0..1024 units


def compose(outer, inner) -> np.ndarray:
    """2 x 3 matrices: ``inner`` first, then ``outer`` (``inner`` None: the identity)."""
    if inner is None:
        return np.asarray(outer, dtype=np.float64).reshape(2, 3)
    a = np.vstack([np.asarray(outer, dtype=np.float64).reshape(2, 3), [0.0, 0.0, 1.0]])
    b = np.vstack([np.asarray(inner, dtype=np.float64).reshape(2, 3), [0.0, 0.0, 1.0]])
    return (a @ b)[:2]


def screen_matrix(transform) -> np.ndarray | None:
    """A segment transformation (2 x 3, screen units, y up) as the matrix on the 3-D picture's
    projected NDC (x, y in -1..1 over the viewport square: u = 512 (x + 1)), None for the identity:
    S^-1 M S, so a mesh moves on the screen as the segment's 2-D output does."""
    m = np.asarray(transform, dtype=np.float64).reshape(2, 3)
    if np.array_equal(m, IDENTITY_SCREEN):
        return None
    out = m.copy()
    out[:, 2] = m[:, 0] + m[:, 1] - 1.0 + m[:, 2] / HALF_SCREEN
    return out


class ThreeD:
    """The interpreter's 3-D state and MESH (a mixin of ``Interpreter``)."""

    def init_three_d(self) -> None:
        """Called once by ``Interpreter.__init__``: find the raster firmware, follow the store."""
        fw = self.machine.firmware if self.machine is not None else None
        self._raster3d: RasterWorkstation | None = fw if isinstance(fw, RasterWorkstation) else None
        self.meshes: dict[int, list[Mesh]] = {}           # segment name -> its meshes (raster family)
        self._palette_loaded: list | bool = False      # the colour table saved while 3-3-2 is loaded
        self.last_frame3d = None
        self.sm_frame3d = None
        self.sm_refused3d = None                         # why the SMs did not draw the last frame
        self._sm3d = None                                # firmware.sm.pipeline3d.SMPipeline3D (gpu board)
        # the gpu board: its fragment kernel performs the per-fragment operations (SET SCISSOR ..)
        self.has_fragment_ops = (self._raster3d is not None
                                 and getattr(self._raster3d.renderer, "gpu", None) is not None)
        if self._raster3d is not None:
            self._raster3d.scene3d = self._draw_meshes
        self.store.listeners.append(self._segment_event_3d)

    def reset_three_d(self) -> None:
        """The 3-D defaults: identity view, parallel projection of the cube [-1, 1]^3, no lights
        (white ambient), pipeline3d's material, Gouraud shading, the Z-buffer."""
        self.view3d = np.eye(4)
        self.projection3d = ortho(-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)
        self.lights3d: dict[int, tuple] = {}
        self.material3d = Material()
        self.shading3d = "gouraud"
        self.method3d = "zbuffer"
        self.reset_fragment_ops()
        self._picture_changed_3d()

    def reset_fragment_ops(self) -> None:
        """OpenGL's defaults: no scissor, alpha test ALWAYS, no stencil, no blend, depth LESS with writes."""
        self.scissor3d: tuple | None = None               # (x0, y0, x1, y1) in the picture's unit square
        self.alpha_test3d = ("always", 0.0)
        self.stencil3d = None                             # firmware.sm.pipeline3d.StencilTest or None
        self.blend3d = False
        self.depth_test3d = ("less", True)

    def fragment_ops_default(self) -> bool:
        return (self.scissor3d is None and self.alpha_test3d[0] == "always" and self.stencil3d is None
                and not self.blend3d and self.depth_test3d == ("less", True))

    def configure_3d(self, view=None, projection=None, lights: dict | None = None, shading: str | None = None,
                     method: str | None = None) -> None:
        """The 3-D state set in the firmware itself (the demo; a host uses the SET functions):
        ``lights`` maps a light number to (kind "ambient" | "point" | "distant", xyz, rgb)."""
        kinds = {"ambient": LIGHT_AMBIENT, "point": LIGHT_POINT, "distant": LIGHT_DISTANT}
        if view is not None:
            self.view3d = np.asarray(view, dtype=np.float64).reshape(4, 4)
        if projection is not None:
            self.projection3d = np.asarray(projection, dtype=np.float64).reshape(4, 4)
        if lights is not None:
            self.lights3d = {int(k): (kinds[kind], tuple(xyz), tuple(rgb)) for k, (kind, xyz, rgb) in lights.items()}
        if shading is not None:
            self.shading3d = SHADING_NAMES[SHADING_NAMES.index(shading)]
        if method is not None:
            self.method3d = HIDDEN_SURFACE_NAMES[HIDDEN_SURFACE_NAMES.index(method)]
        self._picture_changed_3d()

    def three_d_handlers(self) -> dict:
        return {F.SET_VIEW_MATRIX: self._set_view_matrix, F.SET_PROJECTION: self._set_projection,
                F.MESH: self._mesh, F.SET_LIGHT: self._set_light, F.SET_MATERIAL: self._set_material,
                F.SET_SHADING: self._set_shading, F.SET_HIDDEN_SURFACE_METHOD: self._set_hidden_surface_method,
                F.SET_SCISSOR: self._set_scissor, F.SET_ALPHA_TEST: self._set_alpha_test,
                F.SET_STENCIL: self._set_stencil, F.SET_BLEND: self._set_blend,
                F.SET_DEPTH_TEST: self._set_depth_test,
                F.SET_COLOUR_REPRESENTATION: self._set_colour_representation_3d}

    # ------------------------------------------------------------------ state
    def _picture_changed_3d(self) -> None:
        if getattr(self, "_raster3d", None) is not None and self.meshes:
            self._raster3d.dirty.append("3d")

    def _set_view_matrix(self, ws_id: int, *m: float) -> None:
        self.view3d = np.asarray(m, dtype=np.float64).reshape(4, 4)
        self._picture_changed_3d()

    def _set_projection(self, ws_id: int, kind: int, left, right, bottom, top, near, far) -> None:
        make = frustum if kind == PERSPECTIVE else ortho
        self.projection3d = make(left, right, bottom, top, near, far)
        self._picture_changed_3d()

    def _set_light(self, ws_id: int, index: int, kind: int, x, y, z, r, g, b) -> None:
        if kind == LIGHT_OFF:
            self.lights3d.pop(index, None)
        else:
            self.lights3d[index] = (kind, (x, y, z), (r, g, b))
        self._picture_changed_3d()

    def _set_material(self, ws_id: int, ka, kd, ks, shininess) -> None:
        self.material3d = Material(ka, kd, ks, shininess)
        self._picture_changed_3d()

    def _set_shading(self, ws_id: int, shading: int) -> None:
        self.shading3d = SHADING_NAMES[shading]
        self._picture_changed_3d()

    def _set_hidden_surface_method(self, ws_id: int, method: int) -> None:
        name = HIDDEN_SURFACE_NAMES[method]
        if name == "warnock" and not self.fragment_ops_default():
            raise GKSError(NO_FRAGMENT_OPS, F.SET_HIDDEN_SURFACE_METHOD.title,
                           "Warnock's method runs on the controller, which has no per-fragment operations: "
                           "set them back to their defaults first")
        self.method3d = name
        self._picture_changed_3d()

    # ------------------------------------------------------------------ per-fragment operations
    def _fragment_op(self, fid, default: bool, apply) -> None:
        """Set one per-fragment operation: only the gpu board's fragment kernel has them (and not
        under Warnock's method, the controller's); elsewhere anything but the default is 904 and
        nothing changes."""
        if not default:
            where = None
            if not self.has_fragment_ops:
                where = "this workstation's 3-D pictures are drawn by its controller, not a fragment kernel"
            elif self.method3d == "warnock":
                where = "Warnock's method runs on the controller: choose ZBUFFER, BACKFACE or PAINTER first"
            if where is not None:
                raise GKSError(NO_FRAGMENT_OPS, fid.title, where)
        apply()
        self._picture_changed_3d()

    def _set_scissor(self, ws_id: int, on: int, x0, y0, x1, y1) -> None:
        box = (float(x0), float(y0), float(x1), float(y1)) if on else None
        self._fragment_op(F.SET_SCISSOR, box is None, lambda: setattr(self, "scissor3d", box))

    def _set_alpha_test(self, ws_id: int, func: int, ref) -> None:
        test = (COMPARISON_NAMES[func], float(ref))
        self._fragment_op(F.SET_ALPHA_TEST, test[0] == "always", lambda: setattr(self, "alpha_test3d", test))

    def _set_stencil(self, ws_id: int, on: int, func: int, ref: int, mask: int, write_mask: int, fail: int,
                     depth_fail: int, depth_pass: int) -> None:
        from firmware.sm.pipeline3d import StencilTest

        test = StencilTest(COMPARISON_NAMES[func], ref, mask, write_mask, STENCIL_OP_NAMES[fail],
                           STENCIL_OP_NAMES[depth_fail], STENCIL_OP_NAMES[depth_pass]) if on else None
        self._fragment_op(F.SET_STENCIL, test is None, lambda: setattr(self, "stencil3d", test))

    def _set_blend(self, ws_id: int, on: int) -> None:
        self._fragment_op(F.SET_BLEND, not on, lambda: setattr(self, "blend3d", bool(on)))

    def _set_depth_test(self, ws_id: int, func: int, write: int) -> None:
        test = (COMPARISON_NAMES[func], bool(write))
        self._fragment_op(F.SET_DEPTH_TEST, test == ("less", True), lambda: setattr(self, "depth_test3d", test))

    def fragment_ops(self, side: int, clip_box: tuple):
        """This workstation's per-fragment state as ``firmware.sm.pipeline3d.FragmentOps`` for a
        picture ``side`` pixels square; ``clip_box`` (x, y, w, h): the part of it inside the buffer."""
        from firmware.sm.pipeline3d import FragmentOps

        x, y, w, h = clip_box
        if self.scissor3d is not None:            # the unit square, y up -> pixels, row 0 at the top
            x0, y0, x1, y1 = self.scissor3d
            c0, c1 = int(round(x0 * side)), int(round(x1 * side))
            r0, r1 = int(round((1.0 - y1) * side)), int(round((1.0 - y0) * side))
            nx0, ny0 = max(x, c0), max(y, r0)
            nx1, ny1 = min(x + w, c1), min(y + h, r1)
            x, y, w, h = nx0, ny0, max(nx1 - nx0, 0), max(ny1 - ny0, 0)
        ops = FragmentOps(scissor=(x, y, w, h), blend=self.blend3d, stencil=self.stencil3d,
                          alpha_test=None if self.alpha_test3d[0] == "always" else self.alpha_test3d)
        ops.depth_func, ops.depth_write = self.depth_test3d
        return ops

    def _set_colour_representation_3d(self, ws_id: int, index: int, r, g, b) -> None:
        """SET COLOUR REPRESENTATION: the host's colour table as ever; while the 3-3-2 palette is
        loaded for a 3-D picture the frame buffer's entry keeps its 3-3-2 colour, and the host's
        colour shows when the picture goes (``_restore_palette``)."""
        self._set_colour_representation(ws_id, index, r, g, b)
        fb = self.description.framebuffer
        if self._palette_loaded is not False and fb is not None:
            fb.set_colour_representation(index, *palette_332()[index])

    def lighting3d(self) -> Lighting:
        """The lights as ``pipeline3d.Lighting`` (light numbers in order; the AMBIENT lights' sum is
        the ambient intensity, white when none is set)."""
        ambient = np.zeros(3)
        lights, any_ambient = [], False
        for index in sorted(self.lights3d):
            kind, xyz, rgb = self.lights3d[index]
            if kind == LIGHT_AMBIENT:
                ambient += rgb
                any_ambient = True
            elif kind == LIGHT_POINT:
                lights.append(PointLight(tuple(xyz), tuple(rgb)))
            elif kind == LIGHT_DISTANT:
                lights.append(DistantLight(tuple(xyz), tuple(rgb)))
        return Lighting(ambient=tuple(np.minimum(ambient, 1.0)) if any_ambient else (1.0, 1.0, 1.0),
                        lights=lights)

    # ------------------------------------------------------------------ MESH
    def _mesh(self, vertices: bytes, faces, colours: bytes, normals: bytes, *matrix: float) -> None:
        fn = F.MESH.title
        if self.refused_segment is not None:
            raise GKSError(301, fn, f"segment {self.refused_segment} could not be stored (segment storage full)")
        mesh = decode_mesh(vertices, faces, colours, normals)
        units = self.matrix_to_units(matrix)
        mesh.placement = None if np.allclose(units, IDENTITY_SCREEN, rtol=0, atol=1e-9) else units
        self.store_mesh(mesh, fn)

    def store_mesh(self, mesh: Mesh, fn: str = "MESH") -> None:
        """A (checked) mesh into the open segment or the unsegmented area, as this board shows meshes
        (``mesh.placement``: a 2 x 3 matrix in screen units that moves its projected picture first)."""
        target = self.store.open_segment if self.store.open_segment is not None else UNSEGMENTED
        if self._raster3d is not None:
            self.meshes.setdefault(target, []).append(mesh)
            self._raster3d.dirty.append("mesh")
            return
        lines = hidden_lines(mesh.vertices, mesh.faces, self.view3d, self.projection3d)
        if mesh.placement is not None:                # moved like the segment's 2-D points (then clipped)
            m = np.asarray(mesh.placement, dtype=np.float64)
            lines = [p @ m[:, :2].T + m[:, 2] for p in lines]
        code = DisplayCode().set_intensity(self.intensity).set_colour(self.polyline_colour)
        for line in lines:
            code.polyline(line)
        self.store.append(code.words(), fn)       # checks before it writes: 301 stores nothing
        self._registers[target] = _Registers()    # the line style it left is the code's own

    def _segment_event_3d(self, event: str, **details) -> None:
        if event == "delete":
            self.meshes.pop(details["name"], None)
        elif event == "rename":
            moved = self.meshes.pop(details["old"], None)
            if moved is not None:
                self.meshes[details["new"]] = moved
        elif event == "clear":
            self.meshes.clear()

    # ------------------------------------------------------------------ raster regeneration
    def visible_meshes(self, screens: list | None = None) -> list[Mesh]:
        """The meshes shown, in refresh order (the unsegmented area, then segments by priority);
        ``screens``, when given, gets each one's segment transformation (``screen_matrix``)."""
        store = self.store
        shown = []
        for name, meshes in self.meshes.items():
            if name == UNSEGMENTED:
                shown.append(((-1.0, 0), meshes, IDENTITY_SCREEN))
            else:
                e = store.segment(name)
                if e.visible:
                    shown.append(((e.priority, e.start), meshes, np.asarray(e.transform, dtype=np.float64)))
        shown.sort(key=lambda item: item[0])
        if screens is not None:
            screens[:] = [screen_matrix(compose(segment, m.placement)) for _, meshes, segment in shown for m in meshes]
        return [m for _, meshes, _ in shown for m in meshes]

    def _joined_visible(self) -> Mesh | None:
        screens: list = []
        meshes = self.visible_meshes(screens)
        if not meshes:
            return None
        mesh = join_meshes(meshes, screens)
        if mesh is meshes[0]:
            mesh = Mesh(mesh.vertices, mesh.faces, normals=mesh.normals, colours=mesh.colours, alpha=mesh.alpha,
                        screen=mesh.screen)
        mesh.material = self.material3d
        return mesh

    def render_meshes(self, width: int, height: int):
        """The visible meshes with this workstation's 3-D state, as a ``pipeline3d.Frame`` (None: no mesh)."""
        mesh = self._joined_visible()
        if mesh is None:
            return None
        mesh.material = self.material3d
        return render(mesh, self.view3d, self.projection3d, width, height, self.lighting3d(),
                      shading=self.shading3d, method=self.method3d)

    def on_the_sm(self, renderer) -> bool:
        """Whether this frame's meshes run as kernels on the SMs (the gpu board, a kernel for the
        shading and the method)."""
        return (getattr(renderer, "gpu", None) is not None and self.shading3d in ("flat", "gouraud", "phong")
                and self.method3d in ("zbuffer", "backface", "painter"))

    def _draw_meshes_sm(self, renderer, col0: int, row0: int, side: int) -> bool:
        """The visible meshes through the SMs into the draw buffer; False when there is none."""
        from firmware.sm.pipeline3d import ColourTarget, SMPipeline3D

        mesh = self._joined_visible()
        if mesh is None:
            return False
        fb = renderer.fb
        if self._sm3d is None or self._sm3d.gpu is not renderer.gpu:
            base = -(-renderer.work_base // 128) * 128
            self._sm3d = SMPipeline3D(renderer.gpu, base, renderer.gpu.dram.size - base)
        # the square of the viewport inside the buffer (a viewport reaching past it is clipped
        # by the scissor: the kernels write only pixels of the buffer)
        x0, y0 = max(col0, 0), max(row0, 0)
        x1, y1 = min(col0 + side, fb.width), min(row0 + side, fb.height)
        base = fb.base_addresses[fb._buffer(None)] + row0 * fb.stride_bytes + col0
        ops = self.fragment_ops(side, (x0 - col0, y0 - row0, x1 - x0, y1 - y0))
        order = "submission"
        if self.method3d != "zbuffer":
            ops.depth_func, ops.depth_write = "always", False
            order = "painter" if self.method3d == "painter" else "submission"
        self.sm_frame3d = self._sm3d.render(mesh, self.view3d, self.projection3d, side, side, self.lighting3d(),
                                            shading=self.shading3d, target=ColourTarget(base, fb.stride_bytes),
                                            ops=ops, order=order)
        fb.memory.touch()
        # the board's SM counters (launches, cycles, the last launch's stalls) include the 3-D
        # picture's kernels, so the window shows them live
        c = self.sm_frame3d.counters
        renderer.launches += c.get("vertex_launches", 0) + c.get("fragment_launches", 0)
        renderer.kernel_cycles += self.sm_frame3d.cycles
        if self._sm3d.last_result is not None:
            renderer.last_launch = self._sm3d.last_result
        return True

    def _draw_meshes(self, renderer) -> None:
        """``RasterWorkstation.scene3d``: after the 2-D pass, into the same draw buffer."""
        fb = renderer.fb
        col0, row0, side_w, side_h = ((0, 0, fb.width, fb.height) if renderer.viewport is None
                                      else (renderer.viewport[0], renderer.viewport[1],
                                            renderer.viewport[2], renderer.viewport[2]))
        self.sm_refused3d = None
        shown = None
        if self.on_the_sm(renderer) and fb.bits_per_pixel == 8 and side_w == side_h:
            self.last_frame3d = None
            try:
                shown = self._draw_meshes_sm(renderer, col0, row0, side_w)
            except ValueError as err:          # the work area or the 32-bit limits: the controller draws it
                self.sm_refused3d = str(err)
                shown = None
        if shown:
            self._load_palette_332(fb)
            return
        if shown is False:
            self.sm_frame3d = None
            frame = None
        else:
            self.sm_frame3d = None
            frame = self.render_meshes(side_w, side_h)
        self.last_frame3d = frame
        if frame is None:
            self._restore_palette(fb)
            return
        rows, cols = np.nonzero(frame.face >= 0)
        xs, ys = cols + col0, rows + row0
        inside = (xs >= 0) & (xs < fb.width) & (ys >= 0) & (ys < fb.height)
        xs, ys, rows, cols = xs[inside], ys[inside], rows[inside], cols[inside]
        if fb.bits_per_pixel == 24:
            fb.write_pixels(xs, ys, frame.rgb_bytes()[rows, cols])
        elif fb.bits_per_pixel == 8:
            self._load_palette_332(fb)
            fb.write_pixels(xs, ys, frame.colour_index()[rows, cols])
        # (a 1..4-bit frame buffer shows no 3-D picture: the raster boards' buffers are 8-bit)

    def _load_palette_332(self, fb) -> None:
        """The 3-3-2 palette into the colour table while a mesh is shown (the 2-D colours saved)."""
        if self._palette_loaded is False:
            self._palette_loaded = [fb.colour_representation(i) for i in range(fb.colour_entries)]
            for i, (r, g, b) in enumerate(palette_332()):
                fb.set_colour_representation(i, r, g, b)

    def _restore_palette(self, fb) -> None:
        """The last mesh has gone: the colour table back to the 2-D colours -- each entry as the
        host last set it (SET COLOUR REPRESENTATION, also while the 3-D picture was shown), else
        as it was before the 3-3-2 palette came."""
        if self._palette_loaded is False:
            return
        saved, self._palette_loaded = self._palette_loaded, False
        for i, rgb in enumerate(saved):
            fb.set_colour_representation(i, *self.colour_table.get(i, rgb))
