"""Submissions run isolated: a spawned process per submission and case, under limits.

A user's controller is code the benchmark does not trust. Each of its cases runs in a
process of its own (multiprocessing's spawn context: a fresh interpreter), which
:func:`call_isolated` waits for at most the case's limit and kills past it. In that process
the controller is wrapped by :class:`~bbmujoco.analysis.benchmark.timing.TimedController`
with :class:`Limits`: each ``command()`` is timed there, and a call longer than the period
limit is a deadline miss (the real rig would have missed that period); a case may miss
:attr:`Limits.misses` deadlines (default none) and the next miss ends it, failed. A
``command()`` that raises or returns a voltage that is not a finite number ends its case,
failed, the same way (:class:`Disqualified`). A process that exits without a result (an
``os._exit``, a crash) or outlives its limit fails its case too. Whatever a submission does,
the board goes on. :data:`UNTIMED` keeps the process and drops the clock: the study scores its
own example that way, so that its numbers do not depend on how busy the machine is.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bbmujoco.simulation.sensors import CONTROL_PERIOD

__all__ = [
    "PERIOD_FACTOR",
    "STARTUP",
    "UNTIMED",
    "Disqualified",
    "Limits",
    "WorkerLost",
    "call_isolated",
]

#: Default limit per ``command()``: this many control periods (the grading machine is not
#: the rig's real-time target; ``--period-limit`` sets the rig's own 10 ms).
PERIOD_FACTOR = 5.0
#: Time a case's process may take beyond its periods' limits, s: to start, import and design.
STARTUP = 60.0
#: Time a process that sent its result has to exit before it is killed, s.
EXIT_WAIT = 5.0


class Disqualified(Exception):
    """A submission broke a rule in the middle of a case (the message says which)."""


class WorkerLost(Exception):
    """An isolated process gave no result: it exited, or it was killed past its limit."""


@dataclass(frozen=True)
class Limits:
    """The limits a submission runs under.

    Attributes
    ----------
    period : float
        Wall time a ``command()`` call may take, measured in the worker, s.
    misses : int
        Deadline misses a case may have; the next one fails it.
    case : float or None
        Wall time a case's process may take, s; None for :data:`STARTUP` plus the case's
        periods times ``period`` (the most a controller meeting every deadline needs).
    """

    period: float = PERIOD_FACTOR * CONTROL_PERIOD
    misses: int = 0
    case: float | None = None

    def for_case(self, duration: float) -> float:
        """The wall-time limit of a case ``duration`` s long, s."""
        if self.case is not None:
            return self.case
        return STARTUP + round(duration / CONTROL_PERIOD) * self.period


#: No wall-time limits (each case still in a process of its own, its voltages still checked):
#: for code the caller trusts, whose score must not depend on the machine's load.
UNTIMED = Limits(period=math.inf, case=math.inf)


def _child(sender: Any, func: Callable[..., Any], args: tuple) -> None:
    """In the isolated process: send ``func(*args)`` back; Ctrl-C is the parent's.

    What the code prints goes to standard error, so that the parent's output (a JSON
    leaderboard) stays its own.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    sys.stdout = sys.stderr
    sender.send(func(*args))
    sender.close()


def call_isolated(func: Callable[..., Any], args: tuple, timeout: float) -> Any:
    """``func(*args)`` in a spawned process of its own, killed after ``timeout`` s (inf: never).

    ``func`` and ``args`` must pickle, and so must the result.

    Raises
    ------
    WorkerLost
        If the process exits without a result or is still running after ``timeout`` s
        (it is killed then).
    """
    context = multiprocessing.get_context("spawn")
    receiver, sender = context.Pipe(duplex=False)
    process = context.Process(target=_child, args=(sender, func, args))
    process.start()
    sender.close()  # the child holds the only sending end: its exit means end of file
    try:
        if not receiver.poll(None if math.isinf(timeout) else timeout):
            raise WorkerLost(f"no result within the case limit of {timeout:g} s (killed)")
        try:
            result = receiver.recv()
        except EOFError:
            process.join()
            raise WorkerLost(f"its process exited with code {process.exitcode}") from None
        process.join(EXIT_WAIT)
        return result
    finally:  # past the limit, on Ctrl-C, or slow to exit: it goes
        receiver.close()
        if process.is_alive():
            process.kill()
        process.join()
