"""Kalman estimation: the seed's observer gain and the multi-rate, delayed-ultrasonic filter."""

import numpy as np
import pytest
from scipy.linalg import expm
from seed_reference import SEED_A, SEED_B, SEED_KO, SEED_SV, SEED_SW

from controllers import (
    C_MEASURED,
    ENCODER_QUANTUM,
    DesignError,
    MultiRateKalman,
    design_lqe,
    design_lqr,
    multirate_model,
    quantization_variance,
)

DT = 0.01
VAR_THETA = quantization_variance(ENCODER_QUANTUM)
VAR_R = quantization_variance(0.01 * 1.0)
DELAY, PERIOD = 11, 10


def test_observer_gain_reproduces_seed():
    design = design_lqe(SEED_A, SEED_B, C_MEASURED, SEED_SW, SEED_SV)
    np.testing.assert_allclose(design.L, SEED_KO, rtol=5e-3)
    assert np.all(design.closed_loop_eigenvalues.real < 0)
    residual = (
        SEED_A @ design.P
        + design.P @ SEED_A.T
        + SEED_SW * np.outer(SEED_B, SEED_B)
        - design.P @ C_MEASURED.T @ np.linalg.solve(SEED_SV, C_MEASURED @ design.P)
    )
    assert np.max(np.abs(residual)) < 1e-9 * np.max(np.abs(design.P))


def test_observer_accepts_a_diagonal_vector():
    full = design_lqe(SEED_A, SEED_B, C_MEASURED, SEED_SW, SEED_SV)
    vector = design_lqe(SEED_A, SEED_B, C_MEASURED, SEED_SW, np.diag(SEED_SV))
    np.testing.assert_allclose(vector.L, full.L)


def test_sensor_variances_match_seed():
    assert VAR_THETA == pytest.approx(1.255e-5, rel=1e-3)
    assert VAR_R == pytest.approx(8.3e-6, rel=5e-3)


def test_observer_errors():
    decoupled = SEED_A.copy()
    decoupled[1, 2] = decoupled[3, 0] = 0.0  # gear and ball independent
    with pytest.raises(DesignError, match=r"\(A, C\) is not observable.*rank 2 < 4"):
        design_lqe(decoupled, SEED_B, [[1, 0, 0, 0]], SEED_SW, [1.26e-7])
    with pytest.raises(DesignError, match=r"\(A, C\) is not observable.*rank 0 < 4"):
        design_lqe(SEED_A, SEED_B, np.zeros((2, 4)), SEED_SW, SEED_SV)
    with pytest.raises(DesignError, match=r"Sw must be > 0, got -1"):
        design_lqe(SEED_A, SEED_B, C_MEASURED, -1.0, SEED_SV)
    with pytest.raises(DesignError, match=r"Sv must be positive definite"):
        design_lqe(SEED_A, SEED_B, C_MEASURED, SEED_SW, [1.26e-7, 0.0])
    with pytest.raises(DesignError, match=r"Sv must have shape \(2,\), got \(3,\)"):
        design_lqe(SEED_A, SEED_B, C_MEASURED, SEED_SW, [1, 2, 3])
    with pytest.raises(DesignError, match=r"C must have shape \(2, 4\), got \(2, 3\)"):
        design_lqe(SEED_A, SEED_B, np.zeros((2, 3)), SEED_SW, SEED_SV)


def test_process_noise_is_the_sampled_white_noise_integral():
    model = multirate_model(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R)
    s = np.linspace(0, DT, 2001)
    step, transition, integrand = expm(SEED_A * s[1]), np.eye(4), []
    for _ in s:
        integrand.append(transition @ np.outer(SEED_B, SEED_B) @ transition.T)
        transition = step @ transition
    Qd = SEED_SW * np.trapezoid(integrand, s, axis=0)
    np.testing.assert_allclose(model.Qd[:4, :4], Qd, rtol=1e-5, atol=1e-7 * np.max(Qd))
    assert np.all(model.Qd[4:] == 0) and np.all(model.Qd[:, 4:] == 0)


def test_shift_register_delivers_r_delayed_by_the_delay():
    model = multirate_model(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R, PERIOD, DELAY)
    rng = np.random.default_rng(0)
    z = np.concatenate([rng.normal(size=4), np.zeros(DELAY)])
    r_history = []
    for _ in range(40):
        r_history.append(z[2])
        z = model.Phi @ z + model.Gamma * rng.normal()
    r_history.append(z[2])
    assert model.H[1] @ z == r_history[-1 - DELAY]
    assert model.H[0] @ z == z[0]


def test_periodic_steady_state_is_periodic():
    model = multirate_model(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R, PERIOD, DELAY)
    steady = MultiRateKalman(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R).steady_state
    assert steady.gains.shape == (PERIOD, 4 + DELAY, 2)
    assert np.all(steady.gains[0, :, 1] != 0) and np.all(steady.gains[1:, :, 1] == 0)
    wrapped = model.Phi @ steady.P_post[-1] @ model.Phi.T + model.Qd
    np.testing.assert_allclose(wrapped, steady.P_prior[0], rtol=0, atol=1e-10 * np.max(wrapped))
    assert np.all(np.diag(steady.P_post[0]) <= np.diag(steady.P_prior[0]))


def _simulate(rng, steps, r_ref):
    """Exact sampled linear plant under u = -K (x - [0, 0, r_ref(t), 0]), with rig sensors.

    Returns the states, the applied voltages and the readings (NaN where none arrived); the
    ultrasonic reading at step k is r[k - DELAY] (r[0] before the start) plus noise.
    """
    model = multirate_model(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R, PERIOD, 0)
    eigval, eigvec = np.linalg.eigh(model.Qd)
    noise_root = eigvec * np.sqrt(np.clip(eigval, 0, None))
    K = design_lqr(SEED_A, SEED_B, (1, 0, 4, 0), 0.1).K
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


def test_estimation_error_matches_filter_covariance():
    states, volts, y_theta, y_r = _simulate(np.random.default_rng(1), 60_000, lambda _t: 0.0)
    kf = MultiRateKalman(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R, PERIOD, DELAY)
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
    full = MultiRateKalman(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R, PERIOD, DELAY)
    fixed = MultiRateKalman(
        SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R, PERIOD, DELAY, fixed_gains=True
    )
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
        kf = MultiRateKalman(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R, PERIOD, delay)
        estimates, _ = _filter(kf, volts, y_theta, y_r)
        rms[delay] = np.sqrt(np.mean((estimates - states)[100:, 2] ** 2))
    assert rms[DELAY] < 0.3 * rms[0]


@pytest.mark.parametrize("fixed_gains", [False, True])
def test_operating_point_shifts_inputs_and_estimates(fixed_gains):
    """The affine offset of the absolute-unit filter (a column of each fused fixed-gain
    matrix) turns it into the deviation filter shifted by the operating point."""
    states, volts, y_theta, y_r = _simulate(np.random.default_rng(3), 300, lambda _t: 0.1)
    x_lin, u_lin = np.array([0.0, 0.0, 0.5, 0.0]), 0.68772
    common = (SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R)
    plain = MultiRateKalman(*common, fixed_gains=fixed_gains)
    shifted = MultiRateKalman(*common, x_lin=x_lin, u_lin=u_lin, fixed_gains=fixed_gains)
    deviation, _ = _filter(plain, volts, y_theta, y_r)
    absolute, _ = _filter(shifted, volts, y_theta, y_r, x_lin, u_lin)
    np.testing.assert_allclose(absolute - x_lin, deviation, atol=1e-12)
    np.testing.assert_allclose(shifted.x_hat, x_lin + deviation[-1], atol=1e-12)


def test_first_update_after_reset_only_corrects():
    kf = MultiRateKalman(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R, P0=np.eye(4))
    x0 = np.array([0.01, -0.2, 0.03, 0.004])
    kf.reset(x0, np.eye(4))
    np.testing.assert_array_equal(kf.update(3.0, None, None), x0)
    np.testing.assert_array_equal(kf.P, np.eye(4))
    model = kf.model
    expected = model.Phi[:4, :4] @ x0 + model.Gamma[:4] * 1.5
    np.testing.assert_allclose(kf.update(1.5, None, None), expected, rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 0.0}, r"dt must be > 0, got 0"),
        ({"Sw": -1.0}, r"Sw must be > 0, got -1"),
        ({"var_theta": 0.0}, r"var_theta must be > 0, got 0"),
        ({"var_r": float("nan")}, r"var_r must be a finite number"),
        ({"r_period_steps": 0}, r"r_period_steps must be an integer >= 1, got 0"),
        ({"r_delay_steps": -1}, r"r_delay_steps must be an integer >= 0, got -1"),
        ({"r_delay_steps": 1.5}, r"r_delay_steps must be an integer >= 0, got 1.5"),
        ({"x_lin": [0, 0, 0.5]}, r"x_lin must have shape \(4,\), got \(3,\)"),
        ({"P0": -np.eye(4)}, r"P0 must be positive semi-definite"),
    ],
)
def test_multirate_filter_errors(kwargs, match):
    args = {"dt": DT, "Sw": SEED_SW, "var_theta": VAR_THETA, "var_r": VAR_R} | kwargs
    with pytest.raises(DesignError, match=match):
        MultiRateKalman(SEED_A, SEED_B, **args)


def test_bad_readings_and_unobservable_model_raise():
    kf = MultiRateKalman(SEED_A, SEED_B, DT, SEED_SW, VAR_THETA, VAR_R)
    with pytest.raises(DesignError, match=r"y_theta must be a finite number, got nan"):
        kf.update(0.0, float("nan"), None)
    with pytest.raises(DesignError, match=r"u_prev must be a finite number, got inf"):
        kf.update(float("inf"), 0.0, None)
    with pytest.raises(DesignError, match=r"\(A, C\) with y = \[theta, r\] is not observable"):
        MultiRateKalman(np.zeros((4, 4)), SEED_B, DT, SEED_SW, VAR_THETA, VAR_R)
