"""The tracking controllers on MuJoCo: E15's claims, the command line, the suite's bounds."""

import json

import numpy as np
import pytest
from cli_runner import run_in_process

from bbmujoco.analysis import benchmark
from bbmujoco.analysis.benchmark import scoring, suite
from bbmujoco.analysis.controller_spec import resolve
from bbmujoco.analysis.metrics import run_metrics, step_metrics
from bbmujoco.analysis.model_map import dynamics_map
from bbmujoco.analysis.uncertainty import Uncertainty
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.loop import simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.run import Run
from controllers import RigModel
from controllers.estimation.extended import ModelResidual

NEW = ("tvlqr", "scheduled", "mpc")


def _step(study, name, feedback="state"):
    run = Run.load(study / "data" / f"E15_mujoco_{name}_step_{feedback}.npz")
    (step,) = benchmark.CASES["step-0.2-0.8"].steps
    s = step_metrics(run.t, run.x[:, 2], step.r_from, step.r_to, step.t, step.t_end)
    return s, run_metrics(run)


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_e15_the_best_new_controller_tracks_near_the_limit(quick_study, params):
    study = quick_study / "runs" / "study"
    bound = params.rest_to_rest_time(0.6)
    s, m = _step(study, "tvlqr")
    assert s.settling_time <= 1.5 * bound  # into +-1.2 cm and staying, within 5.1 s
    assert s.overshoot < 5.0
    assert abs(m.ss_error) <= 1e-3
    assert m.max_theta < 1.4


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_e15_every_new_controller_beats_the_reports_lqr(quick_study):
    study = quick_study / "runs" / "study"
    lqr_step, lqr_run = _step(study, "lqr")
    assert lqr_step.settling_time == float("inf")  # it never reaches +-1.2 cm of 0.8 m
    for name in NEW:
        s, m = _step(study, name)
        # 30 % sooner than the LQR settles even to its own final value
        assert s.settling_time <= 0.7 * lqr_step.settling_time_own, name
        assert abs(m.ss_error) < abs(lqr_run.ss_error), name
        for feedback in ("state", "output"):
            run = Run.load(study / "data" / f"E15_mujoco_{name}_square_{feedback}.npz")
            assert run_metrics(run).bounded, (name, feedback)


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_e15_on_the_kalman_estimate_the_new_controllers_settle_as_on_the_true_state(quick_study):
    """1 % motor noise, the rig's sensors, the extended fixed-gain filter."""
    study = quick_study / "runs" / "study"
    errors = {}
    for name in NEW:
        state, _ = _step(study, name, "state")
        output, m = _step(study, name, "output")
        assert output.settling_time <= 1.3 * state.settling_time, name
        errors[name] = abs(m.ss_error)
    assert min(errors.values()) <= 2e-3, errors  # the best: 2 mm over the last 2 s


@pytest.mark.slow  # over 2 s: the dev loop skips it
@pytest.mark.parametrize("name", NEW)
def test_every_new_controller_stays_bounded_on_the_sine(name, params):
    score = benchmark.run_case(resolve(name), params, "sine+noise")
    assert score.bounded and not score.failed
    assert abs(score.ss_error) < 0.02


def test_simulate_runs_a_tracking_controller_on_the_kalman_estimate(tmp_path):
    out = tmp_path / "run.npz"
    res = run_in_process(
        "simulate",
        "--controller",
        "scheduled",
        "--estimator",
        "kalman",
        "--r0",
        "0.3",
        "--ref",
        "0.5",
        "--noise",
        "0.01",
        "--duration",
        "3",
        "--out",
        out,
    )
    assert res.returncode == 0, res.stderr
    run = Run.load(out)
    assert run.meta["controller"] == "scheduled" and run.meta["estimator"] == "kalman"
    assert "x_hat" in run.extra and abs(run.u).max() <= 4.0


def test_design_prints_what_the_mpc_designs(params):
    res = run_in_process("design", "--controller", "mpc", "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    # the horizon sees a whole 0.6 m move through
    assert doc["horizon_seconds"] >= params.rest_to_rest_time(0.6)
    assert len(doc["K"]) == 4 and doc["theta_max"] < 1.5707963


@pytest.mark.slow
def test_design_prints_the_tvlqr_plan(params):
    res = run_in_process("design", "--controller", "tvlqr", "--json")
    assert res.returncode == 0, res.stderr
    plan = json.loads(res.stdout)["plan"]
    assert plan["time_optimal_bound"] <= plan["duration"] <= 1.5 * plan["time_optimal_bound"]
    assert plan["peak_acceleration"] <= params.max_ball_acceleration
    assert plan["max_abs_voltage"] < params.rated_voltage


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--controller", "lqg", "--estimator", "true"), "lqg is the report's LQR"),
        (("--controller", "mpc", "--estimator", "ekf"), "invalid choice: 'ekf'"),
        (("--controller", "pid"), "controller must be one of lqr, lqg, tvlqr, scheduled, mpc"),
        (("--controller", "nowhere:Pid"), "cannot import 'nowhere'"),
    ],
)
def test_bad_controller_choices_are_refused_in_one_line(tmp_path, args, message):
    res = run_in_process("simulate", *args, "--out", tmp_path / "x.npz")
    assert res.returncode == 2
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.npz").exists()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tvlqr", "mpc"])
def test_a_reused_built_in_scores_as_a_fresh_one(name, params):
    """The benchmark designs a built-in once per process: reset, it must run as new."""
    scoring._built_in.cache_clear()
    spec = resolve(name, "kalman")
    fresh = benchmark.run_case(spec, params, "step-0.5-0.3+noise")
    benchmark.run_case(spec, params, "square")  # leaves the controller elsewhere
    again = benchmark.run_case(spec, params, "step-0.5-0.3+noise")
    assert (again.J, again.ss_error, again.max_theta) == (fresh.J, fresh.ss_error, fresh.max_theta)


def _torque_per_volt(p: BallBeamParams) -> float:
    """The gear's torque per volt, ``eta K_t / R``, N m/V."""
    return p.gearbox_efficiency * p.motor_torque_constant / p.winding_resistance


@pytest.mark.parametrize(("index", "weaker"), [(18, True), (45, False)])
def test_the_mpc_holds_the_drawn_machines_it_once_lost(index, weaker, params):
    """Draws 18 and 45 of the parameter study's seed 16 (docs/robustness.md): a motor with
    0.61 and 1.44 times the nominal torque per volt. The MPC, designed on the nominal
    machine, planned the gear onto its 1 rad bound; it overshot, the hard problem had no
    solution, and the stale plan let the gear through 90 degrees by 0.31 and 0.41 s."""
    p = Uncertainty().draw(params, 16, index)
    ratio = _torque_per_volt(p) / _torque_per_volt(params)
    assert ratio < 0.65 if weaker else ratio > 1.4  # still the machine described
    controller = resolve("mpc").build(make_plant(suite.PLANT, params))
    case = benchmark.CASES["step-0.2-0.8"]
    run = simulate(
        make_plant(suite.PLANT, p),
        controller,
        [0.0, 0.0, case.r0, 0.0],
        1.0,
        reference=case.reference,
        saturation=p.rated_voltage,
    )
    assert abs(run.x[:, 0]).max() < 1.25  # was 1.79 and 47 rad
    diagnostics = controller.diagnostics()
    assert diagnostics["mpc_softened_solves"] >= 1 and diagnostics["mpc_failed_solves"] == 0


def test_the_extended_prediction_has_the_gear_rate_squared_terms(params):
    """The tracking controllers' filter model, at a gear turning as in a move, against
    MuJoCo's accelerations. Without the map's curvature in the gear rate, its ball
    acceleration was 0.07 m/s^2 off at 10 rad/s, a third of the ball's largest. The points
    are nodes of a small map, so the splines add nothing."""
    plant = make_plant(suite.PLANT, params)
    dynamics = dynamics_map(plant, (-1.0, -0.5, 0.0, 0.5, 1.0), (0.3, 0.45, 0.6, 0.8), 0.7)
    A, B = plant.jacobian(np.array([0.0, 0.0, 0.5, 0.0]), 0.7)  # the accelerations ignore it
    sensors = {"Sw": 1.0, "var_theta": 1.0, "var_r": 1.0, "r_period_steps": 1, "r_delay_steps": 0}
    residual = ModelResidual(dynamics, RigModel(A=A, B=B[:, 0], dt=0.01, **sensors))
    for x in ([0.5, 10.0, 0.6, 0.0], [-1.0, -8.0, 0.3, 0.1], [0.0, 0.4, 0.8, 0.0]):
        exact = plant.derivative(np.array(x), 0.8)[[1, 3]]
        np.testing.assert_allclose(residual.accelerations(x, 0.8), exact, rtol=2e-3, atol=2e-5)


@pytest.mark.slow  # over 2 s: the dev loop skips it
def test_designs_on_one_plant_share_its_tables_and_run_as_on_their_own(params):
    """The tracking designs on a plant share its model tables (the dynamics map costs about
    2 s); a controller designed beside others runs bit for bit as one designed alone."""
    from bbmujoco.analysis.catalog import TRACKING, build

    plant = make_plant("mujoco", params)
    alone = make_plant("mujoco", params)
    assert TRACKING.tables(plant) is TRACKING.tables(plant)
    assert TRACKING.tables(plant) is not TRACKING.tables(alone)
    unhashable = type("Unhashable", (type(make_plant("ode", params)),), {"__hash__": None})
    ode = unhashable(params)  # a plant that cannot be a key gets tables of its own each time
    assert TRACKING.tables(ode) is not TRACKING.tables(ode)
    build("tvlqr", plant, "kalman")  # computes the shared tables first
    case = benchmark.CASES["step-0.5-0.3"]
    beside = benchmark.run_on(case, make_plant("mujoco", params), build("mpc", plant, "kalman"))
    own = benchmark.run_on(case, make_plant("mujoco", params), build("mpc", alone, "kalman"))
    assert np.array_equal(beside.x, own.x) and np.array_equal(beside.u, own.u)
