"""A model's derivative and Jacobian tabulated over gear angle and ball position.

The nonlinear model the tracking controllers plan on (:mod:`controllers.tvlqr`) and the
extended prediction corrects with (:mod:`controllers.estimation.extended`), computed by the
caller from its plant and interpolated here.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import RegularGridInterpolator

from controllers.errors import DesignError
from controllers.validation import N_STATES, finite_array

__all__ = ["DynamicsMap"]


@dataclass(frozen=True)
class DynamicsMap:
    """A model's derivative and Jacobian over a grid of gear angles and ball positions.

    All at rest (``theta_dot = r_dot = 0``), with the derivative's curvature in the gear rate:
    the linkage's centripetal terms, which a Jacobian at rest misses. At a node, with the
    gear and ball rates ``w`` and ``v``, the derivative is
    ``f0 + B u + A[:, 1] w + A[:, 3] v + C w^2``. Interpolated with cubic splines in both
    axes.

    Attributes
    ----------
    theta : ndarray, shape (m,)
        Gear angles, rad, increasing (m >= 4).
    r : ndarray, shape (n,)
        Ball positions, m, increasing (n >= 4).
    f0 : ndarray, shape (m, n, 4)
        State derivative ``[theta_dot, theta_dd, r_dot, r_dd]`` at 0 V.
    A : ndarray, shape (m, n, 4, 4)
        State Jacobian, 1/s.
    B : ndarray, shape (m, n, 4)
        Voltage Jacobian.
    C : ndarray, shape (m, n, 4), optional
        Half the derivative's second derivative in ``theta_dot``, per (rad/s)^2 (default
        zeros: a model without such terms).
    """

    theta: NDArray[np.float64]
    r: NDArray[np.float64]
    f0: NDArray[np.float64]
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        theta, r = np.array(self.theta, dtype=float), np.array(self.r, dtype=float)
        for name, axis in (("theta", theta), ("r", r)):
            if axis.ndim != 1 or axis.size < 4 or not np.all(np.diff(axis) > 0.0):
                raise DesignError(f"a dynamics map needs >= 4 increasing {name} values")
        m, n = theta.size, r.size
        f0 = finite_array(self.f0, "f0", (m, n, N_STATES))
        A = finite_array(self.A, "A", (m, n, N_STATES, N_STATES))
        B = finite_array(np.reshape(self.B, (m, n, -1)), "B", (m, n, N_STATES))
        C = np.zeros((m, n, N_STATES)) if self.C is None else self.C
        C = finite_array(C, "C", (m, n, N_STATES))
        values = np.concatenate([f0, A.reshape(m, n, -1), B], axis=2)
        interpolate = RegularGridInterpolator((theta, r), values, method="cubic")
        curvature = RegularGridInterpolator((theta, r), C, method="cubic")
        for name, value in (("theta", theta), ("r", r), ("f0", f0), ("A", A), ("B", B), ("C", C)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_interpolate", interpolate)
        object.__setattr__(self, "_curvature", curvature)

    def evaluate(
        self, theta: ArrayLike, r: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Return ``f0`` (k, 4), ``A`` (k, 4, 4) and ``B`` (k, 4) at ``k`` points.

        Points outside the grid are clamped onto it.
        """
        values = self._interpolate(self._points(theta, r))
        n2 = N_STATES * N_STATES
        f0 = values[:, :N_STATES]
        A = values[:, N_STATES : N_STATES + n2].reshape(-1, N_STATES, N_STATES)
        return f0, A, values[:, N_STATES + n2 :]

    def curvature(self, theta: ArrayLike, r: ArrayLike) -> NDArray[np.float64]:
        """Return ``C`` (k, 4) at ``k`` points, per (rad/s)^2, clamped onto the grid."""
        return self._curvature(self._points(theta, r))

    def _points(self, theta: ArrayLike, r: ArrayLike) -> NDArray[np.float64]:
        """The points ``(theta, r)`` as rows, clamped onto the grid."""
        theta = np.clip(np.asarray(theta, dtype=float), self.theta[0], self.theta[-1])
        r = np.clip(np.asarray(r, dtype=float), self.r[0], self.r[-1])
        return np.column_stack([theta, r])
