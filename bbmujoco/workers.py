"""Independent tasks on worker processes, their results in the tasks' order.

One interface, two executors (both a :class:`concurrent.futures.Executor`): by default a
local pool of worker processes, or, given a scheduler address, the workers of a Dask
distributed scheduler through its client's executor (:func:`in_order`). The tasks are
submitted in order and their results come back in that order, whoever runs them.

Local workers are forked from a fork server, not from the caller: the server is a fresh
interpreter, started at the first pool, that holds no OpenGL context, thread or MuJoCo callback
of the caller, only the heavy libraries every task imports (:data:`PRELOADED`), so a worker
starts in milliseconds instead of importing them again (seconds; docs/speed.md). Each worker
gets the caller's ``sys.path`` and working folder (multiprocessing sends them with every
process it starts) and its environment as the pool starts, and imports everything else, a
user's controller module included, afresh, as a spawned one would. Workers ignore Ctrl-C,
which the parent handles by stopping the pool.
A Dask worker that dies while it runs a task has that task rescheduled on another worker by
the scheduler (up to its ``distributed.scheduler.allowed-failures``, 3 by default), so its
result is neither lost nor counted twice. Dask's workers must have the same bbmujoco
installed as this process (docs/dask.md).
"""

from __future__ import annotations

import importlib.util
import multiprocessing
import os
import re
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import BrokenExecutor, Executor, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

from bbmujoco.errors import ComputationFailed, UserError

__all__ = ["DASK_HINT", "PRELOADED", "check_scheduler", "in_order"]

#: What to install for ``--scheduler``.
DASK_HINT = "pip install 'bbmujoco[dask]'"

#: How long to wait for the scheduler to answer, s.
CONNECT_TIMEOUT = 10.0

_ADDRESS = re.compile(r"[a-z][a-z0-9+]*://\S+")

#: What the fork server imports once, for every local worker forked from it: the third-party
#: libraries behind the tasks (python-control alone takes seconds: scipy.signal, scipy.stats,
#: matplotlib.pyplot). Nothing of bbmujoco or a user's, which each worker imports as it
#: unpickles its task, nor MuJoCo, which reads ``MUJOCO_GL`` as it is imported (and takes
#: a fraction of a second); a library not installed is skipped. What these read from the
#: environment as they are imported (``OPENBLAS_NUM_THREADS``, ``MPLBACKEND``) is the
#: server's, the caller's when the first pool started.
PRELOADED = (
    "numpy",
    "scipy.linalg",
    "scipy.optimize",
    "scipy.signal",
    "scipy.stats",
    "matplotlib.pyplot",
    "control",
    "osqp",
)


def check_scheduler(address: str) -> str:
    """``address`` if it is a scheduler's address, ``tcp://HOST:PORT``, and Dask is installed.

    Raises
    ------
    UserError
        If it has no ``PROTOCOL://`` in front, or Dask's distributed is not installed (the
        message says what to install).
    """
    if not _ADDRESS.fullmatch(address):
        raise UserError(f"a scheduler address is tcp://HOST:PORT, got {address!r}")
    if importlib.util.find_spec("distributed") is None:
        raise UserError(f"a Dask scheduler needs Dask's distributed: {DASK_HINT}")
    return address


def _start_worker(environment: dict[str, str]) -> None:
    """In a worker: take the caller's ``environment``; leave Ctrl-C to it, which stops the pool.

    The fork server's environment is the caller's when the server started; a variable set or
    removed since then reaches the worker here.
    """
    os.environ.clear()
    os.environ.update(environment)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def _executor(
    jobs: int, tasks: int, scheduler: str | None
) -> Iterator[tuple[Executor, tuple[type[BaseException], ...]]]:
    """The executor to run on, and the exceptions that mean a worker died for good."""
    if scheduler is None:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(PRELOADED))  # once the server runs, it stays
        workers = max(1, min(jobs, tasks))
        with ProcessPoolExecutor(
            workers, context, initializer=_start_worker, initargs=(dict(os.environ),)
        ) as pool:
            yield pool, (BrokenExecutor,)
        return
    check_scheduler(scheduler)
    import distributed

    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise UserError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    with client:
        # pure=False: every task runs, even two with equal arguments
        yield client.get_executor(pure=False), (distributed.KilledWorker,)


def in_order(
    func: Callable[..., Any],
    tasks: Sequence[tuple],
    jobs: int,
    what: str,
    scheduler: str | None = None,
) -> Iterator[Any]:
    """Yield ``func(*task)`` for each of ``tasks``, in their order.

    They run ``jobs`` processes at once on this machine, or on the workers of the Dask
    scheduler at ``scheduler`` (``tcp://HOST:PORT``; ``jobs`` is then the cluster's
    business). With ``jobs == 1`` and no scheduler everything runs in this process. The
    results depend on neither: each task is independent, and they come back in submission
    order whatever finishes first. ``func`` and the tasks must pickle (a module-level
    function, names rather than objects).

    Raises
    ------
    UserError
        If ``scheduler`` is given but Dask's distributed is not installed, or the scheduler
        cannot be reached.
    ComputationFailed
        If a worker process dies (a Dask worker: as often as the scheduler allows; ``what``
        names the work in the message).
    """
    if jobs == 1 and scheduler is None:
        for task in tasks:
            yield func(*task)
        return
    with _executor(jobs, len(tasks), scheduler) as (pool, died):
        futures = [pool.submit(func, *task) for task in tasks]
        try:
            for future in futures:
                yield future.result()
        except died as exc:
            raise ComputationFailed(f"a worker process of {what} died: {exc}") from None
        finally:
            for future in futures:
                future.cancel()
