"""Command line: ``python -m emulator`` (also installed as ``afterglow``).

    python -m emulator demo [--device D] [--phosphor P] [--frames N] [--size W[xH]] [--headless|--window]
                            [--screenshot PATH] [--record PATH.gif|.png [--record-fps N]]
                            [--refresh-hz HZ] [--clock-mhz MHZ] [--slew UNITS_PER_US]
    python -m emulator serve [--device D] [--listen socket://127.0.0.1:7010 | emu://NAME | --pty]
                             [--protocol gks|tek] [--baud N] [--headless|--window]
    python -m emulator run PROG.asm|PROG.bin [--device D] [--frames N] [--screenshot PATH] [--record PATH]
    python -m emulator play FILE.gksm [--device D] [--speed X] [--headless|--window [--frames N]] [--screenshot PATH]
    python -m emulator play FILE.tek --device dvst [--baud N [--speed X]] [--size W[xH]] [--headless|--window [--frames N]]
                            [--screenshot PATH]
    python -m emulator trace PROG.asm [--device D] [--from-ns A] [--to-ns B] -o OUT.vcd
    python -m emulator --version

Every misuse (an unknown device, a number out of range, a size the tube cannot
take, a file format no writer knows) is one ``error:`` line and exit status 2,
before anything runs.
"""
from __future__ import annotations

import argparse
import sys

from emulator import registry

# The phosphors' names, for the help text; ``devices.phosphor`` (numpy) is imported only to use one.
# A test checks that this is the table's list.
PHOSPHOR_NAMES = ("P1", "P4", "P7", "P31", "P39", "P40")
DEFAULT_PHOSPHOR = "P31"
DEMO_SCENES = ("segments", "morph", "cube", "teapot", "terrain")          # emulator.demo.SCENES (a test checks they agree)


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("afterglow")
    except metadata.PackageNotFoundError:     # a checkout that was never installed
        return "0.1.0 (not installed)"


# ----------------------------------------------------------------- option types
def _number_in(lo, hi, what: str, kind=float):
    """An option's number (``kind`` int or float) that must lie in lo..hi, or one clear error line."""
    noun = "a whole number" if kind is int else "a number"

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} is {noun}, got {text!r}") from None
        if not lo <= value <= hi:
            shown = (f"{lo:,}..{hi:,}, got {value:,}" if kind is int else f"{lo:g}..{hi:g}, got {value:g}")
            raise argparse.ArgumentTypeError(f"{what} is {shown}")
        return value
    return parse


def _int_in(lo: int, hi: int, what: str):
    return _number_in(lo, hi, what, int)


def _float_in(lo: float, hi: float, what: str):
    return _number_in(lo, hi, what, float)


def _phosphor(text: str) -> str:
    """A phosphor name, in any case (``p7`` is ``P7``), as ``Machine(phosphor=...)`` takes it."""
    for name in PHOSPHOR_NAMES:
        if name.upper() == text.strip().upper():
            return name
    raise argparse.ArgumentTypeError(f"unknown phosphor {text!r}; choose one of {', '.join(PHOSPHOR_NAMES)}")


def _size(text: str) -> tuple[int, int | None]:
    """``W`` or ``WxH``: the tube's pixels (with W only, H keeps the device's aspect)."""
    parts = text.lower().split("x")
    if len(parts) > 2 or not all(p.strip().isdigit() for p in parts):
        raise argparse.ArgumentTypeError(f"--size is W or WxH in pixels, e.g. 1024 or 1280x960; got {text!r}")
    w = int(parts[0])
    h = int(parts[1]) if len(parts) == 2 else None
    return w, h


def _path_checked_by(module: str, check: str):
    """An output path option whose format ``module.check(path)`` accepts (imported only when used)."""
    def parse(text: str) -> str:
        import importlib

        try:
            getattr(importlib.import_module(module), check)(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text
    return parse


_picture_path = _path_checked_by("emulator.images", "image_format")        # screenshots
_animation_path = _path_checked_by("emulator.recording", "animation_format")  # recordings


def _svg_path(text: str) -> str:
    if not text.lower().endswith(".svg"):
        raise argparse.ArgumentTypeError(f"--svg writes a .svg file, got {text!r}")
    return text


def _baud(text: str) -> int:
    value = _int_in(0, 4_000_000, "--baud")(text)
    if 0 < value < 50:
        raise argparse.ArgumentTypeError(f"--baud is 0 (unlimited) or 50..4,000,000, got {value}")
    return value


# ----------------------------------------------------------------- building a machine
def _phosphor_boards() -> list[str]:
    return [e.name for e in registry.entries() if e.board_class().phosphor_selectable]


def machine_from_args(args, device: str | None = None):
    """The ``Machine`` that the options describe (size, phosphor, timing); a ``ValueError`` for what the
    device cannot take."""
    from emulator.machine import Machine

    device = device or args.device
    board = registry.entry(device).board_class()
    timing = board.make_timing(refresh_hz=getattr(args, "refresh_hz", None),
                               clock_mhz=getattr(args, "clock_mhz", None),
                               slew_units_per_us=getattr(args, "slew", None))
    kw = {}
    if getattr(args, "size", None) is not None:
        kw["width"], kw["height"] = board.tube_size(*args.size, timing)
    if getattr(args, "memory_words", None) is not None:
        kw["memory_words"] = args.memory_words
    phosphor = getattr(args, "phosphor", None)
    if phosphor is not None and not board.phosphor_selectable:
        raise ValueError(f"--phosphor: the {device} board's phosphor is fixed (only the boards "
                         f"{', '.join(_phosphor_boards())} take one); leave --phosphor out")
    return Machine(device=device, phosphor=phosphor or DEFAULT_PHOSPHOR, timing=timing, **kw)


DEMO_SETTLE_NS = 5_000_000_000


def _demo(args) -> int:
    from emulator.demo import run_demo

    machine = machine_from_args(args)
    windowed = args.window
    if not args.headless and not args.window:
        from emulator.window import display_available
        windowed = display_available()
    if windowed:
        from emulator.window import display_available, run_demo_window
        if args.window and not display_available():
            raise ValueError("--window needs a display (DISPLAY or WAYLAND_DISPLAY, or an SDL video driver "
                             "other than dummy); use --headless for a PNG")
        # the demo's --frames refresh periods, then the window closes (unless it was given none)
        until = args.frames if args.frames_given else None
        win = run_demo_window([machine], demo_frames=args.frames, until_demo_frames=until, scene=args.scene,
                              record=args.record, record_fps=args.record_fps)
        if until is not None and win.views[0].driver_frames >= until:
            _finish(args, machine)
        return 0
    recorder = None
    if args.record:
        from emulator.recording import Recorder
        recorder = Recorder(args.record_fps, start_ns=machine.time_ns)
    run_demo(machine, frames=args.frames, scene=args.scene,
             run=None if recorder is None else (lambda m, ns: recorder.run_until(m, m.time_ns + ns)))
    if recorder is not None:                 # pictures at 0, 1/fps, ... before the end: it plays for the run's time
        print(recorder.save(args.record))
    # the picture once the board has shown the demo's last change: a storage tube may still be
    # erasing and redrawing at the end of the run (at most a few seconds more)
    machine.settle(machine.time_ns + DEMO_SETTLE_NS)
    _finish(args, machine)
    return 0


def read_program(path: str):
    """The words of a display file: assembler text (``.asm``, any other text) or big-endian words (``.bin``)."""
    import numpy as np

    with open(path, "rb") as f:
        data = f.read()
    if path.lower().endswith(".bin"):
        if len(data) % 2:
            raise ValueError(f"{path}: a .bin display file is whole 16-bit words ({len(data)} bytes)")
        return np.frombuffer(data, dtype=">u2").astype(np.uint16)
    from emulator.asm import AsmError, assemble

    try:
        return assemble(data.decode("ascii", errors="replace"), source=path)
    except AsmError as exc:
        raise ValueError(str(exc)) from None


def _run(args) -> int:
    """``afterglow run prog.asm|prog.bin``: load a display file at address 0 and run it."""
    words = read_program(args.program)
    machine = machine_from_args(args)
    machine.load(words, 0)
    recorder = None
    if args.record:
        from emulator.recording import Recorder
        recorder = Recorder(args.record_fps, start_ns=machine.time_ns)
        recorder.run_until(machine, machine.time_ns + args.frames * machine.refresh_period_ns)
        print(recorder.save(args.record))
    else:
        machine.run_frames(args.frames)
    _finish(args, machine)
    return 0


def _finish(args, machine) -> None:
    from emulator.images import save_image

    print(save_image(args.screenshot, machine.screen))
    if getattr(args, "svg", None):
        print(machine.export_svg(args.svg))
    print(machine.summary(), file=sys.stderr)


def _serve(args) -> int:
    import os

    from emulator.serve import DEFAULT_LISTEN, Workstation, serve_workstations

    # one workstation per --device (or per --listen); a single --device applies to every --listen
    devices = args.device or ["random-scan"]
    listens = args.listen or []
    n = len(devices) if args.pty else max(len(devices), len(listens), 1)
    devices = devices + [devices[-1]] * (n - len(devices))
    if not args.pty:
        listens = (listens or [DEFAULT_LISTEN]) + ["socket://127.0.0.1:0"] * (n - max(len(listens), 1))
    shots = [None] * n
    if args.screenshot:
        from emulator.serve import check_screenshot_path, screenshot_paths
        shots = screenshot_paths(args.screenshot, n)
        for shot in shots:
            check_screenshot_path(shot)          # refused now, not when the server stops
    machines = [None] * n
    if args.protocol == "gks":
        machines = [machine_from_args(args, devices[i]) for i in range(n)]
    specs = [Workstation(devices[i], None if args.pty else listens[i], args.pty, machine=machines[i],
                         screenshot=shots[i])
             for i in range(n)]
    if args.window:
        from emulator.window import display_available
        if not display_available():
            raise ValueError("--window needs a display (DISPLAY or WAYLAND_DISPLAY, or an SDL video driver "
                             "other than dummy)")
    token = args.token if args.token is not None else (os.environ.get("AFTERGLOW_TOKEN") or None)
    return serve_workstations(specs, protocol=args.protocol, baud=args.baud,
                              headless=args.headless or not args.window, window=args.window,
                              allow_remote=args.allow_remote, phosphor=args.phosphor or DEFAULT_PHOSPHOR, token=token)


def _is_metafile(path: str) -> bool:
    from emulator.gks.metafile import MAGIC

    with open(path, "rb") as f:
        return f.read(len(MAGIC)) == MAGIC


def _play_window(player, machine_or_display, finished, args, name: str = "play") -> None:
    """Replay in the window: its pacing (x1 real time, the keys' speeds, pause) moves simulated
    time and ``player.step`` hands the file over as it comes due.  With ``--frames N`` the window
    closes N refresh periods after the replay has ended (else when it is closed)."""
    from emulator.window import Window, display_available

    if not display_available():
        raise ValueError("--window needs a display (DISPLAY or WAYLAND_DISPLAY, or an SDL video driver "
                         "other than dummy); use --headless for a PNG")
    shown = machine_or_display
    state = {"end_ns": None}

    def until(win) -> bool:
        if args.frames is None or not finished():
            return False
        if state["end_ns"] is None:
            state["end_ns"] = shown.time_ns + args.frames * shown.refresh_period_ns
        return shown.time_ns >= state["end_ns"]

    win = Window([shown], names=[name], runners=[player.step])
    try:
        win.run(until=until)
    finally:
        win.close()


def _play_metafile(args, progress) -> int:
    """``afterglow play session.gksm --device D``: a recorded GKS session replayed on any device."""
    import math

    from emulator import gks
    from emulator.images import save_image
    from emulator.metafile import MetafilePlayer

    if args.device is None:
        args.device = "random-scan"
    machine = machine_from_args(args)           # (no --phosphor: the board's own, P31 where it takes one)
    speed = 1.0 if args.speed is None else (math.inf if args.speed == 0 else args.speed)
    try:
        player = MetafilePlayer(args.file, machine, speed=speed, progress=None if args.window else progress)
        if args.window:
            _play_window(player, machine, lambda: player.finished, args, name=f"play {args.device}")
            if player.error is not None:
                player.error.replayed = player.result
                raise player.error
            result = player.result
        else:
            result = player.run()
    except gks.MetafileError as exc:
        if progress is not None:
            print()
        if getattr(exc, "replayed", None) is not None:
            save_image(args.screenshot, machine.screen)
        raise ValueError(str(exc)) from None
    if progress is not None:
        print()
    print(save_image(args.screenshot, machine.screen))
    for index, err in result.errors:
        print(f"item {index}: {err}", file=sys.stderr)
    print(f"{result.items} items, simulated {machine.time_ns / 1e9:.3f} s; {machine.summary()}", file=sys.stderr)
    return 0


TEK_TUBE_SIZE = (1024, 780)          # the 4014's tube at one pixel per 10-bit address (TekTerminal's default)


def tek_terminal_options(args) -> dict:
    """``TekTerminal`` options for ``play FILE.tek``: the options that mean something to a storage-tube
    terminal, and a ``ValueError`` naming any that does not.

    * ``--size W[xH]``: the tube's pixels (W alone keeps the 4014's 1024:780 aspect).
    * ``--speed X``: a Tek stream has no timestamps, its time is the line's: X scales the line
      speed ``--baud`` (simulated time, not the wall clock); 0 is an unlimited line.  Without
      ``--baud`` the stream arrives all at once, so only 0 and 1 mean anything.
    * ``--phosphor``: a storage tube's phosphor is its storage target (P1): P1 is accepted,
      any other is refused.
    """
    from emulator.boards.base import MAX_TUBE_SIDE, MIN_TUBE_SIDE

    opts = {"baud": args.baud}
    if args.phosphor is not None and args.phosphor != "P1":
        raise ValueError(f"--phosphor {args.phosphor}: a storage tube's phosphor is its storage target (P1); "
                         "a Tektronix stream cannot choose another")
    if args.speed is not None:
        if args.speed == 0:
            opts["baud"] = None
        elif args.baud is None:
            if args.speed != 1:
                raise ValueError(f"--speed {args.speed:g} scales a Tektronix stream's line speed: give --baud "
                                 "too (without it the stream arrives all at once)")
        else:
            opts["baud"] = args.baud * args.speed
    if args.size is not None:
        w, h = args.size
        if h is None:
            h = max(1, round(w * TEK_TUBE_SIZE[1] / TEK_TUBE_SIZE[0]))
        for side in (w, h):
            if not MIN_TUBE_SIDE <= side <= MAX_TUBE_SIDE:
                raise ValueError(f"--size {w}x{h}: each side of the storage tube is {MIN_TUBE_SIDE}..{MAX_TUBE_SIDE} pixels")
        opts["width"], opts["height"] = w, h
    return opts


def _play(args) -> int:
    from emulator.tek_terminal import TekTerminal, play_file

    if args.frames is not None and not args.window:
        raise ValueError("--frames says when the window closes: give it with --window")

    # a progress line on a terminal (quiet when stdout is not one: a pipe, a file, a test)
    tty = sys.stdout.isatty()

    def progress(done, total, sim_ns):
        pct = 100.0 * done / total if total else 100.0
        print(f"\rplay: {pct:5.1f}%  {done:,} of {total:,} bytes  simulated {sim_ns / 1e9:.3f} s",
              end="", flush=True)

    if _is_metafile(args.file):
        return _play_metafile(args, progress if tty else None)
    if args.device is None:
        args.device = "dvst"
    if "tek" not in registry.entry(args.device).protocols:
        raise ValueError(f"a Tektronix stream plays on a storage tube (--device dvst), not on {args.device}")

    term = TekTerminal(**tek_terminal_options(args))
    if args.window:
        from emulator.tek_terminal import TekDisplay, TekPlayer

        player = TekPlayer(args.file, term)
        _play_window(player, TekDisplay(term), lambda: player.done >= player.total and term.backlog_ns <= 0, args)
        if args.screenshot:
            term.screenshot(args.screenshot)
    else:
        play_file(args.file, device=args.device, protocol=args.protocol, terminal=term,
                  screenshot=args.screenshot, progress=progress if tty else None)
        if tty:
            print()
    print(args.screenshot)
    print(f"{term.vector_count} vectors, {len(term.characters)} characters, "
          f"simulated {term.idle_ns / 1e9:.3f} s", file=sys.stderr)
    return 0


def _trace(args) -> int:
    """``afterglow trace PROG``: a VCD waveform of the display hardware running a display file."""
    words = read_program(args.program)
    machine = machine_from_args(args)
    machine.load(words, 0)
    to_ns = args.from_ns + machine.refresh_period_ns if args.to_ns is None else args.to_ns
    if to_ns < args.from_ns:
        raise ValueError(f"--to-ns {to_ns:,} is before --from-ns {args.from_ns:,}")
    print(machine.trace(args.output, args.from_ns, to_ns))
    print(f"{machine.device}: traced {args.from_ns:,} .. {to_ns:,} ns of simulated time", file=sys.stderr)
    return 0


def _asm(args) -> int:
    """``afterglow asm``: the display-file assembler and disassembler (``emulator.asm``)."""
    from emulator.asm import main as asm_main

    return asm_main(args.asm_args)


def _bench(args) -> int:
    """``afterglow bench NAME``: the benchmarks, which live in a checkout's ``tools/bench``."""
    try:
        from tools.bench.__main__ import main as bench_main
    except ImportError:
        raise ValueError("the benchmarks run from a checkout of the repository "
                         "(cd afterglow && python -m tools.bench NAME); they are not installed") from None
    return bench_main(args.names)


class _VersionAction(argparse.Action):
    """``--version``: the installed distribution's version (read only when asked for)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0,
                         help=help or "print the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"afterglow {_version()}")
        parser.exit(0)


class _Parser(argparse.ArgumentParser):
    """argparse, with errors as one ``error:`` line (no usage block) and exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _timing_options(p) -> None:
    p.add_argument("--refresh-hz", type=_float_in(1, 1000, "--refresh-hz"), default=None,
                   help="vector devices: the refresh sync rate (default 60; the course notes' displays: 30)")
    p.add_argument("--clock-mhz", type=_float_in(0.1, 1000, "--clock-mhz"), default=None,
                   help="vector devices: the display-processor clock (default 10 MHz)")
    p.add_argument("--slew", type=_float_in(0.01, 10_000, "--slew"), default=None,
                   help="vector devices: beam speed in screen units per microsecond (default 50)")


def build_parser() -> argparse.ArgumentParser:
    devices = registry.names()
    phosphors = ", ".join(PHOSPHOR_NAMES)
    parser = _Parser(prog="afterglow", description="Afterglow: an emulator of early graphics hardware")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo = sub.add_parser("demo", help="run the built-in display file of segments and save a screenshot")
    demo.add_argument("--device", default="random-scan", choices=devices)
    demo.add_argument("--scene", default="segments", choices=DEMO_SCENES,
                      help="segments: the display file of segments; morph: keyframes morphed by double-buffered "
                           "segments; cube: a lit cube turning (rendered on rasters, hidden lines on vector tubes); "
                           "teapot, terrain: Newell's teapot, a fractal surface (on gpu: the SMs' kernels)")
    demo.add_argument("--phosphor", default=None, type=_phosphor,
                       help=f"any case: {phosphors} (default {DEFAULT_PHOSPHOR}; boards with a fixed phosphor refuse it)")
    demo.add_argument("--frames", type=_int_in(1, 1_000_000, "--frames"), default=None,
                      help="refresh periods to run (default 120 = 2 s; in the window: until it is closed)")
    demo.add_argument("--size", type=_size, default=None,
                      help="the tube's pixels, W or WxH (default 1024x1024; raster devices: the raster's size)")
    mode = demo.add_mutually_exclusive_group()
    mode.add_argument("--headless", action="store_true", help="no window: write a PNG and print its path")
    mode.add_argument("--window", action="store_true", help="open the window (exit 2 if there is no display)")
    demo.add_argument("--screenshot", default="afterglow-demo.png", type=_picture_path,
                      help="the picture to write; its extension chooses the format (default afterglow-demo.png)")
    demo.add_argument("--svg", default=None, type=_svg_path,
                      help="also write the visible segments as SVG (vectors, styles, colours, text)")
    demo.add_argument("--record", default=None, type=_animation_path,
                      help="also record the tube as an animation (.gif or animated .png) in simulated time")
    demo.add_argument("--record-fps", type=_float_in(1, 50, "--record-fps"), default=30.0,
                      help="pictures per simulated second of a recording (default 30)")
    _timing_options(demo)
    demo.set_defaults(func=_demo)

    serve = sub.add_parser("serve", help="serve an emulated workstation on a serial line (TCP, a pty, emu://)")
    serve.add_argument("--device", action="append", choices=devices,
                       help="the workstation's device (default random-scan); give it again for more workstations")
    where = serve.add_mutually_exclusive_group()
    where.add_argument("--listen", action="append",
                       help="socket://HOST:PORT to listen on (default socket://127.0.0.1:7010; port 0 picks one), "
                            "or emu://NAME for a host in the same Python process; give it again for more")
    where.add_argument("--pty", action="store_true",
                       help="listen on a new pseudo-terminal per workstation and print its /dev/pts path")
    serve.add_argument("--protocol", default="gks", choices=("gks", "tek"),
                       help="gks: the GKS wire protocol; tek: a Tektronix 4010/4014 byte stream (--device dvst)")
    serve.add_argument("--baud", type=_baud, default=0,
                       help="emulated line speed, e.g. 9600 (default 0: unlimited)")
    serve.add_argument("--phosphor", default=None, type=_phosphor,
                       help=f"any case: {phosphors} (default {DEFAULT_PHOSPHOR}; boards with a fixed phosphor refuse it)")
    serve.add_argument("--size", type=_size, default=None, help="the tube's pixels, W or WxH")
    serve.add_argument("--memory-words", type=_int_in(2048, 65536, "--memory-words"), default=None,
                       help="display memory size (16-bit words, default 16384)")
    serve.add_argument("--screenshot", default=None, type=_picture_path,
                       help="write the tube here when the server stops (NAME-wsN.png for several)")
    serve.add_argument("--allow-remote", action="store_true",
                       help="allow --listen on an address other than loopback (needs --token)")
    serve.add_argument("--token", default=None, metavar="SECRET",
                       help="a shared secret every host's HELLO must carry (open_workstation(..., token=...) "
                            "or AFTERGLOW_TOKEN); default $AFTERGLOW_TOKEN")
    _timing_options(serve)
    smode = serve.add_mutually_exclusive_group()
    smode.add_argument("--headless", action="store_true", help="no window (the default; always accepted)")
    smode.add_argument("--window", action="store_true", help="show the workstation in the window while serving")
    serve.set_defaults(func=_serve)

    run = sub.add_parser("run", help="load an assembled display file (.asm or .bin) at address 0 and run it")
    run.add_argument("program", help="assembler source (tools/asm.py syntax) or big-endian words (.bin)")
    run.add_argument("--device", default="random-scan", choices=devices)
    run.add_argument("--phosphor", default=None, type=_phosphor,
                       help=f"any case: {phosphors} (default {DEFAULT_PHOSPHOR}; boards with a fixed phosphor refuse it)")
    run.add_argument("--frames", type=_int_in(1, 1_000_000, "--frames"), default=60,
                     help="refresh periods to run (default 60 = 1 s)")
    run.add_argument("--size", type=_size, default=None, help="the tube's pixels, W or WxH")
    run.add_argument("--screenshot", default="afterglow-run.png", type=_picture_path,
                     help="the picture to write; its extension chooses the format (default afterglow-run.png)")
    run.add_argument("--svg", default=None, type=_svg_path,
                     help="also write the program's picture as SVG")
    run.add_argument("--record", default=None, type=_animation_path,
                     help="also record the tube as an animation (.gif or animated .png) in simulated time")
    run.add_argument("--record-fps", type=_float_in(1, 50, "--record-fps"), default=30.0,
                     help="pictures per simulated second of a recording (default 30)")
    _timing_options(run)
    run.set_defaults(func=_run)

    asm = sub.add_parser("asm", help="assemble a display file (.asm -> .bin), or -d disassemble one",
                         add_help=False)
    asm.add_argument("asm_args", nargs=argparse.REMAINDER, help="the assembler's own options (afterglow asm -h)")
    asm.set_defaults(func=_asm)
    bench = sub.add_parser("bench", help="run benchmarks from a checkout (one JSON object): afterglow bench --list")
    bench.add_argument("names", nargs="*", help="benchmark names, 'all', or --list")
    bench.set_defaults(func=_bench)

    play = sub.add_parser("play", help="replay a GKS metafile (.gksm) on any device, or a captured "
                                       "Tektronix 4010/4014 byte stream onto a storage tube")
    play.add_argument("file", help="a metafile recorded with gks.MO, or a Tek stream (gnuplot's 'set term tek40xx')")
    play.add_argument("--device", default=None, choices=devices,
                      help="metafiles: any device (default random-scan); Tek streams: dvst")
    play.add_argument("--speed", type=_float_in(0, 1000, "--speed"), default=None,
                      help="times the recorded speed (default 1; 0: as fast as possible); Tek streams: "
                           "times the --baud line speed")
    play.add_argument("--size", type=_size, default=None,
                      help="the tube's pixels, W or WxH (Tek streams: default 1024x780, W alone keeps that aspect)")
    play.add_argument("--phosphor", default=None, type=_phosphor,
                      help=f"metafiles: any case: {phosphors} (default {DEFAULT_PHOSPHOR}); Tek streams: P1 only "
                           "(the storage target)")
    play.add_argument("--protocol", default="tek", choices=("tek",))
    play.add_argument("--baud", type=_int_in(50, 4_000_000, "--baud"), default=None,
                      help="emulated line speed (e.g. 9600); default unlimited")
    pmode = play.add_mutually_exclusive_group()
    pmode.add_argument("--headless", action="store_true", help="no window (the default)")
    pmode.add_argument("--window", action="store_true",
                       help="replay in the window, paced by it (x1 real time; its keys change the speed); "
                            "exit 2 if there is no display")
    play.add_argument("--frames", type=_int_in(0, 1_000_000, "--frames"), default=None,
                      help="with --window: close it this many refresh periods after the replay ends "
                           "(default: when it is closed)")
    play.add_argument("--screenshot", default="afterglow-play.png", type=_picture_path,
                      help="the picture to write; its extension chooses the format (default afterglow-play.png)")
    play.set_defaults(func=_play)

    trace = sub.add_parser("trace", help="run an assembled display file and write a VCD waveform trace "
                                         "of the display hardware's signals (GTKWave)")
    trace.add_argument("program", help="display-file assembler source (tools/asm.py syntax)")
    trace.add_argument("--device", default="random-scan", choices=devices)
    trace.add_argument("--phosphor", default=None, type=_phosphor,
                       help=f"any case: {phosphors} (default {DEFAULT_PHOSPHOR}; boards with a fixed phosphor refuse it)")
    trace.add_argument("--from-ns", type=_int_in(0, 10**13, "--from-ns"), default=0,
                       help="start of the trace in simulated ns (default 0)")
    trace.add_argument("--to-ns", type=_int_in(0, 10**13, "--to-ns"), default=None,
                       help="end of the trace in simulated ns (default: one refresh period after --from-ns)")
    trace.add_argument("-o", "--output", default="afterglow-trace.vcd",
                       help="the VCD file to write (default afterglow-trace.vcd)")
    trace.set_defaults(func=_trace)
    return parser


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if argv and argv[0] in ("asm", "bench"):
        # these hand their own options to their own parsers (argparse would claim "-d", "--list")
        args = argparse.Namespace(command=argv[0], asm_args=argv[1:], names=argv[1:],
                                  func=_asm if argv[0] == "asm" else _bench)
    else:
        args = parser.parse_args(argv)
    if args.command == "demo":
        args.frames_given = args.frames is not None
        args.frames = 120 if args.frames is None else args.frames
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:        # bad option values, files, addresses: one clear line
        parser.exit(2, f"afterglow {args.command}: error: {exc}\n")


if __name__ == "__main__":
    sys.exit(main())
