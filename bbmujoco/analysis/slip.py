"""How close the ball comes to slipping: the friction it uses, against rolling theory.

A ball rolling without slipping down a still incline of angle alpha needs the friction
force ``f_t = k / (1 + k) M g sin(alpha)`` against the normal force ``M g cos(alpha)``, with
``k = J / (M R^2)``: the ratio ``k / (1 + k) tan(alpha)`` is (2/7) tan(alpha) for a solid
sphere and (2/5) tan(alpha) for a hollow one. :func:`tilted_beam_friction` measures it on
the MJCF machine with the beam held still (its hinge and the linkage removed, the beam
fixed at the tilt); runs on the whole machine record it every control period
(:meth:`~bbmujoco.simulation.mujoco_plant.MujocoPlant.contact_friction`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from bbmujoco.machine.model import build_spec, compile_spec
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.mujoco_plant import contact_friction

#: Static friction coefficient of steel on aluminium, clean and dry: 0.61 (Marks' Standard
#: Handbook for Mechanical Engineers, table of static friction coefficients; also The
#: Engineering ToolBox, "Friction and Friction Coefficients").
MU_STATIC_STEEL_ALUMINIUM = 0.61


def rolling_friction(p: BallBeamParams, alpha: float) -> float:
    """|f_t| / f_n a ball of ``p`` needs to roll without slipping on a still tilt ``alpha``."""
    k = p.ball_inertia / (p.ball_mass * p.ball_radius**2)
    return k / (1.0 + k) * math.tan(abs(alpha))


def tilted_beam_friction(
    p: BallBeamParams, alpha: float, duration: float = 0.3, settle: float = 0.05
) -> float:
    """The mean |f_t| / f_n of a ball released at rest on the beam held still at ``alpha``.

    The ball starts at 80 % of the beam for alpha > 0 (rad; it rolls toward the pivot),
    at 20 % for alpha < 0, and rolls for ``duration`` s; the mean is over the time from
    ``settle`` s after the release, once the contact has settled. MuJoCo's native motor
    holds nothing: the gear and lever hang free.
    """
    spec = build_spec(p, motor="native")
    spec.delete(spec.equality("loop_closure"))
    spec.delete(spec.joint("beam_hinge"))
    spec.delete(spec.key("level"))  # a keyframe of the machine with its hinge
    # the beam's hinge turns about -y: a tilt alpha is a rotation by -alpha about +y
    spec.body("beam").quat = [math.cos(alpha / 2), 0.0, -math.sin(alpha / 2), 0.0]
    m = compile_spec(spec)
    d = mujoco.MjData(m)
    r = 0.8 * p.beam_length * (1.0 if alpha >= 0 else 0.25)
    d.qpos[m.joint("ball_x").qposadr[0]] = r * math.cos(alpha)
    d.qpos[m.joint("ball_z").qposadr[0]] = r * math.sin(alpha)
    ball, beam, force = m.geom("ball").id, m.geom("beam_surface").id, np.zeros(6)
    ratios = []
    for step in range(round(duration / m.opt.timestep)):
        mujoco.mj_step(m, d)
        if step * m.opt.timestep >= settle:
            ratios.append(contact_friction(m, d, ball, beam, force))
    return float(np.mean(ratios))
