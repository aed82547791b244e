"""``bbmujoco train``: learn a policy on the Gymnasium environment (``--algo ars``, docs/ars.md)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from bbmujoco.cli import arguments as a
from bbmujoco.errors import UserError
from bbmujoco.files import atomic_file
from bbmujoco.machine.params import load_params, rig_names
from bbmujoco.progress import progress_bar

DESCRIPTION = """\
Train a policy by Augmented Random Search (Mania, Guy and Recht 2018, V2-t: a linear policy
on the sensors' readings with a short history, normalized by their running standard
deviation, the top directions, the step over the rewards' standard deviation; warm-started
from the built-in lqr's gains written on those readings) on the
Gymnasium environment with a machine drawn at every episode (randomize=True). The episodes
of an iteration run in lock step on mujoco.batch; --jobs or --scheduler splits them over
workers, which changes nothing in the result: a seed gives the same policy bit for bit.
Writes the policy with its record (a digest of every iterate, the learning curve) to --out;
--figure draws the learning curve, with the LQR's J and J_oracle from --baseline, the JSON of
`bbmujoco score lqr --oracle --json`. The shipped policies are
bbmujoco/learning/policies/ars-RIG.npz (docs/ars.md says how they were made)."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``train``."""
    p = sub.add_parser("train", help="learn a policy by random search", description=DESCRIPTION)
    p.add_argument("--algo", choices=("ars",), default="ars", help="the algorithm (ars)")
    p.add_argument("--rig", choices=rig_names(), default="report", help="the rig preset")
    p.add_argument("--seed", type=a.integer(0), default=0, help="the training's seed")
    p.add_argument(
        "--iterations",
        type=a.integer(1, 100_000),
        help="updates of the policy (default: the shipped policies' settings, docs/ars.md)",
    )
    p.add_argument(
        "--eval-every",
        type=a.integer(0),
        help="iterations between points of the learning curve, each a run of the suite "
        "(default: the shipped settings; 0: none)",
    )
    p.add_argument(
        "--jobs", type=a.integer(1, 256), default=1, help="worker processes (default 1)"
    )
    a.add_scheduler(p)
    p.add_argument(
        "--out", type=a.output_file, help="the policy file (default runs/ars-RIG-SEED.npz)"
    )
    p.add_argument("--figure", type=a.output_file, help="draw the learning curve to this file")
    p.add_argument(
        "--baseline",
        type=Path,
        help="`bbmujoco score lqr --oracle --json` of the rig: the figure's LQR and J_oracle",
    )
    p.add_argument(
        "--replot",
        type=Path,
        metavar="POLICY",
        help="no training: draw --figure from this policy file's curve",
    )
    p.set_defaults(func=run)


def baseline_lines(path: Path, rig: str) -> dict[str, float]:
    """The LQR's J (suite, and without noise) and the mean J_oracle from a ``score`` JSON.

    Raises
    ------
    UserError
        If the file is not such a JSON for ``rig`` (with lqr and --oracle).
    """
    try:
        doc = json.loads(path.read_text())
        if doc["rig"] != rig:
            raise UserError(f"--baseline {path} is for the {doc['rig']} rig, not {rig}")
        row = next(r for r in doc["controllers"] if r["controller"] == "lqr")
        bounds = [c["J_model"] for c in doc["oracle"]["cases"]]
    except (OSError, ValueError, KeyError, StopIteration, TypeError) as exc:
        raise UserError(
            f"--baseline {path} is not the JSON of `bbmujoco score lqr --oracle --json` ({exc})"
        ) from None
    return {
        "LQR, suite": row["J"],
        "LQR, without noise": row["J_quiet"],
        "J_oracle (without noise)": sum(bounds) / len(bounds),
    }


def run(args: argparse.Namespace) -> int:
    """Train (or replot), write, report."""
    try:
        from bbmujoco.learning import ars
    except ImportError as exc:  # the gym extra is missing: the message says what to install
        raise UserError(str(exc)) from None
    from bbmujoco.learning.policy import LinearPolicy

    if args.figure and not args.baseline:
        raise UserError("--figure needs --baseline (the JSON of score lqr --oracle --json)")
    lines = baseline_lines(args.baseline, args.rig) if args.baseline else {}
    if args.replot:
        if not args.figure:
            raise UserError("--replot needs --figure")
        policy = LinearPolicy.load(args.replot)
        _figure(policy.meta["curve"], lines, args)
        return 0
    from bbmujoco.learning.evaluation import suite_J

    given = {"iterations": args.iterations, "eval_every": args.eval_every}
    settings = dataclasses.replace(
        ars.ArsSettings(), **{k: v for k, v in given.items() if v is not None}
    )
    training = ars.train(
        args.rig,
        args.seed,
        settings,
        jobs=args.jobs,
        scheduler=args.scheduler,
        evaluate=lambda policy: suite_J(policy, args.rig),
        progress=lambda f: progress_bar(f, "training"),
    )
    out = args.out or _default_out(args.rig, args.seed)
    with atomic_file(out) as tmp:
        ars.save(training, args.rig, args.seed, tmp)
    _report(training, args.rig, out)
    if args.figure:
        _figure(LinearPolicy.load(out).meta["curve"], lines, args)
    return 0


def _default_out(rig: str, seed: int) -> Path:
    folder = Path("runs")
    folder.mkdir(exist_ok=True)
    return folder / f"ars-{rig}-{seed}.npz"


def _report(training, rig: str, out: Path) -> None:
    """Print what the training took, with the bare mj_step rate measured beside it."""
    from bbmujoco.bench import bare_rate

    bare = bare_rate(load_params(None, rig=rig))
    rate = training.env_steps / training.wall_time
    print(f"policy: {out}")
    print(
        f"iterations: {len(training.digests)}, last digest {training.digests[-1][:16]}; "
        f"shipped iterate: {training.policy.meta['iteration']}"
    )
    print(
        f"environment steps: {training.env_steps} in {training.wall_time:.1f} s "
        f"({rate:.0f}/s; bare mj_step {bare:.0f}/s on one core, ratio {rate / bare:.2f})"
    )
    for it, steps, J, J_quiet, bounded in training.curve:
        print(
            f"  iteration {it:4d}  steps {steps:10d}  J {J:9.3f}  J without noise {J_quiet:9.3f}"
            f"  {'bounded' if bounded else 'NOT bounded'}"
        )


def _figure(curve, lines: dict[str, float], args: argparse.Namespace) -> None:
    from bbmujoco.rendering.learning_curve import learning_curve

    if len(curve) == 0:
        raise UserError("the policy has no learning curve (trained with --eval-every 0)")
    with atomic_file(args.figure) as tmp:
        learning_curve(
            curve[:, 1], curve[:, 2], curve[:, 3], lines, f"ARS on the {args.rig} rig", tmp
        )
    print(f"figure: {args.figure}")
