"""The benchmark's results: a step, a case, a controller and a scoreboard, and their JSON.

Every number is computed from the runs, but the solve times, which are measured; a number
that is not finite (a step that never settles, a case a submission did not finish) is None
in JSON. The scoreboard's JSON is a leaderboard: the rig, its failure rule, the trajectory's
seed and hash, the limits, and per controller its scores and the reason of each failed case.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bbmujoco.analysis.benchmark.isolation import Limits
from bbmujoco.analysis.metrics import REPORT_RULE, FailureRule

__all__ = [
    "Bound",
    "CaseScore",
    "ControllerScore",
    "Scoreboard",
    "StepScore",
    "json_number",
    "oracle_json",
    "ratios",
]


def json_number(value: float) -> float | None:
    """A float for JSON: None for NaN or infinity (a step that never settles)."""
    return float(value) if math.isfinite(value) else None


@dataclass(frozen=True)
class StepScore:
    """One step of a case, measured (see :class:`~bbmujoco.analysis.metrics.StepMetrics`).

    Attributes
    ----------
    case : str
        The case's name.
    t, r_from, r_to : float
        When the reference stepped (s), from and to where (m).
    settling_time, settling_time_own : float
        Settling against the reference and against the run's own final value, s (``inf``:
        never).
    bound : float
        The time-optimal rest-to-rest time of the step, s: no controller settles sooner.
    overshoot : float
        Percent of the step's size.
    final_value : float
        Mean ball position over the step's last
        :data:`~bbmujoco.analysis.metrics.STEADY_WINDOW` s, m.
    """

    case: str
    t: float
    r_from: float
    r_to: float
    settling_time: float
    settling_time_own: float
    bound: float
    overshoot: float
    final_value: float

    @property
    def settling_ratio(self) -> float:
        """The settling time over its bound (1: time-optimal; inf: it never settles)."""
        return self.settling_time / self.bound

    def to_json(self) -> dict[str, Any]:
        """JSON-ready: a settling time that never came is None."""
        return asdict(self) | {
            "settling_time": json_number(self.settling_time),
            "settling_time_own": json_number(self.settling_time_own),
        }


@dataclass(frozen=True)
class CaseScore:
    """One controller on one case (see :class:`~bbmujoco.analysis.metrics.RunMetrics`).

    ``solve_times`` are the ``command()`` durations of every period, s (not compared:
    they are measured, not computed). ``reason`` says why the case failed (the rig's rule it
    broke, or what the submission did wrong), None if it did not; ``misses`` counts the
    ``command()`` calls over the period limit (a submission's; 0 for a built-in). A case
    the submission did not finish (:meth:`aborted`) has no J: NaN.
    """

    case: str
    noise: float
    J: float
    ss_error: float
    iae: float
    max_voltage: float
    max_theta: float
    failed: bool
    bounded: bool
    steps: tuple[StepScore, ...]
    diagnostics: dict[str, float]
    solve_times: NDArray[np.float64] = field(repr=False, compare=False)
    reason: str | None = None
    misses: int = 0

    @classmethod
    def aborted(
        cls,
        case: str,
        noise: float,
        reason: str,
        solve_times: Sequence[float] = (),
        misses: int = 0,
    ) -> CaseScore:
        """A case the submission did not finish, for ``reason``: failed, with no numbers."""
        nan = math.nan
        times = np.array(solve_times, dtype=float)
        return cls(case, noise, nan, nan, nan, nan, nan, True, False, (), {}, times, reason, misses)

    @property
    def finished(self) -> bool:
        """Whether the run went to its end (J is a number)."""
        return not math.isnan(self.J)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready, the solve times as median and 99th percentile in ms."""
        median, p99 = _percentiles_ms(self.solve_times)
        return {
            "case": self.case,
            "noise": self.noise,
            "J": json_number(self.J),
            "ss_error": json_number(self.ss_error),
            "iae": json_number(self.iae),
            "max_voltage": json_number(self.max_voltage),
            "max_theta": json_number(self.max_theta),
            "failed": self.failed,
            "reason": self.reason,
            "deadline_misses": self.misses,
            "bounded": self.bounded,
            "steps": [s.to_json() for s in self.steps],
            "diagnostics": self.diagnostics,
            "solve_ms_median": json_number(median),
            "solve_ms_p99": json_number(p99),
        }


def _percentiles_ms(times: NDArray[np.float64]) -> tuple[float, float]:
    """Median and 99th percentile of ``times`` (s), in ms (NaN if none)."""
    if not times.size:
        return math.nan, math.nan
    median, p99 = np.percentile(times, [50.0, 99.0])
    return 1e3 * float(median), 1e3 * float(p99)


def _mean_J(cases: Sequence[CaseScore]) -> float:
    return float(np.mean([c.J for c in cases])) if cases else math.nan


@dataclass(frozen=True)
class ControllerScore:
    """One controller over the cases it ran: a row of the scoreboard.

    Attributes
    ----------
    spec : str
        The controller as named (a built-in or ``module:Class``).
    estimator : str or None
        A built-in's estimator (``"true"``, ``"kalman"``); None for a user's class.
    cases : tuple of CaseScore
        Each case, in the suite's order.
    """

    spec: str
    estimator: str | None
    cases: tuple[CaseScore, ...]

    @property
    def J(self) -> float:
        """Mean J over every case (NaN if a case did not finish)."""
        return _mean_J(self.cases)

    @property
    def finished(self) -> bool:
        """Whether every case went to its end (the mean J is a number)."""
        return all(c.finished for c in self.cases)

    @property
    def J_quiet(self) -> float:
        """Mean J over the cases without motor noise (NaN if none ran)."""
        return _mean_J([c for c in self.cases if c.noise == 0])

    @property
    def J_noisy(self) -> float:
        """Mean J over the cases with motor noise (NaN if none ran)."""
        return _mean_J([c for c in self.cases if c.noise > 0])

    @property
    def steps(self) -> tuple[StepScore, ...]:
        """Every step of every case (the step cases' and the square waves' edges)."""
        return tuple(s for c in self.cases for s in c.steps)

    @property
    def worst_overshoot(self) -> float:
        """Largest overshoot over every step, % (NaN if no step ran)."""
        return max((s.overshoot for s in self.steps), default=math.nan)

    @property
    def worst_settling_ratio(self) -> float:
        """Largest settling time over its bound over every step (NaN if no step ran)."""
        return max((s.settling_ratio for s in self.steps), default=math.nan)

    @property
    def worst_ss_error(self) -> float:
        """Largest |steady-state error| over the cases that end at rest, m (NaN if none ran).

        The sine has no steady state (:attr:`~bbmujoco.analysis.benchmark.suite.Case.steady`:
        a case with steps).
        """
        return max((abs(c.ss_error) for c in self.cases if c.steps), default=math.nan)

    @property
    def max_voltage(self) -> float:
        """Largest |u| over the cases that finished, V (NaN if none did)."""
        return max((c.max_voltage for c in self.cases if c.finished), default=math.nan)

    @property
    def max_theta(self) -> float:
        """Largest |theta| over the cases that finished, rad (NaN if none did)."""
        return max((c.max_theta for c in self.cases if c.finished), default=math.nan)

    @property
    def bounded(self) -> bool:
        """Bounded in every case."""
        return all(c.bounded for c in self.cases)

    @property
    def failures(self) -> int:
        """How many cases failed (J's penalty: the rig's failure rule; or not finished)."""
        return sum(c.failed for c in self.cases)

    @property
    def reasons(self) -> dict[str, str]:
        """Why each failed case failed, by case name."""
        return {c.case: c.reason for c in self.cases if c.reason is not None}

    @property
    def misses(self) -> int:
        """Deadline misses over every case."""
        return sum(c.misses for c in self.cases)

    @property
    def solve_ms(self) -> tuple[float, float]:
        """Median and 99th percentile of ``command()``'s time over every period, ms."""
        return _percentiles_ms(np.concatenate([c.solve_times for c in self.cases]))

    @property
    def diagnostics(self) -> dict[str, float]:
        """Each diagnostic the controller reported: its largest value over the cases."""
        keys = sorted({k for c in self.cases for k in c.diagnostics})
        return {k: max(c.diagnostics[k] for c in self.cases if k in c.diagnostics) for k in keys}

    def to_json(self) -> dict[str, Any]:
        """JSON-ready summary and cases; a number that is not finite becomes None."""
        median, p99 = self.solve_ms
        return {
            "controller": self.spec,
            "estimator": self.estimator,
            "J": json_number(self.J),
            "J_quiet": json_number(self.J_quiet),
            "J_noisy": json_number(self.J_noisy),
            "steps": [s.to_json() for s in self.steps],
            "worst_overshoot": json_number(self.worst_overshoot),
            "worst_ss_error": json_number(self.worst_ss_error),
            "max_voltage": json_number(self.max_voltage),
            "max_theta": json_number(self.max_theta),
            "bounded": self.bounded,
            "failures": self.failures,
            "reasons": self.reasons,
            "deadline_misses": self.misses,
            "solve_ms_median": json_number(median),
            "solve_ms_p99": json_number(p99),
            "diagnostics": self.diagnostics,
            "cases": [c.to_json() for c in self.cases],
        }


@dataclass(frozen=True)
class Scoreboard:
    """The scores of several controllers on the same cases, one row per controller.

    Attributes
    ----------
    rows : tuple of ControllerScore
        One per controller, in the order given.
    cases : tuple of str
        The cases' names, in the order they ran.
    rig : str
        The rig preset.
    rule : FailureRule
        Its failure rule.
    limits : Limits
        The limits the submissions ran under.
    trajectory : dict or None
        The hidden trajectory's record (name, seed, sha256, duration), if one ran.
    """

    rows: tuple[ControllerScore, ...]
    cases: tuple[str, ...]
    rig: str = "report"
    rule: FailureRule = REPORT_RULE
    limits: Limits = field(default_factory=Limits)
    trajectory: dict[str, Any] | None = None

    def ranking(self) -> list[ControllerScore]:
        """The rows by J, lowest first; those without a J (a case not finished) last."""
        return sorted(self.rows, key=lambda r: (not r.finished, r.J if r.finished else 0.0))

    def to_json(self) -> dict[str, Any]:
        """The leaderboard: rig, rule, trajectory, limits, the ranking by J, then every row."""
        leaderboard = [
            {
                "rank": rank,
                "controller": row.spec,
                "estimator": row.estimator,
                "rig": self.rig,
                "trajectory": self.trajectory,
                "J": json_number(row.J),
                "failures": row.failures,
                "deadline_misses": row.misses,
                "reasons": row.reasons,
            }
            for rank, row in enumerate(self.ranking(), start=1)
        ]
        return {
            "rig": self.rig,
            "rule": {
                "angle": self.rule.angle,
                "r_low": json_number(self.rule.r_low),
                "r_high": json_number(self.rule.r_high),
            },
            "trajectory": self.trajectory,
            "limits": {  # no limit (inf) as null
                k: None if v is None or math.isinf(v) else v
                for k, v in asdict(self.limits).items()
            },
            "cases": list(self.cases),
            "leaderboard": leaderboard,
            "controllers": [r.to_json() for r in self.rows],
        }


@dataclass(frozen=True)
class Bound:
    """The oracle on one case of a board (:mod:`bbmujoco.analysis.oracle`).

    Attributes
    ----------
    case : str
        The case's name.
    J_model : float
        The optimum's J on the model: the bound the ratios divide by.
    J_mujoco : float
        The optimum's J replayed on MuJoCo (:func:`~bbmujoco.analysis.oracle.replay`).
    floor : float
        The acceleration floor (:func:`~bbmujoco.analysis.oracle.acceleration_floor`).
    solve_time : float
        IPOPT's wall time, s (measured).
    iterations : int
        IPOPT's iterations.
    status : str
        IPOPT's return status.
    """

    case: str
    J_model: float
    J_mujoco: float
    floor: float
    solve_time: float
    iterations: int
    status: str


def ratios(row: ControllerScore, bounds: Sequence[Bound]) -> dict[str, float]:
    """J / J_oracle of ``row`` on each case of ``bounds``; ``"mean"``: mean J / mean J_oracle.

    A case the row did not finish is NaN (and so is the mean).
    """
    J = {c.case: c.J for c in row.cases}
    out = {b.case: J[b.case] / b.J_model for b in bounds}
    mean_oracle = float(np.mean([b.J_model for b in bounds]))
    return out | {"mean": float(np.mean([J[b.case] for b in bounds])) / mean_oracle}


def oracle_json(board: Scoreboard, bounds: Sequence[Bound]) -> dict[str, Any]:
    """The leaderboard's ``"oracle"`` section: each case's bound, each controller's ratios."""
    return {
        "cases": [asdict(b) for b in bounds],
        "ratios": [
            {"controller": row.spec, "estimator": row.estimator}
            | {k: json_number(v) for k, v in ratios(row, bounds).items()}
            for row in board.rows
        ],
    }
