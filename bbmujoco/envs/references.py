"""The ball reference of an episode, read forward one control instant at a time.

A :class:`ReferenceCursor` walks a piecewise-constant schedule with the same rule as
:meth:`~bbmujoco.simulation.reference.Reference.at` (so an episode sees the values a
:func:`~bbmujoco.simulation.loop.simulate` run of the same reference sees), without a numpy
call per step. :func:`random_steps` makes the random reference: levels drawn from the
environment's generator, each held for a drawn time, extended as the episode goes on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from bbmujoco.simulation.reference import Reference

#: Random reference levels: uniform over this share of the beam (the benchmark's 0.2-0.8 m).
LEVELS = (0.2, 0.8)
#: How long each random level is held: uniform over this range, s.
HOLD = (2.0, 5.0)
#: Slack on segment starts, s (as :meth:`Reference.at`).
_SLACK = 1e-12


class ReferenceCursor:
    """The reference at non-decreasing times, from a schedule that may grow as it is read.

    Parameters
    ----------
    times, values : list of float
        The schedule so far: ``values[i]`` (m) from ``times[i]`` (s) on; ``times[0] = 0``.
    extend : callable, optional
        Called with the cursor when a time reaches past the last segment's start; it may
        append segments (the random reference does). None: the last value holds forever.
    """

    def __init__(
        self,
        times: list[float],
        values: list[float],
        extend: Callable[[ReferenceCursor], None] | None = None,
    ) -> None:
        self.times, self.values = times, values
        self._extend = extend
        self._i = 0

    def at(self, t: float) -> float:
        """The reference at ``t`` (s, not before the last call's), m."""
        times, i = self.times, self._i
        if self._extend is not None:
            while t + _SLACK >= times[-1]:
                self._extend(self)
        while i + 1 < len(times) and times[i + 1] <= t + _SLACK:
            i += 1
        self._i = i
        return self.values[i]

    def at_each(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """The reference at each of the times ``t``, as :meth:`at` gives it at each in turn.

        The schedule is extended to the last time first, drawing what :meth:`at` would
        have drawn by then; the cursor itself does not move.

        Parameters
        ----------
        t : ndarray (k,)
            Non-decreasing times, s.

        Returns
        -------
        ndarray (k,)
            The reference at each, m.
        """
        if self._extend is not None and len(t):
            while t[-1] + _SLACK >= self.times[-1]:
                self._extend(self)
        segment = np.searchsorted(self.times, t + _SLACK, side="right") - 1
        return np.asarray(self.values)[segment]


def fixed(reference: Reference | float) -> ReferenceCursor:
    """A cursor over a fixed position (m) or a schedule."""
    if not isinstance(reference, Reference):
        reference = Reference.constant(reference)
    return ReferenceCursor(list(reference.times), list(reference.values))


def random_steps(rng: np.random.Generator, beam_length: float) -> ReferenceCursor:
    """Random steps: a level uniform over :data:`LEVELS` of the beam, held for :data:`HOLD` s.

    The draws come from ``rng`` as the episode reaches them, so they depend on the seed only.
    """
    low, high = LEVELS[0] * beam_length, LEVELS[1] * beam_length

    def extend(cursor: ReferenceCursor) -> None:
        cursor.times.append(cursor.times[-1] + float(rng.uniform(*HOLD)))
        cursor.values.append(float(rng.uniform(low, high)))

    return ReferenceCursor([0.0], [float(rng.uniform(low, high))], extend)
