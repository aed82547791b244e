"""The ball-position reference of a run: piecewise constant over time."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco.errors import InvalidReference


@dataclass(frozen=True)
class Reference:
    """A piecewise-constant ball reference: ``values[i]`` (m) from ``times[i]`` (s) on.

    ``times`` start at 0 and increase strictly; every value and time is finite.

    Raises
    ------
    InvalidReference
        If the schedule breaks those rules.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        times = tuple(float(t) for t in self.times)
        values = tuple(float(r) for r in self.values)
        if not times or len(times) != len(values):
            raise InvalidReference(
                f"a reference needs as many times as values, at least one; got {len(times)} "
                f"times and {len(values)} values"
            )
        if not all(math.isfinite(v) for v in (*times, *values)):
            raise InvalidReference(
                f"reference times and values must be finite, got {times}, {values}"
            )
        if times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise InvalidReference(
                f"reference times must start at 0 s and increase strictly, got {list(times)}"
            )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def constant(cls, r: float) -> Reference:
        """The reference ``r`` (m) from t = 0."""
        return cls((0.0,), (float(r),))

    @classmethod
    def schedule(cls, items: list[tuple[float, float]], initial: float) -> Reference:
        """A reference from ``(r, t)`` items: ``r`` metres from ``t`` seconds.

        Before the first item's time the reference is ``initial`` (m), e.g. the ball's
        starting position.
        """
        times = [t for _, t in items]
        values = [r for r, _ in items]
        if items and items[0][1] > 0:
            times.insert(0, 0.0)
            values.insert(0, float(initial))
        return cls(tuple(times), tuple(values))

    def check(self, beam_length: float) -> None:
        """Every reference must lie on the beam, 0 < r < L (m)."""
        for r in self.values:
            if not 0.0 < r < beam_length:
                raise InvalidReference(
                    f"reference {r} m must be in (0, {beam_length}) m (on the beam)"
                )

    def at(self, t: ArrayLike) -> NDArray[np.float64]:
        """The reference at time(s) ``t`` (s), m."""
        i = np.searchsorted(self.times, np.asarray(t, dtype=float) + 1e-12, side="right") - 1
        return np.asarray(self.values)[np.maximum(i, 0)]
