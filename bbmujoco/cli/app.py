"""The ``bbmujoco`` parser and the one place where errors become one-line messages.

A user's mistake (:class:`~bbmujoco.errors.UserError`, a controller
:class:`~controllers.DesignError`) prints ``bbmujoco: error: ...`` and exits 2; a computation
that did not get through (:class:`~bbmujoco.errors.ComputationFailed`: a diverging simulation,
a trim that does not converge) exits 1, as does a file system failure while writing. Output
files are written atomically: all or nothing.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from bbmujoco import __version__
from bbmujoco.cli import (
    bump,
    covariance,
    excite,
    identify,
    live,
    media,
    operating_point,
    robustness,
    score,
    simulate,
    train,
    validate,
)
from bbmujoco.cli.arguments import Parser
from bbmujoco.errors import ComputationFailed, SimulationDiverged, UserError
from controllers import DesignError


def build_parser() -> argparse.ArgumentParser:
    """The ``bbmujoco`` argument parser, one sub-command per module."""
    parser = Parser(prog="bbmujoco", description="The ball-and-beam study on MuJoCo physics.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    simulate.add_parser(sub)
    media.add_parsers(sub)
    operating_point.add_parsers(sub)
    covariance.add_parser(sub)
    score.add_parser(sub)
    robustness.add_parsers(sub)
    live.add_parser(sub)
    bump.add_parser(sub)
    excite.add_parser(sub)
    validate.add_parser(sub)
    identify.add_parser(sub)
    train.add_parser(sub)
    return parser


def _say(message: object) -> str:
    return " ".join(str(message).split())  # one line, whatever the message holds


def run(argv: Sequence[str] | None = None) -> int:
    """Parse and run a command; turn every expected failure into one line and an exit status."""
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UserError, DesignError) as exc:
        print(f"bbmujoco: error: {_say(exc)}", file=sys.stderr)
        return 2
    except SimulationDiverged as exc:
        print(f"bbmujoco: the simulation diverged: {_say(exc)}", file=sys.stderr)
        return 1
    except ComputationFailed as exc:
        print(f"bbmujoco: error: {_say(exc)}", file=sys.stderr)
        return 1
    except OSError as exc:  # the file system failed mid-write (disk full, ...): nothing kept
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"bbmujoco: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("bbmujoco: interrupted", file=sys.stderr)
        return 130
