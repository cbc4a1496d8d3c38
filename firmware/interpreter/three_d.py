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
meshes follow the segment store's events; the vector's are the segment's own words.  Segment
transformations (2-D) do not move a raster's meshes (stated limitation).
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
    HIDDEN_SURFACE_NAMES, LIGHT_AMBIENT, LIGHT_DISTANT, LIGHT_OFF, LIGHT_POINT, PERSPECTIVE, SHADING_NAMES,
)
from firmware.scan_convert.renderer import RasterWorkstation
from firmware.segments import UNSEGMENTED

F = P.FunctionId
DEFAULT_COLOUR = (0.8, 0.8, 0.8)          # pipeline3d.Mesh's default object colour


def decode_mesh(vertices: bytes, faces, colours: bytes, normals: bytes) -> Mesh:
    """MESH's arguments (checked by the table's rules) -> a ``pipeline3d.Mesh``."""
    v = np.frombuffer(bytes(vertices), dtype="<f4").reshape(-1, 3).astype(np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    c = np.frombuffer(bytes(colours), dtype=np.uint8).reshape(-1, 3).astype(np.float64) / 255.0
    n = np.frombuffer(bytes(normals), dtype="<f4").reshape(-1, 3).astype(np.float64) if normals else None
    return Mesh(v, f, normals=n, colours=DEFAULT_COLOUR if len(c) == 0 else (c[0] if len(c) == 1 else c))


def join_meshes(meshes: list[Mesh]) -> Mesh:
    """Several meshes as one (their faces in order), so one hidden-surface pass sees them all."""
    if len(meshes) == 1:
        return meshes[0]
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    return Mesh(np.concatenate([m.vertices for m in meshes]),
                np.concatenate([m.faces + o for m, o in zip(meshes, offsets)]),
                normals=np.concatenate([m.normals for m in meshes]),
                colours=np.concatenate([m.colours for m in meshes]))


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
        self._picture_changed_3d()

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
                F.SET_SHADING: self._set_shading, F.SET_HIDDEN_SURFACE_METHOD: self._set_hidden_surface_method}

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
        self.method3d = HIDDEN_SURFACE_NAMES[method]
        self._picture_changed_3d()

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
    def _mesh(self, vertices: bytes, faces, colours: bytes, normals: bytes) -> None:
        fn = F.MESH.title
        if self.refused_segment is not None:
            raise GKSError(301, fn, f"segment {self.refused_segment} could not be stored (segment storage full)")
        self.store_mesh(decode_mesh(vertices, faces, colours, normals), fn)

    def store_mesh(self, mesh: Mesh, fn: str = "MESH") -> None:
        """A (checked) mesh into the open segment or the unsegmented area, as this board shows meshes."""
        target = self.store.open_segment if self.store.open_segment is not None else UNSEGMENTED
        if self._raster3d is not None:
            self.meshes.setdefault(target, []).append(mesh)
            self._raster3d.dirty.append("mesh")
            return
        lines = hidden_lines(mesh.vertices, mesh.faces, self.view3d, self.projection3d)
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
    def visible_meshes(self) -> list[Mesh]:
        """The meshes shown, in refresh order (the unsegmented area, then segments by priority)."""
        store = self.store
        shown = []
        for name, meshes in self.meshes.items():
            if name == UNSEGMENTED:
                shown.append(((-1.0, 0), meshes))
            else:
                e = store.segment(name)
                if e.visible:
                    shown.append(((e.priority, e.start), meshes))
        shown.sort(key=lambda item: item[0])
        return [m for _, meshes in shown for m in meshes]

    def render_meshes(self, width: int, height: int):
        """The visible meshes with this workstation's 3-D state, as a ``pipeline3d.Frame`` (None: no mesh)."""
        meshes = self.visible_meshes()
        if not meshes:
            return None
        mesh = join_meshes(meshes)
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
        from firmware.sm.pipeline3d import ColourTarget, FragmentOps, SMPipeline3D

        meshes = self.visible_meshes()
        if not meshes:
            return False
        fb = renderer.fb
        if self._sm3d is None or self._sm3d.gpu is not renderer.gpu:
            base = -(-renderer.work_base // 128) * 128
            self._sm3d = SMPipeline3D(renderer.gpu, base, renderer.gpu.dram.size - base)
        mesh = join_meshes(meshes)
        mesh.material = self.material3d
        # the square of the viewport inside the buffer (a viewport reaching past it is clipped
        # by the scissor: the kernels write only pixels of the buffer)
        x0, y0 = max(col0, 0), max(row0, 0)
        x1, y1 = min(col0 + side, fb.width), min(row0 + side, fb.height)
        base = fb.base_addresses[fb._buffer(None)] + row0 * fb.stride_bytes + col0
        ops = FragmentOps(scissor=(x0 - col0, y0 - row0, x1 - x0, y1 - y0))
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
            if self._palette_loaded is not False:     # the colour table as it was before the 3-D picture
                for i, rgb in enumerate(self._palette_loaded):
                    fb.set_colour_representation(i, *rgb)
                self._palette_loaded = False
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
