"""The interface a simulation loop uses to drive any controller, once per control period."""

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


class Observation(NamedTuple):
    """What the loop hands a controller at one control instant (immutable).

    A named tuple rather than a dataclass: the loop builds one every control period, and
    a tuple costs a fraction of a frozen dataclass's construction.

    Attributes
    ----------
    state : ndarray, shape (4,) or None
        True state ``[theta, theta_dot, r, r_dot]`` (SI units), if the loop knows it (a
        simulation does; a rig does not). Full-state feedback needs it.
    theta : float or None
        Encoder reading taken at this instant, rad, or ``None``.
    r : float or None
        Ultrasonic reading delivered at this instant (already delayed by the sensor), m, or
        ``None`` if none arrived.
    """

    state: NDArray[np.float64] | None = None
    theta: float | None = None
    r: float | None = None


class Controller(ABC):
    """A discrete controller called once per control period.

    Loop protocol: call :meth:`reset` before a run; then at each control instant ``t_k``
    call :meth:`command` with the instant's :class:`Observation`, the ball reference and the
    voltage actually applied over the period just ended (after any saturation), and hold the
    returned voltage (before saturation, which the loop applies) until ``t_{k+1}``.
    """

    @abstractmethod
    def reset(self, x0: ArrayLike) -> None:
        """Prepare for a run starting from the (absolute) state ``x0``, SI units."""

    @abstractmethod
    def command(self, observation: Observation, r_ref: float, u_applied_prev: float) -> float:
        """Return the motor voltage to hold over the coming period, V.

        Parameters
        ----------
        observation : Observation
            What is known at this instant.
        r_ref : float
            Ball-position reference, m.
        u_applied_prev : float
            Voltage applied over the period just ended, V.
        """
