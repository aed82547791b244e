"""Rig logs (CSV, run, MATLAB) and validate: the model's prediction a horizon ahead."""

import json
from pathlib import Path

import numpy as np
import pytest

from bbmujoco.analysis.rig_log import read_log
from bbmujoco.analysis.validation import validate
from bbmujoco.errors import UserError
from bbmujoco.machine.params import BallBeamParams, load_params
from tests.cli_runner import run_in_process
from tests.test_rigs import BB01_LOG, needs_log


@pytest.fixture(scope="module")
def report_log(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("logs") / "report.csv"
    res = run_in_process("excite", "--duration", "20", "--seed", "5", "--out", out)
    assert res.returncode == 0, res.stderr
    return out


def test_a_csv_log_reads_back(report_log):
    log = read_log(report_log, BallBeamParams())
    assert log.t.size == 2001 and np.isfinite(log.r).sum() == 201
    assert log.window(5.0, 10.0).t[[0, -1]].tolist() == pytest.approx([5.0, 9.99])


def test_a_run_npz_is_a_log(tmp_path):
    out = tmp_path / "run.npz"
    res = run_in_process(
        "simulate", "--controller", "lqg", "--ref", "0.3@0.5", "--duration", "6", "--out", out
    )
    assert res.returncode == 0, res.stderr
    log = read_log(out, BallBeamParams())
    assert log.t.size == 601 and np.isfinite(log.r).sum() == 61


@needs_log
def test_the_course_mat_log_reads_in_our_coordinates():
    p = load_params(rig="bb01")
    log = read_log(BB01_LOG, p)
    assert log.t.size == 9001 and np.abs(log.V).max() == p.rated_voltage
    assert log.theta[0] == pytest.approx(-p.servo_range)  # at its stop before the run
    assert 0.0 < np.nanmin(log.r) and np.nanmax(log.r) < p.beam_length


@pytest.mark.slow  # over 2 s: the dev loop skips it
def test_the_true_model_beats_the_guess_and_a_wrong_one(report_log):
    p = BallBeamParams()
    log = read_log(report_log, p)
    true = validate(log, p, p, 0.5)
    assert true.starts > 100 and true.diverged == 0
    assert true.rms_model == true.rms_nominal < 0.8 * true.rms_constant_velocity
    wrong = validate(log, p.replace(ball_mass=0.2, winding_resistance=1.2), p, 0.5)
    assert wrong.rms_model > 1.5 * true.rms_model and wrong.rms_nominal == true.rms_nominal


@needs_log
@pytest.mark.slow
def test_validate_on_the_real_bb01_log():
    res = run_in_process(
        "validate", BB01_LOG, "--rig", "bb01", "--horizon", "1", "--start", "60", "--json"
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert (doc["start"], doc["end"]) == (60.0, 90.0)
    assert doc["starts"] > 250 and doc["diverged"] == 0
    assert 0.01 < doc["rms_nominal"] < 0.1 and 0.01 < doc["rms_constant_velocity"] < 0.1


def _csv(tmp_path, text: str) -> Path:
    f = tmp_path / "log.csv"
    f.write_text(text)
    return f


def _rows(n: int, period: float = 0.01, V=lambda k: np.sin(k / 50)) -> str:
    return "".join(
        f"{k * period!r},{float(V(k))!r},0.0,{0.3 + 0.2 * float(np.sin(k / 100))!r}\n"
        for k in range(n)
    )


@pytest.mark.parametrize(
    "text, message",
    [
        ("t,V,theta\n0,0,0\n", "must start with the header"),
        ("t,V,theta,r\n0.0,x,0.0,0.3\n" + _rows(800), "not a number"),
        ("t,V,theta,r\n" + _rows(800) + "nan,0,0,0.5\n", "must all be finite"),
        ("t,V,theta,r\n" + _rows(800, period=0.02), "sampled every 10 ms"),
        ("t,V,theta,r\n" + _rows(300), "too short"),
        ("t,V,theta,r\n" + _rows(800, V=lambda k: 0.5), "too quiet"),
        ("t,V,theta,r\n" + _rows(800) + "8.0,0,0\n", "has 3 fields"),
    ],
)
def test_bad_logs_are_one_line_exit_2(tmp_path, text, message):
    res = run_in_process("validate", _csv(tmp_path, text))
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and len(res.stderr.splitlines()) == 1


def test_a_window_too_short_is_refused(report_log):
    res = run_in_process("validate", report_log, "--start", "18")
    assert res.returncode == 2 and "too short" in res.stderr


def test_a_horizon_off_the_control_grid_is_refused(report_log):
    with pytest.raises(UserError, match="whole number"):
        validate(read_log(report_log, BallBeamParams()), BallBeamParams(), BallBeamParams(), 0.015)
