"""The nonlinear MPC: its prediction is the oracle's model, its iterations converge to the
nonlinear program's optimum, and its closed loop keeps its limits and its offset-free
promise. All on the CasADi model (no MuJoCo), short horizons, CasADi's virtual machine."""

import math

import casadi as ca
import numpy as np
import pytest

from bbmujoco.analysis.catalog import TRACKING
from bbmujoco.analysis.metrics import FAILURE_ANGLE
from bbmujoco.machine.params import load_params
from bbmujoco.machine.symbolic import dynamics
from controllers import DesignError, NonlinearMpc, Observation, period_model

DT = 0.01  # s: the loop's control period
PERIOD = 0.05  # s


@pytest.fixture(scope="module")
def f(params):
    return dynamics(params)


def _mpc(f, **kwargs):
    settings = dict(dt=DT, q=(0.0, 0.0, 1800.0, 0.0), rho=5.0, period=PERIOD, horizon=20)
    return NonlinearMpc(f, **{**settings, **kwargs})


def test_the_prediction_is_the_model_held_over_the_period(f):
    """One step of the period map against the model integrated finely (within 0.1 % of the
    state's change: one Runge-Kutta step per period), and its Jacobians against centred
    differences of the map."""
    F = period_model(f, PERIOD, 1, False)
    fine = ca.simpleRK(f, 50, 4)
    for x, u in (([0.3, -1.0, 0.4, 0.2], 1.5), ([-0.8, 2.0, 0.7, -0.3], -3.0)):
        end, A, B = (np.asarray(v) for v in F(x, u))
        z = np.asarray(fine(x, u, PERIOD)).ravel()
        change = np.abs(z - x).max()
        assert 0.1 < change and np.abs(end.ravel() - z).max() < 1e-3 * change
        h = 1e-6
        A_fd = np.column_stack(
            [
                (np.asarray(F(x + h * e, u)[0]) - np.asarray(F(x - h * e, u)[0])).ravel() / (2 * h)
                for e in np.eye(4)
            ]
        )
        B_fd = (np.asarray(F(x, u + h)[0]) - np.asarray(F(x, u - h)[0])).ravel() / (2 * h)
        np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(B.ravel(), B_fd, rtol=1e-6, atol=1e-7)


def _ipopt(f, x0, x_s, u_s, W, P, N, u_max, theta_max):
    """The NMPC's nonlinear program, solved by IPOPT: its optimal moves.

    Its model is the period map's own integration (one Runge-Kutta step of ``f``), without
    the map's Jacobians, which IPOPT would differentiate again.
    """
    rk = ca.simpleRK(f, 1, 4)
    opti = ca.Opti()
    X, U = opti.variable(4, N + 1), opti.variable(1, N)
    cost = 0
    for k in range(N):
        dev = ca.vertcat(X[:, k] - x_s, U[k] - u_s)
        cost += dev.T @ W @ dev
        opti.subject_to(X[:, k + 1] == rk(X[:, k], U[k], PERIOD))
    cost += (X[:, N] - x_s).T @ P @ (X[:, N] - x_s)
    opti.minimize(cost)
    opti.subject_to(X[:, 0] == x0)
    opti.subject_to(opti.bounded(-u_max, U, u_max))
    opti.subject_to(opti.bounded(-theta_max, X[0, 1:], theta_max))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-10, "sb": "yes"})
    return np.asarray(opti.solve().value(U)).ravel()


def test_the_iterations_converge_to_the_nonlinear_programs_optimum(f):
    """SQP iterations from a cold start reach IPOPT's optimum of the same program, with
    the gear-angle bound active; one real-time iteration is a first step towards it."""
    N, theta_max, u_max = 10, 0.3, 4.0
    x0 = np.array([0.0, 0.0, 0.3, 0.0])
    plans = {}
    for iterations in (1, 15):
        mpc = _mpc(
            f,
            horizon=N,
            theta_max=theta_max,
            u_max=u_max,
            r_lin=0.6,
            iterations=iterations,
            tolerance=1e-8,
            max_iter=50000,
        )
        mpc.reset(x0)
        mpc.command(Observation(x0, None, None), 0.6, 0.0)
        plans[iterations] = mpc.prediction
    x_s, u_s = mpc.target
    assert x_s[2] == 0.6 and x_s[1] == x_s[3] == 0.0
    np.testing.assert_allclose(np.asarray(f(x_s, u_s)).ravel(), 0.0, atol=1e-9)
    best = _ipopt(f, x0, x_s, u_s, mpc.stage_weight, mpc.lqr.P, N, u_max, theta_max)
    states, moves = plans[15]
    np.testing.assert_allclose(moves, best, atol=5e-5)
    assert np.abs(states[1:, 0]).max() == pytest.approx(theta_max, abs=1e-6)  # active
    first = np.abs(plans[1][1] - best).max()
    assert 1e-3 < first < np.abs(best - u_s).max()  # one iteration: on the way, not there


def _closed_loop(mpc, f, x0, r_ref, seconds, disturbance):
    """Run ``mpc`` on the model itself (RK4 at the control period), the plant's input
    offset by ``disturbance`` V: states, voltages."""
    step = period_model(f, DT, 1, False)
    x, u = np.array(x0, dtype=float), 0.0
    mpc.reset(x)
    xs, us = [], []
    for _ in range(round(seconds / DT)):
        u = mpc.command(Observation(x.copy(), None, None), r_ref, u)
        xs.append(x)
        us.append(u)
        x = np.asarray(step(x, u + disturbance)[0]).ravel()
    return np.array(xs), np.array(us)


@pytest.fixture(scope="module")
def loop(f):
    """A 0.4 -> 0.6 m move under a 0.3 rad bound and a 0.2 V input disturbance, 6 s."""
    mpc = _mpc(f, horizon=40, theta_max=0.3, u_max=4.0, r_lin=0.5)
    x, u = _closed_loop(mpc, f, [0.0, 0.0, 0.4, 0.0], 0.6, 6.0, 0.2)
    return mpc, x, u


def test_the_closed_loop_keeps_its_limits(loop):
    mpc, x, u = loop
    hold = round(PERIOD / DT)
    assert np.abs(u).max() <= 4.0
    assert np.abs(x[::hold, 0]).max() <= 0.3 + 1e-3  # at the MPC's instants
    assert np.abs(x[:, 0]).max() == pytest.approx(0.3, abs=0.02)  # it uses the bound
    assert np.all(u.reshape(-1, hold) == u[::hold, None])  # each move held over its period
    assert mpc.diagnostics()["nmpc_failed_solves"] == 0


def test_the_closed_loop_is_offset_free(loop):
    mpc, x, _ = loop
    assert abs(x[-1, 2] - 0.6) < 2e-4  # m
    assert mpc.disturbance == pytest.approx(0.2, abs=0.01)  # V: the plant's offset found


def test_a_reset_repeats_the_run_bit_for_bit(f, loop):
    mpc, x, u = loop
    again_x, again_u = _closed_loop(mpc, f, x[0], 0.6, 1.0, 0.2)
    assert np.array_equal(again_u, u[: len(again_u)])
    assert np.array_equal(again_x, x[: len(again_x)])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"dynamics": "f"}, "dynamics must be a casadi.Function"),
        ({"dynamics": "scalar"}, "dynamics must map x"),
        ({"period": 0.055}, "whole multiple of the control period"),
        ({"horizon": 0}, "horizon"),
        ({"disturbance_gain": 1.5}, "disturbance_gain must be in"),
        ({"iterations": 0}, "iterations"),
        ({"compile": "yes"}, "compile must be True or False"),
        ({"u_max": -1.0}, "u_max"),
    ],
)
def test_bad_settings_are_one_line_errors(f, change, message):
    change = dict(change)
    model = change.pop("dynamics", f)
    if model == "scalar":
        x, u = ca.SX.sym("x"), ca.SX.sym("u")
        model = ca.Function("g", [x, u], [x * u])
    with pytest.raises(DesignError, match=message) as info:
        _mpc(model, **change)
    assert "\n" not in str(info.value)


def test_it_needs_the_state(f):
    mpc = _mpc(f)
    with pytest.raises(DesignError, match="needs observation.state"):
        mpc.command(Observation(None, 0.0, 0.5), 0.5, 0.0)


def test_the_built_in_bound_is_inside_the_failure_angle_and_the_stops(params):
    bound = TRACKING.nmpc_theta_max_of(params)  # the report's rig turns right round
    assert bound == FAILURE_ANGLE - TRACKING.nmpc_theta_margin and bound < FAILURE_ANGLE
    bb01 = load_params(rig="bb01")
    assert TRACKING.nmpc_theta_max_of(bb01) == TRACKING.stop_share * bb01.servo_range


def test_a_lost_ball_gets_a_finite_voltage_not_an_exception(f, capfd):
    """Far off the model's domain the QPs have no use: the ball read 1e200 m away with the
    gear over top dead centre (the model has no value), or 1e31 m away (beyond OSQP's
    infinity: its update refused the bounds and printed so on standard output, which
    corrupted ``--json`` output). The NMPC does not call OSQP there, prints nothing,
    counts the periods, keeps its disturbance estimate within the voltage limit and still
    returns a voltage within it."""
    mpc = _mpc(f, horizon=10)
    x, u = np.array([0.0, 0.0, 0.5, 0.0]), 0.0
    for lost in ([3.0, 40.0, 1e200, 15.0], [0.0, 0.0, 1e31, 0.0]):
        mpc.reset(x)
        for state in [x] * 5 + [np.array(lost)] * 10:
            u = mpc.command(Observation(state, None, None), 0.5, u)
            assert math.isfinite(u) and abs(u) <= 4.0
        assert mpc.diagnostics()["nmpc_failed_solves"] == 2
        assert abs(mpc.disturbance) <= 4.0
    assert capfd.readouterr().out == ""


def test_an_unreachable_bound_is_softened_and_a_failed_qp_applies_the_lqr_law(f, monkeypatch):
    """The gear past its bound and turning away from it: the hard QP has no solution, the
    softened one brakes at full voltage. With no QP solved (made so here) the move is the
    sampled LQR law about the target, not the shifted plan's."""
    mpc = _mpc(f, horizon=10, theta_max=0.3)
    x = np.array([0.4, 5.0, 0.5, 0.0])
    mpc.reset(x)
    assert mpc.command(Observation(x, None, None), 0.5, 0.0) == pytest.approx(-4.0, abs=1e-4)
    assert mpc.diagnostics()["nmpc_softened_solves"] == 1
    assert mpc.diagnostics()["nmpc_failed_solves"] == 0
    mpc.reset(x)  # fresh QPs
    monkeypatch.setattr(mpc._qp, "_usable", frozenset())  # no status counts as solved
    u = mpc.command(Observation(x, None, None), 0.5, 0.0)
    x_s, u_s = mpc.target
    lqr = u_s - float(mpc.lqr.K @ (x - x_s))
    assert u == pytest.approx(min(max(lqr, -4.0), 4.0), abs=1e-12)
    assert mpc.diagnostics()["nmpc_failed_solves"] == 1
