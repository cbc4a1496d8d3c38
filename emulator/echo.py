"""Prompt and echo of a served GKS workstation's input devices, as the window shows them (no pygame).

ISO 7942 4.8.2: while a logical input device is active (a REQUEST waits for it, or it is in SAMPLE or
EVENT mode) and its echo is on, the workstation echoes its measure.  The firmware says what to
echo (``firmware.interpreter.input.InputDevices.echo_overlay``): a LOCATOR's crosshair (echo type 2),
tracking cross (3) or rubber band line from its initial position (4), in tube units, and the
string device's text.  The window draws the lines over the tube and the text in its status line:
an overlay, never stored in the display file, so the picture, the display file and every
screenshot of the tube stay what the host drew.

A view reaches the firmware through its ``input_sink`` (the interpreter's ``inject_at_units``);
a view without one (a demo, a Tektronix terminal) echoes nothing.
"""
from __future__ import annotations

ECHO_COLOUR = (120, 255, 160)          # the overlay's colour in the window


def interpreter_of(view):
    """The firmware command interpreter behind a view's input devices, or None."""
    return getattr(getattr(view, "input_sink", None), "__self__", None)


def echo_of(view) -> dict:
    """``{"lines": [((x0, y0), (x1, y1)), ...] tube units, "string": text or None}`` for a view."""
    source = getattr(interpreter_of(view), "echo_overlay", None)
    if source is None:
        return {"lines": [], "string": None}
    return source()


def string_active(view) -> bool:
    """Whether typed keys go to the workstation's string device now."""
    active = getattr(interpreter_of(view), "string_active", None)
    return bool(active is not None and active())


def status_text(view) -> str | None:
    """The string device's echo for the status line (``STRING: text_``), or None."""
    s = echo_of(view)["string"]
    return None if s is None else f"STRING: {s}_"
