"""The README's table of the notes' hidden-surface algorithms: ``python -m tools.three_d_table``.

Each scene is rendered at 160 x 120 (perspective, fovy 55, two lights, Gouraud) with each method
of ``firmware.pipeline3d`` on the controller -- the pixels whose visible face differs from the
Z-buffer's, the operations it counted -- and, where the method has a kernel path, on the gpu
board's SMs (``firmware.sm.pipeline3d``: vertex.asm and fragment.asm, 2 SMs, a fresh DRAM each
time): the simulated cycles of the vertex and fragment launches.  Z-buffer: the early depth
test; back-face alone: depth test off, submission order; painter's: the controller's depth sort,
depth test off.  Warnock's method has no kernel (it runs on the controller only).
"""
from __future__ import annotations

import sys

import numpy as np

W, H = 160, 120


def scenes():
    from firmware.pipeline3d import Mesh, look_at
    from firmware.pipeline3d.shapes import cyclic_strips, piercing_pair, sphere

    v, f, c = cyclic_strips()
    return [("sphere (1,000 tri, culled)", Mesh(*sphere(), colours=(0.9, 0.5, 0.2)), look_at((0, 0.4, 2.6), (0, 0, 0)),
             True),
            ("cyclic strips (no culling)", Mesh(v, f, colours=c), np.eye(4), False),
            ("piercing pair (no culling)", Mesh(*piercing_pair()), np.eye(4), False)]


def _operations(method: str, c: dict) -> str:
    if method == "zbuffer":
        return f"{c['samples_tested']} samples, {c['depth_tests']} depth tests, {c['depth_passes']} depth writes"
    if method == "backface":
        return f"{c.get('back_faces_culled', 0)} culled, {c['samples_tested']} samples, {c['paint_writes']} paint writes"
    if method == "painter":
        return f"{c['depth_sort_keys']} sort keys, {c['samples_tested']} samples, {c['paint_writes']} paint writes"
    return (f"{c['warnock_areas']} areas, {c['warnock_classifications']} classifications, "
            f"{c['warnock_subdivisions']} subdivisions, {c.get('warnock_pixel_depth_compares', 0)} pixel depth "
            f"compares, {c['samples_tested']} samples")


def sm_cycles(mesh, view, projection, lights, method: str, cull: bool) -> int:
    """The SMs' cycles (vertex + fragment launches) for one frame of ``method`` on a fresh gpu."""
    from devices.sm.config import SMConfig
    from devices.sm.gpu import GPU
    from firmware.sm.pipeline3d import ColourTarget, FragmentOps, SMPipeline3D

    gpu = GPU(SMConfig(), n_sms=2, memory=1 << 20)
    pipe = SMPipeline3D(gpu, 1 << 16, gpu.dram.size - (1 << 16))
    ops = FragmentOps() if method == "zbuffer" else FragmentOps(depth_func="always", depth_write=False)
    frame = pipe.render(mesh, view, projection, W, H, lights, target=ColourTarget(0, W, "332"), ops=ops,
                        order="painter" if method == "painter" else "submission",
                        cull=cull or method == "backface")
    return frame.cycles


def hidden_surface_table() -> str:
    from firmware.pipeline3d import METHODS, DistantLight, Lighting, PointLight, perspective, render

    lights = Lighting(ambient=(0.2, 0.2, 0.25), lights=[PointLight((2, 3, 2), (0.9, 0.9, 0.8)),
                                                        DistantLight((-1, 1, 1), (0.3, 0.3, 0.4))])
    proj = perspective(55, W / H, 0.5, 20)
    rows = ["| scene | algorithm | pixels differing from the Z-buffer | operations counted | simulated SM cycles |",
            "|---|---|---|---|---|"]
    for name, mesh, view, cull in scenes():
        z = render(mesh, view, proj, W, H, lights, cull=cull)
        for m in METHODS:
            fr = z if m == "zbuffer" else render(mesh, view, proj, W, H, lights, cull=cull, method=m)
            differ = int((fr.face != z.face).sum())
            cycles = "controller only" if m == "warnock" else f"{sm_cycles(mesh, view, proj, lights, m, cull):,}"
            rows.append(f"| {name} | {m} | {differ} | {_operations(m, fr.counters)} | {cycles} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    sys.stdout.write(hidden_surface_table())
