"""The command line refuses what it cannot do: one ``error:`` line, exit status 2, before anything runs.

One test per misuse a user met (issue: "the command line a user expects")."""
import numpy as np
import pytest

from emulator.__main__ import main


def _refused(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as exc:
        main(list(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1 and "error:" in lines[0], err
    return lines[0]


def test_a_size_too_large_is_refused_not_an_overflow(capsys, tmp_path):
    line = _refused(capsys, "demo", "--headless", "--size", "100000", "--screenshot", str(tmp_path / "a.png"))
    assert "16..8192" in line


def test_a_shadow_mask_says_which_sizes_it_takes(capsys, tmp_path):
    line = _refused(capsys, "demo", "--device", "shadow-mask", "--headless", "--size", "1000x700",
                    "--screenshot", str(tmp_path / "a.png"))
    assert "640x480, 1280x960, 1920x1440" in line


def test_negative_frames_are_refused(capsys):
    assert "--frames is 1..1,000,000, got -5" in _refused(capsys, "demo", "--headless", "--frames", "-5")


def test_a_screenshot_format_the_extension_does_not_name_is_refused(capsys, tmp_path):
    line = _refused(capsys, "demo", "--headless", "--screenshot", str(tmp_path / "out.xyz"))
    assert "'.xyz'" in line and ".png" in line


def test_a_recording_must_be_gif_or_png(capsys, tmp_path):
    assert "use .gif or .png" in _refused(capsys, "demo", "--headless", "--record", str(tmp_path / "a.mp4"))


def test_window_without_a_display_says_so(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert "--window needs a display" in _refused(capsys, "demo", "--window", "--screenshot", str(tmp_path / "a.png"))


def test_timing_options_are_for_vector_devices_only(capsys, tmp_path):
    line = _refused(capsys, "demo", "--device", "raster", "--headless", "--refresh-hz", "30",
                    "--screenshot", str(tmp_path / "a.png"))
    assert "no timing options (refresh_hz)" in line


def test_a_baud_rate_below_50_is_refused(capsys):
    assert "--baud is 0 (unlimited) or 50..4,000,000" in _refused(capsys, "serve", "--baud", "10")


def test_an_unknown_phosphor_lists_the_known_ones(capsys):
    assert "unknown phosphor 'P99'" in _refused(capsys, "demo", "--phosphor", "P99")


@pytest.mark.parametrize("device", ["dvst", "shadow-mask", "plasma"])
def test_a_phosphor_for_a_board_whose_phosphor_is_fixed_is_refused(capsys, tmp_path, device):
    """The storage tube's target, the shadow mask's triads and the plasma cells have their own
    light: asking for P7 there is refused, not silently ignored (the default is still taken)."""
    line = _refused(capsys, "demo", "--device", device, "--headless", "--frames", "1", "--phosphor", "p7",
                    "--screenshot", str(tmp_path / "a.png"))
    assert "--phosphor" in line and device in line and "random-scan" in line
    assert main(["demo", "--device", device, "--headless", "--frames", "1",
                 "--screenshot", str(tmp_path / "b.png")]) == 0


def test_phosphor_names_are_case_insensitive(tmp_path, capsys):
    out = tmp_path / "p7.png"
    assert main(["demo", "--headless", "--phosphor", "p7", "--frames", "2", "--size", "64",
                 "--screenshot", str(out)]) == 0
    assert out.exists()


def test_size_w_keeps_the_devices_aspect_and_wxh_is_exact(tmp_path):
    from PIL import Image

    for device, size, expect in (("raster", "640", (640, 480)), ("raster", "320x200", (320, 200)),
                                 ("random-scan", "96", (96, 96)), ("shadow-mask", "1280", (1280, 960))):
        out = tmp_path / f"{device}-{size}.png"
        assert main(["demo", "--headless", "--device", device, "--frames", "1", "--size", size,
                     "--screenshot", str(out)]) == 0
        with Image.open(out) as im:
            assert im.size == expect, (device, size)


def test_a_screenshot_follows_its_extension(tmp_path):
    from PIL import Image

    out = tmp_path / "demo.jpg"
    assert main(["demo", "--headless", "--frames", "2", "--size", "64", "--screenshot", str(out)]) == 0
    with Image.open(out) as im:
        assert im.format == "JPEG" and im.size == (64, 64)


def test_timing_options_change_the_vector_display(tmp_path, capsys):
    out = tmp_path / "slow.png"
    assert main(["demo", "--headless", "--frames", "3", "--size", "64", "--refresh-hz", "30",
                 "--screenshot", str(out)]) == 0
    assert "refresh 30.0 Hz" in capsys.readouterr().err


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.startswith("afterglow 0.1")


def test_the_help_lists_the_phosphor_table_and_the_demo_scenes():
    from devices.phosphor import PHOSPHORS
    from emulator import demo
    from emulator.__main__ import DEMO_SCENES, PHOSPHOR_NAMES

    assert PHOSPHOR_NAMES == tuple(PHOSPHORS)
    assert DEMO_SCENES == tuple(demo.SCENES)


def test_help_and_argument_errors_import_nothing_heavy():
    """``--help`` and a refused option load neither numpy, pygame nor a device model."""
    import subprocess
    import sys

    code = ("import sys\nfrom emulator.__main__ import main\n"
            "for argv in (['--help'], ['demo', '--frames', '0']):\n"
            "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
            "heavy = [m for m in ('numpy', 'pygame', 'serial') if m in sys.modules]\n"
            "heavy += [m for m in sys.modules if m.startswith(('devices', 'firmware'))]\n"
            "assert not heavy, heavy\n")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


SQUARE = """; a square, refreshed at 60 Hz
start:  SET_INTENSITY 7
        MOVE_ABS 100, 100
        LINE_REL 800, 0
        LINE_REL 0, 800
        LINE_REL -800, 0
        LINE_REL 0, -800
        END_FRAME
        JUMP start
"""


@pytest.mark.parametrize("device", ["random-scan", "dvst", "raster", "plasma", "drum", "shift-register"])
def test_run_loads_an_assembled_display_file_on_a_device(tmp_path, device):
    """``afterglow run`` takes the assembler's text or its .bin; the square's left edge shows."""
    from PIL import Image

    from tools.asm import assemble

    src = tmp_path / "square.asm"
    src.write_text(SQUARE)
    binary = tmp_path / "square.bin"
    binary.write_bytes(assemble(SQUARE).astype(">u2").tobytes())
    for prog in (src, binary):
        out = tmp_path / f"{device}-{prog.suffix[1:]}.png"
        assert main(["run", str(prog), "--device", device, "--frames", "10", "--size", "128",
                     "--screenshot", str(out)]) == 0
        with Image.open(out) as im:
            w, h = im.size
            img = np.asarray(im.convert("L"))
        col = round(100 * min(w, h) / 1024 + (w - min(w, h)) / 2)
        assert img[h // 2, max(0, col - 2):col + 3].max() > 60, (device, prog.suffix)


def test_run_refuses_a_broken_program_in_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.asm"
    bad.write_text("LINE_ABS 1\n")
    assert "error:" in _refused(capsys, "run", str(bad), "--screenshot", str(tmp_path / "a.png"))
    odd = tmp_path / "odd.bin"
    odd.write_bytes(b"\x01\x02\x03")
    assert "whole 16-bit words" in _refused(capsys, "run", str(odd), "--screenshot", str(tmp_path / "a.png"))


def test_play_window_draws_a_tek_stream_and_closes_after_frames(tmp_path, monkeypatch):
    """``play box.tek --window --frames N``: the stream is drawn as the window's time passes; once
    it is all on the tube the window closes N refresh periods later and the screenshot is taken."""
    from emulator import window as W
    from emulator.png import read_png
    from firmware.tek import encode_address

    monkeypatch.setattr(W, "display_available", lambda: True)     # SDL's dummy driver stands in
    box = [(400, 400), (3600, 400), (3600, 2800), (400, 2800), (400, 400)]
    data, prev = bytearray(b"\x1b\x0c\x1d"), None
    for p in box:
        data += encode_address(*p, prev)
        prev = p
    f = tmp_path / "box.tek"
    f.write_bytes(bytes(data) + b"\x1f")
    png = tmp_path / "box.png"
    assert main(["play", str(f), "--device", "dvst", "--window", "--frames", "2", "--screenshot", str(png)]) == 0
    img = read_png(png)
    assert img[(3119 - 400) // 4, 500, 1] > img[300, 500, 1] + 40          # the box's bottom edge is lit


def test_play_window_without_a_display_says_so(capsys, tmp_path, monkeypatch):
    from emulator import window as W

    monkeypatch.setattr(W, "display_available", lambda: False)
    f = tmp_path / "x.tek"
    f.write_bytes(b"\x1d")
    assert "--window needs a display" in _refused(capsys, "play", str(f), "--window",
                                                  "--screenshot", str(tmp_path / "a.png"))


def test_play_frames_without_a_window_is_refused(capsys, tmp_path):
    f = tmp_path / "x.tek"
    f.write_bytes(b"\x1d")
    assert "with --window" in _refused(capsys, "play", str(f), "--frames", "3", "--screenshot", str(tmp_path / "a.png"))


def _box_tek(tmp_path, name="box.tek"):
    from firmware.tek import encode_address

    box = [(400, 400), (3600, 400), (3600, 2800), (400, 2800), (400, 400)]
    data, prev = bytearray(b"\x1b\x0c\x1d"), None
    for p in box:
        data += encode_address(*p, prev)
        prev = p
    f = tmp_path / name
    f.write_bytes(bytes(data) + b"\x1f" + b"AFTERGLOW" * 20)
    return f


def _played_seconds(capsys, *argv) -> float:
    assert main(["play", *map(str, argv)]) == 0
    err = capsys.readouterr().err
    return float(err.split("simulated ")[1].split(" s")[0])


def test_play_refuses_a_phosphor_a_tek_storage_tube_does_not_have(capsys, tmp_path):
    f = _box_tek(tmp_path)
    line = _refused(capsys, "play", str(f), "--phosphor", "p7", "--screenshot", str(tmp_path / "a.png"))
    assert "--phosphor P7" in line and "storage target (P1)" in line
    assert not (tmp_path / "a.png").exists()                           # refused before anything ran
    assert main(["play", str(f), "--phosphor", "P1", "--screenshot", str(tmp_path / "b.png")]) == 0


def test_play_refuses_a_speed_a_tek_stream_without_a_line_speed_cannot_have(capsys, tmp_path):
    line = _refused(capsys, "play", str(_box_tek(tmp_path)), "--speed", "4", "--screenshot", str(tmp_path / "a.png"))
    assert "--speed 4" in line and "--baud" in line


def test_play_speed_scales_a_tek_streams_line_in_simulated_time(capsys, tmp_path):
    """A Tek capture's time is its line's: --speed 2 at 1200 baud is a 2400-baud line, the stream
    arrives in half the simulated time; --speed 0 is an unlimited line (all at t = 0)."""
    f, png = _box_tek(tmp_path), tmp_path / "a.png"
    slow = _played_seconds(capsys, f, "--baud", 1200, "--screenshot", png)
    fast = _played_seconds(capsys, f, "--baud", 1200, "--speed", 2, "--screenshot", png)
    line_s = f.stat().st_size * 10 / 1200                               # 10 bits a byte
    assert slow == pytest.approx(line_s, abs=0.02)                      # idle once the last byte is drawn
    assert fast == pytest.approx(line_s / 2, abs=0.02)
    at_once = _played_seconds(capsys, f, "--baud", 1200, "--speed", 0, "--screenshot", png)
    assert at_once == _played_seconds(capsys, f, "--screenshot", png) < line_s / 2   # the drawing's time only


def test_play_size_sets_a_tek_terminals_tube(capsys, tmp_path):
    from emulator.png import read_png

    f = _box_tek(tmp_path)
    for size, shape in (("512", (390, 512)), ("800x600", (600, 800))):
        png = tmp_path / f"{size}.png"
        assert main(["play", str(f), "--size", size, "--screenshot", str(png)]) == 0
        img = read_png(png)
        assert img.shape[:2] == shape
        row = round((3119 - 400) * shape[0] / 3120)                     # the box's bottom edge
        assert img[row - 2:row + 3, shape[1] // 2, 1].max() > img[shape[0] // 2, shape[1] // 2, 1] + 40
    capsys.readouterr()
    assert "16..8192" in _refused(capsys, "play", str(f), "--size", "9000", "--screenshot", str(tmp_path / "x.png"))
