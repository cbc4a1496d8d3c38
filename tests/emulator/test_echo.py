"""Prompt and echo (ISO 7942 4.8.2) on a served workstation, and the window's keyboard as its STRING device.

While a LOCATOR is active with its echo on, the workstation echoes its measure: echo type 2 a
crosshair across the face, 3 a tracking cross, 4 a rubber band line from the initial position.  The
window draws the echo over the tube; it is never stored in the display file.  While the STRING
device is active, typed keys go to it (Return is its trigger, Backspace takes a character back)
and its text shows in the status line.
"""
from __future__ import annotations

import numpy as np
import pygame
import pytest

from emulator import echo, gks
from emulator import window as W
from emulator.machine import Machine
from emulator.serial_link import open_channel
from emulator.workstation import WorkstationServer
from firmware import protocol as P
from firmware.interpreter import Interpreter

_n = iter(range(10**6))


@pytest.fixture
def served(tmp_path):
    m = Machine(width=256, height=256)
    name = f"emu://echo-{next(_n)}"
    server = WorkstationServer(m, open_channel(name))
    g = gks.GKS()
    g.open_gks()
    g.open_workstation(1, name, idle=lambda: server.step(1_000_000), timeout_s=5)
    g.activate_workstation(1)
    win = W.Window([m], headless=True, size=(640, 400), screenshot_dir=tmp_path, record_dir=tmp_path,
                   runners=[server.step], input_sinks=[server.consumer.interpreter.inject_at_units])
    yield g, m, win
    win.close()
    g.emergency_close_gks()


def mouse_to(win, fx: float, fy: float) -> tuple[int, int]:
    tube = dict(win._tiles)[0]
    pos = (tube.x + int(tube.w * fx), tube.y + int(tube.h * fy))
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0)))
    win.frame(1 / 60)
    return pos


def test_a_pending_request_locator_echoes_a_crosshair_that_the_trigger_takes_away():
    """The firmware alone: REQUEST LOCATOR waits; meanwhile echo_overlay is the crosshair through the
    measure, across the whole face; the trigger answers the request and the echo goes."""
    m = Machine(width=64, height=64)
    it = Interpreter(m)
    cmd = P.encode_command
    it.execute_batch([cmd(2, 1, 0, 1), cmd(4, 1), cmd(69, 1, 1, 0, 0.5, 0.5, 2)])
    assert it.echo_overlay()["lines"] == []                       # not active yet
    it.submit(cmd(81, 1, 1))
    assert it.apply() == []                                        # the request waits
    it.inject(1, 1, None, False, x=0.25, y=0.75)
    lines = it.echo_overlay()["lines"]
    x, y = it.ndc_to_units([[0.25, 0.75]])[0]
    assert lines == [((0.0, y), (1023.0, y)), ((x, 0.0), (x, 1023.0))]
    it.inject(1, 1, None, True, x=0.25, y=0.75)
    reply = P.decode_reply(it.apply()[0])
    assert reply.values[0] == gks.OK and it.echo_overlay()["lines"] == []


def test_the_window_draws_the_crosshair_over_the_tube_and_not_into_the_display_file(served):
    g, m, win = served
    g.create_segment(1)
    g.polyline([[0.1, 0.1], [0.9, 0.1]])
    g.close_segment()
    g.initialise_locator(1, 1, (0.5, 0.5), echo_type=2)
    g.update_workstation(1)
    memory = m.memory.snapshot()
    g.set_locator_mode(1, 1, gks.SAMPLE, gks.ECHO)                 # active: the echo shows
    win.frame(0.0)
    px, py = mouse_to(win, 0.25, 0.25)
    tube = dict(win._tiles)[0]
    surface = pygame.surfarray.pixels3d(win.surface)
    far_x = tube.x + int(tube.w * 0.8)                            # on the horizontal line, far from the mouse
    assert tuple(surface[far_x, py]) == W.ECHO_COLOUR
    assert tuple(surface[px, tube.y + int(tube.h * 0.9)]) == W.ECHO_COLOUR   # and the vertical one
    del surface
    assert not (m.screen == np.array(W.ECHO_COLOUR, dtype=np.uint8)).all(axis=2).any()   # the tube has none
    assert m.memory.snapshot() == memory                           # nothing stored
    g.set_locator_mode(1, 1, gks.SAMPLE, gks.NOECHO)
    win.frame(1 / 60)
    assert win.view.echo()["lines"] == []


def test_rubber_band_and_tracking_cross(served):
    g, m, win = served
    it = win.view.input_sink.__self__
    g.initialise_locator(1, 1, (0.5, 0.5), echo_type=4)
    g.set_locator_mode(1, 1, gks.EVENT, gks.ECHO)
    win.frame(0.0)
    mouse_to(win, 0.75, 0.5)
    (a, b), = win.view.echo()["lines"]
    assert a == pytest.approx(tuple(it.ndc_to_units([[0.5, 0.5]])[0]))
    assert b[0] == pytest.approx(0.75 * 1023, abs=6) and b[1] == pytest.approx(0.5 * 1023, abs=6)
    g.set_locator_mode(1, 1, gks.REQUEST)
    g.initialise_locator(1, 1, (0.5, 0.5), echo_type=3)
    g.set_locator_mode(1, 1, gks.SAMPLE)
    win.frame(1 / 60)
    h, v = win.view.echo()["lines"]
    assert h[1][0] - h[0][0] == 48 and v[1][1] - v[0][1] == 48
    g.set_locator_mode(1, 1, gks.REQUEST)
    with pytest.raises(gks.GKSError) as e:
        g.initialise_locator(1, 1, (0.5, 0.5), echo_type=5)
    assert e.value.number == 144
    assert g.inquire_default_locator_device_data(1)[1] == [1, 2, 3, 4]
    assert g.inquire_locator_device_state(1).echo_type == 3


def test_typed_keys_go_to_an_active_string_device_and_echo_in_the_status_line(served):
    g, m, win = served
    g.set_string_mode(1, 1, gks.EVENT)
    win.frame(0.0)
    phosphor = m.phosphor_name
    for k, uni in ((pygame.K_p, "p"), (pygame.K_i, "i"), (pygame.K_BACKSPACE, ""), (pygame.K_k, "k"),
                   (pygame.K_SPACE, " "), (pygame.K_1, "1")):
        win.handle_event(pygame.event.Event(pygame.KEYDOWN, key=k, mod=0, unicode=uni))
    win.frame(1 / 60)
    assert m.phosphor_name == phosphor and not win.view.paused     # no window command ran
    assert echo.status_text(win.view) == "STRING: pk 1_"
    win.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_RETURN, mod=0, unicode="\r"))
    win.frame(1 / 60)
    assert g.await_event(1.0)[:2] == (1, gks.input.STRING)
    assert g.get_string() == "pk 1"
    g.set_string_mode(1, 1, gks.REQUEST)
    win.frame(1 / 60)
    assert echo.status_text(win.view) is None
    win.handle_event(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE, mod=0, unicode=" "))
    assert win.view.paused                                         # keys are the window's again
