"""Operating point: the trim voltage that holds the beam level with the ball at rest.

On MuJoCo the trim is solved on ``mj_forward``'s gear acceleration through the state mapping
(gear and ball at rest, the ball at its contact equilibrium), never by the analytic formula.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bbmujoco import analytic
from bbmujoco.errors import UserError
from bbmujoco.params import BallBeamParams
from bbmujoco.plants import AnalyticPlant, MujocoPlant, Plant


@dataclass(frozen=True)
class Trim:
    """A trimmed operating point.

    Attributes
    ----------
    r : float
        Ball position, m.
    u0 : float
        Trim voltage, V.
    x0 : ndarray (4,)
        Trimmed state ``[0, 0, r, 0]``.
    residual : float
        Gear acceleration left at the trim, rad/s^2.
    """

    r: float
    u0: float
    x0: NDArray[np.float64]
    residual: float


def gear_acceleration(plant: Plant, x: NDArray[np.float64], voltage: float) -> float:
    """Gear acceleration theta_dd (rad/s^2) of ``plant`` at state ``x`` and voltage V."""
    if isinstance(plant, MujocoPlant):
        plant.map.set(plant.data, x, voltage)
        return float(plant.data.qacc[plant.map.idx.gear_dof])
    if isinstance(plant, AnalyticPlant):
        return float(analytic.derivatives(plant.params, x, voltage, plant.kinematics)[1])
    raise TypeError(f"no accelerations for plant {type(plant).__name__}")


def check_r(p: BallBeamParams, r: float) -> None:
    """A trim or linearization point must have the ball strictly on the beam, 0 < r < L."""
    if not (np.isfinite(r) and 0.0 < r < p.beam_length):
        raise UserError(f"r must be in (0, {p.beam_length}) m, got {r}")


def trim(plant: Plant, r: float, tol: float = 1e-11, max_iter: int = 30) -> Trim:
    """Find the voltage holding the beam level with the ball at rest at ``r`` (secant method).

    Raises
    ------
    UserError
        If ``r`` is off the beam or the iteration does not converge.
    """
    check_r(plant.params, r)
    x0 = np.array([0.0, 0.0, r, 0.0])
    u_prev, u = 0.0, 1.0
    a_prev, a = gear_acceleration(plant, x0, u_prev), gear_acceleration(plant, x0, u)
    for _ in range(max_iter):
        if abs(a) < tol:
            return Trim(r=r, u0=u, x0=x0, residual=a)
        if a == a_prev:
            break
        u_prev, u = u, u - a * (u - u_prev) / (a - a_prev)
        a_prev, a = a, gear_acceleration(plant, x0, u)
    raise UserError(
        f"the trim at r={r} m did not converge (gear acceleration {a:.3g} rad/s^2 at u={u:.6g} V)"
    )
