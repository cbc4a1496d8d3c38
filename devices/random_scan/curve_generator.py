"""The display processor's curve hardware: the arc DDA (ARC) and the cubic Bezier generator (BEZIER).

Both executors (one instruction at a time and in bulk) call ``curve_motion``, so they agree
to the bit.  A curve's shape, cycles and step times do not depend on where the beam is: the
result is the beam's path *relative to its start* and times relative to the instruction's
start, cached per instruction (words, transform, line style, pen state, timing).

ARC -- the arc DDA of the course notes (Ch. 5, "Arc Generation using DDA Algorithm",
``../shared/source/001_0e8c7e3ad06f75f3.txt``).  From x = R cos A + x0, y = R sin A + y0 the
notes derive dx = -(y - y0) dA, dy = (x - x0) dA, i.e. one step

    x' = x - (y - y0) dA,      y' = y + (x - x0) dA          (both from the *old* point)

with dA = min(0.1, 1 / (3.2 (|x - x0| + |y - y0|))) from the starting point.  What the notes'
step 4 gets wrong, and what this generator does instead:

* the sign slip: their in-place pair reads ``y = y - (x - x0) * dA``; the derivation (and the
  first line of their own step 4) has ``+``: with ``-`` the point spirals off the circle
  instead of turning counter-clockwise about the centre;
* the muddled loop: ``for (angle = 0; angle < A; angle++)`` counts whole radians while the
  body also adds dA to ``angle``, and the body mixes ``x_old``/``x_new``/``x``.  Here the
  loop is a step counter: n = ceil(|A| / dA) steps (the notes' ``while angle < A``, angle +=
  dA), and dA is then shrunk to A / n so that the n-th step lands on the sweep angle
  exactly instead of overshooting it by up to one dA; every step uses the old (x, y) for
  both updates, as the derivation says.

The simultaneous update multiplies the radius vector by (1 + i dA) each step: its length
grows by sqrt(1 + dA^2) per step, about pi / 3.2 ~ 1 screen unit over a full turn whatever
the radius (less than 0.25 unit over a quarter circle).  The step counter is 14 bits
(``devices.isa.ARC_MAX_STEPS``): a longer arc takes wider steps.  The arc runs in
display-file units; under a segment transformation every DDA point goes through the
matrix multiplier (a circle becomes the transformed ellipse).  The beam ends at the last
DDA point rounded to whole units (the beam register's resolution).

BEZIER -- cubic, by forward differencing in integers (the notes, Ch. 5, "Equations
describing the Bezier Curves": x = x4 u^3 + 3 x3 u^2 (1-u) + 3 x2 u (1-u)^2 + x1 (1-u)^3).
With P0 the beam and P1..P3 relative to it, n steps of u = k/n: n^3 P(k/n) = a k^3 +
b n k^2 + c n^2 k with a = 3P1 - 3P2 + P3, b = -6P1 + 3P2, c = 3P1 -- integers, stepped by
three integer adders (first, second and third differences), then scaled by 1/n^3.  Every
point is exact (the test compares with the Bernstein form in fractions), and the last is P3.

Cost (``VectorTiming``): the opcode and operand words, ``transform_cycles`` per transformed
coordinate pair, ``bezier_setup_cycles`` for the differences, then
``curve_cycles(n, L)`` = max(ceil(n / curve_steps_per_cycle), ceil(L / slew)) with the
beam on; the n steps are spread evenly over those cycles (step k ends at
floor(k * cycles * cycle_ns / n) ns).  Line styles run along the whole curve (the pattern
generator is clocked by the curve generator): steps whose middle falls in a gap are
not drawn, and the rows handed on are marked solid.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from devices.isa import ARC_MAX_STEPS, ARC_UNITS_PER_TURN, DISPLAY_ISA, FIXED_ONE
from devices.random_scan.sampling import KIND_JOINED, KIND_VECTOR
from devices.random_scan.timing import IDENTITY, LINESTYLE_PATTERNS, VectorTiming

ARC_CODE = DISPLAY_ISA["ARC"].code
BEZIER_CODE = DISPLAY_ISA["BEZIER"].code
CURVE_CODES = (ARC_CODE, BEZIER_CODE)


class CurveMotion(NamedTuple):
    """One curve instruction's work, relative to the beam at its start and to its start time."""

    fetch_cycles: int       # words, multiplier, set-up: before the beam comes on
    cycles: int             # the whole instruction
    steps: int              # generator steps
    dx: int                 # beam register after it, relative to before
    dy: int
    rows: np.ndarray        # (m, 7): x0, y0, x1, y1 (relative), t0, t1 (ns from the start), kind
    path: "CurvePath | None"    # every step, lit or not (None: no steps), for ``beam_at``


class CurvePath(NamedTuple):
    """Where the beam is during a curve: the generator's step points, joined by straight chords.

    Relative to the beam motion's start -- times in ns from the instant the beam comes on
    (the end of ``fetch_cycles``), positions from the beam at the start -- so one path serves
    every place and time the instruction runs.  Step k goes from point k to point k + 1 between
    ``t[k]`` and ``t[k + 1]``; ``lit[k]`` says whether the beam is on in it (a line style's gap:
    off, the beam still moving along the curve).  Read-only arrays."""

    t: np.ndarray           # (n + 1,) int64: 0 ... the beam's cycles in ns
    x: np.ndarray           # (n + 1,) float64: 0 ... the end point (whole units)
    y: np.ndarray
    lit: np.ndarray         # (n,) bool


def path_at(path: CurvePath, r):
    """Position (x, y relative) and whether lit, ``r`` ns (int, or an int array) after the path starts;
    ``r`` is clipped to the path (before it: its start, unlit there only if step 0 is unlit)."""
    t = path.t
    n = len(t) - 1
    k = np.clip(np.searchsorted(t, r, side="right") - 1, 0, n - 1)
    s0, s1 = t[k], t[k + 1]
    span = s1 - s0
    f = np.where(span > 0, (np.clip(r, s0, s1) - s0) / np.where(span > 0, span, 1), 1.0)
    x = path.x[k] + (path.x[k + 1] - path.x[k]) * f
    y = path.y[k] + (path.y[k + 1] - path.y[k]) * f
    return x, y, path.lit[k]


def arc_dda(dxc: int, dyc: int, sweep: int) -> np.ndarray:
    """The arc DDA's points relative to the centre, complex, in display-file units: the start
    (-dxc, -dyc) and one point per step (see the module docstring)."""
    r = abs(dxc) + abs(dyc)
    d_a = 0.1 if r == 0 else min(0.1, 1.0 / (3.2 * r))
    angle = sweep * 2.0 * math.pi / ARC_UNITS_PER_TURN
    n = min(math.ceil(abs(angle) / d_a), ARC_MAX_STEPS)
    z = np.empty(n + 1, dtype=np.complex128)
    z[0] = complex(-dxc, -dyc)
    if n:
        z[1:] = complex(1.0, angle / n)      # (x + iy)(1 + i dA) = (x - y dA) + i (y + x dA)
    return np.multiply.accumulate(z)


def bezier_forward_differences(p1, p2, p3, n: int) -> np.ndarray:
    """n^3 times the cubic's points at u = k/n, k = 0..n (int64, (n+1, 2)), P0 = 0, by integer
    forward differencing."""
    p1, p2, p3 = (np.asarray(p, dtype=np.int64) for p in (p1, p2, p3))
    a = 3 * p1 - 3 * p2 + p3
    b = -6 * p1 + 3 * p2
    c = 3 * p1
    d1 = a + b * n + c * n * n                  # first difference at k = 0
    d2 = 6 * a + 2 * b * n                      # second
    d3 = 6 * a                                  # third (constant)
    second = d2 + d3 * np.arange(n, dtype=np.int64)[:, None]          # d2 after k steps
    first = np.vstack((d1, d1 + np.cumsum(second[:-1], axis=0)))      # d1 after k steps
    return np.vstack((np.zeros((1, 2), dtype=np.int64), np.cumsum(first, axis=0)))


def _dashes(lengths: np.ndarray, linestyle: int) -> np.ndarray | None:
    """Steps lit by the line-style pattern run along the curve (None: all of them)."""
    pattern = LINESTYLE_PATTERNS.get(int(linestyle))
    if pattern is None:
        return None
    period, ons = pattern
    mid = (np.cumsum(lengths) - lengths / 2) % period
    on = np.zeros(len(lengths), dtype=bool)
    for lo, hi in ons:
        on |= (mid >= lo) & (mid < hi)
    return on


@lru_cache(maxsize=4096)
def curve_motion(timing: VectorTiming, code: int, imm: int, operands: tuple, transform: tuple,
                 linestyle: int, pen_down: bool) -> CurveMotion:
    """ARC or BEZIER (opcode ``code``) with its immediate and signed operands, under ``transform``."""
    ident = transform == IDENTITY
    a, b, c, d = transform[:4]
    if code == ARC_CODE:
        dxc, dyc, sweep = operands
        z = arc_dda(dxc, dyc, sweep)
        rel = z - z[0]
        x, y = rel.real, rel.imag
        if not ident:
            x, y = (a * x + b * y) / FIXED_ONE, (c * x + d * y) / FIXED_ONE
        fetch = 4 + (0 if ident else timing.transform_cycles)
    elif code == BEZIER_CODE:
        pts = [operands[0:2], operands[2:4], operands[4:6]]
        if not ident:
            pts = [((a * px + b * py) // FIXED_ONE, (c * px + d * py) // FIXED_ONE) for px, py in pts]
        n = max(1, imm)
        q = bezier_forward_differences(*pts, n)
        x, y = q[:, 0] / n ** 3, q[:, 1] / n ** 3
        fetch = 7 + timing.bezier_setup_cycles + (0 if ident else 3 * timing.transform_cycles)
    else:
        raise ValueError(f"opcode {code:#04x} is not a curve")
    steps = len(x) - 1
    dx, dy = int(np.rint(x[-1])), int(np.rint(y[-1]))
    x = x.copy()
    y = y.copy()
    x[-1], y[-1] = dx, dy                       # the beam register holds whole units
    seg = np.hypot(np.diff(x), np.diff(y))
    beam = timing.curve_cycles(steps, float(seg.sum())) if steps else 0
    ns = timing.cycle_ns
    t = fetch * ns + (np.arange(steps + 1, dtype=np.int64) * (beam * ns)) // max(steps, 1)
    kind = np.full(steps, KIND_JOINED, dtype=np.float64)
    if steps:
        kind[0] = KIND_JOINED if pen_down else KIND_VECTOR
    rows = np.column_stack((x[:-1], y[:-1], x[1:], y[1:], t[:-1], t[1:], kind)).astype(np.float64)
    on = _dashes(seg, linestyle) if steps else None
    path = None
    if steps:
        path = CurvePath(t - t[0], x, y, np.ones(steps, dtype=bool) if on is None else on)
        for a in path:
            a.flags.writeable = False
    if on is not None:
        follows_gap = np.concatenate(([False], ~on[:-1]))
        rows[follows_gap, 6] = KIND_VECTOR
        rows = rows[on]
    rows.flags.writeable = False
    return CurveMotion(fetch, fetch + beam, steps, dx, dy, rows, path)
