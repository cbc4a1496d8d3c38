"""The gpu board's 3-D pipeline: vertex.asm and fragment.asm on the SMs (firmware.sm.pipeline3d).

The reference below is plain numpy written here: a loop over the set-up triangles, each tested
at every pixel centre of the screen with the top-left rule stated by where the third vertex
lies, the notes' Z-buffer (strict ``z < d``, submission order).  Given the same set-up (the
vertex stage's float32 output snapped to 1/16 pixel) the SM's coverage and depth are compared
exactly; depth is the triangle's plane in 1/64 depth units, which the test also checks against
the exact barycentric depth (within 2 units of 2^24).  Shading: the SM interpolates in float32
and writes 8 bits per channel; stated tolerance 1/255 against float64 interpolation of the same
corner colours, 2/255 against the controller's whole float64 pipeline.
"""
import numpy as np
import pytest

from devices.sm.config import SMConfig
from devices.sm.gpu import GPU
from firmware.pipeline3d import DistantLight, Lighting, Material, Mesh, PointLight, look_at, perspective, render
from firmware.pipeline3d.lighting import illuminate
from firmware.pipeline3d.shapes import cube, sphere
from firmware.pipeline3d.transform import DEPTH_MAX, normal_matrix
from firmware.sm.pipeline3d import ColourTarget, FragmentOps, SMPipeline3D, StencilTest, guard_band

W, H = 64, 48
WORK = 1 << 16                       # the colour buffer below, the 3-D work area from here
LIGHTS = Lighting(ambient=(0.2, 0.2, 0.25), lights=[PointLight((2, 3, 2), (0.9, 0.9, 0.8)),
                                                    DistantLight((-1, 1, 1), (0.3, 0.3, 0.4))])
PERSP = perspective(55, W / H, 0.5, 20)


def board():
    gpu = GPU(SMConfig(), n_sms=2, memory=1 << 20)
    return gpu, SMPipeline3D(gpu, WORK, gpu.dram.size - WORK)


def rgba(gpu, w=W, h=H):
    """The RGBA colour buffer at byte 0: (H, W, 4) ints."""
    px = gpu.dram.words[:w * h].reshape(h, w)
    return np.stack([(px >> (8 * k)) & 255 for k in range(4)], axis=-1).astype(np.int64)


def draw(mesh, view=np.eye(4), projection=PERSP, ops=None, lights=LIGHTS, **kw):
    gpu, pipe = board()
    frame = pipe.render(mesh, view, projection, W, H, lights, target=ColourTarget(0, 4 * W, "rgba"), ops=ops, **kw)
    return gpu, pipe, frame


def random_scene(seed: int, n: int = 25):
    rng = np.random.default_rng(seed)
    centres = rng.uniform([-1.5, -1.2, -7], [1.5, 1.2, -3], size=(n, 3))
    v = (centres[:, None, :] + rng.normal(0, 0.7, size=(n, 3, 3))).reshape(-1, 3)
    return Mesh(v, np.arange(3 * n).reshape(n, 3), colours=rng.uniform(0.2, 1, size=(n, 3)))


# ---------------------------------------------------------------- the reference
def covers(x, y, width=W, height=H):
    """Sub-pixel integer corners (3,) each -> (H, W) bool and the three edge weights, by hand."""
    gy, gx = np.mgrid[0:height, 0:width]
    sx, sy = gx * 16 + 8, gy * 16 + 8
    area = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0])
    inside = np.ones((height, width), dtype=bool)
    weights = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        e = ((x[k] - x[j]) * (sy - y[j]) - (y[k] - y[j]) * (sx - x[j])) * np.sign(area)
        ex, ey = x[k] - x[j], y[k] - y[j]
        third_below = y[i] > y[j]
        third_right = ((x[i] - x[j]) * ey - (y[i] - y[j]) * ex) * np.sign(ey) > 0 if ey else False
        top = ey == 0 and third_below
        left = ey != 0 and third_right
        inside &= (e > 0) | ((e == 0) & (top or left))
        weights.append(e)
    return inside, np.stack(weights, axis=-1), abs(area)


def reference(frame):
    """(item, depth, rgb) of the frame's set-up triangles: the textbook loop over polygons."""
    s = frame.setup
    depth = np.full((H, W), DEPTH_MAX, dtype=np.int64)
    item = np.full((H, W), -1, dtype=np.int64)
    rgb = np.zeros((H, W, 3))
    gy, gx = np.mgrid[0:H, 0:W]
    for t in range(len(s)):
        inside, w, area = covers(s.x[t], s.y[t])
        ys, xs = np.nonzero(inside)
        z = frame.plane_depth(np.full(len(xs), t), xs, ys)
        exact = (w[ys, xs] * s.z[t]).sum(axis=1) // area
        assert np.abs(z - exact).max(initial=0) <= 2          # the plane is the barycentric depth
        win = z < depth[ys, xs]
        ys, xs, z = ys[win], xs[win], z[win]
        depth[ys, xs] = z
        item[ys, xs] = t
        b = w[ys, xs] / frame.corner_w[t]                      # perspective-correct weights
        b = b / b.sum(axis=1, keepdims=True)
        rgb[ys, xs] = b @ frame.corner_colours[t]
    return item, depth, rgb


# ---------------------------------------------------------------- the image against the reference
@pytest.mark.parametrize("seed", [1, 2])
def test_coverage_and_depth_match_the_reference_exactly_and_shading_within_one_level(seed):
    gpu, pipe, frame = draw(random_scene(seed))
    item, depth, rgb = reference(frame)
    img = rgba(gpu)
    written = img[..., 3] > 0                                  # alpha 1: written
    assert written.sum() > 400
    np.testing.assert_array_equal(written, item >= 0)
    np.testing.assert_array_equal(pipe.depth(frame), depth)
    assert np.abs(img[..., :3][written] - np.rint(rgb[written] * 255)).max() <= 1


def test_the_whole_sm_pipeline_agrees_with_the_controllers():
    v, f = sphere(11, 13)
    mesh = Mesh(v, f, colours=(0.9, 0.5, 0.2), material=Material(shininess=7.5))
    view = look_at((0, 0.4, 2.6), (0, 0, 0))
    gpu, pipe, frame = draw(mesh, view)
    ctl = render(mesh, view, PERSP, W, H, LIGHTS, shading="gouraud")
    img = rgba(gpu)
    sm_cov, ctl_cov = img[..., 3] > 0, ctl.face >= 0
    # float32 vertices snap differently from float64 ones now and then: a sub-pixel, an edge pixel
    assert (sm_cov != ctl_cov).sum() <= 0.005 * ctl_cov.sum()
    both = sm_cov & ctl_cov
    assert np.abs(img[..., :3][both] - ctl.rgb_bytes()[both]).max() <= 2
    assert np.abs(pipe.depth(frame)[both] - ctl.depth[both]).max() <= 64


def test_phong_shading_lights_each_fragment_as_the_controllers_phong():
    v, f = sphere(11, 13)
    mesh = Mesh(v, f, colours=(0.9, 0.5, 0.2), material=Material(ks=0.6, shininess=12.25))
    view = look_at((0, 0.4, 2.6), (0, 0, 0))
    gpu, pipe, frame = draw(mesh, view, shading="phong")
    ctl = render(mesh, view, PERSP, W, H, LIGHTS, shading="phong")
    gouraud = render(mesh, view, PERSP, W, H, LIGHTS, shading="gouraud")
    img = rgba(gpu)
    both = (img[..., 3] > 0) & (ctl.face >= 0)
    assert both.sum() > 500
    assert np.abs(img[..., :3][both] - ctl.rgb_bytes()[both]).max() <= 2
    # and it is Phong's picture, not Gouraud's: the highlight differs
    assert np.abs(img[..., :3][both] - gouraud.rgb_bytes()[both]).max() > 10


def test_the_vertex_stage_transforms_and_lights_as_the_controller():
    v, f = sphere(7, 9)
    mat = Material(ka=0.3, kd=0.6, ks=0.5, shininess=7.5)
    mesh = Mesh(v, f, material=mat)
    view = look_at((0.3, 0.4, 2.6), (0, 0, 0))
    _, _, frame = draw(mesh, view)
    eye = v @ view[:3, :3].T + view[:3, 3]
    clip = np.concatenate([eye, np.ones((len(v), 1))], axis=1) @ PERSP.T
    np.testing.assert_allclose(frame.clip, clip, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(frame.eye, eye, rtol=1e-5, atol=1e-5)
    nrm = mesh.normals @ normal_matrix(view).T
    lights = LIGHTS.eye_space(view)
    # D and S are the lit colour of a white object and of a black one (before the clip to 1)
    black = illuminate(eye, nrm, np.zeros_like(eye), Material(0, 0, mat.ks, mat.shininess), (0, 0, 0), lights, False)
    np.testing.assert_allclose(frame.lit[:, 3:6], black, atol=2e-5)
    white = illuminate(eye, nrm, np.ones_like(eye), Material(mat.ka, mat.kd, 0, 1), LIGHTS.ambient, lights, False)
    np.testing.assert_allclose(np.minimum(frame.lit[:, 0:3], 1), white, atol=2e-5)
    unit = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    np.testing.assert_allclose(pipe_normals(frame), unit, atol=1e-5)


def pipe_normals(frame):
    """The vertex stage's unit eye normals (the corners' attributes Phong interpolates)."""
    return frame.normals


# ---------------------------------------------------------------- the fill rule, back faces
def square(z=-3.0, size=1.0, colour=(0.8, 0.2, 0.2)):
    """Two triangles sharing the diagonal, clockwise seen from +z (front faces)."""
    v = np.array([[-size, -size, z], [-size, size, z], [size, size, z], [size, -size, z]])
    return Mesh(v, [[0, 1, 2], [0, 2, 3]], colours=colour)


COUNT = FragmentOps(depth_func="always", depth_write=False,
                    stencil=StencilTest(func="always", depth_pass="incr"))


def test_two_triangles_sharing_an_edge_cover_each_pixel_exactly_once():
    gpu, pipe, frame = draw(square(size=1.1), ops=COUNT)      # the stencil counts fragments per pixel
    count = pipe.stencil(frame)
    union = np.zeros((H, W), dtype=bool)
    for t in range(2):
        union |= covers(frame.setup.x[t], frame.setup.y[t])[0]
    assert union.sum() > 300
    np.testing.assert_array_equal(count, union.astype(np.int64))


def test_back_faces_produce_no_fragments():
    away = square()
    away.faces = away.faces[:, [0, 2, 1]]                   # counter-clockwise seen from the eye
    gpu, pipe, frame = draw(away, ops=COUNT)
    assert frame.counters["back_faces_culled"] == 2
    assert frame.counters.get("quads", 0) == 0 and frame.counters.get("fragment_launches", 0) == 0
    assert pipe.stencil(frame).max() == 0 and not rgba(gpu).any()
    # a cube seen from a corner: three faces (six triangles) turned away never reach the SM, and
    # the three it shows (a convex object) give every pixel at most one fragment
    v, f = cube(0.8)
    gpu, pipe, frame = draw(Mesh(v, f), look_at((2, 2, 3), (0, 0, 0)), ops=COUNT)
    assert frame.counters["back_faces_culled"] == 6
    assert pipe.stencil(frame).max() == 1 and (pipe.stencil(frame) == 1).sum() > 300


def test_the_same_inputs_give_the_same_cycles_and_pixels():
    runs = [draw(random_scene(5)) for _ in range(2)]
    (g1, p1, f1), (g2, p2, f2) = runs
    assert f1.counters == f2.counters and f1.cycles > 0
    np.testing.assert_array_equal(g1.dram.words, g2.dram.words)


# ---------------------------------------------------------------- per-fragment operations
def test_the_scissor_rectangle_clips():
    gpu, _, _ = draw(square(size=1.5))
    full = rgba(gpu)
    gpu, _, _ = draw(square(size=1.5), ops=FragmentOps(scissor=(10, 8, 20, 15)))
    cut = rgba(gpu)
    inside = np.zeros((H, W), dtype=bool)
    inside[8:23, 10:30] = True
    np.testing.assert_array_equal(cut[inside], full[inside])
    assert (full[..., 3][~inside] > 0).any() and not (cut[..., 3][~inside] > 0).any()


def test_the_alpha_test_discards_fragments_below_its_reference():
    mesh = square(size=1.1)
    ops = FragmentOps(alpha_test=("greater", 0.5))
    gpu, _, frame = draw(mesh, ops=ops, alpha=[0.8, 0.3])
    img = rgba(gpu)
    a = covers(frame.setup.x[0], frame.setup.y[0])[0]
    b = covers(frame.setup.x[1], frame.setup.y[1])[0]
    kept = frame.setup_faces[0] == 0
    np.testing.assert_array_equal(img[..., 3] > 0, a if kept else b)
    assert np.all(img[..., 3][img[..., 3] > 0] == round(0.8 * 255))


def test_the_stencil_test_masks_and_its_operations_write():
    gpu, pipe = board()
    target = ColourTarget(0, 4 * W, "rgba")
    mask = FragmentOps(depth_func="always", stencil=StencilTest(func="always", ref=1, depth_pass="replace"))
    # pass 1: a small square writes 1 into the stencil buffer (colour too)
    f1 = pipe.render(square(size=0.5), np.eye(4), PERSP, W, H, LIGHTS, target=target, ops=mask)
    ones = pipe.stencil(f1) == 1
    assert ones.sum() > 50
    gpu.dram.words[:W * H] = 0
    # pass 2: a big square where the stencil equals 1 only, the stencil buffer kept
    only = FragmentOps(stencil=StencilTest(func="equal", ref=1, depth_pass="invert", write_mask=0x0F))
    f2 = pipe.render(square(size=1.5, z=-2.5), np.eye(4), PERSP, W, H, LIGHTS, target=target, ops=only,
                     clear_stencil=None)
    np.testing.assert_array_equal(rgba(gpu)[..., 3] > 0, ones)
    # invert under the write mask 0x0F: 1 -> 0x0E where it passed, 0 elsewhere untouched
    s = pipe.stencil(f2)
    assert np.all(s[ones] == 0x0E) and np.all(s[~ones] == 0)


def test_blending_mixes_source_and_destination_by_the_source_alpha():
    gpu, pipe = board()
    dst = np.array([20, 200, 100, 255])
    gpu.dram.words[:W * H] = dst[0] | dst[1] << 8 | dst[2] << 16 | dst[3] << 24
    mesh = square(size=1.5, colour=(1.0, 0.0, 0.5))
    flat = Lighting(ambient=(1, 1, 1), lights=[])                  # the colour times ka ...
    mesh.material = Material(ka=1.0, kd=0.0, ks=0.0)               # ... = the colour itself
    pipe.render(mesh, np.eye(4), PERSP, W, H, flat, target=ColourTarget(0, 4 * W, "rgba"),
                ops=FragmentOps(blend=True), alpha=0.25, shading="flat")
    img = rgba(gpu)
    drawn = img[..., 3] != 255
    assert drawn.sum() > 500
    want = 0.25 * np.array([255, 0, 127.5]) + 0.75 * dst[:3]
    assert np.abs(img[..., :3][drawn] - want).max() <= 1
    assert np.all(img[..., 3][drawn] == round(0.25 * 255))              # the alpha stored is the fragment's


def test_an_8_bit_target_gets_3_3_2_indices():
    gpu, pipe = board()
    mesh = square(size=1.5, colour=(1.0, 0.6, 0.0))
    mesh.material = Material(ka=1.0, kd=0.0, ks=0.0)
    pipe.render(mesh, np.eye(4), PERSP, W, H, Lighting(ambient=(1, 1, 1)), target=ColourTarget(0, W, "332"),
                shading="flat")
    idx = gpu.dram.bytes[:W * H].reshape(H, W)
    assert set(np.unique(idx).tolist()) == {0, 7 << 5 | 4 << 2 | 0}      # 0.6 x 7 = 4.2: level 4


# ---------------------------------------------------------------- limits, refusals
def test_the_guard_band_keeps_the_edge_functions_in_32_bits():
    for w, h in ((64, 48), (320, 240), (480, 480), (640, 480)):
        g = guard_band(w, h)
        assert g > 0 and 2 * 16 * (w + 2 * g) * 16 * (h + 2 * g) < 2 ** 31 and max(w, h) + 2 * g <= 2000
    with pytest.raises(ValueError):
        guard_band(4000, 4000)


def test_unknown_functions_and_shadings_are_refused():
    for ops in (FragmentOps(depth_func="sometimes"), FragmentOps(stencil=StencilTest(fail="explode"))):
        with pytest.raises(ValueError):
            draw(square(), ops=ops)
    with pytest.raises(ValueError, match="gouraud"):
        draw(square(), shading="toon")
