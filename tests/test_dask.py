"""Sweeps on Dask's distributed scheduler: the local pool's numbers bit for bit, a dead worker's
task retried and counted once, Ctrl-C keeping the finished draws, and one-line errors (no
extra, a bad or unreachable address).

The cluster is a local one of 2 worker processes, started once for the module (a few seconds).
"""

import json
import os
import sys
from pathlib import Path

import dask
import distributed
import numpy as np
import pytest
from cli_runner import run_in_process
from interrupt import interrupted_montecarlo
from test_score import without_timing

from bbmujoco import workers
from bbmujoco.analysis.benchmark import run_case
from bbmujoco.analysis.benchmark.hidden import hidden_case, trajectory
from bbmujoco.analysis.controller_spec import locate
from bbmujoco.analysis.parameter_study import monte_carlo
from bbmujoco.errors import ComputationFailed, UserError
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.study.report import measure_all
from bbmujoco.workers import DASK_HINT, in_order


@pytest.fixture(scope="module")
def scheduler():
    """The address of a local Dask cluster of 2 single-threaded worker processes."""
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        yield cluster.scheduler_address


@pytest.mark.slow
def test_montecarlo_on_dask_is_the_local_pool_bit_for_bit(scheduler, tmp_path):
    common = ("montecarlo", "--draws", "2", "--controllers", "lqr,lqg", "--seed", "5")
    local = run_in_process(*common, "--jobs", "2", "--out", tmp_path / "local.npz")
    dask = run_in_process(*common, "--scheduler", scheduler, "--out", tmp_path / "dask.npz")
    assert local.returncode == 0, local.stderr
    assert dask.returncode == 0, dask.stderr
    assert dask.stdout == local.stdout
    with np.load(tmp_path / "local.npz") as a, np.load(tmp_path / "dask.npz") as b:
        assert sorted(a.files) == sorted(b.files) and "lqg_settle" in a.files
        assert json.loads(str(a["meta"]))["finished"] == 2
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name, strict=True)


@pytest.mark.slow
def test_score_on_dask_is_the_local_pool_bit_for_bit(scheduler):
    common = ("score", "lqr", "lqg", "--cases", "step-0.5-0.3+noise", "--json")
    local = run_in_process(*common, "--jobs", "2")
    dask = run_in_process(*common, "--scheduler", scheduler)
    assert local.returncode == 0, local.stderr
    assert dask.returncode == 0, dask.stderr
    board = without_timing(json.loads(local.stdout))
    assert len(board["controllers"]) == 2
    assert without_timing(json.loads(dask.stdout)) == board


#: A submission that holds the voltage at zero, and one that exits its process at once.
SUBMISSION = """
import os

from controllers import Controller


class Zero(Controller):
    def reset(self, x0):
        pass

    def command(self, observation, r_ref, u_applied_prev):
        return 0.0


class Exits(Zero):
    def command(self, observation, r_ref, u_applied_prev):
        os._exit(3)
"""


@pytest.mark.slow
def test_a_submission_runs_isolated_on_a_dask_worker(scheduler, tmp_path):
    """A Dask worker is daemonic, and a submission's case runs in a child process of its
    own: it does there, with this process's numbers, and an exit fails its case, not the
    worker."""
    path = tmp_path / "mine.py"
    path.write_text(SUBMISSION)
    res = run_in_process(
        "score", f"{path}:Zero", f"{path}:Exits", "--json", "--trajectory", "random",
        "--seed", "1", "--duration", "1", "--scheduler", scheduler,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    zero, exits = json.loads(res.stdout)["controllers"]
    assert exits["reasons"] == {"hidden-1": "its process exited with code 3"}
    p = BallBeamParams()
    here = run_case(locate(f"{path}:Zero"), p, hidden_case(trajectory(1, p, 1.0), p))
    assert zero["cases"][0]["J"] == here.J  # it ran to the end (0 V: the ball rolls off)


def _dies_once(marker: str, log: str, i: int) -> int:
    """Task ``i``: task 1 kills its worker process the first time; each logs its finish."""
    if i == 1 and not os.path.exists(marker):
        Path(marker).touch()
        os._exit(1)
    with open(log, "a") as f:
        f.write(f"{i}\n")
    return i * i


@pytest.mark.slow
def test_a_task_whose_worker_dies_is_retried_and_counted_once(scheduler, tmp_path):
    marker, log = str(tmp_path / "died"), str(tmp_path / "finished")
    tasks = [(marker, log, i) for i in range(4)]
    assert list(in_order(_dies_once, tasks, 1, "a test", scheduler)) == [0, 1, 4, 9]
    assert Path(marker).exists()  # the worker did die
    assert sorted(Path(log).read_text().split()) == ["0", "1", "2", "3"]


def _dies() -> None:
    os._exit(1)


@pytest.mark.slow
def test_a_task_that_kills_every_worker_fails_the_computation():
    """Past the scheduler's allowed failures (none here) the run stops, naming the work."""
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 0}),
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        pytest.raises(ComputationFailed, match="a worker process of a test died"),
    ):
        list(in_order(_dies, [()], 1, "a test", cluster.scheduler_address))


@pytest.mark.slow  # over 2 s: the dev loop skips it
def test_a_dead_local_worker_fails_the_computation(tmp_path):
    """The local pool does not retry: the run stops with the work named."""
    tasks = [(str(tmp_path / "died"), str(tmp_path / "finished"), 1)]
    with pytest.raises(ComputationFailed, match="a worker process of a test died"):
        list(in_order(_dies_once, tasks, 2, "a test"))


@pytest.mark.parametrize("command", ["score lqr", "montecarlo", "reproduce --quick"])
def test_without_the_extra_the_flag_says_what_to_install(monkeypatch, command):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if it were not installed
    res = run_in_process(*command.split(), "--scheduler", "tcp://127.0.0.1:8786")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and DASK_HINT in lines[0], res.stderr
    with pytest.raises(UserError, match="bbmujoco\\[dask\\]"):
        list(in_order(abs, [(-1,), (-2,)], 2, "a test", "tcp://127.0.0.1:8786"))


def test_a_bad_address_is_refused_in_one_line():
    res = run_in_process("montecarlo", "--scheduler", "127.0.0.1:8786")
    assert res.returncode == 2
    assert "tcp://HOST:PORT" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_an_unreachable_scheduler_is_a_user_error(monkeypatch):
    monkeypatch.setattr(workers, "CONNECT_TIMEOUT", 0.5)
    with pytest.raises(UserError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        list(in_order(abs, [(-1,)], 2, "a test", "tcp://127.0.0.1:9"))


def _measured(scheduler, params, steps):
    out = []
    measure_all(params, steps, True, 2, lambda *done: out.append(done), scheduler)
    return out


@pytest.mark.slow
def test_the_study_measurements_on_dask_are_the_local_pool_bit_for_bit(scheduler, params):
    """What ``reproduce --scheduler`` sends to the cluster: the experiments on each model."""
    steps = [("E2", "ode"), ("E2", "mujoco"), ("E5", "mujoco")]
    local, dask = _measured(None, params, steps), _measured(scheduler, params, steps)
    assert [(e, m) for e, m, _ in dask] == steps == [(e, m) for e, m, _ in local]
    for (_, _, a), (_, _, b) in zip(local, dask, strict=True):
        assert a.values and repr(a.values) == repr(b.values)  # repr: NaN equal, floats exact
        assert a.runs.keys() == b.runs.keys()
        for name, run in a.runs.items():
            for field in ("t", "x", "u"):
                np.testing.assert_array_equal(getattr(run, field), getattr(b.runs[name], field))


@pytest.mark.slow
def test_ctrl_c_on_dask_keeps_the_draws_finished_so_far(scheduler, tmp_path, params):
    # far more draws than can finish before the Ctrl-C lands (a draw takes about 0.1 s)
    meta, z = interrupted_montecarlo(tmp_path / "mc.npz", 1000, 2, "--scheduler", scheduler)
    finished, settle = meta["finished"], z["lqr_settle"]
    assert 2 <= finished < 1000 and settle.shape == (finished,)
    again = monte_carlo(["lqr"], params, finished, seed=2, jobs=1)
    np.testing.assert_array_equal(settle, again.column("lqr", "settle"))
