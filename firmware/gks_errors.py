"""GKS error numbers and their standard messages, shared by the firmware and the host library.

Numbers and wording follow the error list of ISO 7942 (GKS), Annex B; only the
errors this workstation can raise are listed.  Both ends of the wire use this
one table: the firmware replies with a number, the host raises ``GKSError``.
"""
from __future__ import annotations

MESSAGES: dict[int, str] = {
    1: "GKS not in proper state: GKS shall be in the state GKCL",
    2: "GKS not in proper state: GKS shall be in the state GKOP",
    3: "GKS not in proper state: GKS shall be in the state WSAC",
    4: "GKS not in proper state: GKS shall be in the state SGOP",
    5: "GKS not in proper state: GKS shall be either in the state WSAC or in the state SGOP",
    6: "GKS not in proper state: GKS shall be either in the state WSOP or in the state WSAC",
    7: "GKS not in proper state: GKS shall be in one of the states WSOP, WSAC or SGOP",
    8: "GKS not in proper state: GKS shall be in one of the states GKOP, WSOP, WSAC or SGOP",
    20: "Specified workstation identifier is invalid",
    21: "Specified connection identifier is invalid",
    22: "Specified workstation type is invalid",
    23: "Specified workstation type does not exist",
    24: "Specified workstation is open",
    25: "Specified workstation is not open",
    26: "Specified workstation cannot be opened",
    27: "Workstation Independent Segment Storage is not open",
    28: "Workstation Independent Segment Storage is already open",
    29: "Specified workstation is active",
    30: "Specified workstation is not active",
    31: "Specified workstation is of category MO",
    32: "Specified workstation is not of category MO",
    33: "Specified workstation is of category MI",
    34: "Specified workstation is not of category MI",
    35: "Specified workstation is of category INPUT",
    36: "Specified workstation is Workstation Independent Segment Storage",
    37: "Specified workstation is not of category OUTIN",
    38: "Specified workstation is neither of category INPUT nor of category OUTIN",
    39: "Specified workstation is neither of category OUTPUT nor of category OUTIN",
    40: "Specified workstation has no pixel store readback capability",
    41: "Specified workstation type is not able to generate the specified generalized drawing primitive",
    50: "Transformation number is invalid",
    51: "Rectangle definition is invalid",
    52: "Viewport is not within the Normalized Device Coordinate unit square",
    53: "Workstation window is not within the Normalized Device Coordinate unit square",
    54: "Workstation viewport is not within the display space",
    60: "Polyline index is invalid",
    61: "A representation for the specified polyline index has not been defined on this workstation",
    62: "A representation for the specified polyline index has not been predefined on this workstation",
    63: "Linetype is equal to zero",
    64: "Specified linetype is not supported on this workstation",
    65: "Linewidth scale factor is less than zero",
    66: "Polymarker index is invalid",
    67: "A representation for the specified polymarker index has not been defined on this workstation",
    68: "A representation for the specified polymarker index has not been predefined on this workstation",
    69: "Marker type is equal to zero",
    70: "Specified marker type is not supported on this workstation",
    71: "Marker size scale factor is less than zero",
    72: "Text index is invalid",
    73: "A representation for the specified text index has not been defined on this workstation",
    74: "A representation for the specified text index has not been predefined on this workstation",
    75: "Text font is equal to zero",
    77: "Character expansion factor is less than or equal to zero",
    78: "Character height is less than or equal to zero",
    79: "Length of character up vector is zero",
    80: "Fill area index is invalid",
    81: "A representation for the specified fill area index has not been defined on this workstation",
    82: "A representation for the specified fill area index has not been predefined on this workstation",
    83: "Specified fill area interior style is not supported on this workstation",
    84: "Style (pattern or hatch) index is equal to zero",
    85: "Specified pattern index is invalid",
    87: "Pattern size value is not positive",
    88: "A representation for the specified pattern index has not been defined on this workstation",
    89: "A representation for the specified pattern index has not been predefined on this workstation",
    91: "Dimensions of colour array are invalid",
    92: "Colour index is less than zero",
    93: "Colour index is invalid",
    94: "A representation for the specified colour index has not been defined on this workstation",
    95: "A representation for the specified colour index has not been predefined on this workstation",
    96: "Colour is outside range [0,1]",
    97: "Pick identifier is invalid",
    100: "Number of points is invalid",
    101: "Invalid code in string",
    104: "At least one active workstation is not able to generate the specified generalized drawing primitive",
    120: "Specified segment name is invalid",
    121: "Specified segment name is already in use",
    122: "Specified segment does not exist",
    123: "Specified segment does not exist on specified workstation",
    124: "Specified segment does not exist in Workstation Independent Segment Storage",
    125: "Specified segment is open",
    126: "Segment priority is outside the range [0,1]",
    140: "Specified input device is not present on workstation",
    141: "Input device is not in REQUEST mode",
    142: "Input device is not in SAMPLE mode",
    143: "EVENT and SAMPLE input mode are not available at this level of GKS",
    144: "Specified prompt and echo type is not supported on this workstation",
    145: "Echo area is outside display space",
    146: "Contents of input data record are invalid",
    147: "Input queue has overflowed",
    148: "Input queue has not overflowed since GKS was opened or the last invocation of INQUIRE INPUT QUEUE OVERFLOW",
    150: "No input value of the correct class is in the current event report",
    151: "Timeout is invalid",
    152: "Initial value is invalid",
    160: "Item type is not allowed for user items",
    161: "Item length is invalid",
    162: "No item is left in GKS Metafile input",
    163: "Metafile item is invalid",
    164: "Item type is not a valid GKS item",
    165: "Content of item data record is invalid for the specified item type",
    166: "Maximum item data record length is invalid",
    167: "User item cannot be interpreted",
    180: "Specified escape function is not supported",
    300: "Storage overflow has occurred in GKS",
    301: "Storage overflow has occurred in segment storage",
    302: "Input/Output error has occurred while reading",
    303: "Input/Output error has occurred while writing",
    304: "Input/Output error has occurred while sending data to a workstation",
    305: "Input/Output error has occurred while receiving data from a workstation",
    # implementation-dependent numbers (ISO 7942 leaves numbers above 900 to implementations)
    900: "Afterglow firmware fault: the workstation could not carry out the function",
    901: "Segment transformation is outside the range the display processor's matrix can hold",
    902: "Intensity level is outside the range 0..7",
    903: "Argument is not of the kind GKS expects (an integer, a finite real, a 2 x 3 matrix, a string)",
    904: "The workstation's 3-D pipeline cannot perform the specified per-fragment operation",
    # ISO 8651 (the language bindings) numbers their own errors from 2000
    2000: "Enumeration type out of range",
}


# Numbers raised from more than one place, named once (ISO 7942 Annex B).
LINETYPE_ZERO = 63                  # "Linetype is equal to zero"
LINETYPE_NOT_SUPPORTED = 64         # "Specified linetype is not supported on this workstation"
assert MESSAGES[LINETYPE_ZERO].startswith("Linetype is equal to zero")
assert MESSAGES[LINETYPE_NOT_SUPPORTED].startswith("Specified linetype is not supported")


def message(number: int) -> str:
    return MESSAGES.get(number, f"GKS error {number}")


class GKSError(Exception):
    """A GKS error: ``number`` from ISO 7942, the ``function`` that raised it, and the standard message.

    ``detail`` carries the firmware's own words where the course notes give
    them (for example "Can't delete an open segment").
    """

    def __init__(self, number: int, function: str = "", detail: str = ""):
        self.number = int(number)
        self.function = function
        self.message = message(self.number)
        self.detail = detail
        text = f"GKS error {self.number} in {function or '?'}: {self.message}"
        if detail:
            text += f" ({detail})"
        super().__init__(text)

    def __reduce__(self):
        return (GKSError, (self.number, self.function, self.detail))
