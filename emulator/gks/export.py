"""EXPORT SVG from the host: the visible segments of a workstation as SVG, asked for over the link.

``gks.export_svg(ws_id, "picture.svg")`` (or ``inquire_svg(ws_id)`` for the text) asks the
workstation for the SVG it draws from its own display file (EXPORT SVG, function 194 of
``firmware.protocol``): the host holds no display file and never runs the display hardware
(the host library never imports ``devices/``), so the picture is the workstation's, exactly
what its display processor traces.  The reply is bounded: one reply carries at most
``SVG_CHUNK_BYTES``; offset 0 takes a snapshot of the picture, and the host reads on in it
until it has ``total_bytes`` (at most ``MAX_SVG_BYTES``).  The file is written by the host
program, never from what arrives over the line without its asking.
"""
from __future__ import annotations

from pathlib import Path

from firmware import protocol as P
from firmware.gks_errors import GKSError
from firmware.protocol.functions import MAX_SVG_BYTES

F = P.FunctionId


class Export:
    """EXPORT SVG (a mixin of ``GKS``)."""

    def inquire_svg(self, ws_id: int | None = None) -> str:
        """The visible segments of workstation ``ws_id`` (None: the first with a display) as an SVG
        document: the workstation's tube face, 1024 x 1024 units, y up (``emulator.svg``)."""
        ws = self._inquiry_ws(F.EXPORT_SVG, ws_id, 0)
        total, chunk = self._ask(ws, F.EXPORT_SVG, ws.ws_id, 0)
        if not 0 <= total <= MAX_SVG_BYTES:
            raise GKSError(305, F.EXPORT_SVG.title, f"the workstation says its SVG is {total} bytes")
        parts = [bytes(chunk)]
        got = len(chunk)
        while got < total:
            more_total, chunk = self._ask(ws, F.EXPORT_SVG, ws.ws_id, got)
            if more_total != total or not chunk:       # a snapshot that changed or a reply that holds nothing
                raise GKSError(305, F.EXPORT_SVG.title, f"at byte {got} of {total}: the reply holds "
                                                       f"{len(chunk)} bytes of a {more_total}-byte SVG")
            parts.append(bytes(chunk))
            got += len(chunk)
        data = b"".join(parts)
        if len(data) != total:
            raise GKSError(305, F.EXPORT_SVG.title, f"{len(data)} bytes came for a {total}-byte SVG")
        return data.decode("utf-8")

    def export_svg(self, ws_id: int | None, path) -> str:
        """Write the visible segments of workstation ``ws_id`` as SVG at ``path`` (a .svg file);
        returns the path.  The picture is asked of the workstation over the link (EXPORT SVG)."""
        path = Path(path)
        if path.suffix.lower() != ".svg":
            raise ValueError(f"an SVG export is written to a .svg file, not {path.name!r}")
        text = self.inquire_svg(ws_id)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        return str(path)
