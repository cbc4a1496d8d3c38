"""The controller's 3-D pipeline (firmware.pipeline3d): wall seconds per frame.

``python -m tools.bench three_d`` ->
  three_d_frame_320_s            one 320 x 240 frame of a 1,000-triangle Gouraud-shaded sphere
                                 (two lights) with the Z-buffer, through the whole pipeline
                                 (vertex stage, culling, clipping, set-up, edge functions,
                                 Z-buffer, shading); best of 5
  three_d_reference_320_s        the test suite's plain numpy reference renderer (a loop over
                                 triangles, every pixel of the screen per triangle; coverage and
                                 depth only) on the same 1,000 triangles, same run; best of 3
  three_d_frame_vs_reference     the first divided by the second
  three_d_<method>_320_s         the same frame with each hidden-surface method
  three_d_phong_320_s            the Z-buffer frame with Phong shading
This is the controller's numpy pipeline, not the SM: the SMs' frame is `python -m tools.bench sm`'s
``sm_frame_320_s`` (see docs/three_d.md).
"""
from __future__ import annotations

import time

import numpy as np

from firmware.pipeline3d import (METHODS, DistantLight, Lighting, Mesh, PointLight, look_at, perspective,
                                 project_vertices, render)
from firmware.pipeline3d.shapes import sphere


def _best(fn, n):
    best = float("inf")
    for _ in range(n):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def run() -> dict:
    from tests.firmware.test_pipeline3d import reference_zbuffer
    v, f = sphere()
    mesh = Mesh(v, f, colours=(0.9, 0.5, 0.2))
    lights = Lighting(ambient=(0.3, 0.3, 0.3), lights=[PointLight((3, 4, 5)), DistantLight((-1, 0.5, 1))])
    view = look_at((0, 0.4, 2.6), (0, 0, 0))
    proj = perspective(60, 320 / 240, 0.5, 10)
    out = {}
    frame = _best(lambda: render(mesh, view, proj, 320, 240, lights, shading="gouraud"), 5)
    window = project_vertices(mesh.vertices, view, proj, 320, 240)[mesh.faces]
    ref = _best(lambda: reference_zbuffer(window, 320, 240), 3)
    out["three_d_frame_320_s"] = round(frame, 4)
    out["three_d_reference_320_s"] = round(ref, 4)
    out["three_d_frame_vs_reference"] = round(frame / ref, 3)
    for m in METHODS:
        out[f"three_d_{m}_320_s"] = round(_best(lambda: render(mesh, view, proj, 320, 240, lights, method=m), 3), 4)
    out["three_d_phong_320_s"] = round(_best(lambda: render(mesh, view, proj, 320, 240, lights, shading="phong"), 3), 4)
    return out
