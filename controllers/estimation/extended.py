"""What a linear filter's prediction misses: the nonlinear model's residual over a period.

The rig's Kalman filter predicts on the linearization at one operating point. Far from it
(a fast move tilts the gear to about 1 rad, where the linkage's ball acceleration is
sin-like and 15 % below the linear model's) the prediction drifts and the slow, delayed
ultrasonic takes seconds to pull it back. :class:`ModelResidual` gives the filter the
difference (see :meth:`~controllers.estimation.base.MultiRateEstimator.set_prediction_correction`):
the gear and ball accelerations of a :class:`~controllers.dynamics_map.DynamicsMap` less the
linear model's, at the estimate, integrated over the period as constant accelerations.
They include the map's terms in the gear rate squared: during a move the gear turns at up
to 10 rad/s, and without them the estimate of the ball's velocity came out of the
0.2 -> 0.8 m step 1.5 mm/s off (docs/tracking.md).
The filter keeps its gains: a constant-gain extended Kalman filter.
"""

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.dynamics_map import DynamicsMap
from controllers.rig_model import RigModel
from controllers.validation import I_R, I_R_DOT, I_THETA, I_THETA_DOT, N_STATES

__all__ = ["ModelResidual"]

#: Spacing of the residual's table in gear angle (rad) and ball position (m): fine enough
#: that bilinear interpolation of the map's splines adds well under 1e-4 m/s^2.
THETA_STEP, R_STEP = 0.01, 0.05
_ACCELERATIONS = (I_THETA_DOT, I_R_DOT)
#: The terms of each acceleration in the residual's table (see ``ModelResidual.accelerations``).
_TERMS = 5


class ModelResidual:
    """``(x_hat, u) -> delta``: the nonlinear model's increment over a period less the linear one's.

    Parameters
    ----------
    dynamics : DynamicsMap
        The nonlinear model.
    rig : RigModel
        The linear model the filter predicts on, about ``(rig.x_lin, rig.u_lin)``, at the
        filter's period ``rig.dt``.

    Notes
    -----
    The map is tabulated once on a fine grid and interpolated bilinearly in Python floats:
    the residual runs every control period. The map holds the model at rest; the rates
    enter through its Jacobian's rate columns and its curvature in the gear rate. Outside
    the map the nearest edge holds.
    """

    def __init__(self, dynamics: DynamicsMap, rig: RigModel) -> None:
        self._x_lin, self._u_lin, self._dt = rig.x_lin, rig.u_lin, rig.dt
        theta = np.arange(dynamics.theta[0], dynamics.theta[-1] + 0.5 * THETA_STEP, THETA_STEP)
        r = np.arange(dynamics.r[0], dynamics.r[-1] + 0.5 * R_STEP, R_STEP)
        th, rr = np.meshgrid(theta, r, indexing="ij")
        f0, Am, Bm = dynamics.evaluate(th.ravel(), rr.ravel())
        Cm = dynamics.curvature(th.ravel(), rr.ravel())
        rows = list(_ACCELERATIONS)
        # per node: for each acceleration, [at rest and 0 V, per V, per rad/s, per m/s,
        # per (rad/s)^2]
        table = np.stack(
            [
                f0[:, rows],
                Bm[:, rows],
                Am[:, rows, I_THETA_DOT],
                Am[:, rows, I_R_DOT],
                Cm[:, rows],
            ],
            axis=-1,
        )
        self._table = table.reshape(theta.size, r.size, 2 * _TERMS)
        self._theta0, self._r0 = float(theta[0]), float(r[0])
        self._n_theta, self._n_r = theta.size, r.size
        # the linear model's accelerations: a . (x - x_lin) + b (u - u_lin)
        self._linear = rig.A[rows], rig.B[rows]

    def accelerations(self, x: ArrayLike, u: float) -> NDArray[np.float64]:
        """The nonlinear model's gear and ball accelerations at ``x`` under ``u`` V.

        Returns
        -------
        ndarray, shape (2,)
            ``[theta_dd, r_dd]``, rad/s^2 and m/s^2.
        """
        theta, theta_dot, r, r_dot = (float(v) for v in x)
        i, wi = _cell(theta, self._theta0, THETA_STEP, self._n_theta)
        j, wj = _cell(r, self._r0, R_STEP, self._n_r)
        t = self._table
        node = (
            (1 - wi) * ((1 - wj) * t[i, j] + wj * t[i, j + 1])
            + wi * ((1 - wj) * t[i + 1, j] + wj * t[i + 1, j + 1])
        ).reshape(2, _TERMS)
        return node @ np.array([1.0, u, theta_dot, r_dot, theta_dot * theta_dot])

    def __call__(self, x: NDArray[np.float64], u: float) -> NDArray[np.float64]:
        """Return the state increment over one period the linear model misses, SI units."""
        a, b = self._linear
        missed = self.accelerations(x, u) - (a @ (x - self._x_lin) + b * (u - self._u_lin))
        dt = self._dt
        delta = np.zeros(N_STATES)
        delta[[I_THETA, I_R]] = 0.5 * dt * dt * missed  # constant accelerations over dt
        delta[[I_THETA_DOT, I_R_DOT]] = dt * missed
        return delta


def _cell(value: float, start: float, step: float, count: int) -> tuple[int, float]:
    """Lower node index and weight of ``value`` on a uniform grid, clamped to it."""
    position = min(max((value - start) / step, 0.0), count - 1.0)
    i = min(math.floor(position), count - 2)
    return i, position - i
