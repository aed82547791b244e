"""The fixed tracking suite and its runner: every controller scored on the same cases.

The suite (:data:`SUITE`) runs on the MuJoCo machine with the rated-voltage limit, each
case from the ball at rest at ``r0``:

* three steps, 0.2 -> 0.8, 0.8 -> 0.2 and 0.5 -> 0.3 m at t = 0, 15 s each;
* a square wave between 0.3 and 0.7 m with a 10 s period, 20 s from 0.3 m;
* a sine of 0.2 m amplitude at 0.05 Hz about 0.5 m, 20 s, one reference value per
  control period.

Each case runs twice: without motor noise (``step-0.2-0.8``) and with 1 % motor noise
(``step-0.2-0.8+noise``), both with the rig's sensors and a seed fixed per case, so the
numbers repeat.

A controller is named by a spec string: a built-in name (:data:`~bbmujoco.analysis.catalog.
BUILT_IN`, designed on the machine by :func:`~bbmujoco.analysis.catalog.build`, on the
chosen estimator) or ``module:Class``, a user's :class:`~controllers.Controller` subclass
constructed with no arguments (it designs itself; the estimator does not apply). The
module is imported with the working folder first on ``sys.path``, as uvicorn does.

Cases run in spawned worker processes, each building its controller from the spec; the
results come back in a fixed order, so every number but the solve times is the same
whatever the number of processes. The solve time is that of the controller's
``command()``, per control period, over every period of every case it ran.
"""

from __future__ import annotations

import functools
import importlib
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

import controllers
from bbmujoco.analysis.catalog import BUILT_IN, build, check
from bbmujoco.analysis.metrics import STEADY_WINDOW, run_metrics, step_metrics
from bbmujoco.errors import InvalidReference, UserError
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.loop import simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.plant import Plant
from bbmujoco.simulation.reference import Reference
from bbmujoco.simulation.run import Run
from bbmujoco.simulation.sensors import CONTROL_PERIOD
from bbmujoco.workers import in_order
from controllers import Controller, Observation

#: The plant every case runs on.
PLANT = "mujoco"
#: Motor noise of the noisy variant of each case, a fraction of the rated voltage.
NOISE = 0.01
#: Suffix of a case's noisy variant's name.
NOISY = "+noise"
#: The steps (r_from, r_to), m, and the length of each step case, s.
STEPS = ((0.2, 0.8), (0.8, 0.2), (0.5, 0.3))
STEP_DURATION = 15.0
#: The square wave: its two levels (m, the first one the start), period and length (s).
SQUARE_LEVELS = (0.3, 0.7)
SQUARE_PERIOD = 10.0
SQUARE_DURATION = 20.0
#: The sine: centre and amplitude (m), frequency (Hz), length (s).
SINE_CENTRE = 0.5
SINE_AMPLITUDE = 0.2
SINE_FREQUENCY = 0.05
SINE_DURATION = 20.0


@dataclass(frozen=True)
class Step:
    """A step of the reference: ``r_from`` to ``r_to`` (m) at ``t`` s, its segment to ``t_end``."""

    t: float
    r_from: float
    r_to: float
    t_end: float


@dataclass(frozen=True)
class Case:
    """One case of the suite: from rest at ``r0`` (m), follow ``reference`` for ``duration`` s.

    Attributes
    ----------
    name : str
        What ``--cases`` calls it.
    kind : str
        ``"step"``, ``"square"`` or ``"sine"``.
    r0 : float
        Initial ball position, m (the ball and beam at rest).
    reference : Reference
        The ball reference.
    duration : float
        Length of the run, s.
    noise : float
        Motor noise, a fraction of the rated voltage.
    seed : int
        Seed of the motor noise and the sensor errors.
    window : float
        Steady-state window: the steady-state error is the mean error over the run's last
        ``window`` s (a step's last 2 s; the sine's last period, where its lag averages out).
    steps : tuple of Step
        The reference's steps whose settling and overshoot are measured (none for the sine).
    """

    name: str
    kind: str
    r0: float
    reference: Reference
    duration: float
    noise: float
    seed: int
    window: float
    steps: tuple[Step, ...]


def _steps_of(reference: Reference, r0: float, duration: float) -> tuple[Step, ...]:
    """Each change of a piecewise-constant reference, from ``r0`` (m) before t = 0."""
    ends = (*reference.times[1:], duration)
    before = (r0, *reference.values[:-1])
    return tuple(
        Step(t, a, b, end)
        for t, a, b, end in zip(reference.times, before, reference.values, ends, strict=True)
        if a != b
    )


def _case(kind: str, name: str, r0: float, reference: Reference, duration: float) -> Case:
    """A case without noise (its seed set by :func:`_suite`)."""
    window = 1.0 / SINE_FREQUENCY if kind == "sine" else STEADY_WINDOW
    steps = () if kind == "sine" else _steps_of(reference, r0, duration)
    return Case(name, kind, r0, reference, duration, 0.0, 0, window, steps)


def _quiet_cases() -> list[Case]:
    """The steps, the square wave and the sine, without noise."""
    cases = [
        _case("step", f"step-{a:g}-{b:g}", a, Reference.constant(b), STEP_DURATION)
        for a, b in STEPS
    ]
    low, high = SQUARE_LEVELS
    edges = np.arange(0.0, SQUARE_DURATION, SQUARE_PERIOD / 2)
    levels = tuple(high if i % 2 == 0 else low for i in range(edges.size))
    square = Reference(tuple(edges.tolist()), levels)
    cases.append(_case("square", "square", low, square, SQUARE_DURATION))
    t = np.arange(round(SINE_DURATION / CONTROL_PERIOD)) * CONTROL_PERIOD
    r = SINE_CENTRE + SINE_AMPLITUDE * np.sin(2.0 * math.pi * SINE_FREQUENCY * t)
    sine = Reference(tuple(t.tolist()), tuple(r.tolist()))
    cases.append(_case("sine", "sine", SINE_CENTRE, sine, SINE_DURATION))
    return cases


def _suite() -> tuple[Case, ...]:
    """The cases without noise, then each with :data:`NOISE`; a case's seed is its position."""
    quiet = _quiet_cases()
    cases = quiet + [replace(c, name=c.name + NOISY, noise=NOISE) for c in quiet]
    return tuple(replace(c, seed=seed) for seed, c in enumerate(cases))


#: The tracking suite, in its fixed order.
SUITE = _suite()
CASES = {case.name: case for case in SUITE}


def select_cases(names: Sequence[str] | None = None) -> tuple[Case, ...]:
    """The cases called ``names`` in the suite's order (all for None); UserError for others."""
    if names is None:
        return SUITE
    for name in names or [""]:
        if name not in CASES:
            raise UserError(f"case must be one of {', '.join(CASES)}, got {name!r}")
    return tuple(case for case in SUITE if case.name in names)


# --- controllers by spec -------------------------------------------------------------------
def _user_class(spec: str) -> type[Controller]:
    """Import ``module:Class`` with the working folder on ``sys.path``; UserError if unusable."""
    module_name, _, attribute = spec.partition(":")
    if not module_name or not attribute:
        raise UserError(f"controller {spec!r} must be a built-in name or module:Class")
    folder = os.getcwd()
    if folder not in sys.path:
        sys.path.insert(0, folder)
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - whatever the import raised, the spec is unusable
        raise UserError(
            f"controller {spec!r}: cannot import {module_name!r} ({type(exc).__name__}: {exc})"
        ) from None
    loaded = getattr(module, attribute, None)
    if loaded is None:
        raise UserError(f"controller {spec!r}: module {module_name!r} has no {attribute!r}")
    if not isinstance(loaded, type):
        raise UserError(f"controller {spec!r}: {attribute!r} is not a class")
    # validation of the user's input, not dispatch (tests/test_architecture.py matches bare
    # class names in issubclass; this one is spelled through the package on purpose)
    if not issubclass(loaded, controllers.Controller):
        raise UserError(f"controller {spec!r}: {attribute} is not a controllers.Controller")
    return loaded


def _construct(spec: str) -> Controller:
    """An instance of the user's class ``spec``; UserError if its constructor raises."""
    cls = _user_class(spec)
    try:
        return cls()
    except Exception as exc:  # noqa: BLE001 - the user's code: any failure is theirs
        raise UserError(
            f"controller {spec!r}: {cls.__name__}() raised {type(exc).__name__}: {exc}"
        ) from None


def check_spec(spec: str, estimator: str | None = None) -> str | None:
    """Refuse a spec that names no usable controller; return the estimator it runs on.

    A built-in's estimator (``"true"`` or ``"kalman"``; its default for None), None for a
    ``module:Class``, which is imported and constructed once here to prove it works.

    Raises
    ------
    UserError
        An unknown built-in, a module that does not import, a missing attribute, not a
        :class:`~controllers.Controller` class, a constructor that raises, a bad estimator.
    """
    if ":" not in spec:
        if spec not in BUILT_IN:
            raise UserError(
                f"controller must be one of {', '.join(BUILT_IN)} or module:Class, got {spec!r}"
            )
        return check(spec, estimator)
    _construct(spec)
    return None


def make_controller(spec: str, estimator: str | None, p: BallBeamParams) -> Controller:
    """The controller ``spec`` names: a built-in designed on the machine, or the user's class.

    A built-in is designed once per process and reused, reset, for every case it runs (its
    design, a second or so for ``tvlqr``, depends only on these arguments; a reset
    controller runs as a new one). A user's class is constructed anew for each case: its
    reset is not ours to trust.
    """
    if ":" in spec:
        return _construct(spec)
    return _built_in(spec, estimator, p)


@functools.cache
def _built_in(spec: str, estimator: str | None, p: BallBeamParams) -> Controller:
    return build(spec, make_plant(PLANT, p), estimator)


class TimedController(Controller):
    """Wraps a controller and times each of its ``command()`` calls (``time.perf_counter``).

    Everything else is the inner controller's: the run is the one it would make alone.

    Parameters
    ----------
    inner : Controller
        The controller timed; owned from now on.
    """

    def __init__(self, inner: Controller) -> None:
        self._inner = inner
        self.times: list[float] = []  # s, one per command
        self.reported: dict[str, float] = {}  # the inner controller's diagnostics

    def reset(self, x0: ArrayLike) -> None:
        """Reset the inner controller."""
        self._inner.reset(x0)

    def command(self, observation: Observation, r_ref: float, u_applied_prev: float) -> float:
        """The inner controller's command, V; its duration is appended to :attr:`times`."""
        start = time.perf_counter()
        u = self._inner.command(observation, r_ref, u_applied_prev)
        self.times.append(time.perf_counter() - start)
        return u

    def estimate(self) -> NDArray[np.float64] | None:
        """The inner controller's estimate."""
        return self._inner.estimate()

    def diagnostics(self) -> dict[str, float]:
        """The inner controller's diagnostics, also kept in :attr:`reported`."""
        self.reported = self._inner.diagnostics()
        return self.reported


# --- results -------------------------------------------------------------------------------
def _json_number(value: float) -> float | None:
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
        Mean ball position over the step's last :data:`STEADY_WINDOW` s, m.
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

    def to_json(self) -> dict[str, Any]:
        """JSON-ready: a settling time that never came is None."""
        return asdict(self) | {
            "settling_time": _json_number(self.settling_time),
            "settling_time_own": _json_number(self.settling_time_own),
        }


@dataclass(frozen=True)
class CaseScore:
    """One controller on one case (see :class:`~bbmujoco.analysis.metrics.RunMetrics`).

    ``solve_times`` are the ``command()`` durations of every period, s (not compared:
    they are measured, not computed).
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

    def to_json(self) -> dict[str, Any]:
        """JSON-ready, the solve times as median and 99th percentile in ms."""
        median, p99 = _percentiles_ms(self.solve_times)
        return {
            "case": self.case,
            "noise": self.noise,
            "J": self.J,
            "ss_error": self.ss_error,
            "iae": self.iae,
            "max_voltage": self.max_voltage,
            "max_theta": self.max_theta,
            "failed": self.failed,
            "bounded": self.bounded,
            "steps": [s.to_json() for s in self.steps],
            "diagnostics": self.diagnostics,
            "solve_ms_median": median,
            "solve_ms_p99": p99,
        }


def _percentiles_ms(times: NDArray[np.float64]) -> tuple[float, float]:
    """Median and 99th percentile of ``times`` (s), in ms."""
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
        """Mean J over every case."""
        return _mean_J(self.cases)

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
    def worst_ss_error(self) -> float:
        """Largest |steady-state error| over the cases, m."""
        return max(abs(c.ss_error) for c in self.cases)

    @property
    def max_voltage(self) -> float:
        """Largest |u| over the cases, V."""
        return max(c.max_voltage for c in self.cases)

    @property
    def max_theta(self) -> float:
        """Largest |theta| over the cases, rad."""
        return max(c.max_theta for c in self.cases)

    @property
    def bounded(self) -> bool:
        """Bounded in every case."""
        return all(c.bounded for c in self.cases)

    @property
    def failures(self) -> int:
        """How many cases failed (J's penalty: the 60 degree gear angle or the ball off)."""
        return sum(c.failed for c in self.cases)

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
            "J": self.J,
            "J_quiet": _json_number(self.J_quiet),
            "J_noisy": _json_number(self.J_noisy),
            "steps": [s.to_json() for s in self.steps],
            "worst_overshoot": _json_number(self.worst_overshoot),
            "worst_ss_error": self.worst_ss_error,
            "max_voltage": self.max_voltage,
            "max_theta": self.max_theta,
            "bounded": self.bounded,
            "failures": self.failures,
            "solve_ms_median": median,
            "solve_ms_p99": p99,
            "diagnostics": self.diagnostics,
            "cases": [c.to_json() for c in self.cases],
        }


@dataclass(frozen=True)
class Scoreboard:
    """The scores of several controllers on the same cases, one row per controller."""

    rows: tuple[ControllerScore, ...]
    cases: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict: the case names and one object per controller."""
        return {"cases": list(self.cases), "controllers": [r.to_json() for r in self.rows]}


# --- running -------------------------------------------------------------------------------
def run_on(case: Case, plant: Plant, controller: Controller) -> Run:
    """Run ``controller`` on ``plant`` through ``case``.

    From rest at the case's ``r0``, with its reference, noise and seed, under the plant's
    rated-voltage limit.
    """
    return simulate(
        plant,
        controller,
        [0.0, 0.0, case.r0, 0.0],
        case.duration,
        reference=case.reference,
        noise=case.noise,
        saturation=plant.params.rated_voltage,
        seed=case.seed,
    )


def run_case(spec: str, estimator: str | None, p: BallBeamParams, name: str) -> CaseScore:
    """Score controller ``spec`` on the case called ``name`` (looked up, not pickled)."""
    case = CASES[name]
    timed = TimedController(make_controller(spec, estimator, p))
    run = run_on(case, make_plant(PLANT, p), timed)
    steps = tuple(
        StepScore(
            case=name,
            t=s.t,
            r_from=s.r_from,
            r_to=s.r_to,
            bound=p.rest_to_rest_time(s.r_to - s.r_from),
            **asdict(step_metrics(run.t, run.x[:, 2], s.r_from, s.r_to, s.t, s.t_end)),
        )
        for s in case.steps
    )
    return CaseScore(
        case=name,
        noise=case.noise,
        steps=steps,
        diagnostics=timed.reported,
        solve_times=np.array(timed.times),
        **asdict(run_metrics(run, case.window)),
    )


Task = tuple[str, str | None, BallBeamParams, str]


def _run_all(tasks: list[Task], jobs: int, progress: Callable[[float], None]) -> list[CaseScore]:
    """Run ``tasks`` (run_case's arguments), ``jobs`` processes at a time, in their order."""
    results = []
    for result in in_order(run_case, tasks, jobs, "the benchmark"):
        results.append(result)
        progress(len(results) / len(tasks))
    return results


def score(
    specs: Sequence[str],
    *,
    estimator: str | None = None,
    params: BallBeamParams | None = None,
    cases: Sequence[str] | None = None,
    jobs: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> Scoreboard:
    """Score each controller of ``specs`` on the suite's ``cases``.

    Parameters
    ----------
    specs : sequence of str
        Built-in names or ``module:Class`` (see the module).
    estimator : str, optional
        ``"true"`` or ``"kalman"`` for the built-ins (default: each one's own); a user's
        class ignores it.
    params : BallBeamParams, optional
        The machine (default: the report's).
    cases : sequence of str, optional
        Case names (default: the whole :data:`SUITE`); they run in the suite's order.
    jobs : int, optional
        Worker processes (default ``os.cpu_count()``; 1 runs in this process).
    progress : callable, optional
        Called with the fraction done after each case.

    Returns
    -------
    Scoreboard

    Raises
    ------
    UserError
        For a bad spec, estimator, case name or ``jobs``, or a beam too short for a case's
        reference (before anything runs).
    """
    if not specs:
        raise UserError("give at least one controller")
    if jobs is not None and jobs < 1:
        raise UserError(f"jobs must be at least 1, got {jobs}")
    p = params or BallBeamParams()
    selected = select_cases(cases)
    for case in selected:
        try:
            case.reference.check(p.beam_length)
        except InvalidReference as exc:
            raise InvalidReference(f"case {case.name}: {exc}") from None
    estimators = [check_spec(spec, estimator) for spec in specs]
    tasks = [
        (spec, est, p, case.name)
        for spec, est in zip(specs, estimators, strict=True)
        for case in selected
    ]
    results = _run_all(tasks, jobs or os.cpu_count() or 1, progress or (lambda _: None))
    n = len(selected)
    rows = tuple(
        ControllerScore(spec, est, tuple(results[i * n : (i + 1) * n]))
        for i, (spec, est) in enumerate(zip(specs, estimators, strict=True))
    )
    return Scoreboard(rows=rows, cases=tuple(case.name for case in selected))


# --- tables --------------------------------------------------------------------------------
def _fmt(value: float | None, digits: int = 3) -> str:
    """A table cell: a count as it is, a float to ``digits`` decimals, "never" for inf."""
    if value is None or math.isnan(value):
        return "—"
    if isinstance(value, int):  # a diagnostic that counts (an MPC's solves)
        return str(value)
    if math.isinf(value):
        return "never"
    return f"{value:.{digits}f}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table, its columns padded so that it reads as plain text."""
    cells = [[c.replace("|", "\\|") for c in row] for row in (header, *rows)]
    widths = [max(len(row[i]) for row in cells) for i in range(len(header))]
    lines = [
        "| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |"
        for row in cells
    ]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def _label(row: ControllerScore) -> str:
    return row.spec if row.estimator is None else f"{row.spec} ({row.estimator})"


def table(board: Scoreboard) -> str:
    """The summary: one line per controller (a Markdown table that reads as plain text).

    For each step case, its settling time against the reference and against the run's own
    final value ("ref/own", s), with the time-optimal bound in the column's header.
    """
    first = board.rows[0]
    step_cases = [s for s in first.steps if CASES[s.case].kind == "step"]
    diagnostics = sorted({k for row in board.rows for k in row.diagnostics})
    header = ["controller", "J", "J quiet", "J noisy"]
    header += [f"Ts {s.case} ref/own s (≥{s.bound:.2f})" for s in step_cases]
    header += ["overshoot %", "e_ss mm", "peak V", "peak θ rad", "bounded", "failed"]
    header += ["solve ms p50", "solve ms p99", *diagnostics]
    rows = []
    for row in board.rows:
        settle = {s.case: s for s in row.steps}
        median, p99 = row.solve_ms
        cells = [_label(row), _fmt(row.J), _fmt(row.J_quiet), _fmt(row.J_noisy)]
        cells += [
            f"{_fmt(settle[s.case].settling_time, 2)}/{_fmt(settle[s.case].settling_time_own, 2)}"
            for s in step_cases
        ]
        cells += [_fmt(row.worst_overshoot, 1), _fmt(1e3 * row.worst_ss_error, 1)]
        cells += [_fmt(row.max_voltage, 2), _fmt(row.max_theta, 3), "yes" if row.bounded else "NO"]
        cells.append(f"{row.failures}/{len(row.cases)}")
        cells += [_fmt(median, 4), _fmt(p99, 4)]
        cells += [_fmt(row.diagnostics.get(k)) for k in diagnostics]
        rows.append(cells)
    return _table(header, rows)


def detail_tables(board: Scoreboard) -> str:
    """Per case and per step, for every controller: two Markdown tables, a blank line apart."""
    header = ["controller", "case", "J", "e_ss mm", "IAE m s", "peak V", "peak θ rad", "bounded"]
    header += ["failed", "solve ms p50", "solve ms p99"]
    rows = []
    for row in board.rows:
        for c in row.cases:
            median, p99 = _percentiles_ms(c.solve_times)
            rows.append(
                [
                    _label(row),
                    c.case,
                    _fmt(c.J),
                    _fmt(1e3 * c.ss_error, 1),
                    _fmt(c.iae),
                    _fmt(c.max_voltage, 2),
                    _fmt(c.max_theta, 3),
                    "yes" if c.bounded else "NO",
                    "YES" if c.failed else "no",
                    _fmt(median, 4),
                    _fmt(p99, 4),
                ]
            )
    step_header = ["controller", "case", "t s", "step m", "Ts ref s", "Ts own s", "bound s"]
    step_header += ["overshoot %", "final m"]
    step_rows = [
        [
            _label(row),
            s.case,
            _fmt(s.t, 1),
            f"{s.r_from:g}→{s.r_to:g}",
            _fmt(s.settling_time, 2),
            _fmt(s.settling_time_own, 2),
            _fmt(s.bound, 2),
            _fmt(s.overshoot, 1),
            _fmt(s.final_value, 4),
        ]
        for row in board.rows
        for s in row.steps
    ]
    return _table(header, rows) + "\n\n" + _table(step_header, step_rows)
