"""E20: every built-in controller by family, against the oracle.

docs/experiments.md#e20-linear-nonlinear-and-learned-control-against-the-oracle
"""

import pytest

from bbmujoco.analysis.catalog import BUILT_IN
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.study.control_families import E20_CONTROLLERS, FAMILIES, control_families


def test_every_built_in_law_is_in_exactly_one_family():
    """lqg is lqr on the Kalman estimate, not another law; a new built-in needs a family."""
    assert sorted(E20_CONTROLLERS) == sorted(n for n in BUILT_IN if n != "lqg")
    assert len(set(E20_CONTROLLERS)) == len(E20_CONTROLLERS)
    assert set(FAMILIES) == {"linear", "nonlinear", "learned"}


def test_the_analytic_model_gets_no_e20():
    assert control_families(BallBeamParams(), "ode", quick=True).values == {}


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_the_quick_study_scores_every_family_and_shows_the_best_of_each(quick_study):
    study = quick_study / "runs" / "study"
    report = (study / "report.md").read_text()
    section = report.split("## E20:", 1)[1].split("\n## ", 1)[0]
    for name in E20_CONTROLLERS:
        for case in ("step", "hidden"):
            row = next(line for line in section.splitlines() if f"{name}: J, {case}" in line)
            assert row.split("|")[-2].strip() not in ("", "—", "nan"), row
    assert (study / "videos" / "E20.mp4").stat().st_size > 10_000
    assert (study / "figures" / "E20_learning_curve.png").stat().st_size > 10_000
