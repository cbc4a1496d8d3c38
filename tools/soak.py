"""``python -m tools.soak --seconds N``: long campaigns against the served workstation, one JSON line.

The reliability suite in ``tests/`` runs each hostile case once, quickly; this runs them for as
long as it is given (issue 11, item 6).  Campaigns, in this order, sharing ``--seconds``:

* ``fuzz`` (about a quarter of the time): a workstation served on a loopback TCP port (as
  ``serve`` does) meets hostile hosts -- a real link endpoint on a raw socket sending COMMAND and
  COMMAND_BATCH frames with a valid CRC whose payloads are random calls of every GKS function with
  random, extreme or malformed arguments, random bytes, mutated valid commands, and garbage
  between frames -- and, after every few of them, a well-behaved library host that must be
  served (open, draw, inquire) or told the truth;
* ``floods``: nine 510-point polylines far off the tube, the 510-vertex comb FILL AREA clamped
  to the 16-bit range (random-scan and raster), and a Tektronix vector flood on
  ``serve --protocol tek``; each must be answered (or pushed back) without the process growing;
* ``noise``: the same 10,000 commands on a quiet line and through 1 % byte corruption (both
  directions, ``emu://...?corrupt=0.01``, on a workstation served by ``serve``): the display
  memory must be word for word the same (``noise_1pct_ok``).  Below 60 s fewer commands are sent
  (``noise_commands`` says how many);
* ``corruption`` (the rest of the time): frames are built in blocks, 5 % of their bytes damaged
  with numpy, and the stream fed to the firmware's ``FrameDecoder``; every frame it passes is
  compared with the frame that was sent at that place (its seq and ack fields number it):
  ``undetected_corruptions`` counts frames that passed the checks and differ.

Printed: ``soak_frames`` (frames sent to served workstations), ``soak_crashes`` (a server
thread that died, a decoder that raised, a probe host not served), ``soak_max_rss_mb``
(the peak resident set of this process, hosts and servers together: ``VmHWM``, or
``resource.getrusage`` where there is no /proc), ``noise_1pct_ok``,
``undetected_corruptions``, ``damaged_frames``, the seconds each campaign took, and counts.
Exit status 0 when there was no crash, no undetected corruption and the noise run was exact.
"""
from __future__ import annotations

import argparse
import itertools
import json
import queue
import resource
import select
import socket
import sys
import threading
import time
import traceback

import numpy as np

_names = itertools.count()


def rss_mb() -> float:
    """This process's peak resident set, MB: ``VmHWM`` of /proc/self/status where there is one
    (``getrusage``'s ``ru_maxrss`` survives exec on Linux, so a soak started by a big process,
    a test run, would report that process's peak), else ``resource.getrusage``."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1 << 20) if sys.platform == "darwin" else peak / 1024


# ---------------------------------------------------------------------------------------- serving
class Served:
    """A workstation served by ``emulator.serve.serve`` in a thread; an exception in it is kept."""

    def __init__(self, listen: str, device: str = "random-scan", protocol: str = "gks", **kw):
        from emulator.machine import Machine
        from emulator.serve import serve

        self.machine = Machine(device=device, width=64, height=64) if protocol == "gks" else None
        self.stop = threading.Event()
        self.error: str | None = None
        lines: queue.Queue = queue.Queue()

        def run():
            try:
                serve(device=device, listen=listen, protocol=protocol, print_fn=lines.put, stop=self.stop,
                      machine=self.machine, **kw)
            except BaseException:                       # noqa: BLE001 - a crash is what we count
                self.error = traceback.format_exc()
                lines.put("crashed")

        self.thread = threading.Thread(target=run, daemon=True, name=f"soak-{device}")
        self.thread.start()
        first = lines.get(timeout=10)
        self.url = first.split()[-1]

    @property
    def crashed(self) -> bool:
        return self.error is not None or (not self.thread.is_alive() and not self.stop.is_set())

    def close(self) -> None:
        self.stop.set()
        self.thread.join(10)


class RawHost:
    """A hand-made client: a real link endpoint on a raw socket (no host-side clipping or checks)."""

    def __init__(self, url: str, timeout_s: float = 3.0, max_payload: int = 4096):
        from firmware.link import LinkEndpoint

        host, port = url[len("socket://"):].rsplit(":", 1)
        self.sock = socket.create_connection((host, int(port)), timeout=timeout_s)
        self.sock.setblocking(False)
        self.link = LinkEndpoint(window=32, initial_rto_ns=200_000_000, max_retries=3,
                                 dead_after_ns=int(timeout_s * 1e9), max_payload=max_payload, name="soak host")
        self.frames = 0
        self.commands = 0                 # calls sent (a batch counts its items)
        self.replies = 0                  # replies received (one per call, the protocol says)
        self.bad_replies = 0
        self.timeout_s = timeout_s

    def _pump(self, wait_s: float = 0.005) -> None:
        out = self.link.poll(time.monotonic_ns())
        if out:
            self.frames += out.count(b"\xc0") // 2
            try:
                self.sock.sendall(out)
            except (BlockingIOError, OSError):
                pass
        ready, _, _ = select.select([self.sock], [], [], wait_s)
        if ready:
            try:
                data = self.sock.recv(1 << 16)
            except (BlockingIOError, OSError):
                data = b""
            if data:
                from firmware import protocol as P
                for ftype, payload in self.link.receive_bytes(data, time.monotonic_ns()):
                    if ftype == P.FrameType.REPLY:
                        self.replies += 1
                    elif ftype == P.FrameType.REPLY_BATCH:
                        try:
                            self.replies += len(P.decode_batch(payload))
                        except P.ProtocolError:
                            self.bad_replies += 1

    def connect(self) -> bool:
        self.link.connect(time.monotonic_ns())
        deadline = time.monotonic() + self.timeout_s
        while not self.link.connected and not self.link.dead and time.monotonic() < deadline:
            self._pump()
        return self.link.connected

    def send(self, payload: bytes, ftype, calls: int = 1) -> None:
        self.commands += calls
        deadline = time.monotonic() + self.timeout_s
        while not self.link.dead and time.monotonic() < deadline:
            if self.link.queued < self.link.peer_window and self.link.send(payload, ftype):
                return
            self._pump()

    def garbage(self, data: bytes) -> None:
        try:
            self.sock.sendall(data)
        except (BlockingIOError, OSError):
            pass

    def drain(self, wait_s: float) -> None:
        """Pump until every call sent has its reply (or ``wait_s``)."""
        deadline = time.monotonic() + wait_s
        while not self.link.dead and self.replies < self.commands and time.monotonic() < deadline:
            self._pump()

    def open(self) -> None:
        """What the library sends first: OPEN WORKSTATION 1, ACTIVATE WORKSTATION 1."""
        from firmware import protocol as P

        self.send(P.encode_command(P.FunctionId.OPEN_WORKSTATION, 1, 0, 1), P.FrameType.COMMAND)
        self.send(P.encode_command(P.FunctionId.ACTIVATE_WORKSTATION, 1), P.FrameType.COMMAND)

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass


def probe(url: str) -> bool:
    """A well-behaved host: served (open, a segment, inquire, close) -- or told the line is busy."""
    from emulator import gks
    from firmware.gks_errors import GKSError

    g = gks.GKS()
    g.open_gks()
    try:
        g.open_workstation(1, url, timeout_s=5)
    except GKSError as e:
        return e.number == 26                  # busy (a hostile host still on the line): the truth
    try:
        g.activate_workstation(1)
        g.create_segment(77)
        g.polyline([0.1, 0.9], [0.2, 0.8])
        g.close_segment()
        g.update_workstation(1)
        ok = 77 in g.inquire_segment_names()
        g.delete_segment(77)
        g.deactivate_workstation(1)
        g.close_workstation(1)
        return ok
    except GKSError:
        return False


# ---------------------------------------------------------------------------------------- payloads
def _random_value(code: str, rng: np.random.Generator):
    extreme = rng.random() < 0.3
    if code == "h":
        return int(rng.integers(-32768, 32768)) if extreme else int(rng.integers(0, 8))
    if code == "i":
        return int(rng.integers(-(1 << 31), 1 << 31)) if extreme else int(rng.integers(0, 100))
    if code == "B":
        return int(rng.integers(0, 256)) if extreme else int(rng.integers(0, 4))
    if code == "f":
        return float(rng.choice([0.0, -1.0, 1e30, -1e30, 3e38, 1e-30, float(rng.normal() * 1e4)])) if extreme \
            else float(rng.random())
    if code == "s":
        n = int(rng.integers(0, 300 if extreme else 20))
        return "".join(chr(c) for c in rng.integers(32, 127, n))
    if code == "y":
        return rng.integers(0, 256, int(rng.integers(0, 200)), dtype=np.uint8).tobytes()
    if code == "P":
        n = int(rng.integers(0, 510 if extreme else 12))
        pts = rng.random((n, 2))
        if extreme:
            pts = (pts - 0.5) * float(rng.choice([64.0, 1e4, 1e30]))
        return pts
    if code == "I":
        return rng.integers(-(1 << 31), 1 << 31, int(rng.integers(0, 50))).astype(np.int32)
    if code == "A":
        shape = (int(rng.integers(1, 40 if extreme else 6)), int(rng.integers(1, 40 if extreme else 6)))
        return rng.integers(-5, 300, shape).astype(np.int16)
    raise ValueError(code)


def hostile_payload(rng: np.random.Generator) -> bytes:
    """One COMMAND payload: a random call of a random GKS function (random, extreme or malformed
    arguments), a valid one with bytes flipped, or random bytes."""
    from firmware import protocol as P

    kind = rng.random()
    if kind < 0.1:
        return rng.integers(0, 256, int(rng.integers(0, 120)), dtype=np.uint8).tobytes()
    fid = int(rng.choice(list(P.FUNCTIONS)))
    spec = P.FUNCTIONS[fid]
    try:
        payload = P.encode_command(fid, *[_random_value(a.code, rng) for a in spec.args])
    except (P.ProtocolError, ValueError, OverflowError, TypeError):
        payload = fid.to_bytes(2, "little") + rng.integers(0, 256, int(rng.integers(0, 40)), dtype=np.uint8).tobytes()
    if kind < 0.25 and payload:
        buf = bytearray(payload)
        for i in rng.integers(0, len(buf), int(rng.integers(1, 4))):
            buf[int(i)] ^= int(rng.integers(1, 256))
        payload = bytes(buf)
    return payload[:4096]


def comb_ndc(n: int = 510) -> np.ndarray:
    """The issue's comb: ``n/2`` teeth over the whole 16-bit screen range (NDC = units / 1024)."""
    lo, hi = -32768, 32767
    xs = np.repeat(np.linspace(lo, hi, n // 2), 2)
    ys = np.tile([lo, hi, hi, lo], n // 4 + 1)[:xs.size]
    return np.c_[xs, ys] / 1024.0


def off_tube_polyline_ndc(n: int = 510, k: int = 0) -> np.ndarray:
    """A polyline whose points lie far off the tube, each vector crossing it."""
    i = np.arange(n)
    x = np.where(i % 2 == 0, 31.9, -31.9)
    y = (-1.0) ** (i // 2 + k) * 31.0
    return np.c_[x, y]


# ---------------------------------------------------------------------------------------- campaigns
def fuzz_campaign(deadline: float, rng: np.random.Generator, report: dict) -> None:
    from firmware import protocol as P

    served = Served("socket://127.0.0.1:0", hello_timeout_s=1.0)
    try:
        clients = connected = 0
        # (however short the budget, the fuzz goes on until two hostile hosts have been served,
        # for at most 10 s more: a stray protocol or a BUSY line alone would test nothing)
        while (time.monotonic() < deadline or connected < 2) and time.monotonic() < deadline + 10 \
                and not served.crashed:
            host = RawHost(served.url, timeout_s=2.0)
            if rng.random() < 0.1:
                host.garbage(b"POST / HTTP/1.1\r\nContent-Length: 9\r\n\r\n")     # a stray protocol
            elif host.connect():
                connected += 1
                if rng.random() < 0.8:
                    host.open()                 # most hostile hosts open the workstation first
                for _ in range(int(rng.integers(5, 60))):
                    if rng.random() < 0.15:
                        items = [hostile_payload(rng)[:500] for _ in range(int(rng.integers(1, 8)))]
                        host.send(P.encode_batch(items), P.FrameType.COMMAND_BATCH, calls=len(items))
                    else:
                        host.send(hostile_payload(rng), P.FrameType.COMMAND)
                    if rng.random() < 0.05:
                        host.garbage(bytes(rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8)))
                    if time.monotonic() > deadline:
                        break
                host.drain(2.0)
                report["fuzz_commands"] += host.commands
                report["fuzz_unanswered"] += host.commands - host.replies    # e.g. a REQUEST still waiting
            report["soak_frames"] += host.frames
            report["fuzz_replies"] += host.replies
            host.close()
            clients += 1
            if clients % 8 == 0 and not probe(served.url):
                report["soak_crashes"] += 1
                report["failures"].append("fuzz: a well-behaved host was not served")
        report["fuzz_clients"] = clients
        report["fuzz_hosts_served"] = connected
        if not probe(served.url):
            report["soak_crashes"] += 1
            report["failures"].append("fuzz: the final probe was not served")
    finally:
        if served.crashed:
            report["soak_crashes"] += 1
            report["failures"].append(f"fuzz: server crashed: {served.error}")
        served.close()


def flood_campaign(deadline: float, report: dict) -> None:
    from firmware import protocol as P

    F = P.FunctionId
    for device in ("random-scan", "raster"):
        served = Served("socket://127.0.0.1:0", device=device)
        try:
            host = RawHost(served.url, timeout_s=30.0)
            if not host.connect():
                report["failures"].append(f"floods: no session on {device}")
                report["soak_crashes"] += 1
                continue
            t = time.perf_counter()
            host.open()
            host.send(P.encode_command(F.CREATE_SEGMENT, 5), P.FrameType.COMMAND)
            for k in range(9):
                host.send(P.encode_points_command(F.POLYLINE, off_tube_polyline_ndc(k=k)), P.FrameType.COMMAND)
            host.send(P.encode_command(F.SET_FILL_AREA_INTERIOR_STYLE, 1), P.FrameType.COMMAND)
            for _ in range(3):
                host.send(P.encode_points_command(F.FILL_AREA, comb_ndc()), P.FrameType.COMMAND)
            host.send(P.encode_command(F.CLOSE_SEGMENT), P.FrameType.COMMAND)
            host.drain(30.0)
            report["soak_frames"] += host.frames
            report[f"flood_{device.replace('-', '_')}_s"] = round(time.perf_counter() - t, 3)
            if host.replies < host.commands:
                report["failures"].append(f"floods: {device} answered {host.replies} of {host.commands}")
                report["soak_crashes"] += 1
            host.close()
        finally:
            if served.crashed:
                report["soak_crashes"] += 1
                report["failures"].append(f"floods: {device} server crashed: {served.error}")
            served.close()
    # a Tektronix vector flood: the server stops reading while its tube is behind; the sender waits
    from firmware import tek

    served = Served("socket://127.0.0.1:0", device="dvst", protocol="tek")
    try:
        host, port = served.url[len("socket://"):].rsplit(":", 1)
        sock = socket.create_connection((host, int(port)), timeout=5)
        sock.setblocking(False)
        corners = [(0, 0), (4095, 3119), (0, 3119), (4095, 0)]
        block = bytearray(b"\x1d")
        prev = None
        for i in range(20_000):
            block += tek.encode_address(*corners[i % 4], prev)
            prev = corners[i % 4]
        block = bytes(block)
        sent = 0
        end = time.monotonic() + min(10.0, max(1.0, deadline - time.monotonic()))
        while time.monotonic() < end and sent < 50_000_000:
            _, writable, _ = select.select([], [sock], [], 0.05)
            if writable:
                try:
                    sent += sock.send(block)
                except (BlockingIOError, OSError):
                    pass
        report["tek_flood_bytes_accepted"] = sent
        sock.close()
    finally:
        if served.crashed:
            report["soak_crashes"] += 1
            report["failures"].append(f"floods: tek server crashed: {served.error}")
        served.close()


def noise_workload(g, n_commands: int, seed: int = 7, first_name: int = 1) -> int:
    """Segments replaced in turn (16 in use at a time, named from ``first_name``): DELETE, CREATE,
    colour, two POLYLINEs, CLOSE; returns the commands sent (also tests/emulator/test_line_noise)."""
    rng = np.random.default_rng(seed)
    calls = k = 0
    while calls < n_commands:
        name = first_name + k % 16
        if k >= 16:
            g.delete_segment(name)
            calls += 1
        g.create_segment(name)
        g.set_polyline_colour_index(1 + k % 3)
        g.polyline(rng.random((3, 2)) * 0.8 + 0.1)
        g.polyline(rng.random((2, 2)) * 0.8 + 0.1)
        g.close_segment()
        calls += 5
        k += 1
    return calls


def noise_run(n_commands: int, corrupt: float, seed: int = 1):
    """(display memory, segment names, host link stats) after the workload on a served line."""
    from emulator import gks

    served = Served(f"emu://soak-noise-{next(_names)}")
    try:
        g = gks.GKS()
        g.open_gks()
        g.open_workstation(1, served.url + (f"?corrupt={corrupt}&seed={seed}" if corrupt else ""), timeout_s=10)
        g.activate_workstation(1)
        noise_workload(g, n_commands)
        names = g.inquire_segment_names()
        stats = g._ws[1].stats
        g.deactivate_workstation(1)
        g.close_workstation(1)
        return served.machine.memory.snapshot(), names, stats
    finally:
        served.close()


def noise_campaign(n_commands: int, report: dict) -> None:
    from firmware.gks_errors import GKSError

    report["noise_commands"] = n_commands
    quiet = noise_run(n_commands, 0.0)
    try:
        noisy = noise_run(n_commands, 0.01)
    except GKSError as e:
        report["noise_1pct_ok"] = False
        report["failures"].append(f"noise: {e}")
        return
    report["noise_1pct_ok"] = noisy[0] == quiet[0] and noisy[1] == quiet[1]
    report["noise_retransmissions"] = noisy[2]["retransmissions"]
    report["soak_frames"] += quiet[2]["data_frames_sent"] + noisy[2]["data_frames_sent"] + noisy[2]["retransmissions"]


def corruption_block(rng: np.random.Generator, base: int, n: int, rate: float, pool: list[bytes]) -> tuple[int, int, int]:
    """``n`` frames numbered ``base..`` (seq = low 16 bits, ack = high 16), 5 % of their bytes
    damaged; (damaged frames, frames the decoder passed, passed frames that differ from the sent)."""
    from firmware import protocol as P

    types = (P.FrameType.COMMAND, P.FrameType.COMMAND_BATCH, P.FrameType.REPLY, P.FrameType.ACK,
             P.FrameType.NAK, P.FrameType.EVENT)
    choice = rng.integers(0, len(pool), n)
    tsel = rng.integers(0, len(types), n)
    sent = []
    frames = []
    for j in range(n):
        i = base + j
        ftype = types[tsel[j]]
        payload = b"" if ftype == P.FrameType.ACK else pool[choice[j]]
        sent.append((ftype, payload))
        frames.append(P.encode_frame(ftype, payload, i & 0xFFFF, (i >> 16) & 0xFFFF))
    lengths = np.fromiter(map(len, frames), dtype=np.int64, count=n)
    buf = np.frombuffer(b"".join(frames), dtype=np.uint8).copy()
    hit = rng.random(buf.size) < rate
    buf[hit] ^= rng.integers(1, 256, int(hit.sum()), dtype=np.uint8)
    owner = np.repeat(np.arange(n), lengths)
    damaged = np.bincount(owner[hit], minlength=n) > 0
    decoder = P.FrameDecoder(versions=(2,))
    passed = decoder.feed(buf.tobytes())
    return int(damaged.sum()), len(passed), check_passed(passed, base, sent)


def check_passed(passed, base: int, sent: list) -> int:
    """How many of the frames the decoder ``passed`` differ from the frame sent at their place
    (``sent[(ack << 16 | seq) - base]``: (type, payload))."""
    bad = 0
    for f in passed:
        j = ((f.ack << 16) | f.seq) - base
        if not 0 <= j < len(sent) or sent[j] != (f.type, f.payload) or f.more or f.version != 2:
            bad += 1
    return bad


def corruption_campaign(deadline: float, rng: np.random.Generator, report: dict, rate: float = 0.05,
                        block: int = 20_000, min_blocks: int = 1) -> None:
    from firmware import protocol as P

    F = P.FunctionId
    pool = [P.encode_command(F.DELETE_SEGMENT, int(s)) for s in rng.integers(1, 1 << 20, 256)]
    pool += [P.encode_points_command(F.POLYLINE, rng.random((int(k), 2))) for k in rng.integers(2, 9, 128)]
    pool += [P.encode_batch([P.encode_command(F.CLOSE_SEGMENT), P.encode_command(F.CREATE_SEGMENT, int(s))])
             for s in rng.integers(1, 1000, 64)]
    base = blocks = 0
    while blocks < min_blocks or time.monotonic() < deadline:
        try:
            damaged, passed, bad = corruption_block(rng, base, block, rate, pool)
        except Exception:                                   # noqa: BLE001 - the decoder must never raise
            report["soak_crashes"] += 1
            report["failures"].append(f"corruption: {traceback.format_exc()}")
            break
        report["damaged_frames"] += damaged
        report["corruption_frames"] += block
        report["corruption_passed"] += passed
        report["undetected_corruptions"] += bad
        base += block
        blocks += 1
        if base + block >= 1 << 32:
            base = 0


# ---------------------------------------------------------------------------------------- main
def soak(seconds: float, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    report = {"seconds": seconds, "soak_frames": 0, "soak_crashes": 0, "soak_max_rss_mb": 0.0,
              "noise_1pct_ok": False, "undetected_corruptions": 0, "damaged_frames": 0,
              "corruption_frames": 0, "corruption_passed": 0, "fuzz_clients": 0, "fuzz_commands": 0, "fuzz_replies": 0, "fuzz_unanswered": 0,
              "failures": []}
    t0 = time.monotonic()
    end = t0 + seconds
    took = {}

    t = time.monotonic()
    fuzz_campaign(t + 0.25 * seconds, rng, report)
    took["fuzz_s"] = time.monotonic() - t
    report["rss_after_fuzz_mb"] = round(rss_mb(), 1)

    t = time.monotonic()
    flood_campaign(t + 0.1 * seconds, report)
    took["floods_s"] = time.monotonic() - t
    report["rss_after_floods_mb"] = round(rss_mb(), 1)

    t = time.monotonic()
    noise_campaign(10_000 if seconds >= 60 else max(100, int(50 * seconds)), report)
    took["noise_s"] = time.monotonic() - t
    report["rss_after_noise_mb"] = round(rss_mb(), 1)

    t = time.monotonic()
    corruption_campaign(end, rng, report)
    took["corruption_s"] = time.monotonic() - t
    report["rss_after_corruption_mb"] = round(rss_mb(), 1)

    report.update({k: round(v, 2) for k, v in took.items()})
    report["total_s"] = round(time.monotonic() - t0, 2)
    report["soak_max_rss_mb"] = round(rss_mb(), 1)
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.soak", description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="time for all campaigns together (default 60)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if a.seconds <= 0:
        ap.error("--seconds must be positive")
    report = soak(a.seconds, a.seed)
    print(json.dumps(report))
    ok = report["soak_crashes"] == 0 and report["undetected_corruptions"] == 0 and report["noise_1pct_ok"]
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
