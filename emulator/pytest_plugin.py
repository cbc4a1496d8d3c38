"""Afterglow's pytest plugin: cycle-level tests of display files, GKS programs and golden screens.

Installed with the package (the ``pytest11`` entry point ``afterglow``), it loads
in every pytest run; ``pytest -p no:afterglow`` leaves it out.  ``docs/testing.md``
is the manual.  What it gives a test:

Fixtures

* ``machine`` -- a fresh ``emulator.machine.Machine``.  Choose the device, phosphor
  and the other ``Machine`` options with the marker
  ``@pytest.mark.afterglow(device="raster", phosphor="P7", width=256, height=256)``,
  or parametrise through the device registry:
  ``@pytest.mark.parametrize("machine", devices(), indirect=True)`` (a parameter is
  a device name, a ``(device, phosphor)`` pair or a dict of ``Machine`` options).
  ``--afterglow-device`` / ``--afterglow-phosphor`` change the default for a run.
* ``workstation`` -- a machine served in-process on an ``emu://`` line with the host
  library (``emulator.gks.GKS``) opened on it: workstation 1 open and active,
  stepped in simulated time whenever the host waits; closed afterwards.
  Its ``.gks``, ``.machine``, ``.server``, ``.ws_id`` and ``.url``.
* ``tek_terminal`` -- a Tektronix 4010/4014 terminal (``emulator.tek_terminal.TekTerminal``,
  unlimited baud; the marker's options go to its constructor).
* ``assert_screen(name, tolerance=1.0)`` -- compare the tube of the test's machine
  (or workstation, or terminal; or ``screen=`` an image) with the golden PNG
  ``golden/NAME.png`` beside the test file.  A golden image is written only by
  ``pytest --afterglow-regen``; a missing one fails and says so.
* ``afterglow_golden_dir`` -- that folder (override the fixture in a conftest.py to keep
  the images elsewhere).

Helpers (``from emulator.pytest_plugin import ...``)

* ``run_until_sync(machine)`` -- run on until the display hardware reaches its next
  refresh sync point; the simulated time (ns) at which it did.
* ``assert_cycles(fn, n)`` -- call ``fn`` (``machine.step``) and check the cycles it
  returns; ``n`` a list checks that many calls, one count each.
* ``devices(...)`` -- registered device names, filtered by what their boards declare.
* ``compare_with_golden(path, image, regen, ...)`` -- the comparison itself.
"""
from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from emulator import registry

REGEN_OPTION = "--afterglow-regen"
DEFAULT_TOLERANCE = 1.0          # mean absolute difference, in 8-bit levels
DEFAULT_MAX_LEVEL = 24           # a value differing by more than this is an outlier ...
DEFAULT_MAX_OUTLIERS = 0.001     # ... and at most this fraction of the values may be


# ----------------------------------------------------------------------------- options
def pytest_addoption(parser):
    group = parser.getgroup("afterglow", "Afterglow (emulated graphics hardware)")
    group.addoption(REGEN_OPTION, action="store_true", default=False, dest="afterglow_regen",
                    help="write the golden images of assert_screen instead of comparing with them")
    group.addoption("--afterglow-device", default=None, dest="afterglow_device",
                    help="device of the machine fixture when a test does not choose one "
                         f"(one of {', '.join(registry.names())}; default random-scan)")
    group.addoption("--afterglow-phosphor", default=None, dest="afterglow_phosphor",
                    help="phosphor of the machine fixture when a test does not choose one (default P31)")


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "afterglow(**options): options of the machine / workstation / tek_terminal fixtures "
                   "(device=, phosphor=, width=, height=, timing=, memory_words=, ...)")
    device = config.getoption("afterglow_device")
    if device is not None:
        registry.entry(device)           # an unknown name fails the run at once, listing the known ones


# ----------------------------------------------------------------------------- devices
def devices(*, light_pen: bool | None = None, program_counter: bool | None = None) -> list[str]:
    """Names of the registered devices, in registry order, whose boards declare ``light_pen``
    (``has_light_pen``) and a display processor with a ``program_counter`` as asked (None: either)."""
    out = []
    for e in registry.entries():
        board = e.board_class()
        if light_pen is not None and bool(board.has_light_pen) != light_pen:
            continue
        if program_counter is not None and bool(board.has_program_counter) != program_counter:
            continue
        out.append(e.name)
    return out


def _options(request) -> dict:
    """The fixture's options: command-line defaults < the ``afterglow`` marker < the parameter."""
    opts: dict = {}
    config = request.config
    if config.getoption("afterglow_device"):
        opts["device"] = config.getoption("afterglow_device")
    if config.getoption("afterglow_phosphor"):
        opts["phosphor"] = config.getoption("afterglow_phosphor")
    for marker in reversed(list(request.node.iter_markers("afterglow"))):   # the nearest marker wins
        if marker.args:
            opts["device"] = marker.args[0]
        opts.update(marker.kwargs)
    param = getattr(request, "param", None)
    if isinstance(param, str):
        opts["device"] = param
    elif isinstance(param, tuple):
        opts.update(zip(("device", "phosphor"), param))
    elif isinstance(param, dict):
        opts.update(param)
    elif param is not None:
        raise TypeError(f"a machine parameter is a device name, (device, phosphor) or a dict, not {param!r}")
    return opts


def _new_machine(opts: dict):
    from emulator.machine import Machine

    return Machine(**opts)


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture
def machine(request):
    """A fresh machine (``Machine(device="random-scan", phosphor="P31")`` unless the test chooses)."""
    return _new_machine(_options(request))


@dataclass
class Workstation:
    """What the ``workstation`` fixture gives: the host library opened on an in-process line."""

    gks: object          # emulator.gks.GKS, workstation ``ws_id`` open and active
    machine: object      # the emulated workstation's Machine
    server: object       # emulator.workstation.WorkstationServer serving it
    ws_id: int
    url: str             # emu://NAME

    def run(self, ns: int) -> None:
        """Let ``ns`` of simulated time pass on the workstation (the host sends nothing)."""
        self.server.step(int(ns))


_lines = itertools.count()


@pytest.fixture
def workstation(request):
    """Workstation 1 of a fresh GKS, open and active on ``emu://`` to a machine in this process.

    Every wait of the host (a reply, an update) steps the server 1 ms of simulated time,
    so the test runs in one thread, deterministically.  Closed (deactivate, close
    workstation, close GKS) after the test, or emergency-closed if the test left GKS
    in another state."""
    from emulator import gks
    from emulator.serial_link import open_channel
    from emulator.workstation import WorkstationServer

    opts = _options(request)
    timeout_s = float(opts.pop("timeout_s", 5.0))
    m = _new_machine(opts)
    url = f"emu://afterglow-pytest-{os.getpid()}-{next(_lines)}"
    channel = open_channel(url)
    server = WorkstationServer(m, channel)
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(1, url, idle=lambda: server.step(1_000_000), timeout_s=timeout_s)
    g.activate_workstation(1)
    yield Workstation(g, m, server, 1, url)
    try:
        if g.inquire_operating_state_value() == gks.WSAC:
            g.deactivate_workstation(1)
        if g.inquire_operating_state_value() == gks.WSOP:
            g.close_workstation(1)
        if g.inquire_operating_state_value() == gks.GKOP:
            g.close_gks()
    finally:
        if g.inquire_operating_state_value() != gks.GKCL:
            g.emergency_close_gks()
        channel.close()


@pytest.fixture
def tek_terminal(request):
    """A Tektronix 4010/4014 terminal on a storage tube (1024 x 780, unlimited baud unless the
    ``afterglow`` marker or the parameter says otherwise)."""
    from emulator.tek_terminal import TekTerminal

    opts = {k: v for k, v in _options(request).items() if k not in ("device", "phosphor")}
    opts.setdefault("baud", None)
    return TekTerminal(**opts)


@pytest.fixture
def afterglow_golden_dir(request) -> Path:
    """Where ``assert_screen`` keeps its golden images: ``golden/`` beside the test file."""
    return Path(request.node.path).parent / "golden"


@pytest.fixture
def assert_screen(request, afterglow_golden_dir):
    """``assert_screen(name, tolerance=1.0, *, screen=None, max_level=24, max_outliers=0.001)``.

    Compares ``screen`` (default: the tube of the test's ``machine``, ``workstation`` or
    ``tek_terminal`` fixture, now) with ``afterglow_golden_dir / f"{name}.png"``:
    the mean absolute difference must be at most ``tolerance`` levels (of 255) and at
    most ``max_outliers`` of the values may differ by more than ``max_level``.  On a
    mismatch the screen is written beside the test's temporary files and the message
    says where."""
    regen = bool(request.config.getoption("afterglow_regen"))

    def check(name: str, tolerance: float = DEFAULT_TOLERANCE, *, screen=None,
              max_level: int = DEFAULT_MAX_LEVEL, max_outliers: float = DEFAULT_MAX_OUTLIERS) -> None:
        image = _screen_of(request) if screen is None else screen
        path = Path(afterglow_golden_dir) / f"{name}.png"
        actual_dir = None if regen else request.getfixturevalue("tmp_path")
        compare_with_golden(path, image, regen, max_mean_abs=tolerance, max_level=max_level,
                            max_outliers=max_outliers, nodeid=request.node.nodeid, actual_dir=actual_dir)
    return check


def _screen_of(request) -> np.ndarray:
    names = request.fixturenames
    if "machine" in names:
        return request.getfixturevalue("machine").screen
    if "workstation" in names:
        return request.getfixturevalue("workstation").machine.screen
    if "tek_terminal" in names:
        return request.getfixturevalue("tek_terminal").screen
    raise TypeError("assert_screen: this test has no machine, workstation or tek_terminal fixture; "
                    "pass screen=IMAGE")


# ----------------------------------------------------------------------------- golden images
def compare_with_golden(path, image, regen: bool, *, max_mean_abs: float = DEFAULT_TOLERANCE,
                        max_level: int = DEFAULT_MAX_LEVEL, max_outliers: float = DEFAULT_MAX_OUTLIERS,
                        nodeid: str = "", actual_dir=None) -> None:
    """``image`` (H x W [x 3] uint8) equals the PNG at ``path`` within the tolerance; with ``regen``
    the PNG is (re)written instead.  ``actual_dir``: where to leave the image on a mismatch."""
    from emulator.png import read_png, write_png

    path = Path(path)
    image = np.asarray(image)
    if regen:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_png(path, image)
        return
    if not path.exists():
        how = f"`python -m pytest {nodeid} {REGEN_OPTION}`" if nodeid else f"pytest {REGEN_OPTION}"
        raise AssertionError(f"no golden image {path}: create it with {how}, look at the picture, "
                             "and commit it")
    golden = read_png(path)
    problems = []
    if golden.shape != image.shape:
        problems.append(f"golden {golden.shape} vs screen {image.shape}")
    else:
        diff = np.abs(golden.astype(np.int16) - image.astype(np.int16))
        if diff.mean() > max_mean_abs:
            problems.append(f"mean difference {diff.mean():.3f} levels > {max_mean_abs}")
        outliers = float((diff > max_level).mean())
        if outliers > max_outliers:
            problems.append(f"{outliers:.4%} of the values differ by more than {max_level} levels "
                            f"(at most {max_outliers:.4%})")
    if problems:
        where = ""
        if actual_dir is not None:
            actual = Path(actual_dir) / f"{path.stem}.actual.png"
            write_png(actual, image)
            where = f"; the screen is in {actual}"
        raise AssertionError(f"screen differs from {path.name}: " + "; ".join(problems) + where)


# ----------------------------------------------------------------------------- helpers
def run_until_sync(machine, limit_ns: int | None = None) -> int:
    """Run ``machine`` on to its display hardware's next sync point; the simulated time (ns) then.

    * a refresh display: until its display processor waits at END_FRAME for the refresh
      sync (if it waits already, the sync comes first and the next frame is drawn);
    * a raster: to the start of the next vertical blank (where buffers swap);
    * a storage tube: until its controller has drawn everything queued.

    Fails (``AssertionError``) if the processor halts or no sync point comes by
    ``limit_ns`` (default: two refresh periods from now)."""
    start = machine.time_ns
    limit = start + 2 * machine.refresh_period_ns if limit_ns is None else int(limit_ns)
    if machine.raster:
        tm = machine.processor.timing
        vblank_in_field = tm.v_active_field * tm.h_total
        c = tm.cycle_at(start) + 1
        field_start = (c // tm.cycles_per_field) * tm.cycles_per_field
        target = field_start + vblank_in_field
        if target < c:
            target += tm.cycles_per_field
        t = int(tm.time_of_cycle(target))
        if t > limit:
            raise AssertionError(f"no vertical blank by {limit} ns (the next is at {t} ns)")
        machine.run_until(t)
        return t
    p = machine.processor
    if p.single_pass:
        if not machine.settle(limit):            # Board.settle: everything queued is on the screen
            raise AssertionError(f"the storage tube's controller is still busy at {machine.time_ns} ns")
        return machine.time_ns
    if p.halted:
        raise AssertionError(f"the display processor is halted (fault: {p.fault_name}) at {machine.time_ns} ns")
    if p.waiting_sync:                      # let this frame's sync come, then draw the next
        period = p.timing.refresh_period_ns
        machine.run_until(max(machine.time_ns, -(-p.busy_until_ns // period) * period))
    if not p.run_to_sync(limit) or p.halted:
        state = f"halted (fault: {p.fault_name})" if p.halted else "still drawing"
        raise AssertionError(f"the display processor did not reach END_FRAME by {limit} ns: {state} "
                             f"at {machine.time_ns} ns, PC {p.pc}")
    return machine.time_ns


def assert_cycles(fn, n, *args, **kwargs):
    """Call ``fn(*args, **kwargs)`` (e.g. ``machine.step``) and assert it returned ``n`` cycles.

    ``n`` a list: call ``fn`` once per entry and compare each count; the message names the
    first call that differs (and, for ``machine.step``, the instruction it executed).
    Returns what ``fn`` returned (a list for a list)."""
    owner = getattr(fn, "__self__", None)
    many = not isinstance(n, (int, np.integer))
    expected = list(n) if many else [int(n)]
    got = []
    for i, want in enumerate(expected):
        where = _instruction_at_pc(owner)
        cycles = fn(*args, **kwargs)
        if not isinstance(cycles, (int, np.integer)) or isinstance(cycles, bool):
            raise TypeError(f"assert_cycles: {getattr(fn, '__name__', fn)!r} returned {cycles!r}, not a "
                            "number of cycles")
        got.append(int(cycles))
        if cycles != want:
            call = f"call {i + 1} of {len(expected)}" if many else "the call"
            raise AssertionError(f"{call}{where} took {cycles} cycles, expected {want}"
                                 + (f"; cycles so far {got}" if many else ""))
    return got if many else got[0]


def _instruction_at_pc(owner) -> str:
    """`` (PC 0004: LINE_REL 800, 0)`` when ``owner`` is a machine with a display processor."""
    from emulator.machine import Machine

    if not isinstance(owner, Machine) or owner.raster:
        return ""
    from devices.isa import DISPLAY_ISA

    pc = owner.program_counter
    try:
        text = DISPLAY_ISA.format_instruction(DISPLAY_ISA.decode_at(owner.memory.words, pc))
    except Exception:                     # an illegal word: the processor will fault on it
        text = f".word 0x{int(owner.memory.words[pc]):04X}" if 0 <= pc < owner.memory.words.size else "?"
    return f" (PC {pc:04d}: {text})"
