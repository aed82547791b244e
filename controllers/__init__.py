"""Control theory for the ball and beam: LQR, Kalman estimation, LQG, noise covariance.

Modules: :mod:`~controllers.base` (the controller protocol), :mod:`~controllers.lqr`,
:mod:`~controllers.tracking` (state feedback), :mod:`~controllers.lqe` (the continuous
observer), :mod:`~controllers.multirate` (the rig's multi-rate model and filter steady
state), :mod:`~controllers.multirate_filter` (the filters' common base),
:mod:`~controllers.kalman_filter` and :mod:`~controllers.fixed_gain_kalman` (the two
filters), :mod:`~controllers.lqg` (output feedback), :mod:`~controllers.mpc` (constrained linear
MPC on OSQP), :mod:`~controllers.covariance`.

Pure numpy / scipy / python-control / osqp; never imports mujoco. State
``x = [theta, theta_dot, r, r_dot]`` (rad, rad/s, m, m/s), input ``u`` = motor voltage (V),
measured outputs ``y = [theta, r]``. Bad design input raises :class:`DesignError`.
"""

from controllers.base import Controller, Observation
from controllers.covariance import SampledCovariance, lyapunov_covariance, sampled_covariance
from controllers.discretize import gramian_integral, sampled_cost, zoh
from controllers.errors import DesignError
from controllers.estimated import OnEstimate
from controllers.fixed_gain_kalman import FixedGainKalman
from controllers.kalman_filter import MultiRateKalman
from controllers.lqe import (
    C_MEASURED,
    ENCODER_QUANTUM,
    ObserverDesign,
    design_lqe,
    quantization_variance,
)
from controllers.lqg import LqgController
from controllers.lqr import LqrDesign, design_dlqr, design_lqr, lqr_weights
from controllers.mpc import LinearMpc
from controllers.multirate import (
    MultiRateModel,
    PeriodicKalmanGains,
    multirate_model,
    periodic_kalman_gains,
)
from controllers.multirate_filter import MultiRateEstimator
from controllers.tracking import StateFeedback

__all__ = [
    "C_MEASURED",
    "ENCODER_QUANTUM",
    "Controller",
    "DesignError",
    "FixedGainKalman",
    "LinearMpc",
    "LqgController",
    "LqrDesign",
    "MultiRateEstimator",
    "MultiRateKalman",
    "MultiRateModel",
    "Observation",
    "OnEstimate",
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
