"""The tracking suite: metrics on known signals, controllers by spec, the score command."""

import json
import math
import re
import sys
import textwrap
from dataclasses import replace

import gfm
import numpy as np
import pytest
from cli_runner import run_in_process

from bbmujoco.analysis import metrics as m
from bbmujoco.analysis.benchmark import (
    CASES,
    SUITE,
    CaseScore,
    ControllerScore,
    Scoreboard,
    StepScore,
    detail_tables,
    summary_table,
)
from bbmujoco.analysis.controller_spec import SubmissionFailed, resolve
from bbmujoco.errors import UserError
from bbmujoco.simulation.run import Run

DT = 0.01  # s: the control period the runs are sampled at

#: A user's controller module: the report's LQR law, wrapped in the user's own class.
USER_MODULE = """
from bbmujoco.analysis.design import design
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.models import make_plant
from controllers import Controller


class Wrapped(Controller):
    def __init__(self):
        self.law = design(make_plant("mujoco", BallBeamParams()), 0.5).state_feedback()

    def reset(self, x0):
        self.law.reset(x0)

    def command(self, observation, r_ref, u_applied_prev):
        return self.law.command(observation, r_ref, u_applied_prev)


class NotAController:
    pass


class Raises(Controller):
    def __init__(self):
        raise RuntimeError("no gains file")

    def reset(self, x0):
        pass

    def command(self, observation, r_ref, u_applied_prev):
        return 0.0
"""


#: The user's module's name (unique: no other test imports a module of that name).
USER = "score_user_controllers"


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory):
    """The working folder holds the user's controller module (the loader puts it on the path)."""
    folder = tmp_path_factory.mktemp("user_controllers")
    (folder / f"{USER}.py").write_text(textwrap.dedent(USER_MODULE))
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        mp.setattr(sys, "path", list(sys.path))
        yield folder


@pytest.fixture(scope="module")
def by_jobs(user_folder):
    """lqg, lqr and the user's class wrapping lqr's law, in one and in two processes.

    lqg first: it takes longest, so results gathered as they finish would come out of order.
    """
    args = ("lqg", "lqr", f"{USER}:Wrapped", "--cases", "step-0.5-0.3+noise")
    return {jobs: scored(*args, "--jobs", str(jobs)) for jobs in (1, 2)}


def scored(*args):
    res = run_in_process("score", *args, "--json")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def refused(res, message):
    assert res.returncode == 2, res.stderr
    assert message in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    return True


def without_timing(doc):
    """The document without the measured solve times (every other number is computed)."""
    if isinstance(doc, dict):
        return {k: without_timing(v) for k, v in doc.items() if not k.startswith("solve_ms")}
    if isinstance(doc, list):
        return [without_timing(v) for v in doc]
    return doc


# --- metrics on known signals ------------------------------------------------------------
def test_first_order_step_settles_at_tau_ln_50_without_overshoot():
    tau, r_from, r_to = 1.0, 0.2, 0.8
    t = np.arange(1501) * DT
    r = r_to + (r_from - r_to) * np.exp(-t / tau)
    sm = m.step_metrics(t, r, r_from, r_to, 0.0, 15.0)
    expected = math.ceil(tau * math.log(1 / m.SETTLING_BAND) / DT) * DT  # first sample in
    assert sm.settling_time == pytest.approx(expected, abs=1e-9)
    assert sm.overshoot == 0.0
    assert sm.final_value == pytest.approx(r_to, abs=1e-6)
    assert sm.settling_time_own == pytest.approx(expected, abs=DT)


@pytest.mark.parametrize(("r_from", "r_to"), [(0.2, 0.8), (0.8, 0.2)])
def test_second_order_step_overshoots_by_its_damping(r_from, r_to):
    zeta, wd = 0.5, math.pi  # the peak at t = pi / wd = 1 s, on a sample
    wn = wd / math.sqrt(1 - zeta**2)
    t = np.arange(1501) * DT
    unit = 1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )
    r = r_from + (r_to - r_from) * unit
    sm = m.step_metrics(t, r, r_from, r_to, 0.0, 15.0)
    assert sm.overshoot == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)))
    assert 0 < sm.settling_time < 15.0


def test_a_response_outside_the_band_at_the_end_never_settles():
    t = np.arange(1001) * DT
    r = 0.2 + 0.5 * t / t[-1]  # a ramp that stops 0.1 m short of 0.8
    sm = m.step_metrics(t, r, 0.2, 0.8, 0.0, 10.0)
    assert sm.settling_time == math.inf
    assert sm.settling_time_own == math.inf  # still moving over the last 2 s
    with pytest.raises(ValueError, match="r_from != r_to"):
        m.step_metrics(t, r, 0.5, 0.5, 0.0, 10.0)


def test_settling_is_measured_within_the_segment():
    t = np.arange(1001) * DT
    r = np.where(t < 5.0, 0.7, 0.3)  # at 0.7 until the next step at 5 s, then at 0.3
    assert m.settling_time(t, r, 0.7, 0.008, 2.0, 5.0 - DT) == 0.0
    assert m.settling_time(t, r, 0.3, 0.008, 2.0, 10.0) == pytest.approx(3.0)


def test_steady_state_error_and_iae_on_a_constant_error():
    t = np.arange(1501) * DT
    r_ref = np.full_like(t, 0.5)
    r = np.where(t < 13.0 - 1e-9, 0.6, 0.49)
    assert m.steady_state_error(t, r, r_ref) == pytest.approx(-0.01)
    assert m.iae(t, np.full_like(t, 0.52), r_ref) == pytest.approx(0.02 * 15.0)


def test_J_on_a_constant_error_and_the_failure_penalty():
    n = 101
    r, r_ref, u = np.full(n, 0.6), np.full(n, 0.5), np.full(n, 2.0)
    theta = np.full(n, m.FAILURE_ANGLE * (1 - 1e-9))
    cost = m.TRACKING_WEIGHT_R * 0.1**2 + m.TRACKING_WEIGHT_U * 2.0**2
    assert cost == pytest.approx(38.0)  # 1800 * 0.01 + 5 * 4
    assert m.tracking_cost(r, r_ref, u) == pytest.approx(np.full(n, cost))
    assert m.tracking_score(r, r_ref, u, theta, math.nan) == pytest.approx(cost)
    tipped = theta.copy()
    tipped[50] = -m.FAILURE_ANGLE
    assert m.tracking_score(r, r_ref, u, tipped, math.nan) == pytest.approx(cost + 10.0)
    assert m.tracking_score(r, r_ref, u, theta, 0.5) == pytest.approx(cost + 10.0)
    assert m.tracking_score(r, r_ref, u, tipped, 0.5) == pytest.approx(cost + 10.0)  # once


def test_run_metrics_of_a_run():
    t = np.arange(301) * DT
    x = np.zeros((t.size, 4))
    x[:, 0], x[:, 2] = 0.2 * np.sin(t), 0.55
    run = Run(t=t, x=x, u=np.linspace(-3.0, 1.0, t.size), extra={"r_ref": np.full(t.size, 0.5)})
    rm = m.run_metrics(run)
    assert rm.ss_error == pytest.approx(0.05)
    assert rm.iae == pytest.approx(0.05 * 3.0)
    assert rm.max_voltage == 3.0 and rm.max_theta == pytest.approx(0.2 * np.abs(np.sin(t)).max())
    assert rm.bounded and not rm.failed
    off = Run(t=t, x=x, u=run.u, t_ball_off=1.0, extra=run.extra)
    assert m.run_metrics(off).failed and not m.run_metrics(off).bounded


# --- the suite and its tables -------------------------------------------------------------
def test_the_suite_is_the_issue_s():
    names = [c.name for c in SUITE]
    base = ["step-0.2-0.8", "step-0.8-0.2", "step-0.5-0.3", "square", "sine"]
    assert names == base + [n + "+noise" for n in base]
    assert len({c.seed for c in SUITE}) == len(SUITE)
    square = next(c for c in SUITE if c.name == "square")
    assert [(s.t, s.r_from, s.r_to) for s in square.steps] == [
        (0.0, 0.3, 0.7),
        (5.0, 0.7, 0.3),
        (10.0, 0.3, 0.7),
        (15.0, 0.7, 0.3),
    ]
    sine = next(c for c in SUITE if c.name == "sine")
    assert len(sine.reference.times) == round(sine.duration / DT) and not sine.steps
    assert max(sine.reference.values) == pytest.approx(0.7, abs=1e-6)


def _board():
    step = StepScore("step-0.2-0.8", 0.0, 0.2, 0.8, math.inf, 9.5, 3.38, 6.3, 0.81)
    case = CaseScore(
        "step-0.2-0.8",
        0.0,
        81.5,
        0.012,
        1.7,
        3.3,
        0.99,
        False,
        True,
        (step,),
        {"mpc_iteration_limit_share": 0.25},
        np.array([1e-5, 2e-5, 3e-5]),
    )
    # the sine's mean error over its last period is its lag, not a steady-state error
    sine = replace(case, case="sine", ss_error=0.05, steps=(), diagnostics={})
    rows = (ControllerScore("my|mod:Ctl", None, (case, sine)),)
    return Scoreboard(rows, ("step-0.2-0.8", "sine"))


def _rows(text: str) -> list[list[str]]:
    """The one table of ``text``: rows of cell texts, as GitHub-flavoured Markdown parses it."""
    (rows,) = gfm.tables(text)
    return rows


def test_tables_are_markdown_tables():
    board = _board()
    details = dict(detail_tables(board))
    assert list(details) == ["steps", "sine", "solve times and diagnostics"]  # those it ran
    for text in (summary_table(board), *details.values()):
        lines = text.splitlines()
        assert all(line.startswith("|") and line.endswith("|") for line in lines)
        rows = _rows(text)
        assert len(rows) == len(lines) - 1  # every line but the separator is a row
        assert all(len(row) == len(rows[0]) for row in rows)
        assert rows[1][0] == "my|mod:Ctl"  # the escaped pipe stays in its cell
    summary = _rows(summary_table(board))
    assert len(summary[0]) <= 8
    # the step never settles: its settling over its bound is "never"; the worst
    # steady-state error is the step's 12 mm, not the sine's 50
    assert summary[1][4:] == ["never", "6.3", "12.0", "0/2"]
    steps = _rows(details["steps"])
    assert steps[1][3:6] == ["never", "9.50", "3.38"] and "e_ss mm" in steps[0]
    assert "e_ss mm" not in _rows(details["sine"])[0]
    assert _board().rows[0].worst_ss_error == 0.012
    assert _rows(details["solve times and diagnostics"])[1][-1] == "0.250"


def test_json_has_no_infinity():
    doc = json.loads(json.dumps(_board().to_json(), allow_nan=False))
    row = doc["controllers"][0]
    assert row["steps"][0]["settling_time"] is None and row["steps"][0]["settling_time_own"] == 9.5
    assert row["J_noisy"] is None and row["diagnostics"] == {"mpc_iteration_limit_share": 0.25}
    assert row["solve_ms_median"] == pytest.approx(0.02)


# --- the command --------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.xdist_group("score")
def test_a_user_class_scores_exactly_as_the_built_in_it_wraps(by_jobs):
    _, lqr, user = by_jobs[1]["controllers"]
    assert user["controller"] == f"{USER}:Wrapped" and user["estimator"] is None
    assert lqr["estimator"] == "true"
    assert math.isfinite(user["J"]) and user["J"] > 0 and user["bounded"]
    assert user["J"] == lqr["J"]  # bit-identical: the same law on the same runs
    assert without_timing(user["cases"]) == without_timing(lqr["cases"])
    assert 0 < user["solve_ms_median"] <= user["solve_ms_p99"]


@pytest.mark.slow
@pytest.mark.xdist_group("score")
def test_the_same_numbers_whatever_the_number_of_processes(by_jobs):
    one, two = by_jobs[1], by_jobs[2]
    assert [row["controller"] for row in two["controllers"]] == ["lqg", "lqr", f"{USER}:Wrapped"]
    assert without_timing(one) == without_timing(two)
    assert one["controllers"][0]["J"] != one["controllers"][1]["J"]  # lqg is not lqr


def test_the_table_and_its_details():
    res = run_in_process("score", "lqr", "--cases", "step-0.5-0.3", "--jobs", "1", "--detail")
    assert res.returncode == 0, res.stderr
    assert "| lqr (true)" in res.stdout and "\nsteps:\n" in res.stdout
    assert "| step-0.5-0.3 |" in res.stdout and "| 1.95 " in res.stdout  # its bound, s


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("pid", "controller must be one of lqr, lqg"),
        ("nosuchmodule_for_score:X", "cannot import 'nosuchmodule_for_score'"),
        ("os:nothing_here", "has no 'nothing_here'"),  # found once loaded, in its process
        (":Wrapped", "must be a built-in name or module:Class"),
    ],
)
def test_a_bad_controller_is_refused_in_one_line(user_folder, spec, message):
    res = run_in_process("score", "lqr", spec.format(mod=USER), "--cases", "sine")
    assert refused(res, message)


@pytest.mark.parametrize(
    ("spec", "error", "message"),
    [
        ("os:path", UserError, "'path' is not a class"),
        ("{mod}:NotAController", UserError, "NotAController is not a controllers.Controller"),
        ("{mod}:Raises", SubmissionFailed, "Raises() raised RuntimeError: no gains file"),
        ("controllers:Controller", SubmissionFailed, "Controller() raised TypeError"),
    ],
)
def test_the_resolver_refuses_what_it_cannot_construct(user_folder, spec, error, message):
    """In this process (where simulate, montecarlo and the env run a controller anyway); on
    the board a spec is so refused, or its cases fail (SubmissionFailed), once it is loaded
    in a process of its own (tests/test_isolation.py)."""
    with pytest.raises(error, match=re.escape(message)):
        resolve(spec.format(mod=USER))


def test_the_env_policy_by_name_acts_as_the_built_in_it_names():
    """The resolver serves the env too: ``from_spec`` designs on the env's machine."""
    import gymnasium

    from bbmujoco.analysis.catalog import build
    from bbmujoco.envs import ControllerPolicy
    from bbmujoco.machine.params import BallBeamParams
    from bbmujoco.simulation.mujoco_plant import MujocoPlant

    env = gymnasium.make("bbmujoco/BallBeam-v0", reference=0.7)
    named = ControllerPolicy.from_spec("lqg", env)
    built = ControllerPolicy(build("lqg", MujocoPlant(BallBeamParams())), env)
    observation, info = env.reset(seed=1)
    named.reset(observation, info)
    built.reset(observation, info)
    actions = set()
    for _ in range(100):
        action = named(observation, info)
        np.testing.assert_array_equal(action, built(observation, info))
        actions.add(float(action[0]))
        observation, _, _, _, info = env.step(action)
    assert len(actions) > 10  # it acts: the voltage follows the ball
    with pytest.raises(UserError, match="controller must be one of lqr"):
        ControllerPolicy.from_spec("pid", env)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--cases", "step-0.2-0.9"), "case must be one of step-0.2-0.8"),
        (("--cases", ""), "got ''"),
        (("--jobs", "-1"), "--jobs: must be >= 0"),
        (("--jobs", "two"), "--jobs: not an integer"),
        (("--estimator", "oracle"), "--estimator: invalid choice"),
    ],
)
def test_bad_options_are_refused_in_one_line(args, message):
    assert refused(run_in_process("score", "lqr", *args), message)


def test_lqg_on_the_true_state_is_refused():
    res = run_in_process("score", "lqg", "--estimator", "true", "--cases", "sine")
    assert refused(res, "use lqr for true state")


def test_the_suite_scales_with_the_beam():
    from bbmujoco.analysis.benchmark.suite import suite

    report, short = suite(1.0), suite(0.42545)
    assert report == SUITE and [c.name for c in short] == [c.name for c in SUITE]
    step = CASES["step-0.2-0.8"]  # the report's names are its metres, bit for bit
    assert (step.r0, step.reference.values) == (0.2, (0.8,))
    for a, b in zip(report, short, strict=True):
        assert b.r0 == a.r0 * 0.42545 and b.seed == a.seed and b.noise == a.noise
        assert np.allclose(b.reference.values, np.array(a.reference.values) * 0.42545)
        assert b.reference.times == a.reference.times
        b.reference.check(0.42545)  # every case on the short beam


def test_the_bb01_fails_a_ball_within_its_radius_of_an_end():
    from bbmujoco.machine.params import load_params

    p = load_params(rig="bb01")
    report, bb01 = m.failure_rule("report", p), m.failure_rule("bb01", p)
    assert report == m.REPORT_RULE
    theta = np.zeros(3)
    near = np.array([0.2, 0.3, p.beam_length - 0.0127])  # touching the end's margin
    inside = np.array([0.2, 0.0128, p.beam_length - 0.0128])
    assert bb01.failed(theta, near, math.nan) and not report.failed(theta, near, math.nan)
    assert not bb01.failed(theta, inside, math.nan)
    assert bb01.failed(np.array([0.0, m.FAILURE_ANGLE, 0.0]), inside, math.nan)
    assert bb01.failed(theta, inside, 1.0)  # off the beam


def test_score_runs_on_the_bb01():
    res = run_in_process(
        "score", "lqr", "--rig", "bb01", "--cases", "step-0.2-0.8", "--jobs", "1", "--json"
    )
    assert res.returncode == 0, res.stderr
    (case,) = json.loads(res.stdout)["controllers"][0]["cases"]
    (step,) = case["steps"]
    L = 0.42545
    assert (step["r_from"], step["r_to"]) == (0.2 * L, 0.8 * L) and not case["failed"]


def test_the_failure_rule_gives_its_reason():
    from bbmujoco.machine.params import load_params

    p = load_params(rig="bb01")
    rule = m.failure_rule("bb01", p)
    theta, inside = np.zeros(3), np.array([0.2, 0.0128, p.beam_length - 0.0128])
    assert rule.reason(theta, inside, math.nan) is None
    assert rule.reason(theta, inside, 1.25) == "the ball left the beam at 1.25 s"
    tipped = np.array([0.0, -m.FAILURE_ANGLE, 0.0])
    assert rule.reason(tipped, inside, math.nan) == "|theta| reached 60 deg"
    near = np.array([0.2, 0.3, p.beam_length - p.ball_radius])
    assert rule.reason(theta, near, math.nan) == (
        "the ball left its safe range (0.0127, 0.4128) m"
    )
