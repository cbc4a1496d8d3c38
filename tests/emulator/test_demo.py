"""The demo on every device, as a picture: one golden image per registered device.

Each device of ``emulator.registry`` runs the built-in demo headless, small
(128 x 128 vector tubes; a 160 x 120 raster at 60 Hz, which the shadow mask
renders at 320 x 240), for 60 refresh periods: one second of simulated time, so
the storage tube's 0.5 s erase flash (segment 3 is deleted at frame 20) is over
and the picture redrawn.  The demo is paced to the board (``emulator.demo``): the
laser-scan display takes 104 refresh periods to draw the first picture, so in its
60 frames segment 3 is never deleted, and its golden picture still shows it.  The spinner stays still here, so that every device's golden
picture is the same scene (the tests at the end run the demo as a user does, spinner
and all, paced to the board).  The screen must equal ``tests/golden/demo_<device>.png``
within the tolerance of ``tests.golden.assert_matches_golden``.  A newly
registered device has no golden image yet: its test fails and says how to make
one.  The images change only when asked::

    python -m pytest tests/emulator/test_demo.py --regen-golden
"""
import numpy as np
import pytest

from devices.raster_scan import RasterTiming
from emulator import registry
from emulator.demo import FIGURE, SCENES, run_demo, setup, step
from emulator.machine import Machine
from tests.golden import GOLDEN_DIR, assert_matches_golden

FRAMES = 60
SPIN_EVERY = FRAMES + 1                  # the spinner is never rebuilt
SETTLE_FRAMES = 150                      # then 2.5 s unchanged: a storage display finishes erasing and redrawing


def small_machine(device: str) -> Machine:
    """The device as its board previews it: a small tube, or a small raster."""
    return Machine(device=device, **registry.entry(device).board_class().preview_options())


def run_demo_and_settle(device: str) -> Machine:
    m = run_demo(small_machine(device), frames=FRAMES, spin_every=SPIN_EVERY)
    m.run_frames(SETTLE_FRAMES)
    return m


def golden_name(device: str) -> str:
    return "demo_" + device.replace("-", "_")


@pytest.mark.parametrize("device", registry.names())
def test_the_demo_on_each_device_matches_its_golden_image(request, device):
    m = run_demo_and_settle(device)
    assert m.time_ns == pytest.approx((FRAMES + SETTLE_FRAMES) * 1e9 / 60, rel=0.02)
    assert_matches_golden(request, golden_name(device), m.screen)


@pytest.mark.parametrize("device", registry.names())
def test_a_missing_segment_does_not_pass_for_the_golden_image(request, device):
    """The tolerance is tight enough to see one segment go: the demo without its cube fails."""
    if request.config.getoption("--regen-golden"):
        pytest.skip("comparing, not regenerating")
    if not (GOLDEN_DIR / f"{golden_name(device)}.png").exists():
        pytest.skip("no golden image yet (the test above says how to make one)")
    m = small_machine(device)
    setup(m)
    with m.at_sync() as store:
        store.delete_segment(FIGURE)
    for frame in range(1, FRAMES + 1):               # run_demo's schedule, without the cube
        m.run_frames(1)
        step(m, frame, FRAMES, SPIN_EVERY)
    m.run_frames(SETTLE_FRAMES)
    with pytest.raises(AssertionError):
        assert_matches_golden(request, golden_name(device), m.screen)


def test_the_golden_images_are_small_and_every_one_has_a_device():
    """A few kilobytes each, and none left behind by a device that is gone."""
    names = {golden_name(d) for d in registry.names()} | {"demo_random_scan_256"}
    for path in GOLDEN_DIR.glob("*.png"):
        assert path.stem in names, f"{path.name} belongs to no registered device"
        assert path.stat().st_size < 8_000, f"{path.name} is {path.stat().st_size} bytes"


# ---------------------------------------------------------------- the demo paced to the board



def _changes_per_frame(m: Machine, frames: int) -> tuple[list[int], int]:
    """Run the demo's paced steps; the frames at which the display file changed, and how many of
    the frames showed a settled picture."""
    setup_, step_ = SCENES["segments"]
    setup_(m)
    changed, settled = [], 0
    events = []
    m.display_file.listeners.append(lambda event, **d: events.append(event))
    for frame in range(1, frames + 1):
        m.run_frames(1)
        before = len(events)
        step_(m, frame, frames)
        if len(events) > before:
            changed.append(frame)
        settled += m.board.settled
    return changed, settled


def test_on_a_refreshed_tube_the_paced_demo_changes_on_its_own_schedule():
    """A refreshed board shows a change at its next refresh, so the pacing never holds the demo
    back: the spinner is rebuilt every 4th refresh and segment 3 goes at frame 40 of 120."""
    changed, settled = _changes_per_frame(small_machine("random-scan"), 120)
    assert changed == list(range(4, 121, 4))
    assert settled == 120


def test_on_a_storage_tube_the_paced_demo_lets_each_picture_stand():
    """A storage tube erases its face (0.5 s) and redraws for every spinner step.  Paced, the demo
    sends the next step only when the picture has been shown and has stood as long as that took:
    about one change a second, the picture standing for a large share of the run -- not the
    flash from the first change to the last, which the unpaced 4-frame spin gives."""
    m = small_machine("dvst")
    changed, settled = _changes_per_frame(m, 240)
    assert 2 <= len(changed) <= 6, changed
    assert all(b - a >= 40 for a, b in zip(changed, changed[1:])), changed
    assert settled >= 70, settled                      # of 240 frames
    raw = small_machine("dvst")
    setup(raw)
    raw_settled = 0
    for frame in range(1, 241):
        raw.run_frames(1)
        step(raw, frame, 240)
        raw_settled += raw.board.settled
    assert raw_settled < 10                            # unpaced: erasing all the time


@pytest.mark.parametrize("device", ["dvst", "laser-scan", "plasma"])
def test_the_demo_command_shows_the_picture_on_a_board_without_refresh(device, tmp_path):
    """``demo --headless`` on a board that keeps its picture without refresh writes the picture
    once the board has shown the last change (settled), not a frame of an erase: the title, the
    cube and the star are on the screen, the face is not one colour."""
    m = run_demo(small_machine(device), frames=120)
    assert m.settle(m.time_ns + 5_000_000_000)
    img = m.screen
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 1
    lit = (img.astype(int).sum(axis=2) > img.astype(int).sum(axis=2).min() + 30)
    assert lit.mean() > 0.005


def test_a_run_that_counts_its_frames_from_1_again_is_paced_afresh():
    """The pace belongs to a run: the scene's steps run again on the same storage tube (its
    frames counted from 1 again, the board settled) change the display file as the first run's
    did, not held back by the first run's last change."""
    m = small_machine("dvst")
    first, _ = _changes_per_frame(m, 120)
    m.settle(m.time_ns + 5_000_000_000)
    step_ = SCENES["segments"][1]
    events = []
    m.display_file.listeners.append(lambda event, **d: events.append(event))
    again = []
    for frame in range(1, 121):
        m.run_frames(1)
        before = len(events)
        step_(m, frame, 120)
        if len(events) > before:
            again.append(frame)
    assert first and again and again[0] == 4 and len(again) >= 2
