"""A scripted hand: what moves a simulated machine while it is taught (`motionpath record`).

The simulators whose machine can be moved by hand (a Dynamixel servo with its torque off, a UR
arm in teach mode) take ``--hand SPEC``. The hand makes point-to-point moves with the
minimum-jerk profile of human reaching (T. Flash and N. Hogan, "The coordination of arm
movements", J. Neurosci. 5, 1985: x(s) = 10 s^3 - 15 s^4 + 6 s^5) and holds, each axis its own
script, from the moment the machine is released; each simulator adds the tremor, the noise and
the glitches of its own readings (`dynamixel.hand`, `ur.hand`). Grammar, comma-separated
``key=value`` (or empty / ``on`` for the defaults, ``off`` for no hand)::

    delay=S      seconds after the release before the hand moves (default 0.5)
    scale=F      the scripts' amplitudes times F (default 1)
    speed=F      the scripts played F times as fast (default 1)
    noise=N      reading noise, standard deviation (default 0.6 ticks on a servo)
    tremor=N     tremor amplitude (default 1.0 ticks on a servo)
    tremor_hz=HZ tremor frequency (default 9)
    glitch=RATE  glitches (a reading far off for a few ms) per second (default 0.5)
    seed=N       random seed of noise, tremor drift and glitches (default 0)

Units of `noise` and `tremor` are the simulator's (ticks; on the UR arm, millidegrees).
"""

from __future__ import annotations

from dataclasses import dataclass

#: Per axis (by its place), the hand's moves: (move time s, target deg from where the axis was
#: released, hold s afterwards). A pan-like sweep, a tilt-like nod, then variations.
SCRIPTS: tuple[tuple[tuple[float, float, float], ...], ...] = (
    ((1.4, -35.0, 0.3), (2.0, 40.0, 0.4), (1.1, 12.0, 0.2), (1.2, 0.0, 0.0)),
    ((1.2, 12.0, 0.5), (1.6, -8.0, 0.6), (1.0, 5.0, 0.3), (1.1, 0.0, 0.0)),
    ((1.6, 20.0, 0.8), (1.8, -15.0, 0.4), (1.4, 0.0, 0.0)),
)


class HandSpecError(ValueError):
    """A --hand spec that does not parse."""


@dataclass(frozen=True)
class HandSpec:
    delay_s: float = 0.5
    scale: float = 1.0
    speed: float = 1.0
    noise: float = 0.6
    tremor: float = 1.0
    tremor_hz: float = 9.0
    glitch: float = 0.5
    seed: int = 0


_KEYS = {
    "delay": ("delay_s", float, 0.0, 60.0),
    "scale": ("scale", float, 0.0, 100.0),
    "speed": ("speed", float, 0.01, 100.0),
    "noise": ("noise", float, 0.0, 1000.0),
    "tremor": ("tremor", float, 0.0, 1000.0),
    "tremor_hz": ("tremor_hz", float, 0.1, 100.0),
    "glitch": ("glitch", float, 0.0, 100.0),
    "seed": ("seed", int, 0, 2**31),
}


def parse_hand(spec: str) -> HandSpec | None:
    """The hand of a --hand spec (module docstring); None for "off"."""
    text = spec.replace(" ", "")
    if text == "off":
        return None
    values: dict = {}
    for item in text.split(","):
        if not item or item == "on":
            continue
        key, sep, value = item.partition("=")
        if not sep or key not in _KEYS:
            raise HandSpecError(
                f"hand item {item!r}: expected key=value with key one of {', '.join(_KEYS)}"
            )
        field, kind, lo, hi = _KEYS[key]
        try:
            number = kind(value)
        except ValueError as exc:
            raise HandSpecError(f"hand item {item!r}: {exc}") from exc
        if not lo <= number <= hi:
            raise HandSpecError(f"hand item {item!r}: {key} must be within {lo}..{hi}")
        values[field] = number
    return HandSpec(**values)


def minimum_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def script_deg(spec: HandSpec, index: int, t_s: float) -> float:
    """Where axis `index`'s script has it `t_s` after the release (deg from the origin)."""
    script = SCRIPTS[index % len(SCRIPTS)]
    sign = -1.0 if (index // len(SCRIPTS)) % 2 else 1.0
    t = (t_s - spec.delay_s) * spec.speed
    at = 0.0
    for move_s, target, hold_s in script:
        if t < move_s:
            return sign * spec.scale * (at + (target - at) * minimum_jerk(t / move_s))
        t -= move_s
        at = target
        if t < hold_s:
            break
        t -= hold_s
    return sign * spec.scale * at
