import mujoco
import numpy as np
import pytest

from bbmujoco.machine import motor
from bbmujoco.machine.model import Indices, build_spec, compile_spec, load_model
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.study import motor_test_rig


def _torque(m, d, voltage, speed):
    i = Indices.of(m)
    d.ctrl[0] = voltage
    d.qvel[:] = 0
    d.qvel[i.gear_dof] = speed
    mujoco.mj_forward(m, d)
    return float(d.actuator_force[0])


@pytest.mark.parametrize("voltage, speed", [(4.0, 0.0), (0.0, 20.0), (-3.3, 7.5), (0.68, -2.0)])
def test_callback_native_and_closed_form_agree_to_round_off(params, voltage, speed):
    expected = motor.torque(params, voltage, speed)
    for kind in motor.MOTORS:
        m = load_model(params, motor=kind)
        got = _torque(m, mujoco.MjData(m), voltage, speed)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-15), kind


def test_several_models_share_the_process_global_callbacks():
    """Each model carries its own constants; a later compile does not break earlier models."""
    weak = BallBeamParams(gearbox_efficiency=0.3)
    m1 = load_model(BallBeamParams())
    m2 = load_model(weak)  # compiled while the callbacks were installed
    d1, d2 = mujoco.MjData(m1), mujoco.MjData(m2)
    t1, t2 = _torque(m1, d1, 2.0, 5.0), _torque(m2, d2, 2.0, 5.0)
    assert t1 == pytest.approx(motor.torque(BallBeamParams(), 2.0, 5.0), rel=1e-12)
    assert t2 == pytest.approx(motor.torque(weak, 2.0, 5.0), rel=1e-12)
    assert t2 == pytest.approx(t1 / 2, rel=1e-12)


def test_foreign_user_actuators_go_to_the_previous_callback():
    """A foreign bias goes to the bias callback installed before ours; the gain callback is
    never ours (our motor's gain is fixed), so a foreign gain keeps its own."""
    xml = """<mujoco><worldbody><body><joint name="j" type="hinge"/>
    <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody>
    <actuator><general joint="j" gaintype="user" biastype="user"/></actuator></mujoco>"""
    motor.uninstall_callbacks()
    foreign = mujoco.MjModel.from_xml_string(xml)
    mujoco.set_mjcb_act_gain(lambda m, d, i: 7.0)
    mujoco.set_mjcb_act_bias(lambda m, d, i: 1.0)
    try:
        motor.install_callbacks()
        d = mujoco.MjData(foreign)
        d.ctrl[0] = 2.0
        mujoco.mj_forward(foreign, d)
        assert d.actuator_force[0] == pytest.approx(15.0)
    finally:
        motor.uninstall_callbacks()
        mujoco.set_mjcb_act_gain(None)
        mujoco.set_mjcb_act_bias(None)


@pytest.mark.parametrize("inertia", ["published", "physical"])
def test_e1_motor_alone_against_closed_form(inertia):
    p = BallBeamParams(motor_inertia_model=inertia)
    ref = motor_test_rig.closed_form(p)
    assert ref.no_load_speed_rpm == pytest.approx(11880, rel=2e-3)  # published: 11800
    assert ref.time_constant == pytest.approx(p.motor_inertia / p.kb, rel=1e-3)
    for kind in motor.MOTORS:
        step = motor_test_rig.simulate_mujoco(p, motor=kind)
        assert step.no_load_speed_rpm == pytest.approx(ref.no_load_speed_rpm, rel=1e-5)
        # implicitfast integrates the native motor's damping implicitly, ours explicitly:
        # both within 1 % of the closed form at 200 steps per time constant
        assert step.time_constant == pytest.approx(ref.time_constant, rel=1e-2)
        assert np.abs(step.speed - ref.speed).max() < 2e-3 * ref.speed[-1]


def test_the_fixed_gain_steps_bit_for_bit_as_a_gain_callback_would(params):
    """The callback motor's gain is a fixed gain, not a call: the trajectory is the same."""
    spec = build_spec(params, motor="callback")
    spec.actuator("gear_motor").gaintype = mujoco.mjtGain.mjGAIN_USER
    called = compile_spec(spec)
    fixed = load_model(params, motor="callback")
    voltages = np.random.default_rng(3).uniform(-3.0, 3.0, 300)
    trajectories = []
    for m, gain in ((fixed, None), (called, lambda m, d, i: m.actuator_gainprm[i, 0])):
        mujoco.set_mjcb_act_gain(gain)
        try:
            d = mujoco.MjData(m)
            mujoco.mj_resetDataKeyframe(m, d, 0)
            states = []
            for k in range(3000):
                d.ctrl[0] = voltages[k // 10]
                mujoco.mj_step(m, d)
                states.append(np.concatenate([d.qpos, d.qvel]))
            trajectories.append(np.array(states))
        finally:
            mujoco.set_mjcb_act_gain(None)
    assert np.array_equal(*trajectories)
    assert np.ptp(trajectories[0][:, Indices.of(fixed).gear]) > 0.1  # the drive really moved
