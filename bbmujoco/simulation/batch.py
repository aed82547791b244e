"""Many copies of a plant stepped in lock step, one control period at a time.

* :class:`MujocoBatch`: ``mujoco.batch.Batch`` over the MJCF machine with the native motor
  (Python callbacks cannot run on its thread pool, and a batch refuses to run while any is
  installed, so our motor callback is suspended around its calls), on every core; results
  are bit-identical at any thread count.
* :class:`AnalyticBatch`: the report's ODE, RK4 vectorized over the copies in numpy.

Both read and write minimal states ``(nsim, 4)`` and voltages ``(nsim,)``.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import mujoco.batch
import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco.errors import SimulationDiverged
from bbmujoco.machine import analytic
from bbmujoco.machine.model import load_model
from bbmujoco.machine.motor import callbacks_suspended
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.machine.state import StateMap


class BatchPlant(Protocol):
    """What a batched loop needs of a batch of plants."""

    params: BallBeamParams
    nsim: int
    timestep: float

    def reset(self, x0: ArrayLike, voltage: ArrayLike) -> None:
        """Put every copy in state ``x0`` ((4,) or (nsim, 4)) under ``voltage``."""

    def advance(self, voltage: NDArray[np.float64], nsteps: int) -> None:
        """Hold ``voltage`` (nsim,) over ``nsteps`` steps."""

    def states(self) -> NDArray[np.float64]:
        """Minimal states, (nsim, 4)."""


class MujocoBatch:
    """``nsim`` MuJoCo machines on ``nthread`` threads (0: all cores), native motor."""

    def __init__(
        self, params: BallBeamParams, nsim: int, nthread: int = 0, timestep: float = 0.001
    ) -> None:
        self.params = params
        self.nsim = nsim
        self.timestep = timestep
        self.model = load_model(params, motor="native", timestep=timestep)
        self.batch = mujoco.batch.Batch(self.model, nsim, nthread)
        self.qpos = self.batch.bind("qpos")
        self.qvel = self.batch.bind("qvel")
        self.ctrl = self.batch.bind("ctrl")
        self.map = StateMap(self.model, params)
        self._scratch = mujoco.MjData(self.model)

    def reset(self, x0: ArrayLike, voltage: ArrayLike) -> None:
        """Set each copy through the state mapping (loop closed, ball at contact equilibrium)."""
        x0 = np.broadcast_to(np.asarray(x0, dtype=float), (self.nsim, 4))
        voltage = np.broadcast_to(np.asarray(voltage, dtype=float), (self.nsim,))
        with callbacks_suspended():
            self.batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE.value)
        cache: dict[bytes, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        for k in range(self.nsim):
            key = x0[k].tobytes() + voltage[k].tobytes()
            if key not in cache:
                self.map.set(self._scratch, x0[k], float(voltage[k]))
                cache[key] = (self._scratch.qpos.copy(), self._scratch.qvel.copy())
            self.qpos[k], self.qvel[k] = cache[key]
        self.ctrl[:, 0] = voltage
        with callbacks_suspended():
            self.batch.forward()

    def advance(self, voltage: NDArray[np.float64], nsteps: int) -> None:
        """Hold ``voltage`` over ``nsteps`` physics steps on the thread pool."""
        self.ctrl[:, 0] = voltage
        try:
            with callbacks_suspended():
                self.batch.step(nstep=nsteps)
        except ValueError as exc:
            raise SimulationDiverged(str(exc)) from None

    def states(self) -> NDArray[np.float64]:
        """Minimal states of all copies, (nsim, 4)."""
        return self.map.minimal(self.qpos, self.qvel)


class AnalyticBatch:
    """``nsim`` copies of the analytic model, RK4 at ``timestep``, vectorized."""

    def __init__(
        self,
        params: BallBeamParams,
        nsim: int,
        kinematics: str = "closed-form",
        timestep: float = 0.001,
    ) -> None:
        self.params = params
        self.nsim = nsim
        self.kinematics = kinematics
        self.timestep = timestep
        self._x = np.zeros((nsim, 4))

    def reset(self, x0: ArrayLike, voltage: ArrayLike) -> None:
        """Set every copy's state (the ODE has no actuator state)."""
        self._x = np.array(np.broadcast_to(np.asarray(x0, dtype=float), (self.nsim, 4)))

    def advance(self, voltage: NDArray[np.float64], nsteps: int) -> None:
        """Integrate ``nsteps`` RK4 steps at constant voltages."""
        v = np.asarray(voltage, dtype=float)

        def f(state: tuple) -> tuple:
            return analytic.rates(self.params, state, v, self.kinematics)

        with np.errstate(over="ignore", invalid="ignore"):  # divergence is checked below
            x = np.column_stack(analytic.rk4(f, tuple(self._x.T), self.timestep, nsteps))
        if not np.all(np.isfinite(x)):
            raise SimulationDiverged("the analytic model diverged in a batched run")
        self._x = x

    def states(self) -> NDArray[np.float64]:
        """States of all copies, (nsim, 4)."""
        return self._x.copy()


def make_batch(
    model: str,
    params: BallBeamParams,
    nsim: int,
    *,
    nthread: int = 0,
    timestep: float = 0.001,
    kinematics: str = "closed-form",
) -> BatchPlant:
    """A batch of ``model`` ("mujoco", native motor; or "ode" with ``kinematics``) plants."""
    if model == "mujoco":
        return MujocoBatch(params, nsim, nthread=nthread, timestep=timestep)
    if model == "ode":
        return AnalyticBatch(params, nsim, kinematics=kinematics, timestep=timestep)
    raise ValueError(f"model must be mujoco or ode, got {model!r}")
