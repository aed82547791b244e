import mujoco
import numpy as np
import pytest

from bbmujoco.machine import model as M
from bbmujoco.machine.params import BallBeamParams


def _file_model(path):
    return mujoco.MjModel.from_xml_path(str(path))


def test_mjcf_values_equal_the_default_parameters(params):
    """The XML as written (native motor) compiles to exactly the model built from defaults."""
    as_written = _file_model(M.MACHINE_XML)
    built = M.compile_spec(M.build_spec(params, motor="native"))
    for field in (
        "body_mass",
        "body_inertia",
        "body_ipos",
        "body_pos",
        "dof_armature",
        "geom_size",
        "geom_pos",
        "eq_data",
        "eq_solref",
        "eq_solimp",
        "geom_solref",
        "geom_solimp",
        "actuator_gainprm",
        "actuator_biasprm",
        "key_qpos",
    ):
        np.testing.assert_allclose(
            getattr(as_written, field), getattr(built, field), rtol=1e-12, atol=1e-15, err_msg=field
        )
    assert as_written.opt.timestep == built.opt.timestep == 0.001


def test_mjcf_holds_the_published_values_where_they_appear_directly(params):
    m = _file_model(M.MACHINE_XML)
    assert m.body("beam").mass[0] == params.beam_mass
    assert m.body("ball").mass[0] == params.ball_mass
    assert m.geom("ball").size[0] == params.ball_radius
    # inertia about the hinges, back from centre-of-mass inertia by the parallel-axis theorem
    L, A, d = params.beam_length, params.lever_length, params.gear_length
    beam_j = m.body("beam").inertia[1] + params.beam_mass * (L / 2) ** 2
    gear_j = m.body("gear").inertia[1] + params.gear_mass * (d / 2) ** 2
    lever_j = m.body("lever").inertia[0] + params.lever_mass * (A / 2) ** 2
    assert beam_j == pytest.approx(params.beam_inertia, rel=1e-12)
    assert gear_j == pytest.approx(params.gear_inertia, rel=1e-12)
    assert lever_j == pytest.approx(params.lever_inertia, rel=1e-12)
    assert m.dof_armature[m.joint("gear_hinge").dofadr[0]] == pytest.approx(params.motor_inertia)
    np.testing.assert_allclose(m.body("gear").pos, [L - d, 0, -A])


def test_parameters_reach_the_model():
    p = BallBeamParams(ball_mass=0.2, beam_length=1.1, motor_inertia_model="physical")
    m = M.compile_spec(M.build_spec(p, motor="native"))
    assert m.body("ball").mass[0] == 0.2
    np.testing.assert_allclose(m.body("gear").pos, [1.1 - 0.03, 0, -0.2])
    assert m.dof_armature[m.joint("gear_hinge").dofadr[0]] == pytest.approx(p.motor_inertia)


def test_scene_has_floor_lights_and_two_named_cameras():
    m = _file_model(M.SCENE_XML)
    assert m.ncam >= 2 and {m.camera(i).name for i in range(m.ncam)} >= {"front", "close"}
    assert m.nlight >= 1
    assert m.geom("floor").type[0] == mujoco.mjtGeom.mjGEOM_PLANE
    assert m.nkey == 1 and m.key("level") is not None


@pytest.mark.parametrize("scene", [False, True])
def test_random_controls_raise_no_warnings(params, scene):
    """Menagerie's check: step under random voltages within the rated range; no warning."""
    m = M.load_model(params, scene=scene, motor="native")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        d.ctrl[:] = rng.uniform(-params.rated_voltage, params.rated_voltage)
        mujoco.mj_step(m, d, nstep=10)
    assert all(w.number == 0 for w in d.warning)
    assert np.all(np.isfinite(d.qpos))


def test_the_scene_floor_catches_a_ball_that_leaves_the_beam(params):
    from bbmujoco.machine.state import StateMap

    m = M.load_model(params, scene=True, motor="native")
    d = mujoco.MjData(m)
    StateMap(m, params).set(d, [0, 0, 0.95, 0.5], 0.0)
    mujoco.mj_step(m, d, nstep=3000)
    ball_z = d.qpos[m.joint("ball_z").qposadr[0]]
    assert ball_z == pytest.approx(m.geom("floor").pos[2] + params.ball_radius, abs=1e-3)
