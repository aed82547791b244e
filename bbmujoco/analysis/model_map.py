"""A plant's model over the ball's range, for the controllers that schedule or plan on it.

Two tables: trims on a grid of ball positions, and the dynamics over a grid of gear angles
and ball positions. Both come from the plant's own methods (trim,
:meth:`~bbmujoco.simulation.plant.PlantModel.derivative`,
:meth:`~bbmujoco.simulation.plant.PlantModel.jacobian`): on MuJoCo, ``mj_forward`` through the
state mapping. They are computed once per controller design and kept in the controller.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from bbmujoco.analysis.operating_point import linearize
from bbmujoco.simulation.plant import PlantModel

if TYPE_CHECKING:
    from controllers.dynamics_map import DynamicsMap
    from controllers.schedule import TrimTable

# the tables' classes are imported where they are built: their spline imports would cost
# every command a second (the catalog, which the command line imports, imports this)

#: Gear rate of the central difference that gives the dynamics' curvature in it, rad/s.
RATE_STEP = 1.0


def trim_table(plant: PlantModel, r: Sequence[float]) -> TrimTable:
    """Trim and linearize ``plant`` at each ball position ``r`` (m)."""
    from controllers.schedule import TrimTable

    lins = [linearize(plant, float(ri)) for ri in r]
    return TrimTable(
        r=np.array([lin.r for lin in lins]),
        u0=np.array([lin.u0 for lin in lins]),
        A=np.array([lin.A for lin in lins]),
        B=np.array([lin.B[:, 0] for lin in lins]),
    )


def dynamics_map(
    plant: PlantModel, theta: Sequence[float], r: Sequence[float], voltage: float
) -> DynamicsMap:
    """The plant's derivative (at 0 V) and Jacobian (at ``voltage``, V) over a grid, at rest.

    With the derivative's curvature in the gear rate, by a central second difference over
    :data:`RATE_STEP` (the model's accelerations are quadratic in the rates, so the step only
    sets the rounding).

    Parameters
    ----------
    plant : PlantModel
        The model.
    theta : sequence of float
        Gear angles, rad, increasing, inside the linkage's range.
    r : sequence of float
        Ball positions, m, increasing, on the beam.
    voltage : float
        Voltage the Jacobians are taken at (a typical trim), V; the model is affine in the
        voltage, so ``f0 + B u`` gives the derivative at any other.
    """
    from controllers.dynamics_map import DynamicsMap

    theta, r = np.asarray(theta, dtype=float), np.asarray(r, dtype=float)
    f0 = np.empty((theta.size, r.size, 4))
    A = np.empty((theta.size, r.size, 4, 4))
    B = np.empty((theta.size, r.size, 4))
    C = np.empty((theta.size, r.size, 4))
    w = RATE_STEP
    for i, th in enumerate(theta):
        for j, rj in enumerate(r):
            x = np.array([th, 0.0, rj, 0.0])
            f0[i, j] = plant.derivative(x, 0.0)
            A_ij, B_ij = plant.jacobian(x, voltage)
            A[i, j], B[i, j] = A_ij, B_ij[:, 0]
            up = plant.derivative(np.array([th, w, rj, 0.0]), 0.0)
            down = plant.derivative(np.array([th, -w, rj, 0.0]), 0.0)
            C[i, j] = (up + down - 2.0 * f0[i, j]) / (2.0 * w * w)
    return DynamicsMap(theta=theta, r=r, f0=f0, A=A, B=B, C=C)


class ModelTables:
    """A plant's trim table and dynamics map for one grid, each computed on first use.

    Parameters
    ----------
    plant : PlantModel
        The model.
    r : sequence of float
        Ball positions of both tables, m.
    theta : sequence of float
        Gear angles of the dynamics map, rad.
    """

    def __init__(self, plant: PlantModel, r: Sequence[float], theta: Sequence[float]) -> None:
        self._plant, self._r, self._theta = plant, tuple(r), tuple(theta)

    @functools.cached_property
    def trims(self) -> TrimTable:
        """The trims and linearizations at the ball positions."""
        return trim_table(self._plant, self._r)

    @functools.cached_property
    def dynamics(self) -> DynamicsMap:
        """The dynamics over the grid, Jacobians at the mean trim voltage."""
        voltage = float(np.mean(self.trims.u0))
        return dynamics_map(self._plant, self._theta, self._r, voltage)
