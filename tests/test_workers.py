"""The local worker pool: processes forked from a fork server that preloads the heavy
libraries, yet each worker sees what a freshly spawned one would (the caller's environment,
working folder and ``sys.path`` as the pool starts, and a user's module as it is on disk then).
"""

import importlib
import os
import sys

from bbmujoco.workers import PRELOADED, in_order


def _what_the_worker_sees(variable: str, module: str) -> tuple:
    """In a worker: the variable, the folder, the user's module's value, what it had loaded."""
    value = importlib.import_module(module).VALUE
    loaded = sorted(name for name in PRELOADED if name in sys.modules)
    return os.environ.get(variable), os.getcwd(), value, loaded, os.getpid()


def test_a_worker_sees_the_callers_context_of_now_not_of_the_servers_start(tmp_path, monkeypatch):
    variable, module = "BBMUJOCO_TEST_WORKERS", "bbmujoco_test_workers_module"
    task = [(variable, module)]
    first_folder, second_folder, code = tmp_path / "a", tmp_path / "b", tmp_path / "code"
    for folder in (first_folder, second_folder, code):
        folder.mkdir()
    (code / f"{module}.py").write_text("VALUE = 1\n")
    monkeypatch.syspath_prepend(str(code))
    monkeypatch.chdir(first_folder)
    monkeypatch.delenv(variable, raising=False)
    first = list(in_order(_what_the_worker_sees, task * 2, 2, "a test"))  # the server runs now

    # edited, as a user edits a controller (to another length: a cached .pyc of the same
    # size and second would still pass for the source)
    (code / f"{module}.py").write_text("VALUE = 2  # edited\n")
    monkeypatch.chdir(second_folder)
    monkeypatch.setenv(variable, "set after the server started")
    second = list(in_order(_what_the_worker_sees, task * 2, 2, "a test"))

    assert [w[:3] for w in first] == [(None, str(first_folder), 1)] * 2
    assert [w[:3] for w in second] == [("set after the server started", str(second_folder), 2)] * 2
    # every library the server preloads was there before the task imported anything
    assert all(w[3] == sorted(PRELOADED) for w in first + second)
    assert {w[4] for w in first}.isdisjoint(w[4] for w in second)  # new workers each pool
    assert os.getpid() not in {w[4] for w in first + second}
