"""``bbmujoco score``: controllers on the tracking suite or a hidden trajectory, a leaderboard."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bbmujoco.analysis.benchmark import (
    CASES,
    Scoreboard,
    designed,
    detail_tables,
    hidden,
    run_on,
    score,
    summary_table,
)
from bbmujoco.analysis.benchmark.isolation import PERIOD_FACTOR, STARTUP, Limits
from bbmujoco.analysis.benchmark.results import Bound, oracle_json
from bbmujoco.analysis.benchmark.scoring import board_cases
from bbmujoco.analysis.benchmark.suite import PLANT, Case
from bbmujoco.analysis.benchmark.tables import bounds_table, failures_table, oracle_table
from bbmujoco.analysis.catalog import BUILT_IN, ESTIMATORS
from bbmujoco.analysis.controller_spec import locate
from bbmujoco.analysis.metrics import run_metrics
from bbmujoco.cli import arguments as a
from bbmujoco.errors import UserError
from bbmujoco.files import atomic_file
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.progress import progress_bar
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.run import Run
from bbmujoco.simulation.sensors import CONTROL_PERIOD

DESCRIPTION = f"""\
Score controllers on the fixed tracking suite on MuJoCo (the rig's voltage limit, 4 V on
the report's): steps, a square wave and a sine, each without and with 1 % motor noise, at
fractions of the rig's beam (the names give them; metres on the report's 1 m beam) and
with its failure rule (docs/tracking.md); or on a hidden trajectory (--trajectory), drawn
from a seed the way the public BB01 course grades, scaled to the rig's beam. A CONTROLLER
is a built-in ({", ".join(BUILT_IN)}), module:Class or path/to/file.py:Class, your own
subclass of controllers.Controller, called with the keyword arguments params (the rig's
BallBeamParams) and period (s) that its __init__ accepts (--estimator does not apply to it).
Each case of a submission runs in a process of its own under the limits below: raising,
a voltage that is not finite, a deadline miss, a hang or an exit fails that case, with the
reason. --json writes a leaderboard. --oracle also solves, for each case without motor noise,
the lowest J any controller could reach knowing the whole reference (docs/oracle.md), and
gives every controller's J / J_oracle. Cases: {", ".join(CASES)}."""


def _names(text: str) -> list[str]:
    """Parse ``NAME,NAME,...`` (the suite checks the names)."""
    return [name.strip() for name in text.split(",")]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``score``."""
    p = sub.add_parser(
        "score",
        help="score controllers on the tracking suite or a hidden trajectory",
        description=DESCRIPTION,
    )
    p.add_argument(
        "controllers",
        nargs="+",
        metavar="CONTROLLER",
        help="a built-in name, module:Class or file.py:Class",
    )
    p.add_argument(
        "--estimator",
        choices=ESTIMATORS,
        default=None,
        help="what the built-ins feed on (default: lqg the Kalman estimate, others the state)",
    )
    p.add_argument(
        "--jobs", type=a.integer(0, 256), default=0, help="worker processes (0: one per core)"
    )
    p.add_argument(
        "--cases",
        type=_names,
        metavar="NAME,...",
        help="run only these cases (default all; none with --trajectory)",
    )
    p.add_argument(
        "--trajectory",
        metavar="random|FILE",
        help="score on a hidden trajectory ('random': drawn from --seed; or read from FILE), "
        "after the --cases named (none by default)",
    )
    p.add_argument("--seed", type=a.integer(0), help="the hidden trajectory's seed (random)")
    p.add_argument(
        "--duration",
        type=a.duration,
        help=f"the hidden trajectory's length, s (random; default {hidden.DURATION:g})",
    )
    p.add_argument(
        "--save-trajectory",
        type=a.output_file,
        metavar="FILE",
        help="write the hidden trajectory to FILE (JSON: t, r_ref, seed, sha256)",
    )
    p.add_argument(
        "--period-limit",
        type=a.positive,
        default=PERIOD_FACTOR * CONTROL_PERIOD,
        metavar="S",
        help="wall time a submission's command() may take, s; longer is a deadline miss "
        f"(default {PERIOD_FACTOR:g} control periods, %(default)g s)",
    )
    p.add_argument(
        "--max-misses",
        type=a.integer(0),
        default=0,
        metavar="N",
        help="deadline misses a submission's case may have; the next fails it (default 0)",
    )
    p.add_argument(
        "--case-limit",
        type=a.positive,
        metavar="S",
        help=f"wall time a submission's case may take, s, then it is killed (default {STARTUP:g}"
        " s plus the case's periods times the period limit)",
    )
    p.add_argument(
        "--detail", action="store_true", help="also print a table per case family, a row per case"
    )
    p.add_argument(
        "--oracle",
        action="store_true",
        help="bound each case without motor noise by the oracle, and give J / J_oracle",
    )
    p.add_argument(
        "--oracle-figure",
        type=a.output_file,
        metavar="FILE",
        help="with --oracle: the oracle's run beside the best built-in's, on the hidden case "
        "(else the first one bounded), to FILE",
    )
    a.add_scheduler(p)
    a.add_params(p)
    a.add_json(p)
    p.set_defaults(func=run)


def trajectory(args: argparse.Namespace, p: BallBeamParams) -> hidden.Trajectory | None:
    """The hidden trajectory the flags ask for, saved if asked; UserError for bad flags."""
    if args.trajectory is None:
        for flag, value in (("--seed", args.seed), ("--duration", args.duration)):
            if value is not None:
                raise UserError(f"{flag} needs --trajectory random")
        if args.save_trajectory is not None:
            raise UserError("--save-trajectory needs --trajectory")
        return None
    if args.trajectory == "random":
        if args.seed is None:
            raise UserError("--trajectory random needs --seed")
        traj = hidden.trajectory(args.seed, p, args.duration or hidden.DURATION)
    else:
        for flag, value in (("--seed", args.seed), ("--duration", args.duration)):
            if value is not None:
                raise UserError(f"{flag} applies to --trajectory random, not to a file")
        traj = hidden.load(Path(args.trajectory), p)
    if args.save_trajectory is not None:
        hidden.save(traj, args.save_trajectory)
    return traj


def quiet_cases(args: argparse.Namespace, cases: tuple[Case, ...]) -> tuple[Case, ...]:
    """The cases the oracle bounds (no motor noise); UserError for oracle flags that cannot."""
    if not args.oracle:
        if args.oracle_figure is not None:
            raise UserError("--oracle-figure needs --oracle")
        return ()
    quiet = tuple(case for case in cases if case.noise == 0)
    if not quiet:
        raise UserError("--oracle bounds the cases without motor noise, and none was asked for")
    return quiet


def bound(p: BallBeamParams, board: Scoreboard, case: Case) -> tuple[Bound, Run]:
    """The oracle on ``case`` (cold start: the board keeps no runs), replayed on MuJoCo."""
    from bbmujoco.analysis import oracle  # CasADi: loaded only when asked for

    plan = oracle.solve_case(p, case)
    run = oracle.replay(p, case, plan)
    t, r_ref, x0 = oracle.case_arrays(case)
    result = Bound(
        case=case.name,
        J_model=plan.J,
        J_mujoco=run_metrics(run, case.window, board.rule).J,
        floor=oracle.acceleration_floor(p, t, r_ref, x0[2]),
        solve_time=plan.solve_time,
        iterations=plan.iterations,
        status=plan.status,
    )
    return result, run


def figure(
    args: argparse.Namespace, p: BallBeamParams, board: Scoreboard, case: Case, oracle_run: Run
) -> None:
    """The oracle's run on ``case`` beside the best built-in's there, to --oracle-figure."""
    from bbmujoco.rendering.oracle_figure import oracle_figure  # matplotlib: only when asked

    specs = {row.spec: locate(row.spec, args.estimator) for row in board.rows}
    scored = [
        (c.J, row.spec)
        for row in board.rows
        for c in row.cases
        if c.case == case.name and c.finished and not specs[row.spec].user_class
    ]
    if not scored:
        raise UserError(f"--oracle-figure: no built-in finished {case.name}")
    _, best = min(scored)
    best_run = run_on(case, make_plant(PLANT, p), designed(specs[best], p))
    with atomic_file(args.oracle_figure) as tmp:
        oracle_figure(oracle_run, best, best_run, f"the oracle and {best} on {case.name}", tmp)


def run(args: argparse.Namespace) -> int:
    """Score each controller and print the summary, its failures (and the details), or JSON."""
    p = a.machine(args)
    traj = trajectory(args, p)
    cases = board_cases(p, args.cases, traj)
    quiet = quiet_cases(args, cases)
    board = score(
        args.controllers,
        estimator=args.estimator,
        params=p,
        rig=args.rig,
        cases=args.cases,
        trajectory=traj,
        limits=Limits(args.period_limit, args.max_misses, args.case_limit),
        jobs=args.jobs or None,
        progress=lambda f: progress_bar(f, "scoring"),
        scheduler=args.scheduler,
    )
    solved = [bound(p, board, case) for case in quiet]
    bounds = [b for b, _ in solved]
    skipped = [case.name for case in cases if case.noise > 0] if quiet else []
    if args.oracle_figure is not None:
        shown = next((i for i, c in enumerate(quiet) if c.kind == hidden.HIDDEN), 0)
        figure(args, p, board, quiet[shown], solved[shown][1])
    if args.json:
        doc = board.to_json()
        if quiet:
            doc["oracle"] = oracle_json(board, bounds) | {"skipped": skipped}
        print(json.dumps(doc, allow_nan=False))
        return 0
    print(summary_table(board))
    if quiet:
        print(f"\n### Against the oracle\n\n{bounds_table(bounds)}")
        print(f"\n{oracle_table(board, bounds)}")
        if skipped:
            print(f"\nnot bounded (motor noise the oracle cannot know): {', '.join(skipped)}")
    failures = failures_table(board)
    if failures is not None:
        print(f"\nfailed cases:\n{failures}")
    if args.detail:
        for title, text in detail_tables(board):
            print(f"\n{title}:\n{text}")
    return 0
