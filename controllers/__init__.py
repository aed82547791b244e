"""Control theory for the ball and beam: LQR, Kalman estimation, LQG, noise covariance.

Pure numpy / scipy / python-control; never imports mujoco. State
``x = [theta, theta_dot, r, r_dot]`` (rad, rad/s, m, m/s), input ``u`` = motor voltage (V),
measured outputs ``y = [theta, r]``. Bad design input raises :class:`DesignError`.
"""

from controllers.base import Controller, Observation
from controllers.covariance import SampledCovariance, lyapunov_covariance, sampled_covariance
from controllers.discretize import gramian_integral, sampled_cost, zoh
from controllers.errors import DesignError
from controllers.kalman import (
    C_MEASURED,
    ENCODER_QUANTUM,
    MultiRateKalman,
    MultiRateModel,
    ObserverDesign,
    PeriodicKalmanGains,
    design_lqe,
    multirate_model,
    periodic_kalman_gains,
    quantization_variance,
)
from controllers.lqg import LqgController
from controllers.lqr import LqrDesign, design_dlqr, design_lqr, lqr_weights
from controllers.tracking import StateFeedback

__all__ = [
    "C_MEASURED",
    "ENCODER_QUANTUM",
    "Controller",
    "DesignError",
    "LqgController",
    "LqrDesign",
    "MultiRateKalman",
    "MultiRateModel",
    "Observation",
    "ObserverDesign",
    "PeriodicKalmanGains",
    "SampledCovariance",
    "StateFeedback",
    "design_dlqr",
    "design_lqe",
    "design_lqr",
    "gramian_integral",
    "lqr_weights",
    "lyapunov_covariance",
    "multirate_model",
    "periodic_kalman_gains",
    "quantization_variance",
    "sampled_cost",
    "sampled_covariance",
    "zoh",
]
