"""The rig's multi-rate discrete model and the steady state of its Kalman filter.

The encoder is read every base period ``dt``; the ultrasonic every ``r_period_steps``
periods, delayed by ``r_delay_steps`` periods (its 110 ms response time), the delay handled
by state augmentation (see :func:`multirate_model`). This module holds the model, the two
halves of the filter's Riccati recursion (:func:`correct_covariance`,
:func:`predict_covariance`) and their periodic steady state
(:func:`periodic_kalman_gains`, from the Riccati equation of a cycle lifted to one step,
:func:`lifted_steady_prior`); the filters that run on them are
:class:`~controllers.estimation.multirate_kalman.MultiRateKalman` and
:class:`~controllers.estimation.fixed_gain_kalman.FixedGainKalman`.
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg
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
    "lifted_steady_prior",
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


def _cycle_rows(model: MultiRateModel) -> list[list[int]]:
    """The rows of :attr:`MultiRateModel.H` read at each phase of a cycle (both at phase 0)."""
    return [reading_rows(True, phase == 0) for phase in range(model.r_period_steps)]


def lifted_steady_prior(model: MultiRateModel) -> NDArray[np.float64]:
    """Solve for the filter's steady prior covariance at phase 0, one cycle as one step.

    Over an ultrasonic cycle of ``N = r_period_steps`` base periods the filter reads
    ``y_j = H_j z_j + v_j`` at each phase ``j`` (``H_0`` both rows, the others the
    encoder's) and predicts ``z_{j+1} = Phi z_j + w_j``. Seen from phase 0, the cycle is one
    step of a lifted system: ``z_N = Phi^N z_0 + M w``, ``Y = O z_0 + G w + v``, with ``w``
    and ``v`` the cycle's stacked process and reading noises, ``O`` the rows ``H_j Phi^j``,
    ``M`` the blocks ``Phi^(N-1-i)`` and ``G`` the blocks ``H_j Phi^(j-1-i)`` (``i < j``).
    The Kalman filter's correct-and-predict steps over the cycle are the one-step predictor
    of that system, whose process and reading noises are correlated (``G w`` is in both), so
    the steady prior is the stabilizing solution of its discrete algebraic Riccati
    equation with the cross-covariance ``S = M Qw G^T``, solved by scipy.

    Parameters
    ----------
    model : MultiRateModel
        The filter model.

    Returns
    -------
    ndarray, shape (4 + D, 4 + D)
        The prior error covariance at phase 0, state units squared.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the Riccati equation's solver finds no solution.
    """
    Phi, N, n = model.Phi, model.r_period_steps, len(model.Phi)
    cycle = _cycle_rows(model)
    H = [model.H[rows] for rows in cycle]
    powers = [np.eye(n)]  # Phi^0 .. Phi^N
    for _ in range(N):
        powers.append(Phi @ powers[-1])
    O = np.vstack([H_j @ powers[j] for j, H_j in enumerate(H)])
    M = np.hstack([powers[N - 1 - i] for i in range(N)])
    G = np.vstack(
        [
            np.hstack(
                [H_j @ powers[j - 1 - i] if i < j else np.zeros((len(H_j), n)) for i in range(N)]
            )
            for j, H_j in enumerate(H)
        ]
    )
    Qw = np.kron(np.eye(N), model.Qd)
    Rv = np.diag(np.concatenate([model.variances[rows] for rows in cycle]))
    Q, R, S = M @ Qw @ M.T, G @ Qw @ G.T + Rv, M @ Qw @ G.T
    P = scipy.linalg.solve_discrete_are(powers[N].T, O.T, 0.5 * (Q + Q.T), 0.5 * (R + R.T), s=S)
    return 0.5 * (P + P.T)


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


def periodic_kalman_gains(
    model: MultiRateModel, rtol: float = 1e-12, max_cycles: int = 100_000
) -> PeriodicKalmanGains:
    """Return the filter's periodic steady state: its Riccati recursion's fixed point.

    The fixed point is solved for directly (:func:`lifted_steady_prior`, a few
    milliseconds) and the recursion run from it, a cycle at a time, until a cycle changes
    the phase-0 prior by less than ``rtol`` of its largest entry: one cycle on the rigs'
    models (a change of about 4e-15), which leaves the ultrasonic's gains within 3e-10 of
    the fully converged recursion on the report's rig and 7e-9 on the BB01. From ``P = I``
    the recursion takes some 300 cycles, a few thousand small steps, to meet the same
    test, and stops with those gains 3e-6 and 2.4e-3 away: the test reads the largest
    entry, the velocity's variance, and the ball's are far smaller. Where the solve finds
    no solution, the recursion starts from ``P = I``: it reaches the same fixed point from
    any start, only slower.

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
    N, n = model.r_period_steps, len(model.Phi)
    gains = np.zeros((N, n, 2))
    P_prior = np.zeros((N, n, n))
    P_post = np.zeros((N, n, n))
    # each phase's readings (rows, H, R) and the identity built once, not every period
    eye = np.eye(n)
    readings = [
        (rows, model.H[rows], np.diag(model.variances[rows])) for rows in _cycle_rows(model)
    ]
    try:
        P = lifted_steady_prior(model)
    except np.linalg.LinAlgError:  # the solver's QZ found no stable deflating subspace
        P = eye
    for _ in range(max_cycles):
        start = P
        for phase, (rows, H, R) in enumerate(readings):
            P_prior[phase] = P
            gain, P_post[phase] = _correct(P, H, R, eye)
            gains[phase][:, rows] = gain
            P = predict_covariance(model, P_post[phase])
        if np.max(np.abs(P - start)) <= rtol * np.max(np.abs(P)):
            return PeriodicKalmanGains(gains=gains, P_prior=P_prior, P_post=P_post)
    raise DesignError(f"the multi-rate Riccati recursion did not converge in {max_cycles} cycles")
