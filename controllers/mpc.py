"""Constrained linear model-predictive control of the ball position, solved by OSQP.

Formulation
-----------
All quantities are deviations from the linearization point ``(x_lin, u_lin)`` of the
continuous model ``x' = A x + B u`` (state ``x = [theta, theta_dot, r, r_dot]`` in rad,
rad/s, m, m/s; input ``u`` = motor voltage, V), and then from a steady-state target.

* **Rate.** The MPC solves once every ``period`` (a whole multiple of the loop's control
  period, the ``dt`` of its :class:`~controllers.rig_model.RigModel`) and holds its first
  move over that period, the loop calling :meth:`LinearMpc.command` ``period / dt`` times
  per solve. The slower rate is what lets the horizon see a whole move through: the ball's
  acceleration is at most about 0.21 m/s^2 (``0.21 sin(theta)``), so a 0.6 m rest-to-rest
  move takes at least ``2 sqrt(0.6 / 0.21) = 3.4 s``; the default
  ``horizon * period = 80 * 0.05 s = 4 s`` covers it with about 400 decision variables
  (81 states, 80 moves), where the same 4 s at the 0.01 s control period would take about
  2000.
* **Model.** The exact zero-order-hold discretization at ``period``
  (:func:`~controllers.discretize.zoh`) with a constant input disturbance ``d`` (V):
  ``x+ = Ad x + Bd (u + d)``.
* **Cost.** Over each hold period, the continuous cost ``integral (x^T Q x + rho u^2) dt``
  with ``Q = diag(q)``, sampled exactly (Van Loan, :func:`~controllers.discretize.sampled_cost`):
  ``x^T Qd x + 2 x^T Nd u + Rd u^2``, on the deviations from the target; the terminal cost
  is ``x_N^T P x_N`` with ``P`` the Riccati solution of the same sampled problem
  (:func:`~controllers.lqr.design_dlqr`). The unconstrained optimum over the horizon is
  therefore the infinite-horizon sampled LQR law: with no constraint active, the first
  move is ``u_s - K (x - x_s)``.
* **Constraints** (hard, absolute values): ``|u| <= u_max`` on every move and
  ``|theta| <= theta_max`` at every predicted state ``x_1 ... x_N`` (not at the measured
  ``x_0``, which no move can change). They hold at the MPC's sample instants (to OSQP's
  tolerance); between them the gear angle can overshoot a little (0.026 rad past a
  1.3 rad limit in an aggressive 0.6 m step on the linear model).
* **When the angle bound cannot be met.** A gear already past ``theta_max``, or moving
  toward it too fast to stop in one period (on a machine that is not the model: a weaker
  motor brakes less than planned), leaves the hard problem without a solution. The MPC
  then solves the same problem with the angle bound softened: each predicted angle may
  exceed it by ``e_k`` (rad) at a cost ``theta_penalty * e_k^2``, so the plan brings the
  gear back as fast as the voltage allows and goes on tracking. Such a solve is counted.
  The hard problem is solved first every period, so a run that never meets an unreachable
  bound is the hard MPC's, bit for bit.
* **Offset-free tracking.** Each MPC period the disturbance estimate is updated from the
  one-step prediction error ``e = x - (Ad x_prev + Bd (u_prev + d))``, where ``u_prev`` is
  the average voltage the loop reports it applied over the last MPC period, by its
  least-squares projection onto ``Bd``: ``d += disturbance_gain * Bd^+ e``. The target
  ``(x_s, u_s)`` solves ``x_s = Ad x_s + Bd (u_s + d)`` with ``r_s = r_ref``. On a linear
  plant with a constant input disturbance the estimate converges to it and the ball
  settles at ``r_ref`` exactly.
* **Solver.** OSQP's sparse formulation: the predicted states and the moves are all
  decision variables, the dynamics are equality rows, the matrices are set up once in the
  constructor; each solve only updates the bound vectors and warm-starts from the previous
  plan shifted by one step (its tail extended by the LQR law). A period whose problems
  both fail (the softened one is always feasible, so only a numerical failure) is
  counted and the unconstrained LQR law from the measured state is applied, clipped: a
  feedback, where the previous plan's next move would be open loop from a state the plan
  did not foresee. A solve that reaches the iteration limit is counted and used.
"""

import math
import time

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from controllers.discretize import sampled_cost, zoh
from controllers.errors import DesignError
from controllers.lqr import LqrDesign, design_dlqr, lqr_weights
from controllers.mpc_common import (
    RHO0,
    AngleBoundedQp,
    HeldMpc,
    disturbance_gain_of,
    hold_of,
    osqp_settings,
    shifted_duals,
)
from controllers.rig_model import RigModel
from controllers.validation import (
    I_R,
    I_THETA,
    N_STATES,
    count,
    positive_scalar,
    state_vector,
)

__all__ = ["LinearMpc"]


class LinearMpc(HeldMpc):
    """Linear MPC with input and gear-angle limits and offset-free ball tracking.

    See the module's notes for the formulation.

    Parameters
    ----------
    rig : RigModel
        The continuous linearization ``(A, B)`` about ``(x_lin, u_lin)`` (e.g.
        ``x_lin = [0, 0, 0.5, 0]``) and the loop's control period ``dt``: the spacing of the
        calls to :meth:`command`, s. Its sensors and noise are not used (the MPC runs on the
        state it is given).
    q : sequence of 4 floats
        State weights of the continuous cost on ``theta, theta_dot, r, r_dot`` (1/rad^2,
        s^2/rad^2, 1/m^2, s^2/m^2), each >= 0.
    rho : float
        Voltage weight, 1/V^2 (> 0).
    period : float
        The MPC's own sampling period, s: a whole multiple of ``rig.dt``.
    horizon : int
        Number of moves predicted, >= 1; the horizon spans ``horizon * period`` s.
    u_max : float
        Voltage limit, V (> 0): ``|u| <= u_max`` on every move.
    theta_max : float
        Gear-angle limit, rad (> 0): ``|theta| <= theta_max`` at every predicted state.
    theta_penalty : float
        Weight of the squared excess over ``theta_max`` when the bound cannot be met,
        1/rad^2 (> 0; see the module's notes).
    max_iter : int
        OSQP iteration limit per solve, >= 1.
    disturbance_gain : float
        Gain of the input-disturbance update per MPC period, in [0, 1] (0 turns the
        estimate off, 1 takes the whole projected prediction error at once).
    tolerance : float
        OSQP's absolute and relative tolerances (``eps_abs = eps_rel``), > 0.
    polish : bool
        Whether OSQP polishes its solution (an extra reduced KKT solve that makes an
        accurate solution when the active set is right).

    Raises
    ------
    DesignError
        On any bad parameter (one-line message), if the sampled LQR design fails, or if the
        steady-state target equations are singular.
    """

    def __init__(
        self,
        rig: RigModel,
        *,
        q: ArrayLike,
        rho: float,
        period: float = 0.05,
        horizon: int = 80,
        u_max: float = 4.0,
        theta_max: float = 1.3,
        theta_penalty: float = 1e3,
        max_iter: int = 4000,
        disturbance_gain: float = 0.2,
        tolerance: float = 1e-4,
        polish: bool = False,
    ) -> None:
        A_, B_, dt_control = rig.A, rig.B, rig.dt
        self._x_lin, self._u_lin = rig.x_lin, rig.u_lin
        Q, R = lqr_weights(q, rho)
        period = positive_scalar(period, "period")
        hold = hold_of(period, dt_control)
        N = count(horizon, "horizon", 1)
        self._u_max = positive_scalar(u_max, "u_max")
        self._theta_max = positive_scalar(theta_max, "theta_max")
        theta_penalty = positive_scalar(theta_penalty, "theta_penalty")
        max_iter = count(max_iter, "max_iter", 1)
        gain = disturbance_gain_of(disturbance_gain)
        tolerance = positive_scalar(tolerance, "tolerance")
        if not isinstance(polish, bool | np.bool_):
            raise DesignError(f"polish must be True or False, got {polish!r}")

        self._lqr = design_dlqr(A_, B_, np.diag(Q), R[0, 0], period)
        Ad, Bd2 = zoh(A_, B_[:, None], period)
        Bd = Bd2[:, 0]
        Qd, Nd, Rd = sampled_cost(A_, B_[:, None], Q, R, period)
        self._Ad, self._Bd = Ad, Bd
        self._Acl = Ad - np.outer(Bd, self._lqr.K)
        self._Bd_pinv = Bd / float(Bd @ Bd)
        self._gain = gain
        self._period, self._hold, self._N = period, hold, N

        # Steady-state target: [x_s; u_s] = T_r (r_ref - r_lin) + T_d d, from
        # [(Ad - I) / period, Bd / period; e_r^T, 0] [x_s; u_s] = [-Bd d / period; r_ref - r_lin]
        # (the rows scaled by 1/period, which conditions them like the continuous model).
        M = np.zeros((N_STATES + 1, N_STATES + 1))
        M[:N_STATES, :N_STATES] = (Ad - np.eye(N_STATES)) / period
        M[:N_STATES, N_STATES] = Bd / period
        M[N_STATES, I_R] = 1.0
        if np.linalg.cond(M) > 1e12:
            raise DesignError(
                "the steady-state target equations are singular: no voltage holds the ball "
                "at a given r for this (A, B)"
            )
        rhs = np.zeros((N_STATES + 1, 2))
        rhs[N_STATES, 0] = 1.0
        rhs[:N_STATES, 1] = -Bd / period
        self._target_map = np.linalg.solve(M, rhs)  # columns: per m of r_ref, per V of d

        self._setup_qp(
            Qd, Nd[:, 0], float(Rd[0, 0]), theta_penalty, max_iter, tolerance, bool(polish)
        )
        self.reset(self._x_lin)

    # -- set-up -------------------------------------------------------------------------

    def _setup_qp(
        self,
        Qd: NDArray[np.float64],
        Nd: NDArray[np.float64],
        Rd: float,
        theta_penalty: float,
        max_iter: int,
        tolerance: float,
        polish: bool,
    ) -> None:
        """Build the sparse QPs in the deviations from the target, and set OSQP up on them.

        Variables ``z = [dx_0, ..., dx_N, du_0, ..., du_{N-1}]``; OSQP minimizes
        ``z^T H z / 2`` with ``H`` twice the stage and terminal weights, subject to
        ``l <= C z <= u`` with rows: the dynamics (``-dx_0 = -dx_meas``,
        ``Ad dx_k + Bd du_k - dx_{k+1} = 0``), then ``theta`` of ``dx_1 ... dx_N``, then
        ``du_0 ... du_{N-1}``. The softened problem appends the excesses
        ``e_1 ... e_N`` to ``z``, weighted ``theta_penalty``, and its angle rows bound
        ``theta_k - e_k``; its bounds are the same vectors.
        """
        n, N = N_STATES, self._N
        nx = n * (N + 1)
        self._nx, self._nz = nx, nx + N
        eye_N = sp.identity(N, format="csc")
        stage_x = sp.block_diag([sp.kron(eye_N, Qd), self._lqr.P], format="csc")
        cross = sp.kron(sp.vstack([eye_N, sp.csc_matrix((1, N))]), Nd[:, None])  # x rows, u cols
        H = sp.bmat([[stage_x, cross], [cross.T, Rd * eye_N]], format="csc")
        H = sp.triu(2.0 * H, format="csc")

        dynamics_x = sp.kron(sp.identity(N + 1), -sp.identity(n)) + sp.kron(
            sp.eye(N + 1, k=-1), self._Ad
        )
        dynamics_u = sp.kron(sp.vstack([sp.csc_matrix((1, N)), eye_N]), self._Bd[:, None])
        theta_rows = sp.csc_matrix(
            (np.ones(N), (np.arange(N), n * np.arange(1, N + 1) + I_THETA)), shape=(N, nx)
        )
        C = sp.bmat(
            [
                [dynamics_x, dynamics_u],
                [theta_rows, None],
                [None, eye_N],
            ],
            format="csc",
        )
        self._m = C.shape[0]
        self._lower = np.zeros(self._m)
        self._upper = np.zeros(self._m)
        self._qp = AngleBoundedQp(
            H,
            np.zeros(self._nz),
            C,
            self._lower,
            self._upper,
            horizon=N,
            theta_max=self._theta_max,
            theta_penalty=theta_penalty,
            settings=osqp_settings(tolerance, max_iter, polish),
        )

    # -- properties ---------------------------------------------------------------------

    @property
    def lqr(self) -> LqrDesign:
        """The sampled LQR design at :attr:`period` the terminal cost comes from."""
        return self._lqr

    @property
    def solve_times(self) -> NDArray[np.float64]:
        """Wall time of each MPC period's solve since the last reset, s (a fresh array).

        A period whose hard problem has no solution includes the softened one's solve.
        """
        return np.array(self._solve_times)

    @property
    def solve_iterations(self) -> NDArray[np.int64]:
        """OSQP's iterations in each MPC period since the last reset (a fresh array).

        A period whose hard problem has no solution adds the softened one's.
        """
        return np.array(self._solve_iterations, dtype=np.int64)

    @property
    def prediction(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The current plan: absolute predicted states and voltages, or None before any.

        Returns
        -------
        states : ndarray, shape (horizon + 1, 4)
            ``x_0 ... x_N`` (SI units) from the instant of the last solve.
        voltages : ndarray, shape (horizon,)
            The planned moves, V (the first is the one applied, unless a solve failed: then
            the plan is the previous one shifted, and the LQR law was applied).
        """
        if self._plan_x is None:
            return None
        return self._plan_x + self._x_lin, self._plan_u + self._u_lin

    # -- the loop's protocol ------------------------------------------------------------

    def reset(self, x0: ArrayLike) -> None:
        """Clear the disturbance estimate, the warm start and the counters.

        The next :meth:`command` solves.

        Parameters
        ----------
        x0 : array_like, shape (4,)
            The (absolute) state the run starts from, SI units; checked, otherwise unused.
        """
        state_vector(x0, "x0")
        self._restart(self._u_lin)  # the plan and the state: deviations from x_lin, u_lin
        # fresh solver states: OSQP's first rho and a zero start (so runs are reproducible)
        self._qp.restart(RHO0)

    def _state(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The deviation from the linearization point."""
        return x - self._x_lin

    def _update_disturbance(self, x: NDArray[np.float64], u_prev: float) -> None:
        """``d += gain Bd^+ e``, ``e`` the one-step prediction error of deviation ``x``."""
        u_prev = u_prev - self._u_lin
        e = x - (self._Ad @ self._x_prev + self._Bd * (u_prev + self._d))
        self._d += self._gain * float(self._Bd_pinv @ e)

    def diagnostics(self) -> dict[str, float]:
        """Return the solver's statistics since the last reset (JSON-ready).

        Returns
        -------
        dict
            ``mpc_solves`` (int: the MPC periods solved), ``mpc_iteration_limit_share``
            (the fraction of them whose plan reached ``max_iter``, 0 if none ran),
            ``mpc_softened_solves`` (int: those whose hard problem had no solution and whose
            plan is the softened problem's) and ``mpc_failed_solves`` (int: those where
            both failed and the LQR law was applied).
        """
        solves = len(self._solve_times)
        return {
            "mpc_solves": solves,
            "mpc_iteration_limit_share": self._limit_hits / solves if solves else 0.0,
            "mpc_softened_solves": self._softened,
            "mpc_failed_solves": self._failures,
        }

    # -- one solve ----------------------------------------------------------------------

    def _solve(self, x: NDArray[np.float64], r_ref: float) -> float:
        """Solve the QP from the deviation state ``x`` and return the first move, V."""
        n, N, nx = N_STATES, self._N, self._nx
        target = self._target_map @ np.array([r_ref - self._x_lin[I_R], self._d])
        x_s, u_s = target[:n], float(target[n])
        dx0 = x - x_s

        lower, upper = self._lower, self._upper
        lower[:n] = -dx0
        upper[:n] = -dx0
        theta_offset = self._x_lin[I_THETA] + x_s[I_THETA]
        lower[nx : nx + N] = -self._theta_max - theta_offset
        upper[nx : nx + N] = self._theta_max - theta_offset
        lower[nx + N :] = -self._u_max - self._u_lin - u_s
        upper[nx + N :] = self._u_max - self._u_lin - u_s
        self._qp.update(l=lower, u=upper)

        shifted = self._shifted_plan(x, x_s, u_s)
        z0 = None
        if shifted is not None:
            plan_x, plan_u = shifted
            z0 = np.concatenate([(plan_x - x_s).ravel(), plan_u - u_s])

        start = time.perf_counter()
        result, iterations, softened = self._qp.solve(z0, self._shifted_duals(), theta_offset)
        self._softened += softened
        self._solve_times.append(time.perf_counter() - start)
        self._solve_iterations.append(iterations)
        if self._qp.reached_limit(result):
            self._limit_hits += 1

        if self._qp.solved(result):
            z = result.x
            self._plan_x = z[:nx].reshape(N + 1, n) + x_s
            self._plan_u = z[nx : nx + N] + u_s
            self._y = np.array(result.y)
            u = self._u_lin + float(self._plan_u[0])
        else:  # feedback: the unconstrained law from the measured state
            self._failures += 1
            if shifted is not None:  # the next solve warm-starts from the shifted plan
                self._plan_x, self._plan_u = shifted
                self._y = self._shifted_duals()
            u = self._u_lin + u_s - float(self._lqr.K @ dx0)
        u = min(max(u, -self._u_max), self._u_max)
        if not math.isfinite(u):
            raise DesignError(f"the MPC voltage is not finite for x = {(x + self._x_lin).tolist()}")
        return u

    def _shifted_plan(
        self, x: NDArray[np.float64], x_s: NDArray[np.float64], u_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The last plan advanced one MPC period, its tail extended by the LQR law.

        In deviations from the linearization point; the first state is the measured ``x``.
        ``None`` before the first plan.
        """
        if self._plan_x is None or self._plan_u is None:
            return None
        plan_x = np.empty_like(self._plan_x)
        plan_u = np.empty_like(self._plan_u)
        plan_x[:-1] = self._plan_x[1:]
        plan_u[:-1] = self._plan_u[1:]
        last = self._plan_x[-1] - x_s
        plan_u[-1] = u_s - float(self._lqr.K @ last)
        plan_x[-1] = x_s + self._Acl @ last
        plan_x[0] = x
        return plan_x, plan_u

    def _shifted_duals(self) -> NDArray[np.float64]:
        """The last solve's dual variables advanced one step (zeros appended)."""
        return shifted_duals(self._y, self._m, self._N)
