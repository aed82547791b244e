"""Control theory for the ball and beam: regulators, estimators, tracking controllers, margins.

Pure numpy / scipy / python-control / osqp (and CasADi for the NMPC); never imports mujoco. State
``x = [theta, theta_dot, r, r_dot]`` (rad, rad/s, m, m/s), input ``u`` = motor voltage (V),
measured outputs ``y = [theta, r]``. Bad design input raises :class:`DesignError`.

What it holds, by module (every name below is exported here too):

* The protocol and the model. :mod:`~controllers.base`: :class:`Controller`, the interface
  a simulation loop drives, and the :class:`Observation` it hands over;
  :mod:`~controllers.errors`: :class:`DesignError`; :mod:`~controllers.rig_model`:
  :class:`RigModel`, the linearization with its sensors, noise and operating point that
  the estimators and the MPC are built on; :mod:`~controllers.discretize`: exact sampling
  (:func:`zoh`, :func:`gramian_integral`, :func:`sampled_cost`).
* Regulators. :mod:`~controllers.lqr`: continuous and sampled LQR (:func:`design_lqr`,
  :func:`design_dlqr`, :func:`design_dlqr_integral`, :func:`lqr_weights`,
  :class:`LqrDesign`); :mod:`~controllers.state_feedback`: :class:`StateFeedback`, the law
  ``u = u0 - K (x - x_ref)``; :mod:`~controllers.lqg`: :class:`LqgController`, that law on
  a Kalman estimate.
* Estimation, the subpackage :mod:`controllers.estimation`: the continuous observer
  (:func:`design_lqe`, :class:`ObserverDesign`) and the sensors' noise
  (:data:`C_MEASURED`, :data:`ENCODER_QUANTUM`, :func:`quantization_variance`); the
  multi-rate model and its steady state (:func:`multirate_model`, :class:`MultiRateModel`,
  :func:`periodic_kalman_gains`, :func:`lifted_steady_prior`, :class:`PeriodicKalmanGains`,
  :func:`correct_covariance`, :func:`predict_covariance`, :func:`reading_rows`,
  :data:`ROW_THETA`, :data:`ROW_R`); the filters' base :class:`MultiRateEstimator`
  (:class:`FusedLayout`, :class:`WorkingVector`, :data:`PredictionCorrection`); the filters
  :class:`MultiRateKalman` and :class:`FixedGainKalman` (:class:`TableKey`); the extended
  prediction :class:`ModelResidual`; :class:`OnEstimate`, any full-state controller on the
  estimate.
* Tracking. :mod:`~controllers.trajectory`: rest-to-rest plans (:class:`RestToRest`,
  :class:`StepPlanner`); :mod:`~controllers.dynamics_map`: :class:`DynamicsMap`, a model's
  derivative and Jacobian over a grid; :mod:`~controllers.schedule`: gain scheduling
  (:class:`TrimTable`, :class:`GainSchedule`, :class:`ScheduledLqr`);
  :mod:`~controllers.tvlqr`: time-varying LQR along a plan (:class:`TimeVaryingLqr`,
  :class:`TrackingPlan`, :func:`nominal_trajectory`, :func:`time_varying_gains`);
  :mod:`~controllers.mpc`: :class:`LinearMpc`, constrained linear MPC on OSQP;
  :mod:`~controllers.hauser`: :class:`HauserLinearization`, approximate input-output
  linearization (Hauser, Sastry and Kokotovic) on an :class:`ApproximateModel` of the
  machine, with its :class:`HauserDesign` and the saturation it nests, :func:`smooth_clip`.
  :mod:`~controllers.nmpc`: :class:`NonlinearMpc`, nonlinear MPC by real-time iterations
  on a CasADi model (:func:`period_model`, its held period and Jacobians).
* Classical. :mod:`~controllers.cascade`: Quanser's BB01 laboratory cascade
  (:class:`QuanserCascade`, :class:`CascadeGains`, :class:`HighPass`), a PV servo loop
  inside a PD ball loop, and its design formulas (:func:`damping_for_overshoot`,
  :func:`peak_time_specs`, :func:`settling_specs`, :func:`pv_design`, :func:`bb_pd_design`).
* Analysis. :mod:`~controllers.covariance`: stationary closed-loop covariance
  (:func:`lyapunov_covariance`, :func:`sampled_covariance`, :class:`SampledCovariance`);
  :mod:`~controllers.margins`: stability margins of the sampled loop
  (:func:`state_feedback_loop`, :func:`kalman_loop`, :func:`time_invariant_equivalent`,
  :class:`SampledLoop`, :func:`loop_transfer`, :func:`loop_margins`,
  :func:`periodic_margins`, :func:`monodromy`, :func:`spectral_radius`, :class:`Margins`,
  :data:`GAIN_SEARCH`, :data:`DELAY_SEARCH`).

:mod:`~controllers.validation` holds the input checks the modules share (internal). The
tracking modules and the extended prediction are imported on first use of one of their
names: their scipy imports cost about a second.
"""

from controllers._lazy import lazy_attributes
from controllers.base import Controller, Observation
from controllers.cascade import (
    CascadeGains,
    HighPass,
    QuanserCascade,
    bb_pd_design,
    damping_for_overshoot,
    peak_time_specs,
    pv_design,
    settling_specs,
)
from controllers.covariance import SampledCovariance, lyapunov_covariance, sampled_covariance
from controllers.discretize import gramian_integral, sampled_cost, zoh
from controllers.errors import DesignError
from controllers.estimation import (
    C_MEASURED,
    ENCODER_QUANTUM,
    ROW_R,
    ROW_THETA,
    FixedGainKalman,
    FusedLayout,
    MultiRateEstimator,
    MultiRateKalman,
    MultiRateModel,
    ObserverDesign,
    OnEstimate,
    PeriodicKalmanGains,
    PredictionCorrection,
    TableKey,
    WorkingVector,
    correct_covariance,
    design_lqe,
    lifted_steady_prior,
    multirate_model,
    periodic_kalman_gains,
    predict_covariance,
    quantization_variance,
    reading_rows,
)
from controllers.lqg import LqgController
from controllers.lqr import LqrDesign, design_dlqr, design_dlqr_integral, design_lqr, lqr_weights
from controllers.margins import (
    DELAY_SEARCH,
    GAIN_SEARCH,
    Margins,
    SampledLoop,
    kalman_loop,
    loop_margins,
    loop_transfer,
    monodromy,
    periodic_margins,
    spectral_radius,
    state_feedback_loop,
    time_invariant_equivalent,
)
from controllers.rig_model import RigModel
from controllers.state_feedback import StateFeedback

#: Imported on first use (scipy.interpolate, scipy.optimize, scipy.sparse, casadi).
_LAZY = {
    "controllers.dynamics_map": ("DynamicsMap",),
    "controllers.estimation.extended": ("ModelResidual",),
    "controllers.hauser": (
        "ApproximateModel",
        "HauserDesign",
        "HauserLinearization",
        "smooth_clip",
    ),
    "controllers.mpc": ("LinearMpc",),
    "controllers.nmpc": ("NonlinearMpc", "period_model"),
    "controllers.schedule": ("GainSchedule", "ScheduledLqr", "TrimTable"),
    "controllers.trajectory": ("RestToRest", "StepPlanner"),
    "controllers.tvlqr": (
        "TimeVaryingLqr",
        "TrackingPlan",
        "nominal_trajectory",
        "time_varying_gains",
    ),
}
__getattr__ = lazy_attributes(__name__, _LAZY)

__all__ = [
    "C_MEASURED",
    "ApproximateModel",
    "CascadeGains",
    "HighPass",
    "QuanserCascade",
    "bb_pd_design",
    "damping_for_overshoot",
    "peak_time_specs",
    "pv_design",
    "settling_specs",
    "DELAY_SEARCH",
    "ENCODER_QUANTUM",
    "GAIN_SEARCH",
    "ROW_R",
    "ROW_THETA",
    "Controller",
    "DesignError",
    "DynamicsMap",
    "FixedGainKalman",
    "FusedLayout",
    "GainSchedule",
    "HauserDesign",
    "HauserLinearization",
    "LinearMpc",
    "LqgController",
    "LqrDesign",
    "Margins",
    "ModelResidual",
    "MultiRateEstimator",
    "MultiRateKalman",
    "MultiRateModel",
    "NonlinearMpc",
    "Observation",
    "ObserverDesign",
    "OnEstimate",
    "PeriodicKalmanGains",
    "PredictionCorrection",
    "RestToRest",
    "RigModel",
    "SampledCovariance",
    "SampledLoop",
    "ScheduledLqr",
    "StateFeedback",
    "StepPlanner",
    "TableKey",
    "TimeVaryingLqr",
    "TrackingPlan",
    "TrimTable",
    "WorkingVector",
    "correct_covariance",
    "design_dlqr",
    "design_dlqr_integral",
    "design_lqe",
    "design_lqr",
    "gramian_integral",
    "kalman_loop",
    "lifted_steady_prior",
    "loop_margins",
    "loop_transfer",
    "lqr_weights",
    "lyapunov_covariance",
    "monodromy",
    "multirate_model",
    "nominal_trajectory",
    "periodic_kalman_gains",
    "period_model",
    "periodic_margins",
    "predict_covariance",
    "quantization_variance",
    "reading_rows",
    "sampled_cost",
    "sampled_covariance",
    "smooth_clip",
    "spectral_radius",
    "state_feedback_loop",
    "time_invariant_equivalent",
    "time_varying_gains",
    "zoh",
]
