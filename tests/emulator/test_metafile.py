"""GKS metafiles (ISO 7942 4.9): record a session on an MO workstation, replay it anywhere.

The items are the COMMAND payloads the wire carries; a replay gives them to the firmware
interpreter of another machine, whose display file must come out word for word the same.
"""
from __future__ import annotations

import itertools
import math
import pathlib
import struct
import zlib

import numpy as np
import pytest

from emulator import gks
from emulator.gks import metafile as M
from emulator.machine import Machine
from emulator.metafile import play_metafile
from emulator.serial_link import open_channel
from emulator.workstation import WorkstationServer
from firmware import protocol as P

F = P.FunctionId
_names = itertools.count()
ROOT = pathlib.Path(__file__).parents[2]


def _served(device: str):
    name = f"meta-{device}-{next(_names)}"
    machine = Machine(device=device)
    server = WorkstationServer(machine, open_channel(f"emu://{name}"))
    return machine, f"emu://{name}", (lambda: server.step(1_000_000))


def display_file(machine) -> tuple[np.ndarray, list[int]]:
    """Every word of display memory up to the store's next free word, and the segment names."""
    store = machine.display_file
    return np.asarray(machine.memory.words[:store.next_free]).copy(), list(store.names())


def _session(g: gks.GKS, frames: int = 4) -> None:
    """A title frame in segment 1 and a double-buffered animation in segment 10, with attributes."""
    g.set_window(1, -1.0, 1.0, -1.0, 1.0)
    g.select_normalization_transformation(1)
    g.create_segment(1)
    g.polyline([[-0.9, -0.9], [0.9, -0.9], [0.9, 0.9], [-0.9, 0.9], [-0.9, -0.9]])
    g.set_char_height(0.06)
    g.text(-0.8, 0.75, "AFTERGLOW GKSM")
    g.close_segment()
    for k in range(frames):
        a = 0.3 * k + np.arange(5) * np.pi / 2
        g.create_segment(11)
        g.set_visibility(11, gks.INVISIBLE)
        g.set_linetype(1 + k % 4)
        g.polyline(0.5 * np.cos(a), 0.5 * np.sin(a))
        g.polymarker([[0.1 * k, 0.0], [0.0, 0.1 * k]])
        g.close_segment()
        if k:
            g.delete_segment(10)
        g.rename_segment(11, 10)
        g.set_visibility(10, gks.VISIBLE)
        g.set_segment_priority(10, 0.25 + 0.1 * k)
    g.polyline([[-0.5, -0.6], [0.5, -0.6]])           # outside any segment


def _record(tmp_path, device: str = "raster", frames: int = 4):
    """The session on a live ``device`` workstation (1) and an MO (2) at once: (machine, path)."""
    machine, url, idle = _served(device)
    path = tmp_path / "session.gksm"
    g = gks.GKS()
    g.open_gks()
    g.set_linetype(3)                                  # set before the MO opens: it records it too
    g.open_workstation(1, url, idle=idle, timeout_s=5)
    g.open_workstation(2, str(path), gks.MO)
    g.activate_workstation(1)
    g.activate_workstation(2)
    _session(g, frames)
    g.update_workstation(1)
    g.deactivate_workstation(2)
    g.close_workstation(2)
    g.deactivate_workstation(1)
    g.close_workstation(1)
    g.close_gks()
    return machine, path


def test_record_on_the_raster_replay_on_random_scan_gives_a_word_identical_display_file(tmp_path):
    live, path = _record(tmp_path, "raster")
    replay = Machine(device="random-scan")
    result = play_metafile(path, replay)
    assert result.errors == []
    words, names = display_file(live)
    again, names_again = display_file(replay)
    assert names == names_again == [1, 10]
    assert words.size > 200 and np.array_equal(words, again)
    # not trivially equal: a fresh machine's display file differs
    assert not np.array_equal(display_file(Machine(device="random-scan"))[0], words)


@pytest.mark.parametrize("speed", [None, 3.0, math.inf])
def test_any_speed_gives_the_same_display_file_and_recorded_times_map_to_simulated_time(tmp_path, speed):
    live, path = _record(tmp_path, "random-scan", frames=3)
    items = gks.read_metafile(path)
    times = [i.time_ns for i in items]
    assert times == sorted(times) and times[-1] > 0
    replay = Machine(device="dvst")
    result = play_metafile(path, replay, speed=speed)
    assert np.array_equal(display_file(live)[0], display_file(replay)[0])
    assert result.items == len(items)
    if speed is not None and math.isinf(speed):
        assert result.end_ns - result.start_ns < 5 * replay.refresh_period_ns + 10_000_000
    else:
        assert result.end_ns >= result.start_ns + int(times[-1] / (speed or 1.0))


def test_items_are_the_wire_payloads_in_call_order(tmp_path):
    _, path = _record(tmp_path, "random-scan", frames=1)
    items = gks.read_metafile(path)
    assert items[0].payload == P.encode_command(F.OPEN_WORKSTATION, 2, 0, 1)
    assert items[1].payload == P.encode_command(F.SET_LINETYPE, 3)
    kinds = [i.item_type for i in items]
    assert kinds[-2:] == [F.DEACTIVATE_WORKSTATION, F.CLOSE_WORKSTATION]
    assert F.CREATE_SEGMENT in kinds and F.POLYLINE in kinds and F.TEXT in kinds
    assert [i.index for i in items] == list(range(1, len(items) + 1))
    for i in items:                                   # every item decodes with the one wire table
        P.decode_command(i.payload)


def _item_offsets(path) -> list[int]:
    return [i.offset for i in gks.read_metafile(path)]


def test_a_truncated_metafile_names_the_item_and_replays_everything_before_it(tmp_path):
    live, path = _record(tmp_path, "random-scan", frames=3)
    offsets = _item_offsets(path)
    k = len(offsets) - 5                               # cut inside item k+1 (1-based)
    cut = tmp_path / "cut.gksm"
    cut.write_bytes(path.read_bytes()[:offsets[k] + 7])
    # what the items before it build, replayed from a file that holds exactly them
    whole = tmp_path / "first.gksm"
    whole.write_bytes(path.read_bytes()[:offsets[k]])
    expected = Machine(device="random-scan")
    play_metafile(whole, expected)

    replay = Machine(device="random-scan")
    with pytest.raises(gks.MetafileError) as e:
        play_metafile(cut, replay)
    assert e.value.number == 163 and e.value.item == k + 1 and e.value.offset == offsets[k]
    assert f"item {k + 1} at byte {offsets[k]}" in str(e.value) and "truncated" in str(e.value)
    assert e.value.replayed.items == k
    assert np.array_equal(display_file(replay)[0], display_file(expected)[0])
    assert not np.array_equal(display_file(replay)[0], display_file(live)[0])


def test_a_corrupted_item_is_found_by_its_crc_at_that_item(tmp_path):
    _, path = _record(tmp_path, "random-scan", frames=3)
    items = gks.read_metafile(path)
    k = next(n for n, i in enumerate(items) if i.item_type == F.POLYLINE and n > 10)
    data = bytearray(path.read_bytes())
    data[items[k].offset + M.ITEM_HEAD.size + 5] ^= 0x40          # one bit of a coordinate
    bad = tmp_path / "bad.gksm"
    bad.write_bytes(bytes(data))
    replay = Machine(device="random-scan")
    with pytest.raises(gks.MetafileError) as e:
        play_metafile(bad, replay, speed=math.inf)
    assert e.value.item == k + 1 and "CRC-32 does not match" in e.value.detail
    assert e.value.replayed.items == k
    # a length field blown up is found at its item too, without reading past the file
    data = bytearray(path.read_bytes())
    struct.pack_into("<I", data, items[k].offset, 0x7FFFFFFF)
    bad.write_bytes(bytes(data))
    with pytest.raises(gks.MetafileError) as e:
        gks.read_metafile(bad)
    assert e.value.item == k + 1 and "length field" in e.value.detail


def test_a_file_that_is_not_a_metafile_is_refused_at_open(tmp_path):
    junk = tmp_path / "junk.gksm"
    junk.write_bytes(b"%!PS-Adobe-3.0\n" * 3)
    g = gks.GKS()
    g.open_gks()
    with pytest.raises(gks.GKSError) as e:
        g.open_workstation(5, str(junk), gks.MI)
    assert e.value.number == 26 and "not an Afterglow GKS metafile" in e.value.detail
    future = tmp_path / "v9.gksm"
    head = struct.pack("<8sHH", M.MAGIC, 9, 1)
    future.write_bytes(head + struct.pack("<I", zlib.crc32(head)))
    with pytest.raises(gks.GKSError) as e:
        g.open_workstation(5, str(future), gks.MI)
    assert "version 9" in e.value.detail
    with pytest.raises(gks.GKSError) as e:
        g.open_workstation(5, str(tmp_path / "missing.gksm"), gks.MI)
    assert e.value.number == 26


def test_get_read_and_interpret_item_replay_through_the_host_into_another_device(tmp_path):
    live, path = _record(tmp_path, "random-scan")
    machine, url, idle = _served("beam-penetration")
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(7, url, idle=idle, timeout_s=5)   # another identifier: items are re-addressed
    g.open_workstation(3, str(path), gks.MI)
    g.activate_workstation(7)
    with pytest.raises(gks.GKSError) as e:
        g.activate_workstation(3)
    assert e.value.number == 33
    n = 0
    while True:
        try:
            item_type, length = g.get_item(3)
        except gks.GKSError as e:
            assert e.number == 162
            break
        data = g.read_item(3, length)
        assert len(data) == length
        g.interpret_item(item_type, length, data)
        n += 1
    assert n == len(gks.read_metafile(path))
    g.update_workstation(7)
    assert np.array_equal(display_file(live)[0], display_file(machine)[0])
    with pytest.raises(gks.GKSError) as e:
        g.interpret_item(9999, 0, b"")
    assert e.value.number == 164
    with pytest.raises(gks.GKSError) as e:
        g.interpret_item(int(F.POLYLINE), 3, b"\x05\x00\x00")
    assert e.value.number == 165
    with pytest.raises(gks.GKSError) as e:
        g.get_item(7)
    assert e.value.number == 34
    g.close_workstation(3)
    g.deactivate_workstation(7)
    g.close_workstation(7)


def test_read_item_smaller_maximum_is_166_and_the_item_stays(tmp_path):
    _, path = _record(tmp_path, "random-scan", frames=1)
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(3, str(path), gks.MI)
    t, n = g.get_item(3)
    assert t == F.OPEN_WORKSTATION and n == 6
    with pytest.raises(gks.GKSError) as e:
        g.read_item(3, 2)
    assert e.value.number == 166
    assert g.read_item(3, 6) == P.encode_command(F.OPEN_WORKSTATION, 2, 0, 1)[2:]
    assert g.get_item(3)[0] == F.SET_LINETYPE


def test_an_mo_answers_no_inquiry_and_an_unwritable_path_fails_open(tmp_path):
    g = gks.GKS()
    g.open_gks()
    with pytest.raises(gks.GKSError) as e:
        g.open_workstation(2, str(tmp_path / "no" / "such" / "dir.gksm"), gks.MO)
    assert e.value.number == 26
    g.open_workstation(2, str(tmp_path / "s.gksm"), gks.MO)
    with pytest.raises(gks.GKSError) as e:
        g.inquire_segment_names(2)
    assert e.value.number == 31
    g.close_workstation(2)


def test_the_docs_hold_the_generated_format_table():
    doc = (ROOT / "docs" / "gks.md").read_text()
    assert M.metafile_markdown().strip() in doc


def test_a_user_item_is_written_read_back_and_skipped_by_a_replay(tmp_path):
    machine, url, idle = _served("random-scan")
    path = tmp_path / "user.gksm"
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(1, url, idle=idle, timeout_s=5)
    g.open_workstation(2, str(path), gks.MO)
    g.activate_workstation(1)
    g.activate_workstation(2)
    g.polyline([[0.1, 0.1], [0.9, 0.9]])
    g.write_item_to_gksm(2, 0xF001, 3, b"abc")
    for bad, number in (((2, int(F.POLYLINE), 3, b"abc"), 160), ((2, 0xF001, 4, b"abc"), 161),
                        ((1, 0xF001, 3, b"abc"), 32)):
        with pytest.raises(gks.GKSError) as e:
            g.write_item_to_gksm(*bad)
        assert e.value.number == number
    g.polyline([[0.9, 0.1], [0.1, 0.9]])
    g.update_workstation(1)
    g.deactivate_workstation(2)
    g.close_workstation(2)
    items = gks.read_metafile(path)
    assert [i.payload for i in items if i.item_type == 0xF001] == [b"\x01\xf0abc"]
    replay = Machine(device="raster")
    assert play_metafile(path, replay).errors == []
    assert np.array_equal(display_file(machine)[0], display_file(replay)[0])
    g.open_workstation(3, str(path), gks.MI)
    while g.get_item(3)[0] != 0xF001:
        g.read_item(3)
    assert g.get_item(3) == (0xF001, 3) and g.read_item(3) == b"abc"
    with pytest.raises(gks.GKSError) as e:
        g.interpret_item(0xF001, 3, b"abc")
    assert e.value.number == 167


def test_the_firmwares_error_replies_are_reported_with_their_item(tmp_path):
    path = tmp_path / "err.gksm"
    data = M.encode_header(1) + b"".join(M.encode_item(t, p) for t, p in enumerate([
        P.encode_command(F.OPEN_WORKSTATION, 1, 0, 1), P.encode_command(F.ACTIVATE_WORKSTATION, 1),
        P.encode_command(F.DELETE_SEGMENT, 42),                      # 122: no such segment
        P.encode_points_command(F.POLYLINE, np.array([[0.1, 0.1], [0.5, 0.5]]))]))
    path.write_bytes(data)
    result = play_metafile(path, Machine(device="random-scan"))
    assert result.items == 4 and [(i, e.number) for i, e in result.errors] == [(3, 122)]


def test_afterglow_play_replays_a_metafile_on_another_device(tmp_path, capsys):
    """``afterglow play session.gksm --device random-scan``: the same display file, and one error
    line naming the item where a truncated metafile breaks."""
    from emulator.__main__ import main

    recorded, path = _record(tmp_path, "raster")
    shot = tmp_path / "played.png"
    assert main(["play", str(path), "--device", "random-scan", "--speed", "0", "--size", "64",
                 "--screenshot", str(shot)]) == 0
    assert shot.exists() and "items" in capsys.readouterr().err
    cut = tmp_path / "cut.gksm"
    cut.write_bytes(path.read_bytes()[:-7])
    with pytest.raises(SystemExit) as exc:
        main(["play", str(cut), "--device", "dvst", "--speed", "0", "--screenshot", str(tmp_path / "c.png")])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "error:" in err and "item" in err


# ---------------------------------------------------------------- simulated timestamps (version 2)
def _mo_only(path, frames=3):
    """The session recorded on an MO alone (no line, nothing emulated)."""
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(2, str(path), gks.MO)
    g.activate_workstation(2)
    _session(g, frames)
    g.deactivate_workstation(2)
    g.close_workstation(2)
    g.close_gks()


def test_times_are_simulated_line_times_and_the_same_session_gives_the_same_bytes(tmp_path):
    """Item k's time is when its last byte reaches a workstation over the MO's 9600-baud line:
    10 bits a byte, each item a COMMAND frame (payload + framing), back to back."""
    a, b = tmp_path / "a.gksm", tmp_path / "b.gksm"
    _mo_only(a)
    _mo_only(b)
    assert a.read_bytes() == b.read_bytes()                  # no clock of the host in it
    reader = M.MetafileReader(a)
    assert reader.version == 2 and reader.baud == M.METAFILE_BAUD == 9600 and reader.simulated_times
    line = 0
    for item in reader:
        line += len(item.payload) + P.FRAME_OVERHEAD_BYTES
        assert item.time_ns == line * 10 * 10**9 // 9600
    # e.g. the first item, OPEN WORKSTATION (8-byte payload + 14): 22 bytes, 22.9 ms at 9600 baud
    first = gks.read_metafile(a)[0]
    assert first.time_ns == 22_916_666
    assert line > 1000                                       # more than a second of line time


def test_a_replay_at_recorded_speed_runs_the_simulated_clock_to_the_last_items_time(tmp_path):
    path = tmp_path / "s.gksm"
    _mo_only(path, frames=2)
    items = gks.read_metafile(path)
    m = Machine(device="random-scan", width=64, height=64)
    result = play_metafile(path, m)
    last = items[-1].time_ns
    # the last item is given at its recorded time, applied at the next refresh sync
    assert last <= result.end_ns - result.start_ns <= last + m.refresh_period_ns
    half = Machine(device="random-scan", width=64, height=64)
    r2 = play_metafile(path, half, speed=2.0)
    assert last // 2 <= r2.end_ns - r2.start_ns <= last // 2 + half.refresh_period_ns


def test_a_version_1_metafile_is_still_read_and_replayed(tmp_path):
    """Version 1 (a 16-byte header, wall-clock times): the same items, replayed the same way."""
    v2 = tmp_path / "v2.gksm"
    _mo_only(v2, frames=1)
    r = M.MetafileReader(v2)
    head = struct.pack("<8sHH", M.MAGIC, 1, r.ws_id)
    v1 = tmp_path / "v1.gksm"
    v1.write_bytes(head + struct.pack("<I", zlib.crc32(head)) + r.data[M.HEADER.size:])
    old = M.MetafileReader(v1)
    assert old.version == 1 and old.baud is None and not old.simulated_times
    assert [i.payload for i in old] == [i.payload for i in M.MetafileReader(v2)]
    a, b = Machine(device="dvst"), Machine(device="dvst")
    play_metafile(v1, a, speed=math.inf)
    play_metafile(v2, b, speed=math.inf)
    assert np.array_equal(display_file(a)[0], display_file(b)[0])
    bad = tmp_path / "bad.gksm"                              # a version 2 header cut short
    bad.write_bytes(v2.read_bytes()[:14])
    with pytest.raises(gks.GKSError) as e:
        M.MetafileReader(bad)
    assert e.value.number == 26 and "20-byte header of version 2" in e.value.detail


# ---------------------------------------------------------------- in the window
def test_in_the_window_each_item_is_given_when_its_recorded_time_comes(tmp_path):
    """The player is the window's runner: each window frame moves simulated time (here 1/60 s a
    frame, headless) and the items recorded by then, and only those, have reached the firmware."""
    from emulator.metafile import MetafilePlayer
    from emulator.window import Window

    path = tmp_path / "w.gksm"
    _mo_only(path, frames=3)
    times = [i.time_ns for i in gks.read_metafile(path)]
    m = Machine(device="random-scan", width=64, height=64)
    player = MetafilePlayer(path, m)
    win = Window([m], runners=[player.step], headless=True, size=(640, 400))
    try:
        seen = []
        while not player.finished:
            win.frame(1 / 60)
            given = sum(t <= m.time_ns - player.result.start_ns for t in times)
            seen.append(player.result.items)
            assert player.result.items == given
        assert len(set(seen)) > 3                   # the replay was spread over many frames
    finally:
        win.close()
    live = Machine(device="random-scan", width=64, height=64)
    play_metafile(path, live, speed=math.inf)
    assert np.array_equal(display_file(live)[0], display_file(m)[0])


def test_afterglow_play_window_replays_a_metafile_and_closes_after_frames(tmp_path, capsys, monkeypatch):
    from emulator import window as W
    from emulator.__main__ import main

    monkeypatch.setattr(W, "display_available", lambda: True)     # SDL's dummy driver stands in
    recorded, path = _record(tmp_path, "raster")
    shot = tmp_path / "win.png"
    assert main(["play", str(path), "--window", "--frames", "3", "--speed", "0", "--device", "random-scan",
                 "--size", "64", "--screenshot", str(shot)]) == 0
    assert shot.exists() and "items" in capsys.readouterr().err
    cut = tmp_path / "cut.gksm"
    cut.write_bytes(path.read_bytes()[:-7])
    with pytest.raises(SystemExit) as exc:
        main(["play", str(cut), "--window", "--frames", "1", "--speed", "0", "--screenshot", str(tmp_path / "c.png")])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "error:" in err and "item" in err
    monkeypatch.setattr(W, "display_available", lambda: False)
    with pytest.raises(SystemExit) as exc:
        main(["play", str(path), "--window", "--screenshot", str(tmp_path / "d.png")])
    assert exc.value.code == 2 and "--window needs a display" in capsys.readouterr().err


def test_an_mo_beside_a_workstation_follows_its_simulated_clock_at_each_update(tmp_path):
    """An animation: a frame, UPDATE WORKSTATION, and the workstation lives 0.5 s of simulated time
    before the next frame.  The MO asks the workstation's clock at each update, so the frames'
    items are half a second apart in the file, and a replay gives them at those times."""
    path = tmp_path / "anim.gksm"

    def record(p):
        m = Machine(device="random-scan", width=64, height=64)
        url = f"emu://meta-anim-{next(_names)}"
        server = WorkstationServer(m, open_channel(url))
        g = gks.GKS()
        g.open_gks()
        g.open_workstation(1, url, idle=lambda: server.step(1_000_000), timeout_s=5)
        g.open_workstation(2, str(p), gks.MO)
        g.activate_workstation(1)
        g.activate_workstation(2)
        for k in range(3):
            g.create_segment(k + 1)
            g.polyline([0.1, 0.9], [0.1 + 0.2 * k, 0.5])
            g.close_segment()
            g.update_workstation(1)
            server.step(500_000_000)               # the workstation lives half a second
        t = g.inquire_simulated_time(1)                # INQUIRE SIMULATED TIME: the workstation's clock
        assert 1_500_000_000 <= t <= m.time_ns
        for ws in (2, 1):
            g.deactivate_workstation(ws)
            g.close_workstation(ws)
        g.close_gks()
        return m

    live = record(path)
    items = gks.read_metafile(path)
    creates = [i.time_ns for i in items if i.item_type == F.CREATE_SEGMENT]
    assert len(creates) == 3
    # frame k starts after the workstation has lived k half-seconds (its clock, not the line's);
    # the line's time of a frame's items is small beside the pause
    assert all(t >= k * 500_000_000 for k, t in enumerate(creates)), creates
    gaps = np.diff(creates)
    assert (gaps > 400_000_000).all() and (gaps < 700_000_000).all(), gaps
    again = tmp_path / "again.gksm"
    record(again)
    assert again.read_bytes() == path.read_bytes()          # a deterministic workstation: the same file
    replay = Machine(device="dvst")
    result = play_metafile(path, replay)
    assert result.end_ns - result.start_ns >= creates[-1]
    assert np.array_equal(display_file(live)[0], display_file(replay)[0])
