"""A GKS (ISO 7942, level 2b-like) host library that drives Afterglow workstations over a serial line.

The program on the host calls GKS; this kernel keeps the GKS state (operating
state, normalisation transformations, attributes, the segment names), checks
every call as the standard says (error numbers 1-8 for the operating state,
and the rest of ISO 7942's numbers), transforms world coordinates to NDC and
clips, and sends each call as a COMMAND to every workstation that needs it
(``firmware.protocol``, over the reliable link of ``firmware.link``).  It never
imports the emulator's hardware models: it talks to the workstation only over
the wire, as a program on another machine would::

    from emulator import gks
    gks.open_gks()
    gks.open_workstation(1, "socket://127.0.0.1:7010")      # or emu://NAME, or /dev/pts/N
    gks.activate_workstation(1)
    gks.set_window(1, 0, 100, 0, 100); gks.select_normalization_transformation(1)
    gks.polyline([[10, 10], [90, 90]])
    gks.update_workstation(1)                               # a synchronising call
    gks.deactivate_workstation(1); gks.close_workstation(1); gks.close_gks()

The module-level functions work on one implicit GKS state (like the C
binding); ``GKS()`` makes an independent one.

Pipelining and errors.  Output primitives, attributes and segment calls do
not wait for the workstation's reply: they are packed into COMMAND_BATCH
frames and sent when a frame is full, when more than ``batch_delay_s`` has
passed since the first call in it (checked at the next call), and at every
synchronising call.  Every error the workstation reports is raised as a
``GKSError`` (``number``, ``function``, the standard message, the firmware's
detail), in call order, at the latest by the next synchronising call: an
inquiry, ``update_workstation``, ``redraw_all_segments_on_workstation``,
``close_workstation``, ``deactivate_workstation`` or ``flush``.  Errors GKS
detects in its own state (states 1-8, segment names, ranges) are raised at the
call itself.  ``set_deferral_state(ws, ASAP)`` sends every call at once.

Timing.  The link's timers run on the host's wall clock (``time.monotonic``).
A workstation that stops answering is detected within ``timeout_s`` (given to
``open_workstation``, default 5 s): GKS error 304 (sending) or 305 (receiving)
with a detail, never a hang.
"""
from __future__ import annotations
from __future__ import annotations

from emulator.gks.clipping import (  # noqa: F401
    SMALL_POINTS, _rect_inside, clip_polygon, clip_polyline, clip_polyline_vectorised,
)
from emulator.gks.export import Export  # EXPORT SVG (issue 15)
from emulator.gks import description  # noqa: F401  (gks.description.L2B ...)
from emulator.gks.description import Descriptions, DeviceState, IndividualAttributes, PrimitiveAttributes  # noqa: F401
from emulator.gks.generated import add_table_functions
from emulator.gks.input import Input
from emulator.gks.inquiry import Inquiry
from emulator.gks.kernel import (  # noqa: F401
    ABASE, ABOTTOM, ACAP, ACENTRE, AHALF, AHNORM, ALEFT, ALWAYS, ARIGHT, ATOP, AVNORM, CLIP, COLOUR_MODELS,
    CONDITIONALLY, DETECTABLE, ECHO, EVENT, GKCL, GKOP, HATCH, HIGHLIGHTED, HOLLOW, IDENTITY_MATRIX,
    INVISIBLE, MAX_NTRAN, MAX_SEGMENT_NAME, NDC, NOCLIP, NOECHO, NONE, NOPICK, NORMAL, OK, PATTERN, PERFORM,
    POINTS_PER_COMMAND, POSTPONE, REQUEST, SAMPLE, SGOP, SOLID, STATE_NAMES, UNDETECTABLE, VISIBLE, WC,
    MI, MO, WISS, WS_TYPE_AFTERGLOW, WS_TYPES, WSAC, WSOP, Kernel, SegmentAttributes, _name_ok, _NTran,
)
from emulator.gks.metafile import MetafileError, Metafiles, metafile_markdown, read_metafile  # noqa: F401
from emulator.gks.line import _OK_REPLY, ASAP, ASTI, BNIG, BNIL, _Port, _Workstation  # noqa: F401
from emulator.gks import input  # noqa: F401,E402  (gks.input.CHOICE ...)
from emulator.gks.segments import Segments
from emulator.gks.three_d import (  # noqa: F401  (3-D: issue 13)
    LIGHT_AMBIENT, LIGHT_DISTANT, LIGHT_OFF, LIGHT_POINT, PARALLEL, PERSPECTIVE, ThreeD, load_obj, look_at,
)
from firmware.gks_errors import MESSAGES, GKSError

__all__ = ["GKS", "GKSError", "MESSAGES", "MO", "MI", "MetafileError", "read_metafile", "metafile_markdown", "GKCL", "GKOP", "WSOP", "WSAC", "SGOP",
           "REQUEST", "SAMPLE", "EVENT", "NOECHO", "ECHO", "NONE", "OK", "NOPICK"]


class GKS(Export, Metafiles, ThreeD, Segments, Input, Descriptions, Inquiry, Kernel):
    """One GKS state (the module-level functions use a default instance)."""


# every function of the protocol table has a host function (see emulator.gks.generated)
TABLE_FUNCTIONS_MADE = tuple(add_table_functions(GKS))

# ---------------------------------------------------------------------------
# The module-level API on one implicit GKS state, like the C binding.

_default = GKS()
_API = [n for n in dir(GKS) if not n.startswith("_") and callable(getattr(GKS, n))]


def _bind(name: str):
    method = getattr(GKS, name)

    def call(*args, **kwargs):
        return method(_default, *args, **kwargs)
    call.__name__ = name
    call.__qualname__ = name
    call.__doc__ = method.__doc__
    return call


for _name in _API:
    globals()[_name] = _bind(_name)
    __all__.append(_name)
del _name


def default_state() -> GKS:
    """The GKS state the module-level functions use."""
    return _default


def reset_default_state() -> None:
    """Forget the implicit GKS state (closing its lines): a fresh start, e.g. between tests."""
    global _default
    for ws in list(_default._ws.values()):
        ws.close()
    _default = GKS()
