"""GKS metafiles (ISO 7942 4.9): workstations of category MO (output) and MI (input).

``open_workstation(ws, "session.gksm", gks.MO)`` opens a workstation with no line that
writes every call GKS sends it to a file, as one *item* each.  An item's data are the
call's COMMAND payload, the very bytes the wire carries (``firmware.protocol``: u16
function id + arguments), so the metafile needs no encoding of its own and does not
change when the function table grows.  ``open_workstation(ws, "session.gksm", gks.MI)``
reads one back: ``get_item`` (GET ITEM TYPE FROM GKSM), ``read_item`` (READ ITEM FROM
GKSM) and ``interpret_item`` (INTERPRET ITEM), which sends the item to every active
output workstation through the host's normal path.  ``emulator.metafile.play_metafile``
replays a metafile straight into an emulated ``Machine``.

The file (little-endian; the table is ``metafile_markdown()``, copied into docs/gks.md)::

    header  8-byte magic b"AGKSM\\r\\n\\x1a", u16 version (2), u16 ws_id of the MO, u32 baud, u32 CRC-32
    item    u32 n, u64 time_ns, n bytes COMMAND payload, u32 CRC-32 over n, time_ns and payload

Times (version 2) are simulated, from the MO's opening.  Each item takes the time its bytes
need on a serial line of ``baud`` bits per second (the MO's; default ``METAFILE_BAUD``, 10
bits a byte; every item its own COMMAND frame, payload + ``FRAME_OVERHEAD_BYTES``): its time
is the previous item's plus that.  An MO opened beside a workstation on a line also follows
that workstation's simulated clock (INQUIRE SIMULATED TIME, asked when the MO opens and,
after each UPDATE WORKSTATION of it, when the next item comes): the first item after an
update is stamped no earlier than the workstation's time then, so the pauses of a program
that the workstation lived through (an animation's frames, paced by a served
workstation's real-time clock) are in the file, one round trip a frame.
Nothing in the times comes from a clock of the host: an MO alone gives the same file, byte
for byte, for the same session, and so does an MO beside a workstation whose clock is
deterministic (an in-process ``emu://`` one stepped by the host's waits).  Version 1 files (times of
the host's wall clock since the MO opened, a 16-byte header) are still read; a replay maps
their times the same way.  The CRC of every item finds corruption at its item; a reader raises
``MetafileError`` (GKS 163) naming the item (1-based) and its byte offset after it has
given every good item before it.  Nothing here is written from what arrives over a line:
a metafile is written only by the host program that opened the MO.
"""
from __future__ import annotations

import struct
import zlib
from typing import NamedTuple

from emulator.gks.wiss import LinelessWorkstation
from firmware import protocol as P
from firmware.gks_errors import GKSError
from firmware.protocol.rules import SGOP, WSAC

F = P.FunctionId

WS_TYPE_MO = 3001              # GKS workstation category MO (not a device of the registry)
WS_TYPE_MI = 3002              # GKS workstation category MI
MAGIC = b"AGKSM\r\n\x1a"        # the \r\n and ^Z catch a text-mode copy, as PNG's signature does
VERSION = 2
READ_VERSIONS = (1, 2)                    # version 1: wall-clock times, no baud field
HEADER_START = struct.Struct("<8sHH")     # magic, version, ws_id: the same in every version
HEADER = struct.Struct("<8sHHII")         # version 2: ... baud, CRC-32 of the first 16 bytes
HEADER_V1 = struct.Struct("<8sHHI")       # version 1: magic, version, ws_id, CRC-32 of the first 12 bytes
METAFILE_BAUD = 9600                      # the line an MO stamps its items' times at (bits per second)
ITEM_HEAD = struct.Struct("<IQ")          # payload length, time (ns)
ITEM_CRC = struct.Struct("<I")
USER_ITEM_TYPES = range(0xF000, 0x10000)  # WRITE ITEM TO GKSM's item types: no function id is among them
MAX_ITEM_BYTES = 1 << 20                  # a longer length field is a corrupted item (COMMANDs are smaller)
# what the table says, row by row (metafile_markdown)
_HEADER_ROWS = (("0", "8", "magic `41 47 4B 53 4D 0D 0A 1A` (`AGKSM\\r\\n\\x1a`)"),
                ("8", "2", f"version ({VERSION}; version 1 is still read)"),
                ("10", "2", "workstation identifier of the MO that wrote it"),
                ("12", "4", f"baud: the line the times are stamped at, bits per second (default {METAFILE_BAUD})"),
                ("16", "4", "CRC-32 (zlib.crc32) of bytes 0..15"))
_ITEM_ROWS = (("0", "4", "n: length of the item's data (at most %d)" % MAX_ITEM_BYTES),
              ("4", "8", "time: simulated ns since the MO opened: the previous item's time plus this item's "
                         "time on a line of `baud` (10 bits a byte; a COMMAND frame of n + "
                         f"{P.FRAME_OVERHEAD_BYTES} bytes); beside a workstation on a line, the first item after "
                         "each UPDATE WORKSTATION of it no earlier than that workstation's clock "
                         "(INQUIRE SIMULATED TIME) then"),
              ("12", "n", "data: the call's COMMAND payload as the wire carries it (u16 function id + arguments, "
                          "`firmware.protocol`); the item type is its function id"),
              ("12+n", "4", "CRC-32 (zlib.crc32) of bytes 0..11+n of the item"))


def metafile_markdown() -> str:
    """The metafile format as Markdown tables (docs/gks.md holds a copy; a test compares them)."""
    lines = [f"### Metafile format, version {VERSION}", "",
             f"A file is one header, then items to its end; little-endian. Header ({HEADER.size} bytes):", "",
             "| offset | bytes | field |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in _HEADER_ROWS]
    lines += ["", f"Item ({ITEM_HEAD.size + ITEM_CRC.size} + n bytes):", "",
              "| offset | bytes | field |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in _ITEM_ROWS]
    lines += ["", "The items of a session: OPEN WORKSTATION (the MO's identifier, connection 0, type 1), the "
                  "attributes set before it was opened, then every call GKS sent it, in call order, up to "
                  "CLOSE WORKSTATION. A user item (WRITE ITEM TO GKSM) has a type "
                  "0xF000..0xFFFF in place of the function id, then the program's data; a replay skips it.", "",
              f"Version 1 (still read): a {HEADER_V1.size}-byte header (magic, version 1, workstation identifier, "
              "CRC-32 of bytes 0..11), the same items, times of the host's wall clock since the MO opened.", ""]
    return "\n".join(lines)


class MetafileError(GKSError):
    """A metafile that breaks: GKS 163 (an item is invalid) with the item (1-based, ``item``) and its
    byte offset (``offset``), or 26 for a file that is not a metafile at all (its header)."""

    def __init__(self, path: str, item: int, offset: int, why: str, number: int = 163,
                 function: str = "READ ITEM FROM GKSM"):
        self.path, self.item, self.offset, self.why = str(path), int(item), int(offset), why
        where = "header" if item == 0 else f"item {item} at byte {offset}"
        super().__init__(number, function, f"{path}: {where}: {why}")

    def __reduce__(self):
        return (MetafileError, (self.path, self.item, self.offset, self.why, self.number, self.function))


class Item(NamedTuple):
    index: int                 # 1-based
    offset: int                # byte offset of its head in the file
    time_ns: int
    payload: bytes             # the COMMAND payload

    @property
    def item_type(self) -> int:
        """The item type: the function id at the head of its payload."""
        return int.from_bytes(self.payload[:2], "little") if len(self.payload) >= 2 else -1


def encode_header(ws_id: int, baud: int = METAFILE_BAUD) -> bytes:
    head = struct.pack("<8sHHI", MAGIC, VERSION, int(ws_id), int(baud))
    return head + ITEM_CRC.pack(zlib.crc32(head))


def line_time_ns(line_bytes: int, baud: int) -> int:
    """Simulated ns for ``line_bytes`` bytes to cross a line of ``baud`` bits per second (10 bits a
    byte: start, 8 data, stop), in whole ns, rounded down (exact integers: no float drift)."""
    return int(line_bytes) * 10 * 1_000_000_000 // int(baud)


def encode_item(time_ns: int, payload: bytes) -> bytes:
    payload = bytes(payload)
    if len(payload) > MAX_ITEM_BYTES:
        raise GKSError(300, "WRITE ITEM TO GKSM", f"an item of {len(payload)} bytes; at most {MAX_ITEM_BYTES}")
    head = ITEM_HEAD.pack(len(payload), int(time_ns))
    return head + payload + ITEM_CRC.pack(zlib.crc32(payload, zlib.crc32(head)))


class MetafileReader:
    """Items of a metafile, one at a time (``next_item``), or all (iterating).  An item that breaks
    raises ``MetafileError`` when it is reached, after every item before it has been given."""

    def __init__(self, path, data: bytes | None = None):
        self.path = str(path)
        if data is None:
            try:
                with open(path, "rb") as f:
                    data = f.read()
            except OSError as e:
                raise MetafileError(self.path, 0, 0, f"cannot read it: {e.strerror or e}", number=26,
                                    function="OPEN WORKSTATION") from None
        self.data = bytes(data)
        if len(self.data) < HEADER_START.size:
            self._bad_header(f"{len(self.data)} bytes: shorter than a header")
        magic, version, ws_id = HEADER_START.unpack_from(self.data)
        if magic != MAGIC:
            self._bad_header(f"not an Afterglow GKS metafile (magic {magic!r}, expected {MAGIC!r})")
        if version not in READ_VERSIONS:
            self._bad_header(f"version {version}; this GKS reads versions "
                             f"{', '.join(str(v) for v in READ_VERSIONS)}")
        head = HEADER if version == 2 else HEADER_V1
        if len(self.data) < head.size:
            self._bad_header(f"{len(self.data)} bytes: shorter than the {head.size}-byte header of version {version}")
        if version == 2:
            _, _, _, baud, crc = HEADER.unpack_from(self.data)
        else:
            (_, _, _, crc), baud = HEADER_V1.unpack_from(self.data), None
        if zlib.crc32(self.data[:head.size - 4]) != crc:
            self._bad_header("the header's CRC does not match: the file is corrupted")
        if baud is not None and baud == 0:
            self._bad_header("baud 0: a version 2 header names the line its times are stamped at")
        self.version, self.ws_id = version, ws_id
        self.baud = baud                  # None: version 1, whose times are the host's wall clock
        self.simulated_times = version >= 2
        self.pos = head.size
        self.index = 0                    # items read so far

    def _bad_header(self, why: str):
        raise MetafileError(self.path, 0, 0, why, number=26, function="OPEN WORKSTATION")

    @property
    def at_end(self) -> bool:
        return self.pos >= len(self.data)

    def peek(self) -> Item | None:
        """The next item without taking it (None at the end of the file)."""
        if self.at_end:
            return None
        n = self.index + 1
        off = self.pos
        left = len(self.data) - off
        if left < ITEM_HEAD.size:
            raise MetafileError(self.path, n, off, f"truncated: {left} of the item head's {ITEM_HEAD.size} bytes")
        length, t = ITEM_HEAD.unpack_from(self.data, off)
        if length > MAX_ITEM_BYTES:
            raise MetafileError(self.path, n, off, f"corrupted: its length field says {length} bytes "
                                                   f"(an item holds at most {MAX_ITEM_BYTES})")
        need = ITEM_HEAD.size + length + ITEM_CRC.size
        if left < need:
            raise MetafileError(self.path, n, off, f"truncated: {left} of its {need} bytes are in the file")
        body_end = off + ITEM_HEAD.size + length
        (crc,) = ITEM_CRC.unpack_from(self.data, body_end)
        if zlib.crc32(self.data[off:body_end]) != crc:
            raise MetafileError(self.path, n, off, "corrupted: its CRC-32 does not match its bytes")
        payload = self.data[off + ITEM_HEAD.size:body_end]
        if length < 2:
            raise MetafileError(self.path, n, off, f"{length} bytes of data: an item holds at least "
                                                   "its 2-byte function id")
        return Item(n, off, int(t), payload)

    def next_item(self) -> Item | None:
        item = self.peek()
        if item is not None:
            self.pos = item.offset + ITEM_HEAD.size + len(item.payload) + ITEM_CRC.size
            self.index = item.index
        return item

    def __iter__(self):
        while True:
            item = self.next_item()
            if item is None:
                return
            yield item


def reply_error(reply: bytes) -> GKSError | None:
    """The GKSError of a REPLY payload with a non-zero status (None for status 0): the replay in
    ``emulator.metafile`` reads the firmware's replies with the one wire table through here."""
    if len(reply) < 4 or not int.from_bytes(reply[2:4], "little"):
        return None
    try:
        r = P.decode_reply(reply)
    except P.ProtocolError as e:
        return GKSError(305, "", f"undecodable reply: {e}")
    return GKSError(r.status, P.FUNCTIONS[r.function_id].title if r.function_id in P.FUNCTIONS else "", r.detail)


def read_metafile(path) -> list[Item]:
    """Every item of a metafile (raises ``MetafileError`` at the first that breaks)."""
    return list(MetafileReader(path))


class _Discard(dict):
    """The kernel notes CREATE SEGMENT calls awaiting a reply: a metafile sends no replies."""

    def __setitem__(self, key, value) -> None:
        pass


class MetafileOutput(LinelessWorkstation):
    """A workstation of category MO: every COMMAND GKS sends it becomes an item of the file."""

    is_metafile = True
    refusal_number = 31

    def __init__(self, ws_id: int, path: str, baud: int = METAFILE_BAUD):
        super().__init__(ws_id, path, WS_TYPE_MO)
        if isinstance(baud, bool) or not isinstance(baud, int) or not 50 <= baud <= 4_000_000:
            raise GKSError(26, "OPEN WORKSTATION", f"metafile line rate {baud!r}: give 50..4,000,000 bits per second")
        self.path = path
        self.active = False
        self.creates = _Discard()
        self.items_written = 0
        self.baud = int(baud)
        self.line_bytes = 0              # bytes the items so far take on the line
        self._time_ns = 0                # the simulated clock: the last item's time
        self.source = None               # (workstation, its clock when the MO opened) it follows, or None
        self.clock = None                # callable: the source's clock since the MO opened (set by GKS)
        self.stale = False               # the source was updated: ask its clock at the next item
        try:
            self._file = open(path, "wb")
        except OSError as e:
            raise GKSError(26, "OPEN WORKSTATION", f"cannot write the metafile {path!r}: {e.strerror or e}") from None
        self._write(encode_header(ws_id, self.baud))
        # the MO's own OPEN WORKSTATION, as type 1 (any Afterglow workstation): a replay opens with it
        self.send(P.encode_command(F.OPEN_WORKSTATION, ws_id, 0, 1), int(F.OPEN_WORKSTATION))

    def _write(self, data: bytes) -> None:
        if self._file is None:
            raise GKSError(303, "WRITE ITEM TO GKSM", f"the metafile {self.path!r} is closed")
        try:
            self._file.write(data)
        except OSError as e:
            self.dead = str(e)
            raise GKSError(303, "WRITE ITEM TO GKSM", f"{self.path}: {e.strerror or e}") from None

    @property
    def time_ns(self) -> int:
        """The MO's simulated clock (ns since it opened): the last item's time."""
        return self._time_ns

    def follow(self, source_ns: int) -> None:
        """The workstation it follows was at ``source_ns`` since the MO opened: later items come
        no earlier (the clock never goes back)."""
        self._time_ns = max(self._time_ns, int(source_ns))

    def send(self, payload: bytes, fid: int) -> int:
        if self.stale and self.clock is not None:
            self.stale = False
            self.follow(self.clock())
        before = line_time_ns(self.line_bytes, self.baud)
        self.line_bytes += len(payload) + P.FRAME_OVERHEAD_BYTES
        self._time_ns += line_time_ns(self.line_bytes, self.baud) - before     # exact: no rounding drift
        self._write(encode_item(self._time_ns, payload))
        self.items_written += 1
        return self.items_written - 1

    def flush(self, extra_wait_s: float = 0.0) -> None:
        if self._file is not None:
            self._file.flush()

    def refusal(self) -> str:
        return f"workstation {self.ws_id} writes the metafile {self.path}: ask a workstation with a display"

    def close(self) -> None:
        if self._file is not None:
            try:
                self._file.close()
            finally:
                self._file = None


class MetafileInput(LinelessWorkstation):
    """A workstation of category MI: the items of a metafile, for GET ITEM / READ ITEM."""

    is_metafile = True
    refusal_number = 33

    def __init__(self, ws_id: int, path: str):
        super().__init__(ws_id, path, WS_TYPE_MI)
        self.path = path
        self.reader = MetafileReader(path)
        self._active = False
        self.creates = _Discard()

    @property
    def active(self) -> bool:
        return False

    @active.setter
    def active(self, value) -> None:
        if value:       # ACTIVATE WORKSTATION on an MI: ISO 7942 error 33
            raise GKSError(33, "ACTIVATE WORKSTATION", f"workstation {self.ws_id} reads the metafile {self.path}")

    def refusal(self) -> str:
        return f"workstation {self.ws_id} reads the metafile {self.path}"


def open_metafile_workstation(ws_id: int, path: str, ws_type: int):
    """The MO or MI workstation object the kernel keeps for ``open_workstation(ws_id, path, MO|MI)``."""
    if ws_type == WS_TYPE_MO:
        return MetafileOutput(ws_id, path)
    return MetafileInput(ws_id, path)


def _ws_arg_index(fid: int) -> int | None:
    """Where a function's workstation identifier sits among its arguments (None: it has none)."""
    spec = P.FUNCTIONS.get(fid)
    if spec is None:
        return None
    names = [a.name for a in spec.args]
    return names.index("ws_id") if "ws_id" in names else None


class Metafiles:
    """GET ITEM TYPE FROM GKSM, READ ITEM FROM GKSM, INTERPRET ITEM (a mixin of ``GKS``), and the
    simulated clock an MO follows."""

    # ------------------------------------------------------------------ the MO's clock
    def inquire_simulated_time(self, ws_id: int | None = None) -> int:
        """Afterglow: workstation ``ws_id``'s simulated clock (ns) when it ran this inquiry (after
        everything sent to it before)."""
        ws = self._inquiry_ws(F.INQUIRE_SIMULATED_TIME, ws_id)
        seconds, ns = self._ask(ws, F.INQUIRE_SIMULATED_TIME, ws.ws_id)
        return int(seconds) * 1_000_000_000 + int(ns)

    def _clock_workstation(self):
        """The first open workstation on a line (not the WISS, not a metafile), or None."""
        return next((w for w in self._ws.values() if not w.is_wiss and not w.is_metafile), None)

    def open_workstation(self, ws_id, connection, *args, **kwargs) -> None:
        super().open_workstation(ws_id, connection, *args, **kwargs)
        ws = self._ws.get(int(ws_id))                     # opened: its identifier is valid
        if isinstance(ws, MetafileOutput):
            src = self._clock_workstation()
            if src is not None:                  # the MO follows that workstation's clock from now
                ws.source = (src, self.inquire_simulated_time(src.ws_id))
                ws.clock = lambda mo=ws: self._source_clock(mo)

    def _source_clock(self, mo: MetafileOutput) -> int:
        """The source's clock since the MO opened, asked in the middle of a call GKS is sending: the
        reply alone is read (the workstation's earlier errors stay for the next synchronising call);
        a workstation closed or out of reach leaves the MO on its line clock (0: no lift)."""
        src, t0 = mo.source
        if self._ws.get(src.ws_id) is not src:           # closed since
            mo.clock = None
            return 0
        try:
            reply = src.call(F.INQUIRE_SIMULATED_TIME, src.ws_id)
        except GKSError:                                 # its line failed: its own calls report that
            mo.clock = None
            return 0
        if reply.status:
            return 0
        seconds, ns = reply.values
        return int(seconds) * 1_000_000_000 + int(ns) - t0

    def update_workstation(self, ws_id, *args, **kwargs) -> None:
        super().update_workstation(ws_id, *args, **kwargs)
        for mo in self._ws.values():
            if isinstance(mo, MetafileOutput) and mo.source is not None and mo.source[0].ws_id == ws_id:
                mo.stale = True                          # the next item asks the clock: when drawing goes on

    def _mi(self, ws_id, fn: str) -> MetafileInput:
        self._any_open(fn)
        ws = self._ws_of(ws_id, fn)
        if not isinstance(ws, MetafileInput):
            raise GKSError(34, fn, f"workstation {ws_id} does not read a metafile")
        return ws

    def get_item(self, ws_id: int) -> tuple[int, int]:
        """GET ITEM TYPE FROM GKSM: (item type, data length) of the MI's current item; the item type is
        its function id (``firmware.protocol.FunctionId``).  162 at the end of the file, 163 (a
        ``MetafileError`` naming the item) where the file breaks."""
        fn = "GET ITEM TYPE FROM GKSM"
        ws = self._mi(ws_id, fn)
        item = ws.reader.peek()
        if item is None:
            raise GKSError(162, fn, f"{ws.path}: all {ws.reader.index} items have been read")
        return item.item_type, len(item.payload) - 2

    get_item_type_from_gksm = get_item

    def read_item(self, ws_id: int, max_length: int = MAX_ITEM_BYTES) -> bytes:
        """READ ITEM FROM GKSM: the current item's data record (its arguments as the wire encodes them),
        and on to the next item.  166 when ``max_length`` is smaller than the item."""
        fn = "READ ITEM FROM GKSM"
        ws = self._mi(ws_id, fn)
        if isinstance(max_length, bool) or not isinstance(max_length, int) or max_length < 0:
            raise GKSError(166, fn, f"maximum length {max_length!r}")
        item = ws.reader.peek()
        if item is None:
            raise GKSError(162, fn, f"{ws.path}: all {ws.reader.index} items have been read")
        if len(item.payload) - 2 > max_length:
            raise GKSError(166, fn, f"item {item.index} holds {len(item.payload) - 2} bytes; max_length {max_length}")
        ws.reader.next_item()
        return item.payload[2:]

    read_item_from_gksm = read_item

    def write_item_to_gksm(self, ws_id: int, item_type: int, length: int, data: bytes) -> None:
        """WRITE ITEM TO GKSM: a user item (type 0xF000..0xFFFF, ``USER_ITEM_TYPES``; 160 otherwise)
        into the active MO ``ws_id``; 161 a length that is not the data's.  A replay skips user items."""
        fn = "WRITE ITEM TO GKSM"
        self._enter(fn, WSAC, SGOP, error=5)
        ws = self._ws_of(ws_id, fn)
        if not isinstance(ws, MetafileOutput):
            raise GKSError(32, fn, f"workstation {ws_id} does not write a metafile")
        if not ws.active:
            raise GKSError(30, fn, f"workstation {ws_id}")
        if isinstance(item_type, bool) or not isinstance(item_type, int) or item_type not in USER_ITEM_TYPES:
            raise GKSError(160, fn, f"item type {item_type!r}: user items are 0xF000..0xFFFF")
        data = bytes(data)
        if length != len(data):
            raise GKSError(161, fn, f"length {length} but {len(data)} bytes of data")
        ws.send(int(item_type).to_bytes(2, "little") + data, int(item_type))

    def item_time_ns(self, ws_id: int) -> int:
        """Afterglow: the recorded time (ns since the MO opened) of the MI's current item."""
        ws = self._mi(ws_id, "GET ITEM TYPE FROM GKSM")
        item = ws.reader.peek()
        if item is None:
            raise GKSError(162, "GET ITEM TYPE FROM GKSM", f"{ws.path}: no item is left")
        return item.time_ns

    def interpret_item(self, item_type: int, length: int, data: bytes) -> None:
        """INTERPRET ITEM: the item goes to every active output workstation, as GKS sent it to the MO
        (a workstation identifier in it becomes each workstation's own).  The MO's own OPEN, ACTIVATE,
        DEACTIVATE and CLOSE WORKSTATION are not interpreted (the program opens its workstations).
        164 an item type that is not a function; 165 data its function cannot decode.

        The host's own GKS state (operating state, segment names, attributes remembered for a
        workstation opened later) is not changed: the items go to the workstations."""
        fn = "INTERPRET ITEM"
        self._any_open(fn)
        data = bytes(data)
        if isinstance(item_type, int) and item_type in USER_ITEM_TYPES:
            raise GKSError(167, fn, f"user item {item_type:#x}: its meaning is the program's")
        if isinstance(item_type, bool) or not isinstance(item_type, int) or item_type not in P.FUNCTIONS:
            raise GKSError(164, fn, f"item type {item_type!r} is not a function of the table")
        if length != len(data):
            raise GKSError(165, fn, f"length {length} but {len(data)} bytes of data")
        payload = int(item_type).to_bytes(2, "little") + data
        try:
            cmd = P.decode_command(payload)
        except P.ProtocolError as e:
            raise GKSError(165, fn, f"{P.FUNCTIONS[item_type].title}: {e}") from None
        if item_type in _OWN_CONTROL:
            return
        where = _ws_arg_index(item_type)
        for ws in self._ws.values():
            if not ws.active or ws.is_wiss:
                continue
            if where is None:
                ws.send(payload, item_type)
            else:
                args = list(cmd.args)
                args[where] = ws.ws_id
                ws.send(P.encode_command(item_type, *args), item_type)


_OWN_CONTROL = frozenset(int(f) for f in (F.OPEN_WORKSTATION, F.ACTIVATE_WORKSTATION, F.DEACTIVATE_WORKSTATION,
                                          F.CLOSE_WORKSTATION))
