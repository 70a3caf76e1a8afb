"""A hand moving the arm in teach mode: what `motionpath record` measures on a UR arm.

In teach mode (ur_rtde's teachMode(), the script's teach_mode()) a real arm is gravity
compensated and goes where it is pushed; its joints report where they are. With `--hand SPEC`
(the grammar of `motionpath_simulators.hand`) the simulated arm, from teachMode() until
endTeachMode(), is moved by the scripted hand: joint j follows script j (degrees from where teach
mode began), plus a tremor of `tremor` millidegrees and a reading noise of `noise` millidegrees
(standard deviation). Glitches are not simulated on the arm. endTeachMode() leaves it holding
where the hand left it.
"""

from __future__ import annotations

import math
import random

import numpy as np

from ..hand import HandSpec, script_deg

MILLIDEG = math.pi / 180.0 / 1000.0


class ArmHand:
    """The hand on the six joints."""

    def __init__(self, spec: HandSpec) -> None:
        self.spec = spec
        self.rng = random.Random(spec.seed)
        self._phase = np.array([self.rng.uniform(0.0, 2.0 * math.pi) for _ in range(6)])

    def q(self, origin: np.ndarray, t_s: float) -> np.ndarray:
        """The joints (6,) rad `t_s` after teach mode began at `origin`."""
        spec = self.spec
        path = np.array([script_deg(spec, j, t_s) for j in range(6)]) * math.pi / 180.0
        wobble = spec.tremor * MILLIDEG * np.sin(2.0 * math.pi * spec.tremor_hz * t_s + self._phase)
        noise = np.array([self.rng.gauss(0.0, spec.noise * MILLIDEG) for _ in range(6)])
        return origin + path + wobble + noise
