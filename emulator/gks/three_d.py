"""3-D output in the host library (issue 13): GKS-3D-like calls over the wire, and a Wavefront OBJ loader.

The calls are the function table's 3-D entries (``firmware.protocol.functions``, ids 200..211),
checked by the same rules on the host before they are sent::

    g.set_view_matrix(1, look_at((3, 2, 4), (0, 0, 0)))
    g.set_projection(1, gks.PERSPECTIVE, -0.5, 0.5, -0.5, 0.5, 1.0, 10.0)
    g.set_light(1, 1, gks.LIGHT_POINT, (4, 5, 6))
    g.set_shading(1, "gouraud"); g.set_hidden_surface_method(1, "zbuffer")
    g.create_segment(7); g.mesh(vertices, faces, colours); g.close_segment()

The view, projection, lights, material, shading and hidden-surface method are the state of
one workstation (its first argument, as GKS-3D's view representation is); ``mesh`` (alias
``polyhedron``) is an output primitive for the active workstations, stored in the open segment.
Faces are vertex index triples numbered *clockwise as seen from outside* (the course notes'
convention; ``load_obj`` turns an OBJ file's counter-clockwise faces round).  A mesh too large
for one COMMAND (``MAX_PAYLOAD``) goes as several MESH commands of at most ``FACES_PER_PART``
faces, each with the per-vertex normals of the whole mesh, so the parts shade as one.

The host only does numpy arithmetic here (vertex normals, ``look_at``): it never imports the
workstation's pipeline (``firmware.pipeline3d``) -- contract ``host-library-over-the-wire``.
"""
from __future__ import annotations

import numpy as np

from firmware import protocol as P
from firmware.colour import convert
from firmware.gks_errors import GKSError
from firmware.protocol.functions import (  # noqa: F401  (re-exported: gks.PERSPECTIVE ...)
    COMPARISON_NAMES, HIDDEN_SURFACE_NAMES, LIGHT_AMBIENT, LIGHT_DISTANT, LIGHT_OFF, LIGHT_POINT, MAX_LIGHTS,
    PARALLEL, PERSPECTIVE, SHADING_NAMES, STENCIL_OP_NAMES,
)

F = P.FunctionId
# bytes of one face in a part, at worst: 3 new vertices and their normals (12 bytes each),
# its index triple (12) and its colour (4 with alpha); the counts and the function id besides
_WORST_FACE_BYTES = 3 * (12 + 12) + 12 + 4
FACES_PER_PART = (P.MAX_PAYLOAD - 16 - 24) // _WORST_FACE_BYTES      # 24: the 2 x 3 matrix
IDENTITY_FLAT = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
PROJECTIONS = {"parallel": PARALLEL, "perspective": PERSPECTIVE}
LIGHT_KINDS = {"off": LIGHT_OFF, "ambient": LIGHT_AMBIENT, "point": LIGHT_POINT, "distant": LIGHT_DISTANT}


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """A view matrix (world -> eye space, the eye looking down -z, y up), as gluLookAt's."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    s = np.cross(f, up)
    if np.linalg.norm(f) == 0 or np.linalg.norm(s) == 0:
        raise GKSError(903, "EVALUATE VIEW MATRIX", "the eye, target and up vector give no view direction")
    f, s = f / np.linalg.norm(f), s / np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per-vertex outward normals: the area-weighted sum of the adjacent faces' -N (the notes'
    N = (V2 - V1) x (V3 - V2) of a clockwise face points inwards), normalised."""
    t = vertices[faces]
    n = -np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 1])
    acc = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(acc, faces[:, k], n)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    return acc / np.where(length == 0, 1.0, length)


def load_obj(path) -> tuple[np.ndarray, np.ndarray]:
    """A Wavefront OBJ file's geometry: ``vertices`` (V, 3) float and ``faces`` (F, 3) int.

    Reads ``v x y z [w]`` and ``f`` lines (``i``, ``i/t``, ``i//n``, ``i/t/n``; negative indices
    count back from the last vertex); polygons are split into a fan of triangles; everything
    else (normals, texture coordinates, groups, materials) is skipped.  OBJ numbers a face
    counter-clockwise as seen from outside; the faces returned are clockwise, the notes' order
    that ``mesh`` takes.  A malformed line is GKS error 302 (I/O error while reading)."""
    fn = "LOAD OBJ"
    vertices: list[list[float]] = []
    faces: list[tuple[int, int, int]] = []
    try:
        text = open(path, encoding="utf-8", errors="replace").read()
    except OSError as e:
        raise GKSError(302, fn, f"{path}: {e.strerror or e}") from None
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].split()
        if not line:
            continue
        try:
            if line[0] == "v":
                vertices.append([float(c) for c in line[1:4]])
                if len(vertices[-1]) != 3:
                    raise ValueError("a vertex needs x, y and z")
            elif line[0] == "f":
                idx = []
                for item in line[1:]:
                    k = int(item.split("/")[0])
                    if k == 0:
                        raise ValueError("vertex index 0 (OBJ counts from 1)")
                    idx.append(k - 1 if k > 0 else len(vertices) + k)
                if len(idx) < 3:
                    raise ValueError("a face needs at least 3 vertices")
                # the polygon turned round (counter-clockwise -> clockwise), then a fan of triangles
                rev = idx[::-1]
                faces += [(rev[0], rev[j], rev[j + 1]) for j in range(1, len(rev) - 1)]
        except ValueError as e:
            raise GKSError(302, fn, f"{path} line {number}: {e}") from None
    return np.array(vertices, dtype=np.float64).reshape(-1, 3), np.array(faces, dtype=np.int64).reshape(-1, 3)


COLOUR_MODELS = ("RGB", "HSV", "CMY")


def _to_rgb(fn: str, c: np.ndarray, colour_model) -> np.ndarray:
    """The first three components of ``c`` (..., 3 or 4) converted from ``colour_model`` (RGB,
    HSV with hue in degrees, or CMY: the notes' colour models, ``firmware.colour``) to RGB; an
    alpha stays as it is.  An unknown model is GKS error 2000, components out of range 96."""
    model = str(colour_model).upper()
    if model not in COLOUR_MODELS:
        raise GKSError(2000, fn, f"colour model {colour_model!r}: give one of {', '.join(COLOUR_MODELS)}")
    if model == "RGB":
        return c
    if not np.isfinite(c).all():
        raise GKSError(96, fn, "colour components must be finite")
    out = c.copy()
    try:
        out[..., :3] = convert(c[..., :3].reshape(-1, 3), model, "RGB").reshape(c[..., :3].shape)
    except GKSError as e:
        raise GKSError(96, fn, f"{model} colour: {e.detail if hasattr(e, 'detail') else e}") from None
    return out


def _colour_bytes(fn: str, colours, n_faces: int, colour_model="RGB") -> bytes:
    if colours is None:
        return b""
    try:
        c = np.asarray(colours, dtype=np.float64)
    except (TypeError, ValueError):
        raise GKSError(91, fn, "colours must be one RGB or one RGB per face, components in [0, 1]") from None
    if c.shape not in ((3,), (4,), (n_faces, 3), (n_faces, 4)):
        raise GKSError(91, fn, f"colours of shape {c.shape}: give one RGB (3,) or RGBA (4,), or one per face "
                               f"({n_faces}, 3) or ({n_faces}, 4)")
    c = _to_rgb(fn, c, colour_model)
    if not np.isfinite(c).all() or c.min() < 0 or c.max() > 1:
        raise GKSError(96, fn, "colour components must lie in [0, 1]")
    return np.rint(c * 255).astype(np.uint8).tobytes()


class ThreeD:
    """The 3-D calls of the host library (a mixin of ``emulator.gks.GKS``)."""

    def _ws_call(self, fid: int, *args) -> None:
        """A call for the workstation ``args[0]``: the table's rules, then sent to it."""
        self._check(fid, *args)
        ws = self._ws[int(args[0])]
        ws.send(self._encode(P.FUNCTIONS[fid].title, fid, *args), fid)

    def _choice(self, fn: str, value, names: tuple | dict, what: str) -> int:
        if isinstance(value, str):
            table = names if isinstance(names, dict) else {n: k for k, n in enumerate(names)}
            if value.lower() not in table:
                raise GKSError(2000, fn, f"{what} {value!r}: give one of {', '.join(table)}")
            return table[value.lower()]
        return self._int(fn, value, what)

    def set_view_matrix(self, ws_id: int, matrix) -> None:
        """SET VIEW MATRIX: world -> eye space (a 4 x 4 affine matrix, column vectors: eye = M @ [x y z 1];
        the eye at the origin looking down -z).  ``look_at`` makes one."""
        fn = F.SET_VIEW_MATRIX.title
        try:
            m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
        except (TypeError, ValueError):
            raise GKSError(903, fn, "give a 4 x 4 matrix of numbers") from None
        if not np.isfinite(m).all():
            raise GKSError(903, fn, "the view matrix holds a value that is not finite")
        self._ws_call(F.SET_VIEW_MATRIX, ws_id, *(float(v) for v in m.reshape(-1)))

    def set_projection(self, ws_id: int, kind, left: float, right: float, bottom: float, top: float,
                       near: float, far: float) -> None:
        """SET PROJECTION: ``PARALLEL`` ("parallel": glOrtho's view volume) or ``PERSPECTIVE``
        ("perspective": glFrustum's, the centre of projection at the eye); the window on the
        near plane and the near and far distances along -z (51 unless left < right,
        bottom < top, near < far, and 0 < near for a perspective one)."""
        fn = F.SET_PROJECTION.title
        k = self._choice(fn, kind, PROJECTIONS, "projection")
        nums = [self._num(fn, v, what) for v, what in zip((left, right, bottom, top, near, far),
                                                           ("left", "right", "bottom", "top", "near", "far"))]
        self._ws_call(F.SET_PROJECTION, ws_id, k, *nums)

    def set_light(self, ws_id: int, light: int, kind, vector=(0.0, 0.0, 0.0), colour=(1.0, 1.0, 1.0),
                  colour_model="RGB") -> None:
        """SET LIGHT ``light`` (1..8): ``LIGHT_OFF``, ``LIGHT_AMBIENT`` (its colour adds to the ambient
        intensity; white when no ambient light is set), ``LIGHT_POINT`` at ``vector`` or
        ``LIGHT_DISTANT`` from the direction ``vector`` (towards the light), in world coordinates.
        ``colour`` is in ``colour_model``: "RGB", "HSV" (hue in degrees) or "CMY"; the host
        converts it to RGB (``firmware.colour``) before it is sent."""
        fn = F.SET_LIGHT.title
        k = self._choice(fn, kind, LIGHT_KINDS, "light kind")
        v = [self._num(fn, x, "light vector") for x in np.asarray(vector, dtype=object).reshape(-1)]
        c = [self._num(fn, x, "light colour") for x in np.asarray(colour, dtype=object).reshape(-1)]
        if len(v) != 3 or len(c) != 3:
            raise GKSError(903, fn, "give the light's vector (x, y, z) and colour (r, g, b)")
        c = [float(x) for x in _to_rgb(fn, np.asarray(c, dtype=np.float64), colour_model)]
        self._ws_call(F.SET_LIGHT, ws_id, self._int(fn, light, "light"), k, *v, *c)

    def set_material(self, ws_id: int, ka: float = 0.2, kd: float = 0.7, ks: float = 0.3,
                     shininess: float = 20.0) -> None:
        """SET MATERIAL: ambient, diffuse and specular reflection coefficients (0..1) and the
        specular exponent of Phong's model, for every mesh of the workstation."""
        fn = F.SET_MATERIAL.title
        self._ws_call(F.SET_MATERIAL, ws_id, *(self._num(fn, v, w) for v, w in
                                               zip((ka, kd, ks, shininess), ("ka", "kd", "ks", "shininess"))))

    def set_shading(self, ws_id: int, shading) -> None:
        """SET SHADING: "flat", "gouraud" or "phong" (or 0, 1, 2); another is GKS error 2000."""
        fn = F.SET_SHADING.title
        self._ws_call(F.SET_SHADING, ws_id, self._choice(fn, shading, SHADING_NAMES, "shading"))

    def set_hidden_surface_method(self, ws_id: int, method) -> None:
        """SET HIDDEN SURFACE METHOD: "zbuffer", "backface", "painter" or "warnock" (or 0..3);
        another is GKS error 2000."""
        fn = F.SET_HIDDEN_SURFACE_METHOD.title
        self._ws_call(F.SET_HIDDEN_SURFACE_METHOD, ws_id,
                      self._choice(fn, method, HIDDEN_SURFACE_NAMES, "hidden-surface method"))

    def mesh(self, vertices, faces, colours=None, colour_model="RGB") -> None:
        """MESH: triangles ``faces`` (F, 3) into ``vertices`` (V, 3, world coordinates), each
        numbered clockwise as seen from outside; ``colours``: None (grey), one RGB or one RGB
        per face, components in [0, 1] (sent as bytes), or RGBA: the alpha that the gpu board's
        alpha test and blend read (``set_alpha_test``, ``set_blend``; the controller draws opaque).  To the active workstations, into the
        open segment.  A degenerate mesh (fewer than 3 vertices, no faces, an index naming no
        vertex, a face of zero area) is GKS error 100 and nothing is sent.  ``colour_model``
        says what ``colours`` are: "RGB" (default), "HSV" (hue in degrees, saturation, value) or
        "CMY" (cyan, magenta, yellow = 1 - RGB), converted to RGB on the host."""
        fn = F.MESH.title
        self._fn = fn
        try:
            v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3).astype("<f4")
            f = np.asarray(faces).reshape(-1, 3)
        except (TypeError, ValueError):
            raise GKSError(100, fn, "vertices must be (V, 3) numbers and faces (F, 3) vertex indices") from None
        if f.size and not np.issubdtype(f.dtype, np.integer):
            raise GKSError(903, fn, "face indices must be integers")
        f = f.astype(np.int64)
        c = _colour_bytes(fn, colours, len(f), colour_model)
        args = (v.tobytes(), f.reshape(-1), c, b"", *IDENTITY_FLAT)
        wss = self._output(F.MESH, *args)        # state 5 and the table's rules on the whole mesh
        try:
            payloads = [P.encode_command(F.MESH, *args)]
        except P.PayloadTooLarge:
            payloads = list(self._mesh_parts(v, f, c))
        for ws in wss:
            for payload in payloads:
                ws.send(payload, F.MESH)
        rec = self._records.get(self._open_segment) if self._open_segment is not None else None
        if rec is not None:                      # kept with the segment (COPY, INSERT, ASSOCIATE, regeneration)
            for payload in payloads:
                rec.add_mesh(payload)

    polyhedron = mesh

    # ------------------------------------------------------------------ per-fragment operations
    # OpenGL's, in its order (scissor, alpha, stencil, depth, blend), performed by the gpu board's
    # fragment kernel.  Another workstation (and the gpu under Warnock's method, which runs on its
    # controller) accepts only their defaults: anything else is GKS error 904, reported by the
    # workstation (raised at the next call that waits for it), and nothing changes.
    def _func(self, fn: str, func, what: str) -> int:
        return self._choice(fn, func, COMPARISON_NAMES, what)

    def set_scissor(self, ws_id: int, box=None) -> None:
        """SET SCISSOR: only fragments inside ``box`` (x0, y0, x1, y1) of the 3-D picture's unit
        square ((0, 0) its bottom left, (1, 1) its top right: NDC when the workstation window is
        the unit square) are drawn; None switches the scissor test off.  51 unless x0 < x1,
        y0 < y1 and every corner in [0, 1]."""
        fn = F.SET_SCISSOR.title
        if box is None:
            self._ws_call(F.SET_SCISSOR, ws_id, 0, 0.0, 0.0, 1.0, 1.0)
            return
        b = [self._num(fn, v, "scissor box") for v in np.asarray(box, dtype=object).reshape(-1)]
        if len(b) != 4:
            raise GKSError(51, fn, "give the scissor box as (x0, y0, x1, y1)")
        self._ws_call(F.SET_SCISSOR, ws_id, 1, *b)

    def set_alpha_test(self, ws_id: int, func="always", ref: float = 0.0) -> None:
        """SET ALPHA TEST: a fragment is drawn when its alpha ``func`` ``ref`` ("never", "less",
        "equal", "lequal", "greater", "notequal", "gequal", "always" or 0..7; "always" is off)."""
        fn = F.SET_ALPHA_TEST.title
        self._ws_call(F.SET_ALPHA_TEST, ws_id, self._func(fn, func, "alpha function"),
                      self._num(fn, ref, "alpha reference"))

    def set_stencil(self, ws_id: int, on: bool = True, func="always", ref: int = 0, mask: int = 0xFF,
                    write_mask: int = 0xFF, fail="keep", depth_fail="keep", depth_pass="keep") -> None:
        """SET STENCIL: OpenGL's stencil test (glStencilFunc ``func``, ``ref``, ``mask``;
        glStencilMask ``write_mask``; glStencilOp ``fail``, ``depth_fail``, ``depth_pass``: "keep",
        "zero", "replace", "incr", "decr", "invert" or 0..5) on an 8-bit stencil buffer cleared to 0
        at each regeneration of the picture; ``on`` False switches it off."""
        fn = F.SET_STENCIL.title
        ints = [self._int(fn, v, w) for v, w in ((ref, "stencil reference"), (mask, "stencil mask"),
                                                 (write_mask, "stencil write mask"))]
        if any(not 0 <= v <= 255 for v in ints):
            raise GKSError(2000, fn, f"stencil reference and masks {ints}: give 0..255 (8 bits)")
        ops = [self._choice(fn, o, STENCIL_OP_NAMES, "stencil operation") for o in (fail, depth_fail, depth_pass)]
        self._ws_call(F.SET_STENCIL, ws_id, int(bool(on)), self._func(fn, func, "stencil function"), *ints, *ops)

    def set_blend(self, ws_id: int, on: bool = True) -> None:
        """SET BLEND: colour = alpha source + (1 - alpha) destination (glBlendFunc's SRC_ALPHA,
        ONE_MINUS_SRC_ALPHA) with each face's alpha (``mesh``'s RGBA colours); False: off."""
        self._ws_call(F.SET_BLEND, ws_id, int(bool(on)))

    def set_depth_test(self, ws_id: int, func="less", write: bool = True) -> None:
        """SET DEPTH TEST: the Z-buffer method's depth function (as ``set_alpha_test``'s; "always"
        draws every fragment in submission order) and whether passing fragments write their depth.
        The BACKFACE and PAINTER methods test no depth whatever is set."""
        fn = F.SET_DEPTH_TEST.title
        self._ws_call(F.SET_DEPTH_TEST, ws_id, self._func(fn, func, "depth function"), int(bool(write)))

    def _mesh_parts(self, v: np.ndarray, f: np.ndarray, c: bytes):
        """A mesh too big for one COMMAND as MESH commands of FACES_PER_PART faces each, every part
        with its own vertices and the whole mesh's vertex normals."""
        normals = vertex_normals(v.astype(np.float64), f).astype("<f4")
        width = 4 if len(c) in (4, 4 * len(f)) else 3
        per_face = np.frombuffer(c, dtype=np.uint8).reshape(-1, width) if c else None
        for a in range(0, len(f), FACES_PER_PART):
            part = f[a:a + FACES_PER_PART]
            used, local = np.unique(part, return_inverse=True)
            if per_face is None:
                colours = b""
            elif len(per_face) == 1:
                colours = c
            else:
                colours = per_face[a:a + FACES_PER_PART].tobytes()
            yield P.encode_command(F.MESH, v[used].tobytes(), local.reshape(-1).astype(np.int64), colours,
                                   normals[used].tobytes(), *IDENTITY_FLAT)
