"""Kalman estimation: the report's observer gain and the multi-rate, delayed-ultrasonic filters."""

import importlib
from dataclasses import replace

import numpy as np
import pytest
from published import PUBLISHED_A, PUBLISHED_B, PUBLISHED_KO, PUBLISHED_SV, PUBLISHED_SW
from scipy.linalg import expm

from controllers import (
    C_MEASURED,
    ENCODER_QUANTUM,
    ROW_R,
    ROW_THETA,
    DesignError,
    FixedGainKalman,
    MultiRateEstimator,
    MultiRateKalman,
    RigModel,
    correct_covariance,
    design_lqe,
    design_lqr,
    lifted_steady_prior,
    multirate_model,
    predict_covariance,
    quantization_variance,
    reading_rows,
)
from controllers.estimation.base import FusedLayout
from controllers.estimation.fixed_gain_kalman import TableKey

DT = 0.01
VAR_THETA = quantization_variance(ENCODER_QUANTUM)
VAR_R = quantization_variance(0.01 * 1.0)
DELAY, PERIOD = 11, 10
RIG_FIELDS = {
    "A": PUBLISHED_A,
    "B": PUBLISHED_B,
    "dt": DT,
    "Sw": PUBLISHED_SW,
    "var_theta": VAR_THETA,
    "var_r": VAR_R,
    "r_period_steps": PERIOD,
    "r_delay_steps": DELAY,
}
RIG = RigModel(**RIG_FIELDS)
FILTERS = [MultiRateKalman, FixedGainKalman]


def test_observer_gain_reproduces_published():
    design = design_lqe(PUBLISHED_A, PUBLISHED_B, C_MEASURED, PUBLISHED_SW, PUBLISHED_SV)
    np.testing.assert_allclose(design.L, PUBLISHED_KO, rtol=5e-3)
    assert np.all(design.closed_loop_eigenvalues.real < 0)
    residual = (
        PUBLISHED_A @ design.P
        + design.P @ PUBLISHED_A.T
        + PUBLISHED_SW * np.outer(PUBLISHED_B, PUBLISHED_B)
        - design.P @ C_MEASURED.T @ np.linalg.solve(PUBLISHED_SV, C_MEASURED @ design.P)
    )
    assert np.max(np.abs(residual)) < 1e-9 * np.max(np.abs(design.P))


def test_observer_accepts_a_diagonal_vector():
    full = design_lqe(PUBLISHED_A, PUBLISHED_B, C_MEASURED, PUBLISHED_SW, PUBLISHED_SV)
    vector = design_lqe(PUBLISHED_A, PUBLISHED_B, C_MEASURED, PUBLISHED_SW, np.diag(PUBLISHED_SV))
    np.testing.assert_allclose(vector.L, full.L)


def test_sensor_variances_match_published():
    assert VAR_THETA == pytest.approx(1.255e-5, rel=1e-3)
    assert VAR_R == pytest.approx(8.3e-6, rel=5e-3)


def test_observer_errors():
    decoupled = PUBLISHED_A.copy()
    decoupled[1, 2] = decoupled[3, 0] = 0.0  # gear and ball independent
    with pytest.raises(DesignError, match=r"\(A, C\) is not observable.*rank 2 < 4"):
        design_lqe(decoupled, PUBLISHED_B, [[1, 0, 0, 0]], PUBLISHED_SW, [1.26e-7])
    with pytest.raises(DesignError, match=r"\(A, C\) is not observable.*rank 0 < 4"):
        design_lqe(PUBLISHED_A, PUBLISHED_B, np.zeros((2, 4)), PUBLISHED_SW, PUBLISHED_SV)
    with pytest.raises(DesignError, match=r"Sw must be > 0, got -1"):
        design_lqe(PUBLISHED_A, PUBLISHED_B, C_MEASURED, -1.0, PUBLISHED_SV)
    with pytest.raises(DesignError, match=r"Sv must be positive definite"):
        design_lqe(PUBLISHED_A, PUBLISHED_B, C_MEASURED, PUBLISHED_SW, [1.26e-7, 0.0])
    with pytest.raises(DesignError, match=r"Sv must have shape \(2,\), got \(3,\)"):
        design_lqe(PUBLISHED_A, PUBLISHED_B, C_MEASURED, PUBLISHED_SW, [1, 2, 3])
    with pytest.raises(DesignError, match=r"C must have shape \(2, 4\), got \(2, 3\)"):
        design_lqe(PUBLISHED_A, PUBLISHED_B, np.zeros((2, 3)), PUBLISHED_SW, PUBLISHED_SV)


def test_process_noise_is_the_sampled_white_noise_integral():
    model = multirate_model(RIG)
    s = np.linspace(0, DT, 2001)
    step, transition, integrand = expm(PUBLISHED_A * s[1]), np.eye(4), []
    for _ in s:
        integrand.append(transition @ np.outer(PUBLISHED_B, PUBLISHED_B) @ transition.T)
        transition = step @ transition
    Qd = PUBLISHED_SW * np.trapezoid(integrand, s, axis=0)
    np.testing.assert_allclose(model.Qd[:4, :4], Qd, rtol=1e-5, atol=1e-7 * np.max(Qd))
    assert np.all(model.Qd[4:] == 0) and np.all(model.Qd[:, 4:] == 0)


def test_shift_register_delivers_r_delayed_by_the_delay():
    model = multirate_model(RIG)
    rng = np.random.default_rng(0)
    z = np.concatenate([rng.normal(size=4), np.zeros(DELAY)])
    r_history = []
    for _ in range(40):
        r_history.append(z[2])
        z = model.Phi @ z + model.Gamma * rng.normal()
    r_history.append(z[2])
    assert model.H[1] @ z == r_history[-1 - DELAY]
    assert model.H[0] @ z == z[0]


@pytest.mark.parametrize("cls", FILTERS)
def test_periodic_steady_state_is_periodic(cls):
    model = multirate_model(RIG)
    steady = cls(RIG).steady_state
    assert steady.gains.shape == (PERIOD, 4 + DELAY, 2)
    assert np.all(steady.gains[0, :, 1] != 0) and np.all(steady.gains[1:, :, 1] == 0)
    wrapped = model.Phi @ steady.P_post[-1] @ model.Phi.T + model.Qd
    np.testing.assert_allclose(wrapped, steady.P_prior[0], rtol=0, atol=1e-10 * np.max(wrapped))
    assert np.all(np.diag(steady.P_post[0]) <= np.diag(steady.P_prior[0]))


def _one_cycle(model, P):
    """The filter's Riccati recursion over one ultrasonic cycle, from the phase-0 prior P."""
    for phase in range(model.r_period_steps):
        rows = reading_rows(True, phase == 0)
        _, posterior = correct_covariance(P, model.H[rows], model.variances[rows])
        P = predict_covariance(model, posterior)
    return P


@pytest.mark.parametrize("delay", [0, DELAY])
def test_the_lifted_riccati_solution_is_the_recursions_fixed_point(delay):
    """300 cycles of the recursion from the solved prior leave it where it was.

    Each entry is measured on its own scale, sqrt(P_ii P_jj): on the largest entry's alone
    the recursion from P = I looked converged (1e-11) while the ultrasonic's gains were
    still 3e-6 away.
    """
    model = multirate_model(replace(RIG, r_delay_steps=delay))
    P = lifted_steady_prior(model)
    assert np.all(np.linalg.eigvalsh(P) > -1e-12 * np.max(P))  # a covariance
    converged = P
    for _ in range(300):
        converged = _one_cycle(model, converged)
    scale = np.sqrt(np.outer(np.diag(converged), np.diag(converged)))
    assert np.max(np.abs(P - converged) / scale) < 1e-8  # 1.1e-9 and 7e-11 measured


def test_without_the_solve_the_recursion_from_the_identity_reaches_the_same_steady_state(
    monkeypatch,
):
    # the module, not the function of the same name the package exports
    mm = importlib.import_module("controllers.estimation.multirate_model")
    model = multirate_model(RIG)
    solved = mm.periodic_kalman_gains(model)

    def no_solution(model):
        raise np.linalg.LinAlgError("no stable deflating subspace")

    monkeypatch.setattr(mm, "lifted_steady_prior", no_solution)
    # some 400 cycles from P = I, to a tighter stop than the default (whose 1e-12 of the
    # largest entry, the velocity's variance, leaves the ultrasonic's gains 3e-6 away)
    iterated = mm.periodic_kalman_gains(model, rtol=1e-15)
    for reading in (ROW_THETA, ROW_R):
        a, b = solved.gains[..., reading], iterated.gains[..., reading]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-7 * np.max(np.abs(b)))
    for a, b in ((solved.P_prior, iterated.P_prior), (solved.P_post, iterated.P_post)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.max(np.abs(b)))
    assert not np.array_equal(solved.gains, iterated.gains)  # two ways, not one run twice


def _simulate(rng, steps, r_ref):
    """Exact sampled linear plant under u = -K (x - [0, 0, r_ref(t), 0]), with rig sensors.

    Returns the states, the applied voltages and the readings (NaN where none arrived); the
    ultrasonic reading at step k is r[k - DELAY] (r[0] before the start) plus noise.
    """
    model = multirate_model(replace(RIG, r_delay_steps=0))
    eigval, eigvec = np.linalg.eigh(model.Qd)
    noise_root = eigvec * np.sqrt(np.clip(eigval, 0, None))
    K = design_lqr(PUBLISHED_A, PUBLISHED_B, (1, 0, 4, 0), 0.1).K
    x = np.zeros(4)
    states, volts = np.zeros((steps, 4)), np.zeros(steps)
    y_theta, y_r = np.zeros(steps), np.full(steps, np.nan)
    for k in range(steps):
        states[k] = x
        y_theta[k] = x[0] + np.sqrt(VAR_THETA) * rng.normal()
        if k % PERIOD == 0:
            y_r[k] = states[max(k - DELAY, 0), 2] + np.sqrt(VAR_R) * rng.normal()
        volts[k] = -K @ (x - [0, 0, r_ref(k * DT), 0])
        x = model.Phi @ x + model.Gamma * volts[k] + noise_root @ rng.normal(size=4)
    return states, volts, y_theta, y_r


def _filter(kf, volts, y_theta, y_r, x_lin=None, u_lin=0.0):
    """Feed deviation data, shifted to the operating point, to the filter; return its output."""
    x_lin = np.zeros(4) if x_lin is None else x_lin
    kf.reset(x_lin)
    estimates, covariances = [], []
    for k in range(len(volts)):
        u_prev = (volts[k - 1] if k else 0.0) + u_lin
        reading_r = None if np.isnan(y_r[k]) else y_r[k] + x_lin[2]
        estimates.append(kf.update(u_prev, y_theta[k] + x_lin[0], reading_r))
        covariances.append(kf.P)
    return np.array(estimates), np.array(covariances)


@pytest.mark.slow
def test_estimation_error_matches_filter_covariance():
    states, volts, y_theta, y_r = _simulate(np.random.default_rng(1), 60_000, lambda _t: 0.0)
    kf = MultiRateKalman(RIG)
    estimates, covariances = _filter(kf, volts, y_theta, y_r)
    error = (estimates - states)[500:]
    ratio = np.mean(error**2, axis=0) / np.mean(np.diagonal(covariances[500:], 0, 1, 2), axis=0)
    # theta and theta_dot errors decorrelate within a few steps, r and r_dot only over seconds
    # (N_eff ~ 100 over 600 s), hence the wider band on the ball.
    np.testing.assert_allclose(ratio[:2], 1.0, atol=0.05)
    np.testing.assert_allclose(ratio[2:], 1.0, atol=0.2)
    assert np.all(np.abs(error.mean(axis=0)) < 0.2 * error.std(axis=0))


def test_fixed_periodic_gains_give_the_full_filters_estimates():
    """Started in the periodic steady state, the fixed-gain filter is the full filter."""
    states, volts, y_theta, y_r = _simulate(np.random.default_rng(4), 3_000, lambda t: 0.1)
    full = MultiRateKalman(RIG)
    fixed = FixedGainKalman(RIG)
    est_full, cov_full = _filter(full, volts, y_theta, y_r)
    est_fixed, cov_fixed = _filter(fixed, volts, y_theta, y_r)
    np.testing.assert_allclose(est_fixed, est_full, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(cov_fixed, cov_full, rtol=1e-4, atol=1e-11)
    assert np.abs(est_fixed - states).max() > 0  # a real estimate, not the truth


def test_modelling_the_ultrasonic_delay_reduces_the_r_error():
    def square_wave(t):
        return 0.2 if (t // 4) % 2 else -0.2

    states, volts, y_theta, y_r = _simulate(np.random.default_rng(2), 3000, square_wave)
    rms = {}
    for delay in (DELAY, 0):
        kf = MultiRateKalman(replace(RIG, r_delay_steps=delay))
        estimates, _ = _filter(kf, volts, y_theta, y_r)
        rms[delay] = np.sqrt(np.mean((estimates - states)[100:, 2] ** 2))
    assert rms[DELAY] < 0.3 * rms[0]


@pytest.mark.parametrize("cls", FILTERS)
def test_operating_point_shifts_inputs_and_estimates(cls):
    """The affine offset of the absolute-unit filter (a column of each fused fixed-gain
    matrix) turns it into the deviation filter shifted by the operating point."""
    states, volts, y_theta, y_r = _simulate(np.random.default_rng(3), 300, lambda _t: 0.1)
    x_lin, u_lin = np.array([0.0, 0.0, 0.5, 0.0]), 0.68772
    plain = cls(RIG)
    shifted = cls(replace(RIG, x_lin=x_lin, u_lin=u_lin))
    deviation, _ = _filter(plain, volts, y_theta, y_r)
    absolute, _ = _filter(shifted, volts, y_theta, y_r, x_lin, u_lin)
    np.testing.assert_allclose(absolute - x_lin, deviation, atol=1e-12)
    np.testing.assert_allclose(shifted.x_hat, x_lin + deviation[-1], atol=1e-12)


def test_first_update_after_reset_only_corrects():
    kf = MultiRateKalman(RIG, P0=np.eye(4))
    x0 = np.array([0.01, -0.2, 0.03, 0.004])
    kf.reset(x0, np.eye(4))
    np.testing.assert_array_equal(kf.update(3.0, None, None), x0)
    np.testing.assert_array_equal(kf.P, np.eye(4))
    model = kf.model
    expected = model.Phi[:4, :4] @ x0 + model.Gamma[:4] * 1.5
    np.testing.assert_allclose(kf.update(1.5, None, None), expected, rtol=1e-12)


def test_fixed_gain_first_update_after_reset_only_corrects():
    kf = FixedGainKalman(RIG)
    x0 = np.array([0.01, -0.2, 0.03, 0.004])
    kf.reset(x0)
    np.testing.assert_array_equal(kf.P, kf.steady_state.P_post[0][:4, :4])
    np.testing.assert_array_equal(kf.update(3.0, None, None), x0)
    model = kf.model
    expected = model.Phi[:4, :4] @ x0 + model.Gamma[:4] * 1.5
    np.testing.assert_allclose(kf.update(1.5, None, None), expected, rtol=1e-12)
    # no ultrasonic reading: the phase advanced twice; it saturates at the last one
    np.testing.assert_array_equal(kf.P, kf.steady_state.P_post[2][:4, :4])
    for _ in range(3 * PERIOD):
        kf.update(0.0, 0.0, None)
    np.testing.assert_array_equal(kf.P, kf.steady_state.P_post[-1][:4, :4])
    kf.update(0.0, 0.0, 0.0)
    np.testing.assert_array_equal(kf.P, kf.steady_state.P_post[0][:4, :4])


def test_fused_layout_names_the_slots_of_v_and_the_rows_of_a_table():
    n = 4 + DELAY
    layout = FusedLayout(n)
    assert (layout.z, layout.x, layout.out) == (slice(0, n), slice(0, 4), slice(0, n + 1))
    assert (layout.u, layout.y_theta, layout.y_r, layout.one) == (n, n + 1, n + 2, n + 3)
    assert layout.y == slice(layout.y_theta, layout.y_r + 1)
    assert layout.readout == layout.u == layout.readout_row
    assert (layout.rows, layout.width) == (n + 1, n + 4)
    assert FixedGainKalman(RIG).layout == layout == MultiRateKalman(RIG).layout
    with pytest.raises(AttributeError):
        layout.u = 0


def test_fused_tables_are_keyed_by_case():
    kf = FixedGainKalman(RIG)
    key = TableKey(predict=True, phase=0, has_theta=True, has_r=True)
    assert key == (True, 0, True, True)
    np.testing.assert_array_equal(kf.fused_table(key), kf.fused_table((True, 0, True, True)))
    with pytest.raises(KeyError):  # an ultrasonic reading restarts the phase at 0
        kf.fused_table(TableKey(True, 1, True, True))
    table = kf.fused_table(key)
    table[:] = 0.0  # a copy
    assert np.any(kf.fused_table(key) != 0.0)


def test_fused_table_slots_hold_offset_input_gains_and_readout():
    """Applied to a vector with one slot set, a table gives that slot's column."""
    x_lin, u_lin = np.array([0.0, 0.0, 0.5, 0.0]), 0.68772
    kf = FixedGainKalman(replace(RIG, x_lin=x_lin, u_lin=u_lin))
    readout_gain = np.array([3.5, 0.2, -6.6, -14.6])
    kf.set_readout(readout_gain)
    model, layout, gains = kf.model, kf.layout, kf.steady_state.gains
    z_lin = np.concatenate([x_lin, np.full(DELAY, x_lin[2])])
    offset = z_lin - model.Phi @ z_lin - model.Gamma * u_lin
    np.testing.assert_allclose(kf.offset, offset, rtol=1e-14, atol=1e-15)
    assert np.any(offset != 0.0)

    def unit(slot):
        v = np.zeros(layout.width)
        v[slot] = 1.0
        return v

    # no readings: the model's prediction, column by column
    W = kf.fused_table(TableKey(predict=True, phase=3, has_theta=False, has_r=False))
    assert W.shape == (layout.rows, layout.width)
    np.testing.assert_allclose((W @ unit(layout.one))[layout.z], offset, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal((W @ unit(layout.u))[layout.z], model.Gamma)
    np.testing.assert_array_equal((W @ unit(1))[layout.z], model.Phi[:, 1])
    assert not np.any((W @ (unit(layout.y_theta) + unit(layout.y_r)))[layout.z])
    for slot in (layout.one, layout.u, 1):
        column = W @ unit(slot)
        assert column[layout.readout_row] == pytest.approx(readout_gain @ column[layout.x])
    # readings: the correction (I - G H) of the prediction plus G y
    W = kf.fused_table(TableKey(predict=True, phase=0, has_theta=True, has_r=True))
    I_GH = np.eye(layout.n) - gains[0] @ model.H
    np.testing.assert_allclose((W @ unit(layout.one))[layout.z], I_GH @ offset, atol=1e-15)
    np.testing.assert_allclose((W @ unit(layout.u))[layout.z], I_GH @ model.Gamma, atol=1e-15)
    np.testing.assert_array_equal((W @ unit(layout.y_theta))[layout.z], gains[0][:, 0])
    np.testing.assert_array_equal((W @ unit(layout.y_r))[layout.z], gains[0][:, 1])
    np.testing.assert_array_equal(W[layout.z, layout.y], gains[0])
    # without prediction: no input, no offset
    W = kf.fused_table(TableKey(predict=False, phase=0, has_theta=False, has_r=False))
    np.testing.assert_array_equal(W[layout.z, layout.z], np.eye(layout.n))
    assert not np.any(W[layout.z, layout.u]) and not np.any(W[layout.z, layout.one])


def test_step_writes_z_and_the_readout_where_the_layout_says():
    kf = FixedGainKalman(RIG)
    readout_gain = np.array([1.0, 2.0, 3.0, 4.0])
    kf.set_readout(readout_gain)
    x0 = np.array([0.01, -0.2, 0.03, 0.004])
    kf.reset(x0)
    assert kf.readout == pytest.approx(readout_gain @ x0, rel=1e-14)
    x = kf.update(0.3, 0.011, 0.029)
    assert kf.readout == pytest.approx(readout_gain @ x, rel=1e-12)
    x = kf.update(0.3, 0.012, None)
    assert kf.readout == pytest.approx(readout_gain @ x, rel=1e-12)


def test_the_base_is_abstract():
    with pytest.raises(TypeError):
        MultiRateEstimator(RIG)
    assert all(issubclass(cls, MultiRateEstimator) for cls in FILTERS)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"A": np.eye(3)}, r"A must have shape \(4, 4\), got \(3, 3\)"),
        ({"B": [0.0, 1.0]}, r"B must have shape \(4,\)"),
        ({"dt": 0.0}, r"dt must be > 0, got 0"),
        ({"Sw": -1.0}, r"Sw must be > 0, got -1"),
        ({"var_theta": 0.0}, r"var_theta must be > 0, got 0"),
        ({"var_r": float("nan")}, r"var_r must be a finite number"),
        ({"r_period_steps": 0}, r"r_period_steps must be an integer >= 1, got 0"),
        ({"r_delay_steps": -1}, r"r_delay_steps must be an integer >= 0, got -1"),
        ({"r_delay_steps": 1.5}, r"r_delay_steps must be an integer >= 0, got 1.5"),
        ({"x_lin": [0, 0, 0.5]}, r"x_lin must have shape \(4,\), got \(3,\)"),
        ({"u_lin": float("inf")}, r"u_lin must be a finite number"),
    ],
)
def test_rig_model_errors(fields, match):
    with pytest.raises(DesignError, match=match) as err:
        RigModel(**(RIG_FIELDS | fields))
    assert "\n" not in str(err.value)


def test_rig_model_is_frozen_and_checked_once():
    assert RIG.B.shape == (4,) and RIG.x_lin.tolist() == [0.0] * 4 and RIG.u_lin == 0.0
    assert RigModel(**(RIG_FIELDS | {"B": PUBLISHED_B[:, None]})).B.shape == (4,)
    with pytest.raises(AttributeError):
        RIG.dt = 0.02
    with pytest.raises(TypeError):  # every field by name
        RigModel(*RIG_FIELDS.values())


@pytest.mark.parametrize(
    ("cls", "kwargs", "match"),
    [(cls, {"x0": [0, 0, 0.5]}, r"x0 must have shape \(4,\), got \(3,\)") for cls in FILTERS]
    + [(MultiRateKalman, {"P0": -np.eye(4)}, r"P0 must be positive semi-definite")],
)
def test_multirate_filter_errors(cls, kwargs, match):
    with pytest.raises(DesignError, match=match):
        cls(RIG, **kwargs)


def test_fixed_gain_filter_takes_no_covariance():
    with pytest.raises(TypeError):
        FixedGainKalman(RIG, P0=np.eye(4))
    with pytest.raises(TypeError):
        FixedGainKalman(RIG, fixed_gains=True)
    with pytest.raises(TypeError):
        FixedGainKalman(RIG).reset(np.zeros(4), np.eye(4))


@pytest.mark.parametrize("cls", FILTERS)
def test_bad_readings_and_unobservable_model_raise(cls):
    kf = cls(RIG)
    with pytest.raises(DesignError, match=r"y_theta must be a finite number, got nan"):
        kf.update(0.0, float("nan"), None)
    with pytest.raises(DesignError, match=r"u_prev must be a finite number, got inf"):
        kf.update(float("inf"), 0.0, None)
    with pytest.raises(DesignError, match=r"y_r must be a finite number, got 'a'"):
        kf.step(0.0, 0.0, "a")
    with pytest.raises(DesignError, match=r"u_prev must be a finite number, got None"):
        kf.step(None, 0.0, None)
    np.testing.assert_array_equal(kf.x_hat, np.zeros(4))  # nothing was applied
    kf.step(np.float64(0.0), 1, None)  # numpy and integer readings are plain numbers
    assert kf.x_hat[0] != 0.0
    with pytest.raises(DesignError, match=r"\(A, C\) with y = \[theta, r\] is not observable"):
        cls(replace(RIG, A=np.zeros((4, 4))))


def _residual(x, u):
    """A made-up nonlinear residual (a sin-like ball acceleration) for the filters below."""
    delta = np.zeros(4)
    delta[3] = 1e-3 * DT * (np.sin(x[0]) - x[0] + 0.05 * u)
    delta[2] = 0.5 * DT * delta[3]
    return delta


def test_an_extended_prediction_is_the_same_in_both_filters():
    """The correction enters the prediction: the fixed-gain filter still equals the full one."""
    states, volts, y_theta, y_r = _simulate(np.random.default_rng(5), 3_000, lambda t: 0.1)
    estimates = []
    for cls in FILTERS:
        kf = cls(RIG)
        kf.set_prediction_correction(_residual)
        estimates.append(_filter(kf, volts, y_theta, y_r)[0])
    np.testing.assert_allclose(estimates[1], estimates[0], rtol=1e-6, atol=1e-9)
    plain = _filter(FixedGainKalman(RIG), volts, y_theta, y_r)[0]
    assert np.abs(estimates[1] - plain).max() > 1e-6  # the correction did change them


def test_an_extended_prediction_moves_a_prediction_by_its_delta():
    """With no reading, a predicting period lands exactly delta past the linear prediction."""
    delta = np.array([1e-4, 2e-3, -3e-4, 4e-3])
    for cls in FILTERS:
        plain, extended = cls(RIG), cls(RIG)
        extended.set_prediction_correction(lambda x, u: delta)
        for kf in (plain, extended):
            kf.reset([0.1, 0.0, 0.4, 0.0])
            kf.update(0.0, None, None)  # the first update only corrects
            kf.update(0.5, None, None)
        np.testing.assert_allclose(extended.x_hat - plain.x_hat, delta, rtol=1e-9, atol=1e-15)
