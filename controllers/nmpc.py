"""Nonlinear model-predictive control by real-time iterations (SQP-RTI) on OSQP.

The nonlinear counterpart of :class:`~controllers.mpc.LinearMpc`: the same rate and hold,
the same sampled cost, terminal cost, hard limits and input-disturbance estimate, but the
prediction is a nonlinear model's, given as a CasADi function of the continuous dynamics.

Formulation
-----------
State ``x = [theta, theta_dot, r, r_dot]`` (rad, rad/s, m, m/s), input ``u`` = motor
voltage (V), absolute values (no linearization point).

* **Model.** ``x' = f(x, u + d)``, ``f`` the CasADi function given (on the rig, the
  oracle's Lagrangian model of the exact machine, :mod:`bbmujoco.machine.symbolic`), with
  a constant input disturbance ``d`` (V). One MPC period of it, the input held, is
  ``substeps`` classical Runge-Kutta steps (CasADi's ``simpleRK``):
  ``x+ = F(x, u + d)``, integrated with its variational equations, which give its exact
  Jacobians ``A = dF/dx``, ``B = dF/du`` (:func:`period_model`).
* **Rate.** As the linear MPC's: one solve every ``period`` (a whole multiple of the
  loop's control period ``dt``), its first move held over the period.
* **Target.** The steady state ``(x_s, u_s)`` with ``r_s = r_ref``, ``theta_dot = r_dot
  = 0`` and ``f(x_s, u_s + d) = 0``, by Newton's method (CasADi's ``rootfinder``) from the
  last target.
* **Cost.** The continuous cost ``integral ((x - x_s)^T Q (x - x_s) + rho (u - u_s)^2) dt``
  sampled exactly on the linearization at the steady state at ``r_lin`` (Van Loan,
  :func:`~controllers.discretize.sampled_cost`), and the terminal cost ``(x_N - x_s)^T P
  (x_N - x_s)``, ``P`` the Riccati solution of the same sampled problem
  (:func:`~controllers.lqr.design_dlqr`, whose law also extends the shifted plan): there,
  with no constraint active, the first move is that sampled LQR's, as the linear MPC's is
  at its point. The weights are set once: the horizon, not the terminal cost, carries a
  move.
* **Constraints** (hard): ``|u_k| <= u_max`` on every move, ``|theta_k| <= theta_max`` at
  every predicted state ``x_1 ... x_N``, at the MPC's sample instants.
* **When the angle bound cannot be met** (a gear already past it, or turning toward it
  too fast to stop: on a machine whose drive is weaker or stronger than the model's), the
  QP has no solution; it is solved again with the bound softened, the linear MPC's
  :class:`~controllers.mpc_common.AngleBoundedQp`: each predicted angle may exceed it by
  ``e_k`` at a cost ``theta_penalty * e_k^2``. Such a QP is counted.
* **Real-time iteration** (Diehl, Bock and Schloeder, 2005). The nonlinear program over
  ``x_0 ... x_N``, ``u_0 ... u_{N-1}`` (multiple shooting: ``x_{k+1} = F(x_k, u_k + d)``,
  ``x_0`` the measured state) is solved by sequential quadratic programming with the
  Gauss-Newton Hessian (the cost is quadratic, so it is the cost's own), but only
  ``iterations`` steps per period, one by default: each linearizes ``F`` at every node of
  the current guess (one mapped CasADi call) and solves the QP in the absolute variables,
  ``x_{k+1} = A_k x_k + B_k u_k + (F(xg_k, ug_k + d) - A_k xg_k - B_k ug_k)``, by OSQP.
  The guess is the last plan shifted by one period (its last move the LQR law about the
  target, its last state ``F`` of the one before), with the measured state as its first;
  OSQP is warm-started from it and from the shifted duals. The plan therefore improves by
  one SQP step per period while the machine moves, and with the reference at rest it
  converges to the nonlinear program's solution.
* **Offset-free tracking.** Each period ``e = x - F(x_prev, u_prev + d)`` (``u_prev`` the
  average voltage applied over the last period) and ``d += disturbance_gain * B^+ e``, the
  linear MPC's update on the nonlinear prediction.
* **Failures.** A period whose QP has no solution, softened or not, or whose guess is
  where the model has no value or gives data out of OSQP's range (far off its domain:
  the gear over, the ball off the beam; OSQP is then not called, so it prints nothing),
  is counted and applies the sampled LQR law about the target from the measured state,
  clipped (a feedback, where the last plan's next move would be open loop); the guess is
  kept as the plan. A QP that reaches the iteration limit is counted and used. The
  voltage is always finite; the disturbance estimate takes no update that is not, and
  stays within ``+-u_max`` (no move could offset more).

With ``compile=True`` the model and its Jacobian are compiled to C by CasADi's
just-in-time compiler (needs ``cc``; about a second, once per model, period and number of
steps in a process): on CasADi's virtual machine a whole iteration takes about three
times as long (39 against 13 ms at the median, N = 80, on a loaded 2-core machine).
"""

from __future__ import annotations

import functools
import math
import tempfile
import time

import casadi as ca
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from controllers.discretize import sampled_cost
from controllers.errors import DesignError
from controllers.lqr import LqrDesign, design_dlqr, lqr_weights
from controllers.mpc_common import (
    AngleBoundedQp,
    HeldMpc,
    disturbance_gain_of,
    hold_of,
    osqp,
    osqp_settings,
    shifted_duals,
)
from controllers.validation import (
    I_THETA,
    N_STATES,
    count,
    finite_scalar,
    positive_scalar,
    state_vector,
)

__all__ = ["NonlinearMpc", "period_model"]

#: The upper triangles of a stage's (state and move) and of the terminal Hessian block.
_STAGE_TRIU = np.triu_indices(N_STATES + 1)
_TERMINAL_TRIU = np.triu_indices(N_STATES)


def _check_dynamics(dynamics: object) -> ca.Function:
    """``dynamics`` if it is a CasADi function ``f(x (4), u (1)) -> x_dot (4)``."""
    if not isinstance(dynamics, ca.Function):
        raise DesignError(f"dynamics must be a casadi.Function, got {type(dynamics).__name__}")
    shapes = [dynamics.size_in(i) for i in range(dynamics.n_in())]
    out = [dynamics.size_out(i) for i in range(dynamics.n_out())]
    if shapes != [(N_STATES, 1), (1, 1)] or not out or out[0] != (N_STATES, 1):
        raise DesignError(
            f"dynamics must map x (4, 1) and u (1, 1) to x_dot (4, 1), got {shapes} -> {out}"
        )
    return dynamics


@functools.cache
def period_model(dynamics: ca.Function, period: float, substeps: int, compile: bool) -> ca.Function:
    """``F(x, u) -> (x_next, A, B)``: one held period of ``dynamics`` and its Jacobians.

    ``substeps`` classical Runge-Kutta steps (CasADi's ``simpleRK``) of the model together
    with its variational equations, ``S' = (df/dx) S + [0, df/du]`` from ``S = [I, 0]``:
    Runge-Kutta on both is the derivative of Runge-Kutta on the model, so ``A = dx_next/dx``
    and ``B = dx_next/du`` are exact. The model with its Jacobian is one function of scalar
    symbols, compiled to C (``-O0``, in the temporary folder) if ``compile``; the steps
    around it are CasADi's. Cached: the same model, period and steps share one function in
    a process.
    """
    n = N_STATES
    x, u, S = ca.SX.sym("x", n), ca.SX.sym("u"), ca.SX.sym("S", n, n + 1)
    rates = dynamics(x, u)
    J = ca.jacobian(rates, ca.vertcat(x, u))
    sensitivity = J[:, :n] @ S + ca.horzcat(ca.SX(n, n), J[:, n])
    options: dict = {}
    if compile:
        jit_options = {"flags": ["-O0"], "directory": tempfile.gettempdir() + "/"}
        options = {"jit": True, "compiler": "shell", "jit_options": jit_options}
    augmented = ca.Function(
        "variational",
        [ca.vertcat(x, ca.vec(S)), u],
        [ca.cse(ca.vertcat(rates, ca.vec(sensitivity)))],
        options,
    )
    rk = ca.simpleRK(augmented, substeps, 4)
    x, u = ca.MX.sym("x", n), ca.MX.sym("u")
    start = ca.vertcat(x, ca.vec(ca.DM.eye(n + 1)[:n, :]))
    end = rk(start, u, period)
    derivative = ca.reshape(end[n:], n, n + 1)
    return ca.Function(
        "nmpc_period",
        [x, u],
        [end[:n], derivative[:, :n], derivative[:, n]],
        ["x", "u"],
        ["x_next", "A", "B"],
    )


def _target_solver(dynamics: ca.Function) -> ca.Function:
    """Newton's method for the steady state: ``(theta, u)`` from a guess, given ``(r, d)``."""
    z, par = ca.SX.sym("z", 2), ca.SX.sym("par", 2)
    x = ca.vertcat(z[0], 0.0, par[0], 0.0)
    rates = dynamics(x, z[1] + par[1])
    residual = ca.Function("steady", [z, par], [ca.vertcat(rates[1], rates[3])])
    return ca.rootfinder("target", "newton", residual, {"error_on_fail": False})


def _in_range(values: NDArray[np.float64]) -> bool:
    """Whether QP data are finite and within the square root of OSQP's infinity.

    Beyond OSQP's infinity a bound is infinite to it (and an equality row's lower bound
    then exceeds its clipped upper one, which OSQP refuses); the factorization multiplies
    the matrix's entries, and failed on such entries. Only a model far off its domain
    gives them.
    """
    return bool(np.all(np.abs(values) < math.sqrt(osqp().constant("OSQP_INFTY"))))


class _Pattern:
    """A sparse matrix of fixed pattern whose values are set from a dense list of entries.

    ``rows``, ``cols`` list the structural entries; :meth:`csc` gives the matrix at given
    values, :meth:`data` the CSC data vector OSQP updates with.
    """

    def __init__(self, rows: NDArray, cols: NDArray, shape: tuple[int, int]) -> None:
        ids = np.arange(1, rows.size + 1, dtype=float)
        matrix = sp.csc_matrix((ids, (rows, cols)), shape=shape)
        matrix.sort_indices()
        self._order = matrix.data.astype(np.int64) - 1
        self._matrix = matrix
        self.size = rows.size

    def data(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """The CSC data at entry ``values`` (in the order of ``rows``, ``cols``)."""
        return values[self._order]

    def csc(self, values: NDArray[np.float64]) -> sp.csc_matrix:
        """The matrix at entry ``values``, all structural entries kept (zeros included)."""
        out = self._matrix.copy()
        out.data = self.data(values)
        return out


class NonlinearMpc(HeldMpc):
    """Nonlinear MPC by real-time iterations, with input and gear-angle limits.

    See the module's notes for the formulation.

    Parameters
    ----------
    dynamics : casadi.Function
        ``f(x, u) -> x_dot``: the continuous model, x of shape (4, 1) (SI units), u the
        voltage (V), x_dot of shape (4, 1).
    dt : float
        The loop's control period, s: the spacing of the calls to :meth:`command`.
    q : sequence of 4 floats
        State weights of the continuous cost (1/rad^2, s^2/rad^2, 1/m^2, s^2/m^2), >= 0.
    rho : float
        Voltage weight, 1/V^2 (> 0).
    period : float
        The MPC's own sampling period, s: a whole multiple of ``dt``.
    horizon : int
        Number of moves predicted, >= 1.
    u_max : float
        Voltage limit, V (> 0).
    theta_max : float
        Gear-angle limit, rad (> 0), at every predicted state.
    r_lin : float
        Ball position of the steady state whose linearization samples the cost and gives
        the terminal cost, m.
    theta_guess : float
        A guess of the gear angle that levels the beam, rad: the steady-state target's
        first Newton guess.
    theta_penalty : float
        Weight of the squared excess over ``theta_max`` when the bound cannot be met,
        1/rad^2 (> 0; see the module's notes).
    substeps : int
        Runge-Kutta steps per MPC period in the prediction, >= 1.
    iterations : int
        SQP iterations per solve, >= 1 (1: the real-time iteration).
    max_iter : int
        OSQP iteration limit per QP, >= 1.
    disturbance_gain : float
        Gain of the input-disturbance update per MPC period, in [0, 1].
    tolerance : float
        OSQP's absolute and relative tolerances, > 0.
    compile : bool
        Whether CasADi compiles the prediction's linearization to C (see the module).

    Raises
    ------
    DesignError
        On any bad parameter (one-line message), or if the steady state at the first
        target cannot be found.
    """

    def __init__(
        self,
        dynamics: ca.Function,
        *,
        dt: float,
        q: ArrayLike,
        rho: float,
        period: float = 0.05,
        horizon: int = 80,
        u_max: float = 4.0,
        theta_max: float = 1.0,
        r_lin: float = 0.5,
        theta_guess: float = 0.0,
        theta_penalty: float = 1e3,
        substeps: int = 1,
        iterations: int = 1,
        max_iter: int = 4000,
        disturbance_gain: float = 0.5,
        tolerance: float = 1e-4,
        compile: bool = False,
    ) -> None:
        self._f = _check_dynamics(dynamics)
        dt = positive_scalar(dt, "dt")
        Q, R = lqr_weights(q, rho)
        self._q, self._rho = tuple(np.diag(Q)), float(R[0, 0])
        self._Q, self._R = Q, R
        period = positive_scalar(period, "period")
        self._period, self._hold = period, hold_of(period, dt)
        self._N = count(horizon, "horizon", 1)
        self._u_max = positive_scalar(u_max, "u_max")
        self._theta_max = positive_scalar(theta_max, "theta_max")
        self._theta_penalty = positive_scalar(theta_penalty, "theta_penalty")
        self._theta_guess = finite_scalar(theta_guess, "theta_guess")
        substeps = count(substeps, "substeps", 1)
        self._iterations = count(iterations, "iterations", 1)
        max_iter = count(max_iter, "max_iter", 1)
        gain = disturbance_gain_of(disturbance_gain)
        self._gain = gain
        tolerance = positive_scalar(tolerance, "tolerance")
        if not isinstance(compile, bool | np.bool_):
            raise DesignError(f"compile must be True or False, got {compile!r}")

        self._F = period_model(self._f, period, substeps, bool(compile))
        self._F_map = self._F.map(self._N)
        x, u = ca.SX.sym("x", N_STATES), ca.SX.sym("u")
        self._jacobian = ca.Function(
            "jacobian", [x, u], [ca.jacobian(self._f(x, u), x), ca.jacobian(self._f(x, u), u)]
        )
        self._target_newton = _target_solver(self._f)
        self._d = 0.0
        self._steady = np.array([self._theta_guess, 0.0])
        x_lin, u_lin = self._target(finite_scalar(r_lin, "r_lin"))
        _, A, B = self._F(x_lin, u_lin)
        stage = (np.tile(np.asarray(A), (self._N, 1, 1)), np.tile(np.asarray(B).T, (self._N, 1)))
        self._setup_qp(max_iter, tolerance, self._weights(x_lin, u_lin), stage)
        self.reset([0.0, 0.0, 0.0, 0.0])

    # -- set-up -------------------------------------------------------------------------

    def _setup_qp(
        self,
        max_iter: int,
        tolerance: float,
        hessian: NDArray[np.float64],
        stage: tuple[NDArray[np.float64], NDArray[np.float64]],
    ) -> None:
        """Set OSQP up on the QP's fixed pattern, its Hessian and a linearization ``(A_k, B_k)``.

        OSQP scales the problem once, at set-up, so it is set up on representative values.

        Variables ``z = [x_0, ..., x_N, u_0, ..., u_{N-1}]`` (absolute). The Hessian: per
        stage the upper triangle of the 5x5 block of ``(x_k, u_k)``, then the terminal 4x4
        block of ``x_N``. The constraint rows: ``x_0 = x_meas``; per stage
        ``A_k x_k + B_k u_k - x_{k+1} = -c_k`` (entries A_k row-major, B_k, -I); ``theta`` of
        ``x_1 ... x_N``; ``u_0 ... u_{N-1}``.
        """
        n, N = N_STATES, self._N
        nx = n * (N + 1)
        self._nx, self._nz = nx, nx + N
        k = np.arange(N)[:, None]
        # stage k's variable j: x_k[j] for j < n, u_k for j == n
        a, b = _STAGE_TRIU
        column = lambda j: np.where(j < n, n * k + j, nx + k)  # noqa: E731
        t_a, t_b = _TERMINAL_TRIU
        self._hessian = _Pattern(
            np.concatenate([column(a).ravel(), nx - n + t_a]),
            np.concatenate([column(b).ravel(), nx - n + t_b]),
            (self._nz, self._nz),
        )
        ar, ac = np.indices((n, n)).reshape(2, -1)
        eye = np.arange(n)
        next_rows = n * (k + 1) + eye
        stage_rows = np.hstack([n * (k + 1) + ar, next_rows, next_rows])
        stage_cols = np.hstack([n * k + ac, np.broadcast_to(nx + k, (N, n)), next_rows])
        k = k.ravel()
        self._constraints = _Pattern(
            np.concatenate([eye, stage_rows.ravel(), nx + k, nx + N + k]),
            np.concatenate([eye, stage_cols.ravel(), n * (k + 1) + I_THETA, nx + k]),
            (nx + 2 * N, self._nz),
        )
        self._m = nx + 2 * N
        self._lower = np.empty(self._m)
        self._upper = np.empty(self._m)
        self._lower[nx : nx + N] = -self._theta_max
        self._upper[nx : nx + N] = self._theta_max
        self._lower[nx + N :] = -self._u_max
        self._upper[nx + N :] = self._u_max
        self._setup = (
            self._hessian.csc(hessian),
            np.zeros(self._nz),
            self._constraints.csc(self._constraint_values(*stage)),
            np.full(self._m, -np.inf),
            np.full(self._m, np.inf),
        )
        self._settings = osqp_settings(tolerance, max_iter, False)

    def _new_solver(self) -> None:
        """Fresh QPs on copies of the set-up data (OSQP works in the arrays it is given)."""
        self._qp = AngleBoundedQp(
            *(data.copy() for data in self._setup),
            horizon=self._N,
            theta_max=self._theta_max,
            theta_penalty=self._theta_penalty,
            settings=self._settings,
        )

    # -- properties ---------------------------------------------------------------------

    @property
    def lqr(self) -> LqrDesign:
        """The sampled LQR design at ``r_lin`` the cost and the terminal cost come from."""
        return self._design

    @property
    def stage_weight(self) -> NDArray[np.float64]:
        """The per-period weight of ``(x - x_s, u - u_s)``, shape (5, 5) (a fresh array)."""
        return self._W.copy()

    @property
    def target(self) -> tuple[NDArray[np.float64], float] | None:
        """The last solve's steady-state target ``(x_s, u_s)``, SI units and V; None before."""
        if self._x_s is None:
            return None
        return self._x_s.copy(), self._u_s

    @property
    def solve_times(self) -> NDArray[np.float64]:
        """Wall time of each solve (linearization and QPs) since the last reset, s."""
        return np.array(self._solve_times)

    @property
    def solve_iterations(self) -> NDArray[np.int64]:
        """OSQP's iterations of each solve since the last reset (summed over its QPs)."""
        return np.array(self._solve_iterations, dtype=np.int64)

    @property
    def prediction(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The current plan: predicted states (horizon + 1, 4) and voltages (horizon,).

        From the instant of the last solve, SI units and V; None before any solve.
        """
        if self._plan_x is None or self._plan_u is None:
            return None
        return self._plan_x.copy(), self._plan_u.copy()

    # -- the loop's protocol ------------------------------------------------------------

    def reset(self, x0: ArrayLike) -> None:
        """Clear the disturbance estimate, the plan, the target and the counters.

        Parameters
        ----------
        x0 : array_like, shape (4,)
            The state the run starts from, SI units; checked, otherwise unused.
        """
        state_vector(x0, "x0")
        self._restart(0.0)
        self._steady = np.array([self._theta_guess, 0.0])  # (theta_s, u_s): Newton's guess
        self._x_s: NDArray[np.float64] | None = None
        self._u_s = 0.0
        self._new_solver()

    def _state(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The absolute state: the NMPC has no linearization point."""
        return x

    def _update_disturbance(self, x: NDArray[np.float64], u_prev: float) -> None:
        """``d += gain B^+ e``, ``e = x - F(x_prev, u_prev + d)``, kept within ``+-u_max``."""
        predicted, _, B = self._F(self._x_prev, u_prev + self._d)
        B = np.asarray(B).ravel()
        e = x - np.asarray(predicted).ravel()
        d = self._d + self._gain * float(B @ e) / float(B @ B)
        if math.isfinite(d):  # not where the model has no value (the ball off the beam)
            self._d = min(max(d, -self._u_max), self._u_max)  # no move offsets more

    def diagnostics(self) -> dict[str, float]:
        """Return the solver's statistics since the last reset (JSON-ready).

        Returns
        -------
        dict
            ``nmpc_solves`` (int), ``nmpc_iteration_limit_share`` (the fraction of QPs that
            reached ``max_iter``), ``nmpc_softened_solves`` (int: the QPs whose hard problem
            had no solution and whose plan is the softened problem's) and
            ``nmpc_failed_solves`` (int: the periods where the LQR law was applied).
        """
        solves = len(self._solve_times)
        qps = len(self._solve_iterations)
        return {
            "nmpc_solves": solves,
            "nmpc_iteration_limit_share": self._limit_hits / qps if qps else 0.0,
            "nmpc_softened_solves": self._softened,
            "nmpc_failed_solves": self._failures,
        }

    # -- one solve ----------------------------------------------------------------------

    def _target(self, r_ref: float) -> tuple[NDArray[np.float64], float]:
        """The steady state ``(x_s, u_s)`` holding the ball at ``r_ref`` against ``d``."""
        steady = np.asarray(self._target_newton(self._steady, [r_ref, self._d])).ravel()
        x_s = np.array([steady[0], 0.0, r_ref, 0.0])
        if not np.all(np.isfinite(steady)) or not np.allclose(
            np.asarray(self._f(x_s, steady[1] + self._d)).ravel(), 0.0, atol=1e-9
        ):
            raise DesignError(f"no steady state holds the ball at r = {r_ref:g} m")
        self._steady = steady
        return x_s, float(steady[1])

    def _weights(self, x_s: NDArray[np.float64], u_s: float) -> NDArray[np.float64]:
        """The QP's Hessian entries: the sampled cost and the DLQR at the steady state given."""
        A, B = (np.asarray(M) for M in self._jacobian(x_s, u_s + self._d))
        self._design = design_dlqr(A, B.ravel(), self._q, self._rho, self._period)
        Qd, Nd, Rd = sampled_cost(A, B, self._Q, self._R, self._period)
        W = np.block([[Qd, Nd], [Nd.T, Rd]])
        self._W, self._P = W, self._design.P
        return np.concatenate(
            [np.tile(2.0 * W[_STAGE_TRIU], self._N), 2.0 * self._P[_TERMINAL_TRIU]]
        )

    def _constraint_values(self, A: NDArray[np.float64], B: NDArray[np.float64]) -> NDArray:
        """The constraint matrix's entries at the stages' ``A_k`` (N, 4, 4) and ``B_k`` (N, 4)."""
        n, N = N_STATES, self._N
        stage = np.hstack([A.reshape(N, n * n), B, -np.ones((N, n))])
        return np.concatenate([np.ones(n), stage.ravel(), np.ones(2 * N)])

    def _solve(self, x: NDArray[np.float64], r_ref: float) -> float:
        """Run the SQP iterations from the measured ``x`` and return the first move, V.

        If an iteration has no QP solution (or no QP: the model has no value at the
        guess), the move is the LQR law about the target from ``x``, and the plan is the
        guess.
        """
        start = time.perf_counter()
        n, N = N_STATES, self._N
        x_s, u_s = self._target(r_ref)
        self._x_s, self._u_s = x_s, u_s
        stage = self._W @ np.append(x_s, u_s)
        linear = -2.0 * np.concatenate([np.tile(stage[:n], N), self._P @ x_s, np.full(N, stage[n])])
        guess = self._shifted_plan(x, x_s, u_s)
        y = self._shifted_duals()
        solved = True
        for _ in range(self._iterations):
            step = self._sqp_step(x, guess, y, linear)
            if step is None:
                solved = False
                break
            guess, y = step
        plan_x, plan_u = guess
        if solved:
            u = float(plan_u[0])
        else:  # feedback: the sampled LQR law from the measured state
            self._failures += 1
            u = u_s - float(self._design.K @ (x - x_s))
        if not math.isfinite(u):  # far off the model's domain: no feedback has a value
            u = 0.0
        self._plan_x, self._plan_u, self._y = plan_x, plan_u, y
        self._solve_times.append(time.perf_counter() - start)
        return min(max(u, -self._u_max), self._u_max)

    def _sqp_step(
        self,
        x: NDArray[np.float64],
        guess: tuple[NDArray[np.float64], NDArray[np.float64]],
        y: NDArray[np.float64],
        linear: NDArray[np.float64],
    ) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]] | None:
        """One SQP step: linearize at ``guess``, solve the QP; the new plan and duals.

        None if the QP has no solution, softened or not, or if its data are out of OSQP's
        range (not finite, or beyond its infinity: the model off its domain), where OSQP
        is not called.
        """
        n, N, nx = N_STATES, self._N, self._nx
        xg, ug = guess
        ends, A, B = self._F_map(xg[:-1].T, ug[None, :] + self._d)
        ends = np.asarray(ends).T  # (N, 4)
        A = np.asarray(A).reshape(n, N, n).transpose(1, 0, 2)  # (N, 4, 4)
        B = np.asarray(B).T  # (N, 4)
        c = ends - np.einsum("kij,kj->ki", A, xg[:-1]) - B * ug[:, None]
        Ax = self._constraints.data(self._constraint_values(A, B))
        if not all(_in_range(v) for v in (xg, x, Ax, c)):
            return None
        self._lower[:n] = x
        self._upper[:n] = x
        self._lower[n:nx] = -c.ravel()
        self._upper[n:nx] = -c.ravel()
        self._qp.update(q=linear, Ax=Ax, l=self._lower, u=self._upper)
        z0 = np.concatenate([xg.ravel(), ug])
        result, iterations, softened = self._qp.solve(z0, y)
        self._softened += softened
        self._solve_iterations.append(iterations)
        if self._qp.reached_limit(result):
            self._limit_hits += 1
        if not self._qp.solved(result):
            return None
        z = result.x
        return (z[:nx].reshape(N + 1, n), z[nx : nx + N].copy()), np.array(result.y)

    def _shifted_plan(
        self, x: NDArray[np.float64], x_s: NDArray[np.float64], u_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The last plan advanced one period (its last move the LQR law), ``x`` first.

        Before the first plan, or where the last plan ends off the model's domain (a state
        it gives no value at): the measured state held, the target's voltage.
        """
        N = self._N
        if self._plan_x is None or self._plan_u is None or not np.all(np.isfinite(self._plan_x)):
            return np.tile(x, (N + 1, 1)), np.full(N, u_s)
        plan_x = np.empty_like(self._plan_x)
        plan_u = np.empty_like(self._plan_u)
        plan_x[:-1] = self._plan_x[1:]
        plan_u[:-1] = self._plan_u[1:]
        last = self._plan_x[-1]
        u_last = u_s - float(self._design.K @ (last - x_s))
        plan_u[-1] = min(max(u_last, -self._u_max), self._u_max)
        plan_x[-1] = np.asarray(self._F(last, plan_u[-1] + self._d)[0]).ravel()
        plan_x[0] = x
        return plan_x, plan_u

    def _shifted_duals(self) -> NDArray[np.float64]:
        """The last solve's dual variables advanced one step (zeros appended)."""
        return shifted_duals(self._y, self._m, self._N)
