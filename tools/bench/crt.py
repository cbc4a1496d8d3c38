"""Benchmark of the CRT model: deposit and decay against the numpy primitives they are built on.

``run()`` returns ratios (bigger is better for ``deposit_vs_bincount``, smaller for the
``decay_*`` ones), measured as best of N with ``time.perf_counter``:

* ``deposit_vs_bincount``: samples per second of ``CRT.deposit`` (200,000 samples along
  vectors on a 1024 x 1024 P31 tube, times spread over the batch) divided by samples per
  second of ``np.bincount(index, weights, minlength=H*W)`` over the same pixel indices.
* ``deposit_indexed_vs_bincount``: the same for ``CRT.deposit_indexed`` of the same samples
  placed once (``pixel_index``) and ordered by bands of 8 rows, as a replayed random-scan
  frame deposits them.
* ``decay_vs_multiply``: one ``advance_to`` step of 1/60 s on a lit tube, divided by an
  in-place float32 multiply of a buffer as large as all of the tube's state.
* ``decay_worst_vs_multiply``: the same for a step long enough that every lazily scaled
  buffer must be rescaled (the most a step can cost).
* ``image_ms`` / ``image_512_ms``: ``CRT.image()`` of a lit 1024 x 1024 (512 x 512) P31 tube,
  the 200,000 vector samples drawn with the normal spot 1 ms before.
"""
from __future__ import annotations

import time

import numpy as np

from tools.bench import best_of

from devices.crt import CRT

SIZE = 1024
SAMPLES = 200_000
SAMPLE_NS = 10                 # one beam sample every 10 ns along a vector


def _best(fn, repeats: int) -> float:
    return best_of(fn, repeat=repeats)


def _vector_samples(rng: np.random.Generator, n: int):
    """Beam samples one pixel apart along random vectors, as a vector generator makes them."""
    xs, ys = [], []
    total = 0
    while total < n:
        x0, y0, x1, y1 = rng.uniform(0, SIZE - 1, 4)
        steps = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
        f = np.arange(steps) / steps
        xs.append(x0 + f * (x1 - x0))
        ys.append(y0 + f * (y1 - y0))
        total += steps
    x = np.concatenate(xs)[:n]
    y = np.concatenate(ys)[:n]
    return x, y


def run(repeats: int = 15) -> dict:
    rng = np.random.default_rng(1)
    x, y = _vector_samples(rng, SAMPLES)
    energy = np.ones(SAMPLES, dtype=np.float32)
    crt = CRT(SIZE, SIZE, "P31")
    batch_ns = SAMPLES * SAMPLE_NS
    t = np.arange(SAMPLES, dtype=np.int64) * SAMPLE_NS

    # deposit: each repetition is a new batch, advanced to its end first (not timed)
    state = {"start": 0}

    def one_deposit():
        start = state["start"]
        crt.advance_to(start + batch_ns)
        t0 = time.perf_counter()
        crt.deposit(x, y, t + start, energy)
        dt = time.perf_counter() - t0
        state["start"] = start + batch_ns
        return dt

    one_deposit()                                   # warm up
    deposit_s = min(one_deposit() for _ in range(repeats))
    index = y.astype(np.intp) * SIZE + x.astype(np.intp)
    bincount_s = _best(lambda: np.bincount(index, energy, minlength=SIZE * SIZE), repeats)

    # deposit_indexed: places worked out once, samples in bands of rows (a replayed frame)
    placed = CRT(SIZE, SIZE, "P31")
    where, span = placed.pixel_index(x, y, energy)
    band = np.argsort((y // 8).astype(np.uint8), kind="stable")
    where, band_t, band_e = where[band], t[band], energy[band]
    indexed = {"start": 0}

    def one_indexed():
        start = indexed["start"]
        placed.advance_to(start + batch_ns)
        t0 = time.perf_counter()
        placed.deposit_indexed(where, band_t, band_e, (start, start + int(t[-1])) + span[2:], t_offset=start)
        dt = time.perf_counter() - t0
        indexed["start"] = start + batch_ns
        return dt

    one_indexed()
    indexed_s = min(one_indexed() for _ in range(repeats))

    # decay: the whole state as one float32 buffer for the reference multiply
    state_floats = sum(bank.nbytes for bank in crt._bank_data) // 4
    reference = np.ones(state_floats, dtype=np.float32)
    factor = np.float32(0.999)
    multiply_s = _best(lambda: np.multiply(reference, factor, out=reference), repeats)

    frame_ns = round(1e9 / 60)

    def typical_step():
        now = crt.time_ns
        crt.deposit(x[:1000], y[:1000], np.full(1000, now, dtype=np.int64), energy[:1000])
        t0 = time.perf_counter()
        crt.advance_to(now + frame_ns)
        return time.perf_counter() - t0

    longest_tau_ns = max(crt._tau_ns)
    worst_ns = int(1.05 * 20.0 * longest_tau_ns) + 1

    def worst_step():
        now = crt.time_ns
        crt.deposit(x[:1000], y[:1000], np.full(1000, now, dtype=np.int64), energy[:1000])
        t0 = time.perf_counter()
        crt.advance_to(now + worst_ns)
        return time.perf_counter() - t0

    typical_s = min(typical_step() for _ in range(repeats))
    worst_s = min(worst_step() for _ in range(repeats))

    def lit_tube(size: int) -> CRT:
        tube = CRT(size, size, "P31")
        tube.advance_to(batch_ns)
        scale = size / SIZE
        tube.deposit(x * scale, y * scale, t, energy)
        tube.advance_to(batch_ns + 1_000_000)
        return tube

    big, small = lit_tube(SIZE), lit_tube(SIZE // 2)
    big.image()
    small.image()
    image_s = _best(big.image, repeats)
    image_512_s = _best(small.image, repeats)
    return {
        "deposit_vs_bincount": bincount_s / deposit_s,
        "deposit_indexed_vs_bincount": bincount_s / indexed_s,
        "deposit_samples_per_s": SAMPLES / deposit_s,
        "bincount_samples_per_s": SAMPLES / bincount_s,
        "decay_vs_multiply": typical_s / multiply_s,
        "decay_worst_vs_multiply": worst_s / multiply_s,
        "multiply_ms": multiply_s * 1e3,
        "image_ms": image_s * 1e3,
        "image_512_ms": image_512_s * 1e3,
    }


if __name__ == "__main__":
    import json
    print(json.dumps(run()))
