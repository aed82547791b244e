"""Controllers on the stepping loop: the report's gains, LQR and LQG runs, theory vs simulation."""

import numpy as np
import pytest
from published import PUBLISHED_K, PUBLISHED_KO

from bbmujoco.analysis.design import design
from bbmujoco.simulation.linear_plant import LinearPlant
from bbmujoco.simulation.loop import simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.noise import HoldSchedule
from bbmujoco.simulation.reference import Reference
from bbmujoco.study.experiments import by_id
from controllers import StateFeedback, design_dlqr


@pytest.fixture(scope="module")
def designs(params):
    return {m: design(make_plant(m, params), 0.5) for m in ("mujoco", "ode")}


def test_published_gains_from_the_analytic_model(designs):
    d = designs["ode"]
    np.testing.assert_allclose(d.lqr.K, PUBLISHED_K, rtol=1e-3)
    # L from the sensor model's intensities (1.255e-7, 8.33e-7; the report rounded them)
    np.testing.assert_allclose(d.observer.L, PUBLISHED_KO, rtol=5e-3)


def test_published_gains_from_the_mujoco_linearization(designs):
    d = designs["mujoco"]
    np.testing.assert_allclose(d.lqr.K, PUBLISHED_K, rtol=0.02)
    # the gains of each sensor on its own states; the cross gains (r, r_dot from the encoder,
    # theta, theta_dot from the ultrasonic) differ, even in sign: they follow MuJoCo's ball
    # spin coupling (A[3, 1], A[3, 2], B[3]), which the report's model leaves out
    # (test_mujocos_extra_ball_terms_are_the_spin_coupling)
    for i, j in ((0, 0), (1, 0), (2, 1), (3, 1)):
        assert d.observer.L[i, j] == pytest.approx(PUBLISHED_KO[i, j], rel=0.02)
    ode = designs["ode"].observer.L
    assert np.sign(d.observer.L[3, 0]) != np.sign(ode[3, 0])  # the coupling flips this one
    assert abs(d.observer.L[3, 0] - ode[3, 0]) < 1.0


def _final_lqr(params, model, designs, r0=0.2, r_ref=0.8, duration=10.0):
    d = designs[model]
    return simulate(
        make_plant(model, params),
        d.state_feedback(),
        [0, 0, r0, 0],
        duration,
        reference=Reference.constant(r_ref),
        saturation=params.rated_voltage,
    )


def test_final_lqr_mujoco_against_analytic_under_the_4v_limit(params, designs):
    runs = {m: _final_lqr(params, m, designs) for m in ("mujoco", "ode")}
    assert np.abs(runs["mujoco"].x[:, 2] - runs["ode"].x[:, 2]).max() < 0.01
    for run in runs.values():
        assert np.abs(run.u).max() <= params.rated_voltage
        assert np.abs(run.x[:, 0]).max() < np.pi / 2  # never past top dead centre
        assert np.isnan(run.t_ball_off)


@pytest.mark.parametrize("model", ["mujoco", "ode"])
def test_e10_linear_against_nonlinear(params, model):
    """The report: the largest ball error between linear and nonlinear is about 2 cm near 2.5 s."""
    out = by_id("E10").measure(params, model, False)
    assert 0.01 < out.values["max_r_error_0.2_0.8"] < 0.03
    assert 1.5 < out.values["t_max_r_error_0.2_0.8"] < 3.5
    assert out.values["max_r_error_0.5_0.6"] < 2e-3  # small steps stay linear


def test_lqg_on_mujoco_with_noise_and_real_sensors(params, designs):
    d = designs["mujoco"]
    plant = make_plant("mujoco", params)
    kw = dict(reference=Reference.constant(0.8), saturation=4.0, noise=0.01, seed=7)
    lqg = simulate(plant, d.lqg(params), [0, 0, 0.5, 0], 10.0, **kw)
    lqr = simulate(plant, d.state_feedback(), [0, 0, 0.5, 0], 10.0, **kw)
    last = lqg.t >= 8.0
    settle_lqg, settle_lqr = lqg.x[last, 2].mean(), lqr.x[last, 2].mean()
    # both settle beyond 0.8 m by the fixed trim's offset (about 13 mm), close to each other
    assert 0.805 < settle_lqg < 0.825 and 0.805 < settle_lqr < 0.825
    assert abs(settle_lqg - settle_lqr) < 0.005
    after = lqg.t >= 2.0
    assert np.abs(lqg.extra["x_hat"][after, 2] - lqg.x[after, 2]).max() < 5e-3
    # the readings are the rig's: quantized encoder, ultrasonic every 0.1 s only
    q = 2 * np.pi / 512
    np.testing.assert_allclose(lqg.extra["y"][:, 0] / q, np.round(lqg.extra["y"][:, 0] / q))
    assert np.isfinite(lqg.extra["y"][:, 1]).sum() == pytest.approx(lqg.t.size / 10, abs=1)
    assert np.abs(lqg.u).max() <= 4.0


def test_same_seed_same_numbers_other_seed_others(params, designs):
    d = designs["ode"]
    plant = make_plant("ode", params)
    kw = dict(reference=Reference.constant(0.6), saturation=4.0, noise=0.01)
    a, b = (simulate(plant, d.lqg(params), [0, 0, 0.5, 0], 2.0, seed=3, **kw) for _ in range(2))
    c = simulate(plant, d.lqg(params), [0, 0, 0.5, 0], 2.0, seed=4, **kw)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.extra["y"], b.extra["y"], equal_nan=True)
    assert not np.array_equal(a.x, c.x)


def _fine_cost(plant, K, x_lin, x0, Q, rho, period, substeps, periods):
    """Integrate x'Qx + rho u^2 by Simpson's rule on a grid `substeps` finer than the hold."""
    plant.reset(x0)
    total = 0.0
    h = period / substeps
    for _ in range(periods):
        dx0 = plant.state() - x_lin
        du = -float(K @ dx0)
        values = []
        for s in range(substeps + 1):
            dx = plant.state() - x_lin
            values.append(dx @ Q @ dx + rho * du * du)
            if s < substeps:
                plant.advance(plant.u_lin + du, 1)
        total += (
            h / 3 * (values[0] + values[-1] + 4 * sum(values[1:-1:2]) + 2 * sum(values[2:-1:2]))
        )
    return total


def test_simulated_lqr_cost_equals_the_riccati_prediction(params, designs):
    """The sampled loop with the discrete LQR: J = x0' P x0 (python-control's convention)."""
    lin = designs["ode"].lin
    q, rho, period = (1.0, 0.0, 4.0, 0.0), 0.1, 0.01
    dlqr = design_dlqr(lin.A, lin.B, q, rho, period)
    plant = LinearPlant(params, lin.A, lin.B, lin.x0, lin.u0, timestep=period / 20)
    dx0 = np.array([0.02, 0.0, 0.1, 0.0])
    J = _fine_cost(plant, dlqr.K, lin.x0, lin.x0 + dx0, np.diag(q), rho, period, 20, 2000)
    assert J == pytest.approx(dx0 @ dlqr.P @ dx0, rel=1e-3)


def test_closed_loop_eigenvalues_of_the_simulated_response(params, designs):
    """Fit x[k+1] = M x[k] to simulated linear runs; M's eigenvalues are the design's."""
    lin = designs["ode"].lin
    dlqr = design_dlqr(lin.A, lin.B, (1, 0, 4, 0), 0.1, 0.01)
    plant = LinearPlant(params, lin.A, lin.B, lin.x0, lin.u0)
    law = StateFeedback(dlqr.K, lin.u0)
    X0, X1 = [], []
    for dx0 in np.eye(4) * [0.01, 0.1, 0.05, 0.05]:
        run = simulate(plant, law, lin.x0 + dx0, 0.5, reference=Reference.constant(0.5))
        dx = run.x - lin.x0
        X0.append(dx[:-1])
        X1.append(dx[1:])
    X0, X1 = np.vstack(X0), np.vstack(X1)
    M = np.linalg.lstsq(X0, X1, rcond=None)[0].T
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(M)),
        np.sort_complex(dlqr.closed_loop_eigenvalues),
        rtol=1e-6,
        atol=1e-9,
    )


def test_e7_small_rho_drives_the_gear_past_top_dead_centre(params):
    """The report rejected the r-only cost: on the nonlinear model it goes over centre."""
    out = by_id("E7").measure(params, "ode", True)
    assert out.values["max_theta_rho0.001"] > np.pi / 2
    assert out.values["max_theta_rho1"] < np.pi / 2
    # large rho converges slowly: farther from the 0.4 m reference at the end
    assert abs(out.values["r_final_rho1"] - 0.4) > abs(out.values["r_final_rho0.001"] - 0.4)


def test_e9_rho_is_limited_to_0_1_by_the_4v_motor(params):
    out = by_id("E9").measure(params, "ode", True)
    assert out.values["max_V_rho0.1"] <= params.rated_voltage < out.values["max_V_rho0.01"]


@pytest.mark.parametrize("n_sub, n_hold", [(10, 6), (10, 10), (10, 4), (7, 3), (10, 20)])
def test_hold_schedule_splits_each_period_at_the_noise_boundaries(n_sub, n_hold):
    """Expanded step by step, period k's chunks hold sample j // n_hold at step j, each chunk
    one sample: the fewest mj_step calls that follow the held noise exactly."""
    schedule = HoldSchedule(n_sub, n_hold)
    used = -1
    for k in range(4 * schedule.cycle + 1):
        first, chunks = schedule.period(k)
        per_step = [first + offset for offset, steps in chunks for _ in range(steps)]
        assert per_step == [j // n_hold for j in range(k * n_sub, (k + 1) * n_sub)]
        samples = [offset for offset, _ in chunks]
        assert len(set(samples)) == len(samples)
        assert schedule.held(k + 1)[k] == per_step[0]
        used = per_step[-1]
        assert schedule.samples_for(k + 1) == used + 1  # exactly the samples held so far
