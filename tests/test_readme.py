"""Every command the README shows under "What you can do next" runs, in order (not comments).

Long commands run on their quick settings (the flags appended below take precedence), and the
quick study the README shows is the one the end-to-end tests share (the same command, run once).
The ``bbmujoco`` commands run in this process, in the test's folder (``cli_runner``); the
``python -m bbmujoco`` one in a real process.
"""

import contextlib
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from cli_runner import run_in_process
from conftest import QUICK_STUDY

README = Path(__file__).resolve().parent.parent / "README.md"

#: Flags appended to the README's long commands under test: the same work, fewer or shorter
#: runs, and videos at the quick study's size and rate.
QUICK = {"bench": ["--quick"], "covariance": ["--runs", "8", "--duration", "8"]}
QUICK_VIDEO = ["--size", "640x360", "--fps", "15"]


def _next_steps_commands() -> list[str]:
    text = README.read_text()
    section = text.split("## What you can do next", 1)[1]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    lines = block.replace("\\\n", " ").splitlines()
    return [line.strip() for line in lines if shlex.split(line, comments=True)]  # no comments


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_the_readme_commands_run(tmp_path, quick_study):
    commands = _next_steps_commands()
    assert len(commands) >= 15
    for command in commands:
        words = shlex.split(command, comments=True)
        if words[0] == "mkdir":
            (tmp_path / words[-1]).mkdir(parents=True, exist_ok=True)
            continue
        if words[:2] == [".venv/bin/bbmujoco", "reproduce"]:
            assert tuple(words[1:]) == QUICK_STUDY  # the shared study ran this very command
            shutil.copytree(quick_study / "runs" / "study", tmp_path / "runs" / "study")
            continue
        if words[0] == ".venv/bin/bbmujoco":  # in this process: no interpreter start each
            quick = QUICK.get(words[1], [])
            if words[1] == "animate" or "--video" in words:
                quick = QUICK_VIDEO
            with contextlib.chdir(tmp_path):
                res = run_in_process(*words[1:], *quick)
        else:  # python -m bbmujoco: a real process, as the README runs it
            assert words[0] == ".venv/bin/python", command
            words = [sys.executable, *words[1:]]
            res = subprocess.run(words, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, f"{command}: {res.stderr[-500:]}"
    assert (tmp_path / "runs" / "study" / "report.md").is_file()
    assert (tmp_path / "runs" / "lqg.mp4").stat().st_size > 10_000
    assert (tmp_path / "runs" / "lqg.png").stat().st_size > 10_000
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
