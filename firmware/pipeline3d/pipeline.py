"""The 3-D pipeline on the gpu board's controller, in the notes' (and OpenGL's) order.

The notes (``001_...txt`` l. 740-860, "Basic OpenGL Operations" and "OpenGL Processing
Pipeline"): vertices -> primitives -> fragments -> pixels.  Here:

1. per-vertex operations: model-view and projection matrices (``transform``), normals by the
   inverse transpose, lighting at the vertices for Gouraud shading (``lighting``);
2. primitive assembly: triangles of corners with their attributes; back-face culling with
   the notes' test (``000_...txt`` l. 127-151): number the polygon's vertices clockwise as
   seen from outside, N = (V2 - V1) x (V3 - V2), P the projector to a vertex (V1 - eye in
   eye space for a perspective projection, the direction of projection (0, 0, -1) for a
   parallel one), visible when N . P > 0.  (OpenGL's default front face is counter-clockwise;
   the notes' is clockwise, and the notes win here.)  The outward normal used for lighting
   is therefore -N;
3. clipping against the view volume (``clip``), then the viewport transform to window
   coordinates ("first co-ord. are normalized & then converted to window co-ord.");
4. rasterisation (``raster``): fixed-point setup, edge functions, the top-left rule;
5. per-fragment operations: hidden-surface removal by the selected method
   (``hidden_surface``: the Z-buffer, back-face removal alone, painter's, Warnock's), then
   shading of the visible fragment of each pixel (flat, Gouraud, Phong) into the colour
   buffer.

Every stage counts its operations into ``Frame.counters``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from firmware.pipeline3d import hidden_surface
from firmware.pipeline3d.clip import clip_triangles, view_volume_planes
from firmware.pipeline3d.lighting import Lighting, Material, illuminate
from firmware.pipeline3d.raster import Setup, setup
from firmware.pipeline3d.transform import is_perspective, normal_matrix, viewport

SHADINGS = ("flat", "gouraud", "phong")
GUARD_BAND_PIXELS = 2048


@dataclass
class Mesh:
    """Triangles ``faces`` (F, 3) into ``vertices`` (V, 3), each numbered clockwise as seen
    from outside (the notes' convention).  ``normals``: per-vertex outward normals (V, 3), or
    None to average the faces'.  ``colours``: per-face RGB (F, 3) in [0, 1], or one RGB.
    ``alpha``: per-face alpha (F,) or one value (the SM's alpha test and blend; the controller's
    pictures are opaque).  ``screen``: None, or per-vertex 2 x 3 matrices (V, 2, 3) applied to the
    projected x, y (NDC, as ``apply_screen``) after projection and before clipping -- a 2-D segment
    transformation of the picture."""
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    colours: object = (0.8, 0.8, 0.8)
    material: Material = field(default_factory=Material)
    alpha: object = 1.0
    screen: np.ndarray | None = None
    placement: np.ndarray | None = None   # the interpreter's: MESH's own 2 x 3 (screen units), or None

    def __post_init__(self):
        self.vertices = np.asarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        if len(self.faces) and (self.faces.min() < 0 or self.faces.max() >= len(self.vertices)):
            raise ValueError("a face names a vertex that does not exist")
        c = np.asarray(self.colours, dtype=np.float64)
        self.colours = np.broadcast_to(c, (len(self.faces), 3)).copy()
        if self.normals is None:
            self.normals = vertex_normals(self.vertices, self.faces)
        else:
            self.normals = np.asarray(self.normals, dtype=np.float64).reshape(-1, 3)
        self.alpha = np.broadcast_to(np.asarray(self.alpha, dtype=np.float64), (len(self.faces),)).copy()
        if self.screen is not None:
            self.screen = np.broadcast_to(np.asarray(self.screen, dtype=np.float64),
                                          (len(self.vertices), 2, 3)).copy()


def apply_screen(clip: np.ndarray, screen: np.ndarray | None) -> np.ndarray:
    """Clip coordinates (V, 4) with each vertex's 2 x 3 matrix applied to its projected x, y:
    x' = a x + b y + tx w, y' = c x + d y + ty w (so x'/w = a x/w + b y/w + tx in NDC).  Linear
    in the homogeneous coordinates, so clipping and perspective division after it are exact."""
    if screen is None:
        return clip
    out = clip.copy()
    x, y, w = clip[:, 0], clip[:, 1], clip[:, 3]
    out[:, 0] = screen[:, 0, 0] * x + screen[:, 0, 1] * y + screen[:, 0, 2] * w
    out[:, 1] = screen[:, 1, 0] * x + screen[:, 1, 1] * y + screen[:, 1, 2] * w
    return out


def notes_normals(v1: np.ndarray, v2: np.ndarray, v3: np.ndarray) -> np.ndarray:
    """The notes' N = (V2 - V1) x (V3 - V2) (unnormalised), for arrays of triangles."""
    return np.cross(v2 - v1, v3 - v2)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted average of the adjacent faces' outward normals (-N), normalised."""
    tri = vertices[faces]
    n = -notes_normals(tri[:, 0], tri[:, 1], tri[:, 2])
    acc = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(acc, faces[:, k], n)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    return acc / np.where(length == 0, 1.0, length)


@dataclass
class Frame:
    rgb: np.ndarray            # (H, W, 3) float in [0, 1]
    depth: np.ndarray          # (H, W) int64 window depth, DEPTH_MAX where nothing was drawn
    face: np.ndarray           # (H, W) int64 visible mesh face, -1 for background
    counters: dict
    setup: Setup               # the set-up triangles (for inspection)
    setup_faces: np.ndarray    # mesh face of each set-up triangle

    def rgb_bytes(self) -> np.ndarray:
        return np.rint(self.rgb * 255).astype(np.uint8)

    def colour_index(self) -> np.ndarray:
        """An 8-bit colour index per pixel, 3-3-2 (red, green, blue levels, each the nearest)."""
        r, g, b = (np.rint(self.rgb[..., k] * n).astype(np.uint16) for k, n in ((0, 7), (1, 7), (2, 3)))
        return (r << 5 | g << 2 | b).astype(np.uint8)

    def write_to(self, framebuffer, buffer=None) -> None:
        """Into a 24-bit frame buffer as RGB, or an 8-bit one as 3-3-2 indices (its colour
        table loaded with the 3-3-2 palette)."""
        if framebuffer.bits_per_pixel == 24:
            framebuffer.write_rows(0, self.rgb_bytes(), buffer)
        elif framebuffer.bits_per_pixel == 8:
            pal = palette_332()
            for i, (r, g, b) in enumerate(pal):
                framebuffer.set_colour_representation(i, r, g, b)
            framebuffer.write_rows(0, self.colour_index(), buffer)
        else:
            raise ValueError("a 3-D frame goes to a 24-bit or an 8-bit frame buffer")


def palette_332() -> np.ndarray:
    i = np.arange(256)
    return np.stack([(i >> 5) / 7.0, ((i >> 2) & 7) / 7.0, (i & 3) / 3.0], axis=1)


def back_faces(eye_tri: np.ndarray, perspective: bool) -> np.ndarray:
    """The notes' test on eye-space triangles (T, 3, 3): True where N . P <= 0 (not visible)."""
    n = notes_normals(eye_tri[:, 0], eye_tri[:, 1], eye_tri[:, 2])
    p = eye_tri[:, 0] if perspective else np.array([0.0, 0.0, -1.0])
    return np.sum(n * p, axis=-1) <= 0


def render(mesh: Mesh, view: np.ndarray, projection: np.ndarray, width: int = 320, height: int = 240,
           lighting: Lighting | None = None, shading: str = "gouraud", method: str = "zbuffer",
           model: np.ndarray | None = None, cull: bool = True, background=(0.0, 0.0, 0.0)) -> Frame:
    """Render ``mesh`` seen through ``view`` (world -> eye) and ``projection`` into W x H."""
    if shading not in SHADINGS:
        raise ValueError(f"unknown shading {shading!r}: one of {SHADINGS}")
    if method not in hidden_surface.METHODS:
        raise ValueError(f"unknown hidden-surface method {method!r}: one of {hidden_surface.METHODS}")
    lighting = lighting if lighting is not None else Lighting()
    counters: dict = {}
    model = np.eye(4) if model is None else np.asarray(model, dtype=np.float64)
    view = np.asarray(view, dtype=np.float64)
    projection = np.asarray(projection, dtype=np.float64)
    mv = view @ model
    persp = is_perspective(projection)
    lights = lighting.eye_space(view)
    mat = mesh.material

    # 1. per-vertex operations
    eye = mesh.vertices @ mv[:3, :3].T + mv[:3, 3]
    nrm = mesh.normals @ normal_matrix(mv).T
    clip = apply_screen(np.concatenate([eye, np.ones((len(eye), 1))], axis=1) @ projection.T, mesh.screen)
    counters["vertices_transformed"] = len(eye)

    # 2. primitive assembly, back-face culling
    f = mesh.faces
    counters["faces"] = len(f)
    eye_tri = eye[f]
    face_ids = np.arange(len(f))
    if cull or method == "backface":
        back = back_faces(eye_tri, persp)
        counters["back_face_tests"] = len(f)
        counters["back_faces_culled"] = int(back.sum())
        face_ids = face_ids[~back]
    corner_colour = np.repeat(mesh.colours[face_ids][:, None], 3, axis=1)
    if shading == "gouraud":
        corners = f[face_ids].ravel()
        lit = illuminate(eye[corners], nrm[corners], corner_colour.reshape(-1, 3), mat,
                         lighting.ambient, lights, not persp, counters)
        corner_colour = lit.reshape(-1, 3, 3)
    attrs = np.concatenate([clip[f[face_ids]], eye[f[face_ids]], nrm[f[face_ids]], corner_colour], axis=2)

    # 3. clipping against the view volume, viewport
    guard = 1.0 + 2.0 * GUARD_BAND_PIXELS / min(width, height)
    attrs, tri_face = clip_triangles(attrs, face_ids, view_volume_planes(guard), counters)
    window = viewport(attrs[..., :4], width, height) if len(attrs) else np.zeros((0, 3, 3))

    # 4. rasterisation set-up
    s, order, kept = setup(window, width, height)
    attrs = attrs[kept[:, None], order]
    tri_face = tri_face[kept]
    counters["triangles_set_up"] = len(s)

    # 5. hidden surfaces, then shading of the visible fragment of each pixel
    item, depth = getattr(hidden_surface, method)(s, counters)
    rgb = np.empty((width * height, 3))
    rgb[:] = background
    vis = np.flatnonzero(item >= 0)
    counters["fragments_shaded"] = len(vis)
    if len(vis):
        t = item[vis]
        px, py = vis % width, vis // width
        w = s.weights(t, px, py).astype(np.float64)
        bary = w / s.area2[t][:, None]
        # perspective-correct interpolation: weights over clip w
        pw = bary / attrs[t, :, 3]
        pw /= pw.sum(axis=1, keepdims=True)
        if shading == "flat":
            fc = _flat_colours(mesh, eye, persp, lighting.ambient, lights, counters)
            rgb[vis] = fc[tri_face[t]]
        elif shading == "gouraud":
            rgb[vis] = np.einsum("nk,nkc->nc", pw, attrs[t, :, 10:13])
        else:
            at = attrs[t]
            p_eye = np.einsum("nk,nkc->nc", pw, at[:, :, 4:7])
            n_eye = np.einsum("nk,nkc->nc", pw, at[:, :, 7:10])
            od = np.einsum("nk,nkc->nc", pw, at[:, :, 10:13])
            rgb[vis] = illuminate(p_eye, n_eye, od, mat, lighting.ambient, lights, not persp, counters)
    face = np.full(width * height, -1, dtype=np.int64)
    face[vis] = tri_face[item[vis]]
    return Frame(rgb.reshape(height, width, 3), depth.reshape(height, width), face.reshape(height, width),
                 counters, s, tri_face)


def _flat_colours(mesh, eye, persp, ambient, lights, counters) -> np.ndarray:
    """One lighting evaluation per face, at its centroid with its outward normal (-N)."""
    tri = eye[mesh.faces]
    n = -notes_normals(tri[:, 0], tri[:, 1], tri[:, 2])
    return illuminate(tri.mean(axis=1), n, mesh.colours, mesh.material, ambient, lights, not persp, counters)


def project_vertices(vertices, view, projection, width, height, model=None) -> np.ndarray:
    """The vertex stage alone: world points (N, 3) -> window (x, y, z) (no clipping)."""
    model = np.eye(4) if model is None else model
    mv = np.asarray(view) @ np.asarray(model)
    p = np.asarray(vertices, dtype=np.float64)
    eye = p @ mv[:3, :3].T + mv[:3, 3]
    clip = np.concatenate([eye, np.ones((len(eye), 1))], axis=1) @ np.asarray(projection).T
    return viewport(clip, width, height)
