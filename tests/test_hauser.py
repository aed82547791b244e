"""hauser: the approximate linearization is exact on the approximate model, and safe off it."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq

from bbmujoco.analysis import catalog
from bbmujoco.machine import analytic
from bbmujoco.machine import kinematics as kin
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.plant import centred_jacobian
from controllers import DesignError, Observation
from controllers.hauser import ApproximateModel, HauserDesign, HauserLinearization

R_STAR = 0.5  # m: where the closed loop rests


@pytest.fixture(scope="module")
def controller(params):
    return catalog.hauser(make_plant("ode", params), catalog.TRACKING)


def approximate(params, x, voltage):
    """The analytic model with the exact four-bar, its centripetal term M r alpha_dot^2 zeroed."""
    f = analytic.derivatives(params, x, voltage, "exact")
    alpha_dot = kin.exact(params, x[0]).dalpha * x[1]
    rolling = params.ball_mass + params.ball_inertia / params.ball_radius**2
    f[3] -= params.ball_mass * x[2] * alpha_dot**2 / rolling
    return f


def closed_loop(params, controller):
    at_rest = (R_STAR, 0.0, 0.0, 0.0, 0.0)
    return lambda x: approximate(params, x, controller.voltage(x, at_rest))


def chain(controller):
    """The designed linear chain e'''' = -k1 e - k2 e' - k3 e'' - k4 e''' as a matrix."""
    k1, k2, k3, k4 = controller.gains
    A = np.diag(np.ones(3), 1)
    A[3] = [-k1, -k2, -k3, -k4]
    return A


def test_the_gains_place_the_designs_poles(controller):
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(chain(controller))),
        np.sort_complex(controller.design.poles()),
        rtol=1e-9,
    )


def test_on_the_approximate_model_the_closed_loop_is_the_designed_chain(params, controller):
    """Linearized at rest, its eigenvalues are the design's poles; from off rest, the ball
    follows the linear chain's response (the linearization is exact, not only to first order)."""
    f = closed_loop(params, controller)
    x_star = np.array([0.0, 0.0, R_STAR, 0.0])  # the exact four-bar is level at theta = 0
    np.testing.assert_allclose(f(x_star), 0.0, atol=1e-10)
    A, _ = centred_jacobian(lambda x, _: f(x), x_star, 0.0, 1e-6)
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(A)),
        np.sort_complex(controller.design.poles()),
        rtol=1e-6,
    )
    # a 5 mm offset: nothing saturates, and r - r* is the chain's first state, exactly
    e0 = 0.005
    controller.reset(x_star)
    t = np.linspace(0.0, 3.0, 61)
    sol = solve_ivp(
        lambda _, x: f(x), (0.0, 3.0), x_star + [0, 0, e0, 0], "DOP853", t, rtol=1e-11, atol=1e-13
    )
    predicted = [(expm(chain(controller) * tk) @ [e0, 0, 0, 0])[0] for tk in t]
    np.testing.assert_allclose(sol.y[2] - R_STAR, predicted, rtol=0, atol=1e-9)
    assert abs(sol.y[2] - R_STAR).max() == pytest.approx(e0)  # and it did move: 5 mm to 0
    assert controller.diagnostics() == {"guarded_share": 0.0, "clipped_share": 0.0}


def _top_dead_centre(params) -> float:
    """The gear angle where d sin(alpha) / d theta = 0 (g(x) = 0), past +theta_max."""
    return brentq(lambda th: float(kin.exact(params, th).dsin_alpha), 1.0, 2.0)


def test_near_the_singular_configurations_it_saturates_safely(params, controller):
    """Over a grid of gear angles through top dead centre and beyond, rates, ball positions
    on and off the beam and references far away: a finite voltage inside the limit."""
    tdc = _top_dead_centre(params)
    thetas = [tdc, -_bottom(params), math.pi / 2, -math.pi / 2, math.pi, 1.0, -1.0, 0.0]
    thetas += list(np.linspace(-math.pi, math.pi, 13))
    voltages = [
        controller.voltage([th, thd, r, rd], (ref, ref_d, 0.0, 0.0, 0.0))
        for th in thetas
        for thd in (-40.0, 0.0, 40.0)
        for r in (-0.1, 0.5, 1.1)
        for rd in (-1.0, 0.0, 1.0)
        for ref, ref_d in ((0.0, 0.0), (1.0, 0.3))
    ]
    assert all(math.isfinite(u) and abs(u) <= params.rated_voltage for u in voltages)
    # at top dead centre the gear is driven back inside theta_max, not left where g = 0
    for th in (tdc, 1.2):
        u = controller.voltage([th, 0.0, R_STAR, 0.0], (0.0, 0.0, 0.0, 0.0, 0.0))
        assert approximate(params, np.array([th, 0.0, R_STAR, 0.0]), u)[1] < 0.0


def _bottom(params) -> float:
    """The gear angle of the other zero of d sin(alpha) / d theta, below -pi/2, as a magnitude."""
    return -brentq(lambda th: float(kin.exact(params, th).dsin_alpha), -2.0, -1.0)


def _model():
    return ApproximateModel(1.0, lambda th: (math.sin(th), math.cos(th), -math.sin(th)),
                            lambda th, thd, r: (0.0, 1.0))


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: HauserDesign(plan_share=0.99, linear_share=0.9), "plan_share"),
        (lambda: HauserDesign(ball_frequency=-1.0), "ball_frequency"),
        (lambda: HauserDesign(slope_floor=0.0), "slope_floor"),
        (lambda: ApproximateModel(-1.0, math.sin, math.cos), "ball_gain"),
        (lambda: ApproximateModel(1.0, "sin", math.cos), "slope"),
        (
            lambda: HauserLinearization(
                _model(), HauserDesign(), dt=0.01, u_max=4.0, theta_max=1.6,
                step_threshold=0.005, brake_distance=0.1,
            ),
            "top dead centre",
        ),
        (
            lambda: HauserLinearization(
                _model(), HauserDesign(), dt=0.01, u_max=math.nan, theta_max=1.0,
                step_threshold=0.005, brake_distance=0.1,
            ),
            "u_max",
        ),
    ],
)
def test_bad_design_input_is_refused_in_one_line(make, message):
    with pytest.raises(DesignError, match=message) as info:
        make()
    assert "\n" not in str(info.value)


def test_bad_observations_are_refused(controller):
    controller.reset([0.0, 0.0, R_STAR, 0.0])
    with pytest.raises(DesignError, match="observation.state"):
        controller.command(Observation(theta=0.0, r=0.5), R_STAR, 0.0)
    with pytest.raises(DesignError, match="state"):
        controller.command(Observation(state=np.array([0.0, math.nan, 0.5, 0.0])), R_STAR, 0.0)
    with pytest.raises(DesignError, match="r_ref"):
        controller.command(Observation(state=np.array([0.0, 0.0, 0.5, 0.0])), math.inf, 0.0)
