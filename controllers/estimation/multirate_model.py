"""The rig's multi-rate discrete model and the steady state of its Kalman filter.

The encoder is read every base period ``dt``; the ultrasonic every ``r_period_steps``
periods, delayed by ``r_delay_steps`` periods (its 110 ms response time), the delay handled
by state augmentation (see :func:`multirate_model`). This module holds the model, the two
halves of the filter's Riccati recursion (:func:`correct_covariance`,
:func:`predict_covariance`) and their periodic steady state
(:func:`periodic_kalman_gains`); the filters that run on them are
:class:`~controllers.estimation.multirate_kalman.MultiRateKalman` and
:class:`~controllers.estimation.fixed_gain_kalman.FixedGainKalman`.
"""

import threading
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from controllers.discretize import gramian_integral, zoh
from controllers.errors import DesignError
from controllers.rig_model import RigModel
from controllers.validation import I_R, I_THETA, N_STATES

__all__ = [
    "ROW_R",
    "ROW_THETA",
    "MultiRateModel",
    "PeriodicKalmanGains",
    "correct_covariance",
    "multirate_model",
    "periodic_kalman_gains",
    "predict_covariance",
    "reading_rows",
]

ROW_THETA, ROW_R = 0, 1
"""Rows of :attr:`MultiRateModel.H` (and columns of the gains): encoder, ultrasonic."""


@dataclass(frozen=True)
class MultiRateModel:
    """The multi-rate filter's discrete model, in deviations from the operating point.

    ``z[k+1] = Phi z[k] + Gamma u[k] + w[k]``, ``cov w = Qd``, and the outputs
    ``y = H z + v`` with ``cov v = diag(variances)``. ``z = [x[k], r[k-1], ..., r[k-D]]``
    with ``D = r_delay_steps``: the 4 physical states followed by a shift register of past
    ball positions, so that the ultrasonic reading at step ``k``, ``r[k-D]``, is the last
    entry of ``z`` (``r`` itself when ``D = 0``).

    Attributes
    ----------
    Phi : ndarray, shape (4 + D, 4 + D)
        Transition over one base period.
    Gamma : ndarray, shape (4 + D,)
        Response to a voltage held over the period, state units per V.
    Qd : ndarray, shape (4 + D, 4 + D)
        Process-noise covariance over one period (zero outside the physical block).
    H : ndarray, shape (2, 4 + D)
        Rows: encoder (theta, :data:`ROW_THETA`), ultrasonic (delayed r, :data:`ROW_R`).
    variances : ndarray, shape (2,)
        Reading variances: encoder, rad^2; ultrasonic, m^2.
    dt : float
        Base (encoder) period, s.
    r_period_steps : int
        Ultrasonic period in base periods.
    r_delay_steps : int
        Ultrasonic delay ``D`` in base periods.
    """

    Phi: NDArray[np.float64]
    Gamma: NDArray[np.float64]
    Qd: NDArray[np.float64]
    H: NDArray[np.float64]
    variances: NDArray[np.float64]
    dt: float
    r_period_steps: int
    r_delay_steps: int


def multirate_model(rig: RigModel) -> MultiRateModel:
    """Build the augmented discrete model of the encoder + delayed-ultrasonic rig.

    The plant ``x' = A x + B (u + w)`` is discretized at ``dt`` with the input held (exact
    zero-order hold) and the motor noise ``w`` (white, intensity ``Sw``) sampled exactly:
    ``Qd = integral_0^dt e^{A s} B Sw B^T e^{A^T s} ds`` (Van Loan). The ultrasonic's
    response time is modelled as a pure delay of ``r_delay_steps`` periods by appending that
    many past values of ``r`` to the state (a shift register with no noise of its own).

    Parameters
    ----------
    rig : RigModel
        The linearization, its sensors and its noise (the operating point is not used: the
        model is in deviations from it).

    Returns
    -------
    MultiRateModel
        The augmented model, of ``4 + r_delay_steps`` states.
    """
    A_, B_, dt, D = rig.A, rig.B[:, None], rig.dt, rig.r_delay_steps
    n = N_STATES + D
    Ad, Bd = zoh(A_, B_, dt)
    Phi = np.zeros((n, n))
    Phi[:N_STATES, :N_STATES] = Ad
    Gamma = np.zeros(n)
    Gamma[:N_STATES] = Bd[:, 0]
    Qd = np.zeros((n, n))
    Qd[:N_STATES, :N_STATES] = gramian_integral(A_, rig.Sw * (B_ @ B_.T), dt)
    H = np.zeros((2, n))
    H[ROW_THETA, I_THETA] = 1.0
    if D:
        Phi[N_STATES, I_R] = 1.0
        Phi[N_STATES + 1 :, N_STATES:-1] = np.eye(D - 1)
        H[ROW_R, -1] = 1.0
    else:
        H[ROW_R, I_R] = 1.0
    return MultiRateModel(
        Phi=Phi,
        Gamma=Gamma,
        Qd=Qd,
        H=H,
        variances=np.array([rig.var_theta, rig.var_r]),
        dt=dt,
        r_period_steps=rig.r_period_steps,
        r_delay_steps=D,
    )


def reading_rows(has_theta: bool, has_r: bool) -> list[int]:
    """Return the rows of :attr:`MultiRateModel.H` for the readings present.

    Parameters
    ----------
    has_theta : bool
        Whether an encoder reading arrived.
    has_r : bool
        Whether an ultrasonic reading arrived.

    Returns
    -------
    list of int
        A subset of ``[ROW_THETA, ROW_R]``, in that order.
    """
    return [row for row, present in ((ROW_THETA, has_theta), (ROW_R, has_r)) if present]


def correct_covariance(
    P: NDArray[np.float64], H: NDArray[np.float64], variances: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the Kalman gain and the posterior covariance of a correction with readings ``H``.

    The posterior is in Joseph form, ``(I - G H) P (I - G H)^T + G R G^T``, symmetrized.

    Parameters
    ----------
    P : ndarray, shape (n, n)
        Prior error covariance, state units squared.
    H : ndarray, shape (m, n)
        Rows of :attr:`MultiRateModel.H` of the readings taken.
    variances : ndarray, shape (m,)
        Their reading variances, rad^2 or m^2.

    Returns
    -------
    gain : ndarray, shape (n, m)
        Kalman gain ``G``, state units per reading unit.
    P_post : ndarray, shape (n, n)
        Posterior error covariance.
    """
    return _correct(P, H, np.diag(variances), np.eye(len(P)))


def _correct(
    P: NDArray[np.float64], H: NDArray[np.float64], R: NDArray[np.float64], eye: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`correct_covariance` on the readings' covariance ``R`` and the identity, built."""
    G = np.linalg.solve(H @ P @ H.T + R, H @ P).T
    I_GH = eye - G @ H
    P_post = I_GH @ P @ I_GH.T + G @ R @ G.T
    return G, 0.5 * (P_post + P_post.T)


def predict_covariance(model: MultiRateModel, P: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the error covariance one base period on, ``Phi P Phi^T + Qd``, symmetrized.

    Parameters
    ----------
    model : MultiRateModel
        The filter model.
    P : ndarray, shape (n, n)
        Posterior error covariance now, state units squared.

    Returns
    -------
    ndarray, shape (n, n)
        Prior error covariance at the next period.
    """
    P_next = model.Phi @ P @ model.Phi.T + model.Qd
    return 0.5 * (P_next + P_next.T)


@dataclass(frozen=True)
class PeriodicKalmanGains:
    """Steady state of the multi-rate filter over one ultrasonic cycle.

    Phase ``j = 0 .. r_period_steps - 1`` counts base periods since an ultrasonic reading;
    phase 0 is the period in which one arrives (with the encoder's).

    Attributes
    ----------
    gains : ndarray, shape (N, 4 + D, 2)
        Kalman gain at each phase; column :data:`ROW_THETA` for the encoder (state units per
        rad), column :data:`ROW_R` for the ultrasonic (state units per m; zero at phases
        without an ultrasonic reading).
    P_prior : ndarray, shape (N, 4 + D, 4 + D)
        Error covariance before the correction at each phase.
    P_post : ndarray, shape (N, 4 + D, 4 + D)
        Error covariance after it.
    """

    gains: NDArray[np.float64]
    P_prior: NDArray[np.float64]
    P_post: NDArray[np.float64]


#: Steady states already computed in this process (:func:`periodic_kalman_gains`), by
#: their model's bytes; the oldest is dropped past :data:`_STEADY_STATES_KEPT`. The lock
#: guards the bookkeeping, for a caller that designs on several threads, not the work.
_steady_states: dict[tuple, PeriodicKalmanGains] = {}
_STEADY_STATES_KEPT = 64
_steady_states_lock = threading.Lock()


def periodic_kalman_gains(
    model: MultiRateModel, rtol: float = 1e-12, max_cycles: int = 100_000
) -> PeriodicKalmanGains:
    """Iterate the filter's Riccati recursion to its periodic steady state.

    The recursion takes a few thousand small matrix steps (about 0.2-0.4 s), and the same
    model is designed again and again (each LQG, each case of a benchmark), so the result
    is kept per model, keyed by the bytes of everything the recursion reads: a model seen
    before gets the very arrays computed for it, read-only.

    Parameters
    ----------
    model : MultiRateModel
        The filter model.
    rtol : float
        Stop when the phase-0 prior covariance changes by less than ``rtol`` times its
        largest entry over a cycle.
    max_cycles : int
        Give up after this many ultrasonic cycles.

    Returns
    -------
    PeriodicKalmanGains
        Gains and covariances at each phase of the cycle.

    Raises
    ------
    DesignError
        If the recursion has not converged after ``max_cycles`` cycles.
    """
    key = (  # Phi's bytes fix the size too: it is square, of float64
        model.r_period_steps,
        *(a.tobytes() for a in (model.Phi, model.Qd, model.H, model.variances)),
        rtol,
        max_cycles,
    )
    with _steady_states_lock:
        kept = _steady_states.get(key)
    if kept is not None:
        return kept
    steady = _iterate_to_steady_state(model, rtol, max_cycles)
    with _steady_states_lock:
        if len(_steady_states) >= _STEADY_STATES_KEPT:
            del _steady_states[next(iter(_steady_states))]
        return _steady_states.setdefault(key, steady)


def _iterate_to_steady_state(
    model: MultiRateModel, rtol: float, max_cycles: int
) -> PeriodicKalmanGains:
    """:func:`periodic_kalman_gains` computed: the recursion from ``P = I``, arrays read-only."""
    N, n = model.r_period_steps, len(model.Phi)
    gains = np.zeros((N, n, 2))
    P_prior = np.zeros((N, n, n))
    P_post = np.zeros((N, n, n))
    # each phase's readings (rows, H, R) and the identity built once, not every period
    eye = np.eye(n)
    readings = []
    for phase in range(N):
        rows = reading_rows(True, phase == 0)
        readings.append((rows, model.H[rows], np.diag(model.variances[rows])))
    P = np.eye(n)
    for _ in range(max_cycles):
        start = P
        for phase, (rows, H, R) in enumerate(readings):
            P_prior[phase] = P
            gain, P_post[phase] = _correct(P, H, R, eye)
            gains[phase][:, rows] = gain
            P = predict_covariance(model, P_post[phase])
        if np.max(np.abs(P - start)) <= rtol * np.max(np.abs(P)):
            for steady in (gains, P_prior, P_post):
                steady.flags.writeable = False
            return PeriodicKalmanGains(gains=gains, P_prior=P_prior, P_post=P_post)
    raise DesignError(f"the multi-rate Riccati recursion did not converge in {max_cycles} cycles")
