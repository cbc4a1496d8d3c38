"""What every piece of display hardware and every tube offers: the interfaces a board is built from.

A *board* is one emulated display device: display memory, the firmware that
keeps the display file on it, the display hardware that reads the file, and
the tube that shows it (``emulator.boards`` builds them; ``emulator.registry``
names them).  Everything outside a board — ``Machine``, the workstation
server, the window, the demo, the tests — talks to it only through ``Board``;
capabilities are declared here (``has_light_pen``, ``has_program_counter``,
``phosphor_selectable``), never guessed with ``hasattr``.

This module imports nothing but the standard library: a new board in any room
can name these interfaces without pulling in a device model.
"""
from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Tube(Protocol):
    """A display surface on the simulated clock (CRT, storage tube, shadow mask, ...).

    How light gets in differs by kind (``deposit``, ``write_vectors``,
    ``excite_lines``); what every tube offers is the same."""

    width: int
    height: int

    @property
    def time_ns(self) -> int: ...

    def advance_to(self, t_ns: int) -> None:
        """Let the picture age to ``t_ns`` (never backwards)."""

    def image(self, size: tuple[int, int] | None = None) -> Any:
        """H x W x 3 uint8: what a viewer sees now.

        ``size=(w, h)``, each at most the tube's own, is the picture as shown at that size,
        h x w x 3: made at that size from the tube's light (averaged over each shown pixel's
        area before any tone mapping), so that a small view costs what its area costs; the
        tube's own size is the full picture.  A size larger than the tube is a ValueError."""

    def clear(self) -> None:
        """A dark face."""


@runtime_checkable
class DisplayHardware(Protocol):
    """The part that reads the display (file or frame buffer) on the simulated clock."""

    timing: Any

    @property
    def time_ns(self) -> int: ...

    def run_until(self, t_ns: int) -> None:
        """Run in batches until simulated time ``t_ns``."""

    def beam_at(self, t_ns: int | None = None) -> Any:
        """Where the beam is at ``t_ns`` (now by default)."""


@runtime_checkable
class Board(Protocol):
    """One display device as the rest of the emulator sees it."""

    device: str                      # the registry name
    ws_type: int                     # its GKS workstation type
    has_light_pen: bool              # the display hardware senses a light pen
    has_program_counter: bool        # the display hardware walks the display file (a PC to show)
    phosphor_selectable: bool        # the tube takes any phosphor of devices.phosphor

    memory: Any                      # display memory (DisplayMemory)
    display_file: Any                # the firmware's segment store on it
    processor: DisplayHardware
    crt: Tube

    @property
    def time_ns(self) -> int: ...

    @property
    def refresh_period_ns(self) -> int: ...

    def run_until(self, t_ns: int) -> None: ...

    def step(self) -> int:
        """One unit of the hardware's work (an instruction, a scan line); its cycles."""

    def at_sync(self) -> AbstractContextManager:
        """Edit the display file where the hardware allows it (the refresh sync)."""

    @property
    def settled(self) -> bool:
        """Every change the board was given is on the screen.  A refreshed board shows a change
        in its next refresh, so it always is; a storage tube is not while it erases and redraws."""

    def settle(self, limit_ns: int) -> bool:
        """Run until ``settled`` or until ``limit_ns``, whichever is first; whether it settled."""

    @property
    def beam(self) -> tuple[float, float, bool]:
        """Beam position in screen units and whether it is lit, now."""

    def set_pen(self, position: tuple[float, float] | None) -> None:
        """Hold the light pen to the face at ``position`` (screen units), or lift it."""

    @property
    def pen_hit(self) -> tuple[int, int, float, float] | None: ...

    @property
    def pen_hits(self) -> int: ...

    @property
    def program_counter(self) -> int | None: ...

    def pixel_index(self, x_units: float, y_units: float) -> int | None:
        """The colour index a frame buffer holds at a point of the face (None: no frame buffer)."""

    def status_lines(self) -> list[str]:
        """Registers and counters, one line each (the window's panel)."""

    def summary(self) -> str:
        """One line for the command line."""

    def counters(self) -> dict[str, int]:
        """The hardware's counters by name (frames, cycles, ...)."""

    def listing(self, before: int, after: int) -> list[tuple[int, str, bool]]:
        """(address, assembler text, is the PC) around the program counter."""

    @property
    def screen(self) -> Any:
        """The tube now, as a viewer sees it: H x W x 3 uint8 (C-contiguous)."""

    def image(self, size: tuple[int, int] | None = None) -> Any:
        """``screen``, or the tube shown at ``size=(w, h)`` (``Tube.image``), C-contiguous."""
