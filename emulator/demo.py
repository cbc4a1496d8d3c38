"""The built-in demo: a display file of segments, changed as time passes.

Segments (names are GKS segment names):

* 1  a title, in the stroke font
* 2  a figure: a wireframe cube, hidden-edge free, drawn with a dashed ground line
* 3  a box labelled "DELETE SEGMENT 3", deleted after a third of the run
* 4  a star marked with polymarkers, highlighted (it blinks)
* 10 a spinning square, animated by double buffering with segments:
     build the next picture in an invisible segment 11, delete 10, rename 11 to 10.

All changes are made by the firmware at the refresh sync (``Machine.at_sync``),
so every run is the same to the cycle and to the pixel.

Every scene is paced to the board (``SCENES`` holds the paced steps), as a host paces itself
to a slow terminal: a change is sent only when the board has shown the one before it
(``Board.settled``), and the picture has then stood as long as showing it took.  A refreshed
tube shows a change in its next refresh, so nothing waits there; a storage tube erases its whole
face for every change that takes something away (0.5 s) and redraws, so there the spinner turns
about once a second and its picture stands about half of the time.  Without the pacing its
changes would queue erase after erase and the storage tube would show nothing but the flash.
A step that waits is not lost: the scene's next change is its picture of that later time.
"""
from __future__ import annotations

import math
import weakref

import numpy as np

from emulator.machine import Machine
from firmware.displaycode import DisplayCode

TITLE, FIGURE, DOOMED, STAR, SPINNER, SPINNER_NEXT = 1, 2, 3, 4, 10, 11


def _cube(cx: float, cy: float, size: float, yaw: float, pitch: float) -> list[np.ndarray]:
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    cyaw, syaw, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    rot_y = np.array([[cyaw, 0, syaw], [0, 1, 0], [-syaw, 0, cyaw]])
    rot_x = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    p = corners @ rot_y.T @ rot_x.T
    scale = size / (4.0 - p[:, 2]) * 2.2          # a simple perspective projection
    xy = np.column_stack((cx + p[:, 0] * scale, cy + p[:, 1] * scale))
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
    return [np.round(xy[[a, b]]).astype(int) for a, b in edges]


def _square(cx: float, cy: float, r: float, angle: float) -> np.ndarray:
    a = angle + np.arange(5) * math.pi / 2
    return np.round(np.column_stack((cx + r * np.cos(a), cy + r * np.sin(a)))).astype(int)


def build_static(machine: Machine) -> None:
    """Segments 1-4 of the demo."""
    store = machine.display_file
    store.create_segment(TITLE)
    # colour indices matter on colour tubes: a beam-penetration tube shows index mod 4
    # (0 red, 1 orange, 2 yellow, 3 green); a raster's colour table has 0 black (the
    # background), 1 white, 2 red, 3 green, 4 blue, 5 yellow, 6 cyan, 7 magenta
    code = DisplayCode().set_colour(3).set_intensity(7).text(272, 930, "AFTERGLOW", char_size=3)
    code.set_intensity(4).text(230, 880, "A RANDOM-SCAN DISPLAY FILE OF SEGMENTS", char_size=1)
    store.append(code.words())
    store.close_segment()

    store.create_segment(FIGURE)
    code = DisplayCode().set_colour(2).set_intensity(6)
    for edge in _cube(330, 520, 260, 0.6, 0.45):
        code.polyline(edge)
    code.set_intensity(3).polyline([[80, 300], [600, 300]], linetype=2)
    store.append(code.words())
    store.close_segment()

    store.create_segment(DOOMED)
    code = DisplayCode().set_colour(1).set_intensity(5)
    code.polyline([[620, 130], [980, 130], [980, 230], [620, 230], [620, 130]])
    code.text(640, 170, "DELETE SEGMENT 3", char_size=0)
    store.append(code.words())
    store.close_segment()

    store.create_segment(STAR)
    angles = math.pi / 2 + np.arange(11) * 4 * math.pi / 5
    star = np.round(np.column_stack((800 + 120 * np.cos(angles), 560 + 120 * np.sin(angles)))).astype(int)
    code = DisplayCode().set_colour(4).set_intensity(7).polyline(star[:6])
    code.set_intensity(5).polymarker(star[:5], marker_type=5)
    store.append(code.words())
    store.close_segment()
    store.set_highlighting(STAR, True)


def spinner_frame(machine: Machine, angle: float, first: bool = False) -> None:
    """Double buffering with segments: invisible temporary segment, delete the old, rename."""
    store = machine.display_file
    store.create_segment(SPINNER_NEXT)
    store.set_visibility(SPINNER_NEXT, False)
    code = DisplayCode().set_colour(7).set_intensity(7).polyline(_square(800, 330, 90, angle))
    code.set_intensity(4).polyline(_square(800, 330, 45, -2 * angle))
    store.append(code.words())
    store.close_segment()
    if not first:
        store.delete_segment(SPINNER)
    store.rename_segment(SPINNER_NEXT, SPINNER)
    store.set_visibility(SPINNER, True)


def setup(machine: Machine) -> None:
    """The demo's first display file, built before its first refresh frame."""
    with machine.at_sync():
        build_static(machine)
        spinner_frame(machine, 0.0, first=True)


def step(machine: Machine, frame: int, frames: int = 120, spin_every: int = 4) -> None:
    """The demo's schedule: after refresh ``frame`` (1, 2, ...) of a run of ``frames``,
    delete segment 3 at a third of the way (or at the first step after it: ``SCENES`` paces the
    steps, see the module's docstring) and rebuild the spinner every ``spin_every``."""
    delete_at = max(1, frames // 3)
    doomed = frame >= delete_at and DOOMED in machine.display_file.names()
    if doomed or frame % spin_every == 0:
        with machine.at_sync() as store:
            if doomed:
                store.delete_segment(DOOMED)
            if frame % spin_every == 0:
                spinner_frame(machine, frame * 0.05)


# ---------------------------------------------------------------- the morph scene
MORPH = 20
MORPH_SECONDS = 2.0                     # a star becomes a circle, then a square, then the star again


def _star_shape() -> np.ndarray:
    a = math.pi / 2 + np.arange(11) * 4 * math.pi / 5
    return np.column_stack((512 + 300 * np.cos(a), 512 + 300 * np.sin(a)))


def _circle_shape() -> np.ndarray:
    a = math.pi / 2 + np.linspace(0, 2 * math.pi, 61)
    return np.column_stack((512 + 280 * np.cos(a), 512 + 280 * np.sin(a)))


def _square_shape() -> np.ndarray:
    return np.array([[262, 762], [262, 262], [762, 262], [762, 762], [262, 762]], dtype=float)


def morph_shape(t_s: float) -> np.ndarray:
    """The in-between at ``t_s`` seconds: keyframes star, circle, square, star, eased (emulator.animation)."""
    from emulator import animation

    keys = [_star_shape(), _circle_shape(), _square_shape(), _star_shape()]
    span = MORPH_SECONDS / (len(keys) - 1)
    t = t_s % MORPH_SECONDS
    i = min(int(t // span), len(keys) - 2)
    return animation.inbetween(keys[i], keys[i + 1], (t - i * span) / span, kind="ease")[0]


def morph_frame(machine: Machine, t_s: float, first: bool = False) -> None:
    """Double buffering with segments, as the spinner: build invisible, delete the old, rename."""
    store = machine.display_file
    store.create_segment(MORPH + 1)
    store.set_visibility(MORPH + 1, False)
    code = DisplayCode().set_colour(6).set_intensity(7).polyline(np.round(morph_shape(t_s)).astype(int))
    store.append(code.words())
    store.close_segment()
    if not first:
        store.delete_segment(MORPH)
    store.rename_segment(MORPH + 1, MORPH)
    store.set_visibility(MORPH, True)


def morph_setup(machine: Machine) -> None:
    with machine.at_sync() as store:
        store.create_segment(TITLE)
        store.append(DisplayCode().set_colour(3).set_intensity(6)
                     .text(330, 930, "KEYFRAMES AND MORPHING", char_size=1).words())
        store.close_segment()
        morph_frame(machine, 0.0, first=True)


def morph_step(machine: Machine, frame: int, frames: int = 120, spin_every: int = 2) -> None:
    """Every ``spin_every`` refresh periods, the next in-between."""
    if frame % spin_every == 0:
        with machine.at_sync():
            morph_frame(machine, frame * machine.refresh_period_ns / 1e9)


# ---------------------------------------------------------------- the cube scene (3-D, issue 13)
CUBE, CUBE_NEXT = 30, 31
CUBE_DEG_PER_S = 45.0
_cube_interpreters: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def cube_frame(machine: Machine, t_s: float, first: bool = False) -> None:
    """The cube turned to ``t_s`` seconds, double-buffered with segments as the spinner: a raster
    renders it lit and hidden-surface-removed, a vector tube draws its hidden-line edges."""
    from firmware.pipeline3d import Mesh, rotate
    from firmware.pipeline3d.shapes import cube

    v, f = cube(0.8)
    m = rotate(CUBE_DEG_PER_S * t_s, (0, 1, 0)) @ rotate(25.0, (1, 0, 0))
    colours = np.repeat([[0.9, 0.47, 0.16], [0.24, 0.63, 0.9], [0.47, 0.82, 0.35]], 4, axis=0)
    _show_mesh(machine, Mesh(v @ m[:3, :3].T, f, colours=colours), first)


def _show_mesh(machine: Machine, mesh, first: bool) -> None:
    """``mesh`` built invisible in segment CUBE_NEXT, then swapped in for CUBE at one sync."""
    interp = _cube_interpreters[machine]
    with machine.at_sync() as store:
        store.create_segment(CUBE_NEXT)
        store.set_visibility(CUBE_NEXT, False)
        interp.store_mesh(mesh)
        store.close_segment()
        if not first:
            store.delete_segment(CUBE)
        store.rename_segment(CUBE_NEXT, CUBE)
        store.set_visibility(CUBE, True)


def cube_setup(machine: Machine) -> None:
    """The machine's own interpreter: a camera, a point light, Gouraud shading, the Z-buffer."""
    from firmware.interpreter import Interpreter
    from firmware.pipeline3d import frustum, look_at

    interp = _cube_interpreters[machine] = Interpreter(machine)
    interp.configure_3d(view=look_at((0.0, 1.0, 4.0), (0.0, 0.0, 0.0)),
                        projection=frustum(-0.5, 0.5, -0.5, 0.5, 1.5, 10.0),
                        lights={1: ("point", (3.0, 4.0, 5.0), (1.0, 1.0, 1.0))}, shading="gouraud",
                        method="zbuffer")
    cube_frame(machine, 0.0, first=True)


def cube_step(machine: Machine, frame: int, frames: int = 120, spin_every: int = 2) -> None:
    """Every ``spin_every`` refresh periods, the cube turned on."""
    if frame % spin_every == 0:
        cube_frame(machine, frame * machine.refresh_period_ns / 1e9)


# ---------------------------------------------------------------- teapot and terrain (3-D, issue 13)
# Two more lit, turning meshes in segments 30/31 as the cube: the Newell teapot (its 32 Bezier
# patches, firmware.pipeline3d.teapot, 992 triangles) and a fractal terrain (the curves issue's
# fractal surface, emulator.curves.fractal_surface: one triangle subdivided 5 times through
# displaced edge midpoints, 1,024 triangles, coloured by height).  On the gpu board the SMs
# draw them (vertex.asm, fragment.asm); the M key of the window cycles shading and method.
_scene_meshes: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def teapot_mesh():
    from firmware.pipeline3d.teapot import teapot

    v, f = teapot(4, scale=0.42)
    return v, f, np.array([0.86, 0.78, 0.58])


def terrain_mesh(depth: int = 5, roughness: float = 0.035, seed: int = 7):
    from emulator.curves import fractal_surface
    from firmware.pipeline3d.pipeline import notes_normals

    # one big triangle round the origin, its corners out of sight: a landscape to the horizon
    v, f = fractal_surface([(-5.0, 0.0, -3.5), (5.0, 0.0, -3.5), (0.0, 0.0, 5.0)], depth, roughness, seed)
    v = np.asarray(v, dtype=np.float64).copy()
    v[:, 1] = 2.0 * v[:, 1] - 0.6                 # the heights stand out
    tri = v[f]
    up = notes_normals(tri[:, 0], tri[:, 1], tri[:, 2])[:, 1] > 0
    f = f.copy()
    f[up] = f[up][:, [0, 2, 1]]                   # clockwise seen from above (the notes' N points down)
    h = tri[:, :, 1].mean(axis=1)
    lo, hi = float(h.min()), float(h.max())
    k = (h - lo) / max(hi - lo, 1e-9)
    green, brown, snow = np.array([0.25, 0.6, 0.2]), np.array([0.55, 0.42, 0.25]), np.array([0.95, 0.95, 0.97])
    col = np.where((k < 0.6)[:, None], green + (brown - green) * (k / 0.6)[:, None],
                   brown + (snow - brown) * ((k - 0.6) / 0.4)[:, None])
    return v, f, col


def mesh_frame(machine: Machine, t_s: float, first: bool = False, deg_per_s: float = 30.0, tilt: float = 0.0) -> None:
    """The scene's mesh turned to ``t_s`` seconds about y, double-buffered in segments 30/31."""
    from firmware.pipeline3d import Mesh, rotate

    v, f, colours = _scene_meshes[machine]
    m = rotate(deg_per_s * t_s, (0, 1, 0)) @ rotate(tilt, (1, 0, 0))
    _show_mesh(machine, Mesh(v @ m[:3, :3].T, f, colours=colours), first)


def _mesh_scene(make, eye, deg_per_s: float, tilt: float):
    def scene_setup(machine: Machine) -> None:
        from firmware.interpreter import Interpreter
        from firmware.pipeline3d import frustum, look_at

        interp = _cube_interpreters[machine] = Interpreter(machine)
        _scene_meshes[machine] = make()
        interp.configure_3d(view=look_at(eye, (0.0, 0.0, 0.0)), projection=frustum(-0.5, 0.5, -0.5, 0.5, 1.5, 12.0),
                            lights={0: ("ambient", (0, 0, 0), (0.25, 0.25, 0.28)),
                                    1: ("point", (3.0, 4.0, 5.0), (1.0, 1.0, 0.95)),
                                    2: ("distant", (-1.0, 0.6, 0.4), (0.3, 0.3, 0.35))},
                            shading="gouraud", method="zbuffer")
        mesh_frame(machine, 0.0, first=True, deg_per_s=deg_per_s, tilt=tilt)

    def scene_step(machine: Machine, frame: int, frames: int = 120, spin_every: int = 2) -> None:
        if frame % spin_every == 0:
            mesh_frame(machine, frame * machine.refresh_period_ns / 1e9, deg_per_s=deg_per_s, tilt=tilt)

    return scene_setup, scene_step


# shading and hidden-surface method in the order the window's M key steps through them
CYCLE_3D = (("gouraud", "zbuffer"), ("flat", "zbuffer"), ("phong", "zbuffer"), ("gouraud", "painter"),
            ("gouraud", "backface"), ("gouraud", "warnock"))


def cycle_3d(machine: Machine) -> str | None:
    """The next (shading, method) of ``CYCLE_3D`` for a 3-D scene's workstation (None: no 3-D scene)."""
    interp = _cube_interpreters.get(machine)
    if interp is None:
        return None
    now = (interp.shading3d, interp.method3d)
    shading, method = CYCLE_3D[(CYCLE_3D.index(now) + 1) % len(CYCLE_3D) if now in CYCLE_3D else 0]
    with machine.at_sync():
        interp.configure_3d(shading=shading, method=method)
    return f"3-D: {shading} shading, {method}"


class _Pace:
    """When a scene's last slow change was sent, and when the board was first seen to show it."""

    __slots__ = ("sent", "shown")

    def __init__(self):
        self.sent = self.shown = None


_paces: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def paced(scene_step):
    """``scene_step`` paced to the board (see the module's docstring)."""
    def step_when_ready(machine: Machine, frame: int, frames: int = 120, *every) -> None:
        pace = _paces.setdefault(machine, _Pace())
        if pace.sent is not None and frame <= pace.sent:
            pace.sent = pace.shown = None           # the frames count from 1 again: a new run
        board = machine.board
        if not board.settled:
            pace.shown = None
            return
        if pace.sent is not None:
            if pace.shown is None:
                pace.shown = frame
            if frame - pace.shown < pace.shown - pace.sent:
                return                          # the picture stands as long as it took to show
        scene_step(machine, frame, frames, *every)
        if not board.settled:                   # this change takes the board time to show
            pace.sent, pace.shown = frame, None
    step_when_ready.__doc__ = scene_step.__doc__
    return step_when_ready


def _paced(setup_and_step):
    scene_setup, scene_step = setup_and_step
    return scene_setup, paced(scene_step)


SCENES = {"segments": _paced((setup, step)), "morph": _paced((morph_setup, morph_step)),
          "cube": _paced((cube_setup, cube_step)),
          "teapot": _paced(_mesh_scene(teapot_mesh, (0.0, 1.4, 4.2), 30.0, 0.0)),
          "terrain": _paced(_mesh_scene(terrain_mesh, (0.0, 3.0, 5.5), 6.0, 0.0))}


def run_demo(machine: Machine, frames: int = 120, spin_every: int | None = None, on_frame=None, run=None,
             scene: str = "segments") -> Machine:
    """Build the demo display file on ``machine`` and run it for ``frames`` refresh periods.

    ``on_frame(machine, frame)`` is called after each refresh period (the window uses it);
    ``run(machine, ns)`` runs each period instead of ``machine.run`` (a recorder stops on the way);
    ``scene``: "segments" (the display file of segments above), "morph" (keyframes and morphing)
    or "cube" (a lit cube turning: rendered on a raster, hidden-line vectors on a vector tube),
    "teapot" (the Newell teapot) or "terrain" (a fractal surface), turning the same way.
    """
    scene_setup, scene_step = SCENES[scene]
    scene_setup(machine)
    for frame in range(1, frames + 1):
        if run is None:
            machine.run_frames(1)
        else:
            run(machine, machine.refresh_period_ns)
        # each scene has its own pace of change (the segments' spinner every 4 refreshes by default)
        scene_step(machine, frame, frames, *(() if spin_every is None else (spin_every,)))
        if on_frame is not None:
            on_frame(machine, frame)
    return machine
