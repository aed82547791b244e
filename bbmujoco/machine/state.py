"""Mapping between the minimal state ``x = [theta, theta_dot, r, r_dot]`` and MuJoCo's qpos/qvel.

Setting a state closes the four-bar exactly (exact kinematics, consistent rates) and puts the
ball in rolling contact at its contact equilibrium: the small penetration at which MuJoCo's
contact sees no normal acceleration of the ball relative to the beam, spinning so that its
contact point (which MuJoCo places midway through the penetration) does not slip. Reading a state
back projects the ball centre on the beam: r along it, and its rate including the beam's turn.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from bbmujoco.errors import SimulationDiverged
from bbmujoco.machine import kinematics as kin
from bbmujoco.machine.analytic import on_beam
from bbmujoco.machine.model import Indices
from bbmujoco.machine.params import BallBeamParams


class StateMap:
    """Set and read the minimal state of one MuJoCo model.

    Parameters
    ----------
    m : mujoco.MjModel
        A model built by :func:`bbmujoco.machine.model.load_model` from ``p``.
    p : BallBeamParams
        The parameters the model was built from.
    """

    def __init__(self, m: mujoco.MjModel, p: BallBeamParams) -> None:
        self.m = m
        self.p = p
        self.idx = Indices.of(m)
        i = self.idx  # the addresses get() and minimal() read, in _project's order
        self._read = (
            i.beam,
            i.beam_dof,
            i.ball_x,
            i.ball_z,
            i.ball_x_dof,
            i.ball_z_dof,
            i.gear,
            i.gear_dof,
        )

    # --- writing ---------------------------------------------------------------------
    def set_linkage(self, d: mujoco.MjData, theta: float, theta_dot: float) -> kin.Linkage:
        """Close the four-bar exactly at gear angle ``theta`` (rad), rate ``theta_dot``."""
        lk = kin.exact(self.p, theta)
        i = self.idx
        d.qpos[i.beam] = lk.alpha
        d.qpos[i.gear] = theta
        d.qpos[i.lever] = -(lk.beta + theta)
        d.qvel[i.beam_dof] = lk.dalpha * theta_dot
        d.qvel[i.gear_dof] = theta_dot
        d.qvel[i.lever_dof] = -(lk.dbeta + 1.0) * theta_dot
        return lk

    def _set_ball(
        self, d: mujoco.MjData, alpha: float, alpha_dot: float, r: float, r_dot: float, h: float
    ) -> None:
        """Ball centre at ``r`` along the beam and ``h`` normal to its centre path (m).

        Scalar arithmetic: the contact-equilibrium search calls this about ten times.
        """
        i = self.idx
        ca, sa = math.cos(alpha), math.sin(alpha)  # e_t = (ca, sa), e_n = (-sa, ca)
        along = r_dot - h * alpha_dot  # c_dot = along e_t + r alpha_dot e_n
        contact_radius = self.p.ball_radius + h / 2.0  # midway through the penetration -h
        d.qpos[i.ball_x] = r * ca - h * sa
        d.qpos[i.ball_z] = r * sa + h * ca
        d.qvel[i.ball_x_dof] = along * ca - r * alpha_dot * sa
        d.qvel[i.ball_z_dof] = along * sa + r * alpha_dot * ca
        d.qvel[i.ball_spin_dof] = alpha_dot - r_dot / contact_radius

    def _normal_acceleration(self, d: mujoco.MjData) -> float:
        """Ball's normal acceleration relative to the beam surface, as MuJoCo's contact sees it.

        That is ``J qacc`` of the contact's normal row: the ball centre's acceleration along
        the beam normal less that of the beam's material point under it, without the
        velocity-product (Coriolis, centripetal) terms that MuJoCo's constraints leave out.
        At rest it is the geometric normal acceleration; this is the residual whose root is
        the contact equilibrium in MuJoCo's own constraint model (m/s^2).
        """
        i = self.idx
        q, a = d.qpos.tolist(), d.qacc.tolist()
        ca, sa = math.cos(q[i.beam]), math.sin(q[i.beam])
        normal = -a[i.ball_x_dof] * sa + a[i.ball_z_dof] * ca  # c_dd . e_n
        return normal - a[i.beam_dof] * (q[i.ball_x] * ca + q[i.ball_z] * sa)  # - alpha_dd c.e_t

    def set(self, d: mujoco.MjData, x: ArrayLike, voltage: float = 0.0) -> float:
        """Write the minimal state ``x`` into ``d`` (qpos, qvel, ctrl) and run ``mj_forward``.

        Returns the ball's normal offset h (m, negative: penetration) at contact equilibrium,
        0 when the ball is off the beam.
        """
        theta, theta_dot, r, r_dot = (float(v) for v in np.asarray(x, dtype=float))
        mujoco.mj_resetData(self.m, d)
        d.ctrl[0] = voltage
        lk = self.set_linkage(d, theta, theta_dot)
        alpha, alpha_dot = float(lk.alpha), float(lk.dalpha * theta_dot)

        def residual(h: float) -> float:
            self._set_ball(d, alpha, alpha_dot, r, r_dot, h)
            mujoco.mj_forward(self.m, d)
            return self._normal_acceleration(d)

        h = 0.0
        if on_beam(self.p, r) and residual(0.0) < 0.0:
            deep = -1e-9  # the equilibrium penetration is a few nm: a tight first bracket
            while residual(deep) < 0.0:
                deep *= 4.0
                if deep < -0.1 * self.p.ball_radius:
                    raise SimulationDiverged(
                        f"no contact equilibrium for the ball at r={r} m under {voltage} V: "
                        "the beam accelerates away from it"
                    )
            h = brentq(residual, deep, 0.0, xtol=1e-15, rtol=1e-14)
        residual(h)
        return h

    # --- reading ---------------------------------------------------------------------
    def get(self, d: mujoco.MjData) -> NDArray[np.float64]:
        """Read the minimal state ``[theta, theta_dot, r, r_dot]`` from ``d``."""
        beam, beam_dof, ball_x, ball_z, ball_x_dof, ball_z_dof, gear, gear_dof = self._read
        q, v = d.qpos.tolist(), d.qvel.tolist()  # Python floats: cheap scalar arithmetic
        return np.array(
            _project(
                q[beam],
                v[beam_dof],
                q[ball_x],
                q[ball_z],
                v[ball_x_dof],
                v[ball_z_dof],
                q[gear],
                v[gear_dof],
                math.cos,
                math.sin,
            )
        )

    def minimal(self, qpos: ArrayLike, qvel: ArrayLike) -> NDArray[np.float64]:
        """Minimal states from qpos (..., nq) and qvel (..., nv): shape (..., 4), vectorized."""
        beam, beam_dof, ball_x, ball_z, ball_x_dof, ball_z_dof, gear, gear_dof = self._read
        q, v = np.asarray(qpos), np.asarray(qvel)
        columns = _project(
            q[..., beam],
            v[..., beam_dof],
            q[..., ball_x],
            q[..., ball_z],
            v[..., ball_x_dof],
            v[..., ball_z_dof],
            q[..., gear],
            v[..., gear_dof],
            np.cos,
            np.sin,
        )
        return np.stack(columns, axis=-1)

    def derivative(self, d: mujoco.MjData) -> NDArray[np.float64]:
        """Minimal state derivative ``[theta_dot, theta_dd, r_dot, r_dd]`` from qvel and qacc.

        With the ball centre c, the beam's unit vectors e_t (along) and e_n (normal), and
        h = c . e_n: r_dd = c_dd . e_t + 2 alpha_dot c_dot . e_n + alpha_dd h - alpha_dot^2 r.
        Needs ``mj_forward`` (qacc) to have run.
        """
        i = self.idx
        alpha, alpha_dot, alpha_dd = d.qpos[i.beam], d.qvel[i.beam_dof], d.qacc[i.beam_dof]
        et = np.array([np.cos(alpha), np.sin(alpha)])
        en = np.array([-np.sin(alpha), np.cos(alpha)])
        c = np.array([d.qpos[i.ball_x], d.qpos[i.ball_z]])
        c_dot = np.array([d.qvel[i.ball_x_dof], d.qvel[i.ball_z_dof]])
        c_dd = np.array([d.qacc[i.ball_x_dof], d.qacc[i.ball_z_dof]])
        r, h = c @ et, c @ en
        r_dot = c_dot @ et + alpha_dot * h
        r_dd = c_dd @ et + 2.0 * alpha_dot * (c_dot @ en) + alpha_dd * h - alpha_dot**2 * r
        return np.array([d.qvel[i.gear_dof], d.qacc[i.gear_dof], r_dot, r_dd])

    def loop_gap(self, d: mujoco.MjData) -> float:
        """Loop-closure error, m: the length of the ``connect`` constraint's violation.

        MuJoCo lists equality constraints first, so the loop closure's three rows of
        ``efc_pos`` are the first; they describe the state of the last ``mj_forward`` (or the
        start of the last ``mj_step``).
        """
        return math.hypot(*d.efc_pos[:3].tolist())


def _project(alpha, alpha_dot, cx, cz, vx, vz, theta, theta_dot, cos, sin):
    """The minimal state from the beam angle, the ball centre and their rates.

    r = c . e_t and r_dot = c_dot . e_t + alpha_dot h with h = c . e_n; works on floats (with
    ``math`` functions) and on arrays (with numpy's).
    """
    ca, sa = cos(alpha), sin(alpha)
    h = -cx * sa + cz * ca
    return (theta, theta_dot, cx * ca + cz * sa, vx * ca + vz * sa + alpha_dot * h)
