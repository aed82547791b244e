"""MuJoCo's warnings routed into the project's error path.

By default MuJoCo prints each warning to stderr and appends it to ``MUJOCO_LOG.TXT`` in the
working folder. :func:`install` replaces that handler, process-wide, with one that keeps the
latest messages in memory: a plant that finds MuJoCo's warning counters raised reports the
message in its own :class:`~bbmujoco.errors.SimulationDiverged`, which the command line prints
as one line. Nothing is written to the user's folder.
"""

from __future__ import annotations

import threading

import mujoco

_KEEP = 8  # latest messages kept
_messages: list[str] = []
_lock = threading.Lock()


def _record(message: str) -> None:
    with _lock:  # mujoco.batch may warn from its worker threads
        _messages.append(" ".join(str(message).split()))  # one line
        del _messages[:-_KEEP]


def install() -> None:
    """Route MuJoCo's warnings to memory instead of stderr and ``MUJOCO_LOG.TXT`` (idempotent)."""
    if mujoco.get_mju_user_warning() is not _record:
        mujoco.set_mju_user_warning(_record)


def last_warning() -> str | None:
    """The text of MuJoCo's latest warning in this process, or ``None`` if it has not warned."""
    with _lock:
        return _messages[-1] if _messages else None
