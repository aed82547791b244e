"""LQR design: the report's gain, stability, the dt -> 0 limit, and the cost convention.

Convention under test: J = integral (x'Qx + rho u^2) dt and J* = x0' P x0 (no 1/2).
"""

import numpy as np
import pytest
from published import PUBLISHED_A, PUBLISHED_B, PUBLISHED_K
from scipy.integrate import simpson, solve_ivp
from scipy.linalg import expm

from controllers import DesignError, design_dlqr, design_lqr, lqr_weights
from controllers.validation import checked_solve

Q_FINAL, RHO_FINAL = (1.0, 0.0, 4.0, 0.0), 0.1
X0 = np.array([0.1, 0.0, -0.1, 0.0])


def test_continuous_gain_reproduces_published():
    design = design_lqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL)
    assert design.K.shape == (4,)
    assert design.dt is None
    np.testing.assert_allclose(design.K, PUBLISHED_K, rtol=1e-3)


def test_continuous_closed_loop_is_hurwitz():
    design = design_lqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL)
    np.testing.assert_allclose(
        np.sort_complex(design.closed_loop_eigenvalues),
        np.sort_complex(np.linalg.eigvals(PUBLISHED_A - np.outer(PUBLISHED_B, design.K))),
    )
    assert np.all(design.closed_loop_eigenvalues.real < 0)


def test_discrete_closed_loop_is_inside_unit_circle():
    design = design_dlqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL, 0.01)
    assert design.dt == 0.01
    assert np.all(np.abs(design.closed_loop_eigenvalues) < 1)


def test_discrete_gain_tends_to_continuous_gain():
    K = design_lqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL).K
    errors = [
        np.max(np.abs(design_dlqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL, dt).K / K - 1))
        for dt in (1e-2, 1e-3, 1e-4)
    ]
    assert errors[0] > 5 * errors[1] > 25 * errors[2]
    assert errors[2] < 1e-3


def test_continuous_cost_equals_x0_P_x0():
    design = design_lqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL)
    Q, R = lqr_weights(Q_FINAL, RHO_FINAL)
    Acl = PUBLISHED_A - np.outer(PUBLISHED_B, design.K)

    def rhs(_t, s):
        x = s[:4]
        u = -design.K @ x
        return np.concatenate([Acl @ x, [x @ Q @ x + R[0, 0] * u**2]])

    sol = solve_ivp(rhs, (0, 40), np.concatenate([X0, [0]]), rtol=1e-11, atol=1e-14)
    cost = sol.y[4, -1]
    assert cost == pytest.approx(X0 @ design.P @ X0, rel=1e-3)


def _sampled_data_cost(K, dt, t_end=40.0, substeps=20):
    """Continuous cost of u(t) = -K x(t_k) held over dt, by Simpson on a fine exact grid."""
    Q, R = lqr_weights(Q_FINAL, RHO_FINAL)
    F = np.zeros((5, 5))
    F[:4, :4], F[:4, 4] = PUBLISHED_A, PUBLISHED_B
    powers = [np.eye(5)]
    step = expm(F * dt / substeps)
    for _ in range(substeps):
        powers.append(step @ powers[-1])
    powers = np.array(powers)
    x, cost = X0.copy(), 0.0
    for _ in range(round(t_end / dt)):
        z = powers @ np.concatenate([x, [-K @ x]])
        integrand = np.einsum("ij,jk,ik->i", z[:, :4], Q, z[:, :4]) + R[0, 0] * z[:, 4] ** 2
        cost += simpson(integrand, dx=dt / substeps)
        x = z[-1, :4]
    return cost


def test_discrete_P_is_the_continuous_cost_of_the_held_loop():
    dt = 0.01
    design = design_dlqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL, dt)
    assert _sampled_data_cost(design.K, dt) == pytest.approx(X0 @ design.P @ X0, rel=1e-3)


def test_discrete_gain_beats_continuous_gain_on_the_held_loop():
    dt = 0.05
    K_c = design_lqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL).K
    K_d = design_dlqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL, dt).K
    assert _sampled_data_cost(K_d, dt) < _sampled_data_cost(K_c, dt)


def test_lqr_weights():
    Q, R = lqr_weights([1, 0, 4, 0], 0.1)
    np.testing.assert_array_equal(Q, np.diag([1.0, 0.0, 4.0, 0.0]))
    np.testing.assert_array_equal(R, [[0.1]])


@pytest.mark.parametrize(
    ("q", "rho", "match"),
    [
        (Q_FINAL, 0.0, r"rho must be > 0, got 0"),
        (Q_FINAL, -1.0, r"rho must be > 0, got -1"),
        (Q_FINAL, float("nan"), r"rho must be a finite number"),
        ((1.0, 0.0, 4.0), 0.1, r"q must have shape \(4,\), got \(3,\)"),
        ((1.0, -1.0, 4.0, 0.0), 0.1, r"q entries must be >= 0"),
        ((1.0, float("nan"), 4.0, 0.0), 0.1, r"q must have finite entries"),
    ],
)
def test_bad_weights_raise(q, rho, match):
    with pytest.raises(DesignError, match=match):
        design_lqr(PUBLISHED_A, PUBLISHED_B, q, rho)
    with pytest.raises(DesignError, match=match):
        design_dlqr(PUBLISHED_A, PUBLISHED_B, q, rho, 0.01)


def test_uncontrollable_pairs_raise():
    with pytest.raises(DesignError, match=r"\(A, B\) is not controllable.*rank 0 < 4"):
        design_lqr(PUBLISHED_A, np.zeros(4), Q_FINAL, RHO_FINAL)
    decoupled = PUBLISHED_A.copy()
    decoupled[3, 0] = 0.0  # the ball no longer feels the beam
    with pytest.raises(DesignError, match=r"\(A, B\) is not controllable.*rank 2 < 4"):
        design_lqr(decoupled, PUBLISHED_B, Q_FINAL, RHO_FINAL)
    with pytest.raises(DesignError, match=r"\(Ad, Bd\) at dt = 0.01 s is not controllable"):
        design_dlqr(decoupled, PUBLISHED_B, Q_FINAL, RHO_FINAL, 0.01)


def test_bad_matrices_and_period_raise():
    with pytest.raises(DesignError, match=r"A must have shape \(4, 4\), got \(3, 3\)"):
        design_lqr(np.eye(3), PUBLISHED_B, Q_FINAL, RHO_FINAL)
    with pytest.raises(DesignError, match=r"B must have finite entries"):
        design_lqr(PUBLISHED_A, [0, np.nan, 0, 0], Q_FINAL, RHO_FINAL)
    with pytest.raises(DesignError, match=r"dt must be > 0, got 0"):
        design_dlqr(PUBLISHED_A, PUBLISHED_B, Q_FINAL, RHO_FINAL, 0.0)


def test_non_stabilizing_riccati_solution_raises():
    # Undamped, unweighted modes on the imaginary axis: (Q, A) is not detectable.
    A = np.array([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1], [0, 0, -4, 0]], dtype=float)
    B = np.array([0, 1, 0, 1], dtype=float)
    with pytest.raises(
        DesignError, match=r"LQR closed loop A - B K must be Hurwitz, got .* real part 0"
    ):
        design_lqr(A, B, (0, 0, 0, 0), 1.0)


def test_solver_exceptions_become_design_errors():
    def lqr(*_args):
        raise np.linalg.LinAlgError("Failed to find a finite solution.")

    with pytest.raises(DesignError, match=r"^lqr failed: Failed to find a finite solution\.$"):
        checked_solve(lqr, PUBLISHED_A, PUBLISHED_B)
