"""Streaming-multiprocessor benchmarks: simulated thread-instructions per wall second.

``python -m tools.bench sm`` ->
  sm_thread_instr_per_s      a mixed ALU / memory kernel (per iteration: a coalesced LDG, six
                             FFMA/IADD/IMUL, an SETP, a branch; every 4th iteration a STG), 32-lane
                             warps, 2 SMs x 32 resident warps (4 blocks of 256 threads each), loose
                             round-robin; thread-instructions = active lanes of every issued warp
                             instruction
  sm_thread_instr_per_s_gto  the same kernel under greedy-then-oldest
  sm_ipc                     warp instructions per SM cycle of that run (per SM)
  sm_display_file_2k_fps     the gpu board re-rendering the 2,000-vector display file of
                             ``tools.bench random_scan``: RE-RENDERS per wall second (the fastest
                             of 3; the thread-instruction rates too: best of 3 launches), each one a
                             forced ``regenerate`` -- the display processor's pass, binning (each
                             vector clipped and cut into runs of at most 64 pixels), and line.asm
                             launched and simulated cycle by cycle on 2 SMs (one launch of 11 blocks
                             x 192 threads, one thread per run: 17,053 warp instructions, 5.75 per
                             pixel of each lane in the main loop; 80,737 DRAM transactions, one per
                             pixel, since a warp's lanes are different vectors).  Its cycles are
                             the DRAM's: a launch after another starts with the channels still
                             busy with the last one's ~81,000 stores (1/8 of its channel-busy
                             cycles: ~189,000), which its loads queue behind, so a re-render takes
                             ~190,000 cycles; the first launch on idle DRAM takes 44,685.
  sm_display_file_2k_refresh_fps  the same board and display file, unchanged: 60 Hz REFRESHES
                             (scan-out of the frame buffer onto the tube) per wall second.  Like
                             the raster board, the gpu board re-renders only when the display file
                             changes, so these frames run no kernel; the figure is the scan-out's,
                             not the SMs'.  (A re-render of an unchanged file is not replayed from
                             a cache: the DRAM's open rows, its channels still busy with the last
                             stores and the round-robin pointers differ after every launch, so
                             each re-render really takes different cycles: 190,618, 192,694, ...)
"""
from __future__ import annotations

import time

from devices.sm.asm import assemble
from devices.sm.config import SMConfig
from devices.sm.gpu import GPU

MIXED = """
        S2R   R0, SR_GTID
        SHL   R1, R0, 2             ; my word
        LDC   R2, c[0]              ; iterations
        LI    R3, 1.0001
        LI    R4, 0.5
        MOVI  R5, 0
loop:   LDG   R6, [R1+0]
        FFMA  R7, R6, R3, R4
        FFMA  R8, R7, R3, R4
        IADD  R9, R5, R0
        IMUL  R10, R9, R9
        FFMA  R11, R8, R8, R7
        IADD  R5, R5, 1
        AND   R12, R5, 3
        MOVI  R13, 0
        ISETP.EQ P1, R12, R13
    @P1 STG   [R1+0], R11
        ISETP.LT P0, R5, R2
    @P0 BRA   loop
        EXIT
"""


def thread_instr_per_s(policy: str = "lrr", iterations: int = 24, repeat: int = 3) -> tuple[float, float]:
    """The fastest of ``repeat`` launches (one launch is ~0.1 s: on a shared machine a single
    timing is mostly noise)."""
    cfg = SMConfig(policy=policy)
    gpu = GPU(cfg, n_sms=2, memory=1 << 20)
    k = assemble(MIXED)
    gpu.launch_kernel(k, 2, 256, params=[2])            # warm-up
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = gpu.launch_kernel(k, 8, 256, params=[iterations])
        best = min(best, time.perf_counter() - t0)
    return r.counters["thread_instructions"] / best, r.counters["issued"] / r.cycles / len(gpu.sms)


def display_file_fps(frames: int = 3) -> float:
    from emulator.machine import Machine
    from tools.bench.random_scan import load_vectors

    m = Machine(device="gpu", memory_words=65536)
    load_vectors(m, 2_000)
    fw = m.board.firmware
    fw.regenerate("warm-up")
    best = float("inf")                 # the fastest re-render (see thread_instr_per_s)
    for _ in range(frames):
        t0 = time.perf_counter()
        fw.regenerate("bench")
        best = min(best, time.perf_counter() - t0)
    return 1.0 / best


def display_file_refresh_fps(frames: int = 30) -> float:
    from emulator.machine import Machine
    from tools.bench.random_scan import load_vectors

    m = Machine(device="gpu", memory_words=65536)
    load_vectors(m, 2_000)
    m.run_frames(2)
    t0 = time.perf_counter()
    m.run_frames(frames)
    return frames / (time.perf_counter() - t0)


def run() -> dict:
    rate, ipc = thread_instr_per_s("lrr")
    rate_gto, _ = thread_instr_per_s("gto")
    out = {"sm_thread_instr_per_s": round(rate), "sm_thread_instr_per_s_gto": round(rate_gto),
           "sm_ipc": round(ipc, 3)}
    try:
        from emulator import registry
        registry.entry("gpu")
    except ValueError:
        return out
    out["sm_display_file_2k_fps"] = round(display_file_fps(), 2)
    out["sm_display_file_2k_refresh_fps"] = round(display_file_refresh_fps(), 1)
    return out


if __name__ == "__main__":
    import json
    print(json.dumps(run()))


# ---------------------------------------------------------------- 3-D frames on the SMs (issue 13)
# ``python -m tools.bench sm`` also gives
#   sm_frame_320_s           wall seconds for one 320 x 240 frame of the 1,000-triangle sphere of
#                            ``tools.bench three_d`` (Gouraud, two lights, the Z-buffer) through
#                            firmware.sm.pipeline3d: vertex.asm and fragment.asm simulated cycle by
#                            cycle on 2 SMs, set-up and binning on the controller; best of 3
#   sm_frame_vs_reference    that divided by the test suite's plain numpy reference renderer
#                            (tests/firmware/test_pipeline3d.reference_zbuffer) on the same
#                            triangles, same run, best of 3 (what the cycle model costs)
#   sm_frame_320_cycles      the SMs' cycles for that frame (vertex + fragment launches: simulated
#                            time, the same every run)
def frame3d(repeats: int = 3) -> dict:
    from firmware.pipeline3d import DistantLight, Lighting, Mesh, PointLight, look_at, perspective, project_vertices
    from firmware.pipeline3d.shapes import sphere
    from firmware.sm.pipeline3d import ColourTarget, SMPipeline3D
    from tests.firmware.test_pipeline3d import reference_zbuffer

    W, H = 320, 240
    v, f = sphere()
    mesh = Mesh(v, f, colours=(0.9, 0.5, 0.2))
    lights = Lighting(ambient=(0.3, 0.3, 0.3), lights=[PointLight((3, 4, 5)), DistantLight((-1, 0.5, 1))])
    view = look_at((0, 0.4, 2.6), (0, 0, 0))
    proj = perspective(60, W / H, 0.5, 10)
    fb_bytes = W * H                                      # an 8-bit 3-3-2 frame buffer at DRAM byte 0
    best, cycles = float("inf"), None
    for _ in range(repeats):
        gpu = GPU(SMConfig(), n_sms=2, memory=4 << 20)
        pipe = SMPipeline3D(gpu, -(-fb_bytes // 128) * 128, (4 << 20) - (-(-fb_bytes // 128) * 128))
        t0 = time.perf_counter()
        frame = pipe.render(mesh, view, proj, W, H, lights, shading="gouraud", target=ColourTarget(0, W, "332"))
        best = min(best, time.perf_counter() - t0)
        cycles = frame.cycles
    window = project_vertices(mesh.vertices, view, proj, W, H)[mesh.faces]
    ref = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        reference_zbuffer(window, W, H)
        ref = min(ref, time.perf_counter() - t0)
    return {"sm_frame_320_s": round(best, 3), "sm_frame_vs_reference": round(best / ref, 2),
            "sm_frame_320_cycles": int(cycles)}


_run_2d = run


def run() -> dict:          # noqa: F811  (the 2-D figures above, then the 3-D frame's)
    out = _run_2d()
    out.update(frame3d())
    return out
