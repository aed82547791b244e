"""The base of the two multi-rate Kalman filters: what they share, and their working vector.

Both filters estimate ``x = [theta, theta_dot, r, r_dot]`` from the encoder, read every
period, and the delayed ultrasonic, on the augmented model of
:func:`~controllers.estimation.multirate_model.multirate_model`:

* :class:`~controllers.estimation.multirate_kalman.MultiRateKalman` propagates the error
  covariance;
* :class:`~controllers.estimation.fixed_gain_kalman.FixedGainKalman` runs on the periodic
  steady-state gains, one matrix-vector product a period.

:class:`MultiRateEstimator` is their common base: the model and its steady state, the
operating point, the affine offset, the shift-register augmentation, the working vector
(laid out by :class:`FusedLayout`) and the readout.
"""

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.estimation.lqe import C_MEASURED
from controllers.estimation.multirate_model import (
    ROW_R,
    ROW_THETA,
    MultiRateModel,
    PeriodicKalmanGains,
    multirate_model,
    periodic_kalman_gains,
)
from controllers.rig_model import RigModel
from controllers.validation import (
    I_R,
    I_R_DOT,
    N_STATES,
    finite_array,
    finite_scalar,
    optional_measurement,
    require_observable,
    state_vector,
)

__all__ = ["FusedLayout", "MultiRateEstimator", "PredictionCorrection", "WorkingVector"]


@dataclass(frozen=True)
class FusedLayout:
    """Slots of the working vector ``v = [z, u, y_theta, y_r, 1]`` and rows of a fused table.

    A filter of ``n`` augmented states keeps its estimate ``z`` in a vector of
    :attr:`width` ``= n + 4`` slots, with room for one period's inputs. Between updates the
    ``u`` slot holds the readout (see :meth:`MultiRateEstimator.set_readout`); an update
    writes this period's voltage over it. A fused table (see
    :class:`~controllers.estimation.fixed_gain_kalman.FixedGainKalman`) is a matrix of :attr:`rows`
    ``= n + 1`` rows by :attr:`width` columns mapping ``v`` to the next ``z`` and, in row
    :attr:`readout_row`, the readout; its product is written into the slots :attr:`out` of
    the next working vector, which puts the readout in the ``u`` slot.

    Parameters
    ----------
    n : int
        Number of augmented states, ``4 + r_delay_steps``.

    Attributes
    ----------
    z : slice
        Slots (and table rows) of the augmented state estimate.
    x : slice
        Slots (and table rows) of the physical states ``[theta, theta_dot, r, r_dot]``.
    u : int
        Slot of the voltage applied over the period just ended, V.
    y_theta : int
        Slot of the encoder reading, rad (0 when none).
    y_r : int
        Slot of the ultrasonic reading, m (0 when none).
    y : slice
        Slots of the two readings, in the column order of the gains
        (:data:`~controllers.estimation.multirate_model.ROW_THETA`,
        :data:`~controllers.estimation.multirate_model.ROW_R`).
    one : int
        Slot holding the constant 1, which multiplies a table's affine-offset column.
    readout : int
        Slot holding the readout between updates (the ``u`` slot).
    readout_row : int
        Row of a fused table that computes the readout.
    out : slice
        Slots a table's product is written into: :attr:`z`, then the readout.
    rows : int
        Number of rows of a fused table.
    width : int
        Length of the working vector, and number of columns of a fused table.
    """

    n: int
    z: slice = field(init=False)
    x: slice = field(init=False)
    u: int = field(init=False)
    y_theta: int = field(init=False)
    y_r: int = field(init=False)
    y: slice = field(init=False)
    one: int = field(init=False)
    readout: int = field(init=False)
    readout_row: int = field(init=False)
    out: slice = field(init=False)
    rows: int = field(init=False)
    width: int = field(init=False)

    def __post_init__(self) -> None:
        n = self.n
        slots = {
            "z": slice(0, n),
            "x": slice(0, N_STATES),
            "u": n,
            "y_theta": n + 1 + ROW_THETA,
            "y_r": n + 1 + ROW_R,
            "y": slice(n + 1, n + 3),
            "one": n + 3,
            "readout": n,
            "readout_row": n,
            "out": slice(0, n + 1),
            "rows": n + 1,
            "width": n + 4,
        }
        for name, value in slots.items():
            object.__setattr__(self, name, value)


class WorkingVector:
    """A filter's working vector, laid out by a :class:`FusedLayout`, and views of it.

    Parameters
    ----------
    layout : FusedLayout
        The layout; the vector starts at zero but for its ``one`` slot.

    Attributes
    ----------
    vector : ndarray, shape (layout.width,)
        The whole vector ``[z, u, y_theta, y_r, 1]``.
    z : ndarray, shape (layout.n,)
        View of the augmented state estimate.
    out : ndarray, shape (layout.rows,)
        View of the slots a fused table's product is written into.
    x : ndarray, shape (4,)
        View of the physical states.
    """

    __slots__ = ("vector", "z", "out", "x")

    def __init__(self, layout: FusedLayout) -> None:
        self.vector = np.zeros(layout.width)
        self.vector[layout.one] = 1.0
        self.z = self.vector[layout.z]
        self.out = self.vector[layout.out]
        self.x = self.vector[layout.x]


#: What a linear prediction misses over one period: ``(x_hat, u) -> delta``, SI units.
PredictionCorrection = Callable[[NDArray[np.float64], float], NDArray[np.float64]]


class MultiRateEstimator(ABC):
    """Base of the rig's Kalman filters: encoder every period, delayed ultrasonic.

    Runs in absolute units on the linear model about the operating point ``(x_lin, u_lin)``,
    written as the affine model ``z+ = Phi z + Gamma u + offset``: it takes absolute readings
    and voltages and returns absolute estimates. Each :meth:`step` (or :meth:`update`) is
    one control period: predict over the period just ended with the voltage that was
    applied during it, then correct with whichever readings arrived. Which periods deliver
    an ultrasonic reading is decided by the caller (the sensor model); the reading
    delivered at step ``k`` must be the ball position at step ``k - r_delay_steps``.

    A subclass implements :meth:`step` and :attr:`P`, and ends its constructor with
    :meth:`reset`.

    Parameters
    ----------
    rig : RigModel
        The linearization, its sensors, its noise and its operating point.

    Raises
    ------
    DesignError
        If ``(A, C_MEASURED)`` is not observable.
    """

    def __init__(self, rig: RigModel) -> None:
        require_observable(rig.A, C_MEASURED, "(A, C) with y = [theta, r]")
        m = multirate_model(rig)
        self._rig = rig
        self._model = m
        self._steady = periodic_kalman_gains(m)
        n, D = len(m.Phi), m.r_delay_steps
        self._layout = FusedLayout(n)
        self._i_readout = self._layout.readout
        # reset(): the augmented state of x0, the shift register extrapolated back at r_dot
        self._augment = np.zeros((n, N_STATES))
        self._augment[:N_STATES] = np.eye(N_STATES)
        self._augment[N_STATES:, I_R] = 1.0
        self._augment[N_STATES:, I_R_DOT] = -m.dt * np.arange(1, D + 1)
        # the filter runs in absolute units on the affine model z+ = Phi z + Gamma u + offset
        z_lin = self._augment @ rig.x_lin
        self._offset = z_lin - m.Phi @ z_lin - m.Gamma * rig.u_lin
        self._current = WorkingVector(self._layout)
        self._readout_gain = np.zeros(N_STATES)
        self._correction: PredictionCorrection | None = None
        self._predict_next = False

    @property
    def rig(self) -> RigModel:
        """The linear model, sensors, noise and operating point the filter is built on."""
        return self._rig

    @property
    def model(self) -> MultiRateModel:
        """The augmented discrete model the filter runs on."""
        return self._model

    @property
    def steady_state(self) -> PeriodicKalmanGains:
        """The periodic steady-state gains and covariances of this filter."""
        return self._steady

    @property
    def layout(self) -> FusedLayout:
        """The layout of the filter's working vector (and of its fused tables)."""
        return self._layout

    @property
    def offset(self) -> NDArray[np.float64]:
        """Affine term of ``z+ = Phi z + Gamma u + offset`` in absolute units (a copy).

        ``z_lin - Phi z_lin - Gamma u_lin``, with ``z_lin`` the augmented operating point;
        zero when ``x_lin`` and ``u_lin`` are.
        """
        return self._offset.copy()

    @property
    def x_hat(self) -> NDArray[np.float64]:
        """Current absolute estimate of ``[theta, theta_dot, r, r_dot]``, SI units (a copy)."""
        return self._current.x.copy()

    @property
    def readout(self) -> float:
        """``gain . x_hat`` for the gain of :meth:`set_readout` (0 without one)."""
        return self._current.vector.item(self._i_readout)

    @property
    @abstractmethod
    def P(self) -> NDArray[np.float64]:
        """Current error covariance of the 4 physical states, SI units squared (a copy)."""

    def set_readout(self, gain: ArrayLike) -> None:
        """Have every update also compute ``gain . x_hat``, read as :attr:`readout`.

        A state-feedback law needs only this product of the estimate; on fixed gains it
        comes free, as one more row of each period's matrix.

        Parameters
        ----------
        gain : array_like, shape (4,)
            Weights of ``[theta, theta_dot, r, r_dot]`` (e.g. a feedback gain K, in V/rad,
            V s/rad, V/m, V s/m).

        Raises
        ------
        DesignError
            If ``gain`` is not a finite vector of 4.
        """
        self._readout_gain = finite_array(gain, "gain", (N_STATES,))
        self._set_readout_slot()

    def set_prediction_correction(self, correction: PredictionCorrection | None) -> None:
        """Add, to every prediction, what the linear model misses (an extended prediction).

        Each prediction then adds ``correction(x_hat, u_prev)``, the state increment over
        one period of the nonlinear model less the linear one's, evaluated at the estimate
        the period starts from. The gains stay the linear model's (a constant-gain
        extended Kalman filter). ``None`` removes it.

        Parameters
        ----------
        correction : callable or None
            ``(x_hat, u) -> delta``, shapes (4,) and (4,), SI units.
        """
        self._correction = correction

    def _set_readout_slot(self) -> None:
        current = self._current
        current.vector[self._i_readout] = self._readout_gain @ current.x

    def reset(self, x0: ArrayLike) -> None:
        """Restart the filter from the absolute estimate ``x0``, SI units.

        ``x0`` describes the state at the instant of the next :meth:`update`, which
        therefore only corrects (it does not predict). The ultrasonic shift register is
        filled by extrapolating ``r`` back at the constant speed ``x0[3]``.

        Parameters
        ----------
        x0 : array_like, shape (4,)
            Absolute state estimate ``[theta, theta_dot, r, r_dot]``, SI units.

        Raises
        ------
        DesignError
            If ``x0`` is not a finite vector of 4.
        """
        self._current.z[:] = self._augment @ state_vector(x0, "x0")
        self._predict_next = False
        self._set_readout_slot()

    def update(
        self, u_prev: float, y_theta: float | None, y_r: float | None
    ) -> NDArray[np.float64]:
        """Advance one period, correct with this period's readings, return :attr:`x_hat`.

        See :meth:`step`, which does the same without building the estimate's array.

        Parameters
        ----------
        u_prev : float
            Voltage applied over the period just ended, V.
        y_theta : float or None
            Encoder reading taken now, rad, or ``None``.
        y_r : float or None
            Ultrasonic reading delivered now, m, or ``None``.

        Returns
        -------
        ndarray, shape (4,)
            The absolute estimate after the update, SI units.
        """
        self.step(u_prev, y_theta, y_r)
        return self.x_hat

    @abstractmethod
    def step(self, u_prev: float, y_theta: float | None, y_r: float | None) -> None:
        """Advance one period and correct with this period's readings.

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

        Raises
        ------
        DesignError
            If a value given is not a finite number.
        """

    @staticmethod
    def _checked_inputs(
        u_prev: float, y_theta: float | None, y_r: float | None
    ) -> tuple[float, float | None, float | None]:
        """Return the inputs of :meth:`step` as floats, or raise if one is not finite.

        A filter whose step must be cheap may first screen them itself with
        ``math.isfinite`` and call this only when the screen fails.
        """
        return (
            finite_scalar(u_prev, "u_prev"),
            optional_measurement(y_theta, "y_theta"),
            optional_measurement(y_r, "y_r"),
        )
