"""Output feedback: the multi-rate Kalman filter feeding the state-feedback law."""

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.base import Controller, Observation
from controllers.kalman import MultiRateKalman
from controllers.tracking import StateFeedback


class LqgController(Controller):
    """``u = u0 - K (x_hat - x_ref)`` with ``x_hat`` from a :class:`MultiRateKalman`.

    The estimator's operating point ``(x_lin, u_lin)`` should be the one the gain was
    designed at (normally ``u_lin`` equal to the law's ``u0``).

    Parameters
    ----------
    feedback : StateFeedback
        The law applied to the estimate.
    estimator : MultiRateKalman
        The state estimator; this controller owns it from now on.
    """

    def __init__(self, feedback: StateFeedback, estimator: MultiRateKalman) -> None:
        self._feedback = feedback
        self._estimator = estimator
        estimator.set_readout(feedback.K)  # the law needs only K . x_hat

    @property
    def x_hat(self) -> NDArray[np.float64]:
        """Current absolute state estimate, shape (4,), SI units."""
        return self._estimator.x_hat

    def reset(self, x0: ArrayLike, P0: ArrayLike | None = None) -> None:
        """Restart the estimator from ``x0`` (covariance ``P0``); see ``MultiRateKalman.reset``."""
        self._estimator.reset(x0, P0)

    def voltage(
        self,
        measurement_theta: float | None,
        measurement_r: float | None,
        r_ref: float,
        u_applied_prev: float,
    ) -> float:
        """Update the estimate with this period's readings and return the voltage, V.

        Parameters
        ----------
        measurement_theta : float or None
            Encoder reading now, rad, or ``None``.
        measurement_r : float or None
            Ultrasonic reading delivered now (delayed by the sensor), m, or ``None``.
        r_ref : float
            Ball-position reference, m.
        u_applied_prev : float
            Voltage applied over the period just ended (after saturation), V.
        """
        return self.command(
            Observation(None, measurement_theta, measurement_r), r_ref, u_applied_prev
        )

    def command(self, observation: Observation, r_ref: float, u_applied_prev: float) -> float:
        """Return :meth:`voltage` of the observation's readings (its true state is unused)."""
        estimator = self._estimator
        estimator.step(u_applied_prev, observation.theta, observation.r)
        return self._feedback.from_product(estimator.readout, r_ref)
