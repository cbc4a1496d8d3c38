"""The beam-penetration colour CRT of a random-scan display.

Two phosphor layers are coated on the face plate: red outside, green under
it. How deep the electrons go — set by the beam's accelerating voltage —
decides which layer lights: a slow beam excites only the red layer, a fast
one passes through it into the green layer, and voltages in between give the
mixtures orange and yellow. So there are exactly four colours, chosen per
vector by the display processor's ``SET_COLOUR 0..3`` (course notes, "Beam
Penetration CRT"; Hearn & Baker, *Computer Graphics*, section 2-1).

Changing the accelerating potential by kilovolts is slow; the deflection
must be re-trimmed too, so the hardware waits after every colour change. The
wait is ``VectorTiming.colour_settle_cycles`` of the display processor: 1,000
cycles (100 µs) in ``BEAM_PENETRATION_TIMING``, a modelling figure of the
order the literature describes qualitatively, not a measured one.

The tube keeps one ``devices.crt.CRT`` per layer and splits each beam
sample's energy between them by the colour's mixture (``MIXTURE``).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from devices.crt import CRT
from devices.phosphor import DecayComponent, Phosphor, PhosphorLayer
from devices.random_scan import VectorTiming

COLOURS = ("red", "orange", "yellow", "green")

# Share of a sample's energy that reaches (red layer, green layer) at each beam voltage.
MIXTURE = np.array([
    [1.00, 0.00],      # 0 red: low voltage, stopped in the outer layer
    [0.75, 0.30],      # 1 orange
    [0.50, 0.60],      # 2 yellow
    [0.05, 1.00],      # 3 green: high voltage, through to the inner layer
], dtype=np.float32)

# Layer phosphors. Decay shapes are medium persistence (a few ms to 10 %),
# chosen to refresh flicker-free at 60 Hz like the P1/P31 vector screens.
RED_LAYER = Phosphor(
    name="penetration-red",
    layers=(PhosphorLayer("red", (1.0, 0.12, 0.05),
                          (DecayComponent(0.9, 1.2e-3), DecayComponent(0.1, 8e-3)), 620.0),),
    description="outer red layer of a beam-penetration screen",
    source="modelling choice: medium persistence, 620 nm",
)
GREEN_LAYER = Phosphor(
    name="penetration-green",
    layers=(PhosphorLayer("green", (0.15, 1.0, 0.2),
                          (DecayComponent(0.9, 1.2e-3), DecayComponent(0.1, 8e-3)), 530.0),),
    description="inner green layer of a beam-penetration screen",
    source="modelling choice: medium persistence, 530 nm",
)

BEAM_PENETRATION_TIMING = replace(VectorTiming(), colour_settle_cycles=1000)


class BeamPenetrationCRT:
    """A two-layer colour tube with the ``CRT`` interface plus ``colour=`` on ``deposit``."""

    colour_planes = True        # the display processor passes each sample's colour index

    def __init__(self, width: int = 1024, height: int = 1024):
        self.width, self.height = int(width), int(height)
        self.red = CRT(width, height, RED_LAYER)
        self.green = CRT(width, height, GREEN_LAYER)
        self.phosphor = "beam-penetration"

    @property
    def time_ns(self) -> int:
        return self.red.time_ns

    def advance_to(self, t_ns) -> None:
        self.red.advance_to(t_ns)
        self.green.advance_to(t_ns)

    def deposit(self, x, y, t_ns, energy, colour=None) -> None:
        """Split each sample's energy between the layers by its colour index (0..3; others wrap)."""
        energy = np.asarray(energy, dtype=np.float32)
        if colour is None:
            colour = np.full(energy.shape, 3, dtype=np.int16)
        mix = MIXTURE[np.asarray(colour, dtype=np.int64) % len(COLOURS)]
        for layer, share in ((self.red, mix[:, 0]), (self.green, mix[:, 1])):
            keep = share > 0
            if keep.any():
                layer.deposit(np.asarray(x)[keep], np.asarray(y)[keep], np.asarray(t_ns)[keep],
                              energy[keep] * share[keep])

    def luminance(self) -> np.ndarray:
        return self.red.luminance() + self.green.luminance()

    def image(self, size=None) -> np.ndarray:
        """H x W x 3 uint8: both layers' pictures added (``size``: shown at that size, ``CRT.image``)."""
        total = self.red.image(size=size).astype(np.uint16) + self.green.image(size=size)
        return np.minimum(total, 255).astype(np.uint8)

    def set_phosphor(self, name) -> None:
        raise ValueError("a beam-penetration tube's phosphors are its two layers; they cannot be changed")

    def clear(self) -> None:
        self.red.clear()
        self.green.clear()
