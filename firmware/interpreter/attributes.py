"""The attribute functions: the workstation's copy of the GKS attributes.

The GKS checks of these functions (ISO 7942 numbers) are the function table's
rules (``firmware.protocol.functions``), evaluated before a handler runs; a
handler here checks only what is this workstation's own (its value ranges).
"""
from __future__ import annotations

from firmware import isa
from firmware.gks_errors import GKSError
from firmware.interpreter.common import FIRMWARE_FAULT, MAX_UNIT

class Attributes:
    """The interpreter's attribute handlers (a mixin).  The ISO 7942 checks (63 linetype 0,
    92/93 colour index, 96 colour range, ...) ran before these, from the function table."""

    def _bundle(self, kind: str, index: int) -> None:
        self.bundle_indices[kind] = index

    def _set_linetype(self, linetype: int) -> None:
        self.linetype = linetype

    def _set_linewidth(self, scale: float) -> None:
        self.linewidth_scale = scale                    # one beam width: kept, not drawn

    def _set_marker_type(self, marker_type: int) -> None:
        self.marker_type = marker_type

    def _set_marker_size(self, scale: float) -> None:
        self.marker_size_scale = scale

    def _set_font(self, font: int, precision: int) -> None:
        if precision > 2:
            raise GKSError(FIRMWARE_FAULT, "SET TEXT FONT AND PRECISION", f"precision {precision}")
        self.text_font, self.text_precision = font, precision

    def _set_expansion(self, factor: float) -> None:
        self.char_expansion = factor

    def _set_spacing(self, spacing: float) -> None:
        self.char_spacing = spacing

    def _set_char_height(self, height: float) -> None:
        self.char_height = height

    def _set_up_vector(self, x: float, y: float) -> None:
        self.char_up = (x, y)

    def _set_text_path(self, path: int) -> None:
        if path > 3:
            raise GKSError(FIRMWARE_FAULT, "SET TEXT PATH", f"path {path} (0 RIGHT, 1 LEFT, 2 UP, 3 DOWN)")
        self.text_path = path

    def _set_text_alignment(self, horizontal: int, vertical: int) -> None:
        if horizontal > 3 or vertical > 5:
            raise GKSError(FIRMWARE_FAULT, "SET TEXT ALIGNMENT",
                           f"alignment ({horizontal}, {vertical}): horizontal 0..3, vertical 0..5")
        self.text_alignment = (horizontal, vertical)

    def _set_interior_style(self, style: int) -> None:
        if style > 3:
            raise GKSError(FIRMWARE_FAULT, "SET FILL AREA INTERIOR STYLE", f"style {style} (0..3)")
        self.fill_style = style

    def _set_style_index(self, index: int) -> None:
        self.fill_style_index = index

    def _set_asf(self, *flags) -> None:
        if any(f > 1 for f in flags):
            raise GKSError(FIRMWARE_FAULT, "SET ASPECT SOURCE FLAGS", "flags are 0 BUNDLED or 1 INDIVIDUAL")
        self.asf = tuple(flags)

    def _set_pick_id(self, pick_id: int) -> None:
        self.pick_id = pick_id

    def _set_intensity(self, level: int) -> None:
        if level >= isa.INTENSITY_LEVELS:
            raise GKSError(FIRMWARE_FAULT, "SET INTENSITY", f"level {level} outside 0..{isa.INTENSITY_LEVELS - 1}")
        self.intensity = level

    def _set_colour_representation(self, ws_id: int, index: int, r: float, g: float, b: float) -> None:
        fb = self.description.framebuffer
        if fb is not None:                              # the frame buffer's look-up table: at once
            if index >= fb.colour_entries:
                raise GKSError(93, "SET COLOUR REPRESENTATION",
                               f"colour index {index}: this frame buffer's table has 0..{fb.colour_entries - 1}")
            fb.set_colour_representation(index, r, g, b)
            self.lut_changed.add(int(index))
        self.colour_table[index] = (r, g, b)

    def _set_ws_window(self, ws_id: int, x0: float, x1: float, y0: float, y1: float) -> None:
        self._set_ws_transform((x0, x1, y0, y1), self.ws_viewport)

    def _set_ws_viewport(self, ws_id: int, x0: float, x1: float, y0: float, y1: float) -> None:
        # 51 (rectangle) is the table's; the display space is this workstation's own
        if not (0 <= x0 and x1 <= MAX_UNIT and 0 <= y0 and y1 <= MAX_UNIT):
            raise GKSError(54, "SET WORKSTATION VIEWPORT",
                           f"the workstation viewport must lie in the display space 0..{MAX_UNIT} units")
        self._set_ws_transform(self.ws_window, (x0, x1, y0, y1))
