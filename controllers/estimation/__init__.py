"""State estimation for the rig: the continuous observer and the multi-rate Kalman filters.

The rig reads the gear angle every control period and the ball position every tenth, 110 ms
late; the filters estimate ``x = [theta, theta_dot, r, r_dot]`` from those readings on a
:class:`~controllers.rig_model.RigModel`.

Modules:

* :mod:`~controllers.estimation.lqe`: the report's continuous Kalman-Bucy observer
  (:func:`design_lqe`) and the sensors' noise (:data:`C_MEASURED`,
  :data:`ENCODER_QUANTUM`, :func:`quantization_variance`);
* :mod:`~controllers.estimation.multirate_model`: the augmented discrete model with the
  ultrasonic's shift register (:func:`multirate_model`), the halves of the filter's Riccati
  recursion and their periodic steady state (:func:`periodic_kalman_gains`, solved as one
  lifted Riccati equation by :func:`lifted_steady_prior`);
* :mod:`~controllers.estimation.base`: :class:`MultiRateEstimator`, the filters' common
  base, with its working vector (:class:`FusedLayout`, :class:`WorkingVector`);
* :mod:`~controllers.estimation.multirate_kalman`: :class:`MultiRateKalman`, the full
  filter, which propagates its covariance;
* :mod:`~controllers.estimation.fixed_gain_kalman`: :class:`FixedGainKalman`, the filter a
  rig runs, on the steady-state gains (one fused matrix a period, :class:`TableKey`);
* :mod:`~controllers.estimation.extended`: :class:`ModelResidual`, the extended
  prediction (what the linear model misses of a :class:`~controllers.dynamics_map.DynamicsMap`),
  imported on first use;
* :mod:`~controllers.estimation.on_estimate`: :class:`OnEstimate`, any full-state
  controller run on a filter's estimate.
"""

from controllers._lazy import lazy_attributes
from controllers.estimation.base import (
    FusedLayout,
    MultiRateEstimator,
    PredictionCorrection,
    WorkingVector,
)
from controllers.estimation.fixed_gain_kalman import FixedGainKalman, TableKey
from controllers.estimation.lqe import (
    C_MEASURED,
    ENCODER_QUANTUM,
    ObserverDesign,
    design_lqe,
    quantization_variance,
)
from controllers.estimation.multirate_kalman import MultiRateKalman
from controllers.estimation.multirate_model import (
    ROW_R,
    ROW_THETA,
    MultiRateModel,
    PeriodicKalmanGains,
    correct_covariance,
    lifted_steady_prior,
    multirate_model,
    periodic_kalman_gains,
    predict_covariance,
    reading_rows,
)
from controllers.estimation.on_estimate import OnEstimate

#: Imported on first use: the extended prediction interpolates with scipy.interpolate.
_LAZY = {"controllers.estimation.extended": ("ModelResidual",)}
__getattr__ = lazy_attributes(__name__, _LAZY)

__all__ = [
    "C_MEASURED",
    "ENCODER_QUANTUM",
    "ROW_R",
    "ROW_THETA",
    "FixedGainKalman",
    "FusedLayout",
    "ModelResidual",
    "MultiRateEstimator",
    "MultiRateKalman",
    "MultiRateModel",
    "ObserverDesign",
    "OnEstimate",
    "PeriodicKalmanGains",
    "PredictionCorrection",
    "TableKey",
    "WorkingVector",
    "correct_covariance",
    "design_lqe",
    "lifted_steady_prior",
    "multirate_model",
    "periodic_kalman_gains",
    "predict_covariance",
    "quantization_variance",
    "reading_rows",
]
