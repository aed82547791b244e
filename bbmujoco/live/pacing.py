"""The loop paced to the wall clock, one control period at a time, late periods counted.

Period ``k`` must be done by ``t0 + (k + 1) * period / speed`` of the wall clock. A period
done after its deadline is late: it is counted and its lag kept; the loop then goes on at
once to catch up. A loop more than :data:`MAX_CATCH_UP` behind gives up the lost time (it
starts counting anew from now) rather than running the machine fast to make it up.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

#: Wall time a late loop may catch up, s; beyond it the lost time is dropped.
MAX_CATCH_UP = 0.1
#: Late periods remembered for :meth:`Pacer.recent_worst`.
LATE_KEPT = 10_000


class Pacer:
    """Deadlines one control period apart on the wall clock, from the first :meth:`restart`.

    Parameters
    ----------
    period : float
        The control period, s of simulated time.
    clock, sleep : callable
        The wall clock (s) and how to wait (s): ``time.perf_counter`` and ``time.sleep``
        (tests pass a fake pair).

    Attributes
    ----------
    periods, late : int
        Periods paced since the start, and how many of them ran late.
    lag, worst_lag : float
        The last period's lag and the worst since the start, s (negative: early).
    dropped : float
        Wall time given up by falling more than :data:`MAX_CATCH_UP` behind, s.
    """

    def __init__(
        self,
        period: float,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.period, self._clock, self._sleep = period, clock, sleep
        self.speed = 1.0
        self.periods = self.late = 0
        self.lag = self.worst_lag = self.dropped = 0.0
        self.simulated = 0.0  # s of simulated time paced
        self._wall = 0.0  # s of wall time paced, up to the last pause or restart
        self._running = False
        self._since = self._next = 0.0  # wall clock of the last restart and the next deadline
        self._late_log: deque[tuple[int, float]] = deque(maxlen=LATE_KEPT)  # (period, lag)

    def restart(self, speed: float | None = None) -> None:
        """Start the deadlines anew from now (after a pause, or at a new ``speed``)."""
        self.pause()
        if speed is not None:
            self.speed = speed
        self._running = True
        self._since = now = self._clock()
        self._next = now + self.period / self.speed

    def pause(self) -> None:
        """Stop the wall clock of the real-time factor until :meth:`restart`."""
        if self._running:
            self._wall += self._clock() - self._since
            self._running = False

    @property
    def real_time_factor(self) -> float:
        """Simulated time over the wall time spent running (1 at speed 1 when on time)."""
        wall = self._wall + (self._clock() - self._since if self._running else 0.0)
        return self.simulated / wall if wall > 0 else 0.0

    def recent_worst(self, periods: int) -> float:
        """The worst lag of the last ``periods`` periods, s (0 when none was late)."""
        since = self.periods - periods
        # a copy, taken at once: the loop's thread appends to the log while the server reads
        late = self._late_log.copy()
        return max((lag for k, lag in late if k > since), default=0.0)

    def wait(self) -> float:
        """Close a period whose work is done: count it, wait for its deadline; return its lag."""
        now = self._clock()
        self.lag = lag = now - self._next
        self.periods += 1
        self.simulated += self.period
        if lag > 0:
            self.late += 1
            self.worst_lag = max(self.worst_lag, lag)
            self._late_log.append((self.periods, lag))
            if lag > MAX_CATCH_UP:
                self.dropped += lag
                self._next = now
        else:
            self._sleep(-lag)
        self._next += self.period / self.speed
        return lag
