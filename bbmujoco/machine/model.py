"""The MJCF machine: load ``mjcf/ballbeam.xml`` (or the scene), apply parameters through MjSpec.

The XML carries the report's nominal values so it opens in MuJoCo's own viewer; :func:`build_spec`
rewrites every parameter-dependent value from a :class:`BallBeamParams`, so that one set of
parameters feeds the MuJoCo model and the analytic one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import mujoco
import numpy as np

from bbmujoco.errors import ParameterError
from bbmujoco.machine import engine_log, rig
from bbmujoco.machine import motor as motor_mod
from bbmujoco.machine.params import BallBeamParams

#: The MJCF files: the repository's top-level ``mjcf/`` folder, installed as ``bbmujoco.mjcf``.
MJCF_DIR = Path(str(files("bbmujoco.mjcf")))
MACHINE_XML = MJCF_DIR / "ballbeam.xml"
SCENE_XML = MJCF_DIR / "scene.xml"

engine_log.install()  # MuJoCo warns into our error path, never into MUJOCO_LOG.TXT

BEAM_HALF_THICKNESS = rig.BEAM_HALF_THICKNESS  # m, half of the channel floor (contact)
MIN_INERTIA = 1e-8  # kg m^2, inertia about a rod's own axis (physically irrelevant)
#: Softness of the ball contact and the loop closure: solref time constant in physics steps.
SOLREF_STEPS = 2.0
SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: Contact dimensionality with rolling friction: normal, 2 sliding, torsional, 2 rolling.
ROLLING_CONDIM = 6


def build_spec(
    p: BallBeamParams,
    *,
    scene: bool = False,
    motor: str = "callback",
    timestep: float = 0.001,
    drawn: bool = True,
) -> mujoco.MjSpec:
    """Return the MjSpec of the machine (or the scene) with ``p`` applied.

    Parameters
    ----------
    p : BallBeamParams
        Parameters to apply.
    scene : bool
        Load ``scene.xml`` (floor, lights, cameras) instead of the bare machine.
    motor : {"callback", "native"}
        Which motor actuator to use (see :mod:`bbmujoco.machine.motor`).
    timestep : float
        Physics step, s. The contact and loop-closure ``solref`` is two steps, at least 2 ms.
    drawn : bool
        Keep the rig's drawn-only geoms (class ``rig``, :mod:`bbmujoco.machine.rig`); without
        them the machine looks as it did before the rig, with the same physics.
    """
    spec = mujoco.MjSpec.from_file(str(SCENE_XML if scene else MACHINE_XML))
    L, A, d, R = p.beam_length, p.lever_length, p.gear_length, p.ball_radius
    spec.option.timestep = timestep
    spec.option.gravity = [0.0 - p.g * math.sin(p.tilt), 0.0, -p.g * math.cos(p.tilt)]

    beam = spec.body("beam")
    beam.mass = p.beam_mass
    beam.ipos = [L / 2, 0, 0]
    i_cm = p.beam_inertia - p.beam_mass * (L / 2) ** 2
    beam.inertia = [MIN_INERTIA, i_cm, i_cm]
    surface = spec.geom("beam_surface")
    surface.size = [L / 2, surface.size[1], BEAM_HALF_THICKNESS]
    surface.pos = [L / 2, 0, -(R + BEAM_HALF_THICKNESS)]

    gear = spec.body("gear")
    gear.pos = [L - d, 0, -A]
    gear.mass = p.gear_mass
    gear.ipos = [d / 2, 0, 0]
    i_cm = p.gear_inertia - p.gear_mass * (d / 2) ** 2
    gear.inertia = [MIN_INERTIA, i_cm, i_cm]

    lever = spec.body("lever")
    lever.pos = [d, 0, 0]
    lever.mass = p.lever_mass
    lever.ipos = [0, 0, A / 2]
    i_cm = p.lever_inertia - p.lever_mass * (A / 2) ** 2
    lever.inertia = [i_cm, i_cm, MIN_INERTIA]
    loop = spec.equality("loop_closure")
    loop.data[:3] = [0, 0, A]

    ball = spec.body("ball")
    ball.mass = p.ball_mass
    ball.inertia = [p.ball_inertia] * 3
    spec.geom("ball").size = [R, 0, 0]

    solref = [max(SOLREF_STEPS * timestep, 0.002), 1.0]
    for geom in (spec.geom("ball"), surface):
        geom.solref = solref
        geom.solimp = list(SOLIMP)
        if p.rolling_friction > 0.0:  # condim 3 (the report's) has no rolling friction
            geom.condim = ROLLING_CONDIM
            geom.friction = [geom.friction[0], 0.0, p.rolling_friction]
    loop.solref = solref
    loop.solimp = list(SOLIMP)
    _drive(spec.joint("gear_hinge"), p, solref)

    key = spec.key("level")
    qpos = np.zeros(len(key.qpos))
    qpos[3] = L / 2
    key.qpos = qpos
    rig.place_machine(spec, p)
    if scene:
        rig.place_scene(spec, p)
    if not drawn:
        rig.strip(spec)
    motor_mod.configure(spec, p, motor)
    return spec


def _drive(hinge: mujoco.MjsJoint, p: BallBeamParams, solref: list[float]) -> None:
    """The gear hinge's drive: motor inertia, load damping, Coulomb friction and stops.

    The friction is as stiff as the contact (``solref``, :data:`SOLIMP`): with MuJoCo's
    default softness a gear held by it creeps at a tenth of its speed just above the dead
    zone; with these, at about 1e-5 of it.
    """
    hinge.armature = p.motor_inertia
    hinge.damping = [p.load_damping, 0.0, 0.0]  # linear only: no higher-order terms
    hinge.frictionloss = p.drive_friction
    if p.drive_friction > 0.0:
        hinge.solref_friction = solref
        hinge.solimp_friction = list(SOLIMP)
    if math.isfinite(p.servo_range):
        hinge.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        hinge.range = [-p.servo_range, p.servo_range]


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile a spec with the motor callback suspended (MuJoCo refuses otherwise).

    Raises
    ------
    ParameterError
        If MuJoCo's compiler refuses the model the parameters make.
    """
    with motor_mod.callbacks_suspended():
        try:
            return spec.compile()
        except ValueError as exc:
            raise ParameterError(
                f"MuJoCo cannot compile the machine with these parameters: {exc}"
            ) from None


@dataclass(frozen=True)
class Indices:
    """Addresses of the named joints in qpos/qvel (the only place that knows them)."""

    beam: int
    gear: int
    lever: int
    ball_x: int
    ball_z: int
    beam_dof: int
    gear_dof: int
    lever_dof: int
    ball_x_dof: int
    ball_z_dof: int
    ball_spin_dof: int

    @classmethod
    def of(cls, m: mujoco.MjModel) -> Indices:
        """Look up the joint addresses in ``m``."""
        names = ("beam_hinge", "gear_hinge", "lever_hinge", "ball_x", "ball_z", "ball_spin")
        qpos = [int(m.joint(n).qposadr[0]) for n in names[:-1]]  # the spin's angle is never read
        dof = [int(m.joint(n).dofadr[0]) for n in names]
        return cls(*qpos, *dof)


def load_model(
    p: BallBeamParams,
    *,
    scene: bool = False,
    motor: str = "callback",
    timestep: float = 0.001,
    drawn: bool = True,
) -> mujoco.MjModel:
    """Build and compile the model; install the motor callback when ``motor="callback"``."""
    spec = build_spec(p, scene=scene, motor=motor, timestep=timestep, drawn=drawn)
    model = compile_spec(spec)
    if motor == "callback":
        motor_mod.install_callbacks()
    return model
