"""Submissions run isolated: a child process per submission and case, under limits.

A user's controller is code the benchmark does not trust. Each of its cases runs in a
process of its own (a fresh interpreter, started by ``subprocess``), which
:func:`call_isolated` waits for at most the case's limit and kills past it. It is a plain
child process, not a ``multiprocessing`` one, so that a process that may not have
``multiprocessing`` children of its own (a Dask worker, daemonic by default) can run a
submission's case too. In that process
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
import os
import pickle
import signal
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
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

    @property
    def load(self) -> float:
        """The wall-time limit of loading and constructing a submission, s: a case of no periods."""
        return self.for_case(0.0)


#: No wall-time limits (each case still in a process of its own, its voltages still checked):
#: for code the caller trusts, whose score must not depend on the machine's load.
UNTIMED = Limits(period=math.inf, case=math.inf)


#: What the child process runs: the parent's ``sys.path`` first (as multiprocessing's spawn
#: does), then :func:`_child` with the call, read from standard input.
_BOOT = (
    "import pickle, sys; path, call = pickle.load(sys.stdin.buffer); sys.path[:] = path; "
    "from bbmujoco.analysis.benchmark.isolation import _child; _child(call, int(sys.argv[1]))"
)


def _child(call: bytes, fd: int) -> None:
    """In the isolated process: send the pickled ``(func, args)``'s result on ``fd``.

    Ctrl-C is the parent's. What the code prints goes to standard error, so that the
    parent's output (a JSON leaderboard) stays its own.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    sys.stdout = sys.stderr
    func, args = pickle.loads(call)
    with Connection(fd, readable=False) as sender:
        sender.send(func(*args))


def call_isolated(func: Callable[..., Any], args: tuple, timeout: float) -> Any:
    """``func(*args)`` in a child process of its own, killed after ``timeout`` s (inf: never).

    ``func`` and ``args`` must pickle, and so must the result; the child imports ``func``
    by name, with this process's ``sys.path``.

    Raises
    ------
    WorkerLost
        If the process exits without a result or is still running after ``timeout`` s
        (it is killed then).
    """
    read_end, write_end = os.pipe()
    try:
        process = subprocess.Popen(
            [sys.executable, "-c", _BOOT, str(write_end)],
            stdin=subprocess.PIPE,
            pass_fds=(write_end,),
            start_new_session=True,  # the terminal's Ctrl-C is the parent's alone
        )
    finally:
        os.close(write_end)  # the child holds the only sending end: its exit means end of file
    receiver = Connection(read_end, writable=False)
    try:
        try:
            with process.stdin:
                process.stdin.write(pickle.dumps((sys.path, pickle.dumps((func, args)))))
        except BrokenPipeError:  # it died before it read the call: reported below
            pass
        if not receiver.poll(None if math.isinf(timeout) else timeout):
            raise WorkerLost(f"no result within the limit of {timeout:g} s (killed)")
        try:
            result = receiver.recv()
        except EOFError:
            raise WorkerLost(f"its process exited with code {process.wait()}") from None
        try:
            process.wait(EXIT_WAIT)
        except subprocess.TimeoutExpired:
            pass  # killed below
        return result
    finally:  # past the limit, on Ctrl-C, or slow to exit: it goes
        receiver.close()
        if process.poll() is None:
            process.kill()
        process.wait()
