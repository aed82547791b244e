"""Submissions from files, isolated: bad controllers fail their cases, the board goes on."""

import json
import math
import textwrap

import pytest
from cli_runner import run_in_process
from test_score import refused, without_timing

from bbmujoco.analysis.benchmark import UNTIMED, Limits, Scoreboard, designed, run_case
from bbmujoco.analysis.benchmark.hidden import hidden_case, trajectory
from bbmujoco.analysis.controller_spec import locate, resolve
from bbmujoco.machine.params import BallBeamParams, load_params
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.sensors import CONTROL_PERIOD

#: A student's file: an LQR law designed for the rig it is given (on the ODE model: fast),
#: subclasses that misbehave half a second in (so that they have run some periods first),
#: and the constructor convention's cases.
SUBMISSION = """
import math
import os
import time

from bbmujoco.analysis.design import design
from bbmujoco.simulation.models import make_plant
from controllers import Controller


class Good(Controller):
    def __init__(self, params, period):
        self.law = design(make_plant("ode", params), params.beam_length / 2).state_feedback()
        self.k = 0

    def reset(self, x0):
        self.law.reset(x0)
        self.k = 0

    def command(self, observation, r_ref, u_applied_prev):
        self.k += 1
        if self.k > 50:
            self.misbehave()
        return self.law.command(observation, r_ref, u_applied_prev)

    def misbehave(self):
        pass


class Raises(Good):
    def misbehave(self):
        raise RuntimeError("division by zero in my gains")


class Nan(Good):
    def command(self, observation, r_ref, u_applied_prev):
        u = super().command(observation, r_ref, u_applied_prev)
        return math.nan if self.k > 50 else u


class Sleeps(Good):
    def misbehave(self):
        time.sleep(0.3)


class Exits(Good):
    def misbehave(self):
        os._exit(3)


class Hangs(Good):
    def misbehave(self):
        time.sleep(3600)


class RaisesInInit(Good):
    def __init__(self, params, period):
        raise ValueError("no gains for this rig")


class ExitsInInit(Good):
    def __init__(self, params, period):
        os._exit(4)


class Takes:
    pass


class Convention(Controller):
    def __init__(self, params, period):
        self.params, self.period = params, period

    def reset(self, x0):
        pass

    def command(self, observation, r_ref, u_applied_prev):
        return 0.0


class Anything(Convention):
    def __init__(self, **kwargs):
        self.kwargs = kwargs


class Bare(Convention):
    def __init__(self):
        self.bare = True


class OnlyParams(Convention):
    def __init__(self, params=None):
        self.params = params
"""

HIDDEN = ("--rig", "bb01", "--trajectory", "random", "--seed", "1", "--duration", "2")
BAD = {
    "Raises": "raised RuntimeError: division by zero in my gains",
    "Nan": "command() returned nan, not a finite voltage, at t = 0.50 s",
    "Sleeps": "deadline: 1 command() calls over 50 ms",
    "Exits": "its process exited with code 3",
}


@pytest.fixture(scope="module")
def submission(tmp_path_factory):
    path = tmp_path_factory.mktemp("class") / "student.py"
    path.write_text(textwrap.dedent(SUBMISSION))
    (path.parent / "stuck.py").write_text("import time\n\ntime.sleep(3600)\n")
    return path


def scored(*args):
    res = run_in_process("score", *args, "--json")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


@pytest.fixture(scope="module")
def boards(submission):
    alone = scored(f"{submission}:Good", *HIDDEN, "--jobs", "1")
    specs = [f"{submission}:{name}" for name in ("Raises", "Nan", "Good", "Sleeps", "Exits")]
    together = scored(*specs, *HIDDEN, "--jobs", "2")
    return alone, together


@pytest.mark.slow
def test_four_bad_controllers_fail_with_their_reasons_and_the_good_one_scores_alone(
    submission, boards
):
    alone, together = boards
    rows = {row["controller"].rpartition(":")[2]: row for row in together["controllers"]}
    for name, reason in BAD.items():
        (case,) = rows[name]["cases"]
        assert case["failed"] and case["J"] is None and reason in case["reason"], case
        assert rows[name]["J"] is None and rows[name]["failures"] == 1
        assert rows[name]["reasons"] == {"hidden-1": case["reason"]}
    assert rows["Sleeps"]["deadline_misses"] == 1
    good = rows["Good"]
    assert good["failures"] == 0 and good["reasons"] == {} and math.isfinite(good["J"])
    # scored as it is alone, bit for bit
    (good_alone,) = alone["controllers"]
    assert without_timing(good) == without_timing(good_alone)
    # the leaderboard: the good one first, the failed ones after, in the order given
    ranking = [entry["controller"].rpartition(":")[2] for entry in together["leaderboard"]]
    assert ranking == ["Good", "Raises", "Nan", "Sleeps", "Exits"]
    first = together["leaderboard"][0]
    assert first["rig"] == "bb01" and first["trajectory"]["seed"] == 1
    assert together["limits"] == {"period": 0.05, "misses": 0, "case": None}
    assert together["rule"]["r_low"] == load_params(rig="bb01").ball_radius


#: A submission that breaks as it loads, and why its cases fail (each: none of them ran).
BROKEN = {
    "stuck.py:Good": "loading it: no result within the limit of 15 s (killed)",
    "student.py:ExitsInInit": "loading it: its process exited with code 4",
    "student.py:RaisesInInit": "RaisesInInit() raised ValueError: no gains for this rig",
}


@pytest.mark.slow
def test_a_submission_that_hangs_exits_or_raises_as_it_loads_fails_and_the_board_goes_on(
    submission, boards
):
    """None of a submission's code runs in the scoring process: an import that hangs, a
    constructor that exits or raises fail that submission's cases, and the good one beside
    them scores as it does alone."""
    folder = submission.parent
    specs = [f"{folder / name}" for name in BROKEN]
    board = scored(*specs, f"{submission}:Good", *HIDDEN, "--case-limit", "15", "--jobs", "2")
    rows = {row["controller"].rpartition("/")[2]: row for row in board["controllers"]}
    for name, reason in BROKEN.items():
        (case,) = rows[name]["cases"]
        assert case["failed"] and case["J"] is None and reason in case["reason"], case
    assert without_timing(rows["student.py:Good"]) == without_timing(boards[0]["controllers"][0])


@pytest.mark.slow
def test_a_controller_that_hangs_is_killed_at_the_case_limit(submission):
    spec = resolve(f"{submission}:Hangs")
    p = BallBeamParams()
    case = hidden_case(trajectory(1, p, 2.0), p)
    score = run_case(spec, p, case, limits=Limits(case=5.0))  # hung in load or command: the same
    assert score.failed and not score.finished
    assert score.reason == "no result within the limit of 5 s (killed)"


@pytest.mark.slow
def test_untimed_keeps_the_process_and_drops_the_clock(submission):
    """The study's own example runs UNTIMED: a slow command() is no miss, the board's limits
    say none, and a bad voltage still fails its case."""
    p = BallBeamParams()
    case = hidden_case(trajectory(1, p, 0.54), p)  # 54 periods: four 0.3 s sleeps
    slow = run_case(resolve(f"{submission}:Sleeps"), p, case, limits=UNTIMED)
    assert not slow.failed and slow.misses == 0
    assert UNTIMED.for_case(case.duration) == math.inf
    nan = run_case(resolve(f"{submission}:Nan"), p, case, limits=UNTIMED)
    assert nan.failed and "not a finite voltage" in nan.reason
    assert Scoreboard(rows=(), cases=(), limits=UNTIMED).to_json()["limits"] == {
        "period": None, "misses": 0, "case": None
    }


@pytest.mark.slow
def test_the_table_gives_the_reasons(submission):
    res = run_in_process(
        "score", f"{submission}:Nan", *HIDDEN, "--duration", "1", "--jobs", "1", "--detail"
    )
    assert res.returncode == 0, res.stderr
    assert "failed cases:" in res.stdout and BAD["Nan"] in res.stdout
    assert f"YES: {BAD['Nan']}" in res.stdout  # and the detail's failed column


@pytest.mark.parametrize(
    ("name", "given"),
    [
        ("Convention", {"params", "period"}),
        ("Anything", {"params", "period"}),
        ("OnlyParams", {"params"}),
        ("Bare", set()),
    ],
)
def test_the_constructor_convention(submission, name, given):
    p = load_params(rig="bb01")
    controller = resolve(f"{submission}:{name}", params=p).build(make_plant("ode", p))
    offered = {"params": p, "period": CONTROL_PERIOD}
    if name == "Anything":
        assert controller.kwargs == offered
    elif name == "Bare":
        assert controller.bare
    else:
        assert {k: getattr(controller, k) for k in given} == {k: offered[k] for k in given}


def test_a_case_constructs_the_submission_for_its_machine(submission):
    p = load_params(rig="bb01")
    assert designed(locate(f"{submission}:Convention"), p).params == p


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("nofile_here.py:X", "controller file 'nofile_here.py' does not exist"),
        ("no_module_here:X", "cannot import 'no_module_here' (no module named"),
        ("{file}:Missing", "has no 'Missing'"),  # found once loaded, in its process
    ],
)
def test_a_bad_file_submission_is_refused_in_one_line(submission, spec, message):
    res = run_in_process("score", spec.format(file=submission), "--cases", "sine")
    assert refused(res, message)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--period-limit", "0"), "--period-limit: must be > 0"),
        (("--case-limit", "-1"), "--case-limit: must be > 0"),
        (("--max-misses", "-1"), "--max-misses: must be >= 0"),
    ],
)
def test_bad_limits_are_refused_in_one_line(args, message):
    assert refused(run_in_process("score", "lqr", *args), message)
