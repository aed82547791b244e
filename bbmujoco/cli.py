"""Command line: ``bbmujoco <command> ...`` (also ``python -m bbmujoco``).

Every command takes ``--params FILE`` (TOML overrides of :class:`BallBeamParams`). A user's
mistake prints one line ``bbmujoco: error: ...`` and exits with status 2; a diverging
simulation exits with status 1. Output files are written atomically: all or nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bbmujoco.errors import UserError
from bbmujoco.kinematics import KINEMATICS
from bbmujoco.motor import MOTORS
from bbmujoco.operating_point import linearize, trim
from bbmujoco.params import BallBeamParams, load_params
from bbmujoco.plants import MODELS, LinearPlant, Plant, SimulationDiverged, make_plant
from bbmujoco.sim import SAMPLE_PERIOD, constant, simulate


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line and exit 2."""

    def error(self, message: str) -> None:  # noqa: D102
        raise UserError(f"{self.prog}: {message}")


def finite(text: str) -> float:
    """Parse a finite float (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive(text: str) -> float:
    """Parse a finite float > 0 (argparse type)."""
    value = finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def writable_file(path: str) -> Path:
    """Check that ``path`` can be created (its folder exists and is writable) before work starts."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise UserError(f"output path {path!r} is a folder; give a file name")
    if not parent.is_dir():
        raise UserError(f"output folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise UserError(f"output folder {str(parent)!r} is not writable")
    return p


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", metavar="FILE", help="TOML file of parameter overrides")


def _add_model(parser: argparse.ArgumentParser, linear: bool = False) -> None:
    choices = (*MODELS, "linear") if linear else MODELS
    parser.add_argument("--model", choices=choices, default="mujoco", help="plant (default mujoco)")
    parser.add_argument(
        "--motor",
        choices=MOTORS,
        default="callback",
        help="MuJoCo motor actuator (default callback)",
    )
    parser.add_argument(
        "--kinematics",
        choices=KINEMATICS,
        default="closed-form",
        help="linkage of the analytic model (default: the seed's closed form)",
    )


def _check_r(p: BallBeamParams, r: float, name: str) -> None:
    if not 0.0 <= r <= p.beam_length:
        raise UserError(f"{name} must be in [0, {p.beam_length}] m (on the beam), got {r}")


def _check_dt(dt: float) -> None:
    n = round(SAMPLE_PERIOD / dt)
    if not (0 < dt <= SAMPLE_PERIOD and math.isclose(n * dt, SAMPLE_PERIOD, rel_tol=1e-9)):
        raise UserError(
            f"--dt must divide the {SAMPLE_PERIOD} s sampling period (e.g. 0.001, 0.0005), got {dt}"
        )


def _nonlinear_plant(args: argparse.Namespace, p: BallBeamParams, model: str) -> Plant:
    return make_plant(
        model, p, timestep=getattr(args, "dt", 0.001), motor=args.motor, kinematics=args.kinematics
    )


def _plant(args: argparse.Namespace, p: BallBeamParams) -> Plant:
    """The plant a command asks for; ``linear`` is linearized at ``--r-lin`` on ``--lin-from``."""
    if args.model != "linear":
        return _nonlinear_plant(args, p, args.model)
    lin = linearize(_nonlinear_plant(args, p, args.lin_from), args.r_lin)
    return LinearPlant(p, lin.A, lin.B, lin.x0, lin.u0, timestep=args.dt)


def cmd_simulate(args: argparse.Namespace) -> int:
    """Open-loop run at constant voltage from a level beam at rest."""
    p = load_params(args.params)
    _check_r(p, args.r0, "--r0")
    _check_dt(args.dt)
    out = writable_file(args.out)
    plant = _plant(args, p)

    def ball_off(t: float) -> None:
        print(f"the ball left the beam at t = {t:.2f} s; the run goes on to {args.duration} s")

    run = simulate(
        plant, constant(args.voltage), [0.0, 0.0, args.r0, 0.0], args.duration, on_ball_off=ball_off
    )
    run.meta.update(
        model=args.model,
        motor=args.motor if args.model == "mujoco" else None,
        kinematics=args.kinematics if args.model == "ode" else "exact",
        r_lin=args.r_lin if args.model == "linear" else None,
        lin_from=args.lin_from if args.model == "linear" else None,
        voltage=args.voltage,
        r0=args.r0,
        duration=args.duration,
        params=vars(p),
    )
    run.save(out)
    th, r = run.x[-1, 0], run.x[-1, 2]
    print(
        f"{args.model}: {run.t.size} samples to {out}; "
        f"at t = {run.t[-1]:.2f} s theta = {th:.4f} rad, r = {r:.4f} m"
    )
    return 0


def _trim_json(model: str, r: float, u0: float, x0: np.ndarray) -> dict:
    return {"model": model, "r": r, "u0": u0, "x0": x0.tolist()}


def cmd_trim(args: argparse.Namespace) -> int:
    """Trim voltage holding the beam level with the ball at rest at ``--r``."""
    p = load_params(args.params)
    op = trim(_nonlinear_plant(args, p, args.model), args.r)
    if args.json:
        print(json.dumps(_trim_json(args.model, op.r, op.u0, op.x0)))
    else:
        print(f"{args.model}: trim at r = {op.r} m: u0 = {op.u0:.6f} V")
    return 0


def cmd_linearize(args: argparse.Namespace) -> int:
    """Continuous-time A, B (and C) about the trimmed point at ``--r``."""
    p = load_params(args.params)
    lin = linearize(_nonlinear_plant(args, p, args.model), args.r)
    ev = [[float(e.real), float(e.imag)] for e in lin.eigenvalues]
    if args.json:
        doc = _trim_json(args.model, lin.r, lin.u0, lin.x0)
        doc.update(A=lin.A.tolist(), B=lin.B.tolist(), C=lin.C.tolist(), eigenvalues=ev)
        print(json.dumps(doc))
        return 0
    with np.printoptions(precision=5, suppress=True, linewidth=100):
        print(f"{args.model}: linearized at r = {lin.r} m, u0 = {lin.u0:.6f} V")
        print(f"A =\n{lin.A}\nB =\n{lin.B}\nC =\n{lin.C}\neigenvalues = {lin.eigenvalues}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run the study's experiments and write the report."""
    from bbmujoco.report import reproduce

    p = load_params(args.params)
    reproduce(p, Path(args.out), quick=args.quick)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``bbmujoco`` argument parser."""
    parser = _Parser(prog="bbmujoco", description="The ball-and-beam study on MuJoCo physics.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sim_p = sub.add_parser("simulate", help="open-loop run at a constant voltage")
    _add_common(sim_p)
    _add_model(sim_p, linear=True)
    sim_p.add_argument(
        "--r-lin", type=finite, default=0.5, help="linearization point of --model linear, m"
    )
    sim_p.add_argument(
        "--lin-from", choices=MODELS, default="ode", help="model --model linear is taken from"
    )
    sim_p.add_argument("--voltage", type=finite, default=0.0, help="motor voltage, V")
    sim_p.add_argument("--r0", type=finite, default=0.5, help="initial ball position, m")
    sim_p.add_argument("--duration", type=positive, default=5.0, help="length of the run, s")
    sim_p.add_argument("--dt", type=positive, default=0.001, help="physics/integration step, s")
    sim_p.add_argument("--out", required=True, metavar="RUN.npz", help="output run file")
    sim_p.set_defaults(func=cmd_simulate)

    for name, func, text in (
        ("trim", cmd_trim, "trim voltage at a ball position"),
        ("linearize", cmd_linearize, "A, B, C and eigenvalues about the trimmed point"),
    ):
        op_p = sub.add_parser(name, help=text)
        _add_common(op_p)
        _add_model(op_p)
        op_p.add_argument("--r", type=finite, default=0.5, help="ball position, m")
        op_p.add_argument("--json", action="store_true", help="print JSON")
        op_p.set_defaults(func=func)

    rep_p = sub.add_parser("reproduce", help="run the whole study and write a report")
    _add_common(rep_p)
    rep_p.add_argument("--out", default="runs/study", metavar="DIR", help="output folder")
    rep_p.add_argument("--quick", action="store_true", help="shorter runs (for tests)")
    rep_p.set_defaults(func=cmd_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, and turn a user's mistake into one line and exit status 2."""
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except UserError as exc:
        print(f"bbmujoco: error: {exc}", file=sys.stderr)
        return 2
    except SimulationDiverged as exc:
        print(f"bbmujoco: the simulation diverged: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("bbmujoco: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
