"""The controller's 3-D pipeline (firmware.pipeline3d) against a plain numpy reference.

The reference renderer below is written here, independently of the firmware: a loop over
triangles, each tested at *every* pixel centre of the screen, the top-left rule stated by
where the third vertex lies (a horizontal edge with the triangle below it is a top edge; an
edge with the triangle on its right is a left edge), and a Z-buffer with the notes' strict
``z < d``.  Coverage and depth are compared exactly (both snap to 1/16 pixel and a 24-bit
depth, integer arithmetic), shading within 1e-9 (a different order of float operations).
"""
import numpy as np
import pytest

from devices.framebuffer import FrameBuffer, VideoMemory
from firmware.pipeline3d import (METHODS, DistantLight, Lighting, Material, Mesh, PointLight, look_at,
                                 ortho, perspective, project_vertices, render, rotate, translate)
from firmware.pipeline3d.clip import NEAR, clip_triangles
from firmware.pipeline3d.raster import fragments, setup
from firmware.pipeline3d import shapes
from firmware.pipeline3d.shapes import cube, sphere
from firmware.pipeline3d.transform import DEPTH_MAX

W, H = 96, 72


# ---------------------------------------------------------------- the reference renderer
def reference_zbuffer(window: np.ndarray, width: int, height: int):
    """Window triangles (T, 3, 3) -> (item, depth) by the textbook loop over polygons."""
    X = np.rint(window[..., 0] * 16).astype(np.int64)
    Y = np.rint(window[..., 1] * 16).astype(np.int64)
    Z = np.clip(np.rint(window[..., 2] * DEPTH_MAX), 0, DEPTH_MAX).astype(np.int64)
    gy, gx = np.mgrid[0:height, 0:width]
    sx, sy = gx * 16 + 8, gy * 16 + 8
    depth = np.full((height, width), DEPTH_MAX, dtype=np.int64)      # d(i, j) = infinite
    item = np.full((height, width), -1, dtype=np.int64)               # c(i, j) = background
    for t in range(len(X)):
        x, y, z = X[t], Y[t], Z[t]
        area = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0])
        if area == 0:
            continue
        inside = np.ones((height, width), dtype=bool)
        weights = []
        for i in range(3):
            j, k = (i + 1) % 3, (i + 2) % 3
            # edge j -> k, the opposite vertex i; signed so that the inside is positive
            e = ((x[k] - x[j]) * (sy - y[j]) - (y[k] - y[j]) * (sx - x[j])) * np.sign(area)
            ex, ey = x[k] - x[j], y[k] - y[j]
            third_below = (y[i] > y[j])
            # which side of the edge line is the third vertex on, to the right (+x)?
            third_right = ((x[i] - x[j]) * ey - (y[i] - y[j]) * ex) * np.sign(ey) > 0 if ey else False
            top = ey == 0 and third_below
            left = ey != 0 and third_right
            inside &= (e > 0) | ((e == 0) & (top or left))
            weights.append(e)
        zpix = (weights[0] * z[0] + weights[1] * z[1] + weights[2] * z[2]) // abs(area)
        write = inside & (zpix < depth)
        depth[write] = zpix[write]
        item[write] = t
    return item, depth


def random_scene(seed: int, n: int = 25):
    rng = np.random.default_rng(seed)
    centres = rng.uniform([-1.5, -1.2, -7], [1.5, 1.2, -3], size=(n, 3))
    v = (centres[:, None, :] + rng.normal(0, 0.7, size=(n, 3, 3))).reshape(-1, 3)
    return Mesh(v, np.arange(3 * n).reshape(n, 3), colours=rng.uniform(0.2, 1, size=(n, 3)))


LIGHTS = Lighting(ambient=(0.2, 0.2, 0.25), lights=[PointLight((2, 3, 2), (0.9, 0.9, 0.8)),
                                                    DistantLight((-1, 1, 1), (0.3, 0.3, 0.4))])
PERSP = perspective(55, W / H, 0.5, 20)
ORTHO = ortho(-3, 3, -2.25, 2.25, 0.5, 20)


@pytest.mark.parametrize("projection", [PERSP, ORTHO], ids=["perspective", "parallel"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_zbuffer_matches_the_reference_exactly(projection, seed):
    mesh = random_scene(seed)
    frame = render(mesh, np.eye(4), projection, W, H, LIGHTS, cull=False)
    window = project_vertices(mesh.vertices, np.eye(4), projection, W, H)[mesh.faces]
    item, depth = reference_zbuffer(window, W, H)
    assert (frame.face >= 0).sum() > 500                    # the scene is really on the screen
    np.testing.assert_array_equal(frame.face, item)          # mesh faces == triangles here
    np.testing.assert_array_equal(frame.depth, depth)


def test_gouraud_and_phong_match_the_reference_shading():
    mesh = random_scene(4)
    frame = render(mesh, np.eye(4), PERSP, W, H, LIGHTS, shading="gouraud", cull=False)
    phong = render(mesh, np.eye(4), PERSP, W, H, LIGHTS, shading="phong", cull=False)
    window = project_vertices(mesh.vertices, np.eye(4), PERSP, W, H)[mesh.faces]
    clip_w = -mesh.vertices[mesh.faces][..., 2]                   # w = -z_eye for a perspective
    item, _ = reference_zbuffer(window, W, H)
    mat, amb = mesh.material, np.array(LIGHTS.ambient)

    def light(p, n, od):                                         # Foley eq. 16.14, by hand
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        v = -p / np.linalg.norm(p, axis=-1, keepdims=True)
        out = mat.ka * amb * od
        for lt in LIGHTS.lights:
            if isinstance(lt, PointLight):
                l = np.array(lt.position) - p
            else:
                l = np.broadcast_to(np.array(lt.direction, float), p.shape)
            l = l / np.linalg.norm(l, axis=-1, keepdims=True)
            nl = np.sum(n * l, axis=-1, keepdims=True)
            r = 2 * nl * n - l
            spec = np.where(nl > 0, mat.ks * np.maximum(np.sum(r * v, -1, keepdims=True), 0) ** mat.shininess, 0)
            out = out + np.array(lt.intensity) * (mat.kd * od * np.maximum(nl, 0) + spec)
        return np.clip(out, 0, 1)

    ys, xs = np.nonzero(item >= 0)
    t = item[ys, xs]
    tri = window[t]
    px, py = xs + 0.5, ys + 0.5
    X, Y = np.rint(tri[..., 0] * 16) / 16, np.rint(tri[..., 1] * 16) / 16
    def cross(a, b, qx, qy):
        return (X[:, b] - X[:, a]) * (qy - Y[:, a]) - (Y[:, b] - Y[:, a]) * (qx - X[:, a])
    b = np.stack([cross(1, 2, px, py), cross(2, 0, px, py), cross(0, 1, px, py)], axis=1)
    b = b / b.sum(axis=1, keepdims=True)
    b = b / clip_w[t]
    b = b / b.sum(axis=1, keepdims=True)
    faces = mesh.faces[t]
    od = mesh.colours[t]
    vcol = np.stack([light(mesh.vertices[faces[:, k]], mesh.normals[faces[:, k]], od) for k in range(3)], 1)
    gouraud = np.einsum("nk,nkc->nc", b, vcol)
    np.testing.assert_allclose(frame.rgb[ys, xs], gouraud, atol=1e-9)
    p = np.einsum("nk,nkc->nc", b, mesh.vertices[faces])
    n = np.einsum("nk,nkc->nc", b, mesh.normals[faces])
    np.testing.assert_allclose(phong.rgb[ys, xs], light(p, n, od), atol=1e-9)
    assert np.abs(phong.rgb[ys, xs] - gouraud).max() > 0.01     # Phong really differs


# ---------------------------------------------------------------- the fill rule
def coverage_count(window, width=W, height=H):
    s, _, _ = setup(np.asarray(window, float), width, height)
    count = np.zeros(width * height, dtype=np.int64)
    for _, px, py, _ in fragments(s):
        np.add.at(count, py * width + px, 1)
    return count.reshape(height, width)


def test_two_triangles_sharing_an_edge_cover_each_pixel_exactly_once():
    # corners on pixel centres, so the shared diagonal and the outer edges run through samples
    a, b, c, d = (10.5, 5.5, 0), (60.5, 5.5, 0), (60.5, 45.5, 0), (10.5, 45.5, 0)
    count = coverage_count([[a, b, c], [a, c, d]])
    assert count.max() == 1
    # the square covers the samples with 10.5 <= x < 60.5 and 5.5 <= y < 45.5: top-left rule
    expect = np.zeros((H, W), dtype=np.int64)
    expect[5:45, 10:60] = 1
    np.testing.assert_array_equal(count, expect)
    # the whole screen by two triangles: every pixel exactly once
    full = coverage_count([[(0, 0, 0), (W, 0, 0), (W, H, 0)], [(0, 0, 0), (W, H, 0), (0, H, 0)]])
    assert (full == 1).all()


def test_a_fan_of_triangles_round_a_sample_covers_no_pixel_twice():
    rng = np.random.default_rng(7)
    centre = np.array([40.5, 30.5, 0])
    angles = np.sort(rng.uniform(0, 2 * np.pi, 9))
    radii = rng.uniform(10, 25, 9)
    rim = np.stack([centre[0] + radii * np.cos(angles), centre[1] + radii * np.sin(angles), np.zeros(9)], 1)
    rim[::3, :2] = np.rint(rim[::3, :2]) + 0.5                   # some rim vertices on samples too
    tris = [[centre, rim[i], rim[(i + 1) % 9]] for i in range(9)]
    count = coverage_count(tris)
    assert count.max() == 1 and count[30, 40] == 1 and count.sum() > 500


# ---------------------------------------------------------------- back faces
def test_back_faces_produce_no_fragments():
    front = [[-1, 1, -4], [1, -1, -4], [-1, -1, -4]]             # clockwise as the eye sees it
    m_front = Mesh(front, [[0, 1, 2]])
    m_back = Mesh(front, [[0, 2, 1]])
    f = render(m_front, np.eye(4), PERSP, W, H)
    b = render(m_back, np.eye(4), PERSP, W, H)
    assert f.counters["fragments"] > 100 and (f.face == 0).sum() == f.counters["fragments"]
    assert b.counters["back_faces_culled"] == 1
    assert b.counters.get("fragments", 0) == 0 and (b.face < 0).all()
    # a cube under a parallel projection: the notes' "remove 50% of polygons"
    v, faces = cube()
    view = look_at((3, 2, 4), (0, 0, 0))
    assert render(Mesh(v, faces), view, ORTHO, W, H).counters["back_faces_culled"] == 6
    # a sphere under a perspective projection: more than half
    v, faces = sphere()
    s = render(Mesh(v, faces), look_at((0, 0, 3), (0, 0, 0)), PERSP, W, H)
    assert s.counters["back_faces_culled"] > 500


# ---------------------------------------------------------------- projections
def test_a_perspective_cubes_vanishing_points_are_where_the_projection_puts_them():
    v, _ = cube()
    fovy, aspect = 50.0, W / H
    model = translate(0.3, -0.2, -6) @ rotate(30, (0, 1, 0)) @ rotate(-20, (1, 0, 0))
    win = project_vertices(v, np.eye(4), perspective(fovy, aspect, 0.5, 20), W, H, model=model)
    f = 1 / np.tan(np.radians(fovy) / 2)
    for axis in range(3):
        # the cube's 4 edges parallel to this axis: vertex pairs differing in that coordinate only
        bit = 1 << (2 - axis)
        pairs = [(i, i | bit) for i in range(8) if not i & bit]
        d = model[:3, :3] @ np.eye(3)[axis]
        if d[2] > 0:
            d = -d                                               # the direction receding from the eye
        vp = np.array([(1 + f / aspect * d[0] / -d[2]) * W / 2, (1 - f * d[1] / -d[2]) * H / 2])
        for i, j in pairs:                                        # each image line passes through vp
            p, q = win[i, :2], win[j, :2]
            dist = abs((q[0] - p[0]) * (vp[1] - p[1]) - (q[1] - p[1]) * (vp[0] - p[0])) / np.hypot(*(q - p))
            assert dist < 1e-6
    # under a parallel projection the same edges stay parallel: no vanishing point
    win = project_vertices(v, np.eye(4), ORTHO, W, H, model=model)
    for axis in range(3):
        bit = 1 << (2 - axis)
        dirs = np.array([win[i | bit, :2] - win[i, :2] for i in range(8) if not i & bit])
        np.testing.assert_allclose(dirs, np.broadcast_to(dirs[0], dirs.shape), atol=1e-9)


def test_near_plane_clipping_keeps_exactly_the_part_in_front():
    # identity "projection": clip = (x, y, z, 1), near plane z >= -1
    tri = np.array([[[0, 0, -3, 1], [4, 0, 1, 1], [0, 4, 1, 1]]], float)
    out, ids = clip_triangles(tri, np.array([5]), [NEAR])
    assert len(out) == 2 and (ids == 5).all()
    assert (out[..., 2] >= -1 - 1e-12).all()
    def area(t):
        return 0.5 * np.linalg.norm(np.cross(t[:, 1, :3] - t[:, 0, :3], t[:, 2, :3] - t[:, 0, :3]), axis=1).sum()
    # the part with z >= -1 is the triangle minus the corner cut off at a quarter of the way
    whole = area(tri)
    assert area(out) == pytest.approx(whole * (1 - 0.5 ** 2))
    # and a floor running behind the eye renders without a fragment behind the near plane
    floor = Mesh([[-20, -1, 5], [20, -1, 5], [20, -1, -30], [-20, -1, -30]], [[0, 2, 1], [0, 3, 2]])
    fr = render(floor, np.eye(4), PERSP, W, H, cull=False)
    assert fr.counters["triangles_clipped"] >= 1
    assert (fr.face[-1] >= 0).all() and (fr.depth[fr.face >= 0] < DEPTH_MAX).all()


def test_lighting_terms_at_a_square_facing_a_distant_light():
    sq = Mesh([[-1, 1, -3], [1, 1, -3], [1, -1, -3], [-1, -1, -3]], [[0, 1, 2], [0, 2, 3]],
              colours=(0.5, 0.4, 0.2), material=Material(ka=0.1, kd=0.6, ks=0.25, shininess=8))
    lit = Lighting(ambient=(1, 1, 1), lights=[DistantLight((0, 0, 1))])
    fr = render(sq, np.eye(4), ORTHO, W, H, lit, shading="flat")
    od = np.array([0.5, 0.4, 0.2])
    # N . L = 1, R = V = +z: ka Od + kd Od + ks
    np.testing.assert_allclose(fr.rgb[H // 2, W // 2], 0.1 * od + 0.6 * od + 0.25)
    assert np.unique(fr.rgb[fr.face >= 0], axis=0).shape[0] == 1


# ---------------------------------------------------------------- hidden-surface methods
def cyclic_strips():
    """Three strips overlapping cyclically (``shapes.cyclic_strips``): A over B, B over C, C over A."""
    v, f, c = shapes.cyclic_strips()
    return Mesh(v, f, colours=c)


def piercing_pair():
    """One triangle passing through another (``shapes.piercing_pair``)."""
    return Mesh(*shapes.piercing_pair())


def test_painters_algorithm_fails_on_cyclic_overlap_and_piercing_where_the_zbuffer_does_not():
    for mesh in (cyclic_strips(), piercing_pair()):
        z = render(mesh, np.eye(4), PERSP, W, H, cull=False, method="zbuffer")
        p = render(mesh, np.eye(4), PERSP, W, H, cull=False, method="painter")
        w = render(mesh, np.eye(4), PERSP, W, H, cull=False, method="warnock")
        assert (z.face >= 0).sum() == (p.face >= 0).sum()          # the same pixels are drawn ...
        assert (z.face != p.face).sum() > 20                       # ... some with the wrong polygon
        np.testing.assert_array_equal(w.face, z.face)
    # the strips really overlap cyclically: each strip is seen in front of the next one somewhere
    z = render(cyclic_strips(), np.eye(4), PERSP, W, H, cull=False)
    strip = np.where(z.face >= 0, z.face // 2, -1)
    seen = {k: (strip == k).sum() for k in range(3)}
    assert all(n > 50 for n in seen.values())


SCENES = {
    "cube": lambda: (Mesh(*cube()), look_at((3, 2.5, 4), (0, 0, 0))),
    "sphere": lambda: (Mesh(*sphere(9, 12)), look_at((0.5, 1, 3), (0, 0, 0))),
    "random": lambda: (random_scene(5), np.eye(4)),
    "cyclic": lambda: (cyclic_strips(), np.eye(4)),
}


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_warnock_gives_the_zbuffers_image(scene):
    mesh, view = SCENES[scene]()
    for cull in (True, False):
        z = render(mesh, view, PERSP, W, H, LIGHTS, cull=cull)
        w = render(mesh, view, PERSP, W, H, LIGHTS, cull=cull, method="warnock")
        np.testing.assert_array_equal(w.face, z.face)
        np.testing.assert_array_equal(w.depth, z.depth)
        np.testing.assert_array_equal(w.rgb, z.rgb)
        assert w.counters["warnock_areas"] > 1


def test_warnock_meets_all_four_of_the_notes_classes():
    mesh, view = SCENES["random"]()
    c = render(mesh, view, PERSP, W, H, cull=False, method="warnock").counters
    for kind in ("surrounding", "intersecting", "contained", "disjoint"):
        assert c[f"warnock_{kind}"] > 0, kind
    # where one polygon pierces another, no area above a pixel decides: down to single pixels
    c = render(piercing_pair(), np.eye(4), PERSP, W, H, cull=False, method="warnock").counters
    assert c["warnock_pixel_depth_compares"] > 0


def test_backface_removal_alone_is_exact_for_one_convex_object_only():
    mesh, view = SCENES["sphere"]()
    z = render(mesh, view, PERSP, W, H)
    b = render(mesh, view, PERSP, W, H, method="backface")
    np.testing.assert_array_equal(b.face, z.face)
    mesh = random_scene(6)
    z = render(mesh, np.eye(4), PERSP, W, H, cull=False)
    b = render(mesh, np.eye(4), PERSP, W, H, cull=False, method="backface")
    assert (b.face != z.face).sum() > 50


def test_unknown_method_and_shading_are_refused():
    mesh = Mesh(*cube())
    with pytest.raises(ValueError, match="hidden-surface method"):
        render(mesh, np.eye(4), PERSP, method="scanline")
    with pytest.raises(ValueError, match="shading"):
        render(mesh, np.eye(4), PERSP, shading="toon")


# ---------------------------------------------------------------- determinism, output
@pytest.mark.parametrize("method", METHODS)
def test_the_same_inputs_give_the_same_pixels_and_counts(method):
    mesh, view = SCENES["sphere"]()
    a = render(mesh, view, PERSP, W, H, LIGHTS, shading="phong", method=method)
    b = render(mesh, view, PERSP, W, H, LIGHTS, shading="phong", method=method)
    assert a.counters == b.counters
    np.testing.assert_array_equal(a.rgb, b.rgb)
    np.testing.assert_array_equal(a.depth, b.depth)


def test_a_frame_goes_into_a_frame_buffer():
    mesh, view = SCENES["cube"]()
    fr = render(mesh, view, PERSP, W, H, LIGHTS)
    fb24 = FrameBuffer(VideoMemory(FrameBuffer.bytes_needed(W, H, 24)), W, H, 24)
    fr.write_to(fb24)
    np.testing.assert_array_equal(fb24.pixels(), fr.rgb_bytes())
    fb8 = FrameBuffer(VideoMemory(FrameBuffer.bytes_needed(W, H, 8)), W, H, 8)
    fr.write_to(fb8)
    np.testing.assert_array_equal(fb8.pixels(), fr.colour_index())
    back = fb8.rgb_rows(range(H))
    # the 3-3-2 palette: red and green within half of 1/7, blue within half of 1/3
    err = np.abs(back.astype(float) / (255 if back.dtype == np.uint8 else 1) - fr.rgb).max(axis=(0, 1))
    assert (err <= np.array([1 / 14, 1 / 14, 1 / 6]) + 1e-6).all()
