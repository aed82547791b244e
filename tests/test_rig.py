"""The rig as built (drawn-only geoms): the physics unchanged, the geometry from the parameters."""

import mujoco
import numpy as np
import pytest

from bbmujoco.analysis.operating_point import linearize
from bbmujoco.machine import model as M
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.machine.state import StateMap
from bbmujoco.simulation import mujoco_plant
from bbmujoco.simulation.mujoco_plant import MujocoPlant

#: The machine before the rig, the machine with it, and the scene with it.
VARIANTS = {
    "bare": {"drawn": False},
    "machine": {},
    "scene": {"scene": True},
}


def _rig_geoms(m):
    return [i for i in range(m.ngeom) if m.geom(i).name and m.geom_group[i] == 2]


def test_the_rig_adds_drawn_geoms_that_neither_collide_nor_weigh(params):
    drawn = M.load_model(params, scene=True, motor="native")
    bare = M.load_model(params, scene=True, motor="native", drawn=False)
    assert drawn.ngeom - bare.ngeom >= 20  # stand, motor, channel, sensor, pins, disc, ...
    names = {drawn.geom(i).name for i in range(drawn.ngeom)}
    for part in (
        "base_plate",
        "pillar",
        "bearing",
        "motor_can",
        "gearbox",
        "motor_bracket",
        "gear_disc",
        "lever_pin_top",
        "channel_front",
        "sensor_tx",
        "reference_marker_front",
    ):
        assert part in names
    for i in _rig_geoms(drawn):
        assert drawn.geom_contype[i] == drawn.geom_conaffinity[i] == 0, drawn.geom(i).name
    np.testing.assert_array_equal(drawn.body_mass, bare.body_mass)
    np.testing.assert_array_equal(drawn.body_inertia, bare.body_inertia)


def _plant(monkeypatch, p, **variant):
    """A MuJoCo plant on one variant of the model (its loader swapped for the test)."""
    monkeypatch.setattr(
        mujoco_plant, "load_model", lambda params, **kw: M.load_model(params, **kw, **variant)
    )
    return MujocoPlant(p)


def test_the_physics_is_the_same_with_and_without_the_rig(monkeypatch, params):
    """Mass matrix at a tilted pose, the trim and A, B: equal on all three models."""
    found = {}
    for name, variant in VARIANTS.items():
        plant = _plant(monkeypatch, params, **variant)
        m, d = plant.model, plant.data
        StateMap(m, params).set(d, [0.3, 0.5, 0.7, -0.2], 0.0)
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        lin = linearize(plant, 0.5)
        found[name] = (full, lin.u0, lin.A, lin.B)
        assert np.all(np.diag(full) > 0) and np.abs(lin.A).max() > 1  # a real model
        ngeom = found.setdefault("ngeom", {})
        ngeom[name] = m.ngeom
    assert found["ngeom"]["bare"] < found["ngeom"]["machine"] < found["ngeom"]["scene"]
    for name in ("machine", "scene"):
        for got, want, what in zip(found[name], found["bare"], ("M", "u0", "A", "B"), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg=f"{name}: {what}")


def test_the_scene_file_holds_the_default_geometry(params):
    """The scene as written compiles to the geoms build_spec places from the defaults."""
    as_written = mujoco.MjModel.from_xml_path(str(M.SCENE_XML))
    built = M.compile_spec(M.build_spec(params, scene=True, motor="native"))
    for field in ("geom_pos", "geom_size", "geom_quat"):
        np.testing.assert_allclose(
            getattr(as_written, field), getattr(built, field), atol=1e-12, err_msg=field
        )


def test_the_rig_follows_the_lengths():
    p = BallBeamParams(beam_length=1.2, beam_inertia=0.15, lever_length=0.25, lever_inertia=0.0012)
    m = M.load_model(p, scene=True, motor="native")
    assert m.geom("channel_front").size[0] == pytest.approx(0.6)
    assert m.geom("channel_front").pos[0] == pytest.approx(0.6)
    assert m.geom("beam_end").pos[0] == pytest.approx(1.2 - 0.002)
    assert m.geom("lever_pin_top").pos[2] == pytest.approx(0.25)
    assert m.geom("gearbox").pos[0] == pytest.approx(1.2 - p.gear_length)
    assert m.geom("gearbox").pos[2] == pytest.approx(-0.25)
    plate = m.geom("base_plate")
    assert plate.pos[0] + plate.size[0] > 1.2 and plate.pos[0] - plate.size[0] < 0
