"""Independent tasks on spawned worker processes, their results in the tasks' order.

Workers are spawned, not forked: a fresh interpreter holds no OpenGL context or MuJoCo
callback of the parent. They ignore Ctrl-C, which the parent handles by stopping the pool.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import BrokenExecutor, ProcessPoolExecutor
from typing import Any

from bbmujoco.errors import ComputationFailed


def _ignore_ctrl_c() -> None:
    """In a worker: leave Ctrl-C to the main process, which stops the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def in_order(
    func: Callable[..., Any], tasks: Sequence[tuple], jobs: int, what: str
) -> Iterator[Any]:
    """Yield ``func(*task)`` for each of ``tasks``, in their order, ``jobs`` processes at once.

    With ``jobs == 1`` everything runs in this process. The results do not depend on
    ``jobs``: each task is independent, and they come back in submission order whatever
    finishes first. ``func`` and the tasks must pickle (a module-level function, names
    rather than objects).

    Raises
    ------
    ComputationFailed
        If a worker process dies (``what`` names the work in the message).
    """
    if jobs == 1:
        for task in tasks:
            yield func(*task)
        return
    context = multiprocessing.get_context("spawn")
    workers = max(1, min(jobs, len(tasks)))
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_ignore_ctrl_c) as pool:
        futures = [pool.submit(func, *task) for task in tasks]
        try:
            for future in futures:
                yield future.result()
        except BrokenExecutor as exc:
            raise ComputationFailed(f"a worker process of {what} died: {exc}") from None
        finally:
            for future in futures:
                future.cancel()
