import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bbmujoco.machine.model import load_model
from bbmujoco.machine.state import StateMap


@pytest.fixture(scope="module")
def mapped(params):
    m = load_model(params)
    return m, mujoco.MjData(m), StateMap(m, params)


@settings(max_examples=60, deadline=None)
@given(
    theta=st.floats(-np.pi, np.pi),
    theta_dot=st.floats(-20, 20),
    r=st.floats(0.02, 0.98),
    r_dot=st.floats(-2, 2),
)
def test_round_trip(mapped, theta, theta_dot, r, r_dot):
    m, d, sm = mapped
    x = np.array([theta, theta_dot, r, r_dot])
    sm.set(d, x, voltage=0.5)
    np.testing.assert_allclose(sm.get(d), x, rtol=1e-12, atol=1e-12)
    assert sm.loop_gap(d) < 1e-12


def _contact_slip(m, d, sm):
    """Tangential velocity of the ball relative to the beam at MuJoCo's contact point, m/s."""
    assert d.ncon == 1
    con = d.contact[0]
    jb, jball = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jb, None, con.pos, m.body("beam").id)
    mujoco.mj_jac(m, d, jball, None, con.pos, m.body("ball").id)
    rel = (jball - jb) @ d.qvel
    normal = con.frame[:3]
    return np.linalg.norm(rel - (rel @ normal) * normal), rel @ normal


@pytest.mark.parametrize(
    "x", [[0, 0, 0.5, 0], [0.4, 3.0, 0.3, 0.4], [-1.2, -8.0, 0.8, -0.7], [2.5, 15, 0.6, 1.5]]
)
def test_ball_rolls_at_contact_equilibrium(mapped, params, x):
    m, d, sm = mapped
    h = sm.set(d, x, voltage=1.0)
    assert -1e-6 < h < 0  # a penetration of a few nm to um, no more
    slip, normal_speed = _contact_slip(m, d, sm)
    assert slip < 1e-12 and abs(normal_speed) < 1e-12
    # MuJoCo's contact sees no normal acceleration at the equilibrium
    assert abs(sm._normal_acceleration(d)) < 1e-7


def test_ball_off_the_beam_has_no_contact(mapped):
    m, d, sm = mapped
    assert sm.set(d, [0, 0, 1.2, 0.3]) == 0.0
    assert d.ncon == 0
    np.testing.assert_allclose(sm.get(d), [0, 0, 1.2, 0.3], atol=1e-12)


def test_loop_gap_is_the_geometric_gap_of_lever_end_and_beam_end(mapped, params):
    m, d, sm = mapped
    sm.set(d, [0.3, 5.0, 0.5, 0.2], voltage=4.0)
    mujoco.mj_step(m, d, nstep=50)  # the soft closure opens a little under load
    mujoco.mj_forward(m, d)
    lever, beam = m.body("lever").id, m.body("beam").id
    lever_end = d.xpos[lever] + d.xmat[lever].reshape(3, 3) @ [0, 0, params.lever_length]
    beam_end = d.xpos[beam] + d.xmat[beam].reshape(3, 3) @ [params.beam_length, 0, 0]
    geometric = np.linalg.norm(lever_end - beam_end)
    assert geometric > 1e-9  # a real gap to compare
    assert sm.loop_gap(d) == pytest.approx(geometric, rel=1e-9)
