import mujoco
import numpy as np
import pytest

from bbmujoco.machine import kinematics as kin
from bbmujoco.machine.model import build_spec, compile_spec

THETA = np.linspace(-np.pi, np.pi, 73)


def test_exact_closes_the_loop_over_the_whole_turn(params):
    lk = kin.exact(params, THETA)
    assert kin.loop_gap(params, THETA, lk.alpha).max() < 1e-14
    # lever vector from the gear tip to the beam end makes angle beta with the vertical
    tip = kin.gear_tip(params, THETA)
    end = params.beam_length * np.stack([np.cos(lk.alpha), np.sin(lk.alpha)], axis=-1)
    u = end - tip
    np.testing.assert_allclose(np.arctan2(u[:, 0], u[:, 1]), lk.beta, atol=1e-14)
    assert lk.alpha[THETA.size // 2] == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("form", ["exact", "closed-form"])
def test_derivatives_against_finite_differences(params, form):
    h = 1e-6
    lk, lp, lm = (kin.linkage(params, THETA + s, form) for s in (0, h, -h))
    if form == "exact":
        np.testing.assert_allclose((lp.alpha - lm.alpha) / (2 * h), lk.dalpha, atol=1e-8)
        np.testing.assert_allclose((lp.beta - lm.beta) / (2 * h), lk.dbeta, atol=1e-8)
    np.testing.assert_allclose((lp.dalpha - lm.dalpha) / (2 * h), lk.ddalpha, atol=1e-8)
    np.testing.assert_allclose((lp.dbeta - lm.dbeta) / (2 * h), lk.ddbeta, atol=1e-8)
    np.testing.assert_allclose(
        (np.sin(lp.alpha) - np.sin(lm.alpha)) / (2 * h), lk.dsin_alpha, atol=1e-8
    )


def test_closed_form_is_the_report_approximation(params):
    exact, approx = kin.exact(params, THETA), kin.closed_form(params, THETA)
    d, L, A = params.gear_length, params.beam_length, params.lever_length
    np.testing.assert_allclose(approx.alpha, np.arcsin(d / L * np.sin(THETA)))
    np.testing.assert_allclose(approx.beta, np.arcsin(d / A * (1 - np.cos(THETA))))
    # the approximation is good to O(d/A) of alpha: a few mrad at most over the turn
    assert np.abs(exact.alpha - approx.alpha).max() < 1e-2
    near = np.abs(THETA) < 0.3
    assert np.abs(exact.alpha - approx.alpha)[near].max() < 3e-4


@pytest.mark.slow  # over 2 s: the dev loop skips it
def test_exact_kinematics_match_mujocos_solved_linkage(params):
    """Hold the gear at theta, start the beam off the loop, let MuJoCo's solver close it."""
    spec = build_spec(params, motor="native")
    spec.option.gravity = [0, 0, 0]
    spec.delete(spec.body("ball"))
    spec.delete(spec.key("level"))
    spec.joint("beam_hinge").damping = [0.05, 0, 0]
    spec.joint("lever_hinge").damping = [0.001, 0, 0]
    m = compile_spec(spec)
    d = mujoco.MjData(m)
    beam, gear, lever = (m.joint(n) for n in ("beam_hinge", "gear_hinge", "lever_hinge"))
    worst = 0.0
    for theta in np.linspace(-np.pi, np.pi, 25):
        lk = kin.exact(params, theta)
        mujoco.mj_resetData(m, d)
        d.qpos[gear.qposadr] = theta
        d.qpos[beam.qposadr] = lk.alpha + 2e-3
        d.qpos[lever.qposadr] = -(lk.beta + theta)
        for _ in range(3000):
            d.qvel[gear.dofadr] = 0.0  # the gear is held
            mujoco.mj_step(m, d)
            d.qpos[gear.qposadr] = theta
        worst = max(worst, abs(d.qpos[beam.qposadr][0] - lk.alpha))
    assert worst < 1e-6, worst
