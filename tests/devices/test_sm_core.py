"""The streaming multiprocessor, cycle by cycle: tests that read like the manual.

Each test shows the kernel it runs; the cycle counts follow from ``SMConfig``:
a result is ready ``ii - 1 + latency`` cycles after its instruction issues, one warp
instruction per scheduler per cycle, fall-through before taken on a divergent branch.
"""
from __future__ import annotations

import numpy as np
import pytest

from devices.sm.asm import assemble
from devices.sm.config import DRAMConfig, SMConfig
from devices.sm.core import SMFault
from devices.sm.gpu import GPU
from devices.sm.memory import SMMemoryFault

SMALL = SMConfig(warp_size=8, sps=8, sfus=2, lsus=8, max_warps=16, alu_latency=4, sfu_latency=6,
                 shared_latency=5, lsu_latency=10,
                 dram=DRAMConfig(channels=2, base_latency=20, row_miss_cycles=5, bytes_per_cycle=32))


def run(src, cfg=SMALL, grid=1, block=8, params=(), mem=None, n_sms=1, trace=False, shared=0):
    g = GPU(cfg, n_sms=n_sms, memory=1 << 16)
    if mem is not None:
        g.dram.bytes[:len(mem)] = mem
    t = g.trace_on() if trace else None
    r = g.launch_kernel(assemble(src), grid, block, params, shared_bytes=shared)
    return g, r, t


def chain(n):
    return "\n".join(["    IADD R1, R1, 1"] * n + ["    EXIT"])


# ---------------------------------------------------------------------------- ALU timing
@pytest.mark.parametrize("n", [1, 5, 12])
def test_dependent_chain_takes_n_times_latency(n):
    #   IADD R1, R1, 1      ; n times, each waits for the one before (read-after-write)
    #   EXIT
    g, r, _ = run(chain(n))
    assert r.cycles == n * SMALL.alu_latency
    assert r.counters["issued"] == n + 1
    assert g.sms[0].R[1, 0, :8].tolist() == [n] * 8


def test_default_config_chain_uses_the_published_24_cycle_latency():
    g, r, _ = run(chain(3), SMConfig(), block=32)
    assert r.cycles == 3 * 24


def test_fewer_sps_than_lanes_stretch_each_warp_instruction():
    # 8 lanes on 2 SPs: a warp instruction occupies them 4 cycles; the result is ready
    # ii - 1 + latency after issue
    cfg = SMALL.with_(sps=2)
    assert cfg.alu_ii == 4
    _, r, t = run("    MOVI R1, 1\n    MOVI R2, 2\n    MOVI R3, 3\n    EXIT", cfg, trace=True)
    assert [e[0] for e in t] == [0, 4, 8, 9]            # independent: one every ii cycles
    _, r, _ = run(chain(3), cfg)
    assert r.cycles == 3 * (4 - 1 + 4)


def test_latency_many_warps_issue_one_instruction_per_cycle():
    # 4 warps x a chain of 16: warp w issues instruction i at cycle 4 i + w
    n, L = 16, SMALL.alu_latency
    _, r, t = run(chain(n), grid=1, block=8 * L, trace=True)
    assert r.cycles == n * L + L            # the last result at n L + L - 1; four EXITs fill the tail
    issue_cycles = sorted(e[0] for e in t if e[4] < n)
    assert issue_cycles == list(range(n * L))           # every cycle issues: IPC 1
    assert r.counters["issued"] / r.cycles > 0.95
    # half the warps: half the issue rate
    _, r2, _ = run(chain(n), grid=1, block=8 * L // 2)
    assert r2.cycles == n * L + L // 2 - 1
    assert 0.45 < r2.counters["issued"] / r2.cycles < 0.55
    assert r2.counters["stall_dependency"] > 0


def test_two_schedulers_issue_two_per_cycle():
    cfg = SMALL.with_(schedulers=2, sps=16)
    _, r, t = run(chain(8), cfg, block=8 * 8, trace=True)
    per_cycle = np.bincount([e[0] for e in t])
    assert per_cycle.max() == 2
    assert r.cycles == 8 * 4 + 4                        # 4 warps per scheduler, latency 4


# ---------------------------------------------------------------------------- divergence
IF_ELSE = """
        S2R   R0, SR_LANEID
        AND   R1, R0, 1
        MOVI  R9, 0
        ISETP.EQ P0, R1, R9         ; P0: even lane
    @P0 BRA   even                  ; 4
        MOVI  R2, 100               ; 5  odd lanes
        BRA   join                  ; 6
even:   MOVI  R2, 200               ; 7  even lanes
join:   IADD  R3, R2, 1             ; 8  everyone again
        EXIT
"""


def test_if_else_on_lane_parity_runs_both_paths_with_exact_masks_and_reconverges():
    g, r, t = run(IF_ELSE, trace=True)
    k = assemble(IF_ELSE)
    assert k.listing()[4].endswith("@P0 BRA 7 ; reconverge 8")
    masks = [(e[4], e[5]) for e in t]
    assert masks == [(0, 0xFF), (1, 0xFF), (2, 0xFF), (3, 0xFF), (4, 0xFF),
                     (5, 0xAA), (6, 0xAA),            # fall-through first: the odd lanes
                     (7, 0x55),                       # then the taken path: the even lanes
                     (8, 0xFF), (9, 0xFF)]            # reconverged at the post-dominator
    assert g.sms[0].R[3, 0, :8].tolist() == [201, 101] * 4
    assert r.counters["thread_instructions"] == 7 * 8 + 3 * 4


NESTED = """
        S2R   R0, SR_LANEID
        AND   R1, R0, 1
        AND   R2, R0, 2
        MOVI  R9, 0
        ISETP.NE P0, R1, R9         ; odd lane
        ISETP.NE P1, R2, R9         ; bit 1 set
        MOVI  R5, 0
    @P0 BRA   odd                   ; 7
        IADD  R5, R5, 1             ; 8   even lanes
    @P1 BRA   even_b1               ; 9
        IADD  R5, R5, 10            ; 10  lanes 0, 4
        BRA   even_join             ; 11
even_b1: IADD R5, R5, 20            ; 12  lanes 2, 6
even_join: IADD R5, R5, 100         ; 13  even lanes
        BRA   done                  ; 14
odd:    IADD  R5, R5, 1000          ; 15  odd lanes
done:   STG   [R9+0], R9            ; 16  all (R9 = 0: a dummy store)
        EXIT
"""


def test_nested_divergence_masks_and_reconvergence():
    g, r, t = run(NESTED, trace=True)
    seq = [(e[4], e[5]) for e in t if e[4] >= 7]
    assert seq == [(7, 0xFF), (8, 0x55), (9, 0x55), (10, 0x11), (11, 0x11), (12, 0x44), (13, 0x55),
                   (14, 0x55), (15, 0xAA), (16, 0xFF), (17, 0xFF)]
    expect = [111 if lane % 4 == 0 else 121 if lane % 2 == 0 else 1000 for lane in range(8)]
    assert g.sms[0].R[5, 0, :8].tolist() == expect


def test_divergent_loop_waits_for_its_last_lane():
    # lane i loops i + 1 times; the loop branch reconverges at its fall-through
    src = """
        S2R   R0, SR_LANEID
        MOVI  R1, 0
    loop: IADD R1, R1, 1
        ISETP.LE P0, R1, R0
    @P0 BRA   loop
        IADD  R2, R1, 0           ; all lanes, once
        EXIT
    """
    g, r, t = run(src, trace=True)
    assert g.sms[0].R[2, 0, :8].tolist() == list(range(1, 9))
    after = [e for e in t if e[4] == 5]
    assert len(after) == 1 and after[0][5] == 0xFF


def test_divergent_exit_leaves_the_other_lanes_running():
    src = """
        S2R   R0, SR_LANEID
        MOVI  R9, 4
        ISETP.GE P0, R0, R9
    @P0 EXIT
        IADD  R1, R0, 7
        EXIT
    """
    g, _, t = run(src, trace=True)
    assert [e[5] for e in t if e[4] == 4] == [0x0F]
    assert g.sms[0].R[1, 0, :8].tolist() == [7, 8, 9, 10, 0, 0, 0, 0]


# ---------------------------------------------------------------------------- schedulers
INDEPENDENT = "\n".join(f"    MOVI R{k}, {k}" for k in range(1, 4)) + "\n    EXIT"


def test_loose_round_robin_rotates_over_the_warps():
    _, _, t = run(INDEPENDENT, SMALL.with_(policy="lrr"), block=24, trace=True)
    assert [(e[3], e[4]) for e in t] == [(w, pc) for pc in range(4) for w in range(3)]


def test_greedy_then_oldest_runs_one_warp_until_it_stalls():
    _, _, t = run(INDEPENDENT, SMALL.with_(policy="gto"), block=24, trace=True)
    assert [(e[3], e[4]) for e in t] == [(w, pc) for w in range(3) for pc in range(4)]


def test_greedy_then_oldest_switches_on_a_stall_to_the_oldest_ready_warp():
    # a dependent pair: warp 0 stalls after its first IADD; the oldest ready warp is 1
    src = "    IADD R1, R1, 1\n    IADD R1, R1, 1\n    EXIT"
    _, _, t = run(src, SMALL.with_(policy="gto"), block=24, trace=True)
    assert [(e[0], e[3], e[4]) for e in t][:4] == [(0, 0, 0), (1, 1, 0), (2, 2, 0), (4, 0, 1)]


# ---------------------------------------------------------------------------- memory
def _load_kernel(stride_words):
    return f"""
        S2R   R0, SR_TID
        SHL   R1, R0, {2 + int(np.log2(stride_words))}
        LDG   R2, [R1+0]
        EXIT
    """


def test_unit_stride_load_is_one_transaction_per_line_stride_32_is_thirty_two():
    cfg = SMConfig(dram=DRAMConfig(base_latency=50))
    mem = np.arange(1 << 14, dtype="<u4").view(np.uint8)
    g, r, _ = run(_load_kernel(1), cfg, block=32, mem=mem)
    assert r.counters["global_transactions"] == 1 and r.counters["dram_sectors"] == 4
    assert g.sms[0].R[2, 0].tolist() == list(range(32))
    g, r, _ = run(_load_kernel(32), cfg, block=32, mem=mem)
    assert r.counters["global_transactions"] == 32 and r.counters["dram_sectors"] == 32
    assert g.sms[0].R[2, 0].tolist() == list(range(0, 32 * 32, 32))
    # and it costs: 32 transactions hold the LSU 32 cycles and queue at the channels
    assert r.cycles > 60


def test_a_lone_global_load_costs_the_dram_and_interconnect_latency():
    cfg = SMConfig(dram=DRAMConfig(base_latency=400, row_miss_cycles=32, bytes_per_cycle=16))
    src = """
        S2R  R0, SR_TID
        SHL  R0, R0, 2
        LDG  R1, [R0+0]         ; 32 lanes, 128 consecutive bytes: one line, four sectors
        IADD R2, R1, 1          ; waits for the data
        EXIT
    """
    _, r, t = run(src, cfg, block=32, trace=True)
    issue_ldg = t[2][0]
    # 20 cycles out, row miss 32, 128 bytes at 16 per cycle = 8, base 400, 20 back
    assert t[3][0] - issue_ldg == 20 + 32 + 8 + 400 + 20
    assert r.counters["stall_memory"] > 400


def test_dram_row_buffer_hits_and_channel_bandwidth():
    from devices.sm.memory import DRAM
    d = DRAM(1 << 16, DRAMConfig(channels=2, interleave_bytes=256, banks=2, row_bytes=1024,
                                 base_latency=100, row_miss_cycles=10, bytes_per_cycle=32))
    assert d.locate(0) == (0, 0, 0) and d.locate(256) == (1, 0, 0) and d.locate(512) == (0, 0, 0)
    assert d.locate(2048) == (0, 1, 0) and d.locate(4096) == (0, 0, 1)
    assert d.transaction(0, 4, 0) == 10 + 4 + 100            # miss: activate, 128 B at 32/cycle
    assert d.transaction(128, 4, 0) == 14 + 4 + 100          # hit, queued behind the first
    assert d.transaction(4096, 1, 0) == 18 + 10 + 1 + 100    # same bank, other row: miss
    assert (d.row_hits, d.row_misses) == (1, 2)


def test_stride_2_shared_access_costs_twice_a_conflict_free_one():
    def kernel(stride):
        return f"""
            S2R  R0, SR_TID
            SHL  R1, R0, {1 + stride}
            LDS  R2, [R1+0]
            LDS  R3, [R1+0]
            LDS  R4, [R1+0]
            LDS  R5, [R1+0]
            EXIT
        """
    cfg = SMConfig()
    _, r1, t1 = run(kernel(1), cfg, block=32, trace=True, shared=1024)
    _, r2, t2 = run(kernel(2), cfg, block=32, trace=True, shared=1024)

    def gaps(t):
        c = [e[0] for e in t if 2 <= e[4] <= 5]
        return np.diff(c).tolist()
    assert gaps(t1) == [cfg.lsu_ii] * 3
    assert gaps(t2) == [2 * cfg.lsu_ii] * 3
    assert r1.counters["shared_passes"] == 4 and r2.counters["shared_passes"] == 8


def test_shared_broadcast_is_free():
    src = """
        MOVI R1, 12
        LDS  R2, [R1+0]          ; every lane the same word
        EXIT
    """
    _, r, _ = run(src, SMConfig(), block=32, shared=64)
    assert r.counters["shared_conflict_passes"] == 0


def test_out_of_range_access_is_a_fault():
    with pytest.raises(SMMemoryFault):
        run("    LI R1, 0x100000\n    LDG R2, [R1+0]\n    EXIT")
    with pytest.raises(SMMemoryFault):
        run("    MOVI R1, 2\n    STG [R1+0], R1\n    EXIT")      # misaligned


# ---------------------------------------------------------------------------- barrier
BARRIER = """
        S2R   R0, SR_WARPID
        MOVI  R9, 0
        ISETP.NE P0, R0, R9
    @P0 BRA   wait
        IADD  R1, R1, 1          ; warp 0 works 4 dependent steps first
        IADD  R1, R1, 1
        IADD  R1, R1, 1
        IADD  R1, R1, 1
        S2R   R2, SR_TID
        SHL   R2, R2, 2
        STS   [R2+0], R1         ; and publishes its result
wait:   BAR
        S2R   R3, SR_LANEID
        SHL   R3, R3, 2
        LDS   R4, [R3+0]         ; everyone reads warp 0's words
        EXIT
"""


def test_no_warp_passes_a_barrier_early():
    g, r, t = run(BARRIER, block=32, trace=True, shared=128)
    bar_pc = assemble(BARRIER).labels["wait"]
    bars = [e[0] for e in t if e[4] == bar_pc]
    after = [e[0] for e in t if e[4] == bar_pc + 1]
    assert len(bars) == len(after) == 4
    assert min(after) > max(bars)
    assert g.sms[0].R[4, :4, :8].tolist() == [[4] * 8] * 4


def test_a_warp_that_exits_does_not_hold_the_barrier():
    src = """
        S2R  R0, SR_WARPID
        MOVI R9, 0
        ISETP.NE P0, R0, R9
    @P0 EXIT
        BAR
        MOVI R1, 5
        EXIT
    """
    g, _, _ = run(src, block=16)
    assert g.sms[0].R[1, 0, :8].tolist() == [5] * 8


# ---------------------------------------------------------------------------- several SMs
def test_blocks_spread_over_sms_and_the_same_inputs_give_the_same_cycles():
    src = """
        S2R  R0, SR_GTID
        SHL  R1, R0, 2
        LDG  R2, [R1+0]
        IMUL R2, R2, R2
        S2R  R3, SR_SMID
        LI   R8, 1024
        IADD R1, R1, R8
        STG  [R1+0], R2
        EXIT
    """
    mem = np.arange(1024, dtype="<u4").view(np.uint8)
    results = []
    for _ in range(2):
        g, r, _ = run(src, SMConfig(max_blocks=2), grid=8, block=32, mem=mem, n_sms=2)
        results.append((r.cycles, r.counters, g.dram.words[256:512].copy()))
        assert g.dram.words[256:512].tolist() == [i * i for i in range(256)]
        assert [sm.blocks_done for sm in g.sms] == [4, 4]
    assert results[0][0] == results[1][0] and results[0][1] == results[1][1]
    assert (results[0][2] == results[1][2]).all()


def test_runaway_kernel_is_stopped():
    g = GPU(SMALL, memory=4096)
    with pytest.raises(SMFault, match="runaway"):
        g.launch_kernel(assemble("loop: BRA loop"), 1, 8, max_cycles=1000)


# ---------------------------------------------------------------------------- run-ahead == step
# ``GPU.run`` lets each SM run ahead over the cycles that touch nothing outside it
# (``SM.advance``); ``GPU.fast = False`` runs one SM cycle per step of the global order.
# Random kernels of loads, stores, shared memory, barriers, divergence and loops give the same
# cycles, counters, issue trace and memory both ways.
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def timing_kernels(draw):
    lines = ["    S2R R0, SR_GTID", "    S2R R1, SR_TID", "    SHL R2, R1, 2", "    MOVI R20, 0", "    MOVI R31, 0",
             "    LI R22, 0x3FFC", "    LI R23, 0x4000", "    LI R24, 0x8000", "    LI R25, 0xC000", "    LI R26, 29"]
    for k in range(draw(st.integers(1, 6))):
        kind = draw(st.integers(0, 6))
        if kind == 0:                                   # a global load at a random stride
            sh = draw(st.integers(0, 7))
            lines += [f"    SHL R3, R0, {sh}", "    AND R3, R3, R22", f"    LDG R{4 + k % 4}, [R3+{4 * draw(st.integers(0, 31))}]"]
        elif kind == 1:                                 # a dependent or independent ALU run
            for _ in range(draw(st.integers(1, 5))):
                a, b = draw(st.integers(4, 9)), draw(st.integers(4, 9))
                op = draw(st.sampled_from(["IADD", "IMUL", "FFMA", "RCP", "XOR"]))
                if op == "FFMA":
                    lines.append(f"    FFMA R{a}, R{b}, R{a}, R{b}")
                elif op == "RCP":
                    lines.append(f"    RCP R{a}, R{b}")
                else:
                    lines.append(f"    {op} R{a}, R{b}, {draw(st.integers(0, 99))}")
        elif kind == 2:                                 # a global store
            sh = draw(st.integers(2, 6))
            lines += [f"    SHL R3, R0, {sh}", "    AND R3, R3, R22", "    IADD R3, R3, R23",
                      f"    STG [R3+0], R{4 + k % 4}"]
        elif kind == 3:                                 # shared memory, a barrier, a conflict stride
            st_ = draw(st.sampled_from([1, 2, 4, 32]))
            lines += [f"    IMUL R10, R1, {4 * st_}", "    AND R10, R10, 0x3FC", "    STS [R10+0], R0",
                      "    BAR", "    LDS R11, [R10+0]", "    IADD R20, R20, R11"]
        elif kind == 4:                                 # divergence on lane bits
            lines += ["    S2R R12, SR_LANEID", f"    AND R12, R12, {draw(st.integers(1, 7))}",
                      "    ISETP.EQ P0, R12, R20", f"@P0 BRA skip{k}", "    IADD R20, R20, 3",
                      f"    LDG R13, [R2+0]", f"skip{k}: NOP"]
        elif kind == 5:                                 # a loop whose trip count varies by lane
            lines += ["    S2R R14, SR_LANEID", f"    AND R14, R14, {draw(st.integers(0, 3))}", "    IADD R14, R14, 1",
                      f"loop{k}: IADD R14, R14, -1", "    IADD R20, R20, R14", "    ISETP.GT P1, R14, R31",
                      f"@P1 BRA loop{k}"]
        else:                                           # some lanes leave early
            lines += ["    S2R R15, SR_LANEID", "    ISETP.GT P2, R15, R26", "@P2 EXIT"]
    lines += ["    SHL R3, R0, 2", "    IADD R3, R3, R24", "    STG [R3+0], R20", "    S2R R21, SR_CLOCK",
              "    IADD R3, R3, R23", "    STG [R3+0], R21", "    EXIT"]
    return "\n".join(lines)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(timing_kernels(), st.sampled_from(["lrr", "gto"]), st.integers(1, 3), st.integers(1, 2),
       st.integers(1, 5), st.sampled_from([8, 24, 64]))
def test_run_ahead_gives_the_cycles_of_one_cycle_at_a_time(src, policy, n_sms, schedulers, grid, block):
    cfg = SMALL.with_(policy=policy, schedulers=schedulers, max_blocks=2)
    k = assemble(src)
    outs = []
    for fast in (False, True):
        g = GPU(cfg, n_sms=n_sms, memory=1 << 16)
        g.fast = fast
        trace = g.trace_on()
        results = []
        for _ in range(2):                              # the second launch starts from the first's state
            r = g.launch_kernel(k, grid, block, shared_bytes=1024)
            results.append((r.cycles, r.start_cycle, r.counters))
        outs.append((results, list(trace), g.dram.bytes.tobytes(), [sm.rr_next for sm in g.sms]))
    assert outs[0] == outs[1]


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 4095), st.integers(1, 4)), min_size=1, max_size=40),
       st.lists(st.tuples(st.integers(0, 4095), st.integers(1, 4), st.integers(0, 300)), max_size=6),
       st.integers(0, 200), st.sampled_from([DRAMConfig(), SMALL.dram, DRAMConfig(channels=3, banks=2, row_bytes=512)]))
def test_dram_serves_a_warp_access_as_one_transaction_after_another(access, before, t, cfg):
    # DRAM.serve (numpy over the lines of one warp access) == DRAM.transaction line by line
    from devices.sm.memory import DRAM
    drams = [DRAM(1 << 20, cfg), DRAM(1 << 20, cfg)]
    for d in drams:
        for line, n, at in before:
            d.transaction(line * cfg.line_bytes, n, at)
    lines = np.array([a[0] * cfg.line_bytes for a in access], dtype=np.int64)
    sectors = np.array([a[1] for a in access], dtype=np.int64)
    one = max(drams[0].transaction(int(a), int(s), t + k) for k, (a, s) in enumerate(zip(lines, sectors)))
    assert drams[1].serve(lines, sectors, t) == one
    a, b = drams
    assert (a.channel_free, a.open_row, a.counters()) == (b.channel_free, b.open_row, b.counters())


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.lists(st.integers(0, (1 << 14) - 1), min_size=1, max_size=40),
                          st.integers(0, 60)), min_size=1, max_size=12),
       st.sampled_from([DRAMConfig(), SMALL.dram, DRAMConfig(channels=3, banks=2, row_bytes=512),
                        DRAMConfig(channels=1, banks=1, row_bytes=256, bytes_per_cycle=8)]))
def test_posted_stores_are_served_as_if_each_were_served_at_once(accesses, cfg):
    # Stores are posted (DRAM.post) and served in one go (DRAM.flush: numpy over all their lines,
    # or access by access when they are few) when something reads the channels: the same cycles,
    # row hits and counters as serving every access's lines one DRAM.transaction after another,
    # in posting order, loads in between
    import devices.sm.memory as memory
    from devices.sm.memory import DRAM, coalesce_lists
    default = memory.FLUSH_IN_PYTHON
    try:
        for memory.FLUSH_IN_PYTHON in (0, default):
            ref, got = DRAM(1 << 16, cfg), DRAM(1 << 16, cfg)
            t = 0
            for is_load, addresses, gap in accesses:
                t += gap
                lines, sectors = coalesce_lists(addresses, cfg.line_bytes, cfg.sector_bytes)
                back = max(ref.transaction(a, n, t + k) for k, (a, n) in enumerate(zip(lines, sectors)))
                if is_load:
                    assert got.serve(lines, sectors, t) == back
                else:
                    got.post(addresses, t)
            assert (got.counters(), got.channel_free, got.open_row) == (ref.counters(), ref.channel_free, ref.open_row)
    finally:
        memory.FLUSH_IN_PYTHON = default

# ---------------------------------------------------------------------------- the executor's speed-ups keep every cycle
# Register-only instructions' values run ahead of their issue (``SM._catch_up``), one numpy
# operation per address over all the warps there; the timing never reads them.  These kernels --
# the benchmark's mixed ALU / memory loop, and a divergent one (nested if/else, a loop whose trip
# count varies by lane, lanes leaving early) -- give, run ahead (``GPU.fast``) and one cycle at a
# time, the cycles, counters and memory that the executor before that change gave (recorded
# from it: two launches each, the second starting from the first's DRAM and scheduler state).
_DIVERGENT = """
        S2R   R0, SR_GTID
        S2R   R1, SR_LANEID
        AND   R2, R1, 3
        MOVI  R3, 0
        MOVI  R9, 0
        ISETP.EQ P0, R2, R9
    @P0 BRA   even
        IADD  R3, R3, 7
        AND   R4, R1, 1
        ISETP.EQ P1, R4, R9
    @P1 BRA   inner
        IMUL  R3, R3, 3
        BRA   join
inner:  IADD  R3, R3, 100
        BRA   join
even:   IADD  R5, R2, 5
loop:   IADD  R3, R3, R5
        IADD  R5, R5, -1
        ISETP.GT P2, R5, R9
    @P2 BRA   loop
join:   SHL   R6, R0, 2
        LDG   R7, [R6+0]
        IADD  R7, R7, R3
        MOVI  R8, 27
        ISETP.GT P3, R1, R8
    @P3 EXIT
        STG   [R6+0], R7
        EXIT
"""

_FIELDS = ("issued", "thread_instructions", "stall_dependency", "stall_memory", "stall_pipe_busy",
           "dram_transactions", "dram_row_hits")
_RECORDED = {   # kernel: ([cycles, *_FIELDS] of launch 1 and 2, sha1 of DRAM afterwards)
    "mixed_lrr": ([[16895, 20544, 657408, 9248, 3804, 194, 1920, 1912], [16863, 20544, 657408, 9206, 3778, 198, 1920, 1920]], "bcf7da6afdcd347c"),
    "mixed_gto": ([[15086, 20544, 657408, 7428, 2140, 60, 1920, 1912], [15032, 20544, 657408, 7504, 1948, 68, 1920, 1920]], "bcf7da6afdcd347c"),
    "divergent_lrr": ([[1290, 1320, 23520, 318, 912, 28, 60, 52], [1256, 1320, 23520, 316, 848, 28, 60, 60]], "8d9825bb8e3cdaed"),
    "divergent_gto_2sched": ([[1126, 1320, 23520, 955, 1623, 459, 60, 52], [1126, 1320, 23520, 1023, 1504, 456, 60, 60]], "8d9825bb8e3cdaed"),
}


@pytest.mark.parametrize("name", sorted(_RECORDED))
@pytest.mark.parametrize("fast", [True, False])
def test_fast_execution_keeps_the_recorded_cycles_counters_and_memory(name, fast):
    import hashlib

    from tools.bench.sm import MIXED
    kernel, cfg, grid, block, params = {
        "mixed_lrr": (MIXED, SMConfig(), 8, 256, [24]),
        "mixed_gto": (MIXED, SMConfig(policy="gto"), 8, 256, [24]),
        "divergent_lrr": (_DIVERGENT, SMConfig(), 6, 160, []),
        "divergent_gto_2sched": (_DIVERGENT, SMConfig(policy="gto", schedulers=2), 6, 160, []),
    }[name]
    g = GPU(cfg, n_sms=2, memory=1 << 16)
    g.fast = fast
    g.dram.words[:] = np.arange(g.dram.words.size, dtype=np.uint32) * 2654435761
    k = assemble(kernel)
    got = [[r.cycles] + [r.counters[f] for f in _FIELDS] for r in (g.launch_kernel(k, grid, block, params)
                                                                  for _ in range(2))]
    launches, digest = _RECORDED[name]
    assert got == launches
    assert hashlib.sha1(g.dram.bytes.tobytes()).hexdigest()[:16] == digest


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, (1 << 20) - 1), min_size=1, max_size=64),
       st.sampled_from([(128, 32), (128, 128), (256, 32)]))
def test_coalescing_a_list_is_coalescing_an_array(addresses, sizes):
    from devices.sm.memory import coalesce, coalesce_lists
    lines, sectors = coalesce(np.array(addresses), *sizes)
    assert coalesce_lists(addresses, *sizes) == (lines.tolist(), sectors.tolist())


# ---------------------------------------------------------------------------- values run past a store
# A store writes no register, so a warp's values run on past it (``Ins.stop``) -- up to the first
# instruction that overwrites a register or predicate a store before it still has to read.  Random
# programs that store and then overwrite the stored value, the address and the guard, in loops and
# if/else, leave the memory that the scalar reference executor leaves.  The guards and the loops'
# trip counts depend on bits of the thread's id, so warps split and reconverge (a guard from the
# random values alone would send nearly every lane the same way).
@st.composite
def store_programs(draw):
    lines = ["    S2R R0, SR_GTID", "    SHL R15, R0, 6", "    MOVI R31, 0"]
    for r in range(1, 7):
        lines += [f"    LI R{r}, {draw(st.integers(-(1 << 31), (1 << 31) - 1))}", f"    IADD R{r}, R{r}, R0"]
    m0, m1 = draw(st.integers(1, 7)), draw(st.integers(1, 7))
    lines += [f"    AND R11, R0, {m0}", "    ISETP.NE P0, R11, R31",
              f"    AND R10, R0, {m1}", "    ISETP.EQ P1, R10, R31"]
    label = 0
    for _ in range(draw(st.integers(1, 14))):
        kind = draw(st.integers(0, 5))
        a, b = draw(st.integers(1, 6)), draw(st.integers(1, 6))
        slot = draw(st.integers(0, 9))
        guard = draw(st.sampled_from(["", "", "@P0 ", "@!P1 "]))
        if kind == 0:                                   # store, then overwrite its value
            op = draw(st.sampled_from(["STG", "STB"]))
            lines += [f"    IADD R14, R15, {4 * slot}", f"{guard}{op} [R14+0], R{a}",
                      f"    {draw(st.sampled_from(['IADD', 'XOR', 'IMUL']))} R{a}, R{a}, R{b}"]
        elif kind == 1:                                 # store, then move the address register on
            lines += [f"    IADD R14, R15, {4 * slot}", f"{guard}STG [R14+0], R{a}", "    IADD R14, R14, 4",
                      f"    STB [R14+1], R{b}"]
        elif kind == 2:                                 # a store guarded by a predicate then rewritten
            lines += [f"    IADD R13, R15, {4 * slot}", f"@P1 STG [R13+0], R{a}", f"    ISETP.GT P1, R{a}, R{b}"]
        elif kind == 3:                                 # register work
            lines.append(f"    {draw(st.sampled_from(['IADD', 'ISUB', 'XOR', 'SHL', 'IMAX']))} R{a}, R{a}, R{b}")
        elif kind == 4:                                 # a loop that stores every turn and steps its address
            label += 1
            lines += [f"    IADD R13, R15, {4 * slot}", "    AND R12, R0, 3", f"    IADD R12, R12, {draw(st.integers(1, 4))}",
                      f"loop{label}: STG [R13+0], R{a}", "    IADD R13, R13, 4", f"    IADD R{a}, R{a}, R0",
                      "    IADD R12, R12, -1", "    ISETP.GT P2, R12, R31", f"@P2 BRA loop{label}"]
        else:                                           # if / else, each path storing
            label += 1
            lines += [f"    IADD R14, R15, {4 * slot}", f"@P0 BRA else{label}", f"    STG [R14+0], R{a}",
                      f"    IADD R{a}, R{a}, 7", f"    BRA join{label}", f"else{label}: STG [R14+0], R{b}",
                      f"    IADD R{b}, R{b}, 9", f"join{label}: NOP"]
    for r in range(1, 7):
        lines.append(f"    STG [R15+{36 + 4 * r}], R{r}")
    lines.append("    EXIT")
    return "\n".join(lines)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(store_programs(), st.sampled_from(["lrr", "gto"]), st.integers(1, 2))
def test_values_running_past_stores_leave_the_memory_of_the_scalar_reference(src, policy, n_sms):
    from devices.sm.reference import run_reference
    k = assemble(src)
    cfg = SMConfig(warp_size=8, sps=8, lsus=8, max_warps=8, alu_latency=3, policy=policy)
    g = GPU(cfg, n_sms=n_sms, memory=4096)
    g.launch_kernel(k, 3, 20)
    ref = run_reference(k, 3, 20, memory=np.zeros(4096, dtype=np.uint8), warp_size=8)
    assert (g.dram.bytes == ref).all()
