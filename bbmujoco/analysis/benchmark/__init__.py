"""The tracking benchmark: every controller scored on the same fixed cases.

* :mod:`~bbmujoco.analysis.benchmark.suite`: the cases (steps, a square wave, a sine, each
  with and without motor noise), their references, and how a case runs;
* :mod:`~bbmujoco.analysis.benchmark.hidden`: a hidden trajectory drawn from a seed, the
  way the public BB01 course grades, and its file;
* :mod:`~bbmujoco.analysis.benchmark.isolation`: a submission's case in a process of its
  own, under limits per control period and per case;
* :mod:`~bbmujoco.analysis.benchmark.scoring`: the runner (:func:`score`, in worker
  processes, the same numbers at any number of them);
* :mod:`~bbmujoco.analysis.benchmark.results`: the scores of a step, a case, a controller
  and a scoreboard, and their JSON;
* :mod:`~bbmujoco.analysis.benchmark.timing`: the wrapper that times ``command()``;
* :mod:`~bbmujoco.analysis.benchmark.tables`: the summary and the per-family tables.

The package holds the names its users need; the rest is in the module that owns it.
Controllers are named as everywhere (:mod:`bbmujoco.analysis.controller_spec`): a built-in
name or a user's ``module:Class`` or ``file.py:Class``.
"""

from bbmujoco.analysis.benchmark.hidden import Trajectory, hidden_case
from bbmujoco.analysis.benchmark.isolation import UNTIMED, Limits
from bbmujoco.analysis.benchmark.results import CaseScore, ControllerScore, Scoreboard, StepScore
from bbmujoco.analysis.benchmark.scoring import designed, run_case, score
from bbmujoco.analysis.benchmark.suite import CASES, NOISY, SUITE, run_on
from bbmujoco.analysis.benchmark.tables import detail_tables, summary_table

__all__ = [
    "CASES",
    "NOISY",
    "SUITE",
    "CaseScore",
    "ControllerScore",
    "Limits",
    "UNTIMED",
    "Scoreboard",
    "StepScore",
    "Trajectory",
    "designed",
    "detail_tables",
    "hidden_case",
    "run_case",
    "run_on",
    "score",
    "summary_table",
]
