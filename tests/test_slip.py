"""The slip margin (issue 12): the friction the ball uses, against rolling theory, and its
record in every run."""

import dataclasses
import math

import numpy as np
import pytest

from bbmujoco.analysis.slip import rolling_friction, tilted_beam_friction
from bbmujoco.analysis.uncertainty import HOLLOW, SOLID
from bbmujoco.simulation.loop import constant, simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.run import Run


@pytest.mark.parametrize("alpha", [0.02, 0.3])
@pytest.mark.parametrize("ball", ["solid", "hollow"])
def test_a_ball_rolling_on_a_still_beam_uses_the_friction_of_theory(params, ball, alpha):
    """(2/7) tan(alpha) for a solid ball, (2/5) tan(alpha) for a hollow one, within 2 %.

    The report's J = 9.99e-6 kg m^2 is 0.9 % above a solid sphere's 2/5 M R^2: the check
    takes the sphere's own inertia, solid or hollow."""
    share = 2 / 7 if ball == "solid" else 2 / 5
    k = SOLID if ball == "solid" else HOLLOW
    p = dataclasses.replace(params, ball_inertia=k * params.ball_mass * params.ball_radius**2)
    assert rolling_friction(p, alpha) == pytest.approx(share * math.tan(alpha), rel=1e-6)
    assert tilted_beam_friction(p, alpha) == pytest.approx(share * math.tan(alpha), rel=0.02)


def test_every_mujoco_run_records_the_friction_it_uses(params, tmp_path):
    plant = make_plant("mujoco", params)
    run = simulate(plant, constant(0.8), [0.0, 0.0, 0.5, 0.0], 1.0)
    mu = run.extra["mu"]
    assert mu.shape == run.t.shape and np.all(np.isfinite(mu)) and np.all(mu >= 0)
    assert run.meta["mu_required"] == mu.max()
    assert mu[-1] == plant.contact_friction()  # the last sample is the plant's last reading
    loaded = Run.load(run.save(tmp_path / "run.npz"))
    assert loaded.meta["mu_required"] == run.meta["mu_required"]
    np.testing.assert_array_equal(loaded.extra["mu"], mu)
    with np.load(tmp_path / "run.npz") as z:
        assert float(z["mu_required"]) == run.meta["mu_required"]


def test_an_analytic_run_has_no_friction_to_measure(params):
    run = simulate(make_plant("ode", params), constant(0.0), [0.0, 0.0, 0.5, 0.0], 0.1)
    assert np.all(np.isnan(run.extra["mu"])) and run.meta["mu_required"] is None


def test_a_ball_off_the_beam_uses_no_friction(params):
    run = simulate(make_plant("mujoco", params), constant(3.0), [0.0, 0.0, 0.9, 0.0], 3.0)
    assert not math.isnan(run.t_ball_off)
    # past the end it rolls over the beam's edge, then falls: nothing is recorded
    assert np.all(np.isnan(run.extra["mu"][run.t >= run.t_ball_off]))
    assert run.meta["mu_required"] < 0.05


def test_the_machines_own_ball_needs_its_own_inertias_share(params):
    """J = 9.99e-6 kg m^2: k = J / (M R^2) = 0.4036, so the ratio is k / (1 + k) tan(alpha)."""
    k = params.ball_inertia / (params.ball_mass * params.ball_radius**2)
    assert tilted_beam_friction(params, 0.1) == pytest.approx(k / (1 + k) * math.tan(0.1), rel=0.02)
