"""The commands of ``bbmujoco <command> ...``: parsing, running, one-line errors.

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

from bbmujoco.design import FINAL_Q, FINAL_RHO, GAINS, Design, design, eigen_pairs
from bbmujoco.errors import SimulationDiverged, UserError
from bbmujoco.kinematics import KINEMATICS
from bbmujoco.motor import MOTORS
from bbmujoco.operating_point import Linearization, linearize, trim
from bbmujoco.params import BallBeamParams, load_params
from bbmujoco.plants import MODELS, LinearPlant, Plant, make_plant
from bbmujoco.run import Run
from bbmujoco.sensors import NOISE_HOLD
from bbmujoco.sim import SAMPLE_PERIOD, Reference, constant, simulate
from controllers import Controller, DesignError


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


def integer(minimum: int, maximum: int | None = None):
    """An argparse type: an integer >= ``minimum`` (and <= ``maximum``)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {text!r}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum}, got {text!r}")
        return value

    return parse


def duration(text: str) -> float:
    """Parse a run length: at least one control period, at most a day of simulated time."""
    value = finite(text)
    if not SAMPLE_PERIOD <= value <= MAX_DURATION:
        raise argparse.ArgumentTypeError(
            f"must be in [{SAMPLE_PERIOD}, {MAX_DURATION:g}] s, got {text!r}"
        )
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


def _add_model(parser: argparse.ArgumentParser, linear: bool = False, motor: bool = True) -> None:
    choices = (*MODELS, "linear") if linear else MODELS
    parser.add_argument("--model", choices=choices, default="mujoco", help="plant (default mujoco)")
    if motor:  # a batch (covariance) always runs the native motor: no Python on its threads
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


MAX_DURATION = 86400.0  # s
COVARIANCE_R = 0.5  # m: the seed's regulator point for the covariance study
MAX_NOISE = 1.0  # motor noise as a fraction of the rated voltage
MAX_RUNS = 100_000
MIN_DT = 1e-5  # s


def _check_dt(dt: float, noise: float) -> None:
    """The physics step must divide the control period, and the noise hold when there is noise."""
    periods = [SAMPLE_PERIOD, NOISE_HOLD] if noise > 0 else [SAMPLE_PERIOD]
    grid = math.gcd(*(round(1e6 * t) for t in periods)) / 1e6  # s
    n = round(grid / dt)
    if not (MIN_DT <= dt <= grid and math.isclose(n * dt, grid, rel_tol=1e-9)):
        control, hold = f"{1e3 * SAMPLE_PERIOD:g} ms", f"{1e3 * NOISE_HOLD:g} ms"
        what = f"the {control} control period and the {hold} noise hold" if noise > 0 else control
        raise UserError(
            f"--dt must be at least {MIN_DT:g} s and divide {grid:g} s ({what}); got {dt}"
        )


def _nonlinear_plant(args: argparse.Namespace, p: BallBeamParams, model: str) -> Plant:
    return make_plant(
        model,
        p,
        timestep=getattr(args, "dt", 0.001),
        motor=getattr(args, "motor", "native"),
        kinematics=args.kinematics,
    )


def _plant(args: argparse.Namespace, p: BallBeamParams, lin: Linearization | None = None) -> Plant:
    """The plant a command asks for; ``linear`` is ``lin`` or its own linearization."""
    if args.model != "linear":
        return _nonlinear_plant(args, p, args.model)
    if lin is None:
        lin = linearize(_nonlinear_plant(args, p, args.lin_from), args.r_lin)
    return LinearPlant(p, lin.A, lin.B, lin.x0, lin.u0, timestep=args.dt)


def weights(text: str) -> tuple[float, ...]:
    """Parse ``--q a,b,c,d`` (argparse type); the design checks the values."""
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a comma-separated list of numbers: {text!r}"
        ) from None


def _design(args: argparse.Namespace, p: BallBeamParams, r: float) -> Design:
    """LQR and observer at ball position ``r`` on the model the command runs (or linearizes)."""
    model = args.lin_from if args.model == "linear" else args.model
    try:
        return design(_nonlinear_plant(args, p, model), r, args.q, args.rho, gain=args.gain)
    except DesignError as exc:
        raise UserError(str(exc)) from None


def _controller(args: argparse.Namespace, p: BallBeamParams, d: Design | None) -> Controller:
    if d is None:
        return constant(args.voltage)
    return d.state_feedback() if args.controller == "lqr" else d.lqg(p)


def cmd_simulate(args: argparse.Namespace) -> int:
    """Run a plant open loop (constant voltage) or under LQR / LQG, and save the run."""
    p = load_params(args.params)
    _check_r(p, args.r0, "--r0")
    _check_dt(args.dt, args.noise)
    if not 0 <= args.noise <= MAX_NOISE:
        raise UserError(
            f"--noise must be in [0, {MAX_NOISE:g}] (0.01 is the seed's 1 %), got {args.noise}"
        )
    if args.saturation is not None and args.saturation < 0:
        raise UserError(f"--saturation must be >= 0 V (0: none), got {args.saturation}")
    if args.ref is not None:
        reference = Reference.parse(args.ref, initial=args.r0)
    else:
        reference = Reference.constant(args.r0)
    if args.controller != "open":
        reference.check(p.beam_length)
        if not 0 < args.r_lin < p.beam_length:
            raise UserError(f"--r-lin must be in (0, {p.beam_length}) m, got {args.r_lin}")
    saturation = args.saturation
    if saturation is None:
        saturation = 0.0 if args.controller == "open" else p.rated_voltage
    out = writable_file(args.out)
    video = writable_file(args.video) if args.video else None
    if video is not None:
        from bbmujoco.render import check_video_options, parse_size

        check_video_options(p, args.fps, parse_size(args.size), args.camera)
    # a closed loop's design linearizes the same model at the same point --model linear needs
    d = _design(args, p, args.r_lin) if args.controller != "open" else None
    plant = _plant(args, p, d.lin if d is not None else None)
    controller = _controller(args, p, d)

    run = simulate(
        plant,
        controller,
        [0.0, 0.0, args.r0, 0.0],
        args.duration,
        reference=reference,
        noise=args.noise,
        saturation=saturation,
        seed=args.seed,
    )
    if not np.isnan(run.t_ball_off):
        print(f"the ball left the beam at t = {run.t_ball_off:.2f} s; the run went on to the end")
    run.meta.update(
        model=args.model,
        controller=args.controller,
        motor=args.motor if args.model == "mujoco" else None,
        kinematics=args.kinematics
        if args.model == "ode" or (args.model == "linear" and args.lin_from == "ode")
        else "exact",
        r_lin=args.r_lin,
        lin_from=args.lin_from if args.model == "linear" else None,
        voltage=args.voltage if args.controller == "open" else None,
        q=list(args.q),
        rho=args.rho,
        reference={"times": list(reference.times), "values": list(reference.values)},
        r0=args.r0,
        duration=args.duration,
        params=vars(p),
    )
    run.save(out)
    if video is not None:
        _render(run, video, p, args)
    th, r = run.x[-1, 0], run.x[-1, 2]
    print(
        f"{args.model}/{args.controller}: {run.t.size} samples to {out}; "
        f"at t = {run.t[-1]:.2f} s theta = {th:.4f} rad, r = {r:.4f} m, "
        f"max |V| = {np.abs(run.u).max():.3f} V"
    )
    return 0


def cmd_design(args: argparse.Namespace) -> int:
    """LQR gain and Kalman observer gain on a model's linearization."""
    p = load_params(args.params)
    d = _design(args, p, args.r)
    doc = {
        "model": args.model,
        "r": args.r,
        "K": d.lqr.K.tolist(),
        "L": d.observer.L.tolist(),
        "closed_loop_eigenvalues": eigen_pairs(d.lqr.closed_loop_eigenvalues),
        "observer_eigenvalues": eigen_pairs(d.observer.closed_loop_eigenvalues),
        "gain": args.gain,
    }
    if args.json:
        print(json.dumps(doc))
        return 0
    with np.printoptions(precision=5, suppress=True, linewidth=100):
        print(f"{args.model}: design at r = {args.r} m, q = {args.q}, rho = {args.rho}")
        print(f"K = {d.lqr.K}\nL =\n{d.observer.L}")
        print(f"closed-loop eigenvalues = {d.lqr.closed_loop_eigenvalues}")
        print(f"observer eigenvalues = {d.observer.closed_loop_eigenvalues}")
    return 0


def cmd_covariance(args: argparse.Namespace) -> int:
    """Lyapunov covariance against batched Monte Carlo of the stationary closed loop."""
    from bbmujoco.batch import make_batch
    from bbmujoco.covariance import monte_carlo, predict
    from bbmujoco.report import progress_bar

    p = load_params(args.params)
    if not 0 < args.noise <= MAX_NOISE:
        raise UserError(
            f"--noise must be in (0, {MAX_NOISE:g}] (0.01 is the seed's 1 %), got {args.noise}"
        )
    if args.settle < 0:
        raise UserError(f"--settle must be >= 0 s, got {args.settle}")
    if not args.duration > args.settle:
        raise UserError(
            f"--duration must exceed the {args.settle} s settling time, got {args.duration}"
        )
    d = _design(args, p, COVARIANCE_R)
    prediction = predict(d, p, args.noise)
    batch = make_batch(
        args.model, p, min(args.wave, args.runs), nthread=args.threads, kinematics=args.kinematics
    )
    mc = monte_carlo(
        batch,
        d,
        args.noise,
        seed=args.seed,
        runs=args.runs,
        duration=args.duration,
        settle=args.settle,
        saturation=p.rated_voltage,
        progress=lambda f: progress_bar(f, f"{args.model} Monte Carlo"),
    )
    doc = {
        "model": args.model,
        "noise": args.noise,
        "lyapunov": prediction.continuous.tolist(),
        "lyapunov_sampled": prediction.sampled.tolist(),
        "monte_carlo": mc.covariance.tolist(),
        "ci": mc.ci.tolist(),
        "K": prediction.K.tolist(),
        "runs": mc.runs,
        "duration": mc.duration,
        "std": {
            "theta": float(np.sqrt(mc.covariance[0, 0])),
            "r": float(np.sqrt(mc.covariance[2, 2])),
            "u": mc.std_u,
        },
        "saturated_fraction": mc.saturated_fraction,
        "offset": mc.offset.tolist(),
    }
    if args.json:
        print(json.dumps(doc))
        return 0
    with np.printoptions(precision=4, linewidth=100):
        for key in ("lyapunov", "lyapunov_sampled", "monte_carlo", "ci"):
            print(f"{key} diagonal: {np.diag(np.array(doc[key]))}")
    s = doc["std"]
    print(
        f"{mc.runs} runs of {mc.duration} s: std theta = {np.degrees(s['theta']):.3f} deg, "
        f"r = {1e3 * s['r']:.3f} mm, u = {s['u']:.3f} V; saturated {mc.saturated_fraction:.2%}"
    )
    return 0


def _render(run: Run, out: Path, p: BallBeamParams, args: argparse.Namespace) -> int:
    from bbmujoco.render import animate, parse_size
    from bbmujoco.report import progress_bar

    return animate(
        run,
        out,
        p,
        fps=args.fps,
        size=parse_size(args.size),
        camera=args.camera,
        progress=lambda f: progress_bar(f, f"rendering {out.name}"),
    )


def cmd_animate(args: argparse.Namespace) -> int:
    """Replay a run through the MJCF scene into an MP4."""
    from bbmujoco.render import check_video_options, parse_size

    p = load_params(args.params)
    check_video_options(p, args.fps, parse_size(args.size), args.camera)
    out = writable_file(args.out)
    run = Run.load(args.run)
    frames = _render(run, out, p, args)
    print(f"{frames} frames ({args.size}, {args.fps:g} fps) to {out}")
    return 0


def _add_video(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--fps", type=finite, default=30.0, help="frames per second")
    parser.add_argument("--size", default="1280x720", help="frame size WIDTHxHEIGHT (even)")
    parser.add_argument("--camera", default="front", help="scene camera: front, close, perspective")


def cmd_bench(args: argparse.Namespace) -> int:
    """Steps per second of each way of running the machine, measured side by side."""
    from bbmujoco.bench import run_bench

    p = load_params(args.params)
    rates = run_bench(p, quick=args.quick)
    if args.json:
        print(json.dumps(rates))
        return 0
    for key, value in rates.items():
        print(f"{key:32s} {value:14.4g}")
    return 0


def _add_design(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--q",
        type=weights,
        default=FINAL_Q,
        metavar="A,B,C,D",
        help="LQR state weights (q_theta, q_theta_dot, q_r, q_r_dot); default 1,0,4,0",
    )
    parser.add_argument("--rho", type=finite, default=FINAL_RHO, help="LQR input weight")
    parser.add_argument(
        "--gain",
        choices=GAINS,
        default="continuous",
        help="continuous LQR (the seed's) or discrete at the 10 ms control period",
    )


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
    ev = eigen_pairs(lin.eigenvalues)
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

    sim_p = sub.add_parser("simulate", help="run open loop, under LQR or under LQG")
    _add_common(sim_p)
    _add_model(sim_p, linear=True)
    _add_design(sim_p)
    sim_p.add_argument("--controller", choices=("open", "lqr", "lqg"), default="open")
    sim_p.add_argument("--ref", help="reference R, or a schedule R0,R1@T1,... (m, s)")
    sim_p.add_argument("--noise", type=finite, default=0.0, help="motor noise, fraction of 4 V")
    sim_p.add_argument("--seed", type=integer(0), default=0, help="seed of noise and sensor errors")
    sim_p.add_argument(
        "--saturation",
        type=finite,
        default=None,
        help="voltage limit, V (0: none; default 4 V in closed loop, none open loop)",
    )
    sim_p.add_argument(
        "--r-lin",
        type=finite,
        default=0.5,
        help="linearization point of the controller and of --model linear, m",
    )
    sim_p.add_argument(
        "--lin-from", choices=MODELS, default="ode", help="model --model linear is taken from"
    )
    sim_p.add_argument("--voltage", type=finite, default=0.0, help="motor voltage, V")
    sim_p.add_argument("--r0", type=finite, default=0.5, help="initial ball position, m")
    sim_p.add_argument("--duration", type=duration, default=5.0, help="length of the run, s")
    sim_p.add_argument("--dt", type=positive, default=0.001, help="physics/integration step, s")
    sim_p.add_argument("--out", required=True, metavar="RUN.npz", help="output run file")
    sim_p.add_argument("--video", metavar="FILE.mp4", help="also render the run to an MP4")
    _add_video(sim_p)
    sim_p.set_defaults(func=cmd_simulate)

    anim_p = sub.add_parser("animate", help="replay a run into an MP4 (offscreen OpenGL)")
    _add_common(anim_p)
    anim_p.add_argument("run", metavar="RUN.npz", help="a run written by simulate or reproduce")
    anim_p.add_argument("--out", required=True, metavar="RUN.mp4", help="output video")
    _add_video(anim_p)
    anim_p.set_defaults(func=cmd_animate)

    bench_p = sub.add_parser("bench", help="measure the simulation speeds side by side")
    _add_common(bench_p)
    bench_p.add_argument("--quick", action="store_true", help="short measurements")
    bench_p.add_argument("--json", action="store_true", help="print JSON")
    bench_p.set_defaults(func=cmd_bench)

    for name, func, text in (
        ("trim", cmd_trim, "trim voltage at a ball position"),
        ("linearize", cmd_linearize, "A, B, C and eigenvalues about the trimmed point"),
        ("design", cmd_design, "LQR and Kalman observer gains"),
    ):
        op_p = sub.add_parser(name, help=text)
        _add_common(op_p)
        _add_model(op_p)
        if name == "design":
            _add_design(op_p)
        op_p.add_argument("--r", type=finite, default=0.5, help="ball position, m")
        op_p.add_argument("--json", action="store_true", help="print JSON")
        op_p.set_defaults(func=func)

    cov_p = sub.add_parser(
        "covariance",
        help="Lyapunov covariance against Monte Carlo (MuJoCo runs its native motor there)",
    )
    _add_common(cov_p)
    _add_model(cov_p, motor=False)
    _add_design(cov_p)
    cov_p.add_argument("--noise", type=finite, default=0.01, help="motor noise, fraction of 4 V")
    cov_p.add_argument("--seed", type=integer(0), default=0, help="seed of the runs' noise")
    cov_p.add_argument("--runs", type=integer(2, MAX_RUNS), default=128, help="Monte Carlo runs")
    cov_p.add_argument("--duration", type=duration, default=40.0, help="length of each run, s")
    cov_p.add_argument("--settle", type=finite, default=5.0, help="discarded start, s (>= 0)")
    cov_p.add_argument("--wave", type=integer(1), default=64, help="runs stepped together")
    cov_p.add_argument("--threads", type=integer(0), default=0, help="threads (0: all cores)")
    cov_p.add_argument("--json", action="store_true", help="print JSON")
    cov_p.set_defaults(func=cmd_covariance)

    rep_p = sub.add_parser("reproduce", help="run the whole study and write a report")
    _add_common(rep_p)
    rep_p.add_argument("--out", default="runs/study", metavar="DIR", help="output folder")
    rep_p.add_argument("--quick", action="store_true", help="shorter runs (for tests)")
    rep_p.set_defaults(func=cmd_reproduce)
    return parser


def run(argv: Sequence[str] | None = None) -> int:
    """Parse and run a command; turn a user's mistake into one line and exit status 2."""
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UserError, DesignError) as exc:
        print(f"bbmujoco: error: {exc}", file=sys.stderr)
        return 2
    except SimulationDiverged as exc:
        print(f"bbmujoco: the simulation diverged: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("bbmujoco: interrupted", file=sys.stderr)
        return 130
