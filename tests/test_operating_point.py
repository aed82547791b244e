"""Trim and linearization on both models against the report's table (docs/model.md)."""

import numpy as np
import pytest
from published import PUBLISHED_A, PUBLISHED_B_COLUMN, PUBLISHED_U0

from bbmujoco.analysis.operating_point import linearize, trim
from bbmujoco.errors import TrimNotConverged, UserError
from bbmujoco.machine.analytic import jacobian
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.plant import centred_jacobian
from controllers.discretize import zoh


@pytest.fixture(scope="module")
def plants(params):
    return {m: make_plant(m, params) for m in ("mujoco", "ode")}


@pytest.fixture(scope="module")
def lins(plants):
    return {m: linearize(p, 0.5) for m, p in plants.items()}


@pytest.mark.parametrize("model", ["mujoco", "ode"])
def test_published_table_at_mid_beam(lins, model):
    lin = lins[model]
    assert lin.u0 == pytest.approx(PUBLISHED_U0, rel=1e-3)
    np.testing.assert_allclose(lin.A, PUBLISHED_A, rtol=0.01, atol=0.01)
    np.testing.assert_allclose(lin.B, PUBLISHED_B_COLUMN, rtol=0.01, atol=0.01)
    unstable = lin.eigenvalues[0]
    assert unstable.real == pytest.approx(0.68, abs=0.01) and unstable.imag == 0
    np.testing.assert_allclose(
        np.sort_complex(lin.eigenvalues),
        np.sort_complex(np.array([-9.0, -0.34 - 0.63j, -0.34 + 0.63j, 0.68])),
        atol=0.03,
    )


def test_rolling_ball_has_no_r_dot_damping(lins):
    """A ball that rolls without slipping adds no d(r_dd)/d(r_dot) (docs/mujoco.md#spin-radius)."""
    assert abs(lins["mujoco"].A[3, 3]) < 1e-4
    assert abs(lins["mujoco"].A[1, 3]) < 1e-4


@pytest.mark.parametrize("kinematics", ["closed-form", "exact"])
def test_analytic_jacobian_against_finite_differences(params, kinematics):
    ode = make_plant("ode", params, kinematics=kinematics)
    for x, u in [([0, 0, 0.5, 0], 0.69), ([0.6, 2.0, 0.3, -0.4], 1.2), ([-2.2, -6, 0.9, 0.7], -2)]:
        A_fd, B_fd = centred_jacobian(ode.derivative, x, u, 1e-6)
        A, B = jacobian(params, x, u, kinematics)
        np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("r", [0.2, 0.35, 0.8])
def test_models_agree_away_from_mid_beam(plants, r):
    mj, ode = (linearize(plants[m], r) for m in ("mujoco", "ode"))
    assert mj.u0 == pytest.approx(ode.u0, rel=1e-3)
    np.testing.assert_allclose(mj.A, ode.A, rtol=0.01, atol=0.01)
    np.testing.assert_allclose(mj.B, ode.B, rtol=0.01, atol=0.01)


def test_trim_rises_with_r(plants):
    for plant in plants.values():
        u = [trim(plant, r).u0 for r in np.linspace(0.05, 0.95, 7)]
        assert np.all(np.diff(u) > 0)


def test_finite_differences_stable_over_two_decades(plants, lins):
    mj = plants["mujoco"]
    lin = lins["mujoco"]
    for eps in (1e-5, 1e-7):
        A, B = mj.jacobian(lin.x0, lin.u0, eps)
        np.testing.assert_allclose(A, lin.A, rtol=1e-4, atol=5e-4)
        np.testing.assert_allclose(B, lin.B, rtol=1e-5, atol=1e-5)


def test_output_matrix_from_sensordata(plants, lins):
    lin = lins["mujoco"]
    C = plants["mujoco"].output_matrix(lin.x0, lin.u0)
    np.testing.assert_allclose(C, [[1, 0, 0, 0], [0, 0, 1, 0]], atol=1e-6)


def test_discrete_form_against_mjd_transition_fd(plants, lins):
    """One 1 ms physics step, reduced to [theta, theta_dot, r, r_dot], against exp(A dt)."""
    lin = lins["mujoco"]
    dt = plants["mujoco"].timestep
    Ad_mj, Bd_mj = plants["mujoco"].transition_fd(lin.x0, lin.u0)
    Ad, Bd = zoh(lin.A, lin.B, dt)
    # as continuous-time rates: (Ad - I)/dt ~ A + O(dt A^2)
    rate_mj, rate = (Ad_mj - np.eye(4)) / dt, (Ad - np.eye(4)) / dt
    np.testing.assert_allclose(rate_mj[:, 1:], rate[:, 1:], rtol=0.01, atol=0.02)
    np.testing.assert_allclose(rate_mj[:, 0], rate[:, 0], atol=0.5)  # d/dtheta: FD noise at 1e-9
    # rows 1-3; row 0 is dt^2 B for MuJoCo's semi-implicit Euler against dt^2 B / 2 for the ZOH
    np.testing.assert_allclose(Bd_mj[1:] / dt, Bd[1:] / dt, rtol=0.01, atol=0.01)


@pytest.mark.parametrize("r", [0.0, 1.0, -0.3, 1.7, float("nan")])
def test_trim_outside_the_beam_is_refused(plants, r):
    with pytest.raises(UserError, match=r"r must be in \(0, 1.0\) m"):
        trim(plants["ode"], r)


def test_trim_that_cannot_converge(plants):
    with pytest.raises(TrimNotConverged, match="did not converge"):
        trim(plants["ode"], 0.5, tol=0.0, max_iter=2)


def test_mujocos_extra_ball_terms_are_the_spin_coupling(params, lins):
    """MuJoCo's r_dd row carries (J/R)(d/L) theta_dd / (M + J/R^2) more than the report's ODE.

    A rolling ball's spin follows the beam's turn; the report's model drops that inertial
    coupling. It is why MuJoCo's A[3, 1], A[3, 2], B[3] (and so the small cross gains of the
    observer) are not zero.
    """
    p = params
    coupling = (p.ball_inertia / p.ball_radius) * (p.gear_length / p.beam_length)
    coupling /= p.ball_mass + p.ball_inertia / p.ball_radius**2
    mj, ode = lins["mujoco"], lins["ode"]
    extra_a, extra_b = mj.A[3] - ode.A[3], mj.B[3, 0] - ode.B[3, 0]
    np.testing.assert_allclose(extra_a[1:3], coupling * mj.A[1, 1:3], rtol=0.01)
    assert extra_b == pytest.approx(coupling * mj.B[1, 0], rel=0.01)
