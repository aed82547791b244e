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

    def command(self, observation: Observation, r_ref: float, u_applied_prev: float) -> float:
        """Update the estimate with the observation's readings and return the voltage, V.

        Its true state is unused; ``u_applied_prev`` is the voltage applied over the period
        just ended (after saturation), which the estimator predicts with.
        """
        estimator = self._estimator
        estimator.step(u_applied_prev, observation.theta, observation.r)
        return self._feedback.from_product(estimator.readout, r_ref)
