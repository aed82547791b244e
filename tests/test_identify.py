"""identify: fit parameters to a log; intervals, what the log cannot separate, bad input."""

import json
import tomllib
from pathlib import Path

import pytest

from bbmujoco.analysis.identification import DEFAULT_FIT, FITTABLE
from bbmujoco.machine.params import BallBeamParams, load_params
from tests.cli_runner import run_in_process
from tests.test_rigs import BB01_LOG, needs_log
from tests.test_validate import _csv, _rows

#: The machine that logs: the report's with a torque constant 20 % up.
KT = 1.2 * BallBeamParams().motor_torque_constant


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("identify")
    truth = folder / "truth.toml"
    truth.write_text(f"motor_torque_constant = {KT!r}\n")
    out = folder / "log.csv"
    res = run_in_process(
        "excite", "--params", truth, "--duration", "20", "--seed", "3", "--out", out
    )
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.slow
def test_identify_fits_the_torque_constant_and_the_file_works_as_params(log, tmp_path):
    fitted = tmp_path / "fit.toml"
    res = run_in_process(
        "identify", log, "--fit", "motor_torque_constant", "--out", fitted, "--json"
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)["values"]["motor_torque_constant"]
    assert doc["value"] == pytest.approx(KT, rel=0.03)
    assert doc["low"] < doc["value"] < doc["high"] < 1.1 * doc["value"]
    assert doc["start"] == BallBeamParams().motor_torque_constant
    with open(fitted, "rb") as f:  # read back bit for bit
        assert tomllib.load(f)["params"]["motor_torque_constant"] == doc["value"]
    assert load_params(fitted).motor_torque_constant == doc["value"]
    assert fitted.with_suffix(".png").stat().st_size > 10_000
    res = run_in_process("validate", log, "--params", fitted, "--horizon", "0.5", "--json")
    assert res.returncode == 0, res.stderr
    check = json.loads(res.stdout)
    assert check["rms_model"] < check["rms_constant_velocity"]


@pytest.mark.slow
def test_torque_constant_and_resistance_are_not_separable(log, tmp_path):
    res = run_in_process(
        "identify", log, "--fit", "motor_torque_constant,winding_resistance", "--end", "10",
        "--out", tmp_path / "fit.toml",
    )
    assert res.returncode == 0, res.stderr
    assert "not separable: motor_torque_constant^1 winding_resistance^1" in res.stdout
    assert "fitted instead: motor_torque_constant^1 winding_resistance^-1" in res.stdout
    assert "[not determined]" in res.stdout


def test_the_default_sets_are_fittable():
    for names in DEFAULT_FIT.values():
        assert set(names) <= set(FITTABLE)


@pytest.mark.parametrize(
    "names, message",
    [
        ("kt", "cannot fit 'kt'"),
        ("ball_sensor_noise", "cannot fit 'ball_sensor_noise'"),
        ("ball_mass,ball_mass", "twice"),
    ],
)
def test_a_bad_fit_name_is_one_line_exit_2(tmp_path, names, message):
    log = _csv(tmp_path, "t,V,theta,r\n" + _rows(800))
    res = run_in_process("identify", log, "--fit", names, "--out", tmp_path / "fit.toml")
    assert res.returncode == 2 and message in res.stderr
    assert len(res.stderr.splitlines()) == 1 and not (tmp_path / "fit.toml").exists()


@pytest.mark.parametrize(
    "text, message",
    [
        ("t,V,theta\n0,0,0\n", "must start with the header"),
        ("t,V,theta,r\n" + _rows(800) + "nan,0,0,0.5\n", "must all be finite"),
        ("t,V,theta,r\n" + _rows(300), "too short"),
        ("t,V,theta,r\n" + _rows(800, V=lambda k: 0.5), "too quiet"),
    ],
)
def test_a_bad_log_is_one_line_exit_2(tmp_path, text, message):
    res = run_in_process("identify", _csv(tmp_path, text), "--out", tmp_path / "fit.toml")
    assert res.returncode == 2 and message in res.stderr
    assert len(res.stderr.splitlines()) == 1


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_the_identification_round_trip(quick_study, quick_values):
    """The report's rig with four parameters off by 15-25 %: the fit, held out, the LQG.

    Read from the quick study's E19 (20 s and 10 s logs, two of the suite's cases), a third
    of the issue's; E19 of the full study runs the issue's 60 s and 30 s (docs/identification.md
    gives those numbers: each of the first three within 5 %). Errors are in %.
    """
    from bbmujoco.study.identification import HORIZON

    v = quick_values["E19"]["mujoco"]
    assert sorted(k[4:] for k in v if k.startswith("err_")) == sorted(DEFAULT_FIT["report"])
    for name in ("motor_torque_constant", "ball_mass"):
        assert abs(v[f"err_{name}"]) < 5.0, (name, v)
    # the speed constant from a third of the log: measured +6.4 %, its interval +-25 %
    assert abs(v["err_motor_speed_constant"]) < 10.0, v
    # the beam's inertia is 4 % of the gear's: the interval says the log hardly fixes it
    assert v["width_beam_inertia"] > 2.0
    assert HORIZON == 0.5 and v["rms_fitted_mm"] < 5.0
    assert v["rms_fitted_mm"] < v["rms_nominal_mm"]
    assert abs(v["J_ratio_pct"]) < 5.0
    assert quick_values["E19"]["ode"] == {}  # E19 fits the MuJoCo machine only
    assert (quick_study / "runs" / "study" / "figures" / "E19.png").stat().st_size > 10_000


@needs_log
@pytest.mark.slow
def test_the_real_bb01_log_fitted_beats_the_nominal_and_the_guess(tmp_path):
    # the issue fits the first 60 s (docs/identification.md gives those numbers); the test
    # fits the first 20 s, a third of the time, and holds the same claims (measured: 30.4 and
    # 46.2 mm at 0.5 and 1 s against the nominal 41.1 and 53.5 and the guess's 42.7 and 71.2;
    # K_bb 0.333)
    fitted = tmp_path / "bb01-fit.toml"
    res = run_in_process("identify", BB01_LOG, "--rig", "bb01", "--end", "20", "--out", fitted)
    assert res.returncode == 0, res.stderr
    p = load_params(fitted, rig="bb01")
    k_bb = 5.0 / 7.0 * p.g * p.gear_length / p.beam_length  # m/s^2 per rad, solid ball
    assert 0.25 < k_bb < 0.35  # the nominal 0.418: the log's ball accelerates less
    for horizon in ("0.5", "1"):
        res = run_in_process(
            "validate", BB01_LOG, "--rig", "bb01", "--params", fitted, "--start", "60",
            "--horizon", horizon, "--json",
        )
        doc = json.loads(res.stdout)
        assert doc["rms_model"] < 0.9 * min(doc["rms_nominal"], doc["rms_constant_velocity"])
