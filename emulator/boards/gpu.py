"""The ``gpu`` board: a raster workstation whose display file is drawn by SIMT kernels on SMs.

display file -> display processor pass (the one executor) -> work items in DRAM ->
``firmware/sm/line.asm`` on ``n_sms`` streaming multiprocessors -> frame buffer in the same
DRAM -> raster scan-out (VGA timing) -> tube.

The frame buffer lives in the SMs' DRAM: ``video_memory`` is one ``VideoMemory`` whose bytes
are both the DRAM the kernels store into and what the scan-out fetches line by line, so a
pixel written behind the beam shows on the next frame, as on the other raster devices.
Double buffering as on the ``raster`` board (the swap waits for vertical blank).
"""
from __future__ import annotations

from devices.framebuffer import FrameBuffer, VideoMemory
from devices.memory import DEFAULT_WORDS
from devices.sm.config import SMConfig
from devices.sm.core import STALL_REASONS
from devices.sm.gpu import GPU
from emulator.boards.base import BoardBase
from emulator.boards.raster import RasterBoard, raster_timing, square_viewport
from firmware.sm.renderer import SMRenderer

WORK_BYTES = 1 << 20                 # room for 32,768 work items after the frame buffers


class GPUBoard(RasterBoard):
    """Display file -> SIMT kernels on SMs -> frame buffer in DRAM -> scan-out -> tube."""

    hardware_name = "streaming multiprocessors + raster scan-out"

    def __init__(self, device: str, ws_type: int, *, phosphor: str = "P31", width: int | None = None,
                 height: int | None = None, memory_words: int = DEFAULT_WORDS, timing=None,
                 n_sms: int = 2, sm_config: SMConfig | None = None):
        BoardBase.__init__(self, device, ws_type, memory_words)
        tm = raster_timing(timing)
        buffer_bytes = -(-tm.h_active * tm.v_active // 128) * 128     # whole DRAM lines
        self.video_memory = VideoMemory(2 * buffer_bytes + WORK_BYTES)
        self.gpu = GPU(sm_config or SMConfig(), n_sms=n_sms, memory=self.video_memory)
        self.framebuffer = FrameBuffer(self.video_memory, tm.h_active, tm.v_active, 8,
                                       base_addresses=(0, buffer_bytes))
        width, height = self.tube_size(width, height, tm)
        self.crt = self.make_tube(width, height, phosphor, tm)
        self.power_on(SMRenderer(self.memory, self.framebuffer, self.gpu, 2 * buffer_bytes,
                                 viewport=square_viewport(tm)), tm)

    # --------------------------------------------------------------- single step
    @property
    def sm_cycle(self) -> int:
        """The SMs' clock: the next cycle a single step runs."""
        return int(self.gpu.now)

    def step(self) -> int:
        """Single step: run ONE cycle of the SMs (the window's "." key).

        With no kernel running, the step begins a re-render of the display file -- clear, the
        display processor's pass, binning into work items -- whose line kernel then runs one SM
        cycle per step (its first cycle in this step); the listing shows the kernel with every
        warp's PC.  When the kernel's last cycle has run, the picture is swapped in at the next
        vertical blank as after any re-render.  Simulated time does not move (the scan-out waits);
        running time on (``run_until``) first finishes a stepped kernel.  Returns the cycles run: 1.
        """
        r = self.firmware.renderer
        if r.stepped is None:
            r.start_stepped()
            if r.stepped is None:               # nothing to draw: the cleared picture, at once
                self._stepped_finished(r.last_stats)
                return 0
        r.step_cycle()
        if r.stepped_done:
            self._stepped_finished(r.complete_stepped())
        return 1

    def _stepped_finished(self, st) -> None:
        fw = self.firmware
        if fw.scene3d is not None:
            fw.scene3d(fw.renderer)
        self.framebuffer.request_swap()
        fw.regenerations += 1
        fw.total_cycles += st.cycles
        fw.total_pixels += st.pixels_written
        fw.history.append(("single step", st))

    def run_until(self, t_ns: int) -> None:
        r = self.firmware.renderer
        if r.stepped is not None:
            self._stepped_finished(r.complete_stepped())
        super().run_until(t_ns)

    @property
    def settled(self) -> bool:
        """Not while a single-stepped re-render's kernel is still running (``step``)."""
        return self.firmware.renderer.stepped is None

    def settle(self, limit_ns: int) -> bool:
        r = self.firmware.renderer
        if r.stepped is not None:               # the kernel's cycles take no simulated time
            self._stepped_finished(r.complete_stepped())
        return True

    # --------------------------------------------------------------- views
    def counters(self) -> dict[str, int]:
        out = super().counters()
        r = self.firmware.renderer
        out.update({"kernel_launches": int(r.launches), "sm_cycles": int(r.kernel_cycles)})
        if r.last_launch is not None:
            out.update({f"last_{k}": int(v) for k, v in r.last_launch.counters.items()})
        return out

    def status_lines(self) -> list[str]:
        lines = super().status_lines()
        r = self.firmware.renderer
        g = self.gpu
        last = r.last_launch
        lines.append(f"SMs {len(g.sms)}  warp {g.config.warp_size}  {g.config.policy}  launches {r.launches}  "
                     f"SM cycles {r.kernel_cycles:,}")
        if last is not None:
            c = last.counters
            util = c["thread_instructions"] / max(1, c["issued"] * g.config.warp_size)
            stalls = "  ".join(f"{k} {c['stall_' + k]:,}" for k in STALL_REASONS)
            lines.append(f"last launch {last.cycles:,} cycles  IPC {last.ipc / len(g.sms):.2f}/SM  "
                         f"lanes {util:.0%}")
            lines.append(f"stalls {stalls}")
            lines.append(f"DRAM {c['dram_bytes'] / max(1, last.cycles):.1f} B/cycle  "
                         f"row hits {c['dram_row_hits']:,} misses {c['dram_row_misses']:,}")
        for sm in g.sms:
            ws = sm.warp_states()
            active = sum(1 for w in ws if w[4] != "barrier")
            lines.append(f"SM{sm.sm_id}: {len(ws)} warps resident, {active} active")
            for b, wid, pc, mask, state in ws[:4]:
                lines.append(f"  block {b} warp {wid}: pc {pc} mask {mask:0{g.config.warp_size // 4}x} {state}")
        return lines

    def kernel_listing(self) -> list[tuple[int, str, bool]]:
        """(address, instruction, a warp is there) of the line kernel, with the warps' PCs."""
        k = self.firmware.renderer.kernel
        pcs: dict[int, list[str]] = {}
        for sm in self.gpu.sms:
            for b, wid, pc, _, _ in sm.warp_states():
                pcs.setdefault(pc, []).append(f"SM{sm.sm_id}.b{b}.w{wid}")
        out = []
        for line, text in enumerate(k.listing()):
            here = pcs.get(line, [])
            out.append((line, text + ("   <- " + " ".join(here) if here else ""), bool(here)))
        return out

    def listing(self, before: int, after: int) -> list[tuple[int, str, bool, str | None]]:
        """The line kernel around the lowest warp PC (from the top when no warp is resident):
        (address, text, is a warp's PC, label), the label on the kernel's first line."""
        lines = self.kernel_listing()
        here = [a for a, _, is_pc in lines if is_pc]
        centre = here[0] if here else int(before)
        lo = max(0, centre - int(before))
        return [(a, text, is_pc, "kernel line.asm" if a == 0 else None)
                for a, text, is_pc in lines[lo:centre + int(after) + 1]]

    def summary(self) -> str:
        r = self.firmware.renderer
        return (f"simulated {self.time_ns / 1e9:.3f} s, {self.processor.frames} raster frames, "
                f"{self.firmware.regenerations} re-renders on {len(self.gpu.sms)} SMs "
                f"({r.kernel_cycles:,} SM cycles)")
