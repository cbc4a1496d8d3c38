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
                             forced ``regenerate`` -- the display processor's pass, binning, and
                             line.asm launched and simulated cycle by cycle on 2 SMs (one launch of
                             16 blocks x 128 threads, ~78,000 warp instructions, ~168,000 cycles: the
                             pixel stores, each lane a different vector, are ~82,000 DRAM
                             transactions, mostly row misses, so the channels set the pace)
  sm_display_file_2k_refresh_fps  the same board and display file, unchanged: 60 Hz REFRESHES
                             (scan-out of the frame buffer onto the tube) per wall second.  Like
                             the raster board, the gpu board re-renders only when the display file
                             changes, so these frames run no kernel; the figure is the scan-out's,
                             not the SMs'.  (A re-render of an unchanged file is not replayed from
                             a cache: the DRAM's open rows, its channels still busy with the last
                             stores and the round-robin pointers differ after every launch, so
                             each re-render really takes different cycles: 167,856, 167,943, ...)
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
