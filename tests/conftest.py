import json
import math
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from bbmujoco.machine.params import BallBeamParams

#: The README's quick study command (after ``.venv/bin/bbmujoco``), run once for all the
#: end-to-end tests that read a study; ``xdist_group("study")`` keeps them on one worker.
QUICK_STUDY = ("reproduce", "--out", "runs/study", "--quick")


def pytest_configure(config) -> None:
    """Give Ctrl-C back its default action, so the processes the tests interrupt can hear it.

    A shell that starts the suite in the background without job control (``cmd &`` in a
    script) starts it with SIGINT ignored, and every process it starts inherits that: the
    tests that Ctrl-C a ``montecarlo`` or a ``live`` server would then wait in vain. A
    handler, unlike an ignored signal, is reset to the default in a child at ``exec``.
    """
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def params() -> BallBeamParams:
    return BallBeamParams()


@pytest.fixture(scope="session")
def quick_study(tmp_path_factory) -> Path:
    """A quick study written by the command line as a user runs it: its working folder."""
    where = tmp_path_factory.mktemp("quick_study")
    res = subprocess.run(
        [sys.executable, "-m", "bbmujoco", *QUICK_STUDY],
        cwd=where,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    (where / "stdout.txt").write_text(res.stdout)
    return where


@pytest.fixture(scope="session")
def quick_values(quick_study) -> dict[str, dict[str, dict[str, float]]]:
    """What the quick study measured, from its ``data/values.json`` (null read as NaN)."""
    text = (quick_study / "runs" / "study" / "data" / "values.json").read_text()
    doc = json.loads(text)
    return {k: {m: _nan_for_null(vals) for m, vals in by.items()} for k, by in doc.items()}


def _nan_for_null(values: dict[str, float | None]) -> dict[str, float]:
    return {k: math.nan if v is None else v for k, v in values.items()}
