"""The workstation description table (ISO 7942 4.12, 6.6) and the bundles of this workstation.

What the GKS inquiries of the workstation description table answer -- category, classification,
the polyline / polymarker / text / fill area / pattern / colour facilities, the predefined bundles,
the table lengths, segment priorities, dynamic modification, default deferral state, default input
device data -- is a property of the device the firmware runs on.  It is read here from what the
firmware knows of its machine (a frame buffer and its colour table, a light pen, the device's
name) and from the display-code generator's own tables (``firmware.displaycode``: linetypes,
marker types, hatch styles; ``devices.chargen``: character sizes), so the answer follows the code
that draws.

Bundles (ISO 7942 4.4.4): each attribute of a primitive comes from the current individual
attribute when its aspect source flag (ASF) is INDIVIDUAL, or from the bundle the current index
selects in the workstation's bundle table when it is BUNDLED.  An index with no entry uses entry 1
(ISO 7942 4.4.4: "if the index is not present, bundle index 1 is used").  The table starts with the
predefined bundles below; SET ... REPRESENTATION adds or replaces entries (at most
``MAX_TABLE_ENTRIES`` per table).
"""
from __future__ import annotations

import numpy as np

from devices import chargen
from firmware import isa
from firmware.displaycode import DEFAULT_MARKER_SIZE_UNITS, HATCH_STYLES, LINETYPES, MARKER_TYPES
from firmware.interpreter.common import CAP_HEIGHT_UNITS, TUBE_UNITS
from firmware.protocol.rules import MAX_COLOUR_INDEX

# ISO 7942 enumerations (the values the inquiries return)
OUTPUT, INPUT, OUTIN, WISS, MO, MI = 0, 1, 2, 3, 4, 5               # workstation category
VECTOR, RASTER, OTHER = 0, 1, 2                                      # workstation classification
IRG, IMM = 0, 1                                                      # dynamic modification
MONOCHROME, COLOUR = 0, 1                                            # colour available
BUNDLED, INDIVIDUAL = 0, 1                                           # aspect source flags
STRING_PRECISION, CHAR_PRECISION, STROKE_PRECISION = 0, 1, 2
HOLLOW, SOLID, PATTERN, HATCH = 0, 1, 2, 3
ASAP, BNIG, BNIL, ASTI = 0, 1, 2, 3                                  # deferral mode
SUPPRESSED, ALLOWED = 0, 1                                           # implicit regeneration mode
SET, REALIZED = 0, 1                                                 # type of returned values

MAX_TABLE_ENTRIES = 20            # per bundle table and the pattern table (ISO 7942 level 1 minimum: 20)
MAX_PATTERN_CELLS = 64 * 64       # one pattern's colour array
MAX_STROKE_BUFFER = 256           # firmware.interpreter.input.MAX_STROKE_POINTS
MAX_STRING_BUFFER = 255           # firmware.interpreter.input.MAX_STRING
CHOICES = 32
STORAGE_DEVICES = frozenset({"dvst", "laser-scan"})   # the picture stays: removing anything redraws all

# The ASF order of SET ASPECT SOURCE FLAGS (ISO 7942 5.4): what each flag governs.
ASF_ORDER = ("linetype", "linewidth_scale", "polyline_colour", "marker_type", "marker_size_scale", "polymarker_colour",
             "text_font", "char_expansion", "char_spacing", "text_colour", "fill_style", "fill_style_index",
             "fill_colour")

# Predefined bundles (the workstation description table): one per linetype, marker type, each text
# precision the firmware draws, and the interior styles it fills.
PREDEFINED = {
    "polyline": {k: (k, 1.0, 1) for k in sorted(LINETYPES)} | {5: (1, 1.0, 2)},
    "polymarker": {k: (k, 1.0, 1) for k in sorted(MARKER_TYPES)},
    "text": {1: (1, STRING_PRECISION, 1.0, 0.0, 1), 2: (1, STROKE_PRECISION, 1.0, 0.0, 1),
             3: (1, STRING_PRECISION, 1.0, 0.0, 2), 4: (1, STROKE_PRECISION, 1.0, 0.0, 2)},
    "fill": {1: (HOLLOW, 1, 1), 2: (SOLID, 1, 1), 3: (HATCH, 1, 1), 4: (HATCH, 3, 1), 5: (HATCH, 5, 1)},
    "pattern": {1: (np.array([[1, 0], [0, 1]], dtype=np.int16),)},
}
KINDS = tuple(PREDEFINED)


def predefined_colours(device: str, entries: int, colour: bool) -> dict[int, tuple[float, float, float]]:
    """The predefined colour table: 0 background (black), 1 foreground (white), and on a colour
    device 2..7 red, green, blue, yellow, cyan, magenta (a beam-penetration tube: red, orange, yellow, green)."""
    out = {0: (0.0, 0.0, 0.0), 1: (1.0, 1.0, 1.0)}
    if device == "beam-penetration":
        out.update({2: (1.0, 0.0, 0.0), 3: (1.0, 0.5, 0.0), 4: (1.0, 1.0, 0.0), 5: (0.0, 1.0, 0.0)})
    elif colour and entries > 2:
        rgb = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1), (1, 0, 1))
        out.update({2 + k: tuple(map(float, c)) for k, c in enumerate(rgb) if 2 + k < entries})
    return out


class Description:
    """The workstation description table of the machine the firmware runs on."""

    def __init__(self, device: str, machine=None, has_pen: bool = False):
        self.device = device
        fb = getattr(machine, "framebuffer", None) if machine is not None else None
        # a frame buffer with a colour look-up table: SET COLOUR REPRESENTATION loads it (IMM)
        self.framebuffer = fb if fb is not None and getattr(fb, "colour_table", None) is not None else None
        raster = bool(getattr(machine, "raster", False)) if machine is not None else False
        self.classification = RASTER if raster else VECTOR
        self.category = OUTIN                   # every Afterglow workstation has input devices
        if fb is not None and getattr(fb, "colour_table", None) is not None:
            self.colours, self.colour_available = int(fb.colour_entries), COLOUR
        elif device == "beam-penetration":
            self.colours, self.colour_available = 4, COLOUR          # red, orange, yellow, green
        else:
            self.colours, self.colour_available = isa.INTENSITY_LEVELS, MONOCHROME   # intensities
        self.colour_table_length = min(MAX_COLOUR_INDEX + 1, self.colours if fb is not None else
                                       MAX_COLOUR_INDEX + 1)
        if self.framebuffer is not None:       # what the board loaded into its look-up table
            self.predefined_colours = {i: self.framebuffer.colour_representation(i)
                                       for i in range(min(8, self.framebuffer.colour_entries))}
        else:
            self.predefined_colours = predefined_colours(device, self.colour_table_length,
                                                         self.colour_available == COLOUR)
        self.has_pen = has_pen
        self.storage = device in STORAGE_DEVICES

    # ------------------------------------------------------------------ facilities
    def polyline_facilities(self) -> tuple:
        # linetypes, number of linewidths (1: one beam width), nominal, min, max (DC units), predefined
        return (np.array(sorted(LINETYPES), dtype=np.int32), 1, 1.0, 1.0, 1.0, len(PREDEFINED["polyline"]))

    def polymarker_facilities(self) -> tuple:
        size = float(DEFAULT_MARKER_SIZE_UNITS)
        return (np.array(sorted(MARKER_TYPES), dtype=np.int32), 0, size, 0.0, float(TUBE_UNITS),
                len(PREDEFINED["polymarker"]))

    def text_facilities(self) -> tuple:
        # font 1 in STRING precision (the character generator) and STROKE (turned vectors)
        fonts = np.array([1, 1], dtype=np.int32)
        precisions = np.array([STRING_PRECISION, STROKE_PRECISION], dtype=np.int32)
        return (fonts, precisions, len(chargen.CHAR_SCALES), float(min(CAP_HEIGHT_UNITS)),
                float(max(CAP_HEIGHT_UNITS)), 1, 1.0, 1.0, len(PREDEFINED["text"]))

    def fill_area_facilities(self) -> tuple:
        # PATTERN is drawn as HOLLOW (the GKS rule for an unsupported style): not listed
        return (np.array([HOLLOW, SOLID, HATCH], dtype=np.int32), np.array(sorted(HATCH_STYLES), dtype=np.int32),
                len(PREDEFINED["fill"]))

    def pattern_facilities(self) -> tuple:
        return (len(PREDEFINED["pattern"]),)

    def colour_facilities(self) -> tuple:
        return (self.colours, self.colour_available, len(self.predefined_colours))

    def table_lengths(self) -> tuple:
        return (MAX_TABLE_ENTRIES,) * 5 + (self.colour_table_length,)

    def segment_priorities(self) -> tuple:
        return (0,)                             # 0: a continuous range (the store keeps a real in [0, 1])

    def dynamic_segment(self) -> tuple:
        """transformation, visible->invisible, invisible->visible, highlighting, priority, adding
        primitives, deletion: IMM on a refreshed display, IRG where the picture stays (a storage tube,
        the laser's film: taking anything away erases the whole surface and redraws it)."""
        if self.storage:
            return (IRG, IRG, IMM, IRG, IRG, IMM, IRG)
        return (IMM,) * 7

    def dynamic_workstation(self) -> tuple:
        """polyline, polymarker, text, fill area, pattern, colour representations, workstation
        transformation: the display code holds the values a primitive was drawn with, so a change
        shows on the primitives already stored at the next regeneration (IRG; the host library
        regenerates its segments at UPDATE WORKSTATION and REDRAW ALL SEGMENTS ON WORKSTATION).  A
        colour look-up table changes every pixel of its index at once (IMM); a vector display draws
        with its own fixed colours or intensities, so its colour table is kept and inquired only."""
        colour = IMM if self.framebuffer is not None else IRG
        return (IRG, IRG, IRG, IRG, IRG, colour, IRG)

    def default_deferral(self) -> tuple:
        # the host library packs calls into batches sent at the next synchronising call (BNIL), and
        # regenerates only at UPDATE WORKSTATION / REDRAW ALL SEGMENTS (implicit regeneration SUPPRESSED)
        return (BNIL, SUPPRESSED)

    def echo_area(self) -> tuple:
        return (0.0, float(TUBE_UNITS - 1), 0.0, float(TUBE_UNITS - 1))
