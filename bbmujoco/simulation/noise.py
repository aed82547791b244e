"""The motor noise: Gaussian samples held over a fixed time, and where they change in a period.

Band-limited white noise added to the voltage: a new Gaussian sample every
:data:`NOISE_HOLD` s with variance Sw / hold, Sw = (fraction * rated voltage)^2 V^2 s.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from bbmujoco.machine.params import BallBeamParams

#: Motor-noise samples are held this long, s (the report's Sw_time).
NOISE_HOLD = 0.006
#: The observer is designed for the report's 1 % motor noise.
DESIGN_NOISE = 0.01


def motor_noise_intensity(p: BallBeamParams, fraction: float) -> float:
    """Sw = (fraction * rated voltage)^2, V^2 s."""
    return (fraction * p.rated_voltage) ** 2


class HoldSchedule:
    """Where the held motor noise changes within each control period.

    Period ``k`` (``n_sub`` steps) is split at the noise-hold boundaries (a new sample every
    ``n_hold`` steps from t = 0); the pattern repeats every lcm(n_sub, n_hold) steps, so it
    is computed once for one cycle.
    """

    def __init__(self, n_sub: int, n_hold: int) -> None:
        self.n_sub, self.n_hold = n_sub, n_hold
        self.cycle = math.lcm(n_sub, n_hold) // n_sub  # control periods per cycle
        self.samples_per_cycle = self.cycle * n_sub // n_hold
        patterns = []
        for k in range(self.cycle):
            chunks, j, end = [], k * n_sub, (k + 1) * n_sub
            while j < end:
                nxt = min(end, (j // n_hold + 1) * n_hold)
                chunks.append((j // n_hold, nxt - j))
                j = nxt
            patterns.append(tuple(chunks))
        self._patterns = tuple(patterns)

    def period(self, k: int) -> tuple[int, tuple[tuple[int, int], ...]]:
        """Control period ``k`` as ``(first, chunks)``: ``(offset, steps)`` pairs covering it.

        Chunk ``(offset, steps)`` holds noise sample ``first + offset`` for ``steps`` steps.
        Nothing is built per call: the loop asks once every control period.
        """
        cycles, phase = divmod(k, self.cycle)
        return cycles * self.samples_per_cycle, self._patterns[phase]

    def samples_for(self, periods: int) -> int:
        """How many noise samples ``periods`` whole control periods hold."""
        return (periods * self.n_sub - 1) // self.n_hold + 1

    def held(self, periods: int) -> NDArray[np.int64]:
        """Index of the noise sample held at the start of each of ``periods`` periods."""
        return np.arange(periods) * self.n_sub // self.n_hold


def noise_samples(
    p: BallBeamParams, fraction: float, n_samples: int, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Held motor-noise samples, V: Gaussian with variance Sw / hold (zeros if no noise)."""
    if fraction <= 0:
        return np.zeros(n_samples)
    sigma = math.sqrt(motor_noise_intensity(p, fraction) / NOISE_HOLD)
    return sigma * rng.standard_normal(n_samples)
