"""A one-line progress bar on stderr, for long commands (the study, the Monte Carlo, videos)."""

from __future__ import annotations

import sys

_last_drawn: dict[str, int] = {}  # label -> the percentage last drawn


def progress_bar(fraction: float, label: str, width: int = 30) -> None:
    """Draw a one-line progress bar on stderr, redrawn only when its percentage changes.

    On a terminal the bar redraws in place; elsewhere (a log) only the completed line is
    written.
    """
    percent = int(100 * min(max(fraction, 0.0), 1.0))
    if _last_drawn.get(label) == percent:
        return
    _last_drawn[label] = percent
    done = percent >= 100
    if not (sys.stderr.isatty() or done):
        return
    filled = width * percent // 100
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {percent:3d}% {label:<28}")
    if done:
        sys.stderr.write("\n")
        del _last_drawn[label]
    sys.stderr.flush()
