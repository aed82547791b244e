"""``reproduce``: the study end to end (quick), and its refusals."""

import json

import gfm
import imageio.v3 as iio
import pytest
from published import PUBLISHED_U0

from bbmujoco.analysis.catalog import BUILT_IN, default_estimator
from bbmujoco.cli import main
from bbmujoco.study.experiments import EXPERIMENTS
from bbmujoco.study.report import PD_CASCADE, measure_all


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_reproduce_quick_writes_the_report(quick_study):
    out = quick_study / "runs" / "study"
    report = (out / "report.md").read_text()
    for exp in EXPERIMENTS:
        assert f"## {exp.id}:" in report
    assert len(list((out / "data").glob("*.npz"))) >= 6
    # the trim row: ours from both models beside the published one, within 0.1 %
    trim_row = next(line for line in report.splitlines() if line.startswith("| u0 at r = 0.5"))
    cells = trim_row.split("|")
    assert str(PUBLISHED_U0) in cells[2]
    for cell in cells[3:5]:
        assert float(cell) == pytest.approx(PUBLISHED_U0, rel=1e-3)
    # data/values.json holds the same numbers unrounded, for every experiment and model
    values = json.loads((out / "data" / "values.json").read_text())
    assert list(values) == [e.id for e in EXPERIMENTS]
    assert all(list(by_model) == ["ode", "mujoco"] for by_model in values.values())
    trim = [values["E3"][m]["u0_r0.5"] for m in ("ode", "mujoco")]
    assert [f"{u:.4g}" for u in trim] == [c.strip() for c in cells[3:5]]  # the table rounds
    figures = sorted((out / "figures").glob("*.png"))
    assert len(figures) >= 14
    assert {f"{e}.mp4" for e in ("E2", "E10", "E14")} <= {
        v.name for v in (out / "videos").iterdir()
    }
    for exp in EXPERIMENTS:  # every experiment shows a figure in the report
        assert f"](figures/{exp.id}" in report
    assert "](videos/E10.mp4)" in report
    frames = iio.imread(out / "videos" / "E2.mp4", index=None)
    assert frames.shape[1:] == (360, 640, 3) and len(frames) > 10
    table = (quick_study / "stdout.txt").read_text()
    assert "E6" in table and "MuJoCo" in table and "E14" in table and "published" in table
    assert [p.name for p in (quick_study / "runs").iterdir()] == ["study"]  # no temp folder


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_report_tables_are_valid_gfm(quick_study):
    report = (quick_study / "runs" / "study" / "report.md").read_text()
    experiments, benchmark = report.split("\n## The tracking benchmark\n")
    found = gfm.tables(experiments)  # E17's is followed by its table of every experiment
    slip_table = found[[e.id for e in EXPERIMENTS].index("E17") + 1]
    tables = [t for t in found if t is not slip_table]
    assert len(tables) == len(EXPERIMENTS)
    assert slip_table[0] == [
        "experiment",
        "runs",
        "largest |f_t|/f_n",
        "in run",
        "static / largest",
    ]
    slip_rows = {row[0]: row for row in slip_table[1:]}
    assert {"E2", "E10", "E12", "E14", "E15", "E17"} <= set(slip_rows)
    assert slip_rows["E17"][3] == "`noise_10pct`"  # the 10 % noise run needs the most friction
    assert all(0 < float(row[2]) < 0.61 for row in slip_table[1:])  # no run slips on steel
    for rows in tables:
        header = rows[0]
        assert header == ["quantity", "published", "analytic", "MuJoCo"]
        assert all(len(row) == len(header) for row in rows), rows
    # the tracking benchmark: a summary of at most 8 columns, one row per built-in
    # controller and the PD cascade of examples/; then the quick study's two case families
    # (the step, the square wave) and the solve times; every cell filled
    summary, *details = gfm.tables(benchmark)
    assert len(summary[0]) <= 8
    assert [row[0] for row in summary[1:]] == [
        *(f"{n} ({default_estimator(n)})" for n in BUILT_IN),
        PD_CASCADE,
    ]
    assert len(details) == 3 and "### The benchmark's square wave" in benchmark
    for rows in (summary, *details):
        assert all(len(row) == len(rows[0]) and all(row) for row in rows), rows
        assert len(rows) == len(summary)  # a row per controller (one case per family)
    cells = [cell for rows in tables for row in rows for cell in row]
    assert "ρ = 0.1: largest |V|, V" in cells  # the escaped bar reads as a bar
    assert any("|θ|" in cell for cell in cells)


def test_an_unescaped_bar_breaks_a_gfm_row():
    """The check above would see a broken row: an unescaped | makes an extra cell."""
    broken = "| a | b |\n|---|---|\n| largest |V| | 1 |\n"
    rows = gfm.tables(broken)[0]
    assert [len(r) for r in rows] == [2, 2]  # GFM drops the excess cell...
    assert rows[1] == ["largest", "V"]  # ...and the row no longer says what it meant


@pytest.mark.slow
def test_measurements_in_worker_processes_equal_those_in_this_one(params):
    """Spawned workers give the same numbers, bit for bit, in whatever order they finish."""
    steps = [("E3", "ode"), ("E6", "mujoco"), ("E3", "mujoco"), ("E6", "ode")]
    here, there = {}, {}
    measure_all(params, steps, True, 1, lambda e, m, o: here.setdefault((e, m), o.values))
    measure_all(params, steps, True, 2, lambda e, m, o: there.setdefault((e, m), o.values))
    assert here == there and len(here) == 4


def test_reproduce_refuses_a_file_as_folder(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    assert main(["reproduce", "--out", str(target), "--quick"]) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert target.read_text() == "x"


def test_reproduce_refuses_an_uncreatable_folder(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    assert main(["reproduce", "--out", str(tmp_path / "f" / "sub" / "study")]) == 2
    assert "cannot be created" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["f"] and (tmp_path / "f").read_text() == "x"


def test_reproduce_refuses_a_folder_that_is_not_a_study(tmp_path, capsys):
    target = tmp_path / "precious"
    target.mkdir()
    (target / "thesis.txt").write_text("years of work")
    assert main(["reproduce", "--out", str(target), "--quick"]) == 2
    assert "holds more than an earlier study" in capsys.readouterr().err
    assert (target / "thesis.txt").read_text() == "years of work"


def test_reproduce_refuses_the_working_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--out", ".", "--quick"]) == 2
    assert "is the working folder or above it" in capsys.readouterr().err


def test_a_study_folder_with_more_in_it_is_refused(tmp_path, capsys):
    target = tmp_path / "study"
    (target / "figures").mkdir(parents=True)
    (target / "report.md").write_text("an earlier study")
    (target / "notes.txt").write_text("mine")
    assert main(["reproduce", "--out", str(target), "--quick"]) == 2
    assert "holds more than an earlier study" in capsys.readouterr().err
    assert (target / "notes.txt").read_text() == "mine"


def test_a_failed_replacement_puts_the_earlier_folder_back(tmp_path, monkeypatch):
    from bbmujoco import files

    target = tmp_path / "study"
    target.mkdir()
    (target / "report.md").write_text("the earlier study")

    def broken_publish(tmp, final):
        raise OSError("disk full")

    monkeypatch.setattr(files, "publish", broken_publish)
    with pytest.raises(OSError, match="disk full"):
        with files.atomic_folder(target) as work:
            (work / "report.md").write_text("the new study")
    assert (target / "report.md").read_text() == "the earlier study"
    assert [p.name for p in tmp_path.iterdir()] == ["study"]
