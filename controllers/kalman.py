"""Kalman state estimation: the seed's continuous observer and the rig's multi-rate filter.

Two estimators of ``x = [theta, theta_dot, r, r_dot]`` from the outputs ``y = [theta, r]``:

* :func:`design_lqe`: the continuous Kalman-Bucy gain of the seed's ``observer.m``, for
  motor noise of intensity ``Sw`` entering through ``B`` and white measurement noise of
  intensity ``Sv``.
* :class:`MultiRateKalman`: the discrete filter a real rig runs. Encoder every base period
  ``dt``; ultrasonic every ``r_period_steps`` periods and delayed by ``r_delay_steps``
  periods (its 110 ms response time), the delay handled by state augmentation (see
  :func:`multirate_model`).
"""

import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.discretize import gramian_integral, zoh
from controllers.errors import DesignError
from controllers.validation import (
    I_R,
    I_R_DOT,
    I_THETA,
    N_STATES,
    checked_solve,
    count,
    covariance,
    finite_array,
    finite_scalar,
    input_vector,
    optional_measurement,
    output_matrix,
    positive_scalar,
    require_controllable,
    require_observable,
    require_stable,
    state_matrix,
    state_vector,
)

ENCODER_QUANTUM = 2.0 * np.pi / 512.0
"""Default encoder quantum at the gear, rad (the seed's ``QuanAngle``, SPEC 4.6)."""

C_MEASURED = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
"""Output matrix of the measured outputs ``y = [theta, r]``."""


def quantization_variance(step: float) -> float:
    """Return the variance of an error uniform over one quantization step, ``step**2 / 12``.

    Parameters
    ----------
    step : float
        Quantum (> 0), in the measured quantity's unit: :data:`ENCODER_QUANTUM` rad for the
        encoder (1.255e-5 rad^2); 1 % of the 1 m beam for the ultrasonic (8.3e-6 m^2).

    Returns
    -------
    float
        Variance in the unit squared.
    """
    return positive_scalar(step, "step") ** 2 / 12.0


@dataclass(frozen=True)
class ObserverDesign:
    """A continuous Kalman-Bucy observer ``xhat' = A xhat + B u + L (y - C xhat)``.

    Attributes
    ----------
    L : ndarray, shape (4, p)
        Observer gain (the seed's ``Ko``), state units per output unit per second.
    P : ndarray, shape (4, 4)
        Steady-state estimation-error covariance (state units squared).
    closed_loop_eigenvalues : ndarray, shape (4,)
        Eigenvalues of ``A - L C``, 1/s.
    """

    L: NDArray[np.float64]
    P: NDArray[np.float64]
    closed_loop_eigenvalues: NDArray[np.complex128]


def _intensity(Sv: ArrayLike, p: int) -> NDArray[np.float64]:
    """Return ``Sv`` (p x p, or a length-p diagonal) as a positive-definite matrix."""
    arr = np.asarray(Sv, dtype=float)
    if arr.ndim == 1:
        arr = np.diag(finite_array(arr, "Sv", (p,)))
    out = covariance(arr, "Sv", p)
    if np.min(np.linalg.eigvalsh(out)) <= 0.0:
        raise DesignError(f"Sv must be positive definite, got {out.tolist()}")
    return out


def design_lqe(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, Sw: float, Sv: ArrayLike
) -> ObserverDesign:
    """Design the steady-state Kalman-Bucy observer for motor noise through ``B``.

    Model ``x' = A x + B (u + w)``, ``y = C x + v``, with ``w`` white of intensity ``Sw``
    and ``v`` white of intensity ``Sv``; the gain is ``L = P C^T Sv^-1`` with ``P`` the
    stabilizing solution of ``A P + P A^T + B Sw B^T - P C^T Sv^-1 C P = 0``.

    Parameters
    ----------
    A : array_like, shape (4, 4)
        State matrix, 1/s.
    B : array_like, shape (4,) or (4, 1)
        Voltage input matrix (the noise input matrix too).
    C : array_like, shape (p, 4)
        Output matrix; the rig's is :data:`C_MEASURED`.
    Sw : float
        Motor-noise intensity, V^2 s (> 0); the seed's 1 % noise is 1.6e-3.
    Sv : array_like, shape (p, p) or (p,)
        Measurement-noise intensity (a diagonal may be given as a vector), output units
        squared times s, positive definite; the seed's is ``diag(1.26e-7, 8.3e-7)``.

    Returns
    -------
    ObserverDesign

    Raises
    ------
    DesignError
        On bad input, if ``(A, C)`` is not observable or ``(A, B)`` not controllable (the
        noise must excite every mode for a stabilizing solution), or if the solver fails.
    """
    A_, B_, C_ = state_matrix(A), input_vector(B)[:, None], output_matrix(C)
    Sw = positive_scalar(Sw, "Sw")
    Sv_ = _intensity(Sv, C_.shape[0])
    require_observable(A_, C_, "(A, C)")
    require_controllable(A_, B_, "(A, B)")
    L, P, _ = checked_solve(control.lqe, A_, B_, C_, Sw, Sv_)
    L = np.asarray(L, dtype=float)
    eigenvalues = np.linalg.eigvals(A_ - L @ C_)
    require_stable(eigenvalues, "the observer error dynamics A - L C")
    return ObserverDesign(L=L, P=np.asarray(P), closed_loop_eigenvalues=eigenvalues)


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
        Response to a voltage held over the period.
    Qd : ndarray, shape (4 + D, 4 + D)
        Process-noise covariance over one period (zero outside the physical block).
    H : ndarray, shape (2, 4 + D)
        Rows: encoder (theta), ultrasonic (delayed r).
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


def multirate_model(
    A: ArrayLike,
    B: ArrayLike,
    dt: float,
    Sw: float,
    var_theta: float,
    var_r: float,
    r_period_steps: int = 10,
    r_delay_steps: int = 11,
) -> MultiRateModel:
    """Build the augmented discrete model of the encoder + delayed-ultrasonic rig.

    The plant ``x' = A x + B (u + w)`` is discretized at ``dt`` with the input held (exact
    zero-order hold) and the motor noise ``w`` (white, intensity ``Sw``) sampled exactly:
    ``Qd = integral_0^dt e^{A s} B Sw B^T e^{A^T s} ds`` (Van Loan). The ultrasonic's
    response time is modelled as a pure delay of ``r_delay_steps`` periods by appending that
    many past values of ``r`` to the state (a shift register with no noise of its own).

    Parameters
    ----------
    A : array_like, shape (4, 4)
        State matrix, 1/s.
    B : array_like, shape (4,) or (4, 1)
        Voltage input matrix.
    dt : float
        Base period, s (> 0): the encoder's, 0.01 s.
    Sw : float
        Motor-noise intensity, V^2 s (> 0).
    var_theta : float
        Encoder reading variance, rad^2 (> 0), e.g.
        ``quantization_variance(ENCODER_QUANTUM)``.
    var_r : float
        Ultrasonic reading variance, m^2 (> 0), e.g. ``quantization_variance(0.01)``.
    r_period_steps : int
        Ultrasonic period in base periods (>= 1); 10 (0.1 s).
    r_delay_steps : int
        Ultrasonic delay in base periods (>= 0); 11 (110 ms).

    Returns
    -------
    MultiRateModel
    """
    A_, B_ = state_matrix(A), input_vector(B)[:, None]
    dt = positive_scalar(dt, "dt")
    Sw = positive_scalar(Sw, "Sw")
    variances = np.array([positive_scalar(var_theta, "var_theta"), positive_scalar(var_r, "var_r")])
    D = count(r_delay_steps, "r_delay_steps", 0)
    n = N_STATES + D
    Ad, Bd = zoh(A_, B_, dt)
    Phi = np.zeros((n, n))
    Phi[:N_STATES, :N_STATES] = Ad
    Gamma = np.zeros(n)
    Gamma[:N_STATES] = Bd[:, 0]
    Qd = np.zeros((n, n))
    Qd[:N_STATES, :N_STATES] = gramian_integral(A_, Sw * (B_ @ B_.T), dt)
    H = np.zeros((2, n))
    H[0, I_THETA] = 1.0
    if D:
        Phi[N_STATES, I_R] = 1.0
        Phi[N_STATES + 1 :, N_STATES:-1] = np.eye(D - 1)
        H[1, -1] = 1.0
    else:
        H[1, I_R] = 1.0
    return MultiRateModel(
        Phi=Phi,
        Gamma=Gamma,
        Qd=Qd,
        H=H,
        variances=variances,
        dt=dt,
        r_period_steps=count(r_period_steps, "r_period_steps", 1),
        r_delay_steps=D,
    )


def _correct(
    P: NDArray[np.float64], H: NDArray[np.float64], variances: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the Kalman gain and the (Joseph-form) posterior covariance for readings ``H``."""
    S = H @ P @ H.T + np.diag(variances)
    G = np.linalg.solve(S, H @ P).T
    I_GH = np.eye(len(P)) - G @ H
    P_post = I_GH @ P @ I_GH.T + G @ np.diag(variances) @ G.T
    return G, 0.5 * (P_post + P_post.T)


def _predict(model: MultiRateModel, P: NDArray[np.float64]) -> NDArray[np.float64]:
    P_next = model.Phi @ P @ model.Phi.T + model.Qd
    return 0.5 * (P_next + P_next.T)


def _rows(theta: bool, r: bool) -> list[int]:
    """Rows of ``MultiRateModel.H`` for the readings present."""
    return [row for row, present in enumerate((theta, r)) if present]


@dataclass(frozen=True)
class PeriodicKalmanGains:
    """Steady state of the multi-rate filter over one ultrasonic cycle.

    Phase ``j = 0 .. r_period_steps - 1`` counts base periods since an ultrasonic reading;
    phase 0 is the period in which one arrives (with the encoder's).

    Attributes
    ----------
    gains : ndarray, shape (N, 4 + D, 2)
        Kalman gain at each phase; column 0 for the encoder, column 1 for the ultrasonic
        (zero at phases without an ultrasonic reading).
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
    """Iterate the filter's Riccati recursion to its periodic steady state.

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

    Raises
    ------
    DesignError
        If the recursion has not converged after ``max_cycles`` cycles.
    """
    N, n = model.r_period_steps, len(model.Phi)
    gains = np.zeros((N, n, 2))
    P_prior = np.zeros((N, n, n))
    P_post = np.zeros((N, n, n))
    P = np.eye(n)
    for _ in range(max_cycles):
        start = P
        for phase in range(N):
            rows = _rows(True, phase == 0)
            P_prior[phase] = P
            gain, P_post[phase] = _correct(P, model.H[rows], model.variances[rows])
            gains[phase][:, rows] = gain
            P = _predict(model, P_post[phase])
        if np.max(np.abs(P - start)) <= rtol * np.max(np.abs(P)):
            return PeriodicKalmanGains(gains=gains, P_prior=P_prior, P_post=P_post)
    raise DesignError(f"the multi-rate Riccati recursion did not converge in {max_cycles} cycles")


class MultiRateKalman:
    """Discrete Kalman filter for the rig: encoder every period, delayed ultrasonic.

    Runs in absolute units on the linear model about the operating point ``(x_lin, u_lin)``,
    written as the affine model ``z+ = Phi z + Gamma u + offset``: it takes absolute readings
    and voltages and returns absolute estimates. Each :meth:`step` (or :meth:`update`) is
    one control period: predict over the period just ended with the voltage that was
    applied during it, then correct with whichever readings arrived. Which
    periods deliver an ultrasonic reading is decided by the caller (the sensor model); the
    reading delivered at step ``k`` must be the ball position at step
    ``k - r_delay_steps``.

    Parameters
    ----------
    A : array_like, shape (4, 4)
        State matrix of the linearization, 1/s.
    B : array_like, shape (4,) or (4, 1)
        Voltage input matrix.
    dt : float
        Base (encoder and control) period, s (> 0).
    Sw : float
        Motor-noise intensity, V^2 s (> 0).
    var_theta : float
        Encoder reading variance, rad^2 (> 0).
    var_r : float
        Ultrasonic reading variance, m^2 (> 0).
    r_period_steps : int
        Ultrasonic period in base periods; used for the periodic steady state.
    r_delay_steps : int
        Ultrasonic delay in base periods (0 ignores the delay).
    x_lin : array_like, shape (4,), optional
        Operating point of the linearization (default zero), SI units.
    u_lin : float
        Trim voltage at ``x_lin``, V.
    x0 : array_like, shape (4,), optional
        Initial estimate, absolute (default ``x_lin``); see :meth:`reset`.
    P0 : array_like, shape (4, 4), optional
        Its covariance; see :meth:`reset`.
    fixed_gains : bool
        Run on the periodic steady-state gains (what a rig's fixed-gain filter does) instead
        of propagating the covariance: the phase advances each period and restarts at 0 with
        each ultrasonic reading. Started from the default P0 with an ultrasonic reading at
        the first update, it gives the same estimates as the full filter, at a fraction of
        the cost; :attr:`P` is then the steady-state posterior of the current phase.

    Raises
    ------
    DesignError
        On bad input, or if ``(A, C_MEASURED)`` is not observable.
    """

    def __init__(
        self,
        A: ArrayLike,
        B: ArrayLike,
        dt: float,
        Sw: float,
        var_theta: float,
        var_r: float,
        r_period_steps: int = 10,
        r_delay_steps: int = 11,
        *,
        x_lin: ArrayLike | None = None,
        u_lin: float = 0.0,
        x0: ArrayLike | None = None,
        P0: ArrayLike | None = None,
        fixed_gains: bool = False,
    ) -> None:
        require_observable(state_matrix(A), C_MEASURED, "(A, C) with y = [theta, r]")
        self._fixed = bool(fixed_gains)
        self._model = multirate_model(A, B, dt, Sw, var_theta, var_r, r_period_steps, r_delay_steps)
        self._steady = periodic_kalman_gains(self._model)
        self._x_lin = np.zeros(N_STATES) if x_lin is None else state_vector(x_lin, "x_lin")
        self._u_lin = finite_scalar(u_lin, "u_lin")
        m = self._model
        n = len(m.Phi)
        D = m.r_delay_steps
        # reset(): the augmented state of x0, the shift register extrapolated back at r_dot
        self._augment = np.zeros((n, N_STATES))
        self._augment[:N_STATES] = np.eye(N_STATES)
        self._augment[N_STATES:, I_R] = 1.0
        self._augment[N_STATES:, I_R_DOT] = -m.dt * np.arange(1, D + 1)
        # the filter runs in absolute units on the affine model z+ = Phi z + Gamma u + offset
        z_lin = self._augment @ self._x_lin
        self._offset = z_lin - m.Phi @ z_lin - m.Gamma * self._u_lin
        # The working vector [z, u, y_theta, y_r, 1] (0 where no reading; u's slot holds the
        # readout between updates) and a spare one that the next fixed-gain product is
        # written into; each as (vector, view of z, view of z and the readout slot, view of
        # the physical states).
        self._n = n
        self._current, self._spare = (self._buffer(n), self._buffer(n))
        self._last_phase = m.r_period_steps - 1
        self._readout_gain = np.zeros(N_STATES)
        self._fixed_tables = self._fused_tables() if self._fixed else {}
        self.reset(self._x_lin if x0 is None else x0, P0)

    @staticmethod
    def _buffer(n: int) -> tuple[NDArray[np.float64], ...]:
        v = np.zeros(n + 4)
        v[-1] = 1.0
        return v, v[:n], v[: n + 1], v[:N_STATES]

    def _fused_tables(self) -> dict[tuple[bool, int, bool, bool], NDArray[np.float64]]:
        """One matrix per case of a fixed-gain period, prediction and correction fused.

        Keyed by (predict, phase, encoder?, ultrasonic?); each maps the working vector
        ``[z, u, y_theta, y_r, 1]`` to the next ``z`` and, in a last row, the readout
        ``gain . x_hat`` of it (see :meth:`set_readout`). With gain G and readings H:
        ``z+ = (I - G H)(Phi z + Gamma u + offset) + G y``; without prediction (the first
        update after a reset) ``z+ = (I - G H) z + G y``; with no reading G is zero.
        """
        m, n = self._model, self._n
        eye = np.eye(n)
        tables = {}
        for phase, gains in enumerate(self._steady.gains):
            for has_theta in (True, False):
                for has_r in (True, False) if phase == 0 else (False,):  # r restarts phase 0
                    rows = _rows(has_theta, has_r)
                    G = np.zeros((n, 2))
                    G[:, rows] = gains[:, rows]
                    I_GH = eye - G @ m.H
                    for predict in (True, False):
                        W = np.zeros((n + 1, n + 4))
                        W[:n, n + 1 : n + 3] = G
                        if predict:
                            W[:n, :n] = I_GH @ m.Phi
                            W[:n, n] = I_GH @ m.Gamma
                            W[:n, n + 3] = I_GH @ self._offset
                        else:
                            W[:n, :n] = I_GH
                        W[n] = self._readout_gain @ W[:N_STATES]
                        tables[predict, phase, has_theta, has_r] = W
        return tables

    def set_readout(self, gain: ArrayLike) -> None:
        """Have every update also compute ``gain . x_hat``, read as :attr:`readout`.

        A state-feedback law needs only this product of the estimate; on fixed gains it
        comes free, as one more row of each period's matrix.

        Parameters
        ----------
        gain : array_like, shape (4,)
            Weights of ``[theta, theta_dot, r, r_dot]`` (e.g. a feedback gain K).
        """
        self._readout_gain = finite_array(gain, "gain", (N_STATES,))
        for W in self._fixed_tables.values():
            W[self._n] = self._readout_gain @ W[:N_STATES]
        self._set_readout_slot()

    def _set_readout_slot(self) -> None:
        v, _, _, x = self._current
        v[self._n] = self._readout_gain @ x

    @property
    def model(self) -> MultiRateModel:
        """The augmented discrete model the filter runs on."""
        return self._model

    @property
    def steady_state(self) -> PeriodicKalmanGains:
        """The periodic steady-state gains and covariances of this filter."""
        return self._steady

    @property
    def x_hat(self) -> NDArray[np.float64]:
        """Current absolute estimate of ``[theta, theta_dot, r, r_dot]``, SI units (a copy)."""
        return self._current[3].copy()

    @property
    def readout(self) -> float:
        """``gain . x_hat`` for the gain of :meth:`set_readout` (0 without one)."""
        return self._current[0].item(self._n)

    @property
    def P(self) -> NDArray[np.float64]:
        """Current error covariance of the 4 physical states."""
        if self._fixed:
            return self._steady.P_post[self._phase][:N_STATES, :N_STATES].copy()
        return self._P[:N_STATES, :N_STATES].copy()

    def reset(self, x0: ArrayLike, P0: ArrayLike | None = None) -> None:
        """Restart the filter from the estimate ``x0`` with covariance ``P0``.

        ``x0`` and ``P0`` describe the state at the instant of the next :meth:`update`,
        which therefore only corrects (it does not predict). The ultrasonic shift register
        is filled by extrapolating ``r`` back at the constant speed ``x0[3]``.

        Parameters
        ----------
        x0 : array_like, shape (4,)
            Absolute state estimate, SI units.
        P0 : array_like, shape (4, 4), optional
            Its error covariance; by default the periodic steady-state prior at phase 0
            (that of a filter that has been running). A fixed-gain filter does not use it:
            its gains are the steady state's whatever the start.
        """
        T = self._augment
        self._current[1][:] = T @ state_vector(x0, "x0")
        if P0 is not None:
            self._P = T @ covariance(P0, "P0", N_STATES) @ T.T
        elif not self._fixed:
            self._P = self._steady.P_prior[0].copy()
        self._predict_next = False
        self._phase = 0
        self._set_readout_slot()

    def update(
        self, u_prev: float, y_theta: float | None, y_r: float | None
    ) -> NDArray[np.float64]:
        """Advance one period, correct with this period's readings, return :attr:`x_hat`.

        See :meth:`step`, which does the same without building the estimate's array.
        """
        self.step(u_prev, y_theta, y_r)
        return self.x_hat

    def step(self, u_prev: float, y_theta: float | None, y_r: float | None) -> None:
        """Advance one period and correct with this period's readings.

        On fixed gains this is one matrix-vector product (see :meth:`_fused_tables`); the
        phase restarts at 0 with each ultrasonic reading.

        Parameters
        ----------
        u_prev : float
            Voltage actually applied (after saturation) over the period just ended, V;
            ignored by the first update after :meth:`reset`.
        y_theta : float or None
            Encoder reading taken now, rad, or ``None`` if none.
        y_r : float or None
            Ultrasonic reading delivered now (the ball position ``r_delay_steps`` periods
            ago), m, or ``None`` if none arrived.
        """
        try:  # every control period: validate only what is not plainly finite
            plain = (
                math.isfinite(u_prev)
                and (y_theta is None or math.isfinite(y_theta))
                and (y_r is None or math.isfinite(y_r))
            )
        except TypeError:
            plain = False
        if not plain:
            u_prev = finite_scalar(u_prev, "u_prev")
            y_theta = optional_measurement(y_theta, "y_theta")
            y_r = optional_measurement(y_r, "y_r")
        predict, self._predict_next = self._predict_next, True
        has_theta, has_r = y_theta is not None, y_r is not None
        n = self._n
        if self._fixed:
            self._phase = 0 if has_r else min(self._phase + 1, self._last_phase)
            v = self._current[0]
            v[n] = u_prev
            v[n + 1] = y_theta if has_theta else 0.0
            v[n + 2] = y_r if has_r else 0.0
            W = self._fixed_tables[predict, self._phase, has_theta, has_r]
            np.dot(W, v, out=self._spare[2])  # into a buffer: a third of `@`'s overhead
            self._current, self._spare = self._spare, self._current
            return
        m, z = self._model, self._current[1]
        if predict:
            z[:] = m.Phi @ z + m.Gamma * u_prev + self._offset
            self._P = _predict(m, self._P)
        if has_theta or has_r:
            rows = _rows(has_theta, has_r)
            H, y = m.H[rows], np.array([(y_theta, y_r)[row] for row in rows])
            gain, self._P = _correct(self._P, H, m.variances[rows])
            z += gain @ (y - H @ z)
        self._set_readout_slot()
