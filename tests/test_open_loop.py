"""Open-loop runs: MuJoCo against the analytic model, the report's E2 and E5, loop closure."""

import math

import numpy as np
import pytest

from bbmujoco.analysis.operating_point import trim
from bbmujoco.simulation.loop import constant, simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.study.experiments import by_id


@pytest.fixture(scope="module")
def e5_runs(params):
    runs = {}
    for model in ("mujoco", "ode"):
        plant = make_plant(model, params)
        op = trim(plant, 0.5)
        runs[model] = simulate(plant, constant(op.u0 - 0.02), op.x0, 2.5)
    return runs


def test_e5_mujoco_matches_the_analytic_model(e5_runs):
    """Within 5 mrad in theta and 0.5 mm in r over 2.5 s (we reach ~1.4 mrad, 0.09 mm)."""
    diff = np.abs(e5_runs["mujoco"].x - e5_runs["ode"].x)
    assert diff[:, 0].max() < 5e-3
    assert diff[:, 2].max() < 5e-4


def test_e5_gear_falls_and_ball_rolls_to_the_free_end(e5_runs):
    for run in e5_runs.values():
        assert run.x[-1, 0] < -0.1  # the gear angle decreases
        assert np.all(np.diff(run.x[50:, 2]) > 0)  # the ball rolls toward the free end
        assert run.x[-1, 2] > 0.55


@pytest.mark.parametrize("model", ["mujoco", "ode"])
def test_e2_gear_falls_to_minus_half_pi_and_ball_rolls_off(params, model):
    out = by_id("E2").measure(params, model, True)
    # the report: 90 % of the fall in about 2/3 s
    assert 0.4 < out.values["t90"] < 0.8
    run = out.runs["open_loop_v0"]
    assert not math.isnan(run.t_ball_off)
    assert run.x[np.searchsorted(run.t, run.t_ball_off), 2] > params.beam_length  # free end
    if model == "ode":
        assert out.values["theta_final"] == pytest.approx(-math.pi / 2, abs=1e-3)
    else:  # the true four-bar's lever angle shifts the rest pose a little further
        assert -1.8 < out.values["theta_final"] < -math.pi / 2
        assert out.values["max_loop_gap"] < 1e-6


def test_loop_closure_with_the_gear_spinning_at_4v(params):
    run = simulate(make_plant("mujoco", params), constant(4.0), [0, 0, 0.5, 0], 3.0)
    assert run.x[-1, 0] > 4 * math.pi  # several turns
    assert run.meta["max_loop_gap"] < 1e-4


def test_same_inputs_same_numbers(params):
    a, b = (
        simulate(make_plant("mujoco", params), constant(0.6), [0, 0, 0.3, 0], 1.0) for _ in range(2)
    )
    assert np.array_equal(a.x, b.x)


def test_native_and_callback_motor_agree_on_the_machine(params):
    runs = [
        simulate(make_plant("mujoco", params, motor=m), constant(0.7), [0, 0, 0.5, 0], 2.0)
        for m in ("callback", "native")
    ]
    # implicitfast treats the native motor's damping implicitly, the callback's explicitly
    assert np.abs(runs[0].x - runs[1].x)[:, [0, 2]].max() < 1e-3


def test_exact_kinematics_ode_is_closer_to_mujoco_at_large_angles(params):
    """E2 swings the gear to -pi/2, where the report's closed-form linkage is off by mrad."""
    runs = {
        k: simulate(make_plant("ode", params, kinematics=k), constant(0.0), [0, 0, 0.5, 0], 1.5)
        for k in ("closed-form", "exact")
    }
    mj = simulate(make_plant("mujoco", params), constant(0.0), [0, 0, 0.5, 0], 1.5)
    err = {k: np.abs(r.x[:, 2] - mj.x[:, 2]).max() for k, r in runs.items()}
    assert err["exact"] < err["closed-form"]


@pytest.mark.slow  # over 2 s: the dev loop skips it
@pytest.mark.parametrize("model", ["mujoco", "ode"])
def test_e4_published_offset_ball_leaves_the_free_end_near_17s(params, model):
    out = by_id("E4").measure(params, model, False)
    assert 15.0 < out.values["t_ball_off_published_offset"] < 19.0
    run = out.runs["published_offset"]
    assert run.x[np.searchsorted(run.t, run.t_ball_off), 2] > params.beam_length
    # about the true trim the linear model drifts away too, on its own exponential
    assert out.values["t_linear_trim_leaves"] > 0
    # at 0.688 V (Fig. 9) the ball rolls the other way, off the pivot end, and the unloaded
    # gear then passes top dead centre
    assert out.values["r_off_0688"] < 0.0 < out.values["t_ball_off_0688"]
    assert out.values["theta_max_0688"] > np.pi / 2


@pytest.mark.parametrize("model", ["mujoco", "ode"])
def test_e5_linear_and_nonlinear_agree_for_the_first_second(params, model):
    out = by_id("E5").measure(params, model, True)
    lin, nl = out.runs["trim_step_linear"], out.runs["trim_step"]
    first = lin.t <= 1.0
    assert np.abs(lin.x[first, 2] - nl.x[first, 2]).max() < 1e-3  # r within 1 mm up to 1 s
    assert out.values["theta_error_at_1s"] < 0.01
    assert out.values["t_linear_departs"] > 1.0
    # and then they part: by the end of the quick run the ball positions differ by > 1 mm
    assert abs(nl.x[-1, 2] - lin.x[-1, 2]) > 1e-3
