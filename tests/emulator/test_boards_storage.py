"""The storage-tube board as the rest of the emulator sees it: when its picture is settled.

A change that takes something away (here DELETE SEGMENT) erases the whole face (0.5 s, the flash)
and redraws what is left; until the redraw has ended the board is not ``settled``, and
``settle(limit)`` runs it to that point, or to the limit if that comes first.
"""
from emulator.machine import Machine
from firmware.displaycode import DisplayCode

MS = 1_000_000


def _tube_with_two_segments():
    m = Machine(device="dvst", width=256, height=256)
    with m.at_sync() as store:
        for name, y in ((1, 300), (2, 700)):
            store.create_segment(name)
            store.append(DisplayCode().polyline([[100, y], [900, y]]).words())
            store.close_segment()
    assert m.settle(m.time_ns + 1000 * MS)
    return m


def test_a_storage_tube_is_unsettled_from_a_delete_until_its_redraw_has_ended():
    m = _tube_with_two_segments()
    with m.at_sync() as store:
        store.delete_segment(1)
    t0 = m.time_ns
    assert not m.settled
    assert not m.settle(t0 + 200 * MS)                  # mid-erase at the limit
    assert m.time_ns == t0 + 200 * MS and m.crt.is_erasing()
    assert m.settle(t0 + 5000 * MS)
    fw = m.board.firmware
    assert fw.erases == 1 and fw.redraws == 1
    assert 500 * MS <= m.time_ns - t0 < 600 * MS        # the erase, then the redraw of one vector
    rows = m.crt.stored_mask().any(axis=1).nonzero()[0]
    assert len(rows) and rows.max() < 128               # only segment 2 is back (y 700: the upper half)
    assert m.settle(m.time_ns + 1000 * MS) and m.settled   # settled stays settled, time unmoved


def test_a_refreshed_board_is_always_settled():
    m = Machine(device="random-scan", width=128, height=128)
    with m.at_sync() as store:
        store.create_segment(1)
        store.append(DisplayCode().polyline([[0, 0], [1023, 1023]]).words())
        store.close_segment()
    t0 = m.time_ns
    assert m.settled and m.settle(t0 + 1000 * MS) and m.time_ns == t0
