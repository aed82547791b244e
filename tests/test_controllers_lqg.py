"""State feedback and LQG output feedback in a closed loop on the exact sampled linear plant."""

from dataclasses import replace

import numpy as np
import pytest
from published import PUBLISHED_A, PUBLISHED_B, PUBLISHED_U0

from controllers import (
    ENCODER_QUANTUM,
    Controller,
    DesignError,
    FixedGainKalman,
    LqgController,
    MultiRateKalman,
    Observation,
    RigModel,
    StateFeedback,
    design_lqr,
    multirate_model,
    quantization_variance,
)

X_LIN = np.array([0.0, 0.0, 0.5, 0.0])
SW, DT = 1.6e-3, 0.01
VAR_THETA, VAR_R = quantization_variance(ENCODER_QUANTUM), quantization_variance(0.01)
DELAY, PERIOD = 11, 10
K = design_lqr(PUBLISHED_A, PUBLISHED_B, (1, 0, 4, 0), 0.1).K
FILTERS = [MultiRateKalman, FixedGainKalman]
RIG = RigModel(
    A=PUBLISHED_A,
    B=PUBLISHED_B,
    dt=DT,
    Sw=SW,
    var_theta=VAR_THETA,
    var_r=VAR_R,
    r_period_steps=PERIOD,
    r_delay_steps=DELAY,
    x_lin=X_LIN,
    u_lin=PUBLISHED_U0,
)


def _estimator(cls=MultiRateKalman):
    return cls(RIG)


def _lqg(cls=MultiRateKalman):
    return LqgController(StateFeedback(K, PUBLISHED_U0), _estimator(cls))


def _run(controller, steps, r_ref, rng=None, limit=np.inf, report="applied"):
    """Drive the exact sampled plant about (X_LIN, PUBLISHED_U0) through the Controller protocol.

    Noise (motor, encoder, ultrasonic) only if an rng is given; the voltage is clipped to
    +-limit before it is applied, and the controller is told the "applied" voltage (or,
    wrongly, the "commanded" one). Returns the absolute states, the applied voltages and the
    controller's estimates (NaN for a controller without one).
    """
    model = multirate_model(replace(RIG, r_delay_steps=0))
    eigval, eigvec = np.linalg.eigh(model.Qd)
    noise_root = eigvec * np.sqrt(np.clip(eigval, 0, None))
    noise = (lambda size: rng.normal(size=size)) if rng is not None else np.zeros
    x = X_LIN.copy()
    controller.reset(x)
    states, applied, estimates = np.zeros((steps, 4)), np.zeros(steps), np.full((steps, 4), np.nan)
    told = PUBLISHED_U0
    for k in range(steps):
        states[k] = x
        y_r = None
        if k % PERIOD == 0:
            y_r = states[max(k - DELAY, 0), 2] + np.sqrt(VAR_R) * noise(1)[0]
        observation = Observation(x.copy(), x[0] + np.sqrt(VAR_THETA) * noise(1)[0], y_r)
        commanded = controller.command(observation, r_ref, told)
        estimate = controller.estimate()
        estimates[k] = np.nan if estimate is None else estimate
        applied[k] = np.clip(commanded, -limit, limit)
        told = applied[k] if report == "applied" else commanded
        x = (
            X_LIN
            + model.Phi @ (x - X_LIN)
            + model.Gamma * (applied[k] - PUBLISHED_U0)
            + noise_root @ noise(4)
        )
    return states, applied, estimates


def test_state_feedback_law():
    law = StateFeedback(K, PUBLISHED_U0)
    x = np.array([0.01, -0.1, 0.55, 0.02])
    assert law.voltage(x, 0.6) == pytest.approx(PUBLISHED_U0 - K @ (x - [0, 0, 0.6, 0]), rel=1e-14)
    assert law.voltage([0, 0, 0.6, 0], 0.6) == PUBLISHED_U0
    assert law.command(Observation(state=x), 0.6, 0.0) == law.voltage(x, 0.6)
    with pytest.raises(DesignError, match=r"StateFeedback needs observation.state, got None"):
        law.command(Observation(theta=0.0), 0.6, 0.0)
    with pytest.raises(DesignError, match=r"x must have shape \(4,\), got \(2,\)"):
        law.voltage([0.0, 0.0], 0.6)
    with pytest.raises(TypeError):
        Controller()


@pytest.mark.parametrize("cls", FILTERS)
def test_noiseless_lqg_reproduces_state_feedback_exactly(cls):
    lqg_states, lqg_volts, estimates = _run(_lqg(cls), 500, 0.8)
    sf_states, sf_volts, sf_estimates = _run(StateFeedback(K, PUBLISHED_U0), 500, 0.8)
    assert np.all(np.isnan(sf_estimates))  # state feedback keeps no estimate
    np.testing.assert_allclose(estimates, lqg_states, atol=1e-9)
    np.testing.assert_allclose(lqg_volts, sf_volts, atol=1e-8)
    np.testing.assert_allclose(lqg_states, sf_states, atol=1e-9)
    assert abs(lqg_states[-1, 2] - 0.8) < 0.05


@pytest.mark.slow  # over 2 s: the dev loop skips it
def test_noisy_lqg_tracks_to_the_linear_steady_state():
    r_ref = 0.8
    Acl = PUBLISHED_A - np.outer(PUBLISHED_B, K)
    offset = np.linalg.solve(Acl, -np.outer(PUBLISHED_B, K) @ ([0, 0, r_ref, 0] - X_LIN))
    # The trim rises with r, so u0 - K (x - x_ref) settles slightly past the reference.
    assert offset[2] + X_LIN[2] > r_ref
    lqg_states, lqg_volts, estimates = _run(_lqg(), 8000, r_ref, np.random.default_rng(5))
    sf_states, _, _ = _run(StateFeedback(K, PUBLISHED_U0), 8000, r_ref, np.random.default_rng(5))
    settled = slice(1500, None)
    assert np.mean(lqg_states[settled, 2]) == pytest.approx(X_LIN[2] + offset[2], abs=2e-3)
    assert np.std(lqg_states[settled, 2]) < 1.5 * np.std(sf_states[settled, 2])
    assert np.max(np.abs(lqg_volts[settled] - PUBLISHED_U0)) < 4.0
    assert np.sqrt(np.mean((estimates - lqg_states)[settled, 2] ** 2)) < 1e-3


def test_estimator_needs_the_voltage_actually_applied():
    """A step that saturates at 1.5 V: predicting with the commanded voltage spoils x_hat."""
    rms = {}
    for report in ("applied", "commanded"):
        rng = np.random.default_rng(6)
        states, applied, estimates = _run(_lqg(), 300, 0.1, rng, limit=1.5, report=report)
        saturated = np.abs(applied) == 1.5
        assert np.sum(saturated) >= 10
        rms[report] = np.sqrt(np.mean((estimates - states)[saturated, 1] ** 2))
    assert rms["applied"] < 0.5 * rms["commanded"]


@pytest.mark.parametrize("cls", FILTERS)
def test_lqg_voltage_is_the_law_applied_to_the_estimate(cls):
    """The filter's readout K . x_hat (one more row of its product) is the law's product."""
    law = StateFeedback(K, PUBLISHED_U0)
    _, volts, estimates = _run(_lqg(cls), 300, 0.8, np.random.default_rng(7))
    expected = [law.voltage(estimate, 0.8) for estimate in estimates]
    np.testing.assert_allclose(volts, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("cls", FILTERS)
def test_readout_and_law_inputs_are_checked(cls):
    estimator = _estimator(cls)
    assert estimator.readout == 0.0
    estimator.set_readout(K)
    assert estimator.readout == pytest.approx(K @ X_LIN, rel=1e-14)
    with pytest.raises(DesignError, match=r"gain must have shape \(4,\), got \(2,\)"):
        estimator.set_readout([1.0, 2.0])
    law = StateFeedback(K, PUBLISHED_U0)
    with pytest.raises(DesignError, match="r_ref must be a finite number, got nan"):
        law.from_product(0.0, float("nan"))
    with pytest.raises(DesignError, match="r_ref must be a finite number, got 'a'"):
        law.voltage(X_LIN, "a")
    with pytest.raises(DesignError, match="x must have finite entries"):
        law.voltage(np.array([0.0, np.inf, 0.5, 0.0]), 0.6)


def test_state_feedback_has_no_estimate():
    law = StateFeedback(K, PUBLISHED_U0)
    assert law.estimate() is None
    law.command(Observation(state=X_LIN), 0.6, 0.0)
    assert law.estimate() is None


@pytest.mark.parametrize("cls", FILTERS)
def test_lqg_estimate_is_the_filters_x_hat(cls):
    estimator = _estimator(cls)
    lqg = LqgController(StateFeedback(K, PUBLISHED_U0), estimator)
    assert lqg.estimator is estimator
    x0 = np.array([0.01, 0.0, 0.45, 0.0])
    lqg.reset(x0)
    np.testing.assert_array_equal(lqg.estimate(), x0)
    for k in range(25):
        lqg.command(Observation(theta=0.01, r=0.46 if k % PERIOD == 0 else None), 0.5, 0.7)
        np.testing.assert_array_equal(lqg.estimate(), estimator.x_hat)
    assert not np.array_equal(lqg.estimate(), x0)
    lqg.estimate()[:] = 0.0  # a copy: the filter's estimate is untouched
    np.testing.assert_array_equal(lqg.estimate(), estimator.x_hat)
    assert np.any(estimator.x_hat != 0.0)


@pytest.mark.parametrize("cls", FILTERS)
def test_lqg_reset_restarts_the_estimator(cls):
    lqg = _lqg(cls)
    lqg.reset(X_LIN)
    start = lqg.estimator.P  # the periodic steady state's, at phase 0
    for _ in range(5):
        lqg.command(Observation(theta=0.02, r=None), 0.5, 0.7)
    assert not np.array_equal(lqg.estimate(), X_LIN)
    assert not np.array_equal(lqg.estimator.P, start)
    lqg.reset(X_LIN)
    np.testing.assert_array_equal(lqg.estimate(), X_LIN)
    np.testing.assert_array_equal(lqg.estimator.P, start)
    assert lqg.command(Observation(theta=0.0, r=0.5), 0.5, 0.7) == pytest.approx(PUBLISHED_U0)


def test_lqg_full_filter_restarts_with_a_given_covariance():
    lqg = _lqg(MultiRateKalman)
    lqg.estimator.reset(X_LIN, 2.0 * np.eye(4))
    np.testing.assert_array_equal(lqg.estimator.P, 2.0 * np.eye(4))
    with pytest.raises(TypeError):
        _lqg(MultiRateKalman).reset(X_LIN, np.eye(4))  # the Controller protocol: reset(x0)
