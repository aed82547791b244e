"""``reproduce``: the study end to end (quick), and its refusals."""

import imageio.v3 as iio
import pytest

from bbmujoco.cli import main
from bbmujoco.experiments import EXPERIMENTS


def test_reproduce_quick_writes_the_report(tmp_path, capsys):
    out = tmp_path / "runs" / "study"  # the parent is created as needed
    assert main(["reproduce", "--out", str(out), "--quick"]) == 0
    report = (out / "report.md").read_text()
    for exp in EXPERIMENTS:
        assert f"## {exp.id}:" in report
    assert len(list((out / "data").glob("*.npz"))) >= 6
    # the trim row: the seed's 0.68772 beside ours from both models (computed, to 4 digits)
    trim_row = next(line for line in report.splitlines() if line.startswith("| u0 at r = 0.5"))
    assert trim_row.split("|")[2:5] == [" 0.68772 (0.69 in the text) ", " 0.6877 ", " 0.6877 "]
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
    table = capsys.readouterr().out
    assert "E6" in table and "MuJoCo" in table and "E14" in table
    assert [p.name for p in (tmp_path / "runs").iterdir()] == ["study"]  # no temp folder left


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
    with pytest.raises(NotADirectoryError):
        list((tmp_path / "f").iterdir())


def test_reproduce_refuses_a_folder_that_is_not_a_study(tmp_path, capsys):
    target = tmp_path / "precious"
    target.mkdir()
    (target / "thesis.txt").write_text("years of work")
    assert main(["reproduce", "--out", str(target), "--quick"]) == 2
    assert "holds files and no earlier report.md" in capsys.readouterr().err
    assert (target / "thesis.txt").read_text() == "years of work"


def test_reproduce_refuses_the_working_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--out", ".", "--quick"]) == 2
    assert "is the working folder or above it" in capsys.readouterr().err
