"""One contract for every plant and one for every controller: what the loop relies on."""

import math

import numpy as np
import pytest

from bbmujoco.analysis.design import design
from bbmujoco.analysis.operating_point import linearize
from bbmujoco.simulation.linear_plant import LinearPlant
from bbmujoco.simulation.loop import ConstantVoltage, simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.plant import centred_jacobian
from bbmujoco.simulation.reference import Reference
from controllers import C_MEASURED, Controller, MultiRateKalman, Observation

PLANTS = ["mujoco-callback", "mujoco-native", "ode-closed-form", "ode-exact", "linear"]


@pytest.fixture(scope="module")
def plants(params):
    built = {
        "mujoco-callback": make_plant("mujoco", params, motor="callback"),
        "mujoco-native": make_plant("mujoco", params, motor="native"),
        "ode-closed-form": make_plant("ode", params),
        "ode-exact": make_plant("ode", params, kinematics="exact"),
    }
    lin = linearize(built["ode-closed-form"], 0.5)
    built["linear"] = LinearPlant(params, lin.A, lin.B, lin.x0, lin.u0)
    return built


@pytest.mark.parametrize("name", PLANTS)
def test_plant_contract(plants, name):
    plant = plants[name]
    x0 = np.array([0.01, 0.0, 0.4, 0.0])
    plant.reset(x0, 0.7)
    assert plant.time == 0.0
    np.testing.assert_allclose(plant.state(), x0, atol=1e-9)
    # the derivative is the rate the plant steps at: one step from x0 moves it by h f(x0)
    f0 = plant.derivative(x0, 0.7)
    plant.reset(x0, 0.7)
    plant.advance(0.7, 1)
    h = plant.timestep
    # to first order: the rates move by h f' within the step (semi-implicit Euler: a full h)
    slack = 1.5 * h * np.abs(f0).max()
    np.testing.assert_allclose((plant.state() - x0) / h, f0, rtol=0.02, atol=slack)
    plant.reset(x0, 0.7)
    n = 10
    plant.advance(0.7, n)
    assert plant.time == pytest.approx(n * plant.timestep)
    x = plant.state()
    assert x.shape == (4,) and np.all(np.isfinite(x)) and not np.array_equal(x, x0)
    diagnostics = plant.diagnostics()
    assert all(isinstance(k, str) and math.isfinite(v) for k, v in diagnostics.items())
    # derivative, Jacobian and output matrix agree with one another and with the state
    f = plant.derivative(x0, 0.7)
    assert f.shape == (4,)
    assert f[0] == pytest.approx(x0[1]) and f[2] == pytest.approx(x0[3], abs=1e-9)
    A, B = plant.jacobian(x0, 0.7)
    assert A.shape == (4, 4) and B.shape == (4, 1)
    A_fd, B_fd = centred_jacobian(plant.derivative, x0, 0.7, 1e-6)
    np.testing.assert_allclose(A, A_fd, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(B, B_fd, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(plant.output_matrix(x0, 0.7), C_MEASURED, atol=1e-6)


def test_only_mujoco_reports_a_loop_gap(plants):
    for name, plant in plants.items():
        plant.reset([0.0, 0.0, 0.5, 0.0], 0.7)
        plant.advance(4.0, 50)
        plant.state()
        gap = plant.diagnostics().get("max_loop_gap")
        if name.startswith("mujoco"):
            assert 0 < gap < 1e-4  # m: the loop stays closed to a tenth of a millimetre
        else:
            assert gap is None


def _controllers(params):
    d = design(make_plant("ode", params), 0.5)
    return {
        "open": ConstantVoltage(0.7),
        "lqr": d.state_feedback(),
        "lqg-fixed-gain": d.lqg(params),
        "lqg-full": d.lqg(params, MultiRateKalman),
    }


@pytest.mark.parametrize("name", ["open", "lqr", "lqg-fixed-gain", "lqg-full"])
def test_controller_contract(params, name):
    controller = _controllers(params)[name]
    assert isinstance(controller, Controller)
    x0 = np.array([0.0, 0.0, 0.5, 0.0])
    controller.reset(x0)
    u = controller.command(Observation(x0, 0.0, 0.5), 0.5, 0.0)
    assert isinstance(u, float) and math.isfinite(u)
    estimate = controller.estimate()
    has_estimate = name.startswith("lqg")
    assert (estimate is not None) == has_estimate
    if has_estimate:
        assert estimate.shape == (4,)
        estimate[2] = 99.0  # a copy: the controller's own estimate is untouched
        assert controller.estimate()[2] != 99.0
    # the loop logs an estimate exactly when the controller keeps one
    run = simulate(
        make_plant("ode", params), controller, x0, 0.5, reference=Reference.constant(0.5)
    )
    assert ("x_hat" in run.extra) == has_estimate
    if has_estimate:
        assert run.extra["x_hat"].shape == run.x.shape
