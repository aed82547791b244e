"""``bbmujoco trim``, ``linearize`` and ``design``: the model at one ball position."""

from __future__ import annotations

import argparse
import json

import numpy as np

from bbmujoco.analysis import catalog
from bbmujoco.analysis.design import eigen_pairs
from bbmujoco.analysis.operating_point import linearize, trim
from bbmujoco.cli import arguments as a


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Register ``trim``, ``linearize`` and ``design``."""
    for name, func, text in (
        ("trim", run_trim, "trim voltage at a ball position"),
        ("linearize", run_linearize, "A, B, C and eigenvalues about the trimmed point"),
        ("design", run_design, "LQR and Kalman observer gains"),
    ):
        p = sub.add_parser(name, help=text)
        a.add_params(p)
        a.add_model(p)
        if name == "design":
            a.add_design(p)
            p.add_argument(
                "--controller",
                choices=catalog.BUILT_IN,
                default="lqr",
                help="what to design: the report's LQR and observer (lqr, lqg; at --r) or a "
                "tracking controller (tvlqr, scheduled, mpc, hauser, nmpc)",
            )
        p.add_argument("--r", type=a.finite, help="ball position, m (default: mid-beam)")
        a.add_json(p)
        p.set_defaults(func=func)


def _trim_json(model: str, r: float, u0: float, x0: np.ndarray) -> dict:
    return {"model": model, "r": r, "u0": u0, "x0": x0.tolist()}


def run_trim(args: argparse.Namespace) -> int:
    """Trim voltage holding the beam level with the ball at rest at ``--r``."""
    p = a.machine(args, mid_beam=("r",))
    op = trim(a.nonlinear_plant(args, p, args.model), args.r)
    if args.json:
        print(json.dumps(_trim_json(args.model, op.r, op.u0, op.x0)))
    else:
        print(f"{args.model}: trim at r = {op.r} m: u0 = {op.u0:.6f} V")
    return 0


def run_linearize(args: argparse.Namespace) -> int:
    """Continuous-time A, B (and C) about the trimmed point at ``--r``."""
    p = a.machine(args, mid_beam=("r",))
    lin = linearize(a.nonlinear_plant(args, p, args.model), args.r)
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


def run_design(args: argparse.Namespace) -> int:
    """LQR gain and Kalman observer gain on a model's linearization, or a tracking design."""
    p = a.machine(args, mid_beam=("r",))
    if args.controller not in ("lqr", "lqg"):
        return _print_tracking(args, catalog.describe(args.controller, a.design_plant(args, p)))
    d = a.design_at(args, p, args.r)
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


def _print_tracking(args: argparse.Namespace, doc: dict) -> int:
    """Print a tracking controller's design: JSON, or its numbers by name."""
    doc = {"model": args.model, "controller": args.controller, **doc}
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"{args.model}: {args.controller} design")
    with np.printoptions(precision=5, suppress=True, linewidth=100):
        for section, values in doc.items():
            if isinstance(values, dict):
                print(f"{section}:")
                for key, value in values.items():
                    shown = np.array(value) if isinstance(value, list) else value
                    print(f"  {key} = {shown}")
            elif section not in ("model", "controller"):
                print(f"{section} = {values}")
    return 0
