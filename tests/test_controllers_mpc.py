"""Linear MPC (OSQP): the unconstrained LQR law, the limits, offset-free tracking, the warm
start, refusals and determinism, on a hand-written linear discrete plant at dt = 0.01 s."""

import json

import numpy as np
import pytest

from controllers import (
    ENCODER_QUANTUM,
    DesignError,
    LinearMpc,
    Observation,
    RigModel,
    design_dlqr,
    quantization_variance,
    zoh,
)

#: MuJoCo's linearization at r = 0.5 m (trim 0.6877 V).
A = np.array(
    [
        [0.0, 1.0, 0.0, 0.0],
        [-1.972e-03, -9.0169, -14.815, 1.2e-09],
        [0.0, 0.0, 0.0, 1.0],
        [-0.20967, -1.1667e-03, -1.9193e-03, 3.7e-12],
    ]
)
B = np.array([0.0, 52.914, 0.0, 6.8465e-03])
X_LIN = np.array([0.0, 0.0, 0.5, 0.0])
U_LIN = 0.6877
DT = 0.01
Q_GENTLE, RHO_GENTLE = (1.0, 0.0, 4.0, 0.0), 0.1
#: Weights that drive the 0.6 m step into both limits.
Q_HARD, RHO_HARD = (1.0, 0.0, 100.0, 0.0), 0.01
AD, BD = zoh(A, B[:, None], DT)
BD = BD[:, 0]


def steady_state(r: float, d: float = 0.0) -> tuple[np.ndarray, float]:
    """The absolute rest state at ball position ``r`` and its voltage (with disturbance d)."""
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4], M[4, 2] = A, B, 1.0
    s = np.linalg.solve(M, np.r_[-B * d, r - X_LIN[2]])
    return s[:4] + X_LIN, float(s[4]) + U_LIN


#: The linear model; the sensors and noise are the rig's (the MPC does not use them).
RIG = RigModel(
    A=A,
    B=B,
    dt=DT,
    Sw=1e-4,
    var_theta=quantization_variance(ENCODER_QUANTUM),
    var_r=quantization_variance(0.01),
    r_period_steps=10,
    r_delay_steps=11,
    x_lin=X_LIN,
    u_lin=U_LIN,
)


def mpc(**kw) -> LinearMpc:
    return LinearMpc(RIG, **({"q": Q_HARD, "rho": RHO_HARD} | kw))


def simulate(controller, r0, r_ref, seconds, disturbance=0.0):
    """Closed loop on the linear plant at DT, input held and clipped to 4 V.

    Returns the commands, the states after each period and, per solve, the largest
    predicted |theta|.
    """
    x, u_prev = steady_state(r0)
    controller.reset(x)
    commands, states, predicted = [], [], []
    for k in range(round(seconds / DT)):
        u = controller.command(Observation(state=x.copy()), r_ref, u_prev)
        if k % 5 == 0:
            predicted.append(np.max(np.abs(controller.prediction[0][1:, 0])))
        u_prev = min(max(u, -4.0), 4.0)
        x = X_LIN + AD @ (x - X_LIN) + BD * (u_prev - U_LIN + disturbance)
        commands.append(u)
        states.append(x.copy())
    return np.array(commands), np.array(states), np.array(predicted)


@pytest.fixture(scope="module")
def hard() -> LinearMpc:
    return mpc()


@pytest.mark.parametrize("r_ref", [0.5, 0.65])
def test_unconstrained_first_move_is_the_sampled_lqr_law(r_ref):
    controller = mpc(q=Q_GENTLE, rho=RHO_GENTLE, tolerance=1e-7, polish=True)
    K = design_dlqr(A, B, Q_GENTLE, RHO_GENTLE, 0.05).K
    np.testing.assert_array_equal(controller.lqr.K, K)
    x_s, u_s = steady_state(r_ref)
    x = x_s + np.array([0.02, -0.05, 0.01, 0.005])
    controller.reset(x)
    u = controller.command(Observation(state=x), r_ref, u_s)
    assert u == pytest.approx(u_s - K @ (x - x_s), abs=1e-6)
    states, voltages = controller.prediction
    assert np.max(np.abs(voltages)) < 1.0 and np.max(np.abs(states[:, 0])) < 0.2  # no limit
    # the whole plan is the LQR closed loop
    Ad, Bd = zoh(A, B[:, None], 0.05)
    dx = x - x_s
    for k in range(5):
        np.testing.assert_allclose(states[k], x_s + dx, atol=1e-6)
        dx = Ad @ dx - Bd[:, 0] * (K @ dx)


def test_limits_hold_through_a_large_step(hard):
    commands, states, predicted = simulate(hard, 0.2, 0.8, 12.0)
    assert np.max(np.abs(commands)) <= 4.0
    assert np.max(np.abs(commands)) > 3.99  # the voltage limit is reached
    assert 1.29 < np.max(predicted) <= 1.3 + 2e-3  # the angle limit too, at the samples
    assert np.max(np.abs(states[:, 0])) < 1.3 + 0.05  # and between them, a little more
    assert abs(states[-1, 2] - 0.8) < 1e-3
    assert np.max(np.abs(states[-200:, 2] - 0.8)) < 2e-3
    diagnostics = hard.diagnostics()
    assert diagnostics["mpc_solves"] == 12.0 / 0.05
    assert diagnostics["mpc_failed_solves"] == 0
    assert len(hard.solve_times) == diagnostics["mpc_solves"]
    assert np.all(hard.solve_times > 0)


def test_constant_input_disturbance_leaves_no_offset():
    controller = mpc(q=Q_GENTLE, rho=RHO_GENTLE)
    _, states, _ = simulate(controller, 0.5, 0.65, 30.0, disturbance=0.1)
    assert abs(states[-1, 2] - 0.65) < 1e-4
    assert controller.disturbance == pytest.approx(0.1, abs=1e-4)
    # without the estimate the same disturbance leaves an offset
    blind = mpc(q=Q_GENTLE, rho=RHO_GENTLE, disturbance_gain=0.0)
    _, states, _ = simulate(blind, 0.5, 0.65, 30.0, disturbance=0.1)
    assert abs(states[-1, 2] - 0.65) > 1e-2
    assert blind.disturbance == 0.0


def test_disturbance_estimate_uses_the_applied_voltage_average(hard):
    """What the loop says it applied is what the estimate predicts with: no false disturbance."""
    x, u0 = steady_state(0.3)
    hard.reset(x)
    applied = u0
    for _ in range(40):
        u = hard.command(Observation(state=x.copy()), 0.5, applied)
        applied = min(max(0.5 * u, -1.0), 1.0)  # not what was commanded
        x = X_LIN + AD @ (x - X_LIN) + BD * (applied - U_LIN)
    assert abs(hard.disturbance) < 1e-9


def test_warm_start_beats_a_cold_start(hard):
    """The second solve of a step, warm-started from the shifted plan, against a cold one."""
    x, u_prev = steady_state(0.2)
    hard.reset(x)
    for _ in range(5):
        u = hard.command(Observation(state=x.copy()), 0.8, u_prev)
        u_prev = min(max(u, -4.0), 4.0)
        x = X_LIN + AD @ (x - X_LIN) + BD * (u_prev - U_LIN)
    u_warm = hard.command(Observation(state=x.copy()), 0.8, u_prev)
    cold = mpc()
    u_cold = cold.command(Observation(state=x.copy()), 0.8, u_prev)
    assert hard.solve_iterations.shape == (2,)
    assert hard.solve_iterations[1] < cold.solve_iterations[0] / 3
    assert hard.solve_iterations[1] < hard.solve_iterations[0] / 3
    assert u_warm == pytest.approx(u_cold, abs=1e-2)
    assert hard.diagnostics() == {
        "mpc_solves": 2,
        "mpc_iteration_limit_share": 0.0,
        "mpc_softened_solves": 0,
        "mpc_failed_solves": 0,
    }


def test_solves_every_period_and_holds_in_between(hard):
    x, u0 = steady_state(0.4)
    hard.reset(x)
    commands = [hard.command(Observation(state=x), 0.6, u0) for _ in range(12)]
    assert hard.diagnostics()["mpc_solves"] == 3  # calls 0, 5 and 10
    assert commands[:5] == [commands[0]] * 5
    assert commands[5:10] == [commands[5]] * 5
    hard.reset(x)  # mid-period: the next call solves, the counters restart
    assert hard.diagnostics()["mpc_solves"] == 0
    hard.command(Observation(state=x), 0.6, u0)
    assert hard.diagnostics()["mpc_solves"] == 1


#: The gear spinning at 20 rad/s at 1.2 rad: no voltage stops it before 1.75 rad.
WILD = np.array([1.2, 20.0, 0.5, 0.0])


def test_an_angle_bound_out_of_reach_is_softened(hard):
    x, u0 = steady_state(0.5)
    hard.reset(x)
    for _ in range(10):
        hard.command(Observation(state=x), 0.7, u0)
    u = hard.command(Observation(state=WILD), 0.7, u0)
    assert u == -4.0  # the hardest braking, where the hard problem has no plan at all
    states, _ = hard.prediction
    assert states[1, 0] > 1.3 + 0.4  # the bound cannot hold at the next samples
    assert np.max(np.abs(states[4:, 0])) <= 1.3 + 2e-3  # and is back within it in 0.2 s
    assert hard.diagnostics() == {
        "mpc_solves": 3,
        "mpc_iteration_limit_share": 0.0,
        "mpc_softened_solves": 1,
        "mpc_failed_solves": 0,
    }
    fresh = mpc()  # no plan to warm-start from: the same
    assert fresh.command(Observation(state=WILD), 0.7, u0) == pytest.approx(-4.0, abs=1e-3)
    assert fresh.diagnostics()["mpc_softened_solves"] == 1


def test_a_failed_solve_applies_the_lqr_law(monkeypatch):
    """Both problems unsolved (made so here): feedback from the measured state, clipped,
    not the last plan's next move (open loop from a state it did not foresee)."""
    controller = mpc(disturbance_gain=0.0)  # the target stays put while the state does
    x_s, u_s = steady_state(0.7)
    x = x_s + np.array([0.02, -0.05, 0.01, 0.005])
    controller.reset(x)
    for _ in range(5):
        controller.command(Observation(state=x), 0.7, u_s)
    planned = controller.prediction[1][1]
    monkeypatch.setattr(controller._qp, "_usable", frozenset())  # no status counts as solved
    u = controller.command(Observation(state=x), 0.7, u_s)
    assert u == pytest.approx(u_s - controller.lqr.K @ (x - x_s), abs=1e-9)
    assert abs(u - planned) > 0.1
    assert controller.diagnostics()["mpc_failed_solves"] == 1


def test_iteration_limit_is_counted_and_its_solution_used():
    controller = mpc(max_iter=5)
    commands, _, _ = simulate(controller, 0.2, 0.8, 0.5)
    diagnostics = controller.diagnostics()
    assert diagnostics["mpc_iteration_limit_share"] > 0.5
    assert diagnostics["mpc_failed_solves"] == 0
    assert np.all(np.abs(commands) <= 4.0)
    json.dumps(diagnostics)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"period": 0.055}, "period must be a whole multiple of the control period 0.01 s"),
        ({"period": 0.005}, "period must be a whole multiple of the control period 0.01 s"),
        ({"period": -0.05}, "period must be > 0"),
        ({"horizon": 0}, "horizon must be an integer >= 1"),
        ({"horizon": 2.5}, "horizon must be an integer >= 1"),
        ({"theta_max": 0.0}, "theta_max must be > 0"),
        ({"theta_max": -1.0}, "theta_max must be > 0"),
        ({"theta_penalty": 0.0}, "theta_penalty must be > 0"),
        ({"u_max": 0.0}, "u_max must be > 0"),
        ({"u_max": float("nan")}, "u_max must be a finite number"),
        ({"q": (1.0, 0.0, -4.0, 0.0)}, "q entries must be >= 0"),
        ({"q": (1.0, 0.0, 4.0)}, "q must have shape (4,)"),
        ({"rho": 0.0}, "rho must be > 0"),
        ({"max_iter": 0}, "max_iter must be an integer >= 1"),
        ({"disturbance_gain": 1.5}, "disturbance_gain must be in [0, 1]"),
        ({"tolerance": 0.0}, "tolerance must be > 0"),
    ],
)
def test_bad_input_is_refused_in_one_line(kwargs, words):
    with pytest.raises(DesignError) as err:
        mpc(**kwargs)
    assert words in str(err.value)
    assert "\n" not in str(err.value)


def test_command_needs_the_state(hard):
    hard.reset(X_LIN)
    with pytest.raises(DesignError, match="LinearMpc needs observation.state"):
        hard.command(Observation(theta=0.0, r=0.5), 0.5, U_LIN)
    with pytest.raises(DesignError, match="r_ref must be a finite number"):
        hard.command(Observation(state=X_LIN.copy()), float("nan"), U_LIN)


def test_properties(hard):
    assert hard.period == 0.05
    assert hard.horizon == 80
    assert hard.lqr.dt == 0.05
    assert hard.estimate() is None


def test_runs_are_bit_identical(hard):
    first, _, _ = simulate(hard, 0.2, 0.8, 2.0)
    again, _, _ = simulate(hard, 0.2, 0.8, 2.0)  # the same controller, reset
    fresh, _, _ = simulate(mpc(), 0.2, 0.8, 2.0)
    assert first.tobytes() == again.tobytes() == fresh.tobytes()
