"""A hand turning a servo while its torque is off: what `motionpath record` measures.

A real servo with Torque Enable = 0 does not drive: its shaft turns freely and Present
Position follows whatever turns it. With `--hand SPEC` (the grammar of
`motionpath_simulators.hand`) each servo, from the moment its torque goes from on to off (the
recorder releasing it), is turned by the scripted hand (its script by its place on the bus),
plus

* tremor: the hand's physiological tremor, a wobble of `tremor` ticks at about `tremor_hz`
  whose phase drifts (so it is not one clean sine): real motion of the shaft;
* noise: the encoder's reading jitter, `noise` ticks (standard deviation) on every reading of
  Present Position (not on the shaft);
* glitches: now and then (`glitch` per second) a reading 60..200 ticks off for 3 ms, the kind
  of outlier a recording must survive.

When torque comes back on the hand lets go: the servo holds where it is (after the goal is set
to the present position, as the driver does).
"""

from __future__ import annotations

import math
import random

from ..hand import HandSpec, HandSpecError, parse_hand, script_deg

__all__ = ["Hand", "HandSpec", "HandSpecError", "parse_hand"]

TICKS_PER_DEG = 4096 / 360.0
GLITCH_S = 0.003
GLITCH_TICKS = (60.0, 200.0)


class Hand:
    """The hand on one servo (its `index` on the bus picks its script)."""

    def __init__(self, spec: HandSpec, index: int, dxl_id: int) -> None:
        self.spec = spec
        self.index = index
        self.rng = random.Random(spec.seed * 1000 + dxl_id)
        self.released_s: float | None = None
        self.origin_ticks = 0.0
        self._phase = self.rng.uniform(0.0, 2.0 * math.pi)
        self._drift = 0.0
        self._glitch_until = -1.0
        self._glitch_ticks = 0.0

    @property
    def holding(self) -> bool:
        """The hand is on the servo (its torque is off since it was released)."""
        return self.released_s is not None

    def release(self, now_s: float, position_ticks: float) -> None:
        """Torque went off at `now_s` with the shaft at `position_ticks`: the hand takes it."""
        self.released_s = now_s
        self.origin_ticks = position_ticks

    def let_go(self) -> None:
        self.released_s = None

    def shaft_ticks(self, now_s: float, dt_s: float) -> float:
        """The shaft's position (ticks, user frame) at `now_s`: script plus tremor."""
        t = now_s - (now_s if self.released_s is None else self.released_s)
        self._drift += self.rng.gauss(0.0, 1.0) * math.sqrt(max(dt_s, 0.0)) * 2.0
        wobble = self.spec.tremor * math.sin(
            2.0 * math.pi * self.spec.tremor_hz * t + self._phase + self._drift
        )
        return self.origin_ticks + TICKS_PER_DEG * script_deg(self.spec, self.index, t) + wobble

    def reading_offset(self, now_s: float, dt_s: float) -> float:
        """What a reading of Present Position adds to the shaft's position now (ticks)."""
        spec = self.spec
        if now_s >= self._glitch_until and spec.glitch and self.rng.random() < spec.glitch * dt_s:
            self._glitch_until = now_s + GLITCH_S
            self._glitch_ticks = self.rng.choice((-1.0, 1.0)) * self.rng.uniform(*GLITCH_TICKS)
        glitch = self._glitch_ticks if now_s < self._glitch_until else 0.0
        return self.rng.gauss(0.0, spec.noise) + glitch if spec.noise else glitch
