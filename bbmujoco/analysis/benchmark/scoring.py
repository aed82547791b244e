"""Scoring: every controller on the same cases of the suite, in worker processes.

Cases run in worker processes, each building its controller from its
:class:`~bbmujoco.analysis.controller_spec.ControllerSpec`; the results come back in a fixed
order, so every number but the solve times is the same whatever the number of processes.
The solve time is that of the controller's ``command()``, per control period, over every
period of every case it ran (:class:`~bbmujoco.analysis.benchmark.timing.TimedController`).

A user's submission runs each case in a process of its own under
:class:`~bbmujoco.analysis.benchmark.isolation.Limits`: whatever it does wrong (raise,
return a voltage that is not finite, miss its deadline, hang, exit) fails that case with the
reason, and the board goes on. None of its code runs in the scoring process: before the
board it is loaded and constructed once more in a process of its own, under the limit of a
case of no periods. A spec that names nothing there (no such class, not a Controller) is
refused then; a submission whose import or constructor raises, exits or hangs has every
case failed with that reason, and is not run on them. The built-ins run unchecked, as
they always did.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict

import numpy as np

from bbmujoco.analysis.benchmark import suite
from bbmujoco.analysis.benchmark.hidden import Trajectory, hidden_case
from bbmujoco.analysis.benchmark.isolation import Disqualified, Limits, WorkerLost, call_isolated
from bbmujoco.analysis.benchmark.results import CaseScore, ControllerScore, Scoreboard, StepScore
from bbmujoco.analysis.benchmark.suite import PLANT, Case, run_on, select_cases
from bbmujoco.analysis.benchmark.timing import TimedController
from bbmujoco.analysis.controller_spec import ControllerSpec, SubmissionFailed, locate
from bbmujoco.analysis.metrics import (
    REPORT_RULE,
    FailureRule,
    failure_rule,
    run_metrics,
    step_metrics,
)
from bbmujoco.errors import UserError
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.models import make_plant
from bbmujoco.workers import in_order
from controllers import Controller

__all__ = ["board_cases", "designed", "run_case", "score"]


def designed(spec: ControllerSpec, p: BallBeamParams) -> Controller:
    """The controller ``spec`` names, for a case on machine ``p``.

    A built-in is designed on the :data:`~bbmujoco.analysis.benchmark.suite.PLANT` once per
    process and reused, reset, for every case it runs (its design, a second or so for
    ``tvlqr``, depends only on these arguments; a reset controller runs as a new one). A
    user's class is constructed anew for each case, for ``p``: its reset is not ours to
    trust.
    """
    return spec.construct(p) if spec.user_class else _built_in(spec, p)


@functools.cache
def _built_in(spec: ControllerSpec, p: BallBeamParams) -> Controller:
    return spec.build(make_plant(PLANT, p))


def run_case(
    spec: ControllerSpec,
    p: BallBeamParams,
    case: Case | str,
    rule: FailureRule = REPORT_RULE,
    limits: Limits | None = None,
) -> CaseScore:
    """Score controller ``spec`` on ``case`` (a case, or the name of the suite's).

    A name is looked up in the suite on ``p``'s beam; ``rule`` says when the run failed.
    With ``limits`` (a user's submission) the case runs in a spawned process of its own,
    killed past :meth:`~bbmujoco.analysis.benchmark.isolation.Limits.for_case`; whatever
    the submission does wrong is a failed case with its reason.
    """
    case = case if isinstance(case, Case) else suite.case(case, p.beam_length)
    if limits is None:
        return _scored(spec, p, case, rule, None)
    try:
        return call_isolated(_scored, (spec, p, case, rule, limits), limits.for_case(case.duration))
    except WorkerLost as exc:
        return CaseScore.aborted(case.name, case.noise, str(exc))


def _scored(
    spec: ControllerSpec, p: BallBeamParams, case: Case, rule: FailureRule, limits: Limits | None
) -> CaseScore:
    """The case run and measured; under ``limits``, a failure of the controller's is a score."""
    timed = None
    try:
        timed = TimedController(designed(spec, p), limits)
        run = run_on(case, make_plant(PLANT, p), timed)
    except Exception as exc:
        if limits is None:
            raise
        reason = str(exc) if isinstance(exc, Disqualified | UserError) else (
            f"raised {type(exc).__name__}: {exc}"
        )
        times, misses = (timed.times, timed.misses) if timed else ([], 0)
        return CaseScore.aborted(case.name, case.noise, reason, times, misses)
    steps = tuple(
        StepScore(
            case=case.name,
            t=s.t,
            r_from=s.r_from,
            r_to=s.r_to,
            bound=p.rest_to_rest_time(s.r_to - s.r_from),
            **asdict(step_metrics(run.t, run.x[:, 2], s.r_from, s.r_to, s.t, s.t_end)),
        )
        for s in case.steps
    )
    return CaseScore(
        case=case.name,
        noise=case.noise,
        steps=steps,
        diagnostics=timed.reported,
        solve_times=np.array(timed.times),
        **asdict(run_metrics(run, case.window, rule)),
        reason=rule.reason(run.x[:, 0], run.x[:, 2], run.t_ball_off),
        misses=timed.misses,
    )


def _constructed(spec: ControllerSpec, p: BallBeamParams) -> UserError | None:
    """In the submission's process: what loading and constructing it for ``p`` raised, if any."""
    try:
        spec.construct(p)
    except UserError as exc:
        return exc
    return None


def _load_failure(spec: ControllerSpec, p: BallBeamParams, limits: Limits) -> str | None:
    """Why the user's ``spec`` cannot run a case on ``p``, if it cannot.

    It is loaded and constructed in a process of its own, killed past ``limits.load``.

    Raises
    ------
    UserError
        If it names nothing there: no such class in the module, not a Controller class.
    """
    try:
        error = call_isolated(_constructed, (spec, p), limits.load)
    except WorkerLost as exc:
        return f"loading it: {exc}"
    if isinstance(error, SubmissionFailed):
        return str(error)
    if error is not None:
        raise error
    return None


def _load_failures(
    specs: Sequence[ControllerSpec], p: BallBeamParams, limits: Limits, jobs: int
) -> dict[str, str]:
    """The reason each user's spec of ``specs`` that cannot run fails, by name.

    Each is loaded in a process of its own, ``jobs`` at a time (the threads only wait).
    """
    users = {spec.name: spec for spec in specs if spec.user_class}
    if not users:
        return {}
    load = functools.partial(_load_failure, p=p, limits=limits)
    with ThreadPoolExecutor(min(jobs, len(users))) as pool:
        reasons = pool.map(load, users.values())
        return {name: why for name, why in zip(users, reasons, strict=True) if why is not None}


Task = tuple[ControllerSpec, BallBeamParams, Case, FailureRule, Limits | None]


def _run_all(
    tasks: list[Task], jobs: int, progress: Callable[[float], None], scheduler: str | None
) -> list[CaseScore]:
    """Run ``tasks`` (run_case's arguments), ``jobs`` processes at a time, in their order."""
    results = []
    for result in in_order(run_case, tasks, jobs, "the benchmark", scheduler):
        results.append(result)
        progress(len(results) / len(tasks))
    return results


def board_cases(
    p: BallBeamParams, cases: Sequence[str] | None = None, trajectory: Trajectory | None = None
) -> tuple[Case, ...]:
    """The cases a board runs, in its order (see :func:`score`'s ``cases`` and ``trajectory``).

    Without a ``trajectory``: the suite's ``cases`` on ``p``'s beam (default all); with
    one, the suite's named (none by default), then the hidden case.
    """
    if trajectory is None:
        return select_cases(cases, p.beam_length)
    named = select_cases(cases, p.beam_length) if cases is not None else ()
    return (*named, hidden_case(trajectory, p))


def score(
    specs: Sequence[str],
    *,
    estimator: str | None = None,
    params: BallBeamParams | None = None,
    rig: str = "report",
    cases: Sequence[str] | None = None,
    trajectory: Trajectory | None = None,
    limits: Limits | None = None,
    jobs: int | None = None,
    progress: Callable[[float], None] | None = None,
    scheduler: str | None = None,
) -> Scoreboard:
    """Score each controller of ``specs`` on the suite's ``cases``.

    Parameters
    ----------
    specs : sequence of str
        Built-in names, ``module:Class`` or ``file.py:Class``
        (:func:`~bbmujoco.analysis.controller_spec.locate`).
    estimator : str, optional
        ``"true"`` or ``"kalman"`` for the built-ins (default: each one's own); a user's
        class ignores it.
    params : BallBeamParams, optional
        The machine (default: the report's).
    rig : str
        The rig preset the machine is (its failure rule,
        :func:`~bbmujoco.analysis.metrics.failure_rule`).
    cases : sequence of str, optional
        Case names (default: the whole suite, :func:`~bbmujoco.analysis.benchmark.suite.suite`
        on the machine's beam, or none with a ``trajectory``); they run in the suite's order.
    trajectory : Trajectory, optional
        A hidden trajectory, run after the cases as a case of its own
        (:func:`~bbmujoco.analysis.benchmark.hidden.hidden_case`).
    limits : Limits, optional
        The limits the user's submissions run under, each case in a process of its own
        (default :class:`~bbmujoco.analysis.benchmark.isolation.Limits`'s).
    jobs : int, optional
        Worker processes (default ``os.cpu_count()``; 1 runs in this process).
    progress : callable, optional
        Called with the fraction done after each case.
    scheduler : str, optional
        A Dask scheduler's address, ``tcp://HOST:PORT``: the cases run on its workers
        instead of local processes, with the same numbers (:func:`~bbmujoco.workers.in_order`).

    Returns
    -------
    Scoreboard

    Raises
    ------
    UserError
        For a bad spec, estimator, case name or ``jobs`` (before any case runs; a user's
        spec that names no Controller class there, once it is loaded).
    """
    if not specs:
        raise UserError("give at least one controller")
    if jobs is not None and jobs < 1:
        raise UserError(f"jobs must be at least 1, got {jobs}")
    p = params or BallBeamParams()
    selected = board_cases(p, cases, trajectory)
    located = [locate(spec, estimator) for spec in specs]
    rule = failure_rule(rig, p)
    limits = limits or Limits()
    jobs = jobs or os.cpu_count() or 1
    failed = _load_failures(located, p, limits, jobs)
    tasks = [
        (spec, p, case, rule, limits if spec.user_class else None)
        for spec in located
        if spec.name not in failed
        for case in selected
    ]
    results = iter(_run_all(tasks, jobs, progress or (lambda _: None), scheduler))
    rows = tuple(
        ControllerScore(
            spec.name,
            spec.estimator,
            tuple(
                CaseScore.aborted(case.name, case.noise, failed[spec.name])
                if spec.name in failed
                else next(results)
                for case in selected
            ),
        )
        for spec in located
    )
    return Scoreboard(
        rows=rows,
        cases=tuple(case.name for case in selected),
        rig=rig,
        rule=rule,
        limits=limits,
        trajectory=trajectory.to_json() if trajectory is not None else None,
    )
