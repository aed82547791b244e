"""``score --oracle``: every controller's J / J_oracle, the oracle's section and figure."""

import json
from dataclasses import replace

import gfm
import pytest
from cli_runner import run_in_process
from test_score import refused

from bbmujoco.analysis.benchmark import CaseScore, ControllerScore, Scoreboard
from bbmujoco.analysis.benchmark.results import Bound, oracle_json, ratios
from bbmujoco.analysis.benchmark.tables import bounds_table, oracle_table

CASE = "step-0.5-0.3"
#: No controller may beat the oracle's bound by more than this fraction (the issue's 2 %).
SLACK = 0.02


@pytest.fixture(scope="module")
def bounded(tmp_path_factory):
    """lqr and tvlqr on one quiet case and its noisy twin, bounded, with the figure."""
    figure = tmp_path_factory.mktemp("oracle") / "oracle.png"
    res = run_in_process(
        "score", "lqr", "tvlqr", "--cases", f"{CASE},{CASE}+noise", "--jobs", "1",
        "--oracle", "--oracle-figure", figure, "--json",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout), figure


@pytest.mark.slow
@pytest.mark.xdist_group("oracle")  # one worker: the fixture is solved once
def test_no_controller_beats_the_oracle_and_the_oracle_is_above_the_floor(bounded):
    doc, _ = bounded
    (case,) = doc["oracle"]["cases"]
    assert case["case"] == CASE and case["status"] == "Solve_Succeeded"
    assert case["J_model"] >= case["floor"] > 0
    assert case["J_mujoco"] == pytest.approx(case["J_model"], rel=SLACK)
    assert case["solve_time"] > 0 and case["iterations"] > 0
    J = {row["controller"]: row["cases"][0]["J"] for row in doc["controllers"]}
    for row in doc["oracle"]["ratios"]:
        assert row[CASE] >= 1 - SLACK, row
        assert row[CASE] == pytest.approx(J[row["controller"]] / case["J_model"])
        assert row["mean"] == pytest.approx(row[CASE])
    assert doc["oracle"]["skipped"] == [f"{CASE}+noise"]


@pytest.mark.slow
@pytest.mark.xdist_group("oracle")  # one worker: the fixture is solved once
def test_the_figure_is_written(bounded):
    _, figure = bounded
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(figure.parent.glob(".*"))  # written atomically: no temporary left


def _row(name, Js):
    cases = tuple(
        replace(CaseScore.aborted(case, 0.0, "x"), J=J, failed=False, reason=None)
        for case, J in Js.items()
    )
    return ControllerScore(name, None, cases)


BOUNDS = [
    Bound("a", 2.0, 2.1, 1.0, 3.0, 10, "Solve_Succeeded"),
    Bound("b", 4.0, 4.0, 1.0, 3.0, 9, "Solve_Succeeded"),
]


def test_the_ratios_per_case_and_over_the_cases():
    row = _row("mine", {"a": 3.0, "b": 4.0})
    assert ratios(row, BOUNDS) == {"a": 1.5, "b": 1.0, "mean": 3.5 / 3.0}


def test_the_oracle_tables_are_markdown_with_a_row_each():
    rows = (_row("one", {"a": 2.0, "b": 8.0}), _row("two", {"a": 4.0, "b": 4.0}))
    board = Scoreboard(rows, ("a", "b"))
    ((header, *cases),) = gfm.tables(bounds_table(BOUNDS))
    assert header[:3] == ["case", "J oracle", "J oracle MuJoCo"]
    assert cases == [["a", "2.0000", "2.1000", "1.0000", "3.0", "10"], ["b", *cases[1][1:]]]
    ((header, one, two),) = gfm.tables(oracle_table(board, BOUNDS))
    assert header == ["controller", "a J / J oracle", "b J / J oracle", "mean J / J oracle"]
    assert one == ["one", "1.000", "2.000", "1.667"] and two[0] == "two"
    doc = oracle_json(board, BOUNDS)
    assert [r["controller"] for r in doc["ratios"]] == ["one", "two"]
    assert doc["ratios"][1]["b"] == 1.0 and doc["cases"][0]["J_mujoco"] == 2.1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--cases", f"{CASE}+noise", "--oracle"), "none was asked for"),
        (("--cases", CASE, "--oracle-figure", "out.png"), "--oracle-figure needs --oracle"),
    ],
)
def test_oracle_flags_that_cannot_work_are_refused_in_one_line(args, message):
    assert refused(run_in_process("score", "lqr", *args), message)
