"""Level 2b inquiries and bundles (ISO 7942 5.11, 4.4.4), asked of the host library and, for what is
the device's, of the workstation firmware over the line.

The GKS description table and state list are the host's (level of GKS, workstation types, current
attributes, the segments and where they are); the workstation description table (linetypes,
colours, predefined bundles, echo types, dynamic modification) is the firmware's, read from the
code that draws, so the answers follow the hardware.
"""
from __future__ import annotations

import numpy as np
import pytest

from emulator import gks
from emulator.gks import description as D
from firmware import isa
from firmware import protocol as P
from firmware.displaycode import LINETYPES, MARKER_TYPES
from tests.served import served_workstation


@pytest.fixture
def ws():
    g, machine, server = served_workstation(prefix="inq")
    yield g, machine
    g.emergency_close_gks()


def registers(machine, name: int, mnemonic: str) -> list[int]:
    """The operands of every ``mnemonic`` instruction in segment ``name``'s display code."""
    words = machine.display_file.segment_words(name)
    out, i = [], 0
    while i < words.size:
        ins = isa.decode_at(words, i)
        if ins.op.mnemonic == mnemonic:
            out.append(int(ins.imm))
        i += ins.length
    return out


def test_the_gks_description_table_is_answered_on_the_host():
    g = gks.GKS()
    with pytest.raises(gks.GKSError) as e:
        g.inquire_level_of_gks()
    assert e.value.number == 8
    g.open_gks()
    assert g.inquire_level_of_gks() == D.L2B and D.LEVELS[D.L2B] == "2b"
    types = g.inquire_list_of_available_workstation_types()
    assert {1, gks.WISS, gks.MO, gks.MI} | set(gks.WS_TYPES.values()) == set(types)
    assert g.inquire_workstation_maximum_numbers() == (16, 16, 16)
    assert g.inquire_maximum_normalization_transformation_number() == 15
    assert g.inquire_workstation_category(gks.WISS) == D.CATEGORY_WISS
    assert g.inquire_workstation_category(gks.MO) == D.CATEGORY_MO
    with pytest.raises(gks.GKSError) as e:
        g.inquire_polyline_facilities(9999)            # no such type
    assert e.value.number == 23
    with pytest.raises(gks.GKSError) as e:
        g.inquire_polyline_facilities(gks.MI)          # no output device
    assert e.value.number == 39
    with pytest.raises(gks.GKSError) as e:
        g.inquire_default_locator_device_data(gks.WISS)
    assert e.value.number == 38
    with pytest.raises(gks.GKSError) as e:
        g.inquire_polyline_facilities(gks.WS_TYPES["raster"])   # a type with none open to ask
    assert e.value.number == 22 and "open one" in e.value.detail


def test_current_attribute_values_follow_the_calls(ws):
    g, _ = ws
    g.set_window(1, 0, 100, 0, 100)
    g.select_normalization_transformation(1)
    g.set_char_height(5)
    g.set_char_up_vector(-1, 0)
    g.set_polyline_index(3)
    g.set_text_path(2)
    g.set_pattern_size(2, 3)
    g.set_linetype(2)
    g.set_text_font_and_precision(1, 2)
    g.set_aspect_source_flags([gks.description.BUNDLED] * 3 + [1] * 10)
    g.set_pick_id(42)
    a = g.inquire_current_primitive_attribute_values()
    assert a.polyline_index == 3 and a.char_height == 5 and a.char_up_vector == (-1, 0) and a.text_path == 2
    assert a.char_base_vector == pytest.approx((0, 5)) and a.pattern_width_vector == (2, 0)
    b = g.inquire_current_individual_attribute_values()
    assert b.linetype == 2 and b.text_font_and_precision == (1, 2) and b.aspect_source_flags[:4] == (0, 0, 0, 1)
    assert g.inquire_current_pick_identifier_value() == 42
    with pytest.raises(gks.GKSError) as e:
        g.set_aspect_source_flags([1] * 12)
    assert e.value.number == 2000
    with pytest.raises(gks.GKSError) as e:
        g.set_text_path(4)
    assert e.value.number == 2000


def test_segments_on_workstations_and_the_normalisation_list(ws):
    g, _ = ws
    g.create_segment(4)
    g.close_segment()
    assert g.inquire_set_of_segment_names_on_workstation(1) == [4]
    assert g.inquire_set_of_associated_workstations(4) == [1]
    with pytest.raises(gks.GKSError) as e:
        g.inquire_set_of_associated_workstations(5)
    assert e.value.number == 122
    g.set_viewport_input_priority(3, 0, 0)           # 3 above 0
    assert g.inquire_list_of_normalization_transformation_numbers()[:2] == [3, 0]
    assert g.inquire_more_simultaneous_events() == D.NOMORE
    assert g.inquire_generalized_drawing_primitive(1, 1) == (D.POLYLINE_ATTRIBUTES,)
    with pytest.raises(gks.GKSError) as e:
        g.inquire_generalized_drawing_primitive(1, 12345)
    assert e.value.number == 41


def test_the_workstation_description_table_comes_from_the_firmware(ws):
    g, _ = ws
    t = gks.WS_TYPES["random-scan"]
    assert g.inquire_workstation_category(t) == D.OUTIN
    assert g.inquire_workstation_classification(t) == D.VECTOR
    linetypes, widths, *_, predefined = g.inquire_polyline_facilities(t)
    assert linetypes == sorted(LINETYPES) and widths == 1 and predefined == 5
    assert g.inquire_polymarker_facilities(1)[0] == sorted(MARKER_TYPES)
    assert (1, 0) in g.inquire_text_facilities(t)[0]
    assert g.inquire_colour_facilities(t) == (8, 0, 2)          # monochrome: 8 intensities, black and white
    assert g.inquire_predefined_polyline_representation(t, 2) == (2, 1.0, 1)
    with pytest.raises(gks.GKSError) as e:
        g.inquire_predefined_polyline_representation(t, 6)
    assert e.value.number == 62
    with pytest.raises(gks.GKSError) as e:
        g.inquire_polyline_facilities(gks.WS_TYPES["raster"])  # not this workstation's type
    assert e.value.number == 22
    assert g.inquire_maximum_length_of_workstation_state_tables(t)[:5] == (20,) * 5
    assert g.inquire_number_of_segment_priorities_supported(t) == 0
    assert g.inquire_dynamic_modification_of_segment_attributes(t) == (D.IMM,) * 7
    assert g.inquire_dynamic_modification_of_workstation_attributes(t) == (D.IRG,) * 7
    assert g.inquire_default_deferral_state_values(t) == (gks.BNIL, 0)
    assert g.inquire_default_string_device_data(t)[0] == 255
    assert g.inquire_default_pick_device_data(t)[0] == [1]


def test_a_storage_tube_and_a_raster_describe_themselves():
    for device, classification, dynamic in (("dvst", D.VECTOR, D.IRG), ("raster", D.RASTER, D.IMM)):
        g, machine, _ = served_workstation(device, prefix="inq-" + device)
        try:
            t = gks.WS_TYPES[device]
            assert g.inquire_workstation_classification(t) == classification
            assert g.inquire_dynamic_modification_of_segment_attributes(t)[6] == dynamic   # deletion
            colours, available, _ = g.inquire_colour_facilities(t)
            if device == "raster":
                assert available == 1 and colours == machine.framebuffer.colour_entries
            with pytest.raises(gks.GKSError) as e:
                g.inquire_default_pick_device_data(t)     # no light pen
            assert e.value.number == 140
        finally:
            g.emergency_close_gks()


def test_the_workstation_state_list_over_the_line(ws):
    g, _ = ws
    g.set_workstation_window(1, 0.0, 0.5, 0.0, 0.5)
    state, req_w, cur_w, req_v, cur_v = g.inquire_workstation_transformation(1)
    assert state == D.NOTPENDING and req_w == cur_w == (0.0, 0.5, 0.0, 0.5) and cur_v == (0.0, 1023.0, 0.0, 1023.0)
    assert g.inquire_workstation_deferral_and_update_states(1) == (gks.BNIL, 0, D.EMPTY, D.NO)
    g.polyline([[0.1, 0.1], [0.2, 0.2]])
    assert g.inquire_workstation_deferral_and_update_states(1)[2] == D.NOTEMPTY
    g.initialise_locator(1, 1, (0.25, 0.75))
    g.set_valuator_mode(1, 1, gks.SAMPLE, gks.NOECHO)
    s = g.inquire_locator_device_state(1)
    assert s.mode == gks.REQUEST and s.initial[1] == pytest.approx((0.25, 0.75)) and s.echo_type == 1
    v = g.inquire_valuator_device_state(1)
    assert v.mode == gks.SAMPLE and v.echo == gks.NOECHO and (v.low, v.high) == (0.0, 1.0)
    with pytest.raises(gks.GKSError) as e:
        g.inquire_choice_device_state(1, 2)
    assert e.value.number == 140


def test_a_representation_is_set_inquired_and_listed(ws):
    g, _ = ws
    assert g.inquire_list_of_polyline_indices(1) == [1, 2, 3, 4, 5]
    g.set_polyline_representation(1, 9, 7, 2.0, 3)
    assert 9 in g.inquire_list_of_polyline_indices(1)
    assert g.inquire_polyline_representation(1, 9) == (7, 2.0, 3)
    assert g.inquire_polyline_representation(1, 9, D.REALIZED) == (1, 1.0, 3)   # linetype 7 draws as 1
    with pytest.raises(gks.GKSError) as e:
        g.inquire_polyline_representation(1, 10)
    assert e.value.number == 61
    g.set_fill_area_representation(1, 2, gks.HATCH, 4, 1)
    assert g.inquire_fill_area_representation(1, 2) == (gks.HATCH, 4, 1)
    g.set_pattern_representation(1, 3, [[1, 2, 3], [0, 1, 0]])
    assert g.inquire_pattern_representation(1, 3).tolist() == [[1, 2, 3], [0, 1, 0]]
    with pytest.raises(gks.GKSError) as e:
        g.set_polyline_representation(1, 0, 1, 1.0, 1)
    assert e.value.number == 60


def test_a_bundled_polyline_takes_its_colour_and_linetype_from_the_bundle(ws):
    """ASF BUNDLED: the display code's SET_COLOUR and SET_LINESTYLE come from the bundle its index
    selects; after SET POLYLINE REPRESENTATION the workstation owes a new frame, and UPDATE
    WORKSTATION regenerates the segment with the new bundle."""
    g, machine = ws
    g.set_polyline_colour_index(1)
    g.set_linetype(1)
    g.set_polyline_representation(1, 2, 3, 1.0, 5)     # DOTTED, colour 5
    g.set_aspect_source_flags([D.BUNDLED, 1, D.BUNDLED] + [1] * 10)
    g.set_polyline_index(2)
    g.create_segment(1)
    g.polyline([[0.1, 0.1], [0.9, 0.1]])
    g.close_segment()
    g.update_workstation(1)
    assert registers(machine, 1, "SET_COLOUR")[-1] == 5
    assert registers(machine, 1, "SET_LINESTYLE")[-1] == isa.LINESTYLES.index(LINETYPES[3])
    g.set_segment_transformation(1, ((1.0, 0.0, 0.05), (0.0, 1.0, 0.05)))   # moved by the display processor
    g.set_polyline_representation(1, 2, 2, 1.0, 6)     # DASHED, colour 6
    assert g.inquire_workstation_deferral_and_update_states(1)[3] == D.YES
    g.update_workstation(1)
    assert g.inquire_segment_attributes(1).transformation[0] == pytest.approx((1.0, 0.0, 0.05))
    assert np.asarray(machine.display_file.segment(1).transform)[0, 2] != 0     # it kept its matrix
    assert registers(machine, 1, "SET_COLOUR")[-1] == 6
    assert registers(machine, 1, "SET_LINESTYLE")[-1] == isa.LINESTYLES.index(LINETYPES[2])
    assert g.inquire_workstation_deferral_and_update_states(1)[3] == D.NO
    assert g.inquire_set_of_segment_names_on_workstation(1) == [1]
    g.set_aspect_source_flags([1] * 13)               # INDIVIDUAL again: the individual colour
    g.create_segment(2)
    g.polyline([[0.1, 0.2], [0.9, 0.2]])
    g.close_segment()
    g.update_workstation(1)
    assert registers(machine, 2, "SET_COLOUR")[-1] == 1


def test_an_undefined_index_draws_with_bundle_1(ws):
    g, machine = ws
    g.set_polyline_representation(1, 1, 1, 1.0, 4)
    g.set_aspect_source_flags([1, 1, D.BUNDLED] + [1] * 10)
    g.set_polyline_index(17)                          # no entry 17: ISO 7942 4.4.4 uses entry 1
    g.create_segment(3)
    g.polyline([[0.1, 0.1], [0.9, 0.1]])
    g.close_segment()
    g.update_workstation(1)
    assert registers(machine, 3, "SET_COLOUR")[-1] == 4


def test_a_colour_representation_loads_the_frame_buffers_look_up_table_at_once():
    """On a raster board SET COLOUR REPRESENTATION loads the frame buffer's colour table (dynamic
    modification IMM); the picture keeps it after CLOSE WORKSTATION, and the next OPEN WORKSTATION
    starts from the board's predefined colours again."""
    g, machine, server = served_workstation("raster", prefix="inq-lut")
    try:
        t = gks.WS_TYPES["raster"]
        fb = machine.framebuffer
        before = fb.colour_representation(2)
        assert g.inquire_predefined_colour_representation(t, 2) == pytest.approx(before)
        assert g.inquire_dynamic_modification_of_workstation_attributes(t)[5] == D.IMM
        g.set_colour_representation(1, 2, 0.5, 0.25, 1.0)
        g.update_workstation(1)
        assert fb.colour_representation(2) == pytest.approx((0.5, 0.25, 1.0), abs=1 / 255)
        assert g.inquire_colour_representation(1, 2) == pytest.approx((0.5, 0.25, 1.0), abs=1e-6)
        g.deactivate_workstation(1)
        g.close_workstation(1)
        assert fb.colour_representation(2) == pytest.approx((0.5, 0.25, 1.0), abs=1 / 255)  # the picture stays
        server.consumer.interpreter.execute(P.encode_command(P.FunctionId.OPEN_WORKSTATION, 1, 0, 1))
        assert fb.colour_representation(2) == pytest.approx(before)
    finally:
        g.emergency_close_gks()
    vector = served_workstation(prefix="inq-vec")[0]
    try:
        assert vector.inquire_dynamic_modification_of_workstation_attributes(1)[5] == D.IRG
    finally:
        vector.emergency_close_gks()


def test_the_pixel_array_of_a_raster_is_read_back_band_by_band():
    """INQUIRE PIXEL ARRAY DIMENSIONS and INQUIRE PIXEL ARRAY read the frame buffer (the same picture as
    INQUIRE PIXEL): a solid square in colour 3 is 3 inside and 0 around; pixels off the buffer are -1
    (invalid values PRESENT); a block of more than one reply's cells comes back whole."""
    g, machine, server = served_workstation("raster", prefix="inq-pix")
    try:
        g.set_fill_area_interior_style(gks.SOLID)
        g.set_fill_area_colour_index(3)
        g.fill_area([[0.25, 0.25], [0.75, 0.25], [0.75, 0.75], [0.25, 0.75]])
        g.update_workstation(1)
        server.step(3 * machine.refresh_period_ns)
        columns, rows = g.inquire_pixel_array_dimensions(1, (0.0, 1.0), (1.0, 0.0))
        fb = machine.framebuffer
        assert columns == rows and 0 < columns <= min(fb.width, fb.height)
        invalid, a = g.inquire_pixel_array(1, (0.0, 1.0), columns, rows)      # the whole face, top left first
        assert invalid == 0 and a.shape == (rows, columns)
        assert a[rows // 2, columns // 2] == 3 and a[2, 2] == 0 and a[rows // 2, 2] == 0
        assert a[rows // 2, columns // 2] == g.inquire_pixel(1, 0.5, 0.5)
        assert np.count_nonzero(a == 3) == pytest.approx(columns * rows / 4, rel=0.1)
        invalid, edge = g.inquire_pixel_array(1, (1.0, 0.5), fb.width, 2)   # runs off the buffer's right edge
        assert invalid == 1 and (edge[:, -1] == -1).all() and (edge[:, 0] >= 0).all()
        with pytest.raises(gks.GKSError) as e:
            g.inquire_pixel_array(1, (0.5, 0.5), 0, 3)
        assert e.value.number == 91
    finally:
        g.emergency_close_gks()
    vector = served_workstation(prefix="inq-pix-vec")[0]
    try:
        with pytest.raises(gks.GKSError) as e:
            vector.inquire_pixel_array(1, (0.5, 0.5), 2, 2)
        assert e.value.number == 40
    finally:
        vector.emergency_close_gks()
