"""Plants behind one small interface: reset to a minimal state, hold a voltage, read the state.

* :class:`MujocoPlant`: the MJCF machine stepped by MuJoCo.
* :class:`AnalyticPlant`: the seed's ODE (:mod:`bbmujoco.analytic`), fixed-step RK4.

The simulation loop, the controllers and the plots never know which one they drive.
"""

from __future__ import annotations

import functools
import math
from typing import Protocol

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco import analytic
from bbmujoco.errors import SimulationDiverged
from bbmujoco.kinematics import KINEMATICS
from bbmujoco.model import load_model
from bbmujoco.params import BallBeamParams
from bbmujoco.state import StateMap
from controllers.discretize import zoh

MODELS = ("mujoco", "ode")  # nonlinear plants; "linear" is built about a trim of one of them


class Plant(Protocol):
    """What the simulation loop needs of a plant."""

    params: BallBeamParams
    #: integration (physics) step, s
    timestep: float

    def reset(self, x0: ArrayLike, voltage: float = 0.0) -> None:
        """Put the plant in minimal state ``x0`` at time 0."""

    def advance(self, voltage: float, nsteps: int) -> None:
        """Hold ``voltage`` (V) over ``nsteps`` integration steps."""

    def state(self) -> NDArray[np.float64]:
        """The minimal state ``[theta, theta_dot, r, r_dot]``."""

    @property
    def time(self) -> float:
        """Simulated time since the last reset, s."""


class MujocoPlant:
    """The MuJoCo model of the machine.

    Parameters
    ----------
    params : BallBeamParams
        Parameters applied to the MJCF.
    motor : {"callback", "native"}
        Our callback actuator (default) or MuJoCo's native ``dcmotor``.
    timestep : float
        Physics step, s.
    """

    def __init__(
        self, params: BallBeamParams, motor: str = "callback", timestep: float = 0.001
    ) -> None:
        self.params = params
        self.motor = motor
        self.timestep = timestep
        self.model = load_model(params, motor=motor, timestep=timestep)
        self.data = mujoco.MjData(self.model)
        self.map = StateMap(self.model, params)
        self._ctrl = self.data.ctrl  # mjData's fixed buffers: views that stay valid
        self._step = functools.partial(mujoco.mj_step, self.model, self.data)
        self._warnings = self.data.warning.number  # a live view of MuJoCo's warning counts
        self._no_warnings = bytes(self._warnings.nbytes)
        self.max_loop_gap = 0.0  # m, the largest loop-closure error read since the reset

    def reset(self, x0: ArrayLike, voltage: float = 0.0) -> None:
        """Set the minimal state (closed loop, ball at contact equilibrium) at t = 0."""
        self.map.set(self.data, x0, voltage)
        self.data.time = 0.0
        self.max_loop_gap = self.loop_gap()

    def advance(self, voltage: float, nsteps: int) -> None:
        """Hold ``voltage`` over ``nsteps`` physics steps (one C call)."""
        self._ctrl[0] = voltage
        self._step(nsteps)

    def check(self) -> None:
        """Raise :class:`SimulationDiverged` on any MuJoCo warning or non-finite state."""
        counts = self._warnings
        if counts.tobytes() != self._no_warnings:  # a fraction of counts.any()'s cost
            i = int(np.flatnonzero(counts)[0])
            name, count = mujoco.mjtWarning(i).name, int(counts[i])
            raise SimulationDiverged(f"MuJoCo warned {name} ({count}x) at t={self.data.time:.3f} s")

    def state(self) -> NDArray[np.float64]:
        """The minimal state read back from qpos/qvel; raises if MuJoCo warned since reset.

        Each read is also a health check, once per control period rather than after every
        physics chunk (the loop's cheapest place for it): MuJoCo's warnings, and the loop
        closure, whose largest error since the reset is kept in :attr:`max_loop_gap` (m).
        """
        self.check()
        gap = self.loop_gap()
        if gap > self.max_loop_gap:
            self.max_loop_gap = gap
        return self.map.get(self.data)

    def loop_gap(self) -> float:
        """Current loop-closure error, m."""
        return self.map.loop_gap(self.data)

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return float(self.data.time)


class AnalyticPlant:
    """The seed's ODE integrated by fixed-step fourth-order Runge-Kutta.

    Parameters
    ----------
    params : BallBeamParams
        Parameters.
    kinematics : {"closed-form", "exact"}
        The seed's closed-form linkage (default, reproduces its tables) or the exact one.
    timestep : float
        Integration step, s.
    """

    def __init__(
        self, params: BallBeamParams, kinematics: str = "closed-form", timestep: float = 0.001
    ) -> None:
        if kinematics not in KINEMATICS:
            raise ValueError(f"kinematics must be one of {', '.join(KINEMATICS)}")
        self.params = params
        self.kinematics = kinematics
        self.timestep = timestep
        self._x = np.zeros(4)
        self._steps = 0

    def reset(self, x0: ArrayLike, voltage: float = 0.0) -> None:
        """Set the state at t = 0 (``voltage`` is unused: the ODE has no actuator state)."""
        self._x = np.asarray(x0, dtype=float).copy()
        self._steps = 0

    def _f(self, x: NDArray[np.float64], voltage: float) -> NDArray[np.float64]:
        return analytic.derivatives(self.params, x, voltage, self.kinematics)

    def advance(self, voltage: float, nsteps: int) -> None:
        """Integrate ``nsteps`` RK4 steps at constant ``voltage``."""
        with np.errstate(over="ignore", invalid="ignore"):  # divergence is checked below
            x = analytic.rk4(lambda s: self._f(s, voltage), self._x, self.timestep, nsteps)
        if not np.all(np.isfinite(x)):
            raise SimulationDiverged(f"the analytic model diverged at t={self.time:.3f} s")
        self._x = x
        self._steps += nsteps

    def state(self) -> NDArray[np.float64]:
        """The current state (a copy)."""
        return self._x.copy()

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self._steps * self.timestep


class LinearPlant:
    """The linear model x_dot = A (x - x0) + B (u - u0), stepped by its exact ZOH transition.

    Parameters
    ----------
    params : BallBeamParams
        Parameters (for the beam length in ball-off checks).
    A, B : array_like
        Continuous-time matrices (4x4, 4x1) in minimal coordinates.
    x0, u0 : array_like, float
        The operating point (state and voltage).
    timestep : float
        Step, s; the transition over ``nsteps`` steps is computed once per step count.
    """

    def __init__(
        self,
        params: BallBeamParams,
        A: ArrayLike,
        B: ArrayLike,
        x0: ArrayLike,
        u0: float,
        timestep: float = 0.001,
    ) -> None:
        self.params = params
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float).reshape(4, 1)
        self.x_lin = np.asarray(x0, dtype=float)
        self.u_lin = float(u0)
        self.timestep = timestep
        self._transitions: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self._dx = np.zeros(4)
        self._steps = 0

    def reset(self, x0: ArrayLike, voltage: float = 0.0) -> None:
        """Set the state at t = 0."""
        self._dx = np.asarray(x0, dtype=float) - self.x_lin
        self._steps = 0

    def advance(self, voltage: float, nsteps: int) -> None:
        """Hold ``voltage`` over ``nsteps`` steps (exact for the linear model)."""
        if nsteps not in self._transitions:
            self._transitions[nsteps] = zoh(self.A, self.B, nsteps * self.timestep)
        Ad, Bd = self._transitions[nsteps]
        self._dx = Ad @ self._dx + Bd[:, 0] * (voltage - self.u_lin)
        self._steps += nsteps

    def state(self) -> NDArray[np.float64]:
        """The current state (absolute, not the deviation)."""
        return self.x_lin + self._dx

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self._steps * self.timestep


def make_plant(
    model: str,
    params: BallBeamParams,
    *,
    timestep: float = 0.001,
    motor: str = "callback",
    kinematics: str = "closed-form",
) -> Plant:
    """Build the plant named ``model`` ("mujoco" or "ode")."""
    if model == "mujoco":
        return MujocoPlant(params, motor=motor, timestep=timestep)
    if model == "ode":
        return AnalyticPlant(params, kinematics=kinematics, timestep=timestep)
    raise ValueError(f"model must be one of {', '.join(MODELS)}, got {model!r}")


def steps_per(period: float, timestep: float) -> int:
    """Whole integration steps in ``period``; raise if the period is not a multiple of the step."""
    n = round(period / timestep)
    if n < 1 or not math.isclose(n * timestep, period, rel_tol=1e-9):
        raise ValueError(f"period {period} s is not a whole number of {timestep} s steps")
    return n
